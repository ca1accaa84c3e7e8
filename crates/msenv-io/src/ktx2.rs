//! KTX 2.0 files (Khronos KTX File Format Specification 2.0), uncompressed.
//!
//! Writer: a cube map with its mip chain (`faceCount = 6`) or a 3-D texture
//! (`pixelDepth = N`), a Basic Data Format Descriptor matching the vkFormat,
//! and key/value data (`KTXorientation`, `KTXwriter`, and msenv's JSON).
//! Reader: every offset and length is checked against the file before use,
//! so a truncated or hostile file is an error, never a panic or a huge
//! allocation.
//!
//! Why both are hand-written: no crate writes KTX2 with a DFD for msenv's
//! four formats and arbitrary key/value data (the `ktx2` crate reads only).
//! The `ktx2` crate's reader was weighed for reading (issue 10) and kept as
//! the cross-check instead (the tests read every file msenv writes with it):
//! it validates ranges too, but its errors (`UnexpectedEnd`, `BadMagic`) do
//! not say which part of the file is wrong, and it does not check a level's
//! byte length against its size and format, a levelCount against the
//! texture's dimensions, or byteLength against uncompressedByteLength —
//! which msenv's errors name, with offsets.

use crate::error::{Error, Result};
use crate::meta::{self, MapMeta};
use msenv_core::ibl::{IblChain, IblVolume};
use msenv_core::layout::{CubeChain, Volume};
use msenv_core::pixel::Format;
use std::path::Path;

pub const IDENTIFIER: [u8; 12] = [0xAB, 0x4B, 0x54, 0x58, 0x20, 0x32, 0x30, 0xBB, 0x0D, 0x0A, 0x1A, 0x0A];
const HEADER_LEN: usize = 80;

/// A parsed, validated KTX2 file.
#[derive(Clone, Debug)]
pub struct Ktx2 {
    pub vk_format: u32,
    pub type_size: u32,
    pub width: u32,
    pub height: u32,
    pub depth: u32,
    pub layers: u32,
    pub faces: u32,
    pub supercompression: u32,
    /// Level 0 first; each level's raw bytes (all layers, faces, slices).
    pub levels: Vec<Vec<u8>>,
    pub dfd: Vec<u8>,
    /// Key/value pairs in file order (values without their trailing NUL for text).
    pub kv: Vec<(String, Vec<u8>)>,
}

fn dfd_for(format: Format) -> Vec<u8> {
    // (bitOffset, bitLength, channelType with qualifiers, lower, upper)
    const FLOAT: u8 = 0x80;
    const SIGNED: u8 = 0x40;
    const EXPONENT: u8 = 0x20;
    let samples: Vec<(u16, u8, u8, u32, u32)> = match format {
        Format::Rgba16f | Format::Rgba32f => {
            let bits: u16 = if format == Format::Rgba16f { 16 } else { 32 };
            [0u8, 1, 2, 15]
                .iter()
                .enumerate()
                .map(|(k, &ch)| (k as u16 * bits, (bits - 1) as u8, ch | FLOAT | SIGNED, 0xBF80_0000, 0x3F80_0000))
                .collect()
        }
        Format::B10g11r11 => vec![
                (0, 10, FLOAT, 0, 0x3F80_0000),
                (11, 10, 1 | FLOAT, 0, 0x3F80_0000),
                (22, 9, 2 | FLOAT, 0, 0x3F80_0000),
            ],
        Format::Rgb9e5 => vec![
                (0, 8, 0, 0, 8448),
                (27, 4, EXPONENT, 15, 31),
                (9, 8, 1, 0, 8448),
                (27, 4, 1 | EXPONENT, 15, 31),
                (18, 8, 2, 0, 8448),
                (27, 4, 2 | EXPONENT, 15, 31),
            ],
    };
    let block_size = 24 + 16 * samples.len();
    let mut d = Vec::with_capacity(4 + block_size);
    d.extend_from_slice(&((4 + block_size) as u32).to_le_bytes()); // dfdTotalSize
    d.extend_from_slice(&0u32.to_le_bytes()); // vendorId 0 (Khronos), descriptorType 0 (basic)
    d.extend_from_slice(&2u16.to_le_bytes()); // versionNumber (KDFS 1.3)
    d.extend_from_slice(&(block_size as u16).to_le_bytes());
    d.extend_from_slice(&[1, 1, 1, 0]); // model RGBSDA, primaries BT709, transfer LINEAR, flags straight alpha
    d.extend_from_slice(&[0, 0, 0, 0]); // texel block 1×1×1×1
    let mut planes = [0u8; 8];
    planes[0] = format.texel_bytes() as u8;
    d.extend_from_slice(&planes);
    for (off, len, ch, lo, hi) in samples {
        d.extend_from_slice(&off.to_le_bytes());
        d.push(len);
        d.push(ch);
        d.extend_from_slice(&[0, 0, 0, 0]); // sample position
        d.extend_from_slice(&lo.to_le_bytes());
        d.extend_from_slice(&hi.to_le_bytes());
    }
    d
}

fn push_kv(out: &mut Vec<u8>, key: &str, value: &[u8]) {
    let len = key.len() + 1 + value.len();
    out.extend_from_slice(&(len as u32).to_le_bytes());
    out.extend_from_slice(key.as_bytes());
    out.push(0);
    out.extend_from_slice(value);
    while !out.len().is_multiple_of(4) {
        out.push(0);
    }
}

fn align(v: &mut Vec<u8>, a: usize) {
    while !v.len().is_multiple_of(a) {
        v.push(0);
    }
}

/// Serialises a texture. `levels[k]` holds level k's texels in KTX2 order
/// (for a cube: face-major; for a volume: slice-major), already encoded.
#[allow(clippy::too_many_arguments)]
fn build(format: Format, w: u32, h: u32, depth: u32, faces: u32, orientation: &str, meta_json: &str, levels: &[Vec<u8>]) -> Vec<u8> {
    let dfd = dfd_for(format);
    let mut kvd = vec![];
    // Keys sorted by their UTF-8 bytes, as the specification requires.
    push_kv(&mut kvd, "KTXorientation", format!("{orientation}\0").as_bytes());
    push_kv(&mut kvd, "KTXwriter", format!("msenv {}\0", env!("CARGO_PKG_VERSION")).as_bytes());
    push_kv(&mut kvd, meta::KEY, format!("{meta_json}\0").as_bytes());
    let nlev = levels.len();
    let index_len = HEADER_LEN + 24 * nlev;
    let dfd_off = index_len;
    let kvd_off = dfd_off + dfd.len();
    let mut out = Vec::with_capacity(kvd_off + kvd.len() + levels.iter().map(Vec::len).sum::<usize>() + 64);
    out.extend_from_slice(&IDENTIFIER);
    for v in [format.vk_format(), format.type_size(), w, h, depth, 0, faces, nlev as u32, 0] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(&(dfd_off as u32).to_le_bytes());
    out.extend_from_slice(&(dfd.len() as u32).to_le_bytes());
    out.extend_from_slice(&(kvd_off as u32).to_le_bytes());
    out.extend_from_slice(&(kvd.len() as u32).to_le_bytes());
    out.extend_from_slice(&0u64.to_le_bytes()); // sgd offset
    out.extend_from_slice(&0u64.to_le_bytes()); // sgd length
    let index_pos = out.len();
    out.resize(index_len, 0);
    out.extend_from_slice(&dfd);
    out.extend_from_slice(&kvd);
    // Mip data: smallest level first in the file, each aligned to
    // lcm(texel size, 4).
    let a = match format.texel_bytes() {
        8 => 8,
        16 => 16,
        _ => 4,
    };
    let mut offsets = vec![0usize; nlev];
    for k in (0..nlev).rev() {
        align(&mut out, a);
        offsets[k] = out.len();
        out.extend_from_slice(&levels[k]);
    }
    for k in 0..nlev {
        let p = index_pos + 24 * k;
        let len = levels[k].len() as u64;
        out[p..p + 8].copy_from_slice(&(offsets[k] as u64).to_le_bytes());
        out[p + 8..p + 16].copy_from_slice(&len.to_le_bytes());
        out[p + 16..p + 24].copy_from_slice(&len.to_le_bytes());
    }
    out
}

pub fn cube_bytes(chain: &CubeChain, format: Format, meta: &MapMeta) -> Vec<u8> {
    let levels: Vec<Vec<u8>> = chain.levels.iter().map(|l| format.encode_all(l)).collect();
    let json = serde_json::to_string(meta).expect("metadata serialises");
    let n = chain.size as u32;
    build(format, n, n, 0, 6, "rd", &json, &levels)
}

/// A microfacet chain (`msenv_core::ibl::IblChain`): a cube map whose
/// levels hold the lobe at each level's roughness.
pub fn ibl_bytes(chain: &IblChain, format: Format, meta: &MapMeta) -> Vec<u8> {
    let levels: Vec<Vec<u8>> = chain.levels.iter().map(|l| format.encode_all(l)).collect();
    let json = serde_json::to_string(meta).expect("metadata serialises");
    let n = chain.size as u32;
    build(format, n, n, 0, 6, "rd", &json, &levels)
}

/// The GGX volume indexed by roughness (`msenv_core::ibl::IblVolume`).
pub fn ibl_volume_bytes(vol: &IblVolume, format: Format, meta: &MapMeta) -> Vec<u8> {
    let json = serde_json::to_string(meta).expect("metadata serialises");
    let n = vol.size as u32;
    build(format, n, n, n, 1, "rdi", &json, &[format.encode_all(&vol.data)])
}

pub fn volume_bytes(vol: &Volume, format: Format, meta: &MapMeta) -> Vec<u8> {
    let json = serde_json::to_string(meta).expect("metadata serialises");
    let n = vol.size as u32;
    build(format, n, n, n, 1, "rdi", &json, &[format.encode_all(&vol.data)])
}

/// A 2-D table (the split-sum DFG table of `msenv lut`): one level of
/// `width × height` RGB texels, row 0 first (texture coordinate t = 0),
/// with its own JSON under the `msenv` key.
pub fn table_bytes(width: usize, height: usize, texels: &[[f32; 3]], format: Format, meta_json: &str) -> Vec<u8> {
    assert_eq!(texels.len(), width * height, "a {width}×{height} table");
    build(format, width as u32, height as u32, 0, 1, "rd", meta_json, &[format.encode_all(texels)])
}

struct Cursor<'a> {
    b: &'a [u8],
}

impl Cursor<'_> {
    fn u32(&self, at: usize) -> u32 {
        u32::from_le_bytes(self.b[at..at + 4].try_into().unwrap())
    }
    fn u64(&self, at: usize) -> u64 {
        u64::from_le_bytes(self.b[at..at + 8].try_into().unwrap())
    }
    /// `b[off..off+len]`, or None if any of it lies outside the file.
    fn range(&self, off: u64, len: u64) -> Option<&[u8]> {
        let end = off.checked_add(len)?;
        if end > self.b.len() as u64 {
            return None;
        }
        Some(&self.b[off as usize..end as usize])
    }
}

impl Ktx2 {
    pub fn read_file(path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|e| Error::file(path, format!("cannot read: {e}")))?;
        Self::parse(&bytes).map_err(|m| Error::file(path, m))
    }

    /// Parses and validates; the error says what is wrong.
    pub fn parse(b: &[u8]) -> std::result::Result<Self, String> {
        if b.len() < 12 || b[..12] != IDENTIFIER {
            return Err("not a KTX2 file (bad identifier)".into());
        }
        if b.len() < HEADER_LEN {
            return Err(format!("truncated KTX2 header ({} of {HEADER_LEN} bytes)", b.len()));
        }
        let c = Cursor { b };
        let f = |i: usize| c.u32(12 + 4 * i);
        let (vk_format, type_size, width, height, depth, layers, faces, level_count, scheme) =
            (f(0), f(1), f(2), f(3), f(4), f(5), f(6), f(7), f(8));
        if scheme != 0 {
            return Err(format!("supercompression scheme {scheme} is not supported (only uncompressed KTX2)"));
        }
        if width == 0 {
            return Err("pixelWidth is 0".into());
        }
        if faces != 1 && faces != 6 {
            return Err(format!("faceCount is {faces}; must be 1 or 6"));
        }
        if faces == 6 && (width != height || depth != 0) {
            return Err(format!("cube map must be square and 2-D, got {width}×{height}×{depth}"));
        }
        let max_dim = width.max(height).max(depth);
        let full_chain = 32 - max_dim.leading_zeros();
        let nlev = level_count.max(1);
        if nlev > full_chain {
            return Err(format!("levelCount {level_count} exceeds the {full_chain} levels a {max_dim}-texel texture has"));
        }
        let format = Format::from_vk_format(vk_format);
        let (dfd_off, dfd_len, kvd_off, kvd_len) = (c.u32(48), c.u32(52), c.u32(56), c.u32(60));
        let (sgd_off, sgd_len) = (c.u64(64), c.u64(72));
        let index_end = HEADER_LEN as u64 + 24 * nlev as u64;
        if index_end > b.len() as u64 {
            return Err(format!("truncated level index ({nlev} levels need {index_end} bytes, file has {})", b.len()));
        }
        let dfd = c
            .range(dfd_off as u64, dfd_len as u64)
            .ok_or_else(|| format!("data format descriptor ({dfd_len} bytes at {dfd_off}) lies outside the file"))?;
        if dfd_len >= 4 && c.u32(dfd_off as usize) != dfd_len {
            return Err(format!("dfdTotalSize {} differs from dfdByteLength {dfd_len}", c.u32(dfd_off as usize)));
        }
        let kvd = c
            .range(kvd_off as u64, kvd_len as u64)
            .ok_or_else(|| format!("key/value data ({kvd_len} bytes at {kvd_off}) lies outside the file"))?;
        if sgd_len > 0 && c.range(sgd_off, sgd_len).is_none() {
            return Err("supercompression global data lies outside the file".into());
        }
        let mut kv = vec![];
        let mut p = 0usize;
        while p + 4 <= kvd.len() {
            let len = u32::from_le_bytes(kvd[p..p + 4].try_into().unwrap()) as usize;
            let entry = kvd
                .get(p + 4..p + 4 + len)
                .ok_or_else(|| format!("key/value entry at {} runs past the key/value data", kvd_off as usize + p))?;
            let nul = entry.iter().position(|&x| x == 0).ok_or("key/value entry without a NUL after its key")?;
            let key = std::str::from_utf8(&entry[..nul]).map_err(|_| "key is not UTF-8")?.to_string();
            let mut value = entry[nul + 1..].to_vec();
            if value.last() == Some(&0) {
                value.pop();
            }
            kv.push((key, value));
            p += 4 + len;
            p = (p + 3) & !3;
        }
        let mut levels = Vec::with_capacity(nlev as usize);
        for k in 0..nlev as usize {
            let at = HEADER_LEN + 24 * k;
            let (off, len, ulen) = (c.u64(at), c.u64(at + 8), c.u64(at + 16));
            if len != ulen {
                return Err(format!("level {k}: byteLength {len} ≠ uncompressedByteLength {ulen} in an uncompressed file"));
            }
            if let Some(fm) = format {
                let dim = |v: u32| (v >> k).max(1) as u64;
                let d = if depth == 0 { 1 } else { dim(depth) };
                let expect = dim(width)
                    .checked_mul(dim(height.max(1)))
                    .and_then(|x| x.checked_mul(d))
                    .and_then(|x| x.checked_mul(layers.max(1) as u64))
                    .and_then(|x| x.checked_mul(faces as u64))
                    .and_then(|x| x.checked_mul(fm.texel_bytes() as u64))
                    .ok_or("texture size overflows")?;
                if len != expect {
                    return Err(format!("level {k}: {len} bytes, but {expect} expected for its size and format"));
                }
            }
            let data = c
                .range(off, len)
                .ok_or_else(|| format!("level {k} ({len} bytes at offset {off}) lies outside the file ({} bytes)", b.len()))?;
            levels.push(data.to_vec());
        }
        Ok(Ktx2 { vk_format, type_size, width, height, depth, layers, faces, supercompression: scheme, levels, dfd: dfd.to_vec(), kv })
    }

    pub fn value(&self, key: &str) -> Option<&[u8]> {
        self.kv.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_slice())
    }

    pub fn format(&self) -> Option<Format> {
        Format::from_vk_format(self.vk_format)
    }

    pub fn meta(&self) -> Option<std::result::Result<MapMeta, String>> {
        self.value(meta::KEY).map(|v| serde_json::from_slice(v).map_err(|e| format!("bad msenv metadata: {e}")))
    }

    /// Decodes level k to RGB f32.
    pub fn decode_level(&self, k: usize) -> std::result::Result<Vec<[f32; 3]>, String> {
        let f = self.format().ok_or_else(|| format!("vkFormat {} is not one msenv decodes", self.vk_format))?;
        Ok(self.levels[k].chunks_exact(f.texel_bytes()).map(|t| f.decode(t)).collect())
    }
}

/// The map a file holds: msenv-core's one map type, re-exported where it is read.
pub use msenv_core::layout::Map;

/// Reads a microfacet chain (`bake --lobe ggx|charlie|lambertian`).
pub fn read_ibl(path: &Path) -> Result<(IblChain, MapMeta)> {
    let k = Ktx2::read_file(path)?;
    let err = |m: String| Error::file(path, m);
    let meta = k.meta().ok_or_else(|| err("KTX2 file has no msenv metadata, so its roughness mapping is unknown".into()))?.map_err(err)?;
    if meta.shininess.ibl_volume().is_some() {
        return Err(err("a GGX volume indexed by roughness, not a cube chain (read_ibl_volume)".into()));
    }
    let (lobe, mapping, levels) =
        meta.shininess.ibl().ok_or_else(|| err(format!("a Phong {} map (indexed by shininess), not a microfacet one", meta.layout)))?;
    if k.faces != 6 {
        return Err(err("a microfacet map must be a cube map".into()));
    }
    if levels != k.levels.len() {
        return Err(err(format!("metadata says {levels} levels, file has {}", k.levels.len())));
    }
    let levels = (0..k.levels.len()).map(|i| k.decode_level(i)).collect::<std::result::Result<_, _>>().map_err(err)?;
    Ok((IblChain { size: k.width as usize, lobe, mapping, levels }, meta))
}

/// Reads the GGX volume indexed by roughness (`bake --lobe ggx --layout volume`).
pub fn read_ibl_volume(path: &Path) -> Result<(IblVolume, MapMeta)> {
    let k = Ktx2::read_file(path)?;
    let err = |m: String| Error::file(path, m);
    let meta = k.meta().ok_or_else(|| err("KTX2 file has no msenv metadata, so its roughness mapping is unknown".into()))?.map_err(err)?;
    let (lobe, radius) = meta.shininess.ibl_volume().ok_or_else(|| err("not a volume indexed by roughness".into()))?;
    if k.depth == 0 || k.width != k.height || k.width != k.depth {
        return Err(err(format!("a volume must be a cubic 3-D texture, got {}×{}×{}", k.width, k.height, k.depth)));
    }
    Ok((IblVolume { size: k.width as usize, lobe, radius, data: k.decode_level(0).map_err(err)? }, meta))
}

/// Reads an msenv map (needs msenv metadata for the shininess mapping).
pub fn read_map(path: &Path) -> Result<(Map, MapMeta)> {
    let k = Ktx2::read_file(path)?;
    let meta = k
        .meta()
        .ok_or_else(|| Error::file(path, "KTX2 file has no msenv metadata, so its shininess mapping is unknown"))?
        .map_err(|m| Error::file(path, m))?;
    let err = |m: String| Error::file(path, m);
    if let Some(lobe) = meta.shininess.is_microfacet() {
        return Err(err(format!(
            "a {lobe} map indexed by roughness: the Phong renderers and probes read maps indexed by shininess (this one: `msenv info`, `msenv probe --roughness`)"
        )));
    }
    let map = if k.faces == 6 {
        let level_map = meta.shininess.level_map().ok_or_else(|| err("cube file with volume metadata".into()))?;
        // What lod() divides by and takes logarithms of.
        if !(level_map.s_max.is_finite() && level_map.s_max > 0.0 && level_map.ratio.is_finite() && level_map.ratio > 1.0) {
            return Err(err(format!("metadata: s_max {} and ratio {}: must be finite, s_max > 0 and ratio > 1", level_map.s_max, level_map.ratio)));
        }
        if level_map.levels != k.levels.len() {
            return Err(err(format!("metadata says {} levels, file has {}", level_map.levels, k.levels.len())));
        }
        let levels = (0..k.levels.len()).map(|i| k.decode_level(i)).collect::<std::result::Result<_, _>>().map_err(err)?;
        Map::Cube(CubeChain { size: k.width as usize, map: level_map, levels })
    } else if k.depth > 0 {
        let radius = meta.shininess.radius_map().ok_or_else(|| err("volume file without a radius mapping".into()))?;
        if !(radius.s_max.is_finite() && radius.s_max >= 1.0 && radius.rho_min.is_finite() && (0.0..1.0).contains(&radius.rho_min)) {
            return Err(err(format!("metadata: s_max {} and rho_min {}: must be finite, s_max ≥ 1 and 0 ≤ rho_min < 1", radius.s_max, radius.rho_min)));
        }
        if k.width != k.height || k.width != k.depth {
            return Err(err(format!("volume must be cubic, got {}×{}×{}", k.width, k.height, k.depth)));
        }
        Map::Volume(Volume { size: k.width as usize, map: radius, data: k.decode_level(0).map_err(err)? })
    } else {
        return Err(err("neither a cube map nor a 3-D texture".into()));
    };
    Ok((map, meta))
}
