//! The GPU twins of the packed layout (`src/plan.rs`) that the shaders declare in
//! `shaders/common.wgsl`, in either precision the kernels run in ([`GpuReal`]: f32, or f64 on
//! adapters with `SHADER_F64`). WGSL's `vec4<f32>` is 16-byte aligned, as glam's `Vec4`;
//! `vec4<f64>` is 32-byte aligned, as [`DVec4A`]. Where f64's alignment opens a gap the
//! structs carry a pad of the precision's own size (empty in f32). The test at the end parses
//! the WGSL the pipelines are built from, in both precisions, with naga and checks every
//! struct's size, alignment and member offsets against these types.

use crate::arm::Arm;
use crate::contract::{MAX_SLOTS, SUM_SLOTS};
use crate::layout::{Plan, Segment, SetHeader};
use crate::sampling;
use crate::time;
use crate::time::Timing;
use bytemuck::{Pod, Zeroable};
use glam::Vec4;

/// WGSL's `vec4<f64>`: four f64 on a 32-byte boundary.
#[repr(C, align(32))]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub(crate) struct DVec4A(pub [f64; 4]);

/// A float the kernels compute in, with the vector and the pads its WGSL layout needs.
pub(crate) trait GpuReal: Pod + Default + std::fmt::Debug + Send + Sync + 'static {
    /// The WGSL `vec4` of this float.
    type Vec4: Pod + Default + std::fmt::Debug + Send + Sync;
    /// Fills `SetHeader` up to its first float (f64: 4 bytes).
    type SetPad: Pod + Default + std::fmt::Debug + Send + Sync;
    /// Fills `Segment` from its two u32 to its next vec4 (f64: 8 bytes).
    type SegmentPad: Pod + Default + std::fmt::Debug + Send + Sync;
    /// Fills `Params` from `window_start` to its first vec4 (f64: 20 bytes).
    type ParamsPad: Pod + Default + std::fmt::Debug + Send + Sync;
    /// Fills `Params` to its alignment at the end (f64: 4 bytes).
    type ParamsTail: Pod + Default + std::fmt::Debug + Send + Sync;
    /// Bytes of one value.
    const BYTES: usize = size_of::<Self>();
    /// The nearest value of this float.
    fn of(x: f64) -> Self;
    /// As f64 (exact).
    fn to_f64(self) -> f64;
    /// A vec4 of the nearest values.
    fn vec4(a: [f64; 4]) -> Self::Vec4;
    /// A vec4's components.
    fn components(v: Self::Vec4) -> [f64; 4];
}

impl GpuReal for f32 {
    type Vec4 = Vec4;
    type SetPad = [u32; 0];
    type SegmentPad = [u32; 0];
    type ParamsPad = [u32; 0];
    type ParamsTail = [u32; 0];
    fn of(x: f64) -> Self {
        x as f32
    }
    fn to_f64(self) -> f64 {
        self as f64
    }
    fn vec4(a: [f64; 4]) -> Vec4 {
        Vec4::from_array(a.map(|x| x as f32))
    }
    fn components(v: Vec4) -> [f64; 4] {
        v.to_array().map(|x| x as f64)
    }
}

impl GpuReal for f64 {
    type Vec4 = DVec4A;
    type SetPad = [u32; 1];
    type SegmentPad = [u32; 2];
    type ParamsPad = [u32; 5];
    type ParamsTail = [u32; 1];
    fn of(x: f64) -> Self {
        x
    }
    fn to_f64(self) -> f64 {
        self
    }
    fn vec4(a: [f64; 4]) -> DVec4A {
        DVec4A(a)
    }
    fn components(v: DVec4A) -> [f64; 4] {
        v.0
    }
}

/// WGSL `SetHeader` (f32: 20 bytes, array stride 20; f64: 32).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct GpuSet<R: GpuReal> {
    pub first_segment: u32,
    pub segment_count: u32,
    pub valid: u32,
    pub pad: R::SetPad,
    /// Projection plane distance L (m).
    pub plane: R,
    /// T (s).
    pub duration: R,
}

/// WGSL `Segment` (f32: 96 bytes, the vec4 fields at 16, 48, 64, 80 as WGSL's alignment puts
/// them; f64: 192).
///
/// Besides the Hermite coefficients it carries, for the sample count of the call, the time law
/// as a local polynomial: `theta - theta_i = c0 + c1 d + ... + c5 d^5` with
/// `d = (k - first_sample) / (S - 1)`, so f32 never forms `theta(t) - theta_i` by cancellation.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct GpuSegment<R: GpuReal> {
    /// theta_i (rad), for the q output only.
    pub theta_knot: R,
    pub h_theta: R,
    pub sin_theta: R,
    pub cos_theta: R,
    /// R coefficients in `u - anchor` (the anchor: where |R| is smallest on the segment).
    pub r: R::Vec4,
    /// phi at the anchor.
    pub phi_anchor: R,
    pub h_phi: R,
    pub l_in_theta: u32,
    pub first_sample: u32,
    pub pad: R::SegmentPad,
    pub l: R::Vec4,
    /// c0, c1, c2, c3 of the local time polynomial.
    pub time_lo: R::Vec4,
    /// c4, c5, the anchor (u where R and phi are taken from), and the radial coordinate
    /// `(phi_anchor - phi_i) / h_phi` there.
    pub time_hi: R::Vec4,
}

/// WGSL `Params` (uniform; f32: 128 bytes, f64: 256): the dispatch and the arm's constant
/// terms (docs/model.md §7).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct GpuParams<R: GpuReal> {
    pub set_count: u32,
    pub samples: u32,
    pub groups_x: u32,
    /// Summary: samples per workgroup (a multiple of the workgroup size). Dense: samples per
    /// set in this dispatch (a window of the set's samples).
    pub window: u32,
    pub l1: R,
    pub gravity: R,
    pub half_l3: R,
    pub i1z: R,
    pub ix: R,
    pub iy: R,
    pub iz: R,
    pub m2_half: R,
    pub m2_half_sq: R,
    pub m3: R,
    pub mp: R,
    /// Dense: index of the window's first sample in its set (0 for the summary).
    pub window_start: u32,
    pub pad: R::ParamsPad,
    /// The penalties' inverse limits (0 where none is given; docs/model.md §13): velocity,
    /// acceleration and force, xyz (w unused).
    pub inv_velocity: R::Vec4,
    pub inv_acceleration: R::Vec4,
    pub inv_force: R::Vec4,
    /// The arm's reach `(l3, l2 + l3)`.
    pub reach_lo: R,
    pub reach_hi: R,
    /// `PHI_MAX` (docs/model.md §10).
    pub phi_max: R,
    pub _pad: u32,
    pub tail: R::ParamsTail,
}

/// WGSL `Partial` of `summary.wgsl`: the raw accumulator of one block of a set's samples (one
/// workgroup), one float per slot of the contract; the host combines a set's blocks in f64.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub(crate) struct GpuPartial<R: GpuReal> {
    /// The [`crate::contract::Sum`] slots.
    pub sums: [R; SUM_SLOTS],
    /// The [`crate::contract::Max`] slots.
    pub maxs: [R; MAX_SLOTS],
}

/// `Pod` for a twin in both precisions, once its size is the sum of its fields' (no padding
/// the compiler would add, which `Pod` forbids; the pads above make every gap explicit).
macro_rules! pod_twins {
    ($($ty:ident: $f32_bytes:expr, $f64_bytes:expr;)+) => {$(
        // SAFETY: repr(C), every field Pod, and no implicit padding (the sizes are asserted
        // against the fields' sum here, and against naga's layout of the WGSL in the tests).
        unsafe impl Zeroable for $ty<f32> {}
        unsafe impl Pod for $ty<f32> {}
        unsafe impl Zeroable for $ty<f64> {}
        unsafe impl Pod for $ty<f64> {}
        const _: () = assert!(std::mem::size_of::<$ty<f32>>() == $f32_bytes);
        const _: () = assert!(std::mem::size_of::<$ty<f64>>() == $f64_bytes);
    )+};
}

pod_twins! {
    GpuSet: 12 + 2 * 4, 12 + 4 + 2 * 8;
    GpuSegment: 6 * 4 + 8 + 4 * 16, 6 * 8 + 8 + 8 + 4 * 32;
    GpuParams: 16 + 11 * 4 + 4 + 3 * 16 + 3 * 4 + 4, 16 + 11 * 8 + 4 + 20 + 3 * 32 + 3 * 8 + 4 + 4;
    GpuPartial: (SUM_SLOTS + MAX_SLOTS) * 4, (SUM_SLOTS + MAX_SLOTS) * 8;
}

impl<R: GpuReal> GpuSet<R> {
    /// The set's `count` segments start at `first_segment` of the chunk's own table.
    pub(crate) fn new(h: &SetHeader, valid: bool, first_segment: u32, count: u32) -> Self {
        GpuSet {
            first_segment,
            segment_count: count,
            valid: (valid && count > 0) as u32,
            pad: R::SetPad::default(),
            plane: R::of(h.plane),
            duration: R::of(h.duration),
        }
    }
}

impl<R: GpuReal> GpuSegment<R> {
    /// The GPU segments of set `set` for a call of `samples` samples: one per path segment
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
                        Self::path(h, g).with_time(first, [c0, c1, c2, c3, c4, c5])
                    })
                    .collect()
            }
            Timing::Table { pieces, duration } => {
                let paths: Vec<Self> = segs.iter().map(|g| Self::path(h, g)).collect();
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
        let [_, _, anchor, w_anchor] = R::components(self.time_hi);
        GpuSegment {
            first_sample: first,
            time_lo: R::vec4([c[0], c[1], c[2], c[3]]),
            time_hi: R::vec4([c[4], c[5], anchor, w_anchor]),
            ..self
        }
    }

    /// The path part of segment `seg` of a set with header `h` (the time law zero).
    fn path(h: &SetHeader, seg: &Segment) -> Self {
        let f = R::vec4;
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
            theta_knot: R::of(h.theta0 + seg.theta_start),
            h_theta: R::of(seg.h_theta),
            sin_theta: R::of(seg.sin_theta),
            cos_theta: R::of(seg.cos_theta),
            r: f(r),
            phi_anchor: R::of(phi_anchor),
            h_phi: R::of(seg.h_phi),
            l_in_theta: seg.l_in_theta,
            first_sample: 0,
            pad: R::SegmentPad::default(),
            l: f(seg.l),
            time_lo: R::Vec4::default(),
            time_hi: f([0.0, 0.0, anchor, w_anchor]),
        }
    }
}

/// Each limit's inverse (0 where none is given), as the penalties take them.
fn inverse<R: GpuReal>(limits: [Option<f64>; 3]) -> R::Vec4 {
    // Rounded to the kernel's float first, as an f32 inverse always was.
    let [x, y, z] = limits.map(|l| l.map_or(0.0, |l| R::of(1.0 / l).to_f64()));
    R::vec4([x, y, z, 0.0])
}

impl<R: GpuReal> GpuParams<R> {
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
            l1: R::of(arm.l1),
            gravity: R::of(arm.gravity),
            half_l3: R::of(arm.l3 / 2.0),
            i1z: R::of(arm.column.izz),
            ix: R::of(g.ixx + s.ixx),
            iy: R::of(g.iyy + s.iyy),
            iz: R::of(g.izz + s.izz),
            m2_half: R::of(g.mass * half2),
            m2_half_sq: R::of(g.mass * half2 * half2),
            m3: R::of(s.mass),
            mp: R::of(arm.payload),
            window_start,
            pad: R::ParamsPad::default(),
            inv_velocity: inverse::<R>(arm.limits.velocity),
            inv_acceleration: inverse::<R>(arm.limits.acceleration),
            inv_force: inverse::<R>(arm.limits.force),
            reach_lo: R::of(arm.reach().0),
            reach_hi: R::of(arm.reach().1),
            phi_max: R::of(crate::via::PHI_MAX),
            _pad: 0,
            tail: R::ParamsTail::default(),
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

    fn twins<R: GpuReal>() -> Vec<RustLayout> {
        vec![
            rust_layout!(
                "SetHeader",
                GpuSet<R> {
                    first_segment,
                    segment_count,
                    valid,
                    plane,
                    duration
                }
            ),
            rust_layout!(
                "Segment",
                GpuSegment<R> {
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
                GpuParams<R> {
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
            rust_layout!("Partial", GpuPartial<R> { sums, maxs }),
        ]
    }

    #[test]
    fn every_wgsl_struct_matches_its_rust_twin() {
        check_twins(crate::gpu::Precision::F32, twins::<f32>());
        check_twins(crate::gpu::Precision::F64, twins::<f64>());
    }

    fn check_twins(precision: crate::gpu::Precision, twins: Vec<RustLayout>) {
        let mut seen = 0;
        for (kernel, source) in crate::gpu::kernels(precision) {
            let module = naga::front::wgsl::parse_str(&source)
                .unwrap_or_else(|e| panic!("{kernel}.wgsl: {}", e.emit_to_string(&source)));
            naga::valid::Validator::new(
                naga::valid::ValidationFlags::all(),
                naga::valid::Capabilities::FLOAT64,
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
                let Some(twin) = twins.iter().find(|t| t.wgsl == name) else {
                    continue;
                };
                seen += 1;
                let layout = layouter[handle];
                // Array stride (what a storage array of the struct steps by) and alignment.
                assert_eq!(
                    layout.to_stride() as usize,
                    twin.size,
                    "{kernel} {precision:?}: {name} size"
                );
                let align = layout.alignment.round_up(1) as usize;
                assert_eq!(
                    twin.align, align,
                    "{kernel} {precision:?}: {name} alignment"
                );
                let wgsl: Vec<(String, usize)> = members
                    .iter()
                    .map(|m| (m.name.clone().unwrap_or_default(), m.offset as usize))
                    .collect();
                let rust: Vec<(String, usize)> = twin
                    .members
                    .iter()
                    .map(|(n, o)| (n.to_string(), *o))
                    .collect();
                assert_eq!(
                    wgsl, rust,
                    "{kernel} {precision:?}: {name} members and offsets"
                );
            }
        }
        // SetHeader, Segment, Params in both kernels; Partial in the summary kernel.
        assert_eq!(seen, 7, "every twin was found in the WGSL");
    }
}
