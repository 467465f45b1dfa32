import type { LoadedModel } from '../load/load.js';
import { DIVERGENCE_BOUND } from '../model/constants.generated.js';
import type { AdaptiveStats, Tolerance } from '../solvers/controller.js';
import type { EngineSolver } from '../solvers/pairs.js';
import type { ScalarOrMap } from './params.js';

/**
 * A second model whose field is blended into the engine's: ds/dt = (1 - a) f(s) + a f_partner(s)
 * in every cell, a the amount (docs/method.md, "Blending two models"). The partner must have the
 * engine model's channel count; its hidden width and Laplacian split may differ. The CPU engine
 * needs its field.onnx.
 */
export interface BlendOptions {
  readonly model: LoadedModel;
  /** The partner's share in [0, 1], a scalar or an H x W map; default: the engine's current amount (0.5 at first). */
  readonly amount?: ScalarOrMap;
}

/** What an engine blends now: the partner model and the amount. */
export interface BlendState {
  readonly model: LoadedModel['model'];
  readonly amount: ScalarOrMap;
}

/** The blend amount an engine starts with. */
export const DEFAULT_BLEND_AMOUNT = 0.5;

// The API both engines implement (once, in engine-core.ts), so a page or widget can hold either one.

export interface EngineOptions {
  readonly width: number;
  readonly height: number;
  /** Seed of the initial state (docs/noise.md); default 0. */
  readonly seed?: number;
  /**
   * Default: the model's training solver; 'euler' when the model names none (an unknown one is a ModelRangeError).
   * 'bs3' and 'dopri5' are the adaptive embedded pairs (step size chosen by the controller, `tolerance`).
   */
  readonly solver?: EngineSolver;
  /** Time step of the fixed-step solvers, a scalar or an H x W map (local time steps); default 1. */
  readonly dt?: ScalarOrMap;
  /** The adaptive solvers' tolerances and step-size bounds (setTolerance); defaults rtol 1e-3, atol 1e-6, dtMin 1e-4, dtMax 10. */
  readonly tolerance?: Partial<Tolerance>;
  /** Grid spacing in x, a scalar or an H x W map; default 1. */
  readonly dx?: ScalarOrMap;
  /** Grid spacing in y, a scalar or an H x W map; default 1. */
  readonly dy?: ScalarOrMap;
  /**
   * Perception angle in radians, a scalar or an H x W map (any finite value); default 0, the
   * plain model bit for bit. Each cell reads its gradient in a frame turned by it (docs/method.md,
   * "Rotation and alignment of the perception"); `perceptionAngles` builds one from a rotation
   * in degrees and an alignment.
   */
  readonly angle?: ScalarOrMap;
  /** A state value with |s| above this counts as diverged; default 10, the Python study's bound. */
  readonly divergenceBound?: number;
  /**
   * CPU engine: wasm threads to compute the field with. Default: up to 4 (and the cores)
   * where the page is cross-origin isolated, else 1; `engine.threads` says what it got and
   * why. onnxruntime-web starts once per page, so the first CPU engine's count holds for all.
   */
  readonly cpuThreads?: number;
  /** A partner model blended into the field from the start (setBlend); default none. */
  readonly blend?: BlendOptions;
}

export interface DivergedEvent {
  /** Total steps taken since the last reset when the check ran. */
  readonly step: number;
  /**
   * 'nonfinite': a NaN or infinity appeared; 'overflow': |s| > divergenceBound; 'stepsize': an
   * adaptive solver would have retried a rejected step below dtMin (the step stopped there).
   */
  readonly reason: 'nonfinite' | 'overflow' | 'stepsize';
  /** For 'stepsize': what the controller saw. */
  readonly message?: string;
}

export interface DeviceLostEvent {
  readonly reason: string;
  readonly message: string;
}

export interface GpuErrorEvent {
  readonly message: string;
}

export interface EngineEvents {
  diverged: DivergedEvent;
  devicelost: DeviceLostEvent;
  gpuerror: GpuErrorEvent;
}

/** What to show: RGB = s[0:3] + 0.5, or one channel as grey s[c] + 0.5; clamped to [0, 1]. */
export type RenderView = { readonly kind: 'rgb' } | { readonly kind: 'channel'; readonly channel: number };

export interface NcaEngine {
  readonly backend: 'webgpu' | 'cpu';
  readonly width: number;
  readonly height: number;
  readonly channels: number;
  readonly solver: EngineSolver;
  /** The fixed-step solvers' dt (an adaptive solver chooses its own: `adaptive`). */
  readonly dt: ScalarOrMap;
  /** The perception angle in radians (a copy of the last one set). */
  readonly angle: ScalarOrMap;
  /** Steps since the last reset (for an adaptive solver, accepted steps). */
  readonly steps: number;
  /** The adaptive solvers' tolerances and step-size bounds. */
  readonly tolerance: Tolerance;
  /**
   * With an adaptive solver, the controller's readout (as of the last finished step): accepted
   * and rejected steps, time simulated, the last and median accepted dt, the next dt; null with a
   * fixed-step solver. Restarts (counts zero, starting step size) on reset() and setSolver().
   */
  readonly adaptive: AdaptiveStats | null;
  readonly destroyed: boolean;
  /**
   * Advances n steps (default 1) with the current solver; resolves when the work is done. For an
   * adaptive solver n counts accepted steps (rejected attempts are retried and do not count), so
   * the time advanced varies: `adaptive.time` says how far it got.
   */
  step(n?: number): Promise<void>;
  /** Re-seeds the state (same seed when omitted) and clears the step count and divergence latch. */
  reset(seed?: number): Promise<void>;
  /** The state as C x H x W float32 (channel-major, rows top to bottom). */
  readState(): Promise<Float32Array>;
  /** Replaces the state with a C x H x W float32 array (e.g. cells erased back to noise); keeps the step count. */
  writeState(state: Float32Array): Promise<void>;
  /** Validated at once; takes effect after the work queued before it (a step in flight keeps its solver). */
  setSolver(solver: EngineSolver): void;
  /**
   * The adaptive solvers' rtol, atol, dtMin, dtMax and firstDt (each optional, positive and finite;
   * rtol <= 1, dtMin < dtMax; EngineConfigError names the bad one). Validated at once; takes effect
   * after the work queued before it, keeping the controller's current step size.
   */
  setTolerance(tolerance: Partial<Tolerance>): void;
  /** Validated at once; takes effect after the work queued before it (a step in flight keeps its dt). */
  setDt(dt: ScalarOrMap): void;
  /** Validated at once; takes effect after the work queued before it. */
  setSpacing(dx: ScalarOrMap, dy: ScalarOrMap): void;
  /** The perception angle in radians (finite; a map has H x W values). Validated at once; takes effect after the work queued before it. */
  setAngle(angle: ScalarOrMap): void;
  /** The partner model and amount blended into the field, or null (the model alone). */
  readonly blend: BlendState | null;
  /**
   * Blends a partner model's field into this one's (BlendOptions), or with null goes back to the
   * model alone. Validated at once (EngineConfigError: another channel count, a bad amount;
   * OnnxMissingError: a CPU engine and a partner without field.onnx); resolves once the partner is
   * in place, after the work queued before it (the CPU engine starts an onnxruntime session for it).
   */
  setBlend(blend: BlendOptions | null): Promise<void>;
  /**
   * The partner's share in [0, 1], a scalar or an H x W map (a map painted per cell). Kept without
   * a partner, for the next one. Validated at once; takes effect after the work queued before it.
   */
  setBlendAmount(amount: ScalarOrMap): void;
  /**
   * Draws the latest state (RGB = s[0:3] + 0.5, or one channel as grey), scaled to the canvas.
   * The WebGPU engine draws through a 'webgpu' context, the CPU engine through a '2d' one.
   */
  render(canvas: HTMLCanvasElement | OffscreenCanvas, view?: RenderView): void;
  on<K extends keyof EngineEvents>(type: K, listener: (event: EngineEvents[K]) => void): () => void;
  /** Frees everything the engine created; idempotent. A device passed in is left alive. */
  destroy(): void;
}

// Trained models keep every value in [-1, 1] (the overflow loss term); 10 is the bound the
// Python evaluation uses (nca-eval --divergence-bound), so the browser calls divergence
// what the study called divergence.
export const DEFAULT_DIVERGENCE_BOUND: number = DIVERGENCE_BOUND;
