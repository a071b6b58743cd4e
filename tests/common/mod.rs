//! Shared helpers for the integration tests: proptest strategies in one place, an independent
//! rigid-body Lagrangian, small numeric helpers, the GPU parity checks ([`parity`]) and the
//! binary ([`bin`]).
#![allow(dead_code, unreachable_pub)] // each test crate uses a part of these helpers

#[cfg(feature = "cli")]
pub mod bin;
#[cfg(feature = "gpu")]
pub mod parity;

use gnomon::{Arm, Plan, RadialLaw, Rules, TangentRule, TimeLaw, ViaPoints};
use nalgebra::{Matrix3, Rotation3, Vector3};
use proptest::prelude::*;

/// Every rule that works under radial law `phi` on open sets, and every rule under `theta`.
pub fn local_rules() -> Vec<TangentRule> {
    vec![
        TangentRule::Pchip,
        TangentRule::CatmullRom,
        TangentRule::Akima,
        TangentRule::Makima,
    ]
}

pub fn c2_rules() -> Vec<TangentRule> {
    vec![
        TangentRule::Natural,
        TangentRule::NotAKnot,
        TangentRule::Clamped {
            start: 0.3,
            end: -0.2,
        },
    ]
}

/// A valid open set, 2..=max via-points, theta steps 0.2..1.5 rad, phi in [0.05, 1.3], l in [0.6, 1.4].
pub fn open_set(max: usize) -> impl Strategy<Value = ViaPoints> {
    (2..=max).prop_flat_map(|n| {
        (
            prop::collection::vec(0.2f64..1.5, n),
            prop::collection::vec(0.05f64..1.3, n),
            prop::collection::vec(0.6f64..1.4, n),
            -3.0f64..3.0,
        )
            .prop_map(|(steps, phi, l, start)| {
                let mut theta = Vec::with_capacity(steps.len());
                let mut t = start;
                for s in steps {
                    theta.push(t);
                    t += s;
                }
                ViaPoints::new(theta, phi, l).unwrap()
            })
    })
}

/// An open set of 8 via-points over 350 deg, away from the reach's ends (the GPU parity and
/// time-law tests' second path beside the paper's loop).
pub fn open_example() -> ViaPoints {
    ViaPoints::from_degrees(
        &[0.0, 40.0, 95.0, 150.0, 200.0, 260.0, 300.0, 350.0],
        &[30.0, 50.0, 35.0, 42.0, 20.0, 33.0, 47.0, 25.0],
        &[0.9, 0.7, 1.2, 1.0, 0.8, 1.25, 0.66, 1.1],
    )
    .unwrap()
}

/// A closed loop: n-1 distinct points and the first repeated one turn later.
pub fn closed_set(max: usize) -> impl Strategy<Value = ViaPoints> {
    (3..=max).prop_flat_map(|n| {
        (
            prop::collection::vec(0.5f64..1.5, n - 1),
            prop::collection::vec(0.05f64..1.3, n - 1),
            prop::collection::vec(0.6f64..1.4, n - 1),
        )
            .prop_map(|(w, mut phi, mut l)| {
                let total: f64 = w.iter().sum();
                let mut theta = vec![0.0];
                for x in &w[..w.len() - 1] {
                    let last = *theta.last().unwrap();
                    theta.push(last + x / total * std::f64::consts::TAU);
                }
                theta.push(std::f64::consts::TAU);
                phi.push(phi[0]);
                l.push(l[0]);
                ViaPoints::new(theta, phi, l).unwrap()
            })
    })
}

pub fn plan(via: &ViaPoints, rules: Rules, law: RadialLaw, time: TimeLaw) -> Plan {
    Plan::single(via, &rules, law, time).unwrap()
}

/// Times at which theta passes the via-points, for a constant-rate law with rate `omega`.
pub fn knot_times(via: &ViaPoints, omega: f64) -> Vec<f64> {
    via.theta()
        .iter()
        .map(|t| (t - via.theta()[0]) / omega)
        .collect()
}

/// The Lagrangian of the arm from rigid-body kinematics (angular velocity and centre-of-mass
/// velocities as vectors), independent of the closed form in `arm.rs`.
pub fn lagrangian(arm: &Arm, q: [f64; 3], qd: [f64; 3]) -> f64 {
    kinetic(arm, q, qd) - potential(arm, q)
}

fn rotation(theta: f64, phi: f64) -> Matrix3<f64> {
    (Rotation3::from_axis_angle(&Vector3::z_axis(), theta)
        * Rotation3::from_axis_angle(&Vector3::y_axis(), phi))
    .into_inner()
}

pub fn kinetic(arm: &Arm, q: [f64; 3], qd: [f64; 3]) -> f64 {
    let [theta, phi, l] = q;
    let [td, pd, ld] = qd;
    let r = rotation(theta, phi);
    let axis = r * Vector3::z();
    let pin = Vector3::new(-theta.sin(), theta.cos(), 0.0);
    let omega = Vector3::z() * td + pin * pd;
    let omega_body = r.transpose() * omega;
    let body = |m: f64, ix: f64, iy: f64, iz: f64, d: f64, dd: f64| {
        let c = axis * d;
        let v = omega.cross(&c) + axis * dd;
        let w = omega_body;
        0.5 * m * v.norm_squared() + 0.5 * (ix * w.x * w.x + iy * w.y * w.y + iz * w.z * w.z)
    };
    let g = arm.guide;
    let s = arm.slider;
    0.5 * arm.column.izz * td * td
        + body(g.mass, g.ixx, g.iyy, g.izz, arm.l2 / 2.0, 0.0)
        + body(s.mass, s.ixx, s.iyy, s.izz, l - arm.l3 / 2.0, ld)
        + body(arm.payload, 0.0, 0.0, 0.0, l, ld)
}

pub fn potential(arm: &Arm, q: [f64; 3]) -> f64 {
    let [_, phi, l] = q;
    let z = |d: f64| arm.l1 + d * phi.cos();
    arm.gravity
        * (arm.guide.mass * z(arm.l2 / 2.0)
            + arm.slider.mass * z(l - arm.l3 / 2.0)
            + arm.payload * z(l))
}

/// Q from the Euler–Lagrange equations by finite differences of [`lagrangian`] at (q, qd, qdd).
pub fn lagrange_forces(arm: &Arm, q: [f64; 3], qd: [f64; 3], qdd: [f64; 3]) -> [f64; 3] {
    let eps = 1e-5;
    let tau = 1e-4;
    let momentum = |q: [f64; 3], qd: [f64; 3], i: usize| {
        let (mut a, mut b) = (qd, qd);
        a[i] += eps;
        b[i] -= eps;
        (lagrangian(arm, q, a) - lagrangian(arm, q, b)) / (2.0 * eps)
    };
    let mut out = [0.0; 3];
    for i in 0..3 {
        let step = |sign: f64| {
            let qq: [f64; 3] =
                std::array::from_fn(|k| q[k] + sign * qd[k] * tau + 0.5 * qdd[k] * tau * tau);
            let vv: [f64; 3] = std::array::from_fn(|k| qd[k] + sign * qdd[k] * tau);
            momentum(qq, vv, i)
        };
        let dpdt = (step(1.0) - step(-1.0)) / (2.0 * tau);
        let (mut a, mut b) = (q, q);
        a[i] += eps;
        b[i] -= eps;
        let dldq = (lagrangian(arm, a, qd) - lagrangian(arm, b, qd)) / (2.0 * eps);
        out[i] = dpdt - dldq;
    }
    out
}

pub fn max_abs(v: impl IntoIterator<Item = f64>) -> f64 {
    v.into_iter().fold(0.0, |a, x| a.max(x.abs()))
}

pub fn assert_close(a: f64, b: f64, tol: f64, what: &str) {
    assert!(
        (a - b).abs() <= tol,
        "{what}: {a} vs {b} (diff {:e} > {tol:e})",
        (a - b).abs()
    );
}

/// The GPU evaluator the tests share, made once. Without an adapter: a failure when `CI` is
/// set (CI installs lavapipe, so no GPU test may skip there), else `None` and a message, so a
/// developer without a GPU driver can run the rest.
#[cfg(feature = "gpu")]
pub fn gpu() -> Option<&'static gnomon::gpu::GpuEvaluator> {
    use gnomon::gpu::{GpuEvaluator, GpuOptions};
    static GPU: std::sync::OnceLock<Option<GpuEvaluator>> = std::sync::OnceLock::new();
    GPU.get_or_init(|| match GpuEvaluator::new(GpuOptions::default()) {
        Ok(g) => {
            eprintln!("GPU tests run on {}", g.adapter());
            Some(g)
        }
        Err(e) if std::env::var_os("CI").is_some() => {
            panic!("CI is set and the GPU tests found no adapter: {e}")
        }
        Err(e) => {
            eprintln!("skipping GPU tests: no adapter ({e}); with CI=1 this is a failure");
            None
        }
    })
    .as_ref()
}

/// The f64-kernel GPU evaluator (`gpu64`) the tests share, made once, on the same terms as
/// [`gpu`]: CI's lavapipe has f64 shaders, so there a missing one is a failure.
#[cfg(feature = "gpu")]
pub fn gpu64() -> Option<&'static gnomon::gpu::GpuEvaluator> {
    use gnomon::gpu::{GpuEvaluator, GpuOptions, Precision};
    static GPU64: std::sync::OnceLock<Option<GpuEvaluator>> = std::sync::OnceLock::new();
    GPU64
        .get_or_init(|| {
            let opts = GpuOptions {
                precision: Precision::F64,
                ..GpuOptions::default()
            };
            match GpuEvaluator::new(opts) {
                Ok(g) => Some(g),
                Err(e) if std::env::var_os("CI").is_some() => {
                    panic!("CI is set and the f64 GPU tests found no f64 adapter: {e}")
                }
                Err(e) => {
                    eprintln!("skipping f64 GPU tests ({e}); with CI=1 this is a failure");
                    None
                }
            }
        })
        .as_ref()
}

/// True when this GPU test must stop early (no adapter outside CI); see [`gpu`].
#[cfg(feature = "gpu")]
pub fn skip_without_gpu() -> bool {
    gpu().is_none()
}
