// gnomon: shared WGSL, read side by side with the Rust reference.
//   structs      <-> src/gpu/layout.rs (asserted sizes and offsets), src/plan.rs
//   jet_*        <-> src/jet.rs          (a jet (f, f', f'', f''') is a vec4<real>)
//   cubic_*      <-> src/hermite.rs      (local coordinate u, Horner)
//   time_jet     <-> src/time.rs         (docs/model.md §6; local_polynomial, theta_offset)
//   evaluate     <-> src/eval/mod.rs     (docs/model.md §4, §6, §7)
// `real` is f32, or f64 in the f64 kernels (real_f32.wgsl, real_f64.wgsl: the float and its
// sin, cos, atan; joined before this file). In f32 (docs/model.md §10) no absolute angles are
// subtracted, sample times come from the integer sample index, and atan is our own.

struct SetHeader {
    first_segment: u32,
    segment_count: u32,
    valid: u32,          // 0: invalid input, nothing is evaluated
    plane: real,          // L (m)
    duration: real,       // T (s)
}

struct Segment {
    theta_knot: real,     // theta_i (rad)
    h_theta: real,
    sin_theta: real,      // sin, cos of theta_i (reduced in f64 on the CPU)
    cos_theta: real,
    r: vec4<real>,        // R coefficients in x = u - anchor, u = (theta - theta_i) / h_theta
    phi_anchor: real,     // phi at the anchor (computed in f64)
    h_phi: real,          // phi_{i+1} - phi_i (signed)
    l_in_theta: u32,     // 1: l is a cubic in u (radial law theta, or degenerate segment)
    first_sample: u32,   // first sample index on this segment (eval::segment_starts)
    l: vec4<real>,        // l(w) coefficients, w = (phi - phi_i) / h_phi, or w = u
    time_lo: vec4<real>,  // theta - theta_i = c0 + c1 d + ... + c5 d^5, d = (k - first_sample)/(S-1)
    time_hi: vec4<real>,  // (c4, c5, anchor, w_anchor)  (time::local_polynomial; GpuSegment::new)
}

struct Params {
    set_count: u32,
    samples: u32,
    groups_x: u32,       // workgroups along x in the 2-D fold of a large dispatch
    window: u32,         // summary: samples per workgroup; dense: samples per set this dispatch
    l1: real,
    gravity: real,
    half_l3: real,        // l3 / 2
    i1z: real,
    ix: real,             // Ix2 + Ix3
    iy: real,
    iz: real,
    m2_half: real,        // m2 l2 / 2
    m2_half_sq: real,     // m2 (l2 / 2)^2
    m3: real,
    mp: real,
    window_start: u32,   // dense: first sample of the window in its set
    inv_velocity: vec4<real>,     // the penalties' inverse limits, 0 where none (xyz)
    inv_acceleration: vec4<real>,
    inv_force: vec4<real>,
    reach_lo: real,       // l3
    reach_hi: real,       // l2 + l3
    phi_max: real,        // PHI_MAX
    _pad: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> sets: array<SetHeader>;
@group(0) @binding(2) var<storage, read> segments: array<Segment>;

// ---- jets (src/jet.rs) ----

fn jet_mul(a: vec4<real>, b: vec4<real>) -> vec4<real> {
    return vec4<real>(
        a.x * b.x,
        a.y * b.x + a.x * b.y,
        a.z * b.x + 2.0 * a.y * b.y + a.x * b.z,
        a.w * b.x + 3.0 * (a.z * b.y + a.y * b.z) + a.x * b.w,
    );
}

// F(u(t)) from F and its first three derivatives at u.x (Faa di Bruno).
fn jet_compose(u: vec4<real>, f0: real, f1: real, f2: real, f3: real) -> vec4<real> {
    return vec4<real>(
        f0,
        f1 * u.y,
        f2 * u.y * u.y + f1 * u.z,
        f3 * u.y * u.y * u.y + 3.0 * f2 * u.y * u.z + f1 * u.w,
    );
}

struct SinCos {
    s: vec4<real>,
    c: vec4<real>,
}

fn jet_sin_cos_with(u: vec4<real>, s: real, c: real) -> SinCos {
    return SinCos(jet_compose(u, s, c, -s, -c), jet_compose(u, c, -s, -c, s));
}

fn jet_atan_with(x: vec4<real>, value: real) -> vec4<real> {
    let w = 1.0 / (1.0 + x.x * x.x);
    return jet_compose(x, value, w, -2.0 * x.x * w * w, (6.0 * x.x * x.x - 2.0) * w * w * w);
}

// ---- cubics in the local coordinate (src/hermite.rs) ----

fn cubic_value(c: vec4<real>, u: real) -> real {
    return c.x + u * (c.y + u * (c.z + u * c.w));
}

fn cubic_rise(c: vec4<real>, u: real) -> real {
    return u * (c.y + u * (c.z + u * c.w));
}

fn cubic_compose(c: vec4<real>, u: vec4<real>) -> vec4<real> {
    let x = u.x;
    return jet_compose(
        u,
        cubic_value(c, x),
        c.y + x * (2.0 * c.z + 3.0 * c.w * x),
        2.0 * c.z + 6.0 * c.w * x,
        6.0 * c.w,
    );
}

// atan2(a, b) for the phi difference; b > 0 except for far-overshooting R (then quadrant fix).
fn atan2_real(a: real, b: real) -> real {
    if (b > 0.0) {
        return atan_real(a / b);
    }
    if (b == 0.0) {
        return sign(a) * 1.5707963267948966;
    }
    let s = select(real(-1.0), real(1.0), a >= 0.0);
    return atan_real(a / b) + s * 3.141592653589793;
}

// ---- time law (src/time.rs, local_polynomial): s = theta - theta_i as a jet in t ----

fn time_jet(seg: Segment, d: real, inv_t: real) -> vec4<real> {
    let c = seg.time_lo;
    let e = seg.time_hi;
    let value = c.x + d * (c.y + d * (c.z + d * (c.w + d * (e.x + d * e.y))));
    let d1 = c.y + d * (2.0 * c.z + d * (3.0 * c.w + d * (4.0 * e.x + d * 5.0 * e.y)));
    let d2 = 2.0 * c.z + d * (6.0 * c.w + d * (12.0 * e.x + d * 20.0 * e.y));
    let d3 = 6.0 * c.w + d * (24.0 * e.x + d * 60.0 * e.y);
    return vec4<real>(value, d1 * inv_t, d2 * inv_t * inv_t, d3 * inv_t * inv_t * inv_t);
}

// Segment of sample k: the last one whose first_sample <= k (binary search).
fn locate(header: SetHeader, k: u32) -> u32 {
    var lo = 0u;
    var hi = header.segment_count - 1u;
    while (lo < hi) {
        let mid = (lo + hi + 1u) / 2u;
        if (segments[header.first_segment + mid].first_sample <= k) {
            lo = mid;
        } else {
            hi = mid - 1u;
        }
    }
    return header.first_segment + lo;
}

// ---- one sample (src/eval/mod.rs, evaluate_offset) ----

struct Sample {
    t: real,
    q: vec3<real>,
    qd: vec3<real>,
    qdd: vec3<real>,
    p: vec3<real>,
    v: vec3<real>,
    a: vec3<real>,
    j: vec3<real>,
    force: vec3<real>,
}

// docs/model.md §7, from sin/cos of phi and l (Arm::forces_sc).
fn forces(s: real, c: real, l: real, qd: vec3<real>, qdd: vec3<real>) -> vec3<real> {
    let d3 = l - params.half_l3;
    let j = params.m2_half_sq + params.m3 * d3 * d3 + params.mp * l * l;
    let jl = 2.0 * params.m3 * d3 + 2.0 * params.mp * l;
    let a = params.i1z + (j + params.ix) * s * s + params.iz * c * c;
    let k = j + params.ix - params.iz;
    let g = params.gravity * (params.m2_half + params.m3 * d3 + params.mp * l);
    let m_axial = params.m3 + params.mp;
    let td = qd.x;
    let pd = qd.y;
    let ld = qd.z;
    let q1 = a * qdd.x + (2.0 * k * s * c * pd + jl * s * s * ld) * td;
    let q2 = (j + params.iy) * qdd.y + jl * ld * pd - k * s * c * td * td - g * s;
    let q3 = m_axial * qdd.z - 0.5 * jl * (s * s * td * td + pd * pd) + params.gravity * m_axial * c;
    return vec3<real>(q1, q2, q3);
}

fn evaluate(header: SetHeader, k: u32) -> Sample {
    let seg = segments[locate(header, k)];
    let last = real(params.samples - 1u);
    let t = (real(k) / last) * header.duration;

    // §6 time law as s = theta - theta_i, from the integer offset of the sample in its segment.
    let s = time_jet(seg, real(k - seg.first_sample) / last, 1.0 / header.duration);
    let u = s * (1.0 / seg.h_theta);

    // §4 polar interpolant and direction: phi - phi_a = atan2((R - R_a) L, L^2 + R R_a) around
    // the anchor a, where |R| is smallest on the segment (GpuSegment::new; the f64 reference
    // anchors at the start, which f64 can afford).
    let anchor = seg.time_hi.z;
    let xr = vec4<real>(u.x - anchor, u.yzw);
    let r = cubic_compose(seg.r, xr);
    let rise = cubic_rise(seg.r, xr.x);
    let plane = header.plane;
    let dphi_a = atan2_real(rise * plane, plane * plane + r.x * seg.r.x);
    let x = r * (1.0 / plane);
    let phi = jet_atan_with(x, seg.phi_anchor + dphi_a);
    let inv = inverse_sqrt_real(1.0 + x.x * x.x);
    let sp = x.x * inv;
    let cp = inv;
    let sc_phi = jet_sin_cos_with(phi, sp, cp);

    // theta from the reduced knot angle (§10).
    let sc_s = sin_cos_real(s.x);
    let ss = sc_s.x;
    let cs = sc_s.y;
    let theta = vec4<real>(seg.theta_knot + s.x, s.yzw);
    let sc_theta = jet_sin_cos_with(
        theta,
        seg.sin_theta * cs + seg.cos_theta * ss,
        seg.cos_theta * cs - seg.sin_theta * ss,
    );

    // §4 radial interpolant.
    var w = u;
    if (seg.l_in_theta == 0u) {
        // (phi - phi_i) / h_phi = w_anchor + (phi - phi_a) / h_phi.
        w = vec4<real>(seg.time_hi.w + dphi_a / seg.h_phi, phi.yzw * (1.0 / seg.h_phi));
    }
    let l = cubic_compose(seg.l, w);

    // §6 Cartesian P = O2 + l e_r as jets.
    let l_sin = jet_mul(l, sc_phi.s);
    let px = jet_mul(l_sin, sc_theta.c);
    let py = jet_mul(l_sin, sc_theta.s);
    let pz = jet_mul(l, sc_phi.c);

    var out: Sample;
    out.t = t;
    out.q = vec3<real>(theta.x, phi.x, l.x);
    out.qd = vec3<real>(theta.y, phi.y, l.y);
    out.qdd = vec3<real>(theta.z, phi.z, l.z);
    out.p = vec3<real>(px.x, py.x, params.l1 + pz.x);
    out.v = vec3<real>(px.y, py.y, pz.y);
    out.a = vec3<real>(px.z, py.z, pz.z);
    out.j = vec3<real>(px.w, py.w, pz.w);
    out.force = forces(sp, cp, l.x, out.qd, out.qdd);
    return out;
}

// Flat workgroup index of a 2-D folded dispatch.
fn group_index(wid: vec3<u32>) -> u32 {
    return wid.y * params.groups_x + wid.x;
}
