// The GLSL formulas (src/formulas.ts, the only copy) against the README's WGSL
// evaluated in JS, and against what msenv wrote into real files (the level
// schedule) and what `msenv info` prints.

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { MSENV_FORMULAS_GLSL, cubeUniformValues, volumeUniformValues, parseMsenvMap, shininessFromGrey, decodeLevel } from '../lib/index.js';
import { REPO, msenv, tempDir } from './helpers.mjs';

const T = { timeout: 60_000 };

/**
 * Turns the GLSL text into JS functions of (uniforms): the functions are
 * plain float arithmetic, so a few textual substitutions suffice, and the
 * very text the shader compiles is what gets evaluated.
 */
function glslToJs(src) {
  let js = src
    .replace(/^\s*uniform float (\w+);/gm, '')
    .replace(/float (\w+)\(float (\w+)\)/g, 'function $1($2)')
    .replace(/\bfloat (\w+) =/g, 'let $1 =')
    .replace(/\b(\d+\.\d*)\b/g, '$1')
    .replace(/\b(log|pow|sqrt|floor)\(/g, 'Math.$1(')
    .replace(/\bclamp\(/g, '__clamp(');
  // f32 rounding is not modelled; the tolerance below covers it.
  const names = [...src.matchAll(/uniform float (\w+);/g)].map((m) => m[1]);
  // eslint-disable-next-line no-new-func
  const make = new Function('u', `const __clamp = (x, a, b) => Math.min(Math.max(x, a), b);
    const { ${names.join(', ')} } = u;
    ${js}
    return { msenv_cube_lod, msenv_rho };`);
  return make;
}

// The README's WGSL, written out again in JS independently of the GLSL.
function readmeCubeLod(s, sMax, ratio, levels) {
  const x = Math.log(sMax / s) / Math.log(ratio);
  if (x <= 0) return 0;
  if (x >= levels - 1) return levels - 1;
  const k = Math.floor(x);
  const sk = sMax / ratio ** k;
  return k + Math.min(Math.max((Math.sqrt(sk / s) - 1) / (Math.sqrt(ratio) - 1), 0), 1);
}
function readmeRho(s, sMax, rhoMin, g) {
  const sc = Math.min(Math.max(s, 1), sMax);
  const gg = g === 'log' ? Math.log(sc) / Math.log(sMax) : (Math.sqrt(sc) - 1) / (Math.sqrt(sMax) - 1);
  return rhoMin + (1 - rhoMin) * gg;
}

const make = glslToJs(MSENV_FORMULAS_GLSL);
const dir = tempDir('formulas');
const files = {
  cube: join(dir, 'c.ktx2'),
  volume: join(dir, 'v.ktx2'),
  volumeSqrt: join(dir, 'vs.ktx2'),
};
msenv(['bake', '--layout', 'cube', '--size', '32', '--levels', '6', '--quality', 'draft', '-o', files.cube]);
msenv(['bake', '--layout', 'volume', '--size', '16', '--quality', 'draft', '-o', files.volume]);
msenv(['bake', '--layout', 'volume', '--size', '16', '--quality', 'draft', '--radius', 'sqrt', '--rho-min', '0.2', '-o', files.volumeSqrt]);
const files32 = { cube: join(dir, 'c32.ktx2'), volume: join(dir, 'v32.ktx2') };
msenv(['bake', '--layout', 'cube', '--size', '16', '--levels', '5', '--format', 'rgba32f', '--quality', 'draft', '-o', files32.cube]);
msenv(['bake', '--layout', 'volume', '--size', '16', '--format', 'rgba32f', '--quality', 'draft', '-o', files32.volume]);

/** `msenv probe` at each [d, s]: the Rust CPU sampler's value. */
function probe(path, rows) {
  const q = join(dir, 'q.csv');
  writeFileSync(q, rows.map((r) => r.join(',')).join('\n') + '\n');
  const out = msenv(['probe', path, '--queries', q]);
  return out.trim().split('\n').filter((l) => /^[-0-9]/.test(l)).map((l) => l.split(',').map(Number).slice(4, 7));
}

const logSweep = (lo, hi, n) => Array.from({ length: n }, (_, i) => lo * (hi / lo) ** (i / (n - 1)));

test('GLSL msenv_cube_lod = README formula, and hits every level msenv wrote', T, () => {
  const map = parseMsenvMap(readFileSync(files.cube));
  const sh = map.meta.shininess;
  const f = make(cubeUniformValues(sh));
  for (const s of logSweep(0.01, 4 * sh.sMax, 2001)) {
    const want = readmeCubeLod(s, sh.sMax, sh.ratio, sh.levels);
    assert.ok(Math.abs(f.msenv_cube_lod(s) - want) < 1e-9, `s=${s}`);
  }
  sh.levelShininess.forEach((s, k) => assert.ok(Math.abs(f.msenv_cube_lod(s) - k) < 1e-6, `level ${k}: lod(${s}) = ${f.msenv_cube_lod(s)}`));
  // Blend linear in the lobe width 1/sqrt(s) between two levels.
  const [a, b] = [sh.levelShininess[1], sh.levelShininess[2]];
  const sMid = 1 / ((1 / Math.sqrt(a) + 1 / Math.sqrt(b)) / 2) ** 2;
  assert.ok(Math.abs(f.msenv_cube_lod(sMid) - 1.5) < 1e-9);
  // Other parameter sets.
  for (const [sMax, ratio, levels] of [[8192, 4, 9], [2048, 2, 12], [100, 10, 3]]) {
    const g = make({ msenvSMax: sMax, msenvRatio: ratio, msenvLevels: levels });
    for (const s of logSweep(0.1, 2 * sMax, 301)) assert.ok(Math.abs(g.msenv_cube_lod(s) - readmeCubeLod(s, sMax, ratio, levels)) < 1e-9);
  }
});

test('GLSL msenv_rho = README formula for log and sqrt radii from real files', T, () => {
  for (const [path, kind] of [[files.volume, 'log'], [files.volumeSqrt, 'sqrt']]) {
    const sh = parseMsenvMap(readFileSync(path)).meta.shininess;
    assert.equal(sh.radius, kind);
    const f = make(volumeUniformValues(sh));
    for (const s of logSweep(0.01, 4 * sh.sMax, 2001)) assert.ok(Math.abs(f.msenv_rho(s) - readmeRho(s, sh.sMax, sh.rhoMin, kind)) < 1e-12, `s=${s}`);
    assert.ok(Math.abs(f.msenv_rho(1) - sh.rhoMin) < 1e-12);
    assert.ok(Math.abs(f.msenv_rho(sh.sMax) - 1) < 1e-12);
  }
  const sq = parseMsenvMap(readFileSync(files.volumeSqrt)).meta.shininess;
  assert.ok(Math.abs(sq.rhoMin - 0.2) < 1e-12, 'the --rho-min given to msenv is in the metadata');
});

test('metadata values agree with `msenv info`', T, () => {
  const info = msenv(['info', files.cube]);
  const sh = parseMsenvMap(readFileSync(files.cube)).meta.shininess;
  assert.match(info, new RegExp(String(sh.levels)));
  assert.ok(info.includes(String(sh.sMax)) || info.includes(sh.sMax.toFixed(0)), `s_max ${sh.sMax} not in:\n${info}`);
});

test('shininess map g → s = min·(max/min)^g', () => {
  assert.equal(shininessFromGrey(0, 1, 1024), 1);
  assert.ok(Math.abs(shininessFromGrey(1, 1, 1024) - 1024) < 1e-9);
  assert.ok(Math.abs(shininessFromGrey(0.5, 1, 1024) - 32) < 1e-9);
  assert.equal(shininessFromGrey(-3, 2, 8), 2);
});

test('the material GLSL uses the formula module, not a copy', () => {
  const src = readFileSync(join(REPO, 'web/src/material.ts'), 'utf8');
  assert.ok(src.includes('MSENV_FORMULAS_GLSL'));
  assert.ok(!/float\s+msenv_cube_lod|float\s+msenv_rho/.test(src), 'material.ts must not define the formulas itself');
});

test('the GLSL lod, applied to the file by hand, predicts `msenv probe` (cube, direction +X)', T, () => {
  // At d = +X every level's bilinear fetch is the mean of face +X's four
  // central texels (or its one texel), so S(d, s) = mix(S_k, S_k+1, t) with
  // lod = k + t from the GLSL: compared with the Rust CPU sampler.
  const map = parseMsenvMap(readFileSync(files32.cube));
  const f = make(cubeUniformValues(map.meta.shininess));
  const centre = map.file.levels.map((l, k) => {
    const rgb = decodeLevel(map.file, k);
    const F = l.width;
    const ids = F === 1 ? [0] : [[F / 2 - 1, F / 2 - 1], [F / 2, F / 2 - 1], [F / 2 - 1, F / 2], [F / 2, F / 2]].map(([i, j]) => j * F + i);
    return [0, 1, 2].map((c) => ids.reduce((a, i) => a + rgb[3 * i + c], 0) / ids.length);
  });
  const ss = logSweep(0.01, 4 * map.meta.shininess.sMax, 41);
  const got = probe(files32.cube, ss.map((s) => [1, 0, 0, s]));
  ss.forEach((s, i) => {
    const lod = f.msenv_cube_lod(s);
    const k = Math.floor(lod);
    const t = lod - k;
    const k1 = Math.min(k + 1, centre.length - 1);
    for (let c = 0; c < 3; c++) {
      const want = (1 - t) * centre[k][c] + t * centre[k1][c];
      assert.ok(Math.abs(got[i][c] - want) <= 1e-5 * Math.max(1, want), `s=${s} lod=${lod} c=${c}: probe ${got[i][c]} vs ${want}`);
    }
  });
});

test('the GLSL radius, applied to the file by hand, predicts `msenv probe` (volume)', T, () => {
  // t = 0.5 + 0.5·ρ(s)·d, then trilinear with clamp to edge over the voxels.
  const map = parseMsenvMap(readFileSync(files32.volume));
  const f = make(volumeUniformValues(map.meta.shininess));
  const N = map.file.width;
  const vox = decodeLevel(map.file, 0);
  const at = (i, j, k, c) => vox[3 * ((Math.min(N - 1, Math.max(0, k)) * N + Math.min(N - 1, Math.max(0, j))) * N + Math.min(N - 1, Math.max(0, i))) + c];
  const sample = (t) => {
    const u = t.map((x) => x * N - 0.5);
    const i0 = u.map(Math.floor);
    const w = u.map((x, a) => x - i0[a]);
    return [0, 1, 2].map((c) => {
      let v = 0;
      for (let dz = 0; dz < 2; dz++) for (let dy = 0; dy < 2; dy++) for (let dx = 0; dx < 2; dx++) {
        const wt = (dx ? w[0] : 1 - w[0]) * (dy ? w[1] : 1 - w[1]) * (dz ? w[2] : 1 - w[2]);
        v += wt * at(i0[0] + dx, i0[1] + dy, i0[2] + dz, c);
      }
      return v;
    });
  };
  const rows = [];
  let seed = 7;
  const rnd = () => ((seed = (seed * 1103515245 + 12345) >>> 0) / 2 ** 32);
  for (let n = 0; n < 60; n++) {
    const d = [rnd() * 2 - 1, rnd() * 2 - 1, rnd() * 2 - 1];
    const l = Math.hypot(...d);
    rows.push([...d.map((x) => x / l), 0.5 * (2 * map.meta.shininess.sMax) ** rnd()]);
  }
  const got = probe(files32.volume, rows);
  rows.forEach((r, i) => {
    const rho = f.msenv_rho(r[3]);
    const want = sample([0, 1, 2].map((a) => 0.5 + 0.5 * rho * r[a]));
    for (let c = 0; c < 3; c++) assert.ok(Math.abs(got[i][c] - want[c]) <= 1e-4 * Math.max(1, want[c]), `row ${r}: probe ${got[i]} vs ${want}`);
  });
});
