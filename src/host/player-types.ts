import type { DeviceLostEvent, DivergedEvent, EngineOptions, GpuErrorEvent, RenderView } from '../engine/engine.js';
import type { BackendPreference } from './backend.js';
import type { AnyEngine } from './factory.js';
import type { PlayerCanvas } from './player-lane.js';
import type { LossBudget } from './recovery-policy.js';

// What a Player is given and what it tells (src/host/player.ts): its options, states and events.

export type DivergencePolicy = 'stop' | 'reset';

/** What the Player has: building its engines, running them, recovering from a device loss, failed, or destroyed. */
export type PlayerState = 'loading' | 'running' | 'recovering' | 'error' | 'destroyed';

export interface PlayerReadyEvent {
  readonly backend: 'webgpu' | 'cpu';
  /** One line for the page: where the engines run and why. */
  readonly reason: string;
  /** Built again after a device loss. */
  readonly recovered: boolean;
  /** After a recovery: the step the lanes continue from (a restored state), or undefined (restarted from the seed). */
  readonly restoredStep: number | undefined;
}

export interface PlayerEvents {
  ready: PlayerReadyEvent;
  /** Once per recovery, however many lanes the device took with it. */
  devicelost: DeviceLostEvent;
  diverged: DivergedEvent & { readonly lane: number };
  /** A frame of the loop stepped every running lane this many steps. */
  frame: { readonly steps: number };
  /** The lanes were drawn (after a frame, a step, a restart, or the host's render()): readouts can follow. */
  render: { readonly steps: number };
  /** Lane 0 reached maxSteps; the loop stops there. */
  done: { readonly steps: number };
  /** A start, a step, a recovery or a host's work failed (a device loss is not an error: it is recovered). */
  error: { readonly error: unknown };
  gpuerror: GpuErrorEvent;
}

/** requestAnimationFrame by default; a test in Node passes its own. */
export interface FrameScheduler {
  request(callback: () => void): number;
  cancel(handle: number): void;
}

export interface PlayerOptions<C extends PlayerCanvas = PlayerCanvas> {
  /** What lane i's engine is built with. Read again at every recovery and by configure(), so the host's current settings win. */
  readonly engineOptions: (lane: number) => EngineOptions;
  /** Engines run side by side, stepped together on one backend; default 1. */
  readonly lanes?: number;
  /** Default 'auto' (src/host/backend.ts). */
  readonly backend?: BackendPreference;
  /** A new canvas for lane i's engine, in place of the lane's previous one (a canvas keeps its context type, so each engine gets its own); none: nothing is drawn. */
  readonly mount?: (lane: number, engine: AnyEngine) => C | undefined;
  readonly stepsPerFrame?: number;
  /** The loop stops once lane 0 has this many steps. */
  readonly maxSteps?: number;
  /** 'stop' (default): a diverged lane is no longer stepped; 'reset': every lane restarts from its seed. */
  readonly divergence?: DivergencePolicy;
  /** The device losses counted against WebGPU; pass one to share it across Players (a page's rebuilds). */
  readonly losses?: LossBudget;
  /** How often a changed WebGPU lane's state is read back (a read stalls the GPU's queue briefly); default 3000 ms. */
  readonly checkpointMs?: number;
  readonly view?: RenderView;
  /** Default navigator.gpu. */
  readonly gpu?: GPU;
  readonly frames?: FrameScheduler;
}

/** requestAnimationFrame, the scheduler of a page. */
export const browserFrames: FrameScheduler = {
  request: (cb) => requestAnimationFrame(cb),
  cancel: (h) => cancelAnimationFrame(h),
};
