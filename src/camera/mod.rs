//! Camera models and their registry.
//!
//! Every model is one file headed by its formula and parameter order, and one row of [`MODELS`]: the row is the
//! single source of truth for a model (implementation, name, parameter names, description, example parameters
//! for the generic tests, start-up hooks, whether it is central, an optional fast `f32` path for maps). A
//! [`ModelKind`] is a copyable handle to a row; a [`Camera`] is a model, its parameter vector (in registry order)
//! and the image size.
//!
//! Adding a model: write its file (formula, parameter order, valid domain, reference; `project` with analytic
//! Jacobians, `unproject`), add the `mod` line and its row below. The generic tests (`src/camera/tests.rs`) loop
//! over the registry and fail for a row without examples.
//!
//! Conventions (see `docs/conventions.md`): camera frame x right, y down, z forward; the centre of the top-left
//! pixel is (0, 0). `project` maps a point in the camera frame to a pixel; `unproject` maps a pixel to a [`Ray`]
//! (origin and unit direction; the origin is zero for a central model).

pub mod dome_port;
mod double_sphere;
pub mod dual;
mod equiangular;
mod eucm;
mod fast;
mod fit;
pub mod flat_port;
mod fov;
pub mod housing;
mod kannala_brandt;
mod mei;
mod param_map;
mod pinhole_radtan;
mod pinhole_skew;
pub mod scaramuzza;

pub use dome_port::{DomePort, DomePortModel};
pub use double_sphere::DoubleSphere;
pub use equiangular::Equiangular;
pub use eucm::Eucm;
pub use fast::FastProjection;
pub use fit::{fit_model, ModelFit};
pub use flat_port::FlatPortModel;
pub use fov::Fov;
pub use kannala_brandt::KannalaBrandt;
pub use mei::Mei;
pub use param_map::ParamMap;
pub use pinhole_radtan::PinholeRadtan;
pub use pinhole_skew::PinholeSkew;
pub use scaramuzza::Scaramuzza;

use std::fmt;
use std::hash::{Hash, Hasher};

use nalgebra::{Matrix2x3, Matrix2xX, Vector2, Vector3};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::error::{Error, Result};

/// The registry: every camera model, one row each.
pub const MODELS: &[ModelInfo] = &[
    ModelInfo {
        name: "pinhole-k1k2",
        params: &["fx", "fy", "cx", "cy", "k1", "k2"],
        description: "pinhole, radial distortion k1 k2 (Zhang 1998)",
        model: &PinholeRadtan::K1K2,
        central: true,
        examples: &[ModelExample { params: &[832.5, 832.53, 303.96, 206.59, -0.228, 0.19], width: 640, height: 480 }],
        start: pinhole_start::<6>,
        alternative_starts: no_alternative_starts,
        pinhole: pinhole_of_first_four,
        linear_start: &["k1", "k2"],
        fast_f32: Some(PinholeRadtan::fast_k1k2),
        check: None,
    },
    ModelInfo {
        name: "pinhole-radtan4",
        params: &["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"],
        description: "pinhole, OpenCV radial-tangential distortion with 4 coefficients",
        model: &PinholeRadtan::RADTAN4,
        central: true,
        examples: &[ModelExample {
            params: &[500.0, 505.0, 320.0, 240.0, -0.2, 0.05, 0.001, -0.002],
            width: 640,
            height: 480,
        }],
        start: pinhole_start::<8>,
        alternative_starts: no_alternative_starts,
        pinhole: pinhole_of_first_four,
        linear_start: &["k1", "k2"],
        fast_f32: Some(PinholeRadtan::fast_radtan4),
        check: None,
    },
    ModelInfo {
        name: "pinhole-radtan5",
        params: &["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"],
        description: "pinhole, OpenCV radial-tangential distortion with 5 coefficients (ROS plumb_bob)",
        model: &PinholeRadtan::RADTAN5,
        central: true,
        examples: &[ModelExample {
            params: &[536.07, 536.01, 342.37, 235.53, -0.2651, -0.0466, 0.00183, -0.00031, 0.2522],
            width: 640,
            height: 480,
        }],
        start: pinhole_start::<9>,
        alternative_starts: no_alternative_starts,
        pinhole: pinhole_of_first_four,
        linear_start: &["k1", "k2"],
        fast_f32: Some(PinholeRadtan::fast_radtan5),
        check: None,
    },
    ModelInfo {
        name: "pinhole-rational8",
        params: &["fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"],
        description: "pinhole, OpenCV rational distortion with 8 coefficients",
        model: &PinholeRadtan::RATIONAL8,
        central: true,
        examples: &[ModelExample {
            params: &[600.0, 600.0, 320.0, 240.0, 0.1, -0.05, 0.001, 0.0005, 0.01, 0.2, -0.02, 0.01],
            width: 640,
            height: 480,
        }],
        start: pinhole_start::<12>,
        alternative_starts: no_alternative_starts,
        pinhole: pinhole_of_first_four,
        linear_start: &["k1", "k2"],
        fast_f32: Some(PinholeRadtan::fast_rational8),
        check: None,
    },
    ModelInfo {
        name: "pinhole-k1k2-skew",
        params: &["fx", "fy", "cx", "cy", "skew", "k1", "k2"],
        description: "pinhole with axis skew (u = fx xd + skew yd + cx), radial k1 k2 (Zhang 1998's model)",
        model: &PinholeSkew::K1K2,
        central: true,
        examples: &[ModelExample {
            params: &[832.5, 832.53, 303.96, 206.59, 3.2045, -0.228, 0.19],
            width: 640,
            height: 480,
        }],
        start: PinholeSkew::start_k1k2,
        alternative_starts: no_alternative_starts,
        pinhole: PinholeSkew::pinhole,
        linear_start: &["k1", "k2"],
        fast_f32: None,
        check: None,
    },
    ModelInfo {
        name: "kannala-brandt",
        params: &["fx", "fy", "cx", "cy", "k1", "k2", "k3", "k4"],
        description: "fisheye, Kannala-Brandt equidistant with 4 coefficients (OpenCV fisheye, Kalibr equidistant)",
        model: &KannalaBrandt,
        central: true,
        examples: &[
            ModelExample {
                params: &[300.0, 301.0, 320.5, 239.0, 0.05, -0.01, 0.002, -0.0005],
                width: 640,
                height: 480,
            },
            ModelExample {
                params: &[290.1, 289.3, 400.0, 274.1, -0.0321, -0.0181, 0.0011, 0.0013],
                width: 800,
                height: 503,
            },
        ],
        start: pinhole_start::<8>,
        alternative_starts: no_alternative_starts,
        pinhole: pinhole_of_first_four,
        linear_start: &["k1", "k2"],
        fast_f32: Some(KannalaBrandt::fast_f32),
        check: None,
    },
    ModelInfo {
        name: "double-sphere",
        params: &["fx", "fy", "cx", "cy", "xi", "alpha"],
        description: "double sphere, wide-angle and fisheye lenses (Usenko, Demmel, Cremers 2018)",
        model: &DoubleSphere,
        central: true,
        examples: &[
            ModelExample { params: &[156.82, 156.75, 254.93, 256.9, -0.175, 0.5907], width: 512, height: 512 },
            ModelExample { params: &[380.0, 381.0, 320.0, 240.0, 0.2, 0.4], width: 640, height: 480 },
        ],
        start: DoubleSphere::start,
        alternative_starts: DoubleSphere::alternative_starts,
        pinhole: DoubleSphere::pinhole,
        linear_start: &[],
        fast_f32: None,
        check: Some(DoubleSphere::check),
    },
    ModelInfo {
        name: "eucm",
        params: &["fx", "fy", "cx", "cy", "alpha", "beta"],
        description: "extended unified model EUCM, wide-angle and fisheye lenses (Khomutenko, Garcia, Martinet 2016)",
        model: &Eucm,
        central: true,
        examples: &[
            ModelExample { params: &[380.0, 381.0, 320.0, 240.0, 0.63, 1.1], width: 640, height: 480 },
            ModelExample { params: &[300.0, 301.0, 320.0, 240.0, 0.3, 0.9], width: 640, height: 480 },
        ],
        start: Eucm::start,
        alternative_starts: no_alternative_starts,
        pinhole: pinhole_of_first_four,
        linear_start: &[],
        fast_f32: None,
        check: Some(Eucm::check),
    },
    ModelInfo {
        name: "mei",
        params: &["xi", "fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"],
        description: "Mei unified omnidirectional, radial-tangential distortion (OpenCV omnidir, Kalibr omni-radtan)",
        model: &Mei,
        central: true,
        examples: &[
            // The ros-fisheye-8x6 lens as Mei fits it.
            ModelExample {
                params: &[0.9065, 553.27, 551.49, 400.36, 268.81, -0.4714, 0.1611, 0.0049, -0.00077],
                width: 800,
                height: 503,
            },
            ModelExample {
                params: &[1.6, 754.0, 752.0, 400.0, 274.0, -0.05, 0.01, 0.0005, -0.0003],
                width: 800,
                height: 503,
            },
        ],
        start: Mei::start,
        alternative_starts: Mei::alternative_starts,
        pinhole: Mei::pinhole,
        linear_start: &[],
        fast_f32: None,
        check: Some(Mei::check),
    },
    ModelInfo {
        name: "fov",
        params: &["fx", "fy", "cx", "cy", "omega"],
        description:
            "FOV, one-parameter fisheye r_d = atan(2 r tan(omega/2)) / omega (Devernay, Faugeras 2001; Kalibr fov)",
        model: &Fov,
        central: true,
        examples: &[
            // A wide lens (the image corners at about 77 degrees), a near-pinhole one (the series branches) and a
            // strongly compressed one.
            ModelExample { params: &[262.3, 261.8, 322.1, 238.4, 0.92], width: 640, height: 480 },
            ModelExample { params: &[500.0, 502.0, 318.2, 241.7, 1e-3], width: 640, height: 480 },
            ModelExample { params: &[520.0, 519.0, 321.0, 239.2, 2.0], width: 640, height: 480 },
        ],
        start: Fov::start,
        alternative_starts: no_alternative_starts,
        pinhole: Fov::pinhole,
        linear_start: &[],
        fast_f32: None,
        check: Some(Fov::check),
    },
    ModelInfo {
        name: "equiangular",
        params: &["fx", "fy", "cx", "cy"],
        description: "equiangular, u = cx + fx atan(X/Z), v = cy + fy atan(Y/Z), pixels per radian (seed 003 eq. 3)",
        model: &Equiangular,
        central: true,
        examples: &[
            // 100 degrees across the width; 170 degrees across it (corners near the 90-degree limit).
            ModelExample { params: &[366.7, 366.0, 320.3, 239.1], width: 640, height: 480 },
            ModelExample { params: &[215.7, 214.0, 319.1, 240.6], width: 640, height: 480 },
        ],
        start: pinhole_start::<4>,
        alternative_starts: no_alternative_starts,
        pinhole: pinhole_of_first_four,
        linear_start: &[],
        fast_f32: None,
        check: None,
    },
    ModelInfo {
        name: "scaramuzza",
        params: &["cx", "cy", "c", "e", "a0", "k2", "k3", "k4"],
        description:
            "Scaramuzza / OCamCalib polynomial f(rho) = a0 (1 + k2 s^2 + k3 s^3 + k4 s^4), s = rho / a0, affine c e",
        model: &Scaramuzza,
        central: true,
        examples: &[
            // The fish_1 lens as py-OCamCalib fits it and a wide-angle lens.
            ModelExample {
                params: &[543.99, 377.65, 1.0033, 0.00015, 337.72, -0.4133, 0.1574, -0.1159],
                width: 1032,
                height: 778,
            },
            ModelExample { params: &[322.1, 238.4, 0.998, -0.0004, 250.0, -0.2, 0.02, -0.01], width: 640, height: 480 },
        ],
        start: Scaramuzza::start,
        alternative_starts: no_alternative_starts,
        pinhole: Scaramuzza::pinhole,
        linear_start: &[],
        fast_f32: None,
        check: Some(Scaramuzza::check),
    },
];

/// The pinhole part of a first estimate (Zhang's closed form): focal lengths, principal point, skew (pixels).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PinholeStart {
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
    /// Principal point, column.
    pub cx: f64,
    /// Principal point, row.
    pub cy: f64,
    /// Skew between the image axes (`u = fx x + skew y + cx`), pixels.
    pub skew: f64,
}

/// Example parameters of a model, for the generic tests (and documentation): a plausible camera of that model.
#[derive(Clone, Copy, Debug)]
pub struct ModelExample {
    /// Parameters in registry order.
    pub params: &'static [f64],
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
}

/// Builds a model's fast `f32` map projection for a parameter vector (`None` when these parameters have none).
pub type FastF32Fn = fn(&[f64]) -> Option<Box<dyn FastProjection>>;

/// Checks a parameter vector (registry order) against the model's ranges: the index of the first parameter out
/// of range and its allowed range in words (`"[0, 1]"`, `">= 0"`), or `None` when every parameter is allowed.
/// The image size `(width, height)` is given for checks over the image (Scaramuzza's polynomial must stay
/// monotonic out to every image corner).
pub type ParamCheckFn = fn(&[f64], (u32, u32)) -> Option<(usize, &'static str)>;

/// One row of the model registry: everything about one model.
pub struct ModelInfo {
    /// Its name in files and on the command line.
    pub name: &'static str,
    /// Parameter names, in the order of the parameter vector.
    pub params: &'static [&'static str],
    /// One line for humans.
    pub description: &'static str,
    /// The implementation.
    pub model: &'static dyn CameraModel,
    /// Whether every ray passes through the camera's origin (then [`Ray::origin`] is zero).
    pub central: bool,
    /// Example parameters for the generic tests (at least one; the tests fail otherwise).
    pub examples: &'static [ModelExample],
    /// The model's full parameter vector from a pinhole start (distortion and other parameters at their neutral
    /// values); None when the model cannot start from a pinhole estimate.
    pub start: fn(&PinholeStart) -> Option<Vec<f64>>,
    /// Further starts from the same pinhole, for a model whose calibration cost can have more than one valley
    /// around the `start` (double sphere: `xi` of either sign); the mono solver solves from each as well and keeps
    /// the lowest. Each has the `start`'s pinhole. Empty for most models.
    pub alternative_starts: fn(&PinholeStart) -> Vec<Vec<f64>>,
    /// The pinhole approximation of a parameter vector near the image centre (for board poses from homographies).
    pub pinhole: fn(&[f64]) -> PinholeStart,
    /// Parameters given Zhang's linear start (k1 k2) after the closed form; may be empty.
    pub linear_start: &'static [&'static str],
    /// The optional fast `f32` projection for undistortion and rectification maps.
    pub fast_f32: Option<FastF32Fn>,
    /// The optional check of a parameter vector's ranges, run by [`Camera::new`] (so also when a calibration file
    /// is read): `None` when every finite value is allowed.
    pub check: Option<ParamCheckFn>,
}

impl ModelInfo {
    /// The handle of this row.
    pub fn kind(&'static self) -> ModelKind {
        ModelKind(self)
    }
}

impl fmt::Debug for ModelInfo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ModelInfo")
            .field("name", &self.name)
            .field("params", &self.params)
            .field("central", &self.central)
            .finish_non_exhaustive()
    }
}

/// `fx fy cx cy` from the start, the other `N - 4` parameters zero (the pinhole models without skew and
/// Kannala-Brandt, whose neutral distortion is zero).
fn pinhole_start<const N: usize>(s: &PinholeStart) -> Option<Vec<f64>> {
    let mut p = vec![0.0; N];
    p[..4].copy_from_slice(&[s.fx, s.fy, s.cx, s.cy]);
    Some(p)
}

/// No further starts (the registry's `alternative_starts` of most models).
pub fn no_alternative_starts(_: &PinholeStart) -> Vec<Vec<f64>> {
    Vec::new()
}

/// The pinhole of a model whose parameters start with `fx fy cx cy` and whose projection near the centre is that
/// pinhole without skew.
fn pinhole_of_first_four(p: &[f64]) -> PinholeStart {
    PinholeStart { fx: p[0], fy: p[1], cx: p[2], cy: p[3], skew: 0.0 }
}

/// A camera model: a handle to its row of the registry [`MODELS`]. Serialised as its name (`pinhole-radtan5`,
/// ...); compared by name (names are unique, the registry test checks it).
#[derive(Clone, Copy)]
pub struct ModelKind(&'static ModelInfo);

/// The models by their former enum names, for code that names a model.
#[allow(non_upper_case_globals)]
impl ModelKind {
    /// Pinhole with two radial coefficients k1 k2 (Zhang 1998; seed 001 eq. 3.4).
    pub const PinholeK1k2: ModelKind = ModelKind::named("pinhole-k1k2");
    /// Pinhole with OpenCV radial-tangential distortion, 4 coefficients (k1 k2 p1 p2).
    pub const PinholeRadtan4: ModelKind = ModelKind::named("pinhole-radtan4");
    /// Pinhole with OpenCV radial-tangential distortion, 5 coefficients (k1 k2 p1 p2 k3; ROS `plumb_bob`).
    pub const PinholeRadtan5: ModelKind = ModelKind::named("pinhole-radtan5");
    /// Pinhole with OpenCV's rational distortion, 8 coefficients (k1 k2 p1 p2 k3 k4 k5 k6).
    pub const PinholeRational8: ModelKind = ModelKind::named("pinhole-rational8");
    /// Pinhole with a skew between the image axes and radial distortion k1 k2: Zhang 1998's full model.
    pub const PinholeK1k2Skew: ModelKind = ModelKind::named("pinhole-k1k2-skew");
    /// Kannala-Brandt fisheye, 4 coefficients (OpenCV `cv::fisheye`, Kalibr `equidistant`).
    pub const KannalaBrandt: ModelKind = ModelKind::named("kannala-brandt");
    /// Scaramuzza's polynomial model (OCamCalib).
    pub const Scaramuzza: ModelKind = ModelKind::named("scaramuzza");
    /// The equiangular pixel model (seed 003, eq. 3).
    pub const Equiangular: ModelKind = ModelKind::named("equiangular");
}

/// Whether two strings are equal (usable in constants).
const fn same(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

impl ModelKind {
    /// The model of the registry row named `name`, for constants: a name without a row does not compile where
    /// the constant is used (the registry test uses every constant).
    const fn named(name: &str) -> ModelKind {
        let mut i = 0;
        while i < MODELS.len() {
            if same(MODELS[i].name, name) {
                return ModelKind(&MODELS[i]);
            }
            i += 1;
        }
        panic!("no registry row of that name")
    }
    /// Every model of the registry, in registry order.
    pub fn all() -> impl Iterator<Item = ModelKind> {
        MODELS.iter().map(ModelInfo::kind)
    }
    /// The registry row of this model.
    pub fn info(self) -> &'static ModelInfo {
        self.0
    }
    /// The model's name in files and on the command line.
    pub fn name(self) -> &'static str {
        self.0.name
    }
    /// Parameter names in order.
    pub fn param_names(self) -> &'static [&'static str] {
        self.0.params
    }
    /// Number of parameters.
    pub fn num_params(self) -> usize {
        self.0.params.len()
    }
    /// Whether the model is central (every ray passes through the camera's origin).
    pub fn is_central(self) -> bool {
        self.0.central
    }
    /// The full parameter vector from a pinhole start; `None` when the model cannot start from one.
    pub fn start(self, s: &PinholeStart) -> Option<Vec<f64>> {
        (self.0.start)(s)
    }
    /// Further starts from a pinhole for the mono solver to try (see [`ModelInfo::alternative_starts`]).
    pub fn alternative_starts(self, s: &PinholeStart) -> Vec<Vec<f64>> {
        (self.0.alternative_starts)(s)
    }
    /// The pinhole approximation of `params` near the image centre.
    pub fn pinhole(self, params: &[f64]) -> PinholeStart {
        (self.0.pinhole)(params)
    }
    /// The parameters given Zhang's linear start after the closed form (may be empty).
    pub fn linear_start(self) -> &'static [&'static str] {
        self.0.linear_start
    }
    /// Looks a model up by name.
    pub fn from_name(name: &str) -> Result<Self> {
        MODELS.iter().find(|m| m.name == name).map(ModelInfo::kind).ok_or_else(|| Error::UnknownModel {
            name: name.to_string(),
            known: MODELS.iter().map(|m| m.name).collect::<Vec<_>>().join(", "),
        })
    }
    /// The implementation of this model.
    pub fn model(self) -> &'static dyn CameraModel {
        self.0.model
    }
}

impl PartialEq for ModelKind {
    fn eq(&self, other: &Self) -> bool {
        self.0.name == other.0.name
    }
}

impl Eq for ModelKind {}

impl Hash for ModelKind {
    fn hash<H: Hasher>(&self, state: &mut H) {
        self.0.name.hash(state);
    }
}

impl fmt::Debug for ModelKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "ModelKind({})", self.0.name)
    }
}

impl fmt::Display for ModelKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.0.name)
    }
}

impl Serialize for ModelKind {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(self.0.name)
    }
}

impl<'de> Deserialize<'de> for ModelKind {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        ModelKind::from_name(&name).map_err(serde::de::Error::custom)
    }
}

/// A pixel's ray: the points `origin + t direction`, `t > 0`, in the camera frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Where the ray starts (zero for a central model).
    pub origin: Vector3<f64>,
    /// Unit direction.
    pub direction: Vector3<f64>,
}

impl Ray {
    /// A ray from the camera's origin (central models).
    #[inline]
    pub fn central(direction: Vector3<f64>) -> Self {
        Ray { origin: Vector3::zeros(), direction }
    }
    /// The point at distance `t` along the ray (the direction is unit).
    #[inline]
    pub fn at(&self, t: f64) -> Vector3<f64> {
        self.origin + self.direction * t
    }
    /// The point of the ray whose `z` coordinate is `z` (non-finite when the ray is parallel to that plane).
    #[inline]
    pub fn at_z(&self, z: f64) -> Vector3<f64> {
        self.at((z - self.origin.z) / self.direction.z)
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
    /// The ray in the camera frame whose points project to `pixel` (unit direction; origin zero for a central
    /// model); `None` where the model has no inverse.
    fn unproject(&self, params: &[f64], pixel: &Vector2<f64>) -> Option<Ray>;
    /// The projection over dual numbers (forward-mode derivatives), where the model provides one: `None` by
    /// default, and outside the valid domain of [`CameraModel::project`] (decided on the values). The generic
    /// tests check the analytic Jacobians against it.
    fn project_dual(&self, _params: &[dual::Dual], _point_in_cam: &[dual::Dual; 3]) -> Option<[dual::Dual; 2]> {
        None
    }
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
    /// Builds a camera, checking the parameter count, that every parameter is finite and the model's ranges.
    pub fn new(model: ModelKind, params: Vec<f64>, width: u32, height: u32) -> Result<Self> {
        if params.len() != model.num_params() {
            return Err(Error::ParamCount { model: model.name(), expected: model.num_params(), got: params.len() });
        }
        if let Some(bad) = params.iter().position(|p| !p.is_finite()) {
            return Err(Error::InvalidParam { name: model.param_names()[bad].to_string(), value: params[bad] });
        }
        if let Some((bad, range)) = model.info().check.and_then(|check| check(&params, (width, height))) {
            return Err(Error::ParamOutOfRange {
                model: model.name(),
                name: model.param_names()[bad],
                value: params[bad],
                range,
            });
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
    /// Unprojects a pixel to its ray (unit direction; origin zero for a central model).
    pub fn unproject(&self, pixel: &Vector2<f64>) -> Option<Ray> {
        self.model.model().unproject(&self.params, pixel)
    }
    /// Whether the camera's model is central (every ray passes through the origin).
    pub fn is_central(&self) -> bool {
        self.model.is_central()
    }
    /// The model's fast `f32` projection for maps, if its row has one for these parameters.
    pub fn fast_f32(&self) -> Option<Box<dyn FastProjection>> {
        self.model.info().fast_f32.and_then(|f| f(&self.params))
    }
    /// The named parameter, if the model has it.
    pub fn param(&self, name: &str) -> Option<f64> {
        self.model.param_names().iter().position(|n| *n == name).map(|i| self.params[i])
    }
    /// Whether the camera images a ray at 90 degrees from its optical axis (probed along `+x` and `+y`): false for
    /// the pinhole models, FOV and equiangular, whose domain ends before it.
    pub fn images_ninety_degrees(&self) -> bool {
        self.project(&Vector3::x()).is_some() || self.project(&Vector3::y()).is_some()
    }
    /// Whether a pixel lies inside the image (pixel centres from 0 to W-1; the image edge is at -0.5 and W-0.5).
    pub fn contains(&self, pixel: &Vector2<f64>) -> bool {
        pixel.x >= -0.5 && pixel.y >= -0.5 && pixel.x <= self.width as f64 - 0.5 && pixel.y <= self.height as f64 - 0.5
    }
}

#[cfg(test)]
pub(crate) mod testing;
#[cfg(test)]
mod tests;
