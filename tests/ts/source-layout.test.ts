import { readdirSync, readFileSync } from 'node:fs';
import { join, relative, resolve } from 'node:path';
import { describe, expect, it } from 'vitest';

// The layout the runtime doc describes: src/ is the runtime library, apps/ holds the apps
// that use it (demo, widget). No import cycles, the runtime never imports an app, the apps
// never import each other, and the demo keeps no module-level mutable state (its state is
// one DemoApp object).

const ROOT = resolve(import.meta.dirname, '..', '..');

function files(dir: string): string[] {
  return readdirSync(dir, { withFileTypes: true }).flatMap((e) => {
    const p = join(dir, e.name);
    if (e.isDirectory()) return files(p);
    return e.name.endsWith('.ts') && !e.name.endsWith('.d.ts') ? [p] : [];
  });
}

/** Value imports (type-only imports are erased) of a file, as absolute .ts paths. */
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
  const all = [...files(join(ROOT, 'src')), ...files(join(ROOT, 'apps'))];
  const graph = new Map(all.map((f) => [f, imports(f)]));
  const name = (f: string): string => relative(ROOT, f);

  it('finds the runtime and both apps', () => {
    expect(all.map(name)).toEqual(expect.arrayContaining(['src/engine-core.ts', 'apps/demo/main.ts', 'apps/widget/index.ts']));
  });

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

  it('the runtime imports no app, and each app only itself and the runtime', () => {
    for (const f of all) {
      const home = name(f).startsWith('src/') ? 'src/' : name(f).split('/').slice(0, 2).join('/');
      for (const g of graph.get(f) ?? []) {
        const target = name(g);
        if (home === 'src/') expect(target, name(f)).toMatch(/^src\//);
        else expect(target.startsWith('src/') || target.startsWith(`${home}/`), `${name(f)} imports ${target}`).toBe(true);
      }
    }
  });

  it('the demo keeps no module-level mutable state', () => {
    for (const f of all.filter((p) => name(p).startsWith('apps/demo/'))) {
      expect(readFileSync(f, 'utf8').match(/^(let|var)\s/gm), name(f)).toBeNull();
    }
  });
});
