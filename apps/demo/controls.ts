import { ALIGNMENTS, type Alignment, ENGINE_SOLVERS, type EngineSolver, isAlignment } from '../../src/index.js';
import { type DemoApp, enqueue, fill, panelSteps, solverLabel, withPlayer } from './app.js';
import { loadPartner } from './blend.js';
import { rebuild } from './panels.js';
import { saveSnapshot } from './snapshot.js';
import { type DemoState, DT_MAX, DT_MIN, GRID_SIZES, ROTATION_RANGE, RTOL_RANGE, roundDt, roundRtol, SPACING_RANGE, SPEEDS, ZOOMS } from './url-state.js';
import { applyZoom, render, syncControls } from './view.js';

// The control panel: every control writes the state, then the engines or the view follow.

export function setDt(app: DemoApp, i: number, v: number): void {
  const dt = roundDt(v);
  if (i === 0) app.state.dt = dt;
  else app.state.dt2 = dt;
  app.player?.configure();
  syncControls(app);
}

/** The adaptive solvers' relative tolerance, for both panels (a fixed-step panel ignores it). */
export function setRtol(app: DemoApp, v: number): void {
  app.state.rtol = roundRtol(v);
  app.player?.configure();
  syncControls(app);
}

export function setSolver(app: DemoApp, i: number, s: EngineSolver): void {
  if (i === 0) app.state.solver = s;
  else app.state.solver2 = s;
  app.player?.configure();
  syncControls(app);
}

/** Every panel's engine takes the angle of the page's rotation and alignment (panel.ts); running panels turn at once. */
function applyAngle(app: DemoApp): void {
  app.player?.configure();
  syncControls(app);
}

/** The perception's rotation in degrees, within the slider's range; both panels. */
export function setRotation(app: DemoApp, degrees: number): void {
  if (Number.isFinite(degrees)) app.state.rotation = Math.min(ROTATION_RANGE[1], Math.max(ROTATION_RANGE[0], degrees));
  applyAngle(app);
}

/** The perception's alignment field; both panels. */
export function setAlignment(app: DemoApp, alignment: Alignment): void {
  app.state.alignment = alignment;
  applyAngle(app);
}

export function togglePlay(app: DemoApp): void {
  const { state } = app;
  state.playing = !state.playing;
  if (state.playing && state.stop > 0 && panelSteps(app.panels[0]) >= state.stop) state.stop = 0;
  syncControls(app);
}

export function singleStep(app: DemoApp): void {
  app.state.playing = false;
  syncControls(app);
  void withPlayer(app, (p) => p.step(1));
}

export function setZoom(app: DemoApp, z: number): void {
  app.state.zoom = z;
  applyZoom(app);
  syncControls(app);
}

/** The picker's choice: loads the model with its training solver. */
export function pickModel(app: DemoApp, id: string): void {
  if (app.state.model === id) return;
  app.state.model = id;
  app.state.solver = undefined; // the new model's training solver
  app.picker?.select(id);
  void enqueue(app, () => rebuild(app));
}

/** The partner select's choice: loaded in the page's queue, then every panel blends with it. */
export function setPartner(app: DemoApp, id: string): void {
  app.state.blend = id;
  app.blend.notice = undefined;
  void enqueue(app, async () => {
    await loadPartner(app);
    app.player?.configure();
    syncControls(app);
  });
}

/** The slider: the partner's share, in the painted cells when some are painted, else everywhere. */
export function setBlendAmount(app: DemoApp, a: number): void {
  if (!(a >= 0 && a <= 1)) return;
  app.state.blendAmount = Math.round(a * 100) / 100;
  app.player?.configure();
  syncControls(app);
}

/** Forgets the painted cells: the slider's amount holds everywhere again. */
export function clearBlendPaint(app: DemoApp): void {
  app.blend.painted = undefined;
  app.player?.configure();
  syncControls(app);
}

/** One brush at a time: the eraser or the blend brush; the page's cursor says one is on. */
function chooseBrush(app: DemoApp, on: HTMLInputElement): void {
  const { ui } = app;
  for (const other of [ui.brush, ui.blendPaint]) if (other !== on && on.checked) other.checked = false;
  document.body.classList.toggle('brush', ui.brush.checked || ui.blendPaint.checked);
}

/** Fills the selects and attaches every control's listener. */
export function wireControls(app: DemoApp): void {
  const { ui, state } = app;
  const solverOptions = ENGINE_SOLVERS.map((s) => [s, solverLabel(s)] as const);
  fill(ui.solver, solverOptions);
  fill(ui.solver2, solverOptions);
  fill(ui.speed, [['0', 'steps per frame'], ...SPEEDS.map((v) => [String(v), `${v} time units/s`] as const)]);
  fill(
    ui.size,
    GRID_SIZES.map((s) => [String(s), `${s} × ${s}`] as const),
  );
  fill(
    ui.zoom,
    ZOOMS.map((z) => [String(z), `${z}×`] as const),
  );
  fill(
    ui.alignment,
    ALIGNMENTS.map((a) => [a, a] as const),
  );
  ui.rotation.min = String(ROTATION_RANGE[0]);
  ui.rotation.max = String(ROTATION_RANGE[1]);
  ui.rtol.min = String(Math.log10(RTOL_RANGE[0]));
  ui.rtol.max = String(Math.log10(RTOL_RANGE[1]));
  ui.dt.min = ui.dt2.min = String(Math.log10(DT_MIN));
  ui.dt.max = ui.dt2.max = String(Math.log10(DT_MAX));

  ui.play.addEventListener('click', () => togglePlay(app));
  ui.step.addEventListener('click', () => singleStep(app));
  ui.reset.addEventListener('click', () => {
    const seed = Number(ui.seed.value);
    if (Number.isInteger(seed) && seed >= 0 && seed <= 0xffffffff) state.seed = seed;
    syncControls(app);
    void withPlayer(app, (p) => p.reset());
  });
  ui.seed.addEventListener('change', () => ui.reset.click());
  ui.snapshot.addEventListener('click', () => void saveSnapshot(app));
  ui.solver.addEventListener('change', () => setSolver(app, 0, ui.solver.value as EngineSolver));
  ui.solver2.addEventListener('change', () => setSolver(app, 1, ui.solver2.value as EngineSolver));
  ui.rtol.addEventListener('input', () => setRtol(app, 10 ** Number(ui.rtol.value)));
  ui.dt.addEventListener('input', () => setDt(app, 0, 10 ** Number(ui.dt.value)));
  ui.dt2.addEventListener('input', () => setDt(app, 1, 10 ** Number(ui.dt2.value)));
  ui.spf.addEventListener('change', () => {
    const v = Math.round(Number(ui.spf.value));
    state.spf = Number.isFinite(v) ? Math.min(64, Math.max(1, v)) : 1;
    syncControls(app);
  });
  ui.speed.addEventListener('change', () => {
    const v = Number(ui.speed.value);
    state.speed = (SPEEDS as readonly number[]).includes(v) ? v : 0;
    syncControls(app);
  });
  ui.autoReset.addEventListener('change', () => {
    state.autoReset = ui.autoReset.checked;
    // The player restarts a diverged panel at once (src/host/player.ts).
    syncControls(app);
  });
  ui.size.addEventListener('change', () => {
    state.size = Number(ui.size.value);
    void enqueue(app, () => rebuild(app));
  });
  ui.zoom.addEventListener('change', () => setZoom(app, Number(ui.zoom.value)));
  const spacing = (): void => {
    const ok = (v: number): boolean => Number.isFinite(v) && v >= SPACING_RANGE[0] && v <= SPACING_RANGE[1];
    const dx = Number(ui.dx.value);
    const dy = Number(ui.dy.value);
    if (ok(dx)) state.dx = dx;
    if (ok(dy)) state.dy = dy;
    app.player?.configure();
    syncControls(app);
  };
  ui.dx.addEventListener('change', spacing);
  ui.dy.addEventListener('change', spacing);
  ui.rotation.addEventListener('input', () => setRotation(app, Number(ui.rotation.value)));
  ui.alignment.addEventListener('change', () => {
    if (isAlignment(ui.alignment.value)) setAlignment(app, ui.alignment.value);
  });
  ui.view.addEventListener('change', () => {
    state.view = Number(ui.view.value);
    syncControls(app);
    void enqueue(app, () => render(app));
  });
  ui.cells.addEventListener('change', () => {
    state.cells = ui.cells.value === 'hex' ? 'hex' : 'square';
    syncControls(app);
    void enqueue(app, () => render(app));
  });
  ui.showTarget.addEventListener('change', () => {
    state.target = ui.showTarget.checked;
    syncControls(app);
  });
  ui.brush.addEventListener('change', () => chooseBrush(app, ui.brush));
  ui.blendPaint.addEventListener('change', () => chooseBrush(app, ui.blendPaint));
  ui.blendModel.addEventListener('change', () => setPartner(app, ui.blendModel.value));
  ui.blendAmount.addEventListener('input', () => setBlendAmount(app, Number(ui.blendAmount.value)));
  ui.blendClear.addEventListener('click', () => clearBlendPaint(app));
  ui.backend.addEventListener('change', () => {
    state.backend = ui.backend.value as DemoState['backend'];
    app.lastError = undefined;
    void enqueue(app, () => rebuild(app));
  });
  ui.compare.addEventListener('change', () => {
    state.compare = ui.compare.checked;
    void enqueue(app, () => rebuild(app));
  });
}
