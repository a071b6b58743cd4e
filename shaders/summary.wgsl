// Per-set summaries (docs/model.md §8): one workgroup per block of `params.window` samples of a set
// (blocks * sets workgroups). Each invocation accumulates a strided share of its block with
// trapezoid weights, then the workgroup reduces the shares in shared memory. Nothing per sample
// is written. Output: one raw accumulator of src/eval/summary.rs per block, which the host
// combines in f64 and finishes exactly as the CPU path does. Blocks keep every f32 sum short
// (at most window / WG terms an invocation) however many samples a set has.

override WG: u32 = 64u;
// MAX_WG (the prelude): the largest power of two whose shared arrays (SUM_SLOTS + MAX_SLOTS
// floats an invocation) fit 16 KB of workgroup memory, the floor every adapter offers: 128 in
// f32, 64 in f64.

// The accumulator: one float per slot of src/contract.rs (Sum: added; Max: maximum), the slot
// constants SUM_* and MAX_* from the generated prelude (GpuPartial in src/gpu/layout.rs).
struct Partial {
    sums: array<real, SUM_SLOTS>,
    maxs: array<real, MAX_SLOTS>,
}

@group(0) @binding(3) var<storage, read_write> partials: array<Partial>;

var<workgroup> shared_sums: array<array<real, SUM_SLOTS>, MAX_WG>;
var<workgroup> shared_maxs: array<array<real, MAX_SLOTS>, MAX_WG>;

fn norm_sq(v: vec3<real>) -> real {
    return dot(v, v);
}

@compute @workgroup_size(WG)
fn main(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let group = group_index(wid);
    let n = params.samples;
    let blocks = (n + params.window - 1u) / params.window;
    let set_index = group / blocks;
    if (set_index >= params.set_count) {
        return; // whole workgroup leaves together: no barrier is skipped by part of it
    }
    let k_begin = (group % blocks) * params.window;
    let k_end = min(n, k_begin + params.window);
    let header = sets[set_index];
    var sums: array<real, SUM_SLOTS>; // zero-initialized
    var maxs = MAX_NEUTRAL;
    if (header.valid != 0u) {
        let dt = header.duration / real(n - 1u);
        for (var k = k_begin + lid; k < k_end; k += WG) {
            let s = evaluate(header, k);
            var w = dt;
            if (k == 0u || k == n - 1u) {
                w = 0.5 * dt;
            }
            let speed = sqrt(norm_sq(s.v));
            let power = abs(dot(s.force, s.qd));
            let a2 = norm_sq(s.a);
            let j2 = norm_sq(s.j);
            sums[SUM_PATH] += w * speed;
            sums[SUM_ENERGY] += w * power;
            sums[SUM_Q1_SQ] += w * s.force.x * s.force.x;
            sums[SUM_Q2_SQ] += w * s.force.y * s.force.y;
            sums[SUM_Q3_SQ] += w * s.force.z * s.force.z;
            // The penalties (docs/model.md §13; summary.rs slot_values!).
            let l = s.q.z;
            let phi = s.q.y;
            sums[SUM_REACH_SQ] += w * (excess_sq(l - params.reach_hi) + excess_sq(params.reach_lo - l));
            sums[SUM_PHI_SQ] += w * (excess_sq(-phi) + excess_sq(phi - params.phi_max));
            sums[SUM_LIMIT_SQ] += w * (limit_excess(s.qd, params.inv_velocity)
                + limit_excess(s.qdd, params.inv_acceleration)
                + limit_excess(s.force, params.inv_force));
            sums[SUM_PROBE] += s.q.y + s.q.z + a2 + j2;
            maxs[MAX_SPEED] = max(maxs[MAX_SPEED], speed);
            maxs[MAX_ACCEL_SQ] = max(maxs[MAX_ACCEL_SQ], a2);
            maxs[MAX_JERK_SQ] = max(maxs[MAX_JERK_SQ], j2);
            maxs[MAX_Q1] = max(maxs[MAX_Q1], abs(s.force.x));
            maxs[MAX_Q2] = max(maxs[MAX_Q2], abs(s.force.y));
            maxs[MAX_Q3] = max(maxs[MAX_Q3], abs(s.force.z));
            maxs[MAX_POWER] = max(maxs[MAX_POWER], power);
            maxs[MAX_NEG_L_MIN] = max(maxs[MAX_NEG_L_MIN], -s.q.z);
            maxs[MAX_L_MAX] = max(maxs[MAX_L_MAX], s.q.z);
            maxs[MAX_NEG_PHI_MIN] = max(maxs[MAX_NEG_PHI_MIN], -s.q.y);
            maxs[MAX_PHI_MAX] = max(maxs[MAX_PHI_MAX], s.q.y);
            maxs[MAX_THETA_D] = max(maxs[MAX_THETA_D], abs(s.qd.x));
            maxs[MAX_PHI_D] = max(maxs[MAX_PHI_D], abs(s.qd.y));
            maxs[MAX_L_D] = max(maxs[MAX_L_D], abs(s.qd.z));
            maxs[MAX_THETA_DD] = max(maxs[MAX_THETA_DD], abs(s.qdd.x));
            maxs[MAX_PHI_DD] = max(maxs[MAX_PHI_DD], abs(s.qdd.y));
            maxs[MAX_L_DD] = max(maxs[MAX_L_DD], abs(s.qdd.z));
        }
    }
    shared_sums[lid] = sums;
    shared_maxs[lid] = maxs;
    workgroupBarrier();
    // Tree reduction; WG is a power of two (checked on the host).
    for (var stride = WG / 2u; stride > 0u; stride = stride / 2u) {
        if (lid < stride) {
            for (var f = 0u; f < SUM_SLOTS; f++) {
                shared_sums[lid][f] += shared_sums[lid + stride][f];
            }
            for (var f = 0u; f < MAX_SLOTS; f++) {
                shared_maxs[lid][f] = max(shared_maxs[lid][f], shared_maxs[lid + stride][f]);
            }
        }
        workgroupBarrier();
    }
    if (lid == 0u) {
        partials[group] = Partial(shared_sums[0], shared_maxs[0]);
    }
}

// max(0, x)^2.
fn excess_sq(x: real) -> real {
    let e = max(0.0, x);
    return e * e;
}

// The sum over three limited values of max(0, |x| / limit - 1)^2, given the inverse limits
// (0 where none is given, which adds nothing).
fn limit_excess(x: vec3<real>, inv: vec4<real>) -> real {
    var total = real(0.0);
    for (var i = 0u; i < 3u; i++) {
        if (inv[i] > 0.0) {
            total += excess_sq(abs(x[i]) * inv[i] - 1.0);
        }
    }
    return total;
}
