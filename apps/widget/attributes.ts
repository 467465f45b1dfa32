import {
  ALIGNMENTS,
  type Alignment,
  type BackendPreference,
  DEFAULT_BLEND_AMOUNT,
  DEFAULT_FETCH_TIMEOUT_MS,
  DEFAULT_TOLERANCE,
  ENGINE_SOLVERS,
  type EngineSolver,
  isAlignment,
  isBackendPreference,
  isEngineSolver,
  MAX_ROTATION_DEGREES,
} from '../../src/index.js';

// Validation of the <noise-nca> attributes: every problem is one message naming the
// attribute, its value and what is allowed, so the element can report each bad attribute
// once (apps/widget/reported.ts).

export interface WidgetConfig {
  readonly src: string;
  /** undefined: the model's training solver. */
  readonly solver: EngineSolver | undefined;
  readonly dt: number | undefined;
  /** The adaptive solvers' (bs3, dopri5) relative tolerance; undefined: the runtime's default (1e-3). */
  readonly rtol: number | undefined;
  readonly seed: number;
  readonly size: number;
  readonly backend: BackendPreference;
  readonly stepsPerFrame: number;
  /** Stop after this many steps (deterministic stills); undefined: run forever. */
  readonly maxSteps: number | undefined;
  readonly paused: boolean;
  /** The perception's rotation in degrees (docs/method.md section 1); default 0. */
  readonly rotation: number;
  /** The perception's alignment field; default 'cartesian' (the plain grid). */
  readonly alignment: Alignment;
  /** The deadline of each model file in seconds; default 30 (DEFAULT_FETCH_TIMEOUT_MS). */
  readonly fetchTimeout: number;
  /** A second model blended into the field (docs/method.md, "Blending two models"): its model.json URL; undefined: none. */
  readonly blendSrc: string | undefined;
  /** The blended model's share in [0, 1]; default 0.5. */
  readonly blendAmount: number;
}

export const WIDGET_ATTRIBUTES = [
  'src',
  'solver',
  'dt',
  'rtol',
  'seed',
  'size',
  'backend',
  'steps-per-frame',
  'max-steps',
  'paused',
  'rotation',
  'alignment',
  'fetch-timeout',
  'blend-src',
  'blend-amount',
] as const;

export const SIZE_RANGE = [8, 512] as const;
export const DT_RANGE = [0.001, 2] as const;
/** rtol of the adaptive solvers: (0, 1] in the runtime; the widget takes [1e-8, 0.5]. */
export const RTOL_RANGE = [1e-8, 0.5] as const;
export const DEFAULT_RTOL = DEFAULT_TOLERANCE.rtol;
/** fetch-timeout in seconds. */
export const FETCH_TIMEOUT_RANGE = [1, 600] as const;

type Get = (name: string) => string | null;

/** One bad attribute: its name, its value (null: missing) and the message naming both. */
export interface AttributeProblem {
  readonly attribute: string;
  readonly value: string | null;
  readonly message: string;
}

export type Parsed = { readonly ok: true; readonly config: WidgetConfig } | { readonly ok: false; readonly errors: readonly AttributeProblem[] };

/** Collects the problems of one validation pass; `bad` records one. */
class Problems {
  readonly list: AttributeProblem[] = [];
  constructor(private readonly get: Get) {}
  bad(attribute: string, message: string): void {
    this.list.push({ attribute, value: this.get(attribute), message });
  }
}

function int(get: Get, name: string, fallback: number, min: number, max: number, errors: Problems): number {
  const raw = get(name);
  if (raw === null) return fallback;
  const v = Number(raw.trim());
  if (raw.trim() === '' || !Number.isInteger(v) || v < min || v > max) {
    errors.bad(name, `${name}="${raw}" must be an integer in [${min}, ${max}]`);
    return fallback;
  }
  return v;
}

export function parseAttributes(get: Get): Parsed {
  const errors = new Problems(get);
  const src = get('src')?.trim() ?? '';
  if (src === '') errors.bad('src', 'src is required: the URL of a model.json (docs/model-format.md)');
  const solverRaw = get('solver');
  let solver: EngineSolver | undefined;
  if (solverRaw !== null) {
    if (isEngineSolver(solverRaw)) solver = solverRaw;
    else errors.bad('solver', `solver="${solverRaw}" is not a solver; expected one of ${ENGINE_SOLVERS.join(', ')}`);
  }
  const dtRaw = get('dt');
  let dt: number | undefined;
  if (dtRaw !== null) {
    const v = Number(dtRaw.trim());
    if (dtRaw.trim() === '' || !Number.isFinite(v) || v < DT_RANGE[0] || v > DT_RANGE[1]) errors.bad('dt', `dt="${dtRaw}" must be a number in [${DT_RANGE[0]}, ${DT_RANGE[1]}]`);
    else dt = v;
  }
  const rtolRaw = get('rtol');
  let rtol: number | undefined;
  if (rtolRaw !== null) {
    const v = Number(rtolRaw.trim());
    if (rtolRaw.trim() === '' || !Number.isFinite(v) || v < RTOL_RANGE[0] || v > RTOL_RANGE[1])
      errors.bad('rtol', `rtol="${rtolRaw}" must be a number in [${RTOL_RANGE[0]}, ${RTOL_RANGE[1]}]`);
    else rtol = v;
  }
  const seed = int(get, 'seed', 0, 0, 0xffffffff, errors);
  const size = int(get, 'size', 128, SIZE_RANGE[0], SIZE_RANGE[1], errors);
  const stepsPerFrame = int(get, 'steps-per-frame', 1, 1, 64, errors);
  const maxRaw = get('max-steps');
  const maxSteps = maxRaw === null ? undefined : int(get, 'max-steps', 0, 0, 1_000_000, errors);
  const backendRaw = get('backend') ?? 'auto';
  let backend: BackendPreference = 'auto';
  if (isBackendPreference(backendRaw)) backend = backendRaw;
  else errors.bad('backend', `backend="${backendRaw}" must be one of auto, webgpu, cpu`);
  const paused = get('paused') !== null;
  const rotationRaw = get('rotation');
  let rotation = 0;
  if (rotationRaw !== null) {
    const v = Number(rotationRaw.trim());
    // Any angle turns the texture; past MAX_ROTATION_DEGREES it is a typo, and float32 radians lose the degree.
    if (rotationRaw.trim() === '' || !Number.isFinite(v) || Math.abs(v) > MAX_ROTATION_DEGREES)
      errors.bad('rotation', `rotation="${rotationRaw}" must be a number of degrees in [-${MAX_ROTATION_DEGREES}, ${MAX_ROTATION_DEGREES}]`);
    else rotation = v;
  }
  const alignmentRaw = get('alignment');
  let alignment: Alignment = 'cartesian';
  if (alignmentRaw !== null) {
    if (isAlignment(alignmentRaw)) alignment = alignmentRaw;
    else errors.bad('alignment', `alignment="${alignmentRaw}" must be one of ${ALIGNMENTS.join(', ')}`);
  }
  const blendRaw = get('blend-src');
  const blendSrc = blendRaw === null || blendRaw.trim() === '' ? undefined : blendRaw.trim();
  const amountRaw = get('blend-amount');
  let blendAmount = DEFAULT_BLEND_AMOUNT;
  if (amountRaw !== null) {
    const v = Number(amountRaw.trim());
    if (amountRaw.trim() === '' || !Number.isFinite(v) || v < 0 || v > 1) errors.bad('blend-amount', `blend-amount="${amountRaw}" must be a number in [0, 1]`);
    else blendAmount = v;
  }
  const fetchTimeout = int(get, 'fetch-timeout', DEFAULT_FETCH_TIMEOUT_MS / 1000, FETCH_TIMEOUT_RANGE[0], FETCH_TIMEOUT_RANGE[1], errors);
  if (errors.list.length > 0) return { ok: false, errors: errors.list };
  return { ok: true, config: { src, solver, dt, rtol, seed, size, backend, stepsPerFrame, maxSteps, paused, rotation, alignment, fetchTimeout, blendSrc, blendAmount } };
}
