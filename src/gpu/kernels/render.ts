import type { RenderView } from '../../engine/engine.js';
import { viewChannel } from '../../engine/render-rgba.js';
import { encodeParams, entries } from '../layout.js';
import { BindGroupCache, type KernelContext, uniformBuffer } from './context.js';

/** The render kernel (shaders/render.wgsl): RGB = s[0:3] + 0.5 or one channel as grey, into any render target. */
export class RenderKernel {
  private readonly params: GPUBuffer;
  private readonly groups = new BindGroupCache();

  constructor(
    private readonly ctx: KernelContext,
    private readonly channels: number,
  ) {
    this.params = uniformBuffer(ctx, 'render', 'nca render params');
  }

  /** Draws `state` into a texture with RENDER_ATTACHMENT usage (its own submission). */
  run(texture: GPUTexture, view: RenderView, state: GPUBuffer): void {
    const { device, width, height } = this.ctx;
    const channel = viewChannel(view, this.channels);
    const params = encodeParams('render', { width, height, mode: view.kind === 'rgb' ? 0 : 1, channel, target_width: texture.width, target_height: texture.height });
    device.queue.writeBuffer(this.params, 0, params);
    const group = this.groups.get([state], () =>
      device.createBindGroup({
        label: `nca render ${state.label}`,
        layout: this.ctx.pipelines.layouts.render,
        entries: entries('render', { params: { buffer: this.params }, state: { buffer: state } }),
      }),
    );
    const encoder = device.createCommandEncoder({ label: 'nca render' });
    const pass = encoder.beginRenderPass({
      label: 'nca render pass',
      colorAttachments: [{ view: texture.createView({ label: 'nca render target view' }), loadOp: 'clear', storeOp: 'store', clearValue: [0, 0, 0, 1] }],
    });
    pass.setPipeline(this.ctx.pipelines.render(texture.format));
    pass.setBindGroup(0, group);
    pass.draw(3);
    pass.end();
    device.queue.submit([encoder.finish()]);
  }
}
