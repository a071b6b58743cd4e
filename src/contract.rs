//! The CPU/GPU contract, defined once: the dense sample columns and the summary accumulator's
//! slots, each a table with names, order and units. Everything else follows from these tables:
//!
//! | consumer | what it takes from here |
//! | --- | --- |
//! | [`crate::Sample`] | its field offsets, checked at compile time against [`dense`] |
//! | CSV / Parquet / NPY writers | the sample column names ([`SAMPLE_COLUMNS`]) |
//! | the summary [`Accumulator`](crate::eval::Accumulator) and [`Slots`](crate::output::Slots) | its slots ([`Sum`], [`Max`]) |
//! | the GPU | output offsets and buffer sizes, and the WGSL constants of [`wgsl_prelude`], joined to the shaders when the pipelines are built |
//!
//! Adding a summary figure is: a slot in [`Sum`] or [`Max`] (the WGSL constant follows), its
//! computation in `Accumulator::push`/`push4` and `shaders/summary.wgsl`, and its field in
//! [`crate::Summary`] with its entry in `Summary::fields` (which every writer reads).

use std::fmt::Write as _;

/// One dense output column.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SampleColumn {
    /// The column's name in every output format.
    pub name: &'static str,
    /// SI unit.
    pub unit: &'static str,
}

const fn col(name: &'static str, unit: &'static str) -> SampleColumn {
    SampleColumn { name, unit }
}

/// The per-sample columns, in the order of [`crate::Sample`]'s fields and of the GPU's
/// struct-of-arrays output (x, y, z in frame 0; q1..q3 the generalized forces). Tables add a
/// leading `set` column.
pub const SAMPLE_COLUMNS: [SampleColumn; dense::COUNT] = [
    col("t", "s"),
    col("theta", "rad"),
    col("phi", "rad"),
    col("l", "m"),
    col("theta_d", "rad/s"),
    col("phi_d", "rad/s"),
    col("l_d", "m/s"),
    col("theta_dd", "rad/s^2"),
    col("phi_dd", "rad/s^2"),
    col("l_dd", "m/s^2"),
    col("x", "m"),
    col("y", "m"),
    col("z", "m"),
    col("vx", "m/s"),
    col("vy", "m/s"),
    col("vz", "m/s"),
    col("ax", "m/s^2"),
    col("ay", "m/s^2"),
    col("az", "m/s^2"),
    col("jx", "m/s^3"),
    col("jy", "m/s^3"),
    col("jz", "m/s^3"),
    col("q1", "N m"),
    col("q2", "N m"),
    col("q3", "N"),
];

/// The first column of each group of [`SAMPLE_COLUMNS`] (a vector group has three).
pub mod dense {
    /// `t`.
    pub const T: usize = 0;
    /// `theta, phi, l`.
    pub const Q: usize = 1;
    /// Joint rates.
    pub const QD: usize = 4;
    /// Joint accelerations.
    pub const QDD: usize = 7;
    /// Tip position.
    pub const P: usize = 10;
    /// Tip velocity.
    pub const V: usize = 13;
    /// Tip acceleration.
    pub const A: usize = 16;
    /// Tip jerk.
    pub const J: usize = 19;
    /// Generalized forces.
    pub const FORCE: usize = 22;
    /// Number of columns.
    pub const COUNT: usize = 25;

    /// The groups by WGSL constant name, for the prelude.
    pub(crate) const GROUPS: [(&str, usize); 10] = [
        ("T", T),
        ("Q", Q),
        ("QD", QD),
        ("QDD", QDD),
        ("P", P),
        ("V", V),
        ("A", A),
        ("J", J),
        ("FORCE", FORCE),
        ("COUNT", COUNT),
    ];
}

/// The shortest duration a set may have (s), on both backends: below it the jerk
/// (`~ span / T^3`) and its square leave the f32 range of the GPU's summary.
pub const MIN_DURATION: f64 = 1e-3;
/// The longest duration a set may have (s), on both backends: past it the GPU's `1 / T` and
/// sample times lose f32 range.
pub const MAX_DURATION: f64 = 1e9;

/// Defines a slot enum, its count and its table (WGSL name, what it holds, neutral value).
macro_rules! slots {
    ($(#[$doc:meta])* $name:ident, $count:ident, $table:ident {
        $($(#[$vdoc:meta])* $variant:ident = ($wgsl:literal, $what:literal, $neutral:expr)),+ $(,)?
    }) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        #[repr(usize)]
        pub enum $name {
            $($(#[$vdoc])* $variant),+
        }
        /// Number of slots.
        pub const $count: usize = [$($name::$variant),+].len();
        /// Every slot: the slot, its WGSL constant name, what it holds, its neutral value.
        pub const $table: [($name, &str, &str, f64); $count] =
            [$(($name::$variant, $wgsl, $what, $neutral)),+];
    };
}

slots! {
    /// Slots the summary adds up over a set's samples (trapezoid-weighted where a time
    /// integral; on the GPU in f32 per block, then in f64 across blocks).
    Sum, SUM_SLOTS, SUMS {
        /// `integral |v| dt` (m).
        Path = ("SUM_PATH", "integral |v| dt", 0.0),
        /// `integral |Q . q_d| dt` (J).
        Energy = ("SUM_ENERGY", "integral |Q . q_d| dt", 0.0),
        /// `integral Q1^2 dt`.
        Q1Sq = ("SUM_Q1_SQ", "integral Q1^2 dt", 0.0),
        /// `integral Q2^2 dt`.
        Q2Sq = ("SUM_Q2_SQ", "integral Q2^2 dt", 0.0),
        /// `integral Q3^2 dt`.
        Q3Sq = ("SUM_Q3_SQ", "integral Q3^2 dt", 0.0),
        /// `integral max(0, l - (l2 + l3))^2 + max(0, l3 - l)^2 dt` (docs/model.md §13).
        ReachSq = ("SUM_REACH_SQ", "integral of the squared reach excess", 0.0),
        /// `integral max(0, -phi)^2 + max(0, phi - PHI_MAX)^2 dt`.
        PhiSq = ("SUM_PHI_SQ", "integral of the squared phi excess", 0.0),
        /// `integral sum_limits max(0, |x| / limit - 1)^2 dt`.
        LimitSq = ("SUM_LIMIT_SQ", "integral of the squared limit excess", 0.0),
        /// phi + l + |a|^2 + |j|^2: `max` drops NaN, sums keep it, so this sum sees every
        /// input of a peak that no other sum sees and a non-finite sample cannot go unnoticed.
        Probe = ("SUM_PROBE", "NaN probe", 0.0),
    }
}

slots! {
    /// Slots the summary takes the maximum of (a minimum is the maximum of the negation).
    Max, MAX_SLOTS, MAXS {
        /// max |v| (m/s).
        Speed = ("MAX_SPEED", "max |v|", 0.0),
        /// max |a|^2 (the root is taken once, at the end).
        AccelSq = ("MAX_ACCEL_SQ", "max |a|^2", 0.0),
        /// max |j|^2.
        JerkSq = ("MAX_JERK_SQ", "max |j|^2", 0.0),
        /// max |Q1|.
        Q1 = ("MAX_Q1", "max |Q1|", 0.0),
        /// max |Q2|.
        Q2 = ("MAX_Q2", "max |Q2|", 0.0),
        /// max |Q3|.
        Q3 = ("MAX_Q3", "max |Q3|", 0.0),
        /// max |Q . q_d| (W).
        Power = ("MAX_POWER", "max |Q . q_d|", 0.0),
        /// -min l.
        NegLMin = ("MAX_NEG_L_MIN", "-min l", f64::NEG_INFINITY),
        /// max l.
        LMax = ("MAX_L_MAX", "max l", f64::NEG_INFINITY),
        /// -min phi.
        NegPhiMin = ("MAX_NEG_PHI_MIN", "-min phi", f64::NEG_INFINITY),
        /// max phi.
        PhiMax = ("MAX_PHI_MAX", "max phi", f64::NEG_INFINITY),
        /// max |theta_d| (rad/s): this and the five below are the joint peaks that the
        /// limits are held to (docs/model.md §11).
        ThetaD = ("MAX_THETA_D", "max |theta_d|", 0.0),
        /// max |phi_d| (rad/s).
        PhiD = ("MAX_PHI_D", "max |phi_d|", 0.0),
        /// max |l_d| (m/s).
        LD = ("MAX_L_D", "max |l_d|", 0.0),
        /// max |theta_dd| (rad/s^2).
        ThetaDd = ("MAX_THETA_DD", "max |theta_dd|", 0.0),
        /// max |phi_dd| (rad/s^2).
        PhiDd = ("MAX_PHI_DD", "max |phi_dd|", 0.0),
        /// max |l_dd| (m/s^2).
        LDd = ("MAX_L_DD", "max |l_dd|", 0.0),
    }
}

/// The neutral values of the [`Max`] slots, in order.
pub(crate) fn max_neutral() -> [f64; MAX_SLOTS] {
    MAXS.map(|(_, _, _, n)| n)
}

/// The largest workgroup whose summary shared arrays (one float of `float_bytes` per slot an
/// invocation) fit 16 KB of workgroup memory, the floor every adapter offers: a power of two.
pub const fn max_workgroup(float_bytes: usize) -> u32 {
    let fits = 16384 / ((SUM_SLOTS + MAX_SLOTS) * float_bytes);
    1 << (usize::BITS - 1 - fits.leading_zeros())
}

/// Largest workgroup the f32 summary kernel's shared arrays hold (64 in f64).
pub const MAX_WORKGROUP: u32 = max_workgroup(4);

/// The WGSL constants of this contract, generated from the tables above, for kernels whose
/// float (`real`) has `float_bytes` bytes; prepended to `shaders/common.wgsl` and each kernel
/// when the pipelines are built.
pub fn wgsl_prelude(float_bytes: usize) -> String {
    let mut s = String::from(
        "// Generated by src/contract.rs (wgsl_prelude) from the Rust tables: do not edit.\n",
    );
    for (name, first) in dense::GROUPS {
        let _ = writeln!(s, "const COL_{name}: u32 = {first}u;");
    }
    for (slot, wgsl, what, _) in SUMS {
        let _ = writeln!(s, "const {wgsl}: u32 = {}u; // {what}", slot as usize);
    }
    for (slot, wgsl, what, _) in MAXS {
        let _ = writeln!(s, "const {wgsl}: u32 = {}u; // {what}", slot as usize);
    }
    let _ = writeln!(s, "const SUM_SLOTS: u32 = {SUM_SLOTS}u;");
    let _ = writeln!(s, "const MAX_SLOTS: u32 = {MAX_SLOTS}u;");
    // Near f32's lowest finite value stands in for -inf (WGSL has no infinity literal).
    let neutral: Vec<String> = max_neutral()
        .iter()
        .map(|&n| {
            if n == f64::NEG_INFINITY {
                "-3.0e38".to_string()
            } else {
                format!("{n:?}")
            }
        })
        .collect();
    let _ = writeln!(
        s,
        "const MAX_NEUTRAL = array<real, {MAX_SLOTS}>({});",
        neutral.join(", ")
    );
    let _ = writeln!(s, "const MAX_WG: u32 = {}u;", max_workgroup(float_bytes));
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn column_groups_name_their_first_column() {
        let name = |i: usize| SAMPLE_COLUMNS[i].name;
        assert_eq!(
            [
                name(dense::T),
                name(dense::Q),
                name(dense::QD),
                name(dense::QDD),
                name(dense::P),
                name(dense::V),
                name(dense::A),
                name(dense::J),
                name(dense::FORCE)
            ],
            ["t", "theta", "theta_d", "theta_dd", "x", "vx", "ax", "jx", "q1"]
        );
    }

    #[test]
    fn slot_tables_are_in_discriminant_order() {
        for (i, (slot, ..)) in SUMS.iter().enumerate() {
            assert_eq!(*slot as usize, i);
        }
        for (i, (slot, ..)) in MAXS.iter().enumerate() {
            assert_eq!(*slot as usize, i);
        }
    }
}
