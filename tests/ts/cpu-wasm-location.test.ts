import { describe, expect, it } from 'vitest';
import { CpuEngine } from '../../src/cpu/cpu-engine.js';
import { ORT_WASM_FILE, setCpuWasmLocation } from '../../src/cpu/ort-field.js';
import { EngineConfigError, EngineStartError } from '../../src/errors.js';
import { loadGolden } from './helpers/fixtures.js';

// setCpuWasmLocation (src/cpu/ort-field.ts): where onnxruntime-web fetches its .wasm. Its
// working case, a site's own folder in Chromium, is tests/consumer/consumer.spec.ts; here, in
// Node, the refusals, and a location that holds no .wasm failing as an engine that cannot start,
// naming it (a location answered with an HTML page is a consumer test too). Runs in its own module graph (vitest isolates files), so
// onnxruntime-web has not started when the file begins.

describe('setCpuWasmLocation', () => {
  it('refuses what is neither a folder nor a .wasm file, naming the option and the value', () => {
    expect(() => setCpuWasmLocation('https://cdn.example/ort')).toThrow(EngineConfigError);
    expect(() => setCpuWasmLocation('https://cdn.example/ort')).toThrow("cpuWasmLocation: must be a folder ending in '/' or a .wasm file, got https://cdn.example/ort");
    // Node has no page to resolve a relative location against.
    expect(() => setCpuWasmLocation('ort/')).toThrow('cpuWasmLocation: is not a URL: ort/');
  });

  it('takes a folder (the wasm build file inside it) or a .wasm URL, and may change until onnxruntime-web starts', () => {
    expect(ORT_WASM_FILE).toBe('ort-wasm-simd-threaded.wasm');
    setCpuWasmLocation('https://cdn.example/ort/');
    setCpuWasmLocation(new URL('https://cdn.example/ort/custom-name.wasm'));
  });

  it('a location with no .wasm: the CPU engine fails to start naming it, and the location is then fixed for the page', async () => {
    const golden = loadGolden();
    const folder = new URL('./no-such-folder/', import.meta.url);
    const wasm = new URL(ORT_WASM_FILE, folder).href;
    setCpuWasmLocation(folder);
    const err = await CpuEngine.create(golden.model, golden.onnx, { width: 8, height: 8, seed: 1, solver: 'euler', dt: 1 }).catch((e: unknown) => e);
    expect(err).toBeInstanceOf(EngineStartError);
    expect((err as Error).message).toContain(`the CPU engine could not start: onnxruntime-web failed with its .wasm from ${wasm} (setCpuWasmLocation)`);
    expect(() => setCpuWasmLocation('https://cdn.example/ort/')).toThrow(
      `cpuWasmLocation: onnxruntime-web has already started with ${wasm}; set the location before the first CPU engine starts`,
    );
    // The same location again is no change.
    setCpuWasmLocation(folder);
  });
});
