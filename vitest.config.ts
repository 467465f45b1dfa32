import { defineConfig } from 'vitest/config';

export default defineConfig({
  test: {
    include: ['tests/ts/**/*.test.ts'],
    environment: 'node',
    // One worker: the GPU tests share one Dawn instance per file and SwiftShader
    // already uses every core; running files in parallel only adds contention.
    fileParallelism: false,
    testTimeout: 120_000,
    // global.gc: the soak's memory figures are taken after a collection, and the leak tests
    // check that a destroyed engine is garbage.
    execArgv: ['--expose-gc'],
    hookTimeout: 60_000,
  },
});
