import { paramsSize } from '../layout.js';
import type { KernelPipelines } from '../pipelines.js';
import type { GpuResources } from '../resources.js';
import type { KernelName } from './registry.js';

/** What every kernel module needs: the device, the cached pipelines, the engine's resources and the grid. */
export interface KernelContext {
  readonly device: GPUDevice;
  readonly pipelines: KernelPipelines;
  readonly res: GpuResources;
  readonly width: number;
  readonly height: number;
  readonly workgroup: readonly [number, number];
}

/**
 * The derivative buffer: the stages' k, `stride` bytes apart (a binding offset must be
 * aligned). The backend replaces it by a larger one when a plan with more stages is
 * installed (the stride stays), through each kernel's setK.
 */
export interface KBuffer {
  readonly buffer: GPUBuffer;
  readonly stride: number;
  /** Bytes of one state (C4 vec4 per cell). */
  readonly bytes: number;
}

/** One invocation per cell. */
export function dispatchCells(ctx: KernelContext, pass: GPUComputePassEncoder, pipeline: GPUComputePipeline, group: GPUBindGroup): void {
  const [wx, wy] = ctx.workgroup;
  pass.setPipeline(pipeline);
  pass.setBindGroup(0, group);
  pass.dispatchWorkgroups(Math.ceil(ctx.width / wx), Math.ceil(ctx.height / wy));
}

/**
 * Bind groups are immutable, so each distinct set of bound buffers (and offsets) gets one,
 * made on first use. Keys are the buffers and numbers that vary between a kernel's uses.
 */
export class BindGroupCache {
  private readonly groups = new Map<string, GPUBindGroup>();
  private readonly ids = new Map<GPUBuffer, number>();

  get(parts: readonly (GPUBuffer | number)[], make: () => GPUBindGroup): GPUBindGroup {
    const key = parts.map((p) => (typeof p === 'number' ? `n${p}` : `b${this.id(p)}`)).join(':');
    let g = this.groups.get(key);
    if (!g) {
      g = make();
      this.groups.set(key, g);
    }
    return g;
  }

  /** Forgets every group (one of their buffers was replaced). */
  clear(): void {
    this.groups.clear();
    this.ids.clear();
  }

  private id(b: GPUBuffer): number {
    let id = this.ids.get(b);
    if (id === undefined) {
      id = this.ids.size;
      this.ids.set(b, id);
    }
    return id;
  }
}

/** A uniform buffer for `kernel`'s params, which the kernel rewrites (GPUBufferUsage is read at call time: it exists only where WebGPU does). */
export function uniformBuffer(ctx: KernelContext, kernel: KernelName, label: string): GPUBuffer {
  return ctx.res.buffer(label, paramsSize(kernel), GPUBufferUsage.UNIFORM | GPUBufferUsage.COPY_DST);
}
