//! Throughput against sets per call, samples per set and via-points per set, for the CPU
//! reference (summaries and dense samples, all threads) and the GPU (summaries), written as
//! `docs/scaling.csv` and three log-log charts `docs/scaling-{sets,samples,via}.{svg,png}`.
//!
//! `WGPU_BACKEND=vulkan cargo run --release --example scaling [-- --quick]`; `-- --redraw` draws
//! the charts again from `docs/scaling.csv` without measuring (the title names this machine's
//! adapter: redraw where it was measured).
//!
//! 8 via-points, pchip, radial law phi, constant rate; the sets curve at 100 samples a set, the
//! samples curve at 10^6 samples a call (10 to 10,000 sets), the via-points curve at 2,000 sets
//! x 1,000 samples. Every point is the best of two runs. The GPU rows need
//! an adapter (lavapipe counts, and is labelled as the software adapter it is).

use gnomon::generate::Generator;
use gnomon::gpu::{GpuEvaluator, GpuOptions};
use gnomon::{eval, Arm, Evaluator, Plan, RadialLaw, Rules, TimeLaw};
use std::io::Write;
use std::time::Instant;

fn plan(sets: usize, via: usize, arm: &Arm) -> Plan {
    let g = Generator::new(1, via, arm);
    let mut plan = Plan::new();
    for i in 0..sets as u64 {
        let set = g.set(i).expect("generator ranges are valid");
        plan.push(&set, &Rules::default(), RadialLaw::Phi, TimeLaw::default());
    }
    plan
}

/// Samples per second of the best of two runs of `f`.
fn rate(samples: f64, mut f: impl FnMut()) -> f64 {
    (0..2)
        .map(|_| {
            let t = Instant::now();
            f();
            samples / t.elapsed().as_secs_f64()
        })
        .fold(0.0, f64::max)
}

struct Point {
    curve: String,
    path: String,
    x: f64,
    rate: f64,
}

fn main() -> gnomon::Result<()> {
    let quick = std::env::args().any(|a| a == "--quick");
    let redraw = std::env::args().any(|a| a == "--redraw");
    let arm = Arm::default();
    let cpu = Evaluator::cpu(arm);
    let gpu = GpuEvaluator::new(GpuOptions::default()).ok();
    // The adapter's name without its parenthesised details, for a title that fits.
    let gpu_name = gpu.as_ref().map(|g| {
        let a = g.adapter();
        let name = a.name.split(" (").next().unwrap_or(&a.name);
        format!("{name}{}", if a.software { ", software" } else { "" })
    });
    if redraw {
        return draw(&read_points()?, gpu_name.as_deref());
    }
    let mut points = vec![];
    let mut measure =
        |curve: &'static str, x: f64, sets: usize, samples: usize, via: usize, gpu_too: bool| {
            let p = plan(sets, via, &arm);
            let n = (sets * samples) as f64;
            let all: Vec<usize> = (0..sets).collect();
            let summary = rate(n, || drop(eval::summaries(&p, &arm, samples)));
            let dense = rate(n, || {
                drop(cpu.samples_for_each(&p, &all, samples, |_, _, _, _| {}));
            });
            points.push(Point {
                curve: curve.into(),
                path: "cpu summary".into(),
                x,
                rate: summary,
            });
            points.push(Point {
                curve: curve.into(),
                path: "cpu dense".into(),
                x,
                rate: dense,
            });
            if let (Some(g), true) = (&gpu, gpu_too) {
                drop(g.summaries(&plan(4, via, &arm), &arm, samples)); // compiles the kernel
                let r = rate(n, || drop(g.summaries(&p, &arm, samples)));
                points.push(Point {
                    curve: curve.into(),
                    path: "gpu summary".into(),
                    x,
                    rate: r,
                });
            }
            eprintln!("{curve}: x = {x}, {sets} sets x {samples} samples, {via} via-points");
        };
    let top_sets = if quick { 100_000 } else { 1_000_000 };
    let mut sets = 100;
    while sets <= top_sets {
        // 100 samples a set keeps 10^6 sets to 10^8 samples; the software GPU stops at 10^5
        // sets (10^6 would take half a minute a run on lavapipe).
        measure(
            "sets",
            sets as f64,
            sets,
            1000.min(if sets >= 100_000 { 100 } else { 1000 }),
            8,
            sets <= 100_000,
        );
        sets *= 10;
    }
    for samples in [10, 100, 1_000, 10_000, 100_000] {
        let sets = (1_000_000 / samples).clamp(10, 10_000);
        measure("samples", samples as f64, sets, samples, 8, true);
    }
    for via in [2, 8, 32, 128, 1000] {
        measure("via", via as f64, 2000, 1000, via, true);
    }
    std::fs::create_dir_all("docs").map_err(|e| gnomon::GnomonError::io("docs", e))?;
    let mut csv = std::fs::File::create("docs/scaling.csv")
        .map_err(|e| gnomon::GnomonError::io("docs/scaling.csv", e))?;
    let io = |e| gnomon::GnomonError::io("docs/scaling.csv", e);
    writeln!(csv, "curve,path,x,samples_per_s").map_err(io)?;
    for p in &points {
        writeln!(csv, "{},{},{},{:.0}", p.curve, p.path, p.x, p.rate).map_err(io)?;
    }
    draw(&points, gpu_name.as_deref())?;
    eprintln!("wrote docs/scaling.csv and docs/scaling-{{sets,samples,via}}.{{svg,png}}");
    Ok(())
}

/// The three charts of `points` as `docs/scaling-{sets,samples,via}.{svg,png}`.
fn draw(points: &[Point], gpu_name: Option<&str>) -> gnomon::Result<()> {
    let labels = [
        (
            "sets",
            "sets per call (1,000 samples; 100 from 10^5 sets on)",
            "scaling-sets",
        ),
        ("samples", "samples per set", "scaling-samples"),
        (
            "via",
            "via-points per set (2,000 sets x 1,000 samples)",
            "scaling-via",
        ),
    ];
    for (curve, x_label, stem) in labels {
        let series: Vec<(&str, Vec<(f64, f64)>)> = ["cpu summary", "cpu dense", "gpu summary"]
            .iter()
            .map(|&path| {
                let pts = points
                    .iter()
                    .filter(|p| p.curve == curve && p.path == path)
                    .map(|p| (p.x, p.rate / 1e6))
                    .collect::<Vec<_>>();
                (path, pts)
            })
            .filter(|(_, pts)| !pts.is_empty())
            .collect();
        let title = format!(
            "throughput against {curve} (GPU: {})",
            gpu_name.unwrap_or("none")
        );
        gnomon::plot::line_chart(
            std::path::Path::new(&format!("docs/{stem}")),
            &title,
            x_label,
            "M samples/s",
            &series,
        )?;
    }
    Ok(())
}

/// The points of `docs/scaling.csv`, as this example wrote them.
fn read_points() -> gnomon::Result<Vec<Point>> {
    let path = "docs/scaling.csv";
    let text = std::fs::read_to_string(path).map_err(|e| gnomon::GnomonError::io(path, e))?;
    let bad = |line: &str| {
        gnomon::GnomonError::io(path, std::io::Error::other(format!("not a point: {line}")))
    };
    text.lines()
        .skip(1)
        .map(|line| {
            let f: Vec<&str> = line.split(',').collect();
            match f[..] {
                [curve, path, x, rate] => Ok(Point {
                    curve: curve.into(),
                    path: path.into(),
                    x: x.parse().map_err(|_| bad(line))?,
                    rate: rate.parse().map_err(|_| bad(line))?,
                }),
                _ => Err(bad(line)),
            }
        })
        .collect()
}
