import { ENGINE_SOLVERS } from '../../src/index.js';
import { type DemoApp, enqueue } from './app.js';
import { setDt, setSolver, setZoom, singleStep, togglePlay } from './controls.js';
import { saveSnapshot } from './snapshot.js';
import { ZOOMS } from './url-state.js';
import { render, syncControls } from './view.js';

// Keyboard shortcuts (outside form fields): space play/pause, n step, r reset, p snapshot,
// c compare, b brush, [ ] dt, - + zoom, v view, 1-8 solver (the six fixed-step ones in tableau
// order, then bs3 and dopri5, as in the solver list).

export function wireKeyboard(app: DemoApp): void {
  document.addEventListener('keydown', (e) => onKey(app, e));
}

function onKey(app: DemoApp, e: KeyboardEvent): void {
  const { ui, state } = app;
  if (e.ctrlKey || e.metaKey || e.altKey) return;
  const t = e.target as HTMLElement | null;
  if (t && (t.tagName === 'INPUT' || t.tagName === 'SELECT' || t.tagName === 'TEXTAREA')) return;
  const k = e.key;
  if (k === ' ') togglePlay(app);
  else if (k === 'n' || k === 'N') singleStep(app);
  else if (k === 'r' || k === 'R') ui.reset.click();
  else if (k === 'p' || k === 'P') void saveSnapshot(app);
  else if (k === 'c' || k === 'C') ui.compare.click();
  else if (k === 'b' || k === 'B') ui.brush.click();
  else if (k === '[' || k === ']') setDt(app, 0, state.dt * 10 ** (k === '[' ? -0.1 : 0.1));
  else if (k === '-' || k === '=' || k === '+') {
    const i = ZOOMS.indexOf(state.zoom as (typeof ZOOMS)[number]);
    const z = ZOOMS[Math.min(ZOOMS.length - 1, Math.max(0, i + (k === '-' ? -1 : 1)))];
    if (z !== undefined) setZoom(app, z);
  } else if (k === 'v' || k === 'V') {
    const channels = app.loaded?.model.channels ?? 3;
    state.view = state.view + 1 >= channels ? -1 : state.view + 1;
    syncControls(app);
    void enqueue(app, () => render(app));
  } else if (/^[1-9]$/.test(k) && Number(k) <= ENGINE_SOLVERS.length) {
    const s = ENGINE_SOLVERS[Number(k) - 1];
    if (s) setSolver(app, 0, s);
  } else return;
  e.preventDefault();
}
