//! Exact derivatives of the summary fields with respect to the via-points (docs/model.md §13).
//!
//! What is differentiated is the summary as computed: the samples uniform in time, their
//! trapezoid sums and peaks. The method (docs/model.md §13, "How gnomon differentiates"):
//!
//! 1. **Forward, per sample** (`samples.rs`): the evaluator's own kinematics
//!    (`eval::kinematics_of`) run on dual numbers whose directions are the coefficients of
//!    the sample's segment and a few set-wide quantities of the time law (16 directions under
//!    constant rate and rest-to-rest, 21 under via-times; constant-rate sets take path
//!    coordinates in 8, four samples per register, `steady.rs` and `quad.rs`). A figure's sum
//!    keeps, per segment, its derivative with respect to that segment's coefficients; a peak
//!    is found by value and differentiated at its sample only.
//! 2. **Reverse, per set** (`chain.rs`): that adjoint taken back through the CPU stage
//!    (Hermite coefficients, tangent rules, secants, gnomonic radii) to `(theta_i, phi_i,
//!    l_i)`. Local rules differentiate their per-knot formulas, C2 rules take one adjoint
//!    solve of their banded system, so a set costs O(samples + n) whatever the rule.
//!
//! Sets are spread over all cores. Under the time-optimal law the duration alone has gradients
//! (`optimal.rs`: the TOPP solve itself on duals); its other fields are refused with
//! [`crate::error::InputError::NoGradient`].

mod chain;
mod field;
mod optimal;
mod partials;
mod quad;
mod samples;
mod steady;

pub use field::Field;

use crate::arm::Arm;
use crate::cpu::Path;
use crate::error::{GnomonError, InputError, Result};
use crate::eval::Status;
use crate::lanes::Lanes;
use crate::plan::{Plan, FLAG_CLOSED};
use crate::real::Real;
use crate::time::{TimeLaw, TimeOptimal, CONSTANT_RATE, REST_TO_REST};
use chain::{Chain, ParameterGradient};
use rayon::prelude::*;
use samples::{Adjoint, Figures, PeakOf, SumOf, TimeModel, FORMULA_DIRS, VIA_TIME_DIRS};

/// The derivatives of one set's fields, in the order the fields were asked for.
#[derive(Clone, Debug)]
pub struct SetGradient {
    /// Whether the set was differentiated (an invalid set, or one whose law has no gradients,
    /// has NaN values and gradients).
    pub status: Status,
    /// Each field's value, as the summary computes it.
    pub values: Vec<f64>,
    /// Each field's `d/d(theta_i, phi_i, l_i)`: `n` rows of `[theta, phi, l]` (rad, rad, m). A
    /// closed set reports its shared via-point on row 0, and row `n-1` is 0.
    pub via: Vec<Vec<[f64; 3]>>,
    /// Each field's derivative with respect to the time law's parameters: `[d/d omega]`
    /// (constant rate), `[d/d T]` (rest-to-rest), `[d/d t_0, ..., d/d t_{n-1}]` (via-times),
    /// `[d/d start_rate, d/d end_rate]` (time-optimal).
    pub time: Vec<Vec<f64>>,
    /// Each field's derivative through the projection plane L alone, holding the via-points:
    /// 0 to rounding, since the trajectory does not depend on L (docs/model.md §2). The
    /// via-point gradients include it (L = max l_i); it is reported so that it can be checked.
    pub plane: Vec<f64>,
}

impl SetGradient {
    fn invalid(e: &GnomonError, fields: usize, via: usize) -> Self {
        SetGradient {
            status: Status::Invalid {
                kind: e.kind(),
                message: e.to_string(),
            },
            values: vec![f64::NAN; fields],
            via: vec![vec![[f64::NAN; 3]; via]; fields],
            time: vec![vec![]; fields],
            plane: vec![f64::NAN; fields],
        }
    }
}

/// The gradients of `fields` for every set of `plan`, on all cores; `arm` is the arm the plan
/// is evaluated with. A set that cannot be differentiated keeps its place with its status.
pub fn gradients(
    plan: &Plan,
    arm: &Arm,
    samples: usize,
    fields: &[Field],
) -> Result<Vec<SetGradient>> {
    check(samples, fields)?;
    Ok((0..plan.len())
        .into_par_iter()
        .with_min_len(4)
        .map(|set| set_gradient(plan, set, arm, samples, fields))
        .collect())
}

/// [`gradients`] of the chosen sets, in the order of `sets`.
pub fn gradients_of(
    plan: &Plan,
    arm: &Arm,
    sets: &[usize],
    samples: usize,
    fields: &[Field],
) -> Result<Vec<SetGradient>> {
    check(samples, fields)?;
    plan.check_sets(sets)?;
    Ok(sets
        .par_iter()
        .with_min_len(4)
        .map(|&set| set_gradient(plan, set, arm, samples, fields))
        .collect())
}

/// Whether the constant-rate pass in path coordinates (`steady.rs`) computes every field of
/// `fields`: all but the peaks of |a| and |jerk|, which need the Cartesian jets.
fn path_coordinates_serve(fields: &[Field]) -> bool {
    !fields
        .iter()
        .any(|f| matches!(f, Field::PeakAccel | Field::PeakJerk))
}

fn check(samples: usize, fields: &[Field]) -> Result<()> {
    if samples < 2 {
        return Err(InputError::TooFewSamples { value: samples }.into());
    }
    if fields.is_empty() {
        return Err(InputError::BadOption {
            option: "fields",
            message: "no fields to differentiate".into(),
        }
        .into());
    }
    Ok(())
}

/// The gradients of `fields` for set `set` of `plan`.
pub fn set_gradient(
    plan: &Plan,
    set: usize,
    arm: &Arm,
    samples: usize,
    fields: &[Field],
) -> SetGradient {
    let via = plan.via_count(set);
    if let Some(e) = plan.status(set) {
        return SetGradient::invalid(e, fields.len(), via);
    }
    match differentiate(plan, set, arm, samples, fields) {
        Ok(g) => g,
        Err(e) => SetGradient::invalid(&e, fields.len(), via),
    }
}

fn differentiate(
    plan: &Plan,
    set: usize,
    arm: &Arm,
    samples: usize,
    fields: &[Field],
) -> Result<SetGradient> {
    check(samples, fields)?;
    let chain = Chain::new(plan, set)?;
    let time = chain.input.time;
    if let TimeLaw::TimeOptimal(law) = time {
        return time_optimal(plan, set, arm, fields, &chain, &law);
    }
    let header = &plan.headers[set];
    let model = time_model(&chain, header.span);
    let figures = match Path::current() {
        #[cfg(target_arch = "x86_64")]
        Path::Avx2Fma if Path::Avx2Fma.available() => {
            // SAFETY: the CPU has AVX2 and FMA (just asked).
            unsafe { forward_avx2(plan, set, arm, samples, fields, &model) }
        }
        _ => forward::<false, wide::f64x4>(plan, set, arm, samples, fields, &model),
    };
    let mut out = SetGradient {
        status: Status::Ok,
        values: Vec::with_capacity(fields.len()),
        via: Vec::with_capacity(fields.len()),
        time: Vec::with_capacity(fields.len()),
        plane: Vec::with_capacity(fields.len()),
    };
    for &field in fields {
        let (value, adjoint, direct_l) = finish(&figures, field, plan, set, arm);
        let ParameterGradient { via, time, plane } = if value.is_nan() {
            ParameterGradient {
                via: vec![[f64::NAN; 3]; chain.input.via.len()],
                time: vec![],
                plane: f64::NAN,
            }
        } else {
            chain.gradient(&adjoint, direct_l)
        };
        out.values.push(value);
        out.via.push(via);
        out.time.push(time);
        out.plane.push(plane);
    }
    debug_assert_eq!(header.flags & FLAG_CLOSED != 0, chain.input.via.is_closed());
    Ok(out)
}

/// The gradients of a time-optimal set: its duration's alone (docs/model.md §13), the other
/// fields refused (their samples move with the whole profile).
fn time_optimal(
    plan: &Plan,
    set: usize,
    arm: &Arm,
    fields: &[Field],
    chain: &Chain,
    law: &TimeOptimal,
) -> Result<SetGradient> {
    let time = &chain.input.time;
    if fields.iter().any(|&f| f != Field::Duration) {
        return Err(chain::no_gradient(
            plan.label(set),
            time,
            OPTIMAL_FIELDS_ONLY,
        ));
    }
    if chain.input.via.len() > optimal::MAX_VIA {
        return Err(chain::no_gradient(
            plan.label(set),
            time,
            optimal::TOO_MANY_VIA,
        ));
    }
    let (value, g) = optimal::duration(&plan.headers[set], plan.segments_of(set), arm, law, chain)?;
    let n = chain.input.via.len();
    let via: Vec<[f64; 3]> = (0..n)
        .map(|i| [g[3 * i], g[3 * i + 1], g[3 * i + 2]])
        .collect();
    Ok(SetGradient {
        status: Status::Ok,
        values: vec![value; fields.len()],
        via: vec![via; fields.len()],
        time: vec![g[3 * n + 1..].to_vec(); fields.len()],
        plane: vec![g[3 * n]; fields.len()],
    })
}

/// Why a time-optimal set has no gradients of a field other than its duration.
const OPTIMAL_FIELDS_ONLY: &str = "under the time-optimal law only `duration` has gradients \
     (its samples, uniform in time along the whole profile, are not differentiated): ask for \
     duration alone, or plan with a formula law or via-times";

/// The forward pass of valid set `set` under time model `model`: in path coordinates for
/// constant-rate sets whose fields allow it, in jets of duals otherwise. `F`: whether the
/// duals fuse their multiply-adds (only where the CPU has FMA), `V`: the lanes of the
/// constant-rate pass (`steady.rs`) on the same path.
#[inline(always)]
fn forward<const F: bool, V: Lanes + Real>(
    plan: &Plan,
    set: usize,
    arm: &Arm,
    samples: usize,
    fields: &[Field],
    model: &TimeModel<'_>,
) -> Figures {
    match *model {
        TimeModel::ViaTimes { .. } => {
            samples::figures::<VIA_TIME_DIRS, F>(plan, set, arm, samples, model)
        }
        TimeModel::Formula {
            code: CONSTANT_RATE,
            parameter: omega,
            ..
        } if path_coordinates_serve(fields) => steady::figures::<V>(plan, set, arm, samples, omega),
        TimeModel::Formula { .. } => {
            samples::figures::<FORMULA_DIRS, F>(plan, set, arm, samples, model)
        }
    }
}

/// [`forward`] compiled for AVX2 and FMA (`crate::cpu::Path`): the duals' arrays of
/// directions become 256-bit lanes, and their product and quotient rules fuse their
/// multiply-adds, so the gradients round differently from the baseline path's (within 1e-13
/// of them).
///
/// # Safety
/// The CPU must have AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn forward_avx2(
    plan: &Plan,
    set: usize,
    arm: &Arm,
    samples: usize,
    fields: &[Field],
    model: &TimeModel<'_>,
) -> Figures {
    forward::<true, crate::lanes::Avx2>(plan, set, arm, samples, fields, model)
}

/// The columns [`SampleJacobians`] differentiates, in its order.
pub const JACOBIAN_COLUMNS: [&str; 9] = ["theta", "phi", "l", "x", "y", "z", "q1", "q2", "q3"];

/// The largest dense Jacobian computed at once, in entries (2^27: 1 GiB of f64).
pub const MAX_JACOBIAN_ENTRIES: usize = 1 << 27;

/// One set's dense Jacobians (docs/model.md §13): the derivative of q, P and Q at every
/// sample with respect to every via-point coordinate, what a trajectory optimiser with
/// per-sample constraints needs.
#[derive(Clone, Debug)]
pub struct SampleJacobians {
    /// Samples (uniform in time, both ends).
    pub samples: usize,
    /// Via-points of the set.
    pub via_points: usize,
    /// Each sample's [`JACOBIAN_COLUMNS`].
    pub values: Vec<[f64; 9]>,
    /// `d(column c at sample k)/d(coordinate j of via-point i)` at
    /// `((k * 9 + c) * via_points + i) * 3 + j`, coordinates (theta, phi, l); a closed set's
    /// shared via-point on row 0, row n-1 zero.
    pub jacobian: Vec<f64>,
}

impl SampleJacobians {
    /// The derivative of column `c` at sample `k` with respect to via-point `i`'s coordinates.
    pub fn at(&self, k: usize, c: usize, i: usize) -> [f64; 3] {
        let o = ((k * 9 + c) * self.via_points + i) * 3;
        [self.jacobian[o], self.jacobian[o + 1], self.jacobian[o + 2]]
    }
}

/// The dense Jacobians of set `set` over `samples` samples: the derivative of each segment
/// coefficient and set-wide quantity with respect to the via-points first (one reverse pass
/// each through the CPU stage), then each sample's dual q, P, Q times them.
pub fn sample_jacobians(
    plan: &Plan,
    set: usize,
    arm: &Arm,
    samples: usize,
) -> Result<SampleJacobians> {
    if samples < 2 {
        return Err(InputError::TooFewSamples { value: samples }.into());
    }
    plan.check_sets(&[set])?;
    if let Some(e) = plan.status(set) {
        return Err(e.clone());
    }
    let chain = Chain::new(plan, set)?;
    let time = chain.input.time;
    if let Some(why) = chain::jacobian_refusal(&time) {
        return Err(chain::no_gradient(plan.label(set), &time, why));
    }
    let n = chain.input.via.len();
    let entries = samples.saturating_mul(9).saturating_mul(n * 3);
    if entries > MAX_JACOBIAN_ENTRIES {
        return Err(InputError::BadOption {
            option: "samples",
            message: format!(
                "the dense Jacobians of set {} would hold {entries} entries ({samples} samples x 9                  columns x {n} via-points x 3), more than {MAX_JACOBIAN_ENTRIES}: take fewer samples",
                plan.label(set)
            ),
        }
        .into());
    }
    let header = &plan.headers[set];
    let mut out = SampleJacobians {
        samples,
        via_points: n,
        values: Vec::with_capacity(samples),
        jacobian: vec![0.0; entries],
    };
    let segments = plan.segments_of(set).len();
    let model = time_model(&chain, header.span);
    match model {
        TimeModel::ViaTimes { .. } => {
            fill_jacobians::<VIA_TIME_DIRS>(plan, set, arm, &chain, &model, segments, &mut out);
        }
        TimeModel::Formula { .. } => {
            fill_jacobians::<FORMULA_DIRS>(plan, set, arm, &chain, &model, segments, &mut out);
        }
    }
    Ok(out)
}

/// The time law of a set that has gradients (the time-optimal law is refused before), as the
/// forward passes take it.
fn time_model(chain: &Chain, span: f64) -> TimeModel<'_> {
    match (chain.input.time, &chain.via_times) {
        (TimeLaw::ConstantRate { omega }, _) => TimeModel::Formula {
            code: CONSTANT_RATE,
            span,
            parameter: omega,
        },
        (TimeLaw::RestToRest { duration }, _) => TimeModel::Formula {
            code: REST_TO_REST,
            span,
            parameter: duration,
        },
        (_, Some((offsets, _, slopes))) => TimeModel::ViaTimes {
            times: chain.input.via.times().expect("via-times sets carry times"),
            offsets,
            slopes,
        },
        (law, None) => unreachable!("{} is refused before", law.name()),
    }
}

fn fill_jacobians<const N: usize>(
    plan: &Plan,
    set: usize,
    arm: &Arm,
    chain: &Chain,
    model: &TimeModel<'_>,
    segments: usize,
    out: &mut SampleJacobians,
) {
    let per_segment = model.per_segment();
    let global = N - per_segment;
    let n = out.via_points;
    // d(direction)/d(via-points): a reverse pass from each unit adjoint.
    let unit = |seg: Option<usize>, dir: usize| {
        let mut a = Adjoint::zeros(segments, per_segment, global);
        match seg {
            Some(i) => a.segments[i][dir] = 1.0,
            None => a.global[dir] = 1.0,
        }
        chain.gradient(&a, None).via.concat()
    };
    let seg_rows: Vec<Vec<Vec<f64>>> = (0..segments)
        .map(|i| (0..per_segment).map(|d| unit(Some(i), d)).collect())
        .collect();
    let global_rows: Vec<Vec<f64>> = (0..global).map(|d| unit(None, d)).collect();
    let width = n * 3;
    samples::columns::<N, false>(plan, set, arm, out.samples, model, |k, seg, cols| {
        out.values.push(cols.map(|c| c.re));
        for (c, col) in cols.iter().enumerate() {
            let row = &mut out.jacobian[(k * 9 + c) * width..(k * 9 + c + 1) * width];
            for (d, &e) in col.eps.iter().enumerate() {
                if e == 0.0 {
                    continue;
                }
                let basis = if d < per_segment {
                    &seg_rows[seg][d]
                } else {
                    &global_rows[d - per_segment]
                };
                for (r, b) in row.iter_mut().zip(basis) {
                    *r += e * b;
                }
            }
        }
    });
}

/// A field's value and adjoint from the forward pass's figures (the summary's own finishing:
/// means over T, square roots, the extremes with the via-points, the limit ratio), and the
/// via-point whose l it is, where an l extreme is attained at a via-point.
fn finish(
    f: &Figures,
    field: Field,
    plan: &Plan,
    set: usize,
    arm: &Arm,
) -> (f64, Adjoint, Option<usize>) {
    let segments = plan.segments_of(set).len();
    let per_segment = f.sums[0].1.per_segment();
    let global = f.duration.1.len();
    let (t, dt) = (f.duration.0, &f.duration.1);
    let zero = || Adjoint::zeros(segments, per_segment, global);
    let sum = |s: SumOf| &f.sums[s.index()];
    let peak = |p: PeakOf| {
        let pk = &f.peaks[p.index()];
        let mut a = zero();
        a.add(pk.segment, 1.0, &pk.eps);
        (pk.value, a)
    };
    // F = phi(S, T): phi_S times S's adjoint, plus phi_T times T's.
    let of_sum = |s: SumOf, value: f64, phi_s: f64, phi_t: f64| {
        let (_, adj) = sum(s);
        let mut a = zero();
        a.add_scaled(phi_s, adj);
        for (x, d) in a.global.iter_mut().zip(dt) {
            *x += phi_t * d;
        }
        (value, a, None)
    };
    let mean = |s: SumOf| {
        let total = sum(s).0;
        of_sum(s, total / t, 1.0 / t, -total / (t * t))
    };
    match field {
        Field::Duration => {
            let mut a = zero();
            a.global.copy_from_slice(dt);
            (t, a, None)
        }
        Field::PathLength => of_sum(SumOf::Path, sum(SumOf::Path).0, 1.0, 0.0),
        Field::Energy => of_sum(SumOf::Energy, sum(SumOf::Energy).0, 1.0, 0.0),
        Field::RmsQ(i) => {
            let s = sum(SumOf::ForceSq(i)).0;
            let rms = (s / t).sqrt();
            if rms > 0.0 {
                of_sum(SumOf::ForceSq(i), rms, 0.5 / (rms * t), -0.5 * rms / t)
            } else {
                (rms, zero(), None)
            }
        }
        Field::ReachExcess => mean(SumOf::Reach),
        Field::PhiExcess => mean(SumOf::Phi),
        Field::LimitExcess => mean(SumOf::Limit),
        Field::PeakSpeed => with_none(peak(PeakOf::Speed)),
        Field::PeakAccel => with_none(peak(PeakOf::Accel)),
        Field::PeakJerk => with_none(peak(PeakOf::Jerk)),
        Field::PeakQ(i) => with_none(peak(PeakOf::Force(i))),
        Field::PeakPower => with_none(peak(PeakOf::Power)),
        Field::PeakRate(i) => with_none(peak(PeakOf::Rate(i))),
        Field::PeakJointAccel(i) => with_none(peak(PeakOf::JointAccel(i))),
        Field::LMax | Field::LMin => {
            let l = plan
                .input(set)
                .map(|i| i.via.l().to_vec())
                .unwrap_or_default();
            let (sign, p) = if field == Field::LMax {
                (1.0, PeakOf::L)
            } else {
                (-1.0, PeakOf::NegL)
            };
            let (v, mut a) = peak(p);
            // The via-point extreme, where it is beyond every sample's.
            let best = (0..l.len()).fold(None::<usize>, |b, k| match b {
                Some(j) if sign * l[j] >= sign * l[k] => Some(j),
                _ => Some(k),
            });
            match best {
                Some(j) if sign * l[j] > v => (l[j], zero(), Some(j)),
                _ => {
                    if sign < 0.0 {
                        a = negated(a);
                    }
                    (sign * v, a, None)
                }
            }
        }
        Field::LimitRatio => {
            let limits = arm.limits.all();
            // The order of `Limits::all`: the rates and joint accelerations, then the forces.
            let peaks: Vec<PeakOf> = PeakOf::ALL[7..13]
                .iter()
                .chain(&PeakOf::ALL[3..6])
                .copied()
                .collect();
            let mut best: Option<(f64, usize)> = None;
            for (i, lim) in limits.iter().enumerate() {
                if let Some(lim) = lim {
                    let r = f.peaks[peaks[i].index()].value / lim;
                    if best.is_none_or(|(b, _)| r > b) {
                        best = Some((r, i));
                    }
                }
            }
            match best {
                None => (f64::NAN, zero(), None),
                Some((r, i)) => {
                    let (_, a) = peak(peaks[i]);
                    let mut scaled = zero();
                    scaled.add_scaled(1.0 / limits[i].expect("chosen among the given"), &a);
                    (r, scaled, None)
                }
            }
        }
    }
}

fn with_none((v, a): (f64, Adjoint)) -> (f64, Adjoint, Option<usize>) {
    (v, a, None)
}

fn negated(a: Adjoint) -> Adjoint {
    let mut out = Adjoint::zeros(a.segments.len(), a.per_segment(), a.global.len());
    out.add_scaled(-1.0, &a);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{RadialLaw, Rules, TangentRule, ViaPoints};

    /// Every number the forward pass leaves, in order.
    fn flat(f: &Figures) -> Vec<f64> {
        let mut out = vec![f.duration.0];
        out.extend(&f.duration.1);
        for (value, a) in &f.sums {
            out.push(*value);
            out.extend(a.segments.iter().flatten());
            out.extend(&a.global);
        }
        for p in &f.peaks {
            out.push(p.value);
            out.push(p.segment as f64);
            out.extend(&p.eps);
        }
        out
    }

    /// The AVX2 entry runs the same formulas as the baseline one, its duals' multiply-adds
    /// fused: the two agree to 1e-13 of the pass's largest number, for each time law and both
    /// passes. Without AVX2 there is nothing to compare: the test says so.
    #[test]
    fn both_cpu_paths_give_the_same_forward_pass() {
        if !Path::Avx2Fma.available() {
            eprintln!("this CPU has no AVX2: only the baseline path runs here");
            return;
        }
        let via = ViaPoints::from_degrees(
            &[20.0, 60.0, 130.0, 170.0, 225.0],
            &[39.0, 51.0, 37.0, 38.0, 28.0],
            &[1.0, 0.65, 0.9, 1.1, 1.3],
        )
        .unwrap();
        let timed = via
            .clone()
            .with_times(vec![0.0, 0.9, 2.1, 2.8, 4.0])
            .unwrap();
        let arm = Arm::default();
        let cases = [
            (&via, TimeLaw::ConstantRate { omega: 1.3 }),
            (&via, TimeLaw::RestToRest { duration: 5.0 }),
            (&timed, TimeLaw::ViaTimes),
        ];
        let all = [
            Field::Energy,
            Field::PeakAccel,
            Field::PeakJerk,
            Field::RmsQ(1),
        ];
        let steady = [Field::Energy, Field::PathLength, Field::PeakQ(2)];
        let mut compared = 0;
        for (via, time) in cases {
            let rules = Rules::both(TangentRule::Pchip);
            let plan = Plan::single(via, &rules, RadialLaw::Phi, time).unwrap();
            let chain = Chain::new(&plan, 0).unwrap();
            let model = time_model(&chain, plan.headers[0].span);
            for fields in [&all[..], &steady[..]] {
                let base = flat(&forward::<false, wide::f64x4>(
                    &plan, 0, &arm, 333, fields, &model,
                ));
                // SAFETY: the CPU has AVX2 and FMA (asked above).
                let fast = flat(&unsafe { forward_avx2(&plan, 0, &arm, 333, fields, &model) });
                assert_eq!(base.len(), fast.len());
                let largest = base.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                let tol = 1e-13 * largest;
                let mut rounded = 0;
                for (i, (a, b)) in base.iter().zip(&fast).enumerate() {
                    let same = a.to_bits() == b.to_bits() || (a - b).abs() <= tol;
                    assert!(same, "{time:?} {fields:?} #{i}: {a} vs {b} (tol {tol:e})");
                    rounded += usize::from(a.to_bits() != b.to_bits());
                }
                // The fused pass does round differently, so the check above is not vacuous.
                assert!(rounded > 0, "{time:?} {fields:?}: {rounded} differ");
                compared += base.len();
            }
        }
        assert!(compared > 1000, "{compared} numbers compared");
    }
}
