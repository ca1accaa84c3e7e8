#!/usr/bin/env node
// Makes a directory laid out as `msenv web` will write it (scene.json, the
// maps, the mesh as .glb, the shininess texture), plus the references the
// comparison test reads: reference/{volume,cube}.png from
// `msenv render --device cpu --samples 1` of the equivalent scene TOML and
// reference/mask.exr from its G-buffer.
//
//   MSENV_BIN=… node tools/make-webscene.mjs OUT_DIR [--cube-size 128] [--volume-size 64] [--orthographic]
//   MSENV_BIN=… node tools/make-webscene.mjs OUT_DIR --bunny      (assets/scenes/bunny.toml)
//
// The mesh is a UV sphere written by tools/glb.mjs (msenv reads glTF, so the
// TOML names the same .glb).

import { execFileSync } from 'node:child_process';
import { copyFileSync, mkdirSync, writeFileSync } from 'node:fs';
import { join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { uvSphere, writeGlb } from './glb.mjs';
import { objToMesh } from './obj-to-glb.mjs';

const REPO = resolve(fileURLToPath(import.meta.url), '../../..');

export function makeWebScene(out, { bin = process.env.MSENV_BIN, cubeSize = 128, volumeSize = 64, width = 640, height = 480, orthographic = false } = {}) {
  if (!bin) throw new Error('MSENV_BIN is not set');
  const run = (args) => execFileSync(bin, args, { encoding: 'utf8', env: { ...process.env, MSENV_NO_PROGRESS: '1' }, stdio: ['ignore', 'pipe', 'pipe'] });
  mkdirSync(join(out, 'reference'), { recursive: true });
  const pano = join(REPO, 'assets/sunset.hdr');
  run(['bake', pano, '--layout', 'cube', '--size', String(cubeSize), '-o', join(out, 'sunset.cube.ktx2')]);
  run(['bake', pano, '--layout', 'volume', '--size', String(volumeSize), '-o', join(out, 'sunset.volume.ktx2')]);
  writeFileSync(join(out, 'sphere.glb'), writeGlb(uvSphere({ segments: 128, rings: 64 })));
  copyFileSync(join(REPO, 'assets/shininess_waves.png'), join(out, 'shininess_waves.png'));
  const camera = orthographic
    ? { kind: 'orthographic', position: [0.3, 0.5, 3.6], target: [0, 0, 0], up: [0, 1, 0], view_height: 2.6, width, height }
    : { kind: 'perspective', position: [0.3, 0.5, 3.6], target: [0, 0, 0], up: [0, 1, 0], fov_y_deg: 40, width, height };
  const lens = orthographic ? `view_height = ${camera.view_height}` : `fov_y_deg = ${camera.fov_y_deg}`;
  const env = { rotation_deg: 200, exposure: 0.7 };
  const material = { kd: [0.04, 0.04, 0.04], ks: [0.85, 0.85, 0.85], shininess_map: { file: 'shininess_waves.png', min: 1, max: 1024 } };
  const scene = {
    msenv_web: 1,
    camera,
    environment: { cube: 'sunset.cube.ktx2', volume: 'sunset.volume.ktx2', layout: 'volume', ...env },
    objects: [{ mesh: 'sphere.glb', material }],
  };
  writeFileSync(join(out, 'scene.json'), `${JSON.stringify(scene, null, 2)}\n`);
  const v = (a) => `[${a.join(', ')}]`;
  for (const layout of ['volume', 'cube']) {
    const toml = `# The scene of scene.json for \`msenv render\` (the ${layout} map).
[camera]
kind = "${camera.kind}"
position = ${v(camera.position)}
target = ${v(camera.target)}
up = ${v(camera.up)}
${lens}
width = ${width}
height = ${height}

[environment]
file = "sunset.${layout}.ktx2"
rotation_deg = ${env.rotation_deg}
exposure = ${env.exposure}

[[object]]
mesh = "sphere.glb"
[object.material]
kd = ${v(material.kd)}
ks = ${v(material.ks)}
shininess_map = { file = "shininess_waves.png", min = 1, max = 1024 }
`;
    writeFileSync(join(out, `scene.${layout}.toml`), toml);
    const args = ['render', join(out, `scene.${layout}.toml`), '-o', join(out, 'reference', `${layout}.exr`), '--device', 'cpu', '--samples', '1', '--layout', layout];
    if (layout === 'volume') args.push('--gbuffer', join(out, 'reference', 'gbuffer'));
    run(args);
  }
  // The modified model's correction, on the volume.
  run(['render', join(out, 'scene.volume.toml'), '-o', join(out, 'reference', 'volume-modified.exr'), '--device', 'cpu', '--samples', '1', '--layout', 'volume', '--model', 'modified']);
  return out;
}

/**
 * The scene, assets/scenes/bunny.toml, as `msenv web` will write it:
 * its maps baked with the bake defaults (what `msenv render` bakes for it),
 * the bunny prepared as msenv prepares it (tools/obj-to-glb.mjs), and the
 * references rendered from bunny.toml itself. The exposure is the automatic
 * one `msenv info` prints for the panorama, given to both sides.
 */
export function makeBunnyScene(out, { bin = process.env.MSENV_BIN } = {}) {
  if (!bin) throw new Error('MSENV_BIN is not set');
  const run = (args) => execFileSync(bin, args, { encoding: 'utf8', env: { ...process.env, MSENV_NO_PROGRESS: '1' }, stdio: ['ignore', 'pipe', 'pipe'] });
  mkdirSync(join(out, 'reference'), { recursive: true });
  const pano = join(REPO, 'assets/sunset.hdr');
  const m = /auto exposure[^\n]*?([0-9.]+)\s*$/m.exec(run(['info', pano]));
  if (!m) throw new Error('msenv info printed no auto exposure');
  const exposure = Number(m[1]);
  run(['bake', pano, '--layout', 'cube', '-o', join(out, 'sunset.cube.ktx2')]);
  run(['bake', pano, '--layout', 'volume', '-o', join(out, 'sunset.volume.ktx2')]);
  // assets/scenes/bunny.toml: scale 0.1, no rotation or translation.
  writeFileSync(join(out, 'bunny.glb'), writeGlb(objToMesh(join(REPO, 'assets/bunny.obj'), { scale: [0.1, 0.1, 0.1] })));
  copyFileSync(join(REPO, 'assets/shininess_waves.png'), join(out, 'shininess_waves.png'));
  copyFileSync(pano, join(out, 'sunset.hdr'));
  const scene = {
    msenv_web: 1,
    camera: { kind: 'perspective', position: [0.0, 0.62, 2.2], target: [0.0, 0.42, 0.0], up: [0, 1, 0], fov_y_deg: 30, width: 640, height: 480 },
    environment: { cube: 'sunset.cube.ktx2', volume: 'sunset.volume.ktx2', background: 'sunset.hdr', layout: 'volume', rotation_deg: 200, exposure },
    objects: [{ mesh: 'bunny.glb', material: { kd: [0.04, 0.04, 0.04], ks: [0.85, 0.85, 0.85], shininess_map: { file: 'shininess_waves.png', min: 1, max: 1024 } } }],
  };
  writeFileSync(join(out, 'scene.json'), `${JSON.stringify(scene, null, 2)}\n`);
  const toml = join(REPO, 'assets/scenes/bunny.toml');
  for (const layout of ['volume', 'cube']) {
    const args = ['render', toml, '-o', join(out, 'reference', `${layout}.exr`), '--device', 'cpu', '--samples', '1', '--layout', layout, '--exposure', String(exposure)];
    if (layout === 'volume') args.push('--gbuffer', join(out, 'reference', 'gbuffer'));
    run(args);
  }
  return out;
}

if (process.argv[1] === fileURLToPath(import.meta.url)) {
  const out = process.argv[2];
  if (!out) throw new Error('usage: make-webscene.mjs OUT_DIR [--cube-size N] [--volume-size N]');
  const opt = (name, def) => {
    const i = process.argv.indexOf(name);
    return i > 0 ? Number(process.argv[i + 1]) : def;
  };
  if (process.argv.includes('--bunny')) makeBunnyScene(resolve(out));
  else makeWebScene(resolve(out), { cubeSize: opt('--cube-size', 128), volumeSize: opt('--volume-size', 64), orthographic: process.argv.includes('--orthographic') });
  console.log(`wrote ${out}`);
}
