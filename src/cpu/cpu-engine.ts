import type { EngineOptions, NcaEngine, RenderView } from '../engine.js';
import { defaultSolver, EngineCore } from '../engine-core.js';
import { EngineConfigError } from '../errors.js';
import type { NcaModel } from '../model.js';
import { seededState } from '../noise.js';
import { checkGrid, expandPositive, type ScalarOrMap } from '../params.js';
import { stateToRgba } from '../render-rgba.js';
import { runSteps, type StepBackend, type StepOp } from '../solver.js';
import type { SolverName } from '../tableaux.js';
import { combineInto, findDivergence } from './cpu-math.js';
import { OrtField } from './ort-field.js';

/** The deterministic CPU engine: field by onnxruntime-web wasm, stages in TypeScript. */
export class CpuEngine extends EngineCore implements NcaEngine {
  readonly backend = 'cpu' as const;
  private readonly plane: number;
  private state: Float32Array;
  private next: Float32Array;
  private readonly stage: Float32Array;
  private k: Float32Array[] = [];
  private dtMap!: Float32Array;

  private constructor(
    model: NcaModel,
    private readonly field: OrtField,
    options: EngineOptions,
  ) {
    super(model, options);
    this.plane = this.width * this.height;
    const n = this.channels * this.plane;
    this.state = new Float32Array(n);
    this.next = new Float32Array(n);
    this.stage = new Float32Array(n);
    this.setSolver(options.solver ?? defaultSolver(model));
    this.setDt(options.dt ?? 1);
    this.setSpacing(options.dx ?? 1, options.dy ?? 1);
    this.state.set(this.seeded());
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

  setSolver(solver: SolverName): void {
    this.plan = this.planFor(solver);
    while (this.k.length < this.plan.stages) this.k.push(new Float32Array(this.channels * this.plane));
  }

  setDt(dt: ScalarOrMap): void {
    this.alive('setDt');
    this.dtMap = expandPositive(dt, 'dt', this.width, this.height);
    this.rememberDt(dt);
  }

  setSpacing(dx: ScalarOrMap, dy: ScalarOrMap): void {
    this.alive('setSpacing');
    // Both scalars stay [1,1,1,1] tensors; if either is a map both become H x W maps,
    // since the exported graph concatenates inv_dx and inv_dy and needs equal shapes.
    const scalar = typeof dx === 'number' && typeof dy === 'number';
    const [w, h] = scalar ? [1, 1] : [this.width, this.height];
    const inverse = (v: ScalarOrMap, name: string): Float32Array =>
      expandPositive(v, name, typeof v === 'number' ? w : this.width, typeof v === 'number' ? h : this.height, (x) => 1 / x);
    this.field.setInverseSpacing(inverse(dx, 'dx'), inverse(dy, 'dy'));
  }

  step(n = 1): Promise<void> {
    this.usable('step');
    this.checkStepCount(n);
    return this.enqueue(async () => {
      await runSteps(this.plan, n, this.backendFor());
      this.stepCount += n;
      if (!this.hasDiverged) {
        const reason = findDivergence(this.state, this.divergenceBound);
        if (reason !== null) this.reportDivergence(reason, this.stepCount);
      }
    });
  }

  reset(seed?: number): Promise<void> {
    this.usable('reset');
    this.resetSeed(seed);
    return this.enqueue(() => {
      this.state.set(this.seeded());
      this.afterReset();
      return Promise.resolve();
    });
  }

  readState(): Promise<Float32Array> {
    this.usable('readState');
    return this.enqueue(() => Promise.resolve(this.state.slice()));
  }

  writeState(state: Float32Array): Promise<void> {
    this.usable('writeState');
    this.checkStateLength(state);
    const copy = state.slice();
    return this.enqueue(() => {
      this.state.set(copy);
      return Promise.resolve();
    });
  }

  /** Draws the state into a 2D canvas (scaled without smoothing when sizes differ). */
  render(canvas: HTMLCanvasElement | OffscreenCanvas, view: RenderView = { kind: 'rgb' }): void {
    this.usable('render');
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

  destroy(): void {
    if (this.isDestroyed) return;
    this.isDestroyed = true;
    this.events.clear();
    // Release after queued work finishes, so an in-flight step never sees a dead session.
    void this.idle()
      .then(() => this.field.release())
      .catch(() => undefined);
  }

  private seeded(): Float32Array {
    return seededState(this.seed, this.channels, this.height, this.width, this.model.noiseLevel);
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
}
