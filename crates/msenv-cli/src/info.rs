//! `msenv info`: what a file holds.

use crate::common::{self, InputArgs};
use anyhow::Result;
use msenv_io::ktx2::{IDENTIFIER, Ktx2};
use std::io::Read;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// An environment image, a sequence, a 360° video or a KTX2 map.
    pub file: PathBuf,
    #[command(flatten)]
    pub input: InputArgs,
}

pub fn run(a: Args) -> Result<()> {
    if !a.file.is_file() && msenv_io::seq::is_sequence(&a.file) {
        return sequence(&a);
    }
    if msenv_io::video::is_video(&a.file) {
        return video(&a);
    }
    let mut head = [0u8; 12];
    let is_ktx2 = std::fs::File::open(&a.file).and_then(|mut f| f.read_exact(&mut head)).is_ok() && head == IDENTIFIER;
    if is_ktx2 { ktx2(&a) } else { environment(&a) }
}

/// A sequence: its frames, then the first frame as `info` describes a file.
fn sequence(a: &Args) -> Result<()> {
    let s = msenv_io::seq::resolve(&a.file)?;
    let (first, last) = (&s.frames[0], &s.frames[s.frames.len() - 1]);
    println!(
        "{}: sequence of {} frame(s), numbers {} … {}, first {}, last {}",
        s.spec,
        s.frames.len(),
        first.number,
        last.number,
        first.path.display(),
        last.path.display()
    );
    let gaps = s.frames.windows(2).filter(|w| w[1].number != w[0].number + 1).count();
    if gaps > 0 {
        println!("  {gaps} gap(s) in the numbering");
    }
    environment(&Args { file: first.path.clone(), input: a.input.clone() })
}

/// A video: what ffprobe says of its stream, then its first frame as
/// `info` describes an environment.
fn video(a: &Args) -> Result<()> {
    let p = msenv_io::video::probe(&a.file, a.input.max_pixels)?;
    println!("{}: video, {}", a.file.display(), p.describe());
    if let (Some(first), Some(last)) = (p.timestamps.first(), p.timestamps.last()) {
        println!("  frames 0 … {} at t = {first:.3} … {last:.3} s; bake-seq, render --sequence and view take it as a sequence", p.timestamps.len() - 1);
    }
    let mut dec = msenv_io::video::Decoder::open(&p, &msenv_io::video::DecodeOptions { max_pixels: a.input.max_pixels, ..Default::default() })?;
    let first = dec.next_frame()?.ok_or_else(|| anyhow::anyhow!("{}: no frame decoded", a.file.display()))?;
    let env = msenv_core::env::Environment::LatLong(first);
    println!("  frame 0 as linear radiance: auto exposure {:.3}", msenv_core::metrics::auto_exposure(&env));
    Ok(())
}

fn ktx2(a: &Args) -> Result<()> {
    let k = Ktx2::read_file(&a.file)?;
    let kind = if k.faces == 6 { "cube map" } else if k.depth > 0 { "3-D texture" } else { "2-D texture" };
    let format = k.format().map(|f| f.name().to_string()).unwrap_or_else(|| format!("vkFormat {}", k.vk_format));
    println!("{}: KTX2 {kind}, {}×{}×{}, {format}, {} level(s), {} face(s)", a.file.display(), k.width, k.height, k.depth.max(1), k.levels.len(), k.faces);
    let meta = k.meta().transpose().ok().flatten();
    for (i, bytes) in k.levels.iter().enumerate() {
        let dim = |v: u32| (v >> i).max(1);
        let range = k.decode_level(i).ok().map(|t| {
            t.iter().flatten().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)))
        });
        let s = match meta.as_ref().map(|m| (&m.shininess, m.shininess.level_map())) {
            Some((_, Some(m))) => format!(", s = {:.4}", m.shininess(i)),
            Some((msenv_io::meta::ShininessMeta::RoughnessLevels { lobe, level_roughness, .. }, None)) => {
                level_roughness.get(i).map(|r| format!(", {lobe} roughness r = {r:.4}")).unwrap_or_default()
            }
            _ => String::new(),
        };
        match range {
            Some((lo, hi)) => println!("  level {i}: {}×{}, {} bytes, values {lo} … {hi}{s}", dim(k.width), dim(k.height), bytes.len()),
            None => println!("  level {i}: {}×{}, {} bytes{s}", dim(k.width), dim(k.height), bytes.len()),
        }
    }
    for (key, value) in &k.kv {
        if key == msenv_io::meta::KEY {
            match serde_json::from_slice::<serde_json::Value>(value) {
                Ok(v) => println!("  {key}: {}", serde_json::to_string_pretty(&v)?.replace('\n', "\n  ")),
                Err(_) => println!("  {key}: (not valid JSON)"),
            }
        } else {
            match std::str::from_utf8(value) {
                Ok(t) => println!("  {key}: {t}"),
                Err(_) => println!("  {key}: {} bytes of binary data", value.len()),
            }
        }
    }
    Ok(())
}

fn environment(a: &Args) -> Result<()> {
    let loaded = common::load(std::slice::from_ref(&a.file), &a.input)?;
    let env = &loaded.env;
    let (lo, hi) = env.value_range();
    let mean = env.mean();
    let (w, h) = loaded.file_size;
    let layout = match env {
        msenv_core::env::Environment::LatLong(_) => "lat-long".to_string(),
        msenv_core::env::Environment::Cube(c) => format!("cube, {}² faces", c.size),
        msenv_core::env::Environment::Projected(p) => {
            let sr = p.covered_solid_angle();
            format!("{}, covering {sr:.4} sr ({:.1} % of the sphere)", p.mapping().kind.name(), 100.0 * sr / (4.0 * std::f64::consts::PI))
        }
    };
    println!("{}: {w}×{h}, {layout}", a.file.display());
    println!("  values {lo} … {hi}");
    println!("  mean radiance (solid-angle weighted) {:.5} {:.5} {:.5}", mean[0], mean[1], mean[2]);
    println!("  auto exposure (log-average luminance → 0.18) {:.4}", msenv_core::metrics::auto_exposure(env));
    Ok(())
}
