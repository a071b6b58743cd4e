//! `gnomon sets`: via-point sets out, as a job file (`.json`) or a via-point table (`.csv`,
//! `.parquet`): exactly what `eval --job` and `sweep --input` read, so a row found by a sweep
//! leads back to its trajectory.

use super::sweep::{describe, GeneratorArgs};
use clap::Args;
use gnomon::error::InputError;
use gnomon::io::table::{self, Batch, Column, Kind, Values};
use gnomon::io::AtomicFile;
use gnomon::{GnomonError, Result};
use std::io::Write;
use std::path::PathBuf;

#[derive(Args)]
pub(super) struct SetsArgs {
    #[command(flatten)]
    from: GeneratorArgs,
    /// Only these sets, by the number a sweep prints for them (comma separated).
    #[arg(long, value_delimiter = ',')]
    index: Vec<u64>,
    /// Output: a job (.json, radians: `eval --job` reproduces the sets' sweep rows) or a
    /// via-point table (.csv, .parquet; theta and phi in the unit of --table-angles).
    #[arg(long)]
    out: PathBuf,
    /// Unit of theta and phi in a written table (rad round-trips exactly).
    #[arg(long, default_value = "deg", value_parser = ["deg", "rad"])]
    table_angles: String,
}

pub(super) fn run(a: SetsArgs) -> Result<()> {
    gnomon::io::refuse_same_paths(&[("--input", a.from.input.as_ref()), ("--out", Some(&a.out))])?;
    let sweep = describe(&a.from, (0, 1))?;
    let indices: Vec<u64> = if a.index.is_empty() {
        sweep.indices().collect()
    } else {
        a.index
            .iter()
            .map(|&id| {
                sweep.index_of(id).ok_or_else(|| {
                    GnomonError::from(InputError::BadOption {
                        option: "index",
                        message: format!("set {id} is not one of this sweep's sets"),
                    })
                })
            })
            .collect::<Result<_>>()?
    };
    let job = sweep.job_of(&indices)?;
    match a.out.extension().and_then(|e| e.to_str()) {
        Some("json") => {
            let mut file = AtomicFile::create(&a.out)?;
            writeln!(file, "{}", job.to_json()).map_err(|e| GnomonError::io(&a.out, e))?;
            file.commit()?;
        }
        _ => {
            // Only what `sweep --input` reads back, and only what a table can hold.
            let refuse = |message: String| {
                Err(GnomonError::from(InputError::BadOption {
                    option: "out",
                    message,
                }))
            };
            match table::Format::of(&a.out)? {
                table::Format::Csv | table::Format::Parquet => {}
                _ => {
                    return refuse(format!(
                        "{}: a via-point table is .csv or .parquet (what sweep --input reads), \
                         or write a job (.json)",
                        a.out.display()
                    ))
                }
            }
            if job.sets.iter().any(|s| s.times.is_some()) {
                return refuse(format!(
                    "{}: the sets carry via-point times, which a via-point table has no column \
                     for: write a job (.json), which keeps them",
                    a.out.display()
                ));
            }
            let schema: Vec<Column> = ["set", "theta", "phi", "l"]
                .iter()
                .map(|&name| Column {
                    name,
                    kind: if name == "set" { Kind::U64 } else { Kind::F64 },
                })
                .collect();
            let angle = |x: f64| {
                if a.table_angles == "rad" {
                    x
                } else {
                    x.to_degrees()
                }
            };
            let mut batch = Batch::new(&schema);
            for s in &job.sets {
                let n = s.theta.len();
                let id = s.id.unwrap_or(0);
                if let [Values::U64(set), Values::F64(t), Values::F64(p), Values::F64(l)] =
                    &mut batch.columns[..]
                {
                    set.extend(std::iter::repeat_n(id, n));
                    t.extend(s.theta.iter().map(|&x| angle(x)));
                    p.extend(s.phi.iter().map(|&x| angle(x)));
                    l.extend(&s.l);
                }
            }
            let mut w = table::create(&a.out, &schema)?;
            w.write(&batch)?;
            w.finish()?;
        }
    }
    eprintln!("gnomon: {} set(s) -> {}", job.sets.len(), a.out.display());
    Ok(())
}
