// How every script here launches Debian's headless Chromium (apt `chromium`; Playwright cannot
// download browsers offline, so it runs this executable): the Playwright tests, the browser
// benchmark and the docs screenshots share these lists. With --enable-unsafe-webgpu,
// navigator.gpu gives a SwiftShader adapter (isFallbackAdapter true) on a machine without a GPU.

export const CHROMIUM_PATH = process.env.CHROMIUM ?? '/usr/bin/chromium';

/** Quiet, offline, sandbox-free (root in a container). Without WebGPU: the CPU fallback. */
export const COMMON_FLAGS = ['--no-sandbox', '--disable-quic', '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync'];

// A 'webgpu' canvas renders and screenshots on SwiftShader only with Vulkan on. Playwright
// passes its own --enable-features list; a second flag would replace it, so its features
// are repeated here.
export const SWIFTSHADER_WEBGPU_FLAGS = [
  '--enable-unsafe-webgpu',
  '--enable-features=CDPScreenshotNewSurface,SkipListAccountsWithoutGaiaCookies,Vulkan',
  '--use-vulkan=swiftshader',
  '--use-angle=swiftshader',
];
