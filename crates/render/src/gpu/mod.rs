//! The wgpu back-end (cargo feature `gpu`): the same frames as the software rasteriser,
//! drawn by a GPU, or by Mesa's software Vulkan (lavapipe) where there is none.
//!
//! [`GpuScene`] holds a device, a queue and the pipeline for one colour format, and records
//! a [`RenderFrame`] into any colour target of that format: the viewer draws into its window's
//! surface with it. [`GpuRasteriser`] is the headless [`Backend`]: it draws into an
//! offscreen sRGB texture and reads the image back.
//!
//! The projection and the shading are the software rasteriser's (the camera's pinhole
//! model, depth as 1/w with the nearer sample kept and the earlier of equal depths, two-sided
//! Blinn–Phong per pixel, the environment map of Figure 2.12, linear colour written to an
//! sRGB target). The images differ only where the two rasterisers' conventions do: edge
//! pixels (wgpu's top-left rule against the software's inclusive edges), perspective-correct
//! against screen-linear interpolation of normals, and exact against tabled sRGB. The test
//! `tests/backends.rs` bounds the difference by a PSNR.

pub mod geometry;

use image::RgbImage;
use wgpu::util::DeviceExt;

use crate::RenderError;
use crate::backend::{Backend, RenderFrame};
use crate::shading::Light;

/// The depth buffer's format.
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// The offscreen target's format: linear colour in, 8-bit sRGB out, as the software
/// rasteriser writes.
const OFFSCREEN_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;

fn gpu_error(what: impl std::fmt::Display) -> RenderError {
    RenderError::Gpu(what.to_string())
}

/// A GPU device and the pipeline that draws [`RenderFrame`]s into targets of one colour format.
pub struct GpuScene {
    device: wgpu::Device,
    queue: wgpu::Queue,
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    format: wgpu::TextureFormat,
    adapter: wgpu::AdapterInfo,
    depth: Option<(u32, u32, wgpu::TextureView)>,
}

impl GpuScene {
    /// A scene on `adapter`'s device, drawing into `format` targets.
    pub fn new(adapter: &wgpu::Adapter, format: wgpu::TextureFormat) -> Result<Self, RenderError> {
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("pss-render"),
            required_limits: wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits()),
            ..Default::default()
        }))
        .map_err(gpu_error)?;
        // wgpu reports validation errors to a handler that panics by default: the scope
        // turns them into this function's error.
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("pss-render shader"),
            source: wgpu::ShaderSource::Wgsl(include_str!("shader.wgsl").into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("pss-render uniforms"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("pss-render"),
            bind_group_layouts: &[Some(&layout)],
            ..Default::default()
        });
        let attributes = wgpu::vertex_attr_array![
            0 => Float32x3, 1 => Float32x3, 2 => Float32x3, 3 => Float32x2, 4 => Float32
        ];
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("pss-render"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: geometry::VERTEX_BYTES,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &attributes,
                })],
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                // Two-sided, as the software rasteriser.
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                // Nearer is greater (near/w); of equal depths the earlier stays.
                depth_compare: Some(wgpu::CompareFunction::Greater),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs"),
                compilation_options: Default::default(),
                targets: &[Some(format.into())],
            }),
            multiview_mask: None,
            cache: None,
        });
        if let Some(e) = pollster::block_on(scope.pop()) {
            let messages: Vec<String> = pollster::block_on(module.get_compilation_info())
                .messages
                .iter()
                .map(|m| m.message.clone())
                .collect();
            return Err(gpu_error(format!("{e} {}", messages.join("; "))));
        }
        Ok(GpuScene {
            device,
            queue,
            pipeline,
            layout,
            format,
            adapter: adapter.get_info(),
            depth: None,
        })
    }

    /// The device.
    pub fn device(&self) -> &wgpu::Device {
        &self.device
    }

    /// The queue.
    pub fn queue(&self) -> &wgpu::Queue {
        &self.queue
    }

    /// The colour format of the targets.
    pub fn format(&self) -> wgpu::TextureFormat {
        self.format
    }

    /// The adapter, in words: its name and back-end ("llvmpipe … (Vulkan)").
    pub fn adapter_name(&self) -> String {
        format!("{} ({:?})", self.adapter.name, self.adapter.backend)
    }

    /// A depth buffer of the frame's size, kept between frames of one size.
    fn depth_view(&mut self, width: u32, height: u32) -> wgpu::TextureView {
        if let Some((w, h, view)) = &self.depth
            && (*w, *h) == (width, height)
        {
            return view.clone();
        }
        let texture = self.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("pss-render depth"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
            texture_binding_view_dimension: None,
        });
        let view = texture.create_view(&Default::default());
        self.depth = Some((width, height, view.clone()));
        view
    }

    /// Records `frame` into `target` (of the scene's format and the frame's size), cleared
    /// to the background first, and submits it.
    pub fn draw_into(
        &mut self,
        frame: &RenderFrame<'_, '_>,
        target: &wgpu::TextureView,
    ) -> Result<(), RenderError> {
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("pss-render frame"),
            });
        self.record(frame, target, &mut encoder)?;
        self.queue.submit([encoder.finish()]);
        match pollster::block_on(scope.pop()) {
            Some(e) => Err(gpu_error(e)),
            None => Ok(()),
        }
    }

    /// Records `frame` into `target` on `encoder` without submitting it.
    pub fn record(
        &mut self,
        frame: &RenderFrame<'_, '_>,
        target: &wgpu::TextureView,
        encoder: &mut wgpu::CommandEncoder,
    ) -> Result<(), RenderError> {
        let view = frame.view;
        let uniforms = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("pss-render uniforms"),
                contents: bytemuck::cast_slice(&uniforms(frame)),
                usage: wgpu::BufferUsages::UNIFORM,
            });
        let bind_group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("pss-render uniforms"),
            layout: &self.layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: uniforms.as_entire_binding(),
            }],
        });
        let chunks = geometry::build(frame);
        let buffers: Vec<(wgpu::Buffer, wgpu::Buffer, u32)> = chunks
            .iter()
            .map(|c| {
                let vertices = self
                    .device
                    .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some("pss-render vertices"),
                        contents: bytemuck::cast_slice(&c.vertices),
                        usage: wgpu::BufferUsages::VERTEX,
                    });
                let indices = self
                    .device
                    .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some("pss-render indices"),
                        contents: bytemuck::cast_slice(&c.indices),
                        usage: wgpu::BufferUsages::INDEX,
                    });
                (vertices, indices, c.indices.len() as u32)
            })
            .collect();
        let depth = self.depth_view(view.width, view.height);
        let [r, g, b] = frame.lighting.background.map(f64::from);
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("pss-render frame"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a: 1.0 }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(0.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            ..Default::default()
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        for (vertices, indices, count) in &buffers {
            pass.set_vertex_buffer(0, vertices.slice(..));
            pass.set_index_buffer(indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..*count, 0, 0..1);
        }
        Ok(())
    }
}

impl GpuScene {
    /// The pixels of `texture` (8-bit RGBA or BGRA, sRGB or not, made with `COPY_SRC`) as
    /// an RGB image: the offscreen frame of [`GpuRasteriser`], or a window's surface
    /// texture before it is presented.
    pub fn read_back(&self, texture: &wgpu::Texture) -> Result<RgbImage, RenderError> {
        use wgpu::TextureFormat as F;
        if !texture.usage().contains(wgpu::TextureUsages::COPY_SRC) {
            return Err(gpu_error("the texture cannot be read back (no COPY_SRC)"));
        }
        let bgra = match texture.format() {
            F::Bgra8Unorm | F::Bgra8UnormSrgb => true,
            F::Rgba8Unorm | F::Rgba8UnormSrgb => false,
            other => return Err(gpu_error(format!("cannot read back a {other:?} texture"))),
        };
        let (width, height) = (texture.width(), texture.height());
        // Rows of the buffer: 4·width rounded up to wgpu's 256.
        let row_bytes = (4 * width).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("pss-render read-back"),
            size: u64::from(row_bytes) * u64::from(height),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut encoder = self.device.create_command_encoder(&Default::default());
        encoder.copy_texture_to_buffer(
            texture.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(row_bytes),
                    rows_per_image: Some(height),
                },
            },
            texture.size(),
        );
        self.queue.submit([encoder.finish()]);
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(gpu_error(e));
        }
        let slice = buffer.slice(..);
        let (sender, receiver) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = sender.send(r);
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(gpu_error)?;
        receiver.recv().map_err(gpu_error)?.map_err(gpu_error)?;
        let mut rgb = Vec::with_capacity(3 * width as usize * height as usize);
        {
            let data = slice.get_mapped_range().map_err(gpu_error)?;
            for row in data.chunks_exact(row_bytes as usize) {
                for px in row[..4 * width as usize].chunks_exact(4) {
                    if bgra {
                        rgb.extend_from_slice(&[px[2], px[1], px[0]]);
                    } else {
                        rgb.extend_from_slice(&px[..3]);
                    }
                }
            }
        }
        buffer.unmap();
        RgbImage::from_raw(width, height, rgb).ok_or_else(|| gpu_error("image size"))
    }
}

/// The shader's uniforms of `frame`, eight vec4s (see shader.wgsl).
fn uniforms(frame: &RenderFrame<'_, '_>) -> [f32; 32] {
    let view = frame.view;
    let rotation = view.rotation();
    let (r0, r1, r2) = (rotation.row(0), rotation.row(1), rotation.row(2));
    let eye = view.camera.eye;
    let (light, headlight) = match frame.lighting.light {
        Light::Headlight => (glam::Vec3::ZERO, 1.0),
        Light::Directional(d) => (d.try_normalize().unwrap_or(glam::Vec3::Y), 0.0),
    };
    let m = frame.lighting.material;
    let environment = if frame.lighting.environment { 1.0 } else { 0.0 };
    [
        r0.x,
        r0.y,
        r0.z,
        0.0,
        r1.x,
        r1.y,
        r1.z,
        0.0,
        r2.x,
        r2.y,
        r2.z,
        0.0,
        eye.x,
        eye.y,
        eye.z,
        1.0,
        2.0 * view.focal / view.width as f32,
        2.0 * view.focal / view.height as f32,
        view.near,
        0.0,
        light.x,
        light.y,
        light.z,
        headlight,
        m.ambient,
        m.diffuse,
        m.specular,
        m.shininess,
        environment,
        0.0,
        0.0,
        0.0,
    ]
}

/// Which adapters [`GpuRasteriser::new`] may take.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AdapterChoice {
    /// A hardware GPU where there is one, else a software one (lavapipe).
    #[default]
    Any,
    /// Only a software adapter (Mesa's lavapipe): the same pixels on every machine with it.
    Software,
}

/// The headless wgpu [`Backend`]: draws into an offscreen texture and reads it back.
pub struct GpuRasteriser {
    scene: GpuScene,
    /// The offscreen colour texture, kept between frames of one size.
    target: Option<wgpu::Texture>,
}

/// The instance the back-ends share: Vulkan, Metal and DX12, as the build has them.
pub fn instance() -> wgpu::Instance {
    wgpu::Instance::new(wgpu::InstanceDescriptor {
        backends: wgpu::Backends::PRIMARY,
        ..wgpu::InstanceDescriptor::new_without_display_handle()
    })
}

impl GpuRasteriser {
    /// A back-end on the first adapter that `choice` allows. Fails, saying so, where there
    /// is none (no Vulkan driver: install Mesa's `mesa-vulkan-drivers` for lavapipe).
    pub fn new(choice: AdapterChoice) -> Result<Self, RenderError> {
        let instance = instance();
        let adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::PRIMARY));
        let pick = |software: bool| {
            adapters.iter().find(|a| {
                let cpu = a.get_info().device_type == wgpu::DeviceType::Cpu;
                cpu == software
            })
        };
        let adapter = match choice {
            AdapterChoice::Any => pick(false).or_else(|| pick(true)),
            AdapterChoice::Software => pick(true),
        }
        .ok_or_else(|| {
            RenderError::NoAdapter(format!(
                "no {}adapter (found {}); on Debian, mesa-vulkan-drivers provides lavapipe",
                if choice == AdapterChoice::Software {
                    "software "
                } else {
                    ""
                },
                adapters.len()
            ))
        })?;
        Ok(GpuRasteriser {
            scene: GpuScene::new(adapter, OFFSCREEN_FORMAT)?,
            target: None,
        })
    }

    /// The adapter, in words.
    pub fn adapter_name(&self) -> String {
        self.scene.adapter_name()
    }

    fn offscreen(&mut self, width: u32, height: u32) -> wgpu::Texture {
        if let Some(t) = &self.target
            && (t.width(), t.height()) == (width, height)
        {
            return t.clone();
        }
        let texture = self.scene.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("pss-render offscreen"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: OFFSCREEN_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
            texture_binding_view_dimension: None,
        });
        self.target = Some(texture.clone());
        texture
    }
}

impl Backend for GpuRasteriser {
    fn draw(&mut self, frame: &RenderFrame<'_, '_>) -> Result<RgbImage, RenderError> {
        let texture = self.offscreen(frame.view.width, frame.view.height);
        self.scene
            .draw_into(frame, &texture.create_view(&Default::default()))?;
        self.scene.read_back(&texture)
    }
}
