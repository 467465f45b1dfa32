import { type DemoApp, enqueue, panelSteps, updateUrl } from './app.js';
import { stepAll } from './panels.js';
import { checkpointDue, takeCheckpoints } from './recovery.js';
import { render, showPlaying } from './view.js';

// The frame loop: steps-per-frame steps while playing (until the stop step), the frames
// and steps per second readouts, and the WebGPU panels' checkpoints. It steps nothing while
// a panel's device is lost: the recovery (apps/demo/recovery.ts) resumes it.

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
    if (app.pending > 0 || app.panels.length === 0 || app.panels.some((p) => p.lost)) return;
    if (checkpointDue(app, now)) {
      void enqueue(app, () => takeCheckpoints(app, now));
      return;
    }
    if (!state.playing) return;
    void enqueue(app, async () => {
      let n = state.spf;
      if (state.stop > 0) n = Math.min(n, state.stop - panelSteps(app.panels[0]));
      if (n > 0) {
        await stepAll(app, n);
        render(app);
        stats.frames++;
      }
      if (state.stop > 0 && panelSteps(app.panels[0]) >= state.stop) {
        state.playing = false;
        showPlaying(app);
        updateUrl(app);
      }
    });
  };
  requestAnimationFrame(frame);
}
