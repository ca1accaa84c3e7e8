// The viewer's fixed view against `msenv render --device cpu --samples 1`,
// both layouts: mean 8-bit difference ≤ 0.5 per channel and p99.9 ≤ 8 over
// the object's pixels (msenv's G-buffer mask).
//
// The scene directories: $MSENV_WEB_SCENE_DIR when set (laid out as
// `msenv web` writes it, plus reference/{volume,cube}.png and
// reference/gbuffer/mask.exr), else two made now by tools/make-webscene.mjs
// with $MSENV_BIN: assets/scenes/bunny.toml (the scene; the bunny
// prepared as msenv prepares meshes) and a UV sphere with small maps, seen
// through a perspective and an orthographic camera.

import { test, after } from 'node:test';
import assert from 'node:assert/strict';
import { existsSync, mkdirSync, readFileSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { serve } from '../tools/serve.mjs';
import { makeBunnyScene, makeWebScene } from '../tools/make-webscene.mjs';
import { WEB, decodePng, diffStats, encodePng, msenvBin, readExr, tempDir } from './helpers.mjs';
import { launch, openPage, pixels, waitReady } from './browser.mjs';

const OUT = join(WEB, 'test-output');
mkdirSync(OUT, { recursive: true });

const scenes = process.env.MSENV_WEB_SCENE_DIR
  ? { given: process.env.MSENV_WEB_SCENE_DIR }
  : {
      bunny: makeBunnyScene(tempDir('bunny'), { bin: msenvBin() }),
      sphere: makeWebScene(tempDir('webscene'), { bin: msenvBin() }),
      'sphere-ortho': makeWebScene(tempDir('webscene-ortho'), { bin: msenvBin(), orthographic: true }),
    };
const browser = await launch();
const servers = [];
after(async () => {
  await browser.close();
  for (const s of servers) s.close();
});
const results = {};
// Servers first: every test is registered synchronously after the awaits.
const urls = {};
for (const [name, dir] of Object.entries(scenes)) {
  const srv = await serve([join(WEB, 'dist/viewer'), dir]);
  servers.push(srv.server);
  urls[name] = srv.url;
}

for (const [name, sceneDir] of Object.entries(scenes)) {
  test(`${name}: the scene directory has what the comparison needs`, () => {
    for (const f of ['scene.json', 'reference/volume.png', 'reference/cube.png', 'reference/gbuffer/mask.exr']) assert.ok(existsSync(join(sceneDir, f)), f);
  });
  const maskExr = readExr(join(sceneDir, 'reference/gbuffer/mask.exr'));
  const maskCh = maskExr.channels.R ?? maskExr.channels.Y ?? Object.values(maskExr.channels)[0];
  const mask = Uint8Array.from(maskCh, (v) => (v > 0.5 ? 1 : 0));
  const url = urls[name];
  const variants = [['volume', 'prefiltered'], ['cube', 'prefiltered']];
  if (existsSync(join(sceneDir, 'reference/volume-modified.png'))) variants.push(['volume', 'modified']);
  for (const [layout, model] of variants) {
    test(`${name}: fixed view${model === 'modified' ? ' (model modified)' : ''} matches msenv render --device cpu --samples 1 (${layout})`, { timeout: 120_000 }, async () => {
      const tag = `${name}-${layout}${model === 'modified' ? '-modified' : ''}`;
      const { page, problems } = await openPage(browser.context, `${url}index.html?fixed=1`);
      await waitReady(page);
      await page.evaluate(([l, m]) => {
        for (const o of window.__msenv.viewer.objects) o.material.model = m;
        window.__msenv.setLayout(l);
      }, [layout, model]);
      const got = await pixels(page);
      const ref = decodePng(readFileSync(join(sceneDir, 'reference', `${layout}${model === 'modified' ? '-modified' : ''}.png`)));
      assert.equal(got.width, ref.width);
      assert.equal(got.height, ref.height);
      assert.equal(mask.length, got.width * got.height);
      const stats = diffStats(got.rgba, ref.rgba, mask);
      // Coverage: where the viewer's rasteriser and msenv's disagree (silhouette pixels).
      const m = Buffer.from((await page.evaluate(() => window.__msenv.mask())).rgba, 'base64');
      let onlyMsenv = 0;
      let onlyViewer = 0;
      for (let i = 0; i < mask.length; i++) {
        const v = m[4 * i] > 127 ? 1 : 0;
        if (mask[i] && !v) onlyMsenv++;
        if (!mask[i] && v) onlyViewer++;
      }
      const all = diffStats(got.rgba, ref.rgba, new Uint8Array(mask.length).fill(1));
      // Where both rasterisers cover the pixel centre (the silhouette disagreements left out).
      const both = diffStats(got.rgba, ref.rgba, mask.map((v, i) => (v && m[4 * i] > 127 ? 1 : 0)));
      // Heat map of |difference| (max over channels ×16) for the record.
      const heat = Buffer.alloc(got.rgba.length);
      for (let i = 0; i < mask.length; i++) {
        const d = Math.max(...[0, 1, 2].map((c) => Math.abs(got.rgba[4 * i + c] - ref.rgba[4 * i + c])));
        heat[4 * i] = Math.min(255, d * 16);
        heat[4 * i + 1] = mask[i] ? 40 : 0;
        heat[4 * i + 2] = 0;
        heat[4 * i + 3] = 255;
      }
      writeFileSync(join(OUT, `compare-${tag}-viewer.png`), encodePng(got.width, got.height, got.rgba));
      writeFileSync(join(OUT, `compare-${tag}-diff.png`), encodePng(got.width, got.height, heat));
      results[tag] = { object: stats, bothCovered: both, wholeImage: all, objectPixels: stats[0].n, coverage: { onlyMsenv, onlyViewer } };
      writeFileSync(join(OUT, 'compare.json'), `${JSON.stringify(results, null, 2)}\n`);
      const line = stats.map((s, c) => `${'RGB'[c]} mean ${s.mean.toFixed(3)} p99 ${s.p99} p99.9 ${s.p999} max ${s.max}`).join('; ');
      console.log(`# ${tag}: ${stats[0].n} object pixels: ${line}`);
      console.log(`# ${tag}: coverage differs at ${onlyMsenv} pixels covered only in msenv's mask, ${onlyViewer} only in the viewer's`);
      console.log(`# ${tag}: where both cover: mean ${both.map((s) => s.mean.toFixed(3)).join(' ')}, p99.9 ${both.map((s) => s.p999).join(' ')}, max ${both.map((s) => s.max).join(' ')}`);
      console.log(`# ${tag}: whole image mean ${all.map((s) => s.mean.toFixed(3)).join(' ')}, p99.9 ${all.map((s) => s.p999).join(' ')}`);
      assert.deepEqual(problems, []);
      for (const [c, s] of stats.entries()) {
        assert.ok(s.mean <= 0.5, `${tag} ${'RGB'[c]}: mean difference ${s.mean.toFixed(3)} > 0.5`);
        assert.ok(s.p999 <= 8, `${tag} ${'RGB'[c]}: p99.9 ${s.p999} > 8`);
      }
      // The whole image too, background included, when the viewer has what
      // msenv shows there (a baked-map environment, or the panorama).
      const scene = JSON.parse(readFileSync(join(sceneDir, 'scene.json'), 'utf8'));
      const tomlEnvIsPanorama = name === 'bunny' || name === 'given';
      if (!tomlEnvIsPanorama || scene.environment.background) {
        for (const [c, s] of all.entries()) {
          assert.ok(s.mean <= 0.5 && s.p999 <= 8, `${tag} ${'RGB'[c]} whole image: mean ${s.mean.toFixed(3)}, p99.9 ${s.p999}`);
        }
      }
      await page.close();
    });
  }
}
