// scene.json: what `msenv web` writes beside the viewer (format in
// web/INTEGRATION.md). Parsed and checked here; every error names the key.

export interface SceneCamera {
  kind: 'perspective' | 'orthographic';
  position: [number, number, number];
  target: [number, number, number];
  up: [number, number, number];
  /** Perspective: vertical field of view, degrees. */
  fovYDeg: number;
  /** Orthographic: height of the view in world units. */
  viewHeight: number;
  width: number;
  height: number;
}

export interface SceneShininessMap {
  file: string;
  min: number;
  max: number;
}

export interface SceneMaterial {
  kd: [number, number, number];
  ks: [number, number, number];
  shininess: number;
  shininessMap: SceneShininessMap | null;
}

export interface SceneObject {
  mesh: string;
  material: SceneMaterial;
}

export interface SceneEnvironment {
  cube: string | null;
  volume: string | null;
  /** The source panorama (Radiance .hdr, lat-long) shown behind the objects, or null (the map at s_max). */
  background: string | null;
  /** The layout shown first. */
  layout: 'cube' | 'volume';
  rotationDeg: number;
  exposure: number;
}

export interface WebScene {
  camera: SceneCamera;
  environment: SceneEnvironment;
  objects: SceneObject[];
}

export const SCENE_FORMAT_VERSION = 1;

class SceneError extends Error {
  constructor(m: string) {
    super(`scene.json: ${m}`);
    this.name = 'SceneError';
  }
}

type Obj = Record<string, unknown>;

function obj(v: unknown, key: string): Obj {
  if (typeof v !== 'object' || v === null || Array.isArray(v)) throw new SceneError(`${key} must be an object`);
  return v as Obj;
}

function num(o: Obj, key: string, path: string, def?: number): number {
  const v = o[key];
  if (v === undefined && def !== undefined) return def;
  if (typeof v !== 'number' || !Number.isFinite(v)) throw new SceneError(`${path}.${key} must be a finite number`);
  return v;
}

function vec3(o: Obj, key: string, path: string, def?: [number, number, number]): [number, number, number] {
  const v = o[key];
  if (v === undefined && def) return def;
  if (typeof v === 'number' && Number.isFinite(v)) return [v, v, v];
  if (!Array.isArray(v) || v.length !== 3 || v.some((x) => typeof x !== 'number' || !Number.isFinite(x))) {
    throw new SceneError(`${path}.${key} must be an array of 3 finite numbers`);
  }
  return [v[0], v[1], v[2]];
}

function str(o: Obj, key: string, path: string): string {
  const v = o[key];
  if (typeof v !== 'string' || v === '') throw new SceneError(`${path}.${key} must be a non-empty string`);
  return v;
}

const KNOWN: Record<string, string[]> = {
  '': ['msenv_web', 'camera', 'environment', 'objects'],
  camera: ['kind', 'position', 'target', 'up', 'fov_y_deg', 'view_height', 'width', 'height'],
  environment: ['cube', 'volume', 'background', 'layout', 'rotation_deg', 'exposure'],
  object: ['mesh', 'material'],
  material: ['kd', 'ks', 'shininess', 'shininess_map'],
  shininess_map: ['file', 'min', 'max'],
};

function noUnknown(o: Obj, kind: string, path: string): void {
  for (const k of Object.keys(o)) if (!KNOWN[kind].includes(k)) throw new SceneError(`unknown key ${path ? `${path}.` : ''}${k}`);
}

/** Checks a parsed scene.json and fills in the defaults. */
export function parseWebScene(json: unknown): WebScene {
  const root = obj(json, 'the file');
  noUnknown(root, '', '');
  const version = root.msenv_web;
  if (version !== SCENE_FORMAT_VERSION) throw new SceneError(`msenv_web must be ${SCENE_FORMAT_VERSION} (this viewer's format), got ${JSON.stringify(version)}`);

  const c = obj(root.camera, 'camera');
  noUnknown(c, 'camera', 'camera');
  const kind = c.kind ?? 'perspective';
  if (kind !== 'perspective' && kind !== 'orthographic') throw new SceneError('camera.kind must be "perspective" or "orthographic"');
  const width = num(c, 'width', 'camera', 640);
  const height = num(c, 'height', 'camera', 480);
  if (!Number.isInteger(width) || !Number.isInteger(height) || width < 1 || height < 1 || width > 8192 || height > 8192) {
    throw new SceneError('camera.width and camera.height must be integers in 1…8192');
  }
  const camera: SceneCamera = {
    kind,
    position: vec3(c, 'position', 'camera'),
    target: vec3(c, 'target', 'camera', [0, 0, 0]),
    up: vec3(c, 'up', 'camera', [0, 1, 0]),
    fovYDeg: kind === 'perspective' ? num(c, 'fov_y_deg', 'camera', 40) : 40,
    viewHeight: kind === 'orthographic' ? num(c, 'view_height', 'camera') : 2,
    width,
    height,
  };
  if (camera.fovYDeg <= 0 || camera.fovYDeg >= 180) throw new SceneError('camera.fov_y_deg must lie in (0, 180)');
  if (camera.viewHeight <= 0) throw new SceneError('camera.view_height must be positive');

  const e = obj(root.environment, 'environment');
  noUnknown(e, 'environment', 'environment');
  const file = (k: string) => (e[k] === undefined || e[k] === null ? null : str(e, k, 'environment'));
  const cube = file('cube');
  const volume = file('volume');
  if (!cube && !volume) throw new SceneError('environment needs a "cube" or a "volume" map (.ktx2)');
  const layout = e.layout ?? (volume ? 'volume' : 'cube');
  if (layout !== 'cube' && layout !== 'volume') throw new SceneError('environment.layout must be "cube" or "volume"');
  if (!(layout === 'cube' ? cube : volume)) throw new SceneError(`environment.layout is "${layout}" but no ${layout} map is given`);
  const exposure = num(e, 'exposure', 'environment', 1);
  if (!(exposure > 0)) throw new SceneError('environment.exposure must be positive');
  const background = file('background');
  if (background && !/\.hdr$/i.test(background)) throw new SceneError('environment.background must be a Radiance .hdr lat-long panorama');
  const environment: SceneEnvironment = { cube, volume, background, layout, rotationDeg: num(e, 'rotation_deg', 'environment', 0), exposure };

  if (!Array.isArray(root.objects)) throw new SceneError('objects must be an array');
  const objects = root.objects.map((raw, i): SceneObject => {
    const path = `objects[${i}]`;
    const o = obj(raw, path);
    noUnknown(o, 'object', path);
    const m = o.material === undefined ? {} : obj(o.material, `${path}.material`);
    const mp = `${path}.material`;
    noUnknown(m, 'material', mp);
    let shininessMap: SceneShininessMap | null = null;
    if (m.shininess_map !== undefined && m.shininess_map !== null) {
      const sm = obj(m.shininess_map, `${mp}.shininess_map`);
      noUnknown(sm, 'shininess_map', `${mp}.shininess_map`);
      shininessMap = { file: str(sm, 'file', `${mp}.shininess_map`), min: num(sm, 'min', `${mp}.shininess_map`), max: num(sm, 'max', `${mp}.shininess_map`) };
      if (!(shininessMap.min > 0 && shininessMap.max >= shininessMap.min)) throw new SceneError(`${mp}.shininess_map needs 0 < min ≤ max`);
    }
    const shininess = num(m, 'shininess', mp, 200);
    if (shininess < 0) throw new SceneError(`${mp}.shininess must not be negative`);
    return {
      mesh: str(o, 'mesh', path),
      material: { kd: vec3(m, 'kd', mp, [0.05, 0.05, 0.05]), ks: vec3(m, 'ks', mp, [0.9, 0.9, 0.9]), shininess, shininessMap },
    };
  });
  return { camera, environment, objects };
}
