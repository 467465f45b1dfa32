import {
  ALIGNMENTS,
  type Alignment,
  BACKEND_PREFERENCES,
  type BackendPreference,
  DEFAULT_TOLERANCE,
  ENGINE_SOLVERS,
  type EngineSolver,
  isAlignment,
  isBackendPreference,
  isEngineSolver,
} from '../../src/index.js';
import { SITE_MANIFEST } from '../site/manifest.js';

// The demo's state as URL query parameters: every control has one, so a link reproduces
// the view. Unknown or out-of-range values fall back to the defaults, and each one is
// named (parseStateReport) so the page can say which part of a hand-edited link it ignored.

export const GRID_SIZES = [32, 48, 64, 96, 128, 192, 256] as const;
export const ZOOMS = [1, 2, 3, 4, 6, 8] as const;
export const DT_MIN = 0.01;
export const DT_MAX = 1;
export const SPACING_RANGE = [0.25, 4] as const;
/** The adaptive solvers' relative tolerance, as the tolerance slider spans it (log scale). */
export const RTOL_RANGE = [1e-6, 1e-1] as const;
/** The perception's rotation in degrees, as the rotation slider spans it (docs/method.md section 1). */
export const ROTATION_RANGE = [-180, 180] as const;

/** How cells are drawn: squares, or hexagons with every odd row shifted by half a cell (hex-view.ts). */
export const CELL_SHAPES = ['square', 'hex'] as const;
export type CellShape = (typeof CELL_SHAPES)[number];
const isCellShape = (v: unknown): v is CellShape => (CELL_SHAPES as readonly unknown[]).includes(v);

/** The speeds the speed control offers, in simulated time units per second. */
export const SPEEDS = [1, 3, 10, 30, 100, 300] as const;

export interface DemoState {
  manifest: string;
  /** Model id; '' = the manifest's first model. */
  model: string;
  backend: BackendPreference;
  solver: EngineSolver | undefined;
  dt: number;
  spf: number;
  /** Simulated time units per second (one of SPEEDS); 0: spf steps every frame. */
  speed: number;
  seed: number;
  size: number;
  zoom: number;
  dx: number;
  dy: number;
  /** -1: RGB; else the channel shown as grey. */
  view: number;
  cells: CellShape;
  autoReset: boolean;
  compare: boolean;
  /** The training image shown beside the grown texture. */
  target: boolean;
  solver2: EngineSolver;
  /** The adaptive solvers' (bs3, dopri5) relative tolerance, both panels. */
  rtol: number;
  dt2: number;
  playing: boolean;
  /** Pause when the step count reaches this (0: never). */
  stop: number;
  /** The perception's rotation in degrees, both panels (src/engine/alignment.ts). */
  rotation: number;
  /** The perception's alignment field, both panels. */
  alignment: Alignment;
  /** The model blended into the field (apps/demo/blend.ts), by id; '' = none. */
  blend: string;
  /** The blended model's share in [0, 1] (in the painted cells, when cells are painted). */
  blendAmount: number;
}

export const DEFAULT_STATE: Readonly<DemoState> = {
  manifest: SITE_MANIFEST,
  model: '',
  backend: 'auto',
  solver: undefined,
  dt: 1,
  spf: 1,
  speed: 0,
  seed: 0,
  size: 128,
  zoom: 3,
  dx: 1,
  dy: 1,
  view: -1,
  cells: 'square',
  autoReset: false,
  compare: false,
  target: false,
  solver2: 'euler',
  dt2: 1,
  rtol: DEFAULT_TOLERANCE.rtol,
  playing: true,
  stop: 0,
  rotation: 0,
  alignment: 'cartesian',
  blend: '',
  blendAmount: 0.5,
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

/** A query parameter that was given but could not be used: it fell back to its default. */
export interface IgnoredParam {
  readonly key: string;
  readonly value: string;
  /** e.g. `alignment="spiral" must be one of cartesian, polar, bipolar`. */
  readonly message: string;
}

export interface ParsedState {
  readonly state: DemoState;
  /** In the order of the parameters read; empty for a clean link. */
  readonly ignored: readonly IgnoredParam[];
}

/** Reads the query parameters, recording each one given with a value it cannot use. */
class Reader {
  readonly ignored: IgnoredParam[] = [];
  constructor(private readonly p: URLSearchParams) {}

  /** The raw value; null when absent or blank (a blank value is treated as absent). */
  raw(key: string): string | null {
    const v = this.p.get(key);
    return v === null || v.trim() === '' ? null : v;
  }

  ignore(key: string, value: string, expected: string): undefined {
    this.ignored.push({ key, value, message: `${key}="${value}" must be ${expected}` });
    return undefined;
  }

  num(key: string, ok: (v: number) => boolean, expected: string): number | undefined {
    const raw = this.raw(key);
    if (raw === null) return undefined;
    const v = Number(raw);
    return Number.isFinite(v) && ok(v) ? v : this.ignore(key, raw, expected);
  }

  oneOf<T extends string>(key: string, is: (v: unknown) => v is T, allowed: readonly string[]): T | undefined {
    const raw = this.raw(key);
    if (raw === null) return undefined;
    return is(raw) ? raw : this.ignore(key, raw, `one of ${allowed.join(', ')}`);
  }
}

const range = (lo: number, hi: number): string => `a number in [${lo}, ${hi}]`;
const intRange = (lo: number, hi: number): string => `an integer in [${lo}, ${hi}]`;

export function parseState(search: string): DemoState {
  return parseStateReport(search).state;
}

/** The state of a query string, and every parameter in it that fell back to its default. */
export function parseStateReport(search: string): ParsedState {
  const p = new URLSearchParams(search);
  const r = new Reader(p);
  const s: DemoState = { ...DEFAULT_STATE };
  s.manifest = p.get('manifest') ?? s.manifest;
  s.model = p.get('model') ?? '';
  s.backend = r.oneOf('backend', isBackendPreference, BACKEND_PREFERENCES) ?? s.backend;
  s.solver = r.oneOf('solver', isEngineSolver, ENGINE_SOLVERS);
  s.solver2 = r.oneOf('solver2', isEngineSolver, ENGINE_SOLVERS) ?? s.solver2;
  const inDt = (v: number): boolean => v >= DT_MIN && v <= DT_MAX;
  s.dt = r.num('dt', inDt, range(DT_MIN, DT_MAX)) ?? s.dt;
  s.dt2 = r.num('dt2', inDt, range(DT_MIN, DT_MAX)) ?? s.dt;
  s.rtol = r.num('rtol', (v) => v >= RTOL_RANGE[0] && v <= RTOL_RANGE[1], range(...RTOL_RANGE)) ?? s.rtol;
  s.spf = r.num('spf', (v) => Number.isInteger(v) && v >= 1 && v <= 64, intRange(1, 64)) ?? s.spf;
  s.speed = r.num('speed', (v) => (SPEEDS as readonly number[]).includes(v), `one of ${SPEEDS.join(', ')} (simulated time units per second)`) ?? s.speed;
  s.seed = r.num('seed', (v) => Number.isInteger(v) && v >= 0 && v <= 0xffffffff, intRange(0, 0xffffffff)) ?? s.seed;
  s.size = r.num('size', (v) => (GRID_SIZES as readonly number[]).includes(v), `one of ${GRID_SIZES.join(', ')}`) ?? s.size;
  s.zoom = r.num('zoom', (v) => (ZOOMS as readonly number[]).includes(v), `one of ${ZOOMS.join(', ')}`) ?? s.zoom;
  const inSpacing = (v: number): boolean => v >= SPACING_RANGE[0] && v <= SPACING_RANGE[1];
  s.dx = r.num('dx', inSpacing, range(...SPACING_RANGE)) ?? s.dx;
  s.dy = r.num('dy', inSpacing, range(...SPACING_RANGE)) ?? s.dy;
  const view = r.raw('view');
  s.view = view === null || view === 'rgb' ? -1 : (r.num('view', (v) => Number.isInteger(v) && v >= 0 && v < 64, 'rgb or a channel in [0, 63]') ?? -1);
  s.cells = r.oneOf('cells', isCellShape, CELL_SHAPES) ?? s.cells;
  s.autoReset = p.get('autoreset') === '1';
  s.compare = p.get('compare') === '1';
  s.target = p.get('target') === '1';
  s.playing = p.get('paused') !== '1';
  s.stop = r.num('stop', (v) => Number.isInteger(v) && v >= 0, 'an integer >= 0') ?? 0;
  s.rotation = r.num('rotation', (v) => v >= ROTATION_RANGE[0] && v <= ROTATION_RANGE[1], `a number of degrees in [${ROTATION_RANGE[0]}, ${ROTATION_RANGE[1]}]`) ?? s.rotation;
  s.alignment = r.oneOf('alignment', isAlignment, ALIGNMENTS) ?? s.alignment;
  // The id is checked against the manifest once it is loaded (apps/demo/blend.ts).
  s.blend = r.raw('blend') ?? s.blend;
  s.blendAmount = r.num('blendamount', (v) => v >= 0 && v <= 1, range(0, 1)) ?? s.blendAmount;
  return { state: s, ignored: r.ignored };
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
  if (s.speed !== d.speed) p.set('speed', String(s.speed));
  p.set('seed', String(s.seed));
  if (s.size !== d.size) p.set('size', String(s.size));
  if (s.zoom !== d.zoom) p.set('zoom', String(s.zoom));
  if (s.dx !== d.dx) p.set('dx', String(s.dx));
  if (s.dy !== d.dy) p.set('dy', String(s.dy));
  if (s.view >= 0) p.set('view', String(s.view));
  if (s.cells !== d.cells) p.set('cells', s.cells);
  if (s.autoReset) p.set('autoreset', '1');
  if (s.compare) {
    p.set('compare', '1');
    p.set('solver2', s.solver2);
    p.set('dt2', String(s.dt2));
  }
  if (s.target) p.set('target', '1');
  if (!s.playing) p.set('paused', '1');
  if (s.stop > 0) p.set('stop', String(s.stop));
  if (s.rotation !== d.rotation) p.set('rotation', String(s.rotation));
  if (s.alignment !== d.alignment) p.set('alignment', s.alignment);
  if (s.blend) {
    p.set('blend', s.blend);
    if (s.blendAmount !== d.blendAmount) p.set('blendamount', String(s.blendAmount));
  }
  return `?${p.toString()}`;
}

/** The notice for a model= the manifest does not list; the page shows `first` instead. */
export function unknownModel(id: string, first: { readonly id: string; readonly name: string }, manifest: string): IgnoredParam {
  const why = /^user-\d+$/.test(id) ? ' (a model you add stays only until the page is reloaded: add it again)' : '';
  return { key: 'model', value: id, message: `model="${id}" is not in ${manifest}${why}, so the first model, ${first.name}, is shown` };
}
