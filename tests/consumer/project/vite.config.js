// Three pages: the widget and the API from the package (index.html), onnxruntime-web's .wasm
// hosted in a folder of the site's own choosing (hosted.html), and the standalone module by one
// script tag (standalone.html, served as a static file from public/).
export default {
  // The dev server pre-bundles dependencies into node_modules/.vite/deps, where onnxruntime-web
  // would look for its .wasm beside the copy and find none; excluded, it is served as installed.
  optimizeDeps: { exclude: ['onnxruntime-web'] },
  build: { rollupOptions: { input: { index: 'index.html', hosted: 'hosted.html', standalone: 'standalone.html' } } },
};
