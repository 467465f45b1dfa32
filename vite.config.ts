import { defineConfig } from 'vite';

// onnxruntime-web ships its .wasm next to its .mjs; excluding it from dependency
// pre-bundling keeps the import.meta.url-relative wasm lookup intact in dev.
export default defineConfig({
  optimizeDeps: { exclude: ['onnxruntime-web', 'onnxruntime-web/webgpu'] },
});
