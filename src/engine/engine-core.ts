import { EngineConfigError, EngineDestroyedError, ModelRangeError } from '../errors.js';
import type { LoadedModel } from '../load/load.js';
import type { NcaModel } from '../model/model.js';
import { type AdaptiveBackend, advanceAdaptive, type FirstStage } from '../solvers/adaptive.js';
import { type AdaptiveStats, Controller, checkTolerance, DEFAULT_TOLERANCE, type Tolerance } from '../solvers/controller.js';
import { ENGINE_SOLVERS, type EngineSolver, isEngineSolver, isPairName, PAIRS } from '../solvers/pairs.js';
import { planPair, planStep, type StepPlan } from '../solvers/solver.js';
import { isSolverName, SOLVER_NAMES, type SolverName, TABLEAUX } from '../solvers/tableaux.js';
import { checkBlendPartner } from './blend.js';
import type { BlendOptions, BlendState, DivergedEvent, EngineEvents, EngineOptions, NcaEngine, RenderView } from './engine.js';
import { DEFAULT_BLEND_AMOUNT, DEFAULT_DIVERGENCE_BOUND } from './engine.js';
import { Emitter } from './events.js';
import { checkFinite, checkSeed, checkUnitInterval, expandPositive, type ScalarOrMap, snapshot } from './params.js';

/**
 * The model's training solver; Euler when the model does not say (an imported checkpoint).
 * A training solver that names no known tableau is a ModelRangeError, not Euler: a model
 * trained with another integrator, run under Euler, would look like a broken model.
 */
export function defaultSolver(model: NcaModel): SolverName {
  const s = model.training?.solver;
  if (s === undefined) return 'euler';
  if (!isSolverName(s)) throw new ModelRangeError('training.solver', `unknown solver ${JSON.stringify(s)}; expected one of ${SOLVER_NAMES.join(', ')}`);
  return s;
}

/**
 * What an engine kind supplies: the state, the kernels that advance it, and their settings.
 * EngineCore validates every input and calls these only from its work queue (the setters
 * too), one call at a time, so a backend never sees a setting change inside a step. It also
 * keeps where f(state) is (FirstStage) and hands it to each attempt, so no backend tracks
 * which of its calls invalidate k[0].
 */
export interface EngineBackend extends AdaptiveBackend {
  /**
   * Throws a typed error now when this backend cannot run `plan` (the WebGPU engine: the k
   * buffer for its stages would exceed the device's buffer limits). Called when a solver is
   * chosen (creation, setSolver), before the plan is queued; absent: every plan runs.
   */
  checkPlan?(plan: StepPlan): void;
  /** Installs a step plan (a valid tableau's or embedded pair's, passed by checkPlan). */
  setPlan(plan: StepPlan): void;
  /** dt as a validated H x W map of positive values. */
  setDt(dt: Float32Array): void;
  /** Grid spacings (validated: positive scalars or H x W maps of positive values). */
  setSpacing(dx: ScalarOrMap, dy: ScalarOrMap): void;
  /** The perception angle in radians (validated: a finite scalar or an H x W map of finite values). */
  setAngle(angle: ScalarOrMap): void;
  /**
   * Advances n steps with the installed plan; then, when `check` is set, looks for
   * divergence (|s| > the bound, or a non-finite value) and returns its reason, else null.
   */
  run(n: number, check: boolean): Promise<DivergedEvent['reason'] | null>;
  /** Replaces the state with the seeded noise of `seed` (docs/noise.md). */
  seed(seed: number): void;
  /** The state as C x H x W float32. */
  read(): Promise<Float32Array>;
  /** Replaces the state with a C x H x W float32 array (the backend may keep it). */
  write(state: Float32Array): void;
  /** Resolves when the work handed over so far has finished. */
  flush(): Promise<void>;
  /** Draws the current state into a canvas (outside the queue: it shows the latest state). */
  render(canvas: HTMLCanvasElement | OffscreenCanvas, view: RenderView): void;
  /** Throws a typed error now when `partner` cannot be blended here (the CPU engine: no field.onnx); EngineCore has checked its channels. */
  checkBlendPartner?(partner: LoadedModel): void;
  /** Installs the partner model whose field is blended in (checked), or removes it (undefined). */
  setBlendPartner(partner: LoadedModel | undefined): Promise<void>;
  /** The partner's share: a validated scalar or H x W map of values in [0, 1]. */
  setBlendAmount(amount: ScalarOrMap): void;
  /** Throws when the backend cannot run work any more (the GPU: device lost). */
  check(): void;
  /** Frees everything; `idle` resolves once queued work has finished. Called once. */
  destroy(idle: Promise<unknown>): void;
}

/**
 * Every public method of NcaEngine, written once over an EngineBackend: options, the
 * current plan and dt, events, the divergence latch, the work queue (steps, resets, reads,
 * writes and settings run in call order) and the destroyed state. CpuEngine and GpuEngine
 * only build their backend and call attach().
 */
export abstract class EngineCore implements NcaEngine {
  abstract readonly backend: 'webgpu' | 'cpu';
  readonly channels: number;
  readonly width: number;
  readonly height: number;
  protected readonly events = new Emitter<EngineEvents>();
  protected readonly divergenceBound: number;
  private impl!: EngineBackend;
  private plan!: StepPlan;
  /** The plan the backend runs now (the queue's view; `plan` is the last one asked for). */
  private running!: StepPlan;
  private tol: Tolerance = DEFAULT_TOLERANCE;
  /** The tolerance the queue has reached (`tol` is the last one asked for). */
  private appliedTol: Tolerance = DEFAULT_TOLERANCE;
  /** The adaptive controller of the running plan (queue side); undefined for a fixed-step solver. */
  private controller: Controller | undefined;
  /** Where the backend holds f(state) (queue side): anything that changes the state or the field forgets it. */
  private first: FirstStage = 'none';
  private seedValue: number;
  private stepCount = 0;
  private isDestroyed = false;
  private dtValue: ScalarOrMap = 1;
  private angleValue: ScalarOrMap = 0;
  private blendPartner: NcaModel | null = null;
  private blendAmountValue: ScalarOrMap = DEFAULT_BLEND_AMOUNT;
  private divergedLatch = false;
  private queue: Promise<unknown> = Promise.resolve();
  /** A setting that failed to apply in the queue; the next queued call reports it. */
  private settingError: { error: unknown } | undefined;

  protected constructor(
    protected readonly model: NcaModel,
    options: EngineOptions,
  ) {
    this.channels = model.channels;
    this.width = options.width;
    this.height = options.height;
    this.seedValue = checkSeed(options.seed ?? 0);
    this.divergenceBound = options.divergenceBound ?? DEFAULT_DIVERGENCE_BOUND;
    if (!(this.divergenceBound > 0)) throw new EngineConfigError('divergenceBound', `must be > 0, got ${this.divergenceBound}`);
  }

  /**
   * Called once by the subclass constructor: installs the options' solver, dt, spacing and
   * perception angle and seeds the state. On failure the caller frees the backend.
   */
  protected attach(impl: EngineBackend, options: EngineOptions): void {
    this.impl = impl;
    if (options.tolerance !== undefined) this.tol = checkTolerance(options.tolerance, DEFAULT_TOLERANCE);
    this.appliedTol = this.tol;
    this.plan = this.planFor(options.solver ?? defaultSolver(this.model));
    this.install(this.plan);
    const dt = options.dt ?? 1;
    impl.setDt(this.dtMap(dt));
    this.dtValue = snapshot(dt);
    const [dx, dy] = this.spacing(options.dx ?? 1, options.dy ?? 1);
    impl.setSpacing(dx, dy);
    const angle = this.checkAngle(options.angle ?? 0);
    impl.setAngle(angle);
    this.angleValue = angle;
    impl.seed(this.seedValue);
  }

  get solver(): EngineSolver {
    return this.plan.tableau.name;
  }
  get tolerance(): Tolerance {
    return this.tol;
  }
  get adaptive(): AdaptiveStats | null {
    return this.controller?.stats() ?? null;
  }
  get dt(): ScalarOrMap {
    return snapshot(this.dtValue);
  }
  get angle(): ScalarOrMap {
    return snapshot(this.angleValue);
  }
  get blend(): BlendState | null {
    return this.blendPartner && { model: this.blendPartner, amount: snapshot(this.blendAmountValue) };
  }
  get steps(): number {
    return this.stepCount;
  }
  get destroyed(): boolean {
    return this.isDestroyed;
  }

  on<K extends keyof EngineEvents>(type: K, listener: (event: EngineEvents[K]) => void): () => void {
    return this.events.on(type, listener);
  }

  step(n = 1): Promise<void> {
    this.usable('step');
    if (!Number.isInteger(n) || n < 0) throw new EngineConfigError('n', `must be a non-negative integer, got ${n}`);
    return this.enqueue(async () => {
      const controller = this.controller;
      const pair = this.running.adaptive?.pair;
      if (controller && pair) {
        const first = this.first;
        // Until the run returns: an attempt that fails midway leaves the stages' k half written.
        this.first = 'none';
        const run = await advanceAdaptive(this.impl, controller, pair, controller.tolerance, n, first);
        this.first = run.first;
        this.stepCount += run.accepted;
        const reason = await this.impl.run(0, !this.divergedLatch || run.failure !== undefined);
        if (reason !== null) this.reportDivergence(reason, this.stepCount);
        else if (run.failure) this.reportDivergence('stepsize', this.stepCount, run.failure.message);
        return;
      }
      if (n > 0) this.first = 'none';
      const reason = await this.impl.run(n, !this.divergedLatch);
      this.stepCount += n;
      if (reason !== null) this.reportDivergence(reason, this.stepCount);
    });
  }

  reset(seed?: number): Promise<void> {
    this.usable('reset');
    if (seed !== undefined) this.seedValue = checkSeed(seed);
    const s = this.seedValue;
    return this.enqueue(() => {
      this.first = 'none';
      this.impl.seed(s);
      this.restartController();
      this.stepCount = 0;
      this.divergedLatch = false;
      return this.impl.flush();
    });
  }

  readState(): Promise<Float32Array> {
    this.usable('readState');
    return this.enqueue(() => this.impl.read());
  }

  writeState(state: Float32Array): Promise<void> {
    this.usable('writeState');
    const n = this.channels * this.width * this.height;
    if (state.length !== n) throw new EngineConfigError('state', `must hold ${n} values (C x H x W), got ${state.length}`);
    const copy = state.slice();
    return this.enqueue(() => {
      this.first = 'none';
      this.impl.write(copy);
      return this.impl.flush();
    });
  }

  /**
   * Validated now (a solver the backend cannot run on this grid, too: EngineConfigError);
   * takes effect after the work queued before it (a step in flight keeps its solver).
   */
  setSolver(solver: EngineSolver): void {
    const plan = this.planFor(solver);
    this.plan = plan;
    this.enqueueSetting(() => this.install(plan));
  }

  /** Validated now; takes effect after the work queued before it (the controller keeps its step size). */
  setTolerance(tolerance: Partial<Tolerance>): void {
    this.alive('setTolerance');
    const tol = checkTolerance(tolerance, this.tol);
    this.tol = tol;
    this.enqueueSetting(() => {
      this.appliedTol = tol;
      this.controller?.setTolerance(tol);
    });
  }

  /** Validated now; takes effect after the work queued before it (a step in flight keeps its dt). */
  setDt(dt: ScalarOrMap): void {
    this.alive('setDt');
    const map = this.dtMap(dt);
    this.dtValue = snapshot(dt);
    this.enqueueSetting(() => this.impl.setDt(map));
  }

  /** Validated now; takes effect after the work queued before it. */
  setSpacing(dx: ScalarOrMap, dy: ScalarOrMap): void {
    this.alive('setSpacing');
    const [x, y] = this.spacing(dx, dy);
    this.enqueueSetting(() => {
      this.first = 'none';
      this.impl.setSpacing(x, y);
    });
  }

  /** Validated now; takes effect after the work queued before it (a step in flight keeps its angle). */
  setAngle(angle: ScalarOrMap): void {
    this.alive('setAngle');
    const a = this.checkAngle(angle);
    this.angleValue = a;
    this.enqueueSetting(() => {
      this.first = 'none';
      this.impl.setAngle(a);
    });
  }

  /** Validated now; resolves once the partner is in place, after the work queued before it (a step in flight keeps the old field). */
  setBlend(blend: BlendOptions | null): Promise<void> {
    this.usable('setBlend');
    const partner = checkBlendPartner(this.model, blend);
    if (partner) this.impl.checkBlendPartner?.(partner);
    const amount = blend?.amount === undefined ? this.blendAmountValue : this.checkAmount(blend.amount);
    this.blendPartner = partner?.model ?? null;
    this.blendAmountValue = amount;
    const wanted = this.blendPartner;
    return this.enqueue(async () => {
      this.first = 'none';
      try {
        await this.impl.setBlendPartner(partner);
      } catch (e) {
        // The backend is left with no partner: the engine runs the model alone and says so.
        if (this.blendPartner === wanted) this.blendPartner = null;
        throw e;
      }
      this.impl.setBlendAmount(amount);
    });
  }

  /** Validated now; takes effect after the work queued before it. */
  setBlendAmount(amount: ScalarOrMap): void {
    this.alive('setBlendAmount');
    const a = this.checkAmount(amount);
    this.blendAmountValue = a;
    this.enqueueSetting(() => {
      this.first = 'none';
      this.impl.setBlendAmount(a);
    });
  }

  /** Draws the latest state: a 'webgpu' canvas for the WebGPU engine, a '2d' one for the CPU engine. */
  render(canvas: HTMLCanvasElement | OffscreenCanvas, view: RenderView = { kind: 'rgb' }): void {
    this.usable('render');
    this.impl.render(canvas, view);
  }

  destroy(): void {
    if (this.isDestroyed) return;
    this.isDestroyed = true;
    this.events.clear();
    this.impl.destroy(this.queue);
  }

  private planFor(solver: EngineSolver): StepPlan {
    this.alive('setSolver');
    if (!isEngineSolver(solver)) throw new EngineConfigError('solver', `unknown solver ${JSON.stringify(solver)}; expected one of ${ENGINE_SOLVERS.join(', ')}`);
    const plan = isPairName(solver) ? planPair(PAIRS[solver]) : planStep(TABLEAUX[solver]);
    this.impl.checkPlan?.(plan);
    return plan;
  }

  /** Installs a plan in the backend (queue side) with a fresh controller for an adaptive one. */
  private install(plan: StepPlan): void {
    this.first = 'none';
    this.impl.setPlan(plan);
    this.running = plan;
    this.restartController();
  }

  /** A fresh controller (counts zero, starting step size) for the running plan, if adaptive. */
  private restartController(): void {
    const pair = this.running.adaptive?.pair;
    this.controller = pair ? new Controller(pair, this.appliedTol) : undefined;
  }

  private dtMap(dt: ScalarOrMap): Float32Array {
    return expandPositive(dt, 'dt', this.width, this.height);
  }

  /** Checks both spacings and returns copies (a map the caller changes later does not leak in). */
  private spacing(dx: ScalarOrMap, dy: ScalarOrMap): [ScalarOrMap, ScalarOrMap] {
    const check = (v: ScalarOrMap, name: string): ScalarOrMap => {
      if (typeof v !== 'number') return expandPositive(v, name, this.width, this.height);
      expandPositive(v, name, 1, 1);
      return v;
    };
    return [check(dx, 'dx'), check(dy, 'dy')];
  }

  /** A finite scalar, or a copy of an H x W map of finite values (a map the caller changes later does not leak in). */
  private checkAngle(angle: ScalarOrMap): ScalarOrMap {
    return checkFinite(angle, 'angle', this.width, this.height);
  }

  private checkAmount(amount: ScalarOrMap): ScalarOrMap {
    return checkUnitInterval(amount, 'blend amount', this.width, this.height);
  }

  /** Emits 'diverged' once per reset. */
  private reportDivergence(reason: DivergedEvent['reason'], step: number, message?: string): void {
    if (this.divergedLatch) return;
    this.divergedLatch = true;
    this.events.emit('diverged', message === undefined ? { step, reason } : { step, reason, message });
  }

  /** Runs `work` after everything queued before it; a failure does not block later work. */
  private enqueue<T>(work: () => Promise<T>): Promise<T> {
    const result = this.queue.then(() => {
      this.usable('queued work');
      const failed = this.settingError;
      this.settingError = undefined;
      if (failed) throw failed.error;
      return work();
    });
    this.queue = result.catch(() => undefined);
    return result;
  }

  /** A setting applied in queue order; dropped once the engine is destroyed. */
  private enqueueSetting(apply: () => void): void {
    this.queue = this.queue.then(() => {
      if (this.isDestroyed) return;
      try {
        apply();
      } catch (error) {
        this.settingError = { error };
      }
    });
  }

  private alive(what: string): void {
    if (this.isDestroyed) throw new EngineDestroyedError(what);
  }

  /** Throws if the engine cannot run work now (destroyed, or the backend's own check: device loss). */
  protected usable(what: string): void {
    this.alive(what);
    this.impl.check();
  }
}
