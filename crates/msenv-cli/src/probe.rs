//! `msenv probe`: S(d, s) from a map (sampled as a GPU samples it) or from
//! the exact reference, for one query or a CSV of them.

use crate::common::{self, Bar, InputArgs};
use anyhow::{Context, Result, bail};
use msenv_core::DVec3;
use msenv_core::env::Environment;
use msenv_core::reference::ExactReference;
use crate::opts::LobeArg;
use msenv_core::ibl::IblLobe;
use msenv_core::microfacet::PerceptualRoughness;
use msenv_io::ktx2::Map;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct Args {
    /// A map written by `msenv bake` (.ktx2).
    pub map: Option<PathBuf>,
    /// Evaluate the exact reference (f64, every texel) of this environment instead.
    #[arg(long, value_name = "ENV", conflicts_with = "map")]
    pub exact: Option<PathBuf>,
    /// Direction x,y,z (normalised for you).
    #[arg(long, allow_hyphen_values = true)]
    pub dir: Option<String>,
    /// Phong shininess s (a Phong map, or --exact with the Phong lobe).
    #[arg(long, requires = "dir", conflicts_with = "roughness")]
    pub shininess: Option<f64>,
    /// Perceptual roughness r in [0, 1] (a GGX / Charlie / irradiance map
    /// from `bake --lobe`, or --exact with --lobe).
    #[arg(long, requires = "dir")]
    pub roughness: Option<f64>,
    /// With --exact: the lobe of the exact integral (default phong).
    #[arg(long, value_enum, requires = "exact")]
    pub lobe: Option<crate::opts::LobeArg>,
    /// CSV of queries, rows `dx,dy,dz,p` with p the shininess (Phong) or the
    /// roughness (a microfacet map or lobe); an optional header line, `#` comments.
    #[arg(long, conflicts_with = "dir")]
    pub queries: Option<PathBuf>,
    /// Write the CSV here instead of standard output.
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub input: InputArgs,
}

/// Parses `dx,dy,dz,s` rows; the first line may be a header.
pub fn read_queries(path: &Path) -> Result<Vec<(DVec3, f64)>> {
    let text = std::fs::read_to_string(path).with_context(|| format!("{}: cannot read", path.display()))?;
    let mut out = vec![];
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let nums: std::result::Result<Vec<f64>, _> = line.split(',').map(|t| t.trim().parse::<f64>()).collect();
        let nums = match nums {
            Ok(n) => n,
            Err(_) if out.is_empty() && i == 0 => continue, // header
            Err(_) => bail!("{}:{}: expected numbers dx,dy,dz,s, got {line:?}", path.display(), i + 1),
        };
        if nums.len() != 4 {
            bail!("{}:{}: expected 4 values dx,dy,dz,s, got {}", path.display(), i + 1, nums.len());
        }
        let d = DVec3::new(nums[0], nums[1], nums[2]);
        if !(d.is_finite() && d.length() > 0.0) {
            bail!("{}:{}: direction must be finite and non-zero", path.display(), i + 1);
        }
        if !(nums[3].is_finite() && nums[3] >= 0.0) {
            bail!("{}:{}: the shininess or roughness must be finite and ≥ 0, got {}", path.display(), i + 1, nums[3]);
        }
        out.push((d.normalize(), nums[3]));
    }
    if out.is_empty() {
        bail!("{}: no queries", path.display());
    }
    Ok(out)
}

/// The microfacet lobe a probe asks for, and whether its map is a volume:
/// the map's own (a microfacet file; one read of its header and metadata)
/// or --lobe with --exact; `None`: Phong.
fn probe_lobe(a: &Args) -> Result<(Option<IblLobe>, bool)> {
    if let Some(path) = &a.map {
        let k = msenv_io::ktx2::Ktx2::read_file(path)?;
        let lobe = k.meta().and_then(|m| m.ok()).and_then(|m| m.shininess.is_microfacet().and_then(IblLobe::from_name));
        return Ok((lobe, k.depth > 0));
    }
    Ok((
        match a.lobe {
            None | Some(LobeArg::Phong) => None,
            Some(LobeArg::Ggx) => Some(IblLobe::Ggx),
            Some(LobeArg::Charlie) => Some(IblLobe::Charlie),
            Some(LobeArg::Lambertian) => Some(IblLobe::Lambertian),
        },
        false,
    ))
}

pub fn run(a: Args) -> Result<()> {
    let (lobe, volume) = probe_lobe(&a)?;
    let queries = match (&a.dir, a.shininess, a.roughness, &a.queries) {
        (Some(d), Some(s), None, None) => {
            if lobe.is_some() {
                bail!("this probe is indexed by roughness: give --roughness r, not --shininess");
            }
            if !(s.is_finite() && s >= 0.0) {
                bail!("--shininess {s}: must be finite and ≥ 0");
            }
            vec![(common::parse_vec3(d)?, s)]
        }
        (Some(d), None, Some(r), None) => {
            if lobe.is_none() {
                bail!("--roughness is for a map from `bake --lobe ggx|charlie|lambertian` or --exact with --lobe; this probe is Phong: give --shininess s");
            }
            vec![(common::parse_vec3(d)?, r)]
        }
        (None, None, None, Some(q)) => read_queries(q)?,
        _ => bail!("give --dir x,y,z with --shininess s (or --roughness r), or --queries FILE"),
    };
    if lobe.is_some() {
        for &(_, r) in &queries {
            if !(0.0..=1.0).contains(&r) {
                bail!("roughness {r}: must be in [0, 1]");
            }
            if a.exact.is_some() && r == 0.0 && lobe != Some(IblLobe::Lambertian) {
                bail!("roughness 0 is the mirror: the exact prefilter there is the source itself (give r > 0)");
            }
        }
    }
    let values: Vec<[f64; 3]> = match (&a.map, &a.exact) {
        (Some(map), None) if lobe.is_some() => {
            if volume {
                let (vol, _) = msenv_io::ktx2::read_ibl_volume(map)?;
                queries.iter().map(|&(d, r)| vol.sample(d, r).map(|x| x as f64)).collect()
            } else {
                let (chain, _) = msenv_io::ktx2::read_ibl(map)?;
                queries.iter().map(|&(d, r)| chain.sample(d, r).map(|x| x as f64)).collect()
            }
        }
        (None, Some(env)) if lobe.is_some() => {
            let loaded = common::load(std::slice::from_ref(env), &a.input)?;
            let lobe = lobe.expect("checked");
            let kernels = queries
                .iter()
                .map(|&(_, r)| lobe.kernel(PerceptualRoughness(r)))
                .collect::<std::result::Result<Vec<_>, _>>()
                .map_err(|e| anyhow::anyhow!("{e}"))?;
            let reference = ExactReference::new(&loaded.env);
            let bar = Bar::new(queries.len() as u64, "reference");
            // All cores, as the Phong reference's `eval_many`.
            use rayon::prelude::*;
            let v: Vec<[f64; 3]> = queries
                .par_iter()
                .zip(kernels.par_iter())
                .map(|(&(d, _), k)| {
                    let v = reference.eval_kernel(d, k);
                    msenv_core::progress::Progress::inc(&bar, 1);
                    v
                })
                .collect();
            bar.finish();
            v
        }
        (Some(map), None) => {
            let (map, _) = msenv_io::ktx2::read_map(map)?;
            queries
                .iter()
                .map(|&(d, s)| {
                    let v = match &map {
                        Map::Cube(c) => c.sample(d, s),
                        Map::Volume(v) => v.sample(d, s),
                    };
                    v.map(|x| x as f64)
                })
                .collect()
        }
        (None, Some(env)) => {
            let loaded = common::load(std::slice::from_ref(env), &a.input)?;
            exact(&loaded.env, &queries)
        }
        _ => bail!("give a MAP, or --exact ENV"),
    };
    let mut csv = String::from(if lobe.is_some() { "dx,dy,dz,roughness,r,g,b\n" } else { "dx,dy,dz,s,r,g,b\n" });
    for ((d, s), v) in queries.iter().zip(&values) {
        writeln!(csv, "{},{},{},{},{},{},{}", d.x, d.y, d.z, s, v[0], v[1], v[2]).unwrap();
    }
    match &a.out {
        Some(p) => {
            let mut inputs: Vec<PathBuf> = a.map.iter().chain(a.exact.iter()).cloned().collect();
            inputs.extend(a.queries.iter().cloned());
            common::check_not_input(p, &inputs)?;
            msenv_io::save::atomic_write(p, csv.as_bytes())?;
        }
        None => print!("{csv}"),
    }
    Ok(())
}

pub fn exact(env: &Environment, queries: &[(DVec3, f64)]) -> Vec<[f64; 3]> {
    let r = ExactReference::new(env);
    let bar = Bar::new(queries.len() as u64, "reference");
    let v = r.eval_many(queries, &bar);
    bar.finish();
    v
}
