import { type DemoApp, enqueue, panelSteps, perceptionTag, solverOf, stepTag } from './app.js';
import { saveBlob } from './download.js';
import { render } from './view.js';

// The PNG snapshot of the panels.

/** Draws the panels side by side at one pixel per cell, right after rendering them (a WebGPU canvas is readable only then). */
export function composite(app: DemoApp): HTMLCanvasElement {
  render(app);
  const { panels, state } = app;
  const gap = panels.length > 1 ? 4 : 0;
  const out = document.createElement('canvas');
  out.width = state.size * panels.length + gap * (panels.length - 1);
  out.height = state.size;
  const ctx = out.getContext('2d');
  if (!ctx) throw new Error('no 2d context for the snapshot');
  ctx.fillStyle = '#fff';
  ctx.fillRect(0, 0, out.width, out.height);
  for (const [i, p] of panels.entries()) if (p.canvas) ctx.drawImage(p.canvas, i * (state.size + gap), 0);
  return out;
}

function snapshotName(app: DemoApp): string {
  const { state } = app;
  const parts = [state.model, solverOf(app, 0), stepTag(app, 0)];
  if (state.compare) parts.push('vs', solverOf(app, 1), stepTag(app, 1));
  parts.push(...perceptionTag(app));
  parts.push(`seed${state.seed}`, `step${panelSteps(app.panels[0])}`);
  return `noise-nca-${parts.join('-')}.png`;
}

export function saveSnapshot(app: DemoApp): Promise<void> {
  return enqueue(app, async () => {
    const canvas = composite(app);
    const blob = await new Promise<Blob | null>((resolve) => canvas.toBlob(resolve, 'image/png'));
    if (!blob) throw new Error('the snapshot could not be encoded');
    saveBlob(blob, snapshotName(app));
  });
}
