import * as ortWebgpu from 'onnxruntime-web/webgpu';
import { adapterName } from '../src/gpu/device.js';
import { parseModelText } from '../src/model/model.js';
import { TABLEAUX } from '../src/solvers/tableaux.js';
import { budgetFor, type Row, SIZES, SOLVERS } from './measure.js';
import { ortEvalsPerSecond } from './ort-field-bench.js';
import { benchWgslEngine } from './our-engines.js';

// Browser side of `npm run bench` (browser.html): onnxruntime-web's WebGPU and wasm backends
// (its all-in-one WebGPU build) and our WGSL engine on the same adapter. The CPU engine
// configurations run in pages of their own (cpu-page.html), timed in turn by the driver.

export async function runBrowserBench(modelUrl: string, sizes: readonly number[] = SIZES): Promise<{ adapter: string; rows: Row[] }> {
  const rows: Row[] = [];
  const report = (row: Row): void => {
    rows.push(row);
    console.log(`row ${JSON.stringify(row)}`);
  };
  const model = parseModelText(await (await fetch(modelUrl)).text());
  const onnx = new Uint8Array(await (await fetch(new URL(model.files.onnx ?? 'field.onnx', new URL(modelUrl, location.href)))).arrayBuffer());
  const adapter = await navigator.gpu?.requestAdapter();
  const name = adapter ? adapterName(adapter.info) : 'no adapter';
  const device = adapter ? await adapter.requestDevice({ label: 'nca bench device' }) : undefined;
  ortWebgpu.env.wasm.numThreads = 1;
  const ortNote = 'field evaluations/s divided by stages; stage combinations not counted (favours ORT)';
  try {
    for (const size of sizes) {
      for (const provider of ['webgpu', 'wasm'] as const) {
        if (provider === 'webgpu' && !adapter) continue;
        const evals = await ortEvalsPerSecond(ortWebgpu, provider, model, onnx, size, budgetFor(size));
        for (const solver of SOLVERS) {
          report({ env: 'chromium', engine: `ORT ${provider} (same field.onnx)`, solver, size, stepsPerSecond: evals / TABLEAUX[solver].b.length, note: ortNote });
        }
      }
    }
    if (device) await benchWgslEngine('chromium', model, device, report, sizes);
  } finally {
    device?.destroy();
  }
  return { adapter: name, rows };
}
