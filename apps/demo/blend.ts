import type { BlendOptions, ScalarOrMap } from '../../src/index.js';
import { loadModel } from '../../src/index.js';
import type { ManifestEntry } from '../site/manifest.js';
import { modelTitle } from '../site/model-groups.js';
import { current, type DemoApp, fill } from './app.js';

// Blending the shown model with a second one in the field, (1 - a) f1 + a f2
// (docs/method.md, "Blending two models"): the partner picked from the page's other models
// (one of another channel count is refused once loaded), the amount a from the slider, and where cells have been painted with the
// blend brush, a only there (the painted cells take the slider's a, the others 0). The
// partner and the slider are in the URL; the painted map is not (it is the page's, like a
// brush stroke).

/** The models the partner select offers: the manifest's and the user's but the shown one (the manifest lists no channel count: loadPartner checks it). */
export function partnerChoices(app: DemoApp): ManifestEntry[] {
  return app.models.filter((m) => m.id !== app.state.model);
}

/** Refills the partner select (after a model change or a user's model added); keeps the choice when it is still offered. */
export function fillPartners(app: DemoApp): void {
  const { ui, state } = app;
  const choices = partnerChoices(app);
  fill(ui.blendModel, [['', 'none (the model alone)'], ...choices.map((m) => [m.id, modelTitle(m)] as const)]);
  ui.blendModel.value = choices.some((m) => m.id === state.blend) ? state.blend : '';
}

/** What the panels' engines blend with now: the partner and the amount (a map where cells were painted), or nothing. */
export function blendOf(app: DemoApp): BlendOptions | undefined {
  const partner = app.blend.partner;
  if (!partner || app.state.blend === '') return undefined;
  const a = app.state.blendAmount;
  const painted = app.blend.painted;
  const amount: ScalarOrMap = painted ? painted.map((p) => p * a) : a;
  return { model: partner.loaded, amount };
}

/**
 * Loads the partner the state names (after the shown model is loaded) and hands it to the
 * engines. A partner of another channel count, one that is gone or one that fails to load is
 * dropped and said (app.blend.notice, the summary line); the shown model runs on either way.
 */
export async function loadPartner(app: DemoApp): Promise<void> {
  const { state } = app;
  const entry = app.models.find((m) => m.id === state.blend);
  // The shown model itself is no partner (nothing would change): dropped without a word.
  if (state.blend === '' || !entry || state.blend === state.model) {
    if (state.blend !== '' && state.blend !== state.model) app.blend.notice = `blend="${state.blend}" is not a model of this page, so nothing is blended`;
    state.blend = '';
    app.blend.partner = undefined;
    return;
  }
  if (app.blend.partner?.url !== entry.url) {
    // Forgotten first: a load that fails leaves no partner, never the previous one under the new name.
    app.blend.partner = undefined;
    try {
      const loaded = app.userModels.loaded.get(entry.url) ?? (await loadModel(entry.url));
      app.blend.partner = { url: entry.url, loaded };
    } catch (e) {
      // The shown model runs on without it: a partner that cannot be had is said, not fatal.
      app.blend.notice = `${modelTitle(entry)} could not be loaded (${e instanceof Error ? e.message : String(e)}), so nothing is blended`;
      console.warn(`noise-nca demo: ${app.blend.notice}`);
      state.blend = '';
      return;
    }
  }
  const want = app.loaded?.model.channels;
  const got = app.blend.partner.loaded.model.channels;
  if (want !== undefined && got !== want) {
    app.blend.notice = `${modelTitle(entry)} has ${got} channels and ${current(app)?.name ?? 'the shown model'} ${want}: only models of the same channel count blend, so nothing is blended`;
    state.blend = '';
    app.blend.partner = undefined;
  }
}

/** The blend brush: cells within the radius of (cx, cy) painted in (or, with `out`, back out), on a torus as the grid is. */
export function paintBlendAt(app: DemoApp, cx: number, cy: number, out: boolean): void {
  const size = app.state.size;
  const radius = Math.max(1, Math.min(64, Number(app.ui.brushRadius.value) || 6));
  const painted = app.blend.painted ?? new Float32Array(size * size);
  for (let dy = -radius; dy <= radius; dy++) {
    for (let dx = -radius; dx <= radius; dx++) {
      if (dx * dx + dy * dy > radius * radius) continue;
      const x = (((cx + dx) % size) + size) % size;
      const y = (((cy + dy) % size) + size) % size;
      painted[y * size + x] = out ? 0 : 1;
    }
  }
  app.blend.painted = painted;
  app.player?.configure();
  syncBlendControls(app);
}

/** " · blended with Dotted · Heun-trained · 128 px (0.50, painted)" for a panel's caption; '' when nothing is blended. */
export function blendCaption(app: DemoApp): string {
  const partner = app.blend.partner && app.models.find((m) => m.id === app.state.blend);
  if (!partner) return '';
  return ` · blended with ${modelTitle(partner)} (${app.state.blendAmount.toFixed(2)}${app.blend.painted ? ', painted' : ''})`;
}

/** The blend controls from the state: the partner, the amount, the brush, and one line on what is blended where. */
export function syncBlendControls(app: DemoApp): void {
  const { ui, state, blend } = app;
  if (ui.blendModel.value !== state.blend) ui.blendModel.value = state.blend;
  ui.blendAmount.value = String(state.blendAmount);
  ui.blendAmountValue.value = state.blendAmount.toFixed(2);
  const on = state.blend !== '';
  ui.blendAmount.disabled = !on;
  ui.blendPaint.disabled = !on;
  // Without a partner the blend brush has nothing to paint: it goes off (and the brush cursor with it, unless the eraser is on).
  if (!on && ui.blendPaint.checked) {
    ui.blendPaint.checked = false;
    document.body.classList.toggle('brush', ui.brush.checked);
  }
  ui.blendClear.disabled = !blend.painted;
  const partner = app.models.find((m) => m.id === state.blend);
  const cells = blend.painted ? blend.painted.reduce((n, p) => n + p, 0) : 0;
  ui.blendSummary.textContent =
    blend.notice ??
    (!on || !partner
      ? 'one model alone'
      : blend.painted
        ? `${modelTitle(partner)} at ${state.blendAmount.toFixed(2)} in ${cells} painted cells, the model alone elsewhere`
        : `${modelTitle(partner)} at ${state.blendAmount.toFixed(2)} everywhere`);
  document.body.dataset['blend'] = on ? state.blend : '';
}
