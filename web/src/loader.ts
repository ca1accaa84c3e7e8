// Loading an msenv map: bytes → validated KTX2 → metadata → three texture.

import { FileLoader, Loader, type CubeTexture, type Data3DTexture, type LoadingManager } from 'three';
import { Ktx2Error, parseKtx2, type ParsedKtx2 } from './ktx2.js';
import type { MsenvMeta } from './meta.js';
import { createCubeTexture, createVolumeTexture, type TextureOptions } from './textures.js';

export interface MsenvMap {
  layout: 'cube' | 'volume';
  meta: MsenvMeta;
  file: ParsedKtx2;
  /** CubeTexture (cube chain) or Data3DTexture (volume). */
  texture: CubeTexture | Data3DTexture;
  dispose(): void;
}

/**
 * Parses an msenv map from its bytes. Throws Ktx2Error when the file is not
 * a valid KTX2 map of msenv's formats or has no msenv metadata.
 */
export function parseMsenvMap(data: ArrayBuffer | ArrayBufferView, opts: TextureOptions = {}): MsenvMap {
  const file = parseKtx2(data);
  const meta = file.meta;
  if (!meta) throw new Ktx2Error('the file has no "msenv" metadata, so its shininess mapping is unknown');
  const texture = meta.layout === 'cube' ? createCubeTexture(file, opts) : createVolumeTexture(file, opts);
  return { layout: meta.layout, meta, file, texture, dispose: () => texture.dispose() };
}

/** A three.js loader for msenv's KTX2 maps: `await new MsenvMapLoader().loadAsync(url)`. */
export class MsenvMapLoader extends Loader<MsenvMap> {
  textureOptions: TextureOptions = {};

  constructor(manager?: LoadingManager) {
    super(manager);
  }

  /** Sets whether RGBA32F maps may stay 32-bit (see TextureOptions.floatLinear). */
  setFloatLinear(v: boolean): this {
    this.textureOptions = { ...this.textureOptions, floatLinear: v };
    return this;
  }

  load(url: string, onLoad?: (m: MsenvMap) => void, onProgress?: (e: ProgressEvent) => void, onError?: (e: unknown) => void): void {
    const loader = new FileLoader(this.manager);
    loader.setPath(this.path);
    loader.setResponseType('arraybuffer');
    loader.setRequestHeader(this.requestHeader);
    loader.setWithCredentials(this.withCredentials);
    loader.load(
      url,
      (buffer) => {
        let map: MsenvMap;
        try {
          map = parseMsenvMap(buffer as ArrayBuffer, this.textureOptions);
        } catch (e) {
          const err = e instanceof Error ? new Ktx2Error(`${url}: ${e.message.replace(/^KTX2: /, '')}`) : e;
          if (onError) onError(err);
          else console.error(err);
          this.manager.itemError(url);
          return;
        }
        onLoad?.(map);
      },
      onProgress,
      onError,
    );
  }
}
