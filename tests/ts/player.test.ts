import { afterAll, describe, expect, it } from 'vitest';
import { CpuEngine } from '../../src/cpu/cpu-engine.js';
import type { EngineOptions } from '../../src/engine/engine.js';
import { seededState } from '../../src/engine/noise.js';
import { GpuEngine } from '../../src/gpu/gpu-engine.js';
import { sharedDeviceLeases } from '../../src/host/backend.js';
import { Player } from '../../src/host/player.js';
import type { PlayerLane } from '../../src/host/player-lane.js';
import type { FrameScheduler, PlayerEvents } from '../../src/host/player-types.js';
import { LossBudget } from '../../src/host/recovery-policy.js';
import { loadBlendGolden } from './helpers/blend-golden.js';
import { loadGolden } from './helpers/fixtures.js';
import { describeGpu, getGpu, newDevice, releaseGpu } from './helpers/gpu.js';

// The Player (src/host/player.ts), the host both apps are UI around: lanes stepped together
// by its frame loop, the stop step, settings applied to the running engines, divergence
// (stop or restart), and the recovery after a device loss (Dawn): the state last read back,
// else the seed; the settings the host holds at recovery time.

const golden = loadGolden();
const loaded = { model: golden.model, onnx: golden.onnx };
const gpuHandle = await getGpu();

afterAll(async () => {
  await releaseGpu();
});

/** Frames run when the test says so (requestAnimationFrame does not exist in Node). */
class ManualFrames implements FrameScheduler {
  private callbacks = new Map<number, () => void>();
  private next = 1;
  request(cb: () => void): number {
    this.callbacks.set(this.next, cb);
    return this.next++;
  }
  cancel(h: number): void {
    this.callbacks.delete(h);
  }
  get waiting(): number {
    return this.callbacks.size;
  }
  /** Runs the frame asked for, then waits until its work is done. */
  async run(player: Player): Promise<void> {
    const cbs = [...this.callbacks.values()];
    this.callbacks.clear();
    for (const cb of cbs) cb();
    await player.idle();
  }
}

function record<K extends keyof PlayerEvents>(player: Player, type: K): PlayerEvents[K][] {
  const seen: PlayerEvents[K][] = [];
  player.on(type, (e) => seen.push(e));
  return seen;
}

function laneOf(player: Player, i: number): PlayerLane {
  const lane = player.lanes[i];
  if (!lane) throw new Error(`no lane ${i}`);
  return lane;
}

const base = { width: 32, height: 32, seed: 5, solver: 'heun', dt: 0.5 } as const;

describe('Player on the CPU engine', () => {
  it('steps its lanes together, frame by frame, up to the stop step, and says done once', async () => {
    const frames = new ManualFrames();
    const settings: EngineOptions[] = [{ ...base }, { ...base, solver: 'rk4', dt: 0.25 }];
    const player = new Player(loaded, { engineOptions: (i) => settings[i] ?? base, lanes: 2, backend: 'cpu', frames, stepsPerFrame: 3, maxSteps: 7 });
    const done = record(player, 'done');
    const ready = record(player, 'ready');
    try {
      await player.start();
      expect(ready).toEqual([{ backend: 'cpu', reason: expect.stringContaining('CPU') as unknown as string, recovered: false, restoredStep: undefined }]);
      const seen: number[][] = [];
      for (let i = 0; i < 4; i++) {
        await frames.run(player);
        seen.push(player.lanes.map((l) => l.steps));
      }
      expect(seen).toEqual([
        [3, 3],
        [6, 6],
        [7, 7],
        [7, 7],
      ]);
      expect(done).toEqual([{ steps: 7 }]);
      expect(frames.waiting).toBe(0);
      // Each lane is its own engine with its own settings: lane 1 equals an RK4 engine run alone.
      const alone = await CpuEngine.create(golden.model, golden.onnx, settings[1] ?? base);
      await alone.step(7);
      expect(Array.from(await laneOf(player, 1).engine.readState())).toEqual(Array.from(await alone.readState()));
      alone.destroy();
    } finally {
      player.destroy();
    }
  });

  it('gives the engines what changed at once; a new seed restarts that lane from its noise', async () => {
    const frames = new ManualFrames();
    let settings: EngineOptions = { ...base };
    const player = new Player(loaded, { engineOptions: () => settings, backend: 'cpu', frames, stepsPerFrame: 2 });
    try {
      await player.start();
      await frames.run(player);
      settings = { ...settings, dt: 0.25, solver: 'rk4' };
      player.configure();
      const lane = laneOf(player, 0);
      expect(lane.engine).toMatchObject({ dt: 0.25, solver: 'rk4', steps: 2 });
      settings = { ...settings, seed: 9 };
      player.configure();
      await player.idle();
      expect(lane.steps).toBe(0);
      expect(Array.from(await lane.engine.readState())).toEqual(Array.from(seededState(9, golden.model.channels, 32, 32, golden.model.noiseLevel)));
      expect(() => {
        settings = { ...settings, dt: -1 };
        player.configure();
      }).toThrow(/dt/);
    } finally {
      player.destroy();
    }
  });

  it('a blend partner in the settings reaches the engine; its amount changes alone; one the engine refuses is an error event', async () => {
    const { second } = loadBlendGolden();
    const frames = new ManualFrames();
    let settings: EngineOptions = { ...base };
    const player = new Player(loaded, { engineOptions: () => settings, backend: 'cpu', frames, stepsPerFrame: 2 });
    const errors = record(player, 'error');
    try {
      await player.start();
      settings = { ...settings, blend: { model: second, amount: 0.25 } };
      player.configure();
      await player.idle();
      const engine = laneOf(player, 0).engine;
      expect(engine.blend).toMatchObject({ model: { name: second.model.name }, amount: 0.25 });
      settings = { ...settings, blend: { model: second, amount: 0.75 } };
      player.configure();
      expect(engine.blend?.amount).toBe(0.75);
      settings = { ...settings, blend: { model: { model: second.model } } };
      expect(() => player.configure()).toThrow(/has no field.onnx/);
      settings = { ...base };
      player.configure();
      await player.idle();
      expect(engine.blend).toBeNull();
      expect(errors).toHaveLength(0);
    } finally {
      player.destroy();
    }
  });

  it("divergence 'stop' stops the diverged lane only; 'reset' restarts every lane", async () => {
    const frames = new ManualFrames();
    // Lane 1 calls anything above 0.1 diverged: it diverges on its first check.
    const settings: EngineOptions[] = [{ ...base }, { ...base, divergenceBound: 0.1 }];
    const player = new Player(loaded, { engineOptions: (i) => settings[i] ?? base, lanes: 2, backend: 'cpu', frames, stepsPerFrame: 4 });
    const diverged = record(player, 'diverged');
    try {
      await player.start();
      for (let i = 0; i < 3; i++) await frames.run(player);
      expect(diverged.map((d) => d.lane)).toEqual([1]);
      expect(laneOf(player, 0).steps).toBe(12);
      expect(laneOf(player, 1).diverged).toBeDefined();
      const stoppedAt = laneOf(player, 1).steps;
      expect(stoppedAt).toBeLessThan(12);
      // Turning to 'reset' with a lane diverged restarts every lane at once.
      player.divergence = 'reset';
      await player.idle();
      expect(player.lanes.map((l) => [l.steps, l.diverged])).toEqual([
        [0, undefined],
        [0, undefined],
      ]);
      // The next frame diverges lane 1 again, and every lane goes back to its seed.
      await frames.run(player);
      await player.idle();
      expect(diverged.map((d) => d.lane)).toEqual([1, 1]);
      expect(player.lanes.map((l) => l.steps)).toEqual([0, 0]);
    } finally {
      player.destroy();
    }
  });

  it('a diverged single lane stops the loop; a change of its settings restarts it and the loop runs again', async () => {
    const frames = new ManualFrames();
    let settings: EngineOptions = { ...base, divergenceBound: 0.1 };
    const player = new Player(loaded, { engineOptions: () => settings, backend: 'cpu', frames, stepsPerFrame: 4 });
    try {
      await player.start();
      await frames.run(player);
      expect(laneOf(player, 0).diverged).toBeDefined();
      expect(frames.waiting).toBe(0);
      settings = { ...settings, dt: 0.25 };
      player.configure();
      await player.idle();
      expect(player.lanes[0]).toMatchObject({ steps: 0, diverged: undefined });
      expect(frames.waiting).toBe(1);
    } finally {
      player.destroy();
    }
  });

  it('restart(i) takes lane i back to its seed, the other lane untouched; an unknown lane is refused', async () => {
    const frames = new ManualFrames();
    const settings: EngineOptions[] = [{ ...base }, { ...base, divergenceBound: 0.1 }];
    const player = new Player(loaded, { engineOptions: (i) => settings[i] ?? base, lanes: 2, backend: 'cpu', frames, stepsPerFrame: 4 });
    try {
      await player.start();
      for (let i = 0; i < 2; i++) await frames.run(player);
      expect(laneOf(player, 1).diverged).toBeDefined();
      const lane0 = await laneOf(player, 0).engine.readState();
      await player.restart(1);
      expect(player.lanes.map((l) => [l.steps, l.diverged])).toEqual([
        [8, undefined],
        [0, undefined],
      ]);
      expect(Array.from(await laneOf(player, 1).engine.readState())).toEqual(Array.from(seededState(base.seed, golden.model.channels, 32, 32, golden.model.noiseLevel)));
      expect(Array.from(await laneOf(player, 0).engine.readState())).toEqual(Array.from(lane0));
      await expect(player.restart(2)).rejects.toThrow('no lane 2: the player has 2');
    } finally {
      player.destroy();
    }
  });

  it('a start that fails rejects with the typed error and leaves the Player in error', async () => {
    const player = new Player({ model: golden.model }, { engineOptions: () => base, backend: 'cpu', frames: new ManualFrames() });
    await expect(player.start()).rejects.toThrow(/field\.onnx/);
    expect(player.state).toBe('error');
  });
});

describeGpu('Player after a device loss (Dawn)', gpuHandle, () => {
  it('says so once, continues on a new device from the state last read back, bit for bit', async () => {
    const dawn = gpuHandle?.gpu;
    if (!dawn) throw new Error('no GPU object');
    const frames = new ManualFrames();
    const player = new Player(loaded, { engineOptions: () => base, lanes: 2, backend: 'webgpu', gpu: dawn, frames, stepsPerFrame: 2, checkpointMs: 0, losses: new LossBudget() });
    const lost = record(player, 'devicelost');
    const ready = record(player, 'ready');
    const reference = await GpuEngine.create(golden.model, { ...base, device: await newDevice('nca player reference') });
    try {
      await player.start();
      await frames.run(player);
      await frames.run(player);
      // The second frame read back the state at step 2 before stepping to 4.
      expect(player.lanes.map((l) => l.checkpoint?.steps)).toEqual([2, 2]);
      const old = laneOf(player, 0).engine as GpuEngine;
      old.device.destroy();
      await old.device.lost;
      await new Promise((r) => setTimeout(r, 0));
      await player.idle();
      expect(lost).toHaveLength(1);
      expect(ready.map((r) => [r.recovered, r.restoredStep])).toEqual([
        [false, undefined],
        [true, 2],
      ]);
      expect(player.recoveries).toBe(1);
      expect(player.lanes.every((l) => l.engine instanceof GpuEngine && l.engine !== old && !l.lost)).toBe(true);
      await frames.run(player);
      expect(player.lanes.map((l) => l.steps)).toEqual([4, 4]);
      await reference.step(4);
      expect(Array.from(await laneOf(player, 1).engine.readState())).toEqual(Array.from(await reference.readState()));
    } finally {
      player.destroy();
      reference.destroy();
      reference.device.destroy();
    }
    expect(sharedDeviceLeases(dawn)).toBe(0);
  });

  it('a lane recovered after a device loss blends as it did', async () => {
    const dawn = gpuHandle?.gpu;
    if (!dawn) throw new Error('no GPU object');
    const { second } = loadBlendGolden();
    const frames = new ManualFrames();
    const settings: EngineOptions = { ...base, blend: { model: second, amount: 0.4 } };
    const player = new Player(loaded, { engineOptions: () => settings, backend: 'webgpu', gpu: dawn, frames, stepsPerFrame: 2, checkpointMs: 0 });
    try {
      await player.start();
      await frames.run(player);
      const old = laneOf(player, 0).engine as GpuEngine;
      expect(old.blend?.model.name).toBe(second.model.name);
      old.device.destroy();
      await old.device.lost;
      await new Promise((r) => setTimeout(r, 0));
      await player.idle();
      const now = laneOf(player, 0).engine;
      expect(now).not.toBe(old);
      expect(now.blend).toMatchObject({ model: { name: second.model.name }, amount: 0.4 });
    } finally {
      player.destroy();
    }
  });

  it('a seed changed while the device was lost wins over the state read back', async () => {
    const dawn = gpuHandle?.gpu;
    if (!dawn) throw new Error('no GPU object');
    const frames = new ManualFrames();
    let settings: EngineOptions = { ...base };
    const player = new Player(loaded, { engineOptions: () => settings, backend: 'webgpu', gpu: dawn, frames, stepsPerFrame: 2, checkpointMs: 0 });
    const ready = record(player, 'ready');
    try {
      await player.start();
      await frames.run(player);
      await frames.run(player);
      const old = laneOf(player, 0).engine as GpuEngine;
      old.device.destroy();
      settings = { ...settings, seed: 11 };
      player.configure();
      await old.device.lost;
      await new Promise((r) => setTimeout(r, 0));
      await player.idle();
      expect(ready.at(-1)).toMatchObject({ recovered: true, restoredStep: undefined });
      const lane = laneOf(player, 0);
      expect(lane.steps).toBe(0);
      expect(Array.from(await lane.engine.readState())).toEqual(Array.from(seededState(11, golden.model.channels, 32, 32, golden.model.noiseLevel)));
    } finally {
      player.destroy();
    }
  });
});
