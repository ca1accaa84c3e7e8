//! `msenv demo`: the paper's experiments end to end on the embedded
//! default — a glossy bunny whose shininess comes from a texture, rendered
//! by brute force (three models), by the fast path with the volume and with
//! the cube chain, difference heat maps, a table of differences and times,
//! the same bunny as glTF metallic-roughness shaded by the GGX split sum
//! (`demo_ggx`), and a short dynamic sequence with a map baked per frame;
//! all of it in DIR/index.html.

use msenv::Plan;
use crate::common::Bar;
use crate::compare::{compare_8bit, heatmap};
use crate::scene_env::{self, SceneArgs};
use anyhow::{Context, Result};
use msenv_core::filter::{Evaluation, Filter};
use msenv_core::image::Image;
use msenv_core::layout::{CubeChain, LevelMap, Volume};
use msenv_core::render::brute::{Model, Reference, render_reference};
use msenv_core::render::raster::GBuffer;
use msenv_core::render::shade::{Background, FastModel, Lookup, sample_latlong_bilinear, shade_gbuffer};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

const ASSETS: &[(&str, &[u8])] = &[
    ("sunset.hdr", msenv::defaults::DEFAULT_ENV),
    ("bunny.obj", include_bytes!("../../../assets/bunny.obj")),
    ("shininess_waves.png", include_bytes!("../../../assets/shininess_waves.png")),
    ("scenes/bunny.toml", include_bytes!("../../../assets/scenes/bunny.toml")),
    ("README.md", include_bytes!("../../../assets/README.md")),
];

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output folder (index.html and every image).
    #[arg(long, default_value = "out/demo")]
    pub out: PathBuf,
    /// Image width (the references cost ~1.6 ms per covered pixel on 2 cores).
    #[arg(long, default_value_t = 320)]
    pub width: usize,
    #[arg(long, default_value_t = 240)]
    pub height: usize,
    /// Use this panorama instead of the embedded sunset.
    #[arg(long)]
    pub env: Option<PathBuf>,
    /// Frames of the dynamic sequence (0: none).
    #[arg(long, default_value_t = 8)]
    pub frames: usize,
    /// Only the exact reference (skip phong and modified).
    #[arg(long)]
    pub exact_only: bool,
}

struct Row {
    name: String,
    mean: [f64; 3],
    p999: [f64; 3],
    max: [u8; 3],
    flip: f64,
    heat: String,
}

fn save_png(dir: &Path, name: &str, im: &Image, exposure: f64) -> Result<String> {
    let rgb = msenv_core::metrics::to_rgb8(&im.data, exposure);
    msenv_io::save::write_png_rgb8(&dir.join(name), im.width, im.height, &rgb)?;
    Ok(name.to_string())
}

fn to8(im: &Image, e: f64) -> Vec<[u8; 3]> {
    msenv_core::metrics::to_rgb8_pixels(&im.data, e)
}

/// Mean 8-bit difference (max over channels of the per-channel means) per
/// shininess bin, inside the mask.
fn by_shininess(a: &Image, b: &Image, g: &GBuffer, e: f64, bins: &[f64]) -> Vec<(usize, f64)> {
    let (a8, b8) = (to8(a, e), to8(b, e));
    (0..bins.len() - 1)
        .map(|k| {
            let mask: Vec<bool> = (0..g.mask.len()).map(|i| g.mask[i] > 0.5 && (g.s[i] as f64) >= bins[k] && (g.s[i] as f64) < bins[k + 1]).collect();
            let d = msenv_core::metrics::ImageDiff::from_8bit(&a8, &b8, Some(&mask));
            (d.pixels, d.mean_max_channel())
        })
        .collect()
}

/// The same per bin of N·V (grazing views at the low end).
fn by_ndotv(a: &Image, b: &Image, g: &GBuffer, e: f64, bins: &[f64]) -> Vec<(usize, f64)> {
    let (a8, b8) = (to8(a, e), to8(b, e));
    let ndv = |i: usize| (0..3).map(|c| g.n[i][c] * g.v[i][c]).sum::<f32>() as f64;
    (0..bins.len() - 1)
        .map(|k| {
            let mask: Vec<bool> = (0..g.mask.len()).map(|i| g.mask[i] > 0.5 && ndv(i) >= bins[k] && ndv(i) < bins[k + 1]).collect();
            let d = msenv_core::metrics::ImageDiff::from_8bit(&a8, &b8, Some(&mask));
            (d.pixels, d.mean_max_channel())
        })
        .collect()
}

/// Writes the embedded demo assets (sunset, bunny, shininess texture, the
/// bunny scene, their licences) into `dir`; returns the scene's path.
pub fn write_assets(dir: &Path) -> Result<PathBuf> {
    std::fs::create_dir_all(dir.join("scenes")).with_context(|| format!("{}: cannot create", dir.display()))?;
    for (name, bytes) in ASSETS {
        msenv_io::save::atomic_write(&dir.join(name), bytes)?;
    }
    Ok(dir.join("scenes/bunny.toml"))
}

pub fn run(a: Args) -> Result<()> {
    let dir = &a.out;
    let assets = dir.join("assets");
    write_assets(&assets)?;
    let t_all = Instant::now();
    let sa = SceneArgs { scene: assets.join("scenes/bunny.toml"), width: Some(a.width), height: Some(a.height), exposure: None };
    let mut l = scene_env::load_scene(&sa)?;
    if let Some(p) = &a.env {
        let loaded = msenv_io::load::load_environment(std::slice::from_ref(p), &Default::default())?;
        l.exposure = msenv_core::metrics::auto_exposure(&loaded.env);
        l.scene.exposure = l.exposure;
        l.env = Some(loaded.env);
        l.env_path = p.clone();
    }
    let env = l.env.as_ref().expect("the demo scene names a panorama");
    let ll = env.to_latlong().into_owned();
    let e = l.exposure;
    let scene = &l.scene;
    let mut times: Vec<(String, f64)> = vec![];

    // The two layouts, with the defaults `msenv bake` uses.
    let plan = Plan::defaults(msenv::Layouts::Both);
    let t = Instant::now();
    let filter = Filter::new(&ll, plan.quality.params());
    let (vs, vmap) = plan.volume.unwrap();
    let bar = Bar::new(Volume::work_units(vs), "volume");
    let vol = Volume::bake(&filter, vs, vmap, plan.volume_eval, &bar);
    bar.finish();
    times.push((format!("bake volume {vs}³ ({})", plan.volume_eval.name()), t.elapsed().as_secs_f64()));
    let t = Instant::now();
    let (cs, cmap) = plan.cube.unwrap();
    let bar = Bar::new(CubeChain::work_units(cs, cmap.levels), "cube");
    let cube = CubeChain::bake(&filter, cs, cmap, plan.cube_eval, &bar);
    bar.finish();
    times.push((format!("bake cube {cs}² × {} ({})", cmap.levels, plan.cube_eval.name()), t.elapsed().as_secs_f64()));

    let t = Instant::now();
    let g = GBuffer::new(scene);
    times.push(("G-buffer (CPU raster)".into(), t.elapsed().as_secs_f64()));
    scene_env::write_gbuffer(&dir.join("gbuffer"), &g)?;
    let bg = Background::LatLong(&ll);
    let shade = |m: &dyn Lookup, model: FastModel, name: &str, times: &mut Vec<(String, f64)>| {
        let t = Instant::now();
        let im = shade_gbuffer(scene, &g, m, &bg, model);
        times.push((format!("fast path, {name} (CPU, 1 spp)"), t.elapsed().as_secs_f64()));
        im
    };
    let fast_vol = shade(&vol, FastModel::Prefiltered, "volume", &mut times);
    let fast_cube = shade(&cube, FastModel::Prefiltered, "cube", &mut times);
    // The Phong models' factors from the horizon table (render::horizon).
    let fast_vol_phong = shade(&vol, FastModel::Phong, "volume, phong table", &mut times);
    let fast_vol_corr = shade(&vol, FastModel::Modified, "volume, modified table", &mut times);

    // The GPU render (antialiased display image) where there is a device.
    let mut gpu_note = String::from("no GPU adapter: the fast path ran on the CPU only");
    if let Ok(gpu) = msenv_gpu::Gpu::new() {
        let r = msenv_gpu::Renderer::new(&gpu, scene, msenv_gpu::MapRef::Volume(&vol), msenv_gpu::BackgroundRef::LatLong(&ll), 4, FastModel::Prefiltered);
        if let Ok(r) = r {
            let t = Instant::now();
            if let Ok(im) = r.render() {
                times.push((format!("fast path, volume, GPU ×4 MSAA incl. read-back ({})", gpu.info.name), t.elapsed().as_secs_f64()));
                save_png(dir, "gpu_volume_msaa4.png", &im, e)?;
                let c = compare_8bit(im.width, im.height, to8(&im, e), to8(&msenv_core::render::shade::render_cpu(scene, &vol, &bg, 4, FastModel::Prefiltered), e), None);
                gpu_note = format!("GPU ({}) vs CPU render, both ×4 MSAA: mean 8-bit difference {:.3} / {:.3} / {:.3}", gpu.describe(), c.diff.mean[0], c.diff.mean[1], c.diff.mean[2]);
            }
        }
    }

    let reference = Reference::new(env);
    let bgf = |d: msenv_core::DVec3| sample_latlong_bilinear(&ll, d);
    let models: &[Model] = if a.exact_only { &[Model::Exact] } else { &[Model::Exact, Model::Phong, Model::Modified] };
    let mut refs = vec![];
    for &m in models {
        let bar = Bar::new(g.height as u64, &format!("{} ref", m.name()));
        let t = Instant::now();
        let im = render_reference(scene, &g, &reference, m, &bgf, &bar);
        bar.finish();
        times.push((format!("reference, {} ({} covered pixels × {} texels)", m.name(), g.covered(), env.texel_count()), t.elapsed().as_secs_f64()));
        msenv_io::save::write_exr(&dir.join(format!("ref_{}.exr", m.name())), &im)?;
        save_png(dir, &format!("ref_{}.png", m.name()), &im, e)?;
        refs.push((m, im));
    }
    save_png(dir, "fast_volume.png", &fast_vol, e)?;
    save_png(dir, "fast_cube.png", &fast_cube, e)?;
    save_png(dir, "fast_volume_phong.png", &fast_vol_phong, e)?;
    save_png(dir, "fast_volume_modified.png", &fast_vol_corr, e)?;
    msenv_io::save::write_exr(&dir.join("fast_volume.exr"), &fast_vol)?;
    msenv_io::save::write_exr(&dir.join("fast_cube.exr"), &fast_cube)?;

    let mask: Vec<bool> = g.mask.iter().map(|&m| m > 0.5).collect();
    let mut rows = vec![];
    let get = |m: Model| refs.iter().find(|(k, _)| *k == m).map(|(_, im)| im);
    let mut pairs: Vec<(&str, &Image, Model, &str)> = vec![("volume vs exact", &fast_vol, Model::Exact, "heat_volume_exact.png"), ("cube vs exact", &fast_cube, Model::Exact, "heat_cube_exact.png")];
    if !a.exact_only {
        pairs.push(("volume vs phong", &fast_vol, Model::Phong, "heat_volume_phong.png"));
        pairs.push(("cube vs phong", &fast_cube, Model::Phong, "heat_cube_phong.png"));
        pairs.push(("volume vs modified", &fast_vol, Model::Modified, "heat_volume_modified.png"));
        pairs.push(("volume, phong table vs phong", &fast_vol_phong, Model::Phong, "heat_volume_table_phong.png"));
        pairs.push(("volume, modified table vs modified", &fast_vol_corr, Model::Modified, "heat_volume_table_modified.png"));
    }
    for (name, im, m, heat) in pairs {
        let r = get(m).unwrap();
        let c = compare_8bit(im.width, im.height, to8(r, e), to8(im, e), Some(mask.clone()));
        msenv_io::save::write_png_rgb8(&dir.join(heat), im.width, im.height, &heatmap(&c, 8.0))?;
        rows.push(Row { name: name.into(), mean: c.diff.mean, p999: c.diff.p999, max: c.diff.max, flip: c.flip_mean, heat: heat.into() });
    }
    let s_bins = [0.0, 2.0, 8.0, 32.0, 128.0, 512.0, 1e9];
    let ndv_bins = [0.0, 0.1, 0.2, 0.4, 0.7, 1.01];
    let mut breakdown = String::new();
    if !a.exact_only {
        let (ph, mo) = (get(Model::Phong).unwrap(), get(Model::Modified).unwrap());
        let bs = [
            ("volume vs phong", by_shininess(&fast_vol, ph, &g, e, &s_bins)),
            ("volume vs modified", by_shininess(&fast_vol, mo, &g, e, &s_bins)),
            ("volume, phong table vs phong", by_shininess(&fast_vol_phong, ph, &g, e, &s_bins)),
            ("volume, modified table vs modified", by_shininess(&fast_vol_corr, mo, &g, e, &s_bins)),
            ("volume vs exact", by_shininess(&fast_vol, get(Model::Exact).unwrap(), &g, e, &s_bins)),
        ];
        let _ = writeln!(breakdown, "mean 8-bit difference (max over channels) by shininess s:");
        let _ = write!(breakdown, "  {:<34}", "");
        for k in 0..s_bins.len() - 1 {
            let _ = write!(breakdown, " {:>11}", if k + 2 == s_bins.len() { format!("≥{}", s_bins[k]) } else { format!("[{},{})", s_bins[k], s_bins[k + 1]) });
        }
        let _ = writeln!(breakdown);
        for (name, v) in &bs {
            let _ = write!(breakdown, "  {name:<34}");
            for (n, m) in v {
                let _ = write!(breakdown, " {:>11}", if *n == 0 { "-".into() } else { format!("{m:.3}") });
            }
            let _ = writeln!(breakdown);
        }
        let _ = write!(breakdown, "  {:<34}", "pixels");
        for (n, _) in &bs[0].1 {
            let _ = write!(breakdown, " {n:>11}");
        }
        let _ = writeln!(breakdown);
        let bn = by_ndotv(&fast_vol, ph, &g, e, &ndv_bins);
        let bt = by_ndotv(&fast_vol_phong, ph, &g, e, &ndv_bins);
        let _ = writeln!(breakdown, "volume vs phong by N·V (the horizon the prefiltered lobe ignores bites at grazing views), without | with the horizon table:");
        for k in 0..ndv_bins.len() - 1 {
            let _ = writeln!(breakdown, "  N·V in [{:.1}, {:.1}): {:>7} pixels, mean {:.3} | {:.3}", ndv_bins[k], ndv_bins[k + 1].min(1.0), bn[k].0, bn[k].1, bt[k].1);
        }
    }

    // glTF metallic-roughness: the split sum against its two references.
    let ggx = if a.exact_only { None } else { Some(crate::demo_ggx::run(&l, env, &ll, dir, e)?) };
    if let Some(gs) = &ggx {
        times.extend(gs.times.iter().cloned());
    }

    // The dynamic sequence: a map baked per frame.
    let mut seq_html = String::new();
    if a.frames > 0 {
        std::fs::create_dir_all(dir.join("sequence")).ok();
        let small = LevelMap::resolution_matched(128, 6, 2048.0);
        let p = msenv_core::seq::Synth::default();
        let (mut t_bake, mut t_shade) = (0.0, 0.0);
        for i in 0..a.frames {
            let frame = msenv_core::seq::synth_frame(&ll, i, a.frames, &p);
            let t = Instant::now();
            let f = Filter::new(&frame, plan.quality.params());
            let c = CubeChain::bake(&f, 128, small, Evaluation::RowKernels, &msenv_core::progress::NoProgress);
            t_bake += t.elapsed().as_secs_f64();
            let t = Instant::now();
            let im = shade_gbuffer(scene, &g, &c, &Background::LatLong(&frame), FastModel::Prefiltered);
            t_shade += t.elapsed().as_secs_f64();
            let name = format!("sequence/{i:04}.png");
            save_png(dir, &name, &im, e)?;
            let _ = write!(seq_html, "<img src=\"{name}\" width=\"{}\">", a.width / 2);
        }
        times.push((format!("sequence: bake {} frames, 128² cube × 6 (rows), mean per frame", a.frames), t_bake / a.frames as f64));
        times.push(("sequence: shade per frame (CPU, 1 spp)".into(), t_shade / a.frames as f64));
    }
    times.push(("demo total".into(), t_all.elapsed().as_secs_f64()));

    // The table, on the terminal and in the page.
    let mut table = String::new();
    let _ = writeln!(table, "{:<34} {:>22} {:>18} {:>14} {:>7}", "fast path vs reference (mask)", "mean 8-bit R/G/B", "p99.9 R/G/B", "max R/G/B", "FLIP");
    for r in &rows {
        let _ = writeln!(
            table,
            "{:<34} {:>6.3} {:>6.3} {:>6.3}    {:>4} {:>4} {:>4}    {:>3} {:>3} {:>3}  {:>7.4}",
            r.name, r.mean[0], r.mean[1], r.mean[2], r.p999[0], r.p999[1], r.p999[2], r.max[0], r.max[1], r.max[2], r.flip
        );
    }
    let mut ttable = String::new();
    for (n, t) in &times {
        let _ = writeln!(ttable, "{n:<70} {t:>9.3} s");
    }
    println!("msenv demo: {}×{}, {} covered pixels, panorama {}, exposure {e:.3}", a.width, a.height, g.covered(), l.env_path.display());
    print!("{table}\n{breakdown}\n{}{ttable}", ggx.as_ref().map(|g| format!("{}\n", g.text)).unwrap_or_default());
    println!("{gpu_note}");
    let mut html = String::new();
    let _ = write!(
        html,
        "<!doctype html><meta charset=utf-8><title>msenv demo</title>\
<style>body{{font-family:sans-serif;max-width:1400px;margin:2em auto}}img{{margin:2px}}pre{{background:#f4f4f4;padding:1em}}figure{{display:inline-block;margin:4px}}</style>\
<h1>msenv demo</h1><p>The Stanford bunny, shininess from a texture (s = 1…1024), under {} at exposure {e:.3}; {}×{}, {} covered pixels. \
Fast path = kd·S(N,1) + ks·S(R,s) from the baked map; references = brute force over every texel (DESIGN §2).</p>",
        l.env_path.display(),
        a.width,
        a.height,
        g.covered()
    );
    let fig = |src: &str, cap: &str| format!("<figure><img src=\"{src}\"><figcaption>{cap}</figcaption></figure>");
    html.push_str("<h2>Renders</h2>");
    for (m, _) in &refs {
        html.push_str(&fig(&format!("ref_{}.png", m.name()), &format!("reference: {}", m.name())));
    }
    html.push_str(&fig("fast_volume.png", "fast path: volume"));
    html.push_str(&fig("fast_cube.png", "fast path: cube chain"));
    html.push_str(&fig("fast_volume_phong.png", "volume × H(s, N·V) (horizon table)"));
    html.push_str(&fig("fast_volume_modified.png", "volume × M(s, N·V) (cosine table)"));
    if dir.join("gpu_volume_msaa4.png").exists() {
        html.push_str(&fig("gpu_volume_msaa4.png", "GPU, volume, ×4 MSAA"));
    }
    html.push_str("<h2>Differences (8-bit, max over channels; 0 → 8+)</h2>");
    for r in &rows {
        html.push_str(&fig(&r.heat, &r.name));
    }
    let _ = write!(html, "<h2>Table</h2><pre>{table}</pre><pre>{breakdown}</pre>");
    if let Some(gs) = &ggx {
        html.push_str(&gs.html);
    }
    let _ = write!(html, "<h2>Times</h2><pre>{ttable}</pre><p>{gpu_note}</p>");
    if !seq_html.is_empty() {
        let _ = write!(html, "<h2>Dynamic sequence</h2><p>{} frames from the still panorama (rotation, a moving bright light, exposure drift), a 128² cube chain baked per frame.</p>{seq_html}", a.frames);
    }
    msenv_io::save::atomic_write(&dir.join("index.html"), html.as_bytes())?;
    eprintln!("msenv: wrote {}", dir.join("index.html").display());
    Ok(())
}
