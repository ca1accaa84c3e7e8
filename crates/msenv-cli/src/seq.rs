//! Sequences: `msenv bake-seq` (every frame of a sequence into maps, with a
//! resumable manifest and shards) and `msenv synth-seq` (a dynamic test
//! sequence from a still panorama).

use crate::opts::BakeOpts;
use crate::common::{self, Bar, InputArgs};
use msenv::{Device, NoBars, Plan, bake_latlong};
use anyhow::{Context, Result, anyhow, bail};
use msenv_io::manifest::{self, Entry, Journal, Output, Summary};
use msenv_io::seq::{self, Frame, Pattern};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

#[derive(clap::Args)]
pub struct BakeSeqArgs {
    /// The frames: a pattern (`frames/%04d.hdr`, `frames/####.exr`), a glob
    /// (`'frames/*.hdr'`, quoted), a directory of images, or a video file
    /// (.mp4, .mov, .webm, .mkv, …; needs FFmpeg's `ffmpeg` and `ffprobe`).
    pub frames: PathBuf,
    /// Output directory: `NNNN.cube.ktx2` / `NNNN.volume.ktx2` per frame,
    /// `manifest.jsonl` (the journal) and `manifest.json` (the summary).
    #[arg(short, long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub opts: BakeOpts,
    /// Bake only shard I of N (I from 0): a contiguous block of the frames.
    /// `auto/N` reads I from SLURM_ARRAY_TASK_ID or JOB_COMPLETION_INDEX
    /// (a Slurm array job, a Kubernetes Indexed Job).
    #[arg(long)]
    pub shard: Option<String>,
    /// Frames baked at once (default: as many as fit the cores; each frame's
    /// filter also uses all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Re-bake every frame, even those the manifest verifies.
    #[arg(long)]
    pub force: bool,
    /// If another bake-seq holds this output and shard, wait for it (default: refuse).
    #[arg(long)]
    pub wait: bool,
    #[command(flatten)]
    pub input: InputArgs,
    // [video] frame selection and a video's decoding (crate::video_seq).
    #[command(flatten)]
    pub video: crate::video_seq::VideoArgs,
}

/// Parses `I/N` or `auto/N`; the index is 0-based.
pub fn parse_shard(s: &str, env: impl Fn(&str) -> Option<String>) -> Result<(usize, usize)> {
    let (i, n) = s.split_once('/').ok_or_else(|| anyhow!("--shard {s:?}: expected I/N (e.g. 0/8) or auto/N"))?;
    let n: usize = n.trim().parse().map_err(|_| anyhow!("--shard {s:?}: N must be a positive whole number"))?;
    if n == 0 {
        bail!("--shard {s:?}: N must be at least 1");
    }
    let i = if i.trim() == "auto" {
        let (var, v) = ["SLURM_ARRAY_TASK_ID", "JOB_COMPLETION_INDEX"]
            .iter()
            .find_map(|k| env(k).map(|v| (*k, v)))
            .ok_or_else(|| anyhow!("--shard auto/{n}: neither SLURM_ARRAY_TASK_ID nor JOB_COMPLETION_INDEX is set"))?;
        v.trim().parse::<usize>().map_err(|_| anyhow!("--shard auto/{n}: {var}={v:?} is not a whole number"))?
    } else {
        i.trim().parse().map_err(|_| anyhow!("--shard {s:?}: I must be a whole number (from 0)"))?
    };
    if i >= n {
        bail!("--shard {s:?}: index {i} is not below the shard count {n} (indices start at 0)");
    }
    Ok((i, n))
}

/// Everything that changes a map's bytes, as text, and its fingerprint.
fn options_text(plan: &Plan, input: &InputArgs) -> String {
    format!(
        "msenv {} filter r{} {:?} projection={:?}{}",
        env!("CARGO_PKG_VERSION"),
        msenv_core::filter::FILTER_REVISION,
        plan,
        input.projection,
        input.lens.text()
    )
}

fn frame_name(number: u64, digits: usize, layout: &str) -> String {
    format!("{number:0digits$}.{layout}.ktx2")
}

/// Takes the output folder's lock for one journal (see `run_bake_seq`);
/// refuses, naming the holder, when another process has it, or waits.
fn lock_output(out: &Path, journal_name: &str, wait: bool) -> Result<std::fs::File> {
    use std::io::{Read, Seek, Write};
    let path = out.join(format!("{journal_name}.lock"));
    let mut f = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
        .with_context(|| format!("{}: cannot open the lock file", path.display()))?;
    match f.try_lock() {
        Ok(()) => {}
        Err(std::fs::TryLockError::WouldBlock) => {
            let mut holder = String::new();
            let _ = f.read_to_string(&mut holder);
            let holder = holder.trim();
            let who = if holder.is_empty() { String::new() } else { format!(" (pid {holder})") };
            if !wait {
                bail!(
                    "{}: another msenv bake-seq{who} is baking this output folder and shard (lock {}); wait for it to end, or pass --wait",
                    out.display(),
                    path.display()
                );
            }
            eprintln!("msenv: waiting for the other bake-seq{who} on {} to end", out.display());
            f.lock().with_context(|| format!("{}: cannot lock", path.display()))?;
        }
        Err(std::fs::TryLockError::Error(e)) => return Err(anyhow!("{}: cannot lock: {e}", path.display())),
    }
    f.set_len(0)?;
    f.rewind()?;
    write!(f, "{}", std::process::id())?;
    f.flush()?;
    Ok(f)
}

/// The signal that asked the run to stop (0: none yet). The first SIGTERM
/// or SIGINT sets it; a second one exits at once (status 128 + signal).
#[cfg(unix)]
fn stop_on_signals() -> Result<std::sync::Arc<AtomicUsize>> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    use std::sync::Arc;
    use std::sync::atomic::AtomicBool;
    let which = Arc::new(AtomicUsize::new(0));
    let seen = Arc::new(AtomicBool::new(false));
    for sig in [SIGTERM, SIGINT] {
        // Handlers run in the order registered: the exit only once a
        // signal has been seen, then the flags.
        signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, Arc::clone(&seen)).context("cannot install a signal handler")?;
        signal_hook::flag::register_usize(sig, Arc::clone(&which), sig as usize).context("cannot install a signal handler")?;
        signal_hook::flag::register(sig, Arc::clone(&seen)).context("cannot install a signal handler")?;
    }
    Ok(which)
}

#[cfg(not(unix))]
fn stop_on_signals() -> Result<std::sync::Arc<AtomicUsize>> {
    Ok(std::sync::Arc::new(AtomicUsize::new(0)))
}

/// Makes a rename durable (the directory entry), where the OS allows it.
fn sync_dir(dir: &Path) {
    if let Ok(f) = std::fs::File::open(dir) {
        let _ = f.sync_all();
    }
}

enum Outcome {
    Verified,
    Baked,
}

pub fn run_bake_seq(a: BakeSeqArgs) -> Result<()> {
    let plan = a.opts.plan()?;
    let shard = a.shard.as_deref().map(|s| parse_shard(s, |k| std::env::var(k).ok())).transpose()?;
    // [video] The frames: files (seq::resolve) or a video, selected by --frames/--every/--fps.
    let (sequence, video) = crate::video_seq::open(&a.frames, &a.video, a.input.max_pixels)?;
    let total = sequence.frames.len();
    let range = match shard {
        Some((i, n)) => seq::shard_range(total, i, n),
        None => 0..total,
    };
    let frames: Vec<Frame> = sequence.frames[range.clone()].to_vec();
    std::fs::create_dir_all(&a.out).with_context(|| format!("{}: cannot create the output directory", a.out.display()))?;
    let text = options_text(&plan, &a.input) + &video.as_ref().map(|v| v.decode.text()).unwrap_or_default();
    let fingerprint = manifest::sha256_hex(text.as_bytes())[..16].to_string();
    // One process per output folder and shard: an advisory lock (flock,
    // released when the process ends, however it ends) on the journal's lock
    // file. Local file systems honour it; on NFS it rests on the server's
    // lock manager (NFSv4, or NLM for v3). Overlapping shardings of one
    // folder (say `--shard 0/2` beside an unsharded run) are not guarded:
    // their frames would be written twice, identically.
    let journal_name = manifest::journal_name(shard);
    let _lock = lock_output(&a.out, &journal_name, a.wait)?;
    let journal = Journal::open(&a.out.join(&journal_name))?;
    // SIGTERM / SIGINT: frames in flight finish and are journaled, the
    // others are not started, the exit status is 128 + the signal; a second
    // signal ends the process at once (the journal is append-only and
    // fsynced per frame, so it stays consistent either way).
    let stop = stop_on_signals()?;
    let (known, torn) = manifest::read_journals(&a.out);
    if torn > 0 {
        eprintln!("msenv: {torn} unreadable manifest line(s) ignored (an interrupted run); those frames are re-checked");
    }
    let known: std::collections::HashMap<u64, Entry> =
        known.into_iter().filter(|e| e.options == fingerprint).map(|e| (e.frame, e)).collect();
    let layouts: Vec<&str> = [
        plan.cube.map(|_| "cube"),
        plan.volume.map(|_| "volume"),
        plan.ibl.filter(|i| i.cube.is_some()).map(|i| i.layout_name()),
        plan.ibl.filter(|i| i.volume.is_some()).map(|i| i.volume_name()),
    ]
    .into_iter()
    .flatten()
    .collect();
    eprintln!(
        "msenv: {} — {total} frame(s){}; baking {} into {} ({}; options {fingerprint})",
        sequence.spec,
        shard.map(|(i, n)| format!(", shard {i}/{n} takes frames {}…{}", range.start, range.end.saturating_sub(1))).unwrap_or_default(),
        frames.len(),
        a.out.display(),
        layouts.join(" + "),
    );
    let gpu = match plan.device {
        Device::Gpu => Some(msenv_gpu::Gpu::new().map_err(|e| anyhow!("--device gpu: {e}"))?),
        Device::Cpu => None,
    };
    let baker = gpu.as_ref().map(msenv_gpu::bake::GpuBaker::new).transpose().map_err(|e| anyhow!("GPU bake: {e}"))?;
    if let Some(g) = &gpu {
        eprintln!("msenv: baking on {}", g.describe());
    }
    // The GPU takes one frame at a time; decoding and encoding overlap it.
    let jobs = a.jobs.unwrap_or(if gpu.is_some() { 2 } else { rayon::current_num_threads() }).max(1);
    let bar = Bar::new(frames.len() as u64, "frames");
    let failures: Mutex<Vec<(PathBuf, String)>> = Mutex::new(vec![]);
    // Frames of this shard that this run verified or baked.
    let good: Mutex<std::collections::HashSet<u64>> = Mutex::new(Default::default());
    let (baked, verified) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let t0 = Instant::now();
    let not_started = AtomicUsize::new(0);
    // `decoded`: the frame's image when it comes from a video ([video]).
    let bake_one = |f: &Frame, decoded: Option<msenv_core::image::Image>| -> Result<Outcome> {
        // A file frame is read once: the bytes hashed are the bytes decoded
        // (`manifest::read_frame` says why).
        let (mut frame_bytes, source_bytes, source_sha256) = match &video {
            Some(v) => (None, v.bytes, v.sha256.clone()),
            None => {
                let (b, n, sha) = manifest::read_frame(&f.path)?;
                (Some(b), n, sha)
            }
        };
        let files: Vec<String> = layouts.iter().map(|l| frame_name(f.number, sequence.digits, l)).collect();
        if !a.force
            && let Some(e) = known.get(&f.number) {
            let same_source = e.source_bytes == source_bytes && e.source_sha256 == source_sha256;
            let same_files = e.outputs.iter().map(|o| o.file.as_str()).eq(files.iter().map(String::as_str));
            let same_time = video.as_ref().is_none_or(|v| v.same_time(&e.source, f.number));
            if same_source && same_time && same_files && manifest::outputs_verified(&a.out, e) {
                return Ok(Outcome::Verified);
            }
        }
        for file in &files {
            manifest::remove_stale_temps(&a.out, file);
        }
        let loaded = match (&video, decoded) {
            (Some(v), Some(im)) => msenv_io::load::environment_from_image(&v.frame_path(f.number), im, &a.input.options()?)?,
            _ => match frame_bytes.take() {
                Some(b) => msenv_io::load::load_environment_bytes(&f.path.display().to_string(), &b, &a.input.options()?)?,
                None => msenv_io::load::load_environment(std::slice::from_ref(&f.path), &a.input.options()?)?,
            },
        };
        for w in &loaded.warnings {
            eprintln!("msenv: warning: {w}");
        }
        let ll = loaded.env.to_latlong();
        // The file name, not the path: a sequence baked from elsewhere gives the same bytes.
        let source = match &video {
            Some(_) => loaded.source.clone(),
            None => f.path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
        };
        let maps = bake_latlong(&ll, &plan, baker.as_ref(), &source, loaded.file_size, &NoBars)?;
        let encoded: Vec<&[u8]> = maps
            .cube
            .iter()
            .map(|c| c.bytes.as_slice())
            .chain(maps.volume.iter().map(|v| v.bytes.as_slice()))
            .chain(maps.ibl.iter().map(|i| i.bytes.as_slice()))
            .chain(maps.ibl_volume.iter().map(|v| v.bytes.as_slice()))
            .collect();
        let mut outputs = vec![];
        for (file, bytes) in files.iter().zip(encoded) {
            msenv_io::save::atomic_write(&a.out.join(file), bytes)?;
            outputs.push(Output { file: file.clone(), bytes: bytes.len() as u64, sha256: manifest::sha256_hex(bytes) });
        }
        sync_dir(&a.out);
        journal.append(&Entry {
            frame: f.number,
            source: video.as_ref().map_or_else(|| f.path.display().to_string(), |v| v.entry_source(f.number)),
            source_bytes,
            source_sha256,
            options: fingerprint.clone(),
            outputs,
        })?;
        Ok(Outcome::Baked)
    };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(jobs).build().context("cannot start worker threads")?;
    let run_one = |f: &Frame, decoded: Option<msenv_core::image::Image>| {
        if stop.load(Ordering::SeqCst) != 0 {
            not_started.fetch_add(1, Ordering::Relaxed);
            bar.0.inc(1);
            return;
        }
        match bake_one(f, decoded) {
            Ok(outcome) => {
                let counter = if matches!(outcome, Outcome::Baked) { &baked } else { &verified };
                counter.fetch_add(1, Ordering::Relaxed);
                good.lock().unwrap().insert(f.number);
            }
            Err(e) => {
                let msg = format!("{e:#}");
                bar.0.suspend(|| eprintln!("msenv: error: frame {}: {msg}", f.path.display()));
                failures.lock().unwrap().push((f.path.clone(), msg));
            }
        }
        bar.0.inc(1);
    };
    match &video {
        None => pool.install(|| frames.par_iter().with_max_len(1).for_each(|f| run_one(f, None))),
        // [video] One FFmpeg process decodes in order; the workers take frames as they come.
        Some(v) => {
            let mut feed = v.feed(&frames, stop.clone())?;
            let error = feed.error.clone();
            pool.install(|| feed.by_ref().par_bridge().for_each(|(f, im)| run_one(&f, Some(im))));
            let left = feed.remaining();
            if let Some(e) = error.lock().unwrap().take() {
                eprintln!("msenv: error: {e}");
                let e = e.strip_prefix(&format!("{}: ", a.frames.display())).unwrap_or(&e).to_string();
                let left = if left > 0 { format!(" ({left} selected frame(s) not decoded)") } else { String::new() };
                failures.lock().unwrap().push((a.frames.clone(), format!("{e}{left}")));
            } else {
                not_started.fetch_add(left, Ordering::Relaxed);
            }
        }
    }
    bar.finish();
    let dt = t0.elapsed().as_secs_f64();
    let (baked, verified) = (baked.into_inner(), verified.into_inner());
    eprintln!(
        "msenv: {baked} frame(s) baked in {dt:.2} s ({:.2} frames/s), {verified} already done and verified",
        if dt > 0.0 { baked as f64 / dt } else { 0.0 }
    );
    // The summary: this shard's frames that this run verified or baked, and
    // the other frames of the sequence as their shards' journals record them.
    let (all, _) = manifest::read_journals(&a.out);
    let good = good.into_inner().unwrap();
    let mine: std::collections::HashSet<u64> = frames.iter().map(|f| f.number).collect();
    let numbers: std::collections::HashSet<u64> = sequence.frames.iter().map(|f| f.number).collect();
    let done: Vec<Entry> = all
        .into_iter()
        .filter(|e| e.options == fingerprint && numbers.contains(&e.frame) && (!mine.contains(&e.frame) || good.contains(&e.frame)))
        .collect();
    let done_count = done.len();
    manifest::write_summary(
        &a.out,
        &Summary {
            msenv: env!("CARGO_PKG_VERSION").into(),
            sequence: sequence.spec.clone(),
            options: fingerprint,
            options_text: text,
            frames_total: total,
            frames: done,
        },
    )?;
    if done_count < total {
        eprintln!("msenv: {done_count} of {total} frames of the sequence are done (other shards may still be running)");
    }
    let signal = stop.load(Ordering::SeqCst);
    if signal != 0 {
        eprintln!(
            "msenv: stopped by signal {signal}: {} frame(s) not started; every frame baked is journaled — run the same command again to resume",
            not_started.load(Ordering::Relaxed)
        );
        drop(_lock);
        std::process::exit(128 + signal as i32);
    }
    let failures = failures.into_inner().unwrap();
    if !failures.is_empty() {
        let list: Vec<String> = failures.iter().map(|(p, m)| format!("  {}: {m}", p.display())).collect();
        bail!("{} of {} frame(s) failed (the others are baked and recorded):\n{}", failures.len(), frames.len(), list.join("\n"));
    }
    Ok(())
}

#[derive(clap::Args)]
pub struct SynthSeqArgs {
    /// A lat-long panorama (.hdr, .exr, …). Omitted: the embedded sunset.
    pub panorama: Option<PathBuf>,
    /// Output pattern, `DIR/%04d.exr` (or `.hdr`); or a video file: `.mkv`
    /// (FFV1, lossless 16-bit RGB) or `.mp4` / `.mov` (H.265 10-bit), coded
    /// with the PQ transfer (1.0 = 203 cd/m²; above ≈ 49.3 clips, counted).
    #[arg(short, long)]
    pub out: PathBuf,
    /// A video's frame rate.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// Number of frames.
    #[arg(long, default_value_t = 48)]
    pub frames: usize,
    /// Output size W×H (default: the panorama's).
    #[arg(long)]
    pub size: Option<String>,
    /// Total rotation about +Y over the sequence, degrees.
    #[arg(long, default_value_t = 90.0)]
    pub turn: f64,
    /// The moving light's radiance, as a multiple of the panorama's mean luminance.
    #[arg(long, default_value_t = 400.0)]
    pub light_gain: f64,
    /// The light's angular radius (Gaussian σ), degrees.
    #[arg(long, default_value_t = 2.0)]
    pub light_radius: f64,
    /// Peak exposure drift, stops (±).
    #[arg(long, default_value_t = 0.5)]
    pub drift: f64,
    #[command(flatten)]
    pub input: InputArgs,
}

pub fn parse_size(s: &str) -> Result<(usize, usize)> {
    let (w, h) = s.split_once(['x', '×', 'X']).ok_or_else(|| anyhow!("size {s:?}: expected W×H, e.g. 1024x512"))?;
    let (w, h): (usize, usize) = (w.trim().parse().map_err(|_| anyhow!("size {s:?}: bad width"))?, h.trim().parse().map_err(|_| anyhow!("size {s:?}: bad height"))?);
    if !(1..=16384).contains(&w) || !(1..=16384).contains(&h) {
        bail!("size {s:?}: each side must be 1 to 16384");
    }
    Ok((w, h))
}

pub fn run_synth_seq(a: SynthSeqArgs) -> Result<()> {
    let to_video = msenv_io::video_out::can_write(&a.out);
    let pat = match Pattern::parse(&a.out) {
        Some(p) => Some(p),
        None if to_video => None,
        None => bail!("{}: the output must be a frame pattern such as frames/%04d.exr or frames/####.exr, or a video (.mkv, .mp4, .mov)", a.out.display()),
    };
    let ext = pat.as_ref().map(|p| p.suffix.rsplit('.').next().unwrap_or("").to_ascii_lowercase()).unwrap_or_default();
    if pat.is_some() && ext != "exr" && ext != "hdr" {
        bail!("{}: frames are written as OpenEXR (.exr) or Radiance HDR (.hdr), not {ext:?}", a.out.display());
    }
    if a.frames == 0 || a.frames > 1_000_000 {
        bail!("--frames {}: must be 1 to 1000000", a.frames);
    }
    for (v, name) in [(a.turn, "--turn"), (a.light_gain, "--light-gain"), (a.light_radius, "--light-radius"), (a.drift, "--drift")] {
        if !v.is_finite() {
            bail!("{name} {v}: must be finite");
        }
    }
    if a.light_radius <= 0.0 || a.light_gain < 0.0 {
        bail!("--light-radius must be > 0 and --light-gain ≥ 0");
    }
    let inputs: Vec<PathBuf> = a.panorama.iter().cloned().collect();
    let loaded = common::load(&inputs, &a.input)?;
    let src = loaded.env.to_latlong();
    let (w, h) = match &a.size {
        Some(s) => parse_size(s)?,
        None => (src.width, src.height),
    };
    let p = msenv_core::seq::Synth { turn_deg: a.turn, light_gain: a.light_gain, light_radius_deg: a.light_radius, drift_stops: a.drift };
    let mut video = match &pat {
        None => {
            common::check_not_input(&a.out, &inputs)?;
            Some(msenv_io::video_out::Encoder::create(&a.out, w, h, a.fps)?)
        }
        Some(_) => None,
    };
    let bar = Bar::new(a.frames as u64, "frames");
    let t = Instant::now();
    for i in 0..a.frames {
        let frame = msenv_core::seq::synth_frame_sized(&src, i, a.frames, &p, w, h);
        match (&pat, video.as_mut()) {
            (_, Some(v)) => v.push(&frame)?,
            (Some(pat), None) => {
                let path = pat.format(i as u64);
                common::check_not_input(&path, &inputs)?;
                if ext == "exr" {
                    msenv_io::save::write_exr(&path, &frame)?;
                } else {
                    msenv_io::save::write_hdr(&path, &frame)?;
                }
            }
            (None, None) => unreachable!("a pattern or a video"),
        }
        bar.0.inc(1);
    }
    bar.finish();
    let clipped = video.as_ref().map(|v| v.clipped);
    if let Some(v) = video {
        v.finish()?;
    }
    let coded = match clipped {
        Some(c) => format!(" (PQ video at {} fps, 1.0 = 203 cd/m²; {c} value(s) above {:.1} clipped)", a.fps, msenv_io::video::pq_peak()),
        None => String::new(),
    };
    eprintln!(
        "msenv: {} frames {w}×{h} from {} (turn {}°, light ×{} mean luminance, σ {}°, drift ±{} stops) in {:.2} s → {}{coded}",
        a.frames,
        loaded.source,
        a.turn,
        a.light_gain,
        a.light_radius,
        a.drift,
        t.elapsed().as_secs_f64(),
        a.out.display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shard_specs() {
        let none = |_: &str| None;
        assert_eq!(parse_shard("0/4", none).unwrap(), (0, 4));
        assert_eq!(parse_shard("3/4", none).unwrap(), (3, 4));
        assert!(parse_shard("4/4", none).unwrap_err().to_string().contains("not below"));
        assert!(parse_shard("1/0", none).is_err());
        assert!(parse_shard("x/2", none).is_err());
        assert!(parse_shard("2", none).is_err());
        assert!(parse_shard("auto/4", none).unwrap_err().to_string().contains("SLURM_ARRAY_TASK_ID"));
        let slurm = |k: &str| (k == "SLURM_ARRAY_TASK_ID").then(|| "2".to_string());
        assert_eq!(parse_shard("auto/4", slurm).unwrap(), (2, 4));
        let k8s = |k: &str| (k == "JOB_COMPLETION_INDEX").then(|| "1".to_string());
        assert_eq!(parse_shard("auto/3", k8s).unwrap(), (1, 3));
        let bad = |k: &str| (k == "JOB_COMPLETION_INDEX").then(|| "one".to_string());
        assert!(parse_shard("auto/3", bad).unwrap_err().to_string().contains("JOB_COMPLETION_INDEX"));
    }

    #[test]
    fn sizes() {
        assert_eq!(parse_size("1024x512").unwrap(), (1024, 512));
        assert_eq!(parse_size("64×32").unwrap(), (64, 32));
        assert!(parse_size("0x5").is_err());
        assert!(parse_size("12").is_err());
    }
}
