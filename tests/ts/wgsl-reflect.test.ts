import { describe, expect, it } from 'vitest';
import { ResourceType, WgslReflect } from 'wgsl_reflect/wgsl_reflect.module.js';
import { KERNELS, type KernelName } from '../../src/gpu/layout.js';
import { expandUnroll, KERNEL_OVERRIDES, shaderConstants, shaderSource } from '../../src/gpu/shader-source.js';
import { LAPLACIAN_SPLITS } from '../../src/model/model.js';
import { readJson } from './helpers/fixtures.js';

// src/gpu/layout.ts is the one source of truth for bindings and uniform layouts; this
// parses every kernel's WGSL and checks it declares exactly that.

const kernels = Object.keys(KERNELS) as KernelName[];
const MODELS = [
  { channels: 12, hidden: 96, laplacianSplit: 'separable' },
  { channels: 5, hidden: 7, laplacianSplit: 'noise-nca' },
] as const;

function expectedAccess(type: GPUBufferBindingType): { resourceType: ResourceType; access: string } {
  if (type === 'uniform') return { resourceType: ResourceType.Uniform, access: '' };
  if (type === 'read-only-storage') return { resourceType: ResourceType.Storage, access: 'read' };
  return { resourceType: ResourceType.Storage, access: 'read_write' };
}

describe.each(MODELS)('WGSL reflection, channels $channels hidden $hidden', (facts) => {
  it.each(kernels.map((k) => [k]))('%s bindings match layout.ts', (kernel) => {
    const reflect = new WgslReflect(shaderSource(kernel, facts));
    const groups = reflect.getBindGroups();
    expect(groups).toHaveLength(1);
    const declared = (groups[0] ?? []).filter((v) => v !== undefined);
    const table = KERNELS[kernel].bindings as Record<string, { binding: number; type: GPUBufferBindingType }>;
    expect(declared.map((v) => v.name).sort()).toEqual(Object.keys(table).sort());
    for (const v of declared) {
      const want = table[v.name];
      expect(want, v.name).toBeDefined();
      if (!want) continue;
      expect(v.group).toBe(0);
      expect(v.binding, v.name).toBe(want.binding);
      const { resourceType, access } = expectedAccess(want.type);
      expect(v.resourceType, v.name).toBe(resourceType);
      if (resourceType === ResourceType.Storage) expect(v.access, v.name).toBe(access);
    }
  });

  it.each(kernels.map((k) => [k]))('%s uniform struct matches layout.ts', (kernel) => {
    const reflect = new WgslReflect(shaderSource(kernel, facts));
    const layout = KERNELS[kernel].params;
    const params = reflect.uniforms.find((u) => u.name === 'params');
    expect(params?.type.name).toBe(layout.name);
    const struct = reflect.getStructInfo(layout.name);
    expect(struct).not.toBeNull();
    if (!struct) return;
    expect(struct.size).toBe(layout.size);
    const members = layout.members as Record<string, { offset: number; type: string }>;
    expect(struct.members.map((m) => m.name)).toEqual(Object.keys(members));
    for (const m of struct.members) {
      const want = members[m.name];
      expect(m.offset, m.name).toBe(want?.offset);
      const type = m.isArray ? `${m.format?.name ?? '?'}[${m.count}]` : m.type.name;
      expect(type, m.name).toBe(want?.type);
    }
  });

  it('each compute kernel has one entry point "main" with the override tunables and model facts', () => {
    for (const kernel of kernels.filter((k) => k !== 'render')) {
      const reflect = new WgslReflect(shaderSource(kernel, facts));
      expect(reflect.entry.compute.map((f) => f.name)).toEqual(['main']);
      expect(reflect.overrides.map((o) => o.name).sort()).toEqual(['WG_X', 'WG_Y', ...KERNEL_OVERRIDES[kernel]].sort());
    }
    const render = new WgslReflect(shaderSource('render', facts));
    expect(render.entry.vertex.map((f) => f.name)).toEqual(['vs']);
    expect(render.entry.fragment.map((f) => f.name)).toEqual(['fs']);
    expect(render.overrides.map((o) => o.name).sort()).toEqual([...KERNEL_OVERRIDES.render].sort());
  });

  it.each(kernels.map((k) => [k]))('%s gets exactly the override constants it declares', (kernel) => {
    const declared = new WgslReflect(shaderSource(kernel, facts)).overrides.map((o) => o.name).filter((n) => n !== 'WG_X' && n !== 'WG_Y');
    expect(Object.keys(shaderConstants(kernel, facts)).sort()).toEqual(declared.sort());
  });
});

describe('model facts as override constants', () => {
  // lap_x of each split from the constants contract (tests/fixtures/constants.json).
  const contract = readJson('constants.json') as { laplacian_splits: Record<string, { lap_x: number[][] }> };

  it.each(Object.keys(LAPLACIAN_SPLITS).map((s) => [s]))("give the field kernel the %s split's lap_x entries", (split) => {
    const lapX = contract.laplacian_splits[split]?.lap_x ?? [];
    const c = shaderConstants('field', { channels: 12, hidden: 96, laplacianSplit: split as keyof typeof LAPLACIAN_SPLITS });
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
    expect(shaderConstants('seed', facts)).toEqual({ CHANNELS: 5, C4: 2 });
    expect(shaderConstants('field', facts)).toMatchObject({ C4: 2, HIDDEN: 7 });
    for (const k of ['combine', 'check', 'render'] as const) expect(shaderConstants(k, facts)).toEqual({ C4: 2 });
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
