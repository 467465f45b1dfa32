import { defineConfig } from 'vite';

// onnxruntime-web ships its .wasm next to its .mjs; excluding it from dependency
// pre-bundling keeps the import.meta.url-relative wasm lookup intact in dev.
// appType 'mpa': a missing file is a 404, not index.html (the SPA fallback would turn a
// wrong model URL into "not valid JSON" instead of "HTTP 404").
export default defineConfig({
  appType: 'mpa',
  optimizeDeps: { exclude: ['onnxruntime-web', 'onnxruntime-web/webgpu'] },
});
