// gnomon: shared WGSL, read side by side with the Rust reference.
//   structs      <-> src/gpu/layout.rs (asserted sizes and offsets), src/plan.rs
//   jet_*        <-> src/jet.rs          (a jet (f, f', f'', f''') is a vec4<f32>)
//   cubic_*      <-> src/hermite.rs      (local coordinate u, Horner)
//   time_jet     <-> src/time.rs         (docs/model.md §6; local_polynomial, theta_offset)
//   evaluate     <-> src/eval/mod.rs     (docs/model.md §4, §6, §7)
// Everything is f32 (docs/model.md §10): no absolute angles are subtracted, sample times come from the
// integer sample index, and atan is our own (the built-in is only ~3.5e-6 on lavapipe).

struct SetHeader {
    first_segment: u32,
    segment_count: u32,
    valid: u32,          // 0: invalid input, nothing is evaluated
    plane: f32,          // L (m)
    duration: f32,       // T (s)
}

struct Segment {
    theta_knot: f32,     // theta_i (rad)
    h_theta: f32,
    sin_theta: f32,      // sin, cos of theta_i (reduced in f64 on the CPU)
    cos_theta: f32,
    r: vec4<f32>,        // R coefficients in x = u - anchor, u = (theta - theta_i) / h_theta
    phi_anchor: f32,     // phi at the anchor (computed in f64)
    h_phi: f32,          // phi_{i+1} - phi_i (signed)
    l_in_theta: u32,     // 1: l is a cubic in u (radial law theta, or degenerate segment)
    first_sample: u32,   // first sample index on this segment (eval::segment_starts)
    l: vec4<f32>,        // l(w) coefficients, w = (phi - phi_i) / h_phi, or w = u
    time_lo: vec4<f32>,  // theta - theta_i = c0 + c1 d + ... + c5 d^5, d = (k - first_sample)/(S-1)
    time_hi: vec4<f32>,  // (c4, c5, anchor, w_anchor)  (time::local_polynomial; GpuSegment::new)
}

struct Params {
    set_count: u32,
    samples: u32,
    groups_x: u32,       // workgroups along x in the 2-D fold of a large dispatch
    window: u32,         // summary: samples per workgroup; dense: samples per set this dispatch
    l1: f32,
    gravity: f32,
    half_l3: f32,        // l3 / 2
    i1z: f32,
    ix: f32,             // Ix2 + Ix3
    iy: f32,
    iz: f32,
    m2_half: f32,        // m2 l2 / 2
    m2_half_sq: f32,     // m2 (l2 / 2)^2
    m3: f32,
    mp: f32,
    window_start: u32,   // dense: first sample of the window in its set
    inv_velocity: vec4<f32>,     // the penalties' inverse limits, 0 where none (xyz)
    inv_acceleration: vec4<f32>,
    inv_force: vec4<f32>,
    reach_lo: f32,       // l3
    reach_hi: f32,       // l2 + l3
    phi_max: f32,        // PHI_MAX
    _pad: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> sets: array<SetHeader>;
@group(0) @binding(2) var<storage, read> segments: array<Segment>;

// ---- jets (src/jet.rs) ----

fn jet_mul(a: vec4<f32>, b: vec4<f32>) -> vec4<f32> {
    return vec4<f32>(
        a.x * b.x,
        a.y * b.x + a.x * b.y,
        a.z * b.x + 2.0 * a.y * b.y + a.x * b.z,
        a.w * b.x + 3.0 * (a.z * b.y + a.y * b.z) + a.x * b.w,
    );
}

// F(u(t)) from F and its first three derivatives at u.x (Faa di Bruno).
fn jet_compose(u: vec4<f32>, f0: f32, f1: f32, f2: f32, f3: f32) -> vec4<f32> {
    return vec4<f32>(
        f0,
        f1 * u.y,
        f2 * u.y * u.y + f1 * u.z,
        f3 * u.y * u.y * u.y + 3.0 * f2 * u.y * u.z + f1 * u.w,
    );
}

struct SinCos {
    s: vec4<f32>,
    c: vec4<f32>,
}

fn jet_sin_cos_with(u: vec4<f32>, s: f32, c: f32) -> SinCos {
    return SinCos(jet_compose(u, s, c, -s, -c), jet_compose(u, c, -s, -c, s));
}

fn jet_atan_with(x: vec4<f32>, value: f32) -> vec4<f32> {
    let w = 1.0 / (1.0 + x.x * x.x);
    return jet_compose(x, value, w, -2.0 * x.x * w * w, (6.0 * x.x * x.x - 2.0) * w * w * w);
}

// ---- cubics in the local coordinate (src/hermite.rs) ----

fn cubic_value(c: vec4<f32>, u: f32) -> f32 {
    return c.x + u * (c.y + u * (c.z + u * c.w));
}

fn cubic_rise(c: vec4<f32>, u: f32) -> f32 {
    return u * (c.y + u * (c.z + u * c.w));
}

fn cubic_compose(c: vec4<f32>, u: vec4<f32>) -> vec4<f32> {
    let x = u.x;
    return jet_compose(
        u,
        cubic_value(c, x),
        c.y + x * (2.0 * c.z + 3.0 * c.w * x),
        2.0 * c.z + 6.0 * c.w * x,
        6.0 * c.w,
    );
}

// ---- atan to ~1 ulp (Cephes atanf: range reduction by tan(pi/8), tan(3pi/8)) ----

fn atan_f32(x: f32) -> f32 {
    let a = abs(x);
    var y = 0.0;
    var z = a;
    if (a > 2.414213562373095) {
        y = 1.5707963267948966;
        z = -1.0 / a;
    } else if (a > 0.4142135623730950) {
        y = 0.7853981633974483;
        z = (a - 1.0) / (a + 1.0);
    }
    let zz = z * z;
    let p = (((8.05374449538e-2 * zz - 1.38776856032e-1) * zz + 1.99777106478e-1) * zz
        - 3.33329491539e-1) * zz * z + z;
    return sign(x) * (y + p);
}

// atan2(a, b) for the phi difference; b > 0 except for far-overshooting R (then quadrant fix).
fn atan2_f32(a: f32, b: f32) -> f32 {
    if (b > 0.0) {
        return atan_f32(a / b);
    }
    if (b == 0.0) {
        return sign(a) * 1.5707963267948966;
    }
    let s = select(-1.0, 1.0, a >= 0.0);
    return atan_f32(a / b) + s * 3.141592653589793;
}

// ---- time law (src/time.rs, local_polynomial): s = theta - theta_i as a jet in t ----

fn time_jet(seg: Segment, d: f32, inv_t: f32) -> vec4<f32> {
    let c = seg.time_lo;
    let e = seg.time_hi;
    let value = c.x + d * (c.y + d * (c.z + d * (c.w + d * (e.x + d * e.y))));
    let d1 = c.y + d * (2.0 * c.z + d * (3.0 * c.w + d * (4.0 * e.x + d * 5.0 * e.y)));
    let d2 = 2.0 * c.z + d * (6.0 * c.w + d * (12.0 * e.x + d * 20.0 * e.y));
    let d3 = 6.0 * c.w + d * (24.0 * e.x + d * 60.0 * e.y);
    return vec4<f32>(value, d1 * inv_t, d2 * inv_t * inv_t, d3 * inv_t * inv_t * inv_t);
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
    t: f32,
    q: vec3<f32>,
    qd: vec3<f32>,
    qdd: vec3<f32>,
    p: vec3<f32>,
    v: vec3<f32>,
    a: vec3<f32>,
    j: vec3<f32>,
    force: vec3<f32>,
}

// docs/model.md §7, from sin/cos of phi and l (Arm::forces_sc).
fn forces(s: f32, c: f32, l: f32, qd: vec3<f32>, qdd: vec3<f32>) -> vec3<f32> {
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
    return vec3<f32>(q1, q2, q3);
}

fn evaluate(header: SetHeader, k: u32) -> Sample {
    let seg = segments[locate(header, k)];
    let last = f32(params.samples - 1u);
    let t = (f32(k) / last) * header.duration;

    // §6 time law as s = theta - theta_i, from the integer offset of the sample in its segment.
    let s = time_jet(seg, f32(k - seg.first_sample) / last, 1.0 / header.duration);
    let u = s * (1.0 / seg.h_theta);

    // §4 polar interpolant and direction: phi - phi_a = atan2((R - R_a) L, L^2 + R R_a) around
    // the anchor a, where |R| is smallest on the segment (GpuSegment::new; the f64 reference
    // anchors at the start, which f64 can afford).
    let anchor = seg.time_hi.z;
    let xr = vec4<f32>(u.x - anchor, u.yzw);
    let r = cubic_compose(seg.r, xr);
    let rise = cubic_rise(seg.r, xr.x);
    let plane = header.plane;
    let dphi_a = atan2_f32(rise * plane, plane * plane + r.x * seg.r.x);
    let x = r * (1.0 / plane);
    let phi = jet_atan_with(x, seg.phi_anchor + dphi_a);
    let inv = inverseSqrt(1.0 + x.x * x.x);
    let sp = x.x * inv;
    let cp = inv;
    let sc_phi = jet_sin_cos_with(phi, sp, cp);

    // theta from the reduced knot angle (§10).
    let ss = sin(s.x);
    let cs = cos(s.x);
    let theta = vec4<f32>(seg.theta_knot + s.x, s.yzw);
    let sc_theta = jet_sin_cos_with(
        theta,
        seg.sin_theta * cs + seg.cos_theta * ss,
        seg.cos_theta * cs - seg.sin_theta * ss,
    );

    // §4 radial interpolant.
    var w = u;
    if (seg.l_in_theta == 0u) {
        // (phi - phi_i) / h_phi = w_anchor + (phi - phi_a) / h_phi.
        w = vec4<f32>(seg.time_hi.w + dphi_a / seg.h_phi, phi.yzw * (1.0 / seg.h_phi));
    }
    let l = cubic_compose(seg.l, w);

    // §6 Cartesian P = O2 + l e_r as jets.
    let l_sin = jet_mul(l, sc_phi.s);
    let px = jet_mul(l_sin, sc_theta.c);
    let py = jet_mul(l_sin, sc_theta.s);
    let pz = jet_mul(l, sc_phi.c);

    var out: Sample;
    out.t = t;
    out.q = vec3<f32>(theta.x, phi.x, l.x);
    out.qd = vec3<f32>(theta.y, phi.y, l.y);
    out.qdd = vec3<f32>(theta.z, phi.z, l.z);
    out.p = vec3<f32>(px.x, py.x, params.l1 + pz.x);
    out.v = vec3<f32>(px.y, py.y, pz.y);
    out.a = vec3<f32>(px.z, py.z, pz.z);
    out.j = vec3<f32>(px.w, py.w, pz.w);
    out.force = forces(sp, cp, l.x, out.qd, out.qdd);
    return out;
}

// Flat workgroup index of a 2-D folded dispatch.
fn group_index(wid: vec3<u32>) -> u32 {
    return wid.y * params.groups_x + wid.x;
}
