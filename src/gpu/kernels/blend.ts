import type { ScalarOrMap } from '../../engine/params.js';
import { encodeParams, entries } from '../layout.js';
import { BindGroupCache, dispatchCells, type KBuffer, type KernelContext, uniformBuffer } from './context.js';

/**
 * The blend kernel (shaders/blend.wgsl): k[stage] = mix(k[stage], other, a) per cell. Owns
 * `other`, where the partner model's field kernel writes f_partner(input), and the amount map.
 */
export class BlendKernel {
  private readonly params: GPUBuffer;
  private readonly amount: GPUBuffer;
  /** The partner's f(input): one state, written by its field kernel as its k[0]. */
  readonly other: KBuffer;
  private readonly groups = new BindGroupCache();
  private k: KBuffer | undefined;

  constructor(
    private readonly ctx: KernelContext,
    bytesPerState: number,
  ) {
    const S = GPUBufferUsage.STORAGE;
    this.params = uniformBuffer(ctx, 'blend', 'nca blend params');
    this.amount = ctx.res.buffer('nca blend amount', ctx.width * ctx.height * 4, S | GPUBufferUsage.COPY_DST);
    this.other = { buffer: ctx.res.buffer('nca blend partner field', bytesPerState, S), stride: bytesPerState, bytes: bytesPerState };
    ctx.device.queue.writeBuffer(this.params, 0, encodeParams('blend', { width: ctx.width, height: ctx.height }));
  }

  /** The k buffer to blend into (a new one drops the bind groups of the old). */
  setK(k: KBuffer): void {
    this.k = k;
    this.groups.clear();
  }

  /** A validated amount in [0, 1]: a scalar or an H x W map. */
  setAmount(amount: ScalarOrMap): void {
    const map = typeof amount === 'number' ? new Float32Array(this.ctx.width * this.ctx.height).fill(amount) : amount;
    this.ctx.device.queue.writeBuffer(this.amount, 0, map);
  }

  /** Destroys this kernel's buffers now (the partner was removed). */
  release(): void {
    for (const b of [this.params, this.amount, this.other.buffer]) this.ctx.res.release(b);
    this.groups.clear();
  }

  encode(pass: GPUComputePassEncoder, stage: number): void {
    const k = this.k;
    if (!k) throw new Error('BlendKernel: no k buffer (setK first)');
    const group = this.groups.get([stage], () =>
      this.ctx.device.createBindGroup({
        label: `nca blend -> k${stage}`,
        layout: this.ctx.pipelines.layouts.blend,
        entries: entries('blend', {
          params: { buffer: this.params },
          other: { buffer: this.other.buffer, size: this.other.bytes },
          amount: { buffer: this.amount },
          k: { buffer: k.buffer, offset: stage * k.stride, size: k.bytes },
        }),
      }),
    );
    dispatchCells(this.ctx, pass, this.ctx.pipelines.compute('blend'), group);
  }
}
