import { readdirSync, readFileSync } from 'node:fs';
import { join, relative, resolve } from 'node:path';
import { describe, expect, it } from 'vitest';

// The layout the runtime doc describes: no import cycles anywhere in src/, no module-level
// mutable state in the demo (its state is one DemoApp object), and the runtime never
// imports the apps (demo, widget).

const SRC = resolve(import.meta.dirname, '..', '..', 'src');

function files(dir: string): string[] {
  return readdirSync(dir, { withFileTypes: true }).flatMap((e) => {
    const p = join(dir, e.name);
    if (e.isDirectory()) return files(p);
    return e.name.endsWith('.ts') && !e.name.endsWith('.d.ts') ? [p] : [];
  });
}

/** Value imports (type-only imports are erased) of a file, as absolute .ts paths inside src/. */
function imports(file: string): string[] {
  const text = readFileSync(file, 'utf8');
  const out: string[] = [];
  for (const m of text.matchAll(/^import\s+(type\s+)?[^'"]*?from\s+'(\.[^']+)'/gm)) {
    if (m[1]) continue;
    const spec = m[2] ?? '';
    if (!spec.endsWith('.js')) continue;
    out.push(resolve(file, '..', spec.replace(/\.js$/, '.ts')));
  }
  return out;
}

describe('source layout', () => {
  const all = files(SRC);
  const graph = new Map(all.map((f) => [f, imports(f)]));
  const name = (f: string): string => relative(SRC, f);

  it('has no import cycles', () => {
    const state = new Map<string, 'open' | 'done'>();
    const cycles: string[] = [];
    const visit = (f: string, path: string[]): void => {
      if (state.get(f) === 'done') return;
      if (state.get(f) === 'open') {
        cycles.push([...path.slice(path.indexOf(f)), f].map(name).join(' -> '));
        return;
      }
      state.set(f, 'open');
      for (const g of graph.get(f) ?? []) visit(g, [...path, f]);
      state.set(f, 'done');
    };
    for (const f of all) visit(f, []);
    expect(cycles).toEqual([]);
  });

  it('the runtime imports neither app (demo, widget)', () => {
    const app = /^(demo|widget)\//;
    for (const f of all.filter((p) => !app.test(name(p)))) {
      for (const g of graph.get(f) ?? []) expect(name(g), name(f)).not.toMatch(app);
    }
  });

  it('the demo keeps no module-level mutable state', () => {
    for (const f of all.filter((p) => name(p).startsWith('demo/'))) {
      expect(readFileSync(f, 'utf8').match(/^(let|var)\s/gm), name(f)).toBeNull();
    }
  });
});
