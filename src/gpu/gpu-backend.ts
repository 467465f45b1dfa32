import type { DeviceLostEvent, DivergedEvent, GpuErrorEvent, RenderView } from '../engine/engine.js';
import type { EngineBackend } from '../engine/engine-core.js';
import type { ScalarOrMap } from '../engine/params.js';
import { DeviceLostError, EngineConfigError } from '../errors.js';
import type { LoadedModel } from '../load/load.js';
import type { NcaModel } from '../model/model.js';
import type { FirstStage } from '../solvers/adaptive.js';
import { PAIRS } from '../solvers/pairs.js';
import { runAttempt, runSteps, type StepBackend, type StepPlan } from '../solvers/solver.js';
import { TABLEAUX } from '../solvers/tableaux.js';
import { BlendedFieldKernels } from './blended-field.js';
import type { DeviceLease } from './device.js';
import { CheckKernel } from './kernels/check.js';
import { CombineKernel } from './kernels/combine.js';
import type { KernelContext } from './kernels/context.js';
import { ErrorNormKernel } from './kernels/error-norm.js';
import { RenderKernel } from './kernels/render.js';
import { SeedKernel } from './kernels/seed.js';
import { packState, unpackState } from './pack.js';
import { DEFAULT_TUNABLES, getPipelines, type Tunables } from './pipelines.js';
import { GpuResources } from './resources.js';
import { channelQuads } from './shader-source.js';
import { StageBuffer } from './stage-buffer.js';

/**
 * How long a failed read-back waits for device.lost before it is reported as it is.
 * Chromium rejects a pending mapAsync inside destroy() but resolves device.lost later, from
 * the GPU process: 200 ms was too short on a loaded machine (the e2e tests saw it). Only a
 * read-back that fails for another reason pays this wait.
 */
const LOSS_GRACE_MS = 3000;

/** The most stages of any solver: sizes only the combine kernel's uniform slots (256 bytes each), not k. */
const MAX_STAGES = Math.max(...[...Object.values(TABLEAUX), ...Object.values(PAIRS).map((p) => p.tableau)].map((t) => t.b.length));

export interface GpuGrid {
  readonly width: number;
  readonly height: number;
  readonly divergenceBound: number;
  readonly tunables?: Tunables;
}

/** Where the backend reports what the device tells it (the engine's events). */
export interface GpuHooks {
  readonly gpuerror: (event: GpuErrorEvent) => void;
  readonly devicelost: (event: DeviceLostEvent) => void;
}

/**
 * The WGSL engine's state (two ping-pong state buffers, the stage input, the stages' k: as
 * many slots as the largest installed plan has stages),
 * composed of one module per kernel (src/gpu/kernels/): field, combine, seed, check, render.
 */
export class GpuBackend implements EngineBackend {
  private readonly res: GpuResources;
  private readonly channels: number;
  private readonly width: number;
  private readonly height: number;
  private readonly bytesPerState: number;
  private readonly states: readonly [GPUBuffer, GPUBuffer];
  private readonly stage: GPUBuffer;
  private readonly field: BlendedFieldKernels;
  private readonly combine: CombineKernel;
  private readonly seeder: SeedKernel;
  private readonly checker: CheckKernel;
  private readonly renderer: RenderKernel;
  private readonly errorNorm: ErrorNormKernel;
  /** The stages' k, one slot per stage of the largest plan installed so far (setPlan grows it). */
  private readonly k: StageBuffer;
  /**
   * An FSAL pair's last k, copied out by each attempt (a copy within one buffer is not
   * allowed); it goes to k[0] when EngineCore says f(state) is in the last stage.
   */
  private readonly fsalK: GPUBuffer;
  private plan!: StepPlan;
  /** The caller's dt map (an adaptive attempt overwrites the GPU copy with its own step size). */
  private userDt: Float32Array | undefined;
  private dtIsUser = true;
  /** Which of the two state buffers holds the current state. */
  private current = 0;
  private lost: DeviceLostError | undefined;
  private destroyed = false;
  /**
   * device.lost settles only when the device goes, so a handler on it holds whatever it names for
   * the device's whole life. On a shared or external device, which outlives many engines, it
   * reaches this backend only through here, and destroy() empties it: a destroyed engine is
   * then garbage (it was not, each one kept about 17 kB of JS heap on a long-lived device).
   */
  private readonly lostWatch: { backend: GpuBackend | undefined };
  private readonly contexts = new WeakMap<object, { context: GPUCanvasContext; format: GPUTextureFormat }>();
  private readonly onError = (e: Event): void => {
    const err = (e as GPUUncapturedErrorEvent).error;
    this.hooks.gpuerror({ message: err?.message ?? 'unknown GPU error' });
  };

  /**
   * `owner`: 'owned' (the backend destroys the device), a lease on the shared device (given
   * back on destroy), or 'external' (the caller's device, left alive).
   */
  constructor(
    readonly device: GPUDevice,
    private readonly owner: 'owned' | 'external' | DeviceLease,
    model: NcaModel,
    grid: GpuGrid,
    private readonly hooks: GpuHooks,
  ) {
    this.channels = model.channels;
    this.width = grid.width;
    this.height = grid.height;
    this.bytesPerState = this.width * this.height * channelQuads(model.channels) * 16;
    this.res = new GpuResources(device);
    // One state must fit whatever the solver (the k buffer for the solver's stages is checked by checkPlan).
    this.k = new StageBuffer(this.res, device, this.bytesPerState, grid);
    const tunables = grid.tunables ?? DEFAULT_TUNABLES;
    const pipelines = getPipelines(device, { channels: model.channels, hidden: model.hidden, laplacianSplit: model.laplacianSplit }, tunables);
    const ctx: KernelContext = { device, pipelines, res: this.res, width: this.width, height: this.height, workgroup: tunables.workgroup };
    const S = GPUBufferUsage.STORAGE;
    const stateUsage = S | GPUBufferUsage.COPY_SRC | GPUBufferUsage.COPY_DST;
    this.states = [this.res.buffer('nca state A', this.bytesPerState, stateUsage), this.res.buffer('nca state B', this.bytesPerState, stateUsage)];
    this.stage = this.res.buffer('nca stage input', this.bytesPerState, S);
    this.fsalK = this.res.buffer('nca fsal k', this.bytesPerState, GPUBufferUsage.COPY_SRC | GPUBufferUsage.COPY_DST);
    this.field = new BlendedFieldKernels(ctx, model, tunables, this.bytesPerState);
    this.combine = new CombineKernel(ctx, this.k.stride, 2 * MAX_STAGES);
    this.seeder = new SeedKernel(ctx, model.noiseLevel);
    this.checker = new CheckKernel(ctx, grid.divergenceBound);
    this.renderer = new RenderKernel(ctx, model.channels);
    this.errorNorm = new ErrorNormKernel(ctx, this.k.stride, model.channels * this.width * this.height);
    device.addEventListener('uncapturederror', this.onError);
    const watch: { backend: GpuBackend | undefined } = { backend: this };
    this.lostWatch = watch;
    void device.lost.then((info) => watch.backend?.deviceLost(info));
  }

  /** A loss while the engine lives (after destroy() nothing is reported, whoever's device it was). */
  private deviceLost(info: GPUDeviceLostInfo): void {
    this.lost = new DeviceLostError(info.reason, info.message);
    this.hooks.devicelost({ reason: info.reason, message: info.message });
  }

  /**
   * Throws EngineConfigError when the k buffer for `plan`'s stages would exceed the device's
   * maxStorageBufferBindingSize or maxBufferSize (EngineCore asks at creation and at setSolver,
   * before queueing the plan).
   */
  checkPlan(plan: StepPlan): void {
    this.k.check(plan);
  }

  setPlan(plan: StepPlan): void {
    const k = this.k.reserve(plan);
    if (k) {
      this.field.setK(k);
      this.combine.setK(k);
      this.errorNorm.setK(k);
    }
    this.combine.setPlan(plan);
    if (plan.adaptive) this.errorNorm.setTerms(plan.adaptive.error);
    this.plan = plan;
  }

  setDt(dt: Float32Array): void {
    this.userDt = dt;
    this.combine.setDt(dt);
    this.dtIsUser = true;
  }

  setSpacing(dx: ScalarOrMap, dy: ScalarOrMap): void {
    this.field.setSpacing(dx, dy);
  }

  setAngle(angle: ScalarOrMap): void {
    this.field.setAngle(angle);
  }

  /** The partner's weights go to the device now; its pipelines are compiled on first use (cached per device). */
  setBlendPartner(partner: LoadedModel | undefined): Promise<void> {
    this.field.setPartner(partner?.model);
    return Promise.resolve();
  }

  setBlendAmount(amount: ScalarOrMap): void {
    this.field.setAmount(amount);
  }

  /** Encodes all n steps and the divergence check into one submission; the check always runs (it is cheap). */
  async run(n: number, _check: boolean): Promise<DivergedEvent['reason'] | null> {
    if (n > 0) {
      if (!this.dtIsUser && this.userDt) this.combine.setDt(this.userDt);
      this.dtIsUser = true;
    }
    const encoder = this.device.createCommandEncoder({ label: `nca step x${n}` });
    this.checker.clear(encoder);
    const pass = encoder.beginComputePass({ label: 'nca steps' });
    // The backend never returns a promise, so this runs synchronously.
    void runSteps(this.plan, n, this.encodeBackend(pass));
    this.checker.encode(pass, this.currentState());
    pass.end();
    this.checker.copyOut(encoder);
    this.device.queue.submit([encoder.finish()]);
    try {
      return await this.checker.read();
    } catch (e) {
      throw await this.lossOr(e);
    }
  }

  /**
   * One attempt of the adaptive plan in one submission: the stages (k[0] skipped when known),
   * the error norm's two reduction passes and, for an FSAL pair, a copy of the last k; then
   * one float read back. The state buffer is untouched, the proposal is in the other one.
   */
  async attempt(h: number, rtol: number, atol: number, first: FirstStage): Promise<number> {
    const adaptive = this.plan.adaptive;
    if (!adaptive) throw new EngineConfigError('solver', 'attempt() needs an adaptive solver');
    this.setStepDt(h);
    this.errorNorm.setStep(h, rtol, atol);
    const encoder = this.encoder(`nca attempt dt ${h}`, first);
    const pass = encoder.beginComputePass({ label: 'nca attempt' });
    void runAttempt(this.plan, this.encodeBackend(pass), first === 'none' ? 0 : 1);
    this.errorNorm.encode(pass, this.currentState(), this.nextState());
    pass.end();
    if (adaptive.fsal) encoder.copyBufferToBuffer(this.k.buffer, (this.plan.stages - 1) * this.k.stride, this.fsalK, 0, this.bytesPerState);
    this.errorNorm.copyOut(encoder);
    this.device.queue.submit([encoder.finish()]);
    try {
      return await this.errorNorm.read();
    } catch (e) {
      throw await this.lossOr(e);
    }
  }

  accept(): void {
    this.current = 1 - this.current;
  }

  async startingFields(first: FirstStage): Promise<{ readonly state: Float32Array; readonly k1: Float32Array }> {
    const encoder = this.encoder('nca k1', first);
    if (first === 'none') {
      const pass = encoder.beginComputePass({ label: 'nca k1' });
      this.field.encode(pass, this.currentState(), 0);
      pass.end();
    }
    this.device.queue.submit([encoder.finish()]);
    const state = await this.readPacked(this.currentState(), 0);
    const k1 = await this.readPacked(this.k.buffer, 0);
    return { state, k1 };
  }

  async fieldAfterEuler(h: number): Promise<Float32Array> {
    this.setStepDt(h);
    const encoder = this.device.createCommandEncoder({ label: 'nca trial step' });
    const pass = encoder.beginComputePass({ label: 'nca trial step' });
    this.combine.encodeEuler(pass, this.currentState(), this.stage);
    this.field.encode(pass, this.stage, 1);
    pass.end();
    this.device.queue.submit([encoder.finish()]);
    return this.readPacked(this.k.buffer, this.k.stride);
  }

  seed(seed: number): void {
    this.current = 0;
    this.seeder.run(seed, this.currentState());
  }

  read(): Promise<Float32Array> {
    return this.readPacked(this.currentState(), 0);
  }

  /** One state-sized region of a buffer, unpacked to C x H x W. */
  private async readPacked(source: GPUBuffer, offset: number): Promise<Float32Array> {
    const staging = this.device.createBuffer({ label: 'nca readState staging', size: this.bytesPerState, usage: GPUBufferUsage.MAP_READ | GPUBufferUsage.COPY_DST });
    try {
      const encoder = this.device.createCommandEncoder({ label: 'nca readState' });
      encoder.copyBufferToBuffer(source, offset, staging, 0, this.bytesPerState);
      this.device.queue.submit([encoder.finish()]);
      try {
        await staging.mapAsync(GPUMapMode.READ);
      } catch (e) {
        throw await this.lossOr(e);
      }
      const packed = new Float32Array(staging.getMappedRange().slice(0));
      staging.unmap();
      return unpackState(packed, this.channels, this.width * this.height);
    } finally {
      staging.destroy();
    }
  }

  write(state: Float32Array): void {
    this.device.queue.writeBuffer(this.currentState(), 0, packState(state, this.channels, this.width * this.height));
  }

  flush(): Promise<void> {
    return this.device.queue.onSubmittedWorkDone();
  }

  /** Draws into a canvas through a 'webgpu' context (configured on first use). */
  render(canvas: HTMLCanvasElement | OffscreenCanvas, view: RenderView): void {
    let entry = this.contexts.get(canvas);
    if (!entry) {
      const context = canvas.getContext('webgpu') as GPUCanvasContext | null;
      if (!context) throw new EngineConfigError('canvas', 'has no webgpu context (is it already used for 2d?)');
      const gpu = (globalThis as { navigator?: { gpu?: GPU } }).navigator?.gpu;
      const format = gpu?.getPreferredCanvasFormat() ?? 'rgba8unorm';
      context.configure({ device: this.device, format, alphaMode: 'opaque' });
      entry = { context, format };
      this.contexts.set(canvas, entry);
    }
    this.renderTo(entry.context.getCurrentTexture(), view);
  }

  /** Draws into any texture with RENDER_ATTACHMENT usage (offscreen, tests). */
  renderTo(texture: GPUTexture, view: RenderView): void {
    this.renderer.run(texture, view, this.currentState());
  }

  check(): void {
    if (this.lost) throw this.lost;
  }

  /** Frees every buffer at once (an in-flight step's read-back then fails); a device passed in stays alive. */
  destroy(_idle: Promise<unknown>): void {
    if (this.destroyed) return;
    this.destroyed = true;
    this.lostWatch.backend = undefined;
    this.device.removeEventListener('uncapturederror', this.onError);
    this.res.destroyAll();
    if (this.owner === 'owned') this.device.destroy();
    else if (this.owner !== 'external') this.owner.release();
  }

  /**
   * A read-back that fails because the device is going away rejects (AbortError) before
   * device.lost resolves; waiting a moment for the loss lets it fail as the DeviceLostError
   * every later call throws, so a host sees one kind of failure for one loss.
   */
  private async lossOr(error: unknown): Promise<unknown> {
    if (this.destroyed) return error;
    let stop = (): void => {};
    const late = new Promise<undefined>((resolve) => {
      const timer = setTimeout(() => resolve(undefined), LOSS_GRACE_MS);
      stop = () => clearTimeout(timer);
    });
    const info = await Promise.race([this.device.lost, late]);
    stop();
    if (!info) return error;
    return this.lost ?? new DeviceLostError(info.reason, info.message);
  }

  /** Live GPU buffers this backend owns (for leak checks). */
  get liveBuffers(): number {
    return this.res.live;
  }

  private currentState(): GPUBuffer {
    return this.current === 0 ? this.states[0] : this.states[1];
  }

  private nextState(): GPUBuffer {
    return this.current === 0 ? this.states[1] : this.states[0];
  }

  /** A command encoder that first puts an accepted FSAL step's last k into k[0]. */
  private encoder(label: string, first: FirstStage): GPUCommandEncoder {
    const encoder = this.device.createCommandEncoder({ label });
    if (first === 'last') encoder.copyBufferToBuffer(this.fsalK, 0, this.k.buffer, 0, this.bytesPerState);
    return encoder;
  }

  /** The dt map as one step size for the whole grid (an adaptive attempt's). */
  private setStepDt(h: number): void {
    this.combine.setDt(new Float32Array(this.width * this.height).fill(h));
    this.dtIsUser = false;
  }

  /** The step plan's primitives, encoded into one compute pass. */
  private encodeBackend(pass: GPUComputePassEncoder): StepBackend {
    return {
      field: (op) => {
        const input = op.input === 'stage' ? this.stage : op.input === 'next' ? this.nextState() : this.currentState();
        this.field.encode(pass, input, op.stage);
      },
      combine: (op, opIndex) => {
        this.combine.encode(pass, opIndex, this.currentState(), op.target === 'stage' ? this.stage : this.nextState());
      },
      endStep: () => {
        this.current = 1 - this.current;
      },
    };
  }
}
