import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { create, globals } from 'webgpu';
import { adapterName } from '../src/gpu/device.js';
import { parseModelText } from '../src/model/model.js';
import { interleave, type Row, sliceMsFor } from './measure.js';
import { benchWgslEngine, inProcessRunner } from './our-engines.js';

// Node side of `npm run bench`: our engines on Dawn (software Vulkan) and on the CPU.
// onnxruntime-web's WebGPU backend does not run on Dawn in Node, so it is browser-only; the
// wasm build's worker threads do not start in Node, so its CPU rows are one thread (the
// 'before' engine loads onnxruntime-web's Node build, which has the same .wasm).

export interface NodeBenchOptions {
  readonly sizes: readonly number[];
  readonly rounds: number;
  /** Only the CPU engine comparison (no WGSL rows). */
  readonly cpuOnly: boolean;
  readonly log: (line: string) => void;
}

export async function runNodeBench(modelDir: string, report: (row: Row) => void, options: NodeBenchOptions): Promise<string> {
  const model = parseModelText(readFileSync(join(modelDir, 'model.json'), 'utf8'));
  const onnx = new Uint8Array(readFileSync(join(modelDir, model.files.onnx ?? 'field.onnx')));
  let name = 'not used (--cpu-only)';
  if (!options.cpuOnly) {
    Object.assign(globalThis, globals);
    let gpu: GPU | undefined = create([]);
    const adapter = await gpu.requestAdapter();
    const device = adapter ? await adapter.requestDevice({ label: 'nca bench device' }) : undefined;
    name = adapter ? adapterName(adapter.info) : 'no adapter';
    try {
      if (device) await benchWgslEngine('node', model, device, report, options.sizes);
    } finally {
      device?.destroy();
      // dawn.node keeps the process alive while its GPU object is reachable.
      gpu = undefined;
    }
  }
  const runners = (['before', 'threads1'] as const).map((c) => inProcessRunner('node', c, model, onnx, options.log));
  await interleave(runners, { sizes: options.sizes, rounds: options.rounds, sliceMs: sliceMsFor, log: options.log }, report);
  return name;
}
