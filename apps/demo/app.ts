import type { AnyEngine, BackendChoice, LoadedModel, RenderView, ScalarOrMap } from '../../src/index.js';
import { DeviceLostError, defaultSolver, type EngineSolver, isPairName, LossBudget, perceptionAngles } from '../../src/index.js';
import type { ManifestEntry } from './manifest.js';
import type { Picker } from './picker.js';
import { createRecorderState, type RecorderState } from './recording-state.js';
import type { Ui } from './ui.js';
import { type DemoState, serializeState } from './url-state.js';

// The demo's whole state in one object, handed to every module (panels, controls, brush,
// snapshot, keyboard, picker, loop, test hook): no module keeps state of its own.

/** A state read back from a panel's engine: what a recovery after a device loss restores. */
export interface Checkpoint {
  readonly state: Float32Array;
  /** The panel's step count when it was read. */
  readonly steps: number;
  /** app.eraseCount when it was read (brush strokes change the state without a step). */
  readonly edits: number;
}

export interface Panel {
  readonly engine: AnyEngine;
  readonly canvas: HTMLCanvasElement;
  diverged: { step: number; reason: string } | undefined;
  /** Steps the panel had taken before this engine took over (a restored checkpoint's). */
  stepBase: number;
  /** The engine's device was lost; the panel waits for its recovery and is not stepped. */
  lost: boolean;
  /** The last state read back (WebGPU panels, every few seconds while it changes). */
  checkpoint: Checkpoint | undefined;
}

/** Recovery after a GPU device loss (apps/demo/recovery.ts). */
export interface RecoveryState {
  /** How many losses may still get WebGPU back (src/host/recovery-policy.ts). */
  readonly budget: LossBudget;
  /** A recovery is queued and has not started: further losses join it. */
  queued: boolean;
  /** Recoveries finished, for the page and the tests. */
  count: number;
  /** performance.now() of the last checkpoint. */
  lastCheckpoint: number;
}

export interface DemoApp {
  readonly ui: Ui;
  /** Everything the URL holds (apps/demo/url-state.ts). */
  readonly state: DemoState;
  models: ManifestEntry[];
  picker: Picker | undefined;
  loaded: LoadedModel | undefined;
  loadedUrl: string;
  choice: BackendChoice | undefined;
  panels: Panel[];
  /** The demo's one work queue: steps, resets, brush strokes, rebuilds, in call order. */
  chain: Promise<void>;
  pending: number;
  eraseCount: number;
  autoResets: number;
  lastError: string | undefined;
  readonly recovery: RecoveryState;
  readonly stats: { frames: number; steps: number; since: number };
  /** The WebM recording (apps/demo/recorder.ts). */
  readonly recorder: RecorderState;
  /** Models the user added (apps/demo/user-models.ts): validated once, by their entry's url, kept until the page is reloaded. */
  readonly userModels: { readonly loaded: Map<string, LoadedModel>; next: number };
}

export function createApp(ui: Ui, state: DemoState): DemoApp {
  return {
    ui,
    state,
    models: [],
    picker: undefined,
    loaded: undefined,
    loadedUrl: '',
    choice: undefined,
    panels: [],
    chain: Promise.resolve(),
    pending: 0,
    eraseCount: 0,
    autoResets: 0,
    lastError: undefined,
    recovery: { budget: new LossBudget(), queued: false, count: 0, lastCheckpoint: performance.now() },
    stats: { frames: 0, steps: 0, since: performance.now() },
    recorder: createRecorderState(),
    userModels: { loaded: new Map(), next: 1 },
  };
}

export function setStatus(app: DemoApp, text: string, kind: 'info' | 'error' | 'cpu' = 'info'): void {
  app.ui.status.textContent = text;
  app.ui.status.dataset['kind'] = kind;
}

export function reportError(app: DemoApp, e: unknown): void {
  const message = e instanceof Error ? `${e.name}: ${e.message}` : String(e);
  app.lastError = message;
  setStatus(app, message, 'error');
  console.error(e);
}

/**
 * Serialises every engine operation (steps, resets, rebuilds) in call order. A device
 * loss is reported once, by its devicelost event (apps/demo/recovery.ts); the work that was
 * queued on the lost engine fails with DeviceLostError and is dropped without a report.
 */
export function enqueue(app: DemoApp, fn: () => Promise<void> | void): Promise<void> {
  app.pending++;
  app.chain = app.chain
    .then(fn)
    .catch((e: unknown) => {
      if (!(e instanceof DeviceLostError)) reportError(app, e);
    })
    .finally(() => {
      app.pending--;
    });
  return app.chain;
}

/** The panel's steps since its seed, across a recovery that restored a checkpoint. */
export function panelSteps(p: Panel | undefined): number {
  return p ? p.stepBase + p.engine.steps : 0;
}

export function current(app: DemoApp): ManifestEntry | undefined {
  return app.models.find((m) => m.id === app.state.model);
}

export function solverOf(app: DemoApp, i: number): EngineSolver {
  return i === 0 ? (app.state.solver ?? (app.loaded ? defaultSolver(app.loaded.model) : 'euler')) : app.state.solver2;
}

export function dtOf(app: DemoApp, i: number): number {
  return i === 0 ? app.state.dt : app.state.dt2;
}

/**
 * The perception angle of a width x height panel for the page's rotation and alignment
 * (src/engine/alignment.ts): one number for 'cartesian', else a map, since polar and bipolar fields
 * depend on the grid. Both panels take it; a panel's engine is built and set with it.
 */
export function angleOf(app: DemoApp, width: number, height: number): ScalarOrMap {
  return perceptionAngles(app.state.alignment, app.state.rotation, width, height);
}

/** "polar-rot45" for file names: the perception when it is not the plain one, else nothing. */
export function perceptionTag(app: DemoApp): string[] {
  const { alignment, rotation } = app.state;
  return [...(alignment === 'cartesian' ? [] : [alignment]), ...(rotation === 0 ? [] : [`rot${rotation}`])];
}

export function view(app: DemoApp): RenderView {
  return app.state.view < 0 ? { kind: 'rgb' } : { kind: 'channel', channel: app.state.view };
}

export function updateUrl(app: DemoApp): void {
  history.replaceState(null, '', `${location.pathname}${serializeState(app.state)}`);
}

export function fill(select: HTMLSelectElement, options: readonly (readonly [string, string])[]): void {
  select.replaceChildren(...options.map(([value, label]) => new Option(label, value)));
}

export function solverLabel(s: EngineSolver): string {
  if (s === 'bs3') return 'bs3 (adaptive, Bogacki-Shampine 3(2))';
  if (s === 'dopri5') return 'dopri5 (adaptive, Dormand-Prince 5(4))';
  return s === 'heun' ? 'heun (improved Euler)' : s;
}

/** Whether panel i runs an adaptive solver (its step size chosen by the controller, not the dt slider). */
export function adaptiveOf(app: DemoApp, i: number): boolean {
  return isPairName(solverOf(app, i));
}

/** Panel i's step setting for file names: its dt, or for an adaptive solver the tolerance that chose its steps. */
export function stepTag(app: DemoApp, i: number): string {
  return adaptiveOf(app, i) ? `rtol${app.state.rtol}` : `dt${dtOf(app, i)}`;
}
