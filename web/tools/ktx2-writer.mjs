// A minimal KTX2 writer for synthetic test maps (RGBA32F only): a cube chain
// whose texels the test chooses (face orientation tests) with msenv-style
// metadata. Real maps come from `msenv bake`.

function pad(n, a) {
  return (n + a - 1) & ~(a - 1);
}

function dfdRgba32f() {
  const d = new DataView(new ArrayBuffer(4 + 24 + 16 * 4));
  d.setUint32(0, 92, true);
  d.setUint32(4, 0, true);
  d.setUint16(8, 2, true);
  d.setUint16(10, 88, true);
  d.setUint8(12, 1); // RGBSDA
  d.setUint8(13, 1); // BT709
  d.setUint8(14, 1); // linear
  d.setUint8(20, 16); // bytesPlane0
  [0, 1, 2, 15].forEach((ch, k) => {
    const o = 28 + 16 * k;
    d.setUint16(o, 32 * k, true);
    d.setUint8(o + 2, 31);
    d.setUint8(o + 3, ch | 0xc0);
    d.setUint32(o + 8, 0xbf800000, true);
    d.setUint32(o + 12, 0x3f800000, true);
  });
  return new Uint8Array(d.buffer);
}

function kv(key, value) {
  const body = new TextEncoder().encode(`${key}\0${value}\0`);
  const out = new Uint8Array(pad(4 + body.length, 4));
  new DataView(out.buffer).setUint32(0, body.length, true);
  out.set(body, 4);
  return out;
}

/**
 * levels[k]: Float32Array of 6·F_k²·4 floats (faces +X, −X, +Y, −Y, +Z, −Z; row 0 first).
 * Returns the bytes of an RGBA32F cube-map KTX2 with msenv metadata.
 */
export function writeCubeRgba32f(size, levels, { sMax = 1024, ratio = 4 } = {}) {
  const meta = {
    msenv: 'test',
    layout: 'cube',
    format: 'rgba32f',
    shininess: { function: 'cube', s_max: sMax, ratio, levels: levels.length, level_shininess: levels.map((_, k) => sMax / ratio ** k) },
  };
  const kvd = [kv('KTXorientation', 'rd'), kv('KTXwriter', 'msenv-three test'), kv('msenv', JSON.stringify(meta))];
  const kvdLen = kvd.reduce((a, b) => a + b.length, 0);
  const dfd = dfdRgba32f();
  const indexEnd = 80 + 24 * levels.length;
  const dfdOff = indexEnd;
  const kvdOff = dfdOff + dfd.length;
  let at = kvdOff + kvdLen;
  const offsets = [];
  for (let k = levels.length - 1; k >= 0; k--) {
    at = pad(at, 16);
    offsets[k] = at;
    at += levels[k].byteLength;
  }
  const out = new Uint8Array(at);
  const dv = new DataView(out.buffer);
  out.set([0xab, 0x4b, 0x54, 0x58, 0x20, 0x32, 0x30, 0xbb, 0x0d, 0x0a, 0x1a, 0x0a]);
  [109, 4, size, size, 0, 0, 6, levels.length, 0, dfdOff, dfd.length, kvdOff, kvdLen].forEach((v, i) => dv.setUint32(12 + 4 * i, v, true));
  levels.forEach((l, k) => {
    const p = 80 + 24 * k;
    dv.setUint32(p, offsets[k], true);
    dv.setUint32(p + 8, l.byteLength, true);
    dv.setUint32(p + 16, l.byteLength, true);
    out.set(new Uint8Array(l.buffer, l.byteOffset, l.byteLength), offsets[k]);
  });
  out.set(dfd, dfdOff);
  let p = kvdOff;
  for (const e of kvd) {
    out.set(e, p);
    p += e.length;
  }
  return out;
}
