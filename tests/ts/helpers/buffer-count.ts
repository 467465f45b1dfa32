// Counting a device's live GPU buffers, in Node (Dawn) and in a page: every createBuffer
// counted, minus every first destroy. What the soak and lifecycle tests assert on.

/** Counts the live buffers of `device` (created and not yet destroyed), and records each k buffer's size as it is created. */
export function countBuffers(device: GPUDevice): { live: () => number; created: () => number; kSizes: number[] } {
  let live = 0;
  let created = 0;
  const kSizes: number[] = [];
  const createBuffer = device.createBuffer.bind(device);
  device.createBuffer = (desc: GPUBufferDescriptor): GPUBuffer => {
    const buffer = createBuffer(desc);
    live++;
    created++;
    if (desc.label?.startsWith('nca stage derivatives k')) kSizes.push(desc.size);
    let destroyed = false;
    const destroy = buffer.destroy.bind(buffer);
    buffer.destroy = (): undefined => {
      if (!destroyed) live--;
      destroyed = true;
      return destroy();
    };
    return buffer;
  };
  return { live: () => live, created: () => created, kSizes };
}
