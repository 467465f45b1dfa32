import { describe, expect, it } from 'vitest';
import { ResourceType, WgslReflect } from 'wgsl_reflect/wgsl_reflect.module.js';
import { KERNELS, type KernelName } from '../../src/gpu/layout.js';
import { expandUnroll, shaderSource } from '../../src/gpu/shader-source.js';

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

  it('each compute kernel has one entry point "main" with the override tunables', () => {
    for (const kernel of kernels.filter((k) => k !== 'render')) {
      const reflect = new WgslReflect(shaderSource(kernel, facts));
      expect(reflect.entry.compute.map((f) => f.name)).toEqual(['main']);
      expect(reflect.overrides.map((o) => o.name).sort()).toEqual(['WG_X', 'WG_Y']);
    }
    const render = new WgslReflect(shaderSource('render', facts));
    expect(render.entry.vertex.map((f) => f.name)).toEqual(['vs']);
    expect(render.entry.fragment.map((f) => f.name)).toEqual(['fs']);
  });
});

describe('Laplacian split constants', () => {
  it("give the field kernel the model's lap_x entries", () => {
    const consts = (split: 'separable' | 'noise-nca'): string[] =>
      shaderSource('field', { channels: 12, hidden: 96, laplacianSplit: split })
        .split('\n')
        .filter((line) => line.startsWith('const LAP_'));
    expect(consts('separable')).toEqual(['const LAP_CORNER: f32 = 0.5;', 'const LAP_ACROSS: f32 = -1.0;', 'const LAP_ALONG: f32 = 3.0;', 'const LAP_CENTRE: f32 = -6.0;']);
    expect(consts('noise-nca')).toEqual(['const LAP_CORNER: f32 = 0.5;', 'const LAP_ACROSS: f32 = 0.0;', 'const LAP_ALONG: f32 = 2.0;', 'const LAP_CENTRE: f32 = -6.0;']);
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
