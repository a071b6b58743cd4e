//! Truncated Taylor series ("jets") in time: a value and its first three time derivatives.
//!
//! Pushing `theta(t)` through the interpolants, `atan`, `sin`, `cos` and products gives q, its
//! derivatives and the end-effector's position, velocity, acceleration and jerk from one code path
//! (MODEL §6). `shaders/common.wgsl` has the same type as `vec4<f32>` with the same functions.

/// `(f, f', f'', f''')` of some function of time.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Jet {
    pub v: f64,
    pub d1: f64,
    pub d2: f64,
    pub d3: f64,
}

impl Jet {
    pub const fn new(v: f64, d1: f64, d2: f64, d3: f64) -> Self {
        Jet { v, d1, d2, d3 }
    }

    pub const fn constant(v: f64) -> Self {
        Jet::new(v, 0.0, 0.0, 0.0)
    }

    pub fn scale(self, k: f64) -> Self {
        Jet::new(self.v * k, self.d1 * k, self.d2 * k, self.d3 * k)
    }

    pub fn add(self, o: Jet) -> Self {
        Jet::new(self.v + o.v, self.d1 + o.d1, self.d2 + o.d2, self.d3 + o.d3)
    }

    /// Leibniz's rule up to the third derivative.
    pub fn mul(self, o: Jet) -> Self {
        Jet::new(
            self.v * o.v,
            self.d1 * o.v + self.v * o.d1,
            self.d2 * o.v + 2.0 * self.d1 * o.d1 + self.v * o.d2,
            self.d3 * o.v + 3.0 * (self.d2 * o.d1 + self.d1 * o.d2) + self.v * o.d3,
        )
    }

    /// `F(self(t))` given `F` and its first three derivatives at `self.v` (Faa di Bruno).
    pub fn compose(self, f0: f64, f1: f64, f2: f64, f3: f64) -> Self {
        let (d1, d2, d3) = (self.d1, self.d2, self.d3);
        Jet::new(
            f0,
            f1 * d1,
            f2 * d1 * d1 + f1 * d2,
            f3 * d1 * d1 * d1 + 3.0 * f2 * d1 * d2 + f1 * d3,
        )
    }

    /// `sin` and `cos` of this jet, given `sin(self.v)` and `cos(self.v)` (computed by the caller
    /// in whatever precise way it has).
    pub fn sin_cos_with(self, s: f64, c: f64) -> (Jet, Jet) {
        (self.compose(s, c, -s, -c), self.compose(c, -s, -c, s))
    }

    /// `atan(self)` with the value supplied by the caller (e.g. `phi_i + atan2` difference).
    pub fn atan_with(self, value: f64) -> Jet {
        let x = self.v;
        let w = 1.0 / (1.0 + x * x);
        self.compose(value, w, -2.0 * x * w * w, (6.0 * x * x - 2.0) * w * w * w)
    }
}
