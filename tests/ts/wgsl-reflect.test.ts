import { readFileSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { describe, expect, it } from 'vitest';
import { WgslReflect } from 'wgsl_reflect/wgsl_reflect.module.js';
import { KERNEL_LAYOUTS } from '../../src/gpu/kernels/layouts.generated.js';
import { KERNEL_NAMES, KERNELS } from '../../src/gpu/kernels/registry.js';
import { expandIncludes, expandUnroll, shaderConstants, shaderSource } from '../../src/gpu/shader-source.js';
import { LAPLACIAN_SPLITS } from '../../src/model/model.js';
import { readJson } from './helpers/fixtures.js';
import { GENERATED_PATH, reflectLayout, renderLayouts } from './helpers/kernel-layouts.js';

// The kernels' bindings, uniform structs and override constants come from their WGSL: this
// reads each kernel as the runtime assembles it and checks src/gpu/kernels/layouts.generated.ts
// is exactly what that gives (WRITE_KERNEL_LAYOUTS=1, `npm run codegen:wgsl`, rewrites it).

const ROOT = join(import.meta.dirname, '..', '..');
const MODELS = [
  { channels: 12, hidden: 96, laplacianSplit: 'separable' },
  { channels: 5, hidden: 7, laplacianSplit: 'noise-nca' },
] as const;
const WORKGROUP = [8, 4] as const;

describe('kernel layouts from the WGSL', () => {
  const reflected = Object.fromEntries(KERNEL_NAMES.map((k) => [k, reflectLayout(k, shaderSource(k, MODELS[0]))]));

  it(`${GENERATED_PATH} is current (run npm run codegen:wgsl)`, () => {
    const text = renderLayouts(reflected);
    if (process.env['WRITE_KERNEL_LAYOUTS'] === '1') writeFileSync(join(ROOT, GENERATED_PATH), text);
    expect(readFileSync(join(ROOT, GENERATED_PATH), 'utf8')).toBe(text);
  });

  it('lists every kernel of the registry, in its order', () => {
    expect(Object.keys(KERNEL_LAYOUTS)).toEqual([...KERNEL_NAMES]);
  });

  it.each(MODELS)('does not depend on the model (channels $channels, hidden $hidden, $laplacianSplit)', (facts) => {
    for (const k of KERNEL_NAMES) expect(reflectLayout(k, shaderSource(k, facts)), k).toEqual(reflected[k]);
  });

  it('refuses what the engine cannot bind or encode', () => {
    const head = 'struct P { a: u32, b: array<vec3f, 2> }\n@group(0) @binding(0) var<uniform> params: P;\n';
    expect(() => reflectLayout('x', `${head}@compute @workgroup_size(1) fn main() { _ = params.a; }`)).toThrow(/stride 16/);
    const two = 'struct P { a: u32 }\n@group(0) @binding(0) var<uniform> params: P;\n@group(1) @binding(0) var<uniform> more: P;\n';
    expect(() => reflectLayout('x', two)).toThrow(/2 bind groups/);
  });
});

describe.each(MODELS)('WGSL reflection, channels $channels hidden $hidden', (facts) => {
  it.each(KERNEL_NAMES.map((k) => [k]))('%s declares the entry points of its registry entry', (kernel) => {
    const reflect = new WgslReflect(shaderSource(kernel, facts));
    const entry = KERNELS[kernel].entry as { compute?: string; vertex?: string; fragment?: string };
    expect(reflect.entry.compute.map((f) => f.name)).toEqual(entry.compute ? [entry.compute] : []);
    expect(reflect.entry.vertex.map((f) => f.name)).toEqual(entry.vertex ? [entry.vertex] : []);
    expect(reflect.entry.fragment.map((f) => f.name)).toEqual(entry.fragment ? [entry.fragment] : []);
  });

  it.each(KERNEL_NAMES.map((k) => [k]))('%s gets exactly the override constants it declares', (kernel) => {
    const declared = new WgslReflect(shaderSource(kernel, facts)).overrides.map((o) => o.name);
    const constants = shaderConstants(kernel, facts, WORKGROUP);
    expect(Object.keys(constants).sort()).toEqual(declared.sort());
    for (const v of Object.values(constants)) expect(Number.isFinite(v)).toBe(true);
  });

  it('every compute kernel takes the workgroup size as WG_X, WG_Y', () => {
    for (const kernel of KERNEL_NAMES.filter((k) => 'compute' in KERNELS[k].entry)) {
      expect(shaderConstants(kernel, facts, WORKGROUP), kernel).toMatchObject({ WG_X: 8, WG_Y: 4 });
    }
  });
});

describe('model facts as override constants', () => {
  // lap_x of each split from the constants contract (tests/fixtures/constants.json).
  const contract = readJson('constants.json') as { laplacian_splits: Record<string, { lap_x: number[][] }> };

  it.each(Object.keys(LAPLACIAN_SPLITS).map((s) => [s]))("give the field kernel the %s split's lap_x entries", (split) => {
    const lapX = contract.laplacian_splits[split]?.lap_x ?? [];
    const c = shaderConstants('field', { channels: 12, hidden: 96, laplacianSplit: split as keyof typeof LAPLACIAN_SPLITS }, WORKGROUP);
    expect([c['LAP_CORNER'], c['LAP_ACROSS'], c['LAP_ALONG'], c['LAP_CENTRE']]).toEqual([lapX[0]?.[0], lapX[0]?.[1], lapX[1]?.[0], lapX[1]?.[1]]);
    // lap_x is symmetric left-right and top-bottom, so four entries describe it.
    expect(lapX.flat()).toEqual([
      c['LAP_CORNER'],
      c['LAP_ACROSS'],
      c['LAP_CORNER'],
      c['LAP_ALONG'],
      c['LAP_CENTRE'],
      c['LAP_ALONG'],
      c['LAP_CORNER'],
      c['LAP_ACROSS'],
      c['LAP_CORNER'],
    ]);
  });

  it('give channels, quads and hidden width', () => {
    const facts = { channels: 5, hidden: 7, laplacianSplit: 'separable' } as const;
    expect(shaderConstants('seed', facts, WORKGROUP)).toEqual({ WG_X: 8, WG_Y: 4, CHANNELS: 5, C4: 2 });
    expect(shaderConstants('field', facts, WORKGROUP)).toMatchObject({ C4: 2, HIDDEN: 7 });
    for (const k of ['combine', 'check'] as const) expect(shaderConstants(k, facts, WORKGROUP)).toEqual({ WG_X: 8, WG_Y: 4, C4: 2 });
    expect(shaderConstants('render', facts, WORKGROUP)).toEqual({ C4: 2 });
  });
});

describe('filter weights', () => {
  const contract = readJson('constants.json') as { stencils: Record<'sobel_x' | 'sobel_y', number[][]> };

  it("the field kernel's Sobel pair is the contract's, from the generated include", () => {
    const source = shaderSource('field', MODELS[0]);
    const value = (name: string): number => Number(new RegExp(`^const ${name}: f32 = ([-0-9.e]+);$`, 'm').exec(source)?.[1]);
    const [e, m] = [value('SOBEL_EDGE'), value('SOBEL_MID')];
    expect(contract.stencils.sobel_x).toEqual([
      [-e, 0, e],
      [-m, 0, m],
      [-e, 0, e],
    ]);
    expect(contract.stencils.sobel_y).toEqual([
      [-e, -m, -e],
      [0, 0, 0],
      [e, m, e],
    ]);
    expect(source).not.toMatch(/^[ \t]*\/\/@include/m);
  });

  it('an include of an unknown file fails', () => {
    expect(() => expandIncludes('//@include nowhere.wgsl\n')).toThrow(/nowhere\.wgsl/);
  });
});

describe('unroll expansion', () => {
  it('repeats a block once per quad with the index substituted, and leaves no markers', () => {
    const src = 'a\n  //@unroll q\n  let v_{q} = {q}u;\n  //@end\nb\n';
    expect(expandUnroll(src, 3)).toBe('a\n  let v_0 = 0u;\n  let v_1 = 1u;\n  let v_2 = 2u;\nb\n');
    const code = shaderSource('field', MODELS[0])
      .split('\n')
      .filter((line) => !line.trim().startsWith('//'));
    expect(code.join('\n')).not.toMatch(/@unroll|@end|\{q\}/);
  });
});
