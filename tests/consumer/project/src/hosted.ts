// A site that serves onnxruntime-web's .wasm from a folder of its own (public/ort-hosted/,
// copied there from node_modules/onnxruntime-web/dist) instead of the copy the bundler emits.
import { setCpuWasmLocation } from 'noise-nca';

setCpuWasmLocation('/ort-hosted/');
await import('noise-nca/widget');
