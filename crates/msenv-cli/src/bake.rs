//! `msenv bake`: environment → multi-scale map(s) on disk.

use crate::common::{self, InputArgs, TermBars};
use crate::opts::BakeOpts;
use anyhow::{Result, bail};
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args)]
pub struct Args {
    /// Environment: a lat-long panorama or cube cross (.hdr, .exr, .png, .jpg), or six
    /// face files +X -X +Y -Y +Z -Z. Omitted: the embedded default (a CC0 sunset).
    pub inputs: Vec<PathBuf>,
    /// Output file. With --layout both, `NAME.cube.ktx2` and `NAME.volume.ktx2`
    /// (a trailing .ktx2 is dropped first). Default: the input's stem, here.
    #[arg(short, long)]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub opts: BakeOpts,
    /// Also write every level as EXR and a contact sheet PNG here.
    #[arg(long)]
    pub dump: Option<PathBuf>,
    /// Also write the 9 spherical-harmonic irradiance coefficients (bands
    /// 0–2, RGB; EXT_lights_image_based's `irradianceCoefficients`) as
    /// NAME.sh.json.
    #[arg(long)]
    pub sh: bool,
    #[command(flatten)]
    pub input: InputArgs,
}

pub fn run(a: Args) -> Result<()> {
    // A sequence (pattern, glob, directory) is baked as `bake-seq` bakes it.
    let one = a.inputs.len() == 1;
    if one && ((!a.inputs[0].is_file() && msenv_io::seq::is_sequence(&a.inputs[0])) || msenv_io::video::is_video(&a.inputs[0])) {
        if a.dump.is_some() || a.sh {
            bail!("--dump and --sh are for one environment; {} is a sequence", a.inputs[0].display());
        }
        let out = a.out.clone().ok_or_else(|| anyhow::anyhow!("{} is a sequence: give an output directory with -o", a.inputs[0].display()))?;
        return crate::seq::run_bake_seq(crate::seq::BakeSeqArgs {
            frames: a.inputs[0].clone(),
            out,
            opts: a.opts,
            shard: None,
            jobs: None,
            force: false,
            wait: false,
            input: a.input,
            video: Default::default(),
        });
    }
    let plan = a.opts.plan()?;
    let t0 = Instant::now();
    let loaded = common::load(&a.inputs, &a.input)?;
    let t_load = t0.elapsed().as_secs_f64();
    let stem = a
        .inputs
        .first()
        .and_then(|p| p.file_stem())
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "sunset".into());
    let base = a.out.clone().unwrap_or_else(|| PathBuf::from(&stem));
    let outs = plan.outputs(&base, a.out.is_some());
    let (cube_out, vol_out) = (outs.cube, outs.volume);
    for o in cube_out.iter().chain(vol_out.iter()) {
        common::check_not_input(o, &a.inputs)?;
    }
    // What is reported after the bake is read from the input now, so that
    // without a dump the bake can free it once its pyramid is built
    // (`msenv::bake_owned`: the decoded input off the filtering's peak).
    let (env_kind, input_bytes) = (loaded.env.kind(), loaded.env.bytes() as u64);
    let dump_exposure = a.dump.as_ref().map(|_| msenv_core::metrics::auto_exposure(&loaded.env));
    let sh_json = a.sh.then(|| msenv::sh::json(&loaded.env, &loaded.source));
    let (baked, report) = match a.dump.as_deref() {
        Some(dir) => msenv::bake(&loaded.env, &plan, &loaded.source, loaded.file_size, Some(dir), &TermBars),
        None => msenv::bake_owned(loaded.env, &plan, &loaded.source, loaded.file_size, &TermBars),
    }
    .map_err(gpu_context)?;
    eprintln!(
        "msenv: {} {}×{} ({}) loaded in {t_load:.3} s; pyramid of {} levels in {:.3} s; truncation drops ε = {:.1e} of each lobe",
        loaded.source,
        loaded.file_size.0,
        loaded.file_size.1,
        env_kind,
        report.pyramid_levels,
        report.pyramid_seconds,
        report.energy_dropped
    );
    if let Some(gpu) = &report.gpu {
        eprintln!("msenv: baking on {gpu}");
    }
    for p in &baked.passes {
        match p.gpu_ms {
            Some(ms) => eprintln!("msenv:   GPU pass {:<32} {ms:9.3} ms", p.label),
            None => eprintln!("msenv:   GPU pass {} (no timestamp queries on this device)", p.label),
        }
    }
    if let (Some(c), Some(path)) = (&baked.cube, cube_out.as_ref()) {
        msenv_io::save::atomic_write(path, &c.bytes)?;
        let map = c.chain.map;
        eprintln!(
            "msenv: cube {}² × {} levels (s = {:.4} … {:.4}, s = 1 at level {:.2}) filtered in {:.3} s → {} ({:.1} MiB)",
            c.chain.size,
            map.levels,
            map.shininess(0),
            map.shininess(map.levels - 1),
            map.unit_level(),
            c.seconds,
            path.display(),
            common::mib(c.bytes.len() as u64)
        );
    }
    if let (Some(v), Some(path)) = (&baked.volume, vol_out.as_ref()) {
        msenv_io::save::atomic_write(path, &v.bytes)?;
        let map = v.volume.map;
        eprintln!(
            "msenv: volume {}³ (s = 1 … {}, ρ {}) filtered in {:.3} s → {} ({:.1} MiB)",
            v.volume.size,
            map.s_max,
            map.kind.name(),
            v.seconds,
            path.display(),
            common::mib(v.bytes.len() as u64)
        );
    }
    if let (Some(v), Some(path)) = (&baked.ibl_volume, vol_out.as_ref()) {
        msenv_io::save::atomic_write(path, &v.bytes)?;
        let r = v.volume.radius;
        eprintln!(
            "msenv: {} volume {}³ (r = {} … 1, ρ {}) filtered in {:.3} s → {} ({:.1} MiB)",
            v.volume.lobe.name(),
            v.volume.size,
            r.r_min,
            r.kind.name(),
            v.seconds,
            path.display(),
            common::mib(v.bytes.len() as u64)
        );
    }
    if let (Some(m), Some(path)) = (&baked.ibl, cube_out.as_ref()) {
        msenv_io::save::atomic_write(path, &m.bytes)?;
        let c = &m.chain;
        let rough: Vec<String> = (0..c.levels.len()).map(|k| format!("{:.3}", c.roughness(k))).collect();
        eprintln!(
            "msenv: {} cube {}² × {} level(s) ({} mapping, r = {}) filtered in {:.3} s → {} ({:.1} MiB)",
            c.lobe.name(),
            c.size,
            c.levels.len(),
            c.mapping.name(),
            rough.join(" "),
            m.seconds,
            path.display(),
            common::mib(m.bytes.len() as u64)
        );
    }
    let ibl_bytes = baked.ibl.as_ref().map_or(0, |m| m.chain.bytes()) + baked.ibl_volume.as_ref().map_or(0, |v| v.volume.bytes());
    if let (Some(dir), Some(_)) = (&a.dump, plan.ibl) {
        eprintln!(
            "msenv: dumped levels and {} (rows: source + pyramid; chain levels; volume at the chain's roughness values)",
            dir.join("contact_sheet.png").display()
        );
    }
    let cube = baked.cube.map(|c| c.chain);
    let volume = baked.volume.map(|v| v.volume);
    if let (Some(dir), None) = (&a.dump, plan.ibl) {
        eprintln!(
            "msenv: dumped levels and {} (rows: source + pyramid; cube levels; volume at the cube's shininess values; exposure {:.3})",
            dir.join("contact_sheet.png").display(),
            dump_exposure.unwrap_or(1.0)
        );
    }
    if let Some(json) = sh_json {
        let path = msenv::sh::output_path(&a.out.clone().unwrap_or_else(|| PathBuf::from(&stem)));
        common::check_not_input(&path, &a.inputs)?;
        msenv_io::save::atomic_write(&path, json.as_bytes())?;
        eprintln!("msenv: SH9 irradiance → {}", path.display());
    }
    if let Some(peak) = common::peak_rss() {
        let input = input_bytes;
        let output = cube.as_ref().map_or(0, |c| c.bytes()) + volume.as_ref().map_or(0, |v| v.bytes()) + ibl_bytes;
        eprintln!(
            "msenv: peak memory {:.1} MiB = {:.2} × (decoded input {:.1} MiB + output {:.1} MiB)",
            common::mib(peak),
            peak as f64 / (input + output as u64) as f64,
            common::mib(input),
            common::mib(output as u64)
        );
    }
    Ok(())
}

/// A GPU that will not open is named by the flag that asked for it (as
/// `render --device gpu` names it); a bake on it that fails, as a GPU bake.
fn gpu_context(e: msenv::Error) -> anyhow::Error {
    use msenv_gpu::GpuError;
    match e {
        msenv::Error::Gpu(g @ (GpuError::NoAdapter(_) | GpuError::Device(_))) => anyhow::anyhow!("--device gpu: {g}"),
        msenv::Error::Gpu(g) => anyhow::anyhow!("GPU bake: {g}"),
        e => e.into(),
    }
}
