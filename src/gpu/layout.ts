// The one source of truth for the bindings and uniform layouts of the WGSL kernels.
// The engine builds its bind group layouts and writes its uniforms from these tables;
// tests/ts/wgsl-reflect.test.ts parses each shader and checks it agrees.

export type ScalarType = 'u32' | 'f32';

export interface StructMember {
  readonly offset: number;
  readonly type: ScalarType | 'vec4f[2]' | 'vec4u[2]';
}

export interface StructLayout {
  readonly name: string;
  readonly size: number;
  readonly members: { readonly [name: string]: StructMember };
}

export interface BindingInfo {
  readonly binding: number;
  readonly type: GPUBufferBindingType;
}

export type KernelName = 'field' | 'combine' | 'seed' | 'check' | 'render' | 'errnorm' | 'sum';

export interface KernelLayout {
  readonly file: string;
  readonly bindings: { readonly [name: string]: BindingInfo };
  readonly params: StructLayout;
}

const u32 = (offset: number): StructMember => ({ offset, type: 'u32' });
const f32 = (offset: number): StructMember => ({ offset, type: 'f32' });

/** Largest number of terms one combine can take (CombineParams.coef holds 2 vec4). */
export const MAX_COMBINE_TERMS = 8;

// The weighted sum of stage slopes that combine.wgsl takes (base + dt * sum coef_i k_i) and
// error-norm.wgsl takes again for the embedded error: both uniforms start with these members.
const STAGE_TERMS = {
  width: u32(0),
  height: u32(4),
  n_terms: u32(8),
  k_stride: u32(12),
  coef: { offset: 16, type: 'vec4f[2]' },
  stage: { offset: 48, type: 'vec4u[2]' },
} as const satisfies { readonly [name: string]: StructMember };

export const KERNELS = {
  field: {
    file: 'field.wgsl.tmpl',
    bindings: {
      params: { binding: 0, type: 'uniform' },
      state: { binding: 1, type: 'read-only-storage' },
      w1: { binding: 2, type: 'read-only-storage' },
      b1: { binding: 3, type: 'read-only-storage' },
      w2t: { binding: 4, type: 'read-only-storage' },
      frame: { binding: 5, type: 'read-only-storage' },
      k_out: { binding: 6, type: 'storage' },
    },
    params: { name: 'FieldParams', size: 16, members: { width: u32(0), height: u32(4), _pad0: u32(8), _pad1: u32(12) } },
  },
  combine: {
    file: 'combine.wgsl',
    bindings: {
      params: { binding: 0, type: 'uniform' },
      base: { binding: 1, type: 'read-only-storage' },
      k: { binding: 2, type: 'read-only-storage' },
      dt: { binding: 3, type: 'read-only-storage' },
      out: { binding: 4, type: 'storage' },
    },
    params: {
      name: 'CombineParams',
      size: 80,
      members: STAGE_TERMS,
    },
  },
  seed: {
    file: 'seed.wgsl',
    bindings: {
      params: { binding: 0, type: 'uniform' },
      state: { binding: 1, type: 'storage' },
    },
    params: { name: 'SeedParams', size: 16, members: { width: u32(0), height: u32(4), seed: u32(8), noise_level: f32(12) } },
  },
  check: {
    file: 'check.wgsl',
    bindings: {
      params: { binding: 0, type: 'uniform' },
      state: { binding: 1, type: 'read-only-storage' },
      flag: { binding: 2, type: 'storage' },
    },
    params: { name: 'CheckParams', size: 16, members: { width: u32(0), height: u32(4), bound: f32(8), _pad0: u32(12) } },
  },
  errnorm: {
    file: 'error-norm.wgsl',
    bindings: {
      params: { binding: 0, type: 'uniform' },
      y0: { binding: 1, type: 'read-only-storage' },
      y1: { binding: 2, type: 'read-only-storage' },
      k: { binding: 3, type: 'read-only-storage' },
      partial: { binding: 4, type: 'storage' },
    },
    params: {
      name: 'ErrorNormParams',
      size: 96,
      members: {
        ...STAGE_TERMS,
        h: f32(80),
        rtol: f32(84),
        atol: f32(88),
        groups_x: u32(92),
      },
    },
  },
  sum: {
    file: 'sum.wgsl',
    bindings: {
      params: { binding: 0, type: 'uniform' },
      values: { binding: 1, type: 'read-only-storage' },
      total: { binding: 2, type: 'storage' },
    },
    params: { name: 'SumParams', size: 16, members: { count: u32(0), _pad0: u32(4), _pad1: u32(8), _pad2: u32(12) } },
  },
  render: {
    file: 'render.wgsl',
    bindings: {
      params: { binding: 0, type: 'uniform' },
      state: { binding: 1, type: 'read-only-storage' },
    },
    params: {
      name: 'RenderParams',
      size: 32,
      members: {
        width: u32(0),
        height: u32(4),
        mode: u32(8),
        channel: u32(12),
        target_width: f32(16),
        target_height: f32(20),
        _pad0: u32(24),
        _pad1: u32(28),
      },
    },
  },
} as const satisfies Record<KernelName, KernelLayout>;

type Bindings<K extends KernelName> = keyof (typeof KERNELS)[K]['bindings'];
type Members<K extends KernelName> = keyof (typeof KERNELS)[K]['params']['members'];

/** Values for a kernel's uniform struct; scalars by name, the vec4 arrays as 8 numbers. */
export type ParamValues<K extends KernelName> = { readonly [M in Members<K>]?: number | readonly number[] };

/** Encodes a uniform struct at the offsets of its layout. */
export function encodeParams<K extends KernelName>(kernel: K, values: ParamValues<K>): ArrayBuffer {
  const layout: StructLayout = KERNELS[kernel].params;
  const buf = new ArrayBuffer(layout.size);
  const view = new DataView(buf);
  for (const [name, member] of Object.entries(layout.members)) {
    const v = (values as { readonly [k: string]: number | readonly number[] | undefined })[name];
    if (v === undefined) continue;
    const list = typeof v === 'number' ? [v] : v;
    list.forEach((x, i) => {
      const at = member.offset + 4 * i;
      if (member.type === 'f32' || member.type === 'vec4f[2]') view.setFloat32(at, x, true);
      else view.setUint32(at, x >>> 0, true);
    });
  }
  return buf;
}

/** Bind group entries by binding name, so no binding is assigned by position. */
export function entries<K extends KernelName>(kernel: K, resources: { readonly [B in Bindings<K>]: GPUBufferBinding }): GPUBindGroupEntry[] {
  const bindings: { readonly [name: string]: BindingInfo } = KERNELS[kernel].bindings;
  return Object.entries(bindings).map(([name, info]) => {
    const resource = (resources as { readonly [k: string]: GPUBufferBinding | undefined })[name];
    if (!resource) throw new RangeError(`${kernel}: no resource for binding ${name}`);
    return { binding: info.binding, resource };
  });
}

export function layoutEntries(kernel: KernelName, visibility: GPUShaderStageFlags): GPUBindGroupLayoutEntry[] {
  const bindings: { readonly [name: string]: BindingInfo } = KERNELS[kernel].bindings;
  return Object.values(bindings).map((info) => ({ binding: info.binding, visibility, buffer: { type: info.type } }));
}
