import type { DivergedEvent, EngineEvents, EngineOptions, NcaEngine, RenderView } from '../engine.js';
import { DEFAULT_DIVERGENCE_BOUND } from '../engine.js';
import { EngineConfigError, EngineDestroyedError } from '../errors.js';
import { Emitter } from '../events.js';
import type { NcaModel } from '../model.js';
import { seededState } from '../noise.js';
import { checkGrid, checkSeed, expandPositive, snapshot, type ScalarOrMap } from '../params.js';
import { stateToRgba } from '../render-rgba.js';
import { planStep, runSteps, type StepBackend, type StepOp, type StepPlan } from '../solver.js';
import { isSolverName, TABLEAUX, type SolverName } from '../tableaux.js';
import { combineInto, findDivergence } from './cpu-math.js';
import { OrtField } from './ort-field.js';

/** The deterministic CPU engine: field by onnxruntime-web wasm, stages in TypeScript. */
export class CpuEngine implements NcaEngine {
  readonly backend = 'cpu' as const;
  readonly channels: number;
  readonly width: number;
  readonly height: number;
  private readonly events = new Emitter<EngineEvents>();
  private readonly plane: number;
  private state: Float32Array;
  private next: Float32Array;
  private readonly stage: Float32Array;
  private k: Float32Array[] = [];
  private plan!: StepPlan;
  private dtValue: ScalarOrMap = 1;
  private dtMap!: Float32Array;
  private seed: number;
  private stepCount = 0;
  private divergedLatch = false;
  private isDestroyed = false;
  private queue: Promise<unknown> = Promise.resolve();
  private readonly bound: number;

  private constructor(
    private readonly model: NcaModel,
    private readonly field: OrtField,
    options: EngineOptions,
  ) {
    this.channels = model.channels;
    this.width = options.width;
    this.height = options.height;
    this.plane = this.width * this.height;
    const n = this.channels * this.plane;
    this.state = new Float32Array(n);
    this.next = new Float32Array(n);
    this.stage = new Float32Array(n);
    this.seed = checkSeed(options.seed ?? 0);
    this.bound = options.divergenceBound ?? DEFAULT_DIVERGENCE_BOUND;
    this.setSolver(options.solver ?? defaultSolver(model));
    this.setDt(options.dt ?? 1);
    this.setSpacing(options.dx ?? 1, options.dy ?? 1);
    this.state.set(seededState(this.seed, this.channels, this.height, this.width, model.noiseLevel));
  }

  /** Creates the engine on the exported field.onnx bytes. */
  static async create(model: NcaModel, onnx: Uint8Array, options: EngineOptions): Promise<CpuEngine> {
    checkGrid(options.width, options.height);
    const field = await OrtField.create(onnx, model.channels, options.height, options.width);
    try {
      return new CpuEngine(model, field, options);
    } catch (e) {
      await field.release();
      throw e;
    }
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

  setSolver(solver: SolverName): void {
    this.alive('setSolver');
    if (!isSolverName(solver)) throw new EngineConfigError('solver', `unknown solver ${JSON.stringify(solver)}`);
    this.plan = planStep(TABLEAUX[solver]);
    while (this.k.length < this.plan.stages) this.k.push(new Float32Array(this.channels * this.plane));
  }

  setDt(dt: ScalarOrMap): void {
    this.alive('setDt');
    this.dtMap = expandPositive(dt, 'dt', this.width, this.height);
    this.dtValue = snapshot(dt);
  }

  setSpacing(dx: ScalarOrMap, dy: ScalarOrMap): void {
    this.alive('setSpacing');
    // Both scalars stay [1,1,1,1] tensors; if either is a map both become H x W maps,
    // since the exported graph concatenates inv_dx and inv_dy and needs equal shapes.
    const scalar = typeof dx === 'number' && typeof dy === 'number';
    const [w, h] = scalar ? [1, 1] : [this.width, this.height];
    const inverse = (v: ScalarOrMap, name: string): Float32Array => expandPositive(v, name, typeof v === 'number' ? w : this.width, typeof v === 'number' ? h : this.height, (x) => 1 / x);
    this.field.setInverseSpacing(inverse(dx, 'dx'), inverse(dy, 'dy'));
  }

  step(n = 1): Promise<void> {
    this.alive('step');
    if (!Number.isInteger(n) || n < 0) throw new EngineConfigError('n', `must be a non-negative integer, got ${n}`);
    return this.enqueue(async () => {
      await runSteps(this.plan, n, this.backendFor());
      this.stepCount += n;
      this.checkDivergence();
    });
  }

  reset(seed?: number): Promise<void> {
    this.alive('reset');
    if (seed !== undefined) this.seed = checkSeed(seed);
    return this.enqueue(() => {
      this.state.set(seededState(this.seed, this.channels, this.height, this.width, this.model.noiseLevel));
      this.stepCount = 0;
      this.divergedLatch = false;
      return Promise.resolve();
    });
  }

  readState(): Promise<Float32Array> {
    this.alive('readState');
    return this.enqueue(() => Promise.resolve(this.state.slice()));
  }

  /** Draws the state into a 2D canvas (scaled without smoothing when sizes differ). */
  render(canvas: HTMLCanvasElement | OffscreenCanvas, view: RenderView = { kind: 'rgb' }): void {
    this.alive('render');
    const rgba = stateToRgba(this.state, this.channels, this.height, this.width, view);
    const image = new ImageData(rgba, this.width, this.height);
    const ctx = canvas.getContext('2d') as CanvasRenderingContext2D | OffscreenCanvasRenderingContext2D | null;
    if (!ctx) throw new EngineConfigError('canvas', 'has no 2d context (is it already used for WebGPU?)');
    if (canvas.width === this.width && canvas.height === this.height) {
      ctx.putImageData(image, 0, 0);
      return;
    }
    const scratch = new OffscreenCanvas(this.width, this.height);
    scratch.getContext('2d')?.putImageData(image, 0, 0);
    ctx.imageSmoothingEnabled = false;
    ctx.drawImage(scratch, 0, 0, canvas.width, canvas.height);
  }

  on<K extends keyof EngineEvents>(type: K, listener: (event: EngineEvents[K]) => void): () => void {
    return this.events.on(type, listener);
  }

  destroy(): void {
    if (this.isDestroyed) return;
    this.isDestroyed = true;
    this.events.clear();
    // Release after queued work finishes, so an in-flight step never sees a dead session.
    void this.queue.then(() => this.field.release()).catch(() => undefined);
  }

  private backendFor(): StepBackend {
    return {
      field: (op: Extract<StepOp, { kind: 'field' }>) => {
        const k = this.k[op.stage];
        if (!k) throw new RangeError(`no buffer for stage ${op.stage}`);
        return this.field.evaluate(op.input === 'state' ? this.state : this.stage, k);
      },
      combine: (op: Extract<StepOp, { kind: 'combine' }>) => {
        combineInto(op.target === 'stage' ? this.stage : this.next, this.state, this.dtMap, op.terms, this.k, this.plane);
      },
      endStep: () => {
        [this.state, this.next] = [this.next, this.state];
      },
    };
  }

  private checkDivergence(): void {
    if (this.divergedLatch) return;
    const reason = findDivergence(this.state, this.bound);
    if (reason === null) return;
    this.divergedLatch = true;
    const event: DivergedEvent = { step: this.stepCount, reason };
    this.events.emit('diverged', event);
  }

  private enqueue<T>(work: () => Promise<T>): Promise<T> {
    const result = this.queue.then(() => {
      if (this.isDestroyed) throw new EngineDestroyedError('queued work');
      return work();
    });
    this.queue = result.catch(() => undefined);
    return result;
  }

  private alive(what: string): void {
    if (this.isDestroyed) throw new EngineDestroyedError(what);
  }
}

export function defaultSolver(model: NcaModel): SolverName {
  const s = model.training?.solver;
  return isSolverName(s) ? s : 'euler';
}
