//! The summary fields that have derivatives (docs/model.md §13), by their column names.

use crate::error::{GnomonError, InputError, Result};

/// A float summary field that depends on the via-points.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Field {
    /// T (s).
    Duration,
    /// Integral of |v| dt (m).
    PathLength,
    /// Lowest l (m), over the samples and the via-points.
    LMin,
    /// Highest l (m).
    LMax,
    /// max |v| (m/s).
    PeakSpeed,
    /// max |a| (m/s^2).
    PeakAccel,
    /// max |jerk| (m/s^3).
    PeakJerk,
    /// max |Q_i|, i = 0, 1, 2 (N m, N m, N).
    PeakQ(usize),
    /// sqrt(integral Q_i^2 dt / T).
    RmsQ(usize),
    /// max |Q . q_d| (W).
    PeakPower,
    /// integral |Q . q_d| dt (J).
    Energy,
    /// max |q_d_i| (theta, phi, l).
    PeakRate(usize),
    /// max |q_dd_i|.
    PeakJointAccel(usize),
    /// max over samples and given limits of |value| / limit.
    LimitRatio,
    /// `mean(max(0, l - (l2 + l3))^2 + max(0, l3 - l)^2)` (m^2).
    ReachExcess,
    /// `mean(max(0, -phi)^2 + max(0, phi - PHI_MAX)^2)` (rad^2).
    PhiExcess,
    /// `mean(sum over the given limits of max(0, |x| / limit - 1)^2)`.
    LimitExcess,
}

impl Field {
    /// Every field, in the order of the summary's columns (the penalties last).
    pub const ALL: [Field; 25] = [
        Field::Duration,
        Field::PathLength,
        Field::LMin,
        Field::LMax,
        Field::PeakSpeed,
        Field::PeakAccel,
        Field::PeakJerk,
        Field::PeakQ(0),
        Field::PeakQ(1),
        Field::PeakQ(2),
        Field::RmsQ(0),
        Field::RmsQ(1),
        Field::RmsQ(2),
        Field::PeakPower,
        Field::Energy,
        Field::PeakRate(0),
        Field::PeakRate(1),
        Field::PeakRate(2),
        Field::PeakJointAccel(0),
        Field::PeakJointAccel(1),
        Field::PeakJointAccel(2),
        Field::LimitRatio,
        Field::ReachExcess,
        Field::PhiExcess,
        Field::LimitExcess,
    ];

    /// Its summary column name.
    pub fn name(self) -> &'static str {
        const Q: [&str; 3] = ["peak_q1", "peak_q2", "peak_q3"];
        const RMS: [&str; 3] = ["rms_q1", "rms_q2", "rms_q3"];
        const RATE: [&str; 3] = ["peak_theta_d", "peak_phi_d", "peak_l_d"];
        const ACC: [&str; 3] = ["peak_theta_dd", "peak_phi_dd", "peak_l_dd"];
        match self {
            Field::Duration => "duration",
            Field::PathLength => "path_length",
            Field::LMin => "l_min",
            Field::LMax => "l_max",
            Field::PeakSpeed => "peak_speed",
            Field::PeakAccel => "peak_accel",
            Field::PeakJerk => "peak_jerk",
            Field::PeakQ(i) => Q[i],
            Field::RmsQ(i) => RMS[i],
            Field::PeakPower => "peak_power",
            Field::Energy => "energy",
            Field::PeakRate(i) => RATE[i],
            Field::PeakJointAccel(i) => ACC[i],
            Field::LimitRatio => "limit_ratio",
            Field::ReachExcess => "reach_excess",
            Field::PhiExcess => "phi_excess",
            Field::LimitExcess => "limit_excess",
        }
    }

    /// The field named `name`, else a typed error listing the names.
    pub fn from_name(name: &str) -> Result<Field> {
        Self::ALL
            .iter()
            .copied()
            .find(|f| f.name() == name)
            .ok_or_else(|| {
                GnomonError::Input(InputError::UnknownField {
                    name: name.to_string(),
                    known: Self::ALL
                        .iter()
                        .map(|f| f.name())
                        .collect::<Vec<_>>()
                        .join(", "),
                })
            })
    }

    /// Fields from a comma-separated list of names (`"all"` for every one).
    pub fn parse_list(list: &str) -> Result<Vec<Field>> {
        if list.trim() == "all" {
            return Ok(Self::ALL.to_vec());
        }
        list.split(',').map(|n| Self::from_name(n.trim())).collect()
    }
}
