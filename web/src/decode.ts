// Texel decoding on the CPU (for tests, tools and the float32 fallback).
// The GPU never needs this: WebGL2 samples all four formats natively.

import type { ParsedKtx2 } from './ktx2.js';

const f32 = new Float32Array(1);
const u32 = new Uint32Array(f32.buffer);

/** IEEE binary16 bits → number. */
export function halfToFloat(h: number): number {
  const s = h & 0x8000 ? -1 : 1;
  const e = (h >> 10) & 0x1f;
  const m = h & 0x3ff;
  if (e === 0) return s * m * 2 ** -24;
  if (e === 31) return m ? NaN : s * Infinity;
  return s * (1 + m / 1024) * 2 ** (e - 15);
}

/** Unsigned float of `mbits` mantissa bits and a 5-bit exponent (bias 15). */
function ufloat(bits: number, mbits: number): number {
  const e = bits >>> mbits;
  const m = bits & ((1 << mbits) - 1);
  if (e === 0) return (m / (1 << mbits)) * 2 ** -14;
  if (e === 31) return m ? NaN : Infinity;
  return (1 + m / (1 << mbits)) * 2 ** (e - 15);
}

/** E5B9G9R9_UFLOAT_PACK32 → [r, g, b]. */
export function decodeRgb9e5(v: number): [number, number, number] {
  const scale = 2 ** ((v >>> 27) - 15 - 9);
  return [(v & 0x1ff) * scale, ((v >>> 9) & 0x1ff) * scale, ((v >>> 18) & 0x1ff) * scale];
}

/** B10G11R11_UFLOAT_PACK32 → [r, g, b] (R in the low 11 bits). */
export function decodeB10g11r11(v: number): [number, number, number] {
  return [ufloat(v & 0x7ff, 6), ufloat((v >>> 11) & 0x7ff, 6), ufloat((v >>> 22) & 0x3ff, 5)];
}

/** Level k of a parsed file as linear RGB, 3 floats per texel, in file order. */
export function decodeLevel(f: ParsedKtx2, k: number): Float32Array {
  const level = f.levels[k];
  const bytes = level.data;
  const dv = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const count = bytes.byteLength / f.texelBytes;
  const out = new Float32Array(count * 3);
  for (let i = 0; i < count; i++) {
    const at = i * f.texelBytes;
    let rgb: [number, number, number];
    switch (f.format) {
      case 'rgba16f':
        rgb = [halfToFloat(dv.getUint16(at, true)), halfToFloat(dv.getUint16(at + 2, true)), halfToFloat(dv.getUint16(at + 4, true))];
        break;
      case 'rgba32f':
        rgb = [dv.getFloat32(at, true), dv.getFloat32(at + 4, true), dv.getFloat32(at + 8, true)];
        break;
      case 'rgb9e5':
        rgb = decodeRgb9e5(dv.getUint32(at, true));
        break;
      case 'b10g11r11':
        rgb = decodeB10g11r11(dv.getUint32(at, true));
        break;
    }
    out[3 * i] = rgb[0];
    out[3 * i + 1] = rgb[1];
    out[3 * i + 2] = rgb[2];
  }
  return out;
}

/** number → IEEE binary16 bits, round to nearest even (for the float32 fallback). */
export function floatToHalf(x: number): number {
  f32[0] = x;
  const b = u32[0];
  const sign = (b >>> 16) & 0x8000;
  const e = (b >>> 23) & 0xff;
  let m = b & 0x7fffff;
  if (e === 0xff) return sign | 0x7c00 | (m ? 0x200 : 0);
  let exp = e - 127 + 15;
  if (exp >= 31) return sign | 0x7c00;
  if (exp <= 0) {
    if (exp < -10) return sign;
    m |= 0x800000;
    const shift = 14 - exp;
    let h = m >>> shift;
    const rem = m & ((1 << shift) - 1);
    const half = 1 << (shift - 1);
    if (rem > half || (rem === half && h & 1)) h++;
    return sign | h;
  }
  let h = (exp << 10) | (m >>> 13);
  const rem = m & 0x1fff;
  if (rem > 0x1000 || (rem === 0x1000 && h & 1)) h++;
  return sign | h;
}
