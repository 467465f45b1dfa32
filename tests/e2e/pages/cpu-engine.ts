import { CpuEngine } from '../../../src/cpu/cpu-engine.js';
import { encodeFloat32 } from '../../../src/model/base64.js';
import { parseModelText } from '../../../src/model/model.js';
import { decodeGolden, maxAbsDiff, type RawGolden } from '../../ts/helpers/golden-format.js';

// The page side of tests/e2e/cpu-threads.spec.ts: runs the CPU engine with a thread count
// (cpuThreads; undefined = the engine's default) and hands back every final state as the
// base64 of its bytes, so the spec can compare pages bit for bit. onnxruntime-web keeps one
// thread count per page, so each count gets a page of its own.

interface Threads {
  readonly isolated: boolean;
  readonly count: number;
  readonly reason: string;
}

async function fetchModel(modelUrl: string): Promise<{ model: ReturnType<typeof parseModelText>; onnx: Uint8Array }> {
  const model = parseModelText(await (await fetch(modelUrl)).text());
  const onnxUrl = new URL(model.files.onnx ?? 'field.onnx', new URL(modelUrl, location.href));
  return { model, onnx: new Uint8Array(await (await fetch(onnxUrl)).arrayBuffer()) };
}

function threadsOf(engine: CpuEngine): Threads {
  return { isolated: globalThis.crossOriginIsolated === true, ...engine.threads };
}

/** Every case of a golden set (tests/fixtures/<folder>): its max abs error and its state's bytes. */
async function golden(folder: string, cpuThreads?: number): Promise<{ threads: Threads; cases: { title: string; error: number; bits: string }[] }> {
  const base = `/tests/fixtures/${folder}/`;
  const raw = (await (await fetch(`${base}golden.json`)).json()) as RawGolden;
  const { model, onnx } = await fetchModel(`${base}${raw.model}`);
  const set = decodeGolden(raw, model, onnx);
  const engine = await CpuEngine.create(model, onnx, { width: set.width, height: set.height, seed: set.seed, ...(cpuThreads ? { cpuThreads } : {}) });
  try {
    const cases = [];
    for (const [i, c] of set.cases.entries()) {
      await engine.reset(set.seed);
      engine.setSolver(c.solver);
      engine.setDt(c.dt);
      engine.setSpacing(c.dx, c.dy);
      engine.setAngle(c.angle);
      await engine.step(c.steps);
      const state = await engine.readState();
      cases.push({ title: `${folder} #${i} ${c.title}`, error: maxAbsDiff(state, c.state), bits: encodeFloat32(state) });
    }
    return { threads: threadsOf(engine), cases };
  } finally {
    engine.destroy();
  }
}

/** A model on a larger grid (where onnxruntime's kernels do split among threads), every solver, with a dt map. */
async function grid(modelUrl: string, width: number, height: number, steps: number, cpuThreads?: number): Promise<{ threads: Threads; runs: { title: string; bits: string }[] }> {
  const { model, onnx } = await fetchModel(modelUrl);
  const runs = [];
  let threads: Threads | undefined;
  const dtMap = Float32Array.from({ length: width * height }, (_, i) => 0.25 + (i % 7) * 0.1);
  for (const solver of ['euler', 'heun', 'rk4', 'ssprk3'] as const) {
    for (const dt of [1, dtMap]) {
      const engine = await CpuEngine.create(model, onnx, { width, height, seed: 3, solver, dt, dx: 1.25, ...(cpuThreads ? { cpuThreads } : {}) });
      try {
        await engine.step(steps);
        runs.push({ title: `${solver} dt ${typeof dt === 'number' ? dt : 'map'}`, bits: encodeFloat32(await engine.readState()) });
        threads = threadsOf(engine);
      } finally {
        engine.destroy();
      }
    }
  }
  if (!threads) throw new Error('no run');
  return { threads, runs };
}

Object.assign(window, { cpuEnginePage: { golden, grid }, cpuEnginePageReady: true });
