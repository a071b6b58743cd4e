//! Where a set's samples fall: the segment of a theta offset, and each segment's first sample.
//! Both backends take a sample's segment from [`segment_starts`], so they agree on it even for a
//! sample within rounding of a knot; the module sits beneath both (it reads the layout and the
//! time laws only).

use crate::layout::{Plan, Segment};
use crate::time::{sample_time, Timing};

/// Index of the segment that holds theta offset `x` (theta - theta_0): a time on a knot takes
/// the segment that starts there, one at or past the last knot the last segment (docs/model.md §3).
pub fn locate(segments: &[Segment], x: f64) -> usize {
    segments
        .partition_point(|s| s.theta_start <= x)
        .clamp(1, segments.len())
        - 1
}

/// For each segment, the first sample index whose theta offset is at or past the segment's
/// knot (the right limit of docs/model.md §3); for a tabulated law, the first sample at or
/// past the start time of the segment's first piece (the same thing, decided in time, as the
/// pieces decide it). Sample `k` belongs to the last segment whose start is `<= k`. The CPU
/// and GPU both take a sample's segment from this table, so they agree on it even for a
/// sample that lands within rounding of a knot, where a and Q jump.
pub fn segment_starts(plan: &Plan, set: usize, samples: usize, out: &mut Vec<u32>) {
    let segments = plan.segments_of(set);
    let timing = plan.timing(set);
    out.clear();
    out.push(0);
    match timing {
        Timing::Formula { code, .. } => {
            let reached = |k: usize, start: f64| timing.sample_offset(k, samples).v >= start;
            for seg in &segments[1..] {
                let start = seg.theta_start;
                out.push(if code == crate::time::CONSTANT_RATE {
                    // Offsets are proportional to k: the estimate is within a sample or two of
                    // the answer, which a short walk then finds exactly as bisection would.
                    let (span, last) = (plan.header(set).span, samples - 1);
                    let guess = (start / span * last as f64).ceil();
                    let mut k = if guess.is_finite() {
                        (guess.max(0.0) as usize).min(samples)
                    } else {
                        0
                    };
                    while k > 0 && reached(k - 1, start) {
                        k -= 1;
                    }
                    while k < samples && !reached(k, start) {
                        k += 1;
                    }
                    k as u32
                } else {
                    first_sample(samples, |k| reached(k, start))
                });
            }
        }
        Timing::Table { pieces, duration } => {
            let mut p = 0;
            for j in 1..segments.len() as u32 {
                while pieces[p].segment < j {
                    p += 1;
                }
                let t0 = pieces[p].t_start;
                out.push(first_sample(samples, |k| {
                    sample_time(k, samples, duration) >= t0
                }));
            }
        }
    }
}

/// The first sample index `k` in `0..samples` for which the monotone `reached(k)` holds
/// (`samples` if none), by bisection.
pub fn first_sample(samples: usize, reached: impl Fn(usize) -> bool) -> u32 {
    let (mut lo, mut hi) = (0usize, samples);
    while lo < hi {
        let mid = (lo + hi) / 2;
        if reached(mid) {
            hi = mid;
        } else {
            lo = mid + 1;
        }
    }
    lo as u32
}
