import { encodeParams, entries } from '../layout.js';
import { BindGroupCache, dispatchCells, type KernelContext, uniformBuffer } from './context.js';

/** The seed kernel (shaders/seed.wgsl): the seeded noise of docs/noise.md, bit for bit. */
export class SeedKernel {
  private readonly params: GPUBuffer;
  private readonly groups = new BindGroupCache();

  constructor(
    private readonly ctx: KernelContext,
    private readonly noiseLevel: number,
  ) {
    this.params = uniformBuffer(ctx, 'seed', 'nca seed params');
  }

  /** Writes the seeded state into `state` (its own submission). */
  run(seed: number, state: GPUBuffer): void {
    const { device, width, height } = this.ctx;
    device.queue.writeBuffer(this.params, 0, encodeParams('seed', { width, height, seed, noise_level: this.noiseLevel }));
    const group = this.groups.get([state], () =>
      device.createBindGroup({
        label: `nca seed -> ${state.label}`,
        layout: this.ctx.pipelines.layouts.seed,
        entries: entries('seed', { params: { buffer: this.params }, state: { buffer: state } }),
      }),
    );
    const encoder = device.createCommandEncoder({ label: 'nca seed' });
    const pass = encoder.beginComputePass({ label: 'nca seed pass' });
    dispatchCells(this.ctx, pass, this.ctx.pipelines.compute('seed'), group);
    pass.end();
    device.queue.submit([encoder.finish()]);
  }
}
