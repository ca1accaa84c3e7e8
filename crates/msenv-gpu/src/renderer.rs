//! The renderer: a scene and a map on the GPU, drawn offscreen — the fast
//! path `kd·S(N,1) + ks·S(R,s)`, or the GGX split sum for glTF
//! metallic-roughness (render.wgsl), exactly what `msenv_core::render::shade`
//! and `render::split_sum` do on the CPU.

use crate::readback::read_buffer;
use crate::upload::{BackgroundRef, MapRef, SplitSumRef, background_view, float_texture, map_textures, one_texel, model_textures, sharp_texture};
use msenv_core::sharp::SharpLadder;
use crate::{Gpu, GpuError};
use bytemuck::{Pod, Zeroable};
use msenv_core::image::Image;
use msenv_core::render::material::{Colour, Material, ShininessSource, Texture};
use msenv_core::render::scene::Scene;
use msenv_core::ibl::IblChain;
use msenv_core::render::shade::FastModel;
use msenv_core::render::split_sum::{CODE_SPLIT_SUM, DfgTable};
use std::time::Instant;

/// Colour target format: multisample-capable and resolvable everywhere.
pub const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Globals {
    view_proj: [[f32; 4]; 4],
    env_rot: [[f32; 4]; 4],
    eye: [f32; 4],
    forward: [f32; 4],
    ray_right: [f32; 4],
    ray_up: [f32; 4],
    viewport: [f32; 4],
    mode: [u32; 4],
    map: [f32; 4],
    /// The sharp ladder: (r_first, r_top, layers, 0); r_top 0 for none.
    sharp: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct MaterialU {
    kd: [f32; 4],
    ks: [f32; 4],
    shin: [f32; 4],
    flags: [u32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Vertex {
    pos: [f32; 3],
    nrm: [f32; 3],
    uv: [f32; 2],
}

struct GpuObject {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    count: u32,
    bind: wgpu::BindGroup,
    material: wgpu::Buffer,
}

/// A scene and a map uploaded to the GPU, ready to draw frames.
pub struct Renderer<'g> {
    gpu: &'g Gpu,
    width: u32,
    height: u32,
    samples: u32,
    objects: Vec<GpuObject>,
    globals: Globals,
    globals_buf: wgpu::Buffer,
    globals_layout: wgpu::BindGroupLayout,
    globals_bind: wgpu::BindGroup,
    sampler: wgpu::Sampler,
    /// The map's volume view, cube view, the lat-long background view, and
    /// the model's: the split sum's irradiance cube and DFG table, or a
    /// stand-in cube and the horizon table for the Phong models.
    /// Bindings 1, 2, 4, 5, 6, 7 and 8 (the sharp ladder).
    views: [wgpu::TextureView; 7],
    /// Whether views 4 and 5 hold the horizon table (uploaded for the
    /// first render with a Phong or modified model).
    horizon: bool,
    background: wgpu::RenderPipeline,
    object_pipeline: wgpu::RenderPipeline,
    targets: Targets,
}

/// The render targets, recreated on resize.
struct Targets {
    color: wgpu::TextureView,
    resolve: Option<wgpu::Texture>,
    color_tex: wgpu::Texture,
    depth: wgpu::TextureView,
}

impl Targets {
    fn new(dev: &wgpu::Device, w: u32, h: u32, samples: u32) -> Targets {
        let extent = wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 };
        let sampled = wgpu::TextureUsages::COPY_SRC | wgpu::TextureUsages::TEXTURE_BINDING;
        let color_tex = dev.create_texture(&wgpu::TextureDescriptor {
            label: Some("target: colour"),
            size: extent,
            mip_level_count: 1,
            sample_count: samples,
            dimension: wgpu::TextureDimension::D2,
            format: COLOR_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | if samples == 1 { sampled } else { wgpu::TextureUsages::empty() },
            view_formats: &[],
        });
        let resolve = (samples > 1).then(|| {
            dev.create_texture(&wgpu::TextureDescriptor {
                label: Some("target: resolved colour"),
                size: extent,
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: COLOR_FORMAT,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT | sampled,
                view_formats: &[],
            })
        });
        let depth = dev
            .create_texture(&wgpu::TextureDescriptor {
                label: Some("target: depth"),
                size: extent,
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format: DEPTH_FORMAT,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                view_formats: &[],
            })
            .create_view(&Default::default());
        let color = color_tex.create_view(&Default::default());
        Targets { color, resolve, color_tex, depth }
    }

    /// The single-sample linear colour the frame ends in.
    fn output(&self) -> &wgpu::Texture {
        self.resolve.as_ref().unwrap_or(&self.color_tex)
    }
}

/// The camera part of the globals.
fn view_globals(scene: &Scene, g: &mut Globals) {
    let cam = &scene.camera;
    let (r, u, f) = cam.basis();
    let (ray_right, ray_up) = match cam.projection {
        msenv_core::render::scene::Projection::Perspective { fov_y_deg } => {
            let t = (0.5 * fov_y_deg.to_radians()).tan();
            (r * t * cam.aspect(), u * t)
        }
        _ => (r, u),
    };
    let rot = scene.env_from_world();
    g.env_rot = [
        [rot.x_axis.x as f32, rot.x_axis.y as f32, rot.x_axis.z as f32, 0.0],
        [rot.y_axis.x as f32, rot.y_axis.y as f32, rot.y_axis.z as f32, 0.0],
        [rot.z_axis.x as f32, rot.z_axis.y as f32, rot.z_axis.z as f32, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ];
    g.view_proj = scene.view_proj().to_cols_array_2d();
    g.eye = [cam.position.x, cam.position.y, cam.position.z, if cam.is_orthographic() { 1.0 } else { 0.0 }];
    g.forward = f.extend(0.0).to_array();
    g.ray_right = ray_right.extend(0.0).to_array();
    g.ray_up = ray_up.extend(0.0).to_array();
    g.viewport = [cam.width as f32, cam.height as f32, 0.0, 0.0];
}


fn globals_bind_group(dev: &wgpu::Device, layout: &wgpu::BindGroupLayout, buf: &wgpu::Buffer, views: &[wgpu::TextureView; 7], sampler: &wgpu::Sampler) -> wgpu::BindGroup {
    dev.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("bind: globals + map"),
        layout,
        entries: &[
            wgpu::BindGroupEntry { binding: 0, resource: buf.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(&views[0]) },
            wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::TextureView(&views[1]) },
            wgpu::BindGroupEntry { binding: 3, resource: wgpu::BindingResource::Sampler(sampler) },
            wgpu::BindGroupEntry { binding: 4, resource: wgpu::BindingResource::TextureView(&views[2]) },
            wgpu::BindGroupEntry { binding: 5, resource: wgpu::BindingResource::TextureView(&views[3]) },
            wgpu::BindGroupEntry { binding: 6, resource: wgpu::BindingResource::TextureView(&views[4]) },
            wgpu::BindGroupEntry { binding: 7, resource: wgpu::BindingResource::TextureView(&views[5]) },
            wgpu::BindGroupEntry { binding: 8, resource: wgpu::BindingResource::TextureView(&views[6]) },
        ],
    })
}

/// Checks the device can hold a sharp ladder's layered texture.
fn need_sharp(l: &wgpu::Limits, ladder: &SharpLadder) -> Result<(), GpuError> {
    let (w, h) = ladder.layers.first().map_or((1, 1), |im| (im.width, im.height));
    let layers = ladder.layers.len() as u32;
    if w.max(h) as u32 > l.max_texture_dimension_2d {
        return Err(GpuError::Limit { what: "max_texture_dimension_2d", have: l.max_texture_dimension_2d as u64, want: w.max(h) as u64 });
    }
    if layers > l.max_texture_array_layers {
        return Err(GpuError::Limit { what: "max_texture_array_layers", have: l.max_texture_array_layers as u64, want: layers as u64 });
    }
    Ok(())
}

impl<'g> Renderer<'g> {
    /// Checks the device can hold this job, then uploads everything: a
    /// Phong map (volume or cube, indexed by shininess) shaded with `model`.
    pub fn new(gpu: &'g Gpu, scene: &Scene, map: MapRef, background: BackgroundRef, samples: u32, model: FastModel) -> Result<Self, GpuError> {
        if map.is_ggx() {
            return Err(GpuError::Unsupported("a GGX map is indexed by roughness: render it with Renderer::new_split_sum".into()));
        }
        Self::build(gpu, scene, map, None, None, background, samples, model.code())
    }

    /// A `brdf = "ggx"` scene shaded by the split sum
    /// (`msenv_core::render::split_sum`): the GGX map, the irradiance cube
    /// and the DFG table.
    pub fn new_split_sum(gpu: &'g Gpu, scene: &Scene, maps: SplitSumRef, background: BackgroundRef, samples: u32) -> Result<Self, GpuError> {
        if !maps.specular.is_ggx() {
            return Err(GpuError::Unsupported("the split sum reads a GGX map indexed by roughness, not a Phong map".into()));
        }
        Self::build(gpu, scene, maps.specular, Some((maps.irradiance, maps.dfg)), maps.sharp, background, samples, CODE_SPLIT_SUM)
    }

    #[allow(clippy::too_many_arguments)]
    fn build(gpu: &'g Gpu, scene: &Scene, map: MapRef, split_sum: Option<(&IblChain, &DfgTable)>, sharp: Option<&SharpLadder>, background: BackgroundRef, samples: u32, model_code: u32) -> Result<Self, GpuError> {
        if split_sum.is_some() && matches!(background, BackgroundRef::Map(_)) {
            return Err(GpuError::Unsupported("the split sum shows the panorama behind the objects; a GGX map indexed by roughness cannot stand in for it".into()));
        }
        let dev = &gpu.device;
        let cam = &scene.camera;
        let (w, h) = (cam.width as u32, cam.height as u32);
        let l = &gpu.limits;
        let need = |what: &'static str, have: u32, want: u32| {
            if want > have { Err(GpuError::Limit { what, have: have as u64, want: want as u64 }) } else { Ok(()) }
        };
        need("max_texture_dimension_2d", l.max_texture_dimension_2d, w.max(h))?;
        if let BackgroundRef::LatLong(im) = background {
            need("max_texture_dimension_2d", l.max_texture_dimension_2d, im.width.max(im.height) as u32)?;
        }
        match map.side() {
            (n, true) => need("max_texture_dimension_3d", l.max_texture_dimension_3d, n)?,
            (n, false) => need("max_texture_dimension_2d", l.max_texture_dimension_2d, n)?,
        }
        if let Some((_, dfg)) = split_sum {
            need("max_texture_dimension_2d", l.max_texture_dimension_2d, dfg.size as u32)?;
        }
        if let (Some(ladder), false) = (sharp, map.is_cube()) {
            need_sharp(l, ladder)?;
        }
        // The split sum's irradiance is a cube map too.
        if let (true, Some(why)) = (map.is_cube() || split_sum.is_some(), gpu.cannot_render_cube()) {
            return Err(GpuError::Unsupported(why));
        }
        let samples = if samples >= 4 { 4 } else { 1 };

        // Map textures (f16: filterable on every device).
        let (vol_view, cube_view, mode_x, map_params, rho_kind) = map_textures(gpu, map);
        let float_tex = |label: &str, im_w: usize, im_h: usize, data: &[[f32; 3]]| float_texture(gpu, label, im_w, im_h, data);
        let (latlong_view, bg_mode, bg_s) = background_view(gpu, background);
        let horizon = model_code == FastModel::CODE_PHONG || model_code == FastModel::CODE_MODIFIED;
        let [irradiance_view, table_view, table2_view] = model_textures(gpu, split_sum, horizon);
        let (sharp_view, sharp_params) = sharp_texture(gpu, sharp.filter(|_| map.is_ggx() && !map.is_cube()));
        // The background's shininess when it reads the map (g.map.w).
        let mut map_params = map_params;
        map_params[3] = bg_s as f32;

        let sampler = dev.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("map: trilinear clamp"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            address_mode_w: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            ..Default::default()
        });

        let mut globals = Globals::zeroed();
        view_globals(scene, &mut globals);
        globals.mode = [mode_x, rho_kind, model_code, bg_mode];
        globals.map = map_params;
        globals.sharp = sharp_params;
        let globals_buf = gpu.buffer_init("globals", bytemuck::bytes_of(&globals), wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST);

        let shader = crate::shader::module(dev, "shader: render.wgsl", include_str!("render.wgsl"));
        let tex_entry = |binding: u32, dim: wgpu::TextureViewDimension, filterable: bool| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Float { filterable },
                view_dimension: dim,
                multisampled: false,
            },
            count: None,
        };
        let uniform_entry = |binding: u32| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Buffer { ty: wgpu::BufferBindingType::Uniform, has_dynamic_offset: false, min_binding_size: None },
            count: None,
        };
        let layout0 = dev.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("bind layout: globals + map"),
            entries: &[
                uniform_entry(0),
                tex_entry(1, wgpu::TextureViewDimension::D3, true),
                tex_entry(2, wgpu::TextureViewDimension::Cube, true),
                wgpu::BindGroupLayoutEntry {
                    binding: 3,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
                tex_entry(4, wgpu::TextureViewDimension::D2, false),
                tex_entry(5, wgpu::TextureViewDimension::Cube, true),
                tex_entry(6, wgpu::TextureViewDimension::D2, false),
                tex_entry(7, wgpu::TextureViewDimension::D2, false),
                tex_entry(8, wgpu::TextureViewDimension::D2Array, false),
            ],
        });
        let layout1 = dev.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("bind layout: material"),
            entries: &[
                uniform_entry(0),
                tex_entry(1, wgpu::TextureViewDimension::D2, false),
                tex_entry(2, wgpu::TextureViewDimension::D2, false),
                tex_entry(3, wgpu::TextureViewDimension::D2, false),
            ],
        });
        let views = [vol_view, cube_view, latlong_view, irradiance_view, table_view, table2_view, sharp_view];
        let globals_bind = globals_bind_group(dev, &layout0, &globals_buf, &views, &sampler);

        let mut objects = vec![];
        for (oi, o) in scene.objects.iter().enumerate() {
            let m = &o.mesh;
            let verts: Vec<Vertex> = (0..m.positions.len())
                .map(|i| Vertex {
                    pos: m.positions[i].to_array(),
                    nrm: m.normals.get(i).map_or([0.0, 1.0, 0.0], |n| n.to_array()),
                    uv: m.uvs.get(i).map_or([0.0, 0.0], |t| t.to_array()),
                })
                .collect();
            let idx: Vec<u32> = m.indices.iter().flatten().copied().collect();
            let vertices = gpu.buffer_init(&format!("object {oi}: vertices"), bytemuck::cast_slice(&verts), wgpu::BufferUsages::VERTEX);
            let indices = gpu.buffer_init(&format!("object {oi}: indices"), bytemuck::cast_slice(&idx), wgpu::BufferUsages::INDEX);
            let (mu, kd_t, ks_t, s_t) = material_uniform(&o.material);
            for t in [&kd_t, &ks_t, &s_t] {
                need("max_texture_dimension_2d", l.max_texture_dimension_2d, t.width.max(t.height) as u32)?;
            }
            let mbuf = gpu.buffer_init(&format!("object {oi}: material"), bytemuck::bytes_of(&mu), wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST);
            let kd_v = float_tex(&format!("object {oi}: kd texture"), kd_t.width, kd_t.height, &kd_t.data);
            let ks_v = float_tex(&format!("object {oi}: ks texture"), ks_t.width, ks_t.height, &ks_t.data);
            let s_v = float_tex(&format!("object {oi}: shininess texture"), s_t.width, s_t.height, &s_t.data);
            let bind = dev.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(&format!("bind: object {oi} material")),
                layout: &layout1,
                entries: &[
                    wgpu::BindGroupEntry { binding: 0, resource: mbuf.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(&kd_v) },
                    wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::TextureView(&ks_v) },
                    wgpu::BindGroupEntry { binding: 3, resource: wgpu::BindingResource::TextureView(&s_v) },
                ],
            });
            objects.push(GpuObject { vertices, indices, count: idx.len() as u32, bind, material: mbuf });
        }

        let pl_bg = dev.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("pipeline layout: background"),
            bind_group_layouts: &[Some(&layout0)],
            immediate_size: 0,
        });
        let pl_obj = dev.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("pipeline layout: objects"),
            bind_group_layouts: &[Some(&layout0), Some(&layout1)],
            immediate_size: 0,
        });
        let ms = wgpu::MultisampleState { count: samples, mask: !0, alpha_to_coverage_enabled: false };
        let target = [Some(wgpu::ColorTargetState { format: COLOR_FORMAT, blend: None, write_mask: wgpu::ColorWrites::ALL })];
        let background = dev.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("pipeline: background"),
            layout: Some(&pl_bg),
            vertex: wgpu::VertexState { module: &shader, entry_point: Some("vs_background"), compilation_options: Default::default(), buffers: &[] },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(false),
                depth_compare: Some(wgpu::CompareFunction::Always),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: ms,
            fragment: Some(wgpu::FragmentState { module: &shader, entry_point: Some("fs_background"), compilation_options: Default::default(), targets: &target }),
            multiview_mask: None,
            cache: None,
        });
        let object_pipeline = dev.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("pipeline: objects"),
            layout: Some(&pl_obj),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_object"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<Vertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2],
                })],
            },
            primitive: wgpu::PrimitiveState { cull_mode: None, ..Default::default() },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: ms,
            fragment: Some(wgpu::FragmentState { module: &shader, entry_point: Some("fs_object"), compilation_options: Default::default(), targets: &target }),
            multiview_mask: None,
            cache: None,
        });

        let targets = Targets::new(dev, w, h, samples);
        Ok(Renderer {
            gpu,
            width: w,
            height: h,
            samples,
            objects,
            globals,
            globals_buf,
            globals_layout: layout0,
            globals_bind,
            sampler,
            views,
            horizon,
            background,
            object_pipeline,
            targets,
        })
    }

    /// Moves the camera, the environment rotation (and the image size, which
    /// recreates the targets) to the scene's.
    pub fn set_view(&mut self, scene: &Scene) -> Result<(), GpuError> {
        let (w, h) = (scene.camera.width as u32, scene.camera.height as u32);
        if w == 0 || h == 0 || w.max(h) > self.gpu.limits.max_texture_dimension_2d {
            return Err(GpuError::Limit { what: "max_texture_dimension_2d", have: self.gpu.limits.max_texture_dimension_2d as u64, want: w.max(h) as u64 });
        }
        if (w, h) != (self.width, self.height) {
            self.targets = Targets::new(&self.gpu.device, w, h, self.samples);
            (self.width, self.height) = (w, h);
        }
        view_globals(scene, &mut self.globals);
        self.gpu.queue.write_buffer(&self.globals_buf, 0, bytemuck::bytes_of(&self.globals));
        Ok(())
    }

    /// Rewrites the objects' material constants (kd, ks, shininess and which
    /// of them come from textures). Textures are the ones uploaded at
    /// creation: a material may switch between its texture and constants.
    pub fn set_materials(&self, scene: &Scene) {
        for (o, so) in self.objects.iter().zip(&scene.objects) {
            let (mu, ..) = material_uniform(&so.material);
            self.gpu.queue.write_buffer(&o.material, 0, bytemuck::bytes_of(&mu));
        }
    }

    /// Switches between the Phong models (the map and its tables stay; a
    /// split-sum render keeps the split sum).
    pub fn set_model(&mut self, model: FastModel) -> Result<(), GpuError> {
        if self.is_split_sum() {
            return Err(GpuError::Unsupported("a split-sum render has no Phong model to switch to".into()));
        }
        if model != FastModel::Prefiltered && !self.horizon {
            // First use of a table model: upload the horizon table.
            let [irr, table, table2] = model_textures(self.gpu, None, true);
            (self.views[3], self.views[4], self.views[5]) = (irr, table, table2);
            self.horizon = true;
            self.globals_bind = globals_bind_group(&self.gpu.device, &self.globals_layout, &self.globals_buf, &self.views, &self.sampler);
        }
        if self.globals.mode[2] != model.code() {
            self.globals.mode[2] = model.code();
            self.gpu.queue.write_buffer(&self.globals_buf, 0, bytemuck::bytes_of(&self.globals));
        }
        Ok(())
    }

    /// Whether this render shades the split sum (`new_split_sum`).
    pub fn is_split_sum(&self) -> bool {
        self.globals.mode[2] == CODE_SPLIT_SUM
    }

    /// Replaces a split-sum render's three maps (a new environment): the
    /// GGX map, the irradiance cube and the DFG table, and the background
    /// when given.
    pub fn set_split_sum(&mut self, maps: SplitSumRef, background: Option<BackgroundRef>) -> Result<(), GpuError> {
        if !self.is_split_sum() || !maps.specular.is_ggx() {
            return Err(GpuError::Unsupported("set_split_sum replaces a split-sum render's GGX maps".into()));
        }
        // Checked before anything is replaced: a failure leaves the render as it was.
        if let (Some(ladder), false) = (maps.sharp, maps.specular.is_cube()) {
            need_sharp(&self.gpu.limits, ladder)?;
        }
        let [irr, table, table2] = model_textures(self.gpu, Some((maps.irradiance, maps.dfg)), false);
        let old = [std::mem::replace(&mut self.views[3], irr), std::mem::replace(&mut self.views[4], table), std::mem::replace(&mut self.views[5], table2)];
        let r = self.set_map(maps.specular, background);
        if r.is_err() {
            // Nothing changed: the old views back.
            let [a, b, c] = old;
            (self.views[3], self.views[4], self.views[5]) = (a, b, c);
            return r;
        }
        // set_map left no ladder; this map's, for a volume.
        if let (Some(ladder), false) = (maps.sharp, maps.specular.is_cube()) {
            let (view, params) = sharp_texture(self.gpu, Some(ladder));
            self.views[6] = view;
            self.globals.sharp = params;
            self.gpu.queue.write_buffer(&self.globals_buf, 0, bytemuck::bytes_of(&self.globals));
            self.globals_bind = globals_bind_group(&self.gpu.device, &self.globals_layout, &self.globals_buf, &self.views, &self.sampler);
        }
        r
    }

    /// Replaces the multi-scale map (and the background, when given).
    /// The map keeps its kind: a Phong map for a Phong render, a GGX map
    /// for a split-sum one (whose irradiance and DFG table stay).
    pub fn set_map(&mut self, map: MapRef, background: Option<BackgroundRef>) -> Result<(), GpuError> {
        if let (true, Some(why)) = (map.is_cube(), self.gpu.cannot_render_cube()) {
            return Err(GpuError::Unsupported(why));
        }
        if map.is_ggx() != (self.globals.mode[2] == CODE_SPLIT_SUM) {
            return Err(GpuError::Unsupported("set_map keeps the render's model: a GGX map for the split sum, a Phong map otherwise".into()));
        }
        if map.is_ggx() && matches!(background, Some(BackgroundRef::Map(_))) {
            return Err(GpuError::Unsupported("the split sum shows the panorama behind the objects, not the map".into()));
        }
        let (vol_view, cube_view, mode_x, mut map_params, rho_kind) = map_textures(self.gpu, map);
        map_params[3] = self.globals.map[3];
        // A new map drops the old one's sharp ladder (set_split_sum gives its own).
        let (no_sharp, no_sharp_params) = sharp_texture(self.gpu, None);
        let [_, _, bg_old, irr, table, table2, _] = std::mem::replace(&mut self.views, [vol_view, cube_view.clone(), cube_view.clone(), cube_view.clone(), cube_view.clone(), cube_view, no_sharp]);
        self.globals.sharp = no_sharp_params;
        self.views[3] = irr;
        self.views[4] = table;
        self.views[5] = table2;
        let mut bg_view = bg_old;
        if let Some(bg) = background {
            let (v, mode, s) = background_view(self.gpu, bg);
            bg_view = v;
            self.globals.mode[3] = mode;
            map_params[3] = s as f32;
        }
        self.views[2] = bg_view;
        self.globals.mode[0] = mode_x;
        self.globals.mode[1] = rho_kind;
        self.globals.map = map_params;
        self.gpu.queue.write_buffer(&self.globals_buf, 0, bytemuck::bytes_of(&self.globals));
        self.globals_bind = globals_bind_group(&self.gpu.device, &self.globals_layout, &self.globals_buf, &self.views, &self.sampler);
        Ok(())
    }

    /// The frame's linear colour (single-sample, `COLOR_FORMAT`, sampleable).
    pub fn output(&self) -> &wgpu::Texture {
        self.targets.output()
    }

    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Records one frame into `enc`.
    pub fn encode_frame(&self, enc: &mut wgpu::CommandEncoder) {
        let resolve_view = self.targets.resolve.as_ref().map(|t| t.create_view(&Default::default()));
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("pass: frame"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &self.targets.color,
                depth_slice: None,
                resolve_target: resolve_view.as_ref(),
                ops: wgpu::Operations { load: wgpu::LoadOp::Clear(wgpu::Color::BLACK), store: wgpu::StoreOp::Store },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &self.targets.depth,
                depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Discard }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, &self.globals_bind, &[]);
        pass.set_pipeline(&self.background);
        pass.draw(0..3, 0..1);
        pass.set_pipeline(&self.object_pipeline);
        for o in &self.objects {
            pass.set_bind_group(1, &o.bind, &[]);
            pass.set_vertex_buffer(0, o.vertices.slice(..));
            pass.set_index_buffer(o.indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..o.count, 0, 0..1);
        }
    }

    fn wait(&self) -> Result<(), GpuError> {
        self.gpu.device.poll(wgpu::PollType::wait_indefinitely()).map(|_| ()).map_err(|e| GpuError::Wait(e.to_string()))
    }

    /// Draws one frame and reads it back (linear radiance).
    pub fn render(&self) -> Result<Image, GpuError> {
        let dev = &self.gpu.device;
        let bpp = 8u32;
        let row = (self.width * bpp).div_ceil(256) * 256;
        let buf = dev.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback: frame"),
            size: (row * self.height) as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut enc = dev.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("encoder: frame + readback") });
        self.encode_frame(&mut enc);
        let src = self.targets.output();
        enc.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo { texture: src, mip_level: 0, origin: wgpu::Origin3d::ZERO, aspect: wgpu::TextureAspect::All },
            wgpu::TexelCopyBufferInfo { buffer: &buf, layout: wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(row), rows_per_image: Some(self.height) } },
            wgpu::Extent3d { width: self.width, height: self.height, depth_or_array_layers: 1 },
        );
        self.gpu.queue.submit([enc.finish()]);
        let view = read_buffer(self.gpu, &buf)?;
        let mut data = Vec::with_capacity((self.width * self.height) as usize);
        for y in 0..self.height as usize {
            let line = &view[y * row as usize..y * row as usize + (self.width * bpp) as usize];
            for px in line.chunks_exact(8) {
                let h = |i: usize| half::f16::from_le_bytes([px[2 * i], px[2 * i + 1]]).to_f32();
                data.push([h(0), h(1), h(2)]);
            }
        }
        Ok(Image { width: self.width as usize, height: self.height as usize, data })
    }

    /// Mean wall time per frame over `frames` frames submitted back to back
    /// (after `warmup`), waiting for the queue to drain: seconds.
    pub fn time_frames(&self, warmup: usize, frames: usize) -> Result<f64, GpuError> {
        let dev = &self.gpu.device;
        let submit = |n: usize| -> Result<(), GpuError> {
            for _ in 0..n {
                let mut enc = dev.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("encoder: timed frame") });
                self.encode_frame(&mut enc);
                self.gpu.queue.submit([enc.finish()]);
            }
            self.wait()
        };
        submit(warmup)?;
        let t = Instant::now();
        submit(frames.max(1))?;
        Ok(t.elapsed().as_secs_f64() / frames.max(1) as f64)
    }

    pub fn samples(&self) -> u32 {
        self.samples
    }
}

/// Material → uniform + the three textures (1×1 where constant).
fn material_uniform(m: &Material) -> (MaterialU, Texture, Texture, Texture) {
    let (kd, kd_t, kd_f) = match &m.kd {
        Colour::Const(c) => ([c[0], c[1], c[2], 0.0], one_texel(), 0),
        Colour::Texture(t) => ([0.0; 4], t.clone(), 1),
    };
    let (ks, ks_t, ks_f) = match &m.ks {
        Colour::Const(c) => ([c[0], c[1], c[2], 0.0], one_texel(), 0),
        Colour::Texture(t) => ([0.0; 4], t.clone(), 1),
    };
    let (shin, s_t) = match &m.shininess {
        ShininessSource::Const(s) => ([*s as f32, 1.0, 1.0, 0.0], one_texel()),
        ShininessSource::Exponential { texture, min, max } => ([0.0, *min as f32, *max as f32, 0.0], texture.clone()),
        ShininessSource::Direct(t) | ShininessSource::Roughness(t) => ([0.0; 4], t.clone()),
    };
    (MaterialU { kd, ks, shin, flags: [kd_f, ks_f, m.shininess.mode(), 0] }, kd_t, ks_t, s_t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{offset_of, size_of};

    /// The uniform structs the renderer writes are laid out as render.wgsl
    /// reads them (sizes and offsets from naga, the parser wgpu uses).
    #[test]
    fn uniform_layouts_match_render_wgsl() {
        let body = include_str!("render.wgsl");
        crate::shader::tests::assert_same_layout(
            body,
            "Globals",
            size_of::<Globals>(),
            &[
                ("view_proj", offset_of!(Globals, view_proj)),
                ("env_rot", offset_of!(Globals, env_rot)),
                ("eye", offset_of!(Globals, eye)),
                ("forward", offset_of!(Globals, forward)),
                ("ray_right", offset_of!(Globals, ray_right)),
                ("ray_up", offset_of!(Globals, ray_up)),
                ("viewport", offset_of!(Globals, viewport)),
                ("mode", offset_of!(Globals, mode)),
                ("map", offset_of!(Globals, map)),
                ("sharp", offset_of!(Globals, sharp)),
            ],
        );
        crate::shader::tests::assert_same_layout(
            body,
            "MaterialU",
            size_of::<MaterialU>(),
            &[("kd", offset_of!(MaterialU, kd)), ("ks", offset_of!(MaterialU, ks)), ("shin", offset_of!(MaterialU, shin)), ("flags", offset_of!(MaterialU, flags))],
        );
    }
}
