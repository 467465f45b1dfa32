import type { ManifestEntry } from '../site/manifest.js';
import { modelTitle } from '../site/model-groups.js';
import { adaptiveOf, current, type DemoApp, dtOf, type Panel, panelSteps, solverOf, syncPlayer, updateUrl, view } from './app.js';
import { blendCaption, syncBlendControls } from './blend.js';
import { showThumbnail } from './thumbnail.js';
import type { Ui } from './ui.js';
import type { IgnoredParam } from './url-state.js';

// What the page shows of the state: the panels' canvases, their labels and readouts, and
// the controls' values.

export function render(app: DemoApp): void {
  if (!app.player) return;
  app.player.view = view(app);
  // The player's render event brings the readouts along (showDrawn).
  app.player.render();
}

/** The readouts of what was just drawn: step count, adaptive readouts, divergence labels. */
export function showDrawn(app: DemoApp): void {
  app.ui.stepCount.value = String(panelSteps(app.panels[0]));
  document.body.dataset['steps'] = String(panelSteps(app.panels[0]));
  showAdaptive(app);
  showPanels(app);
}

/**
 * The adaptive panels' live readout (engine.adaptive): the last accepted dt, their median, the
 * rejected steps and the time simulated since the reset; empty for a fixed-step panel.
 */
export function showAdaptive(app: DemoApp): void {
  for (const [i, el] of app.ui.adaptive.entries()) {
    const p: Panel | undefined = app.panels[i];
    const s = p?.engine.adaptive ?? null;
    el.hidden = s === null;
    if (s === null) {
      el.textContent = '';
      delete el.dataset['dt'];
      continue;
    }
    const fmt = (v: number): string => (Number.isFinite(v) ? v.toPrecision(3) : '–');
    el.textContent = `dt ${fmt(s.dt)} (median ${fmt(s.dtMedian)}) · ${s.rejected} rejected · t ${fmt(s.time)}`;
    el.dataset['dt'] = String(s.dt);
    el.dataset['rejected'] = String(s.rejected);
  }
}

export function showPanels(app: DemoApp): void {
  const { ui } = app;
  ui.panelB.hidden = !app.state.compare;
  for (const [i, p] of app.panels.entries()) {
    const label = ui.labels[i];
    if (label) label.textContent = `${adaptiveOf(app, i) ? `${solverOf(app, i)} · rtol ${app.state.rtol}` : `${solverOf(app, i)} · dt ${dtOf(app, i)}`}${blendCaption(app)}`;
    const div = ui.divs[i];
    if (div) {
      div.dataset['diverged'] = p.diverged ? '1' : '0';
      div.textContent = p.diverged ? `diverged at step ${p.diverged.step} (${p.diverged.reason}): click the panel to restart it` : 'stable';
    }
    if (p.canvas) {
      p.canvas.classList.toggle('diverged', p.diverged !== undefined);
      p.canvas.title = p.diverged ? 'diverged: click to restart from the seed' : '';
    }
  }
}

/** The model's name in the captions and the title, and its training image: after a control or model change, not every frame as showPanels. */
function showModel(app: DemoApp): void {
  const entry = current(app);
  const title = entry ? modelTitle(entry) : '';
  for (const el of app.ui.modelLabels) el.textContent = title;
  document.title = title ? `${title} · Noise-NCA solver lab` : 'Noise-NCA solver lab';
  showTarget(app, entry);
}

/** The training image beside the grown texture when asked for, at the panels' size (fetched once per model, through the capped fetch). */
function showTarget(app: DemoApp, entry: ManifestEntry | undefined): void {
  const { ui, state } = app;
  ui.panelTarget.hidden = !state.target;
  if (!state.target) return;
  const url = entry?.thumbnail;
  ui.targetImage.hidden = url === undefined;
  ui.targetCaption.textContent = url === undefined ? 'this model lists no training image' : `the training image${entry?.texture ? ` (${entry.texture})` : ''}`;
  ui.targetImage.alt = url === undefined ? '' : `the training image${entry?.texture ? `, ${entry.texture}` : ''}`;
  if (url !== undefined && ui.targetImage.dataset['src'] !== url) {
    ui.targetImage.dataset['src'] = url;
    ui.targetImage.removeAttribute('src');
    showThumbnail(ui.targetImage, url);
  }
  ui.targetImage.style.width = `${state.size * state.zoom}px`;
}

export function showPlaying(app: DemoApp): void {
  const { ui, state } = app;
  ui.play.textContent = state.playing ? 'Pause' : 'Play';
  ui.play.setAttribute('aria-pressed', String(state.playing));
  document.body.dataset['playing'] = state.playing ? '1' : '0';
}

export function applyZoom(app: DemoApp): void {
  for (const p of app.panels) {
    // Width only: the CSS keeps the canvas square and lets two panels shrink to fit side by side.
    if (p.canvas) p.canvas.style.width = `${app.state.size * app.state.zoom}px`;
  }
}

export function syncControls(app: DemoApp): void {
  const { ui, state } = app;
  ui.seed.value = String(state.seed);
  ui.solver.value = solverOf(app, 0);
  ui.dt.value = String(Math.log10(state.dt));
  ui.dtValue.value = String(state.dt);
  ui.rtolRow.hidden = !(adaptiveOf(app, 0) || (state.compare && adaptiveOf(app, 1)));
  ui.rtol.value = String(Math.log10(state.rtol));
  ui.rtolValue.value = String(state.rtol);
  ui.spf.value = String(state.spf);
  ui.speed.value = String(state.speed);
  // Under a speed, the steps of a frame follow from dt: the steps-per-frame box does not apply.
  ui.spf.disabled = state.speed > 0;
  ui.spfHint.hidden = state.speed === 0;
  ui.autoReset.checked = state.autoReset;
  ui.size.value = String(state.size);
  ui.zoom.value = String(state.zoom);
  ui.dx.value = String(state.dx);
  ui.dy.value = String(state.dy);
  ui.rotation.value = String(state.rotation);
  ui.rotationValue.value = `${state.rotation}°`;
  ui.alignment.value = state.alignment;
  ui.view.value = String(state.view);
  ui.backend.value = state.backend;
  ui.compare.checked = state.compare;
  ui.showTarget.checked = state.target;
  ui.cells.value = state.cells;
  ui.solver2.value = state.solver2;
  ui.dt2.value = String(Math.log10(state.dt2));
  ui.dt2Value.value = String(state.dt2);
  showDtApplies(ui.dt, ui.dtHint, adaptiveOf(app, 0));
  showDtApplies(ui.dt2, ui.dt2Hint, adaptiveOf(app, 1));
  app.picker?.select(state.model);
  syncBlendControls(app);
  showPlaying(app);
  showModel(app);
  showPanels(app);
  syncPlayer(app);
  updateUrl(app);
}

/** A dt slider under an adaptive solver is disabled and says why: the controller chooses the step, from rtol. */
function showDtApplies(slider: HTMLInputElement, hint: HTMLElement, adaptive: boolean): void {
  slider.disabled = adaptive;
  hint.hidden = !adaptive;
}

/** The link's values that fell back to their defaults (url-state.ts), said once at load; the URL is rewritten without them. */
export function showUrlNotice(ui: Ui, ignored: readonly IgnoredParam[]): void {
  ui.urlNotice.hidden = ignored.length === 0;
  ui.urlNotice.textContent = ignored.length === 0 ? '' : `Ignored in the link, using the defaults instead: ${ignored.map((i) => i.message).join('; ')}.`;
  ui.urlNotice.dataset['ignored'] = ignored.map((i) => i.key).join(' ');
}
