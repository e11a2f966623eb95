//! Camera models and their registry.
//!
//! Every model is one file headed by its formula and parameter order; [`MODELS`] is the one table of all models
//! (name, parameter names, description) that drives parsing, printing and dispatch. A [`Camera`] is a model, its
//! parameter vector (in registry order) and the image size.
//!
//! Conventions (see `docs/conventions.md`): camera frame x right, y down, z forward; the centre of the top-left
//! pixel is (0, 0). `project` maps a point in the camera frame to a pixel; `unproject` maps a pixel to a unit ray.

mod kannala_brandt;
mod pinhole_radtan;
mod pinhole_skew;

pub use kannala_brandt::KannalaBrandt;
pub use pinhole_radtan::PinholeRadtan;
pub use pinhole_skew::PinholeSkew;

use nalgebra::{Matrix2x3, Matrix2xX, Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// The kinds of camera model rigcal knows. Extend by adding one file and one row to [`MODELS`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModelKind {
    /// Pinhole with two radial coefficients k1 k2 (Zhang 1998; seed 001 eq. 3.4).
    PinholeK1k2,
    /// Pinhole with OpenCV radial-tangential distortion, 4 coefficients (k1 k2 p1 p2).
    PinholeRadtan4,
    /// Pinhole with OpenCV radial-tangential distortion, 5 coefficients (k1 k2 p1 p2 k3; ROS `plumb_bob`).
    PinholeRadtan5,
    /// Pinhole with OpenCV's rational distortion, 8 coefficients (k1 k2 p1 p2 k3 k4 k5 k6).
    PinholeRational8,
    /// Pinhole with a skew between the image axes and radial distortion k1 k2: Zhang 1998's full model.
    PinholeK1k2Skew,
    /// Kannala-Brandt fisheye, 4 coefficients (OpenCV `cv::fisheye`, Kalibr `equidistant`).
    KannalaBrandt,
}

/// One row of the model registry.
#[derive(Debug)]
pub struct ModelInfo {
    /// The model.
    pub kind: ModelKind,
    /// Its name in files and on the command line.
    pub name: &'static str,
    /// Parameter names, in the order of the parameter vector.
    pub params: &'static [&'static str],
    /// One line for humans.
    pub description: &'static str,
}

/// The registry: every camera model, its name and its parameters in order.
pub const MODELS: &[ModelInfo] = &[
    ModelInfo {
        kind: ModelKind::PinholeK1k2,
        name: "pinhole-k1k2",
        params: &["fx", "fy", "cx", "cy", "k1", "k2"],
        description: "pinhole, radial distortion k1 k2 (Zhang 1998)",
    },
    ModelInfo {
        kind: ModelKind::PinholeRadtan4,
        name: "pinhole-radtan4",
        params: &["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"],
        description: "pinhole, OpenCV radial-tangential distortion with 4 coefficients",
    },
    ModelInfo {
        kind: ModelKind::PinholeRadtan5,
        name: "pinhole-radtan5",
        params: &["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"],
        description: "pinhole, OpenCV radial-tangential distortion with 5 coefficients (ROS plumb_bob)",
    },
    ModelInfo {
        kind: ModelKind::PinholeRational8,
        name: "pinhole-rational8",
        params: &["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"],
        description: "pinhole, OpenCV rational distortion with 8 coefficients",
    },
    ModelInfo {
        kind: ModelKind::PinholeK1k2Skew,
        name: "pinhole-k1k2-skew",
        params: &["fx", "fy", "cx", "cy", "skew", "k1", "k2"],
        description: "pinhole with axis skew (u = fx xd + skew yd + cx), radial k1 k2 (Zhang 1998's model)",
    },
    ModelInfo {
        kind: ModelKind::KannalaBrandt,
        name: "kannala-brandt",
        params: &["fx", "fy", "cx", "cy", "k1", "k2", "k3", "k4"],
        description: "fisheye, Kannala-Brandt equidistant with 4 coefficients (OpenCV fisheye, Kalibr equidistant)",
    },
];

impl ModelKind {
    /// The registry row of this model.
    pub fn info(self) -> &'static ModelInfo {
        // Every variant has exactly one row; the registry test checks it.
        MODELS.iter().find(|m| m.kind == self).unwrap_or(&MODELS[0])
    }
    /// The model's name in files and on the command line.
    pub fn name(self) -> &'static str {
        self.info().name
    }
    /// Parameter names in order.
    pub fn param_names(self) -> &'static [&'static str] {
        self.info().params
    }
    /// Number of parameters.
    pub fn num_params(self) -> usize {
        self.info().params.len()
    }
    /// Looks a model up by name.
    pub fn from_name(name: &str) -> Result<Self> {
        MODELS.iter().find(|m| m.name == name).map(|m| m.kind).ok_or_else(|| Error::UnknownModel {
            name: name.to_string(),
            known: MODELS.iter().map(|m| m.name).collect::<Vec<_>>().join(", "),
        })
    }
    /// The implementation of this model.
    pub fn model(self) -> &'static dyn CameraModel {
        match self {
            ModelKind::PinholeK1k2 => &PinholeRadtan::K1K2,
            ModelKind::PinholeRadtan4 => &PinholeRadtan::RADTAN4,
            ModelKind::PinholeRadtan5 => &PinholeRadtan::RADTAN5,
            ModelKind::PinholeRational8 => &PinholeRadtan::RATIONAL8,
            ModelKind::KannalaBrandt => &KannalaBrandt,
            ModelKind::PinholeK1k2Skew => &PinholeSkew::K1K2,
        }
    }
}

/// Optional outputs of [`CameraModel::project`]: the Jacobians of the pixel.
#[derive(Clone, Debug)]
pub struct ProjectJacobians {
    /// d pixel / d point_in_cam (2x3).
    pub d_point: Matrix2x3<f64>,
    /// d pixel / d params (2 x number of parameters), columns in registry order.
    pub d_params: Matrix2xX<f64>,
}

/// What every camera model provides. `params` is in the registry's order.
pub trait CameraModel: Sync {
    /// Projects a point in the camera frame to a pixel; `None` outside the model's valid domain (behind the camera,
    /// or beyond the radius where the distortion stops being one-to-one). Fills `jac` when given.
    fn project(
        &self,
        params: &[f64],
        point_in_cam: &Vector3<f64>,
        jac: Option<&mut ProjectJacobians>,
    ) -> Option<Vector2<f64>>;
    /// The unit ray in the camera frame that projects to `pixel`; `None` where the model has no inverse.
    fn unproject(&self, params: &[f64], pixel: &Vector2<f64>) -> Option<Vector3<f64>>;
}

/// A camera: a model, its parameters and its image size.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    /// The model.
    pub model: ModelKind,
    /// Parameters in the model's registry order.
    pub params: Vec<f64>,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

impl Camera {
    /// Builds a camera, checking the parameter count.
    pub fn new(model: ModelKind, params: Vec<f64>, width: u32, height: u32) -> Result<Self> {
        if params.len() != model.num_params() {
            return Err(Error::ParamCount { model: model.name(), expected: model.num_params(), got: params.len() });
        }
        if let Some(bad) = params.iter().position(|p| !p.is_finite()) {
            return Err(Error::InvalidParam { name: model.param_names()[bad].to_string(), value: params[bad] });
        }
        Ok(Self { model, params, width, height })
    }
    /// Projects a point in the camera frame.
    pub fn project(&self, point_in_cam: &Vector3<f64>) -> Option<Vector2<f64>> {
        self.model.model().project(&self.params, point_in_cam, None)
    }
    /// Projects with Jacobians.
    pub fn project_with_jacobians(&self, point_in_cam: &Vector3<f64>) -> Option<(Vector2<f64>, ProjectJacobians)> {
        let mut jac = ProjectJacobians { d_point: Matrix2x3::zeros(), d_params: Matrix2xX::zeros(self.params.len()) };
        let px = self.model.model().project(&self.params, point_in_cam, Some(&mut jac))?;
        Some((px, jac))
    }
    /// Unprojects a pixel to a unit ray.
    pub fn unproject(&self, pixel: &Vector2<f64>) -> Option<Vector3<f64>> {
        self.model.model().unproject(&self.params, pixel)
    }
    /// The named parameter, if the model has it.
    pub fn param(&self, name: &str) -> Option<f64> {
        self.model.param_names().iter().position(|n| *n == name).map(|i| self.params[i])
    }
    /// Whether a pixel lies inside the image (pixel centres from 0 to W-1; the image edge is at -0.5 and W-0.5).
    pub fn contains(&self, pixel: &Vector2<f64>) -> bool {
        pixel.x >= -0.5 && pixel.y >= -0.5 && pixel.x <= self.width as f64 - 0.5 && pixel.y <= self.height as f64 - 0.5
    }
}

#[cfg(test)]
mod tests;
