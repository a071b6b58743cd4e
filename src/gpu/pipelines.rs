//! The two compute pipelines (dense samples, per-set summaries) and their bind-group layout,
//! built once from the generated prelude, the precision's float and functions
//! (`shaders/real_f32.wgsl` or `real_f64.wgsl`), `shaders/common.wgsl` and each kernel: the
//! f32 and f64 kernels are one source.

use super::Precision;

const REAL_F32_WGSL: &str = include_str!("../../shaders/real_f32.wgsl");
const REAL_F64_WGSL: &str = include_str!("../../shaders/real_f64.wgsl");
const COMMON_WGSL: &str = include_str!("../../shaders/common.wgsl");
const DENSE_WGSL: &str = include_str!("../../shaders/dense.wgsl");
const SUMMARY_WGSL: &str = include_str!("../../shaders/summary.wgsl");

/// The WGSL a kernel is built from in `precision`: the contract's generated constants, the
/// precision's float, the shared code and the kernel, joined in that order.
pub(crate) fn shader_source(kernel: &str, precision: Precision) -> String {
    let (real, bytes) = match precision {
        Precision::F32 => (REAL_F32_WGSL, 4),
        Precision::F64 => (REAL_F64_WGSL, 8),
    };
    format!(
        "{}\n{real}\n{COMMON_WGSL}\n{kernel}",
        crate::contract::wgsl_prelude(bytes)
    )
}

/// The kernels by name (`dense`, `summary`) in `precision`, each the whole WGSL its pipeline is
/// built from (for the layout test, and for counting a kernel's arithmetic:
/// `examples/shader_flops.rs`).
pub fn kernels(precision: Precision) -> [(&'static str, String); 2] {
    [
        ("dense", shader_source(DENSE_WGSL, precision)),
        ("summary", shader_source(SUMMARY_WGSL, precision)),
    ]
}

/// The bind-group layout and both pipelines.
pub(super) struct Pipelines {
    pub(super) layout: wgpu::BindGroupLayout,
    pub(super) dense: wgpu::ComputePipeline,
    pub(super) summary: wgpu::ComputePipeline,
}

impl Pipelines {
    /// Builds both kernels in `precision` with workgroup size `wg` (the `WG` override
    /// constant).
    pub(super) fn build(device: &wgpu::Device, wg: u32, precision: Precision) -> Self {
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
            let source = shader_source(kernel, precision);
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

#[cfg(test)]
mod tests {
    //! The f64 kernels' own sin, cos and atan (shaders/real_f64.wgsl) against Rust's (the
    //! platform's libm, correctly rounded to within an ulp), run on the adapter: CI's lavapipe,
    //! whose built-in f64 sin and cos are wrong.
    use super::REAL_F64_WGSL;
    use crate::gpu::{GpuEvaluator, GpuOptions, Precision};
    use wgpu::util::DeviceExt;

    const PROBE: &str = "
@group(0) @binding(0) var<storage, read> xs: array<f64>;
@group(0) @binding(1) var<storage, read_write> out: array<f64>;
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if (i >= arrayLength(&xs)) {
        return;
    }
    let sc = sin_cos_real(xs[i]);
    out[3u * i] = sc.x;
    out[3u * i + 1u] = sc.y;
    out[3u * i + 2u] = atan_real(xs[i]);
}
";

    /// (sin, cos, atan) of each of `xs` as the f64 kernels compute them.
    fn on_gpu(g: &GpuEvaluator, xs: &[f64]) -> Vec<[f64; 3]> {
        let device = &g.device;
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("f64 functions"),
            source: wgpu::ShaderSource::Wgsl(format!("{REAL_F64_WGSL}\n{PROBE}").into()),
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: None,
            layout: None,
            module: &module,
            entry_point: Some("main"),
            compilation_options: Default::default(),
            cache: None,
        });
        let input = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: None,
            contents: bytemuck::cast_slice(xs),
            usage: wgpu::BufferUsages::STORAGE,
        });
        let bytes = (xs.len() * 3 * 8) as u64;
        let output = device.create_buffer(&wgpu::BufferDescriptor {
            label: None,
            size: bytes,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let read = device.create_buffer(&wgpu::BufferDescriptor {
            label: None,
            size: bytes,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: None,
            layout: &pipeline.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: input.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: output.as_entire_binding(),
                },
            ],
        });
        let mut encoder = device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(&pipeline);
            pass.set_bind_group(0, &bind, &[]);
            pass.dispatch_workgroups((xs.len() as u32).div_ceil(64), 1, 1);
        }
        encoder.copy_buffer_to_buffer(&output, 0, &read, 0, bytes);
        g.queue.submit(Some(encoder.finish()));
        read.slice(..)
            .map_async(wgpu::MapMode::Read, |r| r.unwrap());
        device
            .poll(wgpu::PollType::Wait {
                submission_index: None,
                timeout: None,
            })
            .unwrap();
        let view = read.slice(..).get_mapped_range().unwrap();
        bytemuck::cast_slice::<u8, [f64; 3]>(&view).to_vec()
    }

    #[test]
    fn f64_sin_cos_atan_are_within_a_few_ulps_of_the_cpu() {
        let g = match GpuEvaluator::new(GpuOptions {
            precision: Precision::F64,
            ..GpuOptions::default()
        }) {
            Ok(g) => g,
            Err(e) if std::env::var_os("CI").is_some() => panic!("CI: no f64 adapter: {e}"),
            Err(e) => return eprintln!("skipped: {e}"),
        };
        // Every octant of [-30, 30], the small arguments a segment's offset takes, knot
        // angles of long sets, and the edges of atan's reductions.
        let mut xs: Vec<f64> = (0..20_000)
            .map(|i| -30.0 + 60.0 * i as f64 / 19_999.0)
            .collect();
        xs.extend((0..2000).map(|i| 1e-9 * 1.01f64.powi(i)));
        xs.extend((0..2000).map(|i| -1e3 + i as f64 * 1.0001));
        for edge in [
            0.66f64,
            2.414_213_562_373_095,
            1.0,
            std::f64::consts::FRAC_PI_4,
        ] {
            xs.extend([edge, edge.next_up(), edge.next_down(), -edge]);
        }
        xs.extend([0.0, -0.0, 1e300, -1e300, 1e-300]);
        let got = on_gpu(&g, &xs);
        let ulp = f64::EPSILON;
        let (mut worst_sc, mut worst_atan) = (0.0f64, 0.0f64);
        for (&x, [s, c, a]) in xs.iter().zip(&got) {
            if x.abs() <= 1e4 {
                // Absolute for sin and cos (relative to their range of 1): a reduction by
                // multiples of pi/2 leaves an absolute error.
                let e = (s - x.sin()).abs().max((c - x.cos()).abs()) / ulp;
                assert!(e <= 4.0, "sin/cos({x:e}) off by {e} ulp: {s} {c}");
                worst_sc = worst_sc.max(e);
            }
            let want = x.atan();
            let e = (a - want).abs() / (want.abs().max(f64::MIN_POSITIVE) * ulp);
            assert!(e <= 4.0, "atan({x:e}) off by {e} ulp: {a} vs {want}");
            worst_atan = worst_atan.max(e);
        }
        eprintln!("f64 sin/cos worst {worst_sc:.2} ulp, atan worst {worst_atan:.2} ulp");
    }
}
