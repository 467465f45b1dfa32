// Public entry point of the runtime.
export * from './errors.js';
export type { EngineOptions, NcaEngine, EngineEvents, DivergedEvent, DeviceLostEvent, GpuErrorEvent, RenderView } from './engine.js';
export { DEFAULT_DIVERGENCE_BOUND } from './engine.js';
export { parseModel, parseModelText, MODEL_LIMITS, FILTERS, type NcaModel, type TrainingInfo } from './model.js';
export { loadModel, ModelFetchError, type LoadedModel } from './load.js';
export { TABLEAUX, SOLVER_NAMES, isSolverName, type SolverName, type Tableau } from './tableaux.js';
export { planStep, runSteps, type StepPlan, type StepOp, type StepBackend } from './solver.js';
export { pcg, seededState } from './noise.js';
export { stateToRgba } from './render-rgba.js';
export type { ScalarOrMap } from './params.js';
export { CpuEngine } from './cpu/cpu-engine.js';
export { GpuEngine, type GpuEngineOptions } from './gpu/gpu-engine.js';
export { acquireDevice } from './gpu/device.js';
export { createEngine, type CreateEngineOptions, type AnyEngine } from './factory.js';
