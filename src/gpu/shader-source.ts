import checkWgsl from '../../shaders/check.wgsl?raw';
import combineWgsl from '../../shaders/combine.wgsl?raw';
import errorNormWgsl from '../../shaders/error-norm.wgsl?raw';
import fieldTemplate from '../../shaders/field.wgsl.tmpl?raw';
import renderWgsl from '../../shaders/render.wgsl?raw';
import seedWgsl from '../../shaders/seed.wgsl?raw';
import sumWgsl from '../../shaders/sum.wgsl?raw';
import { LAPLACIAN_SPLITS, type LaplacianSplit } from '../model/model.js';
import type { KernelName } from './layout.js';

// Model facts reach every kernel the way the tunables do: as `override` constants set at
// pipeline creation. check, combine, seed and render are valid WGSL as written; only the
// field kernel is a template (shaders/field.wgsl.tmpl), whose channel-quad blocks are
// unrolled here.

/** The compile-time facts of a model that shape its kernels (and key the pipeline cache). */
export interface ShaderFacts {
  readonly channels: number;
  readonly hidden: number;
  readonly laplacianSplit: LaplacianSplit;
}

export function channelQuads(channels: number): number {
  return Math.ceil(channels / 4);
}

/** The model facts' override constants each kernel declares (besides the tunables WG_X, WG_Y). */
export const KERNEL_OVERRIDES = {
  field: ['C4', 'HIDDEN', 'LAP_CORNER', 'LAP_ACROSS', 'LAP_ALONG', 'LAP_CENTRE'],
  combine: ['C4'],
  seed: ['CHANNELS', 'C4'],
  check: ['C4'],
  render: ['C4'],
  errnorm: ['C4', 'CHANNELS'],
  sum: [],
} as const satisfies Record<KernelName, readonly string[]>;

type OverrideName = (typeof KERNEL_OVERRIDES)[KernelName][number];

/**
 * Expands each `//@unroll q` ... `//@end` block `count` times, writing the index for
 * `{q}`: WGSL has no unroll attribute, and loops over private arrays are slow on
 * software rasterisers (see shaders/field.wgsl.tmpl).
 */
export function expandUnroll(source: string, count: number): string {
  return source.replace(/^[ \t]*\/\/@unroll q[ \t]*\n([\s\S]*?)^[ \t]*\/\/@end[ \t]*\n/gm, (_m, body: string) =>
    Array.from({ length: count }, (_, q) => body.replaceAll('{q}', String(q))).join(''),
  );
}

const SOURCES: Readonly<Record<Exclude<KernelName, 'field'>, string>> = {
  combine: combineWgsl,
  seed: seedWgsl,
  check: checkWgsl,
  render: renderWgsl,
  errnorm: errorNormWgsl,
  sum: sumWgsl,
};

/** The WGSL of a kernel as the pipeline compiles it: the file itself, or the unrolled field template. */
export function shaderSource(kernel: KernelName, facts: ShaderFacts): string {
  return kernel === 'field' ? expandUnroll(fieldTemplate, channelQuads(facts.channels)) : SOURCES[kernel];
}

/** The override constants of a kernel for a model: exactly the ones it declares (WebGPU refuses others). */
export function shaderConstants(kernel: KernelName, facts: ShaderFacts): Record<string, number> {
  // lap_x = [[CORNER, ACROSS, CORNER], [ALONG, CENTRE, ALONG], [CORNER, ACROSS, CORNER]].
  const [corner, across, , along, centre] = LAPLACIAN_SPLITS[facts.laplacianSplit];
  const all: Record<OverrideName, number> = {
    CHANNELS: facts.channels,
    C4: channelQuads(facts.channels),
    HIDDEN: facts.hidden,
    LAP_CORNER: corner,
    LAP_ACROSS: across,
    LAP_ALONG: along,
    LAP_CENTRE: centre,
  };
  return Object.fromEntries(KERNEL_OVERRIDES[kernel].map((name) => [name, all[name]]));
}
