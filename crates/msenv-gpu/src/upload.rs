//! Uploads: the map's textures (volume or cube chain, f16), float textures
//! for materials and the lat-long background, RGB → RGBA texel bytes.

use crate::Gpu;
use crate::shader;
use msenv_core::image::Image;
use msenv_core::ibl::{IblChain, IblVolume};
use msenv_core::layout::{CubeChain, Volume};
use msenv_core::render::split_sum::DfgTable;
use msenv_core::render::material::Texture;
use msenv_core::sharp::SharpLadder;
use wgpu::util::DeviceExt;

/// What the renderer samples: the multi-scale map (indexed by shininess
/// for the Phong models, by roughness for the split sum) and the background.
#[derive(Clone, Copy)]
pub enum MapRef<'a> {
    Volume(&'a Volume),
    Cube(&'a CubeChain),
    /// The GGX volume indexed by roughness (the split sum's specular map).
    GgxVolume(&'a IblVolume),
    /// The GGX cube chain read at `lod(r)`.
    GgxCube(&'a IblChain),
}

impl MapRef<'_> {
    /// Whether the map is a cube (the renderer needs seamless cube filtering).
    pub fn is_cube(&self) -> bool {
        matches!(self, MapRef::Cube(_) | MapRef::GgxCube(_))
    }
    /// Whether the map is indexed by roughness (a GGX map).
    pub fn is_ggx(&self) -> bool {
        matches!(self, MapRef::GgxVolume(_) | MapRef::GgxCube(_))
    }
    /// The largest texture side it uploads, and whether that side is 3-D.
    pub(crate) fn side(&self) -> (u32, bool) {
        match self {
            MapRef::Volume(v) => (v.size as u32, true),
            MapRef::GgxVolume(v) => (v.size as u32, true),
            MapRef::Cube(c) => (c.size as u32, false),
            MapRef::GgxCube(c) => (c.size as u32, false),
        }
    }
}

/// The split sum's inputs (`msenv_core::render::split_sum::SplitSum`):
/// the GGX map, the Lambertian irradiance cube and the DFG table.
pub struct SplitSumRef<'a> {
    pub specular: MapRef<'a>,
    /// The GGX volume's sharp ladder (read below its `r_top`); `None` for a
    /// chain, or to blend the mirror into the volume's sharpest shell.
    pub sharp: Option<&'a SharpLadder>,
    pub irradiance: &'a IblChain,
    pub dfg: &'a DfgTable,
}

/// `map.gpu()`: the renderer's view of a map of either layout.
pub trait AsMapRef {
    fn gpu(&self) -> MapRef<'_>;
}

impl AsMapRef for msenv_core::layout::Map {
    fn gpu(&self) -> MapRef<'_> {
        MapRef::from(self)
    }
}

impl<'a> From<&'a msenv_core::layout::Map> for MapRef<'a> {
    fn from(m: &'a msenv_core::layout::Map) -> Self {
        match m {
            msenv_core::layout::Map::Volume(v) => MapRef::Volume(v),
            msenv_core::layout::Map::Cube(c) => MapRef::Cube(c),
        }
    }
}

pub enum BackgroundRef<'a> {
    LatLong(&'a Image),
    /// The map itself at this shininess (its sharpest).
    Map(f64),
}

/// The map's textures: (volume view, cube view, layout code, map params, radius kind).
pub(crate) fn map_textures(gpu: &Gpu, map: MapRef) -> (wgpu::TextureView, wgpu::TextureView, u32, [f32; 4], u32) {
    let dev = &gpu.device;
    // An f16 RGBA 3-D texture of n³ voxels.
    let volume_tex = |dev: &wgpu::Device, n: u32, data: &[[f32; 3]], label: &str| {
        dev.create_texture_with_data(
            &gpu.queue,
            &wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d { width: n, height: n, depth_or_array_layers: n },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D3,
                format: wgpu::TextureFormat::Rgba16Float,
                usage: wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            },
            wgpu::util::TextureDataOrder::LayerMajor,
            &f16_rgba(data),
        )
    };
    let cube_tex = |_: &wgpu::Device, size: u32, levels: &[Vec<[f32; 3]>], label: &str| cube_texture(gpu, size, levels, label);
    let cube_view = |t: &wgpu::Texture| {
        t.create_view(&wgpu::TextureViewDescriptor { label: Some("map: cube view"), dimension: Some(wgpu::TextureViewDimension::Cube), ..Default::default() })
    };
    let volume = |size: usize, data: &[[f32; 3]], label: &str, params: [f32; 4], kind: u32| {
        let t = volume_tex(dev, size as u32, data, label);
        let c = cube_tex(dev, 1, &[vec![[0.0; 3]; 6]], "map: unused cube");
        (t.create_view(&Default::default()), cube_view(&c), shader::LAYOUT_VOLUME, params, kind)
    };
    let cube = |size: usize, levels: &[Vec<[f32; 3]>], label: &str, params: [f32; 4], kind: u32| {
        let t = cube_tex(dev, size as u32, levels, label);
        let d = volume_tex(dev, 1, &[[0.0; 3]], "map: unused volume");
        (d.create_view(&Default::default()), cube_view(&t), shader::LAYOUT_CUBE, params, kind)
    };
    match map {
        MapRef::Volume(v) => volume(v.size, &v.data, "map: volume", [v.map.s_max as f32, v.map.rho_min as f32, 0.0, 0.0], v.map.kind.code()),
        MapRef::Cube(c) => cube(c.size, &c.levels, "map: cube chain", [c.map.s_max as f32, c.map.ratio as f32, c.map.levels as f32, 0.0], 0),
        // The split sum's lookup_rough reads (r_min, ρ_min) and the radius
        // kind, or the level count and the roughness mapping.
        MapRef::GgxVolume(v) => volume(v.size, &v.data, "map: ggx volume", [v.radius.r_min as f32, v.radius.rho_min as f32, 0.0, 0.0], v.radius.kind.code()),
        MapRef::GgxCube(c) => cube(c.size, &c.levels, "map: ggx cube chain", [c.levels.len() as f32, 0.0, 0.0, 0.0], c.mapping.code()),
    }
}

/// The sharp ladder's layers as an f16 RGBA 2-D array texture (read by
/// hand, `textureLoad`), and the globals' `sharp` parameters (r_first,
/// r_top, layers, 0); for none a 1-texel stand-in and r_top = 0.
pub(crate) fn sharp_texture(gpu: &Gpu, ladder: Option<&SharpLadder>) -> (wgpu::TextureView, [f32; 4]) {
    let (w, h, layers, params) = match ladder {
        Some(l) if !l.layers.is_empty() => {
            let s = l.schedule;
            (l.layers[0].width, l.layers[0].height, l.layers.len(), [s.r_first as f32, s.r_top as f32, l.layers.len() as f32, 0.0])
        }
        _ => (1, 1, 1, [0.0; 4]),
    };
    let mut bytes = Vec::with_capacity(w * h * layers * 8);
    match ladder {
        // Clamped to f16's largest value: layer 0 is nearly the panorama, and
        // a sun above 65504 would be +∞ there (∞·0 is NaN in the mirror's blend).
        Some(l) if !l.layers.is_empty() => l.layers.iter().for_each(|im| {
            let clamped: Vec<[f32; 3]> = im.data.iter().map(|p| p.map(|v| v.min(half::f16::MAX.to_f32()))).collect();
            bytes.extend(f16_rgba(&clamped))
        }),
        _ => bytes.extend(f16_rgba(&[[0.0; 3]])),
    }
    let t = gpu.device.create_texture_with_data(
        &gpu.queue,
        &wgpu::TextureDescriptor {
            label: Some("map: sharp ladder"),
            size: wgpu::Extent3d { width: w as u32, height: h as u32, depth_or_array_layers: layers as u32 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba16Float,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        },
        wgpu::util::TextureDataOrder::LayerMajor,
        &bytes,
    );
    let view = t.create_view(&wgpu::TextureViewDescriptor { label: Some("map: sharp ladder view"), dimension: Some(wgpu::TextureViewDimension::D2Array), ..Default::default() });
    (view, params)
}

/// The model's textures: for the split sum its irradiance cube (f16, one
/// level) and DFG table; for the Phong models a 1-texel stand-in cube and
/// the horizon table (`render::horizon`), or 1-texel stand-ins for it where
/// `horizon` is false (the prefilterable model reads none: a plain render
/// does not pay the table's one-time 0.27 s). Tables are f32, read by
/// hand-written bilinear.
pub(crate) fn model_textures(gpu: &Gpu, ss: Option<(&IblChain, &DfgTable)>, horizon: bool) -> [wgpu::TextureView; 3] {
    let unused = || rgba_f32_texture(gpu, "model: unused", 1, 1, &[[0.0; 4]]);
    let (size, faces, table, table2) = match ss {
        Some((irr, dfg)) => (irr.size, irr.levels[0].clone(), float_texture(gpu, "model: DFG table", dfg.size, dfg.size, &dfg.data), unused()),
        None if !horizon => (1, vec![[0.0; 3]; 6], unused(), unused()),
        None => {
            // The horizon table's eight channels as two RGBA textures.
            let horizon = msenv_core::render::horizon::HorizonTable::standard();
            let half = |k: usize| -> Vec<[f32; 4]> { horizon.data.iter().map(|v| [v[k], v[k + 1], v[k + 2], v[k + 3]]).collect() };
            let n = horizon.size;
            (1, vec![[0.0; 3]; 6], rgba_f32_texture(gpu, "model: horizon table, factors and bends", n, n, &half(0)), rgba_f32_texture(gpu, "model: horizon table, spreads", n, n, &half(4)))
        }
    };
    let t = cube_texture(gpu, size as u32, &[faces], "model: irradiance cube");
    let irr = t.create_view(&wgpu::TextureViewDescriptor { label: Some("model: irradiance view"), dimension: Some(wgpu::TextureViewDimension::Cube), ..Default::default() });
    [irr, table, table2]
}

/// An f16 RGBA cube texture with a mip chain (level k: `levels[k]`, six
/// faces of `max(1, size >> k)`², face-major).
fn cube_texture(gpu: &Gpu, size: u32, levels: &[Vec<[f32; 3]>], label: &str) -> wgpu::Texture {
    let mut bytes = vec![];
    // MipMajor order: level 0 all faces, level 1 all faces, …
    for lv in levels {
        bytes.extend(f16_rgba(lv));
    }
    gpu.device.create_texture_with_data(
        &gpu.queue,
        &wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d { width: size, height: size, depth_or_array_layers: 6 },
            mip_level_count: levels.len() as u32,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba16Float,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        },
        wgpu::util::TextureDataOrder::MipMajor,
        &bytes,
    )
}

pub(crate) fn float_texture(gpu: &Gpu, label: &str, im_w: usize, im_h: usize, data: &[[f32; 3]]) -> wgpu::TextureView {
    let rgba: Vec<[f32; 4]> = data.iter().map(|p| [p[0], p[1], p[2], 1.0]).collect();
    rgba_f32_texture(gpu, label, im_w, im_h, &rgba)
}

/// An RGBA32F 2-D texture of four channels per texel.
pub(crate) fn rgba_f32_texture(gpu: &Gpu, label: &str, im_w: usize, im_h: usize, data: &[[f32; 4]]) -> wgpu::TextureView {
    gpu.device
        .create_texture_with_data(
            &gpu.queue,
            &wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d { width: im_w as u32, height: im_h as u32, depth_or_array_layers: 1 },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: wgpu::TextureFormat::Rgba32Float,
                usage: wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            },
            wgpu::util::TextureDataOrder::LayerMajor,
            bytemuck::cast_slice(data),
        )
        .create_view(&Default::default())
}

/// The background's view, mode and shininess.
pub(crate) fn background_view(gpu: &Gpu, background: BackgroundRef) -> (wgpu::TextureView, u32, f64) {
    match background {
        BackgroundRef::LatLong(im) => (float_texture(gpu, "background: lat-long", im.width, im.height, &im.data), shader::BACKGROUND_LATLONG, 0.0),
        BackgroundRef::Map(s) => (float_texture(gpu, "background: unused", 1, 1, &[[0.0; 3]]), shader::BACKGROUND_MAP, s),
    }
}

/// RGB → RGBA (alpha 1) texel bytes, each channel written by `put`.
fn rgba_bytes<const N: usize>(data: &[[f32; 3]], put: impl Fn(f32) -> [u8; N]) -> Vec<u8> {
    let mut out = Vec::with_capacity(data.len() * 4 * N);
    for p in data {
        for v in [p[0], p[1], p[2], 1.0] {
            out.extend_from_slice(&put(v));
        }
    }
    out
}

pub(crate) fn f16_rgba(data: &[[f32; 3]]) -> Vec<u8> {
    rgba_bytes(data, |v| half::f16::from_f32(v).to_le_bytes())
}

/// A 1×1 black texture, bound where a material has a constant.
pub(crate) fn one_texel() -> Texture {
    Texture { width: 1, height: 1, data: vec![[0.0; 3]] }
}
