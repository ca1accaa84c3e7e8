//! The wgpu device msenv runs on, and what it can do (`Capabilities`).

use crate::GpuError;

/// A wgpu device and what it is.
pub struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    pub limits: wgpu::Limits,
    pub caps: Capabilities,
    /// The first error the device reported outside any error scope, or its
    /// loss (see [`Gpu::check`]).
    fault: std::sync::Arc<std::sync::Mutex<Option<String>>>,
}

/// What msenv relies on that not every backend gives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Capabilities {
    /// Cube maps filtered across face edges (Vulkan, Metal, D3D12 and GLES 3
    /// always; desktop GL only once `GL_TEXTURE_CUBE_MAP_SEAMLESS` is on).
    /// Without it the cube chain's coarse levels — faces of a few texels,
    /// where most lookups straddle an edge — read clamped face borders.
    pub seamless_cube: bool,
    /// Compute shaders (the GPU bake).
    pub compute: bool,
}

/// Desktop GL filters cube maps across face edges only when
/// `GL_TEXTURE_CUBE_MAP_SEAMLESS` is enabled (GL 3.2 core, ARB_seamless_cube_map);
/// GLES 3 and WebGL 2 always do. wgpu's GL backend (wgpu-hal 30) never enables
/// it, so on a machine whose only adapter is OpenGL (llvmpipe, older drivers)
/// `textureSampleLevel` on a cube differed from Vulkan and the CPU sampler at
/// every face edge (measured on llvmpipe: mean 0.21, max 13 8-bit levels
/// against 0.02 for the volume). It is context state that wgpu never touches,
/// so enabling it once on the device's context holds for the device's life.
/// Returns whether cube maps are seamless on this context.
fn enable_seamless_cube_gl(device: &wgpu::Device) -> bool {
    #[cfg(not(target_arch = "wasm32"))]
    {
        use glow::HasContext;
        // SAFETY: the context is locked (and made current) for the two calls
        // below and not kept; enabling a capability wgpu never sets or reads
        // cannot break its state tracking.
        unsafe {
            let Some(hal) = device.as_hal::<wgpu::hal::api::Gles>() else { return false };
            let gl = hal.context().lock();
            let v = gl.version();
            if v.is_embedded {
                return v.major >= 3;
            }
            if (v.major, v.minor) < (3, 2) && !gl.supported_extensions().contains("GL_ARB_seamless_cube_map") {
                return false;
            }
            gl.enable(glow::TEXTURE_CUBE_MAP_SEAMLESS);
            gl.is_enabled(glow::TEXTURE_CUBE_MAP_SEAMLESS)
        }
    }
    #[cfg(target_arch = "wasm32")]
    {
        let _ = device;
        true
    }
}

/// Fault injection for the tests of the fallback (issue 15):
/// `MSENV_GPU_FAULT=device` makes every device request fail, through
/// wgpu's own refusal of limits beyond the adapter's — the one way to make
/// a working adapter (lavapipe, llvmpipe) fail to open a device. Nothing
/// else reads it; unset, it costs one environment lookup per device.
fn inject_device_fault() -> bool {
    std::env::var_os("MSENV_GPU_FAULT").is_some_and(|v| v == "device")
}

impl Gpu {
    /// A buffer holding `contents` (`usage` plus COPY_DST), written through
    /// the queue. wgpu's `create_buffer_init` maps the buffer at creation and
    /// unwraps the mapping, so on a lost device it panics; this returns an
    /// (invalid) buffer instead, and the loss surfaces as `Gpu::check`'s error.
    pub fn buffer_init(&self, label: &str, contents: &[u8], usage: wgpu::BufferUsages) -> wgpu::Buffer {
        // Buffers are a multiple of 4 bytes (COPY_BUFFER_ALIGNMENT), at least 4.
        let size = (contents.len() as u64).div_ceil(4).max(1) * 4;
        let buf = self.device.create_buffer(&wgpu::BufferDescriptor { label: Some(label), size, usage: usage | wgpu::BufferUsages::COPY_DST, mapped_at_creation: false });
        if contents.len().is_multiple_of(4) {
            self.queue.write_buffer(&buf, 0, contents);
        } else {
            let mut padded = contents.to_vec();
            padded.resize(size as usize, 0);
            self.queue.write_buffer(&buf, 0, &padded);
        }
        buf
    }

    /// Whether the device has reported an error nobody captured, or its
    /// loss: then every result computed since is suspect, and this says why.
    pub fn check(&self) -> Result<(), GpuError> {
        match self.fault.lock().unwrap_or_else(|p| p.into_inner()).clone() {
            Some(f) => Err(GpuError::Lost(f)),
            None => Ok(()),
        }
    }

    /// The first adapter wgpu offers (high-performance preferred; a CPU
    /// implementation such as lavapipe is accepted).
    pub fn new() -> Result<Gpu, GpuError> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            ..Default::default()
        }))
        .map_err(|e| GpuError::NoAdapter(e.to_string()))?;
        Self::from_adapter(&adapter)
    }

    /// A device on a given adapter (the viewer picks one that can present
    /// to its window).
    pub fn from_adapter(adapter: &wgpu::Adapter) -> Result<Gpu, GpuError> {
        let limits = adapter.limits();
        let mut required = limits.clone();
        if inject_device_fault() {
            // One bind group more than the adapter has: wgpu's own
            // request_device refuses it, as a driver refuses a device.
            required.max_bind_groups = required.max_bind_groups.saturating_add(1);
        }
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("msenv"),
            // GPU timestamps for the bake's passes, where the adapter has them.
            required_features: adapter.features() & wgpu::Features::TIMESTAMP_QUERY,
            required_limits: required,
            ..Default::default()
        }))
        .map_err(|e| GpuError::Device(e.to_string()))?;
        // wgpu's default for an error nobody captured is a panic, and a lost
        // device (a driver reset, an unplugged GPU) makes every later call
        // one: record the first instead, and let the work that meets it
        // return it (`Gpu::check`, and the readbacks that then fail).
        let fault = std::sync::Arc::new(std::sync::Mutex::new(None::<String>));
        let record = |fault: &std::sync::Arc<std::sync::Mutex<Option<String>>>, what: String| {
            let mut f = fault.lock().unwrap_or_else(|p| p.into_inner());
            if f.is_none() {
                *f = Some(what);
            }
        };
        let (f1, f2) = (fault.clone(), fault.clone());
        // One line: wgpu's messages span several ("Validation Error\n\nCaused by: …").
        device.on_uncaptured_error(std::sync::Arc::new(move |e: wgpu::Error| record(&f1, e.to_string().split_whitespace().collect::<Vec<_>>().join(" "))));
        device.set_device_lost_callback(move |reason, msg| record(&f2, format!("the GPU device was lost ({reason:?}{})", if msg.is_empty() { String::new() } else { format!(": {msg}") })));
        let info = adapter.get_info();
        let seamless_cube = match info.backend {
            wgpu::Backend::Gl => enable_seamless_cube_gl(&device),
            _ => true,
        };
        let compute = adapter.get_downlevel_capabilities().flags.contains(wgpu::DownlevelFlags::COMPUTE_SHADERS);
        Ok(Gpu { device, queue, info, limits, caps: Capabilities { seamless_cube, compute }, fault })
    }

    pub fn describe(&self) -> String {
        format!("{} ({:?}, {:?}, driver {} {})", self.info.name, self.info.device_type, self.info.backend, self.info.driver, self.info.driver_info)
    }

    pub fn is_software(&self) -> bool {
        self.info.device_type == wgpu::DeviceType::Cpu
    }

    /// Why this device cannot render the cube chain as the CPU path does,
    /// if it cannot (see [`Capabilities::seamless_cube`]).
    pub fn cannot_render_cube(&self) -> Option<String> {
        (!self.caps.seamless_cube).then(|| format!("{} ({:?}) does not filter cube maps across face edges, so the cube chain would render wrong on it", self.info.name, self.info.backend))
    }

    /// Why this device cannot run the GPU bake, if it cannot.
    pub fn cannot_bake(&self) -> Option<String> {
        (!self.caps.compute).then(|| format!("{} ({:?}) has no compute shaders, which the GPU bake needs", self.info.name, self.info.backend))
    }
}
