import type { ScalarOrMap } from '../../engine/params.js';
import type { NcaModel } from '../../model/model.js';
import { encodeParams, entries } from '../layout.js';
import { packFrame, packW1, packW2t } from '../pack.js';
import { BindGroupCache, dispatchCells, type KBuffer, type KernelContext, uniformBuffer } from './context.js';

/**
 * The field kernel (shaders/field.wgsl.tmpl): k[stage] = f(input), perception and MLP fused.
 * Owns the weights and the per-cell perception frame (inverse spacings, cos and sin of the angle).
 */
export class FieldKernel {
  private readonly params: GPUBuffer;
  private readonly w1: GPUBuffer;
  private readonly b1: GPUBuffer;
  private readonly w2t: GPUBuffer;
  private readonly frame: GPUBuffer;
  private readonly groups = new BindGroupCache();
  private k: KBuffer | undefined;
  // The frame's inputs, kept so that a change of the spacing or of the angle rewrites the whole frame.
  private dx: ScalarOrMap = 1;
  private dy: ScalarOrMap = 1;
  private angle: ScalarOrMap = 0;

  constructor(
    private readonly ctx: KernelContext,
    model: NcaModel,
  ) {
    const S = GPUBufferUsage.STORAGE;
    this.params = uniformBuffer(ctx, 'field', 'nca field params');
    this.w1 = ctx.res.data('nca w1', packW1(model), S);
    this.b1 = ctx.res.data('nca b1', model.b1, S);
    this.w2t = ctx.res.data('nca w2t', packW2t(model), S);
    this.frame = ctx.res.buffer('nca perception frame', ctx.width * ctx.height * 16, S | GPUBufferUsage.COPY_DST);
    ctx.device.queue.writeBuffer(this.params, 0, encodeParams('field', { width: ctx.width, height: ctx.height }));
    // The frame is written by setSpacing and setAngle, which EngineCore calls before any work.
  }

  /** Grid spacings (validated positive scalars or H x W maps; a map is not changed later). */
  setSpacing(dx: ScalarOrMap, dy: ScalarOrMap): void {
    this.dx = dx;
    this.dy = dy;
    this.writeFrame();
  }

  /** The perception angle in radians (validated finite scalar or H x W map; a map is not changed later). */
  setAngle(angle: ScalarOrMap): void {
    this.angle = angle;
    this.writeFrame();
  }

  /** Takes `other`'s spacing and angle (a blend partner perceives in the model's frame). */
  matchFrame(other: FieldKernel): void {
    [this.dx, this.dy, this.angle] = [other.dx, other.dy, other.angle];
    this.writeFrame();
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
          frame: { buffer: this.frame },
          k_out: { buffer: k.buffer, offset: stage * k.stride, size: k.bytes },
        }),
      }),
    );
    dispatchCells(this.ctx, pass, this.ctx.pipelines.compute('field'), group);
  }

  /** Destroys this kernel's buffers now (a blend partner that is replaced or removed). */
  release(): void {
    for (const b of [this.params, this.w1, this.b1, this.w2t, this.frame]) this.ctx.res.release(b);
    this.groups.clear();
  }

  private writeFrame(): void {
    this.ctx.device.queue.writeBuffer(this.frame, 0, packFrame(this.ctx.width * this.ctx.height, this.dx, this.dy, this.angle));
  }
}
