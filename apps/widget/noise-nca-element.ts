import type { DeviceLostEvent, EngineOptions, ScalarOrMap, SolverName } from '../../src/index.js';
import {
  type AnyEngine,
  CpuEngine,
  chooseBackend,
  createEngine,
  DeviceLostError,
  defaultSolver,
  forgetFailedProbe,
  type LoadedModel,
  LossBudget,
  loadModel,
  perceptionAngles,
  recreateEngine,
} from '../../src/index.js';
import { type AttributeProblem, DEFAULT_RTOL, parseAttributes, WIDGET_ATTRIBUTES, type WidgetConfig } from './attributes.js';
import { ReportedProblems } from './reported.js';
import { widgetSheet } from './style.js';

// <noise-nca src=".../model.json" solver="rk4" dt="0.5" seed="7" size="128">
//
// Grows the model's texture from noise. Attributes are validated (one console error and one
// nca-error event per bad attribute, and a visible error state); the engine is freed when
// the element leaves the document; it steps only while on screen; every instance on a page
// shares one GPUDevice, and after a device loss each one recovers by itself (a fresh
// device, else the CPU engine). Nothing it does rejects or throws into the host page:
// every failure ends as the error state and an nca-error event.

export type WidgetState = 'idle' | 'loading' | 'running' | 'paused' | 'diverged' | 'recovering' | 'error' | 'destroyed';

/** detail of nca-error: the message shown; the bad attribute, or the typed error of a failed load or run. */
export interface WidgetErrorDetail {
  readonly message: string;
  readonly attribute?: string;
  readonly error?: unknown;
}

const messageOf = (e: unknown): string => (e instanceof Error ? e.message : String(e));

/** The perception angle of the element's grid (radians: a number for cartesian, else a size x size map). */
const angleOf = (config: WidgetConfig): ScalarOrMap => perceptionAngles(config.alignment, config.rotation, config.size, config.size);

export class NoiseNcaElement extends HTMLElement {
  static readonly observedAttributes = [...WIDGET_ATTRIBUTES];

  private readonly root: ShadowRoot;
  private readonly msg: HTMLDivElement;
  private canvas: HTMLCanvasElement | undefined;
  private current: AnyEngine | undefined;
  private loaded: LoadedModel | undefined;
  private config: WidgetConfig | undefined;
  /** The model's training solver: the one used while no solver attribute is set. */
  private trainedSolver: SolverName | undefined;
  private generation = 0;
  private visible = false;
  private frame = 0;
  private busy = false;
  private rebuildQueued = false;
  /** The engine's device was lost; a recovery is under way and nothing is stepped or drawn. */
  private lost = false;
  private observer: IntersectionObserver | undefined;
  private readonly reported = new ReportedProblems();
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
  get engine(): AnyEngine | undefined {
    return this.current;
  }

  get steps(): number {
    return this.current?.steps ?? 0;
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
      this.kick();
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

  attributeChangedCallback(name: string, old: string | null, value: string | null): void {
    if (!this.isConnected || old === value) return;
    const parsed = parseAttributes((n) => this.getAttribute(n));
    const engine = this.current;
    const prev = this.config;
    const live = this.state === 'running' || this.state === 'paused' || this.state === 'diverged' || this.state === 'recovering';
    if (
      !parsed.ok ||
      !engine ||
      !prev ||
      engine.destroyed ||
      !live ||
      parsed.config.src !== prev.src ||
      parsed.config.size !== prev.size ||
      parsed.config.backend !== prev.backend
    ) {
      this.scheduleRebuild();
      return;
    }
    // Cheap changes keep the engine.
    this.config = parsed.config;
    // While recovering, the new engine is built from this.config.
    if (this.lost) return;
    const gen = this.generation;
    this.attempt(
      gen,
      async () => {
        // A removed solver or dt goes back to what the widget starts with when it is absent.
        if (name === 'solver') engine.setSolver(parsed.config.solver ?? this.trainedSolver ?? engine.solver);
        if (name === 'dt') engine.setDt(parsed.config.dt ?? 1);
        if (name === 'rtol') engine.setTolerance({ rtol: parsed.config.rtol ?? DEFAULT_RTOL });
        // The running texture turns in place (a removed attribute goes back to 0 / cartesian).
        if (name === 'rotation' || name === 'alignment') engine.setAngle(angleOf(parsed.config));
        // A diverged state is garbage under any solver: a change restarts it from the seed.
        const reset = name === 'seed' || this.state === 'diverged';
        this.setState(parsed.config.paused ? 'paused' : 'running', '');
        this.kick();
        if (reset) {
          await engine.reset(parsed.config.seed);
          if (gen === this.generation) this.draw();
        }
      },
      engine,
    );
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

  /**
   * Runs `work` so that nothing reaches the host page as an uncaught exception or an
   * unhandled rejection: a device loss goes to the recovery, anything else to the error state.
   */
  private attempt(gen: number, work: () => Promise<void>, engine?: AnyEngine): void {
    void (async () => {
      try {
        await work();
      } catch (e) {
        if (gen !== this.generation) return;
        if (engine) {
          // Work on an engine that was replaced, or lost and being recovered, has no one to tell.
          if (engine !== this.current || this.lost) return;
          if (e instanceof DeviceLostError) {
            this.deviceLost(gen, { reason: e.reason, message: e.message });
            return;
          }
        }
        this.fail(messageOf(e), e);
      }
    })();
  }

  private teardown(): void {
    this.generation++;
    cancelAnimationFrame(this.frame);
    this.lost = false;
    this.current?.destroy();
    this.current = undefined;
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
    // Built again from the error state: a WebGPU that found no device before may have one now.
    const gpu = navigator.gpu as GPU | undefined;
    if (this.state === 'error' && gpu) forgetFailedProbe(gpu);
    this.teardown();
    const gen = this.generation;
    const parsed = parseAttributes((n) => this.getAttribute(n));
    if (!parsed.ok) {
      this.config = undefined;
      this.invalid(parsed.errors);
      return;
    }
    this.reported.fresh([]);
    const config = parsed.config;
    this.config = config;
    this.style.setProperty('--nca-size', `${config.size}px`);
    this.setState('loading', 'loading…');
    this.attempt(gen, async () => {
      const loaded = await loadModel(config.src);
      if (gen !== this.generation) return;
      // A training solver the runtime does not know is an error here, never Euler.
      const trained = defaultSolver(loaded.model);
      const choice = await chooseBackend(config.backend);
      if (gen !== this.generation) return;
      // A WebGPU engine runs on the page's shared device and gives it back on destroy().
      const engine = await createEngine(loaded, { backend: choice.backend, ...this.engineOptions(config, trained) });
      if (gen !== this.generation) {
        engine.destroy();
        return;
      }
      this.loaded = loaded;
      this.trainedSolver = trained;
      this.install(engine, choice.reason, false);
    });
  }

  private engineOptions(config: WidgetConfig, trained: SolverName): EngineOptions {
    return {
      width: config.size,
      height: config.size,
      seed: config.seed,
      solver: config.solver ?? trained,
      dt: config.dt ?? 1,
      angle: angleOf(config),
      tolerance: { rtol: config.rtol ?? DEFAULT_RTOL },
    };
  }

  /** Puts a new engine in place of the current one, on a new canvas, and runs it. */
  private install(engine: AnyEngine, reason: string, recovered: boolean): void {
    const loaded = this.loaded;
    const config = this.config;
    if (!loaded || !config) throw new Error('install before load');
    this.current?.destroy();
    this.canvas?.remove();
    this.current = engine;
    this.lost = false;
    this.backendReason = reason;
    const gen = this.generation;
    engine.on('devicelost', (e) => this.deviceLost(gen, e));
    engine.on('diverged', (e) => {
      if (gen !== this.generation || engine !== this.current) return;
      const why =
        e.reason === 'nonfinite' ? 'a value became NaN or infinite' : e.reason === 'stepsize' ? 'the step size fell below its minimum' : 'a value left the divergence bound';
      const at = engine.adaptive ? `rtol ${engine.tolerance.rtol}` : `dt ${engine.dt}`;
      const message = `diverged at step ${e.step} (${why}): ${engine.solver} at ${at} is unstable for this model. Click to restart.`;
      this.setState('diverged', message);
      this.dispatchEvent(new CustomEvent('nca-diverged', { detail: { step: e.step, reason: e.reason } }));
    });
    // A canvas keeps its context type ('webgpu' or '2d'), so every engine gets a new one.
    const canvas = document.createElement('canvas');
    canvas.width = config.size;
    canvas.height = config.size;
    canvas.part.add('canvas');
    canvas.setAttribute('role', 'img');
    canvas.setAttribute('aria-label', `Noise-NCA texture ${loaded.model.name} (${engine.solver})`);
    this.canvas = canvas;
    this.root.append(canvas);
    this.draw();
    this.setState(config.paused ? 'paused' : 'running', '');
    this.dataset['backend'] = engine.backend;
    // The CPU engine's wasm threads (one where the page is not cross-origin isolated).
    if (engine instanceof CpuEngine) this.dataset['threads'] = String(engine.threads.count);
    else delete this.dataset['threads'];
    this.dispatchEvent(new CustomEvent('nca-ready', { detail: { backend: engine.backend, reason, recovered } }));
    this.kick();
  }

  /** Once per loss: say so, stop stepping, and recover (src/host/recover.ts). */
  private deviceLost(gen: number, e: DeviceLostEvent): void {
    if (gen !== this.generation || this.lost) return;
    this.lost = true;
    cancelAnimationFrame(this.frame);
    const message = `GPU device lost (${e.reason}); recovering…`;
    // A warning, not an error: the element recovers by itself.
    console.warn(`<noise-nca>: ${message}`);
    this.setState('recovering', message);
    this.dispatchEvent(new CustomEvent('nca-devicelost', { detail: { reason: e.reason, message: e.message } }));
    this.attempt(gen, () => this.recover(gen));
  }

  /** A new engine with the same model, solver, dt, perception angle and seed, restarted from the seed. */
  private async recover(gen: number): Promise<void> {
    const loaded = this.loaded;
    const trained = this.trainedSolver;
    const config = this.config;
    if (!loaded || !trained || !config) throw new Error('a device was lost before the model was loaded');
    const r = await recreateEngine(loaded, this.engineOptions(config, trained), this.losses.record(performance.now()));
    if (gen !== this.generation) {
      r.engine.destroy();
      return;
    }
    this.install(r.engine, r.reason, true);
    // Attributes changed while it recovered (solver, dt, rtol, rotation, alignment, seed) apply now.
    const now = this.config;
    if (now && now !== config) {
      r.engine.setSolver(now.solver ?? trained);
      r.engine.setDt(now.dt ?? 1);
      r.engine.setTolerance({ rtol: now.rtol ?? DEFAULT_RTOL });
      r.engine.setAngle(angleOf(now));
      if (now.seed !== config.seed) {
        await r.engine.reset(now.seed);
        if (gen === this.generation) this.draw();
      }
    }
  }

  /** Re-seeds after a divergence and runs on. */
  private restart(): void {
    const e = this.current;
    const c = this.config;
    if (!e || !c || e.destroyed || this.lost) return;
    const gen = this.generation;
    this.attempt(
      gen,
      async () => {
        await e.reset(c.seed);
        if (gen !== this.generation) return;
        this.draw();
        this.setState(c.paused ? 'paused' : 'running', '');
        this.kick();
      },
      e,
    );
  }

  private draw(): void {
    if (this.current && this.canvas && !this.current.destroyed && !this.lost) this.current.render(this.canvas);
  }

  private wantsToRun(): boolean {
    const c = this.config;
    const e = this.current;
    if (!c || !e || e.destroyed || this.lost || c.paused || !this.visible) return false;
    if (this.state !== 'running') return false;
    return c.maxSteps === undefined || e.steps < c.maxSteps;
  }

  /** Starts the frame loop when it should run and is not running. */
  private kick(): void {
    if (this.busy || !this.wantsToRun()) return;
    cancelAnimationFrame(this.frame);
    this.frame = requestAnimationFrame(() => this.tick());
  }

  private tick(): void {
    const e = this.current;
    const c = this.config;
    if (!e || !c || !this.wantsToRun()) return;
    const gen = this.generation;
    this.busy = true;
    this.attempt(
      gen,
      async () => {
        try {
          const n = c.maxSteps === undefined ? c.stepsPerFrame : Math.min(c.stepsPerFrame, c.maxSteps - e.steps);
          await e.step(n);
          if (gen !== this.generation || e !== this.current) return;
          this.draw();
          if (c.maxSteps !== undefined && e.steps >= c.maxSteps) this.dispatchEvent(new CustomEvent('nca-done', { detail: { steps: e.steps } }));
        } finally {
          this.busy = false;
        }
        this.kick();
      },
      e,
    );
  }
}

/** Defines <noise-nca> once (a second bundle on the page is a no-op). */
export function defineNoiseNca(tag = 'noise-nca'): void {
  if (!customElements.get(tag)) customElements.define(tag, NoiseNcaElement);
}
