//! The CPU stage (docs/model.md §2–5): via-points in, one packed table of per-segment Hermite
//! coefficients out ([`crate::layout`]), for many sets at once; a time-optimal set's profile is
//! solved here too ([`crate::topp`]).

use crate::arm::Arm;
use crate::error::{GnomonError, InputError, Interpolant, Result};
use crate::hermite::Cubic;
use crate::layout::Inputs;
pub use crate::layout::{
    Plan, RadialLaw, Rules, Segment, SetHeader, SetInput, DEGENERATE_PHI, FLAG_CLOSED,
};
use crate::tangent::{tangents, tangents_into, Secants, TangentRule};
use crate::time::{TimeLaw, TimePiece};
use crate::via::ViaPoints;
use std::cell::RefCell;

/// Sets per piece of [`Plan::build_parallel`]: small enough to balance time-optimal sets
/// (~0.2 ms each) over the cores, large enough that joining costs nothing.
const PLAN_PIECE: usize = 64;

/// What the CPU stage decides for one set, shared by [`Plan::push`] and the tests.
#[derive(Clone, Debug, Default)]
pub struct Interpolants {
    /// L (m).
    pub plane: f64,
    /// R_i = L tan(phi_i).
    pub radii: Vec<f64>,
    /// dR/dtheta at the via-points.
    pub polar_tangents: Vec<f64>,
    /// dl/dphi under radial law phi, dl/dtheta under radial law theta.
    pub radial_tangents: Vec<f64>,
    /// Whether the set is closed.
    pub closed: bool,
}

impl Interpolants {
    /// Gnomonic radii and tangents of both interpolants (docs/model.md §2, §5), on the plane
    /// `L = max l_i`.
    pub fn new(via: &ViaPoints, rules: &Rules, law: RadialLaw) -> Result<Self> {
        Self::with_plane(via, rules, law, via.plane_distance())
    }

    /// As [`Interpolants::new`] on the plane at distance `plane` (> 0); the trajectory does not
    /// depend on it (docs/model.md §2), which the tests check.
    pub fn with_plane(via: &ViaPoints, rules: &Rules, law: RadialLaw, plane: f64) -> Result<Self> {
        let mut it = Interpolants::default();
        let mut secants = Default::default();
        it.refill(via, rules, law, plane, &mut secants)?;
        Ok(it)
    }

    /// As [`Interpolants::with_plane`], in place, with `secants` as scratch: the CPU stage
    /// plans with one of each per thread, so a set costs no allocation.
    pub fn refill(
        &mut self,
        via: &ViaPoints,
        rules: &Rules,
        law: RadialLaw,
        plane: f64,
        (polar, radial): &mut (Secants, Secants),
    ) -> Result<()> {
        self.plane = plane;
        self.closed = via.is_closed();
        via.gnomonic_radii_into(plane, &mut self.radii);
        polar.refill(via.theta(), &self.radii, 0.0);
        let which = Interpolant::Polar;
        tangents_into(
            &rules.polar,
            polar,
            self.closed,
            which,
            &mut self.polar_tangents,
        )?;
        match law {
            RadialLaw::Phi => {
                if rules.radial.is_c2() {
                    return Err(GnomonError::Input(InputError::C2RuleUnderRadialPhi {
                        set: 0,
                        rule: rules.radial.name(),
                    }));
                }
                radial.refill(via.phi(), via.l(), DEGENERATE_PHI);
            }
            RadialLaw::Theta => radial.refill(via.theta(), via.l(), 0.0),
        }
        let which = Interpolant::Radial;
        tangents_into(
            &rules.radial,
            radial,
            self.closed,
            which,
            &mut self.radial_tangents,
        )
    }
}

impl Plan {
    /// The time-optimal profile of set `set` (its grid, squared rates, accelerations,
    /// controllable sets and times; docs/model.md §12), solved again from the set's own path,
    /// arm and law: the profile its timing was planned from, bit for bit. The one place a profile
    /// is derived from a plan (the CLI's report and phase plane, Python's `Plan.profile`).
    pub fn profile(&self, set: usize) -> Result<crate::topp::Profile> {
        self.check_sets(&[set])?;
        if let Some(e) = self.status(set) {
            return Err(e.clone());
        }
        let refuse = |message: &str| {
            GnomonError::Input(InputError::BadOption {
                option: "profile",
                message: format!("set {set}: {message}"),
            })
        };
        let law = match self.time_law(set) {
            Some(TimeLaw::TimeOptimal(law)) => law,
            Some(_) => return Err(refuse("its time law is not time-optimal")),
            None => return Err(refuse("the plan was made without its inputs")),
        };
        let arm = self
            .arm()
            .ok_or_else(|| refuse("the plan has no arm (Plan::with_arm)"))?;
        crate::topp::profile(&self.headers[set], self.segments_of(set), arm, &law)
    }

    /// Plans `count` sets for `arm` on all cores: `push(plan, i)` pushes set `i` (valid or not,
    /// exactly one) onto a piece of the plan; pieces of consecutive sets are planned in
    /// parallel and joined in order, so set `i` is set `i` of the result. This is the batched
    /// CPU stage: the time-optimal law's profiles are computed here, on every core.
    pub fn build_parallel(arm: &Arm, count: usize, push: impl Fn(&mut Plan, usize) + Sync) -> Self {
        Self::build_parallel_with(arm, count, false, push)
    }

    /// [`Plan::build_parallel`], of a plan [`Plan::without_inputs`] when `lean`.
    pub fn build_parallel_with(
        arm: &Arm,
        count: usize,
        lean: bool,
        push: impl Fn(&mut Plan, usize) + Sync,
    ) -> Self {
        use rayon::prelude::*;
        let piece = |sets: std::ops::Range<usize>| {
            // Room for sets of up to 16 via-points without a reallocation.
            let mut plan = Plan::with_capacity(arm, sets.len(), 16);
            plan.lean = lean;
            for i in sets {
                push(&mut plan, i);
            }
            plan
        };
        // On one thread (a pool of its own, as `gnomon eval`'s reader plans), pieces would
        // only add their join's copy: the tables are built in place.
        if rayon::current_num_threads() == 1 || count <= PLAN_PIECE {
            return piece(0..count);
        }
        let pieces: Vec<Plan> = (0..count.div_ceil(PLAN_PIECE))
            .into_par_iter()
            .map(|p| piece(p * PLAN_PIECE..((p + 1) * PLAN_PIECE).min(count)))
            .collect();
        Plan::concat(Some(arm), pieces)
    }

    /// Joins plans in order (as [`Plan::append`] one after another), copying the headers and
    /// segments into place on all cores: joined one by one, the copy and the page faults of
    /// the growing tables took a third of planning on two cores.
    pub fn concat(arm: Option<&Arm>, parts: Vec<Plan>) -> Plan {
        use rayon::prelude::*;
        let total = |f: fn(&Plan) -> usize| parts.iter().map(f).sum::<usize>();
        // Zeroed by the allocator (fresh pages), written once by the copies below.
        let mut headers: Vec<SetHeader> = bytemuck::zeroed_vec(total(|p| p.headers.len()));
        let mut segments: Vec<Segment> = bytemuck::zeroed_vec(total(|p| p.segments.len()));
        let mut jobs = Vec::with_capacity(parts.len());
        let (mut h_rest, mut s_rest) = (&mut headers[..], &mut segments[..]);
        let (mut segment_base, mut piece_base) = (0u32, 0u32);
        for p in &parts {
            let (h, rest) = std::mem::take(&mut h_rest).split_at_mut(p.headers.len());
            h_rest = rest;
            let (s, rest) = std::mem::take(&mut s_rest).split_at_mut(p.segments.len());
            s_rest = rest;
            jobs.push((p, h, s, segment_base, piece_base));
            segment_base += p.segments.len() as u32;
            piece_base += p.pieces.len() as u32;
        }
        jobs.into_par_iter()
            .for_each(|(p, h, s, segment_base, piece_base)| {
                s.copy_from_slice(&p.segments);
                for (dst, src) in h.iter_mut().zip(&p.headers) {
                    *dst = SetHeader {
                        first_segment: src.first_segment + segment_base,
                        first_piece: src.first_piece + piece_base,
                        ..*src
                    };
                }
            });
        let mut plan = Plan {
            headers,
            segments,
            arm: arm.copied(),
            lean: parts.iter().any(|p| p.lean),
            ..Plan::default()
        };
        for p in parts {
            plan.pieces.extend(p.pieces);
            plan.status.extend(p.status);
            plan.via_counts.extend(p.via_counts);
            plan.labels.extend(p.labels);
            if !plan.lean {
                plan.inputs.append(p.inputs);
            }
        }
        plan
    }

    /// Plans one set with one time law and radial law.
    pub fn single(via: &ViaPoints, rules: &Rules, law: RadialLaw, time: TimeLaw) -> Result<Self> {
        let mut plan = Plan::new();
        plan.try_push(via, rules, law, time)?;
        Ok(plan)
    }

    /// Records a set rejected before planning; it keeps its place and its error, labelled with
    /// its index in this plan.
    pub fn push_invalid(&mut self, error: GnomonError) -> usize {
        let set = self.len();
        self.push_invalid_as(set, error)
    }

    /// Moves the sets of `other` to the end of this plan (their errors keep their labels).
    /// With it, a large batch can be planned in parallel pieces and joined.
    pub fn append(&mut self, other: Plan) {
        let base = self.segments.len() as u32;
        let piece_base = self.pieces.len() as u32;
        self.headers
            .extend(other.headers.into_iter().map(|h| SetHeader {
                first_segment: h.first_segment + base,
                first_piece: h.first_piece + piece_base,
                ..h
            }));
        self.segments.extend(other.segments);
        self.pieces.extend(other.pieces);
        self.status.extend(other.status);
        self.via_counts.extend(other.via_counts);
        self.labels.extend(other.labels);
        if self.lean || other.lean {
            self.lean = true;
            self.inputs = Inputs::default();
        } else {
            self.inputs.append(other.inputs);
        }
    }

    /// As [`Plan::push_invalid`], labelling the error with `label` (a sweep's own set index).
    pub fn push_invalid_as(&mut self, label: usize, error: GnomonError) -> usize {
        let index = self.len();
        self.headers.push(SetHeader {
            first_segment: self.segments.len() as u32,
            first_piece: self.pieces.len() as u32,
            ..SetHeader::default()
        });
        self.status.push(Some(error.in_set(label)));
        self.via_counts.push(0);
        self.labels.push(label);
        self.inputs.push(
            None,
            (&Rules::default(), RadialLaw::default(), TimeLaw::default()),
        );
        index
    }

    /// Plans a set and appends it; returns its index. A set that cannot be planned keeps its
    /// place, with its error (labelled with its index) as its [`Plan::status`], so batch
    /// indices stay aligned.
    pub fn push(&mut self, via: &ViaPoints, rules: &Rules, law: RadialLaw, time: TimeLaw) -> usize {
        self.push_with_plane(via, rules, law, time, via.plane_distance())
    }

    /// As [`Plan::push`], and the set's error if it could not be planned (it is kept either
    /// way).
    pub fn try_push(
        &mut self,
        via: &ViaPoints,
        rules: &Rules,
        law: RadialLaw,
        time: TimeLaw,
    ) -> Result<usize> {
        let set = self.push(via, rules, law, time);
        self.result(set)
    }

    /// As [`Plan::push`], labelling an error with `label` (a sweep's own set index).
    pub fn push_as(
        &mut self,
        label: usize,
        via: &ViaPoints,
        rules: &Rules,
        law: RadialLaw,
        time: TimeLaw,
    ) -> usize {
        self.push_inner(label, via, rules, law, time, via.plane_distance())
    }

    /// As [`Plan::push`] with the projection plane at distance `plane` instead of `max l_i`.
    pub fn push_with_plane(
        &mut self,
        via: &ViaPoints,
        rules: &Rules,
        law: RadialLaw,
        time: TimeLaw,
        plane: f64,
    ) -> usize {
        self.push_inner(self.len(), via, rules, law, time, plane)
    }

    fn push_inner(
        &mut self,
        set: usize,
        via: &ViaPoints,
        rules: &Rules,
        law: RadialLaw,
        time: TimeLaw,
        plane: f64,
    ) -> usize {
        thread_local! {
            /// One set's interpolants and secants, reused: planning a set allocates nothing
            /// of its own (malloc and free were a tenth of planning).
            static SCRATCH: RefCell<(Interpolants, (Secants, Secants))> = RefCell::default();
        }
        let planned = SCRATCH.with_borrow_mut(|(interp, secants)| {
            self.check_time_law(set, via, time)
                .and_then(|_| interp.refill(via, rules, law, plane, secants))
                .map(|()| self.push_planned(set, via, (rules, law, time), interp))
        });
        planned.unwrap_or_else(|e| self.push_invalid_with(set, e, via.len()))
    }

    /// [`Plan::push_invalid_as`] of a set whose via-point count is known (`via`, the length
    /// of its theta list): its summary row says how many.
    pub fn push_invalid_with(&mut self, label: usize, error: GnomonError, via: usize) -> usize {
        let index = self.push_invalid_as(label, error);
        self.via_counts[index] = via as u32;
        index
    }

    /// [`Plan::push_inner`] once the interpolants are known.
    fn push_planned(
        &mut self,
        set: usize,
        via: &ViaPoints,
        (rules, law, time): (&Rules, RadialLaw, TimeLaw),
        interp: &Interpolants,
    ) -> usize {
        let theta = via.theta();
        let span = theta[via.len() - 1] - theta[0];
        // Appended in place (no per-set allocation); taken back if the set fails below.
        let first = self.segments.len();
        let degenerate = append_segments(&mut self.segments, via, interp, law);
        let (lo, hi) = via
            .l()
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &l| (a.min(l), b.max(l)));
        let mut header = SetHeader {
            first_segment: first as u32,
            segment_count: (via.len() - 1) as u32,
            time_law: time.code(),
            flags: if interp.closed { FLAG_CLOSED } else { 0 },
            degenerate,
            piece_count: 0,
            first_piece: self.pieces.len() as u32,
            _pad: 0,
            plane: interp.plane,
            theta0: theta[0],
            span,
            duration: time.duration(span).unwrap_or(0.0),
            l_via_min: lo,
            l_via_max: hi,
        };
        let timed = match time {
            TimeLaw::ViaTimes => Ok(via_time_pieces(via)),
            TimeLaw::TimeOptimal(o) => {
                let arm = self.arm.as_ref().expect("checked by check_time_law");
                crate::topp::profile(&header, &self.segments[first..], arm, &o)
                    .map(|p| (p.pieces, p.duration))
                    .map_err(|e| e.in_set(set))
            }
            TimeLaw::ConstantRate { .. } | TimeLaw::RestToRest { .. } => {
                Ok((vec![], header.duration))
            }
        };
        let checked = timed.and_then(|(pieces, duration)| {
            if (crate::time::MIN_DURATION..=crate::time::MAX_DURATION).contains(&duration) {
                Ok((pieces, duration))
            } else {
                Err(InputError::DurationOutOfRange {
                    set,
                    duration,
                    law: time.name(),
                }
                .into())
            }
        });
        let (pieces, duration) = match checked {
            Ok(p) => p,
            Err(e) => {
                self.segments.truncate(first);
                return self.push_invalid_with(set, e, via.len());
            }
        };
        header.duration = duration;
        header.piece_count = pieces.len() as u32;
        self.pieces.extend(pieces);
        let index = self.len();
        self.headers.push(header);
        self.status.push(None);
        self.via_counts.push(via.len() as u32);
        self.labels.push(set);
        if !self.lean {
            self.inputs.push(Some(via), (rules, law, time));
        }
        index
    }

    /// What a law needs besides the via-points: valid parameters, the set's times, an arm
    /// with a velocity limit on theta.
    fn check_time_law(&self, set: usize, via: &ViaPoints, time: TimeLaw) -> Result<()> {
        time.validate()?;
        match time {
            TimeLaw::ViaTimes if via.times().is_none() => {
                Err(GnomonError::Input(InputError::BadTimes {
                    set,
                    index: 0,
                    value: f64::NAN,
                    why: "the via-times law needs `times` in every set",
                }))
            }
            TimeLaw::TimeOptimal(_) => match &self.arm {
                None => Err(GnomonError::Input(InputError::BadTimeOptimal {
                    why: "the plan has no arm to take the limits from (Plan::with_arm)".into(),
                })),
                Some(arm) => time.check_arm(arm),
            },
            _ => Ok(()),
        }
    }
}

/// theta(t) of the via-times law: the PCHIP interpolant through `(t_i, theta_i)`, one cubic
/// piece per path segment (docs/model.md §12); and its duration.
fn via_time_pieces(via: &ViaPoints) -> (Vec<TimePiece>, f64) {
    let times = via.times().expect("checked by check_time_law");
    let theta: Vec<f64> = via.theta().iter().map(|t| t - via.theta()[0]).collect();
    let secants = Secants::new(times, &theta, 0.0);
    let slopes = tangents(&TangentRule::Pchip, &secants, false, Interpolant::Polar)
        .expect("pchip needs no data and accepts any increasing knots");
    let pieces = (0..via.len() - 1)
        .map(|i| {
            let h = times[i + 1] - times[i];
            let [c0, c1, c2, c3] =
                Cubic::hermite(h, theta[i], theta[i + 1], slopes[i], slopes[i + 1]).0;
            TimePiece {
                t_start: times[i],
                theta: [c0, c1 / h, c2 / (h * h), c3 / (h * h * h)],
                segment: i as u32,
            }
        })
        .collect();
    (pieces, times[via.len() - 1])
}

/// Builds the Hermite segments of one set (docs/model.md §3, §4); returns the degenerate count.
fn append_segments(
    out: &mut Vec<Segment>,
    via: &ViaPoints,
    it: &Interpolants,
    law: RadialLaw,
) -> u32 {
    let (theta, phi, l) = (via.theta(), via.phi(), via.l());
    let (r, mr, ml) = (&it.radii, &it.polar_tangents, &it.radial_tangents);
    let plane = it.plane;
    // phi'(theta_k) = L R'_k / (L^2 + R_k^2), for the degenerate fallback's end slopes.
    let phi_rate = |k: usize| plane * mr[k] / (plane * plane + r[k] * r[k]);
    let mut degenerate = 0;
    let mut trig = [(0.0, 0.0); 4];
    for i in 0..via.len() - 1 {
        if i % 4 == 0 {
            trig =
                crate::real::sin_cos4(std::array::from_fn(|k| theta[(i + k).min(theta.len() - 1)]));
        }
        let h = theta[i + 1] - theta[i];
        let h_phi = phi[i + 1] - phi[i];
        let (l_cubic, l_in_theta) = match law {
            RadialLaw::Theta => (Cubic::hermite(h, l[i], l[i + 1], ml[i], ml[i + 1]), 1),
            RadialLaw::Phi if h_phi.abs() <= DEGENERATE_PHI => {
                degenerate += 1;
                let (m0, m1) = (ml[i] * phi_rate(i), ml[i + 1] * phi_rate(i + 1));
                (Cubic::hermite(h, l[i], l[i + 1], m0, m1), 1)
            }
            RadialLaw::Phi => (Cubic::hermite(h_phi, l[i], l[i + 1], ml[i], ml[i + 1]), 0),
        };
        let (sin_theta, cos_theta) = trig[i % 4];
        out.push(Segment {
            theta_start: theta[i] - theta[0],
            h_theta: h,
            sin_theta,
            cos_theta,
            r: Cubic::hermite(h, r[i], r[i + 1], mr[i], mr[i + 1]).0,
            phi_start: phi[i],
            h_phi,
            l: l_cubic.0,
            l_in_theta,
            _pad: 0,
        });
    }
    degenerate
}
