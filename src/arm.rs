//! The R-R-P arm: geometry (MODEL §1) and the closed-form generalized forces (MODEL §7).

use crate::error::{GnomonError, Result};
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

/// The column only turns about z0, so only its mass (for the record) and `izz` matter.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Column {
    /// kg (does not move; kept for completeness)
    pub mass: f64,
    /// kg m^2, about z0
    pub izz: f64,
}

/// Arm parameters. [`Arm::default`] is the paper's geometry with gnomon's own mass model
/// (the paper gives no masses): solid cylinders of radius 0.04 m (column, 2.0 kg) and
/// 0.02 m (guide 1.2 kg, slider 0.9 kg), no payload, g = 9.81 m/s².
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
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
    pub column: Column,
    pub guide: Body,
    pub slider: Body,
}

impl Default for Arm {
    fn default() -> Self {
        let (l1, l2, l3) = (0.05, 0.65, 0.65);
        let column = Body::solid_cylinder(2.0, 0.04, l1);
        Arm {
            l1,
            l2,
            l3,
            gravity: 9.81,
            payload: 0.0,
            column: Column {
                mass: column.mass,
                izz: column.izz,
            },
            guide: Body::solid_cylinder(1.2, 0.02, l2),
            slider: Body::solid_cylinder(0.9, 0.02, l3),
        }
    }
}

/// Generalized forces (Q1, Q2, Q3): base torque N m, pin torque N m, axial force N.
pub type Forces = [f64; 3];

impl Arm {
    /// Reach of the prismatic joint, `[l3, l2 + l3]` (MODEL §1).
    pub fn reach(&self) -> (f64, f64) {
        (self.l3, self.l2 + self.l3)
    }

    /// Checks lengths, gravity, masses and inertias.
    pub fn validate(&self) -> Result<()> {
        let positive = |name, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(GnomonError::BadArmParameter {
                    name,
                    value,
                    why: "must be finite and > 0",
                })
            }
        };
        let finite_non_negative = |name, value: f64| {
            if value.is_finite() && value >= 0.0 {
                Ok(())
            } else {
                Err(GnomonError::BadArmParameter {
                    name,
                    value,
                    why: "must be finite and >= 0",
                })
            }
        };
        finite_non_negative("l1", self.l1)?;
        positive("l2", self.l2)?;
        positive("l3", self.l3)?;
        finite_non_negative("gravity", self.gravity)?;
        for (body, mass) in [
            ("payload", self.payload),
            ("column", self.column.mass),
            ("guide", self.guide.mass),
            ("slider", self.slider.mass),
        ] {
            if mass < 0.0 {
                return Err(GnomonError::NegativeMass { body, value: mass });
            }
            finite_non_negative("mass", mass)?;
        }
        finite_non_negative("column.izz", self.column.izz)?;
        for (name, b) in [("guide", self.guide), ("slider", self.slider)] {
            check_inertia(name, b)?;
        }
        Ok(())
    }

    /// The closed-form generalized forces of MODEL §7 at (q, q_d, q_dd), q = (theta, phi, l).
    pub fn forces(&self, q: [f64; 3], qd: [f64; 3], qdd: [f64; 3]) -> Forces {
        let (s, c) = q[1].sin_cos();
        self.forces_sc(s, c, q[2], qd, qdd)
    }

    /// [`Arm::forces`] given `sin(phi)`, `cos(phi)` and l (the evaluator has them already);
    /// for one sample or four.
    #[inline(always)]
    pub fn forces_sc<T: Real>(&self, s: T, c: T, l: T, qd: [T; 3], qdd: [T; 3]) -> [T; 3] {
        let m = self.mass_terms(s, c, l);
        let [td, pd, ld] = qd;
        let [tdd, pdd, ldd] = qdd;
        let (two, half) = (T::splat(2.0), T::splat(0.5));
        let q1 = m.a * tdd + (two * m.k * s * c * pd + m.jl * s * s * ld) * td;
        let q2 = (m.j + m.iy) * pdd + m.jl * ld * pd - m.k * s * c * td * td - m.g * s;
        let q3 = m.m_axial * ldd - half * m.jl * (s * s * td * td + pd * pd)
            + T::splat(self.gravity) * m.m_axial * c;
        [q1, q2, q3]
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
        let k = T::splat;
        let d3 = l - k(self.l3 / 2.0);
        let half2 = self.l2 / 2.0;
        let (m3, mp_) = (k(g3.mass), k(mp));
        let j = k(g2.mass * half2 * half2) + m3 * d3 * d3 + mp_ * l * l;
        let jl = k(2.0) * (m3 * d3 + mp_ * l);
        let ix = k(g2.ixx + g3.ixx);
        let iz = k(g2.izz + g3.izz);
        MassTerms {
            a: k(self.column.izz) + (j + ix) * s * s + iz * c * c,
            j,
            jl,
            iy: k(g2.iyy + g3.iyy),
            k: j + ix - iz,
            g: k(self.gravity) * (k(g2.mass * half2) + m3 * d3 + mp_ * l),
            m_axial: k(g3.mass + mp),
            c,
        }
    }
}

/// The configuration-dependent terms of MODEL §7 (names as there).
struct MassTerms<T> {
    a: T,
    j: T,
    jl: T,
    iy: T,
    k: T,
    g: T,
    m_axial: T,
    c: T,
}

fn check_inertia(body: &'static str, b: Body) -> Result<()> {
    let Body { ixx, iyy, izz, .. } = b;
    let bad = || GnomonError::InertiaTriangle {
        body,
        ixx,
        iyy,
        izz,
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
    if b.mass < 0.0 {
        return Err(GnomonError::NegativeMass {
            body,
            value: b.mass,
        });
    }
    Ok(())
}
