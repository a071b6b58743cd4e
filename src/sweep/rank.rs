//! Ranking a sweep's rows: the best k ok rows by one numeric summary column, with memory
//! bounded by 2k whatever the row count.

use crate::error::{GnomonError, InputError, Result};
use crate::io::table::{Column, Kind};
use std::path::Path;

/// One of the best rows: the set's key and the ranking value.
#[derive(Clone, Debug, PartialEq)]
pub struct Ranked {
    /// The set's key (its index, or its id from a via-point table).
    pub set: u64,
    /// Its value of the ranking column.
    pub value: f64,
}

/// Which rows to rank: the best `k` by the summary column `by`, largest first when
/// `descending`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TopK {
    /// A numeric summary column (`energy`, `peak_q2`, ...).
    pub by: String,
    /// How many rows to keep.
    pub k: usize,
    /// Largest first instead of smallest first.
    pub descending: bool,
}

impl TopK {
    /// The position of the ranking column in `schema`, or an error naming it (`out` is the
    /// sweep's output, which the error names).
    pub(crate) fn column(&self, schema: &[Column], out: &Path) -> Result<usize> {
        schema
            .iter()
            .position(|c| c.name == self.by && c.kind != Kind::Str)
            .ok_or_else(|| {
                GnomonError::Input(InputError::Job {
                    path: out.to_path_buf(),
                    message: format!("--by {}: not a numeric summary column", self.by),
                })
            })
    }
}

/// The best rows seen so far.
pub(crate) struct Ranking<'a> {
    top: &'a TopK,
    rows: Vec<Ranked>,
}

impl<'a> Ranking<'a> {
    pub(crate) fn new(top: &'a TopK) -> Self {
        Ranking { top, rows: vec![] }
    }

    /// Offers one ok row; NaN values never rank.
    pub(crate) fn offer(&mut self, set: u64, value: f64) {
        if value.is_nan() {
            return;
        }
        self.rows.push(Ranked { set, value });
        if self.rows.len() > 2 * self.top.k.max(1) {
            self.keep_best();
        }
    }

    /// Best first (by value, then set), cut back to k.
    fn keep_best(&mut self) {
        let desc = self.top.descending;
        self.rows.sort_by(|a, b| {
            let o = a.value.total_cmp(&b.value);
            (if desc { o.reverse() } else { o }).then(a.set.cmp(&b.set))
        });
        self.rows.truncate(self.top.k);
    }

    /// The best k rows, best first.
    pub(crate) fn into_best(mut self) -> Vec<Ranked> {
        self.keep_best();
        self.rows
    }
}
