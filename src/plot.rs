//! Pictures of one trajectory (plotters, SVG and PNG), the equivalents of the paper's figures:
//!
//! - `gnomonic.{svg,png}` (Fig. 5): top view of the projection plane N: the projected
//!   via-points, their position vectors from the plane's centre, and the polar interpolant R(theta);
//! - `trajectory.{svg,png}` (Fig. 6): the 3D path of P in frame (0) with the column, the
//!   via-points and their position vectors from the pivot O2, and the gnomonic curve on N above it;
//! - `time.{svg,png}`: q, q_d, q_dd and Q1..Q3 against time, one labelled panel each, with the
//!   via-point times marked.

use crate::arm::Arm;
use crate::error::{GnomonError, OutputError, Result};
use crate::eval::Sample;
use crate::hermite::Cubic;
use crate::plan::Plan;
use crate::via::ViaPoints;
use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // The bundled DejaVu Sans (assets/, Bitstream Vera licence): no system fonts needed.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// What the three figures need about one set.
pub struct Figure<'a> {
    /// The via-points.
    pub via: &'a ViaPoints,
    /// The plan holding the set.
    pub plan: &'a Plan,
    /// The set's index in it.
    pub set: usize,
    /// Its dense samples.
    pub samples: &'a [Sample],
    /// The arm.
    pub arm: &'a Arm,
    /// Times at which theta passes the via-points.
    pub knot_times: Vec<f64>,
}

impl<'a> Figure<'a> {
    /// The figure of set `set` of `plan` (valid), made from `via` and its dense samples.
    pub fn new(
        via: &'a ViaPoints,
        plan: &'a Plan,
        set: usize,
        samples: &'a [Sample],
        arm: &'a Arm,
    ) -> Self {
        let h = &plan.headers[set];
        let timing = plan.timing(set);
        let knot_times = via
            .theta()
            .iter()
            .map(|t| timing.time_at_offset(t - h.theta0))
            .collect();
        Figure {
            via,
            plan,
            set,
            samples,
            arm,
            knot_times,
        }
    }
}

fn draw_err(path: &Path) -> impl Fn(String) -> GnomonError + '_ {
    move |message| {
        OutputError::Plot {
            path: path.to_path_buf(),
            message: format!("drawing failed: {message}"),
        }
        .into()
    }
}

/// Writes the three figures as SVG and PNG into `dir`; returns the files written.
pub fn write_all(fig: &Figure<'_>, dir: &Path) -> Result<Vec<PathBuf>> {
    register_font();
    std::fs::create_dir_all(dir).map_err(|e| GnomonError::io(dir, e))?;
    let mut files = vec![];
    for (name, size) in [
        ("gnomonic", (900, 900)),
        ("trajectory", (1000, 900)),
        ("time", (1500, 1200)),
    ] {
        for ext in ["svg", "png"] {
            let path = dir.join(format!("{name}.{ext}"));
            let err = draw_err(&path);
            let result = if ext == "svg" {
                let root = SVGBackend::new(&path, size).into_drawing_area();
                draw(name, fig, &root).and_then(|_| root.present().map_err(|e| e.to_string()))
            } else {
                let root = BitMapBackend::new(&path, size).into_drawing_area();
                draw(name, fig, &root).and_then(|_| root.present().map_err(|e| e.to_string()))
            };
            result.map_err(err)?;
            files.push(path);
        }
    }
    Ok(files)
}

fn draw<DB: DrawingBackend>(
    name: &str,
    fig: &Figure<'_>,
    root: &DrawingArea<DB, Shift>,
) -> std::result::Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    match name {
        "gnomonic" => gnomonic(fig, root),
        "trajectory" => trajectory(fig, root),
        _ => time_panels(fig, root),
    }
    .map_err(|e| e.to_string())
}

type DrawResult<DB> =
    std::result::Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// Dense points of the polar interpolant: (theta, R) along every segment.
fn polar_curve(fig: &Figure<'_>) -> Vec<(f64, f64)> {
    let h = &fig.plan.headers[fig.set];
    let mut pts = vec![];
    for seg in fig.plan.segments_of(fig.set) {
        for k in 0..=40 {
            let u = k as f64 / 40.0;
            pts.push((
                h.theta0 + seg.theta_start + u * seg.h_theta,
                Cubic(seg.r).value(u),
            ));
        }
    }
    pts
}

fn gnomonic<DB: DrawingBackend>(fig: &Figure<'_>, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
    let plane = fig.plan.headers[fig.set].plane;
    let curve = polar_curve(fig);
    let radii = fig.via.gnomonic_radii(plane);
    let reach = curve.iter().map(|p| p.1.abs()).fold(0.0, f64::max) * 1.15 + 1e-6;
    let mut chart = ChartBuilder::on(root)
        .caption(
            format!(
                "Gnomonic plane N (z = L = {plane:.3} m above the pivot): via-points and R(theta)"
            ),
            ("sans-serif", 22),
        )
        .margin(20)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(-reach..reach, -reach..reach)?;
    chart
        .configure_mesh()
        .x_desc("x in N [m]")
        .y_desc("y in N [m]")
        .label_style(("sans-serif", 16))
        .draw()?;
    let xy = |t: f64, r: f64| (r * t.cos(), r * t.sin());
    chart.draw_series(LineSeries::new(
        curve.iter().map(|&(t, r)| xy(t, r)),
        BLUE.stroke_width(2),
    ))?;
    for (i, (&t, &r)) in fig.via.theta().iter().zip(&radii).enumerate() {
        let p = xy(t, r);
        chart.draw_series(LineSeries::new([(0.0, 0.0), p], RED.mix(0.6)))?;
        chart.draw_series([Circle::new(p, 5, RED.filled())])?;
        chart.draw_series([Text::new(
            format!("P{i}"),
            (p.0 * 1.06, p.1 * 1.06),
            ("sans-serif", 16),
        )])?;
    }
    chart.draw_series([Cross::new((0.0, 0.0), 6, BLACK)])?;
    Ok(())
}

fn trajectory<DB: DrawingBackend>(
    fig: &Figure<'_>,
    root: &DrawingArea<DB, Shift>,
) -> DrawResult<DB> {
    let arm = fig.arm;
    let plane = fig.plan.headers[fig.set].plane;
    let curve = polar_curve(fig);
    let top = arm.l1 + plane;
    let span = fig
        .samples
        .iter()
        .map(|s| s.p[0].abs().max(s.p[1].abs()))
        .chain(curve.iter().map(|c| c.1.abs()))
        .fold(0.0, f64::max)
        * 1.1
        + 1e-6;
    let zmax = fig.samples.iter().map(|s| s.p[2]).fold(top, f64::max) * 1.05;
    let mut chart = ChartBuilder::on(root)
        .caption(
            "Trajectory of P in frame (0), with the gnomonic curve on N",
            ("sans-serif", 22),
        )
        .margin(20)
        .build_cartesian_3d(-span..span, 0.0..zmax, -span..span)?;
    chart.with_projection(|mut p| {
        p.pitch = 0.45;
        p.yaw = 0.6;
        p.scale = 0.85;
        p.into_matrix()
    });
    chart
        .configure_axes()
        .label_style(("sans-serif", 14))
        .draw()?;
    // Plotters' 3D y axis is vertical: points are (x, z, y) of frame (0).
    let v = |x: f64, y: f64, z: f64| (x, z, y);
    let o2 = v(0.0, 0.0, arm.l1);
    chart.draw_series(LineSeries::new(
        [v(0.0, 0.0, 0.0), o2],
        BLACK.stroke_width(5),
    ))?;
    chart.draw_series(LineSeries::new(
        fig.samples.iter().map(|s| v(s.p[0], s.p[1], s.p[2])),
        BLUE.stroke_width(2),
    ))?;
    chart.draw_series(LineSeries::new(
        curve.iter().map(|&(t, r)| v(r * t.cos(), r * t.sin(), top)),
        GREEN.mix(0.8).stroke_width(2),
    ))?;
    for i in 0..fig.via.len() {
        let (t, p, l) = (fig.via.theta()[i], fig.via.phi()[i], fig.via.l()[i]);
        let pt = v(
            l * p.sin() * t.cos(),
            l * p.sin() * t.sin(),
            arm.l1 + l * p.cos(),
        );
        chart.draw_series(LineSeries::new([o2, pt], RED.mix(0.5)))?;
        chart.draw_series([Circle::new(pt, 4, RED.filled())])?;
        chart.draw_series([Text::new(format!("P{i}"), pt, ("sans-serif", 15))])?;
    }
    let label = |s: &str, p| Text::new(s.to_string(), p, ("sans-serif", 18));
    chart.draw_series([
        label("x [m]", v(span, 0.0, 0.0)),
        label("y [m]", v(0.0, span, 0.0)),
        label("z [m]", v(0.0, 0.0, zmax)),
        label("N (z = l1 + L)", v(-span, -span, top)),
    ])?;
    Ok(())
}

fn time_panels<DB: DrawingBackend>(
    fig: &Figure<'_>,
    root: &DrawingArea<DB, Shift>,
) -> DrawResult<DB> {
    let root = root.titled(
        "Joint motion and generalized forces (dashed: via-point times)",
        ("sans-serif", 24),
    )?;
    let panels = root.split_evenly((4, 3));
    type Get = fn(&Sample) -> f64;
    let specs: [(&str, Get); 12] = [
        ("theta [rad]", |s| s.q[0]),
        ("phi [rad]", |s| s.q[1]),
        ("l [m]", |s| s.q[2]),
        ("theta_d [rad/s]", |s| s.qd[0]),
        ("phi_d [rad/s]", |s| s.qd[1]),
        ("l_d [m/s]", |s| s.qd[2]),
        ("theta_dd [rad/s^2]", |s| s.qdd[0]),
        ("phi_dd [rad/s^2]", |s| s.qdd[1]),
        ("l_dd [m/s^2]", |s| s.qdd[2]),
        ("Q1 base torque [N m]", |s| s.force[0]),
        ("Q2 pin torque [N m]", |s| s.force[1]),
        ("Q3 axial force [N]", |s| s.force[2]),
    ];
    let t_end = fig.samples.last().map_or(1.0, |s| s.t).max(1e-9);
    for (area, (label, get)) in panels.iter().zip(specs) {
        let (lo, hi) = fig
            .samples
            .iter()
            .map(get)
            .fold((f64::MAX, f64::MIN), |(a, b), y| (a.min(y), b.max(y)));
        // Flat series (theta_d at constant rate) get a visible band rather than a 1e-16 one.
        let pad = ((hi - lo) * 0.08)
            .max(0.05 * hi.abs().max(lo.abs()))
            .max(1e-6);
        let (lo, hi) = (lo - pad, hi + pad);
        let mut chart = ChartBuilder::on(area)
            .caption(label, ("sans-serif", 18))
            .margin(8)
            .x_label_area_size(36)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_end, lo..hi)?;
        chart
            .configure_mesh()
            .x_desc("t [s]")
            .label_style(("sans-serif", 13))
            .light_line_style(WHITE.mix(0.0))
            .draw()?;
        for &tk in &fig.knot_times {
            chart.draw_series(DashedLineSeries::new(
                [(tk, lo), (tk, hi)],
                4,
                4,
                BLACK.mix(0.35).into(),
            ))?;
        }
        chart.draw_series(LineSeries::new(
            fig.samples.iter().map(|s| (s.t, get(s))),
            BLUE.stroke_width(2),
        ))?;
    }
    Ok(())
}

/// The TOPP phase plane of a time-optimal set (`stem.svg`, `stem.png`): theta_d against theta
/// for the optimal profile, the maximum velocity curve (the fastest each point's limits allow
/// with any theta_dd), the upper bound of the controllable sets (the fastest from which the end
/// can still be reached) and the theta rate limit.
pub fn phase_plane(
    stem: &Path,
    plan: &Plan,
    set: usize,
    arm: &Arm,
    profile: &crate::topp::Profile,
) -> Result<Vec<PathBuf>> {
    let h = &plan.headers[set];
    let deg = |s: f64| (h.theta0 + s).to_degrees();
    let curve = |y: &[f64]| -> Vec<(f64, f64)> {
        profile
            .grid
            .iter()
            .zip(y)
            .map(|(&s, &x)| (deg(s), x.max(0.0).sqrt()))
            .collect()
    };
    let mvc = crate::topp::max_x_curve(h, plan.segments_of(set), arm, &profile.grid);
    let upper: Vec<f64> = profile.controllable.iter().map(|k| k[1]).collect();
    let mut series = vec![
        ("maximum velocity curve", curve(&mvc)),
        ("controllable: fastest that can still stop", curve(&upper)),
    ];
    if let Some(v) = arm.limits.velocity[0] {
        let ends = [profile.grid[0], profile.grid[profile.grid.len() - 1]];
        series.push(("theta_d limit", ends.iter().map(|&s| (deg(s), v)).collect()));
    }
    // Last, so that it is drawn on top.
    series.push(("theta_d, time-optimal", curve(&profile.x)));
    let title = format!("TOPP phase plane: T = {:.4} s", profile.duration);
    linear_chart(stem, &title, "theta (deg)", "theta_d (rad/s)", &series)
}

/// One line of a [`line_chart`]: its label and its (x, y) points.
pub type Series<'a> = (&'a str, Vec<(f64, f64)>);

/// A log-log line chart of `series` (throughput curves and the like) as `stem.svg` and
/// `stem.png`; returns the files written.
pub fn line_chart(
    stem: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series<'_>],
) -> Result<Vec<PathBuf>> {
    chart(stem, (title, x_label, y_label), series, true)
}

/// A line chart of `series` on linear axes (the TOPP phase plane: theta_d against theta), as
/// `stem.svg` and `stem.png`; returns the files written.
pub fn linear_chart(
    stem: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series<'_>],
) -> Result<Vec<PathBuf>> {
    chart(stem, (title, x_label, y_label), series, false)
}

fn chart(
    stem: &Path,
    (title, x_label, y_label): (&str, &str, &str),
    series: &[Series<'_>],
    log: bool,
) -> Result<Vec<PathBuf>> {
    register_font();
    let points = series.iter().flat_map(|(_, p)| p.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in points {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    let finite = x0.is_finite() && x1 >= x0 && y0.is_finite() && y1 >= y0;
    if !finite || (log && !(x0 > 0.0 && y0 > 0.0)) {
        return Err(OutputError::Plot {
            path: stem.to_path_buf(),
            message: "a chart needs finite points (positive on log axes)".into(),
        }
        .into());
    }
    let range = (x0, x1, y0, y1, log);
    let mut files = vec![];
    for ext in ["svg", "png"] {
        let path = stem.with_extension(ext);
        let labels = (title, x_label, y_label);
        let result = if ext == "svg" {
            draw_chart(
                &SVGBackend::new(&path, (900, 600)).into_drawing_area(),
                labels,
                range,
                series,
            )
        } else {
            draw_chart(
                &BitMapBackend::new(&path, (900, 600)).into_drawing_area(),
                labels,
                range,
                series,
            )
        };
        result.map_err(draw_err(&path))?;
        files.push(path);
    }
    Ok(files)
}

/// The chart of [`line_chart`] on one backend.
fn draw_chart<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    labels: (&str, &str, &str),
    (x0, x1, y0, y1, log): (f64, f64, f64, f64, bool),
    series: &[Series<'_>],
) -> std::result::Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let builder = || {
        let mut b = ChartBuilder::on(root);
        b.caption(labels.0, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(64);
        b
    };
    if log {
        let chart = builder()
            .build_cartesian_2d(
                (x0 / 1.5..x1 * 1.5).log_scale(),
                (y0 / 1.5..y1 * 1.5).log_scale(),
            )
            .map_err(|e| e.to_string())?;
        draw_lines(root, chart, labels, series, true)
    } else {
        let pad = 0.05 * (y1 - y0).max(1e-9);
        let chart = builder()
            .build_cartesian_2d(x0..x1, (y0 - pad).min(0.0)..y1 + pad)
            .map_err(|e| e.to_string())?;
        draw_lines(root, chart, labels, series, false)
    }
}

/// The mesh, the series (with point markers when `markers`) and the legend of a chart.
fn draw_lines<'a, DB: DrawingBackend + 'a, X, Y>(
    root: &DrawingArea<DB, Shift>,
    mut chart: ChartContext<'a, DB, Cartesian2d<X, Y>>,
    (_, x_label, y_label): (&str, &str, &str),
    series: &[Series<'_>],
    markers: bool,
) -> std::result::Result<(), String>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| e.to_string())?;
    for (i, (label, pts)) in series.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
            .map_err(|e| e.to_string())?
            .label(*label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color));
        if markers {
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))
                .map_err(|e| e.to_string())?;
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerLeft)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())
}
