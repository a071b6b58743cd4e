//! The packed layout of a plan (docs/model.md §2-5, §10): what the CPU stage writes and every
//! evaluator reads, with each set's status, label and inputs.
//!
//! Layout (`#[repr(C)]`, `Pod`): one [`SetHeader`] per set, whose `first_segment ..
//! first_segment + segment_count` index a flat [`Segment`] table. Every coefficient is in the
//! segment's local coordinate (docs/model.md §10); angles are stored relative to the segment's knot or
//! reduced on the CPU side (sin/cos of `theta_i`), so an f32 evaluator never subtracts large angles.
//! The GPU path uploads the same table converted field by field to f32 (`gpu::layout`).
//!
//! This module sits below planning (`crate::plan`, which fills a [`Plan`] and calls the
//! time-optimal solver) and below evaluation (`crate::eval`, which reads one): the solver
//! evaluates paths, so neither may reach the other through the layout.

use crate::arm::Arm;
use crate::error::{GnomonError, InputError, Result};
use crate::tangent::TangentRule;
use crate::time::{TimeLaw, TimePiece, Timing};
use crate::via::ViaPoints;
use bytemuck::{Pod, Zeroable};

/// `|phi_{i+1} - phi_i|` at or below this makes a segment degenerate (docs/model.md §4).
pub const DEGENERATE_PHI: f64 = 1e-9;

/// How the radial length l is interpolated (docs/model.md §4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum RadialLaw {
    /// l as a Hermite function of phi on each segment (the paper's law, the default).
    #[default]
    Phi,
    /// l as a Hermite function of theta on the same knots as R; never degenerates.
    Theta,
}

/// The tangent rules of the two interpolants of one set.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Rules {
    /// The rule for R(theta).
    pub polar: TangentRule,
    /// The rule for l.
    pub radial: TangentRule,
}

impl Rules {
    /// One rule for both interpolants.
    pub fn both(rule: TangentRule) -> Self {
        Rules {
            polar: rule.clone(),
            radial: rule,
        }
    }
}

/// Per-set header of the packed layout.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct SetHeader {
    /// Index of its first segment in the plan's table.
    pub first_segment: u32,
    /// 0 for a set whose input was invalid (see [`Plan::status`]).
    pub segment_count: u32,
    /// [`crate::time::CONSTANT_RATE`], [`crate::time::REST_TO_REST`], [`crate::time::VIA_TIMES`]
    /// or [`crate::time::TIME_OPTIMAL`].
    pub time_law: u32,
    /// Bit 0: closed set.
    pub flags: u32,
    /// Number of degenerate segments (l fell back to a function of theta).
    pub degenerate: u32,
    /// Pieces of its tabulated theta(t) (0 for the formula laws; [`Plan::pieces_of`]).
    pub piece_count: u32,
    /// Index of its first piece in the plan's piece table.
    pub first_piece: u32,
    /// Padding (0).
    pub _pad: u32,
    /// Projection plane distance L = max l_i (m).
    pub plane: f64,
    /// theta_0 (rad).
    pub theta0: f64,
    /// theta_{n-1} - theta_0 (rad).
    pub span: f64,
    /// T (s).
    pub duration: f64,
    /// Lowest and highest via-point l (m), for the reach flags.
    pub l_via_min: f64,
    /// Highest via-point l (m).
    pub l_via_max: f64,
}

/// [`SetHeader::flags`] bit: a closed set.
pub const FLAG_CLOSED: u32 = 1;

/// One segment `[theta_i, theta_{i+1}]` of both interpolants.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Segment {
    /// theta_i - theta_0 (rad).
    pub theta_start: f64,
    /// h = theta_{i+1} - theta_i (rad, > 0).
    pub h_theta: f64,
    /// sin and cos of theta_i, reduced in f64 here.
    pub sin_theta: f64,
    /// cos theta_i.
    pub cos_theta: f64,
    /// R(u) = r0 + r1 u + r2 u^2 + r3 u^3, u = (theta - theta_i) / h_theta (m).
    pub r: [f64; 4],
    /// phi_i (rad).
    pub phi_start: f64,
    /// phi_{i+1} - phi_i (rad, signed).
    pub h_phi: f64,
    /// l(w) = l0 + l1 w + l2 w^2 + l3 w^3 with w = (phi - phi_i) / h_phi, or
    /// w = (theta - theta_i) / h_theta when `l_in_theta` is 1 (m).
    pub l: [f64; 4],
    /// 1: l is a function of theta on this segment (radial law theta, or degenerate in phi).
    pub l_in_theta: u32,
    /// Padding (0).
    pub _pad: u32,
}

/// The packed coefficients of many sets, and the status of each.
#[derive(Debug, Default)]
pub struct Plan {
    /// One header per set.
    pub(crate) headers: Vec<SetHeader>,
    /// Every set's segments, set after set.
    pub(crate) segments: Vec<Segment>,
    /// Every tabulated set's theta(t) pieces, set after set.
    pub(crate) pieces: Vec<TimePiece>,
    /// The arm the time-optimal law plans for ([`Plan::with_arm`]).
    pub(crate) arm: Option<Arm>,
    pub(crate) status: Vec<Option<GnomonError>>,
    /// Via-point count of each set (0 where its input was rejected before planning).
    pub(crate) via_counts: Vec<u32>,
    /// The set number errors name: its index here, or a sweep's own id (`push_as`).
    pub(crate) labels: Vec<usize>,
    /// What each set was planned from, for its derivatives ([`Plan::input`]).
    pub(crate) inputs: Inputs,
    /// Set by [`Plan::without_inputs`]: `inputs` stays empty.
    pub(crate) lean: bool,
}

/// The via-points, rules and laws each set was planned from, flat (no allocation a set): what
/// the gradients (`crate::grad`) differentiate. A set rejected before planning has no via-points.
#[derive(Debug, Default)]
pub(crate) struct Inputs {
    /// `(theta, phi, l, t)` of every via-point, set after set (`t` NaN without times).
    pub(crate) points: Vec<[f64; 4]>,
    /// Each set's first point.
    pub(crate) first: Vec<u32>,
    /// The distinct methods (rules, radial law, time law) in order of first use: the sets of a
    /// batch share one as a rule (storing one a set was a third of planning at 100,000 sets).
    pub(crate) methods: Vec<(Rules, RadialLaw, TimeLaw)>,
    /// Each set's index into `methods`.
    pub(crate) method_of: Vec<u32>,
}

impl Inputs {
    pub(crate) fn push(
        &mut self,
        via: Option<&ViaPoints>,
        (rules, law, time): (&Rules, RadialLaw, TimeLaw),
    ) {
        self.first.push(self.points.len() as u32);
        if let Some(via) = via {
            let times = via.times();
            self.points.extend((0..via.len()).map(|i| {
                [
                    via.theta()[i],
                    via.phi()[i],
                    via.l()[i],
                    times.map_or(f64::NAN, |t| t[i]),
                ]
            }));
        }
        let same = |m: &(Rules, RadialLaw, TimeLaw)| m.1 == law && m.2 == time && &m.0 == rules;
        if !self.methods.last().is_some_and(same) {
            self.methods.push((rules.clone(), law, time));
        }
        self.method_of.push(self.methods.len() as u32 - 1);
    }

    pub(crate) fn append(&mut self, other: Inputs) {
        let base = self.points.len() as u32;
        self.first.extend(other.first.iter().map(|f| f + base));
        self.points.extend(other.points);
        let method_base = self.methods.len() as u32;
        self.method_of
            .extend(other.method_of.iter().map(|m| m + method_base));
        self.methods.extend(other.methods);
    }
}

/// What set `set` of a plan was planned from ([`Plan::input`]).
#[derive(Clone, Debug)]
pub struct SetInput {
    /// Its via-points (with their times, where it has them).
    pub via: ViaPoints,
    /// Its tangent rules.
    pub rules: Rules,
    /// Its radial law.
    pub law: RadialLaw,
    /// Its time law.
    pub time: TimeLaw,
}

impl Plan {
    /// An empty plan.
    pub fn new() -> Self {
        Self::default()
    }

    /// An empty plan for `arm`, whose limits and masses the time-optimal law needs (the other
    /// laws plan without an arm; evaluate with the same arm).
    pub fn with_arm(arm: &Arm) -> Self {
        Plan {
            arm: Some(*arm),
            ..Self::default()
        }
    }

    /// An empty plan for `arm` ([`Plan::with_arm`]) with room for `sets` sets of up to `via`
    /// via-points each, so that pushing them reallocates nothing.
    pub fn with_capacity(arm: &Arm, sets: usize, via: usize) -> Self {
        let mut plan = Plan::with_arm(arm);
        plan.headers.reserve(sets);
        plan.segments.reserve(sets * via.saturating_sub(1));
        plan.status.reserve(sets);
        plan.via_counts.reserve(sets);
        plan.labels.reserve(sets);
        plan
    }

    /// This plan keeps no inputs ([`Plan::input`] is `None`): for the batches that are only
    /// evaluated (a sweep, `gnomon eval`), where copying every via-point cost a fifth of
    /// planning. Call it before pushing sets.
    pub fn without_inputs(mut self) -> Self {
        self.lean = true;
        self
    }

    /// The arm given to [`Plan::with_arm`].
    pub fn arm(&self) -> Option<&Arm> {
        self.arm.as_ref()
    }

    /// The theta(t) pieces of set `set` (empty for the formula laws).
    pub fn pieces_of(&self, set: usize) -> &[TimePiece] {
        let h = &self.headers[set];
        let first = h.first_piece as usize;
        &self.pieces[first..first + h.piece_count as usize]
    }

    /// How set `set`'s theta advances with time.
    pub fn timing(&self, set: usize) -> Timing<'_> {
        let h = &self.headers[set];
        if h.piece_count > 0 {
            Timing::Table {
                pieces: self.pieces_of(set),
                duration: h.duration,
            }
        } else {
            Timing::Formula {
                code: h.time_law,
                span: h.span,
                duration: h.duration,
            }
        }
    }

    /// Number of sets, valid or not.
    pub fn len(&self) -> usize {
        self.headers.len()
    }

    /// No sets.
    pub fn is_empty(&self) -> bool {
        self.headers.is_empty()
    }

    /// `Ok` when every index of `sets` is a set of this plan, else the first that is not.
    pub fn check_sets(&self, sets: &[usize]) -> Result<()> {
        match sets.iter().find(|&&s| s >= self.len()) {
            None => Ok(()),
            Some(&set) => Err(InputError::NoSuchSet {
                set,
                sets: self.len(),
            }
            .into()),
        }
    }

    /// `None` for a valid set, else the error that stopped it.
    pub fn status(&self, set: usize) -> Option<&GnomonError> {
        self.status[set].as_ref()
    }

    /// The number errors of set `set` name (its index, or the label it was pushed with).
    pub fn label(&self, set: usize) -> usize {
        self.labels[set]
    }

    /// Via-points of set `set` (0 where it was rejected before planning).
    pub fn via_count(&self, set: usize) -> usize {
        self.via_counts[set] as usize
    }

    /// What valid set `set` was planned from (`None` for an invalid set, or a plan made
    /// [`Plan::without_inputs`]): its via-points, rules and laws, as the gradients
    /// (`crate::grad`) need them.
    pub fn input(&self, set: usize) -> Option<SetInput> {
        if self.lean || self.status(set).is_some() {
            return None;
        }
        let first = self.inputs.first[set] as usize;
        let points = &self.inputs.points[first..first + self.via_count(set)];
        let column = |k: usize| points.iter().map(|p| p[k]).collect::<Vec<f64>>();
        let via = ViaPoints::new(column(0), column(1), column(2)).ok()?;
        let via = if points[0][3].is_nan() {
            via
        } else {
            via.with_times(column(3)).ok()?
        };
        let (rules, law, time) = self.inputs.methods[self.inputs.method_of[set] as usize].clone();
        Some(SetInput {
            via,
            rules,
            law,
            time,
        })
    }

    /// The time law valid set `set` was planned with (`None` for an invalid set, or a plan made
    /// [`Plan::without_inputs`]).
    pub fn time_law(&self, set: usize) -> Option<TimeLaw> {
        (!self.lean && self.status(set).is_none())
            .then(|| self.inputs.methods[self.inputs.method_of[set] as usize].2)
    }

    /// The header of set `set` (its offsets into the tables, span, duration, flags).
    pub fn header(&self, set: usize) -> &SetHeader {
        &self.headers[set]
    }

    /// Every set's header, in order (the GPU uploads them as they are).
    pub fn headers(&self) -> &[SetHeader] {
        &self.headers
    }

    /// Every set's segments, set after set.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// The segments of one set.
    pub fn segments_of(&self, set: usize) -> &[Segment] {
        let h = &self.headers[set];
        let first = h.first_segment as usize;
        &self.segments[first..first + h.segment_count as usize]
    }

    /// `Ok(set)` for a valid set, else a copy of its error.
    pub fn result(&self, set: usize) -> Result<usize> {
        match self.status(set) {
            None => Ok(set),
            Some(e) => Err(e.clone()),
        }
    }
}
