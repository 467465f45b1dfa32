// Vite (and vitest) import any file as a string with the ?raw suffix.
declare module '*.wgsl?raw' {
  const source: string;
  export default source;
}
