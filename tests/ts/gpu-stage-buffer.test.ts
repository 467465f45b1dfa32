import { afterAll, expect, it } from 'vitest';
import { EngineConfigError } from '../../src/errors.js';
import { GpuEngine } from '../../src/gpu/gpu-engine.js';
import { channelQuads } from '../../src/gpu/shader-source.js';
import { countBuffers } from './helpers/buffer-count.js';
import { loadGolden } from './helpers/fixtures.js';
import { describeGpu, getGpu, newDevice, releaseGpu, withValidation } from './helpers/gpu.js';

// The stage-derivative buffer k is sized by the installed solver's stages (grown when a solver
// with more is installed, never shrunk), not by the most stages of any solver: a grid that fits
// RK4's 4 slots is not refused because dopri5 would need 7, and a solver that does not fit is
// refused when it is chosen (creation, setSolver), as an EngineConfigError naming it.
const golden = loadGolden();
const gpuHandle = await getGpu();

afterAll(async () => {
  await releaseGpu();
});

describeGpu('WebGPU engine: the k buffer follows the solver (Dawn)', gpuHandle, () => {
  it('a grid whose 4 k slots fit the device but 7 do not runs rk4; dopri5 is refused at creation and at setSolver', async () => {
    const device = await newDevice('nca k-size test device');
    try {
      const limit = Math.min(device.limits.maxStorageBufferBindingSize, device.limits.maxBufferSize);
      const align = device.limits.minStorageBufferOffsetAlignment;
      const bytesPerCell = channelQuads(golden.model.channels) * 16;
      // A square grid of about limit / 6.5 bytes per state: between the 4-slot and 7-slot bounds
      // (near the 7-slot one: the rk4 step on it is the slow part of this test).
      const side = Math.floor(Math.sqrt(limit / 6.5 / bytesPerCell));
      const stride = Math.ceil((side * side * bytesPerCell) / align) * align;
      expect(4 * stride).toBeLessThanOrEqual(limit);
      expect(7 * stride).toBeGreaterThan(limit);
      const grid = { width: side, height: side, seed: 3 };
      await expect(GpuEngine.create(golden.model, { ...grid, device, solver: 'dopri5' })).rejects.toThrow(/dopri5/);
      await expect(GpuEngine.create(golden.model, { ...grid, device, solver: 'dopri5' })).rejects.toBeInstanceOf(EngineConfigError);
      const e = await GpuEngine.create(golden.model, { ...grid, device, solver: 'rk4' });
      try {
        await withValidation(device, async () => {
          await e.step(1);
          expect(e.steps).toBe(1);
          let refused: unknown;
          try {
            e.setSolver('dopri5');
          } catch (err) {
            refused = err;
          }
          expect(refused).toBeInstanceOf(EngineConfigError);
          expect(String(refused)).toMatch(new RegExp(`${side} x ${side}.*dopri5.*7 stages`));
          // Refused before anything was queued: the engine still runs rk4.
          expect(e.solver).toBe('rk4');
          e.setSolver('bs3');
          e.setSolver('rk4');
          const state = await e.readState();
          expect(state.every(Number.isFinite)).toBe(true);
        });
        console.info(`k-size test: ${side} x ${side} grid, ${(stride / 1e6).toFixed(1)} MB per state, limit ${(limit / 1e6).toFixed(1)} MB`);
      } finally {
        e.destroy();
      }
    } finally {
      device.destroy();
    }
  });

  it('euler -> dopri5 -> euler on one engine grows k once, continues the state exactly, and leaks nothing', async () => {
    const device = await newDevice('nca k-growth test device');
    const counted = countBuffers(device);
    const grid = { width: 32, height: 32, seed: 5 };
    try {
      await withValidation(device, async () => {
        const e = await GpuEngine.create(golden.model, { ...grid, device, solver: 'euler' });
        const buffers = e.liveBuffers;
        await e.step(2);
        const afterEuler = await e.readState();
        e.setSolver('dopri5');
        await e.step(2);
        expect(e.liveBuffers).toBe(buffers);
        const afterDopri = await e.readState();
        e.setSolver('euler');
        await e.step(1);
        const afterBack = await e.readState();

        // The same steps on engines whose k never grew.
        const eulerOnly = await GpuEngine.create(golden.model, { ...grid, device, solver: 'euler' });
        await eulerOnly.step(2);
        expect(await eulerOnly.readState()).toEqual(afterEuler);
        const dopri = await GpuEngine.create(golden.model, { ...grid, device, solver: 'dopri5' });
        await dopri.writeState(afterEuler);
        await dopri.step(2);
        expect(await dopri.readState()).toEqual(afterDopri);
        await eulerOnly.writeState(afterDopri);
        await eulerOnly.step(1);
        expect(await eulerOnly.readState()).toEqual(afterBack);
        expect(afterDopri).not.toEqual(afterEuler);

        const stride =
          Math.ceil((grid.width * grid.height * channelQuads(golden.model.channels) * 16) / device.limits.minStorageBufferOffsetAlignment) *
          device.limits.minStorageBufferOffsetAlignment;
        // e: 1 slot, then 7 (the 1-slot buffer destroyed), none when back to euler; then eulerOnly's 1, dopri's 7.
        expect(counted.kSizes).toEqual([stride, 7 * stride, stride, 7 * stride]);
        for (const engine of [e, eulerOnly, dopri]) {
          engine.destroy();
          expect(engine.liveBuffers).toBe(0);
        }
      });
      expect(counted.live()).toBe(0);
    } finally {
      device.destroy();
    }
  });
});
