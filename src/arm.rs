//! The R-R-P arm: geometry (docs/model.md §1) and the closed-form generalized forces (docs/model.md §7).

use crate::error::{GnomonError, InputError, Result};
use crate::limits::Limits;
use crate::real::Real;
use serde::{Deserialize, Serialize};

/// A rigid body's mass and central principal inertias, in its body frame (x, y, z) = (e_phi, e_theta, e_r).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Body {
    /// kg
    pub mass: f64,
    /// kg m^2, about e_phi
    pub ixx: f64,
    /// kg m^2, about e_theta (the pin axis)
    pub iyy: f64,
    /// kg m^2, about e_r (the arm axis)
    pub izz: f64,
}

impl Body {
    /// A solid cylinder of `mass`, `radius` and `length` whose axis is the body z axis.
    pub fn solid_cylinder(mass: f64, radius: f64, length: f64) -> Self {
        let transverse = mass * (3.0 * radius * radius + length * length) / 12.0;
        Body {
            mass,
            ixx: transverse,
            iyy: transverse,
            izz: mass * radius * radius / 2.0,
        }
    }
}

/// The column only turns about z0, so only its `izz` enters the dynamics (its mass does not
/// move; a job file's column mass only sets the default `izz`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Column {
    /// kg m^2, about z0
    pub izz: f64,
}

/// Arm parameters. [`Arm::default`] is the paper's geometry with gnomon's own mass model
/// (the paper gives no masses): solid cylinders of radius 0.04 m (column, 2.0 kg) and
/// 0.02 m (guide 1.2 kg, slider 0.9 kg), no payload, g = 9.81 m/s².
///
/// Read from a job file every field is optional (see [`ArmSpec`]): an inertia not given
/// follows from the body's mass, its length (l1, l2, l3) and its radius by
/// [`Body::solid_cylinder`], so changing a length or a mass keeps the defaults consistent.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(from = "ArmSpec")]
pub struct Arm {
    /// Column height, m: the pivot O2 is at (0, 0, l1).
    pub l1: f64,
    /// Guide length, m.
    pub l2: f64,
    /// Slider length, m.
    pub l3: f64,
    /// m/s², gravity is -g z0.
    pub gravity: f64,
    /// Point mass at the end-effector P, kg.
    pub payload: f64,
    /// The column (link 1).
    pub column: Column,
    /// The guide (link 2).
    pub guide: Body,
    /// The slider (link 3).
    pub slider: Body,
    /// Actuator limits (docs/model.md §11); none by default.
    #[serde(default, skip_serializing_if = "is_unlimited")]
    pub limits: Limits,
}

fn is_unlimited(l: &Limits) -> bool {
    !l.any()
}

impl Default for Arm {
    fn default() -> Self {
        let (l1, l2, l3) = (0.05, 0.65, 0.65);
        let [mc, mg, ms] = DEFAULT_MASSES;
        let [rc, rg, rs] = DEFAULT_RADII;
        let column = Body::solid_cylinder(mc, rc, l1);
        Arm {
            l1,
            l2,
            l3,
            gravity: 9.81,
            payload: 0.0,
            column: Column { izz: column.izz },
            guide: Body::solid_cylinder(mg, rg, l2),
            slider: Body::solid_cylinder(ms, rs, l3),
            limits: Limits::none(),
        }
    }
}

/// Default radii of the solid-cylinder mass model (m): column, guide, slider.
pub const DEFAULT_RADII: [f64; 3] = [0.04, 0.02, 0.02];
/// Default masses (kg): column, guide, slider.
pub const DEFAULT_MASSES: [f64; 3] = [2.0, 1.2, 0.9];

/// A body as a job file gives it: every field optional. Inertias not given are those of a
/// solid cylinder of the body's mass, radius (default [`DEFAULT_RADII`]) and length.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodySpec {
    /// Mass (kg); default per body.
    pub mass: Option<f64>,
    /// Radius (m) of the solid cylinder its defaults assume.
    pub radius: Option<f64>,
    /// Central inertia about the body x axis (kg m^2).
    pub ixx: Option<f64>,
    /// Central inertia about the body y axis (kg m^2).
    pub iyy: Option<f64>,
    /// Central inertia about the body z axis (kg m^2).
    pub izz: Option<f64>,
}

impl BodySpec {
    fn resolve(self, default_mass: f64, default_radius: f64, length: f64) -> Body {
        let mass = self.mass.unwrap_or(default_mass);
        let cyl = Body::solid_cylinder(mass, self.radius.unwrap_or(default_radius), length);
        Body {
            mass,
            ixx: self.ixx.unwrap_or(cyl.ixx),
            iyy: self.iyy.unwrap_or(cyl.iyy),
            izz: self.izz.unwrap_or(cyl.izz),
        }
    }
}

/// The column as a job file gives it: `izz` not given is `mass radius^2 / 2`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ColumnSpec {
    /// Mass (kg); default per body.
    pub mass: Option<f64>,
    /// Radius (m) of the solid cylinder its defaults assume.
    pub radius: Option<f64>,
    /// Central inertia about the body z axis (kg m^2).
    pub izz: Option<f64>,
}

/// The arm as a job file gives it (`"arm": {...}`): every field optional, defaults as
/// [`Arm::default`]; inertias follow from masses and lengths unless given.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmSpec {
    /// Column height (m).
    pub l1: Option<f64>,
    /// Guide length (m).
    pub l2: Option<f64>,
    /// Slider length (m).
    pub l3: Option<f64>,
    /// g (m/s^2).
    pub gravity: Option<f64>,
    /// Point mass at the tip (kg).
    pub payload: Option<f64>,
    /// The column (link 1).
    #[serde(default)]
    pub column: ColumnSpec,
    /// The guide (link 2).
    #[serde(default)]
    pub guide: BodySpec,
    /// The slider (link 3).
    #[serde(default)]
    pub slider: BodySpec,
    /// Actuator limits.
    #[serde(default)]
    pub limits: Limits,
}

impl From<ArmSpec> for Arm {
    fn from(a: ArmSpec) -> Self {
        let d = Arm::default();
        let (l1, l2, l3) = (
            a.l1.unwrap_or(d.l1),
            a.l2.unwrap_or(d.l2),
            a.l3.unwrap_or(d.l3),
        );
        let [mc, mg, ms] = DEFAULT_MASSES;
        let [rc, rg, rs] = DEFAULT_RADII;
        let column = BodySpec {
            mass: a.column.mass,
            radius: a.column.radius,
            izz: a.column.izz,
            ..BodySpec::default()
        }
        .resolve(mc, rc, l1);
        Arm {
            l1,
            l2,
            l3,
            gravity: a.gravity.unwrap_or(d.gravity),
            payload: a.payload.unwrap_or(d.payload),
            column: Column { izz: column.izz },
            guide: a.guide.resolve(mg, rg, l2),
            slider: a.slider.resolve(ms, rs, l3),
            limits: a.limits,
        }
    }
}

/// Generalized forces (Q1, Q2, Q3): base torque N m, pin torque N m, axial force N.
pub type Forces = [f64; 3];

impl Arm {
    /// What differs between two arms, in words (for [`crate::error::InputError::ArmMismatch`]).
    pub fn differs_in(&self, other: &Arm) -> &'static str {
        let lengths = (self.l1, self.l2, self.l3) != (other.l1, other.l2, other.l3);
        let masses = (self.gravity, self.payload) != (other.gravity, other.payload)
            || self.column != other.column
            || self.guide != other.guide
            || self.slider != other.slider;
        match (lengths, masses, self.limits != other.limits) {
            (true, _, _) => "the lengths",
            (false, true, _) => "the masses",
            (false, false, true) => "the limits",
            (false, false, false) => "no values",
        }
    }

    /// Reach of the prismatic joint, `[l3, l2 + l3]` (docs/model.md §1).
    pub fn reach(&self) -> (f64, f64) {
        (self.l3, self.l2 + self.l3)
    }

    /// Checks lengths, gravity, masses and inertias.
    pub fn validate(&self) -> Result<()> {
        let positive = |name, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(GnomonError::Input(InputError::BadArmParameter {
                    name,
                    value,
                    why: "must be finite and > 0",
                }))
            }
        };
        let finite_non_negative = |name, value: f64| {
            if value.is_finite() && value >= 0.0 {
                Ok(())
            } else {
                Err(GnomonError::Input(InputError::BadArmParameter {
                    name,
                    value,
                    why: "must be finite and >= 0",
                }))
            }
        };
        finite_non_negative("l1", self.l1)?;
        positive("l2", self.l2)?;
        positive("l3", self.l3)?;
        finite_non_negative("gravity", self.gravity)?;
        for (body, mass) in [
            ("payload", self.payload),
            ("guide", self.guide.mass),
            ("slider", self.slider.mass),
        ] {
            if mass < 0.0 {
                return Err(GnomonError::Input(InputError::NegativeMass {
                    body,
                    value: mass,
                }));
            }
            finite_non_negative("mass", mass)?;
        }
        finite_non_negative("column.izz", self.column.izz)?;
        for (name, b) in [("guide", self.guide), ("slider", self.slider)] {
            check_inertia(name, b)?;
        }
        self.limits.validate()
    }

    /// The closed-form generalized forces of docs/model.md §7 given `sin(phi)`, `cos(phi)`, l
    /// and the joint rates and accelerations (the evaluator has sin and cos already);
    /// for one sample or four.
    #[inline(always)]
    pub fn forces_sc<T: Real>(&self, s: T, c: T, l: T, qd: [T; 3], qdd: [T; 3]) -> [T; 3] {
        let m = self.mass_terms(s, c, l);
        let [td, pd, ld] = qd;
        let [tdd, pdd, ldd] = qdd;
        let q1 = m.a * tdd + (m.k.scale(2.0) * s * c * pd + m.jl * s * s * ld) * td;
        let q2 = m.j.shift(m.iy) * pdd + m.jl * ld * pd - m.k * s * c * td * td - m.g * s;
        let q3 = ldd.scale(m.m_axial) - m.jl.scale(0.5) * (s * s * td * td + pd * pd)
            + c.scale(self.gravity * m.m_axial);
        [q1, q2, q3]
    }

    /// [`Arm::forces_sc`] at `theta_d = omega`, `theta_dd = 0` (constant rate), the rate a
    /// number, not a `T`: the same operations in the same order, less those with 0.
    #[inline(always)]
    pub(crate) fn forces_at_rate_sc<T: Real>(
        &self,
        (s, c, l): (T, T, T),
        omega: f64,
        [pd, ld]: [T; 2],
        [pdd, ldd]: [T; 2],
    ) -> [T; 3] {
        let m = self.mass_terms(s, c, l);
        let q1 = (m.k.scale(2.0) * s * c * pd + m.jl * s * s * ld).scale(omega);
        let q2 = m.j.shift(m.iy) * pdd + m.jl * ld * pd
            - (m.k * s * c).scale(omega).scale(omega)
            - m.g * s;
        let q3 = ldd.scale(m.m_axial)
            - m.jl.scale(0.5) * ((s * s).scale(omega).scale(omega) + pd * pd)
            + c.scale(self.gravity * m.m_axial);
        [q1, q2, q3]
    }

    /// The gravity terms of [`Arm::forces_sc`] (`Q` at rest: `(0, -G s, g (m3 + mp) c)`,
    /// docs/model.md §7), the part of `Q` that does not scale with the rates.
    #[inline(always)]
    pub(crate) fn gravity_forces_sc<T: Real>(&self, s: T, c: T, l: T) -> [T; 3] {
        let m = self.mass_terms(s, c, l);
        [T::splat(0.0), -(m.g * s), c.scale(self.gravity * m.m_axial)]
    }

    /// The sums of the magnitudes of the terms of each generalized force (docs/model.md §7), term by
    /// term as [`Arm::forces_sc`] adds them: `|Q_i|` can be much smaller than this where the
    /// terms cancel, and an f32 evaluation errs relative to this, not to `|Q_i|`.
    pub fn force_term_magnitudes(&self, q: [f64; 3], qd: [f64; 3], qdd: [f64; 3]) -> Forces {
        let (s, c) = q[1].sin_cos();
        let m = self.mass_terms(s, c, q[2]);
        let [td, pd, ld] = qd;
        let [tdd, pdd, ldd] = qdd;
        [
            (m.a * tdd).abs()
                + (2.0 * m.k * s * c * pd * td).abs()
                + (m.jl * s * s * ld * td).abs(),
            ((m.j + m.iy) * pdd).abs()
                + (m.jl * ld * pd).abs()
                + (m.k * s * c * td * td).abs()
                + (m.g * s).abs(),
            (m.m_axial * ldd).abs()
                + (0.5 * m.jl * (s * s * td * td + pd * pd)).abs()
                + (self.gravity * m.m_axial * c).abs(),
        ]
    }

    /// Upper bounds of [`Arm::force_term_magnitudes`] over every sample of a motion whose l
    /// stays in `l` (m) and whose joint rates and accelerations peak at `qd` and `qdd` (their
    /// absolute values), whatever phi: each term's factors at their own peaks. `j` and `g`
    /// are convex or linear in l, so their largest magnitudes on the range are at its ends;
    /// `|a| <= i1z + max(j + ix, iz)` and `|k| <= j + |ix - iz|` for every phi.
    pub fn force_term_bounds(&self, l: (f64, f64), qd: [f64; 3], qdd: [f64; 3]) -> Forces {
        let ends = [l.0, l.1].map(|l| self.mass_terms(1.0f64, 0.0, l));
        let down = self.mass_terms(0.0f64, 1.0, l.0);
        let peak =
            |f: fn(&MassTerms<f64>) -> f64| ends.iter().map(|m| f(m).abs()).fold(0.0, f64::max);
        let j = peak(|m| m.j);
        let jl = peak(|m| m.jl);
        let g = peak(|m| m.g);
        let a = peak(|m| m.a).max(down.a.abs());
        let ix_iz = (ends[0].k - ends[0].j).abs();
        let k = j + ix_iz;
        let (iy, m_axial) = (ends[0].iy, ends[0].m_axial);
        let [td, pd, ld] = qd;
        let [tdd, pdd, ldd] = qdd;
        [
            a * tdd + k * pd * td + jl * ld * td,
            (j + iy) * pdd + jl * ld * pd + 0.5 * k * td * td + g,
            m_axial * ldd + 0.5 * jl * (td * td + pd * pd) + self.gravity * m_axial,
        ]
    }

    /// Kinetic energy `1/2 q_d^T M(q) q_d` (J).
    pub fn kinetic_energy(&self, q: [f64; 3], qd: [f64; 3]) -> f64 {
        let (s, c) = q[1].sin_cos();
        let m = self.mass_terms(s, c, q[2]);
        0.5 * (m.a * qd[0] * qd[0] + (m.j + m.iy) * qd[1] * qd[1] + m.m_axial * qd[2] * qd[2])
    }

    /// Potential energy of guide, slider and payload relative to the pivot height (J).
    pub fn potential_energy(&self, q: [f64; 3]) -> f64 {
        let (s, c) = q[1].sin_cos();
        let m = self.mass_terms(s, c, q[2]);
        m.g * m.c
    }

    #[inline(always)]
    fn mass_terms<T: Real>(&self, s: T, c: T, l: T) -> MassTerms<T> {
        let (g2, g3, mp) = (self.guide, self.slider, self.payload);
        // Products with constants as `scale`, sums with them as `shift`: the same numbers as
        // with `splat`ted constants, and no product rule with 0 in dual numbers.
        let d3 = l.shift(-(self.l3 / 2.0));
        let half2 = self.l2 / 2.0;
        let (m3, ix, iz) = (g3.mass, g2.ixx + g3.ixx, g2.izz + g3.izz);
        let j = (d3.scale(m3) * d3).shift(g2.mass * half2 * half2) + l.scale(mp) * l;
        let jl = (d3.scale(m3) + l.scale(mp)).scale(2.0);
        MassTerms {
            a: (j.shift(ix) * s * s).shift(self.column.izz) + c.scale(iz) * c,
            j,
            jl,
            iy: g2.iyy + g3.iyy,
            k: j.shift(ix).shift(-iz),
            g: (d3.scale(m3).shift(g2.mass * half2) + l.scale(mp)).scale(self.gravity),
            m_axial: g3.mass + mp,
            c,
        }
    }
}

/// The configuration-dependent terms of docs/model.md §7 (names as there).
struct MassTerms<T> {
    a: T,
    j: T,
    jl: T,
    iy: f64,
    k: T,
    g: T,
    m_axial: f64,
    c: T,
}

fn check_inertia(body: &'static str, b: Body) -> Result<()> {
    let Body { ixx, iyy, izz, .. } = b;
    let bad = || {
        GnomonError::Input(InputError::InertiaTriangle {
            body,
            ixx,
            iyy,
            izz,
        })
    };
    if !(ixx.is_finite() && iyy.is_finite() && izz.is_finite())
        || ixx < 0.0
        || iyy < 0.0
        || izz < 0.0
    {
        return Err(bad());
    }
    // Relative slack so that a thin rod (izz -> 0, ixx = iyy) written with rounded digits passes.
    let slack = 1e-9 * (ixx + iyy + izz);
    if ixx > iyy + izz + slack || iyy > ixx + izz + slack || izz > ixx + iyy + slack {
        return Err(bad());
    }
    Ok(())
}
