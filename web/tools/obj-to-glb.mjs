// An OBJ mesh → world-space .glb prepared the way msenv's scene loader
// prepares it (crates/msenv-core/src/render/mesh.rs): area-weighted vertex
// normals where the file has none, spherical texture coordinates about the
// bounding-box centre where it has none (with the seam triangles' low-u
// corners duplicated at u + 1), then the object's model matrix (scale, then
// rotations about X, Y, Z, then translation; normals by the inverse
// transpose). A stand-in for what `msenv web` will write, so the bunny scene
// can be compared today; only OBJ files with v / f lines (like the bunny).

import { readFileSync } from 'node:fs';

export function objToMesh(path, { translate = [0, 0, 0], rotateDeg = [0, 0, 0], scale = [1, 1, 1] } = {}) {
  const pos = [];
  const tris = [];
  for (const line of readFileSync(path, 'utf8').split('\n')) {
    const t = line.trim().split(/\s+/);
    if (t[0] === 'v') pos.push([+t[1], +t[2], +t[3]]);
    else if (t[0] === 'f') {
      const ix = t.slice(1).map((s) => {
        const i = parseInt(s.split('/')[0], 10);
        return i < 0 ? pos.length + i : i - 1;
      });
      for (let k = 1; k + 1 < ix.length; k++) tris.push([ix[0], ix[k], ix[k + 1]]);
    }
  }
  const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const norm = (a, def) => {
    const l = Math.hypot(...a);
    return l > 0 && Number.isFinite(l) ? a.map((x) => x / l) : def;
  };
  const acc = pos.map(() => [0, 0, 0]);
  for (const t of tris) {
    const [a, b, c] = t.map((i) => pos[i]);
    const f = cross(sub(b, a), sub(c, a));
    for (const i of t) for (let k = 0; k < 3; k++) acc[i][k] += f[k];
  }
  const nrm = acc.map((v) => norm(v, [0, 1, 0]));
  const lo = [0, 1, 2].map((k) => Math.min(...pos.map((p) => p[k])));
  const hi = [0, 1, 2].map((k) => Math.max(...pos.map((p) => p[k])));
  const c = lo.map((l, k) => 0.5 * (l + hi[k]));
  const uv = pos.map((p) => {
    const d = norm(sub(p, c), [0, 1, 0]);
    return [0.5 + Math.atan2(d[0], -d[2]) / (2 * Math.PI), Math.acos(Math.min(1, Math.max(-1, d[1]))) / Math.PI];
  });
  for (const t of tris) {
    const us = t.map((i) => uv[i][0]);
    if (Math.max(...us) - Math.min(...us) <= 0.5) continue;
    for (let k = 0; k < 3; k++) {
      const i = t[k];
      if (uv[i][0] < 0.5) {
        pos.push(pos[i]);
        nrm.push(nrm[i]);
        uv.push([uv[i][0] + 1, uv[i][1]]);
        t[k] = pos.length - 1;
      }
    }
  }
  // Model matrix M = T · Rz · Ry · Rx · S.
  const r = rotateDeg.map((d) => (d * Math.PI) / 180);
  const rx = (v) => [v[0], Math.cos(r[0]) * v[1] - Math.sin(r[0]) * v[2], Math.sin(r[0]) * v[1] + Math.cos(r[0]) * v[2]];
  const ry = (v) => [Math.cos(r[1]) * v[0] + Math.sin(r[1]) * v[2], v[1], -Math.sin(r[1]) * v[0] + Math.cos(r[1]) * v[2]];
  const rz = (v) => [Math.cos(r[2]) * v[0] - Math.sin(r[2]) * v[1], Math.sin(r[2]) * v[0] + Math.cos(r[2]) * v[1], v[2]];
  const rot = (v) => rz(ry(rx(v)));
  const wp = pos.map((p) => rot(p.map((x, k) => x * scale[k])).map((x, k) => x + translate[k]));
  // Inverse transpose of R·S is R·S⁻¹.
  const wn = nrm.map((n) => norm(rot(n.map((x, k) => x / scale[k])), [0, 1, 0]));
  return {
    positions: Float32Array.from(wp.flat()),
    normals: Float32Array.from(wn.flat()),
    uvs: Float32Array.from(uv.flat()),
    indices: Uint32Array.from(tris.flat()),
  };
}
