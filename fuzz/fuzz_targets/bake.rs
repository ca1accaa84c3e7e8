//! The bake on tiny decoded environments with hostile values and sizes:
//! lat-long 1×1 … 4×3 (so 1×1, 2×1, 3×1 and shapes no loader accepts) or a
//! cube of 1² / 2² faces, texels NaN, ±Inf, denormal, 1e38, f32::MAX,
//! negative or arbitrary bits; sanitised as the loader does, or not (the
//! library takes images from the Python bindings too). Then the CPU bake of
//! the `msenv` crate's pipeline (`Filter` → cube chain and volume, every
//! evaluation and quality) on small maps, and the KTX2 encoding read back;
//! then a microfacet chain (GGX, Charlie or Lambertian) and the GGX volume,
//! by texel centres or by kernel maps (row kernels and FFT rows on grids of
//! one to a few texels).
//! Oracle: no panic; from a sanitised input, no NaN texel.
#![no_main]
use libfuzzer_sys::fuzz_target;
use msenv_core::env::Environment;
use msenv_core::filter::{Evaluation, Filter, Quality};
use msenv_core::ibl::{IblChain, IblLobe, IblVolume, RoughnessMapping, RoughnessRadius, RoughnessRadiusKind};
use msenv_core::image::{CubeFaces, Image};
use msenv_core::layout::{CubeChain, LevelMap, RadiusKind, RadiusMap, Volume};
use msenv_core::pixel::Format;
use msenv_core::progress::NoProgress;
use msenv_io::meta::{MapMeta, ShininessMeta};

const SPECIAL: [f32; 16] = [
    0.0, 1.0, f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 1e-45, 1e-40, 1e38, f32::MAX, -1.0, -0.0, 1e-38, 65504.0, 65520.0, 0.5, 3.0e4,
];

struct Bytes<'a>(&'a [u8]);
impl Bytes<'_> {
    fn byte(&mut self) -> u8 {
        let (b, rest) = self.0.split_first().map(|(b, r)| (*b, r)).unwrap_or((0, &[]));
        self.0 = rest;
        b
    }
    /// One texel value: a byte ≥ 0xF0 picks a special value, else the next
    /// four bytes are the f32's bits.
    fn value(&mut self) -> f32 {
        let t = self.byte();
        if t >= 0xF0 {
            SPECIAL[(t & 0xF) as usize]
        } else {
            f32::from_bits(u32::from_le_bytes([t, self.byte(), self.byte(), self.byte()]))
        }
    }
}

fn meta(layout: &str, shininess: ShininessMeta, format: Format) -> MapMeta {
    MapMeta {
        msenv: "fuzz".into(),
        layout: layout.into(),
        quantity: String::new(),
        directions: String::new(),
        shininess,
        source: "fuzz".into(),
        source_size: [1, 1],
        format: format.name().into(),
        quality: "fuzz".into(),
        energy_dropped: 0.0,
        texels_per_sigma: 0.0,
        evaluation: String::new(),
    }
}

fuzz_target!(|data: &[u8]| {
    let mut b = Bytes(data);
    let shape = b.byte();
    let flags = b.byte();
    let mut env = if shape & 0x80 == 0 {
        let (w, h) = (1 + (shape & 3) as usize, 1 + ((shape >> 2) & 3) as usize % 3);
        let mut im = Image::new(w, h);
        for p in &mut im.data {
            *p = [b.value(), b.value(), b.value()];
        }
        Environment::LatLong(im)
    } else {
        let mut c = CubeFaces::new(1 + (shape & 1) as usize);
        for p in &mut c.data {
            *p = [b.value(), b.value(), b.value()];
        }
        Environment::Cube(c)
    };
    let sanitised = flags & 1 == 1;
    if sanitised {
        env.sanitize();
    }
    let ll = env.to_latlong().into_owned();
    let quality = [Quality::Draft, Quality::Default, Quality::High][(flags >> 1) as usize % 3];
    let eval = [Evaluation::TexelCentres, Evaluation::RowKernels, Evaluation::Domes][(flags >> 3) as usize % 3];
    let format = Format::ALL[(flags >> 5) as usize % Format::ALL.len()];
    let sizes = b.byte();
    let s_max = [1.0001, 2.0, 64.0, 2048.0, 1e5, 1e7][(sizes >> 5) as usize % 6];
    let filter = Filter::new(&ll, quality.params());
    let cube_size = [1usize, 2, 3, 4, 32][(sizes & 7) as usize % 5];
    let levels = 1 + (sizes >> 3 & 3) as usize % (cube_size.ilog2() as usize + 1);
    let chain = CubeChain::bake(&filter, cube_size, LevelMap::resolution_matched(cube_size, levels, s_max), eval, &NoProgress);
    let vol_size = [2usize, 3, 4, 8][(b.byte() & 3) as usize];
    let radius = RadiusMap { kind: [RadiusKind::Sqrt, RadiusKind::Log][(flags >> 7) as usize], s_max, rho_min: [0.0, 0.1, 0.5, 0.89][(sizes >> 3 & 3) as usize] };
    let volume = Volume::bake(&filter, vol_size, radius, eval, &NoProgress);
    if sanitised {
        let nan = chain.levels.iter().flatten().chain(&volume.data).flatten().find(|v| v.is_nan());
        assert!(nan.is_none(), "NaN texel from a sanitised {}×{} input", ll.width, ll.height);
    }
    // The microfacet maps, on the same filter.
    let pick = b.byte();
    let lobe = [IblLobe::Ggx, IblLobe::Charlie, IblLobe::Lambertian][pick as usize % 3];
    let ibl_eval = if pick & 0x10 == 0 { Evaluation::RowKernels } else { Evaluation::TexelCentres };
    let ibl_levels = if lobe == IblLobe::Lambertian { 1 } else { levels };
    let ibl = IblChain::bake(&filter, cube_size, lobe, RoughnessMapping::Gltf, ibl_levels, ibl_eval, &NoProgress).expect("a shape IblChain::check accepts");
    let rr = RoughnessRadius { kind: RoughnessRadiusKind::Linear, r_min: [0.01, 0.18, 0.9][(pick >> 5) as usize % 3], rho_min: radius.rho_min };
    let ggx = IblVolume::bake(&filter, vol_size, IblLobe::Ggx, rr, ibl_eval, &NoProgress).expect("a GGX volume of 2 to 8 voxels");
    if sanitised {
        let nan = ibl.levels.iter().flatten().chain(&ggx.data).flatten().find(|v| v.is_nan());
        assert!(nan.is_none(), "NaN microfacet texel from a sanitised {}×{} input", ll.width, ll.height);
    }
    let cube = msenv_io::ktx2::cube_bytes(&chain, format, &meta("cube", ShininessMeta::cube(&chain.map), format));
    let vol = msenv_io::ktx2::volume_bytes(&volume, format, &meta("volume", ShininessMeta::volume(&volume.map), format));
    for bytes in [cube, vol] {
        let k = msenv_io::ktx2::Ktx2::parse(&bytes).expect("what msenv writes, msenv reads");
        for i in 0..k.levels.len() {
            k.decode_level(i).expect("a level msenv wrote decodes");
        }
    }
});
