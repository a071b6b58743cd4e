//! The sample table's column names (SI units, radians; x, y, z in frame 0; q1..q3 the
//! generalized forces). Writers for every format are in [`super::table`].

/// Sample columns, in order.
pub const SAMPLE_COLUMNS: [&str; 26] = [
    "set", "t", "theta", "phi", "l", "theta_d", "phi_d", "l_d", "theta_dd", "phi_dd", "l_dd", "x",
    "y", "z", "vx", "vy", "vz", "ax", "ay", "az", "jx", "jy", "jz", "q1", "q2", "q3",
];
