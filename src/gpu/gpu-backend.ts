import type { DeviceLease } from '../backend.js';
import type { DeviceLostEvent, DivergedEvent, GpuErrorEvent, RenderView } from '../engine.js';
import type { EngineBackend } from '../engine-core.js';
import { DeviceLostError, EngineConfigError } from '../errors.js';
import type { NcaModel } from '../model.js';
import { expandPositive, type ScalarOrMap } from '../params.js';
import { viewChannel } from '../render-rgba.js';
import { runSteps, type StepBackend, type StepPlan } from '../solver.js';
import { TABLEAUX } from '../tableaux.js';
import { encodeParams, entries, MAX_COMBINE_TERMS } from './layout.js';
import { interleave2, packState, packW1, packW2t, unpackState } from './pack.js';
import { DEFAULT_TUNABLES, getPipelines, type KernelPipelines, type Tunables } from './pipelines.js';
import { GpuResources } from './resources.js';
import { channelQuads } from './shader-source.js';

const MAX_STAGES = Math.max(...Object.values(TABLEAUX).map((t) => t.b.length));
// Uniform blocks of the combine ops share one buffer, one 256-byte slot each
// (minUniformBufferOffsetAlignment is at most 256).
const UNIFORM_SLOT = 256;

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

/** The WGSL engine's state and kernels: fused field kernel, stage-combination kernel, seeding, render, divergence check. */
export class GpuBackend implements EngineBackend {
  private readonly res: GpuResources;
  private readonly pipelines: KernelPipelines;
  private readonly channels: number;
  private readonly width: number;
  private readonly height: number;
  private readonly bytesPerState: number;
  /** Distance between the stages' k in the k buffer, in vec4 (binding offsets must be aligned). */
  private readonly kStride: number;
  private readonly buffers: {
    readonly states: readonly [GPUBuffer, GPUBuffer];
    readonly stage: GPUBuffer;
    readonly k: GPUBuffer;
    readonly w1: GPUBuffer;
    readonly b1: GPUBuffer;
    readonly w2t: GPUBuffer;
    readonly spacing: GPUBuffer;
    readonly dt: GPUBuffer;
    readonly fieldParams: GPUBuffer;
    readonly combineParams: GPUBuffer;
    readonly seedParams: GPUBuffer;
    readonly checkParams: GPUBuffer;
    readonly renderParams: GPUBuffer;
    readonly flag: GPUBuffer;
    readonly flagRead: GPUBuffer;
  };
  private plan!: StepPlan;
  /** Uniform slot of each combine op of the plan, by op index. */
  private combineSlots: number[] = [];
  private readonly tunables: Tunables;
  private bindGroups = new Map<string, GPUBindGroup>();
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
    private readonly model: NcaModel,
    grid: GpuGrid,
    private readonly hooks: GpuHooks,
  ) {
    this.channels = model.channels;
    this.width = grid.width;
    this.height = grid.height;
    const c4 = channelQuads(model.channels);
    const cells = this.width * this.height;
    this.bytesPerState = cells * c4 * 16;
    const align = device.limits.minStorageBufferOffsetAlignment;
    this.kStride = (Math.ceil(this.bytesPerState / align) * align) / 16;
    const maxBinding = Math.min(device.limits.maxStorageBufferBindingSize, device.limits.maxBufferSize);
    if (this.kStride * 16 * MAX_STAGES > maxBinding) {
      throw new EngineConfigError('width', `a ${this.width} x ${this.height} grid exceeds this device's storage buffer limit`);
    }
    this.tunables = grid.tunables ?? DEFAULT_TUNABLES;
    this.pipelines = getPipelines(device, { channels: model.channels, hidden: model.hidden, laplacianSplit: model.laplacianSplit }, this.tunables);
    this.res = new GpuResources(device);
    const S = GPUBufferUsage.STORAGE;
    const U = GPUBufferUsage.UNIFORM | GPUBufferUsage.COPY_DST;
    const res = this.res;
    this.buffers = {
      states: [
        res.buffer('nca state A', this.bytesPerState, S | GPUBufferUsage.COPY_SRC | GPUBufferUsage.COPY_DST),
        res.buffer('nca state B', this.bytesPerState, S | GPUBufferUsage.COPY_SRC | GPUBufferUsage.COPY_DST),
      ],
      stage: res.buffer('nca stage input', this.bytesPerState, S),
      k: res.buffer('nca stage derivatives k', this.kStride * 16 * MAX_STAGES, S),
      w1: res.data('nca w1', packW1(model), S),
      b1: res.data('nca b1', model.b1, S),
      w2t: res.data('nca w2t', packW2t(model), S),
      spacing: res.buffer('nca inverse spacing', cells * 8, S | GPUBufferUsage.COPY_DST),
      dt: res.buffer('nca dt map', cells * 4, S | GPUBufferUsage.COPY_DST),
      fieldParams: res.buffer('nca field params', 16, U),
      combineParams: res.buffer('nca combine params', UNIFORM_SLOT * (2 * MAX_STAGES), U),
      seedParams: res.buffer('nca seed params', 16, U),
      checkParams: res.buffer('nca check params', 16, U),
      renderParams: res.buffer('nca render params', 32, U),
      flag: res.buffer('nca divergence flag', 4, S | GPUBufferUsage.COPY_SRC | GPUBufferUsage.COPY_DST),
      flagRead: res.buffer('nca divergence flag readback', 4, GPUBufferUsage.MAP_READ | GPUBufferUsage.COPY_DST),
    };
    const q = device.queue;
    q.writeBuffer(this.buffers.fieldParams, 0, encodeParams('field', { width: this.width, height: this.height }));
    q.writeBuffer(this.buffers.checkParams, 0, encodeParams('check', { width: this.width, height: this.height, bound: grid.divergenceBound }));
    device.addEventListener('uncapturederror', this.onError);
    void device.lost.then((info) => {
      if (this.destroyed && this.owner !== 'external') return;
      this.lost = new DeviceLostError(info.reason, info.message);
      this.hooks.devicelost({ reason: info.reason, message: info.message });
    });
  }

  setPlan(plan: StepPlan): void {
    let slot = 0;
    const slots: number[] = [];
    for (const op of plan.ops) {
      slots.push(slot);
      if (op.kind !== 'combine') continue;
      if (op.terms.length > MAX_COMBINE_TERMS) throw new EngineConfigError('solver', `more than ${MAX_COMBINE_TERMS} terms in one combination`);
      const coef = Array.from({ length: MAX_COMBINE_TERMS }, (_, t) => op.terms[t]?.coef ?? 0);
      const stage = Array.from({ length: MAX_COMBINE_TERMS }, (_, t) => op.terms[t]?.stage ?? 0);
      const params = encodeParams('combine', { width: this.width, height: this.height, n_terms: op.terms.length, k_stride: this.kStride, coef, stage });
      this.device.queue.writeBuffer(this.buffers.combineParams, slot * UNIFORM_SLOT, params);
      slot++;
    }
    this.plan = plan;
    this.combineSlots = slots;
    // Bind groups name combine slots by op index, which changes with the plan.
    this.bindGroups.clear();
  }

  setDt(dt: Float32Array): void {
    this.device.queue.writeBuffer(this.buffers.dt, 0, dt);
  }

  setSpacing(dx: ScalarOrMap, dy: ScalarOrMap): void {
    const inv = (v: ScalarOrMap, name: string): Float32Array => expandPositive(v, name, this.width, this.height, (x) => 1 / x);
    this.device.queue.writeBuffer(this.buffers.spacing, 0, interleave2(inv(dx, 'dx'), inv(dy, 'dy')));
  }

  /** Encodes all n steps and the divergence check into one submission; the check always runs (it is cheap). */
  async run(n: number, _check: boolean): Promise<DivergedEvent['reason'] | null> {
    const encoder = this.device.createCommandEncoder({ label: `nca step x${n}` });
    encoder.clearBuffer(this.buffers.flag);
    const pass = encoder.beginComputePass({ label: 'nca steps' });
    // The backend never returns a promise, so this runs synchronously.
    void runSteps(this.plan, n, this.encodeBackend(pass));
    this.dispatch(pass, 'check', this.group('check', this.current));
    pass.end();
    encoder.copyBufferToBuffer(this.buffers.flag, 0, this.buffers.flagRead, 0, 4);
    this.device.queue.submit([encoder.finish()]);
    await this.buffers.flagRead.mapAsync(GPUMapMode.READ);
    const flag = new Uint32Array(this.buffers.flagRead.getMappedRange())[0] ?? 0;
    this.buffers.flagRead.unmap();
    if (flag === 0) return null;
    return flag & 1 ? 'nonfinite' : 'overflow';
  }

  seed(seed: number): void {
    this.current = 0;
    this.device.queue.writeBuffer(this.buffers.seedParams, 0, encodeParams('seed', { width: this.width, height: this.height, seed, noise_level: this.model.noiseLevel }));
    const encoder = this.device.createCommandEncoder({ label: 'nca seed' });
    const pass = encoder.beginComputePass({ label: 'nca seed pass' });
    this.dispatch(pass, 'seed', this.group('seed', 0));
    pass.end();
    this.device.queue.submit([encoder.finish()]);
  }

  async read(): Promise<Float32Array> {
    const staging = this.device.createBuffer({ label: 'nca readState staging', size: this.bytesPerState, usage: GPUBufferUsage.MAP_READ | GPUBufferUsage.COPY_DST });
    try {
      const encoder = this.device.createCommandEncoder({ label: 'nca readState' });
      encoder.copyBufferToBuffer(this.currentState(), 0, staging, 0, this.bytesPerState);
      this.device.queue.submit([encoder.finish()]);
      await staging.mapAsync(GPUMapMode.READ);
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
    const channel = viewChannel(view, this.channels);
    const params = encodeParams('render', {
      width: this.width,
      height: this.height,
      mode: view.kind === 'rgb' ? 0 : 1,
      channel,
      target_width: texture.width,
      target_height: texture.height,
    });
    this.device.queue.writeBuffer(this.buffers.renderParams, 0, params);
    const encoder = this.device.createCommandEncoder({ label: 'nca render' });
    const pass = encoder.beginRenderPass({
      label: 'nca render pass',
      colorAttachments: [{ view: texture.createView({ label: 'nca render target view' }), loadOp: 'clear', storeOp: 'store', clearValue: [0, 0, 0, 1] }],
    });
    pass.setPipeline(this.pipelines.render(texture.format));
    pass.setBindGroup(0, this.group('render', this.current));
    pass.draw(3);
    pass.end();
    this.device.queue.submit([encoder.finish()]);
  }

  check(): void {
    if (this.lost) throw this.lost;
  }

  /** Frees every buffer at once (an in-flight step's read-back then fails); a device passed in stays alive. */
  destroy(_idle: Promise<unknown>): void {
    if (this.destroyed) return;
    this.destroyed = true;
    this.device.removeEventListener('uncapturederror', this.onError);
    this.bindGroups.clear();
    this.res.destroyAll();
    if (this.owner === 'owned') this.device.destroy();
    else if (this.owner !== 'external') this.owner.release();
  }

  /** Live GPU buffers this backend owns (for leak checks). */
  get liveBuffers(): number {
    return this.res.live;
  }

  private currentState(): GPUBuffer {
    return this.current === 0 ? this.buffers.states[0] : this.buffers.states[1];
  }

  private encodeBackend(pass: GPUComputePassEncoder): StepBackend {
    return {
      field: (op, opIndex) => {
        this.dispatch(pass, 'field', this.group('field', this.current, opIndex, op.input === 'stage' ? 'stage' : 'state', op.stage));
      },
      combine: (op, opIndex) => {
        this.dispatch(pass, 'combine', this.group('combine', this.current, this.combineSlots[opIndex] ?? 0, op.target));
      },
      endStep: () => {
        this.current = 1 - this.current;
      },
    };
  }

  private dispatch(pass: GPUComputePassEncoder, kernel: 'field' | 'combine' | 'seed' | 'check', group: GPUBindGroup): void {
    const [wx, wy] = this.tunables.workgroup;
    pass.setPipeline(this.pipelines.compute(kernel));
    pass.setBindGroup(0, group);
    pass.dispatchWorkgroups(Math.ceil(this.width / wx), Math.ceil(this.height / wy));
  }

  /** Bind groups are immutable, so each distinct (kernel, parity, op) one is made once. */
  private group(kernel: 'field' | 'combine' | 'seed' | 'check' | 'render', parity: number, slot = 0, which = '', stage = 0): GPUBindGroup {
    const key = `${kernel}:${parity}:${slot}:${which}:${stage}`;
    const cached = this.bindGroups.get(key);
    if (cached) return cached;
    const b = this.buffers;
    const cur = b.states[parity] ?? b.states[0];
    const other = b.states[1 - parity] ?? b.states[1];
    const whole = (buffer: GPUBuffer): GPUBufferBinding => ({ buffer });
    let resources: GPUBindGroupEntry[];
    switch (kernel) {
      case 'field':
        resources = entries('field', {
          params: whole(b.fieldParams),
          state: whole(which === 'stage' ? b.stage : cur),
          w1: whole(b.w1),
          b1: whole(b.b1),
          w2t: whole(b.w2t),
          spacing: whole(b.spacing),
          k_out: { buffer: b.k, offset: stage * this.kStride * 16, size: this.bytesPerState },
        });
        break;
      case 'combine':
        resources = entries('combine', {
          params: { buffer: b.combineParams, offset: slot * UNIFORM_SLOT, size: 80 },
          base: whole(cur),
          k: whole(b.k),
          dt: whole(b.dt),
          out: whole(which === 'stage' ? b.stage : other),
        });
        break;
      case 'seed':
        resources = entries('seed', { params: whole(b.seedParams), state: whole(cur) });
        break;
      case 'check':
        resources = entries('check', { params: whole(b.checkParams), state: whole(cur), flag: whole(b.flag) });
        break;
      case 'render':
        resources = entries('render', { params: whole(b.renderParams), state: whole(cur) });
        break;
    }
    const group = this.device.createBindGroup({ label: `nca ${key}`, layout: this.pipelines.layouts[kernel], entries: resources });
    this.bindGroups.set(key, group);
    return group;
  }
}
