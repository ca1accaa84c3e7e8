//! `msenv view`: the real-time viewer. winit window, the wgpu renderer of
//! `msenv-gpu` drawing offscreen, its display stage (exposure + sRGB), and an
//! egui panel. Bakes (a new panorama, layout, quality, or the next frame of
//! a sequence) run on a worker thread and swap the map in when done, so the
//! window never waits for one.
//!
//! Modules: `inputs` (what the command line names), `video` (live video
//! playback: decoding on its own thread), `worker` (bakes off the
//! window's thread), `orbit` (the camera), `viewer` (the state, frames,
//! polling), `panel` (the egui panel and keys).

pub(crate) mod inputs;
mod orbit;
mod panel;
mod video;
mod viewer;
mod worker;

use inputs::{Inputs, classify};
use viewer::Viewer;
use crate::common::QualityArg;
use anyhow::{Result, anyhow, bail};
use std::path::PathBuf;
use winit::application::ApplicationHandler;
use winit::event::WindowEvent;
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::window::WindowId;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BrdfArg {
    Phong,
    Ggx,
}

impl BrdfArg {
    pub fn brdf(self) -> msenv_core::render::material::Brdf {
        match self {
            BrdfArg::Phong => msenv_core::render::material::Brdf::Phong,
            BrdfArg::Ggx => msenv_core::render::material::Brdf::Ggx,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ViewLayout {
    Volume,
    Cube,
}

#[derive(clap::Args, Debug)]
pub struct Args {
    /// What to show, in any mix: a scene (.toml), a panorama (.hdr, .exr, …)
    /// or a sequence of them (a pattern `frames/%04d.hdr`, a glob, a
    /// directory) or a 360° video (.mp4, .mov, .mkv, .webm, …: played live
    /// at its own rate, decoded by FFmpeg on its own thread, frames the bake
    /// cannot keep up with dropped), a model (.obj, .gltf, .glb). Omitted:
    /// the demo's bunny under the embedded sunset.
    pub inputs: Vec<PathBuf>,
    /// The multi-scale map's layout (switch with L).
    #[arg(long, value_enum, default_value = "cube")]
    pub layout: ViewLayout,
    /// Bake quality: draft (cube 128² / volume 64³, draft filter), default
    /// (the `bake` defaults: cube 256² / volume 128³) or high (switch with Q).
    #[arg(long, value_enum, default_value = "draft")]
    pub quality: QualityArg,
    /// Size of the 3-D view in pixels (default: the window's free area; with
    /// --screenshot, the scene camera's size).
    #[arg(long)]
    pub width: Option<usize>,
    /// Height of the 3-D view (with --width).
    #[arg(long)]
    pub height: Option<usize>,
    /// Display exposure (default: the scene's, else automatic).
    #[arg(long)]
    pub exposure: Option<f64>,
    /// MSAA samples (1 or 4).
    #[arg(long, default_value_t = 4)]
    pub samples: u32,
    /// The Phong model the specular term is shaded towards, as `render
    /// --model` (switch with M).
    #[arg(long, value_enum, default_value = "prefiltered")]
    pub model: crate::render::ModelArg,
    /// Shade as Phong or as glTF metallic-roughness by the GGX split sum
    /// (default: the scene's `brdf`; switch with G). A Phong scene's kd, ks
    /// and shininess are then read as c_diff, F0 and roughness.
    #[arg(long, value_enum)]
    pub brdf: Option<BrdfArg>,
    /// Render --frames frames, save the 3-D view of the last as PNG here, exit.
    #[arg(long)]
    pub screenshot: Option<PathBuf>,
    /// Frames to draw before the screenshot.
    #[arg(long, default_value_t = 3)]
    pub frames: usize,
    /// Sequence playback rate, frames per second.
    #[arg(long, default_value_t = 24.0)]
    pub fps: f64,
    /// Precomputed maps of the sequence (a `bake-seq` output directory):
    /// played from there instead of baking each frame live.
    #[arg(long)]
    pub maps: Option<PathBuf>,
}


pub fn run(a: Args) -> Result<()> {
    if a.samples != 1 && a.samples != 4 {
        bail!("--samples {}: 1 or 4", a.samples);
    }
    if !(a.fps > 0.0 && a.fps <= 1000.0) {
        bail!("--fps {}: must be in (0, 1000]", a.fps);
    }
    let inputs = classify(&a.inputs)?;
    let temp = inputs.temp.clone();
    let result = run_with(a, inputs);
    if let Some(dir) = temp {
        let _ = std::fs::remove_dir_all(dir);
    }
    result
}

fn run_with(a: Args, inputs: Inputs) -> Result<()> {
    let fixed_size = match (a.width, a.height) {
        (Some(w), Some(h)) => Some((w, h)),
        (None, None) => None,
        _ => bail!("--width and --height go together"),
    };
    let event_loop = EventLoop::new().map_err(|e| anyhow!("cannot open a window (no display? under CI use Xvfb): {e}"))?;
    let mut app = App { args: a, inputs: Some(inputs), fixed_size, viewer: None, error: None };
    event_loop.run_app(&mut app).map_err(|e| anyhow!("window event loop: {e}"))?;
    match app.error {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

struct App {
    args: Args,
    inputs: Option<Inputs>,
    fixed_size: Option<(usize, usize)>,
    viewer: Option<Viewer>,
    error: Option<anyhow::Error>,
}

impl ApplicationHandler for App {
    fn resumed(&mut self, el: &ActiveEventLoop) {
        if self.viewer.is_some() {
            return;
        }
        let Some(inputs) = self.inputs.take() else { return };
        match Viewer::new(el, &self.args, inputs, self.fixed_size) {
            Ok(v) => self.viewer = Some(v),
            Err(e) => {
                self.error = Some(e);
                el.exit();
            }
        }
    }

    fn window_event(&mut self, el: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(v) = self.viewer.as_mut() else { return };
        // egui sees every event; drags and scrolls on the 3-D view come back
        // through its image widget's response (see `ui`).
        let _ = v.egui_state.on_window_event(&v.window, &event);
        match event {
            WindowEvent::CloseRequested => el.exit(),
            WindowEvent::Resized(size) => {
                v.config.width = size.width.max(1);
                v.config.height = size.height.max(1);
                v.surface.configure(&v.gpu.device, &v.config);
            }
            WindowEvent::DroppedFile(path) => v.open(&path),
            WindowEvent::RedrawRequested => match v.frame(&self.args) {
                Ok(true) => el.exit(),
                Ok(false) => {}
                Err(e) => {
                    self.error = Some(e);
                    el.exit();
                }
            },
            _ => {}
        }
    }

    fn about_to_wait(&mut self, _el: &ActiveEventLoop) {
        if let Some(v) = &self.viewer {
            v.window.request_redraw();
        }
    }
}

