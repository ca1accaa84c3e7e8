//! The viewer's state: the window, the renderer, the map, the controls;
//! frames, bake results, sequence playback.

use super::inputs::{Inputs, put_model};
use msenv_core::render::shade::FastModel;
use super::orbit::Orbit;
use super::worker::{BakeDone, Job, Recipe, bake_env, gpu_baker, recipe_for, worker};
use msenv::scene::ShadingMaps;
use super::{Args, ViewLayout};
use crate::common::{LayoutArg, QualityArg};
use crate::scene_env::{self, SceneArgs};
use anyhow::{Context as _, Result, anyhow, bail};
use egui_wgpu::wgpu;
use msenv::Device as BakeDevice;
use msenv_core::image::Image;
use msenv_core::render::material::{Brdf, Colour, Material, ShininessSource};
use msenv_core::render::scene::Scene;
use msenv_gpu::display::Display;
use msenv_gpu::{AsMapRef, BackgroundRef, Gpu, Renderer};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender, channel};
use std::time::{Duration, Instant};
use winit::event_loop::ActiveEventLoop;
use winit::window::Window;

/// Everything the panel edits.
pub(super) struct Controls {
    pub(super) env_rotation: f64,
    pub(super) exposure_stops: f64,
    pub(super) base_exposure: f64,
    pub(super) layout: ViewLayout,
    pub(super) quality: QualityArg,
    pub(super) use_texture: bool,
    pub(super) shininess: f64,
    pub(super) override_kd: bool,
    pub(super) kd: [f32; 3],
    pub(super) override_ks: bool,
    pub(super) ks: [f32; 3],
    pub(super) help: bool,
    pub(super) playing: bool,
    pub(super) open_path: String,
    /// The Phong model the specular term is shaded towards (render --model).
    pub(super) model: FastModel,
    /// Phong, or glTF metallic-roughness by the GGX split sum (the scene's
    /// `brdf`; switch with G): kd, ks and the shininess are then c_diff, F0
    /// and the roughness through the one conversion.
    pub(super) brdf: Brdf,
}

pub(super) struct Sequence {
    pub(super) frames: Vec<msenv_io::seq::Frame>,
    pub(super) digits: usize,
    pub(super) current: usize,
    pub(super) last_advance: Instant,
    pub(super) requested: Option<usize>,
}

pub(super) struct Viewer {
    pub(super) window: Arc<Window>,
    pub(super) surface: wgpu::Surface<'static>,
    pub(super) config: wgpu::SurfaceConfiguration,
    pub(super) gpu: &'static Gpu,
    pub(super) renderer: Renderer<'static>,
    pub(super) display: Display<'static>,
    pub(super) egui_ctx: egui::Context,
    pub(super) egui_state: egui_winit::State,
    pub(super) egui_renderer: egui_wgpu::Renderer,
    pub(super) view_tex: egui::TextureId,
    pub(super) scene: Scene,
    pub(super) original: Vec<Material>,
    pub(super) map: ShadingMaps,
    pub(super) env: Option<Arc<Image>>,
    pub(super) orbit: Orbit,
    pub(super) initial_orbit: Orbit,
    pub(super) moved: bool,
    pub(super) c: Controls,
    pub(super) applied: (ViewLayout, QualityArg, Brdf),
    pub(super) jobs: Sender<Job>,
    pub(super) done: Receiver<BakeDone>,
    pub(super) serial: u64,
    pub(super) baking: Option<(u64, Instant)>,
    pub(super) bake_seconds: f64,
    pub(super) bake_note: String,
    pub(super) status: String,
    pub(super) seq: Option<Sequence>,
    /// A video playing live (`super::video`).
    pub(super) video: Option<super::video::Player>,
    pub(super) maps_dir: Option<PathBuf>,
    pub(super) frame_ms: f64,
    pub(super) last_frame: Instant,
    pub(super) frames_drawn: usize,
    pub(super) fixed_size: Option<(usize, usize)>,
    pub(super) device: BakeDevice,
    /// Frames drawn while a bake was running, and the longest frame interval among them (ms).
    pub(super) during_bake: (usize, f64),
    /// When the first frame was drawn.
    pub(super) first_frame: Option<Instant>,
}


impl Viewer {
    pub(super) fn new(el: &ActiveEventLoop, a: &Args, inputs: Inputs, fixed_size: Option<(usize, usize)>) -> Result<Viewer> {
        // The scene, its environment and the first map (baked before the
        // window shows, so the first frame already has it).
        let sa = SceneArgs { scene: inputs.scene.clone(), width: None, height: None, exposure: a.exposure };
        let mut l = scene_env::load_scene(&sa)?;
        if let Some(b) = a.brdf {
            l.scene.brdf = b.brdf();
        }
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
        let recipe = recipe_for(l.scene.brdf, a.layout, a.quality, device)?;
        let t = Instant::now();
        let first_baker = gpu_baker(gpu, device)?;
        let (map, ll) = match &l.env {
            Some(env) => {
                let ll = env.to_latlong().into_owned();
                (bake_env(first_baker.as_ref(), &ll, &recipe)?, Some(ll))
            }
            None if l.scene.brdf == Brdf::Ggx => {
                bail!("{}: a brdf = \"ggx\" scene bakes its maps from a panorama; a baked map cannot stand in for it", l.env_path.display())
            }
            None => (ShadingMaps::Phong(scene_env::map_for(&l, LayoutArg::Both, crate::common::EvalArg::Auto)?.0), None),
        };
        let bake_seconds = t.elapsed().as_secs_f64();
        let renderer = renderer_for(gpu, &l.scene, &map, ll.as_ref(), a.samples, a.model.fast())?;
        let display = Display::new(gpu, l.scene.camera.width as u32, l.scene.camera.height as u32);

        let egui_ctx = egui::Context::default();
        let egui_state = egui_winit::State::new(egui_ctx.clone(), egui::ViewportId::ROOT, &window, Some(window.scale_factor() as f32), None, Some(gpu.limits.max_texture_dimension_2d as usize));
        let mut egui_renderer = egui_wgpu::Renderer::new(&gpu.device, format, egui_wgpu::RendererOptions::default());
        let view_tex = egui_renderer.register_native_texture(&gpu.device, display.view(), wgpu::FilterMode::Linear);

        let (job_tx, job_rx) = channel();
        let (done_tx, done_rx) = channel();
        std::thread::Builder::new().name("msenv bake".into()).spawn(move || worker(first_baker, job_rx, done_tx)).context("cannot start the bake thread")?;

        let seq = inputs.sequence.map(|s| Sequence { frames: s.frames, digits: s.digits, current: 0, last_advance: Instant::now(), requested: None });
        let video = match &inputs.video {
            Some(p) => {
                let v = super::video::Player::open(p, msenv_io::load::DEFAULT_MAX_PIXELS)?;
                eprintln!("msenv: playing {} live ({})", p.display(), v.probe.describe());
                Some(v)
            }
            None => None,
        };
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
        let playing = seq.is_some() || video.is_some();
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
                model: a.model.fast(),
                brdf: l.scene.brdf,
            },
            applied: (a.layout, a.quality, l.scene.brdf),
            scene: l.scene,
            jobs: job_tx,
            done: done_rx,
            serial: 0,
            baking: None,
            bake_seconds,
            bake_note: format!("first bake {:.0} ms ({})", bake_seconds * 1e3, if device == BakeDevice::Gpu { "GPU" } else { "CPU" }),
            status: String::new(),
            seq,
            video,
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

    pub(super) fn plan(&self) -> Result<Recipe> {
        recipe_for(self.c.brdf, self.c.layout, self.c.quality, self.device)
    }

    pub(super) fn submit(&mut self, make: impl FnOnce(u64) -> Job) {
        self.serial += 1;
        let job = make(self.serial);
        if self.jobs.send(job).is_ok() {
            self.baking = Some((self.serial, Instant::now()));
        }
    }

    /// Re-bakes the current environment with the current layout and quality.
    pub(super) fn rebake(&mut self) {
        let Ok(plan) = self.plan() else { return };
        if let Some(env) = self.env.clone() {
            self.submit(|serial| Job::Env { serial, env, plan, frame: None, background: false });
        }
    }

    /// Opens a dropped or typed file: a panorama, a sequence, a model or a scene.
    pub(super) fn open(&mut self, path: &Path) {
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
                    self.c.brdf = l.scene.brdf;
                    self.c.env_rotation = l.scene.env_rotation_deg;
                    self.install_scene(l.scene)?;
                    if l.env.is_some() {
                        let plan = self.plan()?;
                        let p = l.env_path.clone();
                        self.submit(|serial| Job::File { serial, path: p, plan, frame: None });
                    }
                    // This bake is the one for the new scene's BRDF: the frame
                    // loop must not re-bake the old environment for it.
                    self.applied = (self.c.layout, self.c.quality, self.c.brdf);
                }
                _ if msenv_io::video::is_video(path) => {
                    self.video = Some(super::video::Player::open(path, msenv_io::load::DEFAULT_MAX_PIXELS)?);
                    self.seq = None;
                    self.c.playing = true;
                }
                _ if msenv_io::seq::is_sequence(path) => {
                    let s = msenv_io::seq::resolve(path)?;
                    self.video = None;
                    self.seq = Some(Sequence { frames: s.frames, digits: s.digits, current: 0, last_advance: Instant::now(), requested: None });
                    self.c.playing = true;
                }
                _ => {
                    let plan = self.plan()?;
                    let p = path.to_path_buf();
                    self.seq = None;
                    self.video = None;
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
    pub(super) fn install_scene(&mut self, mut scene: Scene) -> Result<()> {
        if let Some((w, h)) = self.fixed_size {
            scene.camera.width = w;
            scene.camera.height = h;
        } else {
            scene.camera.width = self.scene.camera.width;
            scene.camera.height = self.scene.camera.height;
        }
        self.renderer = renderer_for(self.gpu, &scene, &self.map, self.env.as_deref(), self.renderer.samples(), self.c.model)?;
        self.original = scene.objects.iter().map(|o| o.material.clone()).collect();
        self.c.use_texture = scene.objects.iter().any(|o| !matches!(o.material.shininess, ShininessSource::Const(_)));
        self.orbit = Orbit::from_camera(&scene.camera);
        self.initial_orbit = self.orbit;
        self.moved = false;
        self.scene = scene;
        Ok(())
    }

    /// The materials as the panel sets them.
    pub(super) fn materials(&self) -> Vec<Material> {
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

    pub(super) fn exposure(&self) -> f64 {
        self.c.base_exposure * 2f64.powf(self.c.exposure_stops)
    }

    /// Takes finished bakes; advances a playing sequence.
    pub(super) fn poll(&mut self, fps: f64) {
        while let Ok(d) = self.done.try_recv() {
            if self.baking.is_some_and(|(s, _)| s == d.serial) {
                self.baking = None;
            }
            match d.result {
                // A result of the kind the view has switched away from (a
                // bake still in flight when G was pressed): its successor is coming.
                Ok((ShadingMaps::Phong(_), _)) if self.c.brdf == Brdf::Ggx => continue,
                Ok((ShadingMaps::SplitSum(_), _)) if self.c.brdf == Brdf::Phong => continue,
                Ok((map, bg)) => {
                    if let Some(im) = &bg {
                        self.env = Some(im.clone());
                    }
                    let bgref = bg.as_deref().map(BackgroundRef::LatLong);
                    let swapped = match (&map, self.renderer.is_split_sum()) {
                        (ShadingMaps::Phong(m), false) => self.renderer.set_map(m.gpu(), bgref).map_err(|e| anyhow!(e)),
                        (ShadingMaps::SplitSum(m), true) => self.renderer.set_split_sum(m.gpu(), bgref).map_err(|e| anyhow!(e)),
                        // Phong ↔ GGX: a renderer of the other kind, its
                        // textures uploaded from the scene's own materials
                        // (the panel's overrides are applied every frame).
                        _ => {
                            let mut scene = self.scene.clone();
                            for (o, m) in scene.objects.iter_mut().zip(&self.original) {
                                o.material = m.clone();
                            }
                            renderer_for(self.gpu, &scene, &map, self.env.as_deref(), self.renderer.samples(), self.c.model).map(|r| self.renderer = r)
                        }
                    };
                    if let Err(e) = swapped {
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
        // A video: the newest decoded frame, whenever no bake is in flight
        // (frames decoded meanwhile were dropped by the player).
        let playing = self.c.playing;
        if let Some(v) = self.video.as_mut() {
            v.set_paused(!playing);
        }
        if self.c.playing && self.baking.is_none() {
            let plan = self.plan();
            if let (Some(v), Ok(plan)) = (self.video.as_mut(), plan) {
                if let Some(e) = v.error() {
                    self.status = format!("error: {e}");
                }
                if let Some((i, env)) = v.take() {
                    self.env = Some(env.clone());
                    self.submit(|serial| Job::Env { serial, env, plan, frame: Some(i), background: true });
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

    pub(super) fn request_frame(&mut self, n: usize) {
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
        // `bake-seq` maps are Phong maps: a GGX view bakes each frame live.
        let maps = maps.filter(|_| self.c.brdf == Brdf::Phong);
        match maps {
            Some(dir) => {
                let path = dir.join(format!("{:0digits$}.{layout}.ktx2", frame.number));
                self.submit(|serial| Job::Map { serial, path, frame: Some(n) });
            }
            None => self.submit(|serial| Job::File { serial, path: frame.path, plan, frame: Some(n) }),
        }
    }

    /// One frame; true when the viewer is done (a screenshot saved).
    pub(super) fn frame(&mut self, a: &Args) -> Result<bool> {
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
        if self.c.brdf == Brdf::Ggx && self.env.is_none() && self.seq.is_none() && self.video.is_none() {
            // A baked map (.ktx2) has no panorama to bake the split sum from.
            self.status = "GGX needs a panorama to bake from; this view shows a baked map".into();
            self.c.brdf = Brdf::Phong;
        }
        if (self.c.layout, self.c.quality, self.c.brdf) != self.applied {
            let brdf_changed = self.c.brdf != self.applied.2;
            self.applied = (self.c.layout, self.c.quality, self.c.brdf);
            // A sequence re-bakes its current frame (live for GGX, whose
            // maps bake-seq does not make); anything else its environment.
            if self.seq.is_some() && (self.maps_dir.is_none() || brdf_changed) {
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
        self.scene.brdf = if self.renderer.is_split_sum() { Brdf::Ggx } else { Brdf::Phong };
        if !self.renderer.is_split_sum() {
            self.renderer.set_model(self.c.model).map_err(|e| anyhow!(e))?;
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

        if let Some(path) = &a.screenshot
            && self.frames_drawn >= a.frames.max(1) {
            let rgb = self.display.read_rgb8().map_err(|e| anyhow!(e))?;
            let (w, h) = self.display.size();
            msenv_io::save::write_png_rgb8(path, w as usize, h as usize, &rgb)?;
            let seq = match (&self.seq, &self.video) {
                (Some(s), _) => format!(", sequence frame {}/{}", s.current + 1, s.frames.len()),
                (_, Some(v)) => format!(", video frame {}/{}", v.current.map_or(0, |c| c + 1), v.frames()),
                _ => String::new(),
            };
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
            if let Some(v) = &self.video {
                eprintln!("msenv: video {}: {}", v.probe.path.display(), v.stats());
            }
            return Ok(true);
        }
        // The view redraws continuously (the frame time is live); where the
        // surface does not block on vsync (Xvfb), give the cores back to a
        // bake or a sequence between idle frames.
        if self.seq.is_none() && self.video.is_none() && self.baking.is_none() {
            std::thread::sleep(Duration::from_millis(1));
        }
        Ok(false)
    }
}

/// The renderer for these maps: the Phong models, or the split sum (which
/// shows the panorama behind the objects).
fn renderer_for(gpu: &'static Gpu, scene: &Scene, maps: &ShadingMaps, env: Option<&Image>, samples: u32, model: FastModel) -> Result<Renderer<'static>> {
    match maps {
        ShadingMaps::Phong(map) => {
            let bg = match env {
                Some(im) => BackgroundRef::LatLong(im),
                None => BackgroundRef::Map(map.s_max()),
            };
            Renderer::new(gpu, scene, map.gpu(), bg, samples, model)
        }
        ShadingMaps::SplitSum(m) => {
            let Some(im) = env else { bail!("the split sum shows the panorama behind the objects, and there is none") };
            Renderer::new_split_sum(gpu, scene, m.gpu(), BackgroundRef::LatLong(im), samples)
        }
    }
    .map_err(|e| anyhow!("GPU renderer: {e}"))
}
