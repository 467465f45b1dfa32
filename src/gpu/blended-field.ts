import type { ScalarOrMap } from '../engine/params.js';
import type { NcaModel } from '../model/model.js';
import { BlendKernel } from './kernels/blend.js';
import type { KBuffer, KernelContext } from './kernels/context.js';
import { FieldKernel } from './kernels/field.js';
import { getPipelines, type Tunables } from './pipelines.js';

/**
 * The WebGPU engine's field: the model's own field kernel, or, with a partner model, that and
 * the partner's field kernel (its own pipelines: its hidden width and Laplacian split may
 * differ) followed by the blend kernel, k = (1 - a) f(s) + a f_partner(s) (docs/method.md,
 * "Blending two models"). Three dispatches in the same pass; an amount of exactly 0 everywhere
 * encodes the model's kernel alone, bit for bit what it was without a partner. The partner's
 * buffers (its weights, its field, the amount map) exist only while there is a partner.
 */
export class BlendedFieldKernels {
  private readonly own: FieldKernel;
  /** The partner's field kernel and the blend kernel that mixes its output in; undefined: the model alone. */
  private partner: { readonly field: FieldKernel; readonly blend: BlendKernel } | undefined;
  private k: KBuffer | undefined;
  private amount: ScalarOrMap = 0;
  private zeroAmount = true;

  constructor(
    private readonly ctx: KernelContext,
    model: NcaModel,
    private readonly tunables: Tunables,
    private readonly bytesPerState: number,
  ) {
    this.own = new FieldKernel(ctx, model);
  }

  /** Replaces the partner (undefined: none); its weights' buffers go at once. */
  setPartner(model: NcaModel | undefined): void {
    this.partner?.field.release();
    this.partner?.blend.release();
    this.partner = undefined;
    if (!model) return;
    const pipelines = getPipelines(this.ctx.device, { channels: model.channels, hidden: model.hidden, laplacianSplit: model.laplacianSplit }, this.tunables);
    const field = new FieldKernel({ ...this.ctx, pipelines }, model);
    const blend = new BlendKernel(this.ctx, this.bytesPerState);
    field.setK(blend.other);
    field.matchFrame(this.own);
    if (this.k) blend.setK(this.k);
    blend.setAmount(this.amount);
    this.partner = { field, blend };
  }

  /** A validated amount in [0, 1]: a scalar or an H x W map. */
  setAmount(amount: ScalarOrMap): void {
    this.amount = amount;
    this.zeroAmount = typeof amount === 'number' ? amount === 0 : amount.every((a) => a === 0);
    this.partner?.blend.setAmount(amount);
  }

  setSpacing(dx: ScalarOrMap, dy: ScalarOrMap): void {
    this.own.setSpacing(dx, dy);
    this.partner?.field.setSpacing(dx, dy);
  }

  setAngle(angle: ScalarOrMap): void {
    this.own.setAngle(angle);
    this.partner?.field.setAngle(angle);
  }

  setK(k: KBuffer): void {
    this.k = k;
    this.own.setK(k);
    this.partner?.blend.setK(k);
  }

  /** k[stage] = f(input), blended when there is a partner and some amount. */
  encode(pass: GPUComputePassEncoder, input: GPUBuffer, stage: number): void {
    this.own.encode(pass, input, stage);
    if (!this.partner || this.zeroAmount) return;
    this.partner.field.encode(pass, input, 0);
    this.partner.blend.encode(pass, stage);
  }
}
