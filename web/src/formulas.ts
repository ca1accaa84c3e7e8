// The one place where msenv's sampling formulas live on the web side: the
// GLSL the material compiles, and the uniform values it reads, taken from a
// map's metadata. They transcribe the README's WGSL (msenv_cube_lod,
// msenv_rho) statement for statement; test/formulas.test.mjs evaluates this
// very GLSL text (transliterated to JS) against the README formulas and
// against the level schedule msenv wrote into real files, and the browser
// test runs it on the GPU.

import type { CubeShininess, VolumeShininess } from './meta.js';

/**
 * GLSL ES 3.0. Uniforms:
 *  - cube:   msenvSMax, msenvRatio, msenvLevels (float) from the "shininess" object;
 *  - volume: msenvSMax, msenvRhoMin, msenvRadiusLog (1.0 for g = "log", 0.0 for "sqrt").
 */
export const MSENV_FORMULAS_GLSL = /* glsl */ `
uniform float msenvSMax;
uniform float msenvRatio;
uniform float msenvLevels;
uniform float msenvRhoMin;
uniform float msenvRadiusLog;

// Cube chain: the mip level holding shininess s. Between two levels the
// blend is linear in the lobe width 1/sqrt(s). (README: msenv_cube_lod.)
float msenv_cube_lod(float s) {
    float x = log(msenvSMax / s) / log(msenvRatio);
    if (x <= 0.0) { return 0.0; }
    if (x >= msenvLevels - 1.0) { return msenvLevels - 1.0; }
    float k = floor(x);
    float s_k = msenvSMax / pow(msenvRatio, k);
    return k + clamp((sqrt(s_k / s) - 1.0) / (sqrt(msenvRatio) - 1.0), 0.0, 1.0);
}

// Volume: the radius holding shininess s. (README: msenv_rho.)
float msenv_rho(float s) {
    float sc = clamp(s, 1.0, msenvSMax);
    float g = msenvRadiusLog > 0.5 ? log(sc) / log(msenvSMax) : (sqrt(sc) - 1.0) / (sqrt(msenvSMax) - 1.0);
    return msenvRhoMin + (1.0 - msenvRhoMin) * g;
}
`;

/** Uniform values of MSENV_FORMULAS_GLSL for a cube chain. */
export function cubeUniformValues(sh: CubeShininess): Record<string, number> {
  return { msenvSMax: sh.sMax, msenvRatio: sh.ratio, msenvLevels: sh.levels, msenvRhoMin: 0, msenvRadiusLog: 0 };
}

/** Uniform values of MSENV_FORMULAS_GLSL for a volume. */
export function volumeUniformValues(sh: VolumeShininess): Record<string, number> {
  return { msenvSMax: sh.sMax, msenvRatio: 2, msenvLevels: 1, msenvRhoMin: sh.rhoMin, msenvRadiusLog: sh.radius === 'log' ? 1 : 0 };
}

/**
 * The shininess of a material texture value g ∈ [0, 1] (linear):
 * s = min·(max/min)^g (README "Scenes", shininess_map).
 */
export function shininessFromGrey(g: number, min: number, max: number): number {
  const c = Math.min(Math.max(g, 0), 1);
  return min * Math.pow(max / min, c);
}

/** GLSL of the display transform msenv's PNGs use (crates/msenv-gpu/src/display.wgsl). */
export const MSENV_DISPLAY_GLSL = /* glsl */ `
float msenv_oetf(float x) {
    return x <= 0.0031308 ? 12.92 * x : 1.055 * pow(x, 1.0 / 2.4) - 0.055;
}
// Linear radiance → display value: exposure, clamp to [0, 1], the sRGB curve.
vec3 msenv_display(vec3 c, float exposure) {
    vec3 e = clamp(c * exposure, vec3(0.0), vec3(1.0));
    return vec3(msenv_oetf(e.r), msenv_oetf(e.g), msenv_oetf(e.b));
}
`;
