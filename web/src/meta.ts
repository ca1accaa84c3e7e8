// msenv's JSON metadata (KTX2 key "msenv"): the layout and the shininess
// mapping a shader needs to sample the map. Field names follow the Rust
// writer (crates/msenv-io/src/meta.rs); only what a renderer needs is
// required, the rest is kept in `raw`.

export interface CubeShininess {
  kind: 'cube';
  /** Shininess of level 0. */
  sMax: number;
  /** Level k holds s_max / ratio^k. */
  ratio: number;
  levels: number;
  /** The shininess of every level as msenv wrote it. */
  levelShininess: number[];
}

export interface VolumeShininess {
  kind: 'volume';
  /** Shininess at radius 1 (the outer shell). */
  sMax: number;
  /** Radius of s = 1. */
  rhoMin: number;
  /** g(s): "log" = ln s / ln s_max, "sqrt" = (√s − 1)/(√s_max − 1). */
  radius: 'log' | 'sqrt';
}

export type MsenvMeta =
  | { layout: 'cube'; shininess: CubeShininess; format: string; version: string; raw: Record<string, unknown> }
  | { layout: 'volume'; shininess: VolumeShininess; format: string; version: string; raw: Record<string, unknown> };

type Fail = (message: string) => Error;

function finite(o: Record<string, unknown>, key: string, fail: Fail): number {
  const v = o[key];
  if (typeof v !== 'number' || !Number.isFinite(v)) throw fail(`msenv metadata: shininess.${key} is missing or not a finite number`);
  return v;
}

/** Parses and checks the JSON text of the "msenv" key. */
export function parseMsenvMeta(json: string, fail: Fail = (m) => new Error(m)): MsenvMeta {
  let raw: unknown;
  try {
    raw = JSON.parse(json);
  } catch (e) {
    throw fail(`msenv metadata is not valid JSON (${(e as Error).message})`);
  }
  if (typeof raw !== 'object' || raw === null || Array.isArray(raw)) throw fail('msenv metadata is not a JSON object');
  const o = raw as Record<string, unknown>;
  const sh = o.shininess;
  if (typeof sh !== 'object' || sh === null) throw fail('msenv metadata has no "shininess" object');
  const s = sh as Record<string, unknown>;
  const format = typeof o.format === 'string' ? o.format : '';
  const version = typeof o.msenv === 'string' ? o.msenv : '';
  if (o.layout === 'cube') {
    const sMax = finite(s, 's_max', fail);
    const ratio = finite(s, 'ratio', fail);
    const levels = finite(s, 'levels', fail);
    if (!(sMax > 0)) throw fail(`msenv metadata: s_max ${sMax} must be positive`);
    if (!(ratio > 1)) throw fail(`msenv metadata: ratio ${ratio} must be greater than 1`);
    if (!Number.isInteger(levels) || levels < 1) throw fail(`msenv metadata: levels ${levels} must be a positive integer`);
    const ls = Array.isArray(s.level_shininess) ? (s.level_shininess as unknown[]) : [];
    if (ls.length !== levels || ls.some((x) => typeof x !== 'number' || !Number.isFinite(x))) {
      throw fail(`msenv metadata: level_shininess must hold ${levels} finite numbers`);
    }
    return { layout: 'cube', shininess: { kind: 'cube', sMax, ratio, levels, levelShininess: ls as number[] }, format, version, raw: o };
  }
  if (o.layout === 'volume') {
    const sMax = finite(s, 's_max', fail);
    const rhoMin = finite(s, 'rho_min', fail);
    if (!(sMax > 1)) throw fail(`msenv metadata: s_max ${sMax} must be greater than 1`);
    if (!(rhoMin >= 0 && rhoMin < 1)) throw fail(`msenv metadata: rho_min ${rhoMin} must lie in [0, 1)`);
    const g = s.g;
    if (g !== 'log' && g !== 'sqrt') throw fail(`msenv metadata: radius function g is ${JSON.stringify(g)}; expected "log" or "sqrt"`);
    return { layout: 'volume', shininess: { kind: 'volume', sMax, rhoMin, radius: g }, format, version, raw: o };
  }
  throw fail(`msenv metadata: layout is ${JSON.stringify(o.layout)}; expected "cube" or "volume"`);
}
