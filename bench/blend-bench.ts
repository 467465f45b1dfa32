import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { create, globals } from 'webgpu';
import { CpuEngine } from '../src/cpu/cpu-engine.js';
import type { EngineOptions, NcaEngine } from '../src/engine/engine.js';
import { adapterName } from '../src/gpu/device.js';
import { GpuEngine } from '../src/gpu/gpu-engine.js';
import type { LoadedModel } from '../src/load/load.js';
import { parseModelText } from '../src/model/model.js';
import { median, stepsPerSecond } from './measure.js';

// The cost of blending two models (docs/method.md, "Blending two models"): steps/s of each
// engine with the model alone, blended at an amount of 0 (the partner skipped) and at 0.5
// (both fields every stage), in interleaved rounds so that other load hits them alike.
// Run by bench/blend.mjs; a script, not a test.

export interface BlendRow {
  readonly engine: string;
  readonly size: number;
  readonly solver: string;
  /** Median steps/s over the rounds, per setting. */
  readonly alone: number;
  readonly zero: number;
  readonly half: number;
}

function loaded(dir: string): Required<LoadedModel> {
  const model = parseModelText(readFileSync(join(dir, 'model.json'), 'utf8'));
  return { model, onnx: new Uint8Array(readFileSync(join(dir, model.files.onnx ?? 'field.onnx'))) };
}

type Make = (options: EngineOptions) => Promise<NcaEngine>;

async function measure(make: Make, partner: LoadedModel, size: number, solver: 'heun', rounds: number): Promise<Omit<BlendRow, 'engine'>> {
  const base: EngineOptions = { width: size, height: size, seed: 1, solver };
  const settings = { alone: base, zero: { ...base, blend: { model: partner, amount: 0 } }, half: { ...base, blend: { model: partner, amount: 0.5 } } };
  const engines = Object.fromEntries(await Promise.all(Object.entries(settings).map(async ([k, o]) => [k, await make(o)] as const))) as Record<keyof typeof settings, NcaEngine>;
  const samples: Record<keyof typeof settings, number[]> = { alone: [], zero: [], half: [] };
  try {
    for (const e of Object.values(engines)) await e.step(1);
    for (let r = 0; r < rounds; r++) {
      for (const k of Object.keys(settings) as (keyof typeof settings)[]) {
        const e = engines[k];
        samples[k].push(await stepsPerSecond((n) => e.step(n).then(() => e.readState().then(() => undefined)), 800, 4096, false));
      }
    }
  } finally {
    for (const e of Object.values(engines)) e.destroy();
  }
  return { size, solver, alone: median(samples.alone), zero: median(samples.zero), half: median(samples.half) };
}

export async function runBlendBench(fixtures: string, sizes: readonly number[], rounds: number, log: (line: string) => void): Promise<{ rows: BlendRow[]; adapter: string }> {
  const first = loaded(join(fixtures, 'golden-blend', 'first'));
  const second = loaded(join(fixtures, 'golden-blend', 'second'));
  const rows: BlendRow[] = [];
  const cpu: Make = (o) => CpuEngine.create(first.model, first.onnx, o);
  for (const size of sizes) {
    rows.push({ engine: 'CPU engine (1 thread, Node)', ...(await measure(cpu, second, size, 'heun', rounds)) });
    log(`  CPU ${size}: done`);
  }
  Object.assign(globalThis, globals);
  let gpu: GPU | undefined = create([]);
  const adapter = await gpu.requestAdapter();
  const device = adapter ? await adapter.requestDevice({ label: 'nca blend bench' }) : undefined;
  const name = adapter ? adapterName(adapter.info) : 'no adapter';
  try {
    if (device) {
      const wgsl: Make = (o) => GpuEngine.create(first.model, { ...o, device });
      for (const size of sizes) {
        rows.push({ engine: `WGSL engine (Dawn, ${name})`, ...(await measure(wgsl, second, size, 'heun', rounds)) });
        log(`  WGSL ${size}: done`);
      }
    }
  } finally {
    device?.destroy();
    gpu = undefined;
  }
  return { rows, adapter: name };
}
