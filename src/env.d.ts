// Vite (and vitest) import any file as a string with the ?raw suffix.
declare module '*.wgsl?raw' {
  const source: string;
  export default source;
}

// The field kernel's template (src/gpu/shader-source.ts expands it into WGSL).
declare module '*.wgsl.tmpl?raw' {
  const source: string;
  export default source;
}
