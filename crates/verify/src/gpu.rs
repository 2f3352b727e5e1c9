//! The wgpu device the verifier renders on, and what that adapter can do: the least setup that
//! works headless (no surface), on whatever adapter there is — lavapipe in CI.

use serde::Serialize;

use super::error::VerifyError;

/// The adapter as `report.json` names it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AdapterReport {
    pub name: String,
    pub backend: String,
    pub device_type: String,
    pub driver: String,
    /// Anisotropy of every sampler, and why it is not [`ANISOTROPY`] where it is not.
    pub anisotropy: u16,
    pub anisotropy_note: Option<String>,
    /// How face uv is interpolated: "centroid" (DESIGN §4.1), or "sample" where the adapter's
    /// centroid is unusable (`interpolation_note` says why).
    pub interpolation: String,
    pub interpolation_note: Option<String>,
    /// How traverse reaches the classes: "binding-array" or "switch".
    pub class_bindings: String,
    /// The device's limits and features: "adapter" (all the adapter has) or "webgpu"
    /// (WebGPU's defaults: 16 sampled textures per stage, 4 bind groups, no native-only
    /// features such as clamp-to-border or binding arrays).
    pub limits: String,
}

/// Which limits and features the verifier's device asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DeviceLimits {
    /// Everything the adapter offers.
    #[default]
    Adapter,
    /// What a browser's WebGPU gives without asking: `wgpu::Limits::default()` and only
    /// WebGPU's optional features (timestamps, BC, float32 filtering).
    WebGpu,
}

/// What the runtimes need of the adapter, queried once.
#[derive(Debug, Clone)]
pub struct Caps {
    /// `AddressMode::ClampToBorder` with a transparent-black border (discard, traverse).
    pub clamp_to_border: bool,
    /// Rgba32Float arrays can be filtered (float sources stored as f32).
    pub float32_filterable: bool,
    /// Sampled textures one fragment stage may bind (traverse binds every class).
    pub max_sampled_textures: u32,
    pub max_texture_layers: u32,
    pub max_texture_side: u32,
    /// Largest storage buffer binding (the tables).
    pub max_storage_binding: u64,
    pub anisotropy: u16,
    /// Face uv at the centroid of the covered samples (false: at each sample).
    pub centroid: bool,
    /// GPU timestamp queries around a pass.
    pub timestamps: bool,
    /// Traverse reaches every class through one binding array (non-uniformly indexed) rather
    /// than per-class bindings and a switch.
    pub binding_arrays: bool,
    pub max_binding_array_elements: u32,
    /// BC1-BC7 textures (`--compress` outputs) can be sampled.
    pub texture_compression_bc: bool,
}

/// What traverse's binding-array form needs (DESIGN §4.3).
const BINDING_ARRAYS: wgpu::Features = wgpu::Features::TEXTURE_BINDING_ARRAY
    .union(wgpu::Features::SAMPLED_TEXTURE_AND_STORAGE_BUFFER_ARRAY_NON_UNIFORM_INDEXING);

/// Anisotropy of the samplers (DESIGN §4: "anisotropy as configured").
pub const ANISOTROPY: u16 = 16;

/// The anisotropy to use on this adapter and, where it is lowered, why. Mesa 22.3's llvmpipe
/// (Debian 12, the CI driver) returns all-zero texels for some 2x2 pixel quads when a sampler
/// with anisotropy > 1 is used with explicit gradients (measured: 128 black pixels of a
/// 128x128 plane at every anisotropy from 2 to 16, none at 1), which would read as black holes
/// in every runtime; there the samplers are isotropic. `PTEXPACK_ANISOTROPY` overrides.
fn anisotropy_for(info: &wgpu::AdapterInfo) -> (u16, Option<String>) {
    if let Some(a) = std::env::var("PTEXPACK_ANISOTROPY")
        .ok()
        .and_then(|s| s.parse::<u16>().ok())
        .filter(|a| (1..=16).contains(a))
    {
        return (a, Some("set by PTEXPACK_ANISOTROPY".into()));
    }
    if info.driver == "llvmpipe" && info.driver_info.contains("Mesa 22.") {
        return (
            1,
            Some(format!(
                "{}: anisotropic sampling with explicit gradients returns zero texels for some \
                 pixel quads on this driver, so the samplers are isotropic",
                info.driver_info
            )),
        );
    }
    (ANISOTROPY, None)
}

/// Whether face uv can be centroid-interpolated here, and if not, why. Mesa 22.3's llvmpipe
/// evaluates centroid inputs of partly covered pixels at a wrong place: at 4x every runtime
/// shows a line of error along each quad's diagonal (where two triangles of one face share
/// pixels and the signal is the same on both sides), and the seam excess of discard on the
/// `plane` scene reads 1.79 where per-sample shading gives 1.16. Per-sample interpolation keeps
/// what centroid is for — no sample is evaluated outside its primitive — at the cost of shading
/// every sample. `PTEXPACK_INTERPOLATION=centroid|sample` overrides.
fn centroid_for(info: &wgpu::AdapterInfo) -> (bool, Option<String>) {
    match std::env::var("PTEXPACK_INTERPOLATION").as_deref() {
        Ok("centroid") => return (true, Some("set by PTEXPACK_INTERPOLATION".into())),
        Ok("sample") => return (false, Some("set by PTEXPACK_INTERPOLATION".into())),
        _ => {}
    }
    if info.driver == "llvmpipe" && info.driver_info.contains("Mesa 22.") {
        return (
            false,
            Some(format!(
                "{}: centroid interpolation of partly covered pixels is wrong on this driver \
                 (errors along every quad diagonal at 4x), so uv is interpolated per sample",
                info.driver_info
            )),
        );
    }
    (true, None)
}

pub struct Gpu {
    pub adapter: wgpu::Adapter,
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub caps: Caps,
    pub report: AdapterReport,
}

/// Colour target of every render: 16-bit float (no 8-bit quantisation of the result), which
/// every adapter can multisample and resolve.
pub const TARGET_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Keeps Mesa's Vulkan device-selection layer quiet where there is no display session: without
/// `XDG_RUNTIME_DIR` it tries to reach a Wayland compositor and prints "error: XDG_RUNTIME_DIR
/// is invalid or not set" (twice a run) after a success. There it selects nothing (a headless
/// verifier enumerates every adapter itself), so it is turned off (`NODEVICE_SELECT=1`) unless
/// the user set `NODEVICE_SELECT` either way. Call it before other threads start (`main`);
/// [`Gpu::new`] calls it too, once.
pub fn quiet_device_select() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let no_session = std::env::var_os("XDG_RUNTIME_DIR").is_none_or(|d| d.is_empty());
        if no_session && std::env::var_os("NODEVICE_SELECT").is_none() {
            std::env::set_var("NODEVICE_SELECT", "1");
        }
    });
}

impl Gpu {
    /// The adapter renders on the CPU (lavapipe, llvmpipe, SwiftShader): its times are not
    /// GPU figures.
    pub fn is_cpu(&self) -> bool {
        self.adapter.get_info().device_type == wgpu::DeviceType::Cpu
    }

    /// The default adapter (`WGPU_BACKEND`, `WGPU_ADAPTER_NAME` and friends are honoured).
    pub fn new() -> Result<Gpu, VerifyError> {
        Self::with_limits(DeviceLimits::Adapter)
    }

    /// The default adapter, its device opened with `limits`.
    pub fn with_limits(which: DeviceLimits) -> Result<Gpu, VerifyError> {
        quiet_device_select();
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            apply_limit_buckets: false,
        }))
        .map_err(|e| {
            VerifyError::Gpu(format!(
                "no GPU adapter ({e}); on Debian install mesa-vulkan-drivers for the software \
                 Vulkan driver"
            ))
        })?;
        let have = adapter.features();
        let wanted = wgpu::Features::ADDRESS_MODE_CLAMP_TO_BORDER
            | wgpu::Features::TIMESTAMP_QUERY
            | BINDING_ARRAYS
            | wgpu::Features::FLOAT32_FILTERABLE
            | wgpu::Features::TEXTURE_ADAPTER_SPECIFIC_FORMAT_FEATURES
            | wgpu::Features::TEXTURE_COMPRESSION_BC;
        let (features, limits) = match which {
            DeviceLimits::Adapter => (have & wanted, adapter.limits()),
            DeviceLimits::WebGpu => (
                have & (wgpu::Features::TIMESTAMP_QUERY
                    | wgpu::Features::FLOAT32_FILTERABLE
                    | wgpu::Features::TEXTURE_COMPRESSION_BC),
                wgpu::Limits::default(),
            ),
        };
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("ptexpack verify"),
            required_features: features,
            required_limits: limits.clone(),
            ..Default::default()
        }))
        .map_err(|e| VerifyError::Gpu(format!("cannot open the adapter's device: {e}")))?;
        let info = adapter.get_info();
        let (anisotropy, anisotropy_note) = anisotropy_for(&info);
        let (centroid, interpolation_note) = centroid_for(&info);
        let caps = Caps {
            clamp_to_border: features.contains(wgpu::Features::ADDRESS_MODE_CLAMP_TO_BORDER),
            float32_filterable: features.contains(wgpu::Features::FLOAT32_FILTERABLE),
            max_sampled_textures: limits.max_sampled_textures_per_shader_stage,
            max_texture_layers: limits.max_texture_array_layers,
            max_texture_side: limits.max_texture_dimension_2d,
            max_storage_binding: limits.max_storage_buffer_binding_size,
            anisotropy,
            centroid,
            timestamps: features.contains(wgpu::Features::TIMESTAMP_QUERY),
            binding_arrays: features.contains(BINDING_ARRAYS)
                && std::env::var("PTEXPACK_BINDING_ARRAYS").as_deref() != Ok("0"),
            max_binding_array_elements: limits.max_binding_array_elements_per_shader_stage,
            texture_compression_bc: features.contains(wgpu::Features::TEXTURE_COMPRESSION_BC),
        };
        let report = AdapterReport {
            name: info.name.clone(),
            backend: format!("{:?}", info.backend).to_lowercase(),
            device_type: format!("{:?}", info.device_type).to_lowercase(),
            driver: format!("{} {}", info.driver, info.driver_info)
                .trim()
                .to_string(),
            anisotropy,
            anisotropy_note,
            interpolation: if centroid { "centroid" } else { "sample" }.to_string(),
            interpolation_note,
            class_bindings: if caps.binding_arrays {
                "binding-array"
            } else {
                "switch"
            }
            .to_string(),
            limits: match which {
                DeviceLimits::Adapter => "adapter",
                DeviceLimits::WebGpu => "webgpu",
            }
            .to_string(),
        };
        Ok(Gpu {
            adapter,
            device,
            queue,
            caps,
            report,
        })
    }

    /// Why `samples` per pixel cannot be rendered here, or `None` when it can: the colour
    /// target must multisample and resolve at that count and the depth target multisample.
    pub fn msaa_unsupported(&self, samples: u32) -> Option<String> {
        if samples == 1 {
            return None;
        }
        // Without adapter-specific format features the device allows WebGPU's 1 and 4 only.
        let specific = self
            .device
            .features()
            .contains(wgpu::Features::TEXTURE_ADAPTER_SPECIFIC_FORMAT_FEATURES);
        if !specific && samples != 4 {
            return Some(format!(
                "{samples}x MSAA needs adapter-specific format features, which {} lacks",
                self.report.name
            ));
        }
        let colour = self.adapter.get_texture_format_features(TARGET_FORMAT);
        let depth = self.adapter.get_texture_format_features(DEPTH_FORMAT);
        let ok = colour.flags.sample_count_supported(samples)
            && colour
                .flags
                .contains(wgpu::TextureFormatFeatureFlags::MULTISAMPLE_RESOLVE)
            && depth.flags.sample_count_supported(samples);
        (!ok).then(|| {
            format!(
                "{samples}x MSAA is not supported by {} (it offers {:?})",
                self.report.name,
                colour.flags.supported_sample_counts()
            )
        })
    }

    /// Maps `buf` (MAP_READ, its commands submitted), waits, and copies its bytes out.
    pub fn read_buffer(&self, buf: &wgpu::Buffer) -> Result<Vec<u8>, VerifyError> {
        let (tx, rx) = std::sync::mpsc::channel();
        buf.map_async(wgpu::MapMode::Read, .., move |r| {
            let _ = tx.send(r);
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| VerifyError::Gpu(format!("waiting for the GPU: {e}")))?;
        match rx.recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return Err(VerifyError::Gpu(format!("reading back: {e}"))),
            Err(_) => return Err(VerifyError::Gpu("the readback never completed".into())),
        }
        let bytes = buf
            .get_mapped_range(..)
            .map_err(|e| VerifyError::Gpu(format!("reading back: {e}")))?
            .to_vec();
        buf.unmap();
        Ok(bytes)
    }

    /// Runs `f` inside validation and out-of-memory error scopes and turns a captured error
    /// into ours (uncaptured, wgpu's default handler would panic).
    pub fn scoped<T>(&self, what: &str, f: impl FnOnce() -> T) -> Result<T, VerifyError> {
        let oom = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let out = f();
        let v = pollster::block_on(validation.pop());
        let o = pollster::block_on(oom.pop());
        match v.or(o) {
            Some(e) => Err(VerifyError::Gpu(format!("{what}: {e}"))),
            None => Ok(out),
        }
    }
}
