//! Readable tables for the terminal.

use gnomon::eval::{Status, Summary};
use gnomon::limits::{Limits, LIMIT_NAMES};
use gnomon::topp::Profile;
use gnomon::{Arm, Plan, Result, ViaPoints};

/// The given limits in a line.
pub(super) fn limits(l: &Limits) -> String {
    let units = [
        "rad/s", "rad/s", "m/s", "rad/s^2", "rad/s^2", "m/s^2", "N m", "N m", "N",
    ];
    let given: Vec<String> = l
        .all()
        .iter()
        .zip(LIMIT_NAMES.iter().zip(units))
        .filter_map(|(v, (name, unit))| v.map(|v| format!("|{name}| <= {v} {unit}")))
        .collect();
    given.join(", ")
}

/// The minimal duration and where each limit binds along the profile's grid.
pub(super) fn time_optimal(plan: &Plan, arm: &Arm, p: &Profile, certified: bool) -> Result<()> {
    println!(
        "\ntime-optimal: minimal duration {:.6} s on a grid of {} intervals (TOPP-RA)",
        p.duration,
        p.grid.len() - 1
    );
    let share = gnomon::topp::binding_share(plan, 0, arm, p, 1e-6)?;
    let binding: Vec<String> = share
        .iter()
        .zip(LIMIT_NAMES)
        .filter(|(s, _)| **s > 0.0)
        .map(|(s, name)| format!("{name} ({:.1}% of the grid)", 100.0 * s))
        .collect();
    println!("  binding limits: {}", binding.join(", "));
    let tightened = p.scale.iter().filter(|&&s| s < 1.0).count();
    if tightened > 0 {
        let least = p.scale.iter().copied().fold(1.0, f64::min);
        println!(
            "  every limit holds along the whole motion: {tightened} of {} intervals tightened \
             (by at most {:.3e}) so that none is exceeded between grid points",
            p.scale.len(),
            1.0 - least
        );
    } else if certified {
        println!("  every limit holds along the whole motion");
    } else {
        println!(
            "  every limit holds at the grid points; between them the dense samples can exceed \
             one by O(step^2) (grid-only profile: the summary's limit_ratio)"
        );
    }
    Ok(())
}

pub(super) fn via_points(via: &ViaPoints) {
    println!("via-points (frame 02):");
    println!(
        "  {:>3}  {:>9}  {:>9}  {:>7}",
        "i", "theta/deg", "phi/deg", "l/m"
    );
    for i in 0..via.len() {
        println!(
            "  {:>3}  {:>9.3}  {:>9.3}  {:>7.4}",
            i,
            via.theta()[i].to_degrees(),
            via.phi()[i].to_degrees(),
            via.l()[i]
        );
    }
    println!(
        "  closed loop: {}",
        if via.is_closed() { "yes" } else { "no" }
    );
}

pub(super) fn summary(s: &Summary) {
    let yes = |b: bool| if b { "yes" } else { "NO" };
    if let Status::Invalid { message, .. } = &s.status {
        println!("status: {message}");
        return;
    }
    println!("summary:");
    let rows: Vec<(&str, String)> = vec![
        ("duration", format!("{:.4} s", s.duration)),
        ("path length", format!("{:.4} m", s.path_length)),
        ("l min / max", format!("{:.4} / {:.4} m", s.l_min, s.l_max)),
        ("l within reach", yes(s.l_in_reach).to_string()),
        ("phi within [0, 90 deg)", yes(s.phi_in_range).to_string()),
        ("degenerate segments", s.degenerate_segments.to_string()),
        ("peak |v|", format!("{:.4} m/s", s.peak_speed)),
        ("peak |a|", format!("{:.4} m/s^2", s.peak_accel)),
        ("peak |jerk|", format!("{:.4} m/s^3", s.peak_jerk)),
        (
            "peak |Q1| / RMS",
            format!("{:.4} / {:.4} N m", s.peak_force[0], s.rms_force[0]),
        ),
        (
            "peak |Q2| / RMS",
            format!("{:.4} / {:.4} N m", s.peak_force[1], s.rms_force[1]),
        ),
        (
            "peak |Q3| / RMS",
            format!("{:.4} / {:.4} N", s.peak_force[2], s.rms_force[2]),
        ),
        ("peak |Q . q_d|", format!("{:.4} W", s.peak_power)),
        ("energy int |Q . q_d| dt", format!("{:.4} J", s.energy)),
        (
            "peak |theta_d|, |phi_d|",
            format!("{:.4}, {:.4} rad/s", s.peak_rate[0], s.peak_rate[1]),
        ),
        ("peak |l_d|", format!("{:.4} m/s", s.peak_rate[2])),
        (
            "peak |theta_dd|, |phi_dd|",
            format!(
                "{:.4}, {:.4} rad/s^2",
                s.peak_joint_accel[0], s.peak_joint_accel[1]
            ),
        ),
        ("peak |l_dd|", format!("{:.4} m/s^2", s.peak_joint_accel[2])),
    ];
    for (k, v) in rows {
        println!("  {k:<26} {v}");
    }
    if !s.binding.is_empty() {
        println!(
            "  {:<26} {} (worst |value| / limit {:.6}, at {})",
            "within the limits",
            yes(s.within_limits),
            s.limit_ratio,
            s.binding
        );
    }
}

/// Many sets: one line each with the main figures.
pub(super) fn summary_table(sums: &[Summary]) {
    println!(
        "{:>6}  {:<10}  {:>10}  {:>10}  {:>10}  {:>10}  {:>10}  {:>10}  {:>6}  {:>8}",
        "set",
        "status",
        "T/s",
        "path/m",
        "peak|Q1|",
        "peak|Q2|",
        "peak|Q3|",
        "energy/J",
        "reach",
        "limits"
    );
    for (i, s) in sums.iter().enumerate() {
        if s.status != Status::Ok {
            println!("{i:>6}  {:<10}  {}", s.status.label(), s.status.message());
            continue;
        }
        let limits = if s.binding.is_empty() {
            "-".to_string()
        } else {
            format!("{:.4}", s.limit_ratio)
        };
        println!(
            "{i:>6}  {:<10}  {:>10.4}  {:>10.4}  {:>10.4}  {:>10.4}  {:>10.4}  {:>10.4}  {:>6}  {limits:>8}",
            "ok",
            s.duration,
            s.path_length,
            s.peak_force[0],
            s.peak_force[1],
            s.peak_force[2],
            s.energy,
            if s.l_in_reach { "yes" } else { "NO" }
        );
    }
}
