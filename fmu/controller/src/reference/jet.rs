//! Second-order jets in time: a value with its first and second time derivatives, propagated
//! exactly through the flatness map (docs/design.md §4: `eta_dot_ref`, `eta_ddot_ref` "exactly, for
//! example with a second-order dual-number/jet type").

use std::ops::{Add, Div, Mul, Neg, Sub};

/// `(f, f', f'')` with respect to time.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Jet {
    pub v: f64,
    pub d: f64,
    pub dd: f64,
}

impl Jet {
    pub const fn new(v: f64, d: f64, dd: f64) -> Self {
        Self { v, d, dd }
    }

    pub const fn constant(v: f64) -> Self {
        Self { v, d: 0.0, dd: 0.0 }
    }

    /// `g(f)` for a scalar function with `g(f.v) = g0`, `g'(f.v) = g1`, `g''(f.v) = g2`
    /// (chain rule to second order).
    fn chain(self, g0: f64, g1: f64, g2: f64) -> Self {
        Self {
            v: g0,
            d: g1 * self.d,
            dd: g2 * self.d * self.d + g1 * self.dd,
        }
    }

    pub fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        self.chain(s, 0.5 / s, -0.25 / (s * s * s))
    }

    pub fn recip(self) -> Self {
        let r = 1.0 / self.v;
        self.chain(r, -r * r, 2.0 * r * r * r)
    }

    /// `asin`, with the argument clamped into `[-1, 1]` against rounding (the derivatives are
    /// infinite at `+-1`, a vertical thrust axis, which the controllers keep far from).
    /// The value `asin(u)` of the clamped argument is computed by `asin` (the library's, or
    /// one the bound-aware design remembered at the same argument).
    pub fn asin_by(self, asin: impl FnOnce(f64) -> f64) -> Self {
        let u = self.v.clamp(-1.0, 1.0);
        let c2 = 1.0 - u * u;
        let c = c2.sqrt();
        self.chain(asin(u), 1.0 / c, u / (c2 * c))
    }

    /// `atan2(self, x)`, its value `atan2(y, x)` computed by `atan2` (as in [`Jet::asin_by`]).
    pub fn atan2_by(self, x: Self, atan2: impl FnOnce(f64, f64) -> f64) -> Self {
        let y = self;
        let r2 = x.v * x.v + y.v * y.v;
        // d/dt atan2(y, x) = (x y' - y x') / r2; the x'y' terms cancel in the numerator's derivative.
        let num = x.v * y.d - y.v * x.d;
        let num_d = x.v * y.dd - y.v * x.dd;
        let r2_d = 2.0 * (x.v * x.d + y.v * y.d);
        Self {
            v: atan2(y.v, x.v),
            d: num / r2,
            dd: (num_d * r2 - num * r2_d) / (r2 * r2),
        }
    }

    /// The per-axis quadratic drag law `-k |v| v` of docs/design.md §2 applied to a velocity jet. Its
    /// second derivative jumps where `v` changes sign (`|v| v` is only C^1 there).
    pub fn drag(self, k: f64) -> Self {
        let v = self.v;
        // sign(v), 0 at 0: the mean of the one-sided second derivatives there.
        let sign = if v > 0.0 {
            1.0
        } else if v < 0.0 {
            -1.0
        } else {
            0.0
        };
        self.chain(-k * v.abs() * v, -2.0 * k * v.abs(), -2.0 * k * sign)
    }
}

impl Add for Jet {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Self::new(self.v + o.v, self.d + o.d, self.dd + o.dd)
    }
}

impl Sub for Jet {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        Self::new(self.v - o.v, self.d - o.d, self.dd - o.dd)
    }
}

impl Neg for Jet {
    type Output = Self;
    fn neg(self) -> Self {
        Self::new(-self.v, -self.d, -self.dd)
    }
}

impl Mul for Jet {
    type Output = Self;
    fn mul(self, o: Self) -> Self {
        Self::new(
            self.v * o.v,
            self.d * o.v + self.v * o.d,
            self.dd * o.v + 2.0 * self.d * o.d + self.v * o.dd,
        )
    }
}

impl Mul<f64> for Jet {
    type Output = Self;
    fn mul(self, s: f64) -> Self {
        Self::new(self.v * s, self.d * s, self.dd * s)
    }
}

impl Div for Jet {
    type Output = Self;
    #[allow(clippy::suspicious_arithmetic_impl)] // a / b = a * (1/b), by the chain rule
    fn div(self, o: Self) -> Self {
        self * o.recip()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A jet of `f(t)` at `t0`, from a closure, by central differences (for checking only).
    fn fd(f: impl Fn(f64) -> f64, t0: f64) -> Jet {
        let h = 1e-4;
        Jet::new(
            f(t0),
            (f(t0 + h) - f(t0 - h)) / (2.0 * h),
            (f(t0 + h) - 2.0 * f(t0) + f(t0 - h)) / (h * h),
        )
    }

    fn close(a: Jet, b: Jet, tol: f64) {
        assert!((a.v - b.v).abs() < 1e-12, "{a:?} vs {b:?}");
        assert!((a.d - b.d).abs() < tol, "{a:?} vs {b:?}");
        assert!((a.dd - b.dd).abs() < tol, "{a:?} vs {b:?}");
    }

    #[test]
    fn operations_match_finite_differences() {
        let t0 = 0.3;
        // u(t) = 0.2 + 0.5 sin t, w(t) = 1.5 + t^2, with exact jets at t0.
        let u = |t: f64| 0.2 + 0.5 * t.sin();
        let w = |t: f64| 1.5 + t * t;
        let ju = Jet::new(u(t0), 0.5 * t0.cos(), -0.5 * t0.sin());
        let jw = Jet::new(w(t0), 2.0 * t0, 2.0);
        close(ju * jw, fd(|t| u(t) * w(t), t0), 1e-6);
        close(ju / jw, fd(|t| u(t) / w(t), t0), 1e-6);
        close(jw.sqrt(), fd(|t| w(t).sqrt(), t0), 1e-6);
        close(ju.asin_by(f64::asin), fd(|t| u(t).asin(), t0), 1e-6);
        close(
            ju.atan2_by(jw, f64::atan2),
            fd(|t| u(t).atan2(w(t)), t0),
            1e-6,
        );
        close(
            (-ju).atan2_by(-jw, f64::atan2),
            fd(|t| (-u(t)).atan2(-w(t)), t0),
            1e-6,
        );
        close(ju.drag(0.3), fd(|t| -0.3 * u(t).abs() * u(t), t0), 1e-6);
        close((-ju).drag(0.3), fd(|t| 0.3 * u(t).abs() * u(t), t0), 1e-6);
        close(ju + jw * 2.0 - ju, fd(|t| 2.0 * w(t), t0), 1e-6);
    }
}
