//! Texel storage formats of the maps and their exact encode/decode.
//!
//! The samplers read decoded values, so what the CPU predicts is what a GPU
//! reads from the same file.

use half::f16;

/// A texel format a map can be written in (`vkFormat` in KTX2 terms).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Format {
    /// VK_FORMAT_R16G16B16A16_SFLOAT (97): 8 bytes, alpha = 1.
    Rgba16f,
    /// VK_FORMAT_R32G32B32A32_SFLOAT (109): 16 bytes, alpha = 1.
    Rgba32f,
    /// VK_FORMAT_E5B9G9R9_UFLOAT_PACK32 (123): shared exponent, 4 bytes.
    Rgb9e5,
    /// VK_FORMAT_B10G11R11_UFLOAT_PACK32 (122): 4 bytes.
    B10g11r11,
}

impl Format {
    pub const ALL: [Format; 4] = [Format::Rgba16f, Format::Rgba32f, Format::Rgb9e5, Format::B10g11r11];

    pub fn name(self) -> &'static str {
        match self {
            Format::Rgba16f => "rgba16f",
            Format::Rgba32f => "rgba32f",
            Format::Rgb9e5 => "rgb9e5",
            Format::B10g11r11 => "b10g11r11",
        }
    }

    pub fn from_name(s: &str) -> Option<Format> {
        Self::ALL.into_iter().find(|f| f.name() == s)
    }

    pub fn vk_format(self) -> u32 {
        match self {
            Format::Rgba16f => 97,
            Format::Rgba32f => 109,
            Format::Rgb9e5 => 123,
            Format::B10g11r11 => 122,
        }
    }

    pub fn from_vk_format(v: u32) -> Option<Format> {
        Self::ALL.into_iter().find(|f| f.vk_format() == v)
    }

    /// Bytes per texel.
    pub fn texel_bytes(self) -> usize {
        match self {
            Format::Rgba16f => 8,
            Format::Rgba32f => 16,
            Format::Rgb9e5 | Format::B10g11r11 => 4,
        }
    }

    /// KTX2 `typeSize`: the size of the data type the texels are made of.
    pub fn type_size(self) -> u32 {
        match self {
            Format::Rgba16f => 2,
            Format::Rgba32f | Format::Rgb9e5 | Format::B10g11r11 => 4,
        }
    }

    /// Appends the little-endian encoding of `c` to `out`.
    pub fn encode(self, c: [f32; 3], out: &mut Vec<u8>) {
        match self {
            Format::Rgba16f => {
                for v in [c[0], c[1], c[2], 1.0] {
                    out.extend_from_slice(&f16::from_f32(v).to_bits().to_le_bytes());
                }
            }
            Format::Rgba32f => {
                for v in [c[0], c[1], c[2], 1.0] {
                    out.extend_from_slice(&v.to_le_bytes());
                }
            }
            Format::Rgb9e5 => out.extend_from_slice(&encode_rgb9e5(c).to_le_bytes()),
            Format::B10g11r11 => out.extend_from_slice(&encode_b10g11r11(c).to_le_bytes()),
        }
    }

    /// The little-endian encoding of every texel, in order: `encode` of
    /// each, the same bytes, in parallel chunks (and RGBA16F by the `half`
    /// crate's slice conversion, which uses the CPU's F16C instructions
    /// where it has them).
    pub fn encode_all(self, texels: &[[f32; 3]]) -> Vec<u8> {
        use half::slice::HalfFloatSliceExt;
        use rayon::prelude::*;
        const CHUNK: usize = 4096;
        let n = self.texel_bytes();
        let mut out = vec![0u8; texels.len() * n];
        out.par_chunks_mut(CHUNK * n).zip(texels.par_chunks(CHUNK)).for_each(|(out, texels)| match self {
            Format::Rgba16f => {
                let rgba: Vec<f32> = texels.iter().flat_map(|c| [c[0], c[1], c[2], 1.0]).collect();
                let mut halves = vec![f16::ZERO; rgba.len()];
                halves.convert_from_f32_slice(&rgba);
                for (o, h) in out.chunks_exact_mut(2).zip(&halves) {
                    o.copy_from_slice(&h.to_bits().to_le_bytes());
                }
            }
            _ => {
                let mut buf = Vec::with_capacity(n);
                for (o, &c) in out.chunks_exact_mut(n).zip(texels) {
                    buf.clear();
                    self.encode(c, &mut buf);
                    o.copy_from_slice(&buf);
                }
            }
        });
        out
    }

    /// Decodes one texel from exactly `texel_bytes()` bytes.
    pub fn decode(self, b: &[u8]) -> [f32; 3] {
        match self {
            Format::Rgba16f => {
                let h = |i: usize| f16::from_bits(u16::from_le_bytes([b[2 * i], b[2 * i + 1]])).to_f32();
                [h(0), h(1), h(2)]
            }
            Format::Rgba32f => {
                let f = |i: usize| f32::from_le_bytes([b[4 * i], b[4 * i + 1], b[4 * i + 2], b[4 * i + 3]]);
                [f(0), f(1), f(2)]
            }
            Format::Rgb9e5 => decode_rgb9e5(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            Format::B10g11r11 => decode_b10g11r11(u32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        }
    }

    /// Encode then decode: the value a GPU will read back.
    pub fn round_trip(self, c: [f32; 3]) -> [f32; 3] {
        let mut buf = Vec::with_capacity(16);
        self.encode(c, &mut buf);
        self.decode(&buf)
    }
}

/// Shared-exponent RGB9E5, as the OpenGL/Vulkan specifications define the
/// conversion (EXT_texture_shared_exponent, "RGB9E5 conversion").
pub fn encode_rgb9e5(c: [f32; 3]) -> u32 {
    const N: i32 = 9;
    const B: i32 = 15;
    const EMAX: i32 = 31;
    let sharedexp_max = ((1 << N) - 1) as f32 / (1 << N) as f32 * 2f32.powi(EMAX - B);
    let clamp = |v: f32| if v.is_nan() || v <= 0.0 { 0.0 } else { v.min(sharedexp_max) };
    let (r, g, b) = (clamp(c[0]), clamp(c[1]), clamp(c[2]));
    let maxc = r.max(g).max(b);
    // floor(log2(maxc)) computed exactly from the float's exponent bits.
    let exp_p = if maxc > 0.0 { ((maxc.to_bits() >> 23) as i32 - 127).max(-B - 1) + 1 + B } else { 0 };
    let mut exp_p = exp_p.max(0);
    let mut scale = 2f64.powi(exp_p - B - N);
    let maxm = (maxc as f64 / scale + 0.5).floor() as i32;
    if maxm == 1 << N {
        exp_p += 1;
        scale *= 2.0;
    }
    let q = |v: f32| ((v as f64 / scale + 0.5).floor() as u32).min((1 << N) - 1);
    q(r) | (q(g) << 9) | (q(b) << 18) | ((exp_p as u32) << 27)
}

pub fn decode_rgb9e5(v: u32) -> [f32; 3] {
    let e = (v >> 27) as i32;
    let scale = 2f32.powi(e - 15 - 9);
    [(v & 0x1ff) as f32 * scale, ((v >> 9) & 0x1ff) as f32 * scale, ((v >> 18) & 0x1ff) as f32 * scale]
}

/// Unsigned float with `m` mantissa bits and a 5-bit exponent (bias 15),
/// rounded to nearest; negative and NaN go to 0, too large to the largest finite.
fn encode_ufloat(v: f32, m: u32) -> u32 {
    if v.is_nan() || v <= 0.0 {
        return 0;
    }
    let max_finite = (2.0 - 2f32.powi(-(m as i32))) * 2f32.powi(15);
    let v = v.min(max_finite);
    let bits = v.to_bits();
    let e = ((bits >> 23) & 0xff) as i32 - 127;
    if e < -14 {
        // Denormal: value = mant · 2^(-14-m).
        let mant = (v as f64 * 2f64.powi(14 + m as i32)).round() as u32;
        return mant.min(1 << m); // 1<<m rounds up into the smallest normal.
    }
    // Normal: round the 23-bit mantissa to m bits (carry may bump the exponent).
    let full = (((e + 15) as u32) << 23) | (bits & 0x7f_ffff);
    let shift = 23 - m;
    let rounded = (full + (1 << (shift - 1))) >> shift;
    rounded.min((30 << m) | ((1 << m) - 1))
}

fn decode_ufloat(v: u32, m: u32) -> f32 {
    let e = (v >> m) as i32;
    let mant = (v & ((1 << m) - 1)) as f32;
    if e == 0 {
        mant * 2f32.powi(-14 - m as i32)
    } else if e == 31 {
        if mant == 0.0 { f32::INFINITY } else { f32::NAN }
    } else {
        (1.0 + mant / (1 << m) as f32) * 2f32.powi(e - 15)
    }
}

/// B10G11R11_UFLOAT_PACK32: R in bits 0–10, G in 11–21, B in 22–31.
pub fn encode_b10g11r11(c: [f32; 3]) -> u32 {
    encode_ufloat(c[0], 6) | (encode_ufloat(c[1], 6) << 11) | (encode_ufloat(c[2], 5) << 22)
}

pub fn decode_b10g11r11(v: u32) -> [f32; 3] {
    [decode_ufloat(v & 0x7ff, 6), decode_ufloat((v >> 11) & 0x7ff, 6), decode_ufloat(v >> 22, 5)]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `encode_all` is `encode` of every texel, byte for byte, in every
    /// format, over more than one parallel chunk and with the values a
    /// conversion gets wrong first: f16 subnormals, overflow, ties, NaN,
    /// infinities, negative zero.
    #[test]
    fn encode_all_is_encode_of_every_texel() {
        let special = [0.0f32, -0.0, 1.0, -2.5, 6.0e-8, 3.0e-5, 65504.0, 65520.0, 1e6, 1.0 + 1.0 / 1024.0, 1.0 + 1.0 / 2048.0, 1.0 + 3.0 / 2048.0, f32::NAN, f32::INFINITY, f32::NEG_INFINITY, f32::MIN_POSITIVE];
        let mut rng = crate::rng::SplitMix64(7);
        let texels: Vec<[f32; 3]> = (0..10_000)
            .map(|i| {
                let mut v = || if i % 3 == 0 { special[(rng.next_u64() % special.len() as u64) as usize] } else { (rng.next_f64() * 40.0 - 20.0).exp2() as f32 };
                [v(), v(), v()]
            })
            .collect();
        for f in Format::ALL {
            let mut want = Vec::new();
            for &t in &texels {
                f.encode(t, &mut want);
            }
            assert!(f.encode_all(&texels) == want, "{}", f.name());
        }
    }

    #[test]
    fn rgb9e5_known_values_and_precision() {
        assert_eq!(decode_rgb9e5(encode_rgb9e5([0.0; 3])), [0.0; 3]);
        assert_eq!(decode_rgb9e5(encode_rgb9e5([1.0, 0.5, 0.25])), [1.0, 0.5, 0.25]);
        for v in [1e-3f32, 0.1, 1.7, 33.0, 1234.5, 34000.0] {
            let d = decode_rgb9e5(encode_rgb9e5([v, v * 0.5, v * 0.25]));
            // 9-bit mantissa shared by the largest channel: ≤ 2^-9 relative.
            assert!((d[0] - v).abs() <= v / 512.0 + 1e-9, "{v} -> {d:?}");
        }
        // Negative, NaN -> 0.
        assert_eq!(decode_rgb9e5(encode_rgb9e5([-1.0, f32::NAN, 2.0]))[..2], [0.0, 0.0]);
    }

    #[test]
    fn b10g11r11_known_values_and_precision() {
        assert_eq!(decode_b10g11r11(encode_b10g11r11([1.0, 2.0, 0.5])), [1.0, 2.0, 0.5]);
        // 1.0 in 11-bit float: exponent 15, mantissa 0 -> 15 << 6.
        assert_eq!(encode_b10g11r11([1.0, 0.0, 0.0]), 15 << 6);
        for v in [1e-4f32, 0.3, 7.7, 1000.0, 34000.0, 64000.0] {
            let d = decode_b10g11r11(encode_b10g11r11([v, v, v]));
            assert!((d[0] - v).abs() <= v / 64.0, "{v} -> {d:?}");
            assert!((d[2] - v).abs() <= v / 32.0, "{v} -> {d:?}");
        }
        // Beyond the largest finite value: clamped, not Inf.
        assert!(decode_b10g11r11(encode_b10g11r11([1e9; 3]))[0].is_finite());
    }

    #[test]
    fn every_format_round_trips_within_its_precision() {
        for f in Format::ALL {
            let mut buf = vec![];
            f.encode([0.25, 3.5, 100.0], &mut buf);
            assert_eq!(buf.len(), f.texel_bytes());
            let d = f.decode(&buf);
            let tol = match f {
                Format::Rgba32f => 0.0,
                Format::Rgba16f => 1.0 / 1024.0,
                Format::B10g11r11 => 1.0 / 32.0,
                Format::Rgb9e5 => 100.0 / 512.0 / 0.25, // shared exponent: small channels lose bits
            };
            for (a, b) in d.iter().zip([0.25f32, 3.5, 100.0]) {
                assert!(((a - b) / b).abs() <= tol, "{f:?}: {a} vs {b}");
            }
            assert_eq!(Format::from_vk_format(f.vk_format()), Some(f));
            assert_eq!(Format::from_name(f.name()), Some(f));
        }
    }
}
