// The runtime's public API: what a page needs to load a model, run it on an engine and host
// that engine (docs/typescript-runtime.md). The apps in apps/ use nothing else
// (tests/ts/source-layout.test.ts); everything not exported here is internal and may change.

export { CpuEngine } from './cpu/cpu-engine.js';
export { type CpuThreads, ORT_WASM_FILE, setCpuWasmLocation } from './cpu/ort-field.js';
export { ALIGNMENTS, type Alignment, isAlignment, MAX_ROTATION_DEGREES, perceptionAngles } from './engine/alignment.js';
export type { BlendOptions, BlendState, DeviceLostEvent, DivergedEvent, EngineEvents, EngineOptions, GpuErrorEvent, NcaEngine, RenderView } from './engine/engine.js';
export { DEFAULT_BLEND_AMOUNT, DEFAULT_DIVERGENCE_BOUND } from './engine/engine.js';
export { defaultSolver } from './engine/engine-core.js';
export { pcg, seededState, seededValue } from './engine/noise.js';
export type { ScalarOrMap } from './engine/params.js';
export { stateToRgba } from './engine/render-rgba.js';
export * from './errors.js';
export { acquireDevice, type DeviceLease } from './gpu/device.js';
export { GpuEngine, type GpuEngineOptions } from './gpu/gpu-engine.js';
export {
  BACKEND_PREFERENCES,
  type BackendChoice,
  type BackendPreference,
  chooseBackend,
  forgetFailedProbe,
  isBackendPreference,
  leaseSharedDevice,
} from './host/backend.js';
export { type AnyEngine, type CreateEngineOptions, createEngine, type StartedEngine, startEngine } from './host/factory.js';
export { Player } from './host/player.js';
export type { Checkpoint, PlayerCanvas, PlayerLane } from './host/player-lane.js';
export type { DivergencePolicy, FrameScheduler, PlayerEvents, PlayerOptions, PlayerReadyEvent, PlayerState } from './host/player-types.js';
export { type Recovered, recreateEngine } from './host/recover.js';
export { DEFAULT_RECOVERY_POLICY, LossBudget, type RecoveryPlan, type RecoveryPolicy } from './host/recovery-policy.js';
export { SharedFrames, type SharedFramesOptions, turnTaking } from './host/shared-frames.js';
export { DEFAULT_FETCH_TIMEOUT_MS, type Fetch, type FetchOptions, fetchCapped } from './load/fetch-capped.js';
export { type LoadedModel, type LoadOptions, loadModel, ModelFetchError } from './load/load.js';
export { resolveFileRef } from './model/file-ref.js';
export { FILTERS, MODEL_LIMITS, type NcaModel, parseModel, parseModelText, type TrainingInfo } from './model/model.js';
export { type AdaptiveStats, CONTROLLER, DEFAULT_TOLERANCE, type Tolerance } from './solvers/controller.js';
export { type EmbeddedPair, ENGINE_SOLVERS, type EngineSolver, isEngineSolver, isPairName, PAIR_NAMES, PAIRS, type PairName } from './solvers/pairs.js';
export { isSolverName, SOLVER_NAMES, type SolverName, TABLEAUX, type Tableau } from './solvers/tableaux.js';
