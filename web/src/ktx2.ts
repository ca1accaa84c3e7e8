// KTX 2.0 container reading for msenv maps.
//
// The container itself is parsed by the `ktx-parse` package (`read`). What
// ktx-parse does not do, and this module adds by hand: it trusts every offset
// and length in the file, so a truncated or corrupt file makes it throw a
// bare RangeError from a typed-array constructor, or read garbage past the
// end of a section. `validateKtx2` therefore checks every offset, length and
// count against the file (and against the texture's size and format) before
// ktx-parse sees the bytes, and says in its error what is wrong and where.
// three's KTX2Loader is not used: it needs a renderer (`detectSupport`) even
// for uncompressed data, pulls in the Basis transcoder worker and zstd, and
// turns an uncompressed cube map into a 2-D DataTexture (see textures.ts).

import { read, type KTX2Container } from 'ktx-parse';
import { parseMsenvMeta, type MsenvMeta } from './meta.js';

/** The vkFormats msenv writes, with their texel size in bytes. */
export const VK_FORMAT = {
  R16G16B16A16_SFLOAT: 97,
  R32G32B32A32_SFLOAT: 109,
  B10G11R11_UFLOAT_PACK32: 122,
  E5B9G9R9_UFLOAT_PACK32: 123,
} as const;

export type MapFormat = 'rgba16f' | 'rgba32f' | 'b10g11r11' | 'rgb9e5';

interface FormatInfo {
  name: MapFormat;
  texelBytes: number;
  typeSize: number;
}

const FORMATS: Record<number, FormatInfo> = {
  97: { name: 'rgba16f', texelBytes: 8, typeSize: 2 },
  109: { name: 'rgba32f', texelBytes: 16, typeSize: 4 },
  122: { name: 'b10g11r11', texelBytes: 4, typeSize: 4 },
  123: { name: 'rgb9e5', texelBytes: 4, typeSize: 4 },
};

/** A KTX2 file that cannot be read; the message names the problem. */
export class Ktx2Error extends Error {
  constructor(message: string) {
    super(`KTX2: ${message}`);
    this.name = 'Ktx2Error';
  }
}

const IDENTIFIER = [0xab, 0x4b, 0x54, 0x58, 0x20, 0x32, 0x30, 0xbb, 0x0d, 0x0a, 0x1a, 0x0a];
const HEADER_BYTES = 80;
const LEVEL_INDEX_ENTRY = 24;

/** One mip level: its size and its raw texels (a private, aligned copy). */
export interface Ktx2Level {
  width: number;
  height: number;
  /** 0 for a 2-D (cube) level. */
  depth: number;
  /**
   * All faces (cube: +X, −X, +Y, −Y, +Z, −Z, face-major) or all slices: a
   * view into the input, 4-byte aligned in its buffer (copied when the
   * input's own alignment would not allow typed-array views).
   */
  data: Uint8Array;
}

export interface ParsedKtx2 {
  vkFormat: number;
  format: MapFormat;
  texelBytes: number;
  width: number;
  height: number;
  depth: number;
  faces: number;
  levels: Ktx2Level[];
  /** Text values (keys starting with "KTX" and "msenv") without their NUL. */
  text: Record<string, string>;
  /** msenv's metadata, or null when the file has no `msenv` key (a foreign file). */
  meta: MsenvMeta | null;
  /** ktx-parse's view of the container (its level views alias the input). */
  container: KTX2Container;
}

function u64(dv: DataView, at: number): number {
  const lo = dv.getUint32(at, true);
  const hi = dv.getUint32(at + 4, true);
  // Offsets above 2^53 cannot index anything we can hold; keep them as
  // "too big" rather than losing bits.
  return hi >= 0x200000 ? Number.MAX_SAFE_INTEGER : hi * 0x100000000 + lo;
}

/**
 * Checks the container against the file before anything is read from it.
 * Throws Ktx2Error naming the first problem found.
 */
export function validateKtx2(bytes: Uint8Array): void {
  const n = bytes.byteLength;
  if (n < IDENTIFIER.length || IDENTIFIER.some((b, i) => bytes[i] !== b)) {
    throw new Ktx2Error(`not a KTX2 file (bad identifier; ${n} bytes)`);
  }
  if (n < HEADER_BYTES) throw new Ktx2Error(`truncated header (${n} of ${HEADER_BYTES} bytes)`);
  const dv = new DataView(bytes.buffer, bytes.byteOffset, n);
  const h = (i: number) => dv.getUint32(12 + 4 * i, true);
  const [vkFormat, typeSize, width, height, depth, layers, faces, levelCount, scheme] = [h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8)];
  const fmt = FORMATS[vkFormat];
  if (!fmt) {
    throw new Ktx2Error(`vkFormat ${vkFormat} is not supported (msenv maps are 97 RGBA16F, 109 RGBA32F, 122 B10G11R11, 123 E5B9G9R9)`);
  }
  if (typeSize !== fmt.typeSize) throw new Ktx2Error(`typeSize ${typeSize} is wrong for vkFormat ${vkFormat} (expected ${fmt.typeSize})`);
  if (scheme !== 0) throw new Ktx2Error(`supercompression scheme ${scheme} is not supported (msenv maps are uncompressed)`);
  if (width === 0) throw new Ktx2Error('pixelWidth is 0');
  if (height === 0) throw new Ktx2Error('pixelHeight is 0 (1-D textures are not environment maps)');
  if (layers !== 0) throw new Ktx2Error(`layerCount is ${layers}; array textures are not supported`);
  if (faces !== 1 && faces !== 6) throw new Ktx2Error(`faceCount is ${faces}; must be 1 or 6`);
  if (faces === 6 && (width !== height || depth !== 0)) {
    throw new Ktx2Error(`a cube map must be square and 2-D, got ${width}×${height}×${depth}`);
  }
  if (faces === 1 && depth === 0) throw new Ktx2Error('neither a cube map (faceCount 6) nor a 3-D texture (pixelDepth > 0)');
  const maxDim = Math.max(width, height, depth);
  const fullChain = 32 - Math.clz32(maxDim);
  const nlev = Math.max(levelCount, 1);
  if (nlev > fullChain) throw new Ktx2Error(`levelCount ${levelCount} exceeds the ${fullChain} levels a ${maxDim}-texel texture can have`);
  const indexEnd = HEADER_BYTES + LEVEL_INDEX_ENTRY * nlev;
  if (indexEnd > n) throw new Ktx2Error(`truncated level index (${nlev} levels need ${indexEnd} bytes, the file has ${n})`);

  // Data format descriptor: one basic block whose samples fill it exactly.
  const dfdOff = dv.getUint32(48, true);
  const dfdLen = dv.getUint32(52, true);
  const kvdOff = dv.getUint32(56, true);
  const kvdLen = dv.getUint32(60, true);
  const sgdOff = u64(dv, 64);
  const sgdLen = u64(dv, 72);
  if (dfdOff + dfdLen > n) throw new Ktx2Error(`data format descriptor (${dfdLen} bytes at ${dfdOff}) lies outside the file (${n} bytes)`);
  if (dfdLen < 28) throw new Ktx2Error(`data format descriptor is ${dfdLen} bytes; a basic descriptor needs at least 28`);
  const dfdTotal = dv.getUint32(dfdOff, true);
  if (dfdTotal !== dfdLen) throw new Ktx2Error(`dfdTotalSize ${dfdTotal} differs from dfdByteLength ${dfdLen}`);
  const vendorType = dv.getUint32(dfdOff + 4, true);
  if (vendorType !== 0) throw new Ktx2Error(`data format descriptor is not a Khronos basic descriptor (vendor/type word ${vendorType})`);
  const blockSize = dv.getUint16(dfdOff + 10, true);
  if (blockSize < 24 || (blockSize - 24) % 16 !== 0 || 4 + blockSize > dfdLen) {
    throw new Ktx2Error(`descriptorBlockSize ${blockSize} does not fit a ${dfdLen}-byte descriptor of 16-byte samples`);
  }
  const bytesPlane0 = bytes[dfdOff + 4 + 16];
  if (bytesPlane0 !== fmt.texelBytes) {
    throw new Ktx2Error(`descriptor says ${bytesPlane0} bytes per texel, vkFormat ${vkFormat} has ${fmt.texelBytes}`);
  }

  // Key/value data: every entry, its key's NUL and its padding inside the section.
  if (kvdOff + kvdLen > n) throw new Ktx2Error(`key/value data (${kvdLen} bytes at ${kvdOff}) lies outside the file (${n} bytes)`);
  let p = 0;
  while (p < kvdLen) {
    if (p + 4 > kvdLen) throw new Ktx2Error(`key/value entry at byte ${kvdOff + p} is cut short`);
    const len = dv.getUint32(kvdOff + p, true);
    if (len === 0 || p + 4 + len > kvdLen) throw new Ktx2Error(`key/value entry at byte ${kvdOff + p} (${len} bytes) runs past the key/value data`);
    const entry = bytes.subarray(kvdOff + p + 4, kvdOff + p + 4 + len);
    if (entry.indexOf(0) < 0) throw new Ktx2Error(`key/value entry at byte ${kvdOff + p} has no NUL after its key`);
    p += 4 + len;
    p = (p + 3) & ~3;
  }
  if (sgdLen !== 0) throw new Ktx2Error(`supercompression global data (${sgdLen} bytes at ${sgdOff}) in an uncompressed file`);

  // Levels: inside the file, aligned, exactly the bytes their size needs.
  const align = fmt.texelBytes % 4 === 0 ? fmt.texelBytes : 4;
  for (let k = 0; k < nlev; k++) {
    const at = HEADER_BYTES + LEVEL_INDEX_ENTRY * k;
    const off = u64(dv, at);
    const len = u64(dv, at + 8);
    const ulen = u64(dv, at + 16);
    if (len !== ulen) throw new Ktx2Error(`level ${k}: byteLength ${len} ≠ uncompressedByteLength ${ulen} in an uncompressed file`);
    const dim = (v: number) => Math.max(1, v >>> k);
    const expect = dim(width) * dim(height) * (depth === 0 ? 1 : dim(depth)) * faces * fmt.texelBytes;
    if (len !== expect) throw new Ktx2Error(`level ${k}: ${len} bytes, but ${expect} expected for its size and format`);
    if (off + len > n) throw new Ktx2Error(`level ${k} (${len} bytes at offset ${off}) lies outside the file (${n} bytes)`);
    if (off % align !== 0) throw new Ktx2Error(`level ${k} offset ${off} is not a multiple of ${align}`);
    if (off < indexEnd) throw new Ktx2Error(`level ${k} (at offset ${off}) overlaps the header and level index`);
  }
}

const decoder = new TextDecoder('utf-8', { fatal: false });

function toBytes(data: ArrayBuffer | ArrayBufferView): Uint8Array {
  if (data instanceof Uint8Array) return data;
  if (ArrayBuffer.isView(data)) return new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
  if (data instanceof ArrayBuffer) return new Uint8Array(data);
  throw new Ktx2Error('input is not an ArrayBuffer or a typed array');
}

/**
 * Validates and parses a KTX2 file of one of msenv's formats (a cube map
 * with its mip chain, or a 3-D texture). Throws Ktx2Error on any problem.
 */
export function parseKtx2(data: ArrayBuffer | ArrayBufferView): ParsedKtx2 {
  const bytes = toBytes(data);
  validateKtx2(bytes);
  let container: KTX2Container;
  try {
    container = read(bytes);
  } catch (e) {
    // Not expected after validation; reported rather than passed on bare.
    throw new Ktx2Error(`ktx-parse could not read the container: ${(e as Error).message}`);
  }
  const fmt = FORMATS[container.vkFormat];
  const text: Record<string, string> = {};
  for (const [key, value] of Object.entries(container.keyValue)) {
    if (typeof value === 'string') text[key] = value;
    else if (key === 'msenv') {
      // ktx-parse decodes only keys starting with "KTX"; msenv's value is
      // UTF-8 JSON with a trailing NUL.
      let end = value.length;
      while (end > 0 && value[end - 1] === 0) end--;
      text[key] = decoder.decode(value.subarray(0, end));
    }
  }
  const levels: Ktx2Level[] = container.levels.map((l, k) => {
    // Offsets are validated to be multiples of the texel size within the
    // file; the input may itself sit at any offset of its buffer.
    const data = l.levelData.byteOffset % 4 === 0 ? l.levelData : l.levelData.slice();
    l.levelData = data;
    return {
      width: Math.max(1, container.pixelWidth >>> k),
      height: Math.max(1, container.pixelHeight >>> k),
      depth: container.pixelDepth === 0 ? 0 : Math.max(1, container.pixelDepth >>> k),
      data,
    };
  });
  const meta = text.msenv === undefined ? null : parseMsenvMeta(text.msenv, (m) => new Ktx2Error(m));
  const parsed: ParsedKtx2 = {
    vkFormat: container.vkFormat,
    format: fmt.name,
    texelBytes: fmt.texelBytes,
    width: container.pixelWidth,
    height: container.pixelHeight,
    depth: container.pixelDepth,
    faces: container.faceCount,
    levels,
    text,
    meta,
    container,
  };
  if (meta) checkMetaAgainstFile(parsed, meta);
  return parsed;
}

function checkMetaAgainstFile(f: ParsedKtx2, meta: MsenvMeta): void {
  if (meta.layout === 'cube') {
    if (f.faces !== 6) throw new Ktx2Error(`msenv metadata says "cube" but the file has faceCount ${f.faces}`);
    if (meta.shininess.levels !== f.levels.length) {
      throw new Ktx2Error(`msenv metadata says ${meta.shininess.levels} levels, the file has ${f.levels.length}`);
    }
  } else {
    if (f.depth === 0) throw new Ktx2Error('msenv metadata says "volume" but the file is not a 3-D texture');
    if (f.width !== f.height || f.width !== f.depth) throw new Ktx2Error(`a volume must be cubic, got ${f.width}×${f.height}×${f.depth}`);
    if (f.levels.length !== 1) throw new Ktx2Error(`a volume has one level, the file has ${f.levels.length}`);
  }
}
