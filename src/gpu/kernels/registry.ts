import blendWgsl from '../../../shaders/blend.wgsl?raw';
import checkWgsl from '../../../shaders/check.wgsl?raw';
import combineWgsl from '../../../shaders/combine.wgsl?raw';
import errorNormWgsl from '../../../shaders/error-norm.wgsl?raw';
import fieldTemplate from '../../../shaders/field.wgsl.tmpl?raw';
import filtersWgsl from '../../../shaders/filters.generated.wgsl?raw';
import renderWgsl from '../../../shaders/render.wgsl?raw';
import seedWgsl from '../../../shaders/seed.wgsl?raw';
import sumWgsl from '../../../shaders/sum.wgsl?raw';

// The one hand-written entry per kernel. Its bindings, uniform struct and override constants
// are not restated here: they are read from the WGSL itself (layouts.generated.ts, written and
// checked by tests/ts/wgsl-reflect.test.ts), so a shader and the code that binds it cannot
// drift apart.

/** A compute kernel's entry point, or a render kernel's vertex and fragment entry points. */
export type KernelEntry = { readonly compute: string } | { readonly vertex: string; readonly fragment: string };

export interface KernelSpec {
  /** The file in shaders/ (a .wgsl.tmpl is expanded by shader-source.ts). */
  readonly file: string;
  readonly source: string;
  readonly entry: KernelEntry;
}

export const KERNELS = {
  field: { file: 'field.wgsl.tmpl', source: fieldTemplate, entry: { compute: 'main' } },
  combine: { file: 'combine.wgsl', source: combineWgsl, entry: { compute: 'main' } },
  seed: { file: 'seed.wgsl', source: seedWgsl, entry: { compute: 'main' } },
  check: { file: 'check.wgsl', source: checkWgsl, entry: { compute: 'main' } },
  render: { file: 'render.wgsl', source: renderWgsl, entry: { vertex: 'vs', fragment: 'fs' } },
  errnorm: { file: 'error-norm.wgsl', source: errorNormWgsl, entry: { compute: 'main' } },
  sum: { file: 'sum.wgsl', source: sumWgsl, entry: { compute: 'main' } },
  blend: { file: 'blend.wgsl', source: blendWgsl, entry: { compute: 'main' } },
} as const satisfies Record<string, KernelSpec>;

export type KernelName = keyof typeof KERNELS;

export type ComputeKernelName = { [K in KernelName]: (typeof KERNELS)[K]['entry'] extends { readonly compute: string } ? K : never }[KernelName];

export type RenderKernelName = Exclude<KernelName, ComputeKernelName>;

export const KERNEL_NAMES = Object.keys(KERNELS) as readonly KernelName[];

/** The WGSL a template may `//@include`: generated numbers the shader does not restate. */
export const INCLUDES: Readonly<Record<string, string>> = {
  'filters.generated.wgsl': filtersWgsl,
};
