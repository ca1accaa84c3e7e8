//! The demo's glTF section (issue 12): the same bunny as a metallic-roughness
//! material (gold, its roughness the shininess texture's through the one
//! conversion), shaded by the split sum from the GGX volume, against the
//! split sum with exact parts (the maps' error) and the full GGX integral
//! (the split sum's), with heat maps and the breakdown by roughness and N·V.

use crate::common::Bar;
use crate::compare::{BAND_EDGES, bands, compare_8bit, heatmap};
use anyhow::Result;
use msenv::scene::LoadedScene;
use msenv_core::env::Environment;
use msenv_core::image::Image;
use msenv_core::render::brute::{Model, Reference, render_reference};
use msenv_core::render::material::{Brdf, Colour, Material, MetallicRoughness, ShininessSource, Texture};
use msenv_core::render::raster::GBuffer;
use msenv_core::render::shade::{Background, Shading, sample_latlong_bilinear, shade_gbuffer_with};
use msenv_core::shininess::Shininess;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// What the section adds to the page and the terminal.
pub struct GgxSection {
    pub html: String,
    pub text: String,
    pub times: Vec<(String, f64)>,
}

/// A Phong material as glTF metallic-roughness: gold, metallic, its
/// shininess (constant or texture) as perceptual roughness.
fn as_gold(m: &Material) -> Material {
    let roughness = match &m.shininess {
        ShininessSource::Const(s) => ShininessSource::roughness(Shininess(*s).perceptual().0),
        ShininessSource::Roughness(t) => ShininessSource::Roughness(t.clone()),
        ShininessSource::Exponential { texture, .. } | ShininessSource::Direct(texture) => {
            // The shininess each texel stands for, as roughness.
            let data = (0..texture.data.len())
                .map(|i| {
                    let uv = glam::Vec2::new(((i % texture.width) as f32 + 0.5) / texture.width as f32, ((i / texture.width) as f32 + 0.5) / texture.height as f32);
                    [m.shininess.both_at(uv).1 as f32; 3]
                })
                .collect();
            ShininessSource::Roughness(Texture { width: texture.width, height: texture.height, data })
        }
    };
    MetallicRoughness { base: Colour::Const([0.95, 0.70, 0.40]), metallic: Colour::Const([1.0; 3]), roughness }.material()
}

/// `ll`: the scene's panorama, lat-long (`env` its own form, for the references).
pub fn run(l: &LoadedScene, env: &Environment, ll: &Image, dir: &Path, exposure: f64) -> Result<GgxSection> {
    let mut times = vec![];
    let mut scene = l.scene.clone();
    scene.brdf = Brdf::Ggx;
    for o in &mut scene.objects {
        o.material = as_gold(&o.material);
    }
    let t = Instant::now();
    let maps = msenv::scene::split_sum_maps(ll, msenv::Layouts::Volume, msenv_core::filter::Quality::Default, None, scene.min_roughness(), &crate::common::TermBars)?;
    times.push(("glTF: bake GGX volume 128³ + irradiance 32² + DFG 128²".to_string(), t.elapsed().as_secs_f64()));
    let g = GBuffer::new(&scene);
    let t = Instant::now();
    let fast = shade_gbuffer_with(&scene, &g, &Shading::SplitSum(maps.split_sum()), &Background::LatLong(ll));
    times.push(("glTF: split sum, fast path (CPU, 1 spp)".to_string(), t.elapsed().as_secs_f64()));
    let reference = Reference::new(env);
    let bg = |d: msenv_core::DVec3| sample_latlong_bilinear(ll, d);
    let mut refs: Vec<(Model, Image)> = vec![];
    for m in [Model::SplitSum, Model::Ggx] {
        let bar = Bar::new(g.height as u64, &format!("{} ref", m.name()));
        let t = Instant::now();
        let im = render_reference(&scene, &g, &reference, m, &bg, &bar);
        bar.finish();
        times.push((format!("glTF: reference, {} ({} covered pixels)", m.name(), g.covered()), t.elapsed().as_secs_f64()));
        refs.push((m, im));
    }
    let save = |name: &str, im: &Image| -> Result<()> {
        msenv_io::save::write_png_rgb8(&dir.join(name), im.width, im.height, &msenv_core::metrics::to_rgb8(&im.data, exposure))?;
        Ok(())
    };
    save("ggx_fast.png", &fast)?;
    save("ggx_ref_split_sum.png", &refs[0].1)?;
    save("ggx_ref_full.png", &refs[1].1)?;
    let mask: Vec<bool> = g.mask.iter().map(|&m| m > 0.5).collect();
    let nv: Vec<f32> = g.n.iter().zip(&g.v).map(|(n, v)| n[0] * v[0] + n[1] * v[1] + n[2] * v[2]).collect();
    let to8 = |im: &Image| msenv_core::metrics::to_rgb8_pixels(&im.data, exposure);
    let (mut text, mut html) = (String::new(), String::new());
    let _ = writeln!(text, "glTF (brdf = \"ggx\": gold, metallic, the texture's roughness), split sum from the GGX volume:");
    let pairs: [(&str, &Image, &Image, &str); 3] = [
        ("fast vs split-sum (the maps)", &fast, &refs[0].1, "ggx_heat_maps.png"),
        ("split-sum vs ggx (the split sum)", &refs[0].1, &refs[1].1, "ggx_heat_split_sum.png"),
        ("fast vs ggx (both)", &fast, &refs[1].1, "ggx_heat_total.png"),
    ];
    let fig = |src: &str, cap: &str| format!("<figure><img src=\"{src}\"><figcaption>{cap}</figcaption></figure>");
    html.push_str("<h2>glTF metallic-roughness: the GGX split sum</h2><p>The same bunny as a gold metal whose perceptual roughness is the shininess texture's \
(one conversion), <code>brdf = \"ggx\"</code>: the fast path reads the GGX volume, the irradiance cube and the DFG table; <code>split-sum</code> is the \
split sum with exact parts (the maps' error), <code>ggx</code> the full microfacet integral (the split sum's own error).</p>");
    for (src, cap) in [("ggx_fast.png", "fast path: split sum"), ("ggx_ref_split_sum.png", "reference: split-sum"), ("ggx_ref_full.png", "reference: ggx")] {
        html.push_str(&fig(src, cap));
    }
    for (name, a, b, heat) in pairs {
        let c = compare_8bit(a.width, a.height, to8(a), to8(b), Some(mask.clone()));
        msenv_io::save::write_png_rgb8(&dir.join(heat), a.width, a.height, &heatmap(&c, 8.0))?;
        html.push_str(&fig(heat, name));
        let d = &c.diff;
        let _ = writeln!(text, "  {name:<34} mean {:.3} {:.3} {:.3}   p99.9 {} {} {}   max {} {} {}", d.mean[0], d.mean[1], d.mean[2], d.p999[0], d.p999[1], d.p999[2], d.max[0], d.max[1], d.max[2]);
        let b = bands(&c, &g.r, &nv, &BAND_EDGES, &BAND_EDGES);
        let _ = write!(text, "    by roughness (worst channel's mean):");
        for (i, cell) in b.by_roughness.iter().enumerate().filter(|(_, c)| c.pixels > 0) {
            let _ = write!(text, "  r {:.1}–{:.1}: {:.3}", b.r_edges[i], b.r_edges[i + 1], cell.worst());
        }
        let _ = write!(text, "\n    by N·V:");
        for (j, cell) in b.by_nv.iter().enumerate().filter(|(_, c)| c.pixels > 0) {
            let _ = write!(text, "  {:.1}–{:.1}: {:.3}", b.nv_edges[j], b.nv_edges[j + 1], cell.worst());
        }
        let _ = writeln!(text);
    }
    let _ = write!(html, "<pre>{text}</pre>");
    Ok(GgxSection { html, text, times })
}
