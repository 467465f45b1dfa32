import { afterAll, expect, it } from 'vitest';
import { GpuEngine } from '../../src/gpu/gpu-engine.js';
import { maxAbs, maxAbsDiff } from './helpers/fixtures.js';
import { describeGpu, getGpu, newDevice, releaseGpu, withValidation } from './helpers/gpu.js';
import { randomModel, referenceRun } from './helpers/reference.js';

// Model shapes and parameters the golden fixture does not cover, checked against a
// plain-loop reference of the documented field: channel counts that leave padding in
// the last vec4 quad, a hidden size that is not a multiple of 4, per-pixel dt and
// spacing maps. Tolerance 1e-4 max abs error, as for the golden fixtures.
const TOLERANCE = 1e-4;
const gpuHandle = await getGpu();

afterAll(async () => {
  await releaseGpu();
});

describeGpu('WebGPU engine on other model shapes (Dawn)', gpuHandle, () => {
  it.each([
    [3, 5, 'heun'],
    [5, 7, 'rk4'],
    [16, 9, 'ssprk3'],
  ] as const)('channels %i, hidden %i, %s, with dt and spacing maps', async (channels, hidden, solver) => {
    // Weights shrink with the fan-in so a few steps stay in a moderate range.
    const model = randomModel(channels, hidden, 0.6 / Math.sqrt(channels));
    const W = 12;
    const H = 10;
    const cells = W * H;
    const dt = Float32Array.from({ length: cells }, (_, i) => 0.25 + (i % 7) * 0.05);
    const dx = Float32Array.from({ length: cells }, (_, i) => 0.8 + (i % 5) * 0.1);
    const dy = 1.25;
    const device = await newDevice('nca shapes test device');
    const engine = await GpuEngine.create(model, { width: W, height: H, seed: 5, solver, dt, dx, dy, device });
    try {
      const got = await withValidation(device, async () => {
        await engine.step(3);
        return engine.readState();
      });
      const invDx = dx.map((v) => 1 / v);
      const invDy = new Float32Array(cells).fill(1 / dy);
      const want = referenceRun(model, 5, H, W, solver, dt, invDx, invDy, 3);
      expect(maxAbsDiff(want, referenceRun(model, 5, H, W, solver, dt, invDx, invDy, 0))).toBeGreaterThan(100 * TOLERANCE);
      expect(maxAbs(want)).toBeLessThan(50);
      expect(maxAbsDiff(got, want)).toBeLessThanOrEqual(TOLERANCE);
    } finally {
      engine.destroy();
      device.destroy();
    }
  });
});
