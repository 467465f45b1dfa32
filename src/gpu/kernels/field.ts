import type { NcaModel } from '../../model.js';
import { expandPositive, type ScalarOrMap } from '../../params.js';
import { encodeParams, entries } from '../layout.js';
import { interleave2, packW1, packW2t } from '../pack.js';
import { BindGroupCache, dispatchCells, type KBuffer, type KernelContext, uniformBuffer } from './context.js';

/** The field kernel (shaders/field.wgsl.tmpl): k[stage] = f(input), perception and MLP fused. Owns the weights and the spacing map. */
export class FieldKernel {
  private readonly params: GPUBuffer;
  private readonly w1: GPUBuffer;
  private readonly b1: GPUBuffer;
  private readonly w2t: GPUBuffer;
  private readonly spacing: GPUBuffer;
  private readonly groups = new BindGroupCache();
  private k: KBuffer | undefined;

  constructor(
    private readonly ctx: KernelContext,
    model: NcaModel,
  ) {
    const S = GPUBufferUsage.STORAGE;
    this.params = uniformBuffer(ctx, 'nca field params', 16);
    this.w1 = ctx.res.data('nca w1', packW1(model), S);
    this.b1 = ctx.res.data('nca b1', model.b1, S);
    this.w2t = ctx.res.data('nca w2t', packW2t(model), S);
    this.spacing = ctx.res.buffer('nca inverse spacing', ctx.width * ctx.height * 8, S | GPUBufferUsage.COPY_DST);
    ctx.device.queue.writeBuffer(this.params, 0, encodeParams('field', { width: ctx.width, height: ctx.height }));
  }

  /** Per-cell inverse spacings (1 / dx, 1 / dy); inputs are validated positive. */
  setSpacing(dx: ScalarOrMap, dy: ScalarOrMap): void {
    const { width, height } = this.ctx;
    const inv = (v: ScalarOrMap, name: string): Float32Array => expandPositive(v, name, width, height, (x) => 1 / x);
    this.ctx.device.queue.writeBuffer(this.spacing, 0, interleave2(inv(dx, 'dx'), inv(dy, 'dy')));
  }

  /** The k buffer to write (a new one drops the bind groups of the old). */
  setK(k: KBuffer): void {
    this.k = k;
    this.groups.clear();
  }

  encode(pass: GPUComputePassEncoder, input: GPUBuffer, stage: number): void {
    const k = this.k;
    if (!k) throw new Error('FieldKernel: no k buffer (setK first)');
    const group = this.groups.get([input, stage], () =>
      this.ctx.device.createBindGroup({
        label: `nca field ${input.label} -> k${stage}`,
        layout: this.ctx.pipelines.layouts.field,
        entries: entries('field', {
          params: { buffer: this.params },
          state: { buffer: input },
          w1: { buffer: this.w1 },
          b1: { buffer: this.b1 },
          w2t: { buffer: this.w2t },
          spacing: { buffer: this.spacing },
          k_out: { buffer: k.buffer, offset: stage * k.stride, size: k.bytes },
        }),
      }),
    );
    dispatchCells(this.ctx, pass, this.ctx.pipelines.compute('field'), group);
  }
}
