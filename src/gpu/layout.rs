//! The f32 twins of the packed layout (`src/plan.rs`) that the shaders declare in
//! `shaders/common.wgsl`. WGSL `vec4<f32>` is 16-byte aligned, and so is glam's `Vec4`, which
//! the vec4 fields use (a plain `[f32; 4]` would not be). The test at the end parses the WGSL
//! the pipelines are built from with naga and checks every struct's size, alignment and
//! member offsets against these types.

use crate::arm::Arm;
use crate::contract::{MAX_SLOTS, SUM_SLOTS};
use crate::layout::{Plan, Segment, SetHeader};
use crate::sampling;
use crate::time;
use crate::time::Timing;
use bytemuck::{Pod, Zeroable};
use glam::Vec4;

/// WGSL `SetHeader` (20 bytes, array stride 20: all fields are 4-byte scalars).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub(crate) struct GpuSet {
    pub first_segment: u32,
    pub segment_count: u32,
    pub valid: u32,
    /// Projection plane distance L (m).
    pub plane: f32,
    /// T (s).
    pub duration: f32,
}

/// WGSL `Segment` (96 bytes; the vec4 fields at 16, 48, 64, 80 as WGSL's alignment puts them).
///
/// Besides the Hermite coefficients it carries, for the sample count of the call, the time law
/// as a local polynomial: `theta - theta_i = c0 + c1 d + ... + c5 d^5` with
/// `d = (k - first_sample) / (S - 1)`, so f32 never forms `theta(t) - theta_i` by cancellation.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub(crate) struct GpuSegment {
    /// theta_i (rad), for the q output only.
    pub theta_knot: f32,
    pub h_theta: f32,
    pub sin_theta: f32,
    pub cos_theta: f32,
    /// R coefficients in `u - anchor` (the anchor: where |R| is smallest on the segment).
    pub r: Vec4,
    /// phi at the anchor.
    pub phi_anchor: f32,
    pub h_phi: f32,
    pub l_in_theta: u32,
    pub first_sample: u32,
    pub l: Vec4,
    /// c0, c1, c2, c3 of the local time polynomial.
    pub time_lo: Vec4,
    /// c4, c5, the anchor (u where R and phi are taken from), and the radial coordinate
    /// `(phi_anchor - phi_i) / h_phi` there.
    pub time_hi: Vec4,
}

/// WGSL `Params` (uniform, 64 bytes): the dispatch and the arm's constant terms (docs/model.md §7).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub(crate) struct GpuParams {
    pub set_count: u32,
    pub samples: u32,
    pub groups_x: u32,
    /// Summary: samples per workgroup (a multiple of the workgroup size). Dense: samples per
    /// set in this dispatch (a window of the set's samples).
    pub window: u32,
    pub l1: f32,
    pub gravity: f32,
    pub half_l3: f32,
    pub i1z: f32,
    pub ix: f32,
    pub iy: f32,
    pub iz: f32,
    pub m2_half: f32,
    pub m2_half_sq: f32,
    pub m3: f32,
    pub mp: f32,
    /// Dense: index of the window's first sample in its set (0 for the summary).
    pub window_start: u32,
    /// The penalties' inverse limits (0 where none is given; docs/model.md §13): velocity,
    /// acceleration and force, xyz (w unused).
    pub inv_velocity: Vec4,
    pub inv_acceleration: Vec4,
    pub inv_force: Vec4,
    /// The arm's reach `(l3, l2 + l3)`.
    pub reach_lo: f32,
    pub reach_hi: f32,
    /// `PHI_MAX` (docs/model.md §10).
    pub phi_max: f32,
    pub _pad: u32,
}

/// WGSL `Partial` of `summary.wgsl`: the raw accumulator of one block of a set's samples (one
/// workgroup), one f32 per slot of the contract; the host combines a set's blocks in f64.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct GpuPartial {
    /// The [`crate::contract::Sum`] slots.
    pub sums: [f32; SUM_SLOTS],
    /// The [`crate::contract::Max`] slots.
    pub maxs: [f32; MAX_SLOTS],
}

impl GpuSet {
    /// The set's `count` f32 segments start at `first_segment` of the chunk's own table.
    pub(crate) fn new(h: &SetHeader, valid: bool, first_segment: u32, count: u32) -> Self {
        GpuSet {
            first_segment,
            segment_count: count,
            valid: (valid && count > 0) as u32,
            plane: h.plane as f32,
            duration: h.duration as f32,
        }
    }
}

impl GpuSegment {
    /// The f32 segments of set `set` for a call of `samples` samples: one per path segment
    /// for a formula law, one per piece for a tabulated law (each piece carrying its segment's
    /// path), every one with the time law as a polynomial local to its first sample.
    pub(crate) fn of_set(
        plan: &Plan,
        set: usize,
        samples: usize,
        starts: &mut Vec<u32>,
    ) -> Vec<Self> {
        let h = &plan.headers[set];
        let segs = plan.segments_of(set);
        match plan.timing(set) {
            timing @ Timing::Formula {
                code,
                span,
                duration,
            } => {
                sampling::segment_starts(plan, set, samples, starts);
                segs.iter()
                    .zip(starts.iter())
                    .map(|(g, &first)| {
                        // time::local_polynomial around the segment's first sample, in f64.
                        let k = first as usize;
                        let c0 = timing.sample_offset(k, samples).v - g.theta_start;
                        let u0 = time::sample_time(k, samples, duration) / duration;
                        let [c1, c2, c3, c4, c5] = time::local_polynomial(code, span, u0);
                        GpuSegment::path(h, g).with_time(first, [c0, c1, c2, c3, c4, c5])
                    })
                    .collect()
            }
            Timing::Table { pieces, duration } => {
                let paths: Vec<GpuSegment> = segs.iter().map(|g| GpuSegment::path(h, g)).collect();
                pieces
                    .iter()
                    .enumerate()
                    .map(|(p, piece)| {
                        let first = if p == 0 {
                            0
                        } else {
                            sampling::first_sample(samples, |k| {
                                time::sample_time(k, samples, duration) >= piece.t_start
                            })
                        };
                        // The piece's cubic in d = (k - first) / (S - 1) around its first
                        // sample (t = t_first + T d): the Taylor coefficients there, in f64.
                        let t0 = time::sample_time(first as usize, samples, duration);
                        let jet = piece.offset(t0);
                        let big_t = duration;
                        let coeffs = [
                            jet.v - segs[piece.segment as usize].theta_start,
                            big_t * jet.d1,
                            big_t * big_t * jet.d2 / 2.0,
                            big_t * big_t * big_t * jet.d3 / 6.0,
                            0.0,
                            0.0,
                        ];
                        paths[piece.segment as usize].with_time(first, coeffs)
                    })
                    .collect()
            }
        }
    }

    /// The time law's local polynomial `[c0 .. c5]` from sample `first` on.
    fn with_time(self, first: u32, c: [f64; 6]) -> Self {
        let f = |a: [f64; 4]| Vec4::from_array(a.map(|x| x as f32));
        GpuSegment {
            first_sample: first,
            time_lo: f([c[0], c[1], c[2], c[3]]),
            time_hi: f([c[4], c[5], self.time_hi.z as f64, self.time_hi.w as f64]),
            ..self
        }
    }

    /// The path part of segment `seg` of a set with header `h` (the time law zero).
    fn path(h: &SetHeader, seg: &Segment) -> Self {
        let f = |a: [f64; 4]| Vec4::from_array(a.map(|x| x as f32));
        // f32 anchoring of the direction (docs/model.md §10): R and phi are taken relative to
        // the point of the segment where |R| is smallest (one of 17 points of u), where phi is
        // most sensitive to an error in R (dphi/dR = L / (L^2 + R^2)). There R comes out with
        // an error of eps |R - R_anchor|, not eps max|R|: forming R near 0 from coefficients
        // of size 57 L (phi = 89 deg) cost 8e-6 rad, and so did R passing through 0 inside a
        // segment.
        let cubic = |u: f64| seg.r[0] + u * (seg.r[1] + u * (seg.r[2] + u * seg.r[3]));
        let anchor = (0..=16)
            .map(|i| i as f64 / 16.0)
            .min_by(|&a, &b| cubic(a).abs().total_cmp(&cubic(b).abs()))
            .unwrap_or(0.0);
        // Taylor shift to x = u - anchor: R = R(a) + R'(a) x + R''(a)/2 x^2 + c3 x^3.
        let [_, c1r, c2r, c3r] = seg.r;
        let a = anchor;
        let r_anchor = cubic(a);
        let r = [
            r_anchor,
            c1r + a * (2.0 * c2r + 3.0 * c3r * a),
            c2r + 3.0 * c3r * a,
            c3r,
        ];
        let plane = h.plane;
        let dphi = ((r_anchor - seg.r[0]) * plane).atan2(plane * plane + r_anchor * seg.r[0]);
        let phi_anchor = seg.phi_start + dphi;
        // The radial interpolant's coordinate at the anchor, (phi_a - phi_i) / h_phi (unused
        // where l is a cubic in u).
        let w_anchor = if seg.l_in_theta != 0 {
            a
        } else {
            dphi / seg.h_phi
        };
        GpuSegment {
            theta_knot: (h.theta0 + seg.theta_start) as f32,
            h_theta: seg.h_theta as f32,
            sin_theta: seg.sin_theta as f32,
            cos_theta: seg.cos_theta as f32,
            r: f(r),
            phi_anchor: phi_anchor as f32,
            h_phi: seg.h_phi as f32,
            l_in_theta: seg.l_in_theta,
            first_sample: 0,
            l: f(seg.l),
            time_lo: Vec4::ZERO,
            time_hi: f([0.0, 0.0, anchor, w_anchor]),
        }
    }
}

/// Each limit's inverse (0 where none is given), as the penalties take them.
fn inverse(limits: [Option<f64>; 3]) -> Vec4 {
    let [x, y, z] = limits.map(|l| l.map_or(0.0, |l| (1.0 / l) as f32));
    Vec4::new(x, y, z, 0.0)
}

impl GpuParams {
    pub(crate) fn new(
        arm: &Arm,
        set_count: u32,
        samples: u32,
        groups_x: u32,
        (window_start, window): (u32, u32),
    ) -> Self {
        let (g, s) = (arm.guide, arm.slider);
        let half2 = arm.l2 / 2.0;
        GpuParams {
            set_count,
            samples,
            groups_x,
            window,
            l1: arm.l1 as f32,
            gravity: arm.gravity as f32,
            half_l3: (arm.l3 / 2.0) as f32,
            i1z: arm.column.izz as f32,
            ix: (g.ixx + s.ixx) as f32,
            iy: (g.iyy + s.iyy) as f32,
            iz: (g.izz + s.izz) as f32,
            m2_half: (g.mass * half2) as f32,
            m2_half_sq: (g.mass * half2 * half2) as f32,
            m3: s.mass as f32,
            mp: arm.payload as f32,
            window_start,
            inv_velocity: inverse(arm.limits.velocity),
            inv_acceleration: inverse(arm.limits.acceleration),
            inv_force: inverse(arm.limits.force),
            reach_lo: arm.reach().0 as f32,
            reach_hi: arm.reach().1 as f32,
            phi_max: crate::via::PHI_MAX as f32,
            _pad: 0,
        }
    }
}

#[cfg(test)]
mod tests {
    //! The WGSL structs against their Rust twins, as naga lays them out from the very source
    //! the pipelines are built from. Needs no adapter.
    use super::*;
    use std::mem::{align_of, offset_of, size_of};

    /// A Rust type's size, alignment and member offsets, from the compiler.
    struct RustLayout {
        wgsl: &'static str,
        size: usize,
        align: usize,
        members: Vec<(&'static str, usize)>,
    }

    macro_rules! rust_layout {
        ($wgsl:literal, $ty:ty { $($field:ident),+ $(,)? }) => {
            RustLayout {
                wgsl: $wgsl,
                size: size_of::<$ty>(),
                align: align_of::<$ty>(),
                members: vec![$((stringify!($field), offset_of!($ty, $field))),+],
            }
        };
    }

    fn twins() -> Vec<RustLayout> {
        vec![
            rust_layout!(
                "SetHeader",
                GpuSet {
                    first_segment,
                    segment_count,
                    valid,
                    plane,
                    duration
                }
            ),
            rust_layout!(
                "Segment",
                GpuSegment {
                    theta_knot,
                    h_theta,
                    sin_theta,
                    cos_theta,
                    r,
                    phi_anchor,
                    h_phi,
                    l_in_theta,
                    first_sample,
                    l,
                    time_lo,
                    time_hi
                }
            ),
            rust_layout!(
                "Params",
                GpuParams {
                    set_count,
                    samples,
                    groups_x,
                    window,
                    l1,
                    gravity,
                    half_l3,
                    i1z,
                    ix,
                    iy,
                    iz,
                    m2_half,
                    m2_half_sq,
                    m3,
                    mp,
                    window_start,
                    inv_velocity,
                    inv_acceleration,
                    inv_force,
                    reach_lo,
                    reach_hi,
                    phi_max,
                    _pad
                }
            ),
            rust_layout!("Partial", GpuPartial { sums, maxs }),
        ]
    }

    #[test]
    fn every_wgsl_struct_matches_its_rust_twin() {
        let mut seen = 0;
        for (kernel, source) in crate::gpu::kernels() {
            let module = naga::front::wgsl::parse_str(&source)
                .unwrap_or_else(|e| panic!("{kernel}.wgsl: {}", e.emit_to_string(&source)));
            naga::valid::Validator::new(
                naga::valid::ValidationFlags::all(),
                naga::valid::Capabilities::default(),
            )
            .validate(&module)
            .unwrap_or_else(|e| panic!("{kernel}.wgsl does not validate: {e:?}"));
            let mut layouter = naga::proc::Layouter::default();
            layouter.update(module.to_ctx()).expect("layout");
            for (handle, ty) in module.types.iter() {
                let naga::TypeInner::Struct { members, .. } = &ty.inner else {
                    continue;
                };
                let name = ty.name.as_deref().unwrap_or("?");
                let Some(twin) = twins().into_iter().find(|t| t.wgsl == name) else {
                    continue;
                };
                seen += 1;
                let layout = layouter[handle];
                // Array stride (what a storage array of the struct steps by) and alignment.
                assert_eq!(
                    layout.to_stride() as usize,
                    twin.size,
                    "{kernel}: {name} size"
                );
                let align = layout.alignment.round_up(1) as usize;
                assert_eq!(twin.align, align, "{kernel}: {name} alignment");
                let wgsl: Vec<(String, usize)> = members
                    .iter()
                    .map(|m| (m.name.clone().unwrap_or_default(), m.offset as usize))
                    .collect();
                let rust: Vec<(String, usize)> = twin
                    .members
                    .iter()
                    .map(|(n, o)| (n.to_string(), *o))
                    .collect();
                assert_eq!(wgsl, rust, "{kernel}: {name} members and offsets");
            }
        }
        // SetHeader, Segment, Params in both kernels; Partial in the summary kernel.
        assert_eq!(seen, 7, "every twin was found in the WGSL");
    }
}
