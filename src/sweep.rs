//! Workspace sweeps: many candidate sets, one summary row each, resumable and shardable.
//!
//! A sweep evaluates its sets in chunks. Every finished chunk is appended to `OUT.partial.csv`
//! and flushed to disk, next to `OUT.partial.json` (what the sweep is, so a resume can check
//! it continues the same one). Only when every set is done does the output appear at `OUT`,
//! converted to its format by extension; a killed or interrupted sweep leaves no `OUT`, only
//! the partial file with complete rows, and `resume` continues after its last complete row.
//!
//! Sharding: shard `K/N` takes the sets whose index `i` has `i % N == K`. Rows carry the set's
//! index (or its id from a via-point table), and every set's row depends only on the set, so
//! the shards' rows, concatenated and ordered by `set`, equal a single run's row for row.

use crate::arm::Arm;
use crate::error::{GnomonError, Result};
use crate::evaluator::Evaluator;
use crate::generate::Generator;
use crate::io::job::{Job, RadialName, SetSpec, TangentsSpec, TimeSpec};
use crate::io::table::{self, Batch, Kind, Values};
use crate::plan::Plan;
use serde::{Deserialize, Serialize};
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// Where the sets come from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Source {
    /// `count` sets of a seeded generator; set `i` is `generator.set(i)`.
    Generated {
        count: u64,
        seed: u64,
        via_points: usize,
        /// Ranges in radians / metres (see [`Generator`]).
        theta_step: (f64, f64),
        phi: (f64, f64),
        l: (f64, f64),
        closed: bool,
    },
    /// Sets read from a file: their ids and via-points (theta, phi in radians).
    Sets { ids: Vec<u64>, sets: Vec<SetSpec> },
}

/// Everything that determines a sweep's rows.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sweep {
    pub source: Source,
    pub arm: Arm,
    pub tangents: TangentsSpec,
    pub radial: RadialName,
    pub time: TimeSpec,
    pub samples: usize,
    /// (K, N): this run takes the sets with index % N == K.
    pub shard: (u64, u64),
    /// "cpu" or "gpu": rows of the two differ in the last digits, so a resume must not mix them.
    pub backend: String,
}

impl Sweep {
    fn total(&self) -> u64 {
        match &self.source {
            Source::Generated { count, .. } => *count,
            Source::Sets { sets, .. } => sets.len() as u64,
        }
    }

    /// What a resume must match, as JSON: everything, with a file's via-points replaced by their
    /// count and SHA-256 (a million sets need not be copied next to the output).
    pub fn identity(&self) -> serde_json::Value {
        use sha2::{Digest, Sha256};
        let mut v = serde_json::to_value(self).expect("a sweep serializes");
        if let Source::Sets { sets, ids } = &self.source {
            let bytes = serde_json::to_vec(&(ids, sets)).expect("sets serialize");
            let digest: String = Sha256::digest(&bytes)
                .iter()
                .map(|b| format!("{b:02x}"))
                .collect();
            v["source"] = serde_json::json!({ "Sets": { "count": sets.len(), "sha256": digest } });
        }
        v
    }

    /// Indices of this shard's sets, in order.
    pub fn indices(&self) -> impl Iterator<Item = u64> {
        let (k, n) = self.shard;
        (k..self.total()).step_by(n.max(1) as usize)
    }

    pub fn len(&self) -> u64 {
        let (k, n) = self.shard;
        self.total().saturating_sub(k).div_ceil(n.max(1))
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The row key of set `index`.
    fn id(&self, index: u64) -> u64 {
        match &self.source {
            Source::Generated { .. } => index,
            Source::Sets { ids, .. } => ids[index as usize],
        }
    }

    /// Plans the sets `indices` on all cores, in pieces joined in order (invalid sets keep
    /// their place with their status).
    fn plan(&self, indices: &[u64]) -> Plan {
        use rayon::prelude::*;
        let pieces: Vec<Plan> = indices
            .par_chunks(1024)
            .map(|ids| self.plan_serial(ids))
            .collect();
        let mut plan = Plan::new();
        for p in pieces {
            plan.append(p);
        }
        plan
    }

    fn plan_serial(&self, indices: &[u64]) -> Plan {
        // The method as a job with no sets: rule names, laws and the sets' own tangent data.
        let job = |sets: Vec<SetSpec>| Job {
            arm: self.arm,
            angles: crate::io::job::Angles::Rad,
            tangents: self.tangents.clone(),
            radial: self.radial,
            time: self.time,
            samples: self.samples,
            sets,
        };
        match &self.source {
            Source::Generated {
                seed,
                via_points,
                theta_step,
                phi,
                l,
                closed,
                ..
            } => {
                let g = Generator {
                    seed: *seed,
                    via_points: *via_points,
                    theta_step: *theta_step,
                    phi: *phi,
                    l: *l,
                    closed: *closed,
                };
                let j = job(vec![SetSpec::default()]);
                let mut plan = Plan::new();
                for &i in indices {
                    let label = self.id(i) as usize;
                    match g.set(i).and_then(|v| Ok((v, j.rules(0)?))) {
                        Ok((via, rules)) => {
                            let _ = plan.push_as(label, &via, &rules, j.radial_law(), j.time_law());
                        }
                        Err(e) => plan.push_invalid_as(label, e),
                    }
                }
                plan
            }
            Source::Sets { sets, .. } => {
                let j = job(indices.iter().map(|&i| sets[i as usize].clone()).collect());
                let mut plan = Plan::new();
                for (pos, &i) in indices.iter().enumerate() {
                    let label = self.id(i) as usize;
                    match j.via_points(pos).and_then(|v| Ok((v, j.rules(pos)?))) {
                        Ok((via, rules)) => {
                            let _ = plan.push_as(label, &via, &rules, j.radial_law(), j.time_law());
                        }
                        Err(e) => plan.push_invalid_as(label, e),
                    }
                }
                plan
            }
        }
    }
}

/// How a run ended.
#[derive(Debug, PartialEq, Eq)]
pub enum Outcome {
    /// All sets done; the output is in place. `resumed` of the rows came from an earlier run.
    Complete { rows: u64, resumed: u64 },
    /// Stopped (Ctrl-C) after `rows` rows; the partial file holds them.
    Interrupted { rows: u64, partial: PathBuf },
}

/// One of the best rows: the set's key and the ranking value.
#[derive(Clone, Debug, PartialEq)]
pub struct Ranked {
    pub set: u64,
    pub value: f64,
}

pub struct RunOptions<'a> {
    pub resume: bool,
    /// Sets per chunk (the unit of progress and of durability).
    pub chunk: usize,
    /// Set by a Ctrl-C handler: stop after the current chunk.
    pub interrupted: &'a AtomicBool,
    /// Called with the number of rows done after each chunk.
    pub progress: &'a mut dyn FnMut(u64),
    /// Stop as if interrupted after this many chunks (tests).
    pub stop_after_chunks: Option<usize>,
}

pub fn partial_path(out: &Path) -> PathBuf {
    let mut p = out.as_os_str().to_owned();
    p.push(".partial.csv");
    PathBuf::from(p)
}

fn identity_path(out: &Path) -> PathBuf {
    let mut p = out.as_os_str().to_owned();
    p.push(".partial.json");
    PathBuf::from(p)
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> GnomonError + '_ {
    move |e| GnomonError::io(path, e)
}

/// Complete rows already in a partial file, after cutting off a torn last line. Checks the
/// header and that the rows are this sweep's first rows, in order.
fn recover(partial: &Path, sweep: &Sweep, schema: &[table::Column]) -> Result<u64> {
    let header = schema.iter().map(|c| c.name).collect::<Vec<_>>().join(",");
    let bad = |message: String| GnomonError::Job {
        path: partial.to_path_buf(),
        message,
    };
    let file = std::fs::File::open(partial).map_err(io(partial))?;
    let mut reader = std::io::BufReader::new(file);
    let mut line = String::new();
    reader.read_line(&mut line).map_err(io(partial))?;
    if line.trim_end() != header {
        return Err(bad(
            "its header is not a summary header: remove it to start over".into(),
        ));
    }
    let mut good_end = line.len() as u64;
    let mut rows = 0u64;
    let mut expected = sweep.indices();
    loop {
        line.clear();
        let n = reader.read_line(&mut line).map_err(io(partial))?;
        if n == 0 || !line.ends_with('\n') {
            break; // end, or a torn last line from a kill mid-write: dropped
        }
        let rec = csv::ReaderBuilder::new()
            .has_headers(false)
            .from_reader(line.as_bytes())
            .records()
            .next();
        let rec = match rec {
            Some(Ok(r)) => r,
            _ => {
                return Err(bad(format!(
                    "line {}: not a CSV row: remove the file to start over",
                    rows + 2
                )))
            }
        };
        check_row(&rec, schema).map_err(|m| {
            bad(format!(
                "line {}: {m}: the partial file was changed; remove it to start over",
                rows + 2
            ))
        })?;
        let key: u64 = rec[0].parse().expect("checked by check_row");
        match expected.next().map(|i| sweep.id(i)) {
            Some(want) if want == key => {}
            Some(want) => {
                return Err(bad(format!(
                "row {} is for set {key}, this sweep expects set {want}: remove it to start over",
                rows + 1
            )))
            }
            None => {
                return Err(bad(format!(
                "row {} is for set {key}, past the last set of this sweep: remove it to start over",
                rows + 1
            )))
            }
        }
        rows += 1;
        good_end += n as u64;
    }
    let file = std::fs::OpenOptions::new()
        .write(true)
        .open(partial)
        .map_err(io(partial))?;
    file.set_len(good_end).map_err(io(partial))?;
    Ok(rows)
}

/// Runs (or resumes) a sweep into `out`; returns how it ended and, when complete and `top` is
/// given as (field, k, descending), the best k ok rows by that field.
pub fn run(
    sweep: &Sweep,
    evaluator: &Evaluator,
    out: &Path,
    opts: RunOptions<'_>,
    top: Option<(&str, usize, bool)>,
) -> Result<(Outcome, Vec<Ranked>)> {
    table::Format::of(out)?;
    let schema = table::summary_schema();
    let header = schema.iter().map(|c| c.name).collect::<Vec<_>>().join(",");
    if let Some((field, _, _)) = top {
        if !schema
            .iter()
            .any(|c| c.name == field && c.kind != Kind::Str)
        {
            return Err(GnomonError::Job {
                path: out.to_path_buf(),
                message: format!("--by {field}: not a numeric summary column"),
            });
        }
    }
    let partial = partial_path(out);
    let identity = identity_path(out);
    let me = serde_json::to_string_pretty(&sweep.identity()).expect("a sweep serializes");
    let done = if partial.exists() {
        if !opts.resume {
            return Err(GnomonError::Job {
                path: partial.clone(),
                message: "a partial sweep is here: add --resume to continue it, or remove it"
                    .into(),
            });
        }
        let theirs = std::fs::read_to_string(&identity).map_err(io(&identity))?;
        if theirs != me {
            return Err(GnomonError::Job {
                path: partial.clone(),
                message:
                    "it belongs to a different sweep (source, method, shard or backend differ)"
                        .into(),
            });
        }
        recover(&partial, sweep, &schema)?
    } else {
        std::fs::write(&identity, &me).map_err(io(&identity))?;
        let mut f = std::fs::File::create(&partial).map_err(io(&partial))?;
        writeln!(f, "{header}").map_err(io(&partial))?;
        f.sync_all().map_err(io(&partial))?;
        0
    };
    (opts.progress)(done);

    let mut file = std::fs::OpenOptions::new()
        .append(true)
        .open(&partial)
        .map_err(io(&partial))?;
    let mut rows = done;
    // Two stages: a thread plans chunk i+1 while chunk i is evaluated and written, so the
    // host's share of a GPU sweep overlaps the device's. Indices are made chunk by chunk, so
    // memory stays bounded however many sets the sweep has. Dropping the receiver stops it.
    let chunk = opts.chunk.max(1);
    let stopped = std::thread::scope(|scope| -> Result<bool> {
        let (tx, planned) = std::sync::mpsc::sync_channel::<(Vec<u64>, Plan)>(1);
        scope.spawn(move || {
            let mut pending = sweep.indices().skip(done as usize).peekable();
            while pending.peek().is_some() {
                let ids: Vec<u64> = pending.by_ref().take(chunk).collect();
                let plan = sweep.plan(&ids);
                if tx.send((ids, plan)).is_err() {
                    break;
                }
            }
        });
        for (n, (ids, plan)) in planned.into_iter().enumerate() {
            if opts.interrupted.load(Ordering::SeqCst) || opts.stop_after_chunks == Some(n) {
                return Ok(true);
            }
            let sums = evaluator.summaries(&plan, sweep.samples)?;
            let mut batch = Batch::new(&schema);
            for (&i, s) in ids.iter().zip(&sums) {
                table::push_summary(&mut batch, sweep.id(i), s);
            }
            // One write of whole lines, then to disk: a kill leaves at worst a torn last line.
            let mut buf = csv::Writer::from_writer(Vec::new());
            table::write_csv_rows(&mut buf, &batch)
                .map_err(|e| GnomonError::io(&partial, std::io::Error::other(e.to_string())))?;
            let bytes = buf.into_inner().expect("a Vec never fails");
            file.write_all(&bytes).map_err(io(&partial))?;
            file.sync_data().map_err(io(&partial))?;
            rows += ids.len() as u64;
            (opts.progress)(rows);
        }
        Ok(false)
    })?;
    if stopped {
        return Ok((Outcome::Interrupted { rows, partial }, vec![]));
    }
    drop(file);
    let best = finish(&partial, out, &schema, top)?;
    let _ = std::fs::remove_file(&identity);
    Ok((
        Outcome::Complete {
            rows,
            resumed: done,
        },
        best,
    ))
}

/// Converts the complete partial file into `out` (by extension), ranks, and cleans up.
fn finish(
    partial: &Path,
    out: &Path,
    schema: &[table::Column],
    top: Option<(&str, usize, bool)>,
) -> Result<Vec<Ranked>> {
    let mut ranked = vec![];
    let by = top.and_then(|(f, _, _)| schema.iter().position(|c| c.name == f));
    // Best first (by value, then set); the list is cut back to k whenever it doubles, so it
    // stays bounded however many rows there are.
    let (k, desc) = top.map_or((0, false), |(_, k, d)| (k, d));
    let keep_best = |ranked: &mut Vec<Ranked>| {
        ranked.sort_by(|a, b| {
            let o = a.value.total_cmp(&b.value);
            (if desc { o.reverse() } else { o }).then(a.set.cmp(&b.set))
        });
        ranked.truncate(k);
    };
    let status_col = 1;
    let convert = table::Format::of(out)? != table::Format::Csv;
    let mut writer = if convert {
        Some(table::create(out, schema)?)
    } else {
        None
    };
    if convert || by.is_some() {
        let mut reader = csv::Reader::from_path(partial)
            .map_err(|e| GnomonError::io(partial, std::io::Error::other(e.to_string())))?;
        let mut batch = Batch::new(schema);
        for (line, rec) in reader.records().enumerate() {
            let rec = rec.map_err(|e| GnomonError::Job {
                path: partial.to_path_buf(),
                message: format!("line {}: {e}", line + 2),
            })?;
            if let Some(c) = by {
                let value: f64 = rec[c].parse().unwrap_or(f64::NAN);
                if &rec[status_col] == "ok" && !value.is_nan() {
                    let set: u64 = rec[0].parse().unwrap_or(0);
                    ranked.push(Ranked { set, value });
                    if ranked.len() > 2 * k.max(1) {
                        keep_best(&mut ranked);
                    }
                }
            }
            if let Some(w) = writer.as_mut() {
                push_record(&mut batch, &rec, partial, line)?;
                if batch.rows() == 65_536 {
                    w.write(&batch)?;
                    batch = Batch::new(schema);
                }
            }
        }
        if let Some(mut w) = writer {
            if batch.rows() > 0 {
                w.write(&batch)?;
            }
            w.finish()?;
        }
    }
    if convert {
        std::fs::remove_file(partial).map_err(io(partial))?;
    } else {
        std::fs::rename(partial, out).map_err(io(out))?;
    }
    keep_best(&mut ranked);
    Ok(ranked)
}

/// Checks one summary row as read back from a partial file: the schema's column count, a known
/// status, integers and booleans where the schema has them, and for an `ok` row every float
/// present and finite (an invalid row's floats are empty).
fn check_row(rec: &csv::StringRecord, schema: &[table::Column]) -> std::result::Result<(), String> {
    if rec.len() != schema.len() {
        return Err(format!(
            "{} fields, a summary row has {}",
            rec.len(),
            schema.len()
        ));
    }
    let status = &rec[1];
    if !table::STATUS_CODES.contains(&status) {
        return Err(format!("status `{status}` is not a status gnomon writes"));
    }
    for (c, field) in schema.iter().zip(rec.iter()) {
        let ok = match c.kind {
            Kind::U64 => field.parse::<u64>().is_ok(),
            Kind::Bool => field == "true" || field == "false",
            Kind::F64 if status == "ok" => field.parse::<f64>().is_ok_and(f64::is_finite),
            Kind::F64 => field.is_empty() || field.parse::<f64>().is_ok(),
            Kind::Str => true,
        };
        if !ok {
            return Err(format!(
                "{} = `{field}` is not valid for a{} row",
                c.name,
                if status == "ok" { "n ok" } else { "n invalid" }
            ));
        }
    }
    Ok(())
}

fn push_record(batch: &mut Batch, rec: &csv::StringRecord, path: &Path, line: usize) -> Result<()> {
    for (i, col) in batch.columns.iter_mut().enumerate() {
        let field = &rec[i];
        let bad = || GnomonError::Job {
            path: path.to_path_buf(),
            message: format!("line {}, field {}: `{field}`", line + 2, i + 1),
        };
        match col {
            Values::U64(v) => v.push(field.parse().map_err(|_| bad())?),
            Values::F64(v) if field.is_empty() => v.push(f64::NAN),
            Values::F64(v) => v.push(field.parse().map_err(|_| bad())?),
            Values::Bool(v) => v.push(field == "true"),
            Values::Str(v) => v.push(field.to_string()),
        }
    }
    Ok(())
}

/// Reads a via-point table (`.csv` or `.parquet`) with columns `set`, `theta`, `phi`, `l`;
/// consecutive rows with the same `set` form one set. Angles in degrees unless `radians`.
pub fn read_points(path: &Path, radians: bool) -> Result<(Vec<u64>, Vec<SetSpec>)> {
    let bad = |message: String| GnomonError::Job {
        path: path.to_path_buf(),
        message,
    };
    // (set, (theta, phi, l), where: "line N" of a CSV or "row N" of a Parquet file).
    let mut rows: Vec<(u64, [f64; 3], usize)> = vec![];
    let place = if path.extension().and_then(|e| e.to_str()) == Some("csv") {
        "line"
    } else {
        "row"
    };
    match path.extension().and_then(|e| e.to_str()) {
        Some("csv") => {
            let mut r = csv::Reader::from_path(path).map_err(|e| bad(e.to_string()))?;
            let headers = r.headers().map_err(|e| bad(e.to_string()))?.clone();
            let col = |name: &str| {
                headers
                    .iter()
                    .position(|h| h == name)
                    .ok_or_else(|| bad(format!("no `{name}` column (need set, theta, phi, l)")))
            };
            let cols = [col("set")?, col("theta")?, col("phi")?, col("l")?];
            for (i, rec) in r.records().enumerate() {
                let line = i + 2;
                let rec = rec.map_err(|e| bad(format!("line {line}: {e}")))?;
                let get = |k: usize, name: &str| -> Result<&str> {
                    rec.get(cols[k])
                        .ok_or_else(|| bad(format!("line {line}: field `{name}` is missing")))
                };
                let set = get(0, "set")?;
                let set: u64 = set.trim().parse().map_err(|_| {
                    bad(format!(
                        "line {line}, field `set`: `{set}` is not a set number"
                    ))
                })?;
                let mut v = [0.0; 3];
                for (k, name) in [(1, "theta"), (2, "phi"), (3, "l")] {
                    let f = get(k, name)?;
                    v[k - 1] = f.trim().parse().map_err(|_| {
                        bad(format!(
                            "line {line}, field `{name}`: `{f}` is not a number"
                        ))
                    })?;
                }
                rows.push((set, v, line));
            }
        }
        Some("parquet") => {
            use arrow_array::{cast::AsArray, Array};
            use arrow_schema::DataType;
            let file = std::fs::File::open(path).map_err(io(path))?;
            let reader =
                parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder::try_new(file)
                    .map_err(|e| bad(e.to_string()))?
                    .build()
                    .map_err(|e| bad(e.to_string()))?;
            let mut row = 0usize;
            for rb in reader {
                let rb = rb.map_err(|e| bad(e.to_string()))?;
                let column = |name: &str, t: &DataType| -> Result<arrow_array::ArrayRef> {
                    let c = rb.column_by_name(name).ok_or_else(|| {
                        bad(format!("no `{name}` column (need set, theta, phi, l)"))
                    })?;
                    arrow_cast(c, t).map_err(|e| bad(format!("column `{name}`: {e}")))
                };
                let set = column("set", &DataType::UInt64)?;
                let set = set.as_primitive::<arrow_array::types::UInt64Type>();
                let vals: Vec<arrow_array::ArrayRef> = ["theta", "phi", "l"]
                    .iter()
                    .map(|n| column(n, &DataType::Float64))
                    .collect::<Result<_>>()?;
                let f: Vec<_> = vals
                    .iter()
                    .map(|a| a.as_primitive::<arrow_array::types::Float64Type>())
                    .collect();
                for i in 0..rb.num_rows() {
                    row += 1;
                    if set.is_null(i) || f.iter().any(|a| a.is_null(i)) {
                        return Err(bad(format!("row {row}: a value is missing")));
                    }
                    rows.push((
                        set.value(i),
                        [f[0].value(i), f[1].value(i), f[2].value(i)],
                        row,
                    ));
                }
            }
        }
        _ => {
            return Err(bad(
                "via-points must be .json (a job), .csv or .parquet".into()
            ))
        }
    }
    let mut ids = vec![];
    let mut sets: Vec<SetSpec> = vec![];
    let mut seen = std::collections::HashSet::new();
    for (id, [t, p, l], at) in rows {
        if ids.last() != Some(&id) {
            // A set's rows must be consecutive: set 0 after set 1 is refused, not made into a
            // second set 0 (which would silently split it).
            if !seen.insert(id) {
                return Err(bad(format!(
                    "{place} {at}: set {id} appears again after set {}; the rows of one set must be consecutive",
                    ids.last().copied().unwrap_or(id)
                )));
            }
            ids.push(id);
            sets.push(SetSpec::default());
        }
        let s = sets.last_mut().unwrap();
        let conv = |x: f64| if radians { x } else { x.to_radians() };
        s.theta.push(conv(t));
        s.phi.push(conv(p));
        s.l.push(l);
    }
    Ok((ids, sets))
}

/// Integer and float columns of any width, as the type the reader wants.
fn arrow_cast(
    c: &arrow_array::ArrayRef,
    t: &arrow_schema::DataType,
) -> std::result::Result<arrow_array::ArrayRef, String> {
    use arrow_array::{cast::AsArray, types::*, Array, Float64Array, UInt64Array};
    use arrow_schema::DataType as D;
    if c.data_type() == t {
        return Ok(c.clone());
    }
    let n = c.len();
    macro_rules! map {
        ($ty:ty, $out:ty, $conv:expr) => {{
            let a = c.as_primitive::<$ty>();
            let v: Vec<Option<_>> = (0..n)
                .map(|i| (!a.is_null(i)).then(|| $conv(a.value(i))))
                .collect();
            Ok(std::sync::Arc::new(<$out>::from(v)) as arrow_array::ArrayRef)
        }};
    }
    match (c.data_type(), t) {
        (D::Int64, D::UInt64) => map!(Int64Type, UInt64Array, |x: i64| x.max(0) as u64),
        (D::Int32, D::UInt64) => map!(Int32Type, UInt64Array, |x: i32| x.max(0) as u64),
        (D::UInt32, D::UInt64) => map!(UInt32Type, UInt64Array, |x: u32| x as u64),
        (D::Float32, D::Float64) => map!(Float32Type, Float64Array, |x: f32| x as f64),
        (D::Int64, D::Float64) => map!(Int64Type, Float64Array, |x: i64| x as f64),
        (D::Int32, D::Float64) => map!(Int32Type, Float64Array, |x: i32| x as f64),
        (D::UInt64, D::Float64) => map!(UInt64Type, Float64Array, |x: u64| x as f64),
        (from, to) => Err(format!("{from} cannot be read as {to}")),
    }
}

impl Sweep {
    /// A sweep over a job file's sets, with its arm and method.
    pub fn from_job(job: &Job, shard: (u64, u64), backend: &str) -> Self {
        let rad = |v: &[f64]| -> Vec<f64> {
            match job.angles {
                crate::io::job::Angles::Deg => v.iter().map(|d| d.to_radians()).collect(),
                crate::io::job::Angles::Rad => v.to_vec(),
            }
        };
        let sets = job
            .sets
            .iter()
            .map(|s| SetSpec {
                theta: rad(&s.theta),
                phi: rad(&s.phi),
                ..s.clone()
            })
            .collect::<Vec<_>>();
        Sweep {
            source: Source::Sets {
                ids: (0..sets.len() as u64).collect(),
                sets,
            },
            arm: job.arm,
            tangents: job.tangents.clone(),
            radial: job.radial,
            time: job.time,
            samples: job.samples,
            shard,
            backend: backend.to_string(),
        }
    }
}

/// Parses `K/N` with `0 <= K < N`.
pub fn parse_shard(s: &str) -> std::result::Result<(u64, u64), String> {
    let (k, n) = s
        .split_once('/')
        .ok_or_else(|| format!("`{s}`: a shard is K/N, e.g. 0/8"))?;
    let k: u64 = k
        .trim()
        .parse()
        .map_err(|_| format!("`{s}`: K is not a number"))?;
    let n: u64 = n
        .trim()
        .parse()
        .map_err(|_| format!("`{s}`: N is not a number"))?;
    if n == 0 || k >= n {
        return Err(format!("`{s}`: need 0 <= K < N"));
    }
    Ok((k, n))
}
