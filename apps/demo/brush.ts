import { pcg, seededValue } from '../../src/index.js';
import { type DemoApp, enqueue } from './app.js';
import { paintBlendAt } from './blend.js';
import { render } from './view.js';

// The brushes on the panels: the eraser (cells under it go back to fresh seeded noise on every
// panel) and the blend brush (cells under it take the blended model, apps/demo/blend.ts).

export function eraseAt(app: DemoApp, cx: number, cy: number): Promise<void> {
  const radius = Math.max(1, Math.min(64, Number(app.ui.brushRadius.value) || 6));
  return enqueue(app, async () => {
    if (!app.loaded) return;
    const { channels, noiseLevel } = app.loaded.model;
    const size = app.state.size;
    const plane = size * size;
    // Fresh noise for each stroke, hashed only for the brushed cells.
    const seedHash = pcg((app.state.seed + 0x9e3779b9 + app.eraseCount++) >>> 0);
    app.player?.markEdited();
    for (const p of app.panels) {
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
    render(app);
  });
}

/** The brush on panel i's canvas; not on a diverged panel, which a click restarts instead (panel.ts). */
export function attachBrush(app: DemoApp, canvas: HTMLCanvasElement, i: number): void {
  const { ui } = app;
  let down = false;
  const on = (): boolean => ui.brush.checked || ui.blendPaint.checked;
  const at = (e: PointerEvent): void => {
    if (!on()) return;
    const rect = canvas.getBoundingClientRect();
    const y = Math.floor(((e.clientY - rect.top) / rect.height) * app.state.size);
    // Drawn as hexagons, an odd row sits half a cell to the right (hex-view.ts).
    const shift = app.state.cells === 'hex' && y % 2 === 1 ? 0.5 : 0;
    const x = Math.floor(((e.clientX - rect.left) / rect.width) * app.state.size - shift);
    // The blend brush paints the partner in; with Shift held, back out.
    if (ui.blendPaint.checked) paintBlendAt(app, x, y, e.shiftKey);
    else void eraseAt(app, x, y);
  };
  canvas.addEventListener('pointerdown', (e) => {
    if (!on() || app.panels[i]?.diverged) return;
    down = true;
    canvas.setPointerCapture(e.pointerId);
    at(e);
  });
  canvas.addEventListener('pointermove', (e) => {
    if (down && app.pending < 2) at(e);
  });
  canvas.addEventListener('pointerup', () => {
    down = false;
  });
}
