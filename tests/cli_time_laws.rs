//! The new time laws and limits from the command line: `paper --time-optimal`, job files with
//! limits, via-point times and the time-optimal law, sweeps ranked by duration.

mod common;

use common::bin::*;

#[test]
fn paper_time_optimal_prints_the_minimal_duration_and_the_binding_limits() {
    let dir = tempfile::tempdir().unwrap();
    let plots = dir.path().join("plots");
    let o = gnomon(&[
        "paper",
        "--time-optimal",
        "--plots",
        plots.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    let line = text
        .lines()
        .find(|l| l.starts_with("time-optimal: minimal duration"))
        .unwrap_or_else(|| panic!("{text}"));
    let t: f64 = line.split_whitespace().nth(3).unwrap().parse().unwrap();
    // Faster than the paper's 1 rad/s (2 pi s), slower than the theta rate limit alone allows.
    assert!(
        t < 2.0 * std::f64::consts::PI && t > (360.0f64).to_radians() / 1.5,
        "{t}"
    );
    let binding = text
        .lines()
        .find(|l| l.contains("binding limits:"))
        .unwrap();
    let names: Vec<&str> = binding
        .split("binding limits:")
        .nth(1)
        .unwrap()
        .split(',')
        .map(|s| s.split_whitespace().next().unwrap())
        .collect();
    assert!(names.len() >= 2 && names.contains(&"theta_d"), "{binding}");
    for f in ["phase_plane.svg", "phase_plane.png", "time.svg"] {
        assert!(plots.join(f).is_file(), "{f}");
    }
}

const LIMITED_ARM: &str = r#"{"limits": {"velocity": [1.5, 2.0, 1.0], "acceleration": [3, 8, 4],
    "force": [3, 15, 15]}}"#;

#[test]
fn eval_writes_the_limits_verdict_and_keeps_infeasible_sets_in_place() {
    let dir = tempfile::tempdir().unwrap();
    // Held against gravity at rest, |Q2| = G sin(phi), G = g (m2 l2 / 2 + m3 (l - l3 / 2)):
    // set 0 needs at most 4.1 N m (phi 25 deg, l 1.0 m), set 1 10.0 N m (phi 60 deg, l 1.2 m),
    // more than the 6 N m limit.
    let job = r#"{"arm": {"limits": {"velocity": [1.5, null, null], "force": [null, 6, null]}},
        "time": {"law": "time-optimal", "grid": 400},
        "sets": [
          {"theta": [0, 60, 130], "phi": [20, 25, 20], "l": [0.9, 1.0, 0.9]},
          {"theta": [0, 60, 130], "phi": [60, 60, 60], "l": [1.2, 1.2, 1.2]}
        ]}"#;
    let path = write(dir.path(), "job.json", job);
    let summary = dir.path().join("s.csv");
    let o = gnomon(&[
        "eval",
        "--job",
        path.to_str().unwrap(),
        "--summary",
        summary.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(&summary).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[0][col("status")], "ok");
    let ratio: f64 = rows[0][col("limit_ratio")].parse().unwrap();
    assert!((0.99..1.01).contains(&ratio), "{ratio}");
    assert!(["theta_d", "Q2"].contains(&rows[0][col("binding")]));
    for c in [
        "peak_theta_d",
        "peak_phi_d",
        "peak_l_d",
        "peak_theta_dd",
        "peak_phi_dd",
        "peak_l_dd",
    ] {
        let v: f64 = rows[0][col(c)].parse().unwrap();
        assert!(v.is_finite() && v >= 0.0, "{c}");
    }
    assert_eq!(rows[1][col("status")], "infeasible");
    assert_eq!(rows[1][col("set")], "1");
    assert!(csv.contains("infeasible: no timing keeps the limits at theta"));
    // Dense output has no samples for an infeasible set: the valid set's samples and both
    // summary rows are written, the bad set counted and named on stderr, exit 0.
    let out = dir.path().join("d.csv");
    let both = dir.path().join("both.csv");
    let o = eval_files(&path, Some(&out), Some(&both), &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("1 of 2 sets invalid"), "{}", stderr(&o));
    assert!(stderr(&o).contains("set 1: infeasible"), "{}", stderr(&o));
    let dense = std::fs::read_to_string(&out).unwrap();
    assert_eq!(dense.lines().count(), 1 + 1000);
    assert!(dense.lines().skip(1).all(|l| l.starts_with("0,")));
    // The summary is the same, bit for bit, as `--summary` alone.
    assert_eq!(std::fs::read_to_string(&both).unwrap(), csv);
    // --strict: all or nothing, as before: exit 2, nothing written.
    std::fs::remove_file(&out).unwrap();
    std::fs::remove_file(&both).unwrap();
    let o = eval_files(&path, Some(&out), Some(&both), &["--strict"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("set 1: infeasible"), "{}", stderr(&o));
    assert!(!out.exists() && !both.exists());
    // A job of the one invalid set alone stays exit 2, nothing written.
    let one = write(
        dir.path(),
        "one.json",
        r#"{"arm": {"limits": {"velocity": [1.5, null, null], "force": [null, 6, null]}},
        "time": {"law": "time-optimal", "grid": 400},
        "sets": [{"theta": [0, 60, 130], "phi": [60, 60, 60], "l": [1.2, 1.2, 1.2]}]}"#,
    );
    for dense in [Some(out.as_path()), None] {
        let o = eval_files(&one, dense, None, &[]);
        assert_eq!(o.status.code(), Some(2), "{dense:?}");
        assert!(stderr(&o).contains("infeasible"), "{}", stderr(&o));
        assert!(!out.exists());
    }
}

#[test]
fn a_batch_with_many_bad_sets_writes_the_good_ones_and_names_the_first_few() {
    // Ten sets, seven of them bad in different ways: the three good sets' samples, ten summary
    // rows with their statuses, stderr counting seven and naming five.
    let dir = tempfile::tempdir().unwrap();
    let good = r#"{"theta": [0, 60, 130], "phi": [20, 25, 20], "l": [0.9, 1.0, 0.9]}"#;
    let bad = [
        r#"{"theta": [0, 60, 50], "phi": [20, 25, 20], "l": [0.9, 1.0, 0.9]}"#,
        r#"{"theta": [0, 60, 130], "phi": [20, 95, 20], "l": [0.9, 1.0, 0.9]}"#,
        r#"{"theta": [0, 60, 130], "phi": [20, 25, 20], "l": [0.9, -1.0, 0.9]}"#,
    ];
    let sets = [
        good, bad[0], bad[1], good, bad[2], bad[0], good, bad[1], bad[2], good,
    ];
    let job = format!(r#"{{"samples": 50, "sets": [{}]}}"#, sets.join(","));
    let path = write(dir.path(), "job.json", &job);
    let (out, sum) = (dir.path().join("d.csv"), dir.path().join("s.csv"));
    let o = eval_files(&path, Some(&out), Some(&sum), &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    let good_sets: Vec<usize> = (0..10).filter(|i| i % 3 == 0).collect();
    let invalid = 10 - good_sets.len();
    assert!(
        err.contains(&format!("{invalid} of 10 sets invalid")),
        "{err}"
    );
    assert_eq!(err.matches("\n  set ").count(), 5, "{err}");
    assert!(
        err.contains("\n  set 1, via-point 2") && err.contains("\n  set 2, via-point 1"),
        "{err}"
    );
    assert!(!err.contains("set 8"), "five named: {err}");
    let dense = std::fs::read_to_string(&out).unwrap();
    let ids: std::collections::BTreeSet<String> = dense
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().to_string())
        .collect();
    let want: std::collections::BTreeSet<String> =
        good_sets.iter().map(ToString::to_string).collect();
    assert_eq!(ids, want);
    assert_eq!(dense.lines().count(), 1 + 50 * good_sets.len());
    let summary = std::fs::read_to_string(&sum).unwrap();
    let mut lines = summary.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let status = header.iter().position(|h| *h == "status").unwrap();
    let statuses: Vec<String> = lines
        .map(|l| l.split(',').nth(status).unwrap().to_string())
        .collect();
    let ok: Vec<usize> = (0..statuses.len())
        .filter(|&i| statuses[i] == "ok")
        .collect();
    assert_eq!(ok, good_sets, "{statuses:?}");
    assert_eq!(statuses[1], "theta-not-increasing");
}

#[test]
fn via_times_from_a_job_file() {
    let dir = tempfile::tempdir().unwrap();
    let job = r#"{"time": {"law": "via-times"}, "samples": 101,
        "sets": [{"theta": [0, 90, 180], "phi": [30, 40, 30], "l": [1, 1.1, 1], "times": [0, 1, 3]}]}"#;
    let path = write(dir.path(), "job.json", job);
    let out = dir.path().join("d.csv");
    let o = gnomon(&[
        "eval",
        "--job",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(&out).unwrap();
    let last: Vec<f64> = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    // Ends at t = 3 s at theta = 180 deg with the end slope of SciPy's
    // PchipInterpolator([0, 1, 3], [0, pi/2, pi])(3, 1) = 0.26179938779914935 (pi / 12).
    assert_eq!(last[1], 3.0);
    assert!((last[2] - std::f64::consts::PI).abs() < 1e-12);
    assert!((last[5] - 0.26179938779914935).abs() < 1e-12, "{}", last[5]);
    // Missing times, times under another law, bad times: exit 2 naming the set.
    for (sets, law, needle) in [
        (
            r#"[{"theta": [0, 90], "phi": [30, 40], "l": [1, 1]}]"#,
            "via-times",
            "needs `times`",
        ),
        (
            r#"[{"theta": [0, 90], "phi": [30, 40], "l": [1, 1], "times": [0, 1]}]"#,
            "constant-rate",
            "not via-times",
        ),
        (
            r#"[{"theta": [0, 90], "phi": [30, 40], "l": [1, 1], "times": [0, 0]}]"#,
            "via-times",
            "strictly increasing",
        ),
    ] {
        let job = format!(r#"{{"time": {{"law": "{law}"}}, "sets": {sets}}}"#);
        let path = write(dir.path(), "bad.json", &job);
        let o = gnomon(&["eval", "--job", path.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{job}");
        assert!(
            stderr(&o).contains(needle) && stderr(&o).contains("set 0"),
            "{}",
            stderr(&o)
        );
    }
}

#[test]
fn bad_limits_and_a_missing_theta_rate_limit_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    for (arm, needle) in [
        (
            r#"{"limits": {"velocity": [1, 2]}}"#,
            "limits.velocity has 2 entries: a list of 3",
        ),
        (
            r#"{"limits": {"force": [1, -2, 3]}}"#,
            "limits.force[1] = -2",
        ),
        (
            r#"{"limits": {"acceleration": [0, 1, 1]}}"#,
            "limits.acceleration[0] = 0",
        ),
        (
            r#"{"limits": {"force": [1, 2, 3]}}"#,
            "velocity limit on theta",
        ),
    ] {
        let job = format!(
            r#"{{"arm": {arm}, "time": {{"law": "time-optimal"}}, "sets": [{{"theta": [0, 90], "phi": [30, 40], "l": [1, 1]}}]}}"#
        );
        let path = write(dir.path(), "job.json", &job);
        let o = gnomon(&["eval", "--job", path.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{job}");
        assert!(stderr(&o).contains(needle), "{needle}: {}", stderr(&o));
    }
    let o = gnomon(&[
        "sweep",
        "--sets",
        "3",
        "--law",
        "time-optimal",
        "--out",
        "/tmp/never.csv",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("theta rate limit"), "{}", stderr(&o));
}

#[test]
fn a_time_optimal_sweep_ranks_the_fastest_feasible_sets() {
    let dir = tempfile::tempdir().unwrap();
    let arm = write(dir.path(), "arm.json", LIMITED_ARM);
    let out = dir.path().join("s.csv");
    let o = gnomon(&[
        "sweep",
        "--sets",
        "40",
        "--law",
        "time-optimal",
        "--grid",
        "300",
        "--arm",
        arm.to_str().unwrap(),
        "--backend",
        "cpu",
        "--out",
        out.to_str().unwrap(),
        "--top",
        "10",
        "--by",
        "duration",
        "--quiet",
        "--samples",
        "200",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(&out).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let mut durations: Vec<f64> = lines
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|r| r[col("status")] == "ok")
        .map(|r| r[col("duration")].parse().unwrap())
        .collect();
    durations.sort_by(f64::total_cmp);
    assert!(durations.len() >= 10);
    // The printed top 10 are the 10 shortest durations, in order.
    let text = String::from_utf8(o.stdout).unwrap();
    let printed: Vec<f64> = text
        .lines()
        .filter_map(|l| l.split_whitespace().last()?.parse().ok())
        .collect();
    assert!(printed.len() >= 10, "{text}");
    for (p, d) in printed.iter().zip(&durations[..10]) {
        assert!((p - d).abs() <= 1e-6 * d, "{text}");
    }
}

/// Runs the binary with `args`, waits, and returns its exit code and peak RSS in MB.
fn peak_rss(args: &[&str]) -> (i32, f64) {
    #[allow(clippy::zombie_processes)] // reaped by wait4 below, which also gives its peak RSS
    let child = command()
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let (mut status, mut usage) = (0, unsafe { std::mem::zeroed::<libc::rusage>() });
    let pid = libc::pid_t::try_from(child.id()).expect("a pid fits pid_t");
    assert_eq!(unsafe { libc::wait4(pid, &mut status, 0, &mut usage) }, pid);
    (libc::WEXITSTATUS(status), usage.ru_maxrss as f64 / 1024.0)
}

#[test]
fn time_optimal_sweeps_and_jobs_run_in_bounded_memory() {
    // 8,000 sets at grid 1000 hold 390 MB of theta(t) pieces in all; a chunk of --chunk 16384
    // would hold them at once (three chunks are alive). Chunks are cut to ~32 MB of pieces.
    let dir = tempfile::tempdir().unwrap();
    let arm = write(dir.path(), "arm.json", LIMITED_ARM);
    let out = dir.path().join("s.csv");
    let (code, mb) = peak_rss(&[
        "sweep",
        "--sets",
        "8000",
        "--law",
        "time-optimal",
        "--arm",
        arm.to_str().unwrap(),
        "--backend",
        "cpu",
        "--samples",
        "50",
        "--chunk",
        "16384",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    eprintln!("time-optimal sweep of 8,000 sets: peak RSS {mb:.0} MB");
    assert_eq!(code, 0);
    assert!(mb < 200.0, "{mb} MB");
    assert_eq!(std::fs::read_to_string(&out).unwrap().lines().count(), 8001);
    // The same sets as a job: eval plans and evaluates them chunk by chunk.
    let sets: Vec<String> = (0..8000)
        .map(|i| {
            let d = 20.0 + (i % 50) as f64;
            format!(r#"{{"theta": [0, {d}, {}, {}], "phi": [30, 40, 35, 30], "l": [0.9, 1.1, 1.0, 0.9]}}"#, 2.0 * d, 3.0 * d)
        })
        .collect();
    let job = format!(
        r#"{{"arm": {LIMITED_ARM}, "time": {{"law": "time-optimal"}}, "samples": 50, "sets": [{}]}}"#,
        sets.join(",")
    );
    let path = write(dir.path(), "job.json", &job);
    let summary = dir.path().join("j.csv");
    let (code, mb) = peak_rss(&[
        "eval",
        "--job",
        path.to_str().unwrap(),
        "--summary",
        summary.to_str().unwrap(),
    ]);
    eprintln!("time-optimal eval of 8,000 sets: peak RSS {mb:.0} MB");
    assert_eq!(code, 0);
    assert!(mb < 200.0, "{mb} MB");
    assert_eq!(
        std::fs::read_to_string(&summary).unwrap().lines().count(),
        8001
    );
}

#[test]
fn plot_draws_the_phase_plane_of_a_time_optimal_job_and_sweeps_rank_by_limit_ratio() {
    let dir = tempfile::tempdir().unwrap();
    let job = format!(
        r#"{{"arm": {LIMITED_ARM}, "time": {{"law": "time-optimal", "grid": 300}},
        "sets": [{{"theta": [20, 60, 130, 170], "phi": [39, 51, 37, 38], "l": [1.0, 0.65, 0.9, 1.1]}}]}}"#
    );
    let path = write(dir.path(), "job.json", &job);
    let pics = dir.path().join("pics");
    let o = gnomon(&[
        "plot",
        "--job",
        path.to_str().unwrap(),
        "--out",
        pics.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(pics.join("phase_plane.png").is_file() && pics.join("time.svg").is_file());
    // Constant rate 1 rad/s under the limits: ranked by the worst ratio, descending.
    let arm = write(dir.path(), "arm.json", LIMITED_ARM);
    let out = dir.path().join("s.csv");
    let o = gnomon(&[
        "sweep",
        "--sets",
        "30",
        "--arm",
        arm.to_str().unwrap(),
        "--backend",
        "cpu",
        "--out",
        out.to_str().unwrap(),
        "--top",
        "3",
        "--by",
        "limit_ratio",
        "--desc",
        "--quiet",
        "--samples",
        "200",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(&out).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "limit_ratio").unwrap();
    let mut ratios: Vec<f64> = lines
        .map(|l| l.split(',').nth(col).unwrap().parse().unwrap())
        .collect();
    ratios.sort_by(|a, b| b.total_cmp(a));
    let text = String::from_utf8(o.stdout).unwrap();
    let printed: Vec<f64> = text
        .lines()
        .filter_map(|l| l.split_whitespace().last()?.parse().ok())
        .collect();
    assert_eq!(printed.len(), 3, "{text}");
    for (p, r) in printed.iter().zip(&ratios) {
        assert!((p - r).abs() <= 1e-6 * r, "{text}");
    }
}

#[test]
fn every_law_refuses_keys_and_flags_of_another() {
    // A job's via-times law took unknown keys where every other law refused them.
    use gnomon::io::Job;
    let set = r#"{"theta": [0, 50], "phi": [20, 35], "l": [0.7, 1.2], "times": [0, 1]}"#;
    for time in [
        r#"{"law": "via-times", "grid": 3}"#,
        r#"{"law": "constant-rate", "grid": 3}"#,
        r#"{"law": "time-optimal", "omega": 1}"#,
    ] {
        let e = Job::parse(&format!(r#"{{"time": {time}, "sets": [{set}]}}"#)).unwrap_err();
        assert!(e.to_string().contains("unknown field"), "{time}: {e}");
    }
    assert!(Job::parse(&format!(
        r#"{{"time": {{"law": "via-times"}}, "sets": [{set}]}}"#
    ))
    .is_ok());
    // Flags of another law: refused, naming the flag and the law.
    for (flags, needle) in [
        (
            &["--grid", "50"][..],
            "--grid belongs to the time-optimal law, not constant-rate",
        ),
        (
            &["--law", "time-optimal", "--omega", "2"][..],
            "--omega belongs to the constant-rate law, not time-optimal",
        ),
        (
            &["--start-rate", "1"][..],
            "--start-rate belongs to the time-optimal law",
        ),
        (
            &["--duration", "3", "--no-certify"][..],
            "--no-certify belongs to the time-optimal law, not rest-to-rest",
        ),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("s.csv");
        let mut args = vec![
            "sweep",
            "--sets",
            "10",
            "--backend",
            "cpu",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend(flags);
        let o = gnomon(&args);
        assert_eq!(o.status.code(), Some(2), "{flags:?}");
        assert!(stderr(&o).contains(needle), "{flags:?}: {}", stderr(&o));
        assert!(!out.exists());
    }
}

#[test]
fn ranking_by_a_flag_puts_true_first() {
    // A phi rate limit of 0.6 rad/s at the default 1 rad/s: some generated sets keep it and
    // some do not; ranked by within_limits, those that keep it come first (false ranked
    // first before, ascending).
    let dir = tempfile::tempdir().unwrap();
    let arm = write(
        dir.path(),
        "arm.json",
        r#"{"limits": {"velocity": [null, 0.6, null]}}"#,
    );
    let out = dir.path().join("s.csv");
    let o = gnomon(&[
        "sweep",
        "--sets",
        "200",
        "--seed",
        "5",
        "--samples",
        "100",
        "--backend",
        "cpu",
        "--arm",
        arm.to_str().unwrap(),
        "--top",
        "5",
        "--by",
        "within_limits",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(&out).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "within_limits").unwrap();
    let within = lines
        .filter(|l| l.split(',').nth(col) == Some("true"))
        .count();
    assert!(
        within > 0 && within < 200,
        "a mixed sweep: {within} of 200 within"
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    let shown: Vec<&str> = stdout.lines().skip(2).collect();
    assert_eq!(shown.len(), 5, "{stdout}");
    assert!(
        shown.iter().all(|l| l.trim_end().ends_with("true")),
        "{stdout}"
    );
}
