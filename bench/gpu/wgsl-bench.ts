import { readFileSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { parseArgs } from 'node:util';
import { create, globals } from 'webgpu';
import { acquireDevice, createEngine, type LoadedModel, type NcaEngine, parseModelText } from '../../src/index.js';
import { GOLDEN_FOLDERS, loadGolden } from '../../tests/ts/helpers/fixtures.js';
import { checkGoldenSet, GOLDEN_TOLERANCE, type GoldenResult } from './golden.js';
import { BENCH_SOLVERS, type BenchSolver, EVALS_PER_STEP, fieldFlopsPerCell, fieldFlopsPerSecond, peakTflops } from './roofline.js';

// The WGSL engine on a real GPU, through Dawn in Node (scripts/gpu/bench-wgsl.sh bundles this
// file with scripts/gpu/prepare-wgsl-carry.sh and runs it there): the golden fixtures on that
// adapter, then steps/s for Euler, Heun and RK4 at each size, with the fraction of the fp32
// roofline. Markdown on stdout, progress on stderr, the rows as JSON with --json.
// Exit status: 0, 1 when the run failed (no adapter, a GPU error), 2 when a golden case failed.

const HELP = `usage: node bench-wgsl.mjs [options]
  --fixtures DIR     golden fixtures (default tests/fixtures)
  --model DIR        folder of the benchmarked model.json (default FIXTURES/golden)
  --sizes LIST       grid sizes, comma or space separated (default 256,512,1024)
  --peak-tflops N    fp32 peak of the card (default NCA_PEAK_TFLOPS, else the H100 SXM's 66.9)
  --budget-ms N      timed milliseconds per solver and size (default 1500)
  --deadline-s N     skip the cells left after this many seconds in all (default 300)
  --dawn FLAG        a flag for Dawn's create(), repeatable (default backend=vulkan)
  --json FILE        also write the results as JSON
  --skip-golden      no golden check`;

/** Steps per submission at most while timing (one command buffer holds them all). */
const MAX_CHUNK = 1024;

interface BenchRow {
  readonly solver: BenchSolver;
  readonly size: number;
  readonly steps: number;
  readonly seconds: number;
  readonly stepsPerSecond: number;
  readonly gflops: number;
  readonly fractionOfPeak: number;
  /** Step count at the first divergence event (the kernels do the same work either way). */
  readonly divergedAt?: number;
}

interface Options {
  readonly fixtures: string;
  readonly modelDir: string;
  readonly sizes: readonly number[];
  readonly peak: number;
  readonly budgetMs: number;
  readonly deadlineS: number;
  readonly dawn: readonly string[];
  readonly json: string | undefined;
  readonly golden: boolean;
}

function positive(text: string | undefined, fallback: number, what: string): number {
  if (text === undefined) return fallback;
  const v = Number(text);
  if (!Number.isFinite(v) || v <= 0) throw new RangeError(`${what} must be a positive number, got ${JSON.stringify(text)}`);
  return v;
}

function options(argv: readonly string[]): Options | null {
  const { values } = parseArgs({
    args: [...argv],
    options: {
      fixtures: { type: 'string' },
      model: { type: 'string' },
      sizes: { type: 'string' },
      'peak-tflops': { type: 'string' },
      'budget-ms': { type: 'string' },
      'deadline-s': { type: 'string' },
      dawn: { type: 'string', multiple: true },
      json: { type: 'string' },
      'skip-golden': { type: 'boolean' },
      help: { type: 'boolean' },
    },
  });
  if (values.help) return null;
  const fixtures = values.fixtures ?? 'tests/fixtures';
  const sizes = (values.sizes ?? '256,512,1024')
    .split(/[\s,]+/)
    .filter((s) => s !== '')
    .map((s) => {
      const n = Number(s);
      if (!Number.isInteger(n) || n < 8 || n > 8192) throw new RangeError(`size ${JSON.stringify(s)} must be an integer in [8, 8192]`);
      return n;
    });
  if (sizes.length === 0) throw new RangeError('--sizes is empty');
  return {
    fixtures,
    modelDir: values.model ?? join(fixtures, 'golden'),
    sizes,
    peak: peakTflops(values['peak-tflops'], process.env['NCA_PEAK_TFLOPS']),
    budgetMs: positive(values['budget-ms'], 1500, '--budget-ms'),
    deadlineS: positive(values['deadline-s'], 300, '--deadline-s'),
    dawn: values.dawn ?? ['backend=vulkan'],
    json: values.json,
    golden: !values['skip-golden'],
  };
}

const log = (line: string): void => {
  process.stderr.write(`${line}\n`);
};

function loadModelDir(dir: string): LoadedModel {
  const model = parseModelText(readFileSync(join(dir, 'model.json'), 'utf8'));
  return { model, onnx: new Uint8Array(readFileSync(join(dir, model.files.onnx ?? 'field.onnx'))) };
}

/**
 * Warm-up (one step: pipelines, buffers), then a calibration that doubles the steps per
 * submission until one takes an eighth of the budget, then timed submissions of that many
 * steps until the budget is spent. Every submission is waited for (the engine's step reads
 * its divergence flag back, and the queue is drained), so the time is the GPU's.
 */
async function timeSteps(engine: NcaEngine, device: GPUDevice, budgetMs: number): Promise<{ steps: number; seconds: number }> {
  const run = async (n: number): Promise<number> => {
    const t = performance.now();
    await engine.step(n);
    await device.queue.onSubmittedWorkDone();
    return performance.now() - t;
  };
  await run(1);
  let chunk = 1;
  while (chunk < MAX_CHUNK && (await run(chunk)) < budgetMs / 8) chunk = Math.min(MAX_CHUNK, chunk * 2);
  let steps = 0;
  const t0 = performance.now();
  do {
    await run(chunk);
    steps += chunk;
  } while (performance.now() - t0 < budgetMs);
  return { steps, seconds: (performance.now() - t0) / 1000 };
}

function fmt(x: number): string {
  if (x >= 100) return x.toFixed(0);
  if (x >= 10) return x.toFixed(1);
  return x.toFixed(2);
}

function msPerStep(stepsPerSecond: number): string {
  const ms = 1000 / stepsPerSecond;
  return ms >= 100 ? ms.toFixed(0) : ms.toPrecision(3);
}

function table(head: readonly string[], rows: readonly (readonly string[])[], right: number): string[] {
  const align = head.map((_, i) => (i >= right ? '---:' : '---'));
  return [head, align, ...rows].map((r) => `| ${r.join(' | ')} |`);
}

async function main(): Promise<number> {
  const opts = options(process.argv.slice(2));
  if (!opts) {
    console.log(HELP);
    return 0;
  }
  const started = performance.now();
  Object.assign(globalThis, globals);
  let gpu: GPU | undefined = create([...opts.dawn]);
  const probe = await gpu.requestAdapter({ powerPreference: 'high-performance' });
  if (!probe) {
    log(
      `no WebGPU adapter (Dawn flags ${opts.dawn.join(' ')}; VK_DRIVER_FILES=${process.env['VK_DRIVER_FILES'] ?? 'unset'}, VK_ICD_FILENAMES=${process.env['VK_ICD_FILENAMES'] ?? 'unset'})`,
    );
    return 1;
  }
  const features = [...probe.features].sort();
  const limits = probe.limits;
  const acquired = await acquireDevice(gpu, 'nca wgsl bench device');
  const device = acquired.device;
  const gpuErrors: string[] = [];
  device.addEventListener('uncapturederror', (ev) => {
    gpuErrors.push((ev as GPUUncapturedErrorEvent).error.message);
  });
  log(`adapter: ${acquired.adapterName}${acquired.fallback ? ' (software fallback adapter)' : ''}`);

  const out: string[] = [];
  out.push('## WGSL engine: Dawn in Node', '');
  out.push(`- adapter: ${acquired.adapterName}${acquired.fallback ? ' (a software fallback adapter, not a GPU)' : ''}`);
  out.push(`- Dawn flags: ${opts.dawn.join(' ') || '(none)'}; Node ${process.version}`);
  out.push(`- adapter features: ${features.join(', ') || '(none)'}`);
  out.push(
    `- adapter limits: maxComputeWorkgroupStorageSize ${limits.maxComputeWorkgroupStorageSize}, maxComputeInvocationsPerWorkgroup ${limits.maxComputeInvocationsPerWorkgroup}, maxStorageBufferBindingSize ${limits.maxStorageBufferBindingSize}`,
  );

  let goldenFailed = false;
  try {
    if (opts.golden) {
      const results: GoldenResult[] = [];
      for (const folder of GOLDEN_FOLDERS) {
        const set = loadGolden(folder, opts.fixtures);
        const engine = await createEngine({ model: set.model, onnx: set.onnx }, { backend: 'webgpu', device, width: set.width, height: set.height, seed: set.seed });
        try {
          results.push(...(await checkGoldenSet(engine, set, folder)));
        } finally {
          engine.destroy();
        }
      }
      const worst = results.reduce((m, r) => Math.max(m, r.maxAbsError), 0);
      const failed = results.filter((r) => !r.pass);
      goldenFailed = failed.length > 0;
      const verdict = `${goldenFailed ? 'FAIL' : 'PASS'}: ${results.length - failed.length}/${results.length} cases within ${GOLDEN_TOLERANCE.toExponential(0)}, max abs error ${worst.toExponential(2)}`;
      log(`golden: ${verdict}`);
      out.push('', `### Golden fixtures on this adapter (tolerance ${GOLDEN_TOLERANCE.toExponential(0)})`, '', `**${verdict}**`, '');
      out.push(
        ...table(
          ['set', 'case', 'max abs error', 'result'],
          results.map((r) => [r.set, r.title, r.maxAbsError.toExponential(2), r.pass ? 'pass' : 'FAIL']),
          2,
        ),
      );
    }

    const loaded = loadModelDir(opts.modelDir);
    const flopsPerCell = fieldFlopsPerCell(loaded.model.channels, loaded.model.hidden);
    const rows: BenchRow[] = [];
    const skipped: string[] = [];
    for (const size of opts.sizes) {
      for (const solver of BENCH_SOLVERS) {
        if ((performance.now() - started) / 1000 > opts.deadlineS) {
          skipped.push(`${solver}@${size}`);
          continue;
        }
        const engine = await createEngine(loaded, { backend: 'webgpu', device, width: size, height: size, solver, dt: 1 });
        let divergedAt: number | undefined;
        engine.on('diverged', (ev) => {
          divergedAt ??= ev.step;
        });
        try {
          const { steps, seconds } = await timeSteps(engine, device, opts.budgetMs);
          const stepsPerSecond = steps / seconds;
          const flops = fieldFlopsPerSecond(stepsPerSecond, solver, size, flopsPerCell);
          const row: BenchRow = {
            solver,
            size,
            steps,
            seconds,
            stepsPerSecond,
            gflops: flops / 1e9,
            fractionOfPeak: flops / (opts.peak * 1e12),
            ...(divergedAt === undefined ? {} : { divergedAt }),
          };
          rows.push(row);
          log(`  ${solver.padEnd(5)} ${String(size).padStart(5)}  ${fmt(stepsPerSecond)} steps/s  ${(100 * row.fractionOfPeak).toPrecision(3)}% of peak`);
        } finally {
          engine.destroy();
        }
      }
    }
    if (gpuErrors.length > 0) throw new Error(`GPU errors: ${gpuErrors.join('; ')}`);

    out.push('', '### Steps per second', '');
    out.push(
      `Model ${opts.modelDir} (C = ${loaded.model.channels}, hidden = ${loaded.model.hidden}), dt 1; ${flopsPerCell} FLOP per cell per field evaluation (evaluations per step: ${BENCH_SOLVERS.map((s) => `${s} ${EVALS_PER_STEP[s]}`).join(', ')}); fp32 peak ${opts.peak} TFLOP/s; ${opts.budgetMs} ms timed per cell after a warm-up.`,
      '',
    );
    out.push(
      ...table(
        ['solver', 'size', 'steps/s', 'ms/step', 'field GFLOP/s', '% of fp32 peak', 'timed steps'],
        rows.map((r) => [
          r.solver,
          `${r.size}`,
          fmt(r.stepsPerSecond),
          msPerStep(r.stepsPerSecond),
          fmt(r.gflops),
          (100 * r.fractionOfPeak).toPrecision(3),
          `${r.steps}${r.divergedAt === undefined ? '' : ` (diverged at step ${r.divergedAt}, warm-up counted)`}`,
        ]),
        2,
      ),
    );
    if (skipped.length > 0) out.push('', `Skipped after the ${opts.deadlineS} s deadline: ${skipped.join(', ')}.`);
    console.log(out.join('\n'));
    if (opts.json) {
      const doc = {
        adapter: acquired.adapterName,
        fallback: acquired.fallback,
        peakTflops: opts.peak,
        flopsPerCell,
        goldenPass: opts.golden ? !goldenFailed : null,
        rows,
        skipped,
      };
      writeFileSync(opts.json, `${JSON.stringify(doc, null, 2)}\n`);
    }
  } finally {
    device.destroy();
    // dawn.node keeps the process alive while its GPU object is reachable.
    gpu = undefined;
  }
  return goldenFailed ? 2 : 0;
}

main().then(
  (code) => process.exit(code),
  (e: unknown) => {
    log(`bench-wgsl failed: ${e instanceof Error ? (e.stack ?? e.message) : String(e)}`);
    process.exit(1);
  },
);
