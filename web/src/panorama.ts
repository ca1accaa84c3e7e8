// The source panorama as a background: a Radiance .hdr lat-long image, kept
// as 32-bit floats and sampled by hand in the shader (bilinear, texel
// centres, u wrapping, v clamped), as `msenv render` draws a panorama
// environment behind the objects.
//
// Decoded here rather than with three's HDRLoader, which (r187) decodes a
// mantissa m as m/255·2^(e−128) where the format, and the `image` crate msenv
// reads it with, define m·2^(e−136), and which returns a truncated file's
// image without an error.

import { ClampToEdgeWrapping, DataTexture, FloatType, NearestFilter, NoColorSpace, RGBAFormat } from 'three';

const MAX_PIXELS = 2 ** 27; // msenv's default --max-pixels (one 16K lat-long)

function fail(m: string): never {
  throw new Error(`Radiance HDR: ${m}`);
}

/** Decodes a Radiance RGBE file (flat or run-length) to RGBA floats, row 0 at the top. */
export function decodeRadianceHdr(buffer: ArrayBuffer | ArrayBufferView): { width: number; height: number; data: Float32Array } {
  const b = buffer instanceof ArrayBuffer ? new Uint8Array(buffer) : new Uint8Array(buffer.buffer, buffer.byteOffset, buffer.byteLength);
  let p = 0;
  const line = (): string => {
    const end = b.indexOf(0x0a, p);
    if (end < 0 || end - p > 4096) fail('header is cut short');
    const s = String.fromCharCode(...b.subarray(p, end));
    p = end + 1;
    return s;
  };
  const magic = line();
  if (!/^#\?(RADIANCE|RGBE)/.test(magic)) fail('not a Radiance file (no "#?RADIANCE" line)');
  let format = '';
  for (;;) {
    const l = line();
    if (l === '') break;
    const m = /^FORMAT=(.*)$/.exec(l);
    if (m) format = m[1].trim();
  }
  if (format && format !== '32-bit_rle_rgbe') fail(`FORMAT=${format} is not supported (only 32-bit_rle_rgbe)`);
  const size = /^-Y (\d+) \+X (\d+)$/.exec(line().trim());
  if (!size) fail('only the standard "-Y H +X W" orientation is supported');
  const h = Number(size[1]);
  const w = Number(size[2]);
  if (!(w > 0 && h > 0) || w * h > MAX_PIXELS) fail(`image size ${w}×${h} is empty or too large`);
  const rgbe = new Uint8Array(w * h * 4);
  const row = new Uint8Array(w * 4);
  for (let y = 0; y < h; y++) {
    const left = b.length - p;
    if (left < 4) fail(`truncated at scanline ${y} of ${h}`);
    if (w >= 8 && w < 32768 && b[p] === 2 && b[p + 1] === 2 && (b[p + 2] & 0x80) === 0) {
      // New run-length encoding: four channel planes, each in runs.
      if (((b[p + 2] << 8) | b[p + 3]) !== w) fail(`scanline ${y}: length does not match the width ${w}`);
      p += 4;
      for (let c = 0; c < 4; c++) {
        let x = 0;
        while (x < w) {
          if (p >= b.length) fail(`truncated at scanline ${y} of ${h}`);
          let n = b[p++];
          if (n > 128) {
            n -= 128;
            if (p >= b.length) fail(`truncated at scanline ${y} of ${h}`);
            if (x + n > w) fail(`scanline ${y}: bad run`);
            const v = b[p++];
            for (let k = 0; k < n; k++) row[4 * (x++) + c] = v;
          } else {
            if (n === 0 || x + n > w) fail(`scanline ${y}: bad run`);
            if (p + n > b.length) fail(`truncated at scanline ${y} of ${h}`);
            for (let k = 0; k < n; k++) row[4 * (x++) + c] = b[p++];
          }
        }
      }
      rgbe.set(row, y * w * 4);
    } else {
      // Flat pixels (old-style runs, 1,1,1,n, are not supported).
      if (left < w * 4) fail(`truncated at scanline ${y} of ${h}`);
      for (let x = 0; x < w; x++) {
        if (b[p + 4 * x] === 1 && b[p + 4 * x + 1] === 1 && b[p + 4 * x + 2] === 1) fail('old-style run-length encoding is not supported');
      }
      rgbe.set(b.subarray(p, p + w * 4), y * w * 4);
      p += w * 4;
    }
  }
  const data = new Float32Array(w * h * 4);
  for (let i = 0; i < w * h; i++) {
    const e = rgbe[4 * i + 3];
    const s = e === 0 ? 0 : 2 ** (e - 136);
    data[4 * i] = rgbe[4 * i] * s;
    data[4 * i + 1] = rgbe[4 * i + 1] * s;
    data[4 * i + 2] = rgbe[4 * i + 2] * s;
    data[4 * i + 3] = 1;
  }
  return { width: w, height: h, data };
}

/** A Radiance .hdr lat-long panorama as an RGBA32F texture (nearest; the shader filters). */
export function parseRadianceHdr(buffer: ArrayBuffer | ArrayBufferView): DataTexture {
  const { width, height, data } = decodeRadianceHdr(buffer);
  const t = new DataTexture(data, width, height, RGBAFormat, FloatType);
  t.minFilter = NearestFilter;
  t.magFilter = NearestFilter;
  t.wrapS = ClampToEdgeWrapping;
  t.wrapT = ClampToEdgeWrapping;
  t.generateMipmaps = false;
  t.flipY = false;
  t.colorSpace = NoColorSpace;
  t.name = 'msenv panorama';
  t.needsUpdate = true;
  return t;
}
