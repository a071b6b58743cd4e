//! Readable tables for the terminal.

use gnomon::eval::{Status, Summary};
use gnomon::ViaPoints;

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
    ];
    for (k, v) in rows {
        println!("  {k:<26} {v}");
    }
}

/// Many sets: one line each with the main figures.
pub(super) fn summary_table(sums: &[Summary]) {
    println!(
        "{:>6}  {:<10}  {:>10}  {:>10}  {:>10}  {:>10}  {:>10}  {:>10}  {:>6}",
        "set", "status", "T/s", "path/m", "peak|Q1|", "peak|Q2|", "peak|Q3|", "energy/J", "reach"
    );
    for (i, s) in sums.iter().enumerate() {
        if s.status != Status::Ok {
            println!("{i:>6}  {:<10}  {}", s.status.label(), s.status.message());
            continue;
        }
        println!(
            "{i:>6}  {:<10}  {:>10.4}  {:>10.4}  {:>10.4}  {:>10.4}  {:>10.4}  {:>10.4}  {:>6}",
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
