// Owns the GPU buffers of one engine, so destroy() can free every one of them.

export class GpuResources {
  private readonly buffers = new Set<GPUBuffer>();

  constructor(private readonly device: GPUDevice) {}

  buffer(label: string, size: number, usage: GPUBufferUsageFlags): GPUBuffer {
    // Buffer sizes must be multiples of 4; zero-size bindings are invalid.
    const b = this.device.createBuffer({ label, size: Math.max(16, Math.ceil(size / 16) * 16), usage });
    this.buffers.add(b);
    return b;
  }

  /** A buffer initialised with `data` at creation (mappedAtCreation: no extra copy). */
  data(label: string, data: Float32Array, usage: GPUBufferUsageFlags): GPUBuffer {
    const b = this.device.createBuffer({ label, size: Math.max(16, Math.ceil(data.byteLength / 16) * 16), usage, mappedAtCreation: true });
    new Float32Array(b.getMappedRange(0, data.byteLength)).set(data);
    b.unmap();
    this.buffers.add(b);
    return b;
  }

  /** Destroys one buffer of this engine now (a grown buffer's predecessor). */
  release(buffer: GPUBuffer): void {
    if (this.buffers.delete(buffer)) buffer.destroy();
  }

  get live(): number {
    return this.buffers.size;
  }

  destroyAll(): void {
    for (const b of this.buffers) b.destroy();
    this.buffers.clear();
  }
}
