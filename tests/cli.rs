//! The command line as a user runs it: `paper`, `eval`, bad input (exit 2, one line, no file).

mod common;

use common::bin::*;

#[test]
fn paper_prints_the_summary_and_writes_samples() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("paper.csv");
    let o = gnomon(&["paper", "--out", out.to_str().unwrap(), "--samples", "101"]);
    assert!(o.status.success());
    let text = String::from_utf8(o.stdout).unwrap();
    for needle in [
        "via-points",
        "380.000",
        "l within reach",
        "yes",
        "peak |Q3|",
        "6.2832 s",
    ] {
        assert!(text.contains(needle), "missing {needle:?} in\n{text}");
    }
    let csv = std::fs::read_to_string(&out).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "set,t,theta,phi,l,theta_d,phi_d,l_d,theta_dd,phi_dd,l_dd,x,y,z,vx,vy,vz,ax,ay,az,jx,jy,jz,q1,q2,q3"
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 101);
    // First row: the first via-point (20 deg, 39 deg, 1.0 m) at t = 0; last row at T = 2 pi.
    assert_eq!(rows[0][2], 20f64.to_radians());
    assert!((rows[0][3] - 39f64.to_radians()).abs() < 1e-15);
    assert_eq!(rows[0][4], 1.0);
    assert!((rows[100][1] - 2.0 * std::f64::consts::PI).abs() < 1e-12);
}

const JOB: &str = r#"{
  "angles": "deg",
  "tangents": {"polar": "pchip", "radial": "makima"},
  "time": {"law": "rest-to-rest", "duration": 4.0},
  "samples": 50,
  "sets": [
    {"theta": [20, 60, 130], "phi": [39, 51, 37], "l": [1.0, 0.65, 0.9]},
    {"theta": [0, 90, 180, 270], "phi": [20, 30, 25, 35], "l": [0.8, 0.9, 1.0, 1.1]}
  ]
}"#;

#[test]
fn eval_writes_samples_and_summaries() {
    let dir = tempfile::tempdir().unwrap();
    let job = write(dir.path(), "job.json", JOB);
    let (out, sum) = (dir.path().join("s.csv"), dir.path().join("sum.csv"));
    let o = gnomon(&[
        "eval",
        "--job",
        job.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--summary",
        sum.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read_to_string(&out).unwrap().lines().count(),
        1 + 2 * 50
    );
    let s = std::fs::read_to_string(&sum).unwrap();
    let lines: Vec<&str> = s.lines().collect();
    assert_eq!(lines.len(), 3);
    assert!(lines[0].starts_with(
        "set,status,via_points,closed,degenerate_segments,duration,path_length,l_min,l_max"
    ));
    assert!(lines[1].starts_with("0,ok,3,false,0,4.0,"), "{}", lines[1]);
    assert!(lines[2].starts_with("1,ok,4,false,0,4.0,"), "{}", lines[2]);
}

#[test]
fn eval_summary_alone_writes_no_samples() {
    let dir = tempfile::tempdir().unwrap();
    let (code, err, _) = eval_summary(dir.path(), "job", JOB);
    assert_eq!(code, Some(0), "{err}");
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
}

fn assert_bad(job_text: &str, needles: &[&str]) {
    assert_bad_with(job_text, needles, &[]);
}

/// [`assert_bad`] with more flags (`--strict`).
fn assert_bad_with(job_text: &str, needles: &[&str], flags: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let job = write(dir.path(), "job.json", job_text);
    let out = dir.path().join("s.csv");
    let sum = dir.path().join("sum.csv");
    let o = gnomon(
        &[
            "eval",
            "--job",
            job.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--summary",
            sum.to_str().unwrap(),
        ]
        .iter()
        .chain(flags)
        .copied()
        .collect::<Vec<_>>(),
    );
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8(o.stderr).unwrap();
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    for n in needles {
        assert!(err.contains(n), "missing {n:?} in {err}");
    }
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left.len(), 1, "no output left behind: {left:?}");
}

#[test]
fn bad_via_point_names_set_point_and_value() {
    let job = r#"{"sets": [
        {"theta": [0, 10], "phi": [10, 20], "l": [1, 1]},
        {"theta": [0, 10, 20], "phi": [10, 95, 20], "l": [1, 1, 1]}]}"#;
    // All or nothing: the bad set is the one-line answer, nothing written.
    assert_bad_with(job, &["set 1", "via-point 1", "95"], &["--strict"]);
    // By default the good set is written and the bad one named.
    let dir = tempfile::tempdir().unwrap();
    let (code, err, table) = eval_summary(dir.path(), "job", job);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("1 of 2 sets invalid"), "{err}");
    assert!(err.contains("\n  set 1, via-point 1: phi = 95"), "{err}");
    assert_eq!(table.lines().count(), 3);
    assert!(
        table.lines().nth(2).unwrap().contains("phi-out-of-range"),
        "{table}"
    );
}

#[test]
fn theta_not_increasing_and_c2_under_phi_are_reported() {
    assert_bad(
        r#"{"sets": [{"theta": [0, 10, 10], "phi": [10, 20, 30], "l": [1, 1, 1]}]}"#,
        &["set 0", "via-point 2", "increase"],
    );
    assert_bad(
        r#"{"tangents": "natural", "sets": [{"theta": [0, 10, 20], "phi": [10, 20, 30], "l": [1, 1, 1]}]}"#,
        &["natural", "radial law `theta`"],
    );
}

#[test]
fn malformed_job_files_are_one_line_errors() {
    assert_bad(
        r#"{"sets": [], "tangent": "pchip"}"#,
        &["unknown field `tangent`"],
    );
    assert_bad(
        r#"{"sets": [{"theta": [0, 1], "phi": [1, 2], "l": [1, 1], "extra": 1}]}"#,
        &["unknown field `extra`"],
    );
    assert_bad(
        r#"{"tangents": "cubic", "sets": []}"#,
        &["unknown tangent rule `cubic`"],
    );
    assert_bad(r#"{"sets": [ {"theta": [0, 1] "#, &["line 1"]);
    assert_bad(
        r#"{"time": {"law": "constant-rate", "omega": -1}, "sets": []}"#,
        &["omega"],
    );
    assert_bad(
        r#"{"tangents": "clamped", "sets": [{"theta": [0, 10], "phi": [10, 20], "l": [1, 1], "polar_tangents": [1]}]}"#,
        &["clamped", "2 tangent"],
    );
}

#[test]
fn eval_without_outputs_prints_the_summary() {
    let dir = tempfile::tempdir().unwrap();
    let job = write(dir.path(), "job.json", JOB);
    let o = gnomon(&["eval", "--job", job.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0));
    let text = String::from_utf8(o.stdout).unwrap();
    // Two sets: a table with a header and one line each; the rest-to-rest law gives T = 4 s.
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 3, "{text}");
    assert!(
        lines[0].contains("energy/J") && lines[1].contains("4.0000"),
        "{text}"
    );
    // One set: the block `paper` prints.
    let one = JOB.replace(
        r#",
    {"theta": [0, 90, 180, 270], "phi": [20, 30, 25, 35], "l": [0.8, 0.9, 1.0, 1.1]}"#,
        "",
    );
    let job = write(dir.path(), "one.json", &one);
    let o = gnomon(&["eval", "--job", job.to_str().unwrap()]);
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(
        text.contains("summary:") && text.contains("4.0000 s"),
        "{text}"
    );
}

#[test]
fn unwritable_output_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let job = write(dir.path(), "job.json", JOB);
    let o = gnomon(&[
        "eval",
        "--job",
        job.to_str().unwrap(),
        "--summary",
        "/nonexistent-dir/s.csv",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(
        err.contains("/nonexistent-dir/s.csv") && err.contains("No such file"),
        "{err}"
    );
}

#[test]
fn bench_prints_every_row_as_json() {
    let o = gnomon(&[
        "bench",
        "--sets",
        "20",
        "--samples",
        "50",
        "--cpu-only",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows: serde_json::Value = serde_json::from_slice(&o.stdout).expect("stdout is JSON");
    let rows = rows.as_array().unwrap();
    let paths: Vec<&str> = rows.iter().map(|r| r["path"].as_str().unwrap()).collect();
    assert_eq!(
        paths,
        [
            "cpu plan, all threads",
            "cpu summary, 1 thread",
            "cpu summary, all threads",
            "cpu dense, all threads",
            "cpu dense, 1 thread"
        ]
    );
    // The planning row also gives sets/s: samples/s over the samples a set has.
    let plan = &rows[0];
    let ratio = plan["samples_per_s"].as_f64().unwrap() / plan["sets_per_s"].as_f64().unwrap();
    assert!((ratio - 50.0).abs() < 1e-9, "{ratio}");
    for r in rows {
        assert_eq!(
            (r["sets"].as_u64(), r["samples"].as_u64()),
            (Some(20), Some(50))
        );
        assert!(r["samples_per_s"].as_f64().unwrap() > 0.0 && r["backend"] == "cpu");
    }
}

#[test]
fn dense_output_in_f32_is_the_f64_output_rounded() {
    let dir = tempfile::tempdir().unwrap();
    let job = write(
        dir.path(),
        "j.json",
        r#"{"samples": 300, "sets": [{"theta": [20, 60, 130, 170], "phi": [39, 51, 37, 38], "l": [1.0, 0.65, 0.9, 1.1]}]}"#,
    );
    let run = |name: &str, precision: &str| {
        let out = dir.path().join(name);
        let o = gnomon(&[
            "eval",
            "--job",
            job.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--precision",
            precision,
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        out
    };
    let read = |p: &std::path::Path| -> Vec<Vec<String>> {
        std::fs::read_to_string(p)
            .unwrap()
            .lines()
            .map(|l| l.split(',').map(String::from).collect())
            .collect()
    };
    let (wide, narrow) = (read(&run("d64.csv", "f64")), read(&run("d32.csv", "f32")));
    assert_eq!(wide[0], narrow[0]);
    for (w, n) in wide[1..].iter().zip(&narrow[1..]) {
        assert_eq!(w[0], n[0]);
        for (a, b) in w[1..].iter().zip(&n[1..]) {
            let want = a.parse::<f64>().unwrap() as f32;
            assert_eq!(b.parse::<f32>().unwrap(), want, "{a} -> {b}");
        }
    }
    // A .npy row is 8 + 25 x 4 bytes instead of 8 + 25 x 8 (plus the same header).
    let size = |p: std::path::PathBuf| std::fs::metadata(p).unwrap().len();
    let (s64, s32) = (size(run("d64.npy", "f64")), size(run("d32.npy", "f32")));
    assert_eq!(s64 - s32, 300 * 25 * 4);
}

/// `n` valid sets (degrees), as the body of a `sets` array; set `k` is told apart by its
/// middle via-point.
fn many_sets(n: usize) -> Vec<String> {
    (0..n)
        .map(|k| {
            format!(
                r#"{{"theta": [0, {}, 90], "phi": [30, 35, 40], "l": [0.9, 1.0, 0.95]}}"#,
                30 + k % 29
            )
        })
        .collect()
}

/// `eval --summary` of `text`: the exit status, stderr, and the summary (empty when absent).
fn eval_summary(dir: &std::path::Path, name: &str, text: &str) -> (Option<i32>, String, String) {
    let job = write(dir, &format!("{name}.json"), text);
    let sum = dir.join(format!("{name}.csv"));
    let o = gnomon(&[
        "eval",
        "--job",
        job.to_str().unwrap(),
        "--summary",
        sum.to_str().unwrap(),
    ]);
    let table = std::fs::read_to_string(&sum).unwrap_or_default();
    (o.status.code(), stderr(&o), table)
}

#[test]
fn a_long_job_is_evaluated_in_order_and_a_field_after_its_sets_counts() {
    // 5,000 sets: several chunks, read and planned while earlier ones are evaluated.
    let sets = many_sets(5000).join(",\n");
    let dir = tempfile::tempdir().unwrap();
    let (code, err, before) = eval_summary(
        dir.path(),
        "before",
        &format!(r#"{{"samples": 20, "radial": "theta", "sets": [{sets}]}}"#),
    );
    assert_eq!(code, Some(0), "{err}");
    let column: Vec<u64> = before
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(column, (0..5000).collect::<Vec<u64>>());
    // The same method after `sets`: the chunks were planned without it, so the job is run
    // again with it, and the table is the same.
    let (code, err, after) = eval_summary(
        dir.path(),
        "after",
        &format!(r#"{{"sets": [{sets}], "samples": 20, "radial": "theta"}}"#),
    );
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(after, before);
    assert_eq!(err.matches("gnomon: CPU reference").count(), 1, "{err}");
    // And the field matters: without it the radial law is phi's.
    let (_, _, default_law) = eval_summary(
        dir.path(),
        "default",
        &format!(r#"{{"samples": 20, "sets": [{sets}]}}"#),
    );
    assert_ne!(default_law, before);
}

#[test]
fn a_fault_at_the_end_of_a_job_of_good_sets_leaves_no_samples_behind() {
    // Every set before the fault is good, and planned and evaluated while the file is read:
    // the dense samples and the summary table must still not be committed.
    for count in [10, 3000] {
        let mut sets = many_sets(count);
        sets.push(r#"{"theta": [0, 1], "phi": [1, 2]}"#.into());
        let text = format!(r#"{{"samples": 20, "sets": [{}]}}"#, sets.join(",\n"));
        assert_bad(
            &text,
            &["missing field `l`", &format!("line {}", sets.len())],
        );
    }
}

#[test]
fn a_fault_late_in_a_long_job_is_the_one_line_answer() {
    let mut sets = many_sets(5000);
    // Set 4,000: a polar angle past the horizontal (bad input, found when planned).
    sets[4000] = r#"{"theta": [0, 10, 20], "phi": [10, 95, 20], "l": [1, 1, 1]}"#.into();
    let bad_point = format!(r#"{{"samples": 20, "sets": [{}]}}"#, sets.join(",\n"));
    // A set without `l` after it: a fault of the file, reported (with its line) before the
    // bad via-point, although the sets before it were evaluated while it was being read.
    sets.push(r#"{"theta": [0, 1], "phi": [1, 2]}"#.into());
    let bad_file = format!(r#"{{"samples": 20, "sets": [{}]}}"#, sets.join(",\n"));
    let line = format!("line {}", sets.len());
    assert_bad(&bad_file, &["missing field `l`", &line]);
    let dir = tempfile::tempdir().unwrap();
    // The bad set alone: every other row, and the bad one's status.
    let (code, err, table) = eval_summary(dir.path(), "kept", &bad_point);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("1 of 5000 sets invalid"), "{err}");
    assert_eq!(table.lines().count(), 5001);
    std::fs::remove_file(dir.path().join("kept.csv")).unwrap();
    std::fs::remove_file(dir.path().join("kept.json")).unwrap();
    for (name, text, needle) in [
        ("point", &bad_point, "set 4000, via-point 1: phi = 95"),
        ("file", &bad_file, "missing field `l`"),
    ] {
        let strict = write(dir.path(), &format!("{name}.json"), text);
        let sum = dir.path().join(format!("{name}.csv"));
        let o = eval_files(&strict, None, Some(&sum), &["--strict"]);
        let (code, err) = (o.status.code(), stderr(&o));
        let table = std::fs::read_to_string(&sum).unwrap_or_default();
        assert_eq!(code, Some(2), "{err}");
        // The last line is the error (a bad set found after the file was read follows the
        // line that says which backend runs, as it did when the file was read first).
        assert!(err.trim().lines().last().unwrap().contains(needle), "{err}");
        assert!(table.is_empty(), "no summary is left behind");
    }
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(left.len(), 2, "only the two job files: {left:?}");
}

/// `gnomon optimize`: the written job evaluates, through `gnomon eval`, to exactly the summary
/// it wrote; a set that cannot start keeps its via-points and says why; bad input is an error.
#[test]
fn optimize_writes_a_job_that_evaluates_to_its_summary() {
    let dir = tempfile::tempdir().unwrap();
    let job = write(
        dir.path(),
        "j.json",
        r#"{"angles": "deg", "samples": 400, "sets": [
            {"theta": [20, 60, 130, 170, 225, 280, 335, 380], "phi": [39, 51, 37, 38, 28, 45, 36, 39],
             "l": [1.0, 0.65, 0.9, 1.1, 1.3, 1.1, 0.8, 1.0]},
            {"theta": [0, 60, 120], "phi": [10, 20, 30], "l": [1.0, 1.35, 1.0]}]}"#,
    );
    let (out, summary, report) = (
        dir.path().join("o.json"),
        dir.path().join("s.csv"),
        dir.path().join("r.csv"),
    );
    let o = gnomon(&[
        "optimize",
        "--job",
        job.to_str().unwrap(),
        "--minimize",
        "energy,rms_q2:0.1",
        "--out",
        out.to_str().unwrap(),
        "--summary",
        summary.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
        "--phi-step",
        "8",
        "--l-step",
        "0.1",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let printed = String::from_utf8_lossy(&o.stdout);
    assert!(
        printed.contains("set 0: converged") || printed.contains("set 0: iteration-limit"),
        "{printed}"
    );
    assert!(
        printed.contains("set 1: infeasible-start") && printed.contains("outside the reach"),
        "{printed}"
    );
    let again = dir.path().join("s2.csv");
    let e = eval_files(&out, None, Some(&again), &[]);
    assert!(e.status.success(), "{}", stderr(&e));
    assert_eq!(
        std::fs::read(&summary).unwrap(),
        std::fs::read(&again).unwrap()
    );
    let rows: Vec<String> = std::fs::read_to_string(&report)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    assert_eq!(rows.len(), 3);
    let before: f64 = rows[1].split(',').nth(2).unwrap().parse().unwrap();
    let after: f64 = rows[1].split(',').nth(3).unwrap().parse().unwrap();
    assert!(after < 0.6 * before, "{before} -> {after}");
    // The set that could not start is written as it was.
    let written = gnomon::io::Job::read(&out).unwrap();
    assert_eq!(written.sets[1].l, vec![1.0, 1.35, 1.0]);
    // Bad input: an unknown field, listing the known ones; nothing written.
    let bad_out = dir.path().join("bad.json");
    let o = gnomon(&[
        "optimize",
        "--job",
        job.to_str().unwrap(),
        "--minimize",
        "energie",
        "--out",
        bad_out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("unknown gradient field `energie`") && stderr(&o).contains("energy"),
        "{}",
        stderr(&o)
    );
    assert!(!bad_out.exists());
}

/// `optimize --fix`: held coordinates come out as they went in (in the job's own unit), the
/// others move and the energy falls; a bad list is refused, naming it, with nothing written.
#[test]
fn optimize_holds_what_fix_names() {
    let dir = tempfile::tempdir().unwrap();
    let job = write(
        dir.path(),
        "j.json",
        r#"{"angles": "deg", "samples": 300, "sets": [
            {"theta": [20, 60, 130, 170, 225, 280, 335, 380], "phi": [39, 51, 37, 38, 28, 45, 36, 39],
             "l": [1.0, 0.65, 0.9, 1.1, 1.3, 1.1, 0.8, 1.0]}]}"#,
    );
    let (out, report) = (dir.path().join("o.json"), dir.path().join("r.csv"));
    let run = |fix: &str, out: &std::path::Path| {
        gnomon(&[
            "optimize",
            "--job",
            job.to_str().unwrap(),
            "--minimize",
            "energy",
            "--out",
            out.to_str().unwrap(),
            "--report",
            report.to_str().unwrap(),
            "--phi-step",
            "8",
            "--l-step",
            "0.1",
            "--fix",
            fix,
            "--quiet",
        ])
    };
    let o = run("3,5:phi,2:theta+l", &out);
    assert!(o.status.success(), "{}", stderr(&o));
    let start = gnomon::io::Job::read(&job).unwrap();
    let done = gnomon::io::Job::read(&out).unwrap();
    let (a, b) = (&start.sets[0], &done.sets[0]);
    assert_eq!(
        (b.theta[3], b.phi[3], b.l[3]),
        (a.theta[3], a.phi[3], a.l[3])
    );
    assert_eq!(b.phi[5], a.phi[5]);
    assert_eq!((b.theta[2], b.l[2]), (a.theta[2], a.l[2]));
    assert!(
        b.l[5] != a.l[5] && b.phi[2] != a.phi[2] && b.theta[4] != a.theta[4],
        "{b:?}"
    );
    let rows = std::fs::read_to_string(&report).unwrap();
    let fields: Vec<&str> = rows.lines().nth(1).unwrap().split(',').collect();
    let (before, after): (f64, f64) = (fields[2].parse().unwrap(), fields[3].parse().unwrap());
    assert!(after < 0.8 * before, "{before} -> {after}");
    let bad = dir.path().join("bad.json");
    let o = run("4:psi", &bad);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--fix") && stderr(&o).contains("psi"),
        "{}",
        stderr(&o)
    );
    assert!(!bad.exists());
}

/// `gnomon jacobians`: one row per set, sample and via-point; at t = 0 the motion is at the
/// first via-point, so d(theta, phi, l)/d(its coordinates) is the identity, dx/dtheta_0 = -y
/// and dy/dtheta_0 = x (a turn about z0), and no other via-point moves q or P there (Q, which
/// takes the tangents, does).
#[test]
fn jacobians_writes_one_row_per_sample_and_via_point() {
    let dir = tempfile::tempdir().unwrap();
    let job = write(
        dir.path(),
        "j.json",
        r#"{"angles": "deg", "samples": 40, "sets": [
            {"theta": [0, 50, 120, 150], "phi": [20, 35, 30, 10], "l": [0.7, 1.2, 0.9, 1.0]}]}"#,
    );
    let out = dir.path().join("j.csv");
    let o = gnomon(&[
        "jacobians",
        "--job",
        job.to_str().unwrap(),
        "--sets",
        "0",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 40 * 4);
    let first = &rows[0];
    assert_eq!(
        &first[3..12],
        &[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    );
    let (phi, l) = (20f64.to_radians(), 0.7);
    let (x, y) = (l * phi.sin(), 0.0);
    assert!(
        (first[12] + y).abs() < 1e-12 && (first[15] - x).abs() < 1e-12,
        "{first:?}"
    );
    for r in &rows[1..4] {
        assert!(r[3..21].iter().all(|&v| v.abs() < 1e-12), "{r:?}");
    }
    // pchip's end slope at via-point 0 reads the secants to via-points 1 and 2, not 3.
    assert!(
        rows[1][21..].iter().any(|&v| v.abs() > 1e-3),
        "{:?}",
        rows[1]
    );
    assert!(rows[3][3..].iter().all(|&v| v == 0.0), "{:?}", rows[3]);
    let o = gnomon(&[
        "jacobians",
        "--job",
        job.to_str().unwrap(),
        "--sets",
        "3",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("set 3"), "{}", stderr(&o));
}

/// `.mcap` takes dense samples (python/tests/test_robot.py reads them back as ROS 2 messages)
/// and refuses summaries, leaving no file.
#[test]
fn mcap_holds_trajectories_not_summaries() {
    let dir = tempfile::tempdir().unwrap();
    let job = write(
        dir.path(),
        "j.json",
        r#"{"samples": 30, "sets": [{"theta": [0, 1, 2], "phi": [0.3, 0.5, 0.4], "l": [1.0, 1.1, 0.9]}]}"#,
    );
    let out = dir.path().join("t.mcap");
    let o = eval_files(&job, Some(&out), None, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(&out).unwrap();
    assert_eq!(&bytes[..8], b"\x89MCAP0\r\n", "the MCAP magic");
    let summary = dir.path().join("s.mcap");
    let o = eval_files(&job, None, Some(&summary), &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("trajectories"), "{}", stderr(&o));
    assert!(!summary.exists());
}

/// A sweep's --out is its summary table: an .mcap there is refused with the flag that writes
/// trajectories, which needs --top; a start past what a ROS 2 stamp holds is refused.
#[test]
fn a_sweeps_trajectories_have_their_own_flag() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&str, &[&str], &str); 3] = [
        ("s.mcap", &["--top", "2"], "--trajectories"),
        ("s.csv", &["--trajectories", "b.mcap"], "--top"),
        (
            "s.csv",
            &[
                "--top",
                "2",
                "--trajectories",
                "b.mcap",
                "--start-time",
                "2200000000",
            ],
            "2038",
        ),
    ];
    for (out, extra, said) in cases {
        let o = command()
            .args(["sweep", "--sets", "5", "--backend", "cpu", "--out", out])
            .args(extra)
            .current_dir(dir.path())
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{extra:?}");
        assert!(stderr(&o).contains(said), "{extra:?}: {}", stderr(&o));
        assert!(!dir.path().join(out).exists() && !dir.path().join("b.mcap").exists());
    }
}
