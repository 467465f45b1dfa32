import { EngineConfigError } from '../../errors.js';
import type { Term } from '../../solvers/solver.js';
import { encodeParams, entries, MAX_COMBINE_TERMS } from '../layout.js';
import { BindGroupCache, dispatchCells, type KBuffer, type KernelContext, uniformBuffer } from './context.js';

/**
 * An embedded pair's error norm on the GPU: shaders/error-norm.wgsl sums (e / sc)^2 per
 * workgroup, shaders/sum.wgsl sums the partial sums into one float, read back once per
 * attempt (4 bytes); the RMS is sqrt(total / (C H W)).
 */
export class ErrorNormKernel {
  private readonly params: GPUBuffer;
  private readonly sumParams: GPUBuffer;
  private readonly partial: GPUBuffer;
  private readonly total: GPUBuffer;
  private readonly totalRead: GPUBuffer;
  private readonly groups = new BindGroupCache();
  private readonly groupsX: number;
  private readonly count: number;
  private sumGroup: GPUBindGroup | undefined;
  private coef: number[] = [];
  private stage: number[] = [];
  private terms = 0;
  private k: KBuffer | undefined;

  /** `kStride`: bytes between two stages' k; `values`: C H W. */
  constructor(
    private readonly ctx: KernelContext,
    private readonly kStride: number,
    private readonly values: number,
  ) {
    const [wx, wy] = ctx.workgroup;
    this.groupsX = Math.ceil(ctx.width / wx);
    this.count = this.groupsX * Math.ceil(ctx.height / wy);
    this.params = uniformBuffer(ctx, 'errnorm', 'nca error norm params');
    this.sumParams = uniformBuffer(ctx, 'sum', 'nca error sum params');
    this.partial = ctx.res.buffer('nca error partial sums', this.count * 4, GPUBufferUsage.STORAGE);
    this.total = ctx.res.buffer('nca error total', 4, GPUBufferUsage.STORAGE | GPUBufferUsage.COPY_SRC);
    this.totalRead = ctx.res.buffer('nca error total readback', 4, GPUBufferUsage.MAP_READ | GPUBufferUsage.COPY_DST);
    ctx.device.queue.writeBuffer(this.sumParams, 0, encodeParams('sum', { count: this.count }));
  }

  /** The error weights of the installed pair (dt * sum e_i k_i). */
  setTerms(terms: readonly Term[]): void {
    if (terms.length > MAX_COMBINE_TERMS) throw new EngineConfigError('solver', `more than ${MAX_COMBINE_TERMS} error terms`);
    this.coef = Array.from({ length: MAX_COMBINE_TERMS }, (_, t) => terms[t]?.coef ?? 0);
    this.stage = Array.from({ length: MAX_COMBINE_TERMS }, (_, t) => terms[t]?.stage ?? 0);
    this.terms = terms.length;
  }

  /** The k buffer to read (a new one drops the bind groups of the old). */
  setK(k: KBuffer): void {
    this.k = k;
    this.groups.clear();
  }

  /** Writes this attempt's step size and tolerances; call before submitting the pass that encodes it. */
  setStep(h: number, rtol: number, atol: number): void {
    const { width, height } = this.ctx;
    const params = encodeParams('errnorm', {
      width,
      height,
      n_terms: this.terms,
      k_stride: this.kStride / 16,
      coef: this.coef,
      stage: this.stage,
      h,
      rtol,
      atol,
      groups_x: this.groupsX,
    });
    this.ctx.device.queue.writeBuffer(this.params, 0, params);
  }

  /** Both passes, y0 the state before the attempt, y1 the proposal. */
  encode(pass: GPUComputePassEncoder, y0: GPUBuffer, y1: GPUBuffer): void {
    const k = this.k;
    if (!k) throw new Error('ErrorNormKernel: no k buffer (setK first)');
    const group = this.groups.get([y0, y1], () =>
      this.ctx.device.createBindGroup({
        label: `nca error norm ${y0.label} ${y1.label}`,
        layout: this.ctx.pipelines.layouts.errnorm,
        entries: entries('errnorm', { params: { buffer: this.params }, y0: { buffer: y0 }, y1: { buffer: y1 }, k: { buffer: k.buffer }, partial: { buffer: this.partial } }),
      }),
    );
    dispatchCells(this.ctx, pass, this.ctx.pipelines.compute('errnorm'), group);
    this.sumGroup ??= this.ctx.device.createBindGroup({
      label: 'nca error sum',
      layout: this.ctx.pipelines.layouts.sum,
      entries: entries('sum', { params: { buffer: this.sumParams }, values: { buffer: this.partial }, total: { buffer: this.total } }),
    });
    pass.setPipeline(this.ctx.pipelines.compute('sum'));
    pass.setBindGroup(0, this.sumGroup);
    pass.dispatchWorkgroups(1);
  }

  /** Copies the total out; encode after the pass. */
  copyOut(encoder: GPUCommandEncoder): void {
    encoder.copyBufferToBuffer(this.total, 0, this.totalRead, 0, 4);
  }

  /** The RMS error norm of the last submitted attempt (infinity when not finite). */
  async read(): Promise<number> {
    await this.totalRead.mapAsync(GPUMapMode.READ);
    const total = new Float32Array(this.totalRead.getMappedRange())[0] ?? Number.NaN;
    this.totalRead.unmap();
    const err = Math.sqrt(total / this.values);
    return Number.isFinite(err) ? err : Number.POSITIVE_INFINITY;
  }
}
