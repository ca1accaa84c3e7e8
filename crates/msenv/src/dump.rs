//! A bake's levels as pictures: every pyramid level, cube level and volume
//! shell as EXR, and a contact sheet PNG (the paper's Figure 1) — what
//! `msenv bake --dump DIR` and the Python `bake(dump=DIR)` write.

use msenv_core::dir;
use msenv_core::env::Environment;
use msenv_core::filter::Filter;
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
    let ll = env.to_latlong();
    msenv_io::save::write_exr(&dir.join("source.exr"), &ll)?;
    let (tw, th) = (256, 128);
    let mut rows: Vec<Vec<Image>> = vec![vec![]];
    for (k, level) in filter.pyramid.levels.iter().enumerate() {
        let im = level.to_image();
        msenv_io::save::write_exr(&dir.join(format!("pyramid_{k}_{}x{}.exr", im.width, im.height)), &im)?;
        let lenv = Environment::LatLong(im);
        rows[0].push(unwrap(tw, th, |d| lenv.radiance_nearest(d)));
    }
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
