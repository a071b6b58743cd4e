//! Via-point tables (`.csv`, `.parquet`) with columns `set`, `theta`, `phi`, `l`, one row a
//! via-point, as `gnomon sweep --input` reads them.

use crate::error::{GnomonError, InputError, Result};
use crate::io::job::SetSpec;
use std::path::Path;

/// Reads a via-point table (`.csv` or `.parquet`) with columns `set`, `theta`, `phi`, `l`;
/// consecutive rows with the same `set` form one set. Angles in degrees unless `radians`.
///
/// A Parquet table whose `theta`, `phi`, `l` are lists holds one set a row: a sweep's own
/// output with its via-points (`sweep --points`), which are radians and metres whatever
/// `radians` says, so that a sweep's rows can be swept again as they are.
pub fn read_points(path: &Path, radians: bool) -> Result<(Vec<u64>, Vec<SetSpec>)> {
    let bad = |message: String| {
        GnomonError::Input(InputError::Job {
            path: path.to_path_buf(),
            message,
        })
    };
    let place = if path.extension().and_then(|e| e.to_str()) == Some("csv") {
        "line"
    } else {
        "row"
    };
    let mut sets = SetsBuilder::new(radians);
    // A row: (set, (theta, phi, l), where: "line N" of a CSV or "row N" of a Parquet file).
    let mut push = |id: u64, point: [f64; 3], at: usize| {
        sets.push(id, point).map_err(|(id, before)| {
            bad(format!(
                "{place} {at}: set {id} appears again after set {before}; the rows of one set must be consecutive"
            ))
        })
    };
    match path.extension().and_then(|e| e.to_str()) {
        Some("csv") => {
            let mut r = csv::Reader::from_path(path).map_err(|e| GnomonError::csv(path, e))?;
            let headers = r.headers().map_err(|e| GnomonError::csv(path, e))?.clone();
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
                push(set, v, line)?;
            }
        }
        #[cfg(feature = "parquet")]
        Some("parquet") => {
            use arrow_array::{cast::AsArray, Array};
            use arrow_schema::DataType;
            use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
            let file = std::fs::File::open(path).map_err(super::io_err(path))?;
            let builder =
                ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| parquet_err(path, e))?;
            let listed = builder
                .schema()
                .field_with_name("theta")
                .is_ok_and(|f| matches!(f.data_type(), DataType::List(_)));
            let reader = builder.build().map_err(|e| parquet_err(path, e))?;
            if listed {
                return read_listed(path, reader);
            }
            let mut row = 0usize;
            for rb in reader {
                let rb = rb.map_err(|e| parquet_err(path, e.into()))?;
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
                    .map(AsArray::as_primitive::<arrow_array::types::Float64Type>)
                    .collect();
                for i in 0..rb.num_rows() {
                    row += 1;
                    if set.is_null(i) || f.iter().any(|a| a.is_null(i)) {
                        return Err(bad(format!("row {row}: a value is missing")));
                    }
                    push(
                        set.value(i),
                        [f[0].value(i), f[1].value(i), f[2].value(i)],
                        row,
                    )?;
                }
            }
        }
        _ => {
            return Err(bad(
                "via-points must be .json (a job), .csv or .parquet".into()
            ))
        }
    }
    Ok((sets.ids, sets.sets))
}

/// [`read_points`] of a Parquet table of one set a row, with list columns (radians).
#[cfg(feature = "parquet")]
fn read_listed(
    path: &Path,
    reader: parquet::arrow::arrow_reader::ParquetRecordBatchReader,
) -> Result<(Vec<u64>, Vec<SetSpec>)> {
    use arrow_array::{cast::AsArray, types::Float64Type, types::UInt64Type, Array};
    let bad = |message: String| {
        GnomonError::Input(InputError::Job {
            path: path.to_path_buf(),
            message,
        })
    };
    let mut sets = SetsBuilder::new(true);
    let mut row = 0usize;
    for rb in reader {
        let rb = rb.map_err(|e| parquet_err(path, e.into()))?;
        let column = |name: &str| {
            rb.column_by_name(name)
                .ok_or_else(|| bad(format!("no `{name}` column (need set, theta, phi, l)")))
        };
        let set = arrow_cast(column("set")?, &arrow_schema::DataType::UInt64)
            .map_err(|e| bad(format!("column `set`: {e}")))?;
        let set = set.as_primitive::<UInt64Type>();
        let lists: Vec<_> = ["theta", "phi", "l"]
            .iter()
            .map(|n| {
                column(n)?
                    .as_list_opt::<i32>()
                    .ok_or_else(|| bad(format!("column `{n}`: not a list like `theta`")))
            })
            .collect::<Result<_>>()?;
        for i in 0..rb.num_rows() {
            row += 1;
            if set.is_null(i) || lists.iter().any(|a| a.is_null(i)) {
                return Err(bad(format!("row {row}: a value is missing")));
            }
            let values: Vec<_> = lists.iter().map(|a| a.value(i)).collect();
            let f: Vec<_> = values
                .iter()
                .map(|v| v.as_primitive_opt::<Float64Type>())
                .collect::<Option<_>>()
                .ok_or_else(|| bad(format!("row {row}: the lists must hold float64")))?;
            if f.iter()
                .any(|a| a.len() != f[0].len() || a.null_count() > 0)
            {
                return Err(bad(format!(
                    "row {row}: theta, phi and l must be lists of one length, without nulls"
                )));
            }
            for k in 0..f[0].len() {
                sets.push(set.value(i), [f[0].value(k), f[1].value(k), f[2].value(k)])
                    .map_err(|(id, _)| bad(format!("row {row}: set {id} appears twice")))?;
            }
        }
    }
    Ok((sets.ids, sets.sets))
}

/// Sets from a table's rows as they are read (no copy of the rows is kept).
struct SetsBuilder {
    ids: Vec<u64>,
    sets: Vec<SetSpec>,
    seen: std::collections::HashSet<u64>,
    radians: bool,
}

impl SetsBuilder {
    fn new(radians: bool) -> Self {
        SetsBuilder {
            ids: Vec::new(),
            sets: Vec::new(),
            seen: std::collections::HashSet::new(),
            radians,
        }
    }

    /// A row of set `id`; `Err((id, set before))` when a set's rows are not consecutive.
    fn push(&mut self, id: u64, [t, p, l]: [f64; 3]) -> std::result::Result<(), (u64, u64)> {
        if self.ids.last() != Some(&id) {
            // A set's rows must be consecutive: set 0 after set 1 is refused, not made into a
            // second set 0 (which would silently split it).
            if !self.seen.insert(id) {
                return Err((id, self.ids.last().copied().unwrap_or(id)));
            }
            // Room for as many via-points as the set before had: sets are mostly alike.
            let room = self.sets.last().map_or(0, |s| s.theta.len());
            self.ids.push(id);
            self.sets.push(SetSpec {
                theta: Vec::with_capacity(room),
                phi: Vec::with_capacity(room),
                l: Vec::with_capacity(room),
                ..SetSpec::default()
            });
        }
        let s = self.sets.last_mut().expect("a set was pushed");
        let conv = |x: f64| if self.radians { x } else { x.to_radians() };
        s.theta.push(conv(t));
        s.phi.push(conv(p));
        s.l.push(l);
        Ok(())
    }
}

/// Integer and float columns of any width, as the type the reader wants.
#[cfg(feature = "parquet")]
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

#[cfg(feature = "parquet")]
fn parquet_err(path: &Path, e: parquet::errors::ParquetError) -> GnomonError {
    crate::error::OutputError::Parquet {
        path: path.to_path_buf(),
        source: std::sync::Arc::new(e),
    }
    .into()
}
