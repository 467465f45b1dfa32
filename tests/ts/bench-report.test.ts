import { mkdtempSync, readdirSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { afterAll, describe, expect, it } from 'vitest';
// @ts-expect-error: a plain .mjs script of bench/, without types
import { writeBenchReport } from '../../bench/report.mjs';

// The benchmark's own file (bench/report.mjs): the printed lines under a header naming the
// command, the start time and the machine, written in one step (no temporary file left).

const dir = mkdtempSync(join(tmpdir(), 'nca-bench-report-'));
afterAll(() => rmSync(dir, { recursive: true, force: true }));

describe('writeBenchReport', () => {
  it('writes the lines as printed, fenced, under the run header, replacing an older run', () => {
    const path = join(dir, 'nested', 'engines-latest.md');
    const started = new Date('2026-12-20T05:10:30.123Z');
    writeBenchReport(path, { title: 'Engine benchmark', command: 'node bench/run.mjs --sizes=32', started, lines: ['old'] });
    writeBenchReport(path, { title: 'Engine benchmark', command: 'node bench/run.mjs --sizes=32', started, lines: ['| a | 1.00 |', '  note: x'] });
    const text = readFileSync(path, 'utf8');
    expect(text.startsWith('# Engine benchmark\n')).toBe(true);
    expect(text).toContain('`node bench/run.mjs --sizes=32`');
    expect(text).toContain('- started: 2026-12-20T05:10:30Z');
    expect(text).toMatch(/- machine: \d+ x .+, \d+ GiB, Linux .+, Node v\d+/);
    expect(text).toContain('```\n| a | 1.00 |\n  note: x\n```\n');
    expect(text).not.toContain('old');
    expect(readdirSync(join(dir, 'nested'))).toEqual(['engines-latest.md']);
  });
});
