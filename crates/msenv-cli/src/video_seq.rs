//! The frames `bake-seq` takes: numbered image files (`msenv_io::seq`), or
//! a video file (`msenv_io::video`) decoded in order by one FFmpeg process;
//! and the frame selection (`--frames A..B`, `--every N`, `--fps F`).
//!
//! A video's frame `i` is the `i`-th frame in presentation order; its
//! journal entry holds the video's size and SHA-256 (hashed once per run)
//! and, in `source`, its timestamp (`shot.mp4#t=1.200000`), so a resumed run
//! skips exactly the frames baked from the same bytes at the same times, and
//! a re-encoded video re-bakes.

use anyhow::{Result, anyhow, bail};
use msenv_core::image::Image;
use msenv_io::seq::{self, Frame, Sequence};
use msenv_io::video::{self, DecodeOptions, Decoder, Probe, Transfer};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

#[derive(clap::Args, Clone, Debug, Default)]
pub struct VideoArgs {
    /// Only frames A to B−1 (`A..B`; `A..=B` includes B; `A..`, `..B`):
    /// frame numbers of a file sequence, frame indices (from 0) of a video.
    #[arg(long = "frames", value_name = "A..B")]
    pub select: Option<String>,
    /// Every N-th of the selected frames (the first, the N+1-th, …).
    #[arg(long, value_name = "N")]
    pub every: Option<usize>,
    /// Video: resample to F frames per second by timestamp (the frame
    /// nearest each time t₀ + k/F; a frame is never taken twice).
    #[arg(long, value_name = "F")]
    pub fps: Option<f64>,
    /// Video: the transfer function (default: the stream's tag; untagged is
    /// sRGB): srgb, bt709, pq (1.0 = 203 cd/m²), hlg (1.0 = reference white), linear.
    #[arg(long, value_name = "TF")]
    pub transfer: Option<String>,
    /// Video: scale the linear values by 2^STOPS (an approximation for LDR footage).
    #[arg(long, value_name = "STOPS", allow_hyphen_values = true)]
    pub exposure: Option<f64>,
    /// Video: inverse tone mapping of LDR footage, display white → PEAK
    /// (inverse Reinhard on luminance: an approximation; clipped highlights stay clipped).
    #[arg(long, value_name = "PEAK")]
    pub inverse_tone: Option<f64>,
    /// Video: decode the frames at W×H (FFmpeg's area scaler) rather than
    /// their size — a 128² cube chain needs no 5.7K source, and the bake's
    /// pyramid costs in proportion to the source's pixels.
    #[arg(long, value_name = "WxH")]
    pub video_size: Option<String>,
}

/// A video sequence: what was probed and the identity of its bytes.
pub struct VideoSource {
    pub probe: Probe,
    pub bytes: u64,
    pub sha256: String,
    pub decode: DecodeOptions,
    /// The selection runs to the video's end: the feed reads to the end,
    /// so a video cut short is found even when every probed frame decoded.
    pub open_end: bool,
}

/// Parses `A..B`, `A..=B`, `A..`, `..B`, or `N` (that one frame).
pub fn parse_range(s: &str) -> Result<(u64, Option<u64>)> {
    let bad = || anyhow!("--frames {s:?}: expected A..B (B excluded), A..=B, A.. or ..B");
    let num = |t: &str| -> Result<Option<u64>> { if t.trim().is_empty() { Ok(None) } else { t.trim().parse().map(Some).map_err(|_| bad()) } };
    let (lo, hi) = if let Some((a, b)) = s.split_once("..=") {
        (num(a)?, Some(num(b)?.ok_or_else(bad)?.checked_add(1).ok_or_else(bad)?))
    } else if let Some((a, b)) = s.split_once("..") {
        (num(a)?, num(b)?)
    } else {
        let n = num(s)?.ok_or_else(bad)?;
        (Some(n), Some(n + 1))
    };
    let lo = lo.unwrap_or(0);
    if hi.is_some_and(|h| h <= lo) {
        bail!("--frames {s:?}: the range is empty");
    }
    Ok((lo, hi))
}

/// `W×H` (or `WxH`), each side 1 to 16384.
fn parse_video_size(s: &str) -> Result<(usize, usize)> {
    let bad = || anyhow!("--video-size {s:?}: expected W×H, e.g. 512x256, each side 1 to 16384");
    let (w, h) = s.split_once(['x', '×', 'X']).ok_or_else(bad)?;
    let (w, h): (usize, usize) = (w.trim().parse().map_err(|_| bad())?, h.trim().parse().map_err(|_| bad())?);
    if !(1..=16384).contains(&w) || !(1..=16384).contains(&h) {
        return Err(bad());
    }
    Ok((w, h))
}

/// The frames a sequence bakes, and the video behind them if it is one.
pub fn open(arg: &Path, a: &VideoArgs, max_pixels: u64) -> Result<(Sequence, Option<VideoSource>)> {
    let range = a.select.as_deref().map(parse_range).transpose()?;
    let every = a.every.unwrap_or(1);
    if every == 0 {
        bail!("--every 0: must be at least 1");
    }
    if a.every.is_some() && a.fps.is_some() {
        bail!("--every and --fps both thin the frames: give one");
    }
    let in_range = |n: u64| range.is_none_or(|(lo, hi)| n >= lo && hi.is_none_or(|h| n < h));
    if !video::is_video(arg) {
        if a.fps.is_some() || a.transfer.is_some() || a.exposure.is_some() || a.inverse_tone.is_some() || a.video_size.is_some() {
            bail!("{}: --fps, --transfer, --exposure, --inverse-tone and --video-size apply to a video file, not to image frames", arg.display());
        }
        let mut s = seq::resolve(arg)?;
        let n = s.frames.len();
        s.frames = s.frames.into_iter().filter(|f| in_range(f.number)).step_by(every).collect();
        if s.frames.is_empty() {
            bail!("{}: none of its {n} frame(s) is selected by --frames/--every", arg.display());
        }
        return Ok((s, None));
    }
    let transfer = match a.transfer.as_deref() {
        None | Some("auto") => None,
        Some(t) => Some(Transfer::parse(t).map_err(|m| anyhow!(m))?),
    };
    if let Some(p) = a.inverse_tone.filter(|p| !(p.is_finite() && *p >= 1.0)) {
        bail!("--inverse-tone {p}: the peak must be at least 1");
    }
    if let Some(e) = a.exposure.filter(|e| !(e.is_finite() && e.abs() <= 64.0)) {
        bail!("--exposure {e}: must be within ±64 stops");
    }
    let size = a.video_size.as_deref().map(parse_video_size).transpose()?;
    let decode = DecodeOptions { transfer, exposure: a.exposure.unwrap_or(0.0), inverse_tone: a.inverse_tone, max_pixels, size };
    let probe = video::probe(arg, max_pixels)?;
    let ts = &probe.timestamps;
    let mut picked: Vec<u64> = (0..ts.len() as u64).filter(|&i| in_range(i)).collect();
    if let Some(f) = a.fps {
        if !(f.is_finite() && f > 0.0) {
            bail!("--fps {f}: must be a positive number");
        }
        let mut out: Vec<u64> = vec![];
        if let (Some(&first), Some(&last)) = (picked.first(), picked.last()) {
            let (t0, t1) = (ts[first as usize], ts[last as usize]);
            let mut k = 0u64;
            loop {
                let t = t0 + k as f64 / f;
                if t > t1 + 0.5 / f {
                    break;
                }
                // The picked frame nearest t.
                let at = picked.partition_point(|&i| ts[i as usize] < t);
                let cand = [at.checked_sub(1), Some(at)].into_iter().flatten().filter(|&j| j < picked.len());
                if let Some(j) = cand.min_by(|&x, &y| (ts[picked[x] as usize] - t).abs().total_cmp(&(ts[picked[y] as usize] - t).abs()))
                    && out.last() != Some(&picked[j]) {
                    out.push(picked[j]);
                }
                k += 1;
            }
        }
        picked = out;
    }
    let picked: Vec<u64> = picked.into_iter().step_by(every).collect();
    if picked.is_empty() {
        bail!("{}: none of its {} frame(s) is selected by --frames/--every/--fps", arg.display(), ts.len());
    }
    let (bytes, sha256) = msenv_io::manifest::sha256_file(arg)?;
    let digits = ts.len().saturating_sub(1).to_string().len().max(4);
    let frames = picked.into_iter().map(|number| Frame { number, path: arg.to_path_buf() }).collect();
    let spec = format!("{} ({})", arg.display(), probe.describe());
    Ok((Sequence { spec, frames, digits }, Some(VideoSource { probe, bytes, sha256, decode, open_end: range.is_none_or(|(_, hi)| hi.is_none()) })))
}

impl VideoSource {
    /// The journal's `source` of frame `n`: the video and the frame's time.
    pub fn entry_source(&self, n: u64) -> String {
        format!("{}#t={:.6}", self.probe.path.display(), self.probe.timestamps[n as usize])
    }

    /// Whether a journal `source` is frame `n` at the same time (the path
    /// before `#` may differ: the run may start elsewhere).
    pub fn same_time(&self, source: &str, n: u64) -> bool {
        source.rsplit_once("#t=").map(|(_, t)| t) == self.entry_source(n).rsplit_once("#t=").map(|(_, t)| t)
    }

    /// What names frame `n` in the maps' metadata and in messages.
    pub fn frame_path(&self, n: u64) -> PathBuf {
        let name = self.probe.path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        PathBuf::from(format!("{name}#{n}"))
    }

    /// The selected frames, decoded in order by one FFmpeg process, until
    /// the video ends or `stop` is set. A decoding failure (a truncated
    /// video, FFmpeg failing) ends the feed and is left in `error`.
    pub fn feed(&self, frames: &[Frame], stop: Arc<AtomicUsize>) -> Result<Feed> {
        let decoder = Decoder::open(&self.probe, &self.decode)?;
        Ok(Feed { decoder, wanted: frames.to_vec(), next: 0, stop, drain: self.open_end, error: Arc::new(Mutex::new(None)) })
    }
}

/// An iterator over `(frame, linear image)`, in order; `Send`, for `par_bridge`.
pub struct Feed {
    decoder: Decoder,
    wanted: Vec<Frame>,
    next: usize,
    stop: Arc<AtomicUsize>,
    drain: bool,
    pub error: Arc<Mutex<Option<String>>>,
}

impl Feed {
    /// Frames of the selection not delivered (stopped or failed).
    pub fn remaining(&self) -> usize {
        self.wanted.len() - self.next
    }
}

impl Iterator for Feed {
    type Item = (Frame, Image);
    fn next(&mut self) -> Option<(Frame, Image)> {
        loop {
            let Some(want) = self.wanted.get(self.next) else {
                // Past the last selected frame: read on to the end (once) so
                // that a video cut short says so.
                if std::mem::take(&mut self.drain) && self.stop.load(Ordering::SeqCst) == 0 {
                    loop {
                        match self.decoder.next_frame() {
                            Ok(Some(_)) => {}
                            Ok(None) => break,
                            Err(e) => {
                                *self.error.lock().unwrap() = Some(e.to_string());
                                break;
                            }
                        }
                    }
                }
                return None;
            };
            if self.stop.load(Ordering::SeqCst) != 0 {
                return None;
            }
            let index = self.decoder.decoded as u64;
            match self.decoder.next_frame() {
                Ok(Some(im)) if index == want.number => {
                    self.next += 1;
                    return Some((want.clone(), im));
                }
                Ok(Some(_)) => continue, // a frame not selected: decoded, dropped
                Ok(None) => {
                    *self.error.lock().unwrap() =
                        Some(format!("{}: the video ended at frame {index}, before frame {}", self.decoder_path(), want.number));
                    return None;
                }
                Err(e) => {
                    *self.error.lock().unwrap() = Some(e.to_string());
                    return None;
                }
            }
        }
    }
}

impl Feed {
    fn decoder_path(&self) -> String {
        self.wanted.first().map(|f| f.path.display().to_string()).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges() {
        assert_eq!(parse_range("2..5").unwrap(), (2, Some(5)));
        assert_eq!(parse_range("2..=5").unwrap(), (2, Some(6)));
        assert_eq!(parse_range("3..").unwrap(), (3, None));
        assert_eq!(parse_range("..4").unwrap(), (0, Some(4)));
        assert_eq!(parse_range("7").unwrap(), (7, Some(8)));
        assert!(parse_range("5..5").is_err());
        assert!(parse_range("a..b").is_err());
        assert!(parse_range("..=").is_err());
        assert_eq!(parse_video_size("512x256").unwrap(), (512, 256));
        assert!(parse_video_size("0x5").is_err());
    }
}
