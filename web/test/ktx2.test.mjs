// Unit tests of the KTX2 reader: every file msenv writes (4 formats × 2
// layouts, baked here with $MSENV_BIN), the foreign files of the shared test
// data, and truncated / corrupted files, which must be rejected with a clear
// Ktx2Error (never a hang, never a bare RangeError).

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { existsSync, readFileSync, readdirSync } from 'node:fs';
import { join } from 'node:path';
import { CubeTexture, Data3DTexture, FloatType, HalfFloatType, UnsignedInt101111Type, UnsignedInt5999Type } from 'three';
import { Ktx2Error, decodeLevel, parseKtx2, parseMsenvMap, createCubeTexture } from '../lib/index.js';
import { REPO, bakeFixtures, msenv, tempDir, FORMATS } from './helpers.mjs';

const T = { timeout: 60_000 };
const dir = tempDir('ktx2');
const fixtures = bakeFixtures(dir);

test('msenv writes 8 fixtures (4 formats × 2 layouts)', T, () => {
  assert.equal(fixtures.length, 8);
  for (const f of FORMATS) for (const l of ['cube', 'volume']) assert.ok(fixtures.some((x) => x.format === f && x.layout === l), `${l} ${f}`);
});

const VK = { rgba16f: 97, rgba32f: 109, b10g11r11: 122, rgb9e5: 123 };
const TYPE = { rgba16f: HalfFloatType, rgba32f: FloatType, b10g11r11: UnsignedInt101111Type, rgb9e5: UnsignedInt5999Type };

for (const fx of fixtures) {
  test(`parses msenv's ${fx.layout} ${fx.format}`, T, () => {
    const bytes = readFileSync(fx.path);
    const map = parseMsenvMap(bytes);
    const f = map.file;
    assert.equal(map.layout, fx.layout);
    assert.equal(f.vkFormat, VK[fx.format]);
    assert.equal(f.format, fx.format);
    assert.equal(map.meta.format, fx.format);
    assert.match(f.text.KTXwriter, /^msenv/);
    if (fx.layout === 'cube') {
      assert.ok(map.texture instanceof CubeTexture);
      assert.equal(f.faces, 6);
      assert.equal(f.width, 16);
      assert.equal(f.levels.length, 5);
      assert.equal(map.meta.shininess.levels, 5);
      assert.equal(map.texture.image.length, 6);
      assert.equal(map.texture.mipmaps.length, 4);
      assert.equal(map.texture.mipmaps[3].image[5].image.width, 1);
      const sh = map.meta.shininess;
      sh.levelShininess.forEach((s, k) => assert.ok(Math.abs(s - sh.sMax / sh.ratio ** k) <= 1e-9 * s, `level ${k}`));
    } else {
      assert.ok(map.texture instanceof Data3DTexture);
      assert.equal(f.depth, 16);
      assert.equal(f.levels.length, 1);
      assert.ok(['log', 'sqrt'].includes(map.meta.shininess.radius));
      assert.ok(map.meta.shininess.rhoMin > 0 && map.meta.shininess.rhoMin < 1);
    }
    assert.equal(map.texture.type, TYPE[fx.format]);
    // Decoded texels: finite, non-negative, not all zero.
    const rgb = decodeLevel(f, 0);
    assert.ok(rgb.every((v) => Number.isFinite(v) && v >= 0), 'finite, non-negative texels');
    assert.ok(rgb.some((v) => v > 0));
  });
}

test('the four formats decode to the same radiance (within their precision)', T, () => {
  for (const layout of ['cube', 'volume']) {
    const ref = decodeLevel(parseKtx2(readFileSync(join(dir, `${layout}-rgba32f.ktx2`))), 0);
    for (const [format, tol] of [['rgba16f', 1e-3], ['rgb9e5', 1 / 256], ['b10g11r11', 1 / 32]]) {
      const got = decodeLevel(parseKtx2(readFileSync(join(dir, `${layout}-${format}.ktx2`))), 0);
      let maxRel = 0;
      // rgb9e5 shares one exponent: its error is relative to the texel's largest channel.
      for (let i = 0; i < ref.length; i += 3) {
        const m = Math.max(ref[i], ref[i + 1], ref[i + 2], 1e-4);
        for (let c = 0; c < 3; c++) maxRel = Math.max(maxRel, Math.abs(got[i + c] - ref[i + c]) / (format === 'rgb9e5' ? m : Math.max(ref[i + c], 1e-4)));
      }
      assert.ok(maxRel <= tol, `${layout} ${format}: max relative difference ${maxRel} > ${tol}`);
    }
  }
});

test('decoded texels match msenv probe at texel centres of the cube level 0', T, () => {
  // +Z face (index 4) centre texel of a 16² face: direction (0, 0, 1) lies on
  // the corner of 4 texels; instead probe a texel centre: face +X, texel (i, j)
  // has direction (1, −(2(j+½)/F − 1), −(2(i+½)/F − 1)) in Vulkan's table.
  const path = join(dir, 'cube-rgba32f.ktx2');
  const f = parseKtx2(readFileSync(path));
  const rgb = decodeLevel(f, 0);
  const F = f.width;
  const [i, j] = [3, 10];
  const sc = (2 * (i + 0.5)) / F - 1;
  const tc = (2 * (j + 0.5)) / F - 1;
  const d = [1, -tc, -sc];
  const s0 = f.meta.shininess.sMax;
  const out = msenv(['probe', path, '--dir', d.join(','), '--shininess', String(s0)]);
  const nums = out.trim().split(/\s*[,\s]\s*/).map(Number).filter((x) => Number.isFinite(x));
  const probed = nums.slice(-3);
  const at = 3 * (0 * F * F + j * F + i);
  for (let c = 0; c < 3; c++) assert.ok(Math.abs(probed[c] - rgb[at + c]) <= 1e-5 * Math.max(1, rgb[at + c]), `channel ${c}: probe ${probed[c]} vs file ${rgb[at + c]} (${out.trim()})`);
});

// The team's shared test data beside the repository (../shared/data), or $MSENV_SHARED_DATA.
const shared = join(process.env.MSENV_SHARED_DATA ?? join(REPO, '../shared/data'), 'ktx2');
const foreign = existsSync(shared) ? readdirSync(shared).filter((f) => f.endsWith('.ktx2')) : [];
test('the foreign KTX2 files (libktx, glTF-IBL-Sampler) parse', { ...T, skip: foreign.length ? false : `${shared} is not here` }, () => {
  assert.equal(foreign.length, 2);
  for (const name of foreign) {
    const f = parseKtx2(readFileSync(join(shared, name)));
    assert.equal(f.faces, 6, name);
    assert.equal(f.format, 'rgba16f', name);
    assert.equal(f.meta, null, `${name} has no msenv metadata`);
    assert.ok(f.levels.length >= 7, name);
    const tex = createCubeTexture(f);
    assert.equal(tex.mipmaps.length, f.levels.length - 1);
    const rgb = decodeLevel(f, f.levels.length - 1);
    assert.ok(rgb.every(Number.isFinite), name);
    // Not an msenv map: the loader says so.
    assert.throws(() => parseMsenvMap(readFileSync(join(shared, name))), /no "msenv" metadata/);
  }
});

function rejects(bytes, pattern, what) {
  let err;
  try {
    parseMsenvMap(bytes);
  } catch (e) {
    err = e;
  }
  assert.ok(err, `${what}: accepted`);
  assert.ok(err instanceof Ktx2Error, `${what}: ${err && err.name}: ${err && err.message}`);
  if (pattern) assert.match(err.message, pattern, what);
}

test('every truncation of a small cube and volume file is rejected with a Ktx2Error', T, () => {
  for (const name of ['cube-rgba16f.ktx2', 'volume-rgb9e5.ktx2']) {
    const bytes = readFileSync(join(dir, name));
    const t0 = Date.now();
    for (let n = 0; n < bytes.length; n++) rejects(bytes.subarray(0, n), null, `${name} cut to ${n} bytes`);
    assert.ok(Date.now() - t0 < 30_000);
  }
});

test('truncation messages name the problem', T, () => {
  const b = readFileSync(join(dir, 'cube-rgba16f.ktx2'));
  rejects(b.subarray(0, 5), /not a KTX2 file/, 'identifier');
  rejects(b.subarray(0, 50), /truncated header/, 'header');
  rejects(b.subarray(0, 100), /truncated level index/, 'index');
  rejects(b.subarray(0, b.length - 1), /level \d+ .* lies outside the file/, 'last byte');
});

function corrupt(name, edit) {
  const b = Buffer.from(readFileSync(join(dir, name)));
  const dv = new DataView(b.buffer, b.byteOffset, b.byteLength);
  edit(dv, b);
  return b;
}

test('corrupted headers are rejected with clear errors', T, () => {
  const cube = 'cube-rgba16f.ktx2';
  const cases = [
    [(dv) => dv.setUint32(12, 37, true), /vkFormat 37 is not supported/],
    [(dv) => dv.setUint32(16, 1, true), /typeSize 1/],
    [(dv) => dv.setUint32(20, 0, true), /pixelWidth is 0/],
    [(dv) => dv.setUint32(24, 8, true), /must be square/],
    [(dv) => dv.setUint32(32, 3, true), /layerCount/],
    [(dv) => dv.setUint32(36, 2, true), /faceCount is 2/],
    [(dv) => dv.setUint32(40, 40, true), /levelCount 40 exceeds/],
    [(dv) => dv.setUint32(44, 2, true), /supercompression scheme 2/],
    [(dv) => dv.setUint32(48, 0xfffffff0, true), /data format descriptor .* lies outside/],
    [(dv) => dv.setUint32(52, 4, true), /data format descriptor is 4 bytes/],
    [(dv) => dv.setUint32(dv.getUint32(48, true), 999, true), /dfdTotalSize 999/],
    [(dv) => dv.setUint16(dv.getUint32(48, true) + 10, 30, true), /descriptorBlockSize 30/],
    [(dv) => dv.setUint32(56, 0xffffff00, true), /key\/value data .* lies outside/],
    [(dv) => dv.setUint32(dv.getUint32(56, true), 0x7fffffff, true), /key\/value entry .* runs past/],
    [(dv) => dv.setUint32(64 + 8, 16, true), /supercompression global data/],
    [(dv) => dv.setUint32(80, 2 ** 31, true), /level 0 .* lies outside the file/],
    [(dv) => (dv.setUint32(80 + 8, 12, true), dv.setUint32(80 + 16, 12, true)), /level 0: 12 bytes, but \d+ expected/],
    [(dv) => dv.setUint32(80 + 16, 12, true), /uncompressedByteLength/],
    [(dv) => dv.setUint32(80, dv.getUint32(80, true) + 2, true), /(not a multiple|lies outside)/],
    [(dv) => dv.setUint32(80, 8, true), /overlaps the header/],
  ];
  for (const [i, [edit, pattern]] of cases.entries()) rejects(corrupt(cube, edit), pattern, `case ${i} ${pattern}`);
});

test('corrupted msenv metadata is rejected with clear errors', T, () => {
  const name = 'cube-rgba16f.ktx2';
  const b = readFileSync(join(dir, name));
  const at = b.indexOf(Buffer.from('msenv\0{'));
  assert.ok(at > 0);
  const j = at + 6;
  const withJson = (fn) => {
    const c = Buffer.from(b);
    fn(c);
    return c;
  };
  rejects(withJson((c) => (c[j] = 0x5b)), /not a JSON object|not valid JSON/, 'JSON');
  rejects(withJson((c) => c.write('x', j + 1)), /not valid JSON/, 'broken JSON');
  const layoutAt = b.indexOf(Buffer.from('"layout":"cube"'));
  rejects(withJson((c) => c.write('"layout":"tube"', layoutAt)), /layout is "tube"/, 'layout');
  const ratioAt = b.indexOf(Buffer.from('"ratio":'));
  rejects(withJson((c) => c.write('"rxtio":', ratioAt)), /shininess.ratio is missing/, 'ratio');
  // A volume file claiming to be a cube.
  const v = readFileSync(join(dir, 'volume-rgba16f.ktx2'));
  const vl = v.indexOf(Buffer.from('"layout":"volume"'));
  const vc = Buffer.from(v);
  vc.write('"layout":"cube"  ', vl);
  rejects(vc, /(says "cube"|shininess\.)/, 'volume as cube');
});

test('random byte corruption never escapes as anything but a Ktx2Error or a valid parse', T, () => {
  const b = readFileSync(join(dir, 'volume-b10g11r11.ktx2'));
  let seed = 12345;
  const rnd = () => ((seed = (seed * 1103515245 + 12345) >>> 0) / 2 ** 32);
  const headerish = 80 + 24 + 200;
  for (let k = 0; k < 3000; k++) {
    const c = Buffer.from(b);
    const at = Math.floor(rnd() * headerish);
    c[at] = Math.floor(rnd() * 256);
    try {
      parseMsenvMap(c);
    } catch (e) {
      assert.ok(e instanceof Ktx2Error, `byte ${at}: ${e.name}: ${e.message}`);
    }
  }
});

test('non-buffers are rejected', T, () => {
  assert.throws(() => parseKtx2('hello'), Ktx2Error);
  assert.throws(() => parseKtx2(new ArrayBuffer(0)), /not a KTX2 file/);
});

test('a file at any offset of a larger buffer parses, its texels viewable as typed arrays', T, () => {
  const b = readFileSync(join(dir, 'cube-rgba32f.ktx2'));
  const ref = decodeLevel(parseKtx2(b), 1);
  for (const shift of [1, 2, 3, 4, 8]) {
    const big = new Uint8Array(b.length + 16);
    big.set(b, shift);
    const map = parseMsenvMap(big.subarray(shift, shift + b.length));
    assert.equal(map.file.levels[1].data.byteOffset % 4, 0);
    assert.deepEqual(decodeLevel(map.file, 1), ref);
    assert.ok(map.texture.mipmaps[0].image[0].image.data instanceof Float32Array);
  }
});
