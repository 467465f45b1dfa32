import type { DivergedEvent, EngineOptions, PlayerReadyEvent, ScalarOrMap, SolverName } from '../../src/index.js';
import { CpuEngine, defaultSolver, type LoadedModel, LossBudget, loadModel, type NcaEngine, Player, perceptionAngles, SharedFrames, turnTaking } from '../../src/index.js';
import { type AttributeProblem, DEFAULT_RTOL, parseAttributes, WIDGET_ATTRIBUTES, type WidgetConfig } from './attributes.js';
import { ReportedProblems } from './reported.js';
import { widgetSheet } from './style.js';

// <noise-nca src=".../model.json" solver="rk4" dt="0.5" seed="7" size="128">
//
// Grows the model's texture from noise. Attributes are validated (one console error and one
// nca-error event per bad attribute, and a visible error state); the engine is freed when
// the element leaves the document; it steps only while on screen; every instance on a page
// shares one GPUDevice. The element is UI around a Player (src/host/player.ts): the frame
// loop, divergence and the recovery after a device loss (a fresh device, else the CPU
// engine; the state last read back, else the seed) are the Player's, as in the demo.
// Nothing it does rejects or throws into the host page: every failure ends as the error
// state and an nca-error event.

export type WidgetState = 'idle' | 'loading' | 'running' | 'paused' | 'diverged' | 'recovering' | 'error' | 'destroyed';

/** detail of nca-error: the message shown; the bad attribute, or the typed error of a failed load or run. */
export interface WidgetErrorDetail {
  readonly message: string;
  readonly attribute?: string;
  readonly error?: unknown;
}

const messageOf = (e: unknown): string => (e instanceof Error ? e.message : String(e));

/** The page's elements on the CPU engine take turns at the animation frames (src/host/shared-frames.ts); WebGPU ones step every frame. */
const cpuFrames = new SharedFrames();

/** The perception angle of the element's grid (radians: a number for cartesian, else a size x size map). */
const angleOf = (config: WidgetConfig): ScalarOrMap => perceptionAngles(config.alignment, config.rotation, config.size, config.size);

/**
 * What the engine is built and set with: a removed solver or dt goes back to what the widget
 * starts with when it is absent; `partner` is blend-src's model, loaded with the element's.
 */
function engineOptions(config: WidgetConfig, trained: SolverName, partner: LoadedModel | undefined): EngineOptions {
  return {
    ...(partner ? { blend: { model: partner, amount: config.blendAmount } } : {}),
    width: config.size,
    height: config.size,
    seed: config.seed,
    solver: config.solver ?? trained,
    dt: config.dt ?? 1,
    angle: angleOf(config),
    tolerance: { rtol: config.rtol ?? DEFAULT_RTOL },
  };
}

function divergedMessage(e: DivergedEvent, engine: NcaEngine): string {
  const why = e.reason === 'nonfinite' ? 'a value became NaN or infinite' : e.reason === 'stepsize' ? 'the step size fell below its minimum' : 'a value left the divergence bound';
  const at = engine.adaptive ? `rtol ${engine.tolerance.rtol}` : `dt ${engine.dt}`;
  return `diverged at step ${e.step} (${why}): ${engine.solver} at ${at} is unstable for this model. Click to restart.`;
}

export class NoiseNcaElement extends HTMLElement {
  static readonly observedAttributes = [...WIDGET_ATTRIBUTES];

  private readonly root: ShadowRoot;
  private readonly msg: HTMLDivElement;
  private canvas: HTMLCanvasElement | undefined;
  private player: Player | undefined;
  private config: WidgetConfig | undefined;
  private visible = false;
  private rebuildQueued = false;
  private observer: IntersectionObserver | undefined;
  private readonly reported = new ReportedProblems();
  /** Device losses of this element, across its rebuilds (src/host/recovery-policy.ts). */
  private readonly losses = new LossBudget();
  /** Why the engine runs where it does (e.g. "CPU engine ...: no WebGPU"). */
  backendReason = '';

  constructor() {
    super();
    this.root = this.attachShadow({ mode: 'open' });
    this.root.adoptedStyleSheets = [widgetSheet()];
    this.msg = document.createElement('div');
    this.msg.className = 'msg';
    this.msg.part.add('message');
    this.root.append(this.msg);
    this.msg.addEventListener('click', () => this.clicked());
  }

  /** The running engine (for tests and hosts that want readState); undefined while loading. */
  get engine(): NcaEngine | undefined {
    return this.player?.lanes[0]?.engine;
  }

  /** Steps since the seed (across a recovery that restored the state). */
  get steps(): number {
    return this.player?.lanes[0]?.steps ?? 0;
  }

  get state(): WidgetState {
    return (this.getAttribute('state') as WidgetState | null) ?? 'idle';
  }

  /** The validation or load error shown, if any. */
  get error(): string | undefined {
    return this.state === 'error' ? (this.msg.textContent ?? '') : undefined;
  }

  connectedCallback(): void {
    this.observer = new IntersectionObserver((entries) => {
      for (const e of entries) this.visible = e.isIntersecting;
      this.player?.setVisible(this.visible);
    });
    this.observer.observe(this);
    this.scheduleRebuild();
  }

  disconnectedCallback(): void {
    this.observer?.disconnect();
    this.observer = undefined;
    this.teardown();
    this.setState('destroyed', '');
  }

  attributeChangedCallback(_name: string, old: string | null, value: string | null): void {
    if (!this.isConnected || old === value) return;
    const parsed = parseAttributes((n) => this.getAttribute(n));
    const player = this.player;
    const prev = this.config;
    const live = player !== undefined && (player.state === 'running' || player.state === 'recovering');
    const rebuilds = (c: WidgetConfig, p: WidgetConfig): boolean => c.src !== p.src || c.size !== p.size || c.backend !== p.backend || c.blendSrc !== p.blendSrc;
    if (!parsed.ok || !live || !prev || rebuilds(parsed.config, prev)) {
      this.scheduleRebuild();
      return;
    }
    // Cheap changes keep the engine: the Player gives it what changed (a recovering Player, the new engine).
    const wasDiverged = this.state === 'diverged';
    this.config = parsed.config;
    this.applyFrameSettings(player, parsed.config);
    player.configure();
    // A diverged state is garbage under any setting: a change restarts it from the seed.
    if (wasDiverged) void player.reset();
    if (player.state === 'running') this.setState(parsed.config.paused ? 'paused' : 'running', '');
  }

  /** A click restarts a diverged run, and tries again after an error (a network error, a lost GPU). */
  private clicked(): void {
    if (this.state === 'diverged') this.restart();
    else if (this.state === 'error') this.scheduleRebuild();
  }

  private setState(state: WidgetState, message: string): void {
    this.setAttribute('state', state);
    this.msg.textContent = message;
  }

  private emitError(detail: WidgetErrorDetail): void {
    console.error(`<noise-nca>: ${detail.message}`);
    this.dispatchEvent(new CustomEvent<WidgetErrorDetail>('nca-error', { detail }));
  }

  private fail(message: string, error?: unknown): void {
    this.setState('error', message);
    this.emitError(error === undefined ? { message } : { message, error });
  }

  /** Shows every problem; reports (console, nca-error) only those not reported before. */
  private invalid(problems: readonly AttributeProblem[]): void {
    this.setState('error', `invalid attributes: ${problems.map((p) => p.message).join('; ')}`);
    for (const p of this.reported.fresh(problems)) this.emitError({ message: p.message, attribute: p.attribute });
  }

  private teardown(): void {
    this.player?.destroy();
    this.player = undefined;
    this.canvas?.remove();
    this.canvas = undefined;
  }

  /**
   * Rebuilds once after a burst of changes: in static HTML the element sees one
   * attributeChangedCallback per attribute, then connectedCallback, and builds once.
   */
  private scheduleRebuild(): void {
    if (this.rebuildQueued) return;
    this.rebuildQueued = true;
    queueMicrotask(() => {
      this.rebuildQueued = false;
      if (this.isConnected) this.rebuild();
    });
  }

  private rebuild(): void {
    this.teardown();
    const parsed = parseAttributes((n) => this.getAttribute(n));
    if (!parsed.ok) {
      this.config = undefined;
      this.invalid(parsed.errors);
      return;
    }
    this.reported.fresh([]);
    this.config = parsed.config;
    this.style.setProperty('--nca-size', `${parsed.config.size}px`);
    this.setState('loading', 'loading…');
    void this.load(parsed.config);
  }

  private async load(config: WidgetConfig): Promise<void> {
    let player: Player | undefined;
    try {
      const options = { timeoutMs: config.fetchTimeout * 1000 };
      const [loaded, partner] = await Promise.all([loadModel(config.src, options), config.blendSrc === undefined ? undefined : loadModel(config.blendSrc, options)]);
      if (this.config !== config) return;
      player = this.createPlayer(loaded, config, partner);
      this.player = player;
      await player.start();
    } catch (e) {
      // Only a start that is still this element's says anything.
      if (this.config === config && (player === undefined || this.player === player)) this.fail(messageOf(e), e);
    }
  }

  private createPlayer(loaded: LoadedModel, config: WidgetConfig, partner: LoadedModel | undefined): Player {
    // A training solver the runtime does not know is an error here, never Euler.
    const trained = defaultSolver(loaded.model);
    const player: Player = new Player(loaded, {
      engineOptions: () => engineOptions(this.config ?? config, trained, partner),
      backend: config.backend,
      losses: this.losses,
      mount: (_lane, engine) => this.mountCanvas(loaded, engine),
      frames: turnTaking(cpuFrames, () => player.lanes[0]?.engine instanceof CpuEngine),
    });
    this.applyFrameSettings(player, config);
    player.on('ready', (e) => this.ready(player, e));
    player.on('devicelost', (e) => {
      const message = `GPU device lost (${e.reason}); recovering…`;
      // A warning, not an error: the element recovers by itself.
      console.warn(`<noise-nca>: ${message}`);
      this.setState('recovering', message);
      this.dispatchEvent(new CustomEvent('nca-devicelost', { detail: { reason: e.reason, message: e.message } }));
    });
    player.on('diverged', (e) => {
      const engine = player.lanes[0]?.engine;
      if (!engine) return;
      this.setState('diverged', divergedMessage(e, engine));
      this.dispatchEvent(new CustomEvent('nca-diverged', { detail: { step: e.step, reason: e.reason } }));
    });
    player.on('done', (e) => this.dispatchEvent(new CustomEvent('nca-done', { detail: { steps: e.steps } })));
    player.on('error', (e) => this.fail(messageOf(e.error), e.error));
    return player;
  }

  private applyFrameSettings(player: Player, config: WidgetConfig): void {
    player.stepsPerFrame = config.stepsPerFrame;
    player.maxSteps = config.maxSteps;
    player.playing = !config.paused;
    player.setVisible(this.visible);
  }

  /** A canvas keeps its context type ('webgpu' or '2d'), so every engine gets a new one. */
  private mountCanvas(loaded: LoadedModel, engine: NcaEngine): HTMLCanvasElement {
    const size = this.config?.size ?? engine.width;
    this.canvas?.remove();
    const canvas = document.createElement('canvas');
    canvas.width = size;
    canvas.height = size;
    canvas.part.add('canvas');
    canvas.setAttribute('role', 'img');
    canvas.setAttribute('aria-label', `Noise-NCA texture ${loaded.model.name} (${engine.solver})`);
    this.canvas = canvas;
    this.root.append(canvas);
    return canvas;
  }

  private ready(player: Player, e: PlayerReadyEvent): void {
    const engine = player.lanes[0]?.engine;
    this.backendReason = e.reason;
    this.setState(this.config?.paused ? 'paused' : 'running', '');
    this.dataset['backend'] = e.backend;
    // The CPU engine's wasm threads (one where the page is not cross-origin isolated).
    if (engine instanceof CpuEngine) this.dataset['threads'] = String(engine.threads.count);
    else delete this.dataset['threads'];
    this.dispatchEvent(new CustomEvent('nca-ready', { detail: { backend: e.backend, reason: e.reason, recovered: e.recovered } }));
  }

  /** Re-seeds after a divergence and runs on. */
  private restart(): void {
    const player = this.player;
    if (player?.state !== 'running') return;
    void player.reset().then(() => {
      if (this.player === player && player.state === 'running') this.setState(this.config?.paused ? 'paused' : 'running', '');
    });
  }
}

/** Defines <noise-nca> once (a second bundle on the page is a no-op). */
export function defineNoiseNca(tag = 'noise-nca'): void {
  if (!customElements.get(tag)) customElements.define(tag, NoiseNcaElement);
}
