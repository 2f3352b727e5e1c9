//! Renders one runtime of a loaded asset: uploads its arrays and table as an engine would,
//! binds them to that runtime's WGSL (one `.wgsl` file per runtime in `shaders/`, after the
//! shared `common.wgsl`), draws `mesh.glb` and reads the resolved image back as linear f32.
//!
//! Per-class runtimes (discard, discard-plain, bordered) and naive (per page) draw their faces
//! grouped, one bind group per class or page, so any class count works. Traverse reads
//! neighbours of other classes: every class array is bound at once through generated
//! bindings and a switch (the CI driver has no binding arrays); an asset with more classes
//! than the adapter's sampled-texture limit is an error that names both numbers.

use std::fmt::Write as _;

use format::manifest::{BandRecord, FaceRecord, NaiveRect, Record, TraverseRecord};
use format::{ArrayKind, Coverage, Runtime};
use wgpu::util::DeviceExt;

use super::error::{Result, VerifyError};
use super::gpu::{Gpu, DEPTH_FORMAT, TARGET_FORMAT};
use super::load::{ArrayData, Asset};

#[doc(hidden)] // pub for the tests (tests/it/render.rs), not an API
pub mod pages;

const COMMON: &str = include_str!("shaders/common.wgsl");

/// What `COUNTERS_PRELUDE` in common.wgsl becomes: nothing counted (what is timed and shown),
/// or every lookup and invocation added to a storage buffer (the instrumented variant).
#[doc(hidden)] // pub for the tests (tests/it/render.rs), not an API
pub const NO_COUNTERS: &str =
    "fn count_fetch() {}\nfn count_fetches(n: u32) {}\nfn count_invocation() {}\n";
#[doc(hidden)] // pub for the tests (tests/it/render.rs), not an API
pub const COUNTERS: &str =
    "@group(2) @binding(0) var<storage, read_write> counters: array<atomic<u32>, 2>;\n\
fn count_fetch() { atomicAdd(&counters[0], 1u); }\n\
fn count_fetches(n: u32) { atomicAdd(&counters[0], n); }\n\
fn count_invocation() { atomicAdd(&counters[1], 1u); }\n";

/// Coverage below which a runtime falls back to a clamp-to-edge sample (DESIGN §4.1).
pub const W_MIN: f32 = 1.0 / 64.0;

/// Where a runtime stands in the verifier's tables, charts and report: the baselines first
/// (naive, bordered), then traverse, then the discard family, the conventional atlas last. Exhaustive,
/// so a new runtime gets a place.
pub fn report_rank(runtime: Runtime) -> usize {
    match runtime {
        Runtime::Naive => 0,
        Runtime::Bordered => 1,
        Runtime::Traverse => 2,
        Runtime::TraverseCorners => 3,
        Runtime::DiscardPlain => 4,
        Runtime::Discard => 5,
        Runtime::Banded => 6,
        Runtime::Atlas => 7,
    }
}

/// Every runtime ([`Runtime::ALL`]) in [`report_rank`] order: what the verifier renders
/// unless told otherwise.
pub fn report_order() -> [Runtime; Runtime::ALL.len()] {
    let mut all = Runtime::ALL;
    all.sort_by_key(|&r| report_rank(r));
    all
}

/// The runtime's fragment shader (after `common.wgsl`).
fn shader(runtime: Runtime) -> &'static str {
    match runtime {
        Runtime::Naive => include_str!("shaders/naive.wgsl"),
        Runtime::Bordered => include_str!("shaders/bordered.wgsl"),
        Runtime::Traverse | Runtime::TraverseCorners => include_str!("shaders/traverse.wgsl"),
        Runtime::DiscardPlain => include_str!("shaders/discard_plain.wgsl"),
        Runtime::Discard => include_str!("shaders/discard.wgsl"),
        Runtime::Banded => include_str!("shaders/banded.wgsl"),
        Runtime::Atlas => include_str!("shaders/atlas.wgsl"),
    }
}

/// The kind of the arrays holding the runtime's colour.
fn colour_kind(runtime: Runtime) -> ArrayKind {
    match runtime {
        Runtime::Naive => ArrayKind::Page,
        Runtime::Atlas => ArrayKind::Atlas,
        Runtime::Bordered => ArrayKind::Bordered,
        Runtime::Discard => ArrayKind::Corner,
        Runtime::DiscardPlain | Runtime::Banded | Runtime::Traverse | Runtime::TraverseCorners => {
            ArrayKind::Cell
        }
    }
}

/// The kind of the one-arrays the runtime reads its coverage from where the colour arrays'
/// A holds a real alpha (`None`: its coverage is never separate).
fn coverage_kind(runtime: Runtime) -> Option<ArrayKind> {
    match runtime {
        Runtime::Discard => Some(ArrayKind::CornerOne),
        Runtime::DiscardPlain | Runtime::Traverse | Runtime::TraverseCorners => {
            Some(ArrayKind::CellOne)
        }
        // Banded samples premultiplied colour clamp-to-edge: no coverage.
        Runtime::Naive | Runtime::Bordered | Runtime::Atlas | Runtime::Banded => None,
    }
}

/// The table the shader reads at group 0, binding 3.
fn table_name(runtime: Runtime) -> &'static str {
    match runtime {
        Runtime::Naive => NaiveRect::TABLE,
        Runtime::Traverse | Runtime::TraverseCorners => TraverseRecord::TABLE,
        Runtime::Banded => BandRecord::TABLE,
        _ => FaceRecord::TABLE,
    }
}

/// Samples clamp-to-border (transparent black outside the face).
fn needs_border(runtime: Runtime) -> bool {
    !matches!(
        runtime,
        Runtime::Naive | Runtime::Bordered | Runtime::Atlas | Runtime::Banded
    )
}

/// A camera and an image size to render.
#[derive(Debug, Clone, Copy)]
pub struct View {
    /// Row-major clip-from-world matrix (`reference::Camera::view_projection`).
    pub view_proj: [[f64; 4]; 4],
    pub width: u32,
    pub height: u32,
}

/// A render's result: RGBA f32 per pixel (row 0 at the top), premultiplied by coverage.
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<f32>,
}

/// One runtime of one asset, on the GPU, ready to render at any view and sample count.
pub struct Prepared<'g> {
    gpu: &'g Gpu,
    pub runtime: Runtime,
    module: wgpu::ShaderModule,
    layout: wgpu::PipelineLayout,
    constants: Vec<(&'static str, f64)>,
    frame: wgpu::Buffer,
    group0: wgpu::BindGroup,
    /// (bind group, index range) per draw.
    draws: Vec<(wgpu::BindGroup, std::ops::Range<u32>)>,
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    /// Texel and table bytes this runtime put on the GPU.
    pub gpu_bytes: u64,
    /// Built pipelines by (samples, counted).
    pipelines: std::cell::RefCell<Vec<((u32, bool), wgpu::RenderPipeline)>>,
    /// The instrumented variant: the same shader counting lookups into group 2.
    module_counted: wgpu::ShaderModule,
    layout_counted: wgpu::PipelineLayout,
    counter_layout: wgpu::BindGroupLayout,
}

/// Why a runtime cannot be rendered on this adapter, or the prepared runtime.
pub enum Prepare<'g> {
    Ready(Box<Prepared<'g>>),
    Skipped(String),
}

fn texture_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: true },
            view_dimension: wgpu::TextureViewDimension::D2Array,
            multisampled: false,
        },
        count: None,
    }
}

fn storage_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only: true },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

fn sampler(gpu: &Gpu, mode: wgpu::AddressMode, label: &str) -> wgpu::Sampler {
    gpu.device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some(label),
        address_mode_u: mode,
        address_mode_v: mode,
        address_mode_w: wgpu::AddressMode::ClampToEdge,
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        mipmap_filter: wgpu::MipmapFilterMode::Linear,
        anisotropy_clamp: gpu.caps.anisotropy,
        border_color: (mode == wgpu::AddressMode::ClampToBorder)
            .then_some(wgpu::SamplerBorderColor::TransparentBlack),
        ..Default::default()
    })
}

/// Uploads one array with all its levels.
fn upload(gpu: &Gpu, a: &ArrayData) -> wgpu::TextureView {
    let tex = gpu.device.create_texture(&wgpu::TextureDescriptor {
        label: Some(&a.entry.name),
        size: wgpu::Extent3d {
            width: a.entry.width,
            height: a.entry.height,
            depth_or_array_layers: a.entry.layers,
        },
        mip_level_count: a.levels.len() as u32,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: super::load::wgpu_format(a.format),
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
        texture_binding_view_dimension: Some(wgpu::TextureViewDimension::D2Array),
    });
    for (l, data) in a.levels.iter().enumerate() {
        let (w, h) = a.level_dims(l);
        // Block formats: rows of blocks, and a level smaller than a block is copied as the
        // whole block it is stored in (its physical size).
        let b = a.format.block_side();
        let (bw, bh) = (w.div_ceil(b), h.div_ceil(b));
        let (w, h) = (bw * b, bh * b);
        gpu.queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &tex,
                mip_level: l as u32,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            data,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(bw * a.format.bytes() as u32),
                rows_per_image: Some(bh),
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: a.entry.layers,
            },
        );
    }
    tex.create_view(&wgpu::TextureViewDescriptor {
        dimension: Some(wgpu::TextureViewDimension::D2Array),
        ..Default::default()
    })
}

/// Why the adapter cannot hold `a`, if it cannot.
fn unfit(gpu: &Gpu, a: &ArrayData) -> Option<String> {
    let c = &gpu.caps;
    if a.entry.width > c.max_texture_side || a.entry.height > c.max_texture_side {
        return Some(format!(
            "array {} is {}x{}, above the adapter's {} texels",
            a.entry.name, a.entry.width, a.entry.height, c.max_texture_side
        ));
    }
    if a.entry.layers > c.max_texture_layers {
        return Some(format!(
            "array {} has {} layers, above the adapter's {}",
            a.entry.name, a.entry.layers, c.max_texture_layers
        ));
    }
    if a.format.is_block_compressed() && !c.texture_compression_bc {
        return Some(format!(
            "array {} is {} and {} has no BC texture compression",
            a.entry.name, a.entry.format, gpu.report.name
        ));
    }
    if a.format.is_float32() && !c.float32_filterable {
        return Some(format!(
            "array {} is {} and {} cannot filter it",
            a.entry.name, a.entry.format, gpu.report.name
        ));
    }
    None
}

/// Why a table's bytes cannot be bound as a storage buffer here, if they cannot.
fn unfit_table(gpu: &Gpu, t: &[u8]) -> Option<String> {
    (t.is_empty() || !t.len().is_multiple_of(4) || t.len() as u64 > gpu.caps.max_storage_binding)
        .then(|| {
            format!(
                "a {}-byte table does not fit a storage binding of {}",
                t.len(),
                gpu.report.name
            )
        })
}

/// A runtime's whole WGSL: common.wgsl (with its interpolation and counters filled in), for
/// traverse the generated class access, then the runtime's own file.
#[doc(hidden)] // pub for the tests (tests/it/render.rs), not an API
pub fn shader_source(
    runtime: Runtime,
    interpolation: &str,
    counters: &str,
    classes: usize,
    separate: bool,
    arrays: bool,
) -> String {
    // An enable directive goes before every other item.
    let mut source = if arrays {
        String::from("enable wgpu_binding_array;\n")
    } else {
        String::new()
    };
    source.push_str(
        &COMMON
            .replace("INTERPOLATION", interpolation)
            .replace("COUNTERS_PRELUDE", counters),
    );
    if runtime.is_traverse() {
        source.push_str(&traverse_bindings(classes, separate, arrays));
    }
    if runtime == Runtime::Banded {
        // Its band lookups are the library's.
        source.push_str(format::wgsl::LIBRARY);
    }
    source.push_str(shader(runtime));
    source
}

/// The per-class access functions traverse's shader calls (`class_sample`,
/// `class_sample_edge`, `class_cover`, `class_size`). With `arrays`, every class is one element
/// of a binding array (group 1 binding 0; their one-arrays at binding 1 when coverage is
/// separate), indexed non-uniformly; otherwise one binding per class (the class arrays at
/// 0..n, their one-arrays at n..2n) and a switch.
fn traverse_bindings(classes: usize, separate: bool, arrays: bool) -> String {
    if arrays {
        let mut s = String::from(
            "// Generated by crates/verify/src/render.rs: a binding array of classes.\n",
        );
        let _ = writeln!(
            s,
            "@group(1) @binding(0) var classes: binding_array<texture_2d_array<f32>, {classes}>;"
        );
        if separate {
            let _ = writeln!(
                s,
                "@group(1) @binding(1) var ones: binding_array<texture_2d_array<f32>, {classes}>;"
            );
        }
        let cover = if separate {
            "textureSampleGrad(ones[c], samp_border, p, 0, dx, dy).r"
        } else {
            "texel(textureSampleGrad(classes[c], samp_border, p, slice, dx, dy)).a"
        };
        let _ = write!(
            s,
            "fn class_sample(c: u32, p: vec2<f32>, slice: i32, dx: vec2<f32>, dy: vec2<f32>) -> vec4<f32> {{\n    \
             return texel(textureSampleGrad(classes[c], samp_border, p, slice, dx, dy));\n}}\n\
             fn class_sample_edge(c: u32, p: vec2<f32>, slice: i32, dx: vec2<f32>, dy: vec2<f32>) -> vec4<f32> {{\n    \
             return texel(textureSampleGrad(classes[c], samp_edge, p, slice, dx, dy));\n}}\n\
             fn class_cover(c: u32, p: vec2<f32>, slice: i32, dx: vec2<f32>, dy: vec2<f32>) -> f32 {{\n    \
             return {cover};\n}}\n\
             fn class_size(c: u32) -> vec2<f32> {{\n    \
             return vec2<f32>(textureDimensions(classes[c], 0));\n}}\n"
        );
        return s;
    }
    let mut s =
        String::from("// Generated by crates/verify/src/render.rs: one binding per class.\n");
    for k in 0..classes {
        let _ = writeln!(
            s,
            "@group(1) @binding({k}) var class{k}: texture_2d_array<f32>;"
        );
        if separate {
            let _ = writeln!(
                s,
                "@group(1) @binding({}) var one{k}: texture_2d_array<f32>;",
                classes + k
            );
        }
    }
    let switch = |s: &mut String, sig: &str, body: &dyn Fn(usize) -> String, default: &str| {
        let _ = writeln!(s, "{sig} {{\n    switch c {{");
        for k in 0..classes {
            let _ = writeln!(s, "        case {k}u: {{ return {}; }}", body(k));
        }
        let _ = writeln!(s, "        default: {{ return {default}; }}\n    }}\n}}");
    };
    switch(
        &mut s,
        "fn class_sample(c: u32, p: vec2<f32>, slice: i32, dx: vec2<f32>, dy: vec2<f32>) -> vec4<f32>",
        &|k| format!("texel(textureSampleGrad(class{k}, samp_border, p, slice, dx, dy))"),
        "vec4<f32>(0.0)",
    );
    switch(
        &mut s,
        "fn class_sample_edge(c: u32, p: vec2<f32>, slice: i32, dx: vec2<f32>, dy: vec2<f32>) -> vec4<f32>",
        &|k| format!("texel(textureSampleGrad(class{k}, samp_edge, p, slice, dx, dy))"),
        "vec4<f32>(0.0)",
    );
    switch(
        &mut s,
        "fn class_cover(c: u32, p: vec2<f32>, slice: i32, dx: vec2<f32>, dy: vec2<f32>) -> f32",
        &|k| {
            if separate {
                // One slice of ones serves the whole class.
                format!("textureSampleGrad(one{k}, samp_border, p, 0, dx, dy).r")
            } else {
                format!("texel(textureSampleGrad(class{k}, samp_border, p, slice, dx, dy)).a")
            }
        },
        "0.0",
    );
    switch(
        &mut s,
        "fn class_size(c: u32) -> vec2<f32>",
        &|k| format!("vec2<f32>(textureDimensions(class{k}, 0))"),
        "vec2<f32>(1.0)",
    );
    s
}

/// Group 0's layout: the frame uniform (0), the border and edge samplers (1, 2) and `tables`
/// read-only storage tables from binding 3.
fn frame_layout(dev: &wgpu::Device, tables: u32) -> wgpu::BindGroupLayout {
    let mut g0 = vec![
        wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        },
        wgpu::BindGroupLayoutEntry {
            binding: 1,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
            count: None,
        },
        wgpu::BindGroupLayoutEntry {
            binding: 2,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
            count: None,
        },
    ];
    g0.extend((0..tables).map(|t| storage_entry(3 + t)));
    dev.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("frame"),
        entries: &g0,
    })
}

/// Group 0's first entries: the frame uniform and the border and edge samplers.
fn frame_entries<'a>(
    frame: &'a wgpu::Buffer,
    border: &'a wgpu::Sampler,
    edge: &'a wgpu::Sampler,
) -> Vec<wgpu::BindGroupEntry<'a>> {
    vec![
        wgpu::BindGroupEntry {
            binding: 0,
            resource: frame.as_entire_binding(),
        },
        wgpu::BindGroupEntry {
            binding: 1,
            resource: wgpu::BindingResource::Sampler(border),
        },
        wgpu::BindGroupEntry {
            binding: 2,
            resource: wgpu::BindingResource::Sampler(edge),
        },
    ]
}

/// The pipeline layout, its instrumented variant (counters at group 2) and the counters'
/// group layout.
fn pipeline_layouts(
    dev: &wgpu::Device,
    runtime: Runtime,
    layout0: &wgpu::BindGroupLayout,
    layout1: &wgpu::BindGroupLayout,
) -> (
    wgpu::PipelineLayout,
    wgpu::PipelineLayout,
    wgpu::BindGroupLayout,
) {
    let layout = dev.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(runtime.name()),
        bind_group_layouts: &[Some(layout0), Some(layout1)],
        immediate_size: 0,
    });
    let counter_layout = dev.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("counters"),
        entries: &[wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only: false },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        }],
    });
    let layout_counted = dev.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("counted"),
        bind_group_layouts: &[Some(layout0), Some(layout1), Some(&counter_layout)],
        immediate_size: 0,
    });
    (layout, layout_counted, counter_layout)
}

/// The frame uniform (the camera and W_min, [`Prepared::set_view`]).
fn frame_buffer(dev: &wgpu::Device) -> wgpu::Buffer {
    dev.create_buffer(&wgpu::BufferDescriptor {
        label: Some("frame"),
        size: 80,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// The vertex buffer (position, uv, face id: 24 bytes) and the index buffer. The atlas
/// samples its texture at the atlas uv, the others at the face uv.
fn mesh_buffers(
    dev: &wgpu::Device,
    mesh: &super::load::Mesh,
    atlas: bool,
    indices: &[u32],
) -> (wgpu::Buffer, wgpu::Buffer) {
    let mut vdata: Vec<f32> = Vec::with_capacity(mesh.positions.len() * 6);
    let uvs = if atlas { &mesh.atlas_uvs } else { &mesh.uvs };
    for ((p, uv), id) in mesh.positions.iter().zip(uvs).zip(&mesh.face_ids) {
        vdata.extend_from_slice(p);
        vdata.extend_from_slice(uv);
        vdata.push(*id);
    }
    let vertices = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("vertices"),
        contents: bytemuck::cast_slice(&vdata),
        usage: wgpu::BufferUsages::VERTEX,
    });
    let indices = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("indices"),
        contents: bytemuck::cast_slice(indices),
        usage: wgpu::BufferUsages::INDEX,
    });
    (vertices, indices)
}

impl<'g> Prepared<'g> {
    /// Uploads what `runtime` reads from `asset` and builds its bind groups and draws.
    pub fn prepare(gpu: &'g Gpu, asset: &Asset, runtime: Runtime) -> Result<Prepare<'g>> {
        let name = runtime.name();
        if asset.manifest.runtime(runtime).is_none() {
            return Ok(Prepare::Skipped(format!(
                "the asset was not converted for {name}"
            )));
        }
        if asset
            .manifest
            .runtime(runtime)
            .is_some_and(|r| r.layout == format::Layout::Pages)
            && runtime != Runtime::Atlas
        {
            return pages::prepare(gpu, asset, runtime);
        }
        if needs_border(runtime) && !gpu.caps.clamp_to_border {
            return Ok(Prepare::Skipped(format!(
                "{} has no clamp-to-border sampling (ADDRESS_MODE_CLAMP_TO_BORDER)",
                gpu.report.name
            )));
        }
        let separate =
            asset.manifest.coverage == Coverage::OneArrays && coverage_kind(runtime).is_some();
        // The arrays, per class (or per page for naive).
        let colour: Vec<&ArrayData> = if runtime == Runtime::Atlas {
            if asset.mesh.atlas_uvs.is_empty() {
                return Err(VerifyError::file(
                    asset.dir.join("mesh.glb"),
                    "the atlas runtime needs TEXCOORD_1 (atlas uvs), and there is none",
                ));
            }
            vec![asset.atlas_array().ok_or_else(|| {
                VerifyError::file(
                    asset.dir.join("manifest.json"),
                    "runtime atlas has no atlas array",
                )
            })?]
        } else if runtime == Runtime::Naive {
            let pages = asset
                .naive_rects
                .as_ref()
                .map(|r| r.iter().map(|r| r.page).max().map_or(0, |p| p + 1))
                .unwrap_or(0);
            (0..pages)
                .map(|p| {
                    asset.page_array(p).ok_or_else(|| {
                        VerifyError::file(
                            asset.dir.join("manifest.json"),
                            format!("naive page {p} has no array"),
                        )
                    })
                })
                .collect::<Result<_>>()?
        } else {
            asset.class_arrays(runtime, colour_kind(runtime))?
        };
        let coverage: Vec<&ArrayData> = match (separate, coverage_kind(runtime)) {
            (true, Some(k)) => asset.class_arrays(runtime, k)?,
            _ => Vec::new(),
        };
        let band = if runtime == Runtime::Banded {
            Some(asset.band_array().ok_or_else(|| {
                VerifyError::file(
                    asset.dir.join("manifest.json"),
                    "runtime banded has no band array",
                )
            })?)
        } else {
            None
        };
        for a in colour.iter().chain(&coverage).chain(&band) {
            if let Some(why) = unfit(gpu, a) {
                return Ok(Prepare::Skipped(why));
            }
        }
        if runtime.is_traverse() && gpu.caps.binding_arrays {
            if colour.len() as u32 > gpu.caps.max_binding_array_elements {
                return Ok(Prepare::Skipped(format!(
                    "{name}: the asset has {} resolution classes, above the {} binding-array \
                     elements per shader stage of {} (convert with --layout pages)",
                    colour.len(),
                    gpu.caps.max_binding_array_elements,
                    gpu.report.name
                )));
            }
        } else if runtime.is_traverse() {
            let need = colour.len() * if separate { 2 } else { 1 };
            if need as u32 > gpu.caps.max_sampled_textures {
                return Ok(Prepare::Skipped(format!(
                    "{name}: the asset has {} resolution classes ({need} sampled textures with \
                     coverage), above the {} sampled textures per shader stage of {} (and it \
                     has no binding arrays; convert with --layout pages)",
                    colour.len(),
                    gpu.caps.max_sampled_textures,
                    gpu.report.name
                )));
            }
        }
        // The atlas reads no table; its binding gets a word of zeros (not the runtime's bytes).
        static NO_TABLE: [u8; 4] = [0; 4];
        let table = if runtime == Runtime::Atlas {
            Some(&NO_TABLE[..])
        } else {
            asset.tables.get(table_name(runtime)).map(|t| &t[..])
        };
        let table = table.ok_or_else(|| {
            VerifyError::file(
                asset.dir.join("manifest.json"),
                format!("runtime {name} has no {} table", table_name(runtime)),
            )
        })?;
        let corners = if runtime == Runtime::TraverseCorners {
            Some(asset.tables.get("corners").ok_or_else(|| {
                VerifyError::file(
                    asset.dir.join("manifest.json"),
                    "runtime traverse-corners has no corners table",
                )
            })?)
        } else {
            None
        };
        for t in std::iter::once(table).chain(corners.map(|c| &c[..])) {
            if let Some(why) = unfit_table(gpu, t) {
                return Ok(Prepare::Skipped(why));
            }
        }

        gpu.scoped(&format!("preparing {name}"), || {
            Self::build(
                gpu, asset, runtime, separate, &colour, &coverage, band, table, corners,
            )
        })?
        .map(|p| Prepare::Ready(Box::new(p)))
    }

    #[allow(clippy::too_many_arguments)]
    fn build(
        gpu: &'g Gpu,
        asset: &Asset,
        runtime: Runtime,
        separate: bool,
        colour: &[&ArrayData],
        coverage: &[&ArrayData],
        band: Option<&ArrayData>,
        table: &[u8],
        corners: Option<&Vec<u8>>,
    ) -> Result<Prepared<'g>> {
        let dev = &gpu.device;
        let interpolation = if gpu.caps.centroid {
            "centroid"
        } else {
            "sample"
        };
        let arrays = runtime.is_traverse() && gpu.caps.binding_arrays;
        let module_with = |counters: &str| {
            let source = shader_source(
                runtime,
                interpolation,
                counters,
                colour.len(),
                separate,
                arrays,
            );
            dev.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(runtime.name()),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            })
        };
        let module = module_with(NO_COUNTERS);
        let module_counted = module_with(COUNTERS);

        let layout0 = frame_layout(dev, if runtime.is_traverse() { 2 } else { 1 });
        let g1: Vec<wgpu::BindGroupLayoutEntry> = if arrays {
            let count = std::num::NonZeroU32::new(colour.len() as u32);
            (0..if separate { 2 } else { 1 })
                .map(|b| wgpu::BindGroupLayoutEntry {
                    count,
                    ..texture_entry(b)
                })
                .collect()
        } else {
            let g1_count = match runtime {
                Runtime::Naive | Runtime::Bordered | Runtime::Atlas => 1,
                Runtime::Discard | Runtime::DiscardPlain | Runtime::Banded => 2,
                _ => colour.len() * if separate { 2 } else { 1 },
            };
            (0..g1_count as u32).map(texture_entry).collect()
        };
        let layout1 = dev.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("arrays"),
            entries: &g1,
        });
        let (layout, layout_counted, counter_layout) =
            pipeline_layouts(dev, runtime, &layout0, &layout1);
        let frame = frame_buffer(dev);
        let edge = sampler(gpu, wgpu::AddressMode::ClampToEdge, "clamp-to-edge");
        let border = if gpu.caps.clamp_to_border {
            sampler(gpu, wgpu::AddressMode::ClampToBorder, "clamp-to-border")
        } else {
            // Only the baselines run without it, and they never use binding 1.
            sampler(gpu, wgpu::AddressMode::ClampToEdge, "clamp-to-edge")
        };
        let table_buf = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(table_name(runtime)),
            contents: table,
            usage: wgpu::BufferUsages::STORAGE,
        });
        let corner_buf = corners.map(|c| {
            dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("corners"),
                contents: c,
                usage: wgpu::BufferUsages::STORAGE,
            })
        });
        let mut e0 = frame_entries(&frame, &border, &edge);
        e0.push(wgpu::BindGroupEntry {
            binding: 3,
            resource: table_buf.as_entire_binding(),
        });
        if runtime.is_traverse() {
            // Plain traverse never reads binding 4; the traverse table stands in for it.
            e0.push(wgpu::BindGroupEntry {
                binding: 4,
                resource: corner_buf
                    .as_ref()
                    .unwrap_or(&table_buf)
                    .as_entire_binding(),
            });
        }
        let group0 = dev.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("frame"),
            layout: &layout0,
            entries: &e0,
        });

        let views: Vec<wgpu::TextureView> = colour.iter().map(|a| upload(gpu, a)).collect();
        let cover_views: Vec<wgpu::TextureView> = coverage.iter().map(|a| upload(gpu, a)).collect();
        let view_refs: Vec<&wgpu::TextureView> = views.iter().collect();
        let cover_refs: Vec<&wgpu::TextureView> = cover_views.iter().collect();
        let band_view = band.map(|a| upload(gpu, a));
        let mut gpu_bytes: u64 = colour
            .iter()
            .chain(coverage)
            .chain(&band)
            .map(|a| a.bytes())
            .sum();
        if runtime != Runtime::Atlas {
            gpu_bytes += table.len() as u64 + corners.map_or(0, |c| c.len() as u64);
        }

        // Triangles grouped by class (or page); traverse draws everything in one group.
        let mesh = &asset.mesh;
        let key = |t: usize| -> usize {
            let f = mesh.triangle_face(t) as usize;
            match runtime {
                Runtime::Naive => asset
                    .naive_rects
                    .as_ref()
                    .and_then(|r| r.get(f))
                    .map_or(0, |r| r.page as usize),
                Runtime::Traverse | Runtime::TraverseCorners | Runtime::Atlas => 0,
                // Banded's own table holds the class (it reads no `faces`).
                Runtime::Banded => asset
                    .bands
                    .as_ref()
                    .and_then(|r| r.get(f))
                    .map_or(0, |r| r.class as usize),
                _ => asset
                    .faces
                    .as_ref()
                    .and_then(|r| r.get(f))
                    .map_or(0, |r| r.class as usize),
            }
        };
        let groups = if runtime.is_traverse() {
            1
        } else {
            colour.len()
        };
        let mut by_group: Vec<Vec<u32>> = vec![Vec::new(); groups];
        for t in 0..mesh.triangles() {
            if let Some(g) = by_group.get_mut(key(t)) {
                g.extend_from_slice(&mesh.indices[3 * t..3 * t + 3]);
            }
        }
        let mut indices = Vec::with_capacity(mesh.indices.len());
        let mut draws = Vec::new();
        for (g, idx) in by_group.iter().enumerate() {
            if idx.is_empty() {
                continue;
            }
            let start = indices.len() as u32;
            indices.extend_from_slice(idx);
            let range = start..indices.len() as u32;
            let entries: Vec<wgpu::BindGroupEntry> = match runtime {
                Runtime::Naive | Runtime::Bordered | Runtime::Atlas => {
                    vec![wgpu::BindGroupEntry {
                        binding: 0,
                        resource: wgpu::BindingResource::TextureView(&views[g]),
                    }]
                }
                Runtime::Discard | Runtime::DiscardPlain | Runtime::Banded => vec![
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: wgpu::BindingResource::TextureView(&views[g]),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        // Banded: its band array; the others: the class's one-array.
                        resource: wgpu::BindingResource::TextureView(
                            band_view
                                .as_ref()
                                .or(cover_views.get(g))
                                .unwrap_or(&views[g]),
                        ),
                    },
                ],
                _ if arrays => {
                    let mut e = vec![wgpu::BindGroupEntry {
                        binding: 0,
                        resource: wgpu::BindingResource::TextureViewArray(&view_refs),
                    }];
                    if separate {
                        e.push(wgpu::BindGroupEntry {
                            binding: 1,
                            resource: wgpu::BindingResource::TextureViewArray(&cover_refs),
                        });
                    }
                    e
                }
                _ => views
                    .iter()
                    .chain(&cover_views)
                    .enumerate()
                    .map(|(b, v)| wgpu::BindGroupEntry {
                        binding: b as u32,
                        resource: wgpu::BindingResource::TextureView(v),
                    })
                    .collect(),
            };
            let bg = dev.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("arrays"),
                layout: &layout1,
                entries: &entries,
            });
            draws.push((bg, range));
        }
        let (vertices, indices) = mesh_buffers(dev, mesh, runtime == Runtime::Atlas, &indices);
        let mut constants = Vec::new();
        // Grey arrays (rg*: value, alpha role) are widened to RGBA after each lookup.
        let grey = colour.first().is_some_and(|a| a.format.is_grey());
        constants.push(("GREY", if grey { 1.0 } else { 0.0 }));
        if coverage_kind(runtime).is_some() {
            constants.push(("SEPARATE_COVERAGE", if separate { 1.0 } else { 0.0 }));
        }
        if runtime.is_traverse() {
            let corners = runtime == Runtime::TraverseCorners;
            constants.push(("CORNERS", if corners { 1.0 } else { 0.0 }));
        }
        Ok(Prepared {
            gpu,
            runtime,
            module,
            layout,
            constants,
            frame,
            group0,
            draws,
            vertices,
            indices,
            gpu_bytes,
            pipelines: std::cell::RefCell::new(Vec::new()),
            module_counted,
            layout_counted,
            counter_layout,
        })
    }

    /// The pipeline at `samples` per pixel; `counted`: the instrumented variant whose shader
    /// counts lookups and invocations (group 2).
    fn pipeline(&self, samples: u32, counted: bool) -> wgpu::RenderPipeline {
        let key = (samples, counted);
        if let Some((_, p)) = self.pipelines.borrow().iter().find(|(k, _)| *k == key) {
            return p.clone();
        }
        let (module, layout) = if counted {
            (&self.module_counted, &self.layout_counted)
        } else {
            (&self.module, &self.layout)
        };
        let attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x2, 2 => Float32];
        let options = wgpu::PipelineCompilationOptions {
            constants: &self.constants,
            ..Default::default()
        };
        let p = self
            .gpu
            .device
            .create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(self.runtime.name()),
                layout: Some(layout),
                vertex: wgpu::VertexState {
                    module,
                    entry_point: Some("vs"),
                    compilation_options: options.clone(),
                    buffers: &[Some(wgpu::VertexBufferLayout {
                        array_stride: 24,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &attrs,
                    })],
                },
                primitive: wgpu::PrimitiveState {
                    topology: wgpu::PrimitiveTopology::TriangleList,
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::Less),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState {
                    count: samples,
                    mask: !0,
                    alpha_to_coverage_enabled: false,
                },
                fragment: Some(wgpu::FragmentState {
                    module,
                    entry_point: Some("fs"),
                    compilation_options: options,
                    targets: &[Some(TARGET_FORMAT.into())],
                }),
                multiview_mask: None,
                cache: None,
            });
        self.pipelines.borrow_mut().push((key, p.clone()));
        p
    }

    /// Writes `view`'s camera into the frame uniform.
    fn set_view(&self, view: &View) {
        let mut uniform = [0f32; 20];
        for (col, chunk) in uniform[..16].chunks_exact_mut(4).enumerate() {
            for (row, v) in chunk.iter_mut().enumerate() {
                *v = view.view_proj[row][col] as f32;
            }
        }
        uniform[16] = W_MIN;
        self.gpu
            .queue
            .write_buffer(&self.frame, 0, bytemuck::cast_slice(&uniform));
    }

    fn targets(&self, w: u32, h: u32, samples: u32) -> Result<Targets> {
        let gpu = self.gpu;
        if w == 0 || h == 0 || w > gpu.caps.max_texture_side || h > gpu.caps.max_texture_side {
            return Err(VerifyError::Usage(format!(
                "image size {w}x{h} is outside 1..={}",
                gpu.caps.max_texture_side
            )));
        }
        let extent = wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        };
        let target = |format, samples, usage| {
            gpu.device.create_texture(&wgpu::TextureDescriptor {
                label: None,
                size: extent,
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
                texture_binding_view_dimension: None,
            })
        };
        let resolved = target(
            TARGET_FORMAT,
            1,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        );
        let msaa = (samples > 1).then(|| {
            target(
                TARGET_FORMAT,
                samples,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
            )
        });
        let depth = target(
            DEPTH_FORMAT,
            samples,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        );
        Ok(Targets {
            extent,
            resolved_view: resolved.create_view(&Default::default()),
            msaa_view: msaa.as_ref().map(|t| t.create_view(&Default::default())),
            depth_view: depth.create_view(&Default::default()),
            resolved,
        })
    }

    /// Records one frame: clear, draw every group, resolve.
    fn encode_pass(
        &self,
        enc: &mut wgpu::CommandEncoder,
        t: &Targets,
        pipeline: &wgpu::RenderPipeline,
        timestamps: Option<&wgpu::QuerySet>,
        counters: Option<&wgpu::BindGroup>,
    ) {
        let (view, resolve_target) = match &t.msaa_view {
            Some(m) => (m, Some(&t.resolved_view)),
            None => (&t.resolved_view, None),
        };
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some(self.runtime.name()),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: if resolve_target.is_some() {
                        wgpu::StoreOp::Discard
                    } else {
                        wgpu::StoreOp::Store
                    },
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &t.depth_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: timestamps.map(|q| wgpu::RenderPassTimestampWrites {
                query_set: q,
                beginning_of_pass_write_index: Some(0),
                end_of_pass_write_index: Some(1),
            }),
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &self.group0, &[]);
        if let Some(c) = counters {
            pass.set_bind_group(2, c, &[]);
        }
        pass.set_vertex_buffer(0, self.vertices.slice(..));
        pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
        for (bg, range) in &self.draws {
            pass.set_bind_group(1, bg, &[]);
            pass.draw_indexed(range.clone(), 0, 0..1);
        }
    }

    /// Draw calls per frame.
    pub fn draw_calls(&self) -> usize {
        self.draws.len()
    }

    /// Renders `view` with `samples` per pixel, resolves and reads back.
    pub fn render(&self, view: &View, samples: u32) -> Result<Image> {
        let gpu = self.gpu;
        let (w, h) = (view.width, view.height);
        let bpr = (w * 8).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let readback = gpu.scoped(&format!("rendering {}", self.runtime.name()), || {
            self.set_view(view);
            let pipeline = self.pipeline(samples, false);
            let t = self.targets(w, h, samples)?;
            let buf = gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("readback"),
                size: bpr as u64 * h as u64,
                usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                mapped_at_creation: false,
            });
            let mut enc = gpu.device.create_command_encoder(&Default::default());
            self.encode_pass(&mut enc, &t, &pipeline, None, None);
            enc.copy_texture_to_buffer(
                wgpu::TexelCopyTextureInfo {
                    texture: &t.resolved,
                    mip_level: 0,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::TexelCopyBufferInfo {
                    buffer: &buf,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(bpr),
                        rows_per_image: Some(h),
                    },
                },
                t.extent,
            );
            gpu.queue.submit([enc.finish()]);
            Ok::<_, VerifyError>(buf)
        })??;
        let bytes = gpu.read_buffer(&readback)?;
        let mut rgba = Vec::with_capacity(w as usize * h as usize * 4);
        for y in 0..h as usize {
            let row = &bytes[y * bpr as usize..y * bpr as usize + w as usize * 8];
            rgba.extend(
                row.chunks_exact(2)
                    .map(|b| ptex::utils::half_to_f32(u16::from_le_bytes([b[0], b[1]]))),
            );
        }
        Ok(Image {
            width: w,
            height: h,
            rgba,
        })
    }

    /// Frame time of `view` at `samples`: `warmup` frames, then the median, min and max of
    /// `frames`, from GPU timestamps around the pass where the device has them, else CPU time
    /// around submit and wait.
    pub fn time(&self, view: &View, samples: u32, warmup: u32, frames: u32) -> Result<Timing> {
        let gpu = self.gpu;
        let gpu_timer = gpu.caps.timestamps;
        let mut ms: Vec<f64> = Vec::with_capacity(frames as usize);
        gpu.scoped(&format!("timing {}", self.runtime.name()), || {
            self.set_view(view);
            let pipeline = self.pipeline(samples, false);
            let t = self.targets(view.width, view.height, samples)?;
            let queries = gpu_timer.then(|| {
                gpu.device.create_query_set(&wgpu::QuerySetDescriptor {
                    label: Some("pass time"),
                    ty: wgpu::QueryType::Timestamp,
                    count: 2,
                })
            });
            let resolve = gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("timestamps"),
                size: 16,
                usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            });
            for i in 0..warmup + frames {
                let read = gpu.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("timestamps read"),
                    size: 16,
                    usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                    mapped_at_creation: false,
                });
                let mut enc = gpu.device.create_command_encoder(&Default::default());
                self.encode_pass(&mut enc, &t, &pipeline, queries.as_ref(), None);
                if let Some(q) = &queries {
                    enc.resolve_query_set(q, 0..2, &resolve, 0);
                    enc.copy_buffer_to_buffer(&resolve, 0, &read, 0, 16);
                }
                let start = std::time::Instant::now();
                gpu.queue.submit([enc.finish()]);
                gpu.device
                    .poll(wgpu::PollType::wait_indefinitely())
                    .map_err(|e| VerifyError::Gpu(format!("waiting for a frame: {e}")))?;
                let cpu = start.elapsed().as_secs_f64() * 1e3;
                if i < warmup {
                    continue;
                }
                if gpu_timer {
                    let b = gpu.read_buffer(&read)?;
                    let t0 = u64::from_le_bytes(b[0..8].try_into().unwrap_or_default());
                    let t1 = u64::from_le_bytes(b[8..16].try_into().unwrap_or_default());
                    let period = gpu.queue.get_timestamp_period() as f64;
                    ms.push(t1.saturating_sub(t0) as f64 * period * 1e-6);
                } else {
                    ms.push(cpu);
                }
            }
            Ok::<_, VerifyError>(())
        })??;
        ms.sort_by(f64::total_cmp);
        let (Some(&min), Some(&max)) = (ms.first(), ms.last()) else {
            return Err(VerifyError::Usage("timing needs at least one frame".into()));
        };
        Ok(Timing {
            median_ms: ms[ms.len() / 2],
            min_ms: min,
            max_ms: max,
            timer: if gpu_timer { "gpu-timestamp" } else { "cpu" },
            frames,
        })
    }

    /// Texture lookups per shaded sample (fragment invocation), counted by the instrumented
    /// variant of the runtime's shader: every lookup and every invocation adds to a
    /// storage-buffer counter.
    pub fn fetches_per_sample(&self, view: &View, samples: u32) -> Result<f64> {
        let gpu = self.gpu;
        let dev = &gpu.device;
        let read = gpu.scoped(
            &format!("counting {}'s lookups", self.runtime.name()),
            || {
                self.set_view(view);
                let pipeline = self.pipeline(samples, true);
                let t = self.targets(view.width, view.height, samples)?;
                let counters = dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("counters"),
                    contents: &[0u8; 8],
                    usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                });
                let group = dev.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("counters"),
                    layout: &self.counter_layout,
                    entries: &[wgpu::BindGroupEntry {
                        binding: 0,
                        resource: counters.as_entire_binding(),
                    }],
                });
                let read = dev.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("counters read"),
                    size: 8,
                    usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                    mapped_at_creation: false,
                });
                let mut enc = dev.create_command_encoder(&Default::default());
                self.encode_pass(&mut enc, &t, &pipeline, None, Some(&group));
                enc.copy_buffer_to_buffer(&counters, 0, &read, 0, 8);
                gpu.queue.submit([enc.finish()]);
                Ok::<_, VerifyError>(read)
            },
        )??;
        let b = gpu.read_buffer(&read)?;
        let fetches = u32::from_le_bytes(b[0..4].try_into().unwrap_or_default());
        let invocations = u32::from_le_bytes(b[4..8].try_into().unwrap_or_default());
        Ok(if invocations == 0 {
            0.0
        } else {
            fetches as f64 / invocations as f64
        })
    }
}

/// A runtime's frame time (`report.json`: `time_ms`, `time_ms_min`, `time_ms_max`, `timer`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    pub median_ms: f64,
    pub min_ms: f64,
    pub max_ms: f64,
    /// "gpu-timestamp" or "cpu".
    pub timer: &'static str,
    pub frames: u32,
}

/// The render targets of one frame size and sample count.
struct Targets {
    extent: wgpu::Extent3d,
    resolved: wgpu::Texture,
    resolved_view: wgpu::TextureView,
    msaa_view: Option<wgpu::TextureView>,
    depth_view: wgpu::TextureView,
}
