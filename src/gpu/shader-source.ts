import checkWgsl from '../../shaders/check.wgsl?raw';
import combineWgsl from '../../shaders/combine.wgsl?raw';
import fieldWgsl from '../../shaders/field.wgsl?raw';
import renderWgsl from '../../shaders/render.wgsl?raw';
import seedWgsl from '../../shaders/seed.wgsl?raw';
import { LAPLACIAN_SPLITS, type LaplacianSplit } from '../model.js';
import type { KernelName } from './layout.js';

const SOURCES: Readonly<Record<KernelName, string>> = {
  field: fieldWgsl,
  combine: combineWgsl,
  seed: seedWgsl,
  check: checkWgsl,
  render: renderWgsl,
};

/** The compile-time facts of a model that shape its kernels (and key the pipeline cache). */
export interface ShaderFacts {
  readonly channels: number;
  readonly hidden: number;
  readonly laplacianSplit: LaplacianSplit;
}

export function channelQuads(channels: number): number {
  return Math.ceil(channels / 4);
}

/**
 * Expands each `//@unroll q` ... `//@end` block `count` times, writing the index for
 * `{q}`: WGSL has no unroll attribute, and loops over private arrays are slow on
 * software rasterisers (see shaders/field.wgsl).
 */
export function expandUnroll(source: string, count: number): string {
  return source.replace(/^[ \t]*\/\/@unroll q[ \t]*\n([\s\S]*?)^[ \t]*\/\/@end[ \t]*\n/gm, (_m, body: string) =>
    Array.from({ length: count }, (_, q) => body.replaceAll('{q}', String(q))).join(''),
  );
}

/** `const`s for the kernel's lap_x = [[CORNER, ACROSS, CORNER], [ALONG, CENTRE, ALONG], [CORNER, ACROSS, CORNER]]. */
function laplacianConsts(split: LaplacianSplit): string[] {
  const [corner, across, , along, centre] = LAPLACIAN_SPLITS[split];
  // Exact decimal literals (String gives the shortest round-trip form); '.0' marks a float.
  const f32 = (name: string, v: number): string => `const LAP_${name}: f32 = ${Number.isInteger(v) ? v.toFixed(1) : String(v)};`;
  return [f32('CORNER', corner), f32('ACROSS', across), f32('ALONG', along), f32('CENTRE', centre)];
}

/** The WGSL of a kernel with its model constants prepended as `const` declarations. */
export function shaderSource(kernel: KernelName, facts: ShaderFacts): string {
  const header = [
    `const CHANNELS: u32 = ${facts.channels}u;`,
    `const C4: u32 = ${channelQuads(facts.channels)}u;`,
    `const HIDDEN: u32 = ${facts.hidden}u;`,
    ...laplacianConsts(facts.laplacianSplit),
    '',
  ].join('\n');
  return header + expandUnroll(SOURCES[kernel], channelQuads(facts.channels));
}
