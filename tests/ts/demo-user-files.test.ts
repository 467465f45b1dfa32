import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { describe, expect, it } from 'vitest';
import { givenFilesFetch, givenModels, LOCAL_FILES_ORIGIN, UserModelError } from '../../apps/demo/user-files.js';
import { userEntry } from '../../apps/demo/user-models.js';
import { FileReferenceError, FileTooLargeError, ModelFetchError, OnnxDigestError } from '../../src/errors.js';
import { loadModel } from '../../src/load/load.js';

// A model the user gives the demo as files goes through loadModel unchanged, by a fetch
// over the files under a made-up https folder (apps/demo/user-files.ts): the same model as
// over HTTP, and every refusal of a bundled model applies (digest, file references, caps).

const FIXTURES = join(import.meta.dirname, '..', 'e2e', 'fixtures', 'models');
const bytes = (model: string, name: string): Uint8Array<ArrayBuffer> => new Uint8Array(readFileSync(join(FIXTURES, model, name)));
const fileOf = (model: string, name: string): File => new File([bytes(model, name)], name);
const FOLDER = `${LOCAL_FILES_ORIGIN}/1/`;

function load(files: Record<string, File>) {
  return loadModel(`${FOLDER}model.json`, givenFilesFetch(FOLDER, new Map(Object.entries(files))));
}

describe('a model given as files', () => {
  it('loads through loadModel with its field.onnx, as the same model read from its folder', async () => {
    const loaded = await load({ 'model.json': fileOf('bubbly_0101-euler', 'model.json'), 'field.onnx': fileOf('bubbly_0101-euler', 'field.onnx') });
    expect(loaded.model.name).toBe('bubbly_0101-euler');
    expect(loaded.onnx).toEqual(bytes('bubbly_0101-euler', 'field.onnx'));
    const entry = userEntry('user-1', `${FOLDER}model.json`, loaded, undefined);
    expect(entry).toMatchObject({ id: 'user-1', name: 'bubbly_0101-euler', texture: 'bubbly_0101.jpg', solver: 'euler', imageSize: 64, userSupplied: true });
    expect(entry.group).toBe('bubbly_0101 · 64 px · noise 1 · yours');
  });

  it('is refused by the loader when field.onnx is another model’s, missing, or listed outside the folder', async () => {
    const json = fileOf('bubbly_0101-euler', 'model.json');
    await expect(load({ 'model.json': json, 'field.onnx': fileOf('dotted_0201-rk4', 'field.onnx') })).rejects.toBeInstanceOf(OnnxDigestError);
    const missing = load({ 'model.json': json });
    await expect(missing).rejects.toBeInstanceOf(ModelFetchError);
    await expect(missing).rejects.toThrow('field.onnx is not among the files given');
    const doc = JSON.parse(new TextDecoder().decode(bytes('bubbly_0101-euler', 'model.json'))) as { files: Record<string, string> };
    doc.files['onnx'] = '../2/field.onnx';
    const outside = new File([JSON.stringify(doc)], 'model.json');
    await expect(load({ 'model.json': outside, 'field.onnx': fileOf('bubbly_0101-euler', 'field.onnx') })).rejects.toBeInstanceOf(FileReferenceError);
  });

  it('is refused from its size before it is read when over the cap', async () => {
    const huge = new File([new Uint8Array(16 * 1024 * 1024 + 1)], 'model.json');
    await expect(load({ 'model.json': huge })).rejects.toBeInstanceOf(FileTooLargeError);
  });

  it('answers only for files of its folder', async () => {
    const fetchFn = givenFilesFetch(FOLDER, new Map([['model.json', new File(['{}'], 'model.json')]]));
    expect(await (await fetchFn(`${FOLDER}model.json`)).text()).toBe('{}');
    await expect(fetchFn(`${LOCAL_FILES_ORIGIN}/2/model.json`)).rejects.toThrow('is not among the files given');
    await expect(fetchFn('https://example.com/model.json')).rejects.toThrow('is not among the files given');
  });

  it('finds one model per model.json, with the files of its folder', () => {
    const f = (path: string) => ({ path, file: new File([''], path.split('/').pop() ?? path) });
    const models = givenModels([f('a/model.json'), f('a/field.onnx'), f('b/model.json'), f('b/sub/field.onnx'), f('notes.txt')]);
    expect(models.map((m) => [m.label, [...m.files.keys()]])).toEqual([
      ['a/model.json', ['model.json', 'field.onnx']],
      ['b/model.json', ['model.json', 'sub/field.onnx']],
    ]);
    expect(givenModels([f('model.json'), f('field.onnx')])[0]?.files.size).toBe(2);
    expect(() => givenModels([f('weights.bin')])).toThrow(UserModelError);
  });
});
