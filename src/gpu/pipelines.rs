//! The two compute pipelines (dense samples, per-set summaries) and their bind-group layout,
//! built once from the generated prelude, `shaders/common.wgsl` and each kernel.

const COMMON_WGSL: &str = include_str!("../../shaders/common.wgsl");
const DENSE_WGSL: &str = include_str!("../../shaders/dense.wgsl");
const SUMMARY_WGSL: &str = include_str!("../../shaders/summary.wgsl");

/// The WGSL a kernel is built from: the contract's generated constants, the shared code and
/// the kernel, joined in that order.
pub(crate) fn shader_source(kernel: &str) -> String {
    format!(
        "{}\n{COMMON_WGSL}\n{kernel}",
        crate::contract::wgsl_prelude()
    )
}

/// The kernels by name (`dense`, `summary`), each the whole WGSL its pipeline is built from
/// (for the layout test, and for counting a kernel's arithmetic: `examples/shader_flops.rs`).
pub fn kernels() -> [(&'static str, String); 2] {
    [
        ("dense", shader_source(DENSE_WGSL)),
        ("summary", shader_source(SUMMARY_WGSL)),
    ]
}

/// The bind-group layout and both pipelines.
pub(super) struct Pipelines {
    pub(super) layout: wgpu::BindGroupLayout,
    pub(super) dense: wgpu::ComputePipeline,
    pub(super) summary: wgpu::ComputePipeline,
}

impl Pipelines {
    /// Builds both kernels with workgroup size `wg` (the `WG` override constant).
    pub(super) fn build(device: &wgpu::Device, wg: u32) -> Self {
        let storage = |binding, read_only| wgpu::BindGroupLayoutEntry {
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
            label: Some("gnomon bindings"),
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
                storage(3, false),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("gnomon pipeline layout"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = |label: &str, kernel: &str| {
            let source = shader_source(kernel);
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(label),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            });
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(label),
                layout: Some(&pipeline_layout),
                module: &module,
                entry_point: Some("main"),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants: &[("WG", wg as f64)],
                    zero_initialize_workgroup_memory: false,
                },
                cache: None,
            })
        };
        Pipelines {
            dense: pipeline("gnomon dense", DENSE_WGSL),
            summary: pipeline("gnomon summary", SUMMARY_WGSL),
            layout,
        }
    }
}
