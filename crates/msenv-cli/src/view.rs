//! `msenv view`: the real-time viewer. winit window, the wgpu renderer of
//! `msenv-gpu` drawing offscreen, its display stage (exposure + sRGB), and an
//! egui panel. Bakes (a new panorama, layout, quality, or the next frame of
//! a sequence) run on a worker thread and swap the map in when done, so the
//! window never waits for one.

use crate::common::{LayoutArg, QualityArg};
use crate::scene_env::{self, SceneArgs};
use msenv::{Device as BakeDevice, Layouts, Map, NoBars, Plan, bake_latlong};
use anyhow::{Context as _, Result, anyhow, bail};
use egui_wgpu::wgpu;
use msenv_core::image::Image;
use msenv_core::render::material::{Colour, Material, ShininessSource};
use msenv_core::render::scene::{Object, Scene};
use msenv_gpu::display::Display;
use msenv_gpu::{AsMapRef, BackgroundRef, Gpu, Renderer};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender, channel};
use std::time::{Duration, Instant};
use winit::application::ApplicationHandler;
use winit::event::WindowEvent;
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::window::{Window, WindowId};

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ViewLayout {
    Volume,
    Cube,
}

#[derive(clap::Args, Debug)]
pub struct Args {
    /// What to show, in any mix: a scene (.toml), a panorama (.hdr, .exr, …)
    /// or a sequence of them (a pattern `frames/%04d.hdr`, a glob, a
    /// directory), a model (.obj, .gltf, .glb). Omitted: the demo's bunny
    /// under the embedded sunset.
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

/// The bake settings of a viewer quality (the library's, draft included).
fn plan_for(layout: ViewLayout, quality: QualityArg, device: BakeDevice) -> Result<Plan> {
    let l = match layout {
        ViewLayout::Volume => Layouts::Volume,
        ViewLayout::Cube => Layouts::Cube,
    };
    let plan = Plan::at_quality(l, quality.quality());
    Ok(if device == BakeDevice::Gpu { plan.on_gpu() } else { plan })
}

/// A finished bake from the worker.
struct BakeDone {
    serial: u64,
    result: Result<(Map, Option<Image>), String>,
    seconds: f64,
    frame: Option<usize>,
}

/// What the worker is asked to do.
enum Job {
    /// Bake this lat-long environment (and send it back as the new background).
    Env { serial: u64, env: Arc<Image>, plan: Plan, frame: Option<usize> },
    /// Load a panorama file, then bake it.
    File { serial: u64, path: PathBuf, plan: Plan, frame: Option<usize> },
    /// Read a precomputed map.
    Map { serial: u64, path: PathBuf, frame: Option<usize> },
}

/// Bakes on the GPU when `plan` says so (with the pipelines compiled once,
/// in `baker`), else on the CPU.
fn bake_env(baker: Option<&msenv_gpu::bake::GpuBaker>, ll: &Image, plan: &Plan) -> Result<Map> {
    bake_latlong(ll, plan, baker, "viewer", (ll.width, ll.height), &NoBars)?.into_map().ok_or_else(|| anyhow!("the bake made no map"))
}

fn gpu_baker(gpu: &'static Gpu, device: BakeDevice) -> Result<Option<msenv_gpu::bake::GpuBaker<'static>>> {
    match device {
        BakeDevice::Gpu => Ok(Some(msenv_gpu::bake::GpuBaker::new(gpu).map_err(|e| anyhow!("GPU bake: {e}"))?)),
        BakeDevice::Cpu => Ok(None),
    }
}

fn worker(baker: Option<msenv_gpu::bake::GpuBaker<'static>>, jobs: Receiver<Job>, done: Sender<BakeDone>) {
    let baker = baker.as_ref();
    while let Ok(mut job) = jobs.recv() {
        // Only the newest request matters: skip those superseded meanwhile.
        while let Ok(newer) = jobs.try_recv() {
            job = newer;
        }
        let t = Instant::now();
        let (serial, frame, result) = match job {
            Job::Env { serial, env, plan, frame } => (serial, frame, bake_env(baker, &env, &plan).map(|m| (m, None))),
            Job::File { serial, path, plan, frame } => {
                let r = msenv_io::load::load_environment(std::slice::from_ref(&path), &Default::default())
                    .map_err(anyhow::Error::from)
                    .and_then(|l| {
                        let ll = l.env.to_latlong().into_owned();
                        bake_env(baker, &ll, &plan).map(|m| (m, Some(ll)))
                    });
                (serial, frame, r)
            }
            Job::Map { serial, path, frame } => {
                (serial, frame, msenv::map::read_map(&path).map(|m| (m, None)).map_err(anyhow::Error::from))
            }
        };
        let msg = BakeDone { serial, result: result.map_err(|e| format!("{e:#}")), seconds: t.elapsed().as_secs_f64(), frame };
        if done.send(msg).is_err() {
            return;
        }
    }
}

/// Orbit camera state around the scene camera's target.
#[derive(Clone, Copy, Debug)]
struct Orbit {
    target: glam::Vec3,
    yaw: f32,
    pitch: f32,
    distance: f32,
}

impl Orbit {
    fn from_camera(c: &msenv_core::render::scene::Camera) -> Orbit {
        let o = c.position - c.target;
        let distance = o.length().max(1e-4);
        Orbit { target: c.target, yaw: o.x.atan2(o.z), pitch: (o.y / distance).clamp(-1.0, 1.0).asin(), distance }
    }
    fn position(&self) -> glam::Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        self.target + self.distance * glam::Vec3::new(cp * sy, sp, cp * cy)
    }
}

/// Everything the panel edits.
struct Controls {
    env_rotation: f64,
    exposure_stops: f64,
    base_exposure: f64,
    layout: ViewLayout,
    quality: QualityArg,
    use_texture: bool,
    shininess: f64,
    override_kd: bool,
    kd: [f32; 3],
    override_ks: bool,
    ks: [f32; 3],
    help: bool,
    playing: bool,
    open_path: String,
}

struct Sequence {
    frames: Vec<msenv_io::seq::Frame>,
    digits: usize,
    current: usize,
    last_advance: Instant,
    requested: Option<usize>,
}

struct Viewer {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    gpu: &'static Gpu,
    renderer: Renderer<'static>,
    display: Display<'static>,
    egui_ctx: egui::Context,
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
    view_tex: egui::TextureId,
    scene: Scene,
    original: Vec<Material>,
    map: Map,
    env: Option<Arc<Image>>,
    orbit: Orbit,
    initial_orbit: Orbit,
    moved: bool,
    c: Controls,
    applied: (ViewLayout, QualityArg),
    jobs: Sender<Job>,
    done: Receiver<BakeDone>,
    serial: u64,
    baking: Option<(u64, Instant)>,
    bake_seconds: f64,
    bake_note: String,
    status: String,
    seq: Option<Sequence>,
    maps_dir: Option<PathBuf>,
    frame_ms: f64,
    last_frame: Instant,
    frames_drawn: usize,
    fixed_size: Option<(usize, usize)>,
    device: BakeDevice,
    /// Frames drawn while a bake was running, and the longest frame interval among them (ms).
    during_bake: (usize, f64),
    /// When the first frame was drawn.
    first_frame: Option<Instant>,
}

/// The inputs, sorted out.
struct Inputs {
    scene: PathBuf,
    /// The embedded demo assets written for this run (removed at exit).
    temp: Option<PathBuf>,
    panorama: Option<PathBuf>,
    sequence: Option<msenv_io::seq::Sequence>,
    model: Option<PathBuf>,
}

fn classify(inputs: &[PathBuf]) -> Result<Inputs> {
    let mut out = Inputs { scene: PathBuf::new(), temp: None, panorama: None, sequence: None, model: None };
    let mut scene = None;
    for p in inputs {
        let ext = p.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
        match ext.as_str() {
            "toml" => {
                if scene.replace(p.clone()).is_some() {
                    bail!("{}: one scene at a time", p.display());
                }
            }
            "obj" | "gltf" | "glb" => out.model = Some(p.clone()),
            _ if msenv_io::seq::is_sequence(p) => out.sequence = Some(msenv_io::seq::resolve(p)?),
            _ => {
                if !p.exists() {
                    bail!("{}: no such file", p.display());
                }
                out.panorama = Some(p.clone());
            }
        }
    }
    out.scene = match scene {
        Some(s) => s,
        None => {
            let dir = std::env::temp_dir().join(format!("msenv-view-{}", std::process::id()));
            out.temp = Some(dir.clone());
            crate::demo::write_assets(&dir)?
        }
    };
    Ok(out)
}

/// Replaces the scene's objects with one model, framed by the camera.
fn put_model(scene: &mut Scene, path: &Path) -> Result<()> {
    let m = msenv_io::mesh::load_model(path)?;
    for w in &m.warnings {
        eprintln!("msenv: warning: {w}");
    }
    let (lo, hi) = m.mesh.bounds();
    let centre = 0.5 * (lo + hi);
    let radius = (0.5 * (hi - lo).length()).max(1e-6);
    let fov = match scene.camera.projection {
        msenv_core::render::scene::Projection::Perspective { fov_y_deg } => fov_y_deg,
        _ => 40.0,
    };
    let dir = (scene.camera.position - scene.camera.target).try_normalize().unwrap_or(glam::Vec3::Z);
    scene.camera.target = centre;
    scene.camera.position = centre + dir * (1.3 * radius / (0.5 * fov.to_radians()).sin());
    scene.objects = vec![Object { mesh: m.mesh, material: m.material.unwrap_or_default() }];
    Ok(())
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

impl Viewer {
    fn new(el: &ActiveEventLoop, a: &Args, inputs: Inputs, fixed_size: Option<(usize, usize)>) -> Result<Viewer> {
        // The scene, its environment and the first map (baked before the
        // window shows, so the first frame already has it).
        let sa = SceneArgs { scene: inputs.scene.clone(), width: None, height: None, exposure: a.exposure };
        let mut l = scene_env::load_scene(&sa)?;
        if let Some(m) = &inputs.model {
            put_model(&mut l.scene, m)?;
        }
        let first_frame = inputs.sequence.as_ref().map(|s| s.frames[0].path.clone());
        if let Some(p) = inputs.panorama.as_ref().or(first_frame.as_ref()) {
            let loaded = msenv_io::load::load_environment(std::slice::from_ref(p), &Default::default())?;
            if a.exposure.is_none() {
                l.exposure = msenv_core::metrics::auto_exposure(&loaded.env);
            }
            l.env = Some(loaded.env);
        }
        let fixed = if a.screenshot.is_some() { Some(fixed_size.unwrap_or((l.scene.camera.width, l.scene.camera.height))) } else { fixed_size };
        if let Some((w, h)) = fixed {
            if w == 0 || h == 0 || w > msenv_io::scene::MAX_SIDE || h > msenv_io::scene::MAX_SIDE {
                bail!("view size {w}×{h}: must be 1…{} on each side", msenv_io::scene::MAX_SIDE);
            }
            l.scene.camera.width = w;
            l.scene.camera.height = h;
        }

        let window_size = winit::dpi::PhysicalSize::new(1280u32, 800u32);
        let window = Arc::new(
            el.create_window(Window::default_attributes().with_title("msenv view").with_inner_size(window_size))
                .map_err(|e| anyhow!("cannot create the window: {e}"))?,
        );
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_with_display_handle_from_env(Box::new(window.clone())));
        let surface = instance.create_surface(window.clone()).map_err(|e| anyhow!("cannot create the window surface: {e}"))?;
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            compatible_surface: Some(&surface),
            ..Default::default()
        }))
        .map_err(|e| anyhow!("no GPU adapter can draw to this window: {e}"))?;
        let gpu: &'static Gpu = Box::leak(Box::new(Gpu::from_adapter(&adapter).map_err(|e| anyhow!(e))?));
        let caps = surface.get_capabilities(&adapter);
        let format = caps.formats.iter().copied().find(|f| !f.is_srgb()).unwrap_or(caps.formats[0]);
        let size = window.inner_size();
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format,
            width: size.width.max(1),
            height: size.height.max(1),
            present_mode: wgpu::PresentMode::AutoVsync,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps.alpha_modes[0],
            view_formats: vec![],
            color_space: wgpu::SurfaceColorSpace::Auto,
        };
        surface.configure(&gpu.device, &config);
        eprintln!("msenv: viewer on {}", gpu.describe());

        // Bakes go to the GPU where it is real hardware that can run them
        // (lavapipe is slower than the CPU bake; GL 3.3 has no compute).
        if let Some(why) = gpu.cannot_bake().filter(|_| !gpu.is_software()) {
            eprintln!("msenv: {why}; bakes run on the CPU");
        }
        let device = if gpu.is_software() || gpu.cannot_bake().is_some() { BakeDevice::Cpu } else { BakeDevice::Gpu };
        let plan = plan_for(a.layout, a.quality, device)?;
        let t = Instant::now();
        let first_baker = gpu_baker(gpu, device)?;
        let (map, ll) = match &l.env {
            Some(env) => {
                let ll = env.to_latlong().into_owned();
                (bake_env(first_baker.as_ref(), &ll, &plan)?, Some(ll))
            }
            None => (scene_env::map_for(&l, LayoutArg::Both, crate::common::EvalArg::Auto)?.0, None),
        };
        let bake_seconds = t.elapsed().as_secs_f64();
        let bg = match &ll {
            Some(im) => BackgroundRef::LatLong(im),
            None => BackgroundRef::Map(map.s_max()),
        };
        let renderer = Renderer::new(gpu, &l.scene, map.gpu(), bg, a.samples, msenv_core::render::shade::FastModel::Prefiltered)
            .map_err(|e| anyhow!("GPU renderer: {e}"))?;
        let display = Display::new(gpu, l.scene.camera.width as u32, l.scene.camera.height as u32);

        let egui_ctx = egui::Context::default();
        let egui_state = egui_winit::State::new(egui_ctx.clone(), egui::ViewportId::ROOT, &window, Some(window.scale_factor() as f32), None, Some(gpu.limits.max_texture_dimension_2d as usize));
        let mut egui_renderer = egui_wgpu::Renderer::new(&gpu.device, format, egui_wgpu::RendererOptions::default());
        let view_tex = egui_renderer.register_native_texture(&gpu.device, display.view(), wgpu::FilterMode::Linear);

        let (job_tx, job_rx) = channel();
        let (done_tx, done_rx) = channel();
        std::thread::Builder::new().name("msenv bake".into()).spawn(move || worker(first_baker, job_rx, done_tx)).context("cannot start the bake thread")?;

        let seq = inputs.sequence.map(|s| Sequence { frames: s.frames, digits: s.digits, current: 0, last_advance: Instant::now(), requested: None });
        let orbit = Orbit::from_camera(&l.scene.camera);
        let original = l.scene.objects.iter().map(|o| o.material.clone()).collect();
        let env_rotation = l.scene.env_rotation_deg;
        let shininess = match l.scene.objects.first().map(|o| &o.material.shininess) {
            Some(ShininessSource::Const(s)) => *s,
            _ => 200.0,
        };
        let has_texture = l.scene.objects.iter().any(|o| !matches!(o.material.shininess, ShininessSource::Const(_)));
        let first_kd = l.scene.objects.first().map_or([0.05; 3], |o| match o.material.kd {
            Colour::Const(c) => c,
            _ => [0.05; 3],
        });
        let first_ks = l.scene.objects.first().map_or([0.9; 3], |o| match o.material.ks {
            Colour::Const(c) => c,
            _ => [0.9; 3],
        });
        let playing = seq.is_some();
        Ok(Viewer {
            window,
            surface,
            config,
            gpu,
            renderer,
            display,
            egui_ctx,
            egui_state,
            egui_renderer,
            view_tex,
            original,
            map,
            env: ll.map(Arc::new),
            orbit,
            initial_orbit: orbit,
            moved: false,
            c: Controls {
                env_rotation,
                exposure_stops: 0.0,
                base_exposure: l.exposure,
                layout: a.layout,
                quality: a.quality,
                use_texture: has_texture,
                shininess,
                override_kd: false,
                kd: first_kd,
                override_ks: false,
                ks: first_ks,
                help: false,
                playing,
                open_path: String::new(),
            },
            applied: (a.layout, a.quality),
            scene: l.scene,
            jobs: job_tx,
            done: done_rx,
            serial: 0,
            baking: None,
            bake_seconds,
            bake_note: format!("first bake {:.0} ms ({})", bake_seconds * 1e3, if device == BakeDevice::Gpu { "GPU" } else { "CPU" }),
            status: String::new(),
            seq,
            maps_dir: a.maps.clone(),
            frame_ms: 0.0,
            last_frame: Instant::now(),
            frames_drawn: 0,
            fixed_size: fixed,
            device,
            during_bake: (0, 0.0),
            first_frame: None,
        })
    }

    fn plan(&self) -> Result<Plan> {
        plan_for(self.c.layout, self.c.quality, self.device)
    }

    fn submit(&mut self, make: impl FnOnce(u64) -> Job) {
        self.serial += 1;
        let job = make(self.serial);
        if self.jobs.send(job).is_ok() {
            self.baking = Some((self.serial, Instant::now()));
        }
    }

    /// Re-bakes the current environment with the current layout and quality.
    fn rebake(&mut self) {
        let Ok(plan) = self.plan() else { return };
        if let Some(env) = self.env.clone() {
            self.submit(|serial| Job::Env { serial, env, plan, frame: None });
        }
    }

    /// Opens a dropped or typed file: a panorama, a sequence, a model or a scene.
    fn open(&mut self, path: &Path) {
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
        let r: Result<()> = (|| {
            match ext.as_str() {
                "obj" | "gltf" | "glb" => {
                    let mut scene = self.scene.clone();
                    put_model(&mut scene, path)?;
                    self.install_scene(scene)?;
                }
                "toml" => {
                    let sa = SceneArgs { scene: path.to_path_buf(), width: None, height: None, exposure: None };
                    let l = scene_env::load_scene(&sa)?;
                    self.c.base_exposure = l.exposure;
                    self.c.env_rotation = l.scene.env_rotation_deg;
                    self.install_scene(l.scene)?;
                    if l.env.is_some() {
                        let plan = self.plan()?;
                        let p = l.env_path.clone();
                        self.submit(|serial| Job::File { serial, path: p, plan, frame: None });
                    }
                }
                _ if msenv_io::seq::is_sequence(path) => {
                    let s = msenv_io::seq::resolve(path)?;
                    self.seq = Some(Sequence { frames: s.frames, digits: s.digits, current: 0, last_advance: Instant::now(), requested: None });
                    self.c.playing = true;
                }
                _ => {
                    let plan = self.plan()?;
                    let p = path.to_path_buf();
                    self.seq = None;
                    self.submit(|serial| Job::File { serial, path: p, plan, frame: None });
                }
            }
            Ok(())
        })();
        self.status = match r {
            Ok(()) => format!("opened {}", path.display()),
            Err(e) => format!("error: {e:#}"),
        };
    }

    /// A new scene (objects and camera): a new renderer with the current map.
    fn install_scene(&mut self, mut scene: Scene) -> Result<()> {
        if let Some((w, h)) = self.fixed_size {
            scene.camera.width = w;
            scene.camera.height = h;
        } else {
            scene.camera.width = self.scene.camera.width;
            scene.camera.height = self.scene.camera.height;
        }
        let bg = match &self.env {
            Some(im) => BackgroundRef::LatLong(im),
            None => BackgroundRef::Map(self.map.s_max()),
        };
        self.renderer = Renderer::new(self.gpu, &scene, self.map.gpu(), bg, self.renderer.samples(), msenv_core::render::shade::FastModel::Prefiltered)
            .map_err(|e| anyhow!("GPU renderer: {e}"))?;
        self.original = scene.objects.iter().map(|o| o.material.clone()).collect();
        self.c.use_texture = scene.objects.iter().any(|o| !matches!(o.material.shininess, ShininessSource::Const(_)));
        self.orbit = Orbit::from_camera(&scene.camera);
        self.initial_orbit = self.orbit;
        self.moved = false;
        self.scene = scene;
        Ok(())
    }

    /// The materials as the panel sets them.
    fn materials(&self) -> Vec<Material> {
        self.original
            .iter()
            .map(|m| {
                let mut m = m.clone();
                if !self.c.use_texture || matches!(m.shininess, ShininessSource::Const(_)) {
                    m.shininess = ShininessSource::Const(self.c.shininess);
                }
                if self.c.override_kd {
                    m.kd = Colour::Const(self.c.kd);
                }
                if self.c.override_ks {
                    m.ks = Colour::Const(self.c.ks);
                }
                m
            })
            .collect()
    }

    fn exposure(&self) -> f64 {
        self.c.base_exposure * 2f64.powf(self.c.exposure_stops)
    }

    /// Takes finished bakes; advances a playing sequence.
    fn poll(&mut self, fps: f64) {
        while let Ok(d) = self.done.try_recv() {
            if self.baking.is_some_and(|(s, _)| s == d.serial) {
                self.baking = None;
            }
            match d.result {
                Ok((map, ll)) => {
                    let bg = ll.map(Arc::new);
                    if let Some(im) = &bg {
                        self.env = Some(im.clone());
                    }
                    if let Err(e) = self.renderer.set_map(map.gpu(), bg.as_deref().map(BackgroundRef::LatLong)) {
                        // The device cannot show this layout (a GL adapter without seamless cube maps):
                        // keep the map on screen and say why, once per bake.
                        self.bake_note = format!("cannot show this map: {e}");
                        eprintln!("msenv: {e}");
                        continue;
                    }
                    self.map = map;
                    self.bake_seconds = d.seconds;
                    let what = if d.frame.is_some() && self.maps_dir.is_some() { "map read" } else { "bake" };
                    self.bake_note = format!(
                        "{what} {:.0} ms ({}){}",
                        d.seconds * 1e3,
                        if self.device == BakeDevice::Gpu { "GPU" } else { "CPU" },
                        d.frame.map(|f| format!(", frame {f}")).unwrap_or_default()
                    );
                    if let (Some(s), Some(f)) = (self.seq.as_mut(), d.frame) {
                        s.current = f;
                        if s.requested == Some(f) {
                            s.requested = None;
                        }
                    }
                }
                Err(e) => {
                    self.status = format!("error: {e}");
                    if let Some(s) = self.seq.as_mut() {
                        s.requested = None;
                    }
                }
            }
        }
        // Sequence playback: ask for the next frame once the last is in and
        // its time is up (a live bake slower than the rate lowers the rate).
        if self.c.playing {
            let next = self.seq.as_ref().and_then(|s| {
                (s.requested.is_none() && s.last_advance.elapsed().as_secs_f64() >= 1.0 / fps).then(|| (s.current + 1) % s.frames.len())
            });
            if let Some(n) = next {
                self.request_frame(n);
            }
        }
    }

    fn request_frame(&mut self, n: usize) {
        let Some(s) = self.seq.as_mut() else { return };
        let frame = s.frames[n].clone();
        s.requested = Some(n);
        s.last_advance = Instant::now();
        let digits = s.digits;
        let maps = self.maps_dir.clone();
        let layout = match self.c.layout {
            ViewLayout::Volume => "volume",
            ViewLayout::Cube => "cube",
        };
        let Ok(plan) = self.plan() else { return };
        match maps {
            Some(dir) => {
                let path = dir.join(format!("{:0digits$}.{layout}.ktx2", frame.number));
                self.submit(|serial| Job::Map { serial, path, frame: Some(n) });
            }
            None => self.submit(|serial| Job::File { serial, path: frame.path, plan, frame: Some(n) }),
        }
    }

    /// The panel, the 3-D view's interaction; returns the view's size in pixels.
    fn ui(&mut self, ctx: &egui::Context) -> (usize, usize) {
        let mut view_px = (self.scene.camera.width, self.scene.camera.height);
        let keys = ctx.input(|i| {
            let k = |key| i.key_pressed(key);
            [
                k(egui::Key::Questionmark) || k(egui::Key::F1),
                k(egui::Key::R),
                k(egui::Key::L),
                k(egui::Key::Q),
                k(egui::Key::T),
                k(egui::Key::Plus) || k(egui::Key::Equals),
                k(egui::Key::Minus),
                k(egui::Key::OpenBracket),
                k(egui::Key::CloseBracket),
                k(egui::Key::Space),
                k(egui::Key::ArrowRight),
                k(egui::Key::ArrowLeft),
            ]
        });
        let typing = ctx.egui_wants_keyboard_input();
        if !typing {
            let [help, reset, layout, quality, texture, brighter, darker, rot_l, rot_r, play, next, prev] = keys;
            if help {
                self.c.help = !self.c.help;
            }
            if reset {
                self.orbit = self.initial_orbit;
                self.moved = false;
            }
            if layout {
                self.c.layout = if self.c.layout == ViewLayout::Volume { ViewLayout::Cube } else { ViewLayout::Volume };
            }
            if quality {
                self.c.quality = match self.c.quality {
                    QualityArg::Draft => QualityArg::Default,
                    QualityArg::Default => QualityArg::High,
                    QualityArg::High => QualityArg::Draft,
                };
            }
            if texture {
                self.c.use_texture = !self.c.use_texture;
            }
            if brighter {
                self.c.exposure_stops += 0.5;
            }
            if darker {
                self.c.exposure_stops -= 0.5;
            }
            if rot_l {
                self.c.env_rotation -= 15.0;
            }
            if rot_r {
                self.c.env_rotation += 15.0;
            }
            if play && self.seq.is_some() {
                self.c.playing = !self.c.playing;
            }
            if (next || prev) && self.seq.is_some() {
                let n = self.seq.as_ref().map_or(0, |s| {
                    let len = s.frames.len();
                    if next { (s.current + 1) % len } else { (s.current + len - 1) % len }
                });
                self.c.playing = false;
                self.request_frame(n);
            }
        }
        let gpu_name = self.gpu.info.name.clone();
        let map_desc = match &self.map {
            Map::Volume(v) => format!("volume {}³", v.size),
            Map::Cube(c) => format!("cube {}² × {}", c.size, c.levels.len()),
        };
        let baking = self.baking.map(|(_, t)| t.elapsed().as_secs_f64());
        let mut open_now = None;
        ctx.root_ui(|ui| {
            egui::Panel::top("status").show(ui, |ui| {
                ui.horizontal(|ui| {
                    ui.label(format!("frame {:.1} ms ({:.0} fps)", self.frame_ms, if self.frame_ms > 0.0 { 1e3 / self.frame_ms } else { 0.0 }));
                    ui.separator();
                    match baking {
                        Some(t) => {
                            ui.spinner();
                            ui.label(format!("baking… {:.1} s (the view keeps the previous map)", t));
                        }
                        None => {
                            ui.label(&self.bake_note);
                        }
                    }
                    ui.separator();
                    ui.label(format!("{map_desc} · {}×{} ×{} · {gpu_name}", self.scene.camera.width, self.scene.camera.height, self.renderer.samples()));
                    if let Some(s) = &self.seq {
                        ui.separator();
                        ui.label(format!("sequence frame {}/{}{}", s.current + 1, s.frames.len(), if self.c.playing { " ▶" } else { " ⏸" }));
                    }
                    ui.separator();
                    ui.label("? for keys");
                });
                if !self.status.is_empty() {
                    ui.label(&self.status);
                }
            });
            egui::Panel::left("controls").resizable(false).default_size(250.0).show(ui, |ui| {
                ui.heading("Environment");
                ui.add(egui::Slider::new(&mut self.c.env_rotation, -360.0..=360.0).text("rotation °"));
                ui.add(egui::Slider::new(&mut self.c.exposure_stops, -8.0..=8.0).step_by(0.1).text("exposure (stops)"));
                if let Some(s) = &mut self.seq {
                    let mut playing = self.c.playing;
                    ui.checkbox(&mut playing, format!("play ({} frames)", s.frames.len()));
                    self.c.playing = playing;
                }
                ui.separator();
                ui.heading("Map");
                ui.horizontal(|ui| {
                    ui.selectable_value(&mut self.c.layout, ViewLayout::Volume, "volume");
                    ui.selectable_value(&mut self.c.layout, ViewLayout::Cube, "cube");
                });
                ui.horizontal(|ui| {
                    ui.selectable_value(&mut self.c.quality, QualityArg::Draft, "draft");
                    ui.selectable_value(&mut self.c.quality, QualityArg::Default, "default");
                    ui.selectable_value(&mut self.c.quality, QualityArg::High, "high");
                });
                ui.separator();
                ui.heading("Material");
                let has_texture = self.original.iter().any(|m| !matches!(m.shininess, ShininessSource::Const(_)));
                ui.add_enabled(has_texture, egui::Checkbox::new(&mut self.c.use_texture, "shininess texture"));
                ui.add_enabled(
                    !(self.c.use_texture && has_texture),
                    egui::Slider::new(&mut self.c.shininess, 1.0..=4096.0).logarithmic(true).text("shininess s"),
                );
                ui.horizontal(|ui| {
                    ui.checkbox(&mut self.c.override_kd, "kd");
                    ui.color_edit_button_rgb(&mut self.c.kd);
                });
                ui.horizontal(|ui| {
                    ui.checkbox(&mut self.c.override_ks, "ks");
                    ui.color_edit_button_rgb(&mut self.c.ks);
                });
                ui.separator();
                ui.heading("Open");
                ui.label("a panorama, sequence, model or scene (or drop a file on the window)");
                ui.text_edit_singleline(&mut self.c.open_path);
                if ui.button("Open").clicked() && !self.c.open_path.trim().is_empty() {
                    open_now = Some(PathBuf::from(self.c.open_path.trim()));
                }
                ui.separator();
                if ui.button("Reset view (R)").clicked() {
                    self.orbit = self.initial_orbit;
                    self.moved = false;
                }
            });
            egui::CentralPanel::no_frame().show(ui, |ui| {
                let avail = ui.available_size();
                let ppp = ui.ctx().pixels_per_point();
                if self.fixed_size.is_none() {
                    view_px = (((avail.x * ppp) as usize).max(1), ((avail.y * ppp) as usize).max(1));
                }
                // The view at its own size, shrunk to fit when it is fixed and larger.
                let natural = egui::vec2(view_px.0 as f32 / ppp, view_px.1 as f32 / ppp);
                let fit = (avail.x / natural.x).min(avail.y / natural.y).clamp(0.01, 1.0);
                let size = natural * fit;
                let resp = ui
                    .centered_and_justified(|ui| ui.add(egui::Image::from_texture(egui::load::SizedTexture::new(self.view_tex, size)).sense(egui::Sense::click_and_drag())))
                    .inner;
                let d = resp.drag_delta();
                if resp.dragged_by(egui::PointerButton::Primary) && d != egui::Vec2::ZERO {
                    self.orbit.yaw -= 0.008 * d.x;
                    self.orbit.pitch = (self.orbit.pitch + 0.008 * d.y).clamp(-1.55, 1.55);
                    self.moved = true;
                }
                if (resp.dragged_by(egui::PointerButton::Secondary) || resp.dragged_by(egui::PointerButton::Middle)) && d != egui::Vec2::ZERO {
                    let cam = &self.scene.camera;
                    let (r, u, _) = cam.basis();
                    let k = self.orbit.distance * 0.002;
                    self.orbit.target += (-d.x * k) * r + (d.y * k) * u;
                    self.moved = true;
                }
                if resp.hovered() {
                    let scroll = ui.input(|i| i.smooth_scroll_delta.y);
                    if scroll != 0.0 {
                        self.orbit.distance = (self.orbit.distance * (-0.002 * scroll).exp()).clamp(1e-3, 1e4);
                        self.moved = true;
                    }
                }
            });
        });
        let mut help = self.c.help;
        egui::Window::new("Keys").open(&mut help).collapsible(false).show(ctx, |ui| {
            egui::Grid::new("keys").striped(true).show(ui, |ui| {
                for (k, what) in [
                    ("drag", "orbit"),
                    ("right / middle drag", "pan"),
                    ("scroll", "zoom"),
                    ("R", "reset the view"),
                    ("L", "switch layout (volume / cube): re-bakes"),
                    ("Q", "cycle bake quality: re-bakes"),
                    ("T", "shininess texture on / off"),
                    ("+ / −", "exposure ± ½ stop"),
                    ("[ / ]", "rotate the environment ∓ 15°"),
                    ("Space", "play / pause a sequence"),
                    ("← / →", "previous / next frame"),
                    ("? or F1", "this list"),
                    ("drop a file", "open a panorama, model, scene or sequence"),
                ] {
                    ui.label(k);
                    ui.label(what);
                    ui.end_row();
                }
            });
        });
        self.c.help = help;
        if let Some(p) = open_now {
            self.open(&p);
        }
        view_px
    }

    /// One frame; true when the viewer is done (a screenshot saved).
    fn frame(&mut self, a: &Args) -> Result<bool> {
        let now = Instant::now();
        if self.baking.is_some() && self.frames_drawn > 0 {
            let dt = (now - self.last_frame).as_secs_f64() * 1e3;
            self.during_bake = (self.during_bake.0 + 1, self.during_bake.1.max(dt));
        }
        self.frame_ms = 0.9 * self.frame_ms + 0.1 * (now - self.last_frame).as_secs_f64() * 1e3;
        if self.frames_drawn == 0 {
            self.frame_ms = 0.0;
        }
        self.last_frame = now;
        self.first_frame.get_or_insert(now);
        self.poll(a.fps);
        let raw = self.egui_state.take_egui_input(&self.window);
        let mut view_px = (self.scene.camera.width, self.scene.camera.height);
        let ctx = self.egui_ctx.clone();
        let mut full = ctx.run_pass(raw, |ctx| {
            view_px = self.ui(ctx);
        });
        // Texture updates: applied below, before anything can fail; the
        // frees after this frame's draw. (The delta must not be dropped unapplied.)
        let mut textures = std::mem::take(&mut full.textures_delta);
        let texture_sets = std::mem::take(&mut textures.set);
        let texture_frees = std::mem::take(&mut textures.free);
        textures.clear();
        self.egui_state.handle_platform_output(&self.window, full.platform_output);
        if (self.c.layout, self.c.quality) != self.applied {
            self.applied = (self.c.layout, self.c.quality);
            if self.seq.is_some() && self.maps_dir.is_none() {
                let n = self.seq.as_ref().map_or(0, |s| s.current);
                self.request_frame(n);
            } else {
                self.rebake();
            }
        }

        // The scene as the controls set it.
        self.scene.camera.width = view_px.0;
        self.scene.camera.height = view_px.1;
        if self.moved {
            self.scene.camera.position = self.orbit.position();
            self.scene.camera.target = self.orbit.target;
        }
        self.scene.env_rotation_deg = self.c.env_rotation;
        let mats = self.materials();
        for (o, m) in self.scene.objects.iter_mut().zip(mats) {
            o.material = m;
        }
        self.renderer.set_view(&self.scene).map_err(|e| anyhow!(e))?;
        self.renderer.set_materials(&self.scene);

        let dev = &self.gpu.device;
        let mut enc = dev.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("encoder: viewer frame") });
        self.renderer.encode_frame(&mut enc);
        if self.display.encode(&mut enc, &self.renderer, self.exposure()) {
            self.egui_renderer.update_egui_texture_from_wgpu_texture(dev, self.display.view(), wgpu::FilterMode::Linear, self.view_tex);
        }

        let ppp = full.pixels_per_point;
        let paint = self.egui_ctx.tessellate(full.shapes, ppp);
        for (id, deltas) in &texture_sets {
            for delta in deltas.iter() {
                self.egui_renderer.update_texture(dev, &self.gpu.queue, *id, delta);
            }
        }
        let screen = egui_wgpu::ScreenDescriptor { size_in_pixels: [self.config.width, self.config.height], pixels_per_point: ppp };
        let extra = self.egui_renderer.update_buffers(dev, &self.gpu.queue, &mut enc, &paint, &screen);
        let frame = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f) | wgpu::CurrentSurfaceTexture::Suboptimal(f) => Some(f),
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.surface.configure(dev, &self.config);
                None
            }
            _ => None,
        };
        if let Some(frame) = &frame {
            let view = frame.texture.create_view(&Default::default());
            let mut pass = enc
                .begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("pass: egui"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations { load: wgpu::LoadOp::Clear(wgpu::Color { r: 0.08, g: 0.08, b: 0.09, a: 1.0 }), store: wgpu::StoreOp::Store },
                    })],
                    depth_stencil_attachment: None,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                })
                .forget_lifetime();
            self.egui_renderer.render(&mut pass, &paint, &screen);
        }
        self.gpu.queue.submit(extra.into_iter().chain([enc.finish()]));
        if let Some(frame) = frame {
            self.window.pre_present_notify();
            self.gpu.queue.present(frame);
        }
        for id in &texture_frees {
            self.egui_renderer.free_texture(id);
        }
        self.frames_drawn += 1;

        if let Some(path) = &a.screenshot {
            if self.frames_drawn >= a.frames.max(1) {
                let rgb = self.display.read_rgb8().map_err(|e| anyhow!(e))?;
                let (w, h) = self.display.size();
                msenv_io::save::write_png_rgb8(path, w as usize, h as usize, &rgb)?;
                let seq = self.seq.as_ref().map(|s| format!(", sequence frame {}/{}", s.current + 1, s.frames.len())).unwrap_or_default();
                eprintln!("msenv: screenshot of frame {} ({w}×{h}{seq}) → {}", self.frames_drawn, path.display());
                let span = self.first_frame.map_or(0.0, |t| t.elapsed().as_secs_f64());
                let mean = if self.frames_drawn > 1 { span / (self.frames_drawn - 1) as f64 * 1e3 } else { 0.0 };
                eprintln!(
                    "msenv: mean frame interval {mean:.1} ms over {} frames; {} drawn while a bake ran (longest interval {:.1} ms); last bake {:.1} ms",
                    self.frames_drawn,
                    self.during_bake.0,
                    self.during_bake.1,
                    self.bake_seconds * 1e3
                );
                return Ok(true);
            }
        }
        // The view redraws continuously (the frame time is live); where the
        // surface does not block on vsync (Xvfb), give the cores back to a
        // bake or a sequence between idle frames.
        if self.seq.is_none() && self.baking.is_none() {
            std::thread::sleep(Duration::from_millis(1));
        }
        Ok(false)
    }
}
