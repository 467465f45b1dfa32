// Public entry point of the runtime.

export { ALIGNMENTS, type Alignment, isAlignment, MAX_ROTATION_DEGREES, perceptionAngles } from './alignment.js';
export {
  BACKEND_PREFERENCES,
  type BackendChoice,
  type BackendPreference,
  chooseBackend,
  type DeviceLease,
  forgetFailedProbe,
  isBackendPreference,
  leaseSharedDevice,
} from './backend.js';
export { type AdaptiveStats, CONTROLLER, DEFAULT_TOLERANCE, type Tolerance } from './controller.js';
export { CpuEngine } from './cpu/cpu-engine.js';
export type { DeviceLostEvent, DivergedEvent, EngineEvents, EngineOptions, GpuErrorEvent, NcaEngine, RenderView } from './engine.js';
export { DEFAULT_DIVERGENCE_BOUND } from './engine.js';
export * from './errors.js';
export { type AnyEngine, type CreateEngineOptions, createEngine } from './factory.js';
export { acquireDevice } from './gpu/device.js';
export { GpuEngine, type GpuEngineOptions } from './gpu/gpu-engine.js';
export { type LoadedModel, loadModel, ModelFetchError } from './load.js';
export { FILTERS, MODEL_LIMITS, type NcaModel, parseModel, parseModelText, type TrainingInfo } from './model.js';
export { pcg, seededState } from './noise.js';
export { type EmbeddedPair, ENGINE_SOLVERS, type EngineSolver, isEngineSolver, isPairName, PAIR_NAMES, PAIRS, type PairName } from './pairs.js';
export type { ScalarOrMap } from './params.js';
export { type Recovered, recreateEngine } from './recover.js';
export { DEFAULT_RECOVERY_POLICY, LossBudget, type RecoveryPlan, type RecoveryPolicy } from './recovery-policy.js';
export { stateToRgba } from './render-rgba.js';
export { type AdaptivePlan, planPair, planStep, runAttempt, runSteps, type StepBackend, type StepOp, type StepPlan } from './solver.js';
export { isSolverName, SOLVER_NAMES, type SolverName, TABLEAUX, type Tableau } from './tableaux.js';
