import { decodeFloat32, encodeFloat32 } from '../../../src/base64.js';
import { CpuEngine } from '../../../src/cpu/cpu-engine.js';
import { parseModelText } from '../../../src/model.js';
import type { ScalarOrMap } from '../../../src/params.js';
import type { SolverName } from '../../../src/tableaux.js';

// The page side of tests/e2e/cpu-threads.spec.ts: runs the CPU engine with a thread count
// (cpuThreads; undefined = the engine's default) and hands back every final state as the
// base64 of its bytes, so the spec can compare pages bit for bit. onnxruntime-web keeps one
// thread count per page, so each count gets a page of its own.

interface RawCase {
  solver: SolverName;
  dt: number;
  steps: number;
  dx: number | { map: string };
  dy: number | { map: string };
  /** The perception angle (radians; omitted = 0), like dx and dy a number or a map. */
  angle?: number | { map: string };
  state: string;
}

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

function maxAbsDiff(a: Float32Array, b: Float32Array): number {
  let m = a.length === b.length ? 0 : Number.POSITIVE_INFINITY;
  for (let i = 0; i < a.length; i++) {
    const d = Math.abs((a[i] ?? 0) - (b[i] ?? 0));
    m = Number.isNaN(d) ? Number.POSITIVE_INFINITY : Math.max(m, d);
  }
  return m;
}

/** Every case of a golden set (tests/fixtures/<folder>): its max abs error and its state's bytes. */
async function golden(folder: string, cpuThreads?: number): Promise<{ threads: Threads; cases: { title: string; error: number; bits: string }[] }> {
  const base = `/tests/fixtures/${folder}/`;
  const raw = (await (await fetch(`${base}golden.json`)).json()) as { model: string; width: number; height: number; seed: number; cases: RawCase[] };
  const { model, onnx } = await fetchModel(`${base}${raw.model}`);
  const plane = raw.width * raw.height;
  const scalarOrMap = (v: RawCase['dx']): ScalarOrMap => (typeof v === 'number' ? v : decodeFloat32(v.map, plane, 'map'));
  const engine = await CpuEngine.create(model, onnx, { width: raw.width, height: raw.height, seed: raw.seed, ...(cpuThreads ? { cpuThreads } : {}) });
  try {
    const cases = [];
    for (const [i, c] of raw.cases.entries()) {
      await engine.reset(raw.seed);
      engine.setSolver(c.solver);
      engine.setDt(c.dt);
      engine.setSpacing(scalarOrMap(c.dx), scalarOrMap(c.dy));
      engine.setAngle(scalarOrMap(c.angle ?? 0));
      await engine.step(c.steps);
      const state = await engine.readState();
      const want = decodeFloat32(c.state, state.length, `cases[${i}].state`);
      cases.push({ title: `${folder} #${i} ${c.solver} dt ${c.dt} steps ${c.steps}`, error: maxAbsDiff(state, want), bits: encodeFloat32(state) });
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
