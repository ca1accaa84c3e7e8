// msenv-three: msenv's multi-scale environment maps in three.js.
export { parseKtx2, validateKtx2, Ktx2Error, VK_FORMAT } from './ktx2.js';
export type { ParsedKtx2, Ktx2Level, MapFormat } from './ktx2.js';
export { parseMsenvMeta } from './meta.js';
export type { MsenvMeta, CubeShininess, VolumeShininess } from './meta.js';
export { decodeLevel, halfToFloat, floatToHalf, decodeRgb9e5, decodeB10g11r11 } from './decode.js';
export { createCubeTexture, createVolumeTexture } from './textures.js';
export type { TextureOptions } from './textures.js';
export { parseMsenvMap, MsenvMapLoader } from './loader.js';
export type { MsenvMap } from './loader.js';
export { MSENV_FORMULAS_GLSL, MSENV_DISPLAY_GLSL, cubeUniformValues, volumeUniformValues, shininessFromGrey } from './formulas.js';
export { MsenvMaterial, MsenvBackgroundMaterial, createMsenvBackground } from './material.js';
export type { MsenvMaterialParameters, OutputMode, Rgb } from './material.js';
export { shininessTexture, decodeShininessImage, loadShininessTexture } from './shininess.js';
export { parseWebScene, SCENE_FORMAT_VERSION } from './scene.js';
export type { WebScene, SceneCamera, SceneEnvironment, SceneObject, SceneMaterial, SceneShininessMap } from './scene.js';
export { parseRadianceHdr, decodeRadianceHdr } from './panorama.js';
