import type { DivergedEvent, RenderView } from '../engine/engine.js';
import type { EngineBackend } from '../engine/engine-core.js';
import { seededState } from '../engine/noise.js';
import { expandPositive, type ScalarOrMap } from '../engine/params.js';
import { stateToRgba } from '../engine/render-rgba.js';
import { EngineConfigError, OnnxMissingError } from '../errors.js';
import type { LoadedModel } from '../load/load.js';
import type { FirstStage } from '../solvers/adaptive.js';
import { runAttempt, runSteps, type StepBackend, type StepOp, type StepPlan } from '../solvers/solver.js';
import type { BlendedOrtField } from './blended-field.js';
import { combineInto, errorNorm, findDivergence } from './cpu-math.js';
import { OrtField } from './ort-field.js';

export interface CpuGrid {
  readonly channels: number;
  readonly width: number;
  readonly height: number;
  readonly noiseLevel: number;
  readonly divergenceBound: number;
}

/**
 * The CPU engine's state and kernels: field by onnxruntime-web wasm, stages in TypeScript.
 * Per field evaluation the only copies are onnxruntime's own (the input into wasm memory,
 * the result out of it); the result is used as k as it is, and the state, next and stage
 * buffers are made once (each wrapped by one input tensor, ort-field.ts).
 */
export class CpuBackend implements EngineBackend {
  private readonly plane: number;
  private state: Float32Array;
  private next: Float32Array;
  private readonly stage: Float32Array;
  /** k[i] = f(stage input i): the arrays onnxruntime returns, kept as they are (no copy). */
  private readonly k: Float32Array[] = [];
  private plan!: StepPlan;
  private dtMap!: Float32Array;

  constructor(
    private readonly field: BlendedOrtField,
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

  setAngle(angle: ScalarOrMap): void {
    // A scalar stays a [1,1,1,1] tensor (the graph broadcasts it); a map is already a float32 copy.
    this.field.setAngle(typeof angle === 'number' ? Float32Array.of(angle) : angle);
  }

  checkBlendPartner(partner: LoadedModel): void {
    if (!partner.onnx) throw new OnnxMissingError(`the partner model ${partner.model.name} has no field.onnx, which the CPU engine needs to blend it`);
  }

  setBlendPartner(partner: LoadedModel | undefined): Promise<void> {
    const { channels, height, width } = this.grid;
    const onnx = partner?.onnx;
    // checkBlendPartner has refused a partner without field.onnx; the page's thread count holds for every session.
    return this.field.setPartner(onnx && (() => OrtField.create(onnx, channels, height, width, this.field.threads.count)));
  }

  setBlendAmount(amount: ScalarOrMap): void {
    this.field.setAmount(amount);
  }

  async run(n: number, check: boolean): Promise<DivergedEvent['reason'] | null> {
    await runSteps(this.plan, n, this.stepBackend(this.dtMap));
    return check ? findDivergence(this.state, this.grid.divergenceBound) : null;
  }

  /** One attempt of the adaptive plan: the stages into 'next' (k[0] kept when known), then the error norm in TypeScript. */
  async attempt(h: number, rtol: number, atol: number, first: FirstStage): Promise<number> {
    const adaptive = this.plan.adaptive;
    if (!adaptive) throw new EngineConfigError('solver', 'attempt() needs an adaptive solver');
    this.takeLastStage(first);
    await runAttempt(this.plan, this.stepBackend(this.stepDt(h)), first === 'none' ? 0 : 1);
    return errorNorm(adaptive.error, this.k, h, this.state, this.next, rtol, atol);
  }

  accept(): void {
    [this.state, this.next] = [this.next, this.state];
  }

  async startingFields(first: FirstStage): Promise<{ readonly state: Float32Array; readonly k1: Float32Array }> {
    this.takeLastStage(first);
    if (first === 'none') this.k[0] = await this.field.evaluate(this.state);
    return { state: this.state.slice(), k1: (this.k[0] as Float32Array).slice() };
  }

  async fieldAfterEuler(h: number): Promise<Float32Array> {
    combineInto(this.stage, this.state, this.stepDt(h), [{ stage: 0, coef: 1 }], this.k, this.plane);
    return (await this.field.evaluate(this.stage)).slice();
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

  check(): void {}

  destroy(idle: Promise<unknown>): void {
    // Release after queued work finishes, so an in-flight step never sees a dead session.
    void idle.then(() => this.field.release()).catch(() => undefined);
  }

  /** An accepted FSAL step's last k is the new state's k[0] (the array itself: k[last] is rewritten by the next attempt, not in place). */
  private takeLastStage(first: FirstStage): void {
    if (first === 'last') this.k[0] = this.k[this.plan.stages - 1] as Float32Array;
  }

  /** One step size for the whole grid, as a dt map. */
  private stepDt(h: number): Float32Array {
    return new Float32Array(this.plane).fill(h);
  }

  private stepBackend(dt: Float32Array): StepBackend {
    return {
      field: async (op: Extract<StepOp, { kind: 'field' }>) => {
        this.k[op.stage] = await this.field.evaluate(op.input === 'state' ? this.state : op.input === 'next' ? this.next : this.stage);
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
