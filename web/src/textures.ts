// three.js textures from a parsed msenv map.
//
// Added by hand because three's KTX2Loader (r187) lacks it: for an
// uncompressed cube map KTX2Loader builds a 2-D DataTexture holding all six
// faces, not a CubeTexture, so here the six faces of every level become a
// CubeTexture with user mipmaps (three's layout for those: `image` holds the
// six level-0 faces as DataTextures, `mipmaps[j].image[i]` face i of level
// j + 1). The volume becomes a Data3DTexture as KTX2Loader would make it,
// but with the trilinear clamp-to-edge sampling the README prescribes
// (KTX2Loader sets Nearest).
//
// Formats: RGBA16F → HalfFloatType; RGBA32F → FloatType (linear filtering
// needs OES_texture_float_linear; without it the texels are converted to
// half floats, since an unfilterable float texture samples as black);
// E5B9G9R9 and B10G11R11 → three's UnsignedInt5999Type / UnsignedInt101111Type
// with RGBFormat, i.e. WebGL2's RGB9_E5 and R11F_G11F_B10F, which are
// filterable in core WebGL2, so no decoding is needed. Face order and
// orientation: the files hold Vulkan's +X, −X, +Y, −Y, +Z, −Z with row 0
// first, which is exactly GL's TEXTURE_CUBE_MAP_POSITIVE_X + i with
// UNPACK_FLIP_Y false (three's CubeTexture default), so the shader samples
// with the world direction itself (no x-flip: that is only in three's own
// envMap chunk, which this package does not use).

import {
  ClampToEdgeWrapping,
  CubeTexture,
  Data3DTexture,
  DataTexture,
  FloatType,
  HalfFloatType,
  LinearFilter,
  LinearMipmapLinearFilter,
  LinearSRGBColorSpace,
  RGBAFormat,
  RGBFormat,
  UnsignedInt101111Type,
  UnsignedInt5999Type,
  type TextureDataType,
  type PixelFormat,
} from 'three';
import { floatToHalf } from './decode.js';
import type { ParsedKtx2 } from './ktx2.js';

export interface TextureOptions {
  /**
   * Whether the context can filter 32-bit float textures linearly
   * (`renderer.extensions.has('OES_texture_float_linear')`). Default true.
   * When false, RGBA32F maps are uploaded as half floats.
   */
  floatLinear?: boolean;
}

type Texels = Uint16Array | Float32Array | Uint32Array;

function texelView(f: ParsedKtx2, data: Uint8Array, floatLinear: boolean): { array: Texels; format: PixelFormat; type: TextureDataType } {
  const buf = data.buffer;
  const off = data.byteOffset;
  switch (f.format) {
    case 'rgba16f':
      return { array: new Uint16Array(buf, off, data.byteLength / 2), format: RGBAFormat, type: HalfFloatType };
    case 'rgba32f': {
      const a = new Float32Array(buf, off, data.byteLength / 4);
      if (floatLinear) return { array: a, format: RGBAFormat, type: FloatType };
      const h = new Uint16Array(a.length);
      for (let i = 0; i < a.length; i++) h[i] = floatToHalf(a[i]);
      return { array: h, format: RGBAFormat, type: HalfFloatType };
    }
    case 'rgb9e5':
      return { array: new Uint32Array(buf, off, data.byteLength / 4), format: RGBFormat, type: UnsignedInt5999Type };
    case 'b10g11r11':
      return { array: new Uint32Array(buf, off, data.byteLength / 4), format: RGBFormat, type: UnsignedInt101111Type };
  }
}

/** The cube chain as a CubeTexture with its mip levels (sample with textureLod). */
export function createCubeTexture(f: ParsedKtx2, opts: TextureOptions = {}): CubeTexture {
  if (f.faces !== 6) throw new Error('createCubeTexture: the file is not a cube map');
  const floatLinear = opts.floatLinear ?? true;
  let format: PixelFormat = RGBAFormat;
  let type: TextureDataType = HalfFloatType;
  const faceTextures = f.levels.map((level) => {
    const { array, format: fm, type: ty } = texelView(f, level.data, floatLinear);
    format = fm;
    type = ty;
    const per = array.length / 6;
    return Array.from({ length: 6 }, (_, i) => {
      const t = new DataTexture(array.subarray(i * per, (i + 1) * per), level.width, level.height, fm, ty);
      t.flipY = false;
      return t;
    });
  });
  const tex = new CubeTexture(faceTextures[0]);
  // three's uncompressed-cube mipmaps: each entry carries `image`, the six
  // faces of one level below the base.
  tex.mipmaps = faceTextures.slice(1).map((faces) => ({ image: faces })) as unknown as CubeTexture['mipmaps'];
  tex.format = format;
  tex.type = type;
  tex.flipY = false;
  tex.generateMipmaps = false;
  tex.minFilter = f.levels.length > 1 ? LinearMipmapLinearFilter : LinearFilter;
  tex.magFilter = LinearFilter;
  tex.wrapS = ClampToEdgeWrapping;
  tex.wrapT = ClampToEdgeWrapping;
  tex.colorSpace = LinearSRGBColorSpace;
  tex.unpackAlignment = 4;
  tex.name = 'msenv cube';
  tex.needsUpdate = true;
  return tex;
}

/** The volume as a Data3DTexture (trilinear, clamp to edge). */
export function createVolumeTexture(f: ParsedKtx2, opts: TextureOptions = {}): Data3DTexture {
  if (f.depth === 0) throw new Error('createVolumeTexture: the file is not a 3-D texture');
  const { array, format, type } = texelView(f, f.levels[0].data, opts.floatLinear ?? true);
  const tex = new Data3DTexture(array, f.width, f.height, f.depth);
  tex.format = format;
  tex.type = type;
  tex.minFilter = LinearFilter;
  tex.magFilter = LinearFilter;
  tex.wrapS = ClampToEdgeWrapping;
  tex.wrapT = ClampToEdgeWrapping;
  tex.wrapR = ClampToEdgeWrapping;
  tex.generateMipmaps = false;
  tex.flipY = false;
  tex.unpackAlignment = 4;
  tex.colorSpace = LinearSRGBColorSpace;
  tex.name = 'msenv volume';
  tex.needsUpdate = true;
  return tex;
}
