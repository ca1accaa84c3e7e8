//! `msenv probe`: S(d, s) from a map (sampled as a GPU samples it) or from
//! the exact reference, for one query or a CSV of them.

use crate::common::{self, Bar, InputArgs};
use anyhow::{Context, Result, bail};
use msenv_core::DVec3;
use msenv_core::env::Environment;
use msenv_core::reference::ExactReference;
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
    #[arg(long, allow_hyphen_values = true, requires = "shininess")]
    pub dir: Option<String>,
    /// Phong shininess s.
    #[arg(long, requires = "dir")]
    pub shininess: Option<f64>,
    /// CSV of queries, rows `dx,dy,dz,s` (an optional header line; `#` comments).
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
            bail!("{}:{}: shininess must be finite and ≥ 0, got {}", path.display(), i + 1, nums[3]);
        }
        out.push((d.normalize(), nums[3]));
    }
    if out.is_empty() {
        bail!("{}: no queries", path.display());
    }
    Ok(out)
}

pub fn run(a: Args) -> Result<()> {
    let queries = match (&a.dir, a.shininess, &a.queries) {
        (Some(d), Some(s), None) => {
            if !(s.is_finite() && s >= 0.0) {
                bail!("--shininess {s}: must be finite and ≥ 0");
            }
            vec![(common::parse_vec3(d)?, s)]
        }
        (None, None, Some(q)) => read_queries(q)?,
        _ => bail!("give --dir x,y,z --shininess s, or --queries FILE"),
    };
    let values: Vec<[f64; 3]> = match (&a.map, &a.exact) {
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
    let mut csv = String::from("dx,dy,dz,s,r,g,b\n");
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
