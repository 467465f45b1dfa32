import type { NcaEngine } from '../../src/index.js';
import { type Golden, type GoldenFolder, maxAbsDiff } from '../../tests/ts/helpers/fixtures.js';

// The GPU check of bench-wgsl.sh: the golden fixtures (tests/fixtures/README.md, read by the
// tests' own reader) compared as tests/ts/gpu-engine.test.ts does, through the public API.

/** Max abs error the engines are held to against the PyTorch states. */
export const GOLDEN_TOLERANCE = 1e-4;
export interface GoldenResult {
  readonly set: string;
  readonly title: string;
  readonly maxAbsError: number;
  readonly pass: boolean;
}

/** Runs every case of `set` on `engine` (created for the set's model and grid) and compares. */
export async function checkGoldenSet(engine: NcaEngine, set: Golden, folder: GoldenFolder): Promise<GoldenResult[]> {
  const results: GoldenResult[] = [];
  const add = (title: string, err: number): void => {
    results.push({ set: folder, title, maxAbsError: err, pass: err <= GOLDEN_TOLERANCE });
  };
  await engine.reset(set.seed);
  add('seeded initial state', maxAbsDiff(await engine.readState(), set.initial));
  for (const c of set.cases) {
    await engine.reset(set.seed);
    engine.setSolver(c.solver);
    engine.setDt(c.dt);
    engine.setSpacing(c.dx, c.dy);
    engine.setAngle(c.angle);
    await engine.step(c.steps);
    add(c.title, maxAbsDiff(await engine.readState(), c.state));
  }
  return results;
}
