import type { DemoApp } from './app.js';
import { panelSteps, withPlayer } from './app.js';
import { eraseAt } from './brush.js';
import { composite } from './snapshot.js';
import type { DemoState } from './url-state.js';

/** The test and console hook, window.ncaDemo: read-only views of the state and the idle promise. */
export function demoHook(app: DemoApp) {
  return {
    state: (): Readonly<DemoState> => ({ ...app.state }),
    steps: (): number[] => app.panels.map((p) => panelSteps(p)),
    backend: (): string | undefined => app.choice?.backend,
    /** Each panel's perception angle as its engine holds it (radians: a number, or the H x W map as an array). */
    angles: (): (number | number[])[] =>
      app.panels.map((p) => {
        const a = p.engine.angle;
        return typeof a === 'number' ? a : Array.from(a);
      }),
    /** What each panel's engine blends: the partner's name and the amount (a number, or for a map its cells above 0 and its largest value); null: the model alone. */
    blend: () =>
      app.panels.map((p) => {
        const b = p.engine.blend;
        if (!b) return null;
        const a = b.amount;
        return { model: b.model.name, amount: typeof a === 'number' ? a : { cells: a.filter((v) => v > 0).length, max: Math.max(...a) } };
      }),
    diverged: (): boolean[] => app.panels.map((p) => p.diverged !== undefined),
    idle: async (): Promise<void> => {
      await app.chain;
      await app.player?.idle();
    },
    /** RGBA of the panels at one pixel per cell (rendered just before reading). */
    pixels: async (): Promise<{ width: number; height: number; data: number[] }> => {
      await app.chain;
      await app.player?.idle();
      const c = composite(app);
      const d = c.getContext('2d')?.getImageData(0, 0, c.width, c.height);
      if (!d) throw new Error('no pixels');
      return { width: d.width, height: d.height, data: Array.from(d.data) };
    },
    readState: async (i = 0): Promise<number[]> => {
      await app.chain;
      await app.player?.idle();
      const p = app.panels[i];
      return p ? Array.from(await p.engine.readState()) : [];
    },
    erase: (x: number, y: number): Promise<void> => eraseAt(app, x, y),
    /** Destroys the GPUDevice of every WebGPU panel, as a lost device would be; returns how many. */
    loseDevice: (): number => {
      const devices = new Set<GPUDevice>();
      for (const p of app.panels) if ('device' in p.engine && p.engine.device instanceof GPUDevice) devices.add(p.engine.device);
      for (const d of devices) d.destroy();
      return devices.size;
    },
    /** Recoveries after a device loss so far, and whether a panel waits for one. */
    recovery: (): { count: number; lost: boolean; checkpointSteps: (number | undefined)[] } => ({
      count: app.recovery.count,
      lost: app.panels.some((p) => p.lost),
      checkpointSteps: app.panels.map((p) => p.checkpoint?.steps),
    }),
    /** The WebM recorder (apps/demo/recorder.ts): whether it records, recordings saved, and a shorter length limit for tests. */
    recording: (): { active: boolean; saved: number; limitMs: number } => ({ active: app.recorder.active !== undefined, saved: app.recorder.saved, limitMs: app.recorder.limitMs }),
    setRecordLimit: (ms: number): void => {
      app.recorder.limitMs = ms;
    },
    /** n steps on every panel, then a render (what a frame does, without the loop). */
    run: (n: number): Promise<void> => withPlayer(app, (p) => p.step(n)),
  };
}

export function installHook(app: DemoApp): void {
  (window as unknown as { ncaDemo: ReturnType<typeof demoHook> }).ncaDemo = demoHook(app);
}
