import type { AnyEngine, EngineOptions } from '../../src/index.js';
import { angleOf, type DemoApp, dtOf, solverOf, withPlayer } from './app.js';
import { blendOf } from './blend.js';
import { attachBrush } from './brush.js';

// One panel: the settings its engine is built with, and the canvas around an engine. The
// Player (src/host/player.ts) asks for both when it builds, recovers or reconfigures a lane.

/** What panel i's engine is built with, from the page's state (read again by a recovery after a device loss, so every setting survives). */
export function engineOptions(app: DemoApp, i: number): EngineOptions {
  const { state } = app;
  const blend = blendOf(app);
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
    ...(blend ? { blend } : {}),
  };
}

/** A fresh canvas in box i for `engine` (a canvas keeps its context type), with the brush on it. */
export function mountCanvas(app: DemoApp, i: number, engine: AnyEngine): HTMLCanvasElement {
  const { state, ui } = app;
  const canvas = document.createElement('canvas');
  canvas.width = state.size;
  canvas.height = state.size;
  canvas.dataset['panel'] = String(i);
  canvas.setAttribute('aria-label', `texture, ${engine.solver} at dt ${dtOf(app, i)}`);
  ui.boxes[i]?.replaceChildren(canvas);
  attachBrush(app, canvas, i);
  // A diverged state is garbage under any setting, as in the widget: a click starts the panel again from its seed.
  canvas.addEventListener('click', () => {
    if (app.panels[i]?.diverged) void withPlayer(app, (p) => p.restart(i));
  });
  return canvas;
}
