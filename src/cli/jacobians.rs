//! `gnomon jacobians`: the dense Jacobians of chosen sets of a job (docs/model.md §13), the
//! derivative of q, P and Q at every sample with respect to every via-point coordinate, streamed
//! set by set into a table (.csv, .parquet, .npz or .npy) like `eval --out`.

use clap::Args;
use gnomon::grad::{self, JACOBIAN_COLUMNS};
use gnomon::io::table::{self, Batch, Column, Kind, Values};
use gnomon::io::Job;
use gnomon::Result;
use std::path::PathBuf;

#[derive(Args)]
pub(super) struct JacobiansArgs {
    /// The job file (JSON).
    #[arg(long)]
    job: PathBuf,
    /// The sets, by their index in the job (comma separated).
    #[arg(long, value_delimiter = ',', required = true)]
    sets: Vec<usize>,
    /// The table: one row per set, sample and via-point; `COL_dtheta`, `COL_dphi`, `COL_dl`
    /// for each of theta, phi, l, x, y, z, q1, q2, q3 (rad and m in the denominators).
    #[arg(long)]
    out: PathBuf,
    /// Samples per set (default: the job's).
    #[arg(long)]
    samples: Option<usize>,
}

/// `COL_dCOORD` for every column and coordinate, in the table's order.
const DERIVATIVES: [&str; 27] = [
    "theta_dtheta",
    "theta_dphi",
    "theta_dl",
    "phi_dtheta",
    "phi_dphi",
    "phi_dl",
    "l_dtheta",
    "l_dphi",
    "l_dl",
    "x_dtheta",
    "x_dphi",
    "x_dl",
    "y_dtheta",
    "y_dphi",
    "y_dl",
    "z_dtheta",
    "z_dphi",
    "z_dl",
    "q1_dtheta",
    "q1_dphi",
    "q1_dl",
    "q2_dtheta",
    "q2_dphi",
    "q2_dl",
    "q3_dtheta",
    "q3_dphi",
    "q3_dl",
];

fn schema() -> Vec<Column> {
    let mut cols = vec![
        Column {
            name: "set",
            kind: Kind::U64,
        },
        Column {
            name: "sample",
            kind: Kind::U64,
        },
        Column {
            name: "via_point",
            kind: Kind::U64,
        },
    ];
    cols.extend(DERIVATIVES.iter().map(|&name| Column {
        name,
        kind: Kind::F64,
    }));
    cols
}

pub(super) fn run(a: JacobiansArgs) -> Result<()> {
    gnomon::io::refuse_same_paths(&[("--job", Some(&a.job)), ("--out", Some(&a.out))])?;
    table::Format::of(&a.out)?;
    let job = Job::read(&a.job)?;
    job.check_method()?;
    let samples = a.samples.unwrap_or(job.samples);
    let plan = job.plan();
    plan.check_sets(&a.sets)?;
    debug_assert_eq!(JACOBIAN_COLUMNS.len() * 3, DERIVATIVES.len());
    let schema = schema();
    let mut w = table::create(&a.out, &schema)?;
    for &set in &a.sets {
        // One set at a time: a set's Jacobian is its samples x 9 x 3n entries.
        let j = grad::sample_jacobians(&plan, set, &job.arm, samples)?;
        let rows = samples * j.via_points;
        let label = plan.label(set) as u64;
        let mut ids = [vec![], vec![], vec![]];
        let mut values: Vec<Vec<f64>> = (0..27).map(|_| Vec::with_capacity(rows)).collect();
        for k in 0..samples {
            for i in 0..j.via_points {
                ids[0].push(label);
                ids[1].push(k as u64);
                ids[2].push(i as u64);
                for c in 0..9 {
                    let d = j.at(k, c, i);
                    for (x, v) in d.iter().enumerate() {
                        values[3 * c + x].push(*v);
                    }
                }
            }
        }
        let batch = Batch {
            columns: ids
                .into_iter()
                .map(Values::U64)
                .chain(values.into_iter().map(Values::F64))
                .collect(),
        };
        w.write(&batch)?;
    }
    w.finish()
}
