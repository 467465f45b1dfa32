// wgsl_reflect's package "main" is a CommonJS-style build that Node refuses as ESM, so
// the test imports its ES module build directly; the types are the package's own.
declare module 'wgsl_reflect/wgsl_reflect.module.js' {
  export * from 'wgsl_reflect';
}
