import { parseModelText } from '../src/model/model.js';
import type { SolverName } from '../src/solvers/tableaux.js';
import { EngineSlicer, isCpuConfig } from './cpu-configs.js';

// One CPU engine configuration per page (cpu-page.html?config=...), so each has its own
// onnxruntime-web with its own thread count; bench/browser-driver.mjs times them in turn.

interface CpuPage {
  init(modelUrl: string): Promise<{ isolated: boolean }>;
  prepare(size: number, solver: SolverName): Promise<{ msPerStep: number; threads: string }>;
  slice(ms: number, chunk: number): Promise<number>;
  dispose(): void;
}

const config = new URLSearchParams(location.search).get('config') ?? '';
if (!isCpuConfig(config)) throw new Error(`cpu-page.html: unknown config ${JSON.stringify(config)}`);
let slicer: EngineSlicer | undefined;
const need = (): EngineSlicer => {
  if (!slicer) throw new Error('cpu-page: init first');
  return slicer;
};

const page: CpuPage = {
  async init(modelUrl) {
    const model = parseModelText(await (await fetch(modelUrl)).text());
    const onnxUrl = new URL(model.files.onnx ?? 'field.onnx', new URL(modelUrl, location.href));
    slicer = new EngineSlicer(config, model, new Uint8Array(await (await fetch(onnxUrl)).arrayBuffer()));
    return { isolated: globalThis.crossOriginIsolated === true };
  },
  async prepare(size, solver) {
    const msPerStep = await need().prepare(size, solver);
    return { msPerStep, threads: need().threads };
  },
  slice: (ms, chunk) => need().slice(ms, chunk),
  dispose: () => need().dispose(),
};
Object.assign(window, { cpuPage: page, cpuPageReady: true });
