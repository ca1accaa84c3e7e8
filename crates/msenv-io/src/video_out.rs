//! Writing linear frames into a video file with FFmpeg's `ffmpeg` program
//! (the same subprocess route as reading them, `video`, for the same
//! reasons): 16-bit RGB coded with the PQ transfer (SMPTE ST 2084; msenv's
//! 1.0 is 203 cd/m², as `video` reads it back) and BT.709 primaries, so HDR
//! frames survive up to 10 000 cd/m² (≈ 49.3; brighter values clip, and are
//! counted).
//!
//! - `.mkv`: FFV1, lossless 16-bit RGB (what reading it back then loses is
//!   the PQ code's quantisation only: relative steps below 10⁻³).
//! - `.mp4` / `.mov`: H.265 (libx265) 10-bit 4:2:0, CRF 12: what 360°
//!   cameras give, lossy.
//!
//! The file is written under a temporary name beside the target
//! (`.NAME.PID.tmp`) and renamed when FFmpeg has finished, so the target
//! name never holds half a video; a failure removes the temporary file (a
//! process killed outright can leave it behind, never the target).

use crate::error::{Error, Result};
use crate::video::{pq_peak, pq_signal};
use msenv_core::image::Image;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};

/// Extensions `Encoder` writes, and FFmpeg's container and codec for each.
/// FFV1 keeps RGB (matrix tag `rgb`); H.265 converts to YUV with the BT.709
/// matrix it is tagged with, in limited range (swscale's default matrix is
/// BT.601, which a reader of the BT.709 tag would mis-decode by ~7 %).
const FORMATS: &[(&str, &str, &[&str])] = &[
    ("mkv", "matroska", &["-c:v", "ffv1", "-level", "3", "-pix_fmt", "gbrp16le", "-colorspace", "rgb"]),
    ("mp4", "mp4", H265),
    ("mov", "mov", H265),
];
const H265: &[&str] = &[
    "-vf", "scale=out_color_matrix=bt709:out_range=tv", "-c:v", "libx265", "-crf", "12", "-pix_fmt", "yuv420p10le", "-tag:v", "hvc1",
    "-x265-params", "log-level=error", "-colorspace", "bt709", "-color_range", "tv",
];

/// Whether `encode` writes files named like `p`.
pub fn can_write(p: &Path) -> bool {
    format_of(p).is_some()
}

fn format_of(p: &Path) -> Option<&'static (&'static str, &'static str, &'static [&'static str])> {
    let ext = p.extension()?.to_str()?.to_ascii_lowercase();
    FORMATS.iter().find(|f| f.0 == ext)
}

/// An open video being written.
pub struct Encoder {
    path: PathBuf,
    tmp: PathBuf,
    child: Child,
    stdin: Option<ChildStdin>,
    stderr: Option<std::thread::JoinHandle<String>>,
    width: usize,
    height: usize,
    buf: Vec<u8>,
    /// Frames written.
    pub frames: usize,
    /// Colour values above PQ's peak, clipped.
    pub clipped: u64,
}

impl Encoder {
    /// Starts `ffmpeg` writing a `width`×`height` video at `fps` to `path`
    /// (`.mkv`, `.mp4` or `.mov`).
    pub fn create(path: &Path, width: usize, height: usize, fps: f64) -> Result<Encoder> {
        let Some((_, container, codec)) = format_of(path) else {
            return Err(Error::file(path, "a video is written as .mkv (FFV1, lossless 16-bit) or .mp4 / .mov (H.265 10-bit)".to_string()));
        };
        if width == 0 || height == 0 || !width.is_multiple_of(2) || !height.is_multiple_of(2) {
            return Err(Error::file(path, format!("{width}×{height}: a video's sides must be even and non-zero")));
        }
        if !(fps.is_finite() && fps > 0.0 && fps <= 1000.0) {
            return Err(Error::file(path, format!("{fps} frames per second: must be in (0, 1000]")));
        }
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| Error::file(dir, format!("cannot create directory: {e}")))?;
        }
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let tmp = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
        let program = std::env::var("MSENV_FFMPEG").unwrap_or_else(|_| "ffmpeg".into());
        let mut child = Command::new(&program)
            .args(["-nostdin", "-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb48le"])
            .args(["-s", &format!("{width}x{height}"), "-r", &format!("{fps}"), "-i", "-"])
            .args(codec.iter())
            .args(["-color_trc", "smpte2084", "-color_primaries", "bt709", "-f", container])
            .arg(&tmp)
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| {
                if e.kind() == std::io::ErrorKind::NotFound {
                    Error::file(path, "writing a video needs FFmpeg's `ffmpeg` program, which is not installed (Debian/Ubuntu: apt-get install ffmpeg; or set MSENV_FFMPEG to its path)".to_string())
                } else {
                    Error::file(path, format!("cannot run `{program}`: {e}"))
                }
            })?;
        let stdin = child.stdin.take();
        let mut err = child.stderr.take().expect("piped");
        let stderr = std::thread::spawn(move || {
            let mut s = String::new();
            let _ = err.read_to_string(&mut s);
            s
        });
        Ok(Encoder { path: path.to_path_buf(), tmp, child, stdin, stderr: Some(stderr), width, height, buf: vec![0; width * height * 6], frames: 0, clipped: 0 })
    }

    /// Appends a frame (linear RGB, the video's size).
    pub fn push(&mut self, im: &Image) -> Result<()> {
        if (im.width, im.height) != (self.width, self.height) {
            return Err(Error::file(&self.path, format!("frame {} is {}×{}, the video {}×{}", self.frames, im.width, im.height, self.width, self.height)));
        }
        let peak = pq_peak() as f32;
        for (px, out) in im.data.iter().zip(self.buf.chunks_exact_mut(6)) {
            for (c, v) in px.iter().enumerate() {
                if *v > peak {
                    self.clipped += 1;
                }
                let code = (pq_signal(*v as f64) * 65535.0).round() as u16;
                out[2 * c..2 * c + 2].copy_from_slice(&code.to_le_bytes());
            }
        }
        let stdin = self.stdin.as_mut().expect("open until finish");
        if let Err(e) = stdin.write_all(&self.buf) {
            let why = self.fail();
            return Err(Error::file(&self.path, format!("ffmpeg stopped taking frames at frame {}: {e}{why}", self.frames)));
        }
        self.frames += 1;
        Ok(())
    }

    /// Waits for FFmpeg to finish the file and renames it into place (on
    /// any failure the temporary file is removed).
    pub fn finish(mut self) -> Result<()> {
        drop(self.stdin.take());
        let waited = self.child.wait();
        let log = self.stderr.take().and_then(|h| h.join().ok()).unwrap_or_default();
        let done = match waited {
            Err(e) => Err(Error::file(&self.path, format!("ffmpeg: {e}"))),
            Ok(status) if !status.success() => Err(Error::file(&self.path, format!("ffmpeg failed ({status}): {}", log.trim()))),
            Ok(_) => std::fs::rename(&self.tmp, &self.path).map_err(|e| Error::file(&self.path, format!("cannot rename into place: {e}"))),
        };
        if done.is_err() {
            let _ = std::fs::remove_file(&self.tmp);
        }
        done
    }

    /// Stops FFmpeg and removes the partial file; FFmpeg's message, if any.
    fn fail(&mut self) -> String {
        drop(self.stdin.take());
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_file(&self.tmp);
        let log = self.stderr.take().and_then(|h| h.join().ok()).unwrap_or_default();
        if log.trim().is_empty() { String::new() } else { format!(" ({})", log.trim()) }
    }
}

impl Drop for Encoder {
    fn drop(&mut self) {
        if self.stdin.is_some() {
            // Not finished (an error, a panic): leave no half video behind.
            self.fail();
        }
    }
}
