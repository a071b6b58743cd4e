//! Merging the outputs of a sharded sweep into one file ordered by set: the parts are checked
//! to be the shards of one sweep (the same identity but for the shard, shard `K/N` each once,
//! none missing), then streamed through a k-way merge on `set`, so memory stays bounded by one
//! row a part and one output batch, whatever the row count.

use super::partial::{check_row, first_difference, push_record, sweep_identity_path};
use crate::error::{GnomonError, InputError, Result};
use crate::io::table::{self, Batch, Column};
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::path::{Path, PathBuf};

/// What a merge wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Merged {
    /// Rows written (one per set of the sweep).
    pub rows: u64,
    /// Shards merged (N of `K/N`).
    pub shards: u64,
}

fn bad(path: &Path, message: String) -> GnomonError {
    InputError::Job {
        path: path.to_path_buf(),
        message,
    }
    .into()
}

/// A part's identity without its shard, and the shard.
fn identity(part: &Path) -> Result<(serde_json::Value, (u64, u64))> {
    let side = sweep_identity_path(part);
    let text = std::fs::read_to_string(&side).map_err(|_| {
        bad(
            part,
            format!(
                "no {} beside it: not the output of a finished gnomon sweep",
                side.display()
            ),
        )
    })?;
    let mut v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| bad(&side, format!("not a sweep identity: {e}")))?;
    let shard = v
        .get("shard")
        .and_then(|s| Some((s.get(0)?.as_u64()?, s.get(1)?.as_u64()?)))
        .ok_or_else(|| bad(&side, "no shard in the sweep identity".into()))?;
    if let Some(o) = v.as_object_mut() {
        o.remove("shard");
    }
    Ok((v, shard))
}

/// The number of sets of the sweep an identity describes.
fn set_count(v: &serde_json::Value) -> Option<u64> {
    let source = v.get("source")?;
    source
        .get("Generated")
        .or_else(|| source.get("Sets"))?
        .get("count")?
        .as_u64()
}

/// Rows of one part, as the strings a CSV partial file holds (so every format reads alike).
type Rows = Box<dyn Iterator<Item = Result<csv::StringRecord>>>;

fn rows_of(part: &Path, schema: &[Column]) -> Result<Rows> {
    let names: Vec<&str> = schema.iter().map(|c| c.name).collect();
    match table::Format::of(part)? {
        table::Format::Csv => {
            let mut r = csv::Reader::from_path(part).map_err(|e| GnomonError::csv(part, e))?;
            let header = r.headers().map_err(|e| GnomonError::csv(part, e))?.clone();
            if header.iter().collect::<Vec<_>>() != names {
                return Err(bad(
                    part,
                    "its columns are not those of the other parts (a sweep summary's, with or without points)".into(),
                ));
            }
            let path = part.to_path_buf();
            Ok(Box::new(r.into_records().map(move |rec| {
                rec.map_err(|e| GnomonError::csv(&path, e))
            })))
        }
        #[cfg(feature = "parquet")]
        table::Format::Parquet => crate::io::parquet::read_rows(part, &names),
        other => Err(bad(
            part,
            format!("{other:?} parts cannot be merged: write the shards as .csv or .parquet"),
        )),
    }
}

/// Merges the parts (the outputs of shards `0/N .. N-1/N` of one sweep, in any order) into
/// `out` (any table format), ordered by set, and writes `OUT.sweep.json` for the whole sweep.
pub fn merge(parts: &[PathBuf], out: &Path) -> Result<Merged> {
    merge_with(parts, out, true)
}

/// [`merge`], with the parts' via-point columns left out of `out` when `points` is false (so
/// that parts with points merge into `.npz` or `.npy`, which cannot hold lists); the merged
/// identity then says `"points": false`.
pub fn merge_with(parts: &[PathBuf], out: &Path, points: bool) -> Result<Merged> {
    let first = parts
        .first()
        .ok_or_else(|| bad(out, "no parts given".into()))?;
    table::Format::of(out)?;
    let (base, (k0, n)) = identity(first)?;
    let mut seen: Vec<Option<&Path>> = vec![None; n as usize];
    // Each part's shard K (of N), for the rows' membership: set % N == K.
    let mut shard_of = Vec::with_capacity(parts.len());
    for part in parts {
        let (v, (k, m)) = identity(part)?;
        if v != base {
            let field = first_difference(&v.to_string(), &base.to_string());
            return Err(bad(
                part,
                format!(
                    "not a shard of the same sweep as {}: its {field} differs",
                    first.display()
                ),
            ));
        }
        if m != n || k >= n {
            return Err(bad(
                part,
                format!(
                    "it is shard {k}/{m}, while {} is shard {k0}/{n}: the parts of one sweep \
                     share N",
                    first.display()
                ),
            ));
        }
        shard_of.push(k);
        if let Some(other) = seen[k as usize].replace(part) {
            return Err(bad(
                part,
                format!("shard {k}/{n} twice (also {})", other.display()),
            ));
        }
    }
    if let Some(k) = seen.iter().position(Option::is_none) {
        return Err(bad(
            out,
            format!("shard {k}/{n} is missing (give all {n} parts)"),
        ));
    }
    let total =
        set_count(&base).ok_or_else(|| bad(first, "no set count in its identity".into()))?;
    // The first part says whether rows carry their via-points; every part must agree.
    let schema = [table::summary_schema(), table::summary_schema_with_points()]
        .into_iter()
        .find(|s| rows_of(first, s).is_ok())
        .ok_or_else(|| bad(first, "its columns are not a sweep summary's".into()))?;
    let mut readers: Vec<Rows> = parts
        .iter()
        .map(|p| rows_of(p, &schema))
        .collect::<Result<_>>()?;
    let next = |r: &mut Rows, i: usize| -> Result<Option<(u64, csv::StringRecord)>> {
        let part = &parts[i];
        match r.next().transpose()? {
            None => Ok(None),
            Some(rec) => {
                check_row(&rec, &schema).map_err(|m| bad(part, m))?;
                let key: u64 = rec[0].parse().expect("checked by check_row");
                // A row of another shard, or past the sweep's sets, is not this part's: the
                // set it stands in for would be lost.
                let k = shard_of[i];
                if key >= total || key % n != k {
                    return Err(bad(
                        part,
                        format!(
                            "it holds set {key}, which is not in shard {k}/{n} of a sweep of \
                             {total} sets"
                        ),
                    ));
                }
                Ok(Some((key, rec)))
            }
        }
    };
    let mut heads: Vec<Option<csv::StringRecord>> = vec![None; parts.len()];
    let mut heap = BinaryHeap::new();
    for (i, r) in readers.iter_mut().enumerate() {
        if let Some((key, rec)) = next(r, i)? {
            heap.push(Reverse((key, i)));
            heads[i] = Some(rec);
        }
    }
    let with_points = schema.len() > table::summary_schema().len();
    let drop_points = with_points && !points;
    let out_schema = if drop_points {
        table::summary_schema()
    } else {
        schema.clone()
    };
    let mut w = table::create(out, &out_schema)?;
    let mut batch = Batch::new(&out_schema);
    let (mut rows, mut last): (u64, Option<(u64, usize)>) = (0, None);
    let mut counts = vec![0u64; parts.len()];
    while let Some(Reverse((key, i))) = heap.pop() {
        if let Some((prev, j)) = last {
            if key <= prev {
                return Err(bad(
                    &parts[i],
                    format!(
                        "set {key} comes again (or out of order) after set {prev} of {}",
                        parts[j].display()
                    ),
                ));
            }
        }
        last = Some((key, i));
        let mut rec = heads[i].take().expect("a head per heap entry");
        if drop_points {
            rec = rec.iter().take(out_schema.len()).collect();
        }
        push_record(&mut batch, &rec, &parts[i], rows as usize)?;
        rows += 1;
        counts[i] += 1;
        if batch.rows() == 65_536 {
            w.write(&batch)?;
            batch = Batch::new(&out_schema);
        }
        if let Some((key, rec)) = next(&mut readers[i], i)? {
            heap.push(Reverse((key, i)));
            heads[i] = Some(rec);
        }
    }
    if rows != total {
        // Shard K of N holds the sets K, K + N, ... below the total: name the part short of it.
        let short = (0..parts.len()).find(|&i| {
            let k = shard_of[i];
            let want = if total > k {
                (total - k - 1) / n + 1
            } else {
                0
            };
            counts[i] != want
        });
        let which = short.map_or("a part".to_string(), |i| {
            format!(
                "{} (shard {}/{n}) holds {} of its sets",
                parts[i].display(),
                shard_of[i],
                counts[i]
            )
        });
        return Err(bad(
            out,
            format!(
                "the parts hold {rows} rows, the sweep has {total} sets: {which}, it is incomplete"
            ),
        ));
    }
    if batch.rows() > 0 {
        w.write(&batch)?;
    }
    w.finish()?;
    let mut whole = base;
    whole["shard"] = serde_json::json!([0, 1]);
    if drop_points {
        whole["points"] = serde_json::json!(false);
    }
    let side = sweep_identity_path(out);
    std::fs::write(&side, serde_json::to_string_pretty(&whole).expect("JSON"))
        .map_err(|e| GnomonError::io(&side, e))?;
    Ok(Merged { rows, shards: n })
}

/// A job (radians) that reproduces the row of set `set` in the sweep output `file`: the
/// sweep's arm and method from `FILE.sweep.json`, the set's via-points from the row's point
/// columns, or regenerated from the identity of a generated sweep.
pub fn job_for_set(file: &Path, set: u64) -> Result<crate::io::job::Job> {
    let side = sweep_identity_path(file);
    let text = std::fs::read_to_string(&side).map_err(|_| {
        bad(
            file,
            format!(
                "no {} beside it: not the output of a finished gnomon sweep",
                side.display()
            ),
        )
    })?;
    let identity: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| bad(&side, format!("not a sweep identity: {e}")))?;
    let generated = identity["source"].get("Generated").is_some();
    let mut method = identity.clone();
    // A file's sets are in the identity only as a count and a digest: take them from the row.
    if !generated {
        method["source"] = serde_json::json!({"Sets": {"ids": [], "sets": []}});
    }
    let sweep: super::Sweep = serde_json::from_value(method)
        .map_err(|e| bad(&side, format!("not a sweep identity: {e}")))?;
    let with_points = table::summary_schema_with_points();
    let points = rows_of(file, &with_points).ok();
    if let Some(rows) = points {
        for rec in rows {
            let rec = rec?;
            if rec[0].parse::<u64>().ok() != Some(set) {
                continue;
            }
            let n = with_points.len();
            let list = |k: usize| -> Result<Vec<f64>> {
                rec[n - 3 + k]
                    .split(';')
                    .map(|x| {
                        x.parse()
                            .map_err(|_| bad(file, format!("set {set}: bad via-points")))
                    })
                    .collect()
            };
            let spec = crate::io::job::SetSpec {
                theta: list(0)?,
                phi: list(1)?,
                l: list(2)?,
                polar_tangents: None,
                radial_tangents: None,
                id: Some(set),
                times: None,
            };
            let mut job = sweep.job_of(&[])?;
            job.sets = vec![spec];
            return Ok(job);
        }
        return Err(bad(file, format!("no row for set {set}")));
    }
    if !generated {
        return Err(bad(
            file,
            "its rows carry no via-points and its sets came from a file: sweep with --points"
                .into(),
        ));
    }
    let index = sweep
        .index_of(set)
        .ok_or_else(|| bad(file, format!("set {set} is not one of this sweep's sets")))?;
    sweep.job_of(&[index])
}
