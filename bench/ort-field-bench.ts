import type * as Ort from 'onnxruntime-web';
import { seededState } from '../src/engine/noise.js';
import type { NcaModel } from '../src/model/model.js';

// onnxruntime-web on the exported field.onnx, timed per field evaluation with each
// output fed back as the next input (on the GPU for the webgpu backend, so no copies).
// A solver step of s stages costs s evaluations; the stage combinations are not
// counted, which favours onnxruntime in the comparison.

export async function ortEvalsPerSecond(ort: typeof Ort, provider: 'webgpu' | 'wasm', model: NcaModel, onnx: Uint8Array, size: number, budgetMs: number): Promise<number> {
  const session = await ort.InferenceSession.create(onnx, {
    executionProviders: [provider],
    graphOptimizationLevel: 'all',
    ...(provider === 'webgpu' ? { preferredOutputLocation: 'gpu-buffer' as const } : {}),
  });
  const one = (): Ort.Tensor => new ort.Tensor('float32', new Float32Array([1]), [1, 1, 1, 1]);
  const invDx = one();
  const invDy = one();
  // angle 0: the plain model, as our engines run it by default.
  const angle = new ort.Tensor('float32', new Float32Array([0]), [1, 1, 1, 1]);
  let state: Ort.Tensor = new ort.Tensor('float32', seededState(0, model.channels, size, size, model.noiseLevel), [1, model.channels, size, size]);
  const evaluate = async (n: number): Promise<void> => {
    for (let i = 0; i < n; i++) {
      const out = await session.run({ state, inv_dx: invDx, inv_dy: invDy, angle });
      const ds = out['ds'];
      if (!ds) throw new Error('no output ds');
      if (i > 0 || state.location === 'gpu-buffer') state.dispose();
      state = ds;
    }
    // Reading the result waits for the GPU to finish the queued evaluations.
    await state.getData();
  };
  try {
    await evaluate(1);
    let evals = 0;
    let n = 1;
    const t0 = performance.now();
    while (performance.now() - t0 < budgetMs && evals < 4096) {
      await evaluate(n);
      evals += n;
      n *= 2;
    }
    return (evals * 1000) / (performance.now() - t0);
  } finally {
    state.dispose();
    await session.release();
  }
}
