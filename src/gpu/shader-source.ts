import { LAPLACIAN_SPLITS, type LaplacianSplit } from '../model/model.js';
import { KERNEL_LAYOUTS } from './kernels/layouts.generated.js';
import { INCLUDES, KERNELS, type KernelName } from './kernels/registry.js';

// Model facts reach every kernel the way the tunables do: as `override` constants set at
// pipeline creation. check, combine, seed and render are valid WGSL as written; only the
// field kernel is a template (shaders/field.wgsl.tmpl), whose channel-quad blocks are
// unrolled here and whose generated filter weights are included here.

/** The compile-time facts of a model that shape its kernels (and key the pipeline cache). */
export interface ShaderFacts {
  readonly channels: number;
  readonly hidden: number;
  readonly laplacianSplit: LaplacianSplit;
}

export function channelQuads(channels: number): number {
  return Math.ceil(channels / 4);
}

type OverrideName = (typeof KERNEL_LAYOUTS)[KernelName]['overrides'][number];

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

/** Replaces each `//@include <file>` line by that file (one of INCLUDES). */
export function expandIncludes(source: string): string {
  return source.replace(/^[ \t]*\/\/@include[ \t]+(\S+)[ \t]*\n/gm, (_m, file: string) => {
    const text = INCLUDES[file];
    if (text === undefined) throw new Error(`//@include ${file}: not one of ${Object.keys(INCLUDES).join(', ')}`);
    return text;
  });
}

/** The WGSL of a kernel as the pipeline compiles it: a template expanded, a plain .wgsl file as it is (it has no directives). */
export function shaderSource(kernel: KernelName, facts: ShaderFacts): string {
  return expandUnroll(expandIncludes(KERNELS[kernel].source), channelQuads(facts.channels));
}

/**
 * The override constants of a kernel for a model and workgroup size: exactly the ones its WGSL
 * declares (WebGPU refuses others). A new override name fails to compile here until it has a value.
 */
export function shaderConstants(kernel: KernelName, facts: ShaderFacts, workgroup: readonly [number, number]): Record<string, number> {
  // lap_x = [[CORNER, ACROSS, CORNER], [ALONG, CENTRE, ALONG], [CORNER, ACROSS, CORNER]].
  const [corner, across, , along, centre] = LAPLACIAN_SPLITS[facts.laplacianSplit];
  const all: Record<OverrideName, number> = {
    WG_X: workgroup[0],
    WG_Y: workgroup[1],
    CHANNELS: facts.channels,
    C4: channelQuads(facts.channels),
    HIDDEN: facts.hidden,
    LAP_CORNER: corner,
    LAP_ACROSS: across,
    LAP_ALONG: along,
    LAP_CENTRE: centre,
  };
  const declared: readonly OverrideName[] = KERNEL_LAYOUTS[kernel].overrides;
  return Object.fromEntries(declared.map((name) => [name, all[name]]));
}
