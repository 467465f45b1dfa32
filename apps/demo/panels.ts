import type { DeviceLostEvent, Recovered } from '../../src/index.js';
import { CpuEngine, chooseBackend, createEngine, forgetFailedProbe, loadModel } from '../../src/index.js';
import { current, type DemoApp, enqueue, fill, type Panel, setStatus } from './app.js';
import type { ManifestEntry } from './manifest.js';
import { destroyPanels, engineOptions, mountPanel, type PanelHandlers } from './panel.js';
import { announceRecovered, noteLoss, recreatePanelEngine, restoreCheckpoint } from './recovery.js';
import { applyZoom, render, showPanels, syncControls } from './view.js';

// The engines behind the panels: built for the current model, backend, grid and comparison,
// stepped and reset together, and rebuilt after a GPU device loss.

function handlers(app: DemoApp): PanelHandlers {
  return {
    diverged: () => {
      if (!app.state.autoReset) return;
      app.autoResets++;
      document.body.dataset['autoResets'] = String(app.autoResets);
      void enqueue(app, () => resetAll(app));
    },
    devicelost: (panel: Panel, e: DeviceLostEvent) => {
      if (noteLoss(app, panel, e)) void enqueue(app, () => recoverLost(app));
    },
  };
}

async function createPanel(app: DemoApp, i: number): Promise<Panel> {
  const { loaded, choice } = app;
  if (!loaded || !choice) throw new Error('no model loaded');
  // A WebGPU engine runs on the page's shared device and gives it back on destroy().
  const engine = await createEngine(loaded, { backend: choice.backend, ...engineOptions(app, i) });
  return mountPanel(app, i, engine, handlers(app));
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
    // A user's model was validated when it was added (apps/demo/user-models.ts).
    app.loaded = app.userModels.loaded.get(entry.url) ?? (await loadModel(entry.url));
    app.loadedUrl = entry.url;
  }
  const loaded = app.loaded;
  // Every rebuild asks WebGPU again: a device that could not be had (after a loss) may be back.
  const gpu = navigator.gpu as GPU | undefined;
  if (state.backend !== 'cpu' && gpu) forgetFailedProbe(gpu);
  const choice = await chooseBackend(state.backend);
  app.choice = choice;
  ui.engineInfo.textContent = `engine: ${choice.reason}`;
  ui.engineInfo.dataset['backend'] = choice.backend;
  document.body.dataset['backend'] = choice.backend;
  fill(ui.view, [['-1', 'RGB'], ...Array.from({ length: loaded.model.channels }, (_, c) => [String(c), `channel ${c}`] as const)]);
  if (state.view >= loaded.model.channels) state.view = -1;
  const count = state.compare ? 2 : 1;
  for (let i = 0; i < count; i++) app.panels.push(await createPanel(app, i));
  // The CPU engine's wasm threads, and why (one where the page is not cross-origin isolated).
  const first = app.panels[0]?.engine;
  if (first instanceof CpuEngine) {
    ui.engineInfo.textContent = `engine: ${choice.reason}; ${first.threads.reason}`;
    ui.engineInfo.dataset['threads'] = String(first.threads.count);
  } else delete ui.engineInfo.dataset['threads'];
  applyZoom(app);
  render(app);
  syncControls(app);
  if (!app.lastError)
    setStatus(app, choice.backend === 'cpu' ? `Running on the CPU: ${choice.reason}` : `Running on WebGPU: ${choice.reason}`, choice.backend === 'cpu' ? 'cpu' : 'info');
}

/**
 * Gives every lost panel a new engine (apps/demo/recovery.ts): the same settings, its last
 * checkpoint, on a fresh WebGPU device or the CPU engine; the frame loop resumes once no
 * panel is lost. The panels of one page stay on one backend.
 */
async function recoverLost(app: DemoApp): Promise<void> {
  // From here on a new loss queues another recovery.
  app.recovery.queued = false;
  let plan = app.recovery.budget.record(performance.now());
  const results: Recovered[] = [];
  try {
    for (const [i, old] of app.panels.entries()) {
      if (!old.lost) continue;
      const r = await recreatePanelEngine(app, i, plan);
      if (r.fellBack) plan = { ...plan, gpuAttempts: 0 };
      const next = mountPanel(app, i, r.engine, handlers(app));
      app.panels[i] = next;
      destroyPanels([old]);
      await restoreCheckpoint(old, next);
      results.push(r);
    }
  } catch (e) {
    document.body.dataset['recovery'] = 'failed';
    throw e;
  }
  announceRecovered(app, results);
  applyZoom(app);
  render(app);
  showPanels(app);
}

export async function resetAll(app: DemoApp): Promise<void> {
  for (const p of app.panels) {
    await p.engine.reset(app.state.seed);
    p.diverged = undefined;
    p.stepBase = 0;
    p.checkpoint = undefined;
  }
  render(app);
  showPanels(app);
}

export async function stepAll(app: DemoApp, n: number): Promise<void> {
  await Promise.all(app.panels.map((p) => p.engine.step(n)));
  app.stats.steps += n;
}
