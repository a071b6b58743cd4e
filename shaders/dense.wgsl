// Dense samples: one invocation per (set, sample) of a window of `params.window` samples
// starting at sample `params.window_start` of every set in the dispatch (the whole set when it
// fits a chunk; a long set is evaluated window by window); struct-of-arrays output.
// Column c of the output holds column c of every sample of the chunk, in the order of
// src/contract.rs (SAMPLE_COLUMNS; the COL_* constants of the generated prelude), which is
// `Sample`'s field order; src/gpu/mod.rs reads them back in that order.

override WG: u32 = 64u;

@group(0) @binding(3) var<storage, read_write> columns: array<real>;

fn put3(col: u32, n: u32, i: u32, v: vec3<real>) {
    columns[col * n + i] = v.x;
    columns[(col + 1u) * n + i] = v.y;
    columns[(col + 2u) * n + i] = v.z;
}

@compute @workgroup_size(WG)
fn main(@builtin(workgroup_id) wid: vec3<u32>, @builtin(local_invocation_index) lid: u32) {
    let n = params.set_count * params.window;
    let i = group_index(wid) * WG + lid;
    if (i >= n) {
        return;
    }
    let header = sets[i / params.window];
    let k = params.window_start + i % params.window;
    if (header.valid == 0u) {
        return; // the host zeroes invalid sets' rows and reports their status
    }
    let s = evaluate(header, k);
    columns[COL_T * n + i] = s.t;
    put3(COL_Q, n, i, s.q);
    put3(COL_QD, n, i, s.qd);
    put3(COL_QDD, n, i, s.qdd);
    put3(COL_P, n, i, s.p);
    put3(COL_V, n, i, s.v);
    put3(COL_A, n, i, s.a);
    put3(COL_J, n, i, s.j);
    put3(COL_FORCE, n, i, s.force);
}
