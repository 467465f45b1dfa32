// The package as a TypeScript project uses it: the widget's element type, and the runtime API
// (loadModel, createEngine) drawing into a canvas of the page's own.
import { createEngine, loadModel, type NcaEngine, NcaError } from 'noise-nca';
import 'noise-nca/widget';
import type { NoiseNcaElement, WidgetState } from 'noise-nca/widget';

const widgets: NoiseNcaElement[] = [...document.querySelectorAll('noise-nca')];
const states: WidgetState[] = widgets.map((w) => w.state);
console.log('widgets', widgets.length, states.join(' '));

const out = document.querySelector('#api-result') as HTMLOutputElement;
const canvas = document.querySelector('#api') as HTMLCanvasElement;
try {
  const loaded = await loadModel('models/demo/model.json');
  const engine: NcaEngine = await createEngine(loaded, { backend: 'cpu', width: 64, height: 64, seed: 5 });
  await engine.step(24);
  engine.render(canvas);
  out.value = `ok ${engine.backend} ${engine.steps} steps, ${loaded.model.training?.solver ?? 'unknown'}-trained`;
  engine.destroy();
} catch (e) {
  out.value = e instanceof NcaError ? `error ${e.name}: ${e.message}` : `error ${String(e)}`;
}
