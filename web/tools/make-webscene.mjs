#!/usr/bin/env node
// Makes a directory laid out as `msenv web` will write it (scene.json, the
// maps, the mesh as .glb, the shininess texture), plus the references the
// comparison test reads: reference/{volume,cube}.png from
// `msenv render --device cpu --samples 1` of the equivalent scene TOML and
// reference/mask.exr from its G-buffer.
//
//   MSENV_BIN=… node tools/make-webscene.mjs OUT_DIR [--cube-size 128] [--volume-size 64]
//
// The mesh is a UV sphere written by tools/glb.mjs (msenv reads glTF, so the
// TOML names the same .glb).

import { execFileSync } from 'node:child_process';
import { copyFileSync, mkdirSync, writeFileSync } from 'node:fs';
import { join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { uvSphere, writeGlb } from './glb.mjs';

const REPO = resolve(fileURLToPath(import.meta.url), '../../..');

export function makeWebScene(out, { bin = process.env.MSENV_BIN, cubeSize = 128, volumeSize = 64, width = 640, height = 480 } = {}) {
  if (!bin) throw new Error('MSENV_BIN is not set');
  const run = (args) => execFileSync(bin, args, { encoding: 'utf8', env: { ...process.env, MSENV_NO_PROGRESS: '1' }, stdio: ['ignore', 'pipe', 'pipe'] });
  mkdirSync(join(out, 'reference'), { recursive: true });
  const pano = join(REPO, 'assets/sunset.hdr');
  run(['bake', pano, '--layout', 'cube', '--size', String(cubeSize), '-o', join(out, 'sunset.cube.ktx2')]);
  run(['bake', pano, '--layout', 'volume', '--size', String(volumeSize), '-o', join(out, 'sunset.volume.ktx2')]);
  writeFileSync(join(out, 'sphere.glb'), writeGlb(uvSphere({ segments: 128, rings: 64 })));
  copyFileSync(join(REPO, 'assets/shininess_waves.png'), join(out, 'shininess_waves.png'));
  const camera = { kind: 'perspective', position: [0.3, 0.5, 3.6], target: [0, 0, 0], up: [0, 1, 0], fov_y_deg: 40, width, height };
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
kind = "perspective"
position = ${v(camera.position)}
target = ${v(camera.target)}
up = ${v(camera.up)}
fov_y_deg = ${camera.fov_y_deg}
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
  return out;
}

if (process.argv[1] === fileURLToPath(import.meta.url)) {
  const out = process.argv[2];
  if (!out) throw new Error('usage: make-webscene.mjs OUT_DIR [--cube-size N] [--volume-size N]');
  const opt = (name, def) => {
    const i = process.argv.indexOf(name);
    return i > 0 ? Number(process.argv[i + 1]) : def;
  };
  makeWebScene(resolve(out), { cubeSize: opt('--cube-size', 128), volumeSize: opt('--volume-size', 64) });
  console.log(`wrote ${out}`);
}
