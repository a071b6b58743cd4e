//! Arithmetic per sample of the GPU summary kernel, counted from its WGSL, and bytes per
//! sample of the dense kernel; with the host's memory bandwidth measured here, for the
//! device-limit ratios of docs/performance.md (`cargo run --release --example shader_flops`).
//!
//! Counting (naga IR, after validation, so every expression's type is known): each add,
//! subtract, multiply, divide and negation counts one flop per component; each math builtin
//! (`sqrt`, `inverseSqrt`, `sin`, `cos`, `abs`, `max`, `min`, `sign`, ...) counts one per
//! component, except `dot` and `length` (2n - 1 and 2n); a called function counts at each call
//! site; a loop's body counts once (the summary's per-sample loop, `locate`'s binary search).
//! So `evaluate` plus the summary kernel's `main` (its per-sample accumulation, and its
//! reduction once) is the static count of one sample's work, an under-estimate of the real
//! instruction count (sin, cos are one "flop" each here).

use naga::{BinaryOperator, Expression, Handle, MathFunction, Module, Statement, TypeInner};
use std::collections::HashMap;

fn width(inner: &TypeInner) -> usize {
    match inner {
        TypeInner::Vector { size, .. } => *size as usize,
        _ => 1,
    }
}

struct Counter<'a> {
    module: &'a Module,
    info: &'a naga::valid::ModuleInfo,
    memo: HashMap<Handle<naga::Function>, usize>,
}

impl Counter<'_> {
    fn expressions(&self, f: &naga::Function, fi: &naga::valid::FunctionInfo) -> usize {
        let ty = |h: Handle<Expression>| width(fi[h].ty.inner_with(&self.module.types));
        f.expressions
            .iter()
            .map(|(h, e)| match e {
                Expression::Binary {
                    op:
                        BinaryOperator::Add
                        | BinaryOperator::Subtract
                        | BinaryOperator::Multiply
                        | BinaryOperator::Divide,
                    left,
                    ..
                } => ty(h).max(ty(*left)),
                Expression::Unary {
                    op: naga::UnaryOperator::Negate,
                    ..
                } => ty(h),
                Expression::Math { fun, arg, .. } => match fun {
                    MathFunction::Dot => 2 * ty(*arg) - 1,
                    MathFunction::Length => 2 * ty(*arg),
                    _ => ty(h),
                },
                _ => 0,
            })
            .sum()
    }

    fn calls(block: &naga::Block, out: &mut Vec<Handle<naga::Function>>) {
        for s in block {
            match s {
                Statement::Call { function, .. } => out.push(*function),
                Statement::Block(b) => Self::calls(b, out),
                Statement::If { accept, reject, .. } => {
                    Self::calls(accept, out);
                    Self::calls(reject, out);
                }
                Statement::Loop {
                    body, continuing, ..
                } => {
                    Self::calls(body, out);
                    Self::calls(continuing, out);
                }
                Statement::Switch { cases, .. } => {
                    cases.iter().for_each(|c| Self::calls(&c.body, out));
                }
                _ => {}
            }
        }
    }

    fn function(&mut self, h: Handle<naga::Function>) -> usize {
        if let Some(&n) = self.memo.get(&h) {
            return n;
        }
        let f = &self.module.functions[h];
        let own = self.expressions(f, &self.info[h]);
        let mut callees = vec![];
        Self::calls(&f.body, &mut callees);
        let n = own + callees.into_iter().map(|c| self.function(c)).sum::<usize>();
        self.memo.insert(h, n);
        n
    }
}

fn main() {
    let mut flops = 0;
    for (kernel, source) in gnomon::gpu::kernels(gnomon::gpu::Precision::F32) {
        let module = naga::front::wgsl::parse_str(&source).expect("the kernels parse");
        let info = naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::default(),
        )
        .validate(&module)
        .expect("the kernels validate");
        if kernel != "summary" {
            continue;
        }
        let mut c = Counter {
            module: &module,
            info: &info,
            memo: HashMap::new(),
        };
        let evaluate = module
            .functions
            .iter()
            .find(|(_, f)| f.name.as_deref() == Some("evaluate"))
            .map(|(h, _)| h)
            .expect("common.wgsl has evaluate");
        let per_eval = c.function(evaluate);
        let ep = &module.entry_points[0];
        let main_own = c.expressions(&ep.function, info.get_entry_point(0));
        let mut callees = vec![];
        Counter::calls(&ep.function.body, &mut callees);
        let main_calls: usize = callees.into_iter().map(|h| c.function(h)).sum();
        flops = main_own + main_calls;
        println!("summary kernel: evaluate() {per_eval} flops; main with its calls {flops} flops a sample (static count)");
    }
    let dense_bytes = gnomon::contract::dense::COUNT * 4;
    println!("dense kernel: {dense_bytes} bytes written a sample (25 f32 columns)");
    // The host's copy bandwidth (read + write), which a software adapter's memory is.
    let n = 64 << 20; // 512 MB of f64 each way
    let src = vec![1.0f64; n];
    let mut dst = vec![0.0f64; n];
    let mut best = f64::MAX;
    for _ in 0..3 {
        let t = std::time::Instant::now();
        dst.copy_from_slice(&src);
        best = best.min(t.elapsed().as_secs_f64());
    }
    std::hint::black_box(&dst);
    let gbps = 2.0 * (n * 8) as f64 / best / 1e9;
    println!("host memory copy bandwidth: {gbps:.1} GB/s (read + write, one thread)");
    println!("flops_per_sample={flops} dense_bytes_per_sample={dense_bytes} copy_gbps={gbps:.2}");
}
