//! The durable partial file of a sweep: `OUT.partial.csv` (complete rows, flushed chunk by
//! chunk) beside `OUT.partial.json` (the sweep's identity), and reading it back on resume.

use super::Sweep;
use crate::error::{GnomonError, InputError, Result};
use crate::io::table::{self, Batch, Kind, Values};
use std::io::BufRead;
use std::path::{Path, PathBuf};

pub(crate) fn io(path: &Path) -> impl Fn(std::io::Error) -> GnomonError + '_ {
    move |e| GnomonError::io(path, e)
}

/// `OUT.partial.csv`: the durable partial file of a sweep into `out`.
pub fn partial_path(out: &Path) -> PathBuf {
    let mut p = out.as_os_str().to_owned();
    p.push(".partial.csv");
    PathBuf::from(p)
}

/// `OUT.sweep.json`: the identity of the finished sweep whose rows are in `out` (what `gnomon
/// merge` checks shards by).
pub fn sweep_identity_path(out: &Path) -> PathBuf {
    let mut p = out.as_os_str().to_owned();
    p.push(".sweep.json");
    PathBuf::from(p)
}

/// The first field (`source`, `arm`, `tangents`, ..., or a nested `arm.l2`) in which two
/// sweep identities differ, named for an error message.
pub fn first_difference(a: &str, b: &str) -> String {
    fn walk(a: &serde_json::Value, b: &serde_json::Value, path: &str) -> Option<String> {
        use serde_json::Value::Object;
        match (a, b) {
            (Object(x), Object(y)) => {
                let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
                keys.dedup();
                keys.into_iter().find_map(|k| {
                    let sub = if path.is_empty() {
                        k.clone()
                    } else {
                        format!("{path}.{k}")
                    };
                    match (x.get(k), y.get(k)) {
                        (Some(u), Some(v)) => walk(u, v, &sub),
                        _ => Some(sub),
                    }
                })
            }
            _ if a == b => None,
            _ => Some(path.to_string()),
        }
    }
    match (serde_json::from_str(a), serde_json::from_str(b)) {
        (Ok(x), Ok(y)) => walk(&x, &y, "").map_or("identity".into(), |f| format!("`{f}`")),
        _ => "identity file".into(),
    }
}

pub(crate) fn identity_path(out: &Path) -> PathBuf {
    let mut p = out.as_os_str().to_owned();
    p.push(".partial.json");
    PathBuf::from(p)
}

/// Complete rows already in a partial file, after cutting off a torn last line. Checks the
/// header and that the rows are this sweep's first rows, in order.
pub(crate) fn recover(partial: &Path, sweep: &Sweep, schema: &[table::Column]) -> Result<u64> {
    let header = schema.iter().map(|c| c.name).collect::<Vec<_>>().join(",");
    let bad = |message: String| {
        GnomonError::Input(InputError::Job {
            path: partial.to_path_buf(),
            message,
        })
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
        let Some(Ok(rec)) = rec else {
            return Err(bad(format!(
                "line {}: not a CSV row: remove the file to start over",
                rows + 2
            )));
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

/// Checks one summary row as read back from a partial file: the schema's column count, a known
/// status, integers and booleans where the schema has them, and for an `ok` row every float
/// present and finite (an invalid row's floats are empty).
pub(crate) fn check_row(
    rec: &csv::StringRecord,
    schema: &[table::Column],
) -> std::result::Result<(), String> {
    if rec.len() != schema.len() {
        return Err(format!(
            "{} fields, a summary row has {}",
            rec.len(),
            schema.len()
        ));
    }
    let status = &rec[1];
    if !table::is_status(status) {
        return Err(format!("status `{status}` is not a status gnomon writes"));
    }
    for (c, field) in schema.iter().zip(rec.iter()) {
        let ok = match c.kind {
            Kind::U64 => field.parse::<u64>().is_ok(),
            Kind::Bool => field == "true" || field == "false",
            // Without limits an ok row has no limit_ratio; a row of the f64 reference has no
            // error_bound (only f32 GPU rows carry one).
            Kind::F64
                if status == "ok"
                    && matches!(c.name, "limit_ratio" | "error_bound")
                    && field.is_empty() =>
            {
                true
            }
            Kind::F64 if status == "ok" => field.parse::<f64>().is_ok_and(f64::is_finite),
            Kind::F64 => field.is_empty() || field.parse::<f64>().is_ok(),
            Kind::Str if c.name == "binding" => {
                field.is_empty() || crate::limits::LIMIT_NAMES.contains(&field)
            }
            Kind::Str => true,
            Kind::F32 => field.is_empty() || field.parse::<f32>().is_ok(),
            Kind::F64List => field.is_empty() || field.split(';').all(|x| x.parse::<f64>().is_ok()),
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

pub(crate) fn push_record(
    batch: &mut Batch,
    rec: &csv::StringRecord,
    path: &Path,
    line: usize,
) -> Result<()> {
    for (i, col) in batch.columns.iter_mut().enumerate() {
        let field = &rec[i];
        let bad = || {
            GnomonError::Input(InputError::Job {
                path: path.to_path_buf(),
                message: format!("line {}, field {}: `{field}`", line + 2, i + 1),
            })
        };
        match col {
            Values::U64(v) => v.push(field.parse().map_err(|_| bad())?),
            Values::F64(v) if field.is_empty() => v.push(f64::NAN),
            Values::F64(v) => v.push(field.parse().map_err(|_| bad())?),
            Values::Bool(v) => v.push(field == "true"),
            Values::Str(v) => v.push(field.to_string()),
            Values::F32(v) if field.is_empty() => v.push(f32::NAN),
            Values::F32(v) => v.push(field.parse().map_err(|_| bad())?),
            Values::F64List(v) => v.push(if field.is_empty() {
                vec![]
            } else {
                field
                    .split(';')
                    .map(|x| x.parse().map_err(|_| bad()))
                    .collect::<Result<_>>()?
            }),
        }
    }
    Ok(())
}
