import { defineConfig } from 'vite';

// The <noise-nca> widget as one ES module, dist/widget/noise-nca.js, usable from a plain
// HTML page with one <script type="module">. This is vite's library-mode output shape
// (an ES entry that keeps its exports) built through rollupOptions.input rather than
// build.lib, because library mode inlines every asset as base64, which would put
// onnxruntime-web's 15 MB .wasm inside the script. Here onnxruntime-web's wasm-only build
// stays a separate chunk with its .wasm beside it, both fetched only when a CPU engine
// starts; with threads, its worker threads load that same chunk again.
export default defineConfig({
  publicDir: false,
  base: './',
  build: {
    outDir: 'dist/widget',
    emptyOutDir: true,
    target: 'es2022',
    rollupOptions: {
      input: { 'noise-nca': 'apps/widget/index.ts' },
      preserveEntrySignatures: 'exports-only',
      output: { format: 'es', entryFileNames: '[name].js', chunkFileNames: '[name]-[hash].js', assetFileNames: '[name]-[hash][extname]' },
    },
  },
});
