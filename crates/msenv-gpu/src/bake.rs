//! The bake on the GPU (WGSL compute, `bake.wgsl`): the pyramid, then one
//! pass per cube level and one for the volume, each evaluating the truncated
//! lobe at every texel / voxel centre exactly as
//! `msenv_core::filter::eval_level` does (`Evaluation::TexelCentres`), in
//! f32 — for the Phong maps, and for the microfacet maps (GGX, Charlie and
//! Lambertian chains, the GGX volume) as `Filter::eval_kernel_cut` does,
//! the kernel read in parts over the pyramid levels. Every pass is labelled and, where the adapter has timestamp
//! queries, timed on the GPU.

use crate::{Gpu, GpuError};
use bytemuck::{Pod, Zeroable};
use msenv_core::cube_fit;
use msenv_core::dir;
use msenv_core::filter::{FilterParams, Kernel};
use msenv_core::ibl::{IblChain, IblLobe, IblVolume, RoughnessMapping, RoughnessRadius};
use msenv_core::image::Image;
use msenv_core::layout::{CubeChain, LevelMap, RadiusMap, Volume};
use std::time::Instant;

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable, Debug)]
struct LevelInfo {
    width: u32,
    height: u32,
    rgb: u32,
    cen: u32,
    rows: u32,
    cols: u32,
    _pad: [u32; 2],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable, Default)]
struct Params {
    mode: u32,
    size: u32,
    level: u32,
    radius_kind: u32,
    s: f32,
    x_min: f32,
    rho_min: f32,
    texels_per_sigma: f32,
    reach: f32,
    row_threads: u32,
    kernel: u32,
    alpha: f32,
    r_min: f32,
    _pad: [u32; 3],
}

use crate::shader::NO_CEN;
const WORKGROUP: u32 = 64;

/// One timed pass.
#[derive(Clone, Debug)]
pub struct PassTime {
    pub label: String,
    /// GPU time from timestamp queries, milliseconds; None without them.
    pub gpu_ms: Option<f64>,
}

/// What a GPU bake gives back.
pub struct GpuBaked {
    pub cube: Option<CubeChain>,
    pub volume: Option<Volume>,
    pub passes: Vec<PassTime>,
    /// Upload to read-back, wall clock, seconds.
    pub wall_s: f64,
    /// Sum of the passes' GPU times, seconds (None without timestamps).
    pub gpu_s: Option<f64>,
    /// CPU seconds spent after the read-back on the chain: the fits of
    /// its coarse levels (`cube_fit`) and, for a microfacet chain, its
    /// source level. Within `wall_s`, not within `gpu_s`.
    pub cpu_s: f64,
}

/// What a microfacet GPU bake gives back (`GpuBaker::bake_ibl`).
pub struct GpuIblBaked {
    pub chain: Option<IblChain>,
    pub volume: Option<IblVolume>,
    pub passes: Vec<PassTime>,
    /// Upload to read-back, wall clock, seconds.
    pub wall_s: f64,
    /// Sum of the passes' GPU times, seconds (None without timestamps).
    pub gpu_s: Option<f64>,
    /// CPU seconds spent after the read-back on the chain: the fits of
    /// its coarse levels (`cube_fit`) and, for a microfacet chain, its
    /// source level. Within `wall_s`, not within `gpu_s`.
    pub cpu_s: f64,
}

/// One kernel part as the GPU computes it (`GpuBaker::probe_kernel_parts`):
/// the pyramid level, the cap's cosine and the window's ramps
/// `(rise slope, rise offset, fall slope, fall offset)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GpuPart {
    pub level: usize,
    pub cut: f32,
    pub ramps: [f32; 4],
}

/// The compiled bake pipelines.
pub struct GpuBaker<'g> {
    gpu: &'g Gpu,
    layout: wgpu::BindGroupLayout,
    cube: wgpu::ComputePipeline,
    volume: wgpu::ComputePipeline,
    downsample: wgpu::ComputePipeline,
    ibl_cube: wgpu::ComputePipeline,
    ibl_volume: wgpu::ComputePipeline,
    probe: wgpu::ComputePipeline,
}

/// Which pipeline a pass runs.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Kind {
    Downsample,
    Cube,
    Volume,
    IblCube,
    IblVolume,
    Probe,
}

/// One dispatch: its label, uniforms, thread count, pipeline and output
/// buffer (an index into the bake's outputs).
struct Pass {
    label: String,
    params: Params,
    threads: u32,
    kind: Kind,
    out: Option<usize>,
}

/// The pyramid's place in the bake's buffers (see bake.wgsl).
struct PyramidLayout {
    sizes: Vec<(usize, usize)>,
    infos: Vec<LevelInfo>,
    texels: usize,
    rowtab: Vec<f32>,
    coltab: Vec<f32>,
}

impl PyramidLayout {
    fn new(width: usize, height: usize) -> Self {
        let sizes = msenv_core::pyramid::level_sizes(width, height);
        let (mut infos, mut texels, mut rowtab, mut coltab) = (vec![], 0usize, vec![], vec![]);
        for (k, &(w, h)) in sizes.iter().enumerate() {
            let n = w * h;
            let rgb = texels;
            texels += 3 * n;
            let cen = if k == 0 {
                NO_CEN as usize
            } else {
                texels += 3 * n;
                rgb + 3 * n
            };
            let rows = rowtab.len();
            for y in 0..h {
                let (st, ct) = dir::latlong_row_theta(y, h).sin_cos();
                rowtab.extend_from_slice(&[ct as f32, st as f32, dir::latlong_texel_solid_angle(y, w, h) as f32]);
            }
            let cols = coltab.len();
            for x in 0..w {
                let (sp, cp) = dir::latlong_col_phi(x, w).sin_cos();
                coltab.extend_from_slice(&[cp as f32, sp as f32]);
            }
            infos.push(LevelInfo { width: w as u32, height: h as u32, rgb: rgb as u32, cen: cen as u32, rows: rows as u32, cols: cols as u32, _pad: [0; 2] });
        }
        PyramidLayout { sizes, infos, texels, rowtab, coltab }
    }

    /// The downsampling passes that build levels 1… from level 0.
    fn passes(&self) -> Vec<Pass> {
        self.sizes
            .iter()
            .enumerate()
            .skip(1)
            .map(|(k, &(w, h))| Pass {
                label: format!("pyramid level {k} {w}×{h}"),
                params: Params { mode: 2, size: k as u32, ..Default::default() },
                threads: (w * h) as u32,
                kind: Kind::Downsample,
                out: None,
            })
            .collect()
    }

    /// The `tex` buffer's initial contents: level 0 as three planes, the
    /// rest zero (the downsampling passes fill them).
    fn initial(&self, im: &Image) -> Vec<f32> {
        let mut tex = vec![0.0f32; self.texels];
        for (c, plane) in tex[..3 * im.width * im.height].chunks_exact_mut(im.width * im.height).enumerate() {
            for (dst, p) in plane.iter_mut().zip(&im.data) {
                *dst = p[c];
            }
        }
        tex
    }
}

/// What `GpuBaker::run` gives back: each output's texels, the passes' times.
struct Ran {
    outputs: Vec<Vec<[f32; 4]>>,
    passes: Vec<PassTime>,
    gpu_s: Option<f64>,
}

impl<'g> GpuBaker<'g> {
    pub fn new(gpu: &'g Gpu) -> Result<Self, GpuError> {
        if let Some(why) = gpu.cannot_bake() {
            return Err(GpuError::Unsupported(why));
        }
        let dev = &gpu.device;
        let module = crate::shader::module(dev, "shader: bake.wgsl", include_str!("bake.wgsl"));
        let storage = |binding: u32, read_only: bool| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer { ty: wgpu::BufferBindingType::Storage { read_only }, has_dynamic_offset: false, min_binding_size: None },
            count: None,
        };
        let layout = dev.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("bind layout: bake"),
            entries: &[
                storage(0, false),
                storage(1, true),
                storage(2, true),
                storage(3, true),
                storage(4, false),
                wgpu::BindGroupLayoutEntry {
                    binding: 5,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer { ty: wgpu::BufferBindingType::Uniform, has_dynamic_offset: false, min_binding_size: None },
                    count: None,
                },
            ],
        });
        let pl = dev.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("pipeline layout: bake"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = |entry: &str| {
            dev.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(&format!("pipeline: bake {entry}")),
                layout: Some(&pl),
                module: &module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        Ok(GpuBaker {
            gpu,
            cube: pipeline("bake_cube"),
            volume: pipeline("bake_volume"),
            downsample: pipeline("downsample"),
            ibl_cube: pipeline("bake_ibl_cube"),
            ibl_volume: pipeline("bake_ibl_volume"),
            probe: pipeline("probe_parts"),
            layout,
        })
    }

    /// The source's pyramid layout, checked against the device's limits
    /// (`outputs`: what else the bake allocates, label and bytes).
    fn layout_for(&self, width: usize, height: usize, outputs: &[(&str, u64)]) -> Result<PyramidLayout, GpuError> {
        let py = PyramidLayout::new(width, height);
        let limit = self.gpu.limits.max_storage_buffer_binding_size.min(self.gpu.limits.max_buffer_size);
        let tex_bytes = (py.texels * 4) as u64;
        for &(what, bytes) in [("the source pyramid", tex_bytes)].iter().chain(outputs) {
            if bytes > limit {
                return Err(GpuError::Buffer { what: what.to_string(), need_mib: bytes as f64 / 1048576.0, limit_mib: limit as f64 / 1048576.0 });
            }
        }
        if py.texels > u32::MAX as usize / 2 {
            return Err(GpuError::Unsupported("the source is too large to index on the GPU".into()));
        }
        if py.sizes.len() > crate::shader::MAX_KERNEL_PARTS as usize {
            return Err(GpuError::Unsupported(format!("the source has {} pyramid levels; the GPU bake reads at most {}", py.sizes.len(), crate::shader::MAX_KERNEL_PARTS)));
        }
        Ok(py)
    }

    /// Uploads `tex` and the pyramid's tables, runs `passes` in one
    /// submission (each output `outs[i]` vec4s), reads the outputs back.
    fn run(&self, py: &PyramidLayout, tex: &[f32], mut passes: Vec<Pass>, outs: &[usize]) -> Result<Ran, GpuError> {
        let dev = &self.gpu.device;
        let init = |label: &str, contents: &[u8], usage: wgpu::BufferUsages| self.gpu.buffer_init(label, contents, usage);
        let tex = init("buffer: pyramid", bytemuck::cast_slice(tex), wgpu::BufferUsages::STORAGE);
        let levels = init("buffer: pyramid levels", bytemuck::cast_slice(&py.infos), wgpu::BufferUsages::STORAGE);
        let rows = init("buffer: row tables", bytemuck::cast_slice(&py.rowtab), wgpu::BufferUsages::STORAGE);
        let cols = init("buffer: column tables", bytemuck::cast_slice(&py.coltab), wgpu::BufferUsages::STORAGE);
        let dummy = dev.create_buffer(&wgpu::BufferDescriptor { label: Some("buffer: no output"), size: 16, usage: wgpu::BufferUsages::STORAGE, mapped_at_creation: false });
        let out_bufs: Vec<wgpu::Buffer> = outs
            .iter()
            .enumerate()
            .map(|(i, &count)| {
                let label = passes.iter().find(|p| p.out == Some(i)).map_or("output", |p| p.label.as_str());
                dev.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(&format!("buffer: {label}")),
                    size: (count * 16) as u64,
                    usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                    mapped_at_creation: false,
                })
            })
            .collect();
        let timestamps = self.gpu.device.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        let query = timestamps.then(|| {
            dev.create_query_set(&wgpu::QuerySetDescriptor { label: Some("queries: bake passes"), ty: wgpu::QueryType::Timestamp, count: 2 * passes.len() as u32 })
        });
        let max_groups = self.gpu.limits.max_compute_workgroups_per_dimension.max(1);
        let mut enc = dev.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("encoder: bake") });
        for (p_index, p) in passes.iter_mut().enumerate() {
            let groups = p.threads.div_ceil(WORKGROUP);
            let (gx, gy) = if groups <= max_groups { (groups, 1) } else { (max_groups, groups.div_ceil(max_groups)) };
            p.params.row_threads = gx * WORKGROUP;
            p.params.level = match p.kind {
                Kind::Volume | Kind::IblCube | Kind::IblVolume | Kind::Probe => py.sizes.len() as u32,
                Kind::Cube | Kind::Downsample => p.params.level,
            };
            let uniform = init(&format!("uniform: {}", p.label), bytemuck::bytes_of(&p.params), wgpu::BufferUsages::UNIFORM);
            let out = p.out.map_or(&dummy, |i| &out_bufs[i]);
            let bind = dev.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(&format!("bind group: {}", p.label)),
                layout: &self.layout,
                entries: &[
                    wgpu::BindGroupEntry { binding: 0, resource: tex.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 1, resource: levels.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 2, resource: rows.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 3, resource: cols.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 4, resource: out.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 5, resource: uniform.as_entire_binding() },
                ],
            });
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some(&format!("pass: {}", p.label)),
                timestamp_writes: query.as_ref().map(|q| wgpu::ComputePassTimestampWrites {
                    query_set: q,
                    beginning_of_pass_write_index: Some(2 * p_index as u32),
                    end_of_pass_write_index: Some(2 * p_index as u32 + 1),
                }),
            });
            pass.set_pipeline(match p.kind {
                Kind::Cube => &self.cube,
                Kind::Volume => &self.volume,
                Kind::Downsample => &self.downsample,
                Kind::IblCube => &self.ibl_cube,
                Kind::IblVolume => &self.ibl_volume,
                Kind::Probe => &self.probe,
            });
            pass.set_bind_group(0, &bind, &[]);
            pass.dispatch_workgroups(gx, gy, 1);
        }
        // Read-back.
        let staging: Vec<wgpu::Buffer> = out_bufs
            .iter()
            .zip(outs)
            .map(|(b, &count)| {
                let s = dev.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("readback: bake output"),
                    size: (count * 16) as u64,
                    usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                    mapped_at_creation: false,
                });
                enc.copy_buffer_to_buffer(b, 0, &s, 0, (count * 16) as u64);
                s
            })
            .collect();
        let ts = query.as_ref().map(|q| {
            let n = 2 * passes.len() as u64;
            let resolve = dev.create_buffer(&wgpu::BufferDescriptor {
                label: Some("buffer: timestamps"),
                size: 8 * n,
                usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            });
            let read = dev.create_buffer(&wgpu::BufferDescriptor {
                label: Some("readback: timestamps"),
                size: 8 * n,
                usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                mapped_at_creation: false,
            });
            enc.resolve_query_set(q, 0..n as u32, &resolve, 0);
            enc.copy_buffer_to_buffer(&resolve, 0, &read, 0, 8 * n);
            read
        });
        self.gpu.queue.submit([enc.finish()]);
        let read = |buf: &wgpu::Buffer| crate::readback::read_buffer(self.gpu, buf);
        let mut outputs = vec![];
        for s in &staging {
            let bytes = read(s)?;
            let f: &[f32] = bytemuck::cast_slice(&bytes);
            outputs.push(f.chunks_exact(4).map(|c| [c[0], c[1], c[2], c[3]]).collect());
        }
        let mut times = vec![];
        let mut gpu_s = None;
        if let Some(rb) = &ts {
            let bytes = read(rb)?;
            let t: &[u64] = bytemuck::cast_slice(&bytes);
            let period = self.gpu.queue.get_timestamp_period() as f64;
            let mut total = 0.0;
            for (i, p) in passes.iter().enumerate() {
                let ms = t[2 * i + 1].saturating_sub(t[2 * i]) as f64 * period * 1e-6;
                total += ms;
                times.push(PassTime { label: p.label.clone(), gpu_ms: Some(ms) });
            }
            gpu_s = Some(total * 1e-3);
        } else {
            times = passes.iter().map(|p| PassTime { label: p.label.clone(), gpu_ms: None }).collect();
        }
        Ok(Ran { outputs, passes: times, gpu_s })
    }

    /// Bakes the lat-long `im` (already sanitised) into the requested
    /// layouts with the CPU bake's parameters (`energy_dropped` as
    /// `Filter::new` chooses it).
    pub fn bake(
        &self,
        im: &Image,
        params: FilterParams,
        energy_dropped: f64,
        cube: Option<(usize, LevelMap)>,
        volume: Option<(usize, RadiusMap)>,
    ) -> Result<GpuBaked, GpuError> {
        // A device lost since the last bake: say so before building anything.
        self.gpu.check()?;
        let t0 = Instant::now();
        let vol_bytes = volume.map_or(0, |(n, _)| (n * n * n * 16) as u64);
        // Level 0's output, or its field where even level 0 is fitted.
        let cube_bytes = cube.map_or(0, |(n, _)| (6 * cube_fit::field_size(n).unwrap_or(n).pow(2) * 16) as u64);
        let py = self.layout_for(im.width, im.height, &[("the volume", vol_bytes), ("cube level 0", cube_bytes)])?;
        let heights: Vec<usize> = py.sizes.iter().map(|&(_, h)| h).collect();
        let mut passes = py.passes();
        let mut outs = vec![];
        if let Some((size, map)) = cube {
            for k in 0..map.levels {
                let n = (size >> k).max(1);
                // A level the chain stores fitted (`cube_fit`) is baked at
                // its field's size here and fitted on the CPU after.
                let m = cube_fit::field_size(n).unwrap_or(n);
                let s = map.shininess(k);
                let lvl = msenv_core::filter::level_for(heights.iter().copied(), params.texels_per_sigma, s);
                let x_min = msenv_core::lobe::truncation_cos(s, energy_dropped);
                outs.push(6 * m * m);
                passes.push(Pass {
                    label: if m == n { format!("cube level {k} {n}² s={s:.3}") } else { format!("cube level {k} {n}² s={s:.3} (its field, {m}²)") },
                    params: Params { mode: 0, size: m as u32, level: lvl as u32, s: s as f32, x_min: x_min as f32, ..Default::default() },
                    threads: (6 * m * m) as u32,
                    kind: Kind::Cube,
                    out: Some(outs.len() - 1),
                });
            }
        }
        if let Some((n, map)) = volume {
            outs.push(n * n * n);
            passes.push(Pass {
                label: format!("volume {n}³"),
                params: Params {
                    mode: 1,
                    size: n as u32,
                    radius_kind: map.kind.code(),
                    s: map.s_max as f32,
                    x_min: energy_dropped as f32,
                    rho_min: map.rho_min as f32,
                    texels_per_sigma: params.texels_per_sigma as f32,
                    reach: Volume::field_reach(n) as f32,
                    ..Default::default()
                },
                threads: (n * n * n) as u32,
                kind: Kind::Volume,
                out: Some(outs.len() - 1),
            });
        }
        let ran = self.run(&py, &py.initial(im), passes, &outs)?;
        let mut data = ran.outputs.into_iter().map(|o| o.into_iter().map(|c| [c[0], c[1], c[2]]).collect::<Vec<_>>());
        let t_cpu = Instant::now();
        let cube = cube.map(|(size, map)| CubeChain { size, map, levels: (0..map.levels).map(|k| stored_level((size >> k).max(1), data.next().unwrap_or_default())).collect() });
        let volume = volume.map(|(size, map)| {
            // The same sharpening for the fetch as the CPU bake's, on the CPU.
            let mut data = data.next().unwrap_or_default();
            Volume::sharpen_for_trilinear(&mut data, size, msenv_core::layout::SHARPEN);
            Volume { size, map, data }
        });
        let cpu_s = t_cpu.elapsed().as_secs_f64();
        Ok(GpuBaked { cube, volume, passes: ran.passes, wall_s: t0.elapsed().as_secs_f64(), gpu_s: ran.gpu_s, cpu_s })
    }

    /// Bakes the microfacet maps of `im` (already sanitised) at texel
    /// centres, as `IblChain::bake` and `IblVolume::bake` do with
    /// `Evaluation::TexelCentres` (the reference evaluation), in f32:
    /// the chain of `lobe` (`chain`: face size, roughness mapping,
    /// levels) and the GGX volume (`volume`: side, roughness ↔ radius).
    /// Each level's kernel comes from `IblChain::level_kernel`; a level at
    /// `r = 0` is the source itself, resampled on the CPU
    /// (`IblChain::source_level`: a bicubic read per texel, no filter). A
    /// level the chain stores fitted to the fetch (`cube_fit`, faces up to
    /// `cube_fit::FIT_FACE`) is computed at its field's size and fitted on
    /// the CPU, as the CPU bake does (`bake`'s Phong chain alike).
    /// `energy_dropped` is the truncation's ε (`Filter::energy_dropped_for`):
    /// Charlie's and Lambert's caps drop it, GGX is read whole.
    pub fn bake_ibl(
        &self,
        im: &Image,
        params: FilterParams,
        energy_dropped: f64,
        lobe: IblLobe,
        chain: Option<(usize, RoughnessMapping, usize)>,
        volume: Option<(usize, RoughnessRadius)>,
    ) -> Result<GpuIblBaked, GpuError> {
        self.gpu.check()?;
        let t0 = Instant::now();
        if let Some((size, _, levels)) = chain {
            IblChain::check(size, lobe, levels).map_err(|e| GpuError::Unsupported(e.to_string()))?;
        }
        if let Some((n, _)) = volume {
            IblVolume::check(n, lobe).map_err(|e| GpuError::Unsupported(e.to_string()))?;
        }
        let vol_bytes = volume.map_or(0, |(n, _)| (n * n * n * 16) as u64);
        // The largest chain level the GPU computes (level 0 of a GGX or
        // Charlie chain is the source, resampled on the CPU).
        let first_gpu_level = chain.and_then(|(_, mapping, levels)| (0..levels).find(|&k| IblChain::level_kernel(lobe, mapping, k, levels).is_some()));
        let cube_label = format!("cube level {}", first_gpu_level.unwrap_or(0));
        let cube_bytes = chain.zip(first_gpu_level).map_or(0, |((n, _, _), k)| {
            let n = (n >> k).max(1);
            (6 * cube_fit::field_size(n).unwrap_or(n).pow(2) * 16) as u64
        });
        let py = self.layout_for(im.width, im.height, &[("the volume", vol_bytes), (cube_label.as_str(), cube_bytes)])?;
        let mut passes = py.passes();
        let mut outs = vec![];
        // Per chain level: the GPU output it reads, or None (the source).
        let mut chain_levels = vec![];
        if let Some((size, mapping, levels)) = chain {
            for k in 0..levels {
                let n = (size >> k).max(1);
                let Some(kernel) = IblChain::level_kernel(lobe, mapping, k, levels) else {
                    chain_levels.push(None);
                    continue;
                };
                let x_min = kernel.truncation_cos(energy_dropped);
                // Fitted levels: their field here, the fit on the CPU after.
                let m = cube_fit::field_size(n).unwrap_or(n);
                outs.push(6 * m * m);
                chain_levels.push(Some(outs.len() - 1));
                let label = match lobe {
                    IblLobe::Lambertian => format!("lambertian level {k} {n}²"),
                    _ => format!("{} level {k} {n}² r={:.3}", lobe.name(), mapping.roughness(k, levels)),
                };
                passes.push(Pass {
                    label: if m == n { label } else { format!("{label} (its field, {m}²)") },
                    params: Params {
                        mode: 3,
                        size: m as u32,
                        kernel: kernel.code(),
                        alpha: kernel.alpha().unwrap_or(1.0) as f32,
                        x_min: x_min as f32,
                        texels_per_sigma: params.texels_per_sigma as f32,
                        ..Default::default()
                    },
                    threads: (6 * m * m) as u32,
                    kind: Kind::IblCube,
                    out: Some(outs.len() - 1),
                });
            }
        }
        let volume_out = volume.map(|(n, radius)| {
            outs.push(n * n * n);
            passes.push(Pass {
                label: format!("{} volume {n}³", lobe.name()),
                params: Params {
                    mode: 4,
                    size: n as u32,
                    radius_kind: radius.kind.code(),
                    rho_min: radius.rho_min as f32,
                    r_min: radius.r_min as f32,
                    texels_per_sigma: params.texels_per_sigma as f32,
                    reach: Volume::field_reach(n) as f32,
                    kernel: Kernel::CODE_GGX,
                    ..Default::default()
                },
                threads: (n * n * n) as u32,
                kind: Kind::IblVolume,
                out: Some(outs.len() - 1),
            });
            outs.len() - 1
        });
        let ran = self.run(&py, &py.initial(im), passes, &outs)?;
        let mut outputs: Vec<Option<Vec<[f32; 3]>>> = ran.outputs.into_iter().map(|o| Some(o.into_iter().map(|c| [c[0], c[1], c[2]]).collect())).collect();
        let t_cpu = Instant::now();
        let chain = chain.map(|(size, mapping, levels)| {
            let data = chain_levels
                .iter()
                .enumerate()
                .map(|(k, out)| match out {
                    Some(i) => stored_level((size >> k).max(1), outputs[*i].take().unwrap_or_default()),
                    None => IblChain::source_level(im, (size >> k).max(1)),
                })
                .collect();
            debug_assert_eq!(chain_levels.len(), levels);
            IblChain { size, lobe, mapping, levels: data }
        });
        let volume = volume.map(|(size, radius)| {
            // The same sharpening for the fetch as `IblVolume::bake`'s, on the CPU.
            let mut data = volume_out.and_then(|i| outputs[i].take()).unwrap_or_default();
            Volume::sharpen_for_trilinear(&mut data, size, msenv_core::ibl::GGX_VOLUME_SHARPEN);
            IblVolume { size, lobe, radius, data }
        });
        let cpu_s = t_cpu.elapsed().as_secs_f64();
        Ok(GpuIblBaked { chain, volume, passes: ran.passes, wall_s: t0.elapsed().as_secs_f64(), gpu_s: ran.gpu_s, cpu_s })
    }

    /// The kernel parts (`Filter::kernel_parts`) as `bake.wgsl` computes
    /// them, for a `width`×`height` source, kernel `code` at each α of
    /// `alphas`, cap `x_min`: what the tests check against the Rust.
    pub fn probe_kernel_parts(&self, width: usize, height: usize, params: FilterParams, code: u32, x_min: f64, alphas: &[f32]) -> Result<Vec<Vec<GpuPart>>, GpuError> {
        self.gpu.check()?;
        let stride = 1 + 2 * crate::shader::MAX_KERNEL_PARTS as usize;
        // The probe reads the levels' sizes only: `tex` holds the α values.
        let py = PyramidLayout::new(width, height);
        if py.sizes.len() > crate::shader::MAX_KERNEL_PARTS as usize {
            return Err(GpuError::Unsupported(format!("{} pyramid levels: the GPU reads at most {}", py.sizes.len(), crate::shader::MAX_KERNEL_PARTS)));
        }
        let pass = Pass {
            label: "kernel parts probe".into(),
            params: Params { mode: 5, size: alphas.len() as u32, kernel: code, x_min: x_min as f32, texels_per_sigma: params.texels_per_sigma as f32, ..Default::default() },
            threads: alphas.len() as u32,
            kind: Kind::Probe,
            out: Some(0),
        };
        // `tex` holds the α values (a storage buffer may not be empty).
        let mut tex = alphas.to_vec();
        tex.resize(alphas.len().max(4), 0.0);
        let ran = self.run(&py, &tex, vec![pass], &[alphas.len() * stride])?;
        let out = &ran.outputs[0];
        Ok((0..alphas.len())
            .map(|i| {
                let o = &out[i * stride..(i + 1) * stride];
                (0..o[0][0] as usize)
                    .map(|p| GpuPart { level: o[1 + 2 * p][0] as usize, cut: o[1 + 2 * p][1], ramps: o[2 + 2 * p] })
                    .collect()
            })
            .collect())
    }
}

/// A chain level as the CPU bake stores it, from what the GPU computed:
/// the fit (`cube_fit::fit_from_field`) of a level the chain stores
/// fitted, else the texels themselves. An output of the wrong length (a
/// failed readback's empty one) is passed through.
fn stored_level(n: usize, out: Vec<[f32; 3]>) -> Vec<[f32; 3]> {
    match cube_fit::field_size(n) {
        Some(m) if out.len() == 6 * m * m => cube_fit::fit_from_field(n, &out),
        _ => out,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{offset_of, size_of};

    /// The storage and uniform structs the bake writes are laid out as
    /// bake.wgsl reads them.
    #[test]
    fn buffer_layouts_match_bake_wgsl() {
        let body = include_str!("bake.wgsl");
        crate::shader::tests::assert_same_layout(
            body,
            "LevelInfo",
            size_of::<LevelInfo>(),
            &[
                ("width", offset_of!(LevelInfo, width)),
                ("height", offset_of!(LevelInfo, height)),
                ("rgb", offset_of!(LevelInfo, rgb)),
                ("cen", offset_of!(LevelInfo, cen)),
                ("rows", offset_of!(LevelInfo, rows)),
                ("cols", offset_of!(LevelInfo, cols)),
            ],
        );
        crate::shader::tests::assert_same_layout(
            body,
            "Params",
            size_of::<Params>(),
            &[
                ("mode", offset_of!(Params, mode)),
                ("size", offset_of!(Params, size)),
                ("level", offset_of!(Params, level)),
                ("radius_kind", offset_of!(Params, radius_kind)),
                ("s", offset_of!(Params, s)),
                ("x_min", offset_of!(Params, x_min)),
                ("rho_min", offset_of!(Params, rho_min)),
                ("texels_per_sigma", offset_of!(Params, texels_per_sigma)),
                ("reach", offset_of!(Params, reach)),
                ("row_threads", offset_of!(Params, row_threads)),
                ("kernel", offset_of!(Params, kernel)),
                ("alpha", offset_of!(Params, alpha)),
                ("r_min", offset_of!(Params, r_min)),
            ],
        );
    }
}
