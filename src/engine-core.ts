import type { DivergedEvent, EngineEvents, EngineOptions } from './engine.js';
import { DEFAULT_DIVERGENCE_BOUND } from './engine.js';
import { EngineConfigError, EngineDestroyedError } from './errors.js';
import { Emitter } from './events.js';
import type { NcaModel } from './model.js';
import { checkSeed, type ScalarOrMap, snapshot } from './params.js';
import { planStep, type StepPlan } from './solver.js';
import { isSolverName, type SolverName, TABLEAUX } from './tableaux.js';

/** The model's training solver when it names a known tableau, else Euler. */
export function defaultSolver(model: NcaModel): SolverName {
  const s = model.training?.solver;
  return isSolverName(s) ? s : 'euler';
}

/**
 * What both engines share: options, the current plan, events, the divergence latch,
 * the work queue (so steps, resets and reads run in call order) and the destroyed state.
 */
export abstract class EngineCore {
  readonly channels: number;
  readonly width: number;
  readonly height: number;
  protected readonly events = new Emitter<EngineEvents>();
  protected readonly divergenceBound: number;
  protected plan!: StepPlan;
  protected seed: number;
  protected stepCount = 0;
  protected isDestroyed = false;
  private dtValue: ScalarOrMap = 1;
  private divergedLatch = false;
  private queue: Promise<unknown> = Promise.resolve();

  protected constructor(
    protected readonly model: NcaModel,
    options: EngineOptions,
  ) {
    this.channels = model.channels;
    this.width = options.width;
    this.height = options.height;
    this.seed = checkSeed(options.seed ?? 0);
    this.divergenceBound = options.divergenceBound ?? DEFAULT_DIVERGENCE_BOUND;
    if (!(this.divergenceBound > 0)) throw new EngineConfigError('divergenceBound', `must be > 0, got ${this.divergenceBound}`);
  }

  get solver(): SolverName {
    return this.plan.tableau.name;
  }
  get dt(): ScalarOrMap {
    return snapshot(this.dtValue);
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

  /** Validates a solver name and returns its plan (the engine installs it). */
  protected planFor(solver: SolverName): StepPlan {
    this.alive('setSolver');
    if (!isSolverName(solver)) throw new EngineConfigError('solver', `unknown solver ${JSON.stringify(solver)}`);
    return planStep(TABLEAUX[solver]);
  }

  protected rememberDt(dt: ScalarOrMap): void {
    this.dtValue = snapshot(dt);
  }

  protected checkStepCount(n: number): void {
    if (!Number.isInteger(n) || n < 0) throw new EngineConfigError('n', `must be a non-negative integer, got ${n}`);
  }

  /** writeState's input must be a whole C x H x W state. */
  protected checkStateLength(state: Float32Array): void {
    const n = this.channels * this.width * this.height;
    if (state.length !== n) throw new EngineConfigError('state', `must hold ${n} values (C x H x W), got ${state.length}`);
  }

  protected resetSeed(seed: number | undefined): void {
    if (seed !== undefined) this.seed = checkSeed(seed);
  }

  /** Clears the step count and the divergence latch after a re-seed. */
  protected afterReset(): void {
    this.stepCount = 0;
    this.divergedLatch = false;
  }

  /** Emits 'diverged' once per reset. */
  protected reportDivergence(reason: DivergedEvent['reason'], step: number): void {
    if (this.divergedLatch) return;
    this.divergedLatch = true;
    this.events.emit('diverged', { step, reason });
  }

  protected get hasDiverged(): boolean {
    return this.divergedLatch;
  }

  /** Runs `work` after everything queued before it; a failure does not block later work. */
  protected enqueue<T>(work: () => Promise<T>): Promise<T> {
    const result = this.queue.then(() => {
      this.usable('queued work');
      return work();
    });
    this.queue = result.catch(() => undefined);
    return result;
  }

  /** Resolves when all queued work has finished (successfully or not). */
  protected idle(): Promise<unknown> {
    return this.queue;
  }

  protected alive(what: string): void {
    if (this.isDestroyed) throw new EngineDestroyedError(what);
  }

  /** Throws if the engine cannot run work now; the GPU engine adds device loss. */
  protected usable(what: string): void {
    this.alive(what);
  }
}
