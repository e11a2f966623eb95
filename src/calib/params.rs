//! Which camera parameters the solver moves: fixed parameters, the aspect-ratio tie, and the linear map from the
//! free parameters to the model's full parameter vector.
//!
//! ```text
//! params = params_0 + M delta        (M: n_model x n_free; a column per free parameter)
//! ```
//! A free parameter's column is its unit vector; with the aspect ratio tied (`fy = a fx`), the column of `fx` also
//! has `a` in the row of `fy`, and `fy` has no column. Fixed parameters have no column: they keep their value.

use nalgebra::DMatrix;

use crate::camera::ModelKind;
use crate::error::{Error, Result};

/// A parameter held fixed: at the given value, or (without one) at its starting value (see
/// [`super::CalibOptions::fixed`]).
#[derive(Clone, Debug, PartialEq)]
pub struct FixedParam {
    /// The registry name of the parameter (`cx`, `k3`, `skew`, ...).
    pub name: String,
    /// Its value, or `None` for the default start.
    pub value: Option<f64>,
}

impl FixedParam {
    /// Fixed at its default start.
    pub fn new(name: &str) -> Self {
        FixedParam { name: name.to_string(), value: None }
    }
    /// Fixed at `value`.
    pub fn at(name: &str, value: f64) -> Self {
        FixedParam { name: name.to_string(), value: Some(value) }
    }
}

/// The layout of the free parameters.
#[derive(Clone, Debug)]
pub struct ParamLayout {
    /// Whether each model parameter is held (fixed, or tied to another).
    pub held: Vec<bool>,
    /// Whether each model parameter is fixed by the user (not merely tied).
    pub fixed: Vec<bool>,
    /// `fy = ratio * fx` when the aspect ratio is tied: (index of fy, index of fx, ratio).
    pub tie: Option<(usize, usize, f64)>,
    /// `d params / d free` (model parameters x free parameters).
    pub map: DMatrix<f64>,
}

/// Index of a named parameter of a model.
pub fn param_index(model: ModelKind, name: &str) -> Result<usize> {
    model.param_names().iter().position(|n| *n == name).ok_or_else(|| Error::UnknownParam {
        name: name.to_string(),
        model: model.name(),
        known: model.param_names().join(" "),
    })
}

impl ParamLayout {
    /// The layout for `model` with these parameters fixed and, when `aspect` is given, `fy / fx` fixed to it.
    pub fn new(model: ModelKind, fixed: &[FixedParam], aspect: Option<f64>) -> Result<Self> {
        Self::named(model.name(), model.param_names(), fixed, aspect)
    }

    /// The layout of a parameter vector named `names` (a registry model's, or one behind a housing:
    /// `camera::flat_port`), `model` naming it in errors.
    pub fn named(model: &'static str, names: &[&str], fixed: &[FixedParam], aspect: Option<f64>) -> Result<Self> {
        let n = names.len();
        let index = |name: &str| {
            names.iter().position(|n| *n == name).ok_or_else(|| Error::UnknownParam {
                name: name.to_string(),
                model,
                known: names.join(" "),
            })
        };
        let mut fixed_mask = vec![false; n];
        for f in fixed {
            fixed_mask[index(&f.name)?] = true;
        }
        let mut held = fixed_mask.clone();
        let mut tie = None;
        if let Some(a) = aspect {
            if !(a.is_finite() && a > 0.0) {
                return Err(Error::InvalidArgument(format!("aspect ratio fy/fx = {a} must be a positive number")));
            }
            let (ix, iy) = (index("fx")?, index("fy")?);
            if fixed_mask[iy] && !fixed_mask[ix] {
                return Err(Error::InvalidArgument(
                    "with a fixed aspect ratio, fix fx rather than fy (fy follows fx)".into(),
                ));
            }
            held[iy] = true;
            tie = Some((iy, ix, a));
        }
        let free: Vec<usize> = (0..n).filter(|&i| !held[i]).collect();
        let mut map = DMatrix::zeros(n, free.len());
        for (col, &i) in free.iter().enumerate() {
            map[(i, col)] = 1.0;
            if let Some((iy, ix, a)) = tie {
                if i == ix {
                    map[(iy, col)] = a;
                }
            }
        }
        Ok(ParamLayout { held, fixed: fixed_mask, tie, map })
    }

    /// Number of free parameters.
    pub fn num_free(&self) -> usize {
        self.map.ncols()
    }
}
