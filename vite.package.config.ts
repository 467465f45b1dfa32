import { defineConfig } from 'vite';

// The npm package's two entries (packages/noise-nca): the runtime API (src/index.ts) and the
// <noise-nca> widget (apps/widget/index.ts), as ES modules that share one chunk. The WGSL
// kernels are bundled as strings (their ?raw imports); onnxruntime-web and @noble/hashes stay
// imports of the package's dependencies, so the consumer's bundler (or Node) resolves them
// and onnxruntime-web is fetched only when a CPU engine starts (a dynamic import in
// src/cpu/ort-field.ts). Not minified: the consumer's bundler minifies, and a reader of
// node_modules sees the code as written.
export default defineConfig({
  publicDir: false,
  build: {
    outDir: 'packages/noise-nca/dist/lib',
    emptyOutDir: true,
    target: 'es2022',
    minify: false,
    lib: { entry: { index: 'src/index.ts', widget: 'apps/widget/index.ts' }, formats: ['es'] },
    rollupOptions: {
      external: [/^onnxruntime-web(\/|$)/, /^@noble\/hashes(\/|$)/],
      // Every runtime module in one chunk, the runtime entry itself (index.js), which the widget entry imports.
      output: { manualChunks: (id) => (id.includes('/src/') ? 'runtime' : undefined), chunkFileNames: '[name].js' },
    },
  },
});
