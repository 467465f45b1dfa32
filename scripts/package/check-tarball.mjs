// What the packed npm package holds, checked before a consumer installs it (called by
// scripts/package/test-consumer.sh): only the `files` it declares (plus package.json), every
// `exports` target and `sideEffects` entry present, types for each JavaScript entry; prints the
// exported names and writes NAMES_TS, a file importing them all, for the consumer's tsc.
// Usage: node scripts/package/check-tarball.mjs TARBALL [NAMES_TS]
import { execFileSync } from 'node:child_process';
import { writeFileSync } from 'node:fs';

const [tarball, namesOut] = process.argv.slice(2);
if (tarball === undefined) throw new Error('usage: check-tarball.mjs TARBALL [NAMES_TS]');
const problems = [];
const entries = execFileSync('tar', ['-tzf', tarball], { encoding: 'utf8' })
  .split('\n')
  .filter((l) => l !== '' && !l.endsWith('/'))
  .map((l) => l.replace(/^package\//, ''));
const has = new Set(entries);
const manifest = JSON.parse(execFileSync('tar', ['-xOzf', tarball, 'package/package.json'], { encoding: 'utf8' }));

// Nothing but the declared files (npm adds package.json, and README/LICENSE where present).
const allowed = [...manifest.files.map((f) => `${f}/`), 'package.json', 'README.md', 'LICENSE'];
for (const e of entries) if (!allowed.some((a) => (a.endsWith('/') ? e.startsWith(a) : e === a))) problems.push(`ships ${e}, outside its files list`);

const targets = [];
for (const [key, value] of Object.entries(manifest.exports)) {
  for (const target of typeof value === 'string' ? [value] : Object.values(value)) targets.push([key, target.replace(/^\.\//, '')]);
}
for (const [key, target] of targets) if (!has.has(target)) problems.push(`exports["${key}"] names ${target}, not in the tarball`);
for (const s of manifest.sideEffects) if (!has.has(s.replace(/^\.\//, ''))) problems.push(`sideEffects names ${s}, not in the tarball`);
for (const [key, value] of Object.entries(manifest.exports)) {
  if (typeof value !== 'string' && value.default.endsWith('.js') && value.types === undefined) problems.push(`exports["${key}"] has no types`);
}

// The exported names of each JavaScript entry (vite's output ends in one `export { ... }`),
// printed, and written as one TypeScript file that imports them all: the consumer's tsc then
// fails on any name the package's .d.ts does not declare.
const imports = [];
for (const key of ['.', './widget']) {
  const text = execFileSync('tar', ['-xOzf', tarball, `package/${manifest.exports[key].default.replace(/^\.\//, '')}`], { encoding: 'utf8' });
  const names = [...text.matchAll(/^export \{([^}]*)\};?$/gm)]
    .flatMap((m) => m[1].split(','))
    .map((n) =>
      n
        .trim()
        .split(/\s+as\s+/)
        .at(-1),
    )
    .filter((n) => n !== undefined && n !== '')
    .sort();
  if (names.length === 0) problems.push(`${key}: no exports found in ${manifest.exports[key].default}`);
  const specifier = key === '.' ? manifest.name : `${manifest.name}/${key.slice(2)}`;
  console.log(`== ${specifier}: ${names.length} exported values`);
  console.log(`  ${names.join(', ')}`);
  imports.push(`import { ${names.map((n) => `${n} as ${key === '.' ? 'runtime' : 'widget'}_${n}`).join(', ')} } from '${specifier}';`);
  imports.push(`export const ${key === '.' ? 'runtime' : 'widget'}Exports = [${names.map((n) => `${key === '.' ? 'runtime' : 'widget'}_${n}`).join(', ')}];`);
}
if (namesOut !== undefined)
  writeFileSync(namesOut, `// Written by scripts/package/check-tarball.mjs: every value the package's JavaScript exports, which its types must declare.\n${imports.join('\n')}\n`);
if (problems.length > 0) {
  for (const p of problems) console.error(`check-tarball: ${p}`);
  process.exit(1);
}
console.log(`check-tarball: ${entries.length} files, all declared; ${targets.length} export targets present`);
