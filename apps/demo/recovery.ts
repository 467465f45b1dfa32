import type { DeviceLostEvent, RecoveryPlan } from '../../src/index.js';
import { type Recovered, recreateEngine } from '../../src/index.js';
import { type DemoApp, type Panel, panelSteps, setStatus } from './app.js';
import { engineOptions } from './panel.js';

// After a GPU device loss: the page says so once, stops stepping the lost panels, and a
// queued recovery (panels.ts) gives each lost panel a new engine (a fresh WebGPU device, or
// the CPU engine when none can be had: src/host/recover.ts) with the same settings and its last
// checkpoint, a state read back every few seconds while it changes.

/** How often a WebGPU panel's state is read back while it changes (a read stalls the GPU's queue briefly). */
export const CHECKPOINT_MS = 3000;

/**
 * Marks the panel lost; returns true when a recovery must be queued (none is waiting). The
 * page is told once per recovery, however many panels the device took with it.
 */
export function noteLoss(app: DemoApp, panel: Panel, e: DeviceLostEvent): boolean {
  panel.lost = true;
  if (app.recovery.queued) return false;
  app.recovery.queued = true;
  const message = `The GPU device was lost (${e.reason}${e.message ? `: ${e.message}` : ''}); recovering…`;
  setStatus(app, message, 'error');
  document.body.dataset['recovery'] = 'lost';
  // A warning, not an error: the page recovers by itself.
  console.warn(`noise-nca demo: ${message}`);
  return true;
}

/** A new engine for lost panel i: WebGPU on a fresh device while the plan allows, else the CPU engine. */
export function recreatePanelEngine(app: DemoApp, i: number, plan: RecoveryPlan): Promise<Recovered> {
  if (!app.loaded) throw new Error('no model loaded');
  return recreateEngine(app.loaded, engineOptions(app, i), plan);
}

/** Puts a lost panel's checkpoint into its successor (else the successor starts from the seed, as built). */
export async function restoreCheckpoint(lost: Panel, next: Panel): Promise<void> {
  const c = lost.checkpoint;
  if (!c || c.state.length !== next.engine.channels * next.engine.width * next.engine.height) return;
  await next.engine.writeState(c.state);
  next.stepBase = c.steps;
  next.checkpoint = c;
  next.diverged = lost.diverged;
}

/** The page after a recovery: engine line, status, and the data attributes the tests read. */
export function announceRecovered(app: DemoApp, results: readonly Recovered[]): void {
  const first = results[0];
  if (!first) return;
  app.recovery.count++;
  const backend = first.fellBack ? 'cpu' : 'webgpu';
  app.choice = { backend, reason: first.reason };
  app.ui.engineInfo.textContent = `engine: ${first.reason}`;
  app.ui.engineInfo.dataset['backend'] = backend;
  document.body.dataset['backend'] = backend;
  document.body.dataset['recovery'] = first.fellBack ? 'cpu' : 'recovered';
  document.body.dataset['recoveries'] = String(app.recovery.count);
  const restored = app.panels.some((p) => p.checkpoint !== undefined) ? ` from the state at step ${panelSteps(app.panels[0])}` : ' from the seed';
  setStatus(app, `Recovered from a GPU device loss${restored}: ${first.reason}`, first.fellBack ? 'cpu' : 'info');
}

/** True when a checkpoint is due: a WebGPU panel changed since its last one, CHECKPOINT_MS ago or more. */
export function checkpointDue(app: DemoApp, now: number): boolean {
  if (now - app.recovery.lastCheckpoint < CHECKPOINT_MS) return false;
  return app.panels.some((p) => p.engine.backend === 'webgpu' && !p.lost && changed(app, p));
}

function changed(app: DemoApp, p: Panel): boolean {
  return !p.checkpoint || p.checkpoint.steps !== panelSteps(p) || p.checkpoint.edits !== app.eraseCount;
}

/** Reads back every WebGPU panel that changed (run from the demo's work queue). */
export async function takeCheckpoints(app: DemoApp, now: number): Promise<void> {
  app.recovery.lastCheckpoint = now;
  for (const p of app.panels) {
    if (p.engine.backend !== 'webgpu' || p.lost || !changed(app, p)) continue;
    const steps = panelSteps(p);
    const edits = app.eraseCount;
    p.checkpoint = { state: await p.engine.readState(), steps, edits };
  }
}
