import { defineConfig } from '@playwright/test';
import { CHROMIUM_PATH, COMMON_FLAGS, SWIFTSHADER_WEBGPU_FLAGS } from '../../scripts/chromium-flags.mjs';

// The consumer project's pages (tests/consumer/project, installed and built in a scratch folder
// by scripts/package/test-consumer.sh, which sets CONSUMER_DIR and the ports), served by its own
// vite: the build by vite preview (baseURL), and the sources by its dev server (CONSUMER_DEV), in Debian's headless Chromium with SwiftShader's WebGPU, as tests/e2e.
const dir = process.env['CONSUMER_DIR'];
if (dir === undefined) throw new Error('CONSUMER_DIR is not set: run scripts/package/test-consumer.sh');
const port = Number(process.env['CONSUMER_PORT'] ?? 4175);
const devPort = Number(process.env['CONSUMER_DEV_PORT'] ?? 4176);

export default defineConfig({
  testDir: '.',
  testMatch: /consumer\.spec\.ts/,
  workers: 1,
  timeout: 120_000,
  expect: { timeout: 60_000 },
  reporter: [['list']],
  outputDir: '.results',
  use: {
    baseURL: `http://127.0.0.1:${port}`,
    launchOptions: { executablePath: CHROMIUM_PATH, args: [...COMMON_FLAGS, ...SWIFTSHADER_WEBGPU_FLAGS] },
  },
  webServer: [
    {
      command: `npx vite preview --host 127.0.0.1 --port ${port} --strictPort`,
      cwd: dir,
      url: `http://127.0.0.1:${port}/`,
      reuseExistingServer: false,
      timeout: 60_000,
      stdout: 'ignore',
      stderr: 'pipe',
    },
    {
      command: `npx vite --host 127.0.0.1 --port ${devPort} --strictPort`,
      cwd: dir,
      url: `http://127.0.0.1:${devPort}/`,
      reuseExistingServer: false,
      timeout: 60_000,
      stdout: 'ignore',
      stderr: 'pipe',
    },
  ],
});
