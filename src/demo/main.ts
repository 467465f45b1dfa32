import { type BackendChoice, chooseBackend } from '../backend.js';
import type { RenderView } from '../engine.js';
import { defaultSolver } from '../engine-core.js';
import { type AnyEngine, createEngine } from '../factory.js';
import { type LoadedModel, loadModel } from '../load.js';
import { pcg, seededValue } from '../noise.js';
import { SOLVER_NAMES, type SolverName } from '../tableaux.js';
import { loadManifest, type ManifestEntry } from './manifest.js';
import { groupModels } from './model-groups.js';
import { createPicker, type Picker } from './picker.js';
import { type DemoState, DT_MAX, DT_MIN, GRID_SIZES, parseState, roundDt, SPACING_RANGE, serializeState, ZOOMS } from './url-state.js';

// The demo page: one model growing on the chosen engine, every control of issue 4, a
// side-by-side comparison, and a small window.ncaDemo hook the e2e tests read.

interface Panel {
  readonly engine: AnyEngine;
  readonly canvas: HTMLCanvasElement;
  diverged: { step: number; reason: string } | undefined;
}

const $ = <T extends HTMLElement>(id: string): T => {
  const el = document.getElementById(id);
  if (!el) throw new Error(`#${id} is missing from index.html`);
  return el as T;
};

const ui = {
  status: $<HTMLParagraphElement>('status'),
  app: $<HTMLElement>('app'),
  modelList: $<HTMLDivElement>('model-list'),
  boxes: [$<HTMLDivElement>('box-a'), $<HTMLDivElement>('box-b')] as const,
  labels: [$<HTMLSpanElement>('label-a'), $<HTMLSpanElement>('label-b')] as const,
  divs: [$<HTMLSpanElement>('div-a'), $<HTMLSpanElement>('div-b')] as const,
  panelB: $<HTMLElement>('panel-b'),
  engineInfo: $<HTMLSpanElement>('engine-info'),
  stepCount: $<HTMLOutputElement>('step-count'),
  fps: $<HTMLOutputElement>('fps'),
  sps: $<HTMLOutputElement>('sps'),
  play: $<HTMLButtonElement>('play'),
  step: $<HTMLButtonElement>('step'),
  seed: $<HTMLInputElement>('seed'),
  reset: $<HTMLButtonElement>('reset'),
  snapshot: $<HTMLButtonElement>('snapshot'),
  solver: $<HTMLSelectElement>('solver'),
  dt: $<HTMLInputElement>('dt'),
  dtValue: $<HTMLOutputElement>('dt-value'),
  spf: $<HTMLInputElement>('spf'),
  autoReset: $<HTMLInputElement>('autoreset'),
  size: $<HTMLSelectElement>('size'),
  zoom: $<HTMLSelectElement>('zoom'),
  dx: $<HTMLInputElement>('dx'),
  dy: $<HTMLInputElement>('dy'),
  view: $<HTMLSelectElement>('view'),
  brush: $<HTMLInputElement>('brush'),
  brushRadius: $<HTMLInputElement>('brush-radius'),
  backend: $<HTMLSelectElement>('backend'),
  compare: $<HTMLInputElement>('compare'),
  solver2: $<HTMLSelectElement>('solver2'),
  dt2: $<HTMLInputElement>('dt2'),
  dt2Value: $<HTMLOutputElement>('dt2-value'),
};

const state: DemoState = parseState(location.search);
let models: ManifestEntry[] = [];
let picker: Picker | undefined;
let loaded: LoadedModel | undefined;
let loadedUrl = '';
let choice: BackendChoice | undefined;
let panels: Panel[] = [];
let chain: Promise<void> = Promise.resolve();
let pending = 0;
let eraseCount = 0;
let autoResets = 0;
let lastError: string | undefined;
const stats = { frames: 0, steps: 0, since: performance.now() };

// ---------- helpers ----------

function setStatus(text: string, kind: 'info' | 'error' | 'cpu' = 'info'): void {
  ui.status.textContent = text;
  ui.status.dataset['kind'] = kind;
}

function reportError(e: unknown): void {
  const message = e instanceof Error ? `${e.name}: ${e.message}` : String(e);
  lastError = message;
  setStatus(message, 'error');
  console.error(e);
}

/** Serialises every engine operation (steps, resets, rebuilds) in call order. */
function enqueue(fn: () => Promise<void> | void): Promise<void> {
  pending++;
  chain = chain
    .then(fn)
    .catch(reportError)
    .finally(() => {
      pending--;
    });
  return chain;
}

function current(): ManifestEntry | undefined {
  return models.find((m) => m.id === state.model);
}

function solverOf(i: number): SolverName {
  return i === 0 ? (state.solver ?? (loaded ? defaultSolver(loaded.model) : 'euler')) : state.solver2;
}

function dtOf(i: number): number {
  return i === 0 ? state.dt : state.dt2;
}

function view(): RenderView {
  return state.view < 0 ? { kind: 'rgb' } : { kind: 'channel', channel: state.view };
}

function updateUrl(): void {
  history.replaceState(null, '', `${location.pathname}${serializeState(state)}`);
}

function fill(select: HTMLSelectElement, options: readonly (readonly [string, string])[]): void {
  select.replaceChildren(...options.map(([value, label]) => new Option(label, value)));
}

function solverLabel(s: SolverName): string {
  return s === 'heun' ? 'heun (improved Euler)' : s;
}

// ---------- rendering and readouts ----------

function render(): void {
  for (const p of panels) p.engine.render(p.canvas, view());
  ui.stepCount.value = String(panels[0]?.engine.steps ?? 0);
  document.body.dataset['steps'] = String(panels[0]?.engine.steps ?? 0);
}

function showPanels(): void {
  ui.panelB.hidden = !state.compare;
  for (const [i, p] of panels.entries()) {
    const label = ui.labels[i];
    if (label) label.textContent = `${solverOf(i)} · dt ${dtOf(i)}`;
    const div = ui.divs[i];
    if (div) {
      div.dataset['diverged'] = p.diverged ? '1' : '0';
      div.textContent = p.diverged ? `diverged at step ${p.diverged.step} (${p.diverged.reason})` : 'stable';
    }
  }
}

function showPlaying(): void {
  ui.play.textContent = state.playing ? 'Pause' : 'Play';
  ui.play.setAttribute('aria-pressed', String(state.playing));
  document.body.dataset['playing'] = state.playing ? '1' : '0';
}

function applyZoom(): void {
  for (const p of panels) {
    // Width only: the CSS keeps the canvas square and lets two panels shrink to fit side by side.
    p.canvas.style.width = `${state.size * state.zoom}px`;
  }
}

function syncControls(): void {
  ui.seed.value = String(state.seed);
  ui.solver.value = solverOf(0);
  ui.dt.value = String(Math.log10(state.dt));
  ui.dtValue.value = String(state.dt);
  ui.spf.value = String(state.spf);
  ui.autoReset.checked = state.autoReset;
  ui.size.value = String(state.size);
  ui.zoom.value = String(state.zoom);
  ui.dx.value = String(state.dx);
  ui.dy.value = String(state.dy);
  ui.view.value = String(state.view);
  ui.backend.value = state.backend;
  ui.compare.checked = state.compare;
  ui.solver2.value = state.solver2;
  ui.dt2.value = String(Math.log10(state.dt2));
  ui.dt2Value.value = String(state.dt2);
  picker?.select(state.model);
  showPlaying();
  showPanels();
  updateUrl();
}

// ---------- engines ----------

function destroyPanels(old: readonly Panel[]): void {
  for (const p of old) {
    p.engine.destroy();
    p.canvas.remove();
  }
}

async function createPanel(i: number): Promise<Panel> {
  if (!loaded || !choice) throw new Error('no model loaded');
  // A WebGPU engine runs on the page's shared device and gives it back on destroy().
  const engine = await createEngine(loaded, {
    backend: choice.backend,
    width: state.size,
    height: state.size,
    seed: state.seed,
    solver: solverOf(i),
    dt: dtOf(i),
    dx: state.dx,
    dy: state.dy,
  });
  // A canvas keeps its context type, so every engine gets a fresh one.
  const canvas = document.createElement('canvas');
  canvas.width = state.size;
  canvas.height = state.size;
  canvas.dataset['panel'] = String(i);
  canvas.setAttribute('aria-label', `texture, ${solverOf(i)} at dt ${dtOf(i)}`);
  ui.boxes[i]?.replaceChildren(canvas);
  attachBrush(canvas);
  const panel: Panel = { engine, canvas, diverged: undefined };
  engine.on('diverged', (e) => {
    panel.diverged = { step: e.step, reason: e.reason };
    showPanels();
    if (state.autoReset) {
      autoResets++;
      document.body.dataset['autoResets'] = String(autoResets);
      void enqueue(resetAll);
    }
  });
  engine.on('devicelost', (e) => reportError(new Error(`GPU device lost (${e.reason}): ${e.message}`)));
  engine.on('gpuerror', (e) => reportError(new Error(`GPU error: ${e.message}`)));
  return panel;
}

/** (Re)creates the engines: model, backend, grid size or comparison changed. */
async function rebuild(): Promise<void> {
  const entry = current();
  if (!entry) return;
  // The old engines go once the new ones exist, so WebGPU engines hand the shared device
  // on instead of letting it be destroyed and probed again.
  const old = panels;
  panels = [];
  try {
    await buildPanels(entry);
  } finally {
    destroyPanels(old);
  }
}

async function buildPanels(entry: ManifestEntry): Promise<void> {
  if (!loaded || loadedUrl !== entry.url) {
    setStatus(`Loading ${entry.name}…`);
    loaded = await loadModel(entry.url);
    loadedUrl = entry.url;
  }
  choice = await chooseBackend(state.backend);
  ui.engineInfo.textContent = `engine: ${choice.reason}`;
  ui.engineInfo.dataset['backend'] = choice.backend;
  document.body.dataset['backend'] = choice.backend;
  fill(ui.view, [['-1', 'RGB'], ...Array.from({ length: loaded.model.channels }, (_, c) => [String(c), `channel ${c}`] as const)]);
  if (state.view >= loaded.model.channels) state.view = -1;
  const count = state.compare ? 2 : 1;
  for (let i = 0; i < count; i++) panels.push(await createPanel(i));
  applyZoom();
  render();
  syncControls();
  if (!lastError) setStatus(choice.backend === 'cpu' ? `Running on the CPU: ${choice.reason}` : `Running on WebGPU: ${choice.reason}`, choice.backend === 'cpu' ? 'cpu' : 'info');
}

async function resetAll(): Promise<void> {
  for (const p of panels) {
    await p.engine.reset(state.seed);
    p.diverged = undefined;
  }
  render();
  showPanels();
}

async function stepAll(n: number): Promise<void> {
  await Promise.all(panels.map((p) => p.engine.step(n)));
  stats.steps += n;
}

// ---------- frame loop ----------

function frame(): void {
  requestAnimationFrame(frame);
  const now = performance.now();
  if (now - stats.since >= 1000) {
    const s = (now - stats.since) / 1000;
    ui.fps.value = (stats.frames / s).toFixed(1);
    ui.sps.value = (stats.steps / s).toFixed(1);
    stats.frames = 0;
    stats.steps = 0;
    stats.since = now;
  }
  if (!state.playing || pending > 0 || panels.length === 0) return;
  void enqueue(async () => {
    const steps = panels[0]?.engine.steps ?? 0;
    let n = state.spf;
    if (state.stop > 0) n = Math.min(n, state.stop - steps);
    if (n > 0) {
      await stepAll(n);
      render();
      stats.frames++;
    }
    if (state.stop > 0 && (panels[0]?.engine.steps ?? 0) >= state.stop) {
      state.playing = false;
      showPlaying();
      updateUrl();
    }
  });
}

// ---------- brush ----------

function eraseAt(cx: number, cy: number): Promise<void> {
  const radius = Math.max(1, Math.min(64, Number(ui.brushRadius.value) || 6));
  return enqueue(async () => {
    if (!loaded) return;
    const { channels, noiseLevel } = loaded.model;
    const size = state.size;
    const plane = size * size;
    // Fresh noise for each stroke, hashed only for the brushed cells.
    const seedHash = pcg((state.seed + 0x9e3779b9 + eraseCount++) >>> 0);
    for (const p of panels) {
      const s = await p.engine.readState();
      for (let dy = -radius; dy <= radius; dy++) {
        for (let dx = -radius; dx <= radius; dx++) {
          if (dx * dx + dy * dy > radius * radius) continue;
          const x = (((cx + dx) % size) + size) % size;
          const y = (((cy + dy) % size) + size) % size;
          const i = y * size + x;
          for (let c = 0; c < channels; c++) s[c * plane + i] = seededValue(seedHash, i, c, channels, noiseLevel);
        }
      }
      await p.engine.writeState(s);
    }
    render();
  });
}

function attachBrush(canvas: HTMLCanvasElement): void {
  let down = false;
  const at = (e: PointerEvent): void => {
    if (!ui.brush.checked) return;
    const rect = canvas.getBoundingClientRect();
    const x = Math.floor(((e.clientX - rect.left) / rect.width) * state.size);
    const y = Math.floor(((e.clientY - rect.top) / rect.height) * state.size);
    void eraseAt(x, y);
  };
  canvas.addEventListener('pointerdown', (e) => {
    if (!ui.brush.checked) return;
    down = true;
    canvas.setPointerCapture(e.pointerId);
    at(e);
  });
  canvas.addEventListener('pointermove', (e) => {
    if (down && pending < 2) at(e);
  });
  canvas.addEventListener('pointerup', () => {
    down = false;
  });
}

// ---------- snapshot ----------

/** Draws the panels side by side at one pixel per cell, right after rendering them (a WebGPU canvas is readable only then). */
function composite(): HTMLCanvasElement {
  render();
  const gap = panels.length > 1 ? 4 : 0;
  const out = document.createElement('canvas');
  out.width = state.size * panels.length + gap * (panels.length - 1);
  out.height = state.size;
  const ctx = out.getContext('2d');
  if (!ctx) throw new Error('no 2d context for the snapshot');
  ctx.fillStyle = '#fff';
  ctx.fillRect(0, 0, out.width, out.height);
  for (const [i, p] of panels.entries()) ctx.drawImage(p.canvas, i * (state.size + gap), 0);
  return out;
}

function snapshotName(): string {
  const parts = [state.model, solverOf(0), `dt${state.dt}`];
  if (state.compare) parts.push('vs', solverOf(1), `dt${state.dt2}`);
  parts.push(`seed${state.seed}`, `step${panels[0]?.engine.steps ?? 0}`);
  return `noise-nca-${parts.join('-')}.png`;
}

function saveSnapshot(): Promise<void> {
  return enqueue(async () => {
    const canvas = composite();
    const blob = await new Promise<Blob | null>((resolve) => canvas.toBlob(resolve, 'image/png'));
    if (!blob) throw new Error('the snapshot could not be encoded');
    const a = document.createElement('a');
    a.href = URL.createObjectURL(blob);
    a.download = snapshotName();
    document.body.append(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(a.href), 10_000);
  });
}

// ---------- controls ----------

function setDt(i: number, v: number): void {
  const dt = roundDt(v);
  if (i === 0) state.dt = dt;
  else state.dt2 = dt;
  panels[i]?.engine.setDt(dt);
  syncControls();
}

function setSolver(i: number, s: SolverName): void {
  if (i === 0) state.solver = s;
  else state.solver2 = s;
  panels[i]?.engine.setSolver(s);
  syncControls();
}

function togglePlay(): void {
  state.playing = !state.playing;
  if (state.playing && state.stop > 0 && (panels[0]?.engine.steps ?? 0) >= state.stop) state.stop = 0;
  syncControls();
}

function singleStep(): void {
  state.playing = false;
  syncControls();
  void enqueue(async () => {
    await stepAll(1);
    render();
  });
}

function setZoom(z: number): void {
  state.zoom = z;
  applyZoom();
  syncControls();
}

function wire(): void {
  const solverOptions = SOLVER_NAMES.map((s) => [s, solverLabel(s)] as const);
  fill(ui.solver, solverOptions);
  fill(ui.solver2, solverOptions);
  fill(
    ui.size,
    GRID_SIZES.map((s) => [String(s), `${s} × ${s}`] as const),
  );
  fill(
    ui.zoom,
    ZOOMS.map((z) => [String(z), `${z}×`] as const),
  );
  ui.dt.min = ui.dt2.min = String(Math.log10(DT_MIN));
  ui.dt.max = ui.dt2.max = String(Math.log10(DT_MAX));

  ui.play.addEventListener('click', togglePlay);
  ui.step.addEventListener('click', singleStep);
  ui.reset.addEventListener('click', () => {
    const seed = Number(ui.seed.value);
    if (Number.isInteger(seed) && seed >= 0 && seed <= 0xffffffff) state.seed = seed;
    syncControls();
    void enqueue(resetAll);
  });
  ui.seed.addEventListener('change', () => ui.reset.click());
  ui.snapshot.addEventListener('click', () => void saveSnapshot());
  ui.solver.addEventListener('change', () => setSolver(0, ui.solver.value as SolverName));
  ui.solver2.addEventListener('change', () => setSolver(1, ui.solver2.value as SolverName));
  ui.dt.addEventListener('input', () => setDt(0, 10 ** Number(ui.dt.value)));
  ui.dt2.addEventListener('input', () => setDt(1, 10 ** Number(ui.dt2.value)));
  ui.spf.addEventListener('change', () => {
    const v = Math.round(Number(ui.spf.value));
    state.spf = Number.isFinite(v) ? Math.min(64, Math.max(1, v)) : 1;
    syncControls();
  });
  ui.autoReset.addEventListener('change', () => {
    state.autoReset = ui.autoReset.checked;
    syncControls();
    if (state.autoReset && panels.some((p) => p.diverged)) void enqueue(resetAll);
  });
  ui.size.addEventListener('change', () => {
    state.size = Number(ui.size.value);
    void enqueue(rebuild);
  });
  ui.zoom.addEventListener('change', () => setZoom(Number(ui.zoom.value)));
  const spacing = (): void => {
    const ok = (v: number): boolean => Number.isFinite(v) && v >= SPACING_RANGE[0] && v <= SPACING_RANGE[1];
    const dx = Number(ui.dx.value);
    const dy = Number(ui.dy.value);
    if (ok(dx)) state.dx = dx;
    if (ok(dy)) state.dy = dy;
    for (const p of panels) p.engine.setSpacing(state.dx, state.dy);
    syncControls();
  };
  ui.dx.addEventListener('change', spacing);
  ui.dy.addEventListener('change', spacing);
  ui.view.addEventListener('change', () => {
    state.view = Number(ui.view.value);
    syncControls();
    void enqueue(render);
  });
  ui.brush.addEventListener('change', () => document.body.classList.toggle('brush', ui.brush.checked));
  ui.backend.addEventListener('change', () => {
    state.backend = ui.backend.value as DemoState['backend'];
    lastError = undefined;
    void enqueue(rebuild);
  });
  ui.compare.addEventListener('change', () => {
    state.compare = ui.compare.checked;
    void enqueue(rebuild);
  });
  document.addEventListener('keydown', onKey);
}

function onKey(e: KeyboardEvent): void {
  if (e.ctrlKey || e.metaKey || e.altKey) return;
  const t = e.target as HTMLElement | null;
  if (t && (t.tagName === 'INPUT' || t.tagName === 'SELECT' || t.tagName === 'TEXTAREA')) return;
  const k = e.key;
  if (k === ' ') togglePlay();
  else if (k === 'n' || k === 'N') singleStep();
  else if (k === 'r' || k === 'R') ui.reset.click();
  else if (k === 'p' || k === 'P') void saveSnapshot();
  else if (k === 'c' || k === 'C') ui.compare.click();
  else if (k === 'b' || k === 'B') ui.brush.click();
  else if (k === '[' || k === ']') setDt(0, state.dt * 10 ** (k === '[' ? -0.1 : 0.1));
  else if (k === '-' || k === '=' || k === '+') {
    const i = ZOOMS.indexOf(state.zoom as (typeof ZOOMS)[number]);
    const z = ZOOMS[Math.min(ZOOMS.length - 1, Math.max(0, i + (k === '-' ? -1 : 1)))];
    if (z !== undefined) setZoom(z);
  } else if (k === 'v' || k === 'V') {
    const channels = loaded?.model.channels ?? 3;
    state.view = state.view + 1 >= channels ? -1 : state.view + 1;
    syncControls();
    void enqueue(render);
  } else if (/^[1-6]$/.test(k)) {
    const s = SOLVER_NAMES[Number(k) - 1];
    if (s) setSolver(0, s);
  } else return;
  e.preventDefault();
}

// ---------- model picker ----------

function pickModel(id: string): void {
  if (state.model === id) return;
  state.model = id;
  state.solver = undefined; // the new model's training solver
  picker?.select(id);
  void enqueue(rebuild);
}

// ---------- start ----------

async function start(): Promise<void> {
  wire();
  try {
    models = await loadManifest(state.manifest);
    if (models.length === 0) throw new Error(`the manifest ${state.manifest} lists none yet`);
  } catch (e) {
    setStatus(
      `No models to show: ${e instanceof Error ? e.message : String(e)}. The bundled models are written to public/models/ (see the README); any manifest can be given as ?manifest=URL.`,
      'error',
    );
    document.body.dataset['ready'] = 'error';
    return;
  }
  if (!current()) state.model = models[0]?.id ?? '';
  picker = createPicker(ui.modelList, groupModels(models), pickModel);
  picker.select(state.model);
  ui.app.hidden = false;
  await enqueue(rebuild);
  document.body.dataset['ready'] = lastError ? 'error' : '1';
  requestAnimationFrame(frame);
}

// Test and console hook: read-only views and the idle promise.
const hook = {
  state: (): Readonly<DemoState> => ({ ...state }),
  steps: (): number[] => panels.map((p) => p.engine.steps),
  backend: (): string | undefined => choice?.backend,
  diverged: (): boolean[] => panels.map((p) => p.diverged !== undefined),
  idle: (): Promise<void> => chain,
  /** RGBA of the panels at one pixel per cell (rendered just before reading). */
  pixels: async (): Promise<{ width: number; height: number; data: number[] }> => {
    await chain;
    const c = composite();
    const d = c.getContext('2d')?.getImageData(0, 0, c.width, c.height);
    if (!d) throw new Error('no pixels');
    return { width: d.width, height: d.height, data: Array.from(d.data) };
  },
  readState: async (i = 0): Promise<number[]> => {
    await chain;
    const p = panels[i];
    return p ? Array.from(await p.engine.readState()) : [];
  },
  erase: (x: number, y: number): Promise<void> => eraseAt(x, y),
  /** n steps on every panel, then a render (what a frame does, without the loop). */
  run: (n: number): Promise<void> =>
    enqueue(async () => {
      await stepAll(n);
      render();
    }),
};
(window as unknown as { ncaDemo: typeof hook }).ncaDemo = hook;

void start();
