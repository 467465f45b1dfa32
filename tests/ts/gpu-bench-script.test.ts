import { execFileSync } from 'node:child_process';
import { mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, resolve } from 'node:path';
import { describe, expect, it } from 'vitest';
import { EVALS_PER_STEP, fieldFlopsPerCell, fieldFlopsPerSecond, H100_SXM_FP32_TFLOPS, peakTflops } from '../../bench/gpu/roofline.js';

// The pieces of scripts/gpu/bench-wgsl.sh that can be checked without a GPU: the roofline
// arithmetic and the one-file bundle that prepare-wgsl-carry.sh builds.

describe('GPU benchmark roofline', () => {
  it('counts ~12.2 kFLOP per cell per field evaluation for the golden model (C 12, hidden 96)', () => {
    expect(fieldFlopsPerCell(12, 96)).toBe(12192);
  });

  it('scales by the evaluations per step and the cells', () => {
    expect(EVALS_PER_STEP).toEqual({ euler: 1, heun: 2, rk4: 4 });
    expect(fieldFlopsPerSecond(10, 'rk4', 1024, 12192)).toBe(10 * 4 * 1024 * 1024 * 12192);
  });

  it('takes the peak from the flag, then the environment, then the H100 default', () => {
    expect(peakTflops(undefined, undefined)).toBe(H100_SXM_FP32_TFLOPS);
    expect(peakTflops(undefined, '')).toBe(H100_SXM_FP32_TFLOPS);
    expect(peakTflops(undefined, '51')).toBe(51);
    expect(peakTflops('30.5', '51')).toBe(30.5);
    expect(() => peakTflops('-1', undefined)).toThrow(RangeError);
    expect(() => peakTflops('fast', undefined)).toThrow(RangeError);
  });
});

describe('GPU benchmark bundle', () => {
  it('bundles bench/gpu/wgsl-bench.ts into one module with the kernels inlined and onnxruntime-web left out', () => {
    const dir = mkdtempSync(join(tmpdir(), 'nca-bundle-'));
    try {
      const file = join(dir, 'bench-wgsl.mjs');
      execFileSync(process.execPath, [resolve(import.meta.dirname, '../../scripts/gpu/bundle-wgsl-bench.mjs'), file], { stdio: 'pipe' });
      const text = readFileSync(file, 'utf8');
      expect(text).toContain('@compute');
      expect(text).not.toMatch(/\?raw/);
      expect(text).toContain('import("onnxruntime-web/wasm")');
      expect(text).toContain('"dawn.node"');
      expect(text.length).toBeLessThan(1_000_000);
    } finally {
      rmSync(dir, { recursive: true, force: true });
    }
  }, 60_000);
});
