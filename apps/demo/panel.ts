import type { AnyEngine, DeviceLostEvent, EngineOptions } from '../../src/index.js';
import { angleOf, type DemoApp, dtOf, type Panel, reportError, solverOf } from './app.js';
import { attachBrush } from './brush.js';
import { showPanels } from './view.js';

// One panel: the settings its engine is built with, and the canvas and listeners around
// an engine. Built for a rebuild and again for a recovery after a device loss (panels.ts).

/** What panel i's engine is built with, from the page's state (a recovery after a device loss builds with it too, so the angle survives). */
export function engineOptions(app: DemoApp, i: number): EngineOptions {
  const { state } = app;
  return {
    width: state.size,
    height: state.size,
    seed: state.seed,
    solver: solverOf(app, i),
    dt: dtOf(app, i),
    dx: state.dx,
    dy: state.dy,
    angle: angleOf(app, state.size, state.size),
    tolerance: { rtol: state.rtol },
  };
}

export interface PanelHandlers {
  readonly diverged: (panel: Panel) => void;
  readonly devicelost: (panel: Panel, e: DeviceLostEvent) => void;
}

/** A panel around `engine` in box i, on a fresh canvas (a canvas keeps its context type). */
export function mountPanel(app: DemoApp, i: number, engine: AnyEngine, on: PanelHandlers): Panel {
  const { state, ui } = app;
  const canvas = document.createElement('canvas');
  canvas.width = state.size;
  canvas.height = state.size;
  canvas.dataset['panel'] = String(i);
  canvas.setAttribute('aria-label', `texture, ${solverOf(app, i)} at dt ${dtOf(app, i)}`);
  ui.boxes[i]?.replaceChildren(canvas);
  attachBrush(app, canvas);
  const panel: Panel = { engine, canvas, diverged: undefined, stepBase: 0, lost: false, checkpoint: undefined };
  engine.on('diverged', (e) => {
    panel.diverged = { step: panel.stepBase + e.step, reason: e.reason };
    showPanels(app);
    on.diverged(panel);
  });
  engine.on('devicelost', (e) => on.devicelost(panel, e));
  engine.on('gpuerror', (e) => reportError(app, new Error(`GPU error: ${e.message}`)));
  return panel;
}

export function destroyPanels(old: readonly Panel[]): void {
  for (const p of old) {
    p.engine.destroy();
    p.canvas.remove();
  }
}
