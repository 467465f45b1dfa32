import { KERNEL_LAYOUTS } from './kernels/layouts.generated.js';
import type { KernelName } from './kernels/registry.js';

// How the engine binds and fills each kernel: bind group layouts, bind group entries and
// uniform structs, all from the layouts read out of the WGSL (kernels/layouts.generated.ts),
// so that no offset or binding number is written by hand.

export interface StructMember {
  readonly offset: number;
  readonly scalar: 'f32' | 'u32' | 'i32';
  readonly values: number;
}

export interface StructLayout {
  readonly size: number;
  readonly members: { readonly [name: string]: StructMember };
}

export interface BindingInfo {
  readonly binding: number;
  readonly type: GPUBufferBindingType;
}

type Layouts = typeof KERNEL_LAYOUTS;
type Bindings<K extends KernelName> = keyof Layouts[K]['bindings'];
type Members<K extends KernelName> = keyof Layouts[K]['params']['members'];

/** Bytes of a kernel's uniform struct. */
export function paramsSize(kernel: KernelName): number {
  return KERNEL_LAYOUTS[kernel].params.size;
}

/** Largest number of terms one combine can take (CombineParams.coef holds 2 vec4). */
export const MAX_COMBINE_TERMS = KERNEL_LAYOUTS.combine.params.members.coef.values;

/** Values for a kernel's uniform struct; scalars by name, arrays and vectors as their values in order. */
export type ParamValues<K extends KernelName> = { readonly [M in Members<K>]?: number | readonly number[] };

/** Encodes a uniform struct at the offsets of its layout. */
export function encodeParams<K extends KernelName>(kernel: K, values: ParamValues<K>): ArrayBuffer {
  const layout: StructLayout = KERNEL_LAYOUTS[kernel].params;
  const buf = new ArrayBuffer(layout.size);
  const view = new DataView(buf);
  for (const [name, member] of Object.entries(layout.members)) {
    const v = (values as { readonly [k: string]: number | readonly number[] | undefined })[name];
    if (v === undefined) continue;
    const list = typeof v === 'number' ? [v] : v;
    list.forEach((x, i) => {
      const at = member.offset + 4 * i;
      if (member.scalar === 'f32') view.setFloat32(at, x, true);
      else if (member.scalar === 'i32') view.setInt32(at, x, true);
      else view.setUint32(at, x >>> 0, true);
    });
  }
  return buf;
}

/** Bind group entries by binding name, so no binding is assigned by position. */
export function entries<K extends KernelName>(kernel: K, resources: { readonly [B in Bindings<K>]: GPUBufferBinding }): GPUBindGroupEntry[] {
  const bindings: { readonly [name: string]: BindingInfo } = KERNEL_LAYOUTS[kernel].bindings;
  return Object.entries(bindings).map(([name, info]) => {
    const resource = (resources as { readonly [k: string]: GPUBufferBinding | undefined })[name];
    if (!resource) throw new RangeError(`${kernel}: no resource for binding ${name}`);
    return { binding: info.binding, resource };
  });
}

export function layoutEntries(kernel: KernelName, visibility: GPUShaderStageFlags): GPUBindGroupLayoutEntry[] {
  const bindings: { readonly [name: string]: BindingInfo } = KERNEL_LAYOUTS[kernel].bindings;
  return Object.values(bindings).map((info) => ({ binding: info.binding, visibility, buffer: { type: info.type } }));
}
