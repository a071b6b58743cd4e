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

mod merge;
mod partial;
mod rank;
mod runner;

pub use merge::{job_for_set, merge, merge_with, Merged};
pub use partial::{first_difference, partial_path, sweep_identity_path};
pub use rank::{Ranked, TopK};
pub use runner::{run, Outcome, RunOptions, CPU_PIECE, WRITES_AHEAD};

use crate::arm::Arm;
use crate::error::{GnomonError, InputError};
use crate::generate::Generator;
use crate::io::job::{Job, RadialName, SetSpec, TangentsSpec, TimeSpec};
use crate::plan::Plan;
use serde::{Deserialize, Serialize};

/// Where the sets come from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Source {
    /// `count` sets of a seeded generator; set `i` is `generator.set(i)`.
    Generated {
        /// Number of sets.
        count: u64,
        /// Generator seed.
        seed: u64,
        /// Via-points per set.
        via_points: usize,
        /// Ranges in radians / metres (see [`Generator`]).
        theta_step: (f64, f64),
        /// phi range (rad).
        phi: (f64, f64),
        /// l range (m).
        l: (f64, f64),
        /// Closed loops.
        closed: bool,
    },
    /// Sets read from a file: their ids and via-points (theta, phi in radians).
    Sets {
        /// Their ids.
        ids: Vec<u64>,
        /// Their via-points (radians).
        sets: Vec<SetSpec>,
    },
}

/// Everything that determines a sweep's rows.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sweep {
    /// Where the sets come from.
    pub source: Source,
    /// The arm.
    pub arm: Arm,
    /// Tangent rule(s).
    pub tangents: TangentsSpec,
    /// Radial law.
    pub radial: RadialName,
    /// Time law.
    pub time: TimeSpec,
    /// Samples per set.
    pub samples: usize,
    /// (K, N): this run takes the sets with index % N == K.
    pub shard: (u64, u64),
    /// "cpu" or "gpu": rows of the two differ in the last digits, so a resume must not mix them.
    pub backend: String,
    /// Rows carry their via-points (list columns `theta`, `phi`, `l`, radians and m).
    #[serde(default)]
    pub points: bool,
}

/// The bytes of theta(t) pieces one planned chunk of a time-optimal sweep (or `eval` job)
/// holds at most.
pub const CHUNK_PIECES: usize = 32 << 20;

/// SHA-256 (hex) of a file's sets: each id, then each of a set's lists (theta, phi, l and the
/// optional polar tangents, radial tangents and times, then the optional id) as a tag byte
/// (0 absent, 1 present), its length and its values, little-endian. Equal sets give equal
/// digests; a list moved to another field or split differently does not.
fn sets_digest(ids: &[u64], sets: &[SetSpec]) -> String {
    use sha2::{Digest, Sha256};
    let mut hasher = Sha256::new();
    let mut bytes: Vec<u8> = Vec::with_capacity(1024);
    hasher.update((ids.len() as u64).to_le_bytes());
    for &id in ids {
        hasher.update(id.to_le_bytes());
    }
    for set in sets {
        bytes.clear();
        let lists = [
            Some(&set.theta),
            Some(&set.phi),
            Some(&set.l),
            set.polar_tangents.as_ref(),
            set.radial_tangents.as_ref(),
            set.times.as_ref(),
        ];
        for list in lists {
            bytes.push(u8::from(list.is_some()));
            let list = list.map_or(&[][..], |l| &l[..]);
            bytes.extend_from_slice(&(list.len() as u64).to_le_bytes());
            for x in list {
                bytes.extend_from_slice(&x.to_bits().to_le_bytes());
            }
        }
        bytes.push(u8::from(set.id.is_some()));
        bytes.extend_from_slice(&set.id.unwrap_or(0).to_le_bytes());
        hasher.update(&bytes);
    }
    hasher
        .finalize()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Where a sweep's sets come from, as the CLI's flags and the Python package's arguments give
/// them ([`Sweep::resolve`]; the Python package sends the generated form as JSON).
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub enum SetsFrom {
    /// A job file (`.json`: its own sets, arm and method) or a via-point table.
    Input {
        /// The file.
        path: std::path::PathBuf,
        /// A table's theta and phi are radians (else degrees).
        radians: bool,
    },
    /// Seeded generated sets (ranges in radians and metres, see [`Generator`]).
    Generated {
        /// Number of sets.
        count: u64,
        /// Generator seed.
        seed: u64,
        /// Via-points per set.
        via_points: usize,
        /// theta step range (rad).
        theta_step: (f64, f64),
        /// phi range (rad).
        phi: (f64, f64),
        /// l range (m); `None`: the arm's reach.
        l: Option<(f64, f64)>,
        /// Closed loops.
        closed: bool,
    },
}

impl Sweep {
    /// Refuses up front, with the flag (or Python argument) to blame, settings under which
    /// every set would be invalid, so that no shard of a cluster run is wasted: too few
    /// via-points, theta steps that do not increase, a phi range outside `[0, 90)` deg, a
    /// non-positive l, `periodic` tangents on open sets, the via-times law without times in
    /// every set, or the time-optimal law without a theta rate limit. The one check the CLI
    /// and the Python package make (docs/job-file.md).
    pub fn check_settings(&self) -> crate::Result<()> {
        let bad = |option: &'static str, message: String| {
            Err(GnomonError::Input(InputError::BadOption {
                option,
                message,
            }))
        };
        let closed = match &self.source {
            Source::Generated {
                via_points,
                theta_step,
                phi,
                l,
                closed,
                ..
            } => {
                let min_via = if *closed { 3 } else { 2 };
                if *via_points < min_via {
                    let kind = if *closed { " closed" } else { "n open" };
                    return bad(
                        "via",
                        format!("{via_points}: a{kind} set needs at least {min_via} via-points"),
                    );
                }
                let deg = |r: (f64, f64)| (r.0.to_degrees(), r.1.to_degrees());
                if !closed && theta_step.0 <= 0.0 {
                    let (a, b) = deg(*theta_step);
                    let why = "steps must be > 0 deg (theta increases strictly)";
                    return bad("theta-step", format!("{a}:{b}: {why}"));
                }
                if phi.0 < 0.0 || phi.1 > crate::via::PHI_MAX {
                    let (a, b) = deg(*phi);
                    return bad("phi", format!("{a}:{b}: phi must lie inside [0, 90) deg"));
                }
                if l.0 <= 0.0 {
                    return bad("l", format!("{}: l must be > 0 m", l.0));
                }
                Some(*closed)
            }
            Source::Sets { sets, .. } if sets.is_empty() => {
                return bad("input", "the file holds no sets (a header alone?)".into());
            }
            Source::Sets { .. } => None,
        };
        if self.tangents.names().0 == "periodic" && closed == Some(false) {
            return bad(
                "tangents",
                "periodic needs closed sets: add --closed".into(),
            );
        }
        if let TimeSpec::ViaTimes {} = self.time {
            let timed = match &self.source {
                Source::Sets { sets, .. } => sets.iter().all(|s| s.times.is_some()),
                Source::Generated { .. } => false,
            };
            if !timed {
                return bad(
                    "law",
                    "via-times needs `times` in every set, which generated sets and via-point \
                     tables have not: sweep a job file whose sets carry them"
                        .into(),
                );
            }
        }
        if let Err(e) = crate::TimeLaw::from(self.time).check_arm(&self.arm) {
            return bad(
                "law",
                format!(
                    "{e}; give an arm with \"limits\": {{\"velocity\": [vt, null, null], ...}} \
                     (a theta rate limit)"
                ),
            );
        }
        Ok(())
    }
    pub(crate) fn total(&self) -> u64 {
        match &self.source {
            Source::Generated { count, .. } => *count,
            Source::Sets { sets, .. } => sets.len() as u64,
        }
    }

    /// What a resume must match, as JSON: everything, with a file's via-points replaced by their
    /// count and SHA-256 (a million sets need not be copied next to the output).
    pub fn identity(&self) -> serde_json::Value {
        let Source::Sets { ids, sets } = &self.source else {
            return serde_json::to_value(self).expect("a sweep serializes");
        };
        // Every field named (no `..`), so that one added to `Sweep` is added here too. The
        // sets themselves never become JSON: as a value and then as text to digest, they
        // took 0.3 s of one core per 100,000 sets, with the other idle, before the run began.
        let hollow = Sweep {
            source: Source::Sets {
                ids: Vec::new(),
                sets: Vec::new(),
            },
            arm: self.arm,
            tangents: self.tangents.clone(),
            radial: self.radial,
            time: self.time,
            samples: self.samples,
            shard: self.shard,
            backend: self.backend.clone(),
            points: self.points,
        };
        let mut v = serde_json::to_value(&hollow).expect("a sweep serializes");
        let digest = sets_digest(ids, sets);
        v["source"] = serde_json::json!({ "Sets": { "count": sets.len(), "sha256": digest } });
        v
    }

    /// Indices of this shard's sets, in order.
    pub fn indices(&self) -> impl Iterator<Item = u64> {
        let (k, n) = self.shard;
        (k..self.total()).step_by(n.max(1) as usize)
    }

    /// The most sets one chunk may hold under this sweep's law: a time-optimal set carries
    /// its theta(t) profile, one 48-byte piece a grid interval (48 KB at grid 1000, 240 times
    /// its segments), so its chunks are cut to keep each planned chunk near [`CHUNK_PIECES`]
    /// bytes (about 660 sets at grid 1000), whatever `--chunk` says. Up to three chunks are
    /// alive at once (one evaluated, one queued, one being planned).
    pub fn chunk_cap(&self) -> usize {
        crate::time::TimeLaw::from(self.time).sets_within(CHUNK_PIECES)
    }

    /// Sets this shard runs.
    pub fn len(&self) -> u64 {
        let (k, n) = self.shard;
        self.total().saturating_sub(k).div_ceil(n.max(1))
    }

    /// This shard runs no sets.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The row key of set `index`.
    pub(crate) fn id(&self, index: u64) -> u64 {
        match &self.source {
            Source::Generated { .. } => index,
            Source::Sets { ids, .. } => ids[index as usize],
        }
    }

    /// Plans the sets `indices` on all cores, in pieces joined in order (invalid sets keep
    /// their place with their status).
    /// The sweep's position of the set with key `id` (its index for generated sets, its id for
    /// a table's), if the sweep has it.
    pub fn index_of(&self, id: u64) -> Option<u64> {
        match &self.source {
            Source::Generated { count, .. } => (id < *count).then_some(id),
            Source::Sets { ids, .. } => ids.iter().position(|&i| i == id).map(|p| p as u64),
        }
    }

    /// The via-points of set `index` (radians), carrying its key as its `id`.
    pub fn set_spec(&self, index: u64) -> crate::Result<SetSpec> {
        match &self.source {
            Source::Generated { .. } => {
                let via = self.generator().expect("a generated source").set(index)?;
                Ok(SetSpec {
                    theta: via.theta().to_vec(),
                    phi: via.phi().to_vec(),
                    l: via.l().to_vec(),
                    polar_tangents: None,
                    radial_tangents: None,
                    id: Some(index),
                    times: None,
                })
            }
            Source::Sets { ids, sets } => Ok(SetSpec {
                id: Some(ids[index as usize]),
                ..sets[index as usize].clone()
            }),
        }
    }

    /// A job (radians) with this sweep's arm and method and the sets at `indices`: `gnomon
    /// eval` of it reproduces their sweep rows (the CPU's bit for bit), under their keys.
    pub fn job_of(&self, indices: &[u64]) -> crate::Result<Job> {
        let sets = indices
            .iter()
            .map(|&i| self.set_spec(i))
            .collect::<crate::Result<_>>()?;
        Ok(self.method_job(sets))
    }

    /// This sweep's arm and method as a job (radians) holding `sets`.
    fn method_job(&self, sets: Vec<SetSpec>) -> Job {
        Job {
            arm: self.arm,
            angles: crate::io::job::Angles::Rad,
            tangents: self.tangents.clone(),
            radial: self.radial,
            time: self.time,
            samples: self.samples,
            sets,
        }
    }

    fn generator(&self) -> Option<Generator> {
        match &self.source {
            Source::Generated {
                seed,
                via_points,
                theta_step,
                phi,
                l,
                closed,
                ..
            } => Some(Generator {
                seed: *seed,
                via_points: *via_points,
                theta_step: *theta_step,
                phi: *phi,
                l: *l,
                closed: *closed,
            }),
            Source::Sets { .. } => None,
        }
    }

    /// The plan of `indices`: on every core when `all_cores` (what a GPU sweep needs to keep
    /// its device fed), else on this thread. A CPU sweep's kernel keeps every core busy, so
    /// planning there only adds the join of its pieces (their copy into place, and the zeroing
    /// of the tables they are copied into: a quarter of planning's time in `cargo bench
    /// --bench throughput -- '^plan'`) and tasks queued among the kernel's. A time-optimal
    /// set's profile costs more than its evaluation: that law is planned on every core always.
    pub(crate) fn plan_for(&self, indices: &[u64], all_cores: bool) -> Plan {
        if all_cores || matches!(self.time, TimeSpec::TimeOptimal { .. }) {
            self.plan(indices)
        } else {
            self.plan_serial(indices)
        }
    }

    pub(crate) fn plan(&self, indices: &[u64]) -> Plan {
        use rayon::prelude::*;
        // Pieces small enough to balance time-optimal sets (~0.2 ms each) over the cores.
        let piece = if matches!(self.time, TimeSpec::TimeOptimal { .. }) {
            64
        } else {
            1024
        };
        let pieces: Vec<Plan> = indices
            .par_chunks(piece)
            .map(|ids| self.plan_serial(ids))
            .collect();
        Plan::concat(Some(&self.arm), pieces)
    }

    fn plan_serial(&self, indices: &[u64]) -> Plan {
        // The method as a job: rule names, laws and the sets' own tangent data.
        let job = |sets: Vec<SetSpec>| self.method_job(sets);
        match &self.source {
            Source::Generated { via_points, .. } => {
                let g = self.generator().expect("a generated source");
                let j = job(vec![SetSpec::default()]);
                // Generated sets carry no tangent data: one set of rules serves them all.
                let rules = j.rules(0);
                // A sweep only evaluates: its plans keep no inputs.
                let mut plan =
                    Plan::with_capacity(&self.arm, indices.len(), *via_points).without_inputs();
                for &i in indices {
                    let label = self.id(i) as usize;
                    match (g.set(i), &rules) {
                        (Ok(via), Ok(rules)) => {
                            plan.push_as(label, &via, rules, j.radial_law(), j.time_law())
                        }
                        (Err(e), _) => plan.push_invalid_as(label, e),
                        (Ok(_), Err(e)) => plan.push_invalid_as(label, e.clone()),
                    };
                }
                plan
            }
            Source::Sets { sets, .. } => {
                let j = job(indices.iter().map(|&i| sets[i as usize].clone()).collect());
                let mut plan = Plan::with_arm(&self.arm).without_inputs();
                for (pos, &i) in indices.iter().enumerate() {
                    let label = self.id(i) as usize;
                    match j.via_points(pos).and_then(|v| Ok((v, j.rules(pos)?))) {
                        Ok((via, rules)) => {
                            plan.push_as(label, &via, &rules, j.radial_law(), j.time_law())
                        }
                        Err(e) => plan.push_invalid_with(label, e, j.sets[pos].theta.len()),
                    };
                }
                plan
            }
        }
    }
}

impl Sweep {
    /// The sweep that a set source and a method describe, checked: the one resolver of the
    /// CLI's flags and the Python package's arguments. A job file (`.json`) brings its own
    /// sets, arm and method; a via-point table (`.csv`, `.parquet`; degrees unless
    /// `radians`) or generated sets take `method`'s, generated l over the arm's reach unless
    /// given. Refuses what [`Sweep::check_settings`] refuses. `backend` is left empty (the
    /// caller fills it in once it knows which evaluator runs).
    pub fn resolve(from: SetsFrom, method: &Job, shard: (u64, u64)) -> crate::Result<Self> {
        let source = match from {
            SetsFrom::Input { path, radians } => {
                if path.extension().and_then(|e| e.to_str()) == Some("json") {
                    let sweep = Sweep::from_job(&Job::read(&path)?, shard, "");
                    sweep.check_settings()?;
                    return Ok(sweep);
                }
                let (ids, sets) = crate::io::points::read_points(&path, radians)?;
                Source::Sets { ids, sets }
            }
            SetsFrom::Generated {
                count,
                seed,
                via_points,
                theta_step,
                phi,
                l,
                closed,
            } => Source::Generated {
                count,
                seed,
                via_points,
                theta_step,
                phi,
                l: l.unwrap_or(method.arm.reach()),
                closed,
            },
        };
        let sweep = Sweep {
            source,
            ..Sweep::from_job(method, shard, "")
        };
        sweep.check_settings()?;
        Ok(sweep)
    }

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
                ids: (0..sets.len() as u64)
                    .zip(&sets)
                    .map(|(i, s)| s.id.unwrap_or(i))
                    .collect(),
                sets,
            },
            arm: job.arm,
            tangents: job.tangents.clone(),
            radial: job.radial,
            time: job.time,
            samples: job.samples,
            shard,
            backend: backend.to_string(),
            points: false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(theta: [f64; 2], phi: [f64; 2], l: [f64; 2]) -> SetSpec {
        SetSpec {
            theta: theta.to_vec(),
            phi: phi.to_vec(),
            l: l.to_vec(),
            ..SetSpec::default()
        }
    }

    fn two_sets() -> (Vec<u64>, Vec<SetSpec>) {
        let mut second = set([0.0, 1.0], [0.5, 0.6], [1.0, 1.0]);
        second.polar_tangents = Some(vec![0.5, -2.5]);
        second.id = Some(12);
        (
            vec![3, 9],
            vec![set([0.0, 1.5], [0.1, 0.2], [1.0, 1.25]), second],
        )
    }

    #[test]
    fn a_piece_planned_on_this_thread_is_the_piece_planned_on_every_core() {
        let generated = Sweep {
            source: Source::Generated {
                count: 3000,
                seed: 3,
                via_points: 8,
                theta_step: (0.35, 1.2),
                phi: (0.17, 1.0),
                l: (0.65, 1.3),
                closed: false,
            },
            arm: Arm::default(),
            tangents: TangentsSpec::default(),
            radial: RadialName::default(),
            time: TimeSpec::default(),
            samples: 100,
            shard: (0, 1),
            backend: "cpu".into(),
            points: false,
        };
        let (ids, sets) = two_sets();
        let from_file = Sweep {
            source: Source::Sets { ids, sets },
            ..generated.clone()
        };
        // 3,000 sets are three pieces of 1,024 on every core, joined.
        for (sweep, indices) in [(&generated, (0..3000).collect()), (&from_file, vec![0, 1])] {
            let (all, one) = (
                sweep.plan_for(&indices, true),
                sweep.plan_for(&indices, false),
            );
            assert_eq!(all.len(), indices.len());
            assert_eq!((&all.headers, &all.segments), (&one.headers, &one.segments));
            for i in 0..all.len() {
                assert_eq!(all.label(i), one.label(i));
                let status = |p: &Plan| p.status(i).map(ToString::to_string);
                assert_eq!(status(&all), status(&one));
            }
        }
    }

    #[test]
    fn the_digest_of_sets_is_sha256_of_their_numbers_as_documented() {
        // Python's hashlib over the documented bytes: struct.pack('<Q') for counts, ids and
        // lengths, '<d' for values, one tag byte before each list and the id.
        let (ids, sets) = two_sets();
        assert_eq!(
            sets_digest(&ids, &sets),
            "21a2e36596d495447d22b08e1b60ceae7b79734e93ca11e6f0f6a6dd3cebc7f5"
        );
        // One bit of one value, a list given to another field, an id added: all differ.
        let mut changed = sets.clone();
        changed[0].l[1] = f64::from_bits(1.25f64.to_bits() + 1);
        let mut moved = sets.clone();
        moved[1].radial_tangents = moved[1].polar_tangents.take();
        let mut named = sets.clone();
        named[0].id = Some(0);
        for other in [changed, moved, named] {
            assert_ne!(sets_digest(&ids, &other), sets_digest(&ids, &sets));
        }
        assert_ne!(sets_digest(&[3, 10], &sets), sets_digest(&ids, &sets));
    }

    #[test]
    fn a_file_sweeps_identity_is_its_serialization_with_the_sets_as_count_and_digest() {
        let (ids, sets) = two_sets();
        let sweep = Sweep {
            source: Source::Sets {
                ids: ids.clone(),
                sets: sets.clone(),
            },
            arm: Arm::default(),
            tangents: TangentsSpec::default(),
            radial: RadialName::Theta,
            time: TimeSpec::RestToRest { duration: 3.0 },
            samples: 77,
            shard: (1, 4),
            backend: "cpu".into(),
            points: true,
        };
        let identity = sweep.identity();
        let mut whole = serde_json::to_value(&sweep).unwrap();
        whole["source"] = serde_json::json!({
            "Sets": { "count": 2, "sha256": sets_digest(&ids, &sets) }
        });
        assert_eq!(identity, whole);
    }
}
