// Per-set summaries (docs/model.md §8): one workgroup per block of `params.window` samples of a set
// (blocks * sets workgroups). Each invocation accumulates a strided share of its block with
// trapezoid weights, then the workgroup reduces the shares in shared memory. Nothing per sample
// is written. Output: one raw accumulator of src/eval/summary.rs per block, which the host
// combines in f64 and finishes exactly as the CPU path does. Blocks keep every f32 sum short
// (at most window / WG terms an invocation) however many samples a set has.

override WG: u32 = 64u;
const MAX_WG: u32 = 128u; // 17 floats x 128 = 8.7 KB of workgroup memory (16 KB is the floor)

// Accumulator layout (GpuPartial in src/gpu/layout.rs):
//   sums: path, energy, Q1^2, Q2^2, Q3^2, probe  (6, added)
//   maxs: |v|, |a|^2, |j|^2, |Q1|, |Q2|, |Q3|, |Q . q_d|, -l_min, l_max, -phi_min, phi_max  (11, max)
struct Partial {
    sums: array<f32, 6>,
    maxs: array<f32, 11>,
}

@group(0) @binding(3) var<storage, read_write> partials: array<Partial>;

var<workgroup> shared_sums: array<array<f32, 6>, MAX_WG>;
var<workgroup> shared_maxs: array<array<f32, 11>, MAX_WG>;

fn norm_sq(v: vec3<f32>) -> f32 {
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
    var sums = array<f32, 6>(0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    var maxs = array<f32, 11>(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -3.0e38, -3.0e38, -3.0e38, -3.0e38);
    if (header.valid != 0u) {
        let dt = header.duration / f32(n - 1u);
        for (var k = k_begin + lid; k < k_end; k += WG) {
            let s = evaluate(header, k);
            var w = dt;
            if (k == 0u || k == n - 1u) {
                w = 0.5 * dt;
            }
            let speed = length(s.v);
            let power = abs(dot(s.force, s.qd));
            let a2 = norm_sq(s.a);
            let j2 = norm_sq(s.j);
            sums[0] += w * speed;
            sums[1] += w * power;
            sums[2] += w * s.force.x * s.force.x;
            sums[3] += w * s.force.y * s.force.y;
            sums[4] += w * s.force.z * s.force.z;
            sums[5] += s.q.y + s.q.z + a2 + j2;
            maxs[0] = max(maxs[0], speed);
            maxs[1] = max(maxs[1], a2);
            maxs[2] = max(maxs[2], j2);
            maxs[3] = max(maxs[3], abs(s.force.x));
            maxs[4] = max(maxs[4], abs(s.force.y));
            maxs[5] = max(maxs[5], abs(s.force.z));
            maxs[6] = max(maxs[6], power);
            maxs[7] = max(maxs[7], -s.q.z);
            maxs[8] = max(maxs[8], s.q.z);
            maxs[9] = max(maxs[9], -s.q.y);
            maxs[10] = max(maxs[10], s.q.y);
        }
    }
    shared_sums[lid] = sums;
    shared_maxs[lid] = maxs;
    workgroupBarrier();
    // Tree reduction; WG is a power of two (checked on the host).
    for (var stride = WG / 2u; stride > 0u; stride = stride / 2u) {
        if (lid < stride) {
            for (var f = 0u; f < 6u; f++) {
                shared_sums[lid][f] += shared_sums[lid + stride][f];
            }
            for (var f = 0u; f < 11u; f++) {
                shared_maxs[lid][f] = max(shared_maxs[lid][f], shared_maxs[lid + stride][f]);
            }
        }
        workgroupBarrier();
    }
    if (lid == 0u) {
        partials[group] = Partial(shared_sums[0], shared_maxs[0]);
    }
}
