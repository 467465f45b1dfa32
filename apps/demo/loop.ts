import { type DemoApp, enqueue, updateUrl } from './app.js';
import { stepAll } from './panels.js';
import { render, showPlaying } from './view.js';

// The frame loop: steps-per-frame steps while playing (until the stop step), and the
// frames and steps per second readouts.

export function startLoop(app: DemoApp): void {
  const frame = (): void => {
    requestAnimationFrame(frame);
    const { state, stats, ui } = app;
    const now = performance.now();
    if (now - stats.since >= 1000) {
      const s = (now - stats.since) / 1000;
      ui.fps.value = (stats.frames / s).toFixed(1);
      ui.sps.value = (stats.steps / s).toFixed(1);
      stats.frames = 0;
      stats.steps = 0;
      stats.since = now;
    }
    if (!state.playing || app.pending > 0 || app.panels.length === 0) return;
    void enqueue(app, async () => {
      const steps = app.panels[0]?.engine.steps ?? 0;
      let n = state.spf;
      if (state.stop > 0) n = Math.min(n, state.stop - steps);
      if (n > 0) {
        await stepAll(app, n);
        render(app);
        stats.frames++;
      }
      if (state.stop > 0 && (app.panels[0]?.engine.steps ?? 0) >= state.stop) {
        state.playing = false;
        showPlaying(app);
        updateUrl(app);
      }
    });
  };
  requestAnimationFrame(frame);
}
