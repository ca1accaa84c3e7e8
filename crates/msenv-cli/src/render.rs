//! `msenv render`: the fast path, on the GPU or the CPU.

use crate::common::{EvalArg, LayoutArg};
use crate::scene_env::{self, SceneArgs};
use anyhow::{Result, bail};
use clap::ValueEnum;
use msenv_core::render::raster::GBuffer;
use msenv_core::render::shade::{FastModel, render_cpu};
use std::path::PathBuf;
use std::time::Instant;

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum DeviceArg {
    /// The GPU when wgpu finds one (lavapipe counts), else the CPU.
    Auto,
    Gpu,
    Cpu,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum ModelArg {
    /// kd·S(N,1) + ks·S(R,s): the prefilterable model.
    Prefiltered,
    /// Specular × (s+2)/(s+1)·max(0,N·R): towards the energy-normalised Phong model.
    Modified,
}

impl ModelArg {
    pub fn fast(self) -> FastModel {
        match self {
            ModelArg::Prefiltered => FastModel::Prefiltered,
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
}

pub fn run(a: Args) -> Result<()> {
    if a.samples != 1 && a.samples != 4 {
        bail!("--samples {}: must be 1 or 4", a.samples);
    }
    let l = scene_env::load_scene(&a.scene)?;
    let (map, _) = scene_env::map_for(&l, a.layout, a.eval)?;
    let ll = l.env.as_ref().map(|e| e.to_latlong().into_owned());
    let bg = scene_env::background(&l, ll.as_ref(), &map);
    let inputs = vec![a.scene.scene.clone(), l.env_path.clone()];
    let use_gpu = match a.device {
        DeviceArg::Cpu => None,
        DeviceArg::Gpu => Some(msenv_gpu::Gpu::new().map_err(|e| anyhow::anyhow!("--device gpu: {e}"))?),
        DeviceArg::Auto => match msenv_gpu::Gpu::new() {
            Ok(g) => Some(g),
            Err(e) => {
                eprintln!("msenv: {e}; rendering on the CPU");
                None
            }
        },
    };
    let t = Instant::now();
    let (img, device) = match &use_gpu {
        Some(gpu) => {
            let bgr = match &ll {
                Some(im) => msenv_gpu::BackgroundRef::LatLong(im),
                None => msenv_gpu::BackgroundRef::Map(map.s_max()),
            };
            let r = msenv_gpu::Renderer::new(gpu, &l.scene, map.gpu(), bgr, a.samples, a.model.fast()).map_err(|e| anyhow::anyhow!("GPU: {e}"))?;
            let img = r.render().map_err(|e| anyhow::anyhow!("GPU: {e}"))?;
            if a.time_frames > 0 {
                let dt = r.time_frames(3, a.time_frames).map_err(|e| anyhow::anyhow!("GPU: {e}"))?;
                eprintln!("msenv: frame time {:.3} ms ({:.0} fps) over {} frames, {}×{}, ×{} MSAA, {} triangles, on {}", dt * 1e3, 1.0 / dt, a.time_frames, l.scene.camera.width, l.scene.camera.height, a.samples, l.scene.triangle_count(), gpu.describe());
            }
            (img, gpu.describe())
        }
        None => {
            let img = render_cpu(&l.scene, map.lookup(), &bg, a.samples, a.model.fast());
            if a.time_frames > 0 {
                let t = Instant::now();
                for _ in 0..a.time_frames {
                    std::hint::black_box(render_cpu(&l.scene, map.lookup(), &bg, a.samples, a.model.fast()));
                }
                let dt = t.elapsed().as_secs_f64() / a.time_frames as f64;
                eprintln!("msenv: frame time {:.1} ms ({:.2} fps) over {} frames on the CPU ({} threads)", dt * 1e3, 1.0 / dt, a.time_frames, rayon::current_num_threads());
            }
            (img, format!("CPU ({} threads)", rayon::current_num_threads()))
        }
    };
    let dt = t.elapsed().as_secs_f64();
    let written = scene_env::write_outputs(&a.out, &img, l.exposure, &inputs)?;
    if let Some(dir) = &a.gbuffer {
        scene_env::write_gbuffer(dir, &GBuffer::new(&l.scene))?;
    }
    eprintln!(
        "msenv: rendered {}×{} ({} map, ×{} samples, {:?}) in {dt:.3} s on {device}, exposure {:.3} → {}",
        img.width,
        img.height,
        map.name(),
        a.samples,
        a.model,
        l.exposure,
        written.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
    );
    Ok(())
}
