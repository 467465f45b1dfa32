import { startBlend } from '../engine/blend.js';
import { DEFAULT_DIVERGENCE_BOUND, type EngineEvents, type EngineOptions, type RenderView } from '../engine/engine.js';
import { EngineCore } from '../engine/engine-core.js';
import { checkGrid } from '../engine/params.js';
import type { NcaModel } from '../model/model.js';
import type { DeviceLease } from './device.js';
import { acquireDevice } from './device.js';
import { GpuBackend, type GpuHooks } from './gpu-backend.js';
import type { Tunables } from './pipelines.js';

export interface GpuEngineOptions extends EngineOptions {
  /** Use this device; the engine then never destroys it. */
  readonly device?: GPUDevice;
  /** Use a leased shared device (src/host/backend.ts); the engine gives the lease back on destroy(). */
  readonly lease?: DeviceLease;
  /** Where to request an adapter when no device is given; default navigator.gpu. */
  readonly gpu?: GPU;
  readonly tunables?: Tunables;
}

/** The WGSL engine (gpu-backend.ts): fused field kernel, stage-combination kernel, seeding, render, divergence check. */
export class GpuEngine extends EngineCore {
  readonly backend = 'webgpu' as const;
  readonly device: GPUDevice;

  private constructor(
    private readonly gpu: GpuBackend,
    readonly adapterName: string,
    model: NcaModel,
    options: GpuEngineOptions,
  ) {
    super(model, options);
    this.device = gpu.device;
    this.attach(gpu, options);
  }

  /**
   * Creates the engine on `options.device`, on `options.lease`'s shared device, or on a new
   * device of its own from `options.gpu` / navigator.gpu.
   */
  static async create(model: NcaModel, options: GpuEngineOptions): Promise<GpuEngine> {
    const lease = options.device ? undefined : options.lease;
    try {
      checkGrid(options.width, options.height);
    } catch (e) {
      lease?.release();
      throw e;
    }
    const owns = options.device === undefined && lease === undefined;
    const { device, adapterName } = options.device
      ? { device: options.device, adapterName: 'external device' }
      : lease
        ? { device: lease.device, adapterName: lease.adapterName }
        : await acquireDevice(options.gpu);
    let gpu: GpuBackend | undefined;
    // The engine exists only once the backend does; until then its events go nowhere.
    let engine: GpuEngine | undefined;
    const hooks: GpuHooks = {
      gpuerror: (e) => engine?.emit('gpuerror', e),
      devicelost: (e) => engine?.emit('devicelost', e),
    };
    try {
      const grid = { width: options.width, height: options.height, divergenceBound: options.divergenceBound ?? DEFAULT_DIVERGENCE_BOUND };
      gpu = new GpuBackend(device, owns ? 'owned' : (lease ?? 'external'), model, options.tunables ? { ...grid, tunables: options.tunables } : grid, hooks);
      engine = new GpuEngine(gpu, adapterName, model, options);
    } catch (e) {
      if (gpu) gpu.destroy(Promise.resolve());
      else if (owns) device.destroy();
      else lease?.release();
      throw e;
    }
    return startBlend(engine, options);
  }

  /** Draws into any texture with RENDER_ATTACHMENT usage (offscreen, tests). */
  renderTo(texture: GPUTexture, view: RenderView = { kind: 'rgb' }): void {
    this.usable('renderTo');
    this.gpu.renderTo(texture, view);
  }

  /** Live GPU buffers this engine owns (for leak checks). */
  get liveBuffers(): number {
    return this.gpu.liveBuffers;
  }

  private emit<K extends keyof EngineEvents>(type: K, event: EngineEvents[K]): void {
    this.events.emit(type, event);
  }
}
