//! The JSON metadata msenv writes into every map (KTX2 key `msenv`): enough
//! to sample the map in any shader without msenv.

use msenv_core::ibl::{IblChain, IblLobe, IblVolume, RoughnessMapping, RoughnessRadius, RoughnessRadiusKind};
use msenv_core::layout::{LevelMap, RadiusKind, RadiusMap};
use serde::{Deserialize, Serialize};

pub const KEY: &str = "msenv";

pub const DIRECTIONS: &str = "World frame right-handed, +Y up. Lat-long: u=(x+0.5)/W, v=(y+0.5)/H, \
theta=pi*v from +Y, phi=2*pi*(u-0.5), w=(sin(theta)sin(phi), cos(theta), -sin(theta)cos(phi)): \
image centre looks at -Z, right half is +X. Cube faces in Vulkan/KTX2 order +X,-X,+Y,-Y,+Z,-Z \
with Vulkan face orientation (sample with the direction itself). Volume: texcoord \
t = 0.5 + 0.5*rho(s)*d, d the unit reflection direction; voxel (i,j,k), i fastest, has centre \
p = 2*((i,j,k)+0.5)/N - 1 and holds the map's value for direction p/|p| at the shininess or \
roughness of radius |p|, sharpened for the trilinear fetch (see quantity); voxels farther than \
1+2*sqrt(3)/N from the centre are never fetched and hold 0.";

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct MapMeta {
    /// msenv version that wrote the file.
    pub msenv: String,
    /// "cube" or "volume".
    pub layout: String,
    /// What each texel holds.
    pub quantity: String,
    pub directions: String,
    /// The shininess mapping.
    pub shininess: ShininessMeta,
    /// Source file name(s) and their pixel size.
    pub source: String,
    pub source_size: [usize; 2],
    pub format: String,
    pub quality: String,
    /// Fraction of lobe energy dropped by truncation.
    pub energy_dropped: f64,
    pub texels_per_sigma: f64,
    /// "texel" or "rows" (see `msenv bake --eval`).
    #[serde(default)]
    pub evaluation: String,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(tag = "function")]
pub enum ShininessMeta {
    /// Level k holds `s_max/ratio^k`; `x = ln(s_max/s)/ln(ratio)`, `k = floor(x)`,
    /// `lod = k + (sqrt(s_k/s) - 1)/(sqrt(ratio) - 1)`, clamped to [0, levels-1].
    #[serde(rename = "x = ln(s_max/s)/ln(ratio); k = floor(x); lod = clamp(k + (sqrt(s_max/ratio^k/s) - 1)/(sqrt(ratio) - 1), 0, levels - 1)")]
    CubeLevels { s_max: f64, ratio: f64, levels: usize, level_shininess: Vec<f64> },
    /// `rho(s) = rho_min + (1 - rho_min) * g(s)`, s clamped to [1, s_max].
    #[serde(rename = "rho = rho_min + (1 - rho_min) * g(clamp(s, 1, s_max))")]
    VolumeRadius {
        /// "sqrt": g = (sqrt(s)-1)/(sqrt(s_max)-1); "log": g = ln(s)/ln(s_max).
        g: String,
        s_max: f64,
        rho_min: f64,
    },
    /// A microfacet chain (`msenv_core::ibl`): level k holds perceptual
    /// roughness `level_roughness[k]`; a shader reads `textureLod(cube, R,
    /// lod(r))` with the stated `lod` formula ("gltf" or "filament").
    #[serde(rename = "level k holds perceptual roughness level_roughness[k]; lod(r) as stated")]
    RoughnessLevels { lobe: String, mapping: String, lod: String, levels: usize, level_roughness: Vec<f64> },
    /// The GGX volume indexed by roughness: texcoord `0.5 + 0.5·ρ(r)·R`,
    /// `ρ(r) = rho_min + (1 − rho_min)·g(clamp(r, r_min, 1))`.
    #[serde(rename = "rho = rho_min + (1 - rho_min) * g(clamp(r, r_min, 1)); texcoord = 0.5 + 0.5*rho*R")]
    RoughnessRadius { lobe: String, g: String, formula: String, r_min: f64, rho_min: f64 },
}

impl ShininessMeta {
    pub fn cube(map: &LevelMap) -> Self {
        ShininessMeta::CubeLevels {
            s_max: map.s_max,
            ratio: map.ratio,
            levels: map.levels,
            level_shininess: (0..map.levels).map(|k| map.shininess(k)).collect(),
        }
    }

    pub fn volume(map: &RadiusMap) -> Self {
        ShininessMeta::VolumeRadius { g: map.kind.name().into(), s_max: map.s_max, rho_min: map.rho_min }
    }

    pub fn roughness(chain: &IblChain) -> Self {
        ShininessMeta::RoughnessLevels {
            lobe: chain.lobe.name().into(),
            mapping: chain.mapping.name().into(),
            lod: chain.mapping.formula().into(),
            levels: chain.levels.len(),
            level_roughness: (0..chain.levels.len()).map(|k| chain.roughness(k)).collect(),
        }
    }

    pub fn roughness_volume(v: &IblVolume) -> Self {
        ShininessMeta::RoughnessRadius {
            lobe: v.lobe.name().into(),
            g: v.radius.kind.name().into(),
            formula: v.radius.kind.formula().into(),
            r_min: v.radius.r_min,
            rho_min: v.radius.rho_min,
        }
    }

    /// The lobe and radius mapping of a microfacet volume.
    pub fn ibl_volume(&self) -> Option<(IblLobe, RoughnessRadius)> {
        match self {
            ShininessMeta::RoughnessRadius { lobe, g, r_min, rho_min, .. } => {
                Some((IblLobe::from_name(lobe)?, RoughnessRadius { kind: RoughnessRadiusKind::from_name(g)?, r_min: *r_min, rho_min: *rho_min }))
            }
            _ => None,
        }
    }

    /// Whether this map is indexed by roughness (a microfacet chain or volume).
    pub fn is_microfacet(&self) -> Option<&str> {
        match self {
            ShininessMeta::RoughnessLevels { lobe, .. } | ShininessMeta::RoughnessRadius { lobe, .. } => Some(lobe),
            _ => None,
        }
    }

    /// The lobe and mapping of a microfacet chain.
    pub fn ibl(&self) -> Option<(IblLobe, RoughnessMapping, usize)> {
        match self {
            ShininessMeta::RoughnessLevels { lobe, mapping, levels, .. } => {
                Some((IblLobe::from_name(lobe)?, RoughnessMapping::from_name(mapping)?, *levels))
            }
            _ => None,
        }
    }

    pub fn level_map(&self) -> Option<LevelMap> {
        match *self {
            ShininessMeta::CubeLevels { s_max, ratio, levels, .. } => Some(LevelMap { s_max, ratio, levels }),
            _ => None,
        }
    }

    pub fn radius_map(&self) -> Option<RadiusMap> {
        match self {
            ShininessMeta::VolumeRadius { g, s_max, rho_min } => {
                Some(RadiusMap { kind: RadiusKind::from_name(g)?, s_max: *s_max, rho_min: *rho_min })
            }
            _ => None,
        }
    }
}
