// The material: L_o = kd·S(N,1) + ks·S(R,s), one map fetch per term, from
// either layout (README "What the maps hold"; crates/msenv-gpu/src/render.wgsl).
//
// Why a ShaderMaterial and not onBeforeCompile on a stock material: the
// shading is entirely image-based and has nothing in common with the stock
// materials' BRDFs, lights loop or PMREM envmap chunk, which would have to be
// cut out piece by piece by string replacement of three's internal chunks
// (fragile across three releases). A ShaderMaterial still composes with
// three's colour pipeline through the standard chunks: with output "three"
// (the default) it writes linear radiance × exposure and then runs
// <tonemapping_fragment> and <colorspace_fragment>, so renderer.toneMapping,
// toneMappingExposure and outputColorSpace apply as for any stock material.
// With output "msenv" it applies msenv's own display transform instead
// (exposure, clamp, exact sRGB curve; display.wgsl) and bypasses three's tone
// mapping and colour management, so that the pixels equal `msenv render`'s PNG.

import {
  DoubleSide,
  Matrix3,
  Matrix4,
  Mesh,
  BufferGeometry,
  Float32BufferAttribute,
  ShaderMaterial,
  Vector3,
  type Camera,
  type Color,
  type Texture,
  type IUniform,
} from 'three';
import { MSENV_DISPLAY_GLSL, MSENV_FORMULAS_GLSL, cubeUniformValues, volumeUniformValues } from './formulas.js';
import type { MsenvMap } from './loader.js';

export type Rgb = [number, number, number] | Color | Vector3;
export type OutputMode = 'three' | 'msenv';

export interface MsenvMaterialParameters {
  /** The multi-scale map (cube chain or volume). */
  map?: MsenvMap | null;
  /** Diffuse colour, linear RGB. Default 0.05. */
  kd?: Rgb;
  /** Specular colour, linear RGB. Default 0.9. */
  ks?: Rgb;
  /** Uniform shininess, used when no shininess map is in use. Default 200. */
  shininess?: number;
  /** Grey texture g ∈ [0,1] (linear, not sRGB-decoded): s = min·(max/min)^g. */
  shininessMap?: Texture | null;
  shininessMin?: number;
  shininessMax?: number;
  /** Use the shininess map (when one is set). Default true. */
  useShininessMap?: boolean;
  /** Rotation of the environment about +Y, degrees (the scene's rotation_deg). */
  envRotationDeg?: number;
  /** Multiplies the radiance before display. Default 1. */
  exposure?: number;
  /**
   * "prefiltered" (default): ks·S(R,s). "modified": ks·(s+2)/(s+1)·max(0,N·V)·S(R,s),
   * the free correction towards the energy-normalised Phong model (msenv render --model modified).
   */
  model?: 'prefiltered' | 'modified';
  /** "three" (default): compose with three's tone mapping and output colour space. "msenv": msenv's display transform. */
  output?: OutputMode;
}

function toVec3(c: Rgb | undefined, def: number): Vector3 {
  if (c === undefined) return new Vector3(def, def, def);
  if (Array.isArray(c)) return new Vector3(c[0], c[1], c[2]);
  if ((c as Vector3).isVector3) return (c as Vector3).clone();
  const col = c as Color;
  return new Vector3(col.r, col.g, col.b);
}

/** GLSL: the one lookup of S(d, s), in whichever layout is defined. */
const LOOKUP_GLSL = /* glsl */ `
uniform mat3 msenvEnvFromWorld;
#if defined(MSENV_CUBE)
uniform samplerCube msenvCube;
#elif defined(MSENV_VOLUME)
uniform highp sampler3D msenvVolume;
#endif
${MSENV_FORMULAS_GLSL}
vec3 msenv_lookup(vec3 d, float s) {
    vec3 de = normalize(msenvEnvFromWorld * d);
#if defined(MSENV_CUBE)
    return textureLod(msenvCube, de, msenv_cube_lod(max(s, 1e-12))).rgb;
#elif defined(MSENV_VOLUME)
    return textureLod(msenvVolume, vec3(0.5) + 0.5 * msenv_rho(s) * de, 0.0).rgb;
#else
    return vec3(0.0);
#endif
}
${MSENV_DISPLAY_GLSL}
`;

const OUTPUT_GLSL = /* glsl */ `
#ifdef MSENV_DISPLAY
    gl_FragColor = vec4(msenv_display(radiance, msenvExposure), 1.0);
#else
    gl_FragColor = vec4(radiance * msenvExposure, 1.0);
    #include <tonemapping_fragment>
    #include <colorspace_fragment>
#endif
`;

const VERTEX = /* glsl */ `
varying vec3 vMsenvPos;
varying vec3 vMsenvNormal;
varying vec2 vMsenvUv;
void main() {
    vec4 wp = modelMatrix * vec4(position, 1.0);
    vMsenvPos = wp.xyz;
    vMsenvNormal = transpose(inverse(mat3(modelMatrix))) * normal;
    vMsenvUv = uv;
    gl_Position = projectionMatrix * (viewMatrix * wp);
}
`;

const FRAGMENT = /* glsl */ `
uniform vec3 msenvKd;
uniform vec3 msenvKs;
uniform float msenvShininess;
uniform float msenvExposure;
#ifdef MSENV_SHININESS_MAP
uniform sampler2D msenvShininessMap;
uniform float msenvShininessMin;
uniform float msenvShininessMax;
#endif
varying vec3 vMsenvPos;
varying vec3 vMsenvNormal;
varying vec2 vMsenvUv;
${LOOKUP_GLSL}
void main() {
    // V towards the eye; an orthographic camera's is its +Z axis.
    vec3 v = isOrthographic ? normalize(vec3(viewMatrix[0][2], viewMatrix[1][2], viewMatrix[2][2]))
                            : normalize(cameraPosition - vMsenvPos);
    float nl = length(vMsenvNormal);
    vec3 n = nl > 0.0 ? vMsenvNormal / nl : v;
    if (dot(n, v) < 0.0) { n = -n; }   // two-sided, as msenv's rasteriser
    float s = msenvShininess;
#ifdef MSENV_SHININESS_MAP
    float g = clamp(texture(msenvShininessMap, vMsenvUv).r, 0.0, 1.0);
    s = msenvShininessMin * pow(msenvShininessMax / msenvShininessMin, g);
#endif
    vec3 r = 2.0 * dot(n, v) * n - v;
    float f = 1.0;
#ifdef MSENV_MODIFIED
    f = (s + 2.0) / (s + 1.0) * max(dot(n, v), 0.0);
#endif
    vec3 radiance = msenvKd * msenv_lookup(n, 1.0) + msenvKs * f * msenv_lookup(r, s);
${OUTPUT_GLSL}
}
`;

function envFromWorld(deg: number, out: Matrix3): Matrix3 {
  // World → environment frame: R_y(−angle) (msenv-core Scene::env_from_world).
  return out.setFromMatrix4(new Matrix4().makeRotationY((-deg * Math.PI) / 180));
}

/** Sets the layout defines and formula uniforms of `m` for `map`. */
function applyMap(m: ShaderMaterial, map: MsenvMap | null): void {
  const u = m.uniforms;
  const before = `${'MSENV_CUBE' in m.defines}${'MSENV_VOLUME' in m.defines}`;
  delete m.defines.MSENV_CUBE;
  delete m.defines.MSENV_VOLUME;
  if (map) {
    const values = map.meta.layout === 'cube' ? cubeUniformValues(map.meta.shininess) : volumeUniformValues(map.meta.shininess);
    for (const [k, v] of Object.entries(values)) u[k].value = v;
    if (map.layout === 'cube') {
      m.defines.MSENV_CUBE = '';
      u.msenvCube.value = map.texture;
    } else {
      m.defines.MSENV_VOLUME = '';
      u.msenvVolume.value = map.texture;
    }
  }
  const after = `${'MSENV_CUBE' in m.defines}${'MSENV_VOLUME' in m.defines}`;
  if (before !== after) m.needsUpdate = true;
}

function baseUniforms(): Record<string, IUniform> {
  return {
    msenvEnvFromWorld: { value: new Matrix3() },
    msenvCube: { value: null },
    msenvVolume: { value: null },
    msenvSMax: { value: 1 },
    msenvRatio: { value: 2 },
    msenvLevels: { value: 1 },
    msenvRhoMin: { value: 0 },
    msenvRadiusLog: { value: 1 },
    msenvExposure: { value: 1 },
  };
}

export class MsenvMaterial extends ShaderMaterial {
  readonly isMsenvMaterial = true;
  private _map: MsenvMap | null = null;
  private _rotation = 0;
  private _useShininessMap = true;

  constructor(p: MsenvMaterialParameters = {}) {
    super({
      uniforms: {
        ...baseUniforms(),
        msenvKd: { value: toVec3(p.kd, 0.05) },
        msenvKs: { value: toVec3(p.ks, 0.9) },
        msenvShininess: { value: p.shininess ?? 200 },
        msenvShininessMap: { value: p.shininessMap ?? null },
        msenvShininessMin: { value: p.shininessMin ?? 1 },
        msenvShininessMax: { value: p.shininessMax ?? 2048 },
      },
      vertexShader: VERTEX,
      fragmentShader: FRAGMENT,
    });
    this.name = 'MsenvMaterial';
    this.side = DoubleSide;
    this._useShininessMap = p.useShininessMap ?? true;
    this.output = p.output ?? 'three';
    this.model = p.model ?? 'prefiltered';
    this.exposure = p.exposure ?? 1;
    this.envRotationDeg = p.envRotationDeg ?? 0;
    this.map = p.map ?? null;
    this.updateShininessDefine();
  }

  get map(): MsenvMap | null {
    return this._map;
  }
  set map(m: MsenvMap | null) {
    this._map = m;
    applyMap(this, m);
  }

  get envRotationDeg(): number {
    return this._rotation;
  }
  set envRotationDeg(d: number) {
    this._rotation = d;
    envFromWorld(d, this.uniforms.msenvEnvFromWorld.value);
  }

  get exposure(): number {
    return this.uniforms.msenvExposure.value;
  }
  set exposure(e: number) {
    this.uniforms.msenvExposure.value = e;
  }

  get output(): OutputMode {
    return 'MSENV_DISPLAY' in this.defines ? 'msenv' : 'three';
  }
  set output(o: OutputMode) {
    if (o === this.output) return;
    if (o === 'msenv') this.defines.MSENV_DISPLAY = '';
    else delete this.defines.MSENV_DISPLAY;
    this.toneMapped = o !== 'msenv';
    this.needsUpdate = true;
  }

  get model(): 'prefiltered' | 'modified' {
    return 'MSENV_MODIFIED' in this.defines ? 'modified' : 'prefiltered';
  }
  set model(m: 'prefiltered' | 'modified') {
    if (m === this.model) return;
    if (m === 'modified') this.defines.MSENV_MODIFIED = '';
    else delete this.defines.MSENV_MODIFIED;
    this.needsUpdate = true;
  }

  get kd(): Vector3 {
    return this.uniforms.msenvKd.value;
  }
  get ks(): Vector3 {
    return this.uniforms.msenvKs.value;
  }
  get shininess(): number {
    return this.uniforms.msenvShininess.value;
  }
  set shininess(s: number) {
    this.uniforms.msenvShininess.value = s;
  }

  get shininessMap(): Texture | null {
    return this.uniforms.msenvShininessMap.value;
  }
  set shininessMap(t: Texture | null) {
    this.uniforms.msenvShininessMap.value = t;
    this.updateShininessDefine();
  }
  /** Shininess range of the map: s = min·(max/min)^g. */
  setShininessRange(min: number, max: number): void {
    this.uniforms.msenvShininessMin.value = min;
    this.uniforms.msenvShininessMax.value = max;
  }

  get useShininessMap(): boolean {
    return this._useShininessMap;
  }
  set useShininessMap(b: boolean) {
    this._useShininessMap = b;
    this.updateShininessDefine();
  }

  /** Copies the settings; textures and the map are shared, not duplicated. */
  copy(source: MsenvMaterial): this {
    super.copy(source);
    for (const k of ['msenvCube', 'msenvVolume', 'msenvShininessMap']) this.uniforms[k].value = source.uniforms[k].value;
    this._map = source._map;
    this._rotation = source._rotation;
    this._useShininessMap = source._useShininessMap;
    return this;
  }

  private updateShininessDefine(): void {
    const want = this._useShininessMap && !!this.uniforms.msenvShininessMap.value;
    if (want === 'MSENV_SHININESS_MAP' in this.defines) return;
    if (want) this.defines.MSENV_SHININESS_MAP = '';
    else delete this.defines.MSENV_SHININESS_MAP;
    this.needsUpdate = true;
  }
}

const BG_VERTEX = /* glsl */ `
varying vec2 vMsenvNdc;
void main() {
    vMsenvNdc = position.xy;
    gl_Position = vec4(position.xy, 1.0, 1.0);
}
`;

const BG_FRAGMENT = /* glsl */ `
uniform mat4 msenvCameraWorld;
uniform mat4 msenvProjectionInverse;
uniform float msenvExposure;
varying vec2 vMsenvNdc;
${LOOKUP_GLSL}
#ifdef MSENV_LATLONG
uniform highp sampler2D msenvPanorama;
// The panorama in world direction d: msenv's lat-long convention
// (u = ½ + atan2(x, −z)/2π, v = acos(y)/π), bilinear by hand with texel
// centres at (i+½)/W, u wrapping, v clamped (render.wgsl's bilinear).
vec3 msenv_latlong(vec3 d) {
    vec3 de = normalize(msenvEnvFromWorld * d);
    float u = 0.5 + atan(de.x, -de.z) / (2.0 * 3.14159265358979);
    float v = acos(clamp(de.y, -1.0, 1.0)) / 3.14159265358979;
    u = u - floor(u);
    ivec2 size = textureSize(msenvPanorama, 0);
    float x = u * float(size.x) - 0.5;
    float y = v * float(size.y) - 0.5;
    float x0 = floor(x);
    float y0 = floor(y);
    float fx = x - x0;
    float fy = y - y0;
    int xa = int(x0);
    int xb = xa + 1;
    if (xa < 0) { xa += size.x; }
    if (xb >= size.x) { xb -= size.x; }
    int ya = clamp(int(y0), 0, size.y - 1);
    int yb = clamp(int(y0) + 1, 0, size.y - 1);
    vec3 a = texelFetch(msenvPanorama, ivec2(xa, ya), 0).rgb;
    vec3 b = texelFetch(msenvPanorama, ivec2(xb, ya), 0).rgb;
    vec3 c = texelFetch(msenvPanorama, ivec2(xa, yb), 0).rgb;
    vec3 e = texelFetch(msenvPanorama, ivec2(xb, yb), 0).rgb;
    vec3 top = a + fx * (b - a);
    vec3 bot = c + fx * (e - c);
    return top + fy * (bot - top);
}
#endif
void main() {
    vec3 d;
    if (isOrthographic) {
        d = -vec3(msenvCameraWorld[2]);
    } else {
        vec4 p = msenvProjectionInverse * vec4(vMsenvNdc, 1.0, 1.0);
        d = mat3(msenvCameraWorld) * (p.xyz / p.w);
    }
    d = normalize(d);
#ifdef MSENV_LATLONG
    vec3 radiance = msenv_latlong(d);
#else
    // The map at its sharpest (msenv's background for a baked map).
    vec3 radiance = msenv_lookup(d, msenvSMax);
#endif
${OUTPUT_GLSL}
}
`;

/**
 * What `msenv render` shows behind the objects: the source panorama when
 * one is set (`panorama`, e.g. from parseRadianceHdr), else the map itself
 * read at s_max (as for a baked-map environment).
 */
export class MsenvBackgroundMaterial extends ShaderMaterial {
  private _map: MsenvMap | null = null;
  private _rotation = 0;

  /** A lat-long RGBA32F panorama (nearest, sampled by hand) or null. */
  get panorama(): Texture | null {
    return this.uniforms.msenvPanorama.value;
  }
  set panorama(t: Texture | null) {
    this.uniforms.msenvPanorama.value = t;
    const want = !!t;
    if (want === 'MSENV_LATLONG' in this.defines) return;
    if (want) this.defines.MSENV_LATLONG = '';
    else delete this.defines.MSENV_LATLONG;
    this.needsUpdate = true;
  }

  constructor(p: Pick<MsenvMaterialParameters, 'map' | 'envRotationDeg' | 'exposure' | 'output'> = {}) {
    super({
      uniforms: { ...baseUniforms(), msenvCameraWorld: { value: new Matrix4() }, msenvProjectionInverse: { value: new Matrix4() }, msenvPanorama: { value: null } },
      vertexShader: BG_VERTEX,
      fragmentShader: BG_FRAGMENT,
      depthTest: false,
      depthWrite: false,
    });
    this.name = 'MsenvBackgroundMaterial';
    if ((p.output ?? 'three') === 'msenv') {
      this.defines.MSENV_DISPLAY = '';
      this.toneMapped = false;
    }
    this.exposure = p.exposure ?? 1;
    this.envRotationDeg = p.envRotationDeg ?? 0;
    this.map = p.map ?? null;
  }
  get map(): MsenvMap | null {
    return this._map;
  }
  set map(m: MsenvMap | null) {
    this._map = m;
    applyMap(this, m);
  }
  get envRotationDeg(): number {
    return this._rotation;
  }
  set envRotationDeg(d: number) {
    this._rotation = d;
    envFromWorld(d, this.uniforms.msenvEnvFromWorld.value);
  }
  get exposure(): number {
    return this.uniforms.msenvExposure.value;
  }
  set exposure(e: number) {
    this.uniforms.msenvExposure.value = e;
  }
}

/**
 * A full-screen triangle drawn first, showing the map at s_max. Add it to
 * the scene; it follows whatever camera renders it.
 */
export function createMsenvBackground(material: MsenvBackgroundMaterial): Mesh {
  const g = new BufferGeometry();
  g.setAttribute('position', new Float32BufferAttribute([-1, -1, 0, 3, -1, 0, -1, 3, 0], 3));
  const mesh = new Mesh(g, material);
  mesh.frustumCulled = false;
  mesh.renderOrder = -1e9;
  mesh.name = 'msenv background';
  mesh.onBeforeRender = (_r, _s, camera: Camera) => {
    material.uniforms.msenvCameraWorld.value.copy(camera.matrixWorld);
    material.uniforms.msenvProjectionInverse.value.copy(camera.projectionMatrixInverse);
  };
  return mesh;
}
