//! The page layout (`convert --layout pages`): every runtime reads its texels from one page
//! array (two with banded's band array) whatever the class count, and the whole asset is one
//! draw. The fragment shaders are thin wrappers (`shaders/pages/`) around the format crate's
//! runtime library (`format::wgsl::LIBRARY`), which filters between a face's levels itself,
//! every lookup clamped to the face's rectangle, and knows a face's coverage from it: so no
//! clamp-to-border sampler and no one-arrays (what WebGPU lacks and what its limits bound).

use format::manifest::{CornersRecord, NaiveRect, Record, TraverseRecord};
use format::Runtime;
use wgpu::util::DeviceExt;

use super::{
    frame_buffer, frame_entries, frame_layout, mesh_buffers, pipeline_layouts, sampler,
    texture_entry, unfit, unfit_table, upload, Prepare, Prepared, COMMON,
};
use crate::error::{Result, VerifyError};
use crate::gpu::Gpu;
use crate::load::Asset;

const PAGES_COMMON: &str = include_str!("../shaders/pages/common.wgsl");

/// The runtime's wrapper (after common.wgsl, the library and pages/common.wgsl).
fn wrapper(runtime: Runtime) -> &'static str {
    match runtime {
        Runtime::Naive => include_str!("../shaders/pages/naive.wgsl"),
        Runtime::Bordered => include_str!("../shaders/pages/bordered.wgsl"),
        Runtime::Traverse | Runtime::TraverseCorners => {
            include_str!("../shaders/pages/traverse.wgsl")
        }
        Runtime::DiscardPlain => include_str!("../shaders/pages/discard_plain.wgsl"),
        Runtime::Discard => include_str!("../shaders/pages/discard.wgsl"),
        Runtime::Banded => include_str!("../shaders/pages/banded.wgsl"),
        // The atlas has its own one texture in either layout (render.rs draws it).
        Runtime::Atlas => include_str!("../shaders/atlas.wgsl"),
    }
}

/// A page-layout runtime's whole WGSL: the verifier's common.wgsl (camera, vertex stage,
/// counters), the format crate's library unchanged, and the runtime's wrapper.
#[doc(hidden)] // pub for the tests (tests/it/render.rs), not an API
pub fn shader_source(runtime: Runtime, interpolation: &str, counters: &str) -> String {
    let mut s = COMMON
        .replace("INTERPOLATION", interpolation)
        .replace("COUNTERS_PRELUDE", counters);
    s.push_str(format::wgsl::LIBRARY);
    s.push_str(PAGES_COMMON);
    s.push_str(wrapper(runtime));
    s
}

/// Checks what `runtime` reads in the page layout and prepares its one draw.
pub(super) fn prepare<'g>(gpu: &'g Gpu, asset: &Asset, runtime: Runtime) -> Result<Prepare<'g>> {
    let name = runtime.name();
    let missing = |what: String| VerifyError::file(asset.dir.join("manifest.json"), what);
    let (page, page_table) = asset
        .runtime_pages(runtime)
        .ok_or_else(|| missing(format!("runtime {name} (layout pages) has no page array")))?;
    // Binding 3: the page table (naive: its rectangles); then the runtime's own tables.
    let mut tables: Vec<&str> = vec![match runtime {
        Runtime::Naive => NaiveRect::TABLE,
        _ => page_table
            .ok_or_else(|| missing(format!("runtime {name} (layout pages) has no page table")))?,
    }];
    match runtime {
        Runtime::Banded => tables.push("bands"),
        Runtime::Traverse => tables.extend([TraverseRecord::TABLE, TraverseRecord::TABLE]),
        Runtime::TraverseCorners => tables.extend([TraverseRecord::TABLE, CornersRecord::TABLE]),
        _ => {}
    }
    let bytes: Vec<&[u8]> = tables
        .iter()
        .map(|t| {
            asset
                .tables
                .get(*t)
                .map(|b| &b[..])
                .ok_or_else(|| missing(format!("runtime {name} has no {t} table")))
        })
        .collect::<Result<_>>()?;
    let band = if runtime == Runtime::Banded {
        Some(
            asset
                .band_array()
                .ok_or_else(|| missing("runtime banded has no band array".into()))?,
        )
    } else {
        None
    };
    for a in std::iter::once(page).chain(band) {
        if let Some(why) = unfit(gpu, a) {
            return Ok(Prepare::Skipped(why));
        }
    }
    if let Some(why) = bytes.iter().find_map(|t| unfit_table(gpu, t)) {
        return Ok(Prepare::Skipped(why));
    }
    gpu.scoped(&format!("preparing {name}"), || {
        build(gpu, asset, runtime, page, band, &bytes)
    })
    .map(|p| Prepare::Ready(Box::new(p)))
}

fn build<'g>(
    gpu: &'g Gpu,
    asset: &Asset,
    runtime: Runtime,
    page: &crate::load::ArrayData,
    band: Option<&crate::load::ArrayData>,
    tables: &[&[u8]],
) -> Prepared<'g> {
    let dev = &gpu.device;
    let interpolation = if gpu.caps.centroid {
        "centroid"
    } else {
        "sample"
    };
    let module_with = |counters: &str| {
        dev.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(runtime.name()),
            source: wgpu::ShaderSource::Wgsl(
                shader_source(runtime, interpolation, counters).into(),
            ),
        })
    };
    let module = module_with(super::NO_COUNTERS);
    let module_counted = module_with(super::COUNTERS);
    let layout0 = frame_layout(dev, tables.len() as u32);
    let textures = 1 + band.is_some() as u32;
    let layout1 = dev.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("pages"),
        entries: &(0..textures).map(texture_entry).collect::<Vec<_>>(),
    });
    let (layout, layout_counted, counter_layout) =
        pipeline_layouts(dev, runtime, &layout0, &layout1);
    let frame = frame_buffer(dev);
    // The library clamps every lookup itself: both samplers are clamp-to-edge.
    let edge = sampler(gpu, wgpu::AddressMode::ClampToEdge, "clamp-to-edge");
    let buffers: Vec<wgpu::Buffer> = tables
        .iter()
        .map(|t| {
            dev.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("table"),
                contents: t,
                usage: wgpu::BufferUsages::STORAGE,
            })
        })
        .collect();
    let mut e0 = frame_entries(&frame, &edge, &edge);
    e0.extend(
        buffers
            .iter()
            .enumerate()
            .map(|(i, b)| wgpu::BindGroupEntry {
                binding: 3 + i as u32,
                resource: b.as_entire_binding(),
            }),
    );
    let group0 = dev.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("frame"),
        layout: &layout0,
        entries: &e0,
    });
    let page_view = upload(gpu, page);
    let band_view = band.map(|b| upload(gpu, b));
    let mut e1 = vec![wgpu::BindGroupEntry {
        binding: 0,
        resource: wgpu::BindingResource::TextureView(&page_view),
    }];
    if let Some(v) = &band_view {
        e1.push(wgpu::BindGroupEntry {
            binding: 1,
            resource: wgpu::BindingResource::TextureView(v),
        });
    }
    let group1 = dev.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("pages"),
        layout: &layout1,
        entries: &e1,
    });
    // Traverse binds its traverse table twice where it has no corners: count it once.
    let mut table_bytes: Vec<&[u8]> = tables.to_vec();
    table_bytes.dedup_by_key(|t| t.as_ptr());
    let gpu_bytes = page.bytes()
        + band.map_or(0, |b| b.bytes())
        + table_bytes.iter().map(|t| t.len() as u64).sum::<u64>();
    let mesh = &asset.mesh;
    let (vertices, indices) = mesh_buffers(dev, mesh, false, &mesh.indices);
    let grey = page.format.is_grey();
    let mut constants = vec![("GREY", if grey { 1.0 } else { 0.0 })];
    if runtime.is_traverse() {
        let corners = runtime == Runtime::TraverseCorners;
        constants.push(("CORNERS", if corners { 1.0 } else { 0.0 }));
    }
    Prepared {
        gpu,
        runtime,
        module,
        layout,
        constants,
        frame,
        group0,
        draws: vec![(group1, 0..mesh.indices.len() as u32)],
        vertices,
        indices,
        gpu_bytes,
        pipelines: std::cell::RefCell::new(Vec::new()),
        module_counted,
        layout_counted,
        counter_layout,
    }
}
