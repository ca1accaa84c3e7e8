// scene.json parsing (the format `msenv web` writes), the float32 fallback,
// the built viewer being in step with its sources, and the fixtures' loud
// failure without MSENV_BIN.

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync, spawnSync } from 'node:child_process';
import { existsSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { HalfFloatType } from 'three';
import { createVolumeTexture, parseKtx2, floatToHalf, halfToFloat, parseRadianceHdr } from '../lib/index.js';
import { parseWebScene } from '../lib/index.js';
import { REPO, WEB, msenv, tempDir } from './helpers.mjs';

const good = () => ({
  msenv_web: 1,
  camera: { kind: 'perspective', position: [0, 0.5, 3], target: [0, 0, 0], up: [0, 1, 0], fov_y_deg: 40, width: 640, height: 480 },
  environment: { cube: 'a.cube.ktx2', volume: 'a.volume.ktx2', rotation_deg: 30, exposure: 0.7 },
  objects: [{ mesh: 'm.glb', material: { kd: [0.1, 0.2, 0.3], ks: 0.9, shininess_map: { file: 's.png', min: 1, max: 1024 } } }],
});

test('scene.json: a complete scene parses, with defaults filled in', () => {
  const s = parseWebScene(good());
  assert.equal(s.camera.fovYDeg, 40);
  assert.equal(s.environment.layout, 'volume');
  assert.equal(s.environment.rotationDeg, 30);
  assert.deepEqual(s.objects[0].material.ks, [0.9, 0.9, 0.9]);
  assert.equal(s.objects[0].material.shininess, 200);
  assert.deepEqual(s.objects[0].material.shininessMap, { file: 's.png', min: 1, max: 1024 });
  const o = good();
  o.camera = { kind: 'orthographic', position: [0, 0, 5], view_height: 2.5, width: 32, height: 16 };
  o.environment = { cube: 'c.ktx2' };
  o.objects = [{ mesh: 'x.glb' }];
  const p = parseWebScene(o);
  assert.equal(p.camera.viewHeight, 2.5);
  assert.deepEqual(p.camera.target, [0, 0, 0]);
  assert.equal(p.environment.layout, 'cube');
  assert.equal(p.environment.exposure, 1);
  assert.deepEqual(p.objects[0].material.kd, [0.05, 0.05, 0.05]);
});

test('scene.json: errors name the key', () => {
  const bad = (edit, re) => {
    const o = good();
    edit(o);
    assert.throws(() => parseWebScene(o), re);
  };
  bad((o) => (o.msenv_web = 2), /msenv_web must be 1/);
  bad((o) => (o.camera.fov_y_deg = 'wide'), /camera\.fov_y_deg must be a finite number/);
  bad((o) => (o.camera.position = [0, 1]), /camera\.position must be an array of 3/);
  bad((o) => (o.camera.width = 0), /camera\.width and camera\.height/);
  bad((o) => (o.camera.kind = 'fisheye'), /camera\.kind/);
  bad((o) => (o.camera.zoom = 2), /unknown key camera\.zoom/);
  bad((o) => (o.environment = { exposure: 1 }), /needs a "cube" or a "volume"/);
  bad((o) => (o.environment.layout = 'sphere'), /environment\.layout/);
  bad((o) => ((o.environment.layout = 'cube'), delete o.environment.cube), /no cube map is given/);
  bad((o) => (o.environment.exposure = -1), /exposure must be positive/);
  bad((o) => (o.objects = {}), /objects must be an array/);
  bad((o) => delete o.objects[0].mesh, /objects\[0\]\.mesh must be a non-empty string/);
  bad((o) => (o.objects[0].material.shininess_map.min = 0), /objects\[0\]\.material\.shininess_map needs 0 < min/);
  bad((o) => (o.objects[0].material.roughness = 0.3), /unknown key objects\[0\]\.material\.roughness/);
  bad((o) => (o.objects[0].material.kd = [1, 2, NaN]), /objects\[0\]\.material\.kd/);
});

test('float32 maps fall back to half floats where float textures cannot be filtered', () => {
  const dir = tempDir('f32');
  const path = join(dir, 'v.ktx2');
  msenv(['bake', '--layout', 'volume', '--size', '8', '--format', 'rgba32f', '--quality', 'draft', '-o', path]);
  const f = parseKtx2(readFileSync(path));
  const t = createVolumeTexture(f, { floatLinear: false });
  assert.equal(t.type, HalfFloatType);
  const src = new Float32Array(f.levels[0].data.buffer, f.levels[0].data.byteOffset, f.levels[0].data.byteLength / 4);
  for (let i = 0; i < src.length; i += 97) assert.equal(t.image.data[i], floatToHalf(src[i]));
  for (const x of [0, 1, 0.1, 65504, 1e-6, 3.14159, 2 ** -24, 1e9]) {
    const h = halfToFloat(floatToHalf(x));
    assert.ok(x > 65504 ? h === Infinity : Math.abs(h - x) <= Math.max(2 ** -25, Math.abs(x) * 2 ** -11), `${x} → ${h}`);
  }
});

test('web/dist/viewer is what the sources build to (npm run check-dist)', { timeout: 60_000 }, () => {
  execFileSync(process.execPath, [join(WEB, 'tools/build.mjs'), '--check'], { stdio: 'pipe' });
});

test('a stale or incomplete dist/viewer fails check-dist, naming the file', { timeout: 60_000 }, () => {
  const stale = tempDir('stale');
  for (const f of ['index.html', 'viewer.js']) writeFileSync(join(stale, f), readFileSync(join(WEB, 'dist/viewer', f)));
  const js = readFileSync(join(stale, 'viewer.js'));
  js[100] ^= 1;
  writeFileSync(join(stale, 'viewer.js'), js);
  const r = spawnSync(process.execPath, [join(WEB, 'tools/build.mjs'), '--check', '--dist', stale], { encoding: 'utf8' });
  assert.notEqual(r.status, 0);
  assert.match(r.stderr, /viewer\.js differs from a fresh build/);
  rmSync(join(stale, 'index.html'));
  const r2 = spawnSync(process.execPath, [join(WEB, 'tools/build.mjs'), '--check', '--dist', stale], { encoding: 'utf8' });
  assert.match(r2.stderr, /index\.html is missing/);
});

test('the fixtures fail loudly without MSENV_BIN', { timeout: 30_000 }, () => {
  const env = { ...process.env };
  delete env.MSENV_BIN;
  const r = spawnSync(process.execPath, ['--input-type=module', '-e', `import { bakeFixtures } from ${JSON.stringify(join(WEB, 'test/helpers.mjs'))}; bakeFixtures('/tmp');`], { env, encoding: 'utf8' });
  assert.notEqual(r.status, 0);
  assert.match(r.stderr, /MSENV_BIN is not set/);
  const r2 = spawnSync(process.execPath, ['--input-type=module', '-e', `import { bakeFixtures } from ${JSON.stringify(join(WEB, 'test/helpers.mjs'))}; bakeFixtures('/tmp');`], { env: { ...env, MSENV_BIN: '/nonexistent/msenv' }, encoding: 'utf8' });
  assert.notEqual(r2.status, 0);
  assert.match(r2.stderr, /does not exist/);
});

test('the panorama background decodes as msenv reads it (mean radiance = msenv info)', { timeout: 60_000 }, () => {
  const pano = join(REPO, 'assets/sunset.hdr');
  const b = readFileSync(pano);
  const t = parseRadianceHdr(b);
  const { width: W, height: H, data } = t.image;
  assert.equal(W, 1024);
  assert.equal(H, 512);
  // Solid-angle weighted mean, as `msenv info` prints it.
  const sum = [0, 0, 0];
  for (let y = 0; y < H; y++) {
    const w = ((2 * Math.PI) / W) * (Math.cos((Math.PI * y) / H) - Math.cos((Math.PI * (y + 1)) / H));
    for (let x = 0; x < W; x++) for (let c = 0; c < 3; c++) sum[c] += w * data[4 * (y * W + x) + c];
  }
  const mean = sum.map((s) => s / (4 * Math.PI));
  const m = /mean radiance[^\n]*?([0-9.]+) ([0-9.]+) ([0-9.]+)/.exec(msenv(['info', pano]));
  assert.ok(m, 'msenv info prints the mean radiance');
  for (let c = 0; c < 3; c++) assert.ok(Math.abs(mean[c] - Number(m[c + 1])) < 6e-5, `channel ${c}: ${mean[c]} vs msenv ${m[c + 1]}`);
  // Broken files are errors that say what is wrong, never a hang or a partial image.
  for (const n of [0, 10, 40, 80, 5000, 100_000, b.length - 1]) assert.throws(() => parseRadianceHdr(b.subarray(0, n)), /Radiance HDR: (header is cut short|not a Radiance|truncated at scanline|only the standard)/, `cut at ${n}`);
  assert.throws(() => parseRadianceHdr(new TextEncoder().encode('not an image\n')), /not a Radiance file/);
  const shared = join(process.env.MSENV_SHARED_DATA ?? join(REPO, '../shared/data'), 'bad');
  if (existsSync(shared)) {
    assert.throws(() => parseRadianceHdr(readFileSync(join(shared, 'truncated.hdr'))), /truncated at scanline/);
    assert.throws(() => parseRadianceHdr(readFileSync(join(shared, 'huge_dims.hdr'))), /too large/);
    assert.throws(() => parseRadianceHdr(readFileSync(join(shared, 'not_an_image.hdr'))), /not a Radiance file/);
  }
});
