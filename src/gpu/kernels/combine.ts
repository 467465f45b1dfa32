import { EngineConfigError } from '../../errors.js';
import type { StepPlan } from '../../solvers/solver.js';
import { encodeParams, entries, MAX_COMBINE_TERMS, paramsSize } from '../layout.js';
import { BindGroupCache, dispatchCells, type KBuffer, type KernelContext } from './context.js';

// Uniform blocks of the plan's combine ops share one buffer, one 256-byte slot each
// (minUniformBufferOffsetAlignment is at most 256).
const UNIFORM_SLOT = 256;

/** The stage-combination kernel (shaders/combine.wgsl): out = base + dt * sum coef k[stage]. Owns the dt map and the plan's coefficients. */
export class CombineKernel {
  private readonly params: GPUBuffer;
  private readonly dt: GPUBuffer;
  private readonly groups = new BindGroupCache();
  /** Uniform slot of each combine op of the plan, by op index. */
  private slots: number[] = [];
  /** The slot after the plan's: out = base + dt * k[0] (the trial Euler step of the adaptive solvers' starting step size). */
  private readonly eulerSlot: number;
  private k: KBuffer | undefined;

  /** `kStride`: bytes between two stages' k (the same in every k buffer of the engine). */
  constructor(
    private readonly ctx: KernelContext,
    private readonly kStride: number,
    maxCombines: number,
  ) {
    this.eulerSlot = maxCombines;
    this.params = ctx.res.buffer('nca combine params', UNIFORM_SLOT * (maxCombines + 1), GPUBufferUsage.UNIFORM | GPUBufferUsage.COPY_DST);
    this.dt = ctx.res.buffer('nca dt map', ctx.width * ctx.height * 4, GPUBufferUsage.STORAGE | GPUBufferUsage.COPY_DST);
    const euler = encodeParams('combine', {
      width: ctx.width,
      height: ctx.height,
      n_terms: 1,
      k_stride: kStride / 16,
      coef: [1, 0, 0, 0, 0, 0, 0, 0],
      stage: [0, 0, 0, 0, 0, 0, 0, 0],
    });
    ctx.device.queue.writeBuffer(this.params, this.eulerSlot * UNIFORM_SLOT, euler);
  }

  /** Writes one uniform slot per combine op of the plan. */
  setPlan(plan: StepPlan): void {
    const slots: number[] = [];
    let slot = 0;
    for (const op of plan.ops) {
      slots.push(slot);
      if (op.kind !== 'combine') continue;
      if (op.terms.length > MAX_COMBINE_TERMS) throw new EngineConfigError('solver', `more than ${MAX_COMBINE_TERMS} terms in one combination`);
      const coef = Array.from({ length: MAX_COMBINE_TERMS }, (_, t) => op.terms[t]?.coef ?? 0);
      const stage = Array.from({ length: MAX_COMBINE_TERMS }, (_, t) => op.terms[t]?.stage ?? 0);
      const params = encodeParams('combine', { width: this.ctx.width, height: this.ctx.height, n_terms: op.terms.length, k_stride: this.kStride / 16, coef, stage });
      this.ctx.device.queue.writeBuffer(this.params, slot * UNIFORM_SLOT, params);
      slot++;
    }
    this.slots = slots;
  }

  /** The k buffer to read (a new one drops the bind groups of the old). */
  setK(k: KBuffer): void {
    this.k = k;
    this.groups.clear();
  }

  /** dt as a validated H x W map. */
  setDt(dt: Float32Array): void {
    this.ctx.device.queue.writeBuffer(this.dt, 0, dt);
  }

  /** out = base + dt * sum coef k[stage] with the coefficients of the plan's op `opIndex`. */
  encode(pass: GPUComputePassEncoder, opIndex: number, base: GPUBuffer, out: GPUBuffer): void {
    this.encodeSlot(pass, this.slots[opIndex] ?? 0, base, out);
  }

  /** out = base + dt * k[0]. */
  encodeEuler(pass: GPUComputePassEncoder, base: GPUBuffer, out: GPUBuffer): void {
    this.encodeSlot(pass, this.eulerSlot, base, out);
  }

  private encodeSlot(pass: GPUComputePassEncoder, slot: number, base: GPUBuffer, out: GPUBuffer): void {
    const k = this.k;
    if (!k) throw new Error('CombineKernel: no k buffer (setK first)');
    const group = this.groups.get([slot, base, out], () =>
      this.ctx.device.createBindGroup({
        label: `nca combine slot ${slot} ${base.label} -> ${out.label}`,
        layout: this.ctx.pipelines.layouts.combine,
        entries: entries('combine', {
          params: { buffer: this.params, offset: slot * UNIFORM_SLOT, size: paramsSize('combine') },
          base: { buffer: base },
          k: { buffer: k.buffer },
          dt: { buffer: this.dt },
          out: { buffer: out },
        }),
      }),
    );
    dispatchCells(this.ctx, pass, this.ctx.pipelines.compute('combine'), group);
  }
}
