import { defineConfig } from '@playwright/test';
import { CHROMIUM_PATH, COMMON_FLAGS, SWIFTSHADER_WEBGPU_FLAGS } from './scripts/chromium-flags.mjs';

// End-to-end and visual-regression tests of the demo page and the <noise-nca> widget in
// Debian's headless Chromium (flags: scripts/chromium-flags.mjs). Run through
// scripts/test-e2e.sh, which builds the widget and picks two free ports: E2E_PORT for the
// demo on vite's dev server, E2E_STATIC_PORT for a plain static file server (Python's
// http.server, tests/e2e/static-server.py) that serves the widget pages as any host page
// would be served. Both send COOP/COEP, so their pages are cross-origin isolated and the
// CPU engine runs threaded (tests/e2e/cpu-threads.spec.ts also checks a page without them).
const port = Number(process.env['E2E_PORT'] ?? 4173);
const staticPort = Number(process.env['E2E_STATIC_PORT'] ?? 4174);
const baseURL = `http://127.0.0.1:${port}`;

export default defineConfig({
  testDir: 'tests/e2e',
  // One worker: the machine has 2 cores and the engines use them.
  workers: 1,
  fullyParallel: false,
  timeout: 90_000,
  expect: {
    timeout: 30_000,
    // Both engines are deterministic, so baselines should match bit for bit; the tolerance
    // only absorbs a different Chromium's image scaling.
    toHaveScreenshot: { maxDiffPixelRatio: 0.01, threshold: 0.1, animations: 'disabled', caret: 'hide' },
  },
  snapshotPathTemplate: '{testDir}/__screenshots__/{arg}{ext}',
  reporter: [['list']],
  outputDir: 'tests/e2e/.results',
  use: { baseURL, viewport: { width: 1280, height: 900 }, deviceScaleFactor: 1, acceptDownloads: true },
  projects: [
    // window.gc (--expose-gc): the soak's heap figures are taken after a collection, and it checks that a destroyed engine is garbage.
    {
      name: 'webgpu',
      testIgnore: /no-webgpu\.spec\.ts/,
      use: { launchOptions: { executablePath: CHROMIUM_PATH, args: [...COMMON_FLAGS, ...SWIFTSHADER_WEBGPU_FLAGS, '--js-flags=--expose-gc'] } },
    },
    // Launched without --enable-unsafe-webgpu: the CPU fallback.
    { name: 'no-webgpu', testMatch: /no-webgpu\.spec\.ts/, use: { launchOptions: { executablePath: CHROMIUM_PATH, args: [...COMMON_FLAGS] } } },
  ],
  webServer: [
    {
      command: `npx vite --host 127.0.0.1 --port ${port} --strictPort`,
      url: `${baseURL}/`,
      reuseExistingServer: false,
      timeout: 120_000,
      stdout: 'ignore',
      stderr: 'pipe',
    },
    {
      command: `python3 tests/e2e/static-server.py ${staticPort}`,
      url: `http://127.0.0.1:${staticPort}/examples/two-widgets.html`,
      reuseExistingServer: false,
      timeout: 30_000,
      stdout: 'ignore',
      stderr: 'ignore',
    },
  ],
});
