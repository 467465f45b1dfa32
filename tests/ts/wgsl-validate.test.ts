import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { NagaError, nagaVersion, parseWgsl, validate } from 'naga-wasm';
import { describe, expect, it } from 'vitest';
import { KERNEL_NAMES, KERNELS } from '../../src/gpu/kernels/registry.js';
import { MAX_COMBINE_TERMS } from '../../src/gpu/layout.js';
import { shaderSource } from '../../src/gpu/shader-source.js';
import { LAPLACIAN_SPLITS, type LaplacianSplit } from '../../src/model/model.js';

// Every kernel, exactly as the runtime assembles it, through naga (wgpu's shader compiler,
// compiled to WebAssembly: npm naga-wasm), so a shader error shows up without a GPU or a
// Vulkan driver. The kernels other than the field template are valid WGSL as written.

const SHADERS = join(import.meta.dirname, '..', '..', 'shaders');
const kernels = KERNEL_NAMES;

/** naga's report for invalid WGSL, or null when it parses and validates. */
function nagaErrors(source: string): string | null {
  try {
    const module = parseWgsl(source);
    try {
      validate(module).free();
    } finally {
      module.free();
    }
    return null;
  } catch (e) {
    if (e instanceof NagaError) return e.formatted;
    throw e;
  }
}

const FACTS = [3, 4, 5, 12, 16, 64].flatMap((channels, i) =>
  (Object.keys(LAPLACIAN_SPLITS) as LaplacianSplit[]).map((laplacianSplit) => ({ channels, hidden: [5, 96, 7, 96, 9, 1024][i] ?? 96, laplacianSplit })),
);

describe(`WGSL validation (naga ${nagaVersion})`, () => {
  it('rejects invalid WGSL (the validator is live)', () => {
    expect(nagaErrors('fn f() -> u32 { return 1.5; }')).toMatch(/error/);
  });

  it.each(kernels.filter((k) => k !== 'field').map((k) => [k]))('shaders/%s.wgsl is valid WGSL as written', (kernel) => {
    const file = KERNELS[kernel].file;
    expect(file).toMatch(/\.wgsl$/);
    const source = readFileSync(join(SHADERS, file), 'utf8');
    expect(nagaErrors(source)).toBeNull();
    expect(shaderSource(kernel, { channels: 12, hidden: 96, laplacianSplit: 'separable' })).toBe(source);
  });

  it('the field kernel is a template (its own extension), valid WGSL once unrolled', () => {
    expect(KERNELS.field.file).toBe('field.wgsl.tmpl');
    const template = readFileSync(join(SHADERS, KERNELS.field.file), 'utf8');
    expect(template).toMatch(/\/\/@unroll q/);
    expect(nagaErrors(template)).not.toBeNull();
  });

  it.each(FACTS)('every kernel as assembled for channels $channels, hidden $hidden, $laplacianSplit split', (facts) => {
    for (const kernel of kernels) expect(nagaErrors(shaderSource(kernel, facts)), kernel).toBeNull();
  });

  it('combine.wgsl and error-norm.wgsl loop over as many terms as their params hold', () => {
    for (const kernel of ['combine', 'errnorm'] as const) {
      const source = readFileSync(join(SHADERS, KERNELS[kernel].file), 'utf8');
      expect(source, kernel).toMatch(new RegExp(`const MAX_TERMS: u32 = ${MAX_COMBINE_TERMS}u;`));
    }
  });
});
