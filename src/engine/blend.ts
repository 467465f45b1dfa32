import { EngineConfigError } from '../errors.js';
import type { LoadedModel } from '../load/load.js';
import type { NcaModel } from '../model/model.js';
import type { BlendOptions, EngineOptions, NcaEngine } from './engine.js';

// What every engine checks of a blend partner, and how a create function installs
// EngineOptions.blend (docs/method.md, "Blending two models"); EngineCore does the rest.

/**
 * The partner of `blend` (undefined for null) once it is a loaded model of `model`'s channel
 * count; EngineConfigError (option 'blend') otherwise.
 */
export function checkBlendPartner(model: NcaModel, blend: BlendOptions | null): LoadedModel | undefined {
  if (blend === null) return undefined;
  const partner = blend.model;
  if (typeof partner?.model?.channels !== 'number') {
    throw new EngineConfigError('blend', "model must be a loaded model, what loadModel returns ({ model, onnx }), not the model's JSON alone");
  }
  const [want, got] = [model.channels, partner.model.channels];
  if (got !== want) throw new EngineConfigError('blend', `the partner model ${partner.model.name} has ${got} channels; this engine's model has ${want}`);
  return partner;
}

/** Installs options.blend on a new engine (a create function's last step); a failure destroys it. */
export async function startBlend<E extends NcaEngine>(engine: E, options: EngineOptions): Promise<E> {
  if (options.blend === undefined) return engine;
  try {
    await engine.setBlend(options.blend);
  } catch (e) {
    engine.destroy();
    throw e;
  }
  return engine;
}
