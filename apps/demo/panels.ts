import type { PlayerReadyEvent } from '../../src/index.js';
import { CpuEngine, loadModel, Player } from '../../src/index.js';
import type { ManifestEntry } from '../site/manifest.js';
import { modelTitle } from '../site/model-groups.js';
import { current, type DemoApp, fill, reportError, setStatus, syncPlayer } from './app.js';
import { fillPartners, loadPartner } from './blend.js';
import { drawCells } from './cells.js';
import { engineOptions, mountCanvas } from './panel.js';
import { recordFrame } from './recorder.js';
import { applyZoom, render, showDrawn, showPanels, syncControls } from './view.js';

// The engines behind the panels: one Player (src/host/player.ts) for the current model,
// backend, grid and comparison, which steps them together, restarts them after a
// divergence when auto-reset is on, and recovers them after a GPU device loss (a fresh
// device or the CPU engine; the state last read back, else the seed). This file is the
// page's side of it: status line, engine line, readouts and the data attributes the tests read.

/** (Re)creates the engines: model, backend, grid size or comparison changed. */
export async function rebuild(app: DemoApp): Promise<void> {
  const entry = current(app);
  if (!entry) return;
  // The old engines go once the new ones exist, so WebGPU engines hand the shared device
  // on instead of letting it be destroyed and probed again.
  const old = app.player;
  app.player = undefined;
  try {
    await buildPlayer(app, entry);
  } finally {
    old?.destroy();
  }
}

async function buildPlayer(app: DemoApp, entry: ManifestEntry): Promise<void> {
  const { state, ui } = app;
  if (!app.loaded || app.loadedUrl !== entry.url) {
    setStatus(app, `Loading ${entry.name}…`);
    showLoading(app, `Loading ${modelTitle(entry)}…`);
    try {
      // A user's model was validated when it was added (apps/demo/user-models.ts).
      app.loaded = app.userModels.loaded.get(entry.url) ?? (await loadModel(entry.url));
    } finally {
      showLoading(app, undefined);
    }
    app.loadedUrl = entry.url;
  }
  const loaded = app.loaded;
  // A painted map is of the old grid's size; the partner is checked against the model shown now.
  if (app.blend.painted?.length !== state.size * state.size) app.blend.painted = undefined;
  await loadPartner(app);
  fillPartners(app);
  fill(ui.view, [['-1', 'RGB'], ...Array.from({ length: loaded.model.channels }, (_, c) => [String(c), `channel ${c}`] as const)]);
  if (state.view >= loaded.model.channels) state.view = -1;
  const player = new Player(loaded, {
    engineOptions: (i) => engineOptions(app, i),
    lanes: state.compare ? 2 : 1,
    backend: state.backend,
    losses: app.recovery.budget,
    mount: (i, engine) => mountCanvas(app, i, engine),
  });
  player.on('ready', (e) => ready(app, player, e));
  player.on('diverged', () => {
    showPanels(app);
    if (player.divergence !== 'reset') return;
    app.autoResets++;
    document.body.dataset['autoResets'] = String(app.autoResets);
  });
  player.on('devicelost', (e) => {
    const message = `The GPU device was lost (${e.reason}${e.message ? `: ${e.message}` : ''}); recovering…`;
    setStatus(app, message, 'error');
    document.body.dataset['recovery'] = 'lost';
    // A warning, not an error: the page recovers by itself.
    console.warn(`noise-nca demo: ${message}`);
  });
  player.on('frame', (e) => countFrame(app, e.steps));
  player.on('render', () => {
    showDrawn(app);
    drawCells(app);
    recordFrame(app);
  });
  player.on('done', () => {
    state.playing = false;
    syncControls(app);
  });
  player.on('error', (e) => {
    if (document.body.dataset['recovery'] === 'lost') document.body.dataset['recovery'] = 'failed';
    reportError(app, e.error);
  });
  player.on('gpuerror', (e) => reportError(app, new Error(`GPU error: ${e.message}`)));
  app.player = player;
  syncPlayer(app);
  await player.start();
}

/** The page once the engines run: after a build, or after a recovery from a device loss. */
function ready(app: DemoApp, player: Player<HTMLCanvasElement>, e: PlayerReadyEvent): void {
  const { ui } = app;
  app.choice = { backend: e.backend, reason: e.reason };
  // The why is there on demand (a <details>): the summary says only which engine runs.
  ui.engineInfo.textContent = `engine: ${e.reason}`;
  ui.engineInfo.dataset['backend'] = e.backend;
  document.body.dataset['backend'] = e.backend;
  // The CPU engine's wasm threads, and why (one where the page is not cross-origin isolated).
  const first = player.lanes[0]?.engine;
  if (first instanceof CpuEngine) {
    ui.engineInfo.textContent = `engine: ${e.reason}; ${first.threads.reason}`;
    ui.engineInfo.dataset['threads'] = String(first.threads.count);
    ui.engineSummary.textContent = `CPU engine (wasm) · ${first.threads.count === 1 ? 'one thread' : `${first.threads.count} threads`}`;
  } else {
    delete ui.engineInfo.dataset['threads'];
    ui.engineSummary.textContent = 'WebGPU engine';
  }
  applyZoom(app);
  render(app);
  syncControls(app);
  if (e.recovered) {
    app.recovery.count++;
    document.body.dataset['recovery'] = e.backend === 'cpu' ? 'cpu' : 'recovered';
    document.body.dataset['recoveries'] = String(app.recovery.count);
    const from = e.restoredStep === undefined ? ' from the seed' : ` from the state at step ${e.restoredStep}`;
    setStatus(app, `Recovered from a GPU device loss${from}: ${e.reason}`, e.backend === 'cpu' ? 'cpu' : 'info');
  } else if (!app.lastError) setStatus(app, runningLine(e), e.backend === 'cpu' ? 'cpu' : 'info');
}

/**
 * The status line's short form of the engine choice: its cause's first clause ("the WebGPU
 * adapter (google / swiftshader) is a software fallback"); the whole reason is under "engine".
 */
function runningLine(e: PlayerReadyEvent): string {
  if (e.backend === 'webgpu') return `Running on the ${e.reason}`;
  const colon = e.reason.indexOf(': ');
  const cause = colon < 0 ? '' : (e.reason.slice(colon + 2).split(/[,;] /)[0] ?? '');
  return cause ? `Running on the CPU engine: ${cause}` : 'Running on the CPU engine';
}

/** The panels' loading line while a model's files arrive (undefined: none); the status line announces the load to a screen reader, this only shows it. */
function showLoading(app: DemoApp, text: string | undefined): void {
  app.ui.loading.hidden = text === undefined;
  app.ui.loadingText.textContent = text ?? '';
  if (text === undefined) delete document.body.dataset['loading'];
  else document.body.dataset['loading'] = '1';
}

/** The frames and steps per second readouts, over the last second. */
function countFrame(app: DemoApp, steps: number): void {
  const { stats, ui } = app;
  stats.frames++;
  stats.steps += steps;
  const now = performance.now();
  if (now - stats.since < 1000) return;
  const s = (now - stats.since) / 1000;
  ui.fps.value = (stats.frames / s).toFixed(1);
  ui.sps.value = (stats.steps / s).toFixed(1);
  // What a speed set in time units per second gets: the left panel's steps times its step size.
  const engine = app.panels[0]?.engine;
  const step = engine?.adaptive ? engine.adaptive.dtMedian : typeof engine?.dt === 'number' ? engine.dt : Number.NaN;
  ui.speedValue.value = app.state.speed > 0 && Number.isFinite(step) ? `${((stats.steps / s) * step).toPrecision(3)} time units/s here` : '';
  stats.frames = 0;
  stats.steps = 0;
  stats.since = now;
}
