import { afterAll, describe, expect, it } from 'vitest';
import { CpuEngine } from '../../src/cpu/cpu-engine.js';
import { DeviceLostError, EngineConfigError, NoAdapterError, OnnxMissingError, WebGPUUnavailableError } from '../../src/errors.js';
import { acquireDevice } from '../../src/gpu/device.js';
import { GpuEngine } from '../../src/gpu/gpu-engine.js';
import { chooseBackend, sharedDeviceLeases } from '../../src/host/backend.js';
import { createEngine } from '../../src/host/factory.js';
import { countBuffers } from './helpers/buffer-count.js';
import { loadGolden } from './helpers/fixtures.js';
import { describeGpu, getGpu, newDevice, releaseGpu, withFallbackFlag, withValidation } from './helpers/gpu.js';

const golden = loadGolden();
const size = { width: 32, height: 32, seed: 1 };
const gpuHandle = await getGpu();

afterAll(async () => {
  await releaseGpu();
});

describe('capability boundary', () => {
  it('no WebGPU at all is a WebGPUUnavailableError', async () => {
    await expect(acquireDevice(undefined)).rejects.toBeInstanceOf(WebGPUUnavailableError);
  });

  // A GPU object whose adapter request finds nothing: what a browser with WebGPU
  // but no usable adapter returns.
  const noAdapter = { requestAdapter: () => Promise.resolve(null) } as unknown as GPU;

  it('no adapter is a NoAdapterError', async () => {
    await expect(acquireDevice(noAdapter)).rejects.toBeInstanceOf(NoAdapterError);
  });

  it('the factory falls back to the CPU engine without an adapter, and needs the ONNX for it', async () => {
    const e = await createEngine({ model: golden.model, onnx: golden.onnx }, { ...size, gpu: noAdapter });
    try {
      expect(e).toBeInstanceOf(CpuEngine);
      expect(e.backend).toBe('cpu');
    } finally {
      e.destroy();
    }
    await expect(createEngine({ model: golden.model }, { ...size, gpu: noAdapter })).rejects.toBeInstanceOf(OnnxMissingError);
    await expect(createEngine({ model: golden.model, onnx: golden.onnx }, { ...size, gpu: noAdapter, backend: 'webgpu' })).rejects.toBeInstanceOf(NoAdapterError);
  });
});

describeGpu('WebGPU engine lifecycle (Dawn)', gpuHandle, () => {
  /** Dawn's GPU object with its (SwiftShader, fallback) adapter presented as a hardware one. */
  it("'auto' means the CPU engine on a fallback adapter and WebGPU on a hardware one; 'webgpu' forces WebGPU", async () => {
    const dawn = gpuHandle?.gpu;
    if (!dawn) throw new Error('no GPU object');
    const loaded = { model: golden.model, onnx: golden.onnx };
    expect(await chooseBackend('auto', dawn)).toMatchObject({ backend: 'cpu' });
    const onFallback = await createEngine(loaded, { ...size, gpu: dawn });
    expect(onFallback).toBeInstanceOf(CpuEngine);
    onFallback.destroy();
    const forced = await createEngine(loaded, { ...size, gpu: dawn, backend: 'webgpu' });
    expect(forced).toBeInstanceOf(GpuEngine);
    forced.destroy();
    const hardware = withFallbackFlag(dawn, false);
    expect(await chooseBackend('auto', hardware)).toMatchObject({ backend: 'webgpu' });
    const e = await createEngine(loaded, { ...size, gpu: hardware });
    expect(e).toBeInstanceOf(GpuEngine);
    e.destroy();
  });

  it('engines of the factory share one device and give it back on destroy(); the last one destroys it', async () => {
    const dawn = gpuHandle?.gpu;
    if (!dawn) throw new Error('no GPU object');
    const gpu = withFallbackFlag(dawn, false);
    const loaded = { model: golden.model, onnx: golden.onnx };
    const a = (await createEngine(loaded, { ...size, gpu })) as GpuEngine;
    const b = (await createEngine(loaded, { ...size, gpu, backend: 'webgpu' })) as GpuEngine;
    expect(b.device).toBe(a.device);
    expect(sharedDeviceLeases(gpu)).toBe(2);
    const device = a.device;
    let lost = false;
    void device.lost.then(() => {
      lost = true;
    });
    await a.step(1);
    a.destroy();
    a.destroy();
    expect(sharedDeviceLeases(gpu)).toBe(1);
    await b.step(1);
    await new Promise((r) => setTimeout(r, 20));
    expect(lost).toBe(false);
    b.destroy();
    expect(sharedDeviceLeases(gpu)).toBe(0);
    const info = await device.lost;
    expect(info.reason).toBe('destroyed');
    // The next engine probes a new device.
    const c = (await createEngine(loaded, { ...size, gpu })) as GpuEngine;
    expect(c.device).not.toBe(device);
    await c.step(1);
    c.destroy();
    await c.device.lost;
  });

  it('an engine that fails to build gives its lease back', async () => {
    const dawn = gpuHandle?.gpu;
    if (!dawn) throw new Error('no GPU object');
    const gpu = withFallbackFlag(dawn, false);
    await expect(createEngine({ model: golden.model }, { ...size, gpu, dt: -1 })).rejects.toBeInstanceOf(EngineConfigError);
    expect(sharedDeviceLeases(gpu)).toBe(0);
  });

  it('create/destroy many engines leaves no live buffers (counted on the device)', async () => {
    const device = await newDevice('nca leak test device');
    const counted = countBuffers(device);
    try {
      await withValidation(device, async () => {
        for (let i = 0; i < 25; i++) {
          const e = await GpuEngine.create(golden.model, { ...size, device, solver: i % 2 ? 'rk4' : 'heun' });
          await e.step(1);
          await e.readState();
          e.setSolver('euler');
          e.setDt(0.5);
          await e.reset(i);
          expect(e.liveBuffers).toBeGreaterThan(0);
          e.destroy();
          expect(e.liveBuffers).toBe(0);
        }
      });
      expect(counted.created()).toBeGreaterThan(25 * 10);
      expect(counted.live()).toBe(0);
    } finally {
      device.destroy();
    }
  });

  it('a lost device reaches the host as an event, then calls throw DeviceLostError', async () => {
    const device = await newDevice('nca device-lost test device');
    const e = await GpuEngine.create(golden.model, { ...size, device });
    const lost: string[] = [];
    e.on('devicelost', (ev) => lost.push(ev.reason));
    // The engine does not own this device, so losing it is news to the engine.
    device.destroy();
    await device.lost;
    await Promise.resolve();
    expect(lost).toEqual(['destroyed']);
    expect(() => e.step()).toThrow(DeviceLostError);
    e.destroy();
  });

  it('uncaptured GPU errors reach the host as events', async () => {
    const device = await newDevice('nca uncaptured-error test device');
    const e = await GpuEngine.create(golden.model, { ...size, device });
    try {
      const errors: string[] = [];
      e.on('gpuerror', (ev) => errors.push(ev.message));
      // MAP_READ may only be combined with COPY_DST: a validation error nobody captures.
      device.createBuffer({ label: 'nca deliberately invalid', size: 16, usage: GPUBufferUsage.MAP_READ | GPUBufferUsage.STORAGE });
      await device.queue.onSubmittedWorkDone();
      for (let i = 0; i < 20 && errors.length === 0; i++) await new Promise((r) => setTimeout(r, 10));
      expect(errors.length).toBeGreaterThan(0);
    } finally {
      e.destroy();
      device.destroy();
    }
  });
});
