//! Dual numbers (forward-mode automatic differentiation, one direction at a time): `a + b e` with `e^2 = 0`.
//! A model may implement [`CameraModel::project_dual`](super::CameraModel::project_dual), its projection written
//! once more over [`Dual`]; the generic tests then check its hand-written Jacobians against exact derivatives (no
//! step size), and models to come can take their Jacobians from it.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// A dual number: value `re`, derivative `eps` along the seeded direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual {
    /// The value.
    pub re: f64,
    /// The derivative.
    pub eps: f64,
}

impl Dual {
    /// A constant.
    pub const fn c(re: f64) -> Self {
        Dual { re, eps: 0.0 }
    }
    /// The variable differentiated along (derivative 1).
    pub const fn var(re: f64) -> Self {
        Dual { re, eps: 1.0 }
    }
    /// Square root (derivative infinite at 0).
    pub fn sqrt(self) -> Self {
        let s = self.re.sqrt();
        Dual { re: s, eps: self.eps / (2.0 * s) }
    }
    /// `atan2(self, x)`.
    pub fn atan2(self, x: Dual) -> Self {
        let d = self.re * self.re + x.re * x.re;
        Dual { re: self.re.atan2(x.re), eps: (x.re * self.eps - self.re * x.eps) / d }
    }
}

impl Add for Dual {
    type Output = Dual;
    fn add(self, o: Dual) -> Dual {
        Dual { re: self.re + o.re, eps: self.eps + o.eps }
    }
}

impl Sub for Dual {
    type Output = Dual;
    fn sub(self, o: Dual) -> Dual {
        Dual { re: self.re - o.re, eps: self.eps - o.eps }
    }
}

impl Mul for Dual {
    type Output = Dual;
    fn mul(self, o: Dual) -> Dual {
        Dual { re: self.re * o.re, eps: self.re * o.eps + self.eps * o.re }
    }
}

impl Div for Dual {
    type Output = Dual;
    fn div(self, o: Dual) -> Dual {
        Dual { re: self.re / o.re, eps: (self.eps * o.re - self.re * o.eps) / (o.re * o.re) }
    }
}

impl Neg for Dual {
    type Output = Dual;
    fn neg(self) -> Dual {
        Dual { re: -self.re, eps: -self.eps }
    }
}

impl Add<f64> for Dual {
    type Output = Dual;
    fn add(self, o: f64) -> Dual {
        Dual { re: self.re + o, eps: self.eps }
    }
}

impl Sub<f64> for Dual {
    type Output = Dual;
    fn sub(self, o: f64) -> Dual {
        Dual { re: self.re - o, eps: self.eps }
    }
}

impl Mul<f64> for Dual {
    type Output = Dual;
    fn mul(self, o: f64) -> Dual {
        Dual { re: self.re * o, eps: self.eps * o }
    }
}

impl Mul<Dual> for f64 {
    type Output = Dual;
    fn mul(self, o: Dual) -> Dual {
        o * self
    }
}

impl Add<Dual> for f64 {
    type Output = Dual;
    fn add(self, o: Dual) -> Dual {
        o + self
    }
}

impl Sub<Dual> for f64 {
    type Output = Dual;
    fn sub(self, o: Dual) -> Dual {
        Dual::c(self) - o
    }
}

/// The values of a slice of duals.
pub fn values(v: &[Dual]) -> Vec<f64> {
    v.iter().map(|d| d.re).collect()
}
