//! Robust losses on a corner's squared reprojection error `s = |r|^2` (pixels squared).
//!
//! ```text
//! squared:  rho(s) = s
//! Huber(d): rho(s) = s                      for s <= d^2,   2 d sqrt(s) - d^2  beyond
//! Cauchy(c): rho(s) = c^2 ln(1 + s / c^2)
//! ```
//! The solver minimises `1/2 sum rho(s)` by iteratively reweighted Gauss-Newton steps, the weight of a corner
//! being `rho'(s)` (Triggs et al., "Bundle adjustment, a modern synthesis", 2000, section 3.4).

use serde::{Deserialize, Serialize};

/// A loss on the squared reprojection error of a corner.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", content = "scale_px", rename_all = "lowercase")]
pub enum Loss {
    /// Plain least squares.
    Squared,
    /// Quadratic up to the scale (pixels), linear beyond.
    Huber(f64),
    /// Logarithmic beyond the scale (pixels): gross outliers have almost no influence.
    Cauchy(f64),
}

impl Loss {
    /// `(rho(s), rho'(s))`.
    pub fn eval(&self, s: f64) -> (f64, f64) {
        match *self {
            Loss::Squared => (s, 1.0),
            Loss::Huber(d) => {
                let d2 = d * d;
                if s <= d2 {
                    (s, 1.0)
                } else {
                    let r = s.sqrt();
                    (2.0 * d * r - d2, d / r)
                }
            }
            Loss::Cauchy(c) => {
                let c2 = c * c;
                (c2 * (s / c2).ln_1p(), 1.0 / (1.0 + s / c2))
            }
        }
    }

    /// Checks the scale.
    pub fn check(&self) -> crate::Result<()> {
        match *self {
            Loss::Squared => Ok(()),
            Loss::Huber(v) | Loss::Cauchy(v) if v.is_finite() && v > 0.0 => Ok(()),
            _ => Err(crate::Error::InvalidArgument(format!("robust loss {self:?}: the scale must be positive pixels"))),
        }
    }

    /// Name for reports.
    pub fn name(&self) -> String {
        match self {
            Loss::Squared => "squared".into(),
            Loss::Huber(d) => format!("huber({d} px)"),
            Loss::Cauchy(c) => format!("cauchy({c} px)"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn derivatives_match_differences() {
        for loss in [Loss::Squared, Loss::Huber(1.5), Loss::Cauchy(0.7)] {
            for s in [0.01, 0.5, 2.0, 9.0, 100.0] {
                let h = 1e-6 * s;
                let num = (loss.eval(s + h).0 - loss.eval(s - h).0) / (2.0 * h);
                assert!((num - loss.eval(s).1).abs() < 1e-6, "{loss:?} at {s}");
            }
        }
    }
}
