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

/// How many drawing units a picture's pixel takes: plotters places every point on whole units,
/// so a curve drawn at its size steps visibly; drawn at this many times its size (fonts, lines
/// and margins with it, [`px`]) and shown at its size (the SVG's `viewBox`), it is smooth.
const FINE: u32 = 4;

/// A size in pixels of the picture as drawing units ([`FINE`]).
fn px(n: u32) -> u32 {
    n * FINE
}

/// How many PNG pixels a picture's SVG unit takes: a 1500 x 1200 figure is 3000 x 2400 pixels,
/// 300 dpi at 10 x 8 inches.
const PNG_SCALE: f32 = 2.0;

/// Draws a picture once, as SVG, and writes it as `stem.svg` and `stem.png`: the PNG is the SVG
/// rasterized by resvg at [`PNG_SCALE`] (anti-aliased lines and text, the bundled font), so the
/// two are the same drawing. Returns the files written.
fn write_svg_and_png(
    stem: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> std::result::Result<(), String>,
) -> Result<Vec<PathBuf>> {
    let (svg_path, png_path) = (stem.with_extension("svg"), stem.with_extension("png"));
    let mut svg = String::new();
    let fine = (px(size.0), px(size.1));
    {
        let root = SVGBackend::with_string(&mut svg, fine).into_drawing_area();
        draw(&root)
            .and_then(|()| root.present().map_err(|e| e.to_string()))
            .map_err(draw_err(&svg_path))?;
    }
    // Shown at its size, drawn in finer units.
    let drawn = format!(
        r#"width="{}" height="{}" viewBox="0 0 {} {}""#,
        fine.0, fine.1, fine.0, fine.1
    );
    let shown = format!(
        r#"width="{}" height="{}" viewBox="0 0 {} {}""#,
        size.0, size.1, fine.0, fine.1
    );
    if !svg.contains(&drawn) {
        return Err(draw_err(&svg_path)(
            "the SVG's header is not plotters' own".into(),
        ));
    }
    let svg = svg.replacen(&drawn, &shown, 1);
    std::fs::write(&svg_path, &svg).map_err(|e| GnomonError::io(&svg_path, e))?;
    let png = rasterize(&svg, size).map_err(draw_err(&png_path))?;
    std::fs::write(&png_path, png).map_err(|e| GnomonError::io(&png_path, e))?;
    Ok(vec![svg_path, png_path])
}

/// The PNG of an SVG picture at [`PNG_SCALE`], on white.
fn rasterize(svg: &str, (w, h): (u32, u32)) -> std::result::Result<Vec<u8>, String> {
    use resvg::{tiny_skia, usvg};
    let mut opt = usvg::Options::default();
    opt.fontdb_mut().load_font_data(FONT.to_vec());
    opt.fontdb_mut().set_sans_serif_family("DejaVu Sans");
    opt.font_family = "DejaVu Sans".into();
    let tree = usvg::Tree::from_str(svg, &opt).map_err(|e| e.to_string())?;
    let (pw, ph) = ((w as f32 * PNG_SCALE) as u32, (h as f32 * PNG_SCALE) as u32);
    // usvg maps the viewBox (drawing units) onto width x height (picture pixels).
    let mut pixmap = tiny_skia::Pixmap::new(pw, ph).ok_or("a picture of zero size")?;
    pixmap.fill(tiny_skia::Color::WHITE);
    let scale = tiny_skia::Transform::from_scale(PNG_SCALE, PNG_SCALE);
    resvg::render(&tree, scale, &mut pixmap.as_mut());
    pixmap.encode_png().map_err(|e| e.to_string())
}

/// The decimals an axis over `[lo, hi]` needs for its tick labels: those of the step between
/// the ticks plotters places there (its mesh's 11 labels), so that no two labels read the same
/// and none carries digits the step does not.
fn tick_decimals(lo: f64, hi: f64) -> usize {
    use plotters::coord::types::RangedCoordf64;
    let ticks = RangedCoordf64::from(lo..hi).key_points(11usize);
    let step = ticks
        .windows(2)
        .map(|w| w[1] - w[0])
        .fold(f64::INFINITY, f64::min);
    if !(step.is_finite() && step > 0.0) {
        return 3;
    }
    (0..12)
        .find(|&d| {
            let x = step * 10f64.powi(d);
            (x - x.round()).abs() <= 1e-6 * x.max(1.0)
        })
        .unwrap_or(12) as usize
}

/// A tick label with `decimals` decimals, never "-0".
fn tick_label(v: f64, decimals: usize) -> String {
    let text = format!("{v:.decimals$}");
    match text.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => text,
    }
}

/// A tick label of a log axis (its values positive): a power of ten or a round value as it
/// reads, whole numbers without decimals and with thousands separated (`1,000,000`).
fn log_tick_label(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e15 {
        let digits = format!("{}", v.abs() as u64);
        let mut out = String::new();
        for (i, c) in digits.chars().enumerate() {
            if i > 0 && (digits.len() - i) % 3 == 0 {
                out.push(',');
            }
            out.push(c);
        }
        if v < 0.0 {
            out.insert(0, '-');
        }
        out
    } else {
        // The shortest text that reads back, after a tick's rounding in its 12th place.
        format!("{}", (v * 1e12).round() / 1e12)
    }
}

/// The y range a time panel shows for values in `[lo, hi]`, and whether the series is constant:
/// a constant one gets a band about its value (so the ticks are round numbers around it, and
/// its caption says the value) instead of a band of rounding.
fn panel_range(lo: f64, hi: f64) -> (f64, f64, bool) {
    let size = hi.abs().max(lo.abs());
    if hi - lo <= 1e-9 * size.max(1e-3) {
        let v = 0.5 * (lo + hi);
        let half = if size < 1e-9 { 1.0 } else { 0.1 * size };
        return (v - half, v + half, true);
    }
    let pad = (hi - lo) * 0.08;
    (lo - pad, hi + pad, false)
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
        files.extend(write_svg_and_png(&dir.join(name), size, |root| {
            draw(name, fig, root)
        })?);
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
            ("sans-serif", px(22)),
        )
        .margin(px(20))
        .x_label_area_size(px(50))
        .y_label_area_size(px(70))
        .build_cartesian_2d(-reach..reach, -reach..reach)?;
    chart
        .configure_mesh()
        .x_desc("x in N [m]")
        .y_desc("y in N [m]")
        .label_style(("sans-serif", px(16)))
        .draw()?;
    let xy = |t: f64, r: f64| (r * t.cos(), r * t.sin());
    chart.draw_series(LineSeries::new(
        curve.iter().map(|&(t, r)| xy(t, r)),
        BLUE.stroke_width(px(2)),
    ))?;
    for (i, (&t, &r)) in fig.via.theta().iter().zip(&radii).enumerate() {
        let p = xy(t, r);
        chart.draw_series(LineSeries::new(
            [(0.0, 0.0), p],
            RED.mix(0.6).stroke_width(px(1)),
        ))?;
        chart.draw_series([Circle::new(p, px(5), RED.filled())])?;
        chart.draw_series([Text::new(
            via_name(fig.via, i),
            (p.0 * 1.06, p.1 * 1.06),
            ("sans-serif", px(16)),
        )])?;
    }
    chart.draw_series([Cross::new((0.0, 0.0), px(6), BLACK.stroke_width(px(1)))])?;
    Ok(())
}

/// A via-point's label: `P3`; a closed loop's last, the first again, is `P0 = P7` once, on the
/// first (and nothing on the last, which would be drawn over it).
fn via_name(via: &ViaPoints, i: usize) -> String {
    let last = via.len() - 1;
    match (via.is_closed(), i) {
        (true, 0) => format!("P0 = P{last}"),
        (true, i) if i == last => String::new(),
        _ => format!("P{i}"),
    }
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
            ("sans-serif", px(22)),
        )
        .margin(px(20))
        .build_cartesian_3d(-span..span, 0.0..zmax, -span..span)?;
    chart.with_projection(|mut p| {
        p.pitch = 0.45;
        p.yaw = 0.6;
        p.scale = 0.85;
        p.into_matrix()
    });
    chart
        .configure_axes()
        .label_style(("sans-serif", px(14)))
        .draw()?;
    // Plotters' 3D y axis is vertical: points are (x, z, y) of frame (0).
    let v = |x: f64, y: f64, z: f64| (x, z, y);
    let o2 = v(0.0, 0.0, arm.l1);
    chart.draw_series(LineSeries::new(
        [v(0.0, 0.0, 0.0), o2],
        BLACK.stroke_width(px(5)),
    ))?;
    chart.draw_series(LineSeries::new(
        fig.samples.iter().map(|s| v(s.p[0], s.p[1], s.p[2])),
        BLUE.stroke_width(px(2)),
    ))?;
    chart.draw_series(LineSeries::new(
        curve.iter().map(|&(t, r)| v(r * t.cos(), r * t.sin(), top)),
        GREEN.mix(0.8).stroke_width(px(2)),
    ))?;
    for i in 0..fig.via.len() {
        let (t, p, l) = (fig.via.theta()[i], fig.via.phi()[i], fig.via.l()[i]);
        let pt = v(
            l * p.sin() * t.cos(),
            l * p.sin() * t.sin(),
            arm.l1 + l * p.cos(),
        );
        chart.draw_series(LineSeries::new([o2, pt], RED.mix(0.5).stroke_width(px(1))))?;
        chart.draw_series([Circle::new(pt, px(4), RED.filled())])?;
        chart.draw_series([Text::new(via_name(fig.via, i), pt, ("sans-serif", px(15)))])?;
    }
    // Each axis's name beside its row of tick labels, clear of them: plotters draws the x
    // ticks along the edge y = +span, the y ticks along x = +span, and z up the corner
    // (-span, +span). Offsets are in pixels of the picture, away from the box.
    let name = |s: &str, p, (dx, dy): (i32, i32)| {
        let fine = |d: i32| d * FINE.cast_signed();
        EmptyElement::at(p) + Text::new(s.to_string(), (fine(dx), fine(dy)), ("sans-serif", px(18)))
    };
    chart.draw_series([
        name("x [m]", v(0.0, span, 0.0), (-70, 40)),
        name("y [m]", v(span, 0.0, 0.0), (45, 40)),
        name("z [m]", v(-span, span, zmax), (-20, -40)),
    ])?;
    chart.draw_series([Text::new(
        "N (z = l1 + L)".to_string(),
        v(-span, -span, top),
        ("sans-serif", px(18)),
    )])?;
    Ok(())
}

fn time_panels<DB: DrawingBackend>(
    fig: &Figure<'_>,
    root: &DrawingArea<DB, Shift>,
) -> DrawResult<DB> {
    let root = root.titled(
        "Joint motion and generalized forces (dashed: via-point times)",
        ("sans-serif", px(24)),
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
        let (lo, hi, constant) = panel_range(lo, hi);
        let caption = if constant {
            let v = get(&fig.samples[0]);
            format!("{label} = {} (constant)", tick_label(v, 4))
        } else {
            label.to_string()
        };
        let mut chart = ChartBuilder::on(area)
            .caption(caption, ("sans-serif", px(18)))
            .margin(px(8))
            .x_label_area_size(px(36))
            .y_label_area_size(px(60))
            .build_cartesian_2d(0.0..t_end, lo..hi)?;
        let (x_digits, y_digits) = (tick_decimals(0.0, t_end), tick_decimals(lo, hi));
        chart
            .configure_mesh()
            .x_desc("t [s]")
            .label_style(("sans-serif", px(13)))
            .x_label_formatter(&|v| tick_label(*v, x_digits))
            .y_label_formatter(&|v| tick_label(*v, y_digits))
            .light_line_style(WHITE.mix(0.0))
            .draw()?;
        for &tk in &fig.knot_times {
            chart.draw_series(DashedLineSeries::new(
                [(tk, lo), (tk, hi)],
                px(4),
                px(4),
                BLACK.mix(0.35).into(),
            ))?;
        }
        chart.draw_series(LineSeries::new(
            fig.samples.iter().map(|s| (s.t, get(s))),
            BLUE.stroke_width(px(2)),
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
    write_svg_and_png(stem, (900, 600), |root| {
        draw_chart(root, (title, x_label, y_label), range, series)
    })
}

/// A log axis over `[lo, hi]` widened to whole decades, so that its labels are the powers of
/// ten (a point on a power of ten sits on the edge).
fn decades(lo: f64, hi: f64) -> std::ops::Range<f64> {
    let down = 10f64.powf(lo.log10().floor());
    let up = 10f64.powf(hi.log10().ceil());
    if up > down {
        down..up
    } else {
        down..10.0 * up
    }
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
        b.caption(labels.0, ("sans-serif", px(22)))
            .margin(px(12))
            // Room for the last x label, centred on the axis's end.
            .margin_right(px(40))
            .x_label_area_size(px(44))
            .y_label_area_size(px(64));
        b
    };
    if log {
        let chart = builder()
            .build_cartesian_2d(decades(x0, x1).log_scale(), decades(y0, y1).log_scale())
            .map_err(|e| e.to_string())?;
        draw_lines(chart, labels, series, None)
    } else {
        let pad = 0.05 * (y1 - y0).max(1e-9);
        let (ylo, yhi) = ((y0 - pad).min(0.0), y1 + pad);
        let chart = builder()
            .build_cartesian_2d(x0..x1, ylo..yhi)
            .map_err(|e| e.to_string())?;
        draw_lines(chart, labels, series, Some(((x0, x1), (ylo, yhi))))
    }
}

/// The mesh, the series (with point markers when `markers`) and the legend of a chart.
/// `spans`: the x and y ranges of linear axes, for their tick labels ([`tick_label`]); `None`
/// on log axes (plotters' own labels).
fn draw_lines<'a, DB: DrawingBackend + 'a, X, Y>(
    mut chart: ChartContext<'a, DB, Cartesian2d<X, Y>>,
    (_, x_label, y_label): (&str, &str, &str),
    series: &[Series<'_>],
    spans: Option<((f64, f64), (f64, f64))>,
) -> std::result::Result<(), String>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let markers = spans.is_none();
    let ((x0, x1), (y0, y1)) = spans.unwrap_or(((0.0, 1.0), (0.0, 1.0)));
    let (x_digits, y_digits) = (tick_decimals(x0, x1), tick_decimals(y0, y1));
    let x_ticks = |v: &f64| tick_label(*v, x_digits);
    let y_ticks = |v: &f64| tick_label(*v, y_digits);
    let log_ticks = |v: &f64| log_tick_label(*v);
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", px(14)));
    if spans.is_some() {
        mesh.x_label_formatter(&x_ticks).y_label_formatter(&y_ticks);
    } else {
        mesh.x_label_formatter(&log_ticks)
            .y_label_formatter(&log_ticks);
    }
    mesh.draw().map_err(|e| e.to_string())?;
    for (i, (label, pts)) in series.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        chart
            .draw_series(LineSeries::new(
                pts.iter().copied(),
                color.stroke_width(px(2)),
            ))
            .map_err(|e| e.to_string())?
            .label(*label)
            .legend(move |(x, y)| {
                PathElement::new(
                    vec![(x, y), (x + px(18).cast_signed(), y)],
                    color.stroke_width(px(2)),
                )
            });
        if markers {
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, px(3), color.filled())))
                .map_err(|e| e.to_string())?;
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerMiddle)
        .legend_area_size(px(26))
        .margin(px(12))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", px(14)))
        .draw()
        .map_err(|e| e.to_string())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Labels of an axis are distinct, carry the step's decimals and no more, and never "-0".
    #[test]
    fn tick_labels_read_as_their_step_needs() {
        use plotters::coord::types::RangedCoordf64;
        for (lo, hi, decimals) in [
            (0.0, 7.0, 0),
            (0.45, 0.9, 2),
            (-1.05, 0.9, 1),
            (-2.9, 2.8, 0),
        ] {
            let d = tick_decimals(lo, hi);
            let ticks = RangedCoordf64::from(lo..hi).key_points(11usize);
            let labels: Vec<String> = ticks.iter().map(|&t| tick_label(t, d)).collect();
            let mut distinct = labels.clone();
            distinct.dedup();
            assert_eq!(distinct.len(), labels.len(), "{lo}..{hi}: {labels:?}");
            assert!(d <= decimals + 1, "{lo}..{hi}: {d} decimals for {labels:?}");
        }
        assert_eq!(tick_label(-0.0001, 1), "0.0");
        assert_eq!(tick_label(-0.0, 0), "0");
        assert_eq!(tick_label(-0.25, 2), "-0.25");
        assert_eq!(log_tick_label(1e6), "1,000,000");
        assert_eq!(log_tick_label(100.0), "100");
        assert_eq!(log_tick_label(0.5), "0.5");
    }

    #[test]
    fn a_constant_series_gets_a_band_about_its_value() {
        let (lo, hi, constant) = panel_range(1.0, 1.0 + 1e-14);
        assert!(constant && (lo - 0.9).abs() < 1e-12 && (hi - 1.1).abs() < 1e-12);
        assert_eq!(panel_range(0.0, 0.0), (-1.0, 1.0, true));
        let (lo, hi, constant) = panel_range(-1.0, 3.0);
        assert!(!constant && lo < -1.0 && hi > 3.0);
    }
}
