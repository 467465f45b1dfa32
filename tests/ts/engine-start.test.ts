import { afterAll, describe, expect, it } from 'vitest';
import { CpuEngine } from '../../src/cpu/cpu-engine.js';
import { EngineStartError, NoAdapterError } from '../../src/errors.js';
import { GpuEngine } from '../../src/gpu/gpu-engine.js';
import { chooseBackend, sharedDeviceLeases } from '../../src/host/backend.js';
import { startEngine } from '../../src/host/factory.js';
import { Player } from '../../src/host/player.js';
import { loadGolden } from './helpers/fixtures.js';
import { describeGpu, getGpu, releaseGpu, withFallbackFlag } from './helpers/gpu.js';

// An engine that cannot start is an EngineStartError with the platform's error as its
// cause, and backend 'auto' then starts the other engine and says why (src/host/factory.ts).
// The CPU engine is made to fail for real: onnxruntime-web given bytes that are no ONNX
// model refuses to create its session, as it refuses under a policy without
// 'wasm-unsafe-eval' (tests/e2e/widget-hygiene.spec.ts shows that case in Chromium).

const golden = loadGolden();
const settings = { width: 16, height: 16, seed: 2, solver: 'euler', dt: 1 } as const;
/** The model with a field.onnx onnxruntime-web cannot open. */
const broken = { model: golden.model, onnx: new Uint8Array([1, 2, 3, 4, 5, 6, 7, 8]) };
const gpuHandle = await getGpu();

afterAll(async () => {
  await releaseGpu();
});

const noAdapterGpu = { requestAdapter: () => Promise.resolve(null), getPreferredCanvasFormat: () => 'rgba8unorm' } as unknown as GPU;

describe('an engine that cannot start', () => {
  it('the CPU engine: an EngineStartError naming the CPU engine, with the cause attached', async () => {
    const err = await startEngine(broken, { ...settings, backend: 'cpu' }).catch((e: unknown) => e);
    expect(err).toBeInstanceOf(EngineStartError);
    expect(err).toMatchObject({ backend: 'cpu' });
    expect((err as Error).message).toMatch(/^the CPU engine could not start: /);
    expect((err as Error).cause).toBeDefined();
  });

  it("'auto' without any WebGPU adapter and a CPU engine that cannot start: the CPU engine's error", async () => {
    await expect(startEngine(broken, { ...settings, gpu: noAdapterGpu })).rejects.toBeInstanceOf(EngineStartError);
  });

  it("'webgpu' without an adapter is the typed NoAdapterError, never the CPU engine", async () => {
    await expect(startEngine({ model: golden.model, onnx: golden.onnx }, { ...settings, backend: 'webgpu', gpu: noAdapterGpu })).rejects.toBeInstanceOf(NoAdapterError);
  });
});

describeGpu("'auto' falls through to the other engine (Dawn)", gpuHandle, () => {
  it('on a software adapter it prefers the CPU engine; when that cannot start, WebGPU runs and the reason says why', async () => {
    const dawn = gpuHandle?.gpu;
    if (!dawn) throw new Error('no GPU object');
    const gpu = withFallbackFlag(dawn, true);
    expect((await chooseBackend('auto', gpu)).backend).toBe('cpu');
    const healthy = await startEngine({ model: golden.model, onnx: golden.onnx }, { ...settings, gpu });
    expect(healthy.engine).toBeInstanceOf(CpuEngine);
    healthy.engine.destroy();
    const started = await startEngine(broken, { ...settings, gpu });
    try {
      expect(started.engine).toBeInstanceOf(GpuEngine);
      expect(started.choice.backend).toBe('webgpu');
      expect(started.choice.reason).toMatch(/^WebGPU engine on .+: the CPU engine could not start: /);
      await started.engine.step(2);
      expect(started.engine.steps).toBe(2);
    } finally {
      started.engine.destroy();
    }
    // A Player under 'auto' takes the same way, for every lane.
    const player = new Player(broken, { engineOptions: () => settings, lanes: 2, gpu, frames: { request: () => 0, cancel: () => undefined } });
    try {
      await player.start();
      expect(player.choice?.reason).toContain('the CPU engine could not start');
      expect(player.lanes.map((l) => l.engine.backend)).toEqual(['webgpu', 'webgpu']);
    } finally {
      player.destroy();
    }
    expect(sharedDeviceLeases(gpu)).toBe(0);
  });
});
