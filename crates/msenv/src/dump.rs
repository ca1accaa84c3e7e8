//! A bake's levels as pictures: every pyramid level, cube level and volume
//! shell as EXR, and a contact sheet PNG (the paper's Figure 1) — what
//! `msenv bake --dump DIR` and the Python `bake(dump=DIR)` write; the same
//! for the microfacet maps (`dump_ibl`).

use msenv_core::dir;
use msenv_core::env::Environment;
use msenv_core::filter::Filter;
use msenv_core::ibl::{IblChain, IblVolume};
use msenv_core::image::Image;
use msenv_core::layout::{CubeChain, Volume};
use rayon::prelude::*;
use std::path::Path;

fn unwrap(w: usize, h: usize, f: impl Fn(msenv_core::DVec3) -> [f32; 3] + Sync) -> Image {
    let mut im = Image::new(w, h);
    im.data.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (x, p) in row.iter_mut().enumerate() {
            *p = f(dir::latlong_texel_dir(x, y, w, h));
        }
    });
    im
}

/// Row 1 the source and its pyramid, row 2 the cube levels, row 3 the
/// volume at the same shininess values, all unwrapped to lat-long at one
/// exposure; every level also as EXR.
pub fn dump(dir: &Path, env: &Environment, filter: &Filter, cube: Option<&CubeChain>, vol: Option<&Volume>) -> crate::Result<()> {
    let exposure = msenv_core::metrics::auto_exposure(env);
    let (tw, th) = (256, 128);
    let mut rows: Vec<Vec<Image>> = vec![pyramid_row(dir, env, filter, (tw, th))?];
    let shininess: Vec<f64> = match (cube, vol) {
        (Some(c), _) => (0..c.map.levels).map(|k| c.map.shininess(k)).collect(),
        (None, Some(v)) => (0..8).map(|k| v.map.s_max.powf(1.0 - k as f64 / 7.0)).collect(),
        _ => vec![],
    };
    if let Some(c) = cube {
        let mut row = vec![];
        for k in 0..c.levels.len() {
            let n = c.level_size(k);
            msenv_io::save::write_exr(&dir.join(format!("cube_level_{k}_s{:.3}.exr", c.map.shininess(k))), &msenv_core::image::faces_to_hcross(&c.levels[k], n))?;
            row.push(unwrap(tw, th, |d| c.sample_lod(d, k as f64)));
        }
        rows.push(row);
    }
    if let Some(v) = vol {
        let mut row = vec![];
        for &s in &shininess {
            let im = unwrap(2 * tw, 2 * th, |d| v.sample(d, s));
            msenv_io::save::write_exr(&dir.join(format!("volume_shell_s{s:.3}.exr")), &im)?;
            row.push(unwrap(tw, th, |d| v.sample(d, s)));
        }
        rows.push(row);
    }
    contact_sheet(dir, &rows, (tw, th), exposure)
}

/// The pyramid row of a contact sheet, each level also as EXR.
fn pyramid_row(dir: &Path, env: &Environment, filter: &Filter, (tw, th): (usize, usize)) -> crate::Result<Vec<Image>> {
    let ll = env.to_latlong();
    msenv_io::save::write_exr(&dir.join("source.exr"), &ll)?;
    let mut row = vec![];
    for (k, level) in filter.pyramid.levels.iter().enumerate() {
        let im = level.to_image();
        msenv_io::save::write_exr(&dir.join(format!("pyramid_{k}_{}x{}.exr", im.width, im.height)), &im)?;
        let lenv = Environment::LatLong(im);
        row.push(unwrap(tw, th, |d| lenv.radiance_nearest(d)));
    }
    Ok(row)
}

/// The microfacet maps' levels as pictures (`bake --lobe … --dump DIR`):
/// row 1 the source and its pyramid, row 2 the chain's levels (r_k), row 3
/// the GGX volume at the same roughness values (or at eight between r_min
/// and 1 without a chain); every level also as EXR.
pub fn dump_ibl(dir: &Path, env: &Environment, filter: &Filter, chain: Option<&IblChain>, vol: Option<&IblVolume>) -> crate::Result<()> {
    let exposure = msenv_core::metrics::auto_exposure(env);
    let (tw, th) = (256, 128);
    let mut rows = vec![pyramid_row(dir, env, filter, (tw, th))?];
    let roughness: Vec<f64> = match (chain, vol) {
        (Some(c), _) => (0..c.levels.len()).map(|k| c.roughness(k)).collect(),
        (None, Some(v)) => (0..8).map(|k| v.radius.r_min + (1.0 - v.radius.r_min) * k as f64 / 7.0).collect(),
        _ => vec![],
    };
    if let Some(c) = chain {
        let mut row = vec![];
        for k in 0..c.levels.len() {
            let n = c.level_size(k);
            let name = format!("{}_level_{k}_r{:.3}.exr", c.lobe.name(), c.roughness(k));
            msenv_io::save::write_exr(&dir.join(name), &msenv_core::image::faces_to_hcross(&c.levels[k], n))?;
            row.push(unwrap(tw, th, |d| c.sample(d, c.roughness(k))));
        }
        rows.push(row);
    }
    if let Some(v) = vol {
        let mut row = vec![];
        for &r in &roughness {
            let im = unwrap(2 * tw, 2 * th, |d| v.sample(d, r));
            msenv_io::save::write_exr(&dir.join(format!("{}_volume_r{r:.3}.exr", v.lobe.name())), &im)?;
            row.push(unwrap(tw, th, |d| v.sample(d, r)));
        }
        rows.push(row);
    }
    contact_sheet(dir, &rows, (tw, th), exposure)
}

/// `contact_sheet.png`: the rows of thumbnails at one exposure.
fn contact_sheet(dir: &Path, rows: &[Vec<Image>], (tw, th): (usize, usize), exposure: f64) -> crate::Result<()> {
    let cols = rows.iter().map(Vec::len).max().unwrap_or(1);
    let pad = 4;
    let (sw, sh) = (cols * (tw + pad) + pad, rows.len() * (th + pad) + pad);
    let mut sheet = vec![40u8; sw * sh * 3];
    for (r, row) in rows.iter().enumerate() {
        for (c, im) in row.iter().enumerate() {
            let (ox, oy) = (pad + c * (tw + pad), pad + r * (th + pad));
            for y in 0..th {
                for x in 0..tw {
                    let p = im.get(x, y);
                    let o = ((oy + y) * sw + ox + x) * 3;
                    for k in 0..3 {
                        sheet[o + k] = msenv_core::metrics::to_8bit(p[k] as f64, exposure);
                    }
                }
            }
        }
    }
    Ok(msenv_io::save::write_png_rgb8(&dir.join("contact_sheet.png"), sw, sh, &sheet)?)
}
