//! 360° video files as frame sources: probed with `ffprobe`, decoded in
//! order by one `ffmpeg` process piping raw RGB into msenv's linear `Image`.
//!
//! Why the `ffmpeg` / `ffprobe` programs and not libav* bindings: the Rust
//! bindings (`ffmpeg-next`, `ffmpeg-sys-next`) track FFmpeg's C API release by
//! release, need bindgen, clang and the -dev packages at build time, and
//! break on each FFmpeg major version; the programs' command lines and
//! `-of json` output have been stable for a decade, come from one Debian
//! package (`apt-get install ffmpeg`), and keep every codec, container and
//! colour conversion FFmpeg has without a line of unsafe code here. A pipe
//! of raw frames costs one memory copy per frame, small beside a bake.
//!
//! ## Transfer functions (what "linear" means per video)
//! The transfer is taken from the stream's `color_transfer` tag unless the
//! caller overrides it ([`Transfer`]):
//! - untagged or `iec61966-2-1`: sRGB, decoded with
//!   [`msenv_core::metrics::srgb_eotf`], exactly as msenv decodes a PNG — so
//!   an RGB video made losslessly from PNG frames decodes to the very values
//!   msenv reads from those PNGs;
//! - `bt709`, `smpte170m`, `bt470bg`, `bt2020-10`, `bt2020-12`: the inverse
//!   of the BT.709 OETF (scene light, no display OOTF);
//! - `smpte2084` (PQ): the ST 2084 EOTF gives absolute luminance in cd/m²,
//!   which is divided by **203 cd/m²** (BT.2408 reference white), so diffuse
//!   white is 1.0 and the 10000 cd/m² peak is ≈ 49.3;
//! - `arib-std-b67` (HLG): the inverse HLG OETF (scene light E in 0…1, no
//!   OOTF), divided by E(0.75) = 0.26497 so HLG reference white (75 %
//!   signal) is 1.0 as for PQ; peak signal is ≈ 3.77;
//! - `linear`: values as they are.
//!
//! BT.2020 primaries (`color_primaries=bt2020`) are converted to msenv's
//! BT.709/sRGB primaries (BT.2087 matrix; out-of-gamut negatives clipped to
//! 0). YUV → RGB is FFmpeg's (swscale, the stream's matrix and range tags).
//! 8-bit sources are read as `rgb24`; deeper ones (10/12/16-bit, any
//! `…le`/`…be` pixel format) as `rgb48le`, so 10-bit precision is kept.
//!
//! `exposure` (stops, ×2^e after linearisation) and `inverse_tone` (an
//! inverse Reinhard on luminance, `L = Y / (1 − Y + 1/peak)`, mapping display
//! white to `peak`) are **approximations** for LDR footage: they cannot
//! recover clipped highlights, only spread the range that is there.

use crate::error::{Error, Result};
use msenv_core::image::Image;
use msenv_core::metrics::srgb_eotf;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, Stdio};

/// Extensions taken as video files.
pub const VIDEO_EXTENSIONS: &[&str] = &["mp4", "m4v", "mov", "webm", "mkv", "avi", "mxf", "ts"];

/// Whether `p` is an existing file with a video extension.
pub fn is_video(p: &Path) -> bool {
    p.is_file() && p.extension().and_then(|e| e.to_str()).is_some_and(|e| VIDEO_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
}

/// The program to run: `$MSENV_FFMPEG` / `$MSENV_FFPROBE`, else found on PATH.
fn program(name: &str) -> String {
    std::env::var(format!("MSENV_{}", name.to_ascii_uppercase())).unwrap_or_else(|_| name.to_string())
}

/// Whether `ffmpeg` and `ffprobe` can be run.
pub fn ffmpeg_available() -> bool {
    ["ffmpeg", "ffprobe"].iter().all(|p| {
        Command::new(program(p)).arg("-version").stdout(Stdio::null()).stderr(Stdio::null()).status().is_ok_and(|s| s.success())
    })
}

fn spawn_error(path: &Path, prog: &str, e: std::io::Error) -> Error {
    if e.kind() == std::io::ErrorKind::NotFound {
        Error::file(path, format!("is a video, and reading videos needs FFmpeg's `{prog}` program, which is not installed (Debian/Ubuntu: apt-get install ffmpeg; or set MSENV_{} to its path)", prog.to_ascii_uppercase()))
    } else {
        Error::file(path, format!("cannot run `{prog}`: {e}"))
    }
}

/// A transfer function, from a stream's `color_transfer` tag or given.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Transfer {
    Srgb,
    Bt709,
    Pq,
    Hlg,
    Linear,
}

impl Transfer {
    /// From FFmpeg's `color_transfer` name; untagged and unknown: sRGB (what
    /// msenv assumes for PNG/JPEG).
    pub fn from_tag(tag: Option<&str>) -> Transfer {
        match tag.unwrap_or("") {
            "bt709" | "smpte170m" | "bt470bg" | "bt2020-10" | "bt2020-12" | "bt470m" | "smpte240m" => Transfer::Bt709,
            "smpte2084" => Transfer::Pq,
            "arib-std-b67" => Transfer::Hlg,
            "linear" => Transfer::Linear,
            _ => Transfer::Srgb,
        }
    }

    /// The names `--transfer` takes.
    pub fn parse(s: &str) -> std::result::Result<Transfer, String> {
        Ok(match s.to_ascii_lowercase().as_str() {
            "srgb" => Transfer::Srgb,
            "bt709" | "rec709" => Transfer::Bt709,
            "pq" | "st2084" | "smpte2084" => Transfer::Pq,
            "hlg" | "arib-std-b67" => Transfer::Hlg,
            "linear" => Transfer::Linear,
            _ => return Err(format!("--transfer {s:?}: expected auto, srgb, bt709, pq, hlg or linear")),
        })
    }

    /// Signal value (0…1) → linear (see the module docs for the scale).
    pub fn to_linear(self, v: f32) -> f32 {
        let v = v.clamp(0.0, 1.0);
        match self {
            Transfer::Srgb => srgb_eotf(v as f64) as f32,
            Transfer::Bt709 => {
                let v = v as f64;
                (if v < 0.081 { v / 4.5 } else { ((v + 0.099) / 1.099).powf(1.0 / 0.45) }) as f32
            }
            Transfer::Pq => {
                let p = (v as f64).powf(1.0 / PQ_M2);
                let y = ((p - PQ_C1).max(0.0) / (PQ_C2 - PQ_C3 * p)).powf(1.0 / PQ_M1) * 10000.0;
                (y / PQ_WHITE) as f32
            }
            Transfer::Hlg => (hlg_inverse_oetf(v as f64) / hlg_inverse_oetf(0.75)) as f32,
            Transfer::Linear => v,
        }
    }
}

// SMPTE ST 2084 (PQ) constants, and the luminance msenv's 1.0 stands for
// (BT.2408 reference white).
const PQ_M1: f64 = 2610.0 / 16384.0;
const PQ_M2: f64 = 2523.0 / 4096.0 * 128.0;
const PQ_C1: f64 = 3424.0 / 4096.0;
const PQ_C2: f64 = 2413.0 / 4096.0 * 32.0;
const PQ_C3: f64 = 2392.0 / 4096.0 * 32.0;
pub const PQ_WHITE: f64 = 203.0;

/// The PQ signal (0…1) of a linear value, the inverse of
/// `Transfer::Pq.to_linear`: 1.0 → 203 cd/m²; values past 10 000 cd/m²
/// (≈ 49.3) clip to 1.
pub fn pq_signal(linear: f64) -> f64 {
    let y = (linear.max(0.0) * PQ_WHITE / 10000.0).min(1.0).powf(PQ_M1);
    ((PQ_C1 + PQ_C2 * y) / (1.0 + PQ_C3 * y)).powf(PQ_M2)
}

/// The largest linear value PQ holds (10 000 cd/m² / 203).
pub fn pq_peak() -> f64 {
    10000.0 / PQ_WHITE
}

fn hlg_inverse_oetf(v: f64) -> f64 {
    let a: f64 = 0.178_832_77;
    let b = 1.0 - 4.0 * a;
    let c = 0.5 - a * (4.0 * a).ln();
    if v <= 0.5 { v * v / 3.0 } else { (((v - c) / a).exp() + b) / 12.0 }
}

/// How frames become linear RGB.
#[derive(Clone, Debug, PartialEq)]
pub struct DecodeOptions {
    /// None: from the stream's tag.
    pub transfer: Option<Transfer>,
    /// Stops; the linear values are multiplied by 2^exposure.
    pub exposure: f64,
    /// Inverse tone mapping to this peak (display white → `peak`), or none.
    pub inverse_tone: Option<f64>,
    pub max_pixels: u64,
    /// Frames scaled to W×H by FFmpeg (area averaging) before they are
    /// read; None: the stream's size.
    pub size: Option<(usize, usize)>,
}

impl Default for DecodeOptions {
    fn default() -> Self {
        Self { transfer: None, exposure: 0.0, inverse_tone: None, max_pixels: crate::load::DEFAULT_MAX_PIXELS, size: None }
    }
}

impl DecodeOptions {
    /// What changes the decoded values, as text (for a bake's fingerprint).
    pub fn text(&self) -> String {
        let size = self.size.map(|(w, h)| format!(" size={w}x{h}")).unwrap_or_default();
        format!(" video(transfer={:?} exposure={} inverse_tone={:?}{size})", self.transfer, self.exposure, self.inverse_tone)
    }
}

/// What `ffprobe` says about a video's first video stream.
#[derive(Clone, Debug)]
pub struct Probe {
    pub path: PathBuf,
    pub codec: String,
    pub width: usize,
    pub height: usize,
    pub pix_fmt: String,
    /// Frames per second (`avg_frame_rate`, else `r_frame_rate`).
    pub fps: Option<f64>,
    /// Seconds (the stream's, else the container's).
    pub duration: Option<f64>,
    pub color_transfer: Option<String>,
    pub color_primaries: Option<String>,
    /// Presentation timestamps of the frames, seconds, in order (from the
    /// packets: no decoding). Frame `i` of the decode is `timestamps[i]`.
    pub timestamps: Vec<f64>,
    /// Whether frames are read as 16-bit (`rgb48le`) rather than 8-bit.
    pub deep: bool,
}

impl Probe {
    /// Frames the container's duration and rate promise (None: unknown).
    pub fn frames_by_duration(&self) -> Option<usize> {
        match (self.duration, self.fps) {
            (Some(d), Some(f)) if d > 0.0 && f > 0.0 => Some((d * f).round() as usize),
            _ => None,
        }
    }

    /// A one-line description.
    pub fn describe(&self) -> String {
        format!(
            "{} {}×{} {}{}, {} frame(s){}, transfer {}",
            self.codec,
            self.width,
            self.height,
            self.pix_fmt,
            if self.deep { " (read 16-bit)" } else { " (read 8-bit)" },
            self.timestamps.len(),
            self.fps.map(|f| format!(" at {f:.3} fps")).unwrap_or_default(),
            self.color_transfer.as_deref().unwrap_or("untagged"),
        )
    }
}

fn rate(s: Option<&str>) -> Option<f64> {
    let s = s?;
    let (n, d) = s.split_once('/').unwrap_or((s, "1"));
    let (n, d): (f64, f64) = (n.parse().ok()?, d.parse().ok()?);
    (n > 0.0 && d > 0.0).then(|| n / d)
}

/// Probes `path` (no frame is decoded); refuses a frame size beyond
/// `max_pixels` here, before anything is allocated.
pub fn probe(path: &Path, max_pixels: u64) -> Result<Probe> {
    let out = Command::new(program("ffprobe"))
        .args(["-v", "error", "-select_streams", "v:0", "-of", "json", "-show_entries"])
        .arg("stream=codec_name,width,height,pix_fmt,avg_frame_rate,r_frame_rate,duration,color_transfer,color_primaries,bits_per_raw_sample:format=duration:packet=pts_time")
        .arg(path)
        .stdin(Stdio::null())
        .output()
        .map_err(|e| spawn_error(path, "ffprobe", e))?;
    let err = String::from_utf8_lossy(&out.stderr);
    let last = err.lines().rfind(|l| !l.trim().is_empty()).unwrap_or("").trim().to_string();
    if !out.status.success() {
        return Err(Error::file(path, format!("is not a readable video (ffprobe: {})", if last.is_empty() { out.status.to_string() } else { last })));
    }
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).map_err(|e| Error::file(path, format!("ffprobe's output is not JSON: {e}")))?;
    let s = v["streams"].get(0).ok_or_else(|| Error::file(path, "has no video stream"))?;
    let text = |k: &str| s[k].as_str().map(str::to_string).filter(|t| !t.is_empty() && t != "unknown" && t != "N/A");
    let (w, h) = (s["width"].as_u64().unwrap_or(0), s["height"].as_u64().unwrap_or(0));
    if w == 0 || h == 0 {
        return Err(Error::file(path, "its video stream has no frame size"));
    }
    if w.saturating_mul(h) > max_pixels {
        return Err(Error::file(path, format!("video frames are {w}×{h} = {} pixels, more than the bound of {max_pixels} (--max-pixels)", w * h)));
    }
    let pix_fmt = text("pix_fmt").unwrap_or_else(|| "unknown".into());
    let bits: Option<u32> = s["bits_per_raw_sample"].as_str().and_then(|b| b.parse().ok());
    let deep = bits.is_some_and(|b| b > 8)
        || pix_fmt.ends_with("le")
        || pix_fmt.ends_with("be")
        || ["p010", "p012", "p016", "p210", "p410"].iter().any(|p| pix_fmt.starts_with(p));
    let fps = rate(s["avg_frame_rate"].as_str()).or_else(|| rate(s["r_frame_rate"].as_str()));
    let duration = text("duration").and_then(|d| d.parse().ok()).or_else(|| v["format"]["duration"].as_str().and_then(|d| d.parse().ok()));
    let mut timestamps: Vec<f64> = v["packets"]
        .as_array()
        .map(|ps| ps.iter().filter_map(|p| p["pts_time"].as_str().and_then(|t| t.parse().ok())).collect())
        .unwrap_or_default();
    let packets = v["packets"].as_array().map_or(0, Vec::len);
    if timestamps.len() != packets {
        // No timestamps (a raw stream): frame i at i / fps.
        let f = fps.unwrap_or(1.0);
        timestamps = (0..packets).map(|i| i as f64 / f).collect();
    }
    timestamps.sort_by(f64::total_cmp);
    if timestamps.is_empty() {
        return Err(Error::file(path, "its video stream has no frames"));
    }
    Ok(Probe {
        path: path.to_path_buf(),
        codec: text("codec_name").unwrap_or_else(|| "unknown".into()),
        width: w as usize,
        height: h as usize,
        pix_fmt,
        fps,
        duration,
        color_transfer: text("color_transfer"),
        color_primaries: text("color_primaries"),
        timestamps,
        deep,
    })
}

/// BT.2020 → BT.709 primaries (ITU-R BT.2087, linear light).
const BT2020_TO_709: [[f32; 3]; 3] =
    [[1.660_491, -0.587_641, -0.072_850], [-0.124_550, 1.132_9, -0.008_349], [-0.018_151, -0.100_579, 1.118_73]];

/// One `ffmpeg` process decoding every frame of a video, in order.
pub struct Decoder {
    path: PathBuf,
    child: Child,
    stdout: ChildStdout,
    stderr: Option<std::thread::JoinHandle<String>>,
    width: usize,
    height: usize,
    deep: bool,
    /// Signal code → linear, one entry per code (256 or 65536).
    lut: Vec<f32>,
    bt2020: bool,
    exposure: f32,
    inverse_tone: Option<f64>,
    buf: Vec<u8>,
    /// Frames delivered so far.
    pub decoded: usize,
    /// Frames the probe announced.
    pub expected: usize,
    by_duration: Option<usize>,
    done: bool,
}

impl Decoder {
    pub fn open(p: &Probe, opts: &DecodeOptions) -> Result<Decoder> {
        let path = &p.path;
        let (width, height) = opts.size.unwrap_or((p.width, p.height));
        if width == 0 || height == 0 || (width as u64).saturating_mul(height as u64) > opts.max_pixels {
            return Err(Error::file(path, format!("cannot decode at {width}×{height}: beyond the pixel bound {} or empty", opts.max_pixels)));
        }
        let mut cmd = Command::new(program("ffmpeg"));
        cmd.args(["-nostdin", "-hide_banner", "-loglevel", "error", "-noautorotate", "-i"]).arg(path);
        if opts.size.is_some() {
            cmd.arg("-vf").arg(format!("scale={width}:{height}:flags=area"));
        }
        let mut child = cmd
            .args(["-map", "0:v:0", "-an", "-sn", "-dn", "-fps_mode", "passthrough", "-f", "rawvideo", "-pix_fmt"])
            .arg(if p.deep { "rgb48le" } else { "rgb24" })
            .arg("-")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| spawn_error(path, "ffmpeg", e))?;
        let stdout = child.stdout.take().expect("piped");
        let mut err = child.stderr.take().expect("piped");
        let stderr = std::thread::spawn(move || {
            let mut s = String::new();
            let _ = err.read_to_string(&mut s);
            s
        });
        let transfer = opts.transfer.unwrap_or_else(|| Transfer::from_tag(p.color_transfer.as_deref()));
        // Exactly msenv's PNG decode for sRGB: code / max as f32, then srgb_eotf in f64.
        let max = if p.deep { 65535u32 } else { 255 };
        let lut = (0..=max).map(|c| transfer.to_linear(c as f32 / max as f32)).collect();
        let bps = if p.deep { 6 } else { 3 };
        Ok(Decoder {
            path: path.clone(),
            child,
            stdout,
            stderr: Some(stderr),
            width,
            height,
            deep: p.deep,
            lut,
            bt2020: p.color_primaries.as_deref() == Some("bt2020"),
            exposure: 2f64.powf(opts.exposure) as f32,
            inverse_tone: opts.inverse_tone,
            buf: vec![0; width * height * bps],
            decoded: 0,
            expected: p.timestamps.len(),
            by_duration: p.frames_by_duration(),
            done: false,
        })
    }

    /// The next frame (index `self.decoded` before the call), None at the
    /// end; an error naming the file when the video ends early or FFmpeg
    /// fails (the frames delivered before stay good).
    pub fn next_frame(&mut self) -> Result<Option<Image>> {
        if self.done {
            return Ok(None);
        }
        let mut got = 0;
        while got < self.buf.len() {
            match self.stdout.read(&mut self.buf[got..]) {
                Ok(0) => break,
                Ok(k) => got += k,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => {
                    self.done = true;
                    return Err(Error::file(&self.path, format!("cannot read decoded frame {}: {e}", self.decoded)));
                }
            }
        }
        if got < self.buf.len() {
            self.done = true;
            return self.finish(got).map(|_| None);
        }
        let mut im = Image::new(self.width, self.height);
        if self.deep {
            for (px, c) in im.data.iter_mut().zip(self.buf.chunks_exact(6)) {
                *px = [0, 1, 2].map(|k| self.lut[u16::from_le_bytes([c[2 * k], c[2 * k + 1]]) as usize]);
            }
        } else {
            for (px, c) in im.data.iter_mut().zip(self.buf.chunks_exact(3)) {
                *px = [self.lut[c[0] as usize], self.lut[c[1] as usize], self.lut[c[2] as usize]];
            }
        }
        if self.bt2020 {
            for px in &mut im.data {
                let m = &BT2020_TO_709;
                *px = [0, 1, 2].map(|r| (m[r][0] * px[0] + m[r][1] * px[1] + m[r][2] * px[2]).max(0.0));
            }
        }
        if let Some(peak) = self.inverse_tone {
            let k = 1.0 / peak.max(1.0);
            for px in &mut im.data {
                let y = (0.2126 * px[0] as f64 + 0.7152 * px[1] as f64 + 0.0722 * px[2] as f64).clamp(0.0, 1.0);
                if y > 0.0 {
                    let s = (1.0 / (1.0 - y + k)) as f32;
                    *px = px.map(|c| c * s);
                }
            }
        }
        if self.exposure != 1.0 {
            for px in &mut im.data {
                *px = px.map(|c| c * self.exposure);
            }
        }
        self.decoded += 1;
        Ok(Some(im))
    }

    /// At the end of the stream: FFmpeg's status and the frame count checked.
    fn finish(&mut self, partial: usize) -> Result<()> {
        let status = self.child.wait().map_err(|e| Error::file(&self.path, format!("ffmpeg: {e}")))?;
        let err = self.stderr.take().and_then(|h| h.join().ok()).unwrap_or_default();
        let last = err.lines().rfind(|l| !l.trim().is_empty()).unwrap_or("").trim().to_string();
        let said = if last.is_empty() { String::new() } else { format!(" (ffmpeg: {last})") };
        let promised = self.expected.max(self.by_duration.unwrap_or(0));
        if partial > 0 {
            return Err(Error::file(&self.path, format!("truncated video: frame {} is incomplete ({partial} of {} bytes); {} good frame(s) before it{said}", self.decoded, self.buf.len(), self.decoded)));
        }
        if !status.success() {
            return Err(Error::file(&self.path, format!("ffmpeg failed after {} of {promised} frame(s): {status}{said}", self.decoded)));
        }
        // The packets probed are what the file holds; a container duration
        // promising more than one frame beyond them says the file was cut.
        if self.decoded < self.expected || self.by_duration.is_some_and(|n| n > self.decoded + 1) {
            return Err(Error::file(&self.path, format!("truncated video: it ends after {} good frame(s) of the {promised} its header promises{said}", self.decoded)));
        }
        Ok(())
    }
}

impl Drop for Decoder {
    fn drop(&mut self) {
        if self.child.try_wait().ok().flatten().is_none() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// PQ's signal function inverts its decoding: every 16-bit code comes
    /// back as itself through linear and `pq_signal`.
    #[test]
    fn pq_signal_inverts_the_pq_decode() {
        for code in (0..=65535u32).step_by(7).chain([65535]) {
            let lin = Transfer::Pq.to_linear(code as f32 / 65535.0) as f64;
            let back = (pq_signal(lin) * 65535.0).round() as u32;
            assert!(back.abs_diff(code) <= 1 || lin < 1e-7, "code {code}: linear {lin} → {back}");
        }
        assert!((pq_signal(1.0) - 0.5807).abs() < 1e-3, "reference white (203 cd/m²) is PQ 58 %");
        assert_eq!(pq_signal(1e6), 1.0);
    }

    #[test]
    fn transfers_at_their_anchors() {
        assert_eq!(Transfer::from_tag(None), Transfer::Srgb);
        assert_eq!(Transfer::from_tag(Some("bt709")), Transfer::Bt709);
        assert_eq!(Transfer::from_tag(Some("smpte2084")), Transfer::Pq);
        assert_eq!(Transfer::from_tag(Some("arib-std-b67")), Transfer::Hlg);
        for t in [Transfer::Srgb, Transfer::Bt709, Transfer::Pq, Transfer::Hlg, Transfer::Linear] {
            assert_eq!(t.to_linear(0.0), 0.0, "{t:?}");
        }
        assert!((Transfer::Srgb.to_linear(1.0) - 1.0).abs() < 1e-6);
        assert!((Transfer::Bt709.to_linear(1.0) - 1.0).abs() < 1e-6);
        assert!((Transfer::Bt709.to_linear(0.081) - 0.018).abs() < 1e-4);
        // PQ: 10000 cd/m² at full signal, /203; 203 cd/m² at signal ≈ 0.5806.
        assert!((Transfer::Pq.to_linear(1.0) - 10000.0 / 203.0).abs() < 1e-2);
        assert!((Transfer::Pq.to_linear(0.580_7) - 1.0).abs() < 2e-3);
        // HLG: reference white (0.75) is 1.0; the knee at 0.5 is 1/12 of E(0.75)⁻¹.
        assert!((Transfer::Hlg.to_linear(0.75) - 1.0).abs() < 1e-5);
        assert!((Transfer::Hlg.to_linear(0.5) - (1.0 / 12.0) / 0.264_97).abs() < 1e-3);
        assert!(Transfer::parse("auto").is_err());
        assert_eq!(Transfer::parse("PQ").unwrap(), Transfer::Pq);
    }

    #[test]
    fn rates_parse() {
        assert_eq!(rate(Some("30000/1001")).map(|r| (r * 1000.0).round()), Some(29970.0));
        assert_eq!(rate(Some("0/0")), None);
        assert_eq!(rate(Some("25")), Some(25.0));
    }

    #[test]
    fn videos_by_extension() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("shot.MP4");
        std::fs::write(&p, b"x").unwrap();
        assert!(is_video(&p));
        assert!(!is_video(&dir.path().join("none.mp4")));
        let err = probe(&p, 1 << 20).unwrap_err().to_string();
        assert!(err.contains("shot.MP4"), "{err}");
    }
}
