// Shininess textures: a grey image whose value g ∈ [0, 1] is read linearly
// (no sRGB decoding, no colour-profile conversion, no premultiplication),
// row 0 at v = 0 (glTF's and msenv's convention), bilinear, repeating, no
// mipmaps (msenv samples material textures that way).

import { LinearFilter, NoColorSpace, RepeatWrapping, Texture } from 'three';

/** Wraps decoded image data as a shininess texture. */
export function shininessTexture(image: TexImageSource | ImageBitmap): Texture {
  const t = new Texture(image as HTMLImageElement);
  t.flipY = false;
  t.premultiplyAlpha = false;
  t.colorSpace = NoColorSpace;
  t.generateMipmaps = false;
  t.minFilter = LinearFilter;
  t.magFilter = LinearFilter;
  t.wrapS = RepeatWrapping;
  t.wrapT = RepeatWrapping;
  t.name = 'msenv shininess';
  t.needsUpdate = true;
  return t;
}

/** Decodes PNG/JPEG bytes without any colour conversion. */
export async function decodeShininessImage(data: Blob | ArrayBuffer): Promise<Texture> {
  const blob = data instanceof Blob ? data : new Blob([data]);
  const bitmap = await createImageBitmap(blob, { imageOrientation: 'from-image', premultiplyAlpha: 'none', colorSpaceConversion: 'none' });
  return shininessTexture(bitmap);
}

/** Fetches and decodes a shininess texture. */
export async function loadShininessTexture(url: string): Promise<Texture> {
  const r = await fetch(url);
  if (!r.ok) throw new Error(`${url}: HTTP ${r.status}`);
  return decodeShininessImage(await r.blob());
}
