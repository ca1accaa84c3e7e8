//! Experiment: the GGX chain's fitted levels fitted *jointly* to the
//! trilinear fetch, at their own r and at the r halfway between levels
//! (lod k + ½), against the independent fit (`cube_fit`, what the bake
//! stores) and point values: error at the levels' own r and at random r.
//! Measures a trade-off the bake does not make (docs/PERFORMANCE.md, "Coarse
//! cube levels fitted to the fetch"), with `cube_fit`'s solver.
//! `cargo run --release -p msenv-io --example chain_blend_fit -- PANORAMA [mid weight] [queries] [iterations]`
use msenv_core::cube_fit;
use msenv_core::dir;
use msenv_core::filter::{Evaluation, Filter, Quality};
use msenv_core::ibl::{IblChain, IblLobe, RoughnessMapping};
use msenv_core::metrics::{quantile, relative_error};
use msenv_core::microfacet::PerceptualRoughness;
use msenv_core::progress::NoProgress;
use msenv_core::reference::ExactReference;
use msenv_core::rng::SplitMix64;
use msenv_core::sample::fetch_taps;
use rayon::prelude::*;
use std::path::PathBuf;

type Taps = Vec<(usize, f32)>;

/// Face coordinates of the texel centres of an m² cube, face-major.
fn centres(m: usize) -> Vec<(usize, f64, f64)> {
    (0..6 * m * m).map(|k| (k / (m * m), 2.0 * ((k % m) as f64 + 0.5) / m as f64 - 1.0, 2.0 * (((k / m) % m) as f64 + 0.5) / m as f64 - 1.0)).collect()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let l = msenv_io::load::load_environment(&[PathBuf::from(&args[1])], &Default::default()).unwrap();
    let lambda: f64 = args.get(2).map_or(1.0, |s| s.parse().unwrap());
    let nq: usize = args.get(3).map_or(1400, |s| s.parse().unwrap());
    let iters: usize = args.get(4).map_or(20, |s| s.parse().unwrap());
    let ll = l.env.to_latlong();
    let f = Filter::new(&ll, Quality::Default.params());
    let r = ExactReference::new(&l.env);
    let (size, levels, mapping) = (256usize, 8usize, RoughnessMapping::Gltf);
    let chain = IblChain::bake(&f, size, IblLobe::Ggx, mapping, levels, Evaluation::RowKernels, &NoProgress).unwrap();
    let kern = |rr: f64| IblLobe::Ggx.kernel(PerceptualRoughness(rr)).unwrap();
    let nsz = |k: usize| (size >> k).max(1);
    let k0 = (0..levels).find(|&k| cube_fit::field_size(nsz(k)).is_some()).unwrap();
    // Unknown offsets per fitted level.
    let mut off = vec![0usize; levels + 1];
    for k in 0..levels {
        off[k + 1] = off[k] + if k >= k0 { 6 * nsz(k) * nsz(k) } else { 0 };
    }
    let (mut taps, mut w, mut y): (Vec<Taps>, Vec<f64>, Vec<[f64; 3]>) = (vec![], vec![], vec![]);
    let mut push = |m: usize, t: Vec<Taps>, field: Vec<[f32; 3]>, fixed: Vec<[f64; 3]>, weight: f64| {
        let total = |v: &[f32; 3]| v.iter().map(|&c| c.max(0.0) as f64).sum::<f64>();
        let mean = field.iter().map(total).sum::<f64>() / field.len() as f64;
        for (s, (tp, v)) in t.into_iter().zip(&field).enumerate() {
            let sa = dir::cube_texel_solid_angle(s % m, (s / m) % m, m);
            w.push(weight * sa / total(v).max(1e-3 * mean).powi(2));
            y.push(std::array::from_fn(|c| v[c] as f64 - fixed[s][c]));
            taps.push(tp);
        }
    };
    for (k, &o) in off.iter().enumerate().take(levels).skip(k0) {
        // Own r: the field at 2n.
        let n = nsz(k);
        let m = 2 * n;
        let field = IblChain::centre_values(&f, &kern(chain.roughness(k)), m, Evaluation::RowKernels, &NoProgress);
        let t: Vec<Taps> = centres(m).into_iter().map(|(fc, a, b)| fetch_taps(n, fc, a, b).iter().map(|&(i, wt)| (o + i, wt)).collect()).collect();
        push(m, t, field, vec![[0.0; 3]; 6 * m * m], 1.0);
    }
    for k in (k0 - 1)..(levels - 1) {
        // Halfway between level k and k+1, on level k's grid (n_k = 2 n_{k+1}).
        let m = nsz(k);
        let rm = 0.5 * (chain.roughness(k) + chain.roughness(k + 1));
        let field = IblChain::centre_values(&f, &kern(rm), m, Evaluation::RowKernels, &NoProgress);
        let mut fixed = vec![[0.0f64; 3]; 6 * m * m];
        let t: Vec<Taps> = centres(m)
            .into_iter()
            .enumerate()
            .map(|(s, (fc, a, b))| {
                let mut t: Taps = vec![];
                for (lk, half) in [(k, 0.5f32), (k + 1, 0.5)] {
                    for (i, wt) in fetch_taps(nsz(lk), fc, a, b) {
                        if lk >= k0 {
                            t.push((off[lk] + i, half * wt));
                        } else {
                            let v = chain.levels[lk][i];
                            for c in 0..3 {
                                fixed[s][c] += (half * wt) as f64 * v[c] as f64;
                            }
                        }
                    }
                }
                t
            })
            .collect();
        push(m, t, field, fixed, lambda);
    }
    let x0: Vec<[f64; 3]> = (k0..levels).flat_map(|k| chain.levels[k].iter().map(|v| v.map(|c| c as f64))).collect();
    let t0 = std::time::Instant::now();
    let x = cube_fit::conjugate_gradients(&taps, &w, &y, x0, iters);
    println!("{}: joint fit of levels {k0}..{} ({} unknowns, {} samples, mid weight {lambda}) in {:.3} s", l.source, levels - 1, x.len(), taps.len(), t0.elapsed().as_secs_f64());
    let mut joint = chain.levels.clone();
    for k in k0..levels {
        joint[k] = x[off[k]..off[k + 1]].iter().map(|v| v.map(|c| c.max(0.0) as f32)).collect();
    }
    let point: Vec<Vec<[f32; 3]>> = (0..levels).map(|k| if k >= k0 { IblChain::centre_values(&f, &kern(chain.roughness(k)), nsz(k), Evaluation::RowKernels, &NoProgress) } else { chain.levels[k].clone() }).collect();
    let sample = |lv: &[Vec<[f32; 3]>], d, rr: f64| msenv_core::layout::sample_chain_lod(lv, size, d, mapping.lod(rr, levels));
    let mut rng = SplitMix64(41);
    let r_lo = chain.roughness(k0 - 1);
    let qs: Vec<_> = (0..nq).map(|i| (rng.unit_vector(), if i % 2 == 0 { r_lo + (1.0 - r_lo) * rng.next_f64() } else { chain.roughness(k0 + (i / 2) % (levels - k0)) })).collect();
    let e: Vec<(bool, [f64; 3])> = qs
        .par_iter()
        .enumerate()
        .map(|(i, &(d, rr))| {
            let x = r.eval_kernel(d, &kern(rr));
            (i % 2 == 0, [sample(&point, d, rr), sample(&chain.levels, d, rr), sample(&joint, d, rr)].map(|v| relative_error(v.map(|c| c as f64), x)))
        })
        .collect();
    for (between, name) in [(true, format!("any r in [{r_lo:.3}, 1]")), (false, "the fitted levels' own r".to_string())] {
        let pick = |j: usize| -> Vec<f64> { e.iter().filter(|(b, _)| *b == between).map(|(_, v)| v[j]).collect() };
        let s = |v: Vec<f64>| format!("{:.3} % / {:.2} %", 100.0 * quantile(&v, 0.5), 100.0 * quantile(&v, 0.99));
        println!("  {name:<28} point {} | fitted (the bake) {} | joint {}", s(pick(0)), s(pick(1)), s(pick(2)));
    }
}
