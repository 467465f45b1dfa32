import { defineConfig } from 'vite';

// onnxruntime-web ships its .wasm next to its .mjs; excluding it from dependency
// pre-bundling keeps the import.meta.url-relative wasm lookup intact in dev (the CPU engine
// imports onnxruntime-web/wasm, the benchmark the all-in-one builds too).
// appType 'mpa': a missing file is a 404, not index.html (the SPA fallback would turn a
// wrong model URL into "not valid JSON" instead of "HTTP 404").
// COOP/COEP make the pages cross-origin isolated, which the CPU engine needs for threads
// (SharedArrayBuffer); 'credentialless' rather than 'require-corp' so that a cross-origin
// image (a thumbnail of a ?manifest= on another server) still loads, without cookies.
export const ISOLATION_HEADERS = {
  'Cross-Origin-Opener-Policy': 'same-origin',
  'Cross-Origin-Embedder-Policy': 'credentialless',
} as const;

export default defineConfig({
  appType: 'mpa',
  optimizeDeps: { exclude: ['onnxruntime-web', 'onnxruntime-web/wasm', 'onnxruntime-web/webgpu'] },
  server: { headers: ISOLATION_HEADERS },
  preview: { headers: ISOLATION_HEADERS },
});
