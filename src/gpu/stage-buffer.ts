import { EngineConfigError } from '../errors.js';
import type { StepPlan } from '../solvers/solver.js';
import type { KBuffer } from './kernels/context.js';
import type { GpuResources } from './resources.js';

/** Bytes as megabytes, for messages. */
function mb(bytes: number): string {
  return `${(bytes / 1e6).toFixed(1)} MB`;
}

/**
 * The stages' k of the WebGPU engine: one state-sized slot per stage of the largest plan
 * installed so far, in one storage buffer (the combine and error-norm kernels read any stage
 * through one binding), each slot aligned for a binding offset. Apart from the backend so that
 * the device's buffer limits are checked in one place, before any plan is queued.
 */
export class StageBuffer {
  /** Bytes between two stages' k (one state, aligned for a binding offset). */
  readonly stride: number;
  /** The largest storage buffer binding (and buffer) this device allows. */
  private readonly maxBinding: number;
  private k: KBuffer | undefined;
  /** Stage slots in `k` (0 before the first plan). */
  private stages = 0;

  /** Throws EngineConfigError when one state of the grid already exceeds the device's limits. */
  constructor(
    private readonly res: GpuResources,
    device: GPUDevice,
    private readonly bytesPerState: number,
    private readonly grid: { readonly width: number; readonly height: number },
  ) {
    const align = device.limits.minStorageBufferOffsetAlignment;
    this.stride = Math.ceil(bytesPerState / align) * align;
    this.maxBinding = Math.min(device.limits.maxStorageBufferBindingSize, device.limits.maxBufferSize);
    if (this.stride > this.maxBinding) {
      throw new EngineConfigError(
        'width',
        `a ${grid.width} x ${grid.height} grid exceeds this device's storage buffer limit (${mb(this.stride)} per state, ${mb(this.maxBinding)} allowed)`,
      );
    }
  }

  /** Throws EngineConfigError when the k buffer for `plan`'s stages would exceed maxStorageBufferBindingSize or maxBufferSize. */
  check(plan: StepPlan): void {
    const bytes = this.stride * plan.stages;
    if (bytes > this.maxBinding) {
      throw new EngineConfigError(
        'width',
        `a ${this.grid.width} x ${this.grid.height} grid is too large for ${plan.tableau.name} on this device: its ${plan.stages} stages need ${mb(bytes)} of stage derivatives in one storage buffer, the device allows ${mb(this.maxBinding)} (maxStorageBufferBindingSize, maxBufferSize)`,
      );
    }
  }

  /**
   * Makes the k buffer hold `plan`'s stages; returns the new buffer when it had to be replaced
   * (the kernels' bind groups on the old one are then stale), else undefined. Its contents
   * need not survive: a new plan forgets k[0]. It never shrinks: the larger buffer has already
   * been allocated once on this device, and a solver picked once tends to be picked again (the
   * demo's select, a comparison), so freeing the extra slots would trade a few idle state-sized
   * slots for a reallocation and new bind groups at each switch back.
   */
  reserve(plan: StepPlan): KBuffer | undefined {
    this.check(plan);
    if (plan.stages <= this.stages) return undefined;
    // The old buffer goes first, so the two are never held at once (work already submitted
    // on it still completes: WebGPU frees a destroyed buffer after that work).
    if (this.k) this.res.release(this.k.buffer);
    const usage = GPUBufferUsage.STORAGE | GPUBufferUsage.COPY_SRC | GPUBufferUsage.COPY_DST;
    const buffer = this.res.buffer(`nca stage derivatives k (${plan.stages} stages)`, this.stride * plan.stages, usage);
    this.k = { buffer, stride: this.stride, bytes: this.bytesPerState };
    this.stages = plan.stages;
    return this.k;
  }

  /** The k buffer (a plan is installed before any work). */
  get buffer(): GPUBuffer {
    if (!this.k) throw new Error('GpuBackend: no plan installed');
    return this.k.buffer;
  }
}
