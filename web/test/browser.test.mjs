// Browser tests in headless Chromium on SwiftShader: the package's textures
// and GLSL on a real WebGL2 context (cube face order and orientation, volume
// orientation, the formulas), the viewer (fixed view, orbit, zoom, layout,
// exposure, shininess texture, dropped maps and models, errors), the example
// page, and the viewer's frame time at 640×480.

import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { copyFileSync, mkdirSync, readFileSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { build } from 'esbuild';
import { serve } from '../tools/serve.mjs';
import { makeWebScene } from '../tools/make-webscene.mjs';
import { writeCubeRgba32f } from '../tools/ktx2-writer.mjs';
import { uvSphere, writeGlb } from '../tools/glb.mjs';
import { parseKtx2, decodeLevel, cubeUniformValues, volumeUniformValues, parseMsenvMap } from '../lib/index.js';
import { WEB, decodePng, encodePng, msenv, msenvBin, tempDir } from './helpers.mjs';
import { launch, meanAbsDiff, openPage, pixels, waitReady } from './browser.mjs';

const OUT = join(WEB, 'test-output');
mkdirSync(OUT, { recursive: true });
const T = { timeout: 90_000 };

// Fixtures: a scene directory, a few extra maps, the harness page.
const sceneDir = makeWebScene(tempDir('browser-scene'), { bin: msenvBin() });
const extra = tempDir('browser-extra');
msenv(['bake', '--layout', 'cube', '--size', '32', '--levels', '6', '--format', 'rgb9e5', '--quality', 'draft', '-o', join(extra, 'drop.rgb9e5.cube.ktx2')]);
msenv(['bake', '--layout', 'volume', '--size', '16', '--format', 'rgba16f', '--quality', 'draft', '-o', join(extra, 'v16.ktx2')]);
msenv(['bake', '--layout', 'cube', '--size', '16', '--levels', '5', '--format', 'b10g11r11', '--quality', 'draft', '-o', join(extra, 'c16.ktx2')]);
msenv(['bake', '--layout', 'cube', '--size', '16', '--levels', '5', '--format', 'rgba32f', '--quality', 'draft', '-o', join(extra, 'c16f.ktx2')]);
const harnessDir = tempDir('harness');
await build({ entryPoints: [join(WEB, 'test/pages/harness.ts')], bundle: true, format: 'esm', target: 'es2022', outfile: join(harnessDir, 'harness.js'), logLevel: 'warning' });
writeFileSync(join(harnessDir, 'harness.html'), '<!doctype html><meta charset="utf-8"><link rel="icon" href="data:,"><script type="module" src="harness.js"></script>');
// The example page with a map beside it.
const exampleDir = tempDir('example');
await build({ entryPoints: [join(WEB, 'examples/minimal.ts')], bundle: true, format: 'esm', target: 'es2022', outfile: join(exampleDir, 'minimal.js'), logLevel: 'warning' });
copyFileSync(join(WEB, 'examples/minimal.html'), join(exampleDir, 'index.html'));
copyFileSync(join(sceneDir, 'sunset.volume.ktx2'), join(exampleDir, 'sunset.volume.ktx2'));

const viewerSrv = await serve([join(WEB, 'dist/viewer'), sceneDir]);
const harnessSrv = await serve(harnessDir);
const exampleSrv = await serve(exampleDir);
const browser = await launch();
after(async () => {
  await browser.close();
  for (const s of [viewerSrv, harnessSrv, exampleSrv]) s.server.close();
});

const b64 = (path) => readFileSync(path).toString('base64');

async function harness() {
  const h = await openPage(browser.context, `${harnessSrv.url}harness.html`);
  await waitReady(h.page);
  return h;
}

// Vulkan cube face table: direction of texel (i, j) (column, row; row 0 first) of face f.
function faceDir(f, i, j, F) {
  const sc = (2 * (i + 0.5)) / F - 1;
  const tc = (2 * (j + 0.5)) / F - 1;
  return [
    [1, -tc, -sc],
    [-1, -tc, sc],
    [sc, 1, tc],
    [sc, -1, -tc],
    [sc, -tc, 1],
    [-sc, -tc, -1],
  ][f];
}

test('cube faces: Vulkan order and orientation, sampled with the world direction (synthetic map)', T, async () => {
  // Each texel holds (face, column, row); one level, 4² faces.
  const F = 4;
  const level = new Float32Array(6 * F * F * 4);
  for (let f = 0; f < 6; f++) for (let j = 0; j < F; j++) for (let i = 0; i < F; i++) level.set([f + 1, i + 1, j + 1, 1], 4 * (f * F * F + j * F + i));
  const bytes = Buffer.from(writeCubeRgba32f(F, [level]));
  const { page, problems } = await harness();
  const queries = [];
  const want = [];
  for (let f = 0; f < 6; f++) for (let j = 0; j < F; j++) for (let i = 0; i < F; i++) {
    queries.push([...faceDir(f, i, j, F), 0]);
    want.push([f + 1, i + 1, j + 1]);
  }
  const got = await page.evaluate(([b, q]) => window.harness.sampleCube(b, q), [bytes.toString('base64'), queries]);
  for (let k = 0; k < want.length; k++) {
    for (let c = 0; c < 3; c++) assert.ok(Math.abs(got[k][c] - want[k][c]) < 1e-4, `query ${k} dir ${queries[k]}: got ${got[k]} want ${want[k]}`);
  }
  // A single bright face: only +X lights directions with a dominant +x.
  const bright = new Float32Array(6 * F * F * 4);
  for (let t = 0; t < F * F; t++) bright.set([100, 100, 100, 1], 4 * t);
  const one = Buffer.from(writeCubeRgba32f(F, [bright]));
  const axes = [[1, 0.2, 0.1, 0], [-1, 0.2, 0.1, 0], [0.1, 1, 0.2, 0], [0.1, -1, 0.2, 0], [0.2, 0.1, 1, 0], [0.2, 0.1, -1, 0]];
  const lit = await page.evaluate(([b, q]) => window.harness.sampleCube(b, q), [one.toString('base64'), axes]);
  assert.deepEqual(lit.map((v) => Math.round(v[0])), [100, 0, 0, 0, 0, 0]);
  assert.deepEqual(problems, []);
  await page.close();
});

test("msenv's cube and volume read back on the GPU as the file holds them (all formats)", T, async () => {
  const { page, problems } = await harness();
  for (const name of ['c16.ktx2', 'c16f.ktx2', 'drop.rgb9e5.cube.ktx2']) {
    const path = join(extra, name);
    const f = parseKtx2(readFileSync(path));
    const rgb = decodeLevel(f, 0);
    const F = f.width;
    const queries = [];
    const want = [];
    for (let face = 0; face < 6; face++) for (const [i, j] of [[0, 0], [F - 1, 0], [1, F - 2], [F >> 1, (F >> 1) - 1]]) {
      queries.push([...faceDir(face, i, j, F), 0]);
      want.push(Array.from(rgb.subarray(3 * (face * F * F + j * F + i), 3 * (face * F * F + j * F + i) + 3)));
    }
    const got = await page.evaluate(([b, q]) => window.harness.sampleCube(b, q), [b64(path), queries]);
    for (let k = 0; k < want.length; k++) {
      for (let c = 0; c < 3; c++) assert.ok(Math.abs(got[k][c] - want[k][c]) <= 1e-3 * Math.max(1, want[k][c]), `${name} ${f.format} query ${k}: got ${got[k]} want ${want[k]}`);
    }
  }
  const vpath = join(extra, 'v16.ktx2');
  const v = parseKtx2(readFileSync(vpath));
  const vr = decodeLevel(v, 0);
  const N = v.width;
  const q = [];
  const w = [];
  for (const [i, j, k] of [[0, 0, 0], [N - 1, 2, 5], [3, N - 1, 9], [7, 8, N - 1], [N / 2, N / 4, 1]]) {
    q.push([(i + 0.5) / N, (j + 0.5) / N, (k + 0.5) / N]);
    const at = 3 * ((k * N + j) * N + i);
    w.push(Array.from(vr.subarray(at, at + 3)));
  }
  const got = await page.evaluate(([b, qq]) => window.harness.sampleVolume(b, qq), [b64(vpath), q]);
  for (let k = 0; k < w.length; k++) for (let c = 0; c < 3; c++) assert.ok(Math.abs(got[k][c] - w[k][c]) <= 1e-3 * Math.max(1, w[k][c]), `voxel ${k}: got ${got[k]} want ${w[k]}`);
  assert.deepEqual(problems, []);
  await page.close();
});

test('the GLSL formulas on the GPU equal the JS evaluation of the README formulas', T, async () => {
  const { page, problems } = await harness();
  const cube = parseMsenvMap(readFileSync(join(sceneDir, 'sunset.cube.ktx2'))).meta.shininess;
  const vol = parseMsenvMap(readFileSync(join(sceneDir, 'sunset.volume.ktx2'))).meta.shininess;
  const s = Array.from({ length: 200 }, (_, i) => 0.05 * (4 * cube.sMax / 0.05) ** (i / 199));
  const u = { ...cubeUniformValues(cube), msenvRhoMin: vol.rhoMin, msenvRadiusLog: vol.radius === 'log' ? 1 : 0 };
  if (vol.sMax !== cube.sMax) Object.assign(u, volumeUniformValues(vol), { msenvRatio: cube.ratio, msenvLevels: cube.levels });
  const got = await page.evaluate(([uu, ss]) => window.harness.formulas(uu, ss), [u, s]);
  for (let i = 0; i < s.length; i++) {
    const x = Math.log(u.msenvSMax / s[i]) / Math.log(u.msenvRatio);
    let lod;
    if (x <= 0) lod = 0;
    else if (x >= u.msenvLevels - 1) lod = u.msenvLevels - 1;
    else {
      const k = Math.floor(x);
      lod = k + Math.min(1, Math.max(0, (Math.sqrt(u.msenvSMax / u.msenvRatio ** k / s[i]) - 1) / (Math.sqrt(u.msenvRatio) - 1)));
    }
    const sc = Math.min(Math.max(s[i], 1), u.msenvSMax);
    const g = u.msenvRadiusLog ? Math.log(sc) / Math.log(u.msenvSMax) : (Math.sqrt(sc) - 1) / (Math.sqrt(u.msenvSMax) - 1);
    const rho = u.msenvRhoMin + (1 - u.msenvRhoMin) * g;
    assert.ok(Math.abs(got[i][0] - lod) < 2e-4, `lod(${s[i]}): GPU ${got[i][0]} JS ${lod}`);
    assert.ok(Math.abs(got[i][1] - rho) < 2e-5, `rho(${s[i]}): GPU ${got[i][1]} JS ${rho}`);
  }
  assert.deepEqual(problems, []);
  await page.close();
});

test('viewer: fixed view renders the scene camera without errors', T, async () => {
  const { page, problems } = await openPage(browser.context, `${viewerSrv.url}index.html?fixed=1`);
  await waitReady(page);
  const shot = await page.locator('canvas').screenshot();
  writeFileSync(join(OUT, 'viewer-fixed.png'), shot);
  const png = decodePng(shot);
  assert.equal(png.width, 640);
  assert.equal(png.height, 480);
  const p = await pixels(page);
  // The screenshot is the canvas as displayed: the same pixels as the read-back.
  assert.ok(meanAbsDiff(png.rgba, p.rgba) < 0.01, 'screenshot and read-back agree');
  const at = (x, y) => Array.from(p.rgba.subarray(4 * (y * p.width + x), 4 * (y * p.width + x) + 3));
  assert.notDeepEqual(at(320, 240), at(5, 5), 'an object at the centre, background in the corner');
  const info = await page.evaluate(() => window.__msenv.info());
  assert.equal(info.layout, 'volume');
  assert.equal(info.objects, 1);
  assert.deepEqual(problems, []);
  await page.close();
});

test('viewer: drag orbits, wheel zooms, layout / exposure / rotation / shininess texture change the image', T, async () => {
  const { page, problems } = await openPage(browser.context, `${viewerSrv.url}index.html`);
  await waitReady(page);
  const frame = async () => {
    await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
    return (await pixels(page)).rgba;
  };
  const a = await frame();
  const box = await page.locator('canvas').boundingBox();
  const cx = box.x + box.width / 2;
  const cy = box.y + box.height / 2;
  await page.mouse.move(cx, cy);
  await page.mouse.down();
  for (let k = 1; k <= 10; k++) await page.mouse.move(cx + 12 * k, cy + 3 * k);
  await page.mouse.up();
  const b = await frame();
  const orbit = meanAbsDiff(a, b);
  assert.ok(orbit > 2, `orbit changed the image by only ${orbit}`);
  await page.keyboard.press('r');
  const reset = meanAbsDiff(a, await frame());
  assert.ok(reset < 0.05, `R (reset view) brings back the scene camera (differs by ${reset})`);
  await page.keyboard.press('l');
  assert.equal((await page.evaluate(() => window.__msenv.info())).layout, 'cube', 'L switches the layout');
  await page.keyboard.press('l');
  assert.equal((await page.evaluate(() => window.__msenv.info())).layout, 'volume');
  await page.mouse.move(cx, cy);
  await page.mouse.down();
  for (let k = 1; k <= 10; k++) await page.mouse.move(cx + 12 * k, cy + 3 * k);
  await page.mouse.up();
  await page.mouse.move(cx, cy);
  await page.mouse.wheel(0, -400);
  await page.waitForTimeout(300);
  const c = await frame();
  assert.ok(meanAbsDiff(b, c) > 2, 'zoom changed the image');
  await page.selectOption('#layout', 'cube');
  const d = await frame();
  assert.equal((await page.evaluate(() => window.__msenv.info())).layout, 'cube');
  const layoutDiff = meanAbsDiff(c, d);
  assert.ok(layoutDiff > 0 && layoutDiff < 8, `switching layout changed the image by ${layoutDiff} (expected small, non-zero)`);
  const setRange = (id, v) => page.evaluate(([i, x]) => {
    const el = document.getElementById(i);
    el.value = String(x);
    el.dispatchEvent(new Event('input'));
  }, [id, v]);
  await setRange('exposure', 1);
  const e = await frame();
  const mean = (x) => x.reduce((s, v, i) => (i % 4 === 3 ? s : s + v), 0) / (x.length * 0.75);
  assert.ok(mean(e) > mean(d) + 5, 'one stop more exposure brightens the image');
  await setRange('rotation', 90);
  const f = await frame();
  assert.ok(meanAbsDiff(e, f) > 2, 'rotating the environment changes the image');
  await page.click('#shinmap');
  const g = await frame();
  assert.ok(meanAbsDiff(f, g) > 0.5, 'turning the shininess texture off changes the image');
  await setRange('shininess', 0.1);
  const h = await frame();
  assert.ok(meanAbsDiff(g, h) > 0.5, 'the uniform shininess slider changes the image');
  writeFileSync(join(OUT, 'viewer-interactive.png'), await page.locator('canvas').screenshot());
  assert.deepEqual(problems, []);
  await page.close();
});

async function drop(page, name, bytes) {
  await page.evaluate(([n, b]) => {
    const s = atob(b);
    const u = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) u[i] = s.charCodeAt(i);
    const dt = new DataTransfer();
    dt.items.add(new File([u], n));
    document.body.dispatchEvent(new DragEvent('dragover', { dataTransfer: dt, bubbles: true, cancelable: true }));
    document.body.dispatchEvent(new DragEvent('drop', { dataTransfer: dt, bubbles: true, cancelable: true }));
  }, [name, Buffer.from(bytes).toString('base64')]);
}

test('viewer: a dropped .ktx2 map and a dropped .glb model are loaded and shown', T, async () => {
  const { page, problems } = await openPage(browser.context, `${viewerSrv.url}index.html?fixed=1`);
  await waitReady(page);
  const before = (await pixels(page)).rgba;
  await drop(page, 'drop.rgb9e5.cube.ktx2', readFileSync(join(extra, 'drop.rgb9e5.cube.ktx2')));
  await page.waitForFunction(() => window.__msenv.info().maps.cube?.format === 'rgb9e5', null, { timeout: 20_000 });
  const info = await page.evaluate(() => window.__msenv.info());
  assert.equal(info.layout, 'cube');
  assert.equal(info.maps.cube.width, 32);
  const after1 = (await pixels(page)).rgba;
  assert.ok(meanAbsDiff(before, after1) > 0.3, 'the dropped 32² draft map looks different from the scene map');
  // A smaller sphere as a dropped model.
  await drop(page, 'small.glb', writeGlb(uvSphere({ radius: 0.5, segments: 48, rings: 24 })));
  await page.waitForFunction(() => window.__msenv.info().modelsLoaded === 2, null, { timeout: 20_000 });
  assert.equal((await page.evaluate(() => window.__msenv.info())).objects, 1);
  const kept = await page.evaluate(() => {
    const v = window.__msenv.viewer;
    const m = v.objects[0].material;
    return { map: m.map === v.map, shininessMap: !!m.shininessMap && m.useShininessMap, ks: m.ks.x, output: m.output };
  });
  assert.deepEqual(kept, { map: true, shininessMap: true, ks: 0.85, output: 'msenv' }, 'the dropped model keeps the material');
  const after2 = (await pixels(page)).rgba;
  assert.ok(meanAbsDiff(after1, after2) > 2, 'the dropped model replaced the sphere');
  writeFileSync(join(OUT, 'viewer-dropped.png'), encodePng(640, 480, after2));
  assert.deepEqual(problems, []);
  await page.close();
});

test('viewer: a dropped corrupt map is reported by name, the view keeps its map', T, async () => {
  const { page, problems } = await openPage(browser.context, `${viewerSrv.url}index.html?fixed=1`, { allow: [/KTX2/] });
  await waitReady(page);
  const good = readFileSync(join(extra, 'c16.ktx2'));
  await drop(page, 'broken.ktx2', good.subarray(0, good.length - 10));
  await page.waitForFunction(() => document.getElementById('error').textContent.length > 0, null, { timeout: 20_000 });
  const msg = await page.evaluate(() => document.getElementById('error').textContent);
  assert.match(msg, /broken\.ktx2: KTX2: level \d+ .* lies outside the file/);
  assert.equal((await page.evaluate(() => window.__msenv.info())).layout, 'volume');
  assert.deepEqual(problems, []);
  await page.close();
});

test('viewer: a missing map is an error that names it', T, async () => {
  const dir = tempDir('badscene');
  const scene = JSON.parse(readFileSync(join(sceneDir, 'scene.json'), 'utf8'));
  scene.environment.cube = 'nope.ktx2';
  writeFileSync(join(dir, 'scene.json'), JSON.stringify(scene));
  const srv = await serve([join(WEB, 'dist/viewer'), dir, sceneDir]);
  const { page, problems } = await openPage(browser.context, `${srv.url}index.html?fixed=1`, { allow: [/nope\.ktx2/, /404/] });
  await assert.rejects(waitReady(page), /nope\.ktx2: HTTP 404/);
  srv.server.close();
  assert.deepEqual(problems.filter((p) => !/nope\.ktx2/.test(p)), []);
  await page.close();
});

test('viewer: a map under the wrong layout key is an error that says so', T, async () => {
  const dir = tempDir('badlayout');
  const scene = JSON.parse(readFileSync(join(sceneDir, 'scene.json'), 'utf8'));
  scene.environment.cube = 'sunset.volume.ktx2';
  writeFileSync(join(dir, 'scene.json'), JSON.stringify(scene));
  const srv = await serve([join(WEB, 'dist/viewer'), dir, sceneDir]);
  const { page, problems } = await openPage(browser.context, `${srv.url}index.html?fixed=1`, { allow: [/holds a volume map/] });
  await assert.rejects(waitReady(page), /environment\.cube names sunset\.volume\.ktx2, which holds a volume map/);
  srv.server.close();
  assert.deepEqual(problems, []);
  await page.close();
});

test('the example page renders a sphere without errors', T, async () => {
  const { page, problems } = await openPage(browser.context, `${exampleSrv.url}index.html`);
  await waitReady(page);
  await page.waitForTimeout(300);
  const png = decodePng(await page.locator('canvas').screenshot());
  const c = 4 * (180 * png.width + 240);
  assert.ok(png.rgba[c] + png.rgba[c + 1] + png.rgba[c + 2] > 30, 'the sphere is lit');
  assert.deepEqual(problems, []);
  await page.close();
});

test('frame time of the viewer at 640×480 (SwiftShader)', { timeout: 120_000 }, async () => {
  const { page, problems } = await openPage(browser.context, `${viewerSrv.url}index.html?fixed=1`);
  await waitReady(page);
  const result = {};
  for (const layout of ['volume', 'cube']) {
    await page.evaluate((l) => window.__msenv.setLayout(l), layout);
    result[layout] = await page.evaluate(() => window.__msenv.bench(20));
    delete result[layout].frames;
    console.log(`# ${layout}: ${result[layout].median.toFixed(1)} ms/frame median, ${result[layout].min.toFixed(1)} min, ${result[layout].mean.toFixed(1)} mean (640×480, 16 k triangles, SwiftShader)`);
  }
  result.renderer = (await page.evaluate(() => window.__msenv.info())).renderer;
  result.loadavg = (await import('node:os')).loadavg();
  writeFileSync(join(OUT, 'frame-time.json'), `${JSON.stringify(result, null, 2)}\n`);
  assert.ok(result.volume.median > 0 && result.cube.median > 0);
  assert.deepEqual(problems, []);
  await page.close();
});

test('material output "three" composes with three\'s colour management and tone mapping', T, async () => {
  const { page, problems } = await openPage(browser.context, `${viewerSrv.url}index.html?fixed=1`);
  await waitReady(page);
  const msenvMode = (await pixels(page)).rgba;
  await page.evaluate(() => {
    const v = window.__msenv.viewer;
    for (const o of v.objects) o.material.output = 'three';
  });
  const threeMode = (await pixels(page)).rgba;
  // Same display transform (three's sRGB curve uses 1/2.4 ≈ 0.41666): at most a rounding apart.
  const d = meanAbsDiff(msenvMode, threeMode);
  assert.ok(d < 0.05, `output "three" with NoToneMapping + sRGB differs from "msenv" by ${d}`);
  await page.evaluate(() => {
    window.__msenv.viewer.renderer.toneMapping = 4; // ACESFilmicToneMapping
  });
  const aces = (await pixels(page)).rgba;
  assert.ok(meanAbsDiff(threeMode, aces) > 1, 'the renderer\'s tone mapping applies to output "three"');
  assert.deepEqual(problems, []);
  await page.close();
});
