import { chooseBackend } from '../../src/backend.js';
import { createEngine } from '../../src/factory.js';
import { loadModel } from '../../src/load.js';
import { current, type DemoApp, dtOf, enqueue, fill, type Panel, reportError, setStatus, solverOf } from './app.js';
import { attachBrush } from './brush.js';
import type { ManifestEntry } from './manifest.js';
import { applyZoom, render, showPanels, syncControls } from './view.js';

// The engines behind the panels: built for the current model, backend, grid and comparison,
// stepped and reset together.

function destroyPanels(old: readonly Panel[]): void {
  for (const p of old) {
    p.engine.destroy();
    p.canvas.remove();
  }
}

async function createPanel(app: DemoApp, i: number): Promise<Panel> {
  const { loaded, choice, state, ui } = app;
  if (!loaded || !choice) throw new Error('no model loaded');
  // A WebGPU engine runs on the page's shared device and gives it back on destroy().
  const engine = await createEngine(loaded, {
    backend: choice.backend,
    width: state.size,
    height: state.size,
    seed: state.seed,
    solver: solverOf(app, i),
    dt: dtOf(app, i),
    dx: state.dx,
    dy: state.dy,
  });
  // A canvas keeps its context type, so every engine gets a fresh one.
  const canvas = document.createElement('canvas');
  canvas.width = state.size;
  canvas.height = state.size;
  canvas.dataset['panel'] = String(i);
  canvas.setAttribute('aria-label', `texture, ${solverOf(app, i)} at dt ${dtOf(app, i)}`);
  ui.boxes[i]?.replaceChildren(canvas);
  attachBrush(app, canvas);
  const panel: Panel = { engine, canvas, diverged: undefined };
  engine.on('diverged', (e) => {
    panel.diverged = { step: e.step, reason: e.reason };
    showPanels(app);
    if (state.autoReset) {
      app.autoResets++;
      document.body.dataset['autoResets'] = String(app.autoResets);
      void enqueue(app, () => resetAll(app));
    }
  });
  engine.on('devicelost', (e) => reportError(app, new Error(`GPU device lost (${e.reason}): ${e.message}`)));
  engine.on('gpuerror', (e) => reportError(app, new Error(`GPU error: ${e.message}`)));
  return panel;
}

/** (Re)creates the engines: model, backend, grid size or comparison changed. */
export async function rebuild(app: DemoApp): Promise<void> {
  const entry = current(app);
  if (!entry) return;
  // The old engines go once the new ones exist, so WebGPU engines hand the shared device
  // on instead of letting it be destroyed and probed again.
  const old = app.panels;
  app.panels = [];
  try {
    await buildPanels(app, entry);
  } finally {
    destroyPanels(old);
  }
}

async function buildPanels(app: DemoApp, entry: ManifestEntry): Promise<void> {
  const { state, ui } = app;
  if (!app.loaded || app.loadedUrl !== entry.url) {
    setStatus(app, `Loading ${entry.name}…`);
    app.loaded = await loadModel(entry.url);
    app.loadedUrl = entry.url;
  }
  const loaded = app.loaded;
  const choice = await chooseBackend(state.backend);
  app.choice = choice;
  ui.engineInfo.textContent = `engine: ${choice.reason}`;
  ui.engineInfo.dataset['backend'] = choice.backend;
  document.body.dataset['backend'] = choice.backend;
  fill(ui.view, [['-1', 'RGB'], ...Array.from({ length: loaded.model.channels }, (_, c) => [String(c), `channel ${c}`] as const)]);
  if (state.view >= loaded.model.channels) state.view = -1;
  const count = state.compare ? 2 : 1;
  for (let i = 0; i < count; i++) app.panels.push(await createPanel(app, i));
  applyZoom(app);
  render(app);
  syncControls(app);
  if (!app.lastError)
    setStatus(app, choice.backend === 'cpu' ? `Running on the CPU: ${choice.reason}` : `Running on WebGPU: ${choice.reason}`, choice.backend === 'cpu' ? 'cpu' : 'info');
}

export async function resetAll(app: DemoApp): Promise<void> {
  for (const p of app.panels) {
    await p.engine.reset(app.state.seed);
    p.diverged = undefined;
  }
  render(app);
  showPanels(app);
}

export async function stepAll(app: DemoApp, n: number): Promise<void> {
  await Promise.all(app.panels.map((p) => p.engine.step(n)));
  app.stats.steps += n;
}
