// Three pages: the widget and the API from the package (index.html), onnxruntime-web's .wasm
// hosted in a folder of the site's own choosing (hosted.html), and the standalone module by one
// script tag (standalone.html, served as a static file from public/).
export default {
  build: { rollupOptions: { input: { index: 'index.html', hosted: 'hosted.html', standalone: 'standalone.html' } } },
};
