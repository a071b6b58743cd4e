//! The f64 reference evaluator (MODEL §6–8): per-sample kinematics and forces, and per-set
//! summaries, for one set or a whole [`Plan`] on all cores.
//!
//! `shaders/common.wgsl` mirrors [`evaluate`] line by line in f32.

mod summary;

pub use summary::{Accumulator, AccumulatorParts, Status, Summary, Value, REACH_TOL};

use crate::arm::Arm;
use crate::error::{GnomonError, Result};
use crate::hermite::Cubic;
use crate::jet::Jet;
use crate::plan::{Plan, Segment, SetHeader};
use crate::time::{sample_time, theta_offset};
use rayon::prelude::*;

/// One evaluated sample: time, joint coordinates and their derivatives, the end-effector in
/// frame (0), and the generalized forces. SI units, radians. Its 25 `f64` fields are in the
/// order of the sample CSV's columns after `set` (and of the GPU's dense output columns).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Sample {
    /// s
    pub t: f64,
    /// (theta, phi, l): rad, rad, m
    pub q: [f64; 3],
    pub qd: [f64; 3],
    pub qdd: [f64; 3],
    /// End-effector position, velocity, acceleration, jerk (m, m/s, m/s², m/s³).
    pub p: [f64; 3],
    pub v: [f64; 3],
    pub a: [f64; 3],
    pub j: [f64; 3],
    /// (Q1, Q2, Q3): base torque N m, pin torque N m, axial force N.
    pub force: [f64; 3],
}

impl Sample {
    /// Mechanical power `Q . q_d` (W).
    pub fn power(&self) -> f64 {
        self.force
            .iter()
            .zip(&self.qd)
            .map(|(f, v)| f * v)
            .sum::<f64>()
    }

    /// Every field finite (an OR over the fields, which the compiler vectorizes).
    pub fn is_finite(&self) -> bool {
        let fields: &[f64; 25] = bytemuck::cast_ref(self);
        !fields.iter().fold(false, |bad, x| bad | !x.is_finite())
    }
}

/// Index of the segment that holds theta offset `x` (theta - theta_0), walking forward from
/// `from`: a sample on a knot takes the segment that starts there, one at or past the last knot
/// the last segment (MODEL §3).
pub fn locate(segments: &[Segment], x: f64, from: usize) -> usize {
    let mut i = from.min(segments.len() - 1);
    while i > 0 && x < segments[i].theta_start {
        i -= 1;
    }
    while i + 1 < segments.len() && x >= segments[i + 1].theta_start {
        i += 1;
    }
    i
}

/// Evaluates one set at time `t` on segment `seg` (see [`locate`]).
pub fn evaluate(header: &SetHeader, seg: &Segment, arm: &Arm, t: f64) -> Sample {
    let offset = theta_offset(header.time_law, header.span, header.duration, t);
    evaluate_offset(header, seg, arm, t, offset)
}

/// [`evaluate`] given the time law's `theta(t) - theta_0` jet (MODEL §6).
fn evaluate_offset(header: &SetHeader, seg: &Segment, arm: &Arm, t: f64, offset: Jet) -> Sample {
    // Relative to the segment's knot: s = theta - theta_i.
    let s = Jet {
        v: offset.v - seg.theta_start,
        ..offset
    };
    let u = s.scale(1.0 / seg.h_theta);

    // §4 polar interpolant R(theta) in the local coordinate.
    let r_cubic = Cubic(seg.r);
    let r = r_cubic.compose(u);
    let rise = r_cubic.rise(u.v);

    // §4 direction: phi - phi_i = atan2((R - R_i) L, L^2 + R R_i), no cancellation.
    let plane = header.plane;
    let den = plane * plane + r.v * seg.r[0];
    // The denominator is positive unless R overshoots far below 0; atan of the ratio is then
    // the same angle as atan2 and cheaper.
    let dphi = if den > 0.0 {
        (rise * plane / den).atan()
    } else {
        (rise * plane).atan2(den)
    };
    let x = r.scale(1.0 / plane);
    let phi = x.atan_with(seg.phi_start + dphi);
    // sin and cos of phi = atan(x) are algebraic in x.
    let inv = 1.0 / (1.0 + x.v * x.v).sqrt();
    let (sp, cp) = (x.v * inv, inv);
    let (sin_phi, cos_phi) = phi.sin_cos_with(sp, cp);

    // theta and its sine and cosine from the reduced knot angle (§10).
    let (ss, cs) = s.v.sin_cos();
    let theta = Jet {
        v: header.theta0 + offset.v,
        ..offset
    };
    let (sin_theta, cos_theta) = theta.sin_cos_with(
        seg.sin_theta * cs + seg.cos_theta * ss,
        seg.cos_theta * cs - seg.sin_theta * ss,
    );

    // §4 radial interpolant: l(phi), or l(theta) on degenerate segments / radial law theta.
    let w = if seg.l_in_theta != 0 {
        u
    } else {
        Jet { v: dphi, ..phi }.scale(1.0 / seg.h_phi)
    };
    let l = Cubic(seg.l).compose(w);

    // §6 Cartesian: P = O2 + l e_r, as jets (v, a, jerk come with it).
    let l_sin = l.mul(sin_phi);
    let px = l_sin.mul(cos_theta);
    let py = l_sin.mul(sin_theta);
    let pz = l.mul(cos_phi);

    let q = [theta.v, phi.v, l.v];
    let qd = [theta.d1, phi.d1, l.d1];
    let qdd = [theta.d2, phi.d2, l.d2];
    Sample {
        t,
        q,
        qd,
        qdd,
        p: [px.v, py.v, arm.l1 + pz.v],
        v: [px.d1, py.d1, pz.d1],
        a: [px.d2, py.d2, pz.d2],
        j: [px.d3, py.d3, pz.d3],
        force: arm.forces_sc(sp, cp, l.v, qd, qdd),
    }
}

/// Set `set` at any time `t` in `[0, T]` (a valid set; see [`Plan::status`]).
pub fn at(plan: &Plan, set: usize, arm: &Arm, t: f64) -> Sample {
    let header = &plan.headers[set];
    let segments = plan.segments_of(set);
    let x = theta_offset(header.time_law, header.span, header.duration, t).v;
    evaluate(header, &segments[locate(segments, x, 0)], arm, t)
}

/// `theta(t_k) - theta_0` of sample `k` of `samples`: the one expression every path uses to
/// place a sample (MODEL §6, §10).
pub fn sample_offset(header: &SetHeader, k: usize, samples: usize) -> Jet {
    let t = sample_time(k, samples, header.duration);
    theta_offset(header.time_law, header.span, header.duration, t)
}

/// For each segment, the first sample index whose theta offset is at or past the segment's
/// knot (the right limit of MODEL §3). Sample `k` belongs to the last segment whose start is
/// `<= k`. The CPU and GPU both take a sample's segment from this table, so they agree on it
/// even for a sample that lands within rounding of a knot, where a and Q jump.
pub fn segment_starts(
    header: &SetHeader,
    segments: &[Segment],
    samples: usize,
    out: &mut Vec<u32>,
) {
    out.clear();
    out.push(0);
    for seg in &segments[1..] {
        // Binary search on the monotone sample offsets: first k with offset >= theta_start.
        let (mut lo, mut hi) = (0usize, samples);
        while lo < hi {
            let mid = (lo + hi) / 2;
            if sample_offset(header, mid, samples).v >= seg.theta_start {
                hi = mid;
            } else {
                lo = mid + 1;
            }
        }
        out.push(lo as u32);
    }
}

/// Calls `f(k, sample)` for the `samples` uniform samples of set `set`.
fn for_each_sample(
    plan: &Plan,
    set: usize,
    arm: &Arm,
    samples: usize,
    mut f: impl FnMut(usize, &Sample),
) {
    let header = &plan.headers[set];
    let segments = plan.segments_of(set);
    let mut starts = Vec::with_capacity(segments.len());
    segment_starts(header, segments, samples, &mut starts);
    let mut seg = 0;
    for k in 0..samples {
        while seg + 1 < segments.len() && starts[seg + 1] as usize <= k {
            seg += 1;
        }
        let t = sample_time(k, samples, header.duration);
        let offset = theta_offset(header.time_law, header.span, header.duration, t);
        f(k, &evaluate_offset(header, &segments[seg], arm, t, offset));
    }
}

fn check_samples(samples: usize) -> Result<()> {
    if samples < 2 {
        Err(GnomonError::TooFewSamples { value: samples })
    } else {
        Ok(())
    }
}

/// Dense samples of set `set` into `out` (length = samples). An invalid set gives its error and
/// leaves `out` zeroed; a non-finite result (only for absurd input magnitudes) is an error too.
pub fn samples_into(plan: &Plan, set: usize, arm: &Arm, out: &mut [Sample]) -> Result<()> {
    check_samples(out.len())?;
    if let Some(e) = plan.status(set) {
        out.fill(Sample::default());
        return Err(e.clone());
    }
    let n = out.len();
    for_each_sample(plan, set, arm, n, |k, s| out[k] = *s);
    if let Some(bad) = out.iter().find(|s| !s.is_finite()) {
        let t = bad.t;
        out.fill(Sample::default());
        return Err(GnomonError::NonFiniteResult {
            set,
            what: "sample",
            t,
        });
    }
    Ok(())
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
) -> Result<Vec<Result<()>>> {
    check_samples(samples)?;
    let expected = plan.len() * samples;
    if out.len() != expected {
        return Err(GnomonError::BufferSize {
            expected,
            got: out.len(),
        });
    }
    Ok(out
        .par_chunks_mut(samples)
        .enumerate()
        .map(|(set, rows)| samples_into(plan, set, arm, rows))
        .collect())
}

/// The summary of set `set` over `samples` uniform samples, writing nothing per sample.
pub fn summary(plan: &Plan, set: usize, arm: &Arm, samples: usize) -> Summary {
    if let Some(e) = plan.status(set) {
        return Summary::invalid(e);
    }
    let header = &plan.headers[set];
    let mut acc = Accumulator::new();
    let dt = header.duration / (samples - 1) as f64;
    for_each_sample(plan, set, arm, samples, |k, s| {
        let w = if k == 0 || k + 1 == samples {
            0.5 * dt
        } else {
            dt
        };
        acc.push(s, w);
    });
    acc.finish(plan, set, arm)
}

/// Summaries of every set of `plan` on all cores (the sweep path).
pub fn summaries(plan: &Plan, arm: &Arm, samples: usize) -> Result<Vec<Summary>> {
    check_samples(samples)?;
    Ok((0..plan.len())
        .into_par_iter()
        .map(|set| summary(plan, set, arm, samples))
        .collect())
}

/// Summaries on the calling thread only (the one-thread baseline of the benchmarks).
pub fn summaries_serial(plan: &Plan, arm: &Arm, samples: usize) -> Result<Vec<Summary>> {
    check_samples(samples)?;
    Ok((0..plan.len())
        .map(|set| summary(plan, set, arm, samples))
        .collect())
}
