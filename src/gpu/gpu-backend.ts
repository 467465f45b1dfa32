import type { DeviceLease } from '../backend.js';
import type { DeviceLostEvent, DivergedEvent, GpuErrorEvent, RenderView } from '../engine.js';
import type { EngineBackend } from '../engine-core.js';
import { DeviceLostError, EngineConfigError } from '../errors.js';
import type { NcaModel } from '../model.js';
import type { ScalarOrMap } from '../params.js';
import { runSteps, type StepBackend, type StepPlan } from '../solver.js';
import { TABLEAUX } from '../tableaux.js';
import { CheckKernel } from './kernels/check.js';
import { CombineKernel } from './kernels/combine.js';
import type { KBuffer, KernelContext } from './kernels/context.js';
import { FieldKernel } from './kernels/field.js';
import { RenderKernel } from './kernels/render.js';
import { SeedKernel } from './kernels/seed.js';
import { packState, unpackState } from './pack.js';
import { DEFAULT_TUNABLES, getPipelines, type Tunables } from './pipelines.js';
import { GpuResources } from './resources.js';
import { channelQuads } from './shader-source.js';

/**
 * How long a failed read-back waits for device.lost before it is reported as it is.
 * Chromium rejects a pending mapAsync inside destroy() but resolves device.lost later, from
 * the GPU process: 200 ms was too short on a loaded machine (the e2e tests saw it). Only a
 * read-back that fails for another reason pays this wait.
 */
const LOSS_GRACE_MS = 3000;

const MAX_STAGES = Math.max(...Object.values(TABLEAUX).map((t) => t.b.length));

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
 * The WGSL engine's state (two ping-pong state buffers, the stage input, the stages' k),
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
  private readonly field: FieldKernel;
  private readonly combine: CombineKernel;
  private readonly seeder: SeedKernel;
  private readonly checker: CheckKernel;
  private readonly renderer: RenderKernel;
  private plan!: StepPlan;
  /** Which of the two state buffers holds the current state. */
  private current = 0;
  private lost: DeviceLostError | undefined;
  private destroyed = false;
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
    const align = device.limits.minStorageBufferOffsetAlignment;
    const kStride = Math.ceil(this.bytesPerState / align) * align;
    const maxBinding = Math.min(device.limits.maxStorageBufferBindingSize, device.limits.maxBufferSize);
    if (kStride * MAX_STAGES > maxBinding) {
      throw new EngineConfigError('width', `a ${this.width} x ${this.height} grid exceeds this device's storage buffer limit`);
    }
    const tunables = grid.tunables ?? DEFAULT_TUNABLES;
    const pipelines = getPipelines(device, { channels: model.channels, hidden: model.hidden, laplacianSplit: model.laplacianSplit }, tunables);
    this.res = new GpuResources(device);
    const ctx: KernelContext = { device, pipelines, res: this.res, width: this.width, height: this.height, workgroup: tunables.workgroup };
    const S = GPUBufferUsage.STORAGE;
    const stateUsage = S | GPUBufferUsage.COPY_SRC | GPUBufferUsage.COPY_DST;
    this.states = [this.res.buffer('nca state A', this.bytesPerState, stateUsage), this.res.buffer('nca state B', this.bytesPerState, stateUsage)];
    this.stage = this.res.buffer('nca stage input', this.bytesPerState, S);
    const k: KBuffer = { buffer: this.res.buffer('nca stage derivatives k', kStride * MAX_STAGES, S), stride: kStride, bytes: this.bytesPerState };
    this.field = new FieldKernel(ctx, model, k);
    this.combine = new CombineKernel(ctx, k, 2 * MAX_STAGES);
    this.seeder = new SeedKernel(ctx, model.noiseLevel);
    this.checker = new CheckKernel(ctx, grid.divergenceBound);
    this.renderer = new RenderKernel(ctx, model.channels);
    device.addEventListener('uncapturederror', this.onError);
    void device.lost.then((info) => {
      if (this.destroyed && this.owner !== 'external') return;
      this.lost = new DeviceLostError(info.reason, info.message);
      this.hooks.devicelost({ reason: info.reason, message: info.message });
    });
  }

  setPlan(plan: StepPlan): void {
    this.combine.setPlan(plan);
    this.plan = plan;
  }

  setDt(dt: Float32Array): void {
    this.combine.setDt(dt);
  }

  setSpacing(dx: ScalarOrMap, dy: ScalarOrMap): void {
    this.field.setSpacing(dx, dy);
  }

  /** Encodes all n steps and the divergence check into one submission; the check always runs (it is cheap). */
  async run(n: number, _check: boolean): Promise<DivergedEvent['reason'] | null> {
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

  seed(seed: number): void {
    this.current = 0;
    this.seeder.run(seed, this.currentState());
  }

  async read(): Promise<Float32Array> {
    const staging = this.device.createBuffer({ label: 'nca readState staging', size: this.bytesPerState, usage: GPUBufferUsage.MAP_READ | GPUBufferUsage.COPY_DST });
    try {
      const encoder = this.device.createCommandEncoder({ label: 'nca readState' });
      encoder.copyBufferToBuffer(this.currentState(), 0, staging, 0, this.bytesPerState);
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

  /** The step plan's primitives, encoded into one compute pass. */
  private encodeBackend(pass: GPUComputePassEncoder): StepBackend {
    return {
      field: (op) => {
        this.field.encode(pass, op.input === 'stage' ? this.stage : this.currentState(), op.stage);
      },
      combine: (op, opIndex) => {
        const next = this.current === 0 ? this.states[1] : this.states[0];
        this.combine.encode(pass, opIndex, this.currentState(), op.target === 'stage' ? this.stage : next);
      },
      endStep: () => {
        this.current = 1 - this.current;
      },
    };
  }
}
