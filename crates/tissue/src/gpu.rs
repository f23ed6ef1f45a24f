//! The GPU backend: `shaders/settle.wgsl` run for a whole batch in one dispatch per chunk of
//! steps, one workgroup per simulation. A device failure is returned as what failed, which
//! the solver reports as `SolveError::Gpu`.

use crate::host::{Control, SettleUniforms, StepReport};
use crate::layered::Tissue;
use bytemuck::Pod;
use gpu::GpuContext;
use wgpu::util::DeviceExt;

/// The kernel's source.
pub const SETTLE_WGSL: &str = include_str!("../../../shaders/settle.wgsl");

/// Buffers and pipeline for batches of up to `capacity` simulations of one tissue.
#[derive(Debug)]
pub struct GpuSettle {
    context: &'static GpuContext,
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    springs: wgpu::Buffer,
    topology: wgpu::Buffer,
    elements: wgpu::Buffer,
    node_static: wgpu::Buffer,
    batch: Option<BatchBuffers>,
}

// The phase-one buffers are only bound: the kernel's scratch, never read here.
#[allow(dead_code)]
#[derive(Debug)]
struct BatchBuffers {
    capacity: usize,
    uniforms: wgpu::Buffer,
    loads: wgpu::Buffer,
    state: wgpu::Buffer,
    control: wgpu::Buffer,
    reports: wgpu::Buffer,
    element_energies: wgpu::Buffer,
    spring_forces: wgpu::Buffer,
    spring_energies: wgpu::Buffer,
    element_forces: wgpu::Buffer,
    reports_readback: wgpu::Buffer,
    state_readback: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
}

impl GpuSettle {
    /// Uploads the tissue's constant data and compiles the kernel.
    pub fn new(context: &'static GpuContext, tissue: &Tissue) -> Self {
        let device = &context.device;
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("settle.wgsl"),
            source: wgpu::ShaderSource::Wgsl(SETTLE_WGSL.into()),
        });
        let storage = |binding: u32, read_only: bool| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("settle"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                storage(1, true),
                storage(2, true),
                storage(3, true),
                storage(4, true),
                storage(5, true),
                storage(6, false),
                storage(7, false),
                storage(8, false),
                storage(9, false),
                storage(10, false),
                storage(11, false),
                storage(12, false),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("settle"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("settle"),
            layout: Some(&pipeline_layout),
            module: &module,
            entry_point: Some("settle"),
            compilation_options: Default::default(),
            cache: None,
        });
        let init = |label: &str, contents: &[u8]| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage: wgpu::BufferUsages::STORAGE,
            })
        };
        Self {
            context,
            pipeline,
            layout,
            springs: init("springs", bytemuck::cast_slice(&tissue.springs)),
            topology: init("topology", bytemuck::cast_slice(&tissue.topology)),
            elements: init("elements", bytemuck::cast_slice(&tissue.elements)),
            node_static: init("node_static", bytemuck::cast_slice(&tissue.node_static)),
            batch: None,
        }
    }

    /// The adapter this runs on.
    pub fn context(&self) -> &'static GpuContext {
        self.context
    }

    fn ensure_capacity(&mut self, uniforms: &SettleUniforms) -> &BatchBuffers {
        let batch_size = uniforms.batch_size as usize;
        let node_count = uniforms.node_count as usize;
        let element_count = uniforms.element_count as usize;
        let spring_count = uniforms.spring_count as usize;
        if self.batch.as_ref().is_none_or(|b| b.capacity < batch_size) {
            let device = &self.context.device;
            let buffer = |label: &str, size: u64, usage: wgpu::BufferUsages| {
                device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(label),
                    size,
                    usage,
                    mapped_at_creation: false,
                })
            };
            use wgpu::BufferUsages as U;
            let nodes = batch_size * node_count;
            let elements = batch_size * element_count;
            let springs = batch_size * spring_count;
            let report_bytes = buffer_size::<StepReport>(batch_size);
            let uniforms = buffer("uniforms", buffer_size::<SettleUniforms>(1), U::UNIFORM | U::COPY_DST);
            let loads = buffer("loads", buffer_size::<[f32; 4]>(3 * nodes), U::STORAGE | U::COPY_DST);
            let state = buffer("state", buffer_size::<[f32; 4]>(3 * nodes), U::STORAGE | U::COPY_DST | U::COPY_SRC);
            let control = buffer("control", buffer_size::<Control>(batch_size), U::STORAGE | U::COPY_DST);
            let reports = buffer("reports", report_bytes, U::STORAGE | U::COPY_SRC);
            let element_energies = buffer("element_energies", buffer_size::<f32>(elements), U::STORAGE);
            let spring_forces = buffer("spring_forces", buffer_size::<[f32; 4]>(springs), U::STORAGE);
            let spring_energies = buffer("spring_energies", buffer_size::<f32>(springs), U::STORAGE);
            let element_forces = buffer("element_forces", buffer_size::<[f32; 4]>(6 * elements), U::STORAGE);
            let reports_readback = buffer("reports_readback", report_bytes, U::MAP_READ | U::COPY_DST);
            let state_readback =
                buffer("state_readback", buffer_size::<[f32; 4]>(3 * nodes), U::MAP_READ | U::COPY_DST);
            fn entry(binding: u32, buffer: &wgpu::Buffer) -> wgpu::BindGroupEntry<'_> {
                wgpu::BindGroupEntry { binding, resource: buffer.as_entire_binding() }
            }
            let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("settle"),
                layout: &self.layout,
                entries: &[
                    entry(0, &uniforms),
                    entry(1, &self.springs),
                    entry(2, &self.topology),
                    entry(3, &self.elements),
                    entry(4, &self.node_static),
                    entry(5, &loads),
                    entry(6, &state),
                    entry(7, &control),
                    entry(8, &reports),
                    entry(9, &element_energies),
                    entry(10, &spring_forces),
                    entry(11, &spring_energies),
                    entry(12, &element_forces),
                ],
            });
            self.batch = Some(BatchBuffers {
                capacity: batch_size,
                uniforms,
                loads,
                state,
                control,
                reports,
                element_energies,
                spring_forces,
                spring_energies,
                element_forces,
                reports_readback,
                state_readback,
                bind_group,
            });
        }
        self.batch.as_ref().expect("allocated above")
    }

    /// Uploads uniforms, loads and states. `state` is `[half 0 | half 1 | steps]`, each
    /// `batch_size * node_count` vec4, as the kernel lays them out.
    pub fn upload(&mut self, uniforms: &SettleUniforms, loads: &[[f32; 4]], state: &[[f32; 4]]) {
        let queue = &self.context.queue;
        let batch = self.ensure_capacity(uniforms);
        queue.write_buffer(&batch.uniforms, 0, bytemuck::bytes_of(uniforms));
        queue.write_buffer(&batch.loads, 0, bytemuck::cast_slice(loads));
        queue.write_buffer(&batch.state, 0, bytemuck::cast_slice(state));
    }

    /// Runs one chunk: simulation b advances `controls[b].iterations` steps. Returns the reports.
    pub fn run_chunk(&mut self, controls: &[Control]) -> Result<Vec<StepReport>, String> {
        let batch = self.batch.as_ref().expect("upload before run_chunk");
        let device = &self.context.device;
        let queue = &self.context.queue;
        queue.write_buffer(&batch.control, 0, bytemuck::cast_slice(controls));
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("settle") });
        {
            let mut pass = encoder
                .begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("settle"), timestamp_writes: None });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &batch.bind_group, &[]);
            pass.dispatch_workgroups(controls.len() as u32, 1, 1);
        }
        let report_bytes = buffer_size::<StepReport>(controls.len());
        encoder.copy_buffer_to_buffer(&batch.reports, 0, &batch.reports_readback, 0, report_bytes);
        queue.submit([encoder.finish()]);
        read_back(device, &batch.reports_readback, report_bytes)
    }

    /// Reads the whole state buffer back (`[half 0 | half 1 | steps]`).
    pub fn download(&mut self, batch_size: usize, node_count: usize) -> Result<Vec<[f32; 4]>, String> {
        let batch = self.batch.as_ref().expect("upload before download");
        let device = &self.context.device;
        let bytes = buffer_size::<[f32; 4]>(3 * batch_size * node_count);
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("download") });
        encoder.copy_buffer_to_buffer(&batch.state, 0, &batch.state_readback, 0, bytes);
        self.context.queue.submit([encoder.finish()]);
        read_back(device, &batch.state_readback, bytes)
    }
}

/// The size of `count` values of `T` in a buffer (bytes).
fn buffer_size<T>(count: usize) -> u64 {
    (count * std::mem::size_of::<T>()) as u64
}

fn read_back<T: Pod>(device: &wgpu::Device, buffer: &wgpu::Buffer, bytes: u64) -> Result<Vec<T>, String> {
    let slice = buffer.slice(..bytes);
    let (sender, receiver) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |result| {
        let _ = sender.send(result);
    });
    device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| format!("waiting for the device: {e}"))?;
    receiver.recv().map_err(|e| e.to_string())?.map_err(|e| format!("mapping a readback buffer: {e}"))?;
    let data = {
        let view = slice.get_mapped_range().map_err(|e| format!("reading a mapped buffer: {e}"))?;
        bytemuck::cast_slice(&view).to_vec()
    };
    buffer.unmap();
    Ok(data)
}
