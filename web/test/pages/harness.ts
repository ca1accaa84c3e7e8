// Browser-side probes of the package (bundled by test/browser.test.mjs):
// sample a map's texture on the GPU at given directions / coordinates, and
// evaluate the GLSL formulas on the GPU, reading the results back as floats.

import {
  Camera,
  DataTexture,
  FloatType,
  Mesh,
  NearestFilter,
  PlaneGeometry,
  RGBAFormat,
  Scene,
  ShaderMaterial,
  WebGLRenderTarget,
  WebGLRenderer,
} from 'three';
import { MSENV_FORMULAS_GLSL, parseMsenvMap, type MsenvMap } from '../../src/index.js';

const renderer = new WebGLRenderer();
const camera = new Camera();
const floatLinear = renderer.extensions.has('OES_texture_float_linear');

function bytes(b64: string): Uint8Array {
  const s = atob(b64);
  const out = new Uint8Array(s.length);
  for (let i = 0; i < s.length; i++) out[i] = s.charCodeAt(i);
  return out;
}

/** Runs `body` (GLSL returning vec4 for input vec4 `q`) over inputs, returns 4 floats each. */
function run(inputs: number[][], decl: string, body: string, uniforms: Record<string, { value: unknown }>): number[][] {
  const n = inputs.length;
  const data = new Float32Array(n * 4);
  inputs.forEach((q, i) => data.set([q[0] ?? 0, q[1] ?? 0, q[2] ?? 0, q[3] ?? 0], 4 * i));
  const input = new DataTexture(data, n, 1, RGBAFormat, FloatType);
  input.minFilter = NearestFilter;
  input.magFilter = NearestFilter;
  input.needsUpdate = true;
  const target = new WebGLRenderTarget(n, 1, { type: FloatType, format: RGBAFormat, minFilter: NearestFilter, magFilter: NearestFilter, depthBuffer: false });
  const material = new ShaderMaterial({
    uniforms: { ...uniforms, harnessInput: { value: input } },
    vertexShader: 'void main() { gl_Position = vec4(position.xy * 2.0, 0.0, 1.0); }',
    fragmentShader: `uniform highp sampler2D harnessInput;\n${decl}\nvoid main() {\n vec4 q = texelFetch(harnessInput, ivec2(gl_FragCoord.xy), 0);\n ${body}\n}`,
  });
  const scene = new Scene();
  scene.add(new Mesh(new PlaneGeometry(1, 1), material));
  renderer.setRenderTarget(target);
  renderer.render(scene, camera);
  const out = new Float32Array(n * 4);
  renderer.readRenderTargetPixels(target, 0, 0, n, 1, out);
  renderer.setRenderTarget(null);
  target.dispose();
  input.dispose();
  material.dispose();
  return inputs.map((_, i) => Array.from(out.subarray(4 * i, 4 * i + 4)));
}

function load(b64: string): MsenvMap {
  return parseMsenvMap(bytes(b64), { floatLinear });
}

const api = {
  info: () => ({ floatLinear }),
  /** textureLod(cube, d, lod) for each [dx, dy, dz, lod]. */
  sampleCube(b64: string, queries: number[][]): number[][] {
    const map = load(b64);
    const r = run(queries, 'uniform samplerCube cube;', 'gl_FragColor = vec4(textureLod(cube, q.xyz, q.w).rgb, 1.0);', { cube: { value: map.texture } });
    map.dispose();
    return r;
  },
  /** textureLod(volume, t, 0) for each [tx, ty, tz]. */
  sampleVolume(b64: string, queries: number[][]): number[][] {
    const map = load(b64);
    const r = run(queries, 'uniform highp sampler3D vol;', 'gl_FragColor = vec4(textureLod(vol, q.xyz, 0.0).rgb, 1.0);', { vol: { value: map.texture } });
    map.dispose();
    return r;
  },
  /** [msenv_cube_lod(s), msenv_rho(s)] for each s, with the given uniform values. */
  formulas(u: Record<string, number>, s: number[]): number[][] {
    const uniforms = Object.fromEntries(Object.entries(u).map(([k, v]) => [k, { value: v }]));
    return run(s.map((x) => [x]), MSENV_FORMULAS_GLSL, 'gl_FragColor = vec4(msenv_cube_lod(q.x), msenv_rho(q.x), 0.0, 1.0);', uniforms).map((v) => [v[0], v[1]]);
  },
};

(window as unknown as { harness: typeof api; __msenvReady: boolean }).harness = api;
(window as unknown as { __msenvReady: boolean }).__msenvReady = true;
