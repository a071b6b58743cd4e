//! Sweeps as a user runs them: generated sets are a pure function of (seed, index), shards
//! concatenate to the single run, an interrupted sweep resumes to the same file, formats read
//! back, bad sets and bad files are reported, and the pictures are drawn.

mod common;

use common::bin::*;
use gnomon::generate::Generator;
use gnomon::Arm;
use std::path::{Path, PathBuf};
use std::process::Command;

fn sweep(dir: &Path, out: &str, extra: &[&str]) -> (std::process::Output, PathBuf) {
    let path = dir.join(out);
    let mut args = vec![
        "sweep",
        "--sets",
        "500",
        "--seed",
        "7",
        "--samples",
        "64",
        "--backend",
        "cpu",
        "--chunk",
        "64",
    ];
    args.extend_from_slice(extra);
    args.extend_from_slice(&["--out", path.to_str().unwrap()]);
    (gnomon(&args), path)
}

fn rows(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(str::to_string)
        .collect()
}

#[test]
fn generated_sets_are_a_pure_function_of_seed_and_index() {
    let arm = Arm::default();
    let g = Generator::new(5, 8, &arm);
    assert_eq!(g.set(123).unwrap(), g.set(123).unwrap());
    assert_ne!(g.set(123).unwrap(), g.set(124).unwrap());
    assert_ne!(
        g.set(123).unwrap(),
        Generator::new(6, 8, &arm).set(123).unwrap()
    );
    // Inside the reach by default, theta steps in 20..70 deg.
    let v = g.set(9).unwrap();
    assert!(v.l().iter().all(|&l| (0.65..=1.3).contains(&l)));
    assert!(v
        .theta()
        .windows(2)
        .all(|w| (20f64.to_radians()..=70f64.to_radians()).contains(&(w[1] - w[0]))));
    let closed = Generator { closed: true, ..g };
    assert!(closed.set(3).unwrap().is_closed());
}

#[test]
fn shards_concatenated_equal_the_single_run_row_for_row() {
    let dir = tempfile::tempdir().unwrap();
    let (o, all) = sweep(dir.path(), "all.csv", &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let single = rows(&all);
    assert_eq!(single.len(), 500);
    let mut merged = vec![];
    for k in 0..3 {
        let shard = format!("{k}/3");
        let (o, p) = sweep(dir.path(), &format!("shard{k}.csv"), &["--shard", &shard]);
        assert!(o.status.success());
        let r = rows(&p);
        assert!(r
            .iter()
            .all(|row| row.split(',').next().unwrap().parse::<u64>().unwrap() % 3 == k));
        merged.extend(r);
    }
    merged.sort_by_key(|r| r.split(',').next().unwrap().parse::<u64>().unwrap());
    assert_eq!(merged, single);
}

#[test]
fn an_interrupted_sweep_resumes_to_the_same_output() {
    let dir = tempfile::tempdir().unwrap();
    let (_, whole) = sweep(dir.path(), "whole.csv", &[]);
    // Stop after 3 chunks (192 sets): no output file, a partial with exactly those rows.
    let (o, out) = sweep(dir.path(), "cut.csv", &["--stop-after-chunks", "3"]);
    assert_eq!(o.status.code(), Some(130));
    assert!(
        !out.exists(),
        "an interrupted sweep leaves no file that looks complete"
    );
    let partial = gnomon::sweep::partial_path(&out);
    assert_eq!(rows(&partial).len(), 192);
    // A kill mid-write leaves a torn last line: resume drops it.
    use std::io::Write;
    std::fs::OpenOptions::new()
        .append(true)
        .open(&partial)
        .unwrap()
        .write_all(b"192,ok,8,fal")
        .unwrap();
    // Without --resume the partial is not overwritten.
    let (o, _) = sweep(dir.path(), "cut.csv", &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--resume"));
    // A different sweep may not continue it (not a flag given twice: a sweep of another law).
    let (o, _) = sweep(dir.path(), "cut.csv", &["--resume", "--omega", "2"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("different sweep"));
    let (o, out) = sweep(dir.path(), "cut.csv", &["--resume"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read_to_string(&out).unwrap(),
        std::fs::read_to_string(&whole).unwrap()
    );
    assert!(!partial.exists());
    // --resume of the finished sweep leaves it alone (the file is not rewritten: its
    // modification time stays), and says so; of another sweep into it, it is not finished.
    let before = std::fs::metadata(&out).unwrap().modified().unwrap();
    let (o, _) = sweep(dir.path(), "cut.csv", &["--resume"]);
    assert!(o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("already holds this sweep, finished"), "{err}");
    assert_eq!(std::fs::metadata(&out).unwrap().modified().unwrap(), before);
    let (o, _) = sweep(dir.path(), "cut.csv", &["--resume", "--omega", "2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!String::from_utf8_lossy(&o.stderr).contains("already holds"));
    assert_ne!(
        std::fs::read_to_string(&out).unwrap(),
        std::fs::read_to_string(&whole).unwrap()
    );
}

#[test]
fn parquet_and_npz_outputs_hold_the_same_rows() {
    use arrow_array::cast::AsArray;
    let dir = tempfile::tempdir().unwrap();
    let (_, csv) = sweep(dir.path(), "s.csv", &[]);
    let (o, pq) = sweep(dir.path(), "s.parquet", &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (o, npz) = sweep(dir.path(), "s.npz", &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let energy_csv: Vec<f64> = rows(&csv)
        .iter()
        .map(|r| r.split(',').nth(21).unwrap().parse().unwrap())
        .collect();

    let file = std::fs::File::open(&pq).unwrap();
    let reader = parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file)
        .unwrap()
        .build()
        .unwrap();
    let mut energy_pq = vec![];
    let mut sets = vec![];
    for rb in reader {
        let rb = rb.unwrap();
        assert_eq!(rb.schema().field(0).name(), "set");
        // The summary's 36 columns (error_bound among them), then the via-point lists
        // theta, phi, l.
        assert_eq!(rb.num_columns(), 39);
        energy_pq.extend(
            rb.column_by_name("energy")
                .unwrap()
                .as_primitive::<arrow_array::types::Float64Type>()
                .values()
                .iter()
                .copied(),
        );
        sets.extend(
            rb.column_by_name("set")
                .unwrap()
                .as_primitive::<arrow_array::types::UInt64Type>()
                .values()
                .iter()
                .copied(),
        );
        assert!(rb
            .column_by_name("l_in_reach")
            .unwrap()
            .as_boolean()
            .value(0));
    }
    assert_eq!(energy_pq, energy_csv, "f64 values survive exactly");
    assert_eq!(sets, (0..500).collect::<Vec<u64>>());

    let mut zip = zip::ZipArchive::new(std::fs::File::open(&npz).unwrap()).unwrap();
    let names: Vec<String> = zip.file_names().map(str::to_string).collect();
    assert!(
        names.contains(&"energy.npy".to_string()) && names.contains(&"status_code.npy".to_string()),
        "{names:?}"
    );
    let mut bytes = vec![];
    std::io::Read::read_to_end(&mut zip.by_name("energy.npy").unwrap(), &mut bytes).unwrap();
    let arr = npyz::NpyFile::new(&bytes[..]).unwrap();
    assert_eq!(arr.shape(), &[500]);
    assert_eq!(arr.into_vec::<f64>().unwrap(), energy_csv);
    let mut bytes = vec![];
    std::io::Read::read_to_end(&mut zip.by_name("status_code.npy").unwrap(), &mut bytes).unwrap();
    assert!(npyz::NpyFile::new(&bytes[..])
        .unwrap()
        .into_vec::<u8>()
        .unwrap()
        .iter()
        .all(|&c| c == 0));
}

#[test]
fn bad_sets_in_a_file_get_a_status_and_do_not_stop_the_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let points = dir.path().join("points.csv");
    std::fs::write(
        &points,
        "set,theta,phi,l\n10,0,30,1.0\n10,60,40,0.9\n10,120,35,1.1\n11,0,30,1.0\n11,60,95,0.9\n12,0,20,0.8\n12,50,30,1.2\n",
    )
    .unwrap();
    let out = dir.path().join("s.csv");
    let o = gnomon(&[
        "sweep",
        "--input",
        points.to_str().unwrap(),
        "--backend",
        "cpu",
        "--samples",
        "50",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = rows(&out);
    assert_eq!(r.len(), 3);
    assert!(r[0].starts_with("10,ok,3,"));
    assert!(r[1].starts_with("11,phi-out-of-range,"), "{}", r[1]);
    assert!(r[1].contains("set 11, via-point 1"), "{}", r[1]);
    assert!(r[2].starts_with("12,ok,2,"));
}

#[test]
fn malformed_files_are_one_line_errors_with_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let points = dir.path().join("points.csv");
    std::fs::write(&points, "set,theta,phi,l\n0,0,30,1.0\n0,abc,40,0.9\n").unwrap();
    let out = dir.path().join("s.csv");
    let o = gnomon(&[
        "sweep",
        "--input",
        points.to_str().unwrap(),
        "--backend",
        "cpu",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8(o.stderr).unwrap();
    assert!(
        err.contains("line 3") && err.contains("theta") && err.contains("abc"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1);
    std::fs::write(&points, "set,theta,l\n0,0,1.0\n").unwrap();
    let o = gnomon(&[
        "sweep",
        "--input",
        points.to_str().unwrap(),
        "--backend",
        "cpu",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no `phi` column"));
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 1, "{names:?}");
}

#[test]
fn via_point_tables_in_parquet_are_read() {
    use arrow_array::{Float64Array, Int64Array, RecordBatch};
    use std::sync::Arc;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("points.parquet");
    let schema = Arc::new(arrow_schema::Schema::new(vec![
        arrow_schema::Field::new("set", arrow_schema::DataType::Int64, false),
        arrow_schema::Field::new("theta", arrow_schema::DataType::Float64, false),
        arrow_schema::Field::new("phi", arrow_schema::DataType::Float64, false),
        arrow_schema::Field::new("l", arrow_schema::DataType::Float64, false),
    ]));
    let rb = RecordBatch::try_new(
        schema.clone(),
        vec![
            Arc::new(Int64Array::from(vec![0, 0, 0, 1, 1])),
            Arc::new(Float64Array::from(vec![20.0, 60.0, 130.0, 0.0, 90.0])),
            Arc::new(Float64Array::from(vec![39.0, 51.0, 37.0, 20.0, 30.0])),
            Arc::new(Float64Array::from(vec![1.0, 0.65, 0.9, 0.8, 0.9])),
        ],
    )
    .unwrap();
    let mut w =
        parquet::arrow::ArrowWriter::try_new(std::fs::File::create(&path).unwrap(), schema, None)
            .unwrap();
    w.write(&rb).unwrap();
    w.close().unwrap();
    let out = dir.path().join("s.csv");
    let o = gnomon(&[
        "sweep",
        "--input",
        path.to_str().unwrap(),
        "--backend",
        "cpu",
        "--samples",
        "40",
        "--out",
        out.to_str().unwrap(),
        "--top",
        "1",
        "--by",
        "path_length",
        "--desc",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = rows(&out);
    assert_eq!(r.len(), 2);
    assert!(r[0].starts_with("0,ok,3,") && r[1].starts_with("1,ok,2,"));
    assert!(String::from_utf8_lossy(&o.stdout).contains("best 1 by path_length"));
}

#[test]
fn eval_writes_samples_as_parquet_and_npz() {
    let dir = tempfile::tempdir().unwrap();
    let job = dir.path().join("job.json");
    std::fs::write(&job, r#"{"samples": 30, "sets": [{"theta": [0, 50, 120], "phi": [20, 35, 30], "l": [0.7, 1.2, 0.9]}]}"#).unwrap();
    for ext in ["parquet", "npz", "csv"] {
        let out = dir.path().join(format!("s.{ext}"));
        let o = gnomon(&[
            "eval",
            "--job",
            job.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(
            o.status.success(),
            "{ext}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(std::fs::metadata(&out).unwrap().len() > 100);
    }
    let mut zip =
        zip::ZipArchive::new(std::fs::File::open(dir.path().join("s.npz")).unwrap()).unwrap();
    let mut bytes = vec![];
    std::io::Read::read_to_end(&mut zip.by_name("l.npy").unwrap(), &mut bytes).unwrap();
    let l = npyz::NpyFile::new(&bytes[..])
        .unwrap()
        .into_vec::<f64>()
        .unwrap();
    assert_eq!(l.len(), 30);
    assert_eq!(l[0], 0.7);
    let o = gnomon(&[
        "eval",
        "--job",
        job.to_str().unwrap(),
        "--out",
        dir.path().join("s.xlsx").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn paper_plots_draw_the_three_figures() {
    let dir = tempfile::tempdir().unwrap();
    let o = gnomon(&[
        "paper",
        "--plots",
        dir.path().to_str().unwrap(),
        "--samples",
        "300",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for name in ["gnomonic", "trajectory", "time"] {
        let svg = std::fs::read_to_string(dir.path().join(format!("{name}.svg"))).unwrap();
        assert!(svg.starts_with("<svg"), "{name}");
        let png = std::fs::read(dir.path().join(format!("{name}.png"))).unwrap();
        assert_eq!(&png[1..4], b"PNG", "{name}");
        // Print resolution: the PNG is the SVG's size twice over (IHDR's width and height).
        let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
        let shown = |key: &str| {
            let at = svg.find(&format!("{key}=\"")).unwrap() + key.len() + 2;
            svg[at..].split('"').next().unwrap().parse::<u32>().unwrap()
        };
        assert_eq!(
            (be(&png[16..20]), be(&png[20..24])),
            (2 * shown("width"), 2 * shown("height"))
        );
        // No tick reads "-0" (a rounding of a small negative value).
        assert!(!svg.contains(">-0<") && !svg.contains(">-0.0<"), "{name}");
    }
    let time = std::fs::read_to_string(dir.path().join("time.svg")).unwrap();
    for label in ["theta [rad]", "l [m]", "Q3 axial force [N]", "t [s]"] {
        assert!(time.contains(label), "time plot lacks {label}");
    }
    let gn = std::fs::read_to_string(dir.path().join("gnomonic.svg")).unwrap();
    // A closed loop's shared via-point is named once, as both.
    assert!(gn.contains("x in N [m]") && gn.contains("P0 = P7"));
    // The paper's law turns at a constant rate: its theta_d panel says so and shows the value.
    assert!(
        time.contains("theta_d [rad/s] = 1.0000 (constant)"),
        "constant panel"
    );
}

#[test]
fn info_names_the_threads_and_the_adapter() {
    let o = gnomon(&["info"]);
    assert!(o.status.success());
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.contains("CPU threads:"), "{text}");
    // An adapter's details, or "none" with the reason; CI has lavapipe, so there it must be
    // an adapter.
    let found = text.contains("GPU adapter: ") && text.contains("  type: ");
    let none = text.contains("GPU adapter: none (");
    assert!(found != none, "{text}");
    if std::env::var_os("CI").is_some() {
        assert!(found, "CI has lavapipe: {text}");
        // lavapipe has f64 shaders: gpu64 runs there.
        assert!(
            text.contains("f64 shaders (--backend gpu64): yes"),
            "{text}"
        );
    }
}

/// The long sweep the signal tests interrupt (about 1.5 s on two cores).
const LONG: [&str; 11] = [
    "sweep",
    "--sets",
    "100000",
    "--seed",
    "3",
    "--samples",
    "300",
    "--backend",
    "cpu",
    "--chunk",
    "2000",
];

/// Runs the long sweep, sends `signal` once the partial file has a chunk, returns the exit code.
fn interrupt(out: &Path, signal: &str) -> Option<i32> {
    let mut child = command()
        .args(LONG)
        .args(["--out", out.to_str().unwrap()])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let partial = gnomon::sweep::partial_path(out);
    let start = std::time::Instant::now();
    while start.elapsed().as_secs() < 60 {
        if std::fs::read_to_string(&partial).is_ok_and(|s| s.lines().count() > 2001) {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap();
    child.wait().unwrap().code()
}

#[test]
fn ctrl_c_and_kill_leave_a_resumable_partial_and_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let full = dir.path().join("full.csv");
    let run = |extra: &[&str], out: &Path| {
        let mut args = LONG.to_vec();
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--out", out.to_str().unwrap()]);
        gnomon(&args)
    };
    assert!(run(&[], &full).status.success());
    for (signal, name) in [("-INT", "int.csv"), ("-KILL", "kill.csv")] {
        let out = dir.path().join(name);
        let code = interrupt(&out, signal);
        if signal == "-INT" {
            assert_eq!(code, Some(130), "Ctrl-C stops after the chunk in hand");
        }
        assert!(!out.exists(), "{signal}: no output that looks complete");
        let o = run(&["--resume"], &out);
        assert!(
            o.status.success(),
            "{signal}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(
            std::fs::read(&out).unwrap() == std::fs::read(&full).unwrap(),
            "{signal}: resumed output differs"
        );
    }
    // A Parquet output is written beside the partial file as a hidden temporary: kill -9
    // leaves it, and the resumed run that puts the output in place removes it.
    let out = dir.path().join("kill.parquet");
    interrupt(&out, "-KILL");
    let hidden = || {
        std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with(".gnomon-"))
            .collect::<Vec<_>>()
    };
    assert!(!hidden().is_empty(), "kill -9 left its temporary");
    let o = run(&["--resume"], &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.exists());
    assert_eq!(hidden(), Vec::<String>::new());
}

#[test]
fn gpu_shards_equal_the_single_gpu_run() {
    if common::skip_without_gpu() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, shard: &str| {
        let out = dir.path().join(name);
        let o = gnomon(&[
            "sweep",
            "--sets",
            "3000",
            "--seed",
            "11",
            "--samples",
            "100",
            "--backend",
            "gpu",
            "--chunk",
            "700",
            "--shard",
            shard,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        rows(&out)
    };
    let single = run("all.csv", "0/1");
    let mut merged: Vec<String> = run("a.csv", "0/2")
        .into_iter()
        .chain(run("b.csv", "1/2"))
        .collect();
    merged.sort_by_key(|r| r.split(',').next().unwrap().parse::<u64>().unwrap());
    assert_eq!(merged, single);
}

#[test]
fn a_file_sweep_resumes_only_with_the_same_file() {
    let dir = tempfile::tempdir().unwrap();
    let points = dir.path().join("points.csv");
    let mut text = String::from("set,theta,phi,l\n");
    for s in 0..300 {
        text.push_str(&format!(
            "{s},0,30,1.0\n{s},60,{},0.9\n{s},120,35,1.1\n",
            20 + s % 40
        ));
    }
    std::fs::write(&points, &text).unwrap();
    let out = dir.path().join("s.csv");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "sweep",
            "--input",
            points.to_str().unwrap(),
            "--backend",
            "cpu",
            "--samples",
            "40",
            "--chunk",
            "50",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        gnomon(&args)
    };
    assert_eq!(run(&["--stop-after-chunks", "2"]).status.code(), Some(130));
    let identity = std::fs::read_to_string(dir.path().join("s.csv.partial.json")).unwrap();
    assert!(
        identity.contains("sha256") && identity.len() < 2000,
        "no copy of the sets: {identity}"
    );
    // The same sweep over a changed file may not continue the partial.
    std::fs::write(&points, text.replace("0,60,20,0.9", "0,60,21,0.9")).unwrap();
    assert_eq!(run(&["--resume"]).status.code(), Some(2));
    std::fs::write(&points, &text).unwrap();
    assert!(run(&["--resume"]).status.success());
    assert_eq!(rows(&out).len(), 300);
}

#[test]
fn npy_output_is_one_structured_array() {
    let dir = tempfile::tempdir().unwrap();
    let (_, csv) = sweep(dir.path(), "s.csv", &[]);
    let (o, npy) = sweep(dir.path(), "s.npy", &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bytes = std::fs::read(&npy).unwrap();
    let file = npyz::NpyFile::new(&bytes[..]).unwrap();
    assert_eq!(file.shape(), &[500]);
    let npyz::DType::Record(fields) = file.dtype() else {
        panic!("not a record array")
    };
    let names: Vec<&str> = fields.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(&names[..3], ["set", "status_code", "via_points"]);
    assert!(!names.contains(&"message"));
    // Decode `energy` by hand from the little-endian records at the end of the file.
    let width = |t: &str| if t.contains('8') { 8 } else { 1 };
    let widths: Vec<usize> = fields.iter().map(|f| width(&f.dtype.descr())).collect();
    let row: usize = widths.iter().sum();
    let data = &bytes[bytes.len() - 500 * row..];
    let at = names.iter().position(|n| *n == "energy").unwrap();
    let off: usize = widths[..at].iter().sum();
    let energy: Vec<f64> = (0..500)
        .map(|r| f64::from_le_bytes(data[r * row + off..r * row + off + 8].try_into().unwrap()))
        .collect();
    let want: Vec<f64> = rows(&csv)
        .iter()
        .map(|r| r.split(',').nth(21).unwrap().parse().unwrap())
        .collect();
    assert_eq!(energy, want);
}

#[test]
fn top_k_equals_sorting_the_rows() {
    let dir = tempfile::tempdir().unwrap();
    for (extra, desc) in [
        (vec!["--top", "7", "--by", "peak_q2"], false),
        (vec!["--top", "7", "--by", "peak_q2", "--desc"], true),
    ] {
        let (o, out) = sweep(dir.path(), "top.csv", &extra);
        assert!(o.status.success());
        let printed: Vec<u64> = String::from_utf8(o.stdout)
            .unwrap()
            .lines()
            .skip(2)
            .map(|l| l.split_whitespace().next().unwrap().parse().unwrap())
            .collect();
        let mut all: Vec<(f64, u64)> = rows(&out)
            .iter()
            .map(|r| {
                let f: Vec<&str> = r.split(',').collect();
                (f[15].parse().unwrap(), f[0].parse().unwrap())
            })
            .collect();
        all.sort_by(|a, b| {
            if desc {
                b.0.total_cmp(&a.0)
            } else {
                a.0.total_cmp(&b.0)
            }
            .then(a.1.cmp(&b.1))
        });
        let want: Vec<u64> = all.iter().take(7).map(|p| p.1).collect();
        assert_eq!(printed, want, "desc {desc}");
        std::fs::remove_file(&out).unwrap();
    }
}

#[test]
fn a_sweep_row_leads_back_to_its_trajectory_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let gen = [
        "--sets",
        "3000",
        "--seed",
        "5",
        "--tangents",
        "makima",
        "--duration",
        "4",
        "--samples",
        "200",
    ];
    let s = d.join("s.csv");
    let mut args = vec!["sweep", "--backend", "cpu", "--out", s.to_str().unwrap()];
    args.extend(gen);
    assert!(gnomon(&args).status.success());
    let by_set = |path: &Path| -> std::collections::HashMap<String, String> {
        rows(path)
            .into_iter()
            .map(|r| (r.split(',').next().unwrap().to_string(), r))
            .collect()
    };
    let sweep_rows = by_set(&s);
    // A job of three of its sets, by the numbers the sweep gave them.
    let j = d.join("j.json");
    let mut args = vec![
        "sets",
        "--index",
        "2999,17,1234",
        "--out",
        j.to_str().unwrap(),
    ];
    args.extend(gen);
    assert!(gnomon(&args).status.success());
    let e = d.join("e.csv");
    let o = gnomon(&[
        "eval",
        "--job",
        j.to_str().unwrap(),
        "--backend",
        "cpu",
        "--summary",
        e.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let eval_rows = rows(&e);
    assert_eq!(eval_rows.len(), 3);
    for r in &eval_rows {
        let set = r.split(',').next().unwrap();
        assert_eq!(
            r, &sweep_rows[set],
            "set {set}: eval of `sets` output equals the sweep row"
        );
    }
    // A via-point table in radians, swept again: the same rows under the same numbers.
    let t = d.join("t.parquet");
    let mut args = vec![
        "sets",
        "--index",
        "17,1234",
        "--table-angles",
        "rad",
        "--out",
        t.to_str().unwrap(),
    ];
    args.extend(gen);
    assert!(gnomon(&args).status.success());
    let s2 = d.join("s2.csv");
    let o = gnomon(&[
        "sweep",
        "--input",
        t.to_str().unwrap(),
        "--angles",
        "rad",
        "--tangents",
        "makima",
        "--duration",
        "4",
        "--samples",
        "200",
        "--backend",
        "cpu",
        "--out",
        s2.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for r in rows(&s2) {
        let set = r.split(',').next().unwrap().to_string();
        assert_eq!(r, sweep_rows[&set], "set {set} from the table");
    }
    // A set the sweep does not have is an error naming it.
    let mut args = vec!["sets", "--index", "3000", "--out", j.to_str().unwrap()];
    args.extend(gen);
    let o = gnomon(&args);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("set 3000"), "{}", stderr(&o));
}

/// `gnomon sweep` of 2,000 generated sets (seed 3, 100 samples, CPU) into `out`, with `extra`
/// flags (which replace those defaults).
fn small_sweep(d: &Path, out: &str, extra: &[&str]) -> std::process::Output {
    let out = d.join(out);
    let mut args = vec!["sweep"];
    let defaults = [
        ("--sets", "2000"),
        ("--seed", "3"),
        ("--samples", "100"),
        ("--backend", "cpu"),
    ];
    for (flag, value) in defaults {
        if !extra.contains(&flag) {
            args.extend([flag, value]);
        }
    }
    args.extend(extra);
    args.extend(["--out", out.to_str().unwrap()]);
    gnomon(&args)
}

#[test]
fn merge_joins_the_shards_of_one_sweep_and_refuses_anything_else() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    assert!(small_sweep(d, "all.csv", &[]).status.success());
    for (shard, out) in [("0/3", "a.csv"), ("1/3", "b.parquet"), ("2/3", "c.csv")] {
        // Points off in the Parquet part, as in the CSV ones (the identity records it).
        let flags = ["--shard", shard, "--chunk", "300", "--no-points"];
        assert!(small_sweep(d, out, &flags).status.success());
    }
    let p = |n: &str| d.join(n).to_str().unwrap().to_string();
    // Any order, mixed formats: the single run's file byte for byte, and its identity.
    let o = gnomon(&[
        "merge",
        &p("c.csv"),
        &p("a.csv"),
        &p("b.parquet"),
        "--out",
        &p("m.csv"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read(d.join("all.csv")).unwrap(),
        std::fs::read(d.join("m.csv")).unwrap()
    );
    assert!(d.join("m.csv.sweep.json").exists());
    let o = gnomon(&[
        "merge",
        &p("a.csv"),
        &p("b.parquet"),
        &p("c.csv"),
        "--out",
        &p("m.parquet"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // A missing shard, a shard twice, a part of another sweep: errors naming them, no output.
    let o = gnomon(&["merge", &p("a.csv"), &p("c.csv"), "--out", &p("x.csv")]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("shard 1/3 is missing"),
        "{}",
        stderr(&o)
    );
    let o = gnomon(&[
        "merge",
        &p("a.csv"),
        &p("a.csv"),
        &p("c.csv"),
        "--out",
        &p("x.csv"),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        small_sweep(d, "other.csv", &["--shard", "1/3", "--seed", "4"])
            .status
            .success()
    );
    let o = gnomon(&[
        "merge",
        &p("a.csv"),
        &p("other.csv"),
        &p("c.csv"),
        "--out",
        &p("x.csv"),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("seed"), "{}", stderr(&o));
    assert!(!d.join("x.csv").exists());
    // A part cut short (a row lost) is found by the count.
    let cut: Vec<String> = std::fs::read_to_string(d.join("c.csv"))
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    std::fs::write(d.join("short.csv"), cut[..cut.len() - 1].join("\n") + "\n").unwrap();
    std::fs::copy(d.join("c.csv.sweep.json"), d.join("short.csv.sweep.json")).unwrap();
    let o = gnomon(&[
        "merge",
        &p("a.csv"),
        &p("b.parquet"),
        &p("short.csv"),
        "--out",
        &p("x.csv"),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("1999 rows"), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("short.csv (shard 2/3) holds 665 of its sets"),
        "{}",
        stderr(&o)
    );
    // A part whose last row names a set outside its shard (hand-edited: 1000001 for the last
    // set of shard 2/3) is refused, naming the set, though the count is right.
    let mut edited = cut.clone();
    let last = edited.pop().unwrap();
    let (_, rest) = last.split_once(',').unwrap();
    for id in ["1000001", "1999"] {
        let mut rows = edited.clone();
        rows.push(format!("{id},{rest}"));
        std::fs::write(d.join("edited.csv"), rows.join("\n") + "\n").unwrap();
        std::fs::copy(d.join("c.csv.sweep.json"), d.join("edited.csv.sweep.json")).unwrap();
        let o = gnomon(&[
            "merge",
            &p("a.csv"),
            &p("b.parquet"),
            &p("edited.csv"),
            "--out",
            &p("x.csv"),
        ]);
        assert_eq!(o.status.code(), Some(2), "{id}");
        assert!(
            stderr(&o).contains(&format!("it holds set {id}, which is not in shard 2/3")),
            "{}",
            stderr(&o)
        );
        assert!(!d.join("x.csv").exists());
    }
}

#[test]
fn sweeps_take_arm_and_method_from_files_and_resume_names_what_differs() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let job = write(
        d,
        "m.json",
        r#"{"arm": {"l2": 0.7, "payload": 0.2}, "tangents": "makima",
        "time": {"law": "rest-to-rest", "duration": 3}, "samples": 80,
        "sets": [{"theta": [0, 1], "phi": [10, 20], "l": [1, 1]}]}"#,
    );
    let arm = write(d, "arm.json", r#"{"l2": 0.7, "payload": 0.2}"#);
    assert!(small_sweep(d, "j.csv", &["--job", job.to_str().unwrap()])
        .status
        .success());
    let flags = [
        "--arm",
        arm.to_str().unwrap(),
        "--tangents",
        "makima",
        "--duration",
        "3",
        "--samples",
        "80",
    ];
    let o = small_sweep(d, "f.csv", &flags);
    assert!(o.status.success(), "{}", stderr(&o));
    // The job's method and arm are the flags' (its sets are not swept).
    assert_eq!(rows(&d.join("j.csv")), rows(&d.join("f.csv")));
    assert_eq!(rows(&d.join("j.csv")).len(), 2000);
    let id: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("j.csv.sweep.json")).unwrap())
            .unwrap();
    assert_eq!(id["arm"]["payload"], 0.2);
    assert_eq!(id["samples"], 80);
    // An interrupted sweep resumed with another arm: refused, naming the field.
    let o = small_sweep(
        d,
        "r.csv",
        &[
            "--arm",
            arm.to_str().unwrap(),
            "--stop-after-chunks",
            "1",
            "--chunk",
            "500",
        ],
    );
    assert_eq!(o.status.code(), Some(130));
    let o = small_sweep(d, "r.csv", &["--resume"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("its `arm."), "{}", stderr(&o));
    let bad = write(d, "bad.json", r#"{"l2": -1}"#);
    assert_eq!(
        small_sweep(d, "b.csv", &["--arm", bad.to_str().unwrap()])
            .status
            .code(),
        Some(2)
    );
}

#[test]
fn a_sweep_logs_progress_lines_when_stderr_is_not_a_terminal() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = small_sweep(d, "p.csv", &["--chunk", "500", "--progress-every", "0"]);
    let err = stderr(&o);
    let lines: Vec<&str> = err
        .lines()
        .filter(|l| l.starts_with("gnomon: progress"))
        .collect();
    assert_eq!(lines.len(), 4, "{err}");
    assert!(
        lines[0].starts_with("gnomon: progress 500/2000 sets (25.0%)") && lines[0].contains("ETA")
    );
    let o = small_sweep(
        d,
        "q.csv",
        &["--chunk", "500", "--progress-every", "0", "--quiet"],
    );
    assert!(!stderr(&o).contains("progress"));
}

#[test]
fn parquet_rows_carry_their_points_and_plot_draws_a_set_from_a_sweep() {
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    assert!(small_sweep(d, "s.parquet", &["--sets", "300"])
        .status
        .success());
    let file = std::fs::File::open(d.join("s.parquet")).unwrap();
    let batches: Vec<_> = ParquetRecordBatchReaderBuilder::try_new(file)
        .unwrap()
        .build()
        .unwrap()
        .map(Result::unwrap)
        .collect();
    let rb = &batches[0];
    let theta = rb.column_by_name("theta").expect("a theta list column");
    let theta = theta
        .as_any()
        .downcast_ref::<arrow_array::ListArray>()
        .unwrap();
    // Row 42's via-points are the ones `gnomon sets` gives for set 42.
    let j = d.join("j.json");
    let o = gnomon(&[
        "sets",
        "--sets",
        "2000",
        "--seed",
        "3",
        "--index",
        "42",
        "--out",
        j.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let job: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&j).unwrap()).unwrap();
    let want: Vec<f64> = job["sets"][0]["theta"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let row = theta.value(42);
    let got = row
        .as_any()
        .downcast_ref::<arrow_array::Float64Array>()
        .unwrap();
    assert_eq!(got.values().to_vec(), want);
    // CSV rows have no points unless asked; NumPy outputs refuse them up front.
    assert!(small_sweep(d, "s.csv", &["--sets", "300"]).status.success());
    assert!(!rows(&d.join("s.csv"))[0].contains(';'));
    let o = small_sweep(d, "s.npz", &["--sets", "300", "--points"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!d.join("s.npz").exists());
    // plot --sweep draws a set straight from a sweep file (points or regenerated).
    for file in ["s.parquet", "s.csv"] {
        let out = d.join(format!("pics-{file}"));
        let o = gnomon(&[
            "plot",
            "--sweep",
            d.join(file).to_str().unwrap(),
            "--set",
            "42",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(out.join("time.svg").exists() && out.join("gnomonic.png").exists());
    }
    let o = gnomon(&[
        "plot",
        "--sweep",
        d.join("s.csv").to_str().unwrap(),
        "--set",
        "300",
        "--out",
        d.join("x").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn merge_leaves_the_points_out_on_request_for_numpy_outputs() {
    // Parquet parts carry their via-points (lists), which .npz cannot hold: refused, with the
    // flag to use named; with --no-points the merge equals the single run without points.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    assert!(small_sweep(d, "all.csv", &["--sets", "300"])
        .status
        .success());
    for (shard, out) in [("0/2", "a.parquet"), ("1/2", "b.parquet")] {
        let flags = ["--sets", "300", "--shard", shard];
        assert!(small_sweep(d, out, &flags).status.success());
    }
    let p = |n: &str| d.join(n).to_str().unwrap().to_string();
    let o = gnomon(&[
        "merge",
        &p("a.parquet"),
        &p("b.parquet"),
        "--out",
        &p("m.npz"),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("merge --no-points"), "{}", stderr(&o));
    assert!(!d.join("m.npz").exists());
    let o = gnomon(&[
        "merge",
        &p("a.parquet"),
        &p("b.parquet"),
        "--out",
        &p("m.csv"),
        "--no-points",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read(d.join("all.csv")).unwrap(),
        std::fs::read(d.join("m.csv")).unwrap()
    );
    let o = gnomon(&[
        "merge",
        &p("a.parquet"),
        &p("b.parquet"),
        "--out",
        &p("m.npz"),
        "--no-points",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let identity = std::fs::read_to_string(d.join("m.npz.sweep.json")).unwrap();
    assert!(identity.contains("\"points\": false"), "{identity}");
}

#[test]
fn a_sweeps_own_parquet_output_sweeps_again_to_the_same_rows() {
    // Its via-points are list columns, one set a row, radians (it was refused: List(Float64)
    // cannot be read as Float64); swept again it gives the first sweep's rows, bit for bit.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let base = ["--sets", "300"];
    assert!(small_sweep(d, "first.parquet", &base).status.success());
    assert!(small_sweep(d, "same.csv", &base).status.success());
    let input = d.join("first.parquet");
    let again = d.join("again.csv");
    let o = gnomon(&[
        "sweep",
        "--input",
        input.to_str().unwrap(),
        "--samples",
        "100",
        "--backend",
        "cpu",
        "--out",
        again.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read(&again).unwrap(),
        std::fs::read(d.join("same.csv")).unwrap()
    );
}

#[test]
fn sets_writes_only_what_sweep_input_reads_back() {
    // A .npz table (which sweep --input refuses) and a table of timed sets (which would drop
    // their times) are refused, naming the way out; a job keeps the times.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let job = write(
        d,
        "timed.json",
        r#"{"time": {"law": "via-times"}, "sets": [
            {"theta": [0, 50, 120], "phi": [20, 35, 30], "l": [0.7, 1.2, 0.9], "times": [0, 1, 3]}]}"#,
    );
    let sets = |out: &str| {
        let out = d.join(out);
        let o = gnomon(&[
            "sets",
            "--input",
            job.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        (o, out)
    };
    for (out, needle) in [
        ("t.npz", "sweep --input reads"),
        ("t.csv", "via-point times"),
    ] {
        let (o, path) = sets(out);
        assert_eq!(o.status.code(), Some(2), "{out}");
        assert!(stderr(&o).contains(needle), "{out}: {}", stderr(&o));
        assert!(!path.exists());
    }
    let (o, path) = sets("t.json");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::read_to_string(path).unwrap().contains("times"));
}
