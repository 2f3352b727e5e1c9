//! The integration example (docs/integration.md): what an engine does with a ptexpack OUTDIR
//! converted with `--layout pages`, using the format crate alone — the manifest, the page
//! and band tables, the KTX2 page arrays and mesh.glb — and the runtime WGSL library, drawn
//! in one draw call headless with wgpu and read back as sRGB.

use std::path::Path;

use format::manifest::{ArrayEntry, BandRecord, Manifest, PageRecord};
use format::{ArrayKind, Runtime, TexelFormat};
use wgpu::{util::DeviceExt, TextureView as View};

pub type Error = Box<dyn std::error::Error>;

/// Uploads an array's level 0 (pages and bands have one level; zstd levels inflated) as a
/// 2D array texture.
fn texture(dev: &wgpu::Device, q: &wgpu::Queue, dir: &Path, a: &ArrayEntry) -> Result<View, Error> {
    let file = &a.files.first().ok_or("an array without files")?.file;
    let bytes = std::fs::read(dir.join(file)).map_err(|e| format!("{file}: {e}"))?;
    let r = ktx2::Reader::new(&bytes[..]).map_err(|e| format!("{file}: {e:?}"))?;
    let l = r.levels().next().ok_or(format!("{file}: no levels"))?.data;
    let data = match r.header().supercompression_scheme {
        Some(ktx2::SupercompressionScheme::Zstandard) => zstd::decode_all(l)?,
        _ => l.to_vec(),
    };
    use {wgpu::TextureFormat as W, TexelFormat as T};
    let format = match a.format {
        T::Rgba8Unorm => W::Rgba8Unorm,
        T::Rgba8Srgb => W::Rgba8UnormSrgb,
        T::Rgba16Float => W::Rgba16Float,
        T::Rgba32Float => W::Rgba32Float,
        T::Rg8Unorm => W::Rg8Unorm,
        T::Rg16Float => W::Rg16Float,
        T::Rg32Float => W::Rg32Float,
        other => return Err(format!("{file}: {other} is not a page format").into()),
    };
    let size = wgpu::Extent3d { width: a.width, height: a.height, depth_or_array_layers: a.layers };
    let desc = wgpu::TextureDescriptor {
        label: Some(&a.name),
        size,
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
        texture_binding_view_dimension: Some(wgpu::TextureViewDimension::D2Array),
    };
    let order = wgpu::util::TextureDataOrder::LayerMajor;
    let tex = dev.create_texture_with_data(q, &desc, order, &data);
    let dimension = Some(wgpu::TextureViewDimension::D2Array);
    Ok(tex.create_view(&wgpu::TextureViewDescriptor { dimension, ..Default::default() }))
}

/// mesh.glb's triangles: (position, face uv, face id) per vertex, and the indices.
pub fn mesh(path: &Path) -> Result<(Vec<f32>, Vec<u32>), Error> {
    let (doc, buffers, _) = gltf::import(path)?;
    let (mut v, mut idx) = (Vec::new(), Vec::new());
    for prim in doc.meshes().flat_map(|m| m.primitives().collect::<Vec<_>>()) {
        let r = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
        let base = (v.len() / 6) as u32;
        let pos = r.read_positions().ok_or("no POSITION")?;
        let uv = r.read_tex_coords(0).ok_or("no TEXCOORD_0")?.into_f32();
        let acc = prim
            .attributes()
            .find(|(s, _)| *s == gltf::Semantic::Extras("FACEID".into()))
            .ok_or("no _FACEID")?
            .1;
        let ids =
            gltf::accessor::Iter::<f32>::new(acc, |b| buffers.get(b.index()).map(|d| &d.0[..]))
                .ok_or("_FACEID unreadable")?;
        for ((p, t), id) in pos.zip(uv).zip(ids) {
            v.extend_from_slice(&[p[0], p[1], p[2], t[0], t[1], id]);
        }
        idx.extend(r.read_indices().ok_or("no indices")?.into_u32().map(|i| i + base));
    }
    Ok((v, idx))
}

/// Renders `runtime` (banded or discard-plain) of the OUTDIR `dir` at `view_proj`
/// (row-major clip-from-world, depth 0..1) into `width` × `height` at `samples` per pixel:
/// 8-bit sRGB RGB rows, top row first.
pub fn render(
    dir: &Path,
    runtime: Runtime,
    view_proj: [[f32; 4]; 4],
    (width, height): (u32, u32),
    samples: u32,
) -> Result<Vec<u8>, Error> {
    let m = Manifest::read(dir)?;
    let rt = m.runtime(runtime).ok_or(format!("not converted for {runtime}"))?;
    let entry = match runtime {
        Runtime::Banded => "fs_banded",
        Runtime::DiscardPlain => "fs_discard_plain",
        _ => {
            return Err(format!("this example draws banded and discard-plain, not {runtime}").into())
        }
    };
    let array = |kind: fn(ArrayKind) -> bool| {
        rt.arrays.iter().filter_map(|n| m.array(n)).find(|a| kind(a.kind)).ok_or("no such array")
    };
    // Checked against the record layout; fails where the asset is not in --layout pages.
    let pages = m.read_table_bytes::<PageRecord>(dir)?;
    let bands = match runtime {
        Runtime::Banded => m.read_table_bytes::<BandRecord>(dir)?,
        _ => vec![0; 4],
    };
    let (vertices, indices) = mesh(&dir.join(&m.mesh_file))?;

    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = pollster::block_on(instance.request_adapter(&Default::default()))?;
    // WebGPU's default limits and no features: what a browser gives.
    let (dev, queue) = pollster::block_on(adapter.request_device(&Default::default()))?;
    let page = array(ArrayKind::is_pages)?;
    let (page_view, grey) = (texture(&dev, &queue, dir, page)?, page.format.is_grey());
    let band_view = match runtime {
        Runtime::Banded => Some(texture(&dev, &queue, dir, array(|k| k == ArrayKind::Band)?)?),
        _ => None,
    };
    let source = format!("{}\n{}", format::wgsl::LIBRARY, include_str!("engine.wgsl"));
    let module = dev.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("engine"),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    let target = wgpu::TextureFormat::Rgba16Float;
    let attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x2, 2 => Float32];
    let pipeline = dev.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(entry),
        layout: None,
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs"),
            compilation_options: Default::default(),
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: 24,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &attributes,
            })],
        },
        primitive: Default::default(),
        depth_stencil: Some(wgpu::DepthStencilState {
            format: wgpu::TextureFormat::Depth32Float,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: wgpu::MultisampleState { count: samples, ..Default::default() },
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some(entry),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants: &[("GREY", if grey { 1.0 } else { 0.0 })],
                ..Default::default()
            },
            targets: &[Some(target.into())],
        }),
        multiview_mask: None,
        cache: None,
    });
    let buffer = |contents: &[u8], usage| {
        dev.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: None, contents, usage })
    };
    let cam: [f32; 16] = std::array::from_fn(|i| view_proj[i % 4][i / 4]); // WGSL: column-major
    let (uniform, storage) = (wgpu::BufferUsages::UNIFORM, wgpu::BufferUsages::STORAGE);
    let bufs = [
        buffer(bytemuck::cast_slice(&cam), uniform),
        buffer(&pages, storage),
        buffer(&bands, storage),
    ];
    let samp = dev.create_sampler(&wgpu::SamplerDescriptor {
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        ..Default::default()
    });
    use wgpu::{BindGroupEntry as E, BindingResource as B};
    let mut entries = vec![
        E { binding: 0, resource: bufs[0].as_entire_binding() },
        E { binding: 1, resource: B::Sampler(&samp) },
        E { binding: 2, resource: bufs[1].as_entire_binding() },
        E { binding: 4, resource: B::TextureView(&page_view) },
    ];
    if let Some(b) = &band_view {
        entries.push(E { binding: 3, resource: bufs[2].as_entire_binding() });
        entries.push(E { binding: 5, resource: B::TextureView(b) });
    }
    let group = dev.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout: &pipeline.get_bind_group_layout(0),
        entries: &entries,
    });
    let target_tex = |format, samples, usage| {
        dev.create_texture(&wgpu::TextureDescriptor {
            label: None,
            size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: samples,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage,
            view_formats: &[],
            texture_binding_view_dimension: None,
        })
    };
    let attach = wgpu::TextureUsages::RENDER_ATTACHMENT;
    let resolved = target_tex(target, 1, attach | wgpu::TextureUsages::COPY_SRC);
    let msaa = (samples > 1).then(|| target_tex(target, samples, attach));
    let depth = target_tex(wgpu::TextureFormat::Depth32Float, samples, attach);
    let (resolved_view, depth_view) =
        (resolved.create_view(&Default::default()), depth.create_view(&Default::default()));
    let msaa_view = msaa.map(|t| t.create_view(&Default::default()));
    let bpr = (width * 8).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
    let readback = dev.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size: bpr as u64 * height as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let (vb, ib) = (
        buffer(bytemuck::cast_slice(&vertices), wgpu::BufferUsages::VERTEX),
        buffer(bytemuck::cast_slice(&indices), wgpu::BufferUsages::INDEX),
    );
    let mut enc = dev.create_command_encoder(&Default::default());
    {
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: msaa_view.as_ref().unwrap_or(&resolved_view),
                depth_slice: None,
                resolve_target: msaa_view.as_ref().map(|_| &resolved_view),
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &depth_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            ..Default::default()
        });
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &group, &[]);
        pass.set_vertex_buffer(0, vb.slice(..));
        pass.set_index_buffer(ib.slice(..), wgpu::IndexFormat::Uint32);
        // The whole asset, every class, in one draw.
        pass.draw_indexed(0..indices.len() as u32, 0, 0..1);
    }
    enc.copy_texture_to_buffer(
        resolved.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &readback,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(bpr),
                rows_per_image: None,
            },
        },
        resolved.size(),
    );
    queue.submit([enc.finish()]);
    readback.slice(..).map_async(wgpu::MapMode::Read, |_| {});
    dev.poll(wgpu::PollType::wait_indefinitely())?;
    let data = readback.slice(..).get_mapped_range().map_err(|e| format!("readback: {e:?}"))?;
    let srgb = format::srgb::tables();
    let rows =
        data.chunks_exact(bpr as usize).flat_map(|r| r[..width as usize * 8].chunks_exact(8));
    let rgb = rows.flat_map(|px| px[..6].chunks_exact(2)).map(|c| {
        let x = half::f16::from_le_bytes([c[0], c[1]]).to_f32();
        srgb.encode(if x.is_finite() { x } else { 0.0 })
    });
    Ok(rgb.collect())
}
