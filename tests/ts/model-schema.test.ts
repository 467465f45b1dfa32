import { readdirSync, readFileSync, statSync } from 'node:fs';
import { join, relative } from 'node:path';
import Ajv2020 from 'ajv/dist/2020.js';
import { describe, expect, it } from 'vitest';
import { parseModelText } from '../../src/index.js';

// The format's JSON Schemas (docs/schemas/, generated from tools/train_py/nca_lab/model_schema.py)
// against what this side ships and reads: every model.json and manifest.json in the repository
// validates, and every model.json the schema accepts the loader parses too. The schema also
// refuses a format version the loader refuses. tools/train_py/tests/test_model_schema.py holds
// the Python writer to the same schemas.

const REPO = new URL('../../', import.meta.url).pathname;
const SHIPPED = ['public/models', 'tests/e2e/fixtures', 'tests/fixtures'];
const schema = (name: string): object => JSON.parse(readFileSync(join(REPO, 'docs/schemas', name), 'utf8')) as object;
const ajv = new Ajv2020({ allErrors: true, strict: true });
const validModel = ajv.compile(schema('model.schema.json'));
const validManifest = ajv.compile(schema('manifest.schema.json'));

function files(dir: string, match: (name: string) => boolean): string[] {
  const out: string[] = [];
  for (const name of readdirSync(dir)) {
    const path = join(dir, name);
    if (statSync(path).isDirectory()) out.push(...files(path, match));
    else if (match(name)) out.push(path);
  }
  return out;
}

const models = SHIPPED.flatMap((d) => files(join(REPO, d), (n) => n === 'model.json'));
const manifests = SHIPPED.flatMap((d) => files(join(REPO, d), (n) => n.endsWith('manifest.json'))).filter((p) => 'version' in (JSON.parse(readFileSync(p, 'utf8')) as object));

describe('the JSON Schemas of the model format', () => {
  it('every shipped model.json validates, and the loader reads each', () => {
    expect(models.length).toBeGreaterThan(30);
    const bad = models.filter((p) => !validModel(JSON.parse(readFileSync(p, 'utf8')))).map((p) => relative(REPO, p));
    expect(bad).toEqual([]);
    for (const p of models) expect(() => parseModelText(readFileSync(p, 'utf8'))).not.toThrow();
  });

  it('every shipped manifest validates', () => {
    const rel = manifests.map((p) => relative(REPO, p));
    expect(rel).toContain('public/models/manifest.json');
    const bad = manifests.filter((p) => !validManifest(JSON.parse(readFileSync(p, 'utf8')))).map((p) => relative(REPO, p));
    expect(bad).toEqual([]);
  });

  it('a format version neither reader knows is refused by the schema and by the loader', () => {
    const [first] = models;
    if (!first) throw new Error('no model');
    const doc = JSON.parse(readFileSync(first, 'utf8')) as Record<string, unknown>;
    doc['version'] = 2;
    expect(validModel(doc)).toBe(false);
    expect(() => parseModelText(JSON.stringify(doc))).toThrow(/version/);
    const manifest = { version: 2, models: [] };
    expect(validManifest(manifest)).toBe(false);
  });
});
