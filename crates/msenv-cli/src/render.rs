//! `msenv render`: the fast path, on the GPU or the CPU.

use crate::common::{EvalArg, LayoutArg};
use crate::scene_env::{self, SceneArgs};
use anyhow::{Result, bail};
use clap::ValueEnum;
use msenv_core::render::raster::GBuffer;
use msenv_gpu::AsMapRef;
use msenv::scene::ShadingMaps;
use msenv_core::render::material::Brdf;
use msenv_core::render::shade::{Background, FastModel, Shading, render_cpu, render_cpu_with};
use std::path::PathBuf;
use std::time::Instant;

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum DeviceArg {
    /// The GPU when wgpu finds one (lavapipe counts), else the CPU.
    Auto,
    Gpu,
    Cpu,
}

/// The GPU to render a map of this layout on. `--device gpu` insists: no
/// adapter, or one that cannot render the layout right, is an error. `auto`
/// takes a GPU that can, and otherwise says once why it renders on the CPU.
pub fn render_gpu(device: DeviceArg, cube: bool) -> Result<Option<msenv_gpu::Gpu>> {
    let found = match device {
        DeviceArg::Cpu => return Ok(None),
        DeviceArg::Gpu => msenv_gpu::Gpu::new().map_err(|e| anyhow::anyhow!("--device gpu: {e}"))?,
        DeviceArg::Auto => match msenv_gpu::Gpu::new() {
            Ok(g) => g,
            Err(e) => {
                eprintln!("msenv: {e}; rendering on the CPU");
                return Ok(None);
            }
        },
    };
    match found.cannot_render_cube().filter(|_| cube) {
        None => Ok(Some(found)),
        Some(why) if device == DeviceArg::Gpu => bail!("--device gpu: {why}"),
        Some(why) => {
            eprintln!("msenv: {why}; rendering on the CPU");
            Ok(None)
        }
    }
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum ModelArg {
    /// kd·S(N,1) + ks·S(R,s): the prefilterable model (`reference --model exact`).
    Prefiltered,
    /// Specular × H(s, N·V), the lobe's share above the surface: towards the
    /// paper's Phong model (`reference --model phong`).
    Phong,
    /// Specular × M(s, N·V), the cosine inside the lobe: towards the
    /// energy-normalised Phong model (`reference --model modified`).
    Modified,
}

impl ModelArg {
    pub fn fast(self) -> FastModel {
        match self {
            ModelArg::Prefiltered => FastModel::Prefiltered,
            ModelArg::Phong => FastModel::Phong,
            ModelArg::Modified => FastModel::Modified,
        }
    }
}

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Output: .exr (linear, with a display .png beside it) or .png.
    #[arg(short, long)]
    pub out: PathBuf,
    /// Map layout to bake and sample (a .ktx2 environment decides for itself).
    #[arg(long, value_enum, default_value_t = LayoutArg::Volume)]
    pub layout: LayoutArg,
    /// Filter evaluation for the bake.
    #[arg(long, value_enum, default_value_t = EvalArg::Auto)]
    pub eval: EvalArg,
    #[arg(long, value_enum, default_value_t = DeviceArg::Auto)]
    pub device: DeviceArg,
    /// Samples per pixel: 4 (MSAA, antialiased edges) or 1.
    #[arg(long, default_value_t = 4)]
    pub samples: u32,
    #[arg(long, value_enum, default_value_t = ModelArg::Prefiltered)]
    pub model: ModelArg,
    /// Also write the G-buffer (N, V, kd, ks, shininess, mask EXRs) here.
    #[arg(long)]
    pub gbuffer: Option<PathBuf>,
    /// Time this many frames after the render (GPU: back-to-back frames; CPU: repeated renders).
    #[arg(long, default_value_t = 0)]
    pub time_frames: usize,
    /// Play a sequence: environment frames (a pattern such as
    /// `frames/%04d.hdr`, a glob or a directory) or a 360° video file
    /// (equirectangular .mp4, .mov, .webm, …, decoded by FFmpeg) in place of
    /// the scene's environment, one image per frame; -o is then a pattern
    /// too (`out/%04d.png` or `.exr`).
    #[arg(long)]
    pub sequence: Option<PathBuf>,
    /// The sequence's maps, precomputed by `bake-seq` into this directory
    /// (else each frame is baked live: on the GPU when there is a hardware one).
    #[arg(long)]
    pub maps: Option<PathBuf>,
    /// The sequence's frame rate, to report playback against (default: a
    /// video's own rate, else 24).
    #[arg(long)]
    pub fps: Option<f64>,
    /// Only frames A to B−1 of the sequence (`A..B`; `A..=B`, `A..`, `..B`):
    /// frame numbers of files, frame indices (from 0) of a video.
    #[arg(long = "frames", value_name = "A..B")]
    pub select: Option<String>,
    /// Every N-th of the selected frames.
    #[arg(long, value_name = "N")]
    pub every: Option<usize>,
}

pub fn run(a: Args) -> Result<()> {
    if a.samples != 1 && a.samples != 4 {
        bail!("--samples {}: must be 1 or 4", a.samples);
    }
    if a.sequence.is_some() {
        return run_sequence(&a);
    }
    if a.maps.is_some() {
        bail!("--maps goes with --sequence");
    }
    let l = scene_env::load_scene(&a.scene)?;
    if l.scene.brdf == Brdf::Ggx {
        return run_split_sum(&a, &l);
    }
    // A map baked here is a cube only for --layout cube: open the device
    // before a bake of seconds, so that `--device gpu` fails first. A map
    // read from a file says what it is once read (which is quick).
    let early = match l.env {
        Some(_) => Some(render_gpu(a.device, a.layout == LayoutArg::Cube)?),
        None => None,
    };
    let (map, _) = scene_env::map_for(&l, a.layout, a.eval)?;
    let ll = l.env.as_ref().map(|e| e.to_latlong().into_owned());
    let bg = scene_env::background(&l, ll.as_ref(), &map);
    let use_gpu = match early {
        Some(g) => g,
        None => render_gpu(a.device, matches!(map, msenv::Map::Cube(_)))?,
    };
    let t = Instant::now();
    let gpu_renderer = |gpu| {
        let bgr = match &ll {
            Some(im) => msenv_gpu::BackgroundRef::LatLong(im),
            None => msenv_gpu::BackgroundRef::Map(map.s_max()),
        };
        msenv_gpu::Renderer::new(gpu, &l.scene, map.gpu(), bgr, a.samples, a.model.fast())
    };
    let (img, device) = draw(&a, &l, use_gpu.as_ref(), gpu_renderer, &Shading::Phong(map.lookup(), a.model.fast()), &bg)?;
    finish(&a, &l, &img, &format!("{} map, ×{} samples, {:?}", map.name(), a.samples, a.model), t.elapsed().as_secs_f64(), &device)
}

/// One image of the scene: on the GPU (the renderer `make` builds) when
/// there is one, else on the CPU with `shading`; `--time-frames` timed on
/// whichever drew it. Returns the image and the device's name.
fn draw<'g>(
    a: &Args,
    l: &msenv::scene::LoadedScene,
    gpu: Option<&'g msenv_gpu::Gpu>,
    make: impl FnOnce(&'g msenv_gpu::Gpu) -> Result<msenv_gpu::Renderer<'g>, msenv_gpu::GpuError>,
    shading: &Shading,
    bg: &Background,
) -> Result<(msenv_core::image::Image, String)> {
    Ok(match gpu {
        Some(gpu) => {
            let r = make(gpu).map_err(|e| anyhow::anyhow!("GPU: {e}"))?;
            let img = r.render().map_err(|e| anyhow::anyhow!("GPU: {e}"))?;
            if a.time_frames > 0 {
                let dt = r.time_frames(3, a.time_frames).map_err(|e| anyhow::anyhow!("GPU: {e}"))?;
                eprintln!("msenv: frame time {:.3} ms ({:.0} fps) over {} frames, {}×{}, ×{} MSAA, {} triangles, on {}", dt * 1e3, 1.0 / dt, a.time_frames, l.scene.camera.width, l.scene.camera.height, a.samples, l.scene.triangle_count(), gpu.describe());
            }
            (img, gpu.describe())
        }
        None => {
            let img = render_cpu_with(&l.scene, shading, bg, a.samples);
            if a.time_frames > 0 {
                let t = Instant::now();
                for _ in 0..a.time_frames {
                    std::hint::black_box(render_cpu_with(&l.scene, shading, bg, a.samples));
                }
                let dt = t.elapsed().as_secs_f64() / a.time_frames as f64;
                eprintln!("msenv: frame time {:.1} ms ({:.2} fps) over {} frames on the CPU ({} threads)", dt * 1e3, 1.0 / dt, a.time_frames, rayon::current_num_threads());
            }
            (img, format!("CPU ({} threads)", rayon::current_num_threads()))
        }
    })
}

/// Writes the image (and the G-buffer when asked) and says what was drawn.
fn finish(a: &Args, l: &msenv::scene::LoadedScene, img: &msenv_core::image::Image, what: &str, dt: f64, device: &str) -> Result<()> {
    let inputs = vec![a.scene.scene.clone(), l.env_path.clone()];
    let written = scene_env::write_outputs(&a.out, img, l.exposure, &inputs)?;
    if let Some(dir) = &a.gbuffer {
        scene_env::write_gbuffer(dir, &GBuffer::new(&l.scene))?;
    }
    eprintln!(
        "msenv: rendered {}×{} ({what}) in {dt:.3} s on {device}, exposure {:.3} → {}",
        img.width,
        img.height,
        l.exposure,
        written.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
    );
    Ok(())
}

/// A `brdf = "ggx"` scene: the GGX map, irradiance and DFG table baked
/// from the panorama, shaded by the split sum.
fn run_split_sum(a: &Args, l: &msenv::scene::LoadedScene) -> Result<()> {
    if a.model != ModelArg::Prefiltered {
        bail!("--model {:?} is for the Phong scenes; a brdf = \"ggx\" scene is shaded by the split sum", a.model);
    }
    if a.eval != EvalArg::Auto {
        bail!("--eval is for the Phong maps; a brdf = \"ggx\" scene's maps are baked by the microfacet defaults (rows)");
    }
    // The device first, so that `--device gpu` fails before a bake of
    // seconds; the irradiance is a cube map whatever the GGX map's layout.
    let gpu = render_gpu(a.device, true)?;
    let t = Instant::now();
    let maps = msenv::scene::split_sum_maps_for(l, a.layout.layouts(), &crate::common::TermBars)?;
    eprintln!("msenv: baked the {} map, the irradiance cube and the DFG table from {} in {:.2} s", maps.name(), l.env_path.display(), t.elapsed().as_secs_f64());
    let ll = l.env.as_ref().map(|e| e.to_latlong().into_owned()).expect("a split-sum scene has a panorama");
    let t = Instant::now();
    let gpu_renderer = |gpu| msenv_gpu::Renderer::new_split_sum(gpu, &l.scene, maps.gpu(), msenv_gpu::BackgroundRef::LatLong(&ll), a.samples);
    let (img, device) = draw(a, l, gpu.as_ref(), gpu_renderer, &Shading::SplitSum(maps.split_sum()), &Background::LatLong(&ll))?;
    finish(a, l, &img, &format!("split sum: {} map, ×{} samples", maps.name(), a.samples), t.elapsed().as_secs_f64(), &device)
}

/// `render --sequence`: every frame's map (read from `--maps` or baked
/// now), rendered and written; playback speed against `--fps`.
fn run_sequence(a: &Args) -> Result<()> {
    use msenv::{NoBars, Plan, bake_latlong};
    let spec = a.sequence.as_ref().unwrap();
    let pattern = msenv_io::seq::Pattern::parse(&a.out)
        .ok_or_else(|| anyhow::anyhow!("{}: with --sequence the output is a pattern, e.g. out/%04d.png", a.out.display()))?;
    if let Some(f) = a.fps.filter(|f| !(*f > 0.0 && f.is_finite())) {
        bail!("--fps {f}: must be positive");
    }
    // Files or a video, as bake-seq takes them (and names their maps).
    let select = crate::video_seq::VideoArgs { select: a.select.clone(), every: a.every, ..Default::default() };
    let (seq, video) = crate::video_seq::open(spec, &select, msenv_io::load::DEFAULT_MAX_PIXELS)?;
    let fps = a.fps.or(video.as_ref().and_then(|v| v.probe.fps)).unwrap_or(24.0);
    let layout = if a.layout == LayoutArg::Cube { LayoutArg::Cube } else { LayoutArg::Volume };
    let layout_name = scene_env::layout_name(layout);
    // One exposure for the whole sequence (the scene's, else automatic from
    // the scene's own environment): frames must not flicker.
    let l = scene_env::load_scene(&a.scene)?;
    // A GGX scene bakes its split-sum maps live, on the CPU (bake-seq's
    // maps are one layout, without the irradiance).
    let ggx = l.scene.brdf == Brdf::Ggx;
    if ggx && a.maps.is_some() {
        bail!("--maps: a brdf = \"ggx\" scene bakes its GGX map, irradiance and DFG table each frame; leave out --maps");
    }
    // The split sum's irradiance is a cube map whatever the layout.
    let gpu = render_gpu(a.device, layout == LayoutArg::Cube || ggx)?;
    // Live bakes go to the GPU only where it is real hardware (lavapipe is
    // slower than the CPU bake), and for Phong only: the GPU's GGX bake
    // evaluates at texel centres, 10–30× the work of the CPU's rows, and is
    // unmeasured on a hardware GPU (scripts/gpu-bench times it); until it
    // is, a GGX scene's maps bake by rows on the CPU.
    let bake_on_gpu = !ggx && gpu.as_ref().is_some_and(|g| !g.is_software() && g.cannot_bake().is_none());
    let mut plan = Plan::defaults(layout.layouts());
    if bake_on_gpu {
        plan = plan.on_gpu();
    } else {
        (plan.cube_eval, plan.volume_eval) = a.eval.evaluations();
    }
    let baker = if bake_on_gpu { Some(msenv_gpu::bake::GpuBaker::new(gpu.as_ref().unwrap()).map_err(|e| anyhow::anyhow!("GPU bake: {e}"))?) } else { None };
    let mut renderer: Option<msenv_gpu::Renderer> = None;
    let inputs: Vec<PathBuf> = seq.frames.iter().map(|f| f.path.clone()).collect();
    let (mut t_map, mut t_render) = (0.0f64, 0.0f64);
    let bar = crate::common::Bar::new(seq.frames.len() as u64, "frames");
    // The frames in order, with a video's decoded image (one FFmpeg process;
    // not decoded at all when the maps are precomputed).
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let mut feed = match (&video, &a.maps) {
        (Some(v), None) => Some(v.feed(&seq.frames, stop)?),
        _ => None,
    };
    let frames: Box<dyn Iterator<Item = (msenv_io::seq::Frame, Option<msenv_core::image::Image>)>> = match feed.as_mut() {
        Some(f) => Box::new(f.map(|(frame, im)| (frame, Some(im)))),
        None => Box::new(seq.frames.iter().map(|f| (f.clone(), None))),
    };
    let mut rendered = 0usize;
    for (f, decoded) in frames {
        let t0 = Instant::now();
        let (map, ll) = match &a.maps {
            Some(dir) => {
                let path = dir.join(format!("{:0w$}.{layout_name}.ktx2", f.number, w = seq.digits));
                (ShadingMaps::Phong(msenv::map::read_map(&path)?), None)
            }
            None => {
                let ll = match decoded {
                    Some(im) => im,
                    None => msenv_io::load::load_environment(std::slice::from_ref(&f.path), &Default::default())?.env.to_latlong().into_owned(),
                };
                let maps = if ggx {
                    ShadingMaps::SplitSum(msenv::scene::split_sum_maps(&ll, layout.layouts(), msenv_core::filter::Quality::Default, None, l.scene.min_roughness(), &NoBars)?)
                } else {
                    let baked = bake_latlong(&ll, &plan, baker.as_ref(), "frame", (ll.width, ll.height), &NoBars)?;
                    ShadingMaps::Phong(baked.into_map().ok_or_else(|| anyhow::anyhow!("the bake made no map"))?)
                };
                (maps, Some(ll))
            }
        };
        let t1 = Instant::now();
        t_map += (t1 - t0).as_secs_f64();
        let gpu_err = |e: msenv_gpu::GpuError| anyhow::anyhow!("GPU: {e}");
        let img = match (&gpu, &map) {
            (Some(g), ShadingMaps::Phong(map)) => {
                let bg = match &ll {
                    Some(im) => msenv_gpu::BackgroundRef::LatLong(im),
                    None => msenv_gpu::BackgroundRef::Map(map.s_max()),
                };
                match renderer.as_mut() {
                    Some(r) => r.set_map(map.gpu(), Some(bg)).map_err(gpu_err)?,
                    None => renderer = Some(msenv_gpu::Renderer::new(g, &l.scene, map.gpu(), bg, a.samples, a.model.fast()).map_err(gpu_err)?),
                }
                renderer.as_ref().unwrap().render().map_err(gpu_err)?
            }
            (Some(g), ShadingMaps::SplitSum(m)) => {
                let bg = msenv_gpu::BackgroundRef::LatLong(ll.as_ref().expect("a live bake has its panorama"));
                match renderer.as_mut() {
                    Some(r) => r.set_split_sum(m.gpu(), Some(bg)).map_err(gpu_err)?,
                    None => renderer = Some(msenv_gpu::Renderer::new_split_sum(g, &l.scene, m.gpu(), bg, a.samples).map_err(gpu_err)?),
                }
                renderer.as_ref().unwrap().render().map_err(gpu_err)?
            }
            (None, ShadingMaps::Phong(map)) => {
                let bg = match &ll {
                    Some(im) => msenv_core::render::shade::Background::LatLong(im),
                    None => msenv_core::render::shade::Background::Map(map.lookup(), map.s_max()),
                };
                render_cpu(&l.scene, map.lookup(), &bg, a.samples, a.model.fast())
            }
            (None, ShadingMaps::SplitSum(m)) => {
                let bg = Background::LatLong(ll.as_ref().expect("a live bake has its panorama"));
                render_cpu_with(&l.scene, &Shading::SplitSum(m.split_sum()), &bg, a.samples)
            }
        };
        t_render += t1.elapsed().as_secs_f64();
        scene_env::write_outputs(&pattern.format(f.number), &img, l.exposure, &inputs)?;
        rendered += 1;
        bar.0.inc(1);
    }
    bar.finish();
    if let Some(e) = feed.as_ref().and_then(|f| f.error.lock().unwrap().clone()) {
        bail!("{e} ({rendered} of {} frame(s) rendered)", seq.frames.len());
    }
    let n = rendered.max(1) as f64;
    let per_frame = (t_map + t_render) / n;
    eprintln!(
        "msenv: {} frames of {} ({}×{}, {}{layout_name} map{} {}, render on {}): {:.1} ms/frame {} + {:.1} ms render = {:.2} fps; the sequence runs at {} fps: {}",
        rendered,
        seq.spec,
        l.scene.camera.width,
        l.scene.camera.height,
        if ggx { "split sum: ggx " } else { "" },
        if ggx { ", irradiance and DFG table" } else { "" },
        if a.maps.is_some() { "read from --maps" } else if bake_on_gpu { "baked on the GPU" } else { "baked on the CPU" },
        gpu.as_ref().map_or_else(|| "the CPU".to_string(), |g| g.describe()),
        t_map / n * 1e3,
        if a.maps.is_some() { "read" } else { "bake" },
        t_render / n * 1e3,
        1.0 / per_frame,
        fps,
        if 1.0 / per_frame >= fps { "real time".to_string() } else { format!("{:.1}× slower than real time", per_frame * fps) }
    );
    Ok(())
}
