import type { BackendChoice, LoadedModel, Player, PlayerLane, RenderView, ScalarOrMap } from '../../src/index.js';
import { DeviceLostError, defaultSolver, type EngineSolver, isPairName, LossBudget, perceptionAngles } from '../../src/index.js';
import type { ManifestEntry } from '../site/manifest.js';
import type { HexView } from './hex-view.js';
import type { Picker } from './picker.js';
import { createRecorderState, type RecorderState } from './recording-state.js';
import type { Ui } from './ui.js';
import { type DemoState, serializeState } from './url-state.js';

// The demo's whole state in one object, handed to every module (panels, controls, brush,
// snapshot, keyboard, picker, loop, test hook): no module keeps state of its own.

/** A panel is a lane of the page's Player (src/host/player.ts): its engine, canvas, steps, divergence and last read-back state. */
export type Panel = PlayerLane<HTMLCanvasElement>;

/** Recovery after a GPU device loss, across the page's rebuilds. */
export interface RecoveryState {
  /** How many losses may still get WebGPU back (src/host/recovery-policy.ts). */
  readonly budget: LossBudget;
  /** Recoveries finished, for the page and the tests. */
  count: number;
}

/** The blend partner (blend.ts), loaded: fetched once per choice (a user's model was validated when added). */
export interface BlendPartner {
  readonly url: string;
  readonly loaded: LoadedModel;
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
  /** The engines behind the panels, their frame loop and recovery; rebuilt for a new model, backend, grid or comparison (panels.ts). */
  player: Player<HTMLCanvasElement> | undefined;
  /** The player's lanes: one panel, or two side by side. */
  readonly panels: readonly Panel[];
  /** The demo's work queue: rebuilds, and (through the player's queue) steps, resets, brush strokes, in call order. */
  chain: Promise<void>;
  pending: number;
  eraseCount: number;
  autoResets: number;
  lastError: string | undefined;
  readonly recovery: RecoveryState;
  readonly stats: { frames: number; steps: number; since: number };
  /** The WebM recording (apps/demo/recorder.ts). */
  readonly recorder: RecorderState;
  /** Each panel's hexagonal picture while cells=hex (cells.ts). */
  readonly hexViews: (HexView | undefined)[];
  /** The second model blended into the field (blend.ts): the partner loaded for state.blend, the painted cells (1) of the blend brush, and a notice of a partner dropped. */
  readonly blend: { partner: BlendPartner | undefined; painted: Float32Array | undefined; notice: string | undefined };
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
    player: undefined,
    get panels(): readonly Panel[] {
      return this.player?.lanes ?? [];
    },
    chain: Promise.resolve(),
    pending: 0,
    eraseCount: 0,
    autoResets: 0,
    lastError: undefined,
    recovery: { budget: new LossBudget(), count: 0 },
    stats: { frames: 0, steps: 0, since: performance.now() },
    recorder: createRecorderState(),
    hexViews: [],
    blend: { partner: undefined, painted: undefined, notice: undefined },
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
 * Serialises the page's work in call order: a rebuild on its own, anything else through the
 * player's queue, after the frame it may be stepping. A device loss is reported once, by
 * the player's devicelost event; work that was queued on the lost engine fails with
 * DeviceLostError and is dropped without a report.
 */
export function enqueue(app: DemoApp, fn: () => Promise<void> | void): Promise<void> {
  const guarded = async (): Promise<void> => {
    try {
      await fn();
    } catch (e) {
      if (!(e instanceof DeviceLostError)) reportError(app, e);
    }
  };
  return chain(app, () => {
    const player = livePlayer(app);
    return player ? player.run(guarded) : guarded();
  });
}

/**
 * Runs a Player operation (a step, a reset) on the player current once the page's queued
 * work (a rebuild) is done. Not for use inside enqueue'd work: the player's queue would
 * wait for itself.
 */
export function withPlayer(app: DemoApp, op: (player: Player<HTMLCanvasElement>) => Promise<void>): Promise<void> {
  return chain(app, async () => {
    const player = livePlayer(app);
    if (!player) return;
    try {
      await op(player);
    } catch (e) {
      reportError(app, e);
    }
  });
}

/** Appends `work` to the page's queue, counted in app.pending while it waits or runs. */
function chain(app: DemoApp, work: () => Promise<void>): Promise<void> {
  app.pending++;
  app.chain = app.chain.then(work).finally(() => {
    app.pending--;
  });
  return app.chain;
}

function livePlayer(app: DemoApp): Player<HTMLCanvasElement> | undefined {
  return app.player && !app.player.destroyed ? app.player : undefined;
}

/** The panel's steps since its seed, across a recovery that restored a read-back state. */
export function panelSteps(p: Panel | undefined): number {
  return p?.steps ?? 0;
}

/** The player follows the page's frame settings: playing, steps per frame, stop step, divergence policy, view. */
export function syncPlayer(app: DemoApp): void {
  const { player, state } = app;
  if (!player) return;
  player.stepsPerFrame = state.spf;
  player.timeRate = state.speed > 0 ? state.speed : undefined;
  player.maxSteps = state.stop > 0 ? state.stop : undefined;
  player.divergence = state.autoReset ? 'reset' : 'stop';
  player.view = view(app);
  if (state.playing) player.play();
  else player.pause();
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
