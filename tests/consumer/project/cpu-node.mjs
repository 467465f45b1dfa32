// The CPU engine in plain Node from the installed package: a model folder read from disk (a
// fetch over file: URLs), 32 steps, and the grown state's summary on one line of JSON.
// Usage: node cpu-node.mjs MODEL_FOLDER
import { readFile } from 'node:fs/promises';
import { fileURLToPath, pathToFileURL } from 'node:url';
import { createEngine, loadModel } from 'noise-nca';

const folder = process.argv[2];
if (folder === undefined) throw new Error('usage: node cpu-node.mjs MODEL_FOLDER');
const readFileFetch = async (url) => new Response(await readFile(fileURLToPath(url)));
const loaded = await loadModel(pathToFileURL(`${folder}/model.json`).href, { fetch: readFileFetch });
const engine = await createEngine(loaded, { backend: 'cpu', width: 48, height: 48, seed: 11 });
const seed = await engine.readState();
await engine.step(32);
const state = await engine.readState();
let changed = 0;
let finite = 0;
for (let i = 0; i < state.length; i++) {
  if (Number.isFinite(state[i])) finite++;
  if (state[i] !== seed[i]) changed++;
}
console.log(JSON.stringify({ backend: engine.backend, steps: engine.steps, values: state.length, finite, changed }));
engine.destroy();
