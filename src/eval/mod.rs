//! The f64 reference evaluator (docs/model.md §6–8): per-sample kinematics and forces, and per-set
//! summaries, for one set or a whole [`Plan`] on all cores.
//!
//! `shaders/common.wgsl` mirrors `kinematics` (behind [`evaluate`]) line by line in f32: the
//! general jet path, which every law takes. Constant-rate sets (the paper's law, and every
//! sweep's default) take the path-coordinate kernel of `uniform.rs` for dense rows and
//! summaries (docs/model.md §6, "Constant rate in path coordinates"); the tests hold the two
//! together.

mod summary;
mod uniform;

pub use crate::output::{
    reject_non_finite, Sample, SetOutcomes, Status, Summary, Value, REACH_TOL,
};
pub use crate::sampling::{first_sample, locate, segment_starts};
pub use summary::Accumulator;

use crate::arm::Arm;
use crate::cpu::Path;
use crate::error::{GnomonError, InputError, Result};
use crate::hermite::Cubic;
use crate::jet::Jet;
#[cfg(target_arch = "x86_64")]
use crate::lanes::Avx2;
use crate::lanes::Lanes;
use crate::layout::{Plan, Segment, SetHeader};
use crate::real::Real;
use crate::time::{sample_time, theta_offset, Timing};
use rayon::prelude::*;
use wide::f64x4;

/// Evaluates one set at time `t` on segment `seg` (see [`locate`]).
pub fn evaluate(header: &SetHeader, seg: &Segment, arm: &Arm, t: f64) -> Sample {
    let offset = theta_offset(header.time_law, header.span, header.duration, t);
    evaluate_offset(header, seg, arm, t, offset)
}

/// [`evaluate`] given the time law's `theta(t) - theta_0` jet (docs/model.md §6).
fn evaluate_offset(header: &SetHeader, seg: &Segment, arm: &Arm, t: f64, offset: Jet) -> Sample {
    let k = kinematics(header, seg, arm, offset);
    Sample {
        t,
        q: k.q,
        qd: k.qd,
        qdd: k.qdd,
        p: k.p,
        v: k.v,
        a: k.a,
        j: k.j,
        force: k.force,
    }
}

/// A sample's kinematics and forces, for one sample (`f64`) or four (`f64x4`).
#[derive(Clone, Copy, Debug)]
pub struct Kin<T> {
    /// Joint coordinates.
    pub q: [T; 3],
    /// Joint rates (rad/s, rad/s, m/s).
    pub qd: [T; 3],
    /// Joint accelerations (rad/s^2, rad/s^2, m/s^2).
    pub qdd: [T; 3],
    /// Tip position.
    pub p: [T; 3],
    /// Tip velocity (m/s).
    pub v: [T; 3],
    /// Tip acceleration (m/s^2).
    pub a: [T; 3],
    /// Tip jerk (m/s^3).
    pub j: [T; 3],
    /// Generalized forces.
    pub force: [T; 3],
    /// `(sin phi, cos phi)`, algebraic in the projected radius (what the forces took).
    pub sin_cos_phi: (T, T),
}

/// docs/model.md §4, §6, §7 on one segment, given `theta(t) - theta_0` as a jet.
/// `shaders/common.wgsl` (`evaluate`) is the same, line by line, in f32.
#[inline(always)]
pub(crate) fn kinematics<T: Real>(
    header: &SetHeader,
    seg: &Segment,
    arm: &Arm,
    offset: Jet<T>,
) -> Kin<T> {
    kinematics_of(
        &SetConstants::of(header),
        &SegmentConstants::of(seg),
        arm,
        offset,
    )
}

/// What the kinematics take of a set's header, in the evaluator's scalar: constants
/// (`splat`) for the evaluators, dual numbers for the gradients (`crate::grad`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct SetConstants<T> {
    /// L (m).
    pub plane: T,
    /// theta_0 (rad).
    pub theta0: T,
}

impl<T: Real> SetConstants<T> {
    #[inline(always)]
    pub(crate) fn of(h: &SetHeader) -> Self {
        SetConstants {
            plane: T::splat(h.plane),
            theta0: T::splat(h.theta0),
        }
    }
}

/// A [`Segment`]'s coefficients in the evaluator's scalar (see [`SetConstants`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct SegmentConstants<T> {
    pub theta_start: T,
    pub inv_h_theta: T,
    pub sin_theta: T,
    pub cos_theta: T,
    pub r: [T; 4],
    pub phi_start: T,
    pub inv_h_phi: T,
    pub l: [T; 4],
    pub l_in_theta: bool,
}

impl<T: Real> SegmentConstants<T> {
    #[inline(always)]
    pub(crate) fn of(seg: &Segment) -> Self {
        let c = T::splat;
        SegmentConstants {
            theta_start: c(seg.theta_start),
            inv_h_theta: c(1.0 / seg.h_theta),
            sin_theta: c(seg.sin_theta),
            cos_theta: c(seg.cos_theta),
            // Written out, not `map`, which a caller's inlining can leave a call.
            r: [c(seg.r[0]), c(seg.r[1]), c(seg.r[2]), c(seg.r[3])],
            phi_start: c(seg.phi_start),
            inv_h_phi: c(1.0 / seg.h_phi),
            l: [c(seg.l[0]), c(seg.l[1]), c(seg.l[2]), c(seg.l[3])],
            l_in_theta: seg.l_in_theta != 0,
        }
    }
}

/// [`kinematics`] on constants in any scalar: the one body the evaluators and the gradients
/// share.
#[inline(always)]
pub(crate) fn kinematics_of<T: Real>(
    set: &SetConstants<T>,
    seg: &SegmentConstants<T>,
    arm: &Arm,
    offset: Jet<T>,
) -> Kin<T> {
    let c = T::splat;
    // Relative to the segment's knot: s = theta - theta_i, u = s / h.
    let s = Jet {
        v: offset.v - seg.theta_start,
        ..offset
    };
    let u = s.scale(seg.inv_h_theta);

    // §4 polar interpolant R(theta) in the local coordinate.
    let r_cubic = Cubic(seg.r);
    let r = r_cubic.compose(u);
    let rise = r_cubic.rise(u.v);

    // §4 direction: phi - phi_i = atan2((R - R_i) L, L^2 + R R_i), no cancellation.
    let plane = set.plane;
    let dphi = (rise * plane).phase(plane * plane + r.v * seg.r[0]);
    let x = r.scale(c(1.0) / plane);
    let phi = x.atan_with(seg.phi_start + dphi);
    // sin and cos of phi = atan(x) are algebraic in x.
    let inv = c(1.0) / (c(1.0) + x.v * x.v).sqrt();
    let (sp, cp) = (x.v * inv, inv);
    let (sin_phi, cos_phi) = phi.sin_cos_with(sp, cp);

    // theta and its sine and cosine from the reduced knot angle (§10).
    let (ss, cs) = s.v.sin_cos();
    let theta = Jet {
        v: set.theta0 + offset.v,
        ..offset
    };
    let (st, ct) = (seg.sin_theta, seg.cos_theta);
    let (sin_theta, cos_theta) = theta.sin_cos_with(st * cs + ct * ss, ct * cs - st * ss);

    // §4 radial interpolant: l(phi), or l(theta) on degenerate segments / radial law theta.
    let w = if seg.l_in_theta {
        u
    } else {
        Jet { v: dphi, ..phi }.scale(seg.inv_h_phi)
    };
    let l = Cubic(seg.l).compose(w);

    // §6 Cartesian: P = O2 + l e_r, as jets (v, a, jerk come with it).
    let l_sin = l * sin_phi;
    let px = l_sin * cos_theta;
    let py = l_sin * sin_theta;
    let pz = l * cos_phi;

    let qd = [theta.d1, phi.d1, l.d1];
    let qdd = [theta.d2, phi.d2, l.d2];
    Kin {
        q: [theta.v, phi.v, l.v],
        qd,
        qdd,
        p: [px.v, py.v, c(arm.l1) + pz.v],
        v: [px.d1, py.d1, pz.d1],
        a: [px.d2, py.d2, pz.d2],
        j: [px.d3, py.d3, pz.d3],
        force: arm.forces_sc(sp, cp, l.v, qd, qdd),
        sin_cos_phi: (sp, cp),
    }
}

/// Four samples' kinematics as four [`Sample`]s at times `t`: each field vector is unpacked
/// once, then the lanes are laid out row by row.
fn unpack(k: &Kin<f64x4>, t: [f64; 4], out: &mut [Sample]) {
    let fields = [k.q, k.qd, k.qdd, k.p, k.v, k.a, k.j, k.force];
    let cols: [[[f64; 4]; 3]; 8] = fields.map(|f| f.map(f64x4::to_array));
    for (i, row) in out.iter_mut().enumerate().take(4) {
        let flat: &mut [f64; crate::contract::dense::COUNT] = bytemuck::cast_mut(row);
        flat[0] = t[i];
        for (f, col) in cols.iter().enumerate() {
            for (c, lanes) in col.iter().enumerate() {
                flat[1 + 3 * f + c] = lanes[i];
            }
        }
    }
}

/// Set `set` at any time `t` (in `[0, T]`; outside it the end segments are extrapolated);
/// an invalid set gives its error. At a knot (or a piece boundary of a tabulated law) it takes
/// what starts there, the right limit; [`at_left`] takes what ends there.
pub fn at(plan: &Plan, set: usize, arm: &Arm, t: f64) -> Result<Sample> {
    at_side(plan, set, arm, t, false)
}

/// As [`at`], with the piece and segment that end at `t` where accelerations and forces jump
/// (the left limit).
pub fn at_left(plan: &Plan, set: usize, arm: &Arm, t: f64) -> Result<Sample> {
    at_side(plan, set, arm, t, true)
}

fn at_side(plan: &Plan, set: usize, arm: &Arm, t: f64, left: bool) -> Result<Sample> {
    if let Some(e) = plan.status(set) {
        return Err(e.clone());
    }
    let header = &plan.headers[set];
    let segments = plan.segments_of(set);
    // The last item starting before x (left) or at or before it (right), as `locate` and
    // `time::piece_at` take the right one.
    let last = |n: usize, starts_by: usize| starts_by.clamp(1, n) - 1;
    let before = |start: f64, x: f64| if left { start < x } else { start <= x };
    let (offset, seg) = match plan.timing(set) {
        Timing::Table { pieces, .. } => {
            let p = last(
                pieces.len(),
                pieces.partition_point(|p| before(p.t_start, t)),
            );
            (pieces[p].offset(t), pieces[p].segment as usize)
        }
        timing @ Timing::Formula { .. } => {
            let o = timing.offset(t);
            let n = segments.partition_point(|g| before(g.theta_start, o.v));
            (o, last(segments.len(), n))
        }
    };
    let mut row = [evaluate_offset(header, &segments[seg], arm, t, offset)];
    reject_non_finite(plan.label(set), &mut row, "sample")?;
    Ok(row[0])
}

/// Visits the `samples` uniform samples of set `set` in order: four at a time (`four(k0,
/// kinematics, times)` for samples k0..k0+3, k0 a multiple of 4, all on one segment) where it
/// can, one at a time (`one(k, sample)`) elsewhere. Which path a sample takes depends only on
/// its index and the segment table, so every caller sees the same values.
trait Visit {
    fn one(&mut self, k: usize, sample: &Sample);
    fn four(&mut self, k0: usize, kin: &Kin<f64x4>, t: [f64; 4]);
}

fn for_each_sample(plan: &Plan, set: usize, arm: &Arm, samples: usize, visit: &mut impl Visit) {
    for_each_sample_in(plan, set, arm, samples, 0..samples, visit);
}

/// [`for_each_sample`] for the samples `range` only. With `range.start` a multiple of 4 every
/// sample takes the path it takes in a whole-set visit, so windows join bit for bit. Four
/// samples' kinematics are computed on this CPU's path (`crate::cpu::Path`).
fn for_each_sample_in(
    plan: &Plan,
    set: usize,
    arm: &Arm,
    samples: usize,
    range: std::ops::Range<usize>,
    visit: &mut impl Visit,
) {
    match Path::current() {
        #[cfg(target_arch = "x86_64")]
        Path::Avx2Fma if Path::Avx2Fma.available() => {
            // SAFETY: the CPU has AVX2 and FMA (just asked).
            unsafe { for_each_sample_avx2(plan, set, arm, samples, range, visit) }
        }
        _ => for_each_sample_on::<f64x4>(plan, set, arm, samples, range, visit),
    }
}

/// [`for_each_sample_on`] compiled for AVX2 and FMA, in [`Avx2`] lanes.
///
/// # Safety
/// The CPU must have AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn for_each_sample_avx2(
    plan: &Plan,
    set: usize,
    arm: &Arm,
    samples: usize,
    range: std::ops::Range<usize>,
    visit: &mut impl Visit,
) {
    for_each_sample_on::<Avx2>(plan, set, arm, samples, range, visit);
}

/// Four lanes of kinematics as `wide`'s lanes, which the visitors take.
#[inline(always)]
fn to_wide<V: Lanes>(k: &Kin<V>) -> Kin<f64x4> {
    let w = |v: [V; 3]| v.map(|x| f64x4::from(x.to_array()));
    let (s, c) = k.sin_cos_phi;
    Kin {
        q: w(k.q),
        qd: w(k.qd),
        qdd: w(k.qdd),
        p: w(k.p),
        v: w(k.v),
        a: w(k.a),
        j: w(k.j),
        force: w(k.force),
        sin_cos_phi: (f64x4::from(s.to_array()), f64x4::from(c.to_array())),
    }
}

#[inline(always)]
fn for_each_sample_on<V: Lanes + Real>(
    plan: &Plan,
    set: usize,
    arm: &Arm,
    samples: usize,
    range: std::ops::Range<usize>,
    visit: &mut impl Visit,
) {
    let header = &plan.headers[set];
    let segments = plan.segments_of(set);
    let timing = plan.timing(set);
    let mut starts = Vec::with_capacity(segments.len());
    segment_starts(plan, set, samples, &mut starts);
    let next_start = |seg: usize| starts.get(seg + 1).map_or(usize::MAX, |&k| k as usize);
    let offset = |k: usize| timing.sample_offset(k, samples);
    let (mut seg, mut k) = (0, range.start);
    let end = range.end.min(samples);
    while k < end {
        while next_start(seg) <= k {
            seg += 1;
        }
        if k % 4 == 0 && k + 4 <= end && next_start(seg) >= k + 4 {
            let o = [offset(k), offset(k + 1), offset(k + 2), offset(k + 3)];
            let pack = |f: fn(&Jet) -> f64| V::from([f(&o[0]), f(&o[1]), f(&o[2]), f(&o[3])]);
            let jet = Jet::new(
                pack(|j| j.v),
                pack(|j| j.d1),
                pack(|j| j.d2),
                pack(|j| j.d3),
            );
            let t = std::array::from_fn(|i| sample_time(k + i, samples, header.duration));
            let kin = kinematics(header, &segments[seg], arm, jet);
            visit.four(k, &to_wide(&kin), t);
            k += 4;
        } else {
            let t = sample_time(k, samples, header.duration);
            visit.one(
                k,
                &evaluate_offset(header, &segments[seg], arm, t, offset(k)),
            );
            k += 1;
        }
    }
}

/// Whether set `set` runs at a constant rate: its samples and summary then take the path of
/// `uniform.rs` (docs/model.md §6, "Constant rate in path coordinates").
fn is_constant_rate(plan: &Plan, set: usize) -> bool {
    matches!(
        plan.timing(set),
        Timing::Formula {
            code: crate::time::CONSTANT_RATE,
            ..
        }
    )
}

fn check_samples(samples: usize) -> Result<()> {
    if samples < 2 {
        Err(GnomonError::Input(InputError::TooFewSamples {
            value: samples,
        }))
    } else {
        Ok(())
    }
}

/// Dense samples of set `set` into `out` (length = samples). An invalid set gives its error and
/// leaves `out` zeroed; a non-finite result (only for absurd input magnitudes) is an error too.
pub fn samples_into(plan: &Plan, set: usize, arm: &Arm, out: &mut [Sample]) -> Result<()> {
    samples_window_into(plan, set, arm, out.len(), 0, out)
}

/// Dense samples of set `set` into `out` by the general jet path (docs/model.md §6, "Jets"),
/// whatever its law: [`samples_into`] takes it for every law but constant rate, whose sets take
/// the path-coordinate kernel ("Constant rate in path coordinates"). The two agree to rounding,
/// which the tests check with this function.
pub fn jet_samples_into(plan: &Plan, set: usize, arm: &Arm, out: &mut [Sample]) -> Result<()> {
    check_samples(out.len())?;
    let n = out.len();
    fill_rows(plan, set, out, |out| {
        for_each_sample(plan, set, arm, n, &mut Rows(out, 0));
        false
    })
}

/// What every dense call does around its kernel: an invalid set gives its error with `out`
/// zeroed; `fill` writes the rows and says whether it knows them all finite (if not, they are
/// looked at row by row and a non-finite one is an error).
fn fill_rows(
    plan: &Plan,
    set: usize,
    out: &mut [Sample],
    fill: impl FnOnce(&mut [Sample]) -> bool,
) -> Result<()> {
    if let Some(e) = plan.status(set) {
        out.fill(Sample::default());
        return Err(e.clone());
    }
    if fill(out) {
        Ok(())
    } else {
        reject_non_finite(plan.label(set), out, "sample")
    }
}

/// Dense rows of samples `first..first + out.len()` (lanes transposed into samples).
struct Rows<'a>(&'a mut [Sample], usize);

impl Visit for Rows<'_> {
    fn one(&mut self, k: usize, s: &Sample) {
        self.0[k - self.1] = *s;
    }
    fn four(&mut self, k0: usize, kin: &Kin<f64x4>, t: [f64; 4]) {
        let i = k0 - self.1;
        unpack(kin, t, &mut self.0[i..i + 4]);
    }
}

/// Samples `first..first + out.len()` of the `samples` of set `set` (a window of a long set;
/// `first` a multiple of 4, so the rows equal those of [`samples_into`] bit for bit; that is
/// this with the whole set as its window).
pub fn samples_window_into(
    plan: &Plan,
    set: usize,
    arm: &Arm,
    samples: usize,
    first: usize,
    out: &mut [Sample],
) -> Result<()> {
    check_samples(samples)?;
    if !first.is_multiple_of(4) || first + out.len() > samples {
        return Err(GnomonError::Input(InputError::BufferSize {
            expected: samples - first.min(samples),
            got: out.len(),
        }));
    }
    fill_rows(plan, set, out, |out| {
        if is_constant_rate(plan, set) {
            uniform::rows_on(Path::current(), plan, set, arm, samples, first, out)
        } else {
            let range = first..first + out.len();
            for_each_sample_in(plan, set, arm, samples, range, &mut Rows(out, first));
            false
        }
    })
}

/// Dense samples of one set, allocated.
pub fn samples(plan: &Plan, set: usize, arm: &Arm, samples: usize) -> Result<Vec<Sample>> {
    check_samples(samples)?;
    let mut out = vec![Sample::default(); samples];
    samples_into(plan, set, arm, &mut out)?;
    Ok(out)
}

/// Dense samples of every set of `plan`, on all cores, into `out` (sets × samples, set-major).
/// Returns each set's result; sets that fail keep zeroed rows.
pub fn batch_samples_into(
    plan: &Plan,
    arm: &Arm,
    samples: usize,
    out: &mut [Sample],
) -> Result<SetOutcomes> {
    check_samples(samples)?;
    let expected = plan.len() * samples;
    if out.len() != expected {
        return Err(GnomonError::Input(InputError::BufferSize {
            expected,
            got: out.len(),
        }));
    }
    Ok(out
        .par_chunks_mut(samples)
        .enumerate()
        .map(|(set, rows)| samples_into(plan, set, arm, rows))
        .collect::<Vec<_>>()
        .into())
}

/// The summary of set `set` over `samples` uniform samples, writing nothing per sample.
pub fn summary(plan: &Plan, set: usize, arm: &Arm, samples: usize) -> Summary {
    if let Some(e) = plan.status(set) {
        return Summary::invalid_in(plan, set, e);
    }
    if samples < 2 {
        return Summary::invalid(&GnomonError::Input(InputError::TooFewSamples {
            value: samples,
        }));
    }
    if is_constant_rate(plan, set) {
        return uniform::summary_on(Path::current(), plan, set, arm, samples);
    }
    let header = &plan.headers[set];
    /// Summary only: lanes go straight into the accumulator's lanes.
    struct Sum {
        acc: Accumulator,
        dt: f64,
        samples: usize,
    }
    impl Sum {
        fn weight(&self, k: usize) -> f64 {
            if k == 0 || k + 1 == self.samples {
                0.5 * self.dt
            } else {
                self.dt
            }
        }
    }
    impl Visit for Sum {
        fn one(&mut self, k: usize, s: &Sample) {
            let w = self.weight(k);
            self.acc.push(s, w);
        }
        fn four(&mut self, k0: usize, kin: &Kin<f64x4>, t: [f64; 4]) {
            let w = f64x4::from(std::array::from_fn::<f64, 4, _>(|i| self.weight(k0 + i)));
            self.acc.push4(kin, w, t[3]);
        }
    }
    let mut sum = Sum {
        acc: Accumulator::new(arm),
        dt: header.duration / (samples - 1) as f64,
        samples,
    };
    for_each_sample(plan, set, arm, samples, &mut sum);
    sum.acc.finish(plan, set, arm)
}

/// Summaries of every set of `plan` on all cores (the sweep path).
pub fn summaries(plan: &Plan, arm: &Arm, samples: usize) -> Result<Vec<Summary>> {
    check_samples(samples)?;
    Ok((0..plan.len())
        .into_par_iter()
        .with_max_len(8)
        .map(|set| summary(plan, set, arm, samples))
        .collect())
}
