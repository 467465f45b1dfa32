import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { create, globals } from 'webgpu';
import { adapterName } from '../src/gpu/device.js';
import { parseModelText } from '../src/model.js';
import type { Row } from './measure.js';
import { benchOurEngines } from './our-engines.js';

// Node side of `npm run bench`: our engines on Dawn (software Vulkan) and on the CPU.
// onnxruntime-web's WebGPU backend does not run on Dawn in Node, so it is browser-only.

export async function runNodeBench(modelDir: string, report: (row: Row) => void, sizes: readonly number[]): Promise<string> {
  const model = parseModelText(readFileSync(join(modelDir, 'model.json'), 'utf8'));
  const onnx = new Uint8Array(readFileSync(join(modelDir, model.files.onnx ?? 'field.onnx')));
  Object.assign(globalThis, globals);
  let gpu: GPU | undefined = create([]);
  const adapter = await gpu.requestAdapter();
  const device = adapter ? await adapter.requestDevice({ label: 'nca bench device' }) : undefined;
  const name = adapter ? adapterName(adapter.info) : 'no adapter';
  try {
    await benchOurEngines('node', model, onnx, device, report, sizes);
  } finally {
    device?.destroy();
    // dawn.node keeps the process alive while its GPU object is reachable.
    gpu = undefined;
  }
  return name;
}
