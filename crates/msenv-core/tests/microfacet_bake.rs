//! Analytic truths for the microfacet bake: the filter's GGX, Charlie and
//! Lambert kernels against the closed forms and the exact prefilter
//! integral, and the roughness-indexed chain.

mod common;
use common::sky;
use msenv_core::cube_fit;
use msenv_core::dir;
use msenv_core::env::Environment;
use msenv_core::filter::{Evaluation, Filter, Kernel, Quality};
use msenv_core::ibl::{IblChain, IblLobe, RoughnessMapping};
use msenv_core::image::Image;
use msenv_core::metrics::{quantile, relative_error};
use msenv_core::microfacet::ggx::{d_ggx, normalization};
use msenv_core::microfacet::{PerceptualRoughness, RadialLobe};
use msenv_core::progress::NoProgress;
use msenv_core::reference::ExactReference;
use msenv_core::rng::SplitMix64;
use msenv_core::sample::sample_latlong;
use msenv_core::DVec3;

fn kernels() -> Vec<(String, Kernel)> {
    let mut v = vec![("lambert".to_string(), Kernel::Lambert)];
    for r in [0.1, 1.0 / 7.0, 0.3, 0.5, 0.8, 1.0] {
        let a = PerceptualRoughness(r).alpha();
        v.push((format!("ggx r={r:.3}"), Kernel::ggx(a).unwrap()));
        v.push((format!("charlie r={r:.3}"), Kernel::charlie(a).unwrap()));
    }
    v
}

#[test]
fn white_furnace_for_every_kernel_and_chain() {
    let c = [0.7f32, 1.3, 2.9];
    let im = Image::filled(256, 128, c);
    let f = Filter::new(&im, Quality::Default.params());
    let mut rng = SplitMix64(3);
    for (name, k) in kernels() {
        for _ in 0..40 {
            let d = rng.unit_vector();
            let v = f.eval_kernel(d, &k);
            for ch in 0..3 {
                assert!((v[ch] / c[ch] - 1.0).abs() < 2e-5, "{name} at {d:?}: {v:?}");
            }
        }
    }
    // The kernel maps: sums and weights interpolated alike, so the constant
    // comes back at any direction, between grid texels too.
    for (name, k) in kernels() {
        let map = f.kernel_map(&k);
        for _ in 0..40 {
            let d = rng.unit_vector();
            let v = map.sample(d).unwrap();
            for ch in 0..3 {
                assert!((v[ch] / c[ch] - 1.0).abs() < 2e-5, "{name} map at {d:?}: {v:?}");
            }
        }
    }
    for eval in [Evaluation::TexelCentres, Evaluation::RowKernels] {
        for (lobe, size, levels) in [(IblLobe::Ggx, 16, 5), (IblLobe::Charlie, 16, 5), (IblLobe::Lambertian, 16, 1), (IblLobe::Ggx, 256, 8)] {
            let chain = IblChain::bake(&f, size, lobe, RoughnessMapping::Gltf, levels, eval, &NoProgress).unwrap();
            for (k, level) in chain.levels.iter().enumerate() {
                for px in level {
                    for ch in 0..3 {
                        assert!((px[ch] / c[ch] - 1.0).abs() < 2e-5, "{lobe:?} {eval:?} level {k}: {px:?}");
                    }
                }
            }
        }
    }
}

/// The rows bake of a 256² × 8 GGX chain reads its sharp levels from kernel
/// maps (else this test would not test them) and its 2²–8² levels texel by
/// texel, where that costs less; Domes are refused by name.
#[test]
fn the_rows_chain_uses_maps_where_they_pay() {
    let im = sky(1024, 512, 2000.0);
    let f = Filter::new(&im, Quality::Default.params());
    let pays = |r: f64, n: usize| {
        let k = IblLobe::Ggx.kernel(PerceptualRoughness(r)).unwrap();
        f.kernel_map_pays(&k, f.truncation_cos(&k), 6 * n * n)
    };
    assert!(pays(1.0 / 7.0, 128) && pays(2.0 / 7.0, 64) && pays(3.0 / 7.0, 32));
    assert!(!pays(5.0 / 7.0, 8) && !pays(1.0, 2));
    let e = IblChain::bake(&f, 16, IblLobe::Ggx, RoughnessMapping::Gltf, 5, Evaluation::Domes, &NoProgress).unwrap_err();
    assert!(e.to_string().contains("--eval domes"), "{e}");
}

/// The kernel maps against the exact prefilter integral on the sun sky, at
/// the roughness of every level of an 8-level chain: the same bar as the
/// texel evaluation (median ≤ 0.2 %, p99 ≤ 2 %), though the maps read the
/// coarse levels at texel centres and are resampled.
#[test]
fn kernel_maps_match_the_exact_prefilter_integral() {
    // One map per kernel: the helper asks for each kernel's directions in a row.
    let maps = std::cell::RefCell::new(None::<(Kernel, msenv_core::filter::KernelMap)>);
    meets_the_bar_on_the_sun_sky("map", 22, |f, d, kernel| {
        let mut m = maps.borrow_mut();
        if m.as_ref().is_none_or(|(k, _)| k != kernel) {
            *m = Some((*kernel, f.kernel_map(kernel)));
        }
        m.as_ref().unwrap().1.sample(d).unwrap()
    });
}

/// Images a few texels big (the fuzzer's bake reaches them): the rows chain
/// of every lobe bakes, finite, and a constant stays that constant.
#[test]
fn rows_chains_of_tiny_images_keep_a_constant() {
    for (w, h) in [(1usize, 1usize), (2, 1), (3, 1), (4, 2), (5, 3), (8, 4)] {
        let im = Image::filled(w, h, [1.5, 1.5, 1.5]);
        let f = Filter::new(&im, Quality::Default.params());
        for (lobe, levels) in [(IblLobe::Ggx, 5), (IblLobe::Charlie, 5), (IblLobe::Lambertian, 1)] {
            let chain = IblChain::bake(&f, 16, lobe, RoughnessMapping::Gltf, levels, Evaluation::RowKernels, &NoProgress).unwrap();
            for (k, level) in chain.levels.iter().enumerate() {
                for px in level {
                    for ch in 0..3 {
                        assert!((px[ch] - 1.5).abs() < 1e-4, "{w}x{h} {lobe:?} level {k}: {px:?}");
                    }
                }
            }
        }
    }
}

#[test]
fn phong_through_the_kernel_path_is_the_same_bits() {
    let im = sky(256, 128, 2000.0);
    let f = Filter::new(&im, Quality::Default.params());
    let mut rng = SplitMix64(11);
    for _ in 0..200 {
        let d = rng.unit_vector();
        let s = rng.log_uniform(0.5, 4000.0);
        assert_eq!(f.eval(d, s), f.eval_kernel(d, &Kernel::phong(s)));
    }
}

/// One bright texel: the exact reference is `L ΔΩ K(d·ω)`, and K is GGX's
/// closed form `D(h)·x/N(α)` (written out here from `d_ggx` and the
/// closed-form normalisation, not through the kernel under test).
#[test]
fn single_texel_exact_reference_is_the_closed_form_kernel() {
    let (w, h) = (64, 32);
    let (tx, ty) = (20, 9);
    let mut im = Image::filled(w, h, [0.0; 3]);
    im.data[ty * w + tx] = [5.0, 5.0, 5.0];
    let omega = dir::latlong_texel_dir(tx, ty, w, h);
    let da = dir::latlong_texel_solid_angle(ty, w, h);
    let env = Environment::LatLong(im);
    let r = ExactReference::new(&env);
    let mut rng = SplitMix64(5);
    for rough in [0.2, 0.5, 0.9] {
        let alpha = PerceptualRoughness(rough).alpha();
        let k = Kernel::ggx(alpha).unwrap();
        let n = normalization(alpha).unwrap();
        for _ in 0..50 {
            let d = (omega + 0.8 * rng.unit_vector()).normalize();
            let x = d.dot(omega);
            let want = if x > 0.0 { 5.0 * da * d_ggx(((1.0 + x) / 2.0).sqrt(), alpha.0) * x / n } else { 0.0 };
            // The texel sum (`eval_kernel` integrates these lobes, narrower
            // than 3 texels of 64×32 below r ≈ 0.54, over the bilinear
            // reconstruction instead: `near_field`'s tests).
            let got = r.point_sum_kernel(d, &k)[0];
            assert!((got - want).abs() <= 1e-12 * want.max(1e-30), "r={rough} x={x}: {got} vs {want}");
        }
    }
}

/// The exact reference of a constant environment is that constant: the
/// kernels are normalised over the sphere (up to the Riemann sum of the
/// lobe over 512×256 texels, tiny for these widths; GGX's r = 0.1, α =
/// 0.01, under a texel per σ, by its near field).
#[test]
fn exact_reference_of_a_constant_is_the_constant() {
    let env = Environment::LatLong(Image::filled(512, 256, [1.0; 3]));
    let r = ExactReference::new(&env);
    for (name, k) in kernels() {
        let v = r.eval_kernel(DVec3::new(0.3, 0.5, -0.8), &k)[0];
        assert!((v - 1.0).abs() < 2e-3, "{name}: {v}");
    }
}

/// The filter against the exact prefilter integral on a sky with a sun
/// (dynamic range 2000:1): the accuracy bar, median ≤ 0.2 %,
/// p99 ≤ 2 %, at every roughness of an 8-level chain.
#[test]
fn filter_matches_the_exact_prefilter_integral() {
    meets_the_bar_on_the_sun_sky("texel", 21, |f, d, kernel| f.eval_kernel(d, kernel));
}

/// `eval(filter, d, kernel)` against the exact prefilter integral on the sun
/// sky (512×256, 2000:1) at 120 random directions, at the roughness of every
/// level of an 8-level GGX and Charlie chain and for Lambert: median ≤ 0.2 %,
/// p99 ≤ 2 %. The kernels come one after the other (a caller may cache).
fn meets_the_bar_on_the_sun_sky(name: &str, seed: u64, eval: impl Fn(&Filter, DVec3, &Kernel) -> [f32; 3]) {
    let im = sky(512, 256, 2000.0);
    let env = Environment::LatLong(im.clone());
    let f = Filter::new(&im, Quality::Default.params());
    let r = ExactReference::new(&env);
    let mut rng = SplitMix64(seed);
    for (lobe, ks) in [(IblLobe::Ggx, 1..8), (IblLobe::Charlie, 2..8), (IblLobe::Lambertian, 0..1)] {
        for k in ks {
            let rough = RoughnessMapping::Gltf.roughness(k, 8);
            let kernel = lobe.kernel(PerceptualRoughness(rough.max(1e-3))).unwrap();
            let errs: Vec<f64> = (0..120)
                .map(|_| {
                    let d = rng.unit_vector();
                    relative_error(eval(&f, d, &kernel).map(|v| v as f64), r.eval_kernel(d, &kernel))
                })
                .collect();
            let (med, p99) = (quantile(&errs, 0.5), quantile(&errs, 0.99));
            eprintln!("{name}: {lobe:?} r={rough:.3}: median {:.4} % p99 {:.3} %", 100.0 * med, 100.0 * p99);
            assert!(med <= 2e-3 && p99 <= 2e-2, "{name}: {lobe:?} r={rough}: median {med} p99 {p99}");
        }
    }
}

#[test]
fn chain_levels_hold_their_roughness_and_level_zero_is_the_source() {
    let im = sky(128, 64, 50.0);
    let f = Filter::new(&im, Quality::Default.params());
    for mapping in [RoughnessMapping::Gltf, RoughnessMapping::Filament] {
        let chain = IblChain::bake(&f, 16, IblLobe::Ggx, mapping, 5, Evaluation::TexelCentres, &NoProgress).unwrap();
        assert_eq!(chain.levels.len(), 5);
        for k in 0..5 {
            let n = chain.level_size(k);
            assert_eq!(chain.levels[k].len(), 6 * n * n);
            let rk = chain.roughness(k);
            let kernel = (k > 0).then(|| IblLobe::Ggx.kernel(PerceptualRoughness(rk)).unwrap());
            // The kernel's levels: faces this small are stored fitted to the
            // fetch from the level's field at twice the size (`cube_fit`).
            let fitted = kernel.as_ref().map(|kr| {
                let m = cube_fit::field_size(n).expect("a 16² chain's levels are all fitted");
                let field: Vec<[f32; 3]> = (0..6 * m * m).map(|t| f.eval_kernel(dir::cube_texel_dir(t / (m * m), t % m, (t / m) % m, m), kr)).collect();
                cube_fit::fit_from_field(n, &field)
            });
            for (t, px) in chain.levels[k].iter().enumerate().step_by(7) {
                let (face, j, i) = (t / (n * n), (t / n) % n, t % n);
                let d = dir::cube_texel_dir(face, i, j, n);
                match &fitted {
                    Some(level) => assert_eq!(*px, level[t], "{mapping:?} level {k} texel {t}"),
                    // The source read at the texel centre (its texture
                    // coordinates from `dir::CubeUv`, within 1e-12 of
                    // `latlong_uv`'s, so to f32 rounding).
                    None => {
                        let want = sample_latlong(&im, d);
                        for c in 0..3 {
                            assert!((px[c] - want[c]).abs() <= 1e-6 * want[c].abs().max(1e-3), "{mapping:?} level 0 texel {t}: {px:?} vs {want:?}");
                        }
                    }
                }
                // The sampler at the level's own roughness reads the level
                // (bilinear at a texel centre is the texel).
                let got = chain.sample(d, rk);
                for c in 0..3 {
                    assert!((got[c] - px[c]).abs() <= 1e-5 * px[c].abs().max(1e-3), "{mapping:?} k={k}: {got:?} {px:?}");
                }
            }
        }
    }
    // The truncation bound the chain's Charlie levels use is the lobe's own.
    let c = msenv_core::microfacet::CharlieLobe::new(PerceptualRoughness(0.5).alpha()).unwrap();
    assert_eq!(Kernel::Charlie(c).truncation_cos(1e-4), c.truncation_cos(1e-4));
}

/// The GGX volume: a constant environment everywhere (white furnace, every
/// radius and roughness, sharpened); its field at a voxel's own direction
/// and roughness is the filter's value there (the mapping and the texcoord
/// convention agree) for radii in [0.2, 1], and zero past the sharpening's
/// reach; and the volume is that field sharpened for the fetch.
#[test]
fn ggx_volume_white_furnace_and_voxel_values() {
    use msenv_core::ibl::{IblVolume, RoughnessRadius, RoughnessRadiusKind};
    let c = [0.7f32, 1.3, 2.9];
    let flat = Image::filled(128, 64, c);
    let f = Filter::new(&flat, Quality::Default.params());
    let radius = RoughnessRadius { kind: RoughnessRadiusKind::Log, r_min: 0.2, rho_min: 0.15 };
    for eval in [Evaluation::TexelCentres, Evaluation::RowKernels] {
        let v = IblVolume::bake(&f, 10, IblLobe::Ggx, radius, eval, &NoProgress).unwrap();
        let mut rng = SplitMix64(9);
        for _ in 0..300 {
            let d = rng.unit_vector();
            let r = rng.next_f64();
            let got = v.sample(d, r);
            for ch in 0..3 {
                assert!((got[ch] / c[ch] - 1.0).abs() < 2e-5, "{eval:?} r={r}: {got:?}");
            }
        }
    }
    assert!(IblVolume::bake(&f, 10, IblLobe::Charlie, radius, Evaluation::TexelCentres, &NoProgress).is_err());
    let im = sky(128, 64, 50.0);
    let f = Filter::new(&im, Quality::Default.params());
    let n = 12;
    let v = IblVolume::bake_field(&f, n, IblLobe::Ggx, radius, Evaluation::TexelCentres, &NoProgress).unwrap();
    let mut sharpened = v.data.clone();
    msenv_core::layout::Volume::sharpen_for_trilinear(&mut sharpened, n, msenv_core::ibl::GGX_VOLUME_SHARPEN);
    assert_eq!(IblVolume::bake(&f, n, IblLobe::Ggx, radius, Evaluation::TexelCentres, &NoProgress).unwrap().data, sharpened);
    let field_reach = msenv_core::layout::Volume::field_reach(n);
    let mut checked = 0;
    for (idx, px) in v.data.iter().enumerate().step_by(7) {
        let (i, j, k) = (idx % n, (idx / n) % n, idx / (n * n));
        let p = DVec3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5) * (2.0 / n as f64) - DVec3::ONE;
        let len = p.length();
        if len > field_reach {
            assert_eq!(*px, [0.0; 3], "voxel {idx} past the reach");
            continue;
        }
        if !(0.2..=1.0).contains(&len) {
            continue;
        }
        checked += 1;
        let r = radius.roughness(len);
        assert!((radius.rho(r) - len).abs() < 1e-12);
        let want = f.eval_kernel(p / len, &IblLobe::Ggx.kernel(PerceptualRoughness(r)).unwrap());
        assert_eq!(*px, want, "voxel {idx}");
    }
    assert!(checked > 50, "{checked} voxels checked");
}

/// The GGX volume by shells of kernel maps (the default) against the exact
/// prefilter integral on the sun sky at any roughness in [r_min, 1], beside
/// the volume baked voxel by voxel (the reference evaluation): median
/// ≤ 0.2 % and within 2× the reference's; p99 within 10 % of the
/// reference's. At 48³ (a test's budget) the voxel grid's own trilinear
/// fetch dominates p99 for both (~10 % next to the sun); the bar at
/// 128³ is measured in docs/PERFORMANCE.md.
#[test]
fn ggx_volume_by_shells_matches_the_exact_integral() {
    use msenv_core::ibl::{IblVolume, RoughnessRadius, RoughnessRadiusKind};
    let im = sky(512, 256, 2000.0);
    let env = Environment::LatLong(im.clone());
    let f = Filter::new(&im, Quality::Default.params());
    let exact = ExactReference::new(&env);
    let radius = RoughnessRadius { kind: RoughnessRadiusKind::Linear, r_min: 0.18, rho_min: 0.15 };
    let n = 48;
    let rows = IblVolume::bake(&f, n, IblLobe::Ggx, radius, Evaluation::RowKernels, &NoProgress).unwrap();
    let texel = IblVolume::bake(&f, n, IblLobe::Ggx, radius, Evaluation::TexelCentres, &NoProgress).unwrap();
    let mut rng = SplitMix64(31);
    let (mut er, mut et) = (vec![], vec![]);
    for _ in 0..300 {
        let d = rng.unit_vector();
        let r = 0.18 + 0.82 * rng.next_f64();
        let x = exact.eval_kernel(d, &IblLobe::Ggx.kernel(PerceptualRoughness(r)).unwrap());
        er.push(relative_error(rows.sample(d, r).map(|v| v as f64), x));
        et.push(relative_error(texel.sample(d, r).map(|v| v as f64), x));
    }
    let (med, p99) = (quantile(&er, 0.5), quantile(&er, 0.99));
    let (med_t, p99_t) = (quantile(&et, 0.5), quantile(&et, 0.99));
    eprintln!("volume {n}³ by shells: median {:.4} % p99 {:.3} %; voxel by voxel {:.4} % / {:.3} %", 100.0 * med, 100.0 * p99, 100.0 * med_t, 100.0 * p99_t);
    assert!(med <= 2e-3, "median {med}");
    assert!(med <= 2.0 * med_t + 2e-4 && p99 <= 1.1 * p99_t, "shells {med} / {p99} against voxels {med_t} / {p99_t}");
}
