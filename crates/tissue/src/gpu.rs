//! The GPU backend: `shaders/settle.wgsl` run for a whole batch in one dispatch per chunk of
//! steps, one workgroup per simulation.

use crate::layered::Tissue;
use crate::{Control, SolveError, StepReport};
use bytemuck::{Pod, Zeroable};
use gpu::GpuContext;
use wgpu::util::DeviceExt;

/// The kernel's source.
pub const SETTLE_WGSL: &str = include_str!("../../../shaders/settle.wgsl");

/// Uniforms of the settle kernel. WGSL twin: `Uniforms` in shaders/settle.wgsl.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct SettleUniforms {
    /// All nodes, 3n.
    pub node_count: u32,
    /// Simulations in the batch.
    pub batch_size: u32,
    /// Where the spring links start in the topology buffer.
    pub spring_links_offset: u32,
    /// Where the element offsets start in the topology buffer.
    pub element_links_offset: u32,
    /// 0: dynamics; 1: quasi-static settle.
    pub mode: u32,
    /// Time step of the dynamics (s).
    pub time_step_s: f32,
    /// Damping γ (N·s/cm).
    pub damping_n_s_per_cm: f32,
    /// Settle relaxation ω.
    pub relaxation: f32,
    /// Settle momentum β.
    pub momentum: f32,
    /// Minimum height of fascia nodes over the skull (cm).
    pub skull_gap_cm: f32,
    /// Surface vertices n.
    pub surface_count: u32,
    /// Prism elements.
    pub element_count: u32,
    /// Springs.
    pub spring_count: u32,
    /// Padding to 64 bytes.
    pub _pad: [u32; 3],
}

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

const VEC4_BYTES: u64 = 16;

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
            let nodes = (batch_size * node_count) as u64;
            let report_bytes = (batch_size * std::mem::size_of::<StepReport>()) as u64;
            let uniforms = buffer("uniforms", std::mem::size_of::<SettleUniforms>() as u64, U::UNIFORM | U::COPY_DST);
            let loads = buffer("loads", 3 * nodes * VEC4_BYTES, U::STORAGE | U::COPY_DST);
            let state = buffer("state", 3 * nodes * VEC4_BYTES, U::STORAGE | U::COPY_DST | U::COPY_SRC);
            let control =
                buffer("control", (batch_size * std::mem::size_of::<Control>()) as u64, U::STORAGE | U::COPY_DST);
            let reports = buffer("reports", report_bytes, U::STORAGE | U::COPY_SRC);
            let elements = (batch_size * element_count) as u64;
            let springs = (batch_size * spring_count) as u64;
            let element_energies = buffer("element_energies", 4 * elements, U::STORAGE);
            let spring_forces = buffer("spring_forces", springs * VEC4_BYTES, U::STORAGE);
            let spring_energies = buffer("spring_energies", 4 * springs, U::STORAGE);
            let element_forces = buffer("element_forces", 6 * elements * VEC4_BYTES, U::STORAGE);
            let reports_readback = buffer("reports_readback", report_bytes, U::MAP_READ | U::COPY_DST);
            let state_readback = buffer("state_readback", 3 * nodes * VEC4_BYTES, U::MAP_READ | U::COPY_DST);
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
    pub fn run_chunk(&mut self, controls: &[Control]) -> Result<Vec<StepReport>, SolveError> {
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
        let report_bytes = (controls.len() * std::mem::size_of::<StepReport>()) as u64;
        encoder.copy_buffer_to_buffer(&batch.reports, 0, &batch.reports_readback, 0, report_bytes);
        queue.submit([encoder.finish()]);
        read_back(device, &batch.reports_readback, report_bytes)
    }

    /// Reads the whole state buffer back (`[half 0 | half 1 | steps]`).
    pub fn download(&mut self, batch_size: usize, node_count: usize) -> Result<Vec<[f32; 4]>, SolveError> {
        let batch = self.batch.as_ref().expect("upload before download");
        let device = &self.context.device;
        let bytes = 3 * (batch_size * node_count) as u64 * VEC4_BYTES;
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("download") });
        encoder.copy_buffer_to_buffer(&batch.state, 0, &batch.state_readback, 0, bytes);
        self.context.queue.submit([encoder.finish()]);
        read_back(device, &batch.state_readback, bytes)
    }
}

fn read_back<T: Pod>(device: &wgpu::Device, buffer: &wgpu::Buffer, bytes: u64) -> Result<Vec<T>, SolveError> {
    let slice = buffer.slice(..bytes);
    let (sender, receiver) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |result| {
        let _ = sender.send(result);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| SolveError::Gpu(format!("waiting for the device: {e}")))?;
    receiver
        .recv()
        .map_err(|e| SolveError::Gpu(e.to_string()))?
        .map_err(|e| SolveError::Gpu(format!("mapping a readback buffer: {e}")))?;
    let data = {
        let view = slice.get_mapped_range().map_err(|e| SolveError::Gpu(format!("reading a mapped buffer: {e}")))?;
        bytemuck::cast_slice(&view).to_vec()
    };
    buffer.unmap();
    Ok(data)
}
