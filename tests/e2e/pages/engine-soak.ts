import { liveOrtSessions } from '../../../src/cpu/ort-field.js';
import { acquireDevice, CpuEngine, GpuEngine, loadModel, type NcaEngine } from '../../../src/index.js';
import { countBuffers } from '../../ts/helpers/buffer-count.js';

// The page side of tests/e2e/soak.spec.ts's engine soak: each engine created, stepped, read and
// destroyed `cycles` times in this page, as tests/ts/soak.test.ts does in Node. It hands back
// the count that must come back exactly (the device's live buffers, counted on the device
// itself; onnxruntime-web's open sessions) at the start, the middle and the end, with the JS
// heap after a collection at the same instants for the notes, and whether the last engine
// destroyed became garbage.

export interface SoakReport {
  readonly seconds: number;
  readonly counts: number[];
  readonly heapMiB: string[];
  readonly created: number;
  /** Whether an engine destroyed and dropped after the cycles was garbage after a few collections. */
  readonly collected: boolean;
}

/** Chromium's window.gc (--js-flags=--expose-gc, playwright.config.ts). */
function gc(): void {
  const collect = (globalThis as { gc?: () => void }).gc;
  if (!collect) throw new Error('no window.gc: launch Chromium with --js-flags=--expose-gc');
  collect();
}

const grid = { width: 16, height: 16, seed: 1 } as const;

function heapMiB(): string {
  gc();
  const m = (performance as Performance & { memory?: { usedJSHeapSize: number } }).memory;
  return m ? (m.usedJSHeapSize / 2 ** 20).toFixed(1) : 'n/a';
}

/**
 * One more cycle, in a function of its own (a suspended async function keeps its locals, so the
 * loop's last engine would stay reachable from soak's frame), then whether its engine is garbage.
 */
async function collectable(make: (i: number) => Promise<NcaEngine>): Promise<boolean> {
  const ref = await (async () => {
    const engine = await make(0);
    await engine.step(1);
    engine.destroy();
    return new WeakRef(engine);
  })();
  for (let i = 0; i < 10 && ref.deref() !== undefined; i++) {
    await new Promise((r) => setTimeout(r, 10));
    gc();
  }
  return ref.deref() === undefined;
}

async function soak(cycles: number, make: (i: number) => Promise<NcaEngine>, count: () => number): Promise<Omit<SoakReport, 'created'>> {
  const counts: number[] = [];
  const heap: string[] = [];
  const mark = (): void => {
    counts.push(count());
    heap.push(heapMiB());
  };
  const t0 = performance.now();
  mark();
  for (let i = 0; i < cycles; i++) {
    const engine = await make(i);
    await engine.step(2);
    await engine.readState();
    engine.destroy();
    await new Promise((r) => setTimeout(r, 0)); // a CPU engine's session is released once its queued work is done
    if (i + 1 === Math.floor(cycles / 2)) mark();
  }
  await new Promise((r) => setTimeout(r, 50));
  mark();
  const seconds = (performance.now() - t0) / 1000;
  return { seconds, counts, heapMiB: heap, collected: await collectable(make) };
}

async function cpu(modelUrl: string, cycles: number): Promise<SoakReport> {
  const { model, onnx } = await loadModel(modelUrl);
  if (!onnx) throw new Error(`${modelUrl} has no field.onnx`);
  const report = await soak(cycles, (i) => CpuEngine.create(model, onnx, { ...grid, solver: i % 2 ? 'rk4' : 'heun' }), liveOrtSessions);
  return { ...report, created: cycles };
}

async function webgpu(modelUrl: string, cycles: number): Promise<SoakReport> {
  const { model } = await loadModel(modelUrl);
  const { device } = await acquireDevice(navigator.gpu, 'nca soak device');
  const counted = countBuffers(device);
  try {
    const report = await soak(cycles, (i) => GpuEngine.create(model, { ...grid, device, solver: i % 2 ? 'rk4' : 'heun' }), counted.live);
    return { ...report, created: counted.created() };
  } finally {
    device.destroy();
  }
}

(window as unknown as { engineSoak: unknown }).engineSoak = { cpu, webgpu };
(window as unknown as { engineSoakReady: boolean }).engineSoakReady = true;
