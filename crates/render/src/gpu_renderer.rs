//! The GPU backend: `shaders/render_face.wgsl` in a wgpu render pipeline drawing into an
//! offscreen Rgba8Unorm colour target with a Depth32Float depth target (and an R32Uint copy
//! of the depth's bits that the marker pass reads), copied into a buffer (rows padded to 256 bytes)
//! and read back. Pipelines, targets and buffers live as long as
//! the renderer; targets are remade only when the image size changes, buffers only when they
//! must grow.

use std::mem::{offset_of, size_of};

use gpu::GpuContext;

use crate::frame::{self, FrameUniforms, MarkerInstance, TriangleCorners};
use crate::{Camera, RenderError, RenderedImage, Scene};

/// The shader source, validated by a test with naga.
pub(crate) const RENDER_FACE_WGSL: &str = include_str!("../../../shaders/render_face.wgsl");

const COLOUR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// The face pass's second target: the bits of its depth, which the marker pass can load on
/// every backend (R32Float is not renderable on GLES, depth textures not loadable in GLSL).
const DEPTH_COPY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Uint;

/// Size-dependent resources.
#[derive(Debug)]
struct Targets {
    width: u32,
    height: u32,
    colour_view: wgpu::TextureView,
    colour: wgpu::Texture,
    depth_view: wgpu::TextureView,
    depth_copy_view: wgpu::TextureView,
    depth_bind_group: wgpu::BindGroup,
    readback: wgpu::Buffer,
    padded_row_bytes: u32,
}

/// The texture bound at group 0, binding 1 (a 1 × 1 white one without a scene texture).
#[derive(Debug)]
struct FaceTexture {
    width: u32,
    height: u32,
    texture: wgpu::Texture,
    bind_group: wgpu::BindGroup,
}

#[derive(Debug)]
pub(crate) struct GpuRenderer {
    context: &'static GpuContext,
    face_pipeline: wgpu::RenderPipeline,
    marker_pipeline: wgpu::RenderPipeline,
    frame_layout: wgpu::BindGroupLayout,
    depth_layout: wgpu::BindGroupLayout,
    frame_buffer: wgpu::Buffer,
    face_texture: FaceTexture,
    triangle_buffer: wgpu::Buffer,
    marker_buffer: wgpu::Buffer,
    targets: Option<Targets>,
    corners: Vec<TriangleCorners>,
    markers: Vec<MarkerInstance>,
}

fn triangle_attributes() -> [wgpu::VertexAttribute; 9] {
    let position = offset_of!(TriangleCorners, position_cm) as u64;
    let normal = offset_of!(TriangleCorners, normal) as u64;
    let texcoord = offset_of!(TriangleCorners, texcoord_px) as u64;
    let vec3 = size_of::<[f32; 3]>() as u64;
    let vec2 = size_of::<[f32; 2]>() as u64;
    let attribute = |location: u32, format: wgpu::VertexFormat, offset: u64| wgpu::VertexAttribute {
        format,
        offset,
        shader_location: location,
    };
    use wgpu::VertexFormat::{Float32x2, Float32x3};
    [
        attribute(0, Float32x3, position),
        attribute(1, Float32x3, position + vec3),
        attribute(2, Float32x3, position + 2 * vec3),
        attribute(3, Float32x3, normal),
        attribute(4, Float32x3, normal + vec3),
        attribute(5, Float32x3, normal + 2 * vec3),
        attribute(6, Float32x2, texcoord),
        attribute(7, Float32x2, texcoord + vec2),
        attribute(8, Float32x2, texcoord + 2 * vec2),
    ]
}

fn marker_attributes() -> [wgpu::VertexAttribute; 2] {
    [
        wgpu::VertexAttribute {
            format: wgpu::VertexFormat::Float32x4,
            offset: offset_of!(MarkerInstance, centre_cm_radius_px) as u64,
            shader_location: 0,
        },
        wgpu::VertexAttribute {
            format: wgpu::VertexFormat::Float32x4,
            offset: offset_of!(MarkerInstance, colour) as u64,
            shader_location: 1,
        },
    ]
}

fn instance_buffer(device: &wgpu::Device, label: &str, bytes: u64) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: bytes.max(256),
        usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

impl GpuRenderer {
    pub fn new(context: &'static GpuContext) -> Self {
        let device = &context.device;
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("render_face.wgsl"),
            source: wgpu::ShaderSource::Wgsl(RENDER_FACE_WGSL.into()),
        });
        let frame_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("render frame"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: wgpu::BufferSize::new(size_of::<FrameUniforms>() as u64),
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: false },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
            ],
        });
        let depth_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("render face depth"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Uint,
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            }],
        });
        let face_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("render face"),
            bind_group_layouts: &[Some(&frame_layout)],
            immediate_size: 0,
        });
        let marker_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("render markers"),
            bind_group_layouts: &[Some(&frame_layout), Some(&depth_layout)],
            immediate_size: 0,
        });

        let triangle_attributes = triangle_attributes();
        let face_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("render face"),
            layout: Some(&face_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("face_vertex"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: size_of::<TriangleCorners>() as u64,
                    step_mode: wgpu::VertexStepMode::Instance,
                    attributes: &triangle_attributes,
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
                // Depth is near/z: nearer is greater.
                depth_compare: Some(wgpu::CompareFunction::Greater),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("face_fragment"),
                compilation_options: Default::default(),
                targets: &[
                    Some(wgpu::ColorTargetState {
                        format: COLOUR_FORMAT,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    }),
                    Some(wgpu::ColorTargetState {
                        format: DEPTH_COPY_FORMAT,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    }),
                ],
            }),
            multiview_mask: None,
            cache: None,
        });

        let marker_attributes = marker_attributes();
        let marker_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("render markers"),
            layout: Some(&marker_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("marker_vertex"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: size_of::<MarkerInstance>() as u64,
                    step_mode: wgpu::VertexStepMode::Instance,
                    attributes: &marker_attributes,
                })],
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: None,
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("marker_fragment"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: COLOUR_FORMAT,
                    blend: Some(wgpu::BlendState {
                        color: wgpu::BlendComponent {
                            src_factor: wgpu::BlendFactor::SrcAlpha,
                            dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
                            operation: wgpu::BlendOperation::Add,
                        },
                        // The image stays opaque.
                        alpha: wgpu::BlendComponent {
                            src_factor: wgpu::BlendFactor::Zero,
                            dst_factor: wgpu::BlendFactor::One,
                            operation: wgpu::BlendOperation::Add,
                        },
                    }),
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });

        let frame_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("render frame"),
            size: size_of::<FrameUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut renderer = Self {
            context,
            face_texture: create_face_texture(context, &frame_layout, &frame_buffer, 1, 1),
            face_pipeline,
            marker_pipeline,
            frame_layout,
            depth_layout,
            frame_buffer,
            triangle_buffer: instance_buffer(device, "render triangles", 0),
            marker_buffer: instance_buffer(device, "render markers", 0),
            targets: None,
            corners: Vec::new(),
            markers: Vec::new(),
        };
        renderer.upload_texture(&crate::RgbaView { width: 1, height: 1, rgba: &[255; 4] });
        renderer
    }

    fn upload_texture(&mut self, image: &crate::RgbaView<'_>) {
        if (self.face_texture.width, self.face_texture.height) != (image.width, image.height) {
            self.face_texture =
                create_face_texture(self.context, &self.frame_layout, &self.frame_buffer, image.width, image.height);
        }
        self.context.queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &self.face_texture.texture,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            image.rgba,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(4 * image.width),
                rows_per_image: Some(image.height),
            },
            wgpu::Extent3d { width: image.width, height: image.height, depth_or_array_layers: 1 },
        );
    }

    fn ensure_targets(&mut self, width: u32, height: u32) {
        if self.targets.as_ref().is_some_and(|t| (t.width, t.height) == (width, height)) {
            return;
        }
        let device = &self.context.device;
        let size = wgpu::Extent3d { width, height, depth_or_array_layers: 1 };
        let colour = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("render colour"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: COLOUR_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let depth = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("render depth"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        });
        let depth_view = depth.create_view(&Default::default());
        let depth_copy = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("render depth copy"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DEPTH_COPY_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        let depth_copy_view = depth_copy.create_view(&Default::default());
        let depth_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("render face depth"),
            layout: &self.depth_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&depth_copy_view),
            }],
        });
        let padded_row_bytes = (4 * width).next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("render readback"),
            size: padded_row_bytes as u64 * height as u64,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        self.targets = Some(Targets {
            width,
            height,
            colour_view: colour.create_view(&Default::default()),
            colour,
            depth_view,
            depth_copy_view,
            depth_bind_group,
            readback,
            padded_row_bytes,
        });
    }

    pub fn render(&mut self, camera: &Camera, scene: &Scene<'_>, image: &mut RenderedImage) -> Result<(), RenderError> {
        let (width, height) = (camera.width_px(), camera.height_px());
        let max_side = self.context.device.limits().max_texture_dimension_2d;
        if width > max_side || height > max_side {
            return Err(RenderError::TooLarge { width, height, max_side });
        }
        self.ensure_targets(width, height);
        // Without a texture the previous one stays bound; `textured` = 0 ignores it.
        if let Some(texture) = &scene.texture {
            if texture.image.width > max_side || texture.image.height > max_side {
                return Err(RenderError::TooLarge {
                    width: texture.image.width,
                    height: texture.image.height,
                    max_side,
                });
            }
            self.upload_texture(&texture.image);
        }

        let device = &self.context.device;
        let queue = &self.context.queue;
        queue.write_buffer(&self.frame_buffer, 0, bytemuck::bytes_of(&FrameUniforms::new(camera, scene)));
        frame::triangle_corners(scene, &mut self.corners);
        frame::marker_instances(scene, &mut self.markers);
        let triangle_bytes: &[u8] = bytemuck::cast_slice(&self.corners);
        if triangle_bytes.len() as u64 > self.triangle_buffer.size() {
            self.triangle_buffer =
                instance_buffer(device, "render triangles", (triangle_bytes.len() as u64).next_power_of_two());
        }
        let marker_bytes: &[u8] = bytemuck::cast_slice(&self.markers);
        if marker_bytes.len() as u64 > self.marker_buffer.size() {
            self.marker_buffer =
                instance_buffer(device, "render markers", (marker_bytes.len() as u64).next_power_of_two());
        }
        if !triangle_bytes.is_empty() {
            queue.write_buffer(&self.triangle_buffer, 0, triangle_bytes);
        }
        if !marker_bytes.is_empty() {
            queue.write_buffer(&self.marker_buffer, 0, marker_bytes);
        }

        let targets = self.targets.as_ref().expect("targets were just made");
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("render face") });
        {
            let [r, g, b] = scene.background.map(|c| c as f64 / 255.0);
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("render face"),
                color_attachments: &[
                    Some(wgpu::RenderPassColorAttachment {
                        view: &targets.colour_view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color { r, g, b, a: 1.0 }),
                            store: wgpu::StoreOp::Store,
                        },
                    }),
                    // 0 where no triangle is drawn, like the depth buffer.
                    Some(wgpu::RenderPassColorAttachment {
                        view: &targets.depth_copy_view,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                            store: wgpu::StoreOp::Store,
                        },
                    }),
                ],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &targets.depth_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(0.0),
                        // The marker pass reads the R32Uint copy instead.
                        store: wgpu::StoreOp::Discard,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            if !self.corners.is_empty() {
                pass.set_pipeline(&self.face_pipeline);
                pass.set_bind_group(0, &self.face_texture.bind_group, &[]);
                pass.set_vertex_buffer(0, self.triangle_buffer.slice(..triangle_bytes.len() as u64));
                pass.draw(0..3, 0..self.corners.len() as u32);
            }
        }
        if !self.markers.is_empty() {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("render markers"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &targets.colour_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations { load: wgpu::LoadOp::Load, store: wgpu::StoreOp::Store },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&self.marker_pipeline);
            pass.set_bind_group(0, &self.face_texture.bind_group, &[]);
            pass.set_bind_group(1, &targets.depth_bind_group, &[]);
            pass.set_vertex_buffer(0, self.marker_buffer.slice(..marker_bytes.len() as u64));
            pass.draw(0..6, 0..self.markers.len() as u32);
        }
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &targets.colour,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &targets.readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(targets.padded_row_bytes),
                    rows_per_image: Some(height),
                },
            },
            wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
        );
        queue.submit([encoder.finish()]);

        let (sender, receiver) = std::sync::mpsc::channel();
        targets.readback.map_async(wgpu::MapMode::Read, .., move |result| {
            // The receiver waits below; a failed send means it is gone, nothing to report to.
            let _ = sender.send(result);
        });
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Gpu(format!("waiting for the frame: {e}")))?;
        receiver
            .recv()
            .map_err(|_| RenderError::Gpu("the readback callback never ran".to_string()))?
            .map_err(|e| RenderError::Gpu(format!("mapping the readback buffer: {e}")))?;
        {
            let mapped = targets
                .readback
                .get_mapped_range(..)
                .map_err(|e| RenderError::Gpu(format!("reading the readback buffer: {e}")))?;
            image.width = width;
            image.height = height;
            image.rgba.clear();
            let row_bytes = 4 * width as usize;
            for row in mapped.chunks_exact(targets.padded_row_bytes as usize) {
                image.rgba.extend_from_slice(&row[..row_bytes]);
            }
        }
        targets.readback.unmap();
        Ok(())
    }
}

fn create_face_texture(
    context: &GpuContext,
    layout: &wgpu::BindGroupLayout,
    frame_buffer: &wgpu::Buffer,
    width: u32,
    height: u32,
) -> FaceTexture {
    let texture = context.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("render face texture"),
        size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: COLOUR_FORMAT,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    let view = texture.create_view(&Default::default());
    let bind_group = context.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("render frame"),
        layout,
        entries: &[
            wgpu::BindGroupEntry { binding: 0, resource: frame_buffer.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(&view) },
        ],
    });
    FaceTexture { width, height, texture, bind_group }
}
