import { type BackendPreference, isBackendPreference } from '../../src/backend.js';
import { DEFAULT_TOLERANCE } from '../../src/controller.js';
import { type EngineSolver, isEngineSolver } from '../../src/pairs.js';

// The demo's state as URL query parameters: every control has one, so a link reproduces
// the view. Unknown or out-of-range values fall back to the defaults.

export const GRID_SIZES = [32, 48, 64, 96, 128, 192, 256] as const;
export const ZOOMS = [1, 2, 3, 4, 6, 8] as const;
export const DT_MIN = 0.01;
export const DT_MAX = 1;
export const SPACING_RANGE = [0.25, 4] as const;
/** The adaptive solvers' relative tolerance, as the tolerance slider spans it (log scale). */
export const RTOL_RANGE = [1e-6, 1e-1] as const;

export interface DemoState {
  manifest: string;
  /** Model id; '' = the manifest's first model. */
  model: string;
  backend: BackendPreference;
  solver: EngineSolver | undefined;
  dt: number;
  spf: number;
  seed: number;
  size: number;
  zoom: number;
  dx: number;
  dy: number;
  /** -1: RGB; else the channel shown as grey. */
  view: number;
  autoReset: boolean;
  compare: boolean;
  solver2: EngineSolver;
  /** The adaptive solvers' (bs3, dopri5) relative tolerance, both panels. */
  rtol: number;
  dt2: number;
  playing: boolean;
  /** Pause when the step count reaches this (0: never). */
  stop: number;
}

export const DEFAULT_STATE: Readonly<DemoState> = {
  manifest: 'models/manifest.json',
  model: '',
  backend: 'auto',
  solver: undefined,
  dt: 1,
  spf: 1,
  seed: 0,
  size: 128,
  zoom: 3,
  dx: 1,
  dy: 1,
  view: -1,
  autoReset: false,
  compare: false,
  solver2: 'euler',
  dt2: 1,
  rtol: DEFAULT_TOLERANCE.rtol,
  playing: true,
  stop: 0,
};

/** rtol at two significant digits within RTOL_RANGE, so slider positions give readable values. */
export function roundRtol(v: number): number {
  return Number(Math.min(RTOL_RANGE[1], Math.max(RTOL_RANGE[0], v)).toPrecision(2));
}

export function clampDt(v: number): number {
  return Math.min(DT_MAX, Math.max(DT_MIN, v));
}

/** Three significant digits, so slider positions give readable dt values. */
export function roundDt(v: number): number {
  return Number(clampDt(v).toPrecision(3));
}

function num(p: URLSearchParams, key: string, ok: (v: number) => boolean): number | undefined {
  const raw = p.get(key);
  if (raw === null || raw.trim() === '') return undefined;
  const v = Number(raw);
  return Number.isFinite(v) && ok(v) ? v : undefined;
}

export function parseState(search: string): DemoState {
  const p = new URLSearchParams(search);
  const s: DemoState = { ...DEFAULT_STATE };
  s.manifest = p.get('manifest') ?? s.manifest;
  s.model = p.get('model') ?? '';
  const backend = p.get('backend');
  if (isBackendPreference(backend)) s.backend = backend;
  const solver = p.get('solver');
  if (isEngineSolver(solver)) s.solver = solver;
  const solver2 = p.get('solver2');
  if (isEngineSolver(solver2)) s.solver2 = solver2;
  const inDt = (v: number): boolean => v >= DT_MIN && v <= DT_MAX;
  s.dt = num(p, 'dt', inDt) ?? s.dt;
  s.dt2 = num(p, 'dt2', inDt) ?? s.dt;
  s.rtol = num(p, 'rtol', (v) => v >= RTOL_RANGE[0] && v <= RTOL_RANGE[1]) ?? s.rtol;
  s.spf = num(p, 'spf', (v) => Number.isInteger(v) && v >= 1 && v <= 64) ?? s.spf;
  s.seed = num(p, 'seed', (v) => Number.isInteger(v) && v >= 0 && v <= 0xffffffff) ?? s.seed;
  s.size = num(p, 'size', (v) => (GRID_SIZES as readonly number[]).includes(v)) ?? s.size;
  s.zoom = num(p, 'zoom', (v) => (ZOOMS as readonly number[]).includes(v)) ?? s.zoom;
  const inSpacing = (v: number): boolean => v >= SPACING_RANGE[0] && v <= SPACING_RANGE[1];
  s.dx = num(p, 'dx', inSpacing) ?? s.dx;
  s.dy = num(p, 'dy', inSpacing) ?? s.dy;
  const view = p.get('view');
  s.view = view === null || view === 'rgb' ? -1 : (num(p, 'view', (v) => Number.isInteger(v) && v >= 0 && v < 64) ?? -1);
  s.autoReset = p.get('autoreset') === '1';
  s.compare = p.get('compare') === '1';
  s.playing = p.get('paused') !== '1';
  s.stop = num(p, 'stop', (v) => Number.isInteger(v) && v >= 0) ?? 0;
  return s;
}

/** Only the values that differ from the defaults, in a fixed order. */
export function serializeState(s: DemoState): string {
  const p = new URLSearchParams();
  const d = DEFAULT_STATE;
  if (s.manifest !== d.manifest) p.set('manifest', s.manifest);
  if (s.model) p.set('model', s.model);
  if (s.backend !== d.backend) p.set('backend', s.backend);
  if (s.solver) p.set('solver', s.solver);
  p.set('dt', String(s.dt));
  if (s.rtol !== d.rtol) p.set('rtol', String(s.rtol));
  if (s.spf !== d.spf) p.set('spf', String(s.spf));
  p.set('seed', String(s.seed));
  if (s.size !== d.size) p.set('size', String(s.size));
  if (s.zoom !== d.zoom) p.set('zoom', String(s.zoom));
  if (s.dx !== d.dx) p.set('dx', String(s.dx));
  if (s.dy !== d.dy) p.set('dy', String(s.dy));
  if (s.view >= 0) p.set('view', String(s.view));
  if (s.autoReset) p.set('autoreset', '1');
  if (s.compare) {
    p.set('compare', '1');
    p.set('solver2', s.solver2);
    p.set('dt2', String(s.dt2));
  }
  if (!s.playing) p.set('paused', '1');
  if (s.stop > 0) p.set('stop', String(s.stop));
  return `?${p.toString()}`;
}
