import type { DivergedEvent } from '../../engine/engine.js';
import { encodeParams, entries } from '../layout.js';
import { BindGroupCache, dispatchCells, type KernelContext, uniformBuffer } from './context.js';

/** The divergence check (shaders/check.wgsl): a flag with bit 1 for a non-finite value, bit 2 for |s| > bound. */
export class CheckKernel {
  private readonly params: GPUBuffer;
  private readonly flag: GPUBuffer;
  private readonly flagRead: GPUBuffer;
  private readonly groups = new BindGroupCache();

  constructor(
    private readonly ctx: KernelContext,
    bound: number,
  ) {
    this.params = uniformBuffer(ctx, 'check', 'nca check params');
    this.flag = ctx.res.buffer('nca divergence flag', 4, GPUBufferUsage.STORAGE | GPUBufferUsage.COPY_SRC | GPUBufferUsage.COPY_DST);
    this.flagRead = ctx.res.buffer('nca divergence flag readback', 4, GPUBufferUsage.MAP_READ | GPUBufferUsage.COPY_DST);
    ctx.device.queue.writeBuffer(this.params, 0, encodeParams('check', { width: ctx.width, height: ctx.height, bound }));
  }

  /** Clears the flag; encode before the pass that checks. */
  clear(encoder: GPUCommandEncoder): void {
    encoder.clearBuffer(this.flag);
  }

  encode(pass: GPUComputePassEncoder, state: GPUBuffer): void {
    const group = this.groups.get([state], () =>
      this.ctx.device.createBindGroup({
        label: `nca check ${state.label}`,
        layout: this.ctx.pipelines.layouts.check,
        entries: entries('check', { params: { buffer: this.params }, state: { buffer: state }, flag: { buffer: this.flag } }),
      }),
    );
    dispatchCells(this.ctx, pass, this.ctx.pipelines.compute('check'), group);
  }

  /** Copies the flag out; encode after the pass. */
  copyOut(encoder: GPUCommandEncoder): void {
    encoder.copyBufferToBuffer(this.flag, 0, this.flagRead, 0, 4);
  }

  /** The flag of the last submitted check, as a divergence reason. */
  async read(): Promise<DivergedEvent['reason'] | null> {
    await this.flagRead.mapAsync(GPUMapMode.READ);
    const flag = new Uint32Array(this.flagRead.getMappedRange())[0] ?? 0;
    this.flagRead.unmap();
    if (flag === 0) return null;
    return flag & 1 ? 'nonfinite' : 'overflow';
  }
}
