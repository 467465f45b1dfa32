// The legacy CPU engine, as it was before its rewrite (src/cpu/ at commit 49ba14b): onnxruntime-web's
// all-in-one build (its 29.5 MB .wasm, WebGPU backend included), one thread, a new input
// tensor per field evaluation, the result copied into a preallocated k, and the plain
// combination loop. Kept only for the "before" rows of `npm run bench`, which times it
// interleaved with today's engine; nothing else imports it.
import type { DivergedEvent, RenderView } from '../../src/engine/engine.js';
import type { EngineBackend } from '../../src/engine/engine-core.js';
import { seededState } from '../../src/engine/noise.js';
import { expandPositive, type ScalarOrMap } from '../../src/engine/params.js';
import { stateToRgba } from '../../src/engine/render-rgba.js';
import { EngineConfigError } from '../../src/errors.js';
import { runSteps, type StepBackend, type StepOp, type StepPlan } from '../../src/solvers/solver.js';
import { combineInto, findDivergence } from './cpu-math.js';
import type { LegacyOrtField } from './ort-field.js';

export interface CpuGrid {
  readonly channels: number;
  readonly width: number;
  readonly height: number;
  readonly noiseLevel: number;
  readonly divergenceBound: number;
}

/** The CPU engine's state and kernels: field by onnxruntime-web wasm, stages in TypeScript. */
export class LegacyCpuBackend implements EngineBackend {
  private readonly plane: number;
  private state: Float32Array;
  private next: Float32Array;
  private readonly stage: Float32Array;
  private readonly k: Float32Array[] = [];
  private plan!: StepPlan;
  private dtMap!: Float32Array;

  constructor(
    private readonly field: LegacyOrtField,
    private readonly grid: CpuGrid,
  ) {
    this.plane = grid.width * grid.height;
    const n = grid.channels * this.plane;
    this.state = new Float32Array(n);
    this.next = new Float32Array(n);
    this.stage = new Float32Array(n);
  }

  setPlan(plan: StepPlan): void {
    this.plan = plan;
    while (this.k.length < plan.stages) this.k.push(new Float32Array(this.grid.channels * this.plane));
  }

  setDt(dt: Float32Array): void {
    this.dtMap = dt;
  }

  setSpacing(dx: ScalarOrMap, dy: ScalarOrMap): void {
    // Both scalars stay [1,1,1,1] tensors; if either is a map both become H x W maps,
    // since the exported graph concatenates inv_dx and inv_dy and needs equal shapes.
    const { width, height } = this.grid;
    const scalar = typeof dx === 'number' && typeof dy === 'number';
    const [w, h] = scalar ? [1, 1] : [width, height];
    const inverse = (v: ScalarOrMap, name: string): Float32Array => expandPositive(v, name, typeof v === 'number' ? w : width, typeof v === 'number' ? h : height, (x) => 1 / x);
    this.field.setInverseSpacing(inverse(dx, 'dx'), inverse(dy, 'dy'));
  }

  // Not part of the legacy engine: added with the angle input of field.onnx
  // (docs/method.md, "Rotation and alignment of the perception"), fed as today's engine feeds it.
  setAngle(angle: ScalarOrMap): void {
    this.field.setAngle(typeof angle === 'number' ? Float32Array.of(angle) : angle);
  }

  /** The legacy engine predates blending: the bench never asks for it, and a caller that does is told so. */
  setBlendPartner(partner: unknown): Promise<void> {
    return partner === undefined ? Promise.resolve() : Promise.reject(new EngineConfigError('blend', 'the legacy bench engine cannot blend two models'));
  }

  /** Without a partner the amount changes nothing. */
  setBlendAmount(_amount: ScalarOrMap): void {}

  async run(n: number, check: boolean): Promise<DivergedEvent['reason'] | null> {
    await runSteps(this.plan, n, this.stepBackend());
    return check ? findDivergence(this.state, this.grid.divergenceBound) : null;
  }

  seed(seed: number): void {
    const { channels, height, width, noiseLevel } = this.grid;
    this.state.set(seededState(seed, channels, height, width, noiseLevel));
  }

  read(): Promise<Float32Array> {
    return Promise.resolve(this.state.slice());
  }

  write(state: Float32Array): void {
    this.state.set(state);
  }

  flush(): Promise<void> {
    return Promise.resolve();
  }

  /** Draws the state into a 2D canvas (scaled without smoothing when sizes differ). */
  render(canvas: HTMLCanvasElement | OffscreenCanvas, view: RenderView): void {
    const { channels, height, width } = this.grid;
    const rgba = stateToRgba(this.state, channels, height, width, view);
    const image = new ImageData(rgba, width, height);
    const ctx = canvas.getContext('2d') as CanvasRenderingContext2D | OffscreenCanvasRenderingContext2D | null;
    if (!ctx) throw new EngineConfigError('canvas', 'has no 2d context (is it already used for WebGPU?)');
    if (canvas.width === width && canvas.height === height) {
      ctx.putImageData(image, 0, 0);
      return;
    }
    const scratch = new OffscreenCanvas(width, height);
    scratch.getContext('2d')?.putImageData(image, 0, 0);
    ctx.imageSmoothingEnabled = false;
    ctx.drawImage(scratch, 0, 0, canvas.width, canvas.height);
  }

  // The engine before the CPU engine's rewrite had no adaptive solvers; the benchmark runs fixed-step ones only.
  attempt(): Promise<number> {
    return Promise.reject(new EngineConfigError('solver', 'the legacy CPU engine has no adaptive solvers'));
  }

  accept(): void {}

  startingFields(): Promise<{ readonly state: Float32Array; readonly k1: Float32Array }> {
    return Promise.reject(new EngineConfigError('solver', 'the legacy CPU engine has no adaptive solvers'));
  }

  fieldAfterEuler(): Promise<Float32Array> {
    return Promise.reject(new EngineConfigError('solver', 'the legacy CPU engine has no adaptive solvers'));
  }

  check(): void {}

  destroy(idle: Promise<unknown>): void {
    // Release after queued work finishes, so an in-flight step never sees a dead session.
    void idle.then(() => this.field.release()).catch(() => undefined);
  }

  private stepBackend(): StepBackend {
    const dt = this.dtMap;
    return {
      field: (op: Extract<StepOp, { kind: 'field' }>) => {
        const k = this.k[op.stage];
        if (!k) throw new RangeError(`no buffer for stage ${op.stage}`);
        return this.field.evaluate(op.input === 'state' ? this.state : this.stage, k);
      },
      combine: (op: Extract<StepOp, { kind: 'combine' }>) => {
        combineInto(op.target === 'stage' ? this.stage : this.next, this.state, dt, op.terms, this.k, this.plane);
      },
      endStep: () => {
        [this.state, this.next] = [this.next, this.state];
      },
    };
  }
}
