#!/usr/bin/env node
// Builds the package and the viewer.
//   node tools/build.mjs            lib/ (tsc: JS + .d.ts), dist/viewer/, build/example/
//   node tools/build.mjs --lib      type-check all sources, lib/ only (what the unit tests import)
//   node tools/build.mjs --check    rebuilds the viewer into a temporary folder and
//                                   fails if dist/viewer differs from it by a byte
//                                   (--dist DIR checks another folder)
// The viewer bundle is deterministic: esbuild with fixed options, no source
// maps, no absolute paths, no timestamps; the same sources and lockfile give
// the same bytes (checked by --check, which CI runs).

import { build } from 'esbuild';
import { execFileSync } from 'node:child_process';
import { createHash } from 'node:crypto';
import { copyFileSync, mkdirSync, mkdtempSync, readdirSync, readFileSync, rmSync, statSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join, relative } from 'node:path';
import { fileURLToPath } from 'node:url';
import { gzipSync } from 'node:zlib';

const root = join(dirname(fileURLToPath(import.meta.url)), '..');
const args = new Set(process.argv.slice(2));

function tsc() {
  const bin = join(root, 'node_modules/typescript/bin/tsc');
  // Type-check everything (esbuild does not), then emit lib/ with .d.ts.
  execFileSync(process.execPath, [bin, '-p', join(root, 'tsconfig.check.json')], { stdio: 'inherit' });
  execFileSync(process.execPath, [bin, '-p', join(root, 'tsconfig.json')], { stdio: 'inherit' });
}

const common = {
  bundle: true,
  format: 'esm',
  target: 'es2022',
  platform: 'browser',
  minify: true,
  sourcemap: false,
  legalComments: 'eof', // keeps three.js's MIT licence notice in the bundle
  charset: 'utf8',
  logLevel: 'warning',
  absWorkingDir: root,
};

async function buildViewer(outDir) {
  mkdirSync(outDir, { recursive: true });
  await build({ ...common, entryPoints: [join(root, 'viewer/main.ts')], outfile: join(outDir, 'viewer.js') });
  copyFileSync(join(root, 'viewer/index.html'), join(outDir, 'index.html'));
}

async function buildExample(outDir) {
  mkdirSync(outDir, { recursive: true });
  await build({ ...common, entryPoints: [join(root, 'examples/minimal.ts')], outfile: join(outDir, 'minimal.js') });
  copyFileSync(join(root, 'examples/minimal.html'), join(outDir, 'index.html'));
}

function files(dir) {
  return readdirSync(dir)
    .filter((f) => statSync(join(dir, f)).isFile())
    .sort();
}

function sha(p) {
  return createHash('sha256').update(readFileSync(p)).digest('hex');
}

if (args.has('--check')) {
  const tmp = mkdtempSync(join(tmpdir(), 'msenv-dist-'));
  try {
    await buildViewer(tmp);
    const at = process.argv.indexOf('--dist');
    const dist = at > 0 ? process.argv[at + 1] : join(root, 'dist/viewer');
    const want = files(tmp);
    let have = [];
    try {
      have = files(dist);
    } catch {
      /* missing */
    }
    const problems = [];
    for (const f of new Set([...want, ...have])) {
      if (!want.includes(f)) problems.push(`dist/viewer/${f} is not built from the sources (remove it)`);
      else if (!have.includes(f)) problems.push(`dist/viewer/${f} is missing`);
      else if (sha(join(tmp, f)) !== sha(join(dist, f))) problems.push(`dist/viewer/${f} differs from a fresh build`);
    }
    if (problems.length) {
      console.error(`${problems.join('\n')}\ndist/ is stale: run \`npm run build\` in web/ and commit web/dist/.`);
      process.exit(1);
    }
    console.log(`dist/viewer is up to date (${want.map((f) => `${f} ${sha(join(dist, f)).slice(0, 12)}`).join(', ')})`);
  } finally {
    rmSync(tmp, { recursive: true, force: true });
  }
} else {
  tsc();
  if (!args.has('--lib')) {
    await buildViewer(join(root, 'dist/viewer'));
    await buildExample(join(root, 'build/example'));
    const js = readFileSync(join(root, 'dist/viewer/viewer.js'));
    const kb = (n) => `${(n / 1024).toFixed(1)} KiB`;
    const report = `viewer.js: ${kb(js.length)}, gzip -9 ${kb(gzipSync(js, { level: 9 }).length)}`;
    console.log(`${relative(process.cwd(), join(root, 'dist/viewer'))}: ${report}`);
    writeFileSync(join(root, 'build/size.txt'), `${report}\n`);
  }
}
