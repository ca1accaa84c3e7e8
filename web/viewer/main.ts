// The static viewer: reads scene.json beside the page (or ?scene=URL), shows
// the objects under the scene's msenv maps. ?fixed=1 renders exactly the
// scene camera once (no controls), then sets window.__msenvReady = true.

import {
  Box3,
  DoubleSide,
  MeshBasicMaterial,
  Group,
  Mesh,
  NoToneMapping,
  OrthographicCamera,
  PerspectiveCamera,
  Scene,
  SRGBColorSpace,
  Sphere,
  Vector3,
  WebGLRenderer,
  type BufferGeometry,
  type Object3D,
  type Texture,
} from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { createMsenvBackground, MsenvBackgroundMaterial, MsenvMaterial } from '../src/material.js';
import { parseMsenvMap, type MsenvMap } from '../src/loader.js';
import { decodeShininessImage, loadShininessTexture } from '../src/shininess.js';
import { parseWebScene, type SceneMaterial, type WebScene } from '../src/scene.js';
import { parseRadianceHdr } from '../src/panorama.js';

declare global {
  interface Window {
    __msenvReady?: boolean;
    __msenv?: unknown;
  }
}

const params = new URLSearchParams(location.search);
const fixed = params.get('fixed') === '1';
const sceneUrl = new URL(params.get('scene') ?? 'scene.json', location.href);
const $ = <T extends HTMLElement>(id: string) => document.getElementById(id) as T;

function showError(e: unknown): void {
  const el = $('error');
  el.style.display = 'block';
  el.textContent += `${e instanceof Error ? e.message : String(e)}\n`;
  console.error(e);
}
window.addEventListener('error', (e) => showError(e.error ?? e.message));
window.addEventListener('unhandledrejection', (e) => showError(e.reason));

async function fetchBytes(url: URL): Promise<ArrayBuffer> {
  const r = await fetch(url);
  if (!r.ok) throw new Error(`${url.pathname}: HTTP ${r.status}`);
  return r.arrayBuffer();
}

const gltfLoader = new GLTFLoader();

function parseGlb(buf: ArrayBuffer, name: string): Promise<Group> {
  return new Promise((resolve, reject) =>
    gltfLoader.parse(buf, '', (g) => resolve(g.scene), (e: unknown) => reject(new Error(`${name}: ${(e as { message?: string }).message ?? String(e)}`))),
  );
}

interface LoadedObject {
  root: Object3D;
  material: MsenvMaterial;
}

class Viewer {
  renderer: WebGLRenderer;
  scene = new Scene();
  camera: PerspectiveCamera | OrthographicCamera;
  controls: OrbitControls | null = null;
  maps: { cube: MsenvMap | null; volume: MsenvMap | null } = { cube: null, volume: null };
  layout: 'cube' | 'volume';
  background: MsenvBackgroundMaterial;
  objects: LoadedObject[] = [];
  baseExposure: number;
  exposureStops = 0;
  rotationDeg: number;
  useShininessMap = true;
  dirty = true;
  /** Counts models added (scene objects and dropped .glb files). */
  modelsLoaded = 0;
  frameMs: number[] = [];
  lastFrame = 0;

  constructor(public def: WebScene) {
    const cam = def.camera;
    this.layout = def.environment.layout;
    this.baseExposure = def.environment.exposure;
    this.rotationDeg = def.environment.rotationDeg;
    this.renderer = new WebGLRenderer({ antialias: false, powerPreference: 'high-performance' });
    this.renderer.setPixelRatio(fixed ? 1 : window.devicePixelRatio);
    this.renderer.outputColorSpace = SRGBColorSpace;
    this.renderer.toneMapping = NoToneMapping;
    document.body.prepend(this.renderer.domElement);
    const aspect = cam.width / cam.height;
    if (cam.kind === 'perspective') {
      this.camera = new PerspectiveCamera(cam.fovYDeg, aspect, 0.01, 100);
    } else {
      const hh = cam.viewHeight / 2;
      this.camera = new OrthographicCamera(-hh * aspect, hh * aspect, hh, -hh, 0.01, 100);
    }
    this.camera.position.set(...cam.position);
    this.camera.up.set(...cam.up);
    this.camera.lookAt(new Vector3(...cam.target));
    this.background = new MsenvBackgroundMaterial({ output: 'msenv' });
    this.scene.add(createMsenvBackground(this.background));
    this.resize();
    if (!fixed) {
      this.controls = new OrbitControls(this.camera, this.renderer.domElement);
      this.controls.target.set(...cam.target);
      this.controls.update();
      this.controls.addEventListener('change', () => this.requestRender());
      window.addEventListener('resize', () => this.resize());
    }
  }

  resize(): void {
    const cam = this.def.camera;
    const [w, h] = fixed ? [cam.width, cam.height] : [window.innerWidth, window.innerHeight];
    this.renderer.setSize(w, h);
    const aspect = w / h;
    if (this.camera instanceof PerspectiveCamera) {
      this.camera.aspect = aspect;
    } else {
      const hh = cam.viewHeight / 2;
      Object.assign(this.camera, { left: -hh * aspect, right: hh * aspect, top: hh, bottom: -hh });
    }
    this.camera.updateProjectionMatrix();
    this.requestRender();
  }

  /** Back to the scene's camera. */
  resetView(): void {
    const cam = this.def.camera;
    this.camera.position.set(...cam.position);
    this.camera.up.set(...cam.up);
    this.camera.zoom = 1;
    this.camera.lookAt(new Vector3(...cam.target));
    this.camera.updateProjectionMatrix();
    if (this.controls) {
      this.controls.target.set(...cam.target);
      this.controls.update();
    }
    this.requestRender();
  }

  requestRender(): void {
    this.dirty = true;
  }

  get map(): MsenvMap | null {
    return this.maps[this.layout];
  }

  applyEnvironment(): void {
    const exposure = this.baseExposure * 2 ** this.exposureStops;
    for (const m of [this.background, ...this.objects.map((o) => o.material)]) {
      m.map = this.map;
      m.exposure = exposure;
      m.envRotationDeg = this.rotationDeg;
    }
    for (const o of this.objects) o.material.useShininessMap = this.useShininessMap;
    this.requestRender();
  }

  setMap(map: MsenvMap): void {
    this.maps[map.layout]?.dispose();
    this.maps[map.layout] = map;
    this.layout = map.layout;
    this.applyEnvironment();
  }

  setLayout(l: 'cube' | 'volume'): void {
    if (!this.maps[l]) throw new Error(`no ${l} map loaded`);
    this.layout = l;
    this.applyEnvironment();
  }

  async makeMaterial(m: SceneMaterial, base: URL): Promise<MsenvMaterial> {
    let tex: Texture | null = null;
    if (m.shininessMap) tex = await loadShininessTexture(new URL(m.shininessMap.file, base).href);
    const mat = new MsenvMaterial({ kd: m.kd, ks: m.ks, shininess: m.shininess, shininessMap: tex, output: 'msenv' });
    if (m.shininessMap) mat.setShininessRange(m.shininessMap.min, m.shininessMap.max);
    return mat;
  }

  addObject(root: Object3D, material: MsenvMaterial): void {
    root.traverse((o) => {
      const mesh = o as Mesh;
      if (!mesh.isMesh) return;
      const g = mesh.geometry as BufferGeometry;
      if (!g.getAttribute('normal')) g.computeVertexNormals();
      mesh.material = material;
    });
    this.scene.add(root);
    this.objects.push({ root, material });
    this.modelsLoaded++;
  }

  clearObjects(): void {
    for (const o of this.objects) {
      this.scene.remove(o.root);
      o.root.traverse((x) => (x as Mesh).geometry?.dispose());
      o.material.dispose();
    }
    this.objects = [];
  }

  /** Near and far planes enclosing the objects (as msenv's clip_range). */
  updateClip(): void {
    const box = new Box3();
    for (const o of this.objects) box.expandByObject(o.root);
    if (box.isEmpty()) return;
    const s = box.getBoundingSphere(new Sphere());
    const f = new Vector3();
    this.camera.getWorldDirection(f);
    const z = s.center.clone().sub(this.camera.position).dot(f);
    const span = Math.max(2 * s.radius, 1e-3);
    const far = z + s.radius + 0.01 * span + 1e-3;
    const near = this.camera instanceof PerspectiveCamera ? Math.max(z - s.radius - 0.01 * span, far * 1e-4) : z - s.radius - 0.01 * span - 1e-3;
    if (this.camera.near !== near || this.camera.far !== far) {
      this.camera.near = near;
      this.camera.far = far;
      this.camera.updateProjectionMatrix();
    }
  }

  render(): void {
    this.updateClip();
    this.renderer.render(this.scene, this.camera);
    this.dirty = false;
  }

  /** Renders one frame and returns its pixels, top row first, RGBA8, base64. */
  pixels(): { width: number; height: number; rgba: string } {
    this.render();
    const gl = this.renderer.getContext();
    const w = gl.drawingBufferWidth;
    const h = gl.drawingBufferHeight;
    const buf = new Uint8Array(w * h * 4);
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, buf);
    const flipped = new Uint8Array(buf.length);
    for (let y = 0; y < h; y++) flipped.set(buf.subarray((h - 1 - y) * w * 4, (h - y) * w * 4), y * w * 4);
    let bin = '';
    for (let i = 0; i < flipped.length; i += 0x8000) bin += String.fromCharCode(...flipped.subarray(i, i + 0x8000));
    return { width: w, height: h, rgba: btoa(bin) };
  }

  /** Coverage: objects white on black (the background hidden), as pixels(). */
  mask(): { width: number; height: number; rgba: string } {
    const bg = this.scene.children.find((c) => c.name === 'msenv background');
    if (bg) bg.visible = false;
    this.scene.overrideMaterial = new MeshBasicMaterial({ color: 0xffffff, side: DoubleSide });
    try {
      return this.pixels();
    } finally {
      this.scene.overrideMaterial.dispose();
      this.scene.overrideMaterial = null;
      if (bg) bg.visible = true;
      this.render();
    }
  }

  /** Renders n frames, each waited for (1-pixel read-back), and returns ms per frame. */
  bench(n: number): { min: number; median: number; mean: number; frames: number[] } {
    const gl = this.renderer.getContext();
    const px = new Uint8Array(4);
    const times: number[] = [];
    this.render();
    gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
    for (let i = 0; i < n; i++) {
      this.rotationDeg += 0.5; // a changing frame, as when orbiting
      this.applyEnvironment();
      const t0 = performance.now();
      this.render();
      gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
      times.push(performance.now() - t0);
    }
    const sorted = [...times].sort((a, b) => a - b);
    return { min: sorted[0], median: sorted[Math.floor(n / 2)], mean: times.reduce((a, b) => a + b, 0) / n, frames: times };
  }

  loop(): void {
    const tick = (t: number) => {
      if (this.dirty) {
        const t0 = performance.now();
        this.render();
        this.frameMs.push(performance.now() - t0);
        if (this.frameMs.length > 30) this.frameMs.shift();
        if (t - this.lastFrame > 250) {
          this.lastFrame = t;
          updateStatus(this);
        }
      }
      requestAnimationFrame(tick);
    };
    requestAnimationFrame(tick);
  }
}

function updateStatus(v: Viewer): void {
  const m = v.map;
  const ms = v.frameMs.length ? v.frameMs.reduce((a, b) => a + b, 0) / v.frameMs.length : 0;
  const desc = m
    ? `${m.layout} ${m.file.width}${m.layout === 'volume' ? `³` : `² × ${m.file.levels.length} levels`} ${m.file.format}`
    : 'no map';
  $('status').textContent = `${desc}\nexposure ${(v.baseExposure * 2 ** v.exposureStops).toPrecision(3)}\nCPU submit ${ms.toFixed(1)} ms/frame`;
}

function setupUi(v: Viewer): void {
  const layout = $<HTMLSelectElement>('layout');
  const refreshLayouts = () => {
    layout.innerHTML = '';
    for (const l of ['volume', 'cube'] as const) {
      if (!v.maps[l]) continue;
      const o = document.createElement('option');
      o.value = l;
      o.textContent = l;
      layout.append(o);
    }
    layout.value = v.layout;
    updateStatus(v);
  };
  refreshLayouts();
  layout.addEventListener('change', () => {
    v.setLayout(layout.value as 'cube' | 'volume');
    updateStatus(v);
  });
  const exposure = $<HTMLInputElement>('exposure');
  exposure.addEventListener('input', () => {
    v.exposureStops = Number(exposure.value);
    v.applyEnvironment();
    updateStatus(v);
  });
  const rotation = $<HTMLInputElement>('rotation');
  rotation.value = String(((v.rotationDeg % 360) + 360) % 360);
  rotation.addEventListener('input', () => {
    v.rotationDeg = Number(rotation.value);
    v.applyEnvironment();
  });
  const shinmap = $<HTMLInputElement>('shinmap');
  shinmap.addEventListener('change', () => {
    v.useShininessMap = shinmap.checked;
    v.applyEnvironment();
  });
  const shininess = $<HTMLInputElement>('shininess');
  const sMax = () => v.map?.meta.shininess.sMax ?? 2048;
  shininess.addEventListener('input', () => {
    // log scale 1 … s_max
    const s = Math.pow(sMax(), Number(shininess.value));
    for (const o of v.objects) o.material.shininess = s;
    v.requestRender();
  });

  const s0 = v.objects[0]?.material.shininess ?? 200;
  shininess.value = String(Math.min(1, Math.max(0, Math.log(Math.max(s0, 1)) / Math.log(sMax()))));

  // Keys, as in `msenv view`: L layout, T texture, R reset view, +/− exposure, [ ] rotate.
  window.addEventListener('keydown', (e) => {
    if (e.target instanceof HTMLInputElement || e.target instanceof HTMLSelectElement) return;
    const input = (el: HTMLInputElement, value: number) => {
      el.value = String(value);
      el.dispatchEvent(new Event('input'));
    };
    if (e.key === 'l' || e.key === 'L') {
      const other = v.layout === 'cube' ? 'volume' : 'cube';
      if (v.maps[other]) {
        v.setLayout(other);
        layout.value = other;
        updateStatus(v);
      }
    } else if (e.key === 't' || e.key === 'T') {
      shinmap.checked = !shinmap.checked;
      shinmap.dispatchEvent(new Event('change'));
    } else if (e.key === 'r' || e.key === 'R') {
      v.resetView();
    } else if (e.key === '+' || e.key === '=') input(exposure, Number(exposure.value) + 0.5);
    else if (e.key === '-') input(exposure, Number(exposure.value) - 0.5);
    else if (e.key === ']') input(rotation, (Number(rotation.value) + 10) % 360);
    else if (e.key === '[') input(rotation, (Number(rotation.value) + 350) % 360);
  });

  // Drop a .ktx2 (map) or a .glb (model) anywhere on the page.
  const body = document.body;
  body.addEventListener('dragover', (e) => {
    e.preventDefault();
    body.classList.add('dragging');
  });
  body.addEventListener('dragleave', () => body.classList.remove('dragging'));
  body.addEventListener('drop', (e) => {
    e.preventDefault();
    body.classList.remove('dragging');
    const files = [...(e.dataTransfer?.files ?? [])];
    (async () => {
      for (const f of files) await dropFile(v, f);
      refreshLayouts();
    })().catch(showError);
  });
}

async function dropFile(v: Viewer, f: File): Promise<void> {
  const name = f.name.toLowerCase();
  if (name.endsWith('.ktx2')) {
    let map: MsenvMap;
    try {
      map = parseMsenvMap(await f.arrayBuffer(), { floatLinear: v.renderer.extensions.has('OES_texture_float_linear') });
    } catch (e) {
      throw new Error(`${f.name}: ${(e as Error).message}`);
    }
    v.setMap(map);
  } else if (name.endsWith('.glb')) {
    const root = await parseGlb(await f.arrayBuffer(), f.name);
    const keep = v.objects[0]?.material;
    const material = keep ? (keep.clone() as MsenvMaterial) : new MsenvMaterial({ output: 'msenv' });
    v.clearObjects();
    v.addObject(root, material);
    v.applyEnvironment();
  } else if (name.endsWith('.png') || name.endsWith('.jpg') || name.endsWith('.jpeg')) {
    const tex = await decodeShininessImage(await f.arrayBuffer());
    for (const o of v.objects) o.material.shininessMap = tex;
    v.requestRender();
  } else {
    throw new Error(`${f.name}: drop a .ktx2 map, a .glb model or a shininess .png`);
  }
}

async function main(): Promise<void> {
  if (fixed) document.body.classList.add('fixed');
  const r = await fetch(sceneUrl);
  if (!r.ok) throw new Error(`${sceneUrl.pathname}: HTTP ${r.status}`);
  let json: unknown;
  try {
    json = await r.json();
  } catch (e) {
    throw new Error(`scene.json: not valid JSON (${(e as Error).message})`);
  }
  const def = parseWebScene(json);
  const v = new Viewer(def);
  const floatLinear = v.renderer.extensions.has('OES_texture_float_linear');
  const env = def.environment;
  const loadMap = async (file: string | null, want: 'cube' | 'volume') => {
    if (!file) return;
    const url = new URL(file, sceneUrl);
    let map: MsenvMap;
    try {
      map = parseMsenvMap(await fetchBytes(url), { floatLinear });
    } catch (e) {
      throw new Error(`${file}: ${(e as Error).message}`);
    }
    if (map.layout !== want) throw new Error(`scene.json: environment.${want} names ${file}, which holds a ${map.layout} map`);
    v.maps[want] = map;
  };
  const loadObject = async (i: number) => {
    const o = def.objects[i];
    const [root, material] = await Promise.all([parseGlb(await fetchBytes(new URL(o.mesh, sceneUrl)), o.mesh), v.makeMaterial(o.material, sceneUrl)]);
    return { root, material };
  };
  const loadBackground = async (file: string | null) => {
    if (!file) return;
    try {
      v.background.panorama = parseRadianceHdr(await fetchBytes(new URL(file, sceneUrl)));
    } catch (e) {
      throw new Error(`${file}: ${(e as Error).message}`);
    }
  };
  const [, , , loaded] = await Promise.all([loadBackground(env.background), loadMap(env.cube, 'cube'), loadMap(env.volume, 'volume'), Promise.all(def.objects.map((_, i) => loadObject(i)))]);
  for (const { root, material } of loaded) v.addObject(root, material);
  if (!v.maps[v.layout]) v.layout = v.maps.volume ? 'volume' : 'cube';
  v.applyEnvironment();
  setupUi(v);
  window.__msenv = {
    viewer: v,
    setLayout: (l: 'cube' | 'volume') => {
      v.setLayout(l);
      ($<HTMLSelectElement>('layout')).value = l;
      v.render();
    },
    pixels: () => v.pixels(),
    mask: () => v.mask(),
    bench: (n: number) => v.bench(n),
    info: () => ({
      layout: v.layout,
      maps: Object.fromEntries(Object.entries(v.maps).map(([k, m]) => [k, m && { width: m.file.width, levels: m.file.levels.length, format: m.file.format }])),
      objects: v.objects.length,
      modelsLoaded: v.modelsLoaded,
      floatLinear,
      renderer: v.renderer.getContext().getParameter(v.renderer.getContext().VERSION),
    }),
  };
  v.render();
  updateStatus(v);
  if (fixed) {
    // The first full frame is drawn; wait for it to reach the canvas.
    requestAnimationFrame(() => {
      window.__msenvReady = true;
    });
  } else {
    v.loop();
    window.__msenvReady = true;
  }
}

main().catch(showError);
