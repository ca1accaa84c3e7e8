//! msenv's default Phong cube chain beside cmft's (a peer cube-map filter),
//! against the exact Phong integral on the same random queries.
//! `cargo run --release -p msenv-io --example peer_cmft -- PANORAMA CMFT.ktx [queries] [glossScale] [glossBias]`
//!
//! `CMFT.ktx`: cmft's radiance chain as a KTX1 RGBA32F cube map
//! (`--filter radiance --lightingModel phong --excludeBase false
//! --output0params ktx,rgba32f,cubemap`). Its level k holds the Phong lobe
//! at `s_k = 2^(glossScale·(1 − k/(levels − 1)) + glossBias)` (cmft's
//! defaults: glossScale 10, glossBias 1, so s_0 = 2048, s_7 = 2 at 8
//! levels); it is read as a shader would, `textureLod(cube, d', lod)` with
//! lod the fractional level where that schedule gives s, seamless bilinear
//! within a level, linear between levels. A direction d of msenv is cmft's
//! `d' = (d.x, d.y, −d.z)`: cmft's lat-long has φ = 2πu where msenv's has
//! 2π(u − ½), and the same cube-face frames.
//!
//! A one-level file (cmft `--filter none --output0params
//! ktx,rgba32f,cubemap`, its lat-long → cube conversion alone) is instead
//! checked against the panorama texel by texel (`source_check`): the face
//! order, orientation and direction convention.
//!
//! msenv's chain is baked as `msenv bench --layout cube` bakes it (256² ×
//! 8, `LevelMap::resolution_matched(256, 8, 2048)`, row kernels, default
//! quality) and read back through RGBA16F, the default format; the random
//! queries are bench's (seed 1, uniform directions, s log-uniform in
//! [1, 2048]).
use msenv_core::filter::{Evaluation, Filter, Quality};
use msenv_core::layout::{sample_chain_lod, CubeChain, LevelMap};
use msenv_core::metrics::{auto_exposure, quantile, relative_error, ErrorSummary};
use msenv_core::pixel::Format;
use msenv_core::progress::NoProgress;
use msenv_core::reference::ExactReference;
use msenv_core::rng::SplitMix64;
use msenv_core::DVec3;
use std::path::{Path, PathBuf};
use std::time::Instant;

// msenv::defaults (the `msenv` crate is not a dependency of msenv-io).
const CUBE_SIZE: usize = 256;
const CUBE_LEVELS: usize = 8;
const CUBE_S_MAX: f64 = 2048.0;

/// A KTX1 cube map of RGBA32F texels, little-endian: per level, `6·n²`
/// RGB texels, face-major (+X, −X, +Y, −Y, +Z, −Z), row-major.
struct Ktx1Cube {
    size: usize,
    levels: Vec<Vec<[f32; 3]>>,
}

fn read_ktx1_cube(path: &Path) -> Result<Ktx1Cube, String> {
    const MAGIC: [u8; 12] = [0xAB, b'K', b'T', b'X', b' ', b'1', b'1', 0xBB, b'\r', b'\n', 0x1A, b'\n'];
    const GL_FLOAT: u32 = 0x1406;
    const GL_RGBA: u32 = 0x1908;
    const GL_RGBA32F: u32 = 0x8814;
    let b = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    if b.len() < 64 || b[..12] != MAGIC {
        return Err("not a KTX1 file".into());
    }
    let u = |o: usize| -> Result<u32, String> {
        b.get(o..o + 4).map(|s| u32::from_le_bytes([s[0], s[1], s[2], s[3]])).ok_or_else(|| "truncated KTX1 file".to_string())
    };
    let h: Vec<u32> = (0..13).map(|i| u(12 + 4 * i)).collect::<Result<_, _>>()?;
    let [endian, gl_type, type_size, gl_format, internal, _base, w, hgt, depth, array, faces, mips, kv] = h[..] else { unreachable!() };
    if endian != 0x0403_0201 {
        return Err("a big-endian KTX1 file".into());
    }
    if gl_type != GL_FLOAT || type_size != 4 || gl_format != GL_RGBA || internal != GL_RGBA32F {
        return Err(format!("not RGBA32F (glType {gl_type:#x}, glFormat {gl_format:#x}, internal {internal:#x})"));
    }
    if faces != 6 || w != hgt || depth != 0 || array != 0 {
        return Err(format!("not a cube map: {w}×{hgt}×{depth}, {array} array elements, {faces} faces"));
    }
    // Bounds before allocating: a face of at most 16384², at most 15 levels,
    // and every level's bytes in the file.
    if w == 0 || w > 16384 || mips == 0 || mips > 15 || kv as usize > b.len() {
        return Err(format!("implausible header: width {w}, {mips} levels, {kv} bytes of key/value data"));
    }
    let size = w as usize;
    let mut at = 64 + kv as usize;
    let mut levels = vec![];
    for k in 0..mips as usize {
        let n = (size >> k).max(1);
        let face_bytes = n * n * 16;
        let image_size = u(at)? as usize;
        if image_size != face_bytes {
            return Err(format!("level {k}: imageSize {image_size}, expected {face_bytes} for {n}² RGBA32F faces"));
        }
        at += 4;
        // Faces of n² RGBA32F texels are multiples of 4 bytes: no padding.
        let end = at + 6 * face_bytes;
        let data = b.get(at..end).ok_or_else(|| format!("level {k} truncated"))?;
        levels.push(data.chunks_exact(16).map(|t| Format::Rgba32f.decode(t)).collect());
        at = end;
    }
    Ok(Ktx1Cube { size, levels })
}

/// cmft's level schedule: level k holds `2^(scale·(1 − k/(L − 1)) + bias)`
/// (cmft `specularPowerFor`; with `--lightingModel phong` the power is used
/// as is). `lod(s)` inverts it continuously, clamped to the chain.
struct CmftSchedule {
    levels: usize,
    scale: f64,
    bias: f64,
}

impl CmftSchedule {
    fn shininess(&self, k: usize) -> f64 {
        let g = (1.0 - k as f64 / (self.levels - 1) as f64).max(0.0);
        (self.scale * g + self.bias).exp2()
    }

    fn lod(&self, s: f64) -> f64 {
        let g = (s.max(1e-12).log2() - self.bias) / self.scale;
        ((1.0 - g) * (self.levels - 1) as f64).clamp(0.0, (self.levels - 1) as f64)
    }
}

/// Queries `(d, s)` and their exact values.
type Pooled = (Vec<(DVec3, f64)>, Vec<[f64; 3]>);

struct Stats {
    median: f64,
    p99: f64,
    /// `metrics::level_difference`, unrounded.
    mean8: f64,
    /// `ErrorSummary`'s mean 8-bit difference, rounded levels (`msenv bench`'s column).
    mean8_rounded: f64,
}

fn stats(approx: &[[f64; 3]], exact: &[[f64; 3]], exposure: f64) -> Stats {
    let rel: Vec<f64> = approx.iter().zip(exact).map(|(a, e)| relative_error(*a, *e)).collect();
    let mean8 = approx.iter().zip(exact).map(|(a, e)| msenv_core::metrics::level_difference(*a, *e, exposure)).sum::<f64>() / approx.len().max(1) as f64;
    let mean8_rounded = ErrorSummary::new(approx, exact, exposure).mean_8bit;
    Stats { median: quantile(&rel, 0.5), p99: quantile(&rel, 0.99), mean8, mean8_rounded }
}

/// A one-level file (cmft `--filter none`: its lat-long → cube conversion
/// alone) against the panorama: each texel (every 7th) against the source
/// sampled bicubically at the texel's centre, and at the point cmft's
/// conversion reads, `u = 2i/n − 1` (the texel's corner); both through
/// `d = (x, y, −z)` of cmft's direction, and the centre through `d = (x, y, z)`
/// for contrast.
fn source_check(ll: &msenv_core::image::Image, peer: &Ktx1Cube) {
    use msenv_core::dir::{cube_point, cube_texel_dir};
    let n = peer.size;
    let (mut centre, mut corner, mut same) = (vec![], vec![], vec![]);
    for t in (0..6 * n * n).step_by(7) {
        let (f, j, i) = (t / (n * n), (t / n) % n, t % n);
        let v = peer.levels[0][t].map(|x| x as f64);
        let src = |d: DVec3| msenv_core::sample::sample_latlong(ll, d).map(|x| x as f64);
        let flip = |d: DVec3| DVec3::new(d.x, d.y, -d.z);
        let c = cube_texel_dir(f, i, j, n);
        centre.push(relative_error(v, src(flip(c))));
        same.push(relative_error(v, src(c)));
        let k = cube_point(f, 2.0 * i as f64 / n as f64 - 1.0, 2.0 * j as f64 / n as f64 - 1.0).normalize();
        corner.push(relative_error(v, src(flip(k))));
    }
    println!(
        "{n}² cube, one level, {} texels: against the source at the texel centre via (x, y, −z) median {:.3} % (p99 {:.2} %); at cmft's conversion point (texel corner) via (x, y, −z) median {:.3} % (p99 {:.2} %); at the centre via (x, y, z) median {:.3} %",
        centre.len(),
        100.0 * quantile(&centre, 0.5),
        100.0 * quantile(&centre, 0.99),
        100.0 * quantile(&corner, 0.5),
        100.0 * quantile(&corner, 0.99),
        100.0 * quantile(&same, 0.5)
    );
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 3 {
        eprintln!("usage: peer_cmft PANORAMA CMFT.ktx [queries (1000)] [glossScale (10)] [glossBias (1)]");
        std::process::exit(2);
    }
    let arg = |i: usize, d: f64| args.get(i).map(|s| s.parse::<f64>().expect("a number")).unwrap_or(d);
    let nq = arg(3, 1000.0) as usize;
    let l = msenv_io::load::load_environment(&[PathBuf::from(&args[1])], &Default::default()).unwrap();
    let peer = read_ktx1_cube(Path::new(&args[2])).unwrap_or_else(|e| panic!("{}: {e}", args[2]));
    let to_cmft = |d: DVec3| DVec3::new(d.x, d.y, -d.z);
    if peer.levels.len() == 1 {
        source_check(&l.env.to_latlong(), &peer);
        return;
    }
    let sched = CmftSchedule { levels: peer.levels.len(), scale: arg(4, 10.0), bias: arg(5, 1.0) };
    let cmft_at = |d: DVec3, s: f64| sample_chain_lod(&peer.levels, peer.size, to_cmft(d), sched.lod(s));

    // msenv's chain, as `msenv bench --layout cube`: baked, then read back
    // through its default texel format.
    let ll = l.env.to_latlong();
    let t = Instant::now();
    let f = Filter::new(&ll, Quality::Default.params());
    let t_pyr = t.elapsed().as_secs_f64();
    let map = LevelMap::resolution_matched(CUBE_SIZE, CUBE_LEVELS, CUBE_S_MAX);
    let t = Instant::now();
    let chain = CubeChain::bake(&f, CUBE_SIZE, map, Evaluation::RowKernels, &NoProgress);
    let t_bake = t.elapsed().as_secs_f64();
    let levels = chain.levels.iter().map(|lv| lv.iter().map(|&c| Format::Rgba16f.round_trip(c)).collect()).collect();
    let chain = CubeChain { levels, ..chain };

    let exposure = auto_exposure(&l.env);
    let r = ExactReference::new(&l.env);
    println!(
        "{}: msenv {CUBE_SIZE}² × {CUBE_LEVELS} (pyramid {t_pyr:.3} s + chain {t_bake:.3} s, {} threads), cmft {}² × {} from {}; exposure {exposure:.3}",
        l.source,
        rayon::current_num_threads(),
        peer.size,
        peer.levels.len(),
        args[2]
    );
    let fmt_levels = |s: &dyn Fn(usize) -> f64, n: usize| (0..n).map(|k| format!("{:.3}", s(k))).collect::<Vec<_>>().join(", ");
    println!("msenv levels' s: {}", fmt_levels(&|k| map.shininess(k), CUBE_LEVELS));
    println!("cmft levels' s (glossScale {}, glossBias {}): {}", sched.scale, sched.bias, fmt_levels(&|k| sched.shininess(k), sched.levels));

    // Direction convention: cmft's level 0 at its own s_0 against the exact
    // value, read with d' = (x, y, −z) and, for contrast, with d itself.
    let mut rng = SplitMix64(7);
    let s0 = sched.shininess(0);
    let q: Vec<(DVec3, f64)> = (0..200).map(|_| (rng.unit_vector(), s0)).collect();
    let exact = r.eval_many(&q, &NoProgress);
    let flip: Vec<[f64; 3]> = q.iter().map(|&(d, _)| sample_chain_lod(&peer.levels, peer.size, to_cmft(d), 0.0).map(|v| v as f64)).collect();
    let same: Vec<[f64; 3]> = q.iter().map(|&(d, _)| sample_chain_lod(&peer.levels, peer.size, d, 0.0).map(|v| v as f64)).collect();
    let (ef, es) = (stats(&flip, &exact, exposure), stats(&same, &exact, exposure));
    println!(
        "direction check, cmft level 0 at s = {s0:.0}, 200 directions: read at (x, y, −z) median {:.3} %, at (x, y, z) median {:.3} %",
        100.0 * ef.median,
        100.0 * es.median
    );
    println!();

    println!("| queries | msenv median | cmft median | ratio | msenv p99 | cmft p99 | ratio | msenv mean 8-bit | cmft mean 8-bit | (rounded, as bench) msenv / cmft |");
    println!("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |");
    let row = |name: &str, q: &[(DVec3, f64)], exact: &[[f64; 3]]| {
        let a: Vec<[f64; 3]> = q.iter().map(|&(d, s)| chain.sample(d, s).map(|v| v as f64)).collect();
        let b: Vec<[f64; 3]> = q.iter().map(|&(d, s)| cmft_at(d, s).map(|v| v as f64)).collect();
        let (ea, eb) = (stats(&a, exact, exposure), stats(&b, exact, exposure));
        println!(
            "| {name} | {:.3} % | {:.3} % | {:.2}× | {:.3} % | {:.3} % | {:.2}× | {:.3} | {:.3} | {:.3} / {:.3} |",
            100.0 * ea.median,
            100.0 * eb.median,
            eb.median / ea.median.max(1e-12),
            100.0 * ea.p99,
            100.0 * eb.p99,
            eb.p99 / ea.p99.max(1e-12),
            ea.mean8,
            eb.mean8,
            ea.mean8_rounded,
            eb.mean8_rounded
        );
    };

    // (a) Between levels: bench's queries.
    let mut rng = SplitMix64(1);
    let q: Vec<(DVec3, f64)> = (0..nq).map(|_| (rng.unit_vector(), rng.log_uniform(1.0, CUBE_S_MAX))).collect();
    let exact = r.eval_many(&q, &NoProgress);
    row(&format!("{nq} random, s log-uniform in [1, {CUBE_S_MAX}] (bench's, seed 1)"), &q, &exact);

    // (b) At each tool's own levels' shininess, 200 directions per level.
    let per = 200;
    let mut rng = SplitMix64(11);
    let mut all: [Pooled; 2] = Default::default();
    for (tool, n) in [(0, CUBE_LEVELS), (1, sched.levels)] {
        for k in 0..n {
            let s = if tool == 0 { map.shininess(k) } else { sched.shininess(k) };
            let q: Vec<(DVec3, f64)> = (0..per).map(|_| (rng.unit_vector(), s)).collect();
            let exact = r.eval_many(&q, &NoProgress);
            row(&format!("{} level {k}, s = {s:.3}", ["msenv", "cmft"][tool]), &q, &exact);
            all[tool].0.extend(q);
            all[tool].1.extend(exact);
        }
    }
    for (tool, (q, exact)) in all.iter().enumerate() {
        row(&format!("all {} levels' s ({} queries)", ["msenv", "cmft"][tool], q.len()), q, exact);
        // Without levels below s = 1, outside bench's queries (msenv's last level holds s ≈ 0.28).
        let keep: Vec<usize> = (0..q.len()).filter(|&i| q[i].1 >= 1.0 - 1e-9).collect();
        if keep.len() < q.len() {
            let (q, exact): Pooled = keep.iter().map(|&i| (q[i], exact[i])).unzip();
            row(&format!("{} levels' s ≥ 1 ({} queries)", ["msenv", "cmft"][tool], q.len()), &q, &exact);
        }
    }
    // Pooled over both schedules: each tool at its own levels' s.
    let own = |tool: usize| -> Stats {
        let (q, exact) = &all[tool];
        let v: Vec<[f64; 3]> = q.iter().map(|&(d, s)| if tool == 0 { chain.sample(d, s) } else { cmft_at(d, s) }.map(|v| v as f64)).collect();
        stats(&v, exact, exposure)
    };
    let (a, b) = (own(0), own(1));
    println!();
    println!(
        "each at its own levels' s: msenv median {:.3} %, p99 {:.3} %, mean 8-bit {:.3}; cmft median {:.3} %, p99 {:.3} %, mean 8-bit {:.3}; ratio cmft/msenv median {:.2}×, p99 {:.2}×",
        100.0 * a.median,
        100.0 * a.p99,
        a.mean8,
        100.0 * b.median,
        100.0 * b.p99,
        b.mean8,
        b.median / a.median.max(1e-12),
        b.p99 / a.p99.max(1e-12)
    );
}
