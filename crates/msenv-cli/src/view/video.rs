//! Live playback of a 360° video in the viewer: FFmpeg decodes on its own
//! thread at the video's own pace (each frame waits for its presentation
//! time), and the window takes the newest decoded frame whenever the bake
//! worker is free. A frame the window had no time for is dropped, never
//! queued, so the view never stalls behind the decoder and the map is at
//! most one bake behind the picture. The video loops.

use anyhow::Result;
use msenv_core::image::Image;
use msenv_io::video::{self, DecodeOptions, Decoder, Probe};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// What the decoding thread shares with the window.
#[derive(Default)]
struct Shared {
    /// The newest decoded frame the window has not taken: (index, image).
    latest: Mutex<Option<(usize, Arc<Image>)>>,
    decoded: AtomicU64,
    /// Frames replaced by a newer one before the window took them.
    dropped: AtomicU64,
    stop: AtomicBool,
    /// Paused: the decoder waits, and its clock stops with it.
    paused: AtomicBool,
    error: Mutex<Option<String>>,
}

pub(super) struct Player {
    pub(super) probe: Probe,
    shared: Arc<Shared>,
    started: Instant,
    /// Time spent paused (left out of the rates), and since when, if paused.
    paused_for: Duration,
    paused_at: Option<Instant>,
    /// Frames the window took (and baked).
    pub(super) taken: u64,
    /// The index of the frame on screen.
    pub(super) current: Option<usize>,
}

impl Player {
    /// Probes the video (its size bounded by `max_pixels`) and starts decoding.
    pub(super) fn open(path: &Path, max_pixels: u64) -> Result<Player> {
        let probe = video::probe(path, max_pixels)?;
        let shared = Arc::new(Shared::default());
        let (p, s) = (probe.clone(), shared.clone());
        let opts = DecodeOptions { max_pixels, ..Default::default() };
        std::thread::Builder::new().name("msenv video".into()).spawn(move || {
            if let Err(e) = decode_loop(&p, &opts, &s) {
                *s.error.lock().unwrap() = Some(format!("{e:#}"));
            }
        })?;
        Ok(Player { probe, shared, started: Instant::now(), paused_for: Duration::ZERO, paused_at: None, taken: 0, current: None })
    }

    /// The newest decoded frame not yet taken.
    pub(super) fn take(&mut self) -> Option<(usize, Arc<Image>)> {
        let f = self.shared.latest.lock().unwrap().take();
        if let Some((i, _)) = &f {
            self.taken += 1;
            self.current = Some(*i);
        }
        f
    }

    /// Pauses or resumes decoding (Space): a paused video neither decodes
    /// nor drops frames, and resumes where it stopped.
    pub(super) fn set_paused(&mut self, paused: bool) {
        match (paused, self.paused_at) {
            (true, None) => self.paused_at = Some(Instant::now()),
            (false, Some(t)) => {
                self.paused_for += t.elapsed();
                self.paused_at = None;
            }
            _ => return,
        }
        self.shared.paused.store(paused, Ordering::SeqCst);
    }

    /// A decoding failure (the thread has stopped), once.
    pub(super) fn error(&self) -> Option<String> {
        self.shared.error.lock().unwrap().take()
    }

    pub(super) fn frames(&self) -> usize {
        self.probe.timestamps.len()
    }

    /// "decoded N (F fps), baked M (G fps), dropped K" since playback began.
    pub(super) fn stats(&self) -> String {
        let paused = self.paused_for + self.paused_at.map_or(Duration::ZERO, |t| t.elapsed());
        let t = self.started.elapsed().saturating_sub(paused).as_secs_f64().max(1e-9);
        let (d, k) = (self.shared.decoded.load(Ordering::Relaxed), self.shared.dropped.load(Ordering::Relaxed));
        format!("decoded {d} ({:.1} fps), baked {} ({:.1} fps), dropped {k}", d as f64 / t, self.taken, self.taken as f64 / t)
    }
}

impl Drop for Player {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
    }
}

/// Decodes the video in order, each frame released at its timestamp, and
/// starts again at the end, until stopped.
fn decode_loop(probe: &Probe, opts: &DecodeOptions, s: &Shared) -> Result<()> {
    let t0 = probe.timestamps.first().copied().unwrap_or(0.0);
    loop {
        let mut dec = Decoder::open(probe, opts)?;
        // The playback clock: wall time since the loop began, less the time paused.
        let mut start = Instant::now();
        let mut any = false;
        while let Some(im) = dec.next_frame()? {
            let i = dec.decoded - 1;
            let due = Duration::from_secs_f64(probe.timestamps.get(i).map_or(0.0, |t| (t - t0).max(0.0)));
            // Wait for the frame's time in short steps, so a closed window
            // stops the thread soon and a pause holds the clock.
            loop {
                if s.stop.load(Ordering::SeqCst) {
                    return Ok(());
                }
                if s.paused.load(Ordering::SeqCst) {
                    let t = Instant::now();
                    std::thread::sleep(Duration::from_millis(20));
                    start += t.elapsed();
                    continue;
                }
                let left = due.saturating_sub(start.elapsed());
                if left.is_zero() {
                    break;
                }
                std::thread::sleep(left.min(Duration::from_millis(20)));
            }
            if s.stop.load(Ordering::SeqCst) {
                return Ok(());
            }
            if s.latest.lock().unwrap().replace((i, Arc::new(im))).is_some() {
                s.dropped.fetch_add(1, Ordering::Relaxed);
            }
            s.decoded.fetch_add(1, Ordering::Relaxed);
            any = true;
        }
        if !any {
            anyhow::bail!("{}: no frame decoded", probe.path.display());
        }
    }
}
