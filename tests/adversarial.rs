//! The defects an adversarial user found, each kept out by a test: wrong or missing values,
//! leftovers, inputs that must be refused, and messages that must say what is wrong.

mod common;

use common::bin::*;
use std::path::Path;
use std::process::{Command, Output};

/// `gnomon eval --job job --out out --backend backend`, started (stderr captured).
fn spawn_eval(job: &Path, out: &Path, backend: &str) -> std::process::Child {
    command()
        .args([
            "eval",
            "--job",
            job.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--backend",
            backend,
        ])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

/// `gnomon sweep --input input --out out` on the CPU.
fn sweep_file(input: &Path, out: &Path) -> Output {
    gnomon(&[
        "sweep",
        "--input",
        input.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "cpu",
    ])
}

/// Files left in `dir` whose name starts with `.gnomon-` (temporaries).
fn leftovers(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".gnomon-"))
        .collect()
}

/// Exit 2, one line on stderr holding every needle.
fn assert_refused(o: &Output, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    for n in needles {
        assert!(err.contains(n), "missing {n:?} in {err}");
    }
}

const SET: &str = r#"{"theta": [0, 50, 120], "phi": [20, 35, 30], "l": [0.7, 1.2, 0.9]}"#;

fn job(extra: &str) -> String {
    format!(r#"{{{extra} "samples": 50, "sets": [{SET}]}}"#)
}

#[test]
fn invalid_rows_have_missing_floats_not_zeros() {
    let dir = tempfile::tempdir().unwrap();
    // Set 1 has phi = 95 deg: phi-out-of-range.
    let table = write(
        dir.path(),
        "v.csv",
        "set,theta,phi,l\n0,0,20,0.7\n0,50,35,1.2\n1,0,20,0.7\n1,50,95,1.2\n",
    );
    for ext in ["csv", "parquet", "npy"] {
        let out = dir.path().join(format!("s.{ext}"));
        let o = gnomon(&[
            "sweep",
            "--input",
            table.to_str().unwrap(),
            "--backend",
            "cpu",
            "--samples",
            "20",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        match ext {
            "csv" => {
                let text = std::fs::read_to_string(&out).unwrap();
                let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
                let row: Vec<&str> = text.lines().nth(2).unwrap().split(',').collect();
                assert_eq!(row[1], "phi-out-of-range");
                let energy = header.iter().position(|h| *h == "energy").unwrap();
                let duration = header.iter().position(|h| *h == "duration").unwrap();
                assert_eq!((row[energy], row[duration]), ("", ""), "{text}");
            }
            "parquet" => {
                use arrow_array::{cast::AsArray, Array};
                let f = std::fs::File::open(&out).unwrap();
                let mut r =
                    parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(f)
                        .unwrap()
                        .build()
                        .unwrap();
                let b = r.next().unwrap().unwrap();
                let e = b.column_by_name("energy").unwrap();
                let e = e.as_primitive::<arrow_array::types::Float64Type>();
                assert!(!e.is_null(0) && e.value(0) > 0.0);
                assert!(e.is_null(1), "an invalid row's energy is null");
            }
            _ => {
                // Structured array: the energy field of row 1 is NaN.
                let bytes = std::fs::read(&out).unwrap();
                let text = String::from_utf8_lossy(&bytes[..bytes.len().min(1000)]).into_owned();
                assert!(text.contains("'energy'"), "{text}");
                // Row 1 ends the file; after its energy (f8) come six joint peaks (f8),
                // within_limits (b1), limit_ratio (f8), binding_code (u1), the three
                // penalties (f8) and error_bound (f8): 90 bytes.
                let end = bytes.len() - 90;
                let energy: [u8; 8] = bytes[end - 8..end].try_into().unwrap();
                assert!(f64::from_le_bytes(energy).is_nan());
                assert_eq!(bytes[bytes.len() - 33], 0, "no binding limit");
                let at = |k: usize| -> f64 {
                    let end = bytes.len() - 8 * k;
                    f64::from_le_bytes(bytes[end - 8..end].try_into().unwrap())
                };
                assert!(at(1).is_nan(), "an invalid row's penalty is NaN");
                assert!(at(0).is_nan(), "an invalid row has no error bound");
            }
        }
    }
}

#[test]
fn the_same_file_twice_is_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let j = write(dir.path(), "j.json", &job(""));
    let x = dir.path().join("x.csv");
    let o = gnomon(&[
        "eval",
        "--job",
        j.to_str().unwrap(),
        "--out",
        x.to_str().unwrap(),
        "--summary",
        x.to_str().unwrap(),
    ]);
    assert_refused(&o, &["--summary", "one file"]);
    assert!(!x.exists());
    // An output over the job itself, spelled differently.
    let jc = write(dir.path(), "j.csv", &job(""));
    let same = dir.path().join(".").join("j.csv");
    let o = gnomon(&[
        "eval",
        "--job",
        jc.to_str().unwrap(),
        "--summary",
        same.to_str().unwrap(),
    ]);
    assert_refused(&o, &["--job", "one file"]);
    assert_eq!(
        std::fs::read_to_string(&jc).unwrap(),
        job(""),
        "the job is untouched"
    );
    // A sweep over its own input table.
    let t = write(
        dir.path(),
        "t.csv",
        "set,theta,phi,l\n0,0,20,0.7\n0,50,35,1.2\n",
    );
    let o = sweep_file(&t, &t);
    assert_refused(&o, &["--input", "one file"]);
    assert!(std::fs::read_to_string(&t)
        .unwrap()
        .starts_with("set,theta"));
}

#[test]
fn interleaved_set_ids_are_an_error_naming_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let t = write(
        dir.path(),
        "t.csv",
        "set,theta,phi,l\n0,0,20,0.7\n1,0,20,0.7\n0,50,35,1.2\n1,50,35,1.2\n",
    );
    let out = dir.path().join("s.csv");
    let o = sweep_file(&t, &out);
    assert_refused(&o, &["line 4", "set 0 appears again"]);
    assert!(!out.exists());
}

/// A sweep stopped after one chunk, its partial file edited, then resumed.
fn resume_with(edit: impl Fn(&str) -> String) -> Output {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s.csv");
    let base = [
        "sweep",
        "--sets",
        "200",
        "--seed",
        "3",
        "--samples",
        "20",
        "--backend",
        "cpu",
        "--chunk",
        "97",
    ];
    let mut args = base.to_vec();
    args.extend(["--stop-after-chunks", "1", "--out", out.to_str().unwrap()]);
    let o = gnomon(&args);
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    let partial = dir.path().join("s.csv.partial.csv");
    let text = std::fs::read_to_string(&partial).unwrap();
    std::fs::write(&partial, edit(&text)).unwrap();
    let mut args = base.to_vec();
    args.extend(["--resume", "--out", out.to_str().unwrap()]);
    let o = gnomon(&args);
    if o.status.success() {
        // Only the 103 sets of this run count in the rate line.
        assert!(
            stderr(&o).contains("103 sets in") && stderr(&o).contains("97 kept"),
            "{}",
            stderr(&o)
        );
    } else {
        assert!(!out.exists());
    }
    o
}

/// Exit 2; the last line of stderr (after the backend line a sweep prints) holds the needles.
fn assert_refused_last(o: &Output, needles: &[&str]) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    let last = err.trim().lines().last().unwrap_or_default();
    for n in needles {
        assert!(last.contains(n), "missing {n:?} in {err}");
    }
}

#[test]
fn resume_checks_every_row_of_the_partial_file() {
    assert!(resume_with(str::to_string).status.success());
    // A NaN duration in an ok row.
    let o = resume_with(|t| {
        let mut lines: Vec<String> = t.lines().map(str::to_string).collect();
        let mut f: Vec<String> = lines[5].split(',').map(str::to_string).collect();
        f[5] = "NaN".into();
        lines[5] = f.join(",");
        lines.join("\n") + "\n"
    });
    assert_refused_last(&o, &["line 6", "duration = `NaN`"]);
    // A status gnomon never writes.
    let o = resume_with(|t| t.replacen(",ok,", ",bogus-status,", 1));
    assert_refused_last(&o, &["bogus-status"]);
    // A row of another set: the message names plain set numbers.
    let o = resume_with(|t| {
        let mut lines: Vec<String> = t.lines().map(str::to_string).collect();
        lines.remove(50);
        lines.join("\n") + "\n"
    });
    assert_refused_last(&o, &["row 50 is for set 50, this sweep expects set 49"]);
}

#[test]
fn sweeps_whose_every_row_would_be_invalid_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s.csv");
    let o = out.to_str().unwrap();
    for (args, needle) in [
        (vec!["--via", "0"], "--via"),
        (vec!["--via", "1"], "--via"),
        (vec!["--theta-step", "0:0"], "--theta-step"),
        (vec!["--phi", "10:95"], "--phi"),
        (vec!["--tangents", "natural"], "--radial theta"),
        (
            vec!["--tangents", "periodic", "--radial", "theta"],
            "--closed",
        ),
        (vec!["--tangents", "given"], "job file"),
        (vec!["--tangents", "clamped"], "job file"),
    ] {
        let mut a = vec!["sweep", "--sets", "10", "--backend", "cpu", "--out", o];
        a.extend(&args);
        assert_refused(&gnomon(&a), &[needle]);
        assert!(!out.exists() && !dir.path().join("s.csv.partial.csv").exists());
    }
    let j = write(dir.path(), "j.json", r#"{"sets": []}"#);
    assert_refused(
        &gnomon(&["eval", "--job", j.to_str().unwrap()]),
        &["`sets` is empty"],
    );
}

#[test]
fn every_arm_field_is_optional_and_inertias_follow_the_masses() {
    use gnomon::io::Job;
    let j = Job::parse(&job(r#""arm": {"guide": {"mass": 3}},"#)).unwrap();
    // Solid cylinder, r = 0.02 m, length l2 = 0.65 m: 3 (3 r^2 + l^2) / 12 and 3 r^2 / 2.
    assert!((j.arm.guide.ixx - 3.0 * (3.0 * 0.0004 + 0.4225) / 12.0).abs() < 1e-15);
    assert!((j.arm.guide.izz - 3.0 * 0.0004 / 2.0).abs() < 1e-15);
    assert_eq!(j.arm.slider, gnomon::Arm::default().slider);
    // A longer guide keeps its default mass and gets the inertia of its new length.
    let j = Job::parse(&job(r#""arm": {"l2": 1.0, "slider": {"radius": 0.03}},"#)).unwrap();
    assert!((j.arm.guide.iyy - 1.2 * (3.0 * 0.0004 + 1.0) / 12.0).abs() < 1e-15);
    assert!((j.arm.slider.izz - 0.9 * 0.0009 / 2.0).abs() < 1e-15);
    // A given inertia wins; an unknown field is still an error.
    let j = Job::parse(&job(r#""arm": {"column": {"izz": 0.5}},"#)).unwrap();
    assert_eq!(j.arm.column.izz, 0.5);
    let e = Job::parse(&job(r#""arm": {"guide": {"masss": 3}},"#)).unwrap_err();
    assert!(matches!(e, gnomon::io::job::JobError::Json(_)) && e.to_string().contains("masss"));
}

#[test]
fn messages_say_what_is_wrong_in_the_input_s_terms() {
    let dir = tempfile::tempdir().unwrap();
    let run = |text: &str| {
        let j = write(dir.path(), "j.json", text);
        gnomon(&["eval", "--job", j.to_str().unwrap()])
    };
    assert_refused(
        &run(&job(r#""tangents": {"polar": "pchip"},"#)),
        &["`radial` is missing"],
    );
    assert_refused(&run("[1, 2]"), &["a job file is one JSON object"]);
    let with = |set: &str| format!(r#"{{"sets": [{set}]}}"#);
    assert_refused(
        &run(&with(
            r#"{"theta": [0, 50], "phi": [20, 35], "l": [1, 1], "polar_tangents": [0, 0]}"#,
        )),
        &["polar_tangents are given", "`pchip` does not use them"],
    );
    assert_refused(
        &run(&with(r#"{"theta": [10, 5], "phi": [20, 35], "l": [1, 1]}"#)),
        &["theta = 5 deg", "previous 10 deg"],
    );
    let o = run(&with(
        r#"{"theta": [0, 5], "phi": [20, 1e308], "l": [1, 1]}"#,
    ));
    assert_refused(&o, &["phi = 1e308 deg"]);
    assert!(stderr(&o).len() < 200, "{}", stderr(&o));
    let o = run(&job(
        r#""time": {"law": "constant-rate", "omega": 1e-300},"#,
    ));
    assert_refused(&o, &["duration", "omega"]);
    assert!(!stderr(&o).contains("NaN"));
    // pi/2 - 1 ulp: refused by the one validation both backends share.
    let o = run(
        r#"{"angles": "rad", "sets": [{"theta": [0, 1], "phi": [0.1, 1.5707963267948963], "l": [1, 1]}]}"#,
    );
    assert_refused(&o, &["via-point 1", "f32"]);
    let via = gnomon::ViaPoints::new(
        vec![0.0, 1.0],
        vec![0.1, gnomon::via::PHI_MAX],
        vec![1.0, 1.0],
    );
    assert!(via.is_ok(), "the largest accepted phi is accepted");
    const { assert!(gnomon::via::PHI_MAX < std::f64::consts::FRAC_PI_2) };
    assert!(f64::from((gnomon::via::PHI_MAX as f32).next_up()) > std::f64::consts::FRAC_PI_2);
}

#[test]
fn eval_streams_a_long_set_in_bounded_memory_on_both_backends() {
    let dir = tempfile::tempdir().unwrap();
    let j = write(
        dir.path(),
        "j.json",
        &format!(r#"{{"samples": 2000000, "sets": [{SET}]}}"#),
    );
    for backend in ["cpu", "gpu"] {
        if backend == "gpu" && common::skip_without_gpu() {
            continue;
        }
        let out = dir.path().join(format!("d-{backend}.npy"));
        #[allow(clippy::zombie_processes)] // reaped by wait4 below, which also gives its peak RSS
        let child = spawn_eval(&j, &out, backend);
        let (mut status, mut usage) = (0, unsafe { std::mem::zeroed::<libc::rusage>() });
        let pid = libc::pid_t::try_from(child.id()).expect("a pid fits pid_t");
        assert_eq!(unsafe { libc::wait4(pid, &mut status, 0, &mut usage) }, pid);
        assert_eq!(libc::WEXITSTATUS(status), 0, "{backend}");
        // 2e6 rows of 26 f64 are 416 MB of file; the process holds a bounded window of them
        // (the GPU's 335,544-sample cap per set is gone: it streams in chunk-sized windows).
        let peak_mb = usage.ru_maxrss as f64 / 1024.0;
        eprintln!("{backend}: peak RSS {peak_mb:.0} MB for one set of 2e6 samples");
        assert!(peak_mb < 200.0, "{backend}: peak RSS {peak_mb:.0} MB");
        assert_eq!(
            std::fs::metadata(&out).unwrap().len() / 1_000_000,
            416,
            "{backend}"
        );
        assert!(leftovers(dir.path()).is_empty());
        std::fs::remove_file(&out).unwrap();
    }
}

#[test]
fn signals_during_eval_remove_every_temporary() {
    for (signal, ext) in [("INT", "csv"), ("TERM", "npz"), ("TERM", "npy")] {
        let dir = tempfile::tempdir().unwrap();
        let j = write(
            dir.path(),
            "j.json",
            &format!(r#"{{"samples": 20000000, "sets": [{SET}]}}"#),
        );
        let out = dir.path().join(format!("d.{ext}"));
        let child = spawn_eval(&j, &out, "cpu");
        // Wait until the temporary exists, then signal.
        let t0 = std::time::Instant::now();
        while leftovers(dir.path()).is_empty() && t0.elapsed().as_secs() < 20 {
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        assert!(!leftovers(dir.path()).is_empty(), "no temporary appeared");
        std::thread::sleep(std::time::Duration::from_millis(300));
        Command::new("kill")
            .args([&format!("-{signal}"), &child.id().to_string()])
            .status()
            .unwrap();
        let o = child.wait_with_output().unwrap();
        assert_eq!(o.status.code(), Some(130), "{signal}: {}", stderr(&o));
        assert!(
            leftovers(dir.path()).is_empty(),
            "{signal} {ext}: {:?}",
            leftovers(dir.path())
        );
        assert!(!out.exists());
    }
}
