// A site that serves onnxruntime-web's .wasm from a folder of its own (public/ort-hosted/,
// copied there from node_modules/onnxruntime-web/dist) instead of the copy the bundler emits.
// ?ort=FOLDER picks another folder (the test of a wrong one).
import { setCpuWasmLocation } from 'noise-nca';

setCpuWasmLocation(new URLSearchParams(location.search).get('ort') ?? '/ort-hosted/');
await import('noise-nca/widget');
