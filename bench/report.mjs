// The benchmark's own file: what `npm run bench` printed, with when, where and how it ran,
// written as Markdown in one atomic step (a temporary file renamed over the old one), so
// docs cite a measured run and never a table pasted by hand.
import { mkdirSync, renameSync, writeFileSync } from 'node:fs';
import { cpus, release, totalmem } from 'node:os';
import { dirname } from 'node:path';

/** One line naming the machine: CPU model and count, memory, kernel, Node. */
export function machineLine() {
  const cpu = cpus()[0]?.model.trim() ?? 'unknown CPU';
  return `${cpus().length} x ${cpu}, ${(totalmem() / 2 ** 30).toFixed(0)} GiB, Linux ${release()}, Node ${process.version}`;
}

/**
 * Writes `lines` (the printed summary) to `path` under a header with the command, the
 * start time (UTC) and the machine. Returns the path.
 */
export function writeBenchReport(path, { title, command, started, lines }) {
  const text = [
    `# ${title}`,
    '',
    `Written by \`${command}\` (bench/run.mjs); do not edit by hand, run it again.`,
    '',
    `- started: ${started.toISOString().replace(/\.\d+Z$/, 'Z')}`,
    `- machine: ${machineLine()}`,
    '',
    '```',
    ...lines,
    '```',
    '',
  ].join('\n');
  mkdirSync(dirname(path), { recursive: true });
  const tmp = `${path}.${process.pid}.tmp`;
  writeFileSync(tmp, text);
  renameSync(tmp, path);
  return path;
}
