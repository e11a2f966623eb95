//! Housings: the camera behind a flat port (issue 11), a non-central camera whose rays refract twice, at the inner
//! and the outer surface of a glass plate, before they reach the water.
//!
//! **Geometry** (camera frame, `docs/conventions.md`). The port's inner surface is the plane `n . x = d` (`n` the
//! unit normal pointing out of the housing, `d > 0` the distance from the camera's centre), its outer surface
//! `n . x = d + t` (`t >= 0` the glass thickness). Refractive indices: `n_inside` (air, 1.0), `n_glass` (1.49 for
//! acrylic, 1.52 for glass), `n_water` (1.333 at 20 degrees in fresh water, about 1.34 in sea water).
//!
//! **Unprojection** (pixel to a ray in water): the camera's own ray `v` (its model's `unproject`) meets the inner
//! surface at `p1 = d / (n . v) v`, refracts (Snell, vector form: `w = eta v - (eta c - sqrt(1 - eta^2 (1 -
//! c^2))) n`, `c = n . v`, `eta` the ratio of the indices), crosses the glass to `p2` on the outer surface and
//! refracts again; the ray in water starts at `p2`.
//!
//! **Projection** (a point in water to a pixel): the path lies in the plane of `n` and the point, so it is a
//! 1-D problem in `u = sin(theta_inside)`, the sine of the inside ray's angle to `n`. With `z = n . X` and `r` the
//! point's distance from the axis through the centre along `n`, the radial offset reached is
//! `f(u) = d tan(theta_i) + t tan(theta_g) + (z - d - t) tan(theta_w)`, `sin(theta_g) = u n_inside / n_glass`,
//! `sin(theta_w) = u n_inside / n_water`; `f` increases with `u`, and `f(u) = r` is solved by Newton's method
//! kept inside a bracket (bisection when a step leaves it) to `|f(u) - r| <= 1e-14 (1 + r)` metres
//! ([`PROJECTION_TOLERANCE`]), or, when rounding stops it short of that, the best step found within 1e-9 (1 + r). The camera then projects the inside ray `u r_hat + sqrt(1 - u^2) n`.
//!
//! With equal indices (or no glass and `n_water = n_inside`) the housing changes nothing, which the tests check.

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

use super::{Camera, CameraModel, DomePort, DomePortModel, FlatPortModel, Ray};
use crate::error::{Error, Result};

/// Relative tolerance of the projection's 1-D solve: `|f(u) - r| <= PROJECTION_TOLERANCE (1 + r)`.
pub const PROJECTION_TOLERANCE: f64 = 1e-14;

/// The default refractive index of water (fresh water at 20 degrees, visible light).
pub const N_WATER: f64 = 1.333;

/// Iterations of the projection's solve (Newton converges in 4 to 6 from the pinhole start; bisection bounds the
/// rest).
const MAX_ITERATIONS: usize = 100;

/// A flat port in the camera frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlatPort {
    /// Unit normal of the port, out of the housing, camera frame.
    pub normal: Vector3<f64>,
    /// Distance from the camera's centre to the inner surface, metres.
    pub distance: f64,
    /// Glass thickness, metres.
    pub thickness: f64,
    /// Refractive index inside the housing (air: 1.0).
    pub n_inside: f64,
    /// Refractive index of the glass.
    pub n_glass: f64,
    /// Refractive index of the water.
    pub n_water: f64,
}

/// Refraction of the unit direction `v` through a surface of unit normal `n` (along the propagation, `n . v > 0`)
/// from index `n1` into `n2`; `None` at total internal reflection.
fn refract(v: &Vector3<f64>, n: &Vector3<f64>, n1: f64, n2: f64) -> Option<Vector3<f64>> {
    let eta = n1 / n2;
    let c = n.dot(v);
    let k = 1.0 - eta * eta * (1.0 - c * c);
    (k >= 0.0).then(|| (eta * v - (eta * c - k.sqrt()) * n).normalize())
}

/// `tan(asin(s))` and its derivative in `s`.
fn tan_of_sine(s: f64) -> (f64, f64) {
    let c2 = 1.0 - s * s;
    let c = c2.sqrt();
    (s / c, 1.0 / (c2 * c))
}

impl FlatPort {
    /// A flat port; the normal is normalised. Errors name the bad value: a normal that is zero or not finite,
    /// a distance that is not positive, a negative thickness, an index below 1.
    pub fn new(
        normal: Vector3<f64>,
        distance: f64,
        thickness: f64,
        n_inside: f64,
        n_glass: f64,
        n_water: f64,
    ) -> Result<Self> {
        let bad = |name: &str, value: f64, why: &str| {
            Err(Error::InvalidArgument(format!("flat port: {name} = {value} {why}")))
        };
        let norm = normal.norm();
        if !(norm.is_finite() && norm > 0.0) {
            return bad("|normal|", norm, "is not a direction");
        }
        if !(distance.is_finite() && distance > 0.0) {
            return bad("distance", distance, "is not a positive length (metres)");
        }
        check_glass("flat port", thickness, [n_inside, n_glass, n_water])?;
        Ok(FlatPort { normal: normal / norm, distance, thickness, n_inside, n_glass, n_water })
    }

    /// The ray in water of the inside ray of unit direction `v` from the camera's centre: its origin on the outer
    /// surface and its direction; `None` when the ray does not reach the port (`n . v <= 0`).
    pub fn ray_in_water(&self, v: &Vector3<f64>) -> Option<Ray> {
        let n = &self.normal;
        let v = v.normalize();
        let c = n.dot(&v);
        if c.is_nan() || c <= 1e-12 {
            return None;
        }
        let p1 = v * (self.distance / c);
        let g = refract(&v, n, self.n_inside, self.n_glass)?;
        let p2 = p1 + g * (self.thickness / n.dot(&g));
        let w = refract(&g, n, self.n_glass, self.n_water)?;
        Some(Ray { origin: p2, direction: w })
    }

    /// The unit direction from the camera's centre of the inside ray that reaches `point` (camera frame, in the
    /// water: beyond the outer surface); `None` for a point on the camera's side of the outer surface.
    pub fn inside_direction(&self, point: &Vector3<f64>) -> Option<Vector3<f64>> {
        let n = &self.normal;
        let z = n.dot(point);
        let (d, t) = (self.distance, self.thickness);
        let depth = z - d - t;
        if depth.is_nan() || depth <= 0.0 {
            return None;
        }
        let radial = point - n * z;
        let r = radial.norm();
        if r <= 1e-300 {
            return Some(*n);
        }
        let (kg, kw) = (self.n_inside / self.n_glass, self.n_inside / self.n_water);
        // f(u) - r and its derivative.
        let f = |u: f64| {
            let (ti, di) = tan_of_sine(u);
            let (tg, dg) = tan_of_sine(kg * u);
            let (tw, dw) = tan_of_sine(kw * u);
            (d * ti + t * tg + depth * tw - r, d * di + t * kg * dg + depth * kw * dw)
        };
        // The start: the straight line to the point, its sine taken as if all were water.
        let mut u = (r / point.norm() / kw).min(0.5);
        let (mut lo, mut hi) = (0.0, 1.0);
        let tol = PROJECTION_TOLERANCE * (1.0 + r);
        let r_hat = radial / r;
        let direction = |u: f64| r_hat * u + n * (1.0 - u * u).sqrt();
        let mut best = (f64::INFINITY, u);
        for _ in 0..MAX_ITERATIONS {
            let (g, dg) = f(u);
            if !g.is_finite() {
                hi = u;
                u = 0.5 * (lo + hi);
                continue;
            }
            if g.abs() < best.0 {
                best = (g.abs(), u);
            }
            if g.abs() <= tol || hi - lo <= f64::EPSILON {
                break;
            }
            if g > 0.0 {
                hi = u;
            } else {
                lo = u;
            }
            let next = u - g / dg;
            u = if next > lo && next < hi { next } else { 0.5 * (lo + hi) };
        }
        (best.0 <= 1e-9 * (1.0 + r)).then(|| direction(best.1))
    }
}

/// Checks a port's glass thickness (0 or more, metres) and its indices `n_inside`, `n_glass`, `n_water` (1 or more);
/// the error names `what` (`flat port`, `dome port`) and the bad value.
pub(crate) fn check_glass(what: &str, thickness: f64, indices: [f64; 3]) -> Result<()> {
    if !(thickness.is_finite() && thickness >= 0.0) {
        return Err(Error::InvalidArgument(format!(
            "{what}: thickness = {thickness} is not a length of 0 or more (metres)"
        )));
    }
    for (name, v) in ["n_inside", "n_glass", "n_water"].into_iter().zip(indices) {
        if !(v.is_finite() && v >= 1.0) {
            return Err(Error::InvalidArgument(format!("{what}: {name} = {v} is not a refractive index (1 or more)")));
        }
    }
    Ok(())
}

/// The kind of a port model ([`PortModel`]): its name in errors and its parameters after the base model's.
pub trait PortKind: 'static {
    /// `flat port`, `dome port`.
    const NAME: &'static str;
    /// The port's parameter names, in order.
    const PARAMS: &'static [&'static str];
}

/// A registry model behind a port of kind `K` as one parameter vector: the base model's parameters, then the
/// port's (`camera::flat_port`, `camera::dome_port`). One per registry row, in a static table per kind.
pub struct PortModel<K> {
    pub(crate) base: &'static dyn CameraModel,
    name: &'static str,
    base_params: &'static [&'static str],
    kind: std::marker::PhantomData<K>,
}

impl<K> Clone for PortModel<K> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<K> Copy for PortModel<K> {}

/// The table of a kind's port models, one per registry row (in the registry's order).
pub(crate) const fn port_models<K>() -> [PortModel<K>; super::MODELS.len()] {
    const fn row<K>(i: usize) -> PortModel<K> {
        let m = &super::MODELS[i];
        PortModel { base: m.model, name: m.name, base_params: m.params, kind: std::marker::PhantomData }
    }
    let mut all = [row(0); super::MODELS.len()];
    let mut i = 0;
    while i < super::MODELS.len() {
        all[i] = row(i);
        i += 1;
    }
    all
}

impl<K: PortKind> PortModel<K> {
    /// The model of `kind` in `table` (the kind's static table); an error for a model that is not central.
    pub(crate) fn find(table: &'static [PortModel<K>], kind: super::ModelKind) -> Result<&'static PortModel<K>> {
        if !kind.is_central() {
            return Err(Error::InvalidArgument(format!(
                "a {} needs a central camera model; {} is not central",
                K::NAME,
                kind.name()
            )));
        }
        table
            .iter()
            .find(|m| m.name == kind.name())
            .ok_or_else(|| Error::UnknownModel { name: kind.name().to_string(), known: String::new() })
    }

    /// Every parameter's name: the base model's, then the port's.
    pub fn param_names(&self) -> Vec<&'static str> {
        self.base_params.iter().chain(K::PARAMS).copied().collect()
    }

    /// Number of the base model's parameters.
    pub fn num_base(&self) -> usize {
        self.base_params.len()
    }

    /// The port's slice of a parameter vector (an error when it is short).
    pub(crate) fn port_params<'p>(&self, params: &'p [f64]) -> Result<&'p [f64]> {
        let nb = self.num_base();
        params.get(nb..nb + K::PARAMS.len()).ok_or_else(|| {
            Error::InvalidArgument(format!(
                "{} model: {} parameters, expected {}",
                K::NAME,
                params.len(),
                nb + K::PARAMS.len()
            ))
        })
    }
}

/// A port: what a housed camera looks through.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Port {
    /// A flat port (this file).
    Flat(FlatPort),
    /// A dome port (`camera/dome_port.rs`).
    Dome(DomePort),
}

impl Port {
    /// The ray in water of the inside ray of direction `v` from the camera's centre.
    pub fn ray_in_water(&self, v: &Vector3<f64>) -> Option<Ray> {
        match self {
            Port::Flat(p) => p.ray_in_water(v),
            Port::Dome(d) => d.ray_in_water(v),
        }
    }

    /// The unit direction from the camera's centre of the inside ray that reaches `point` (in water).
    pub fn inside_direction(&self, point: &Vector3<f64>) -> Option<Vector3<f64>> {
        match self {
            Port::Flat(p) => p.inside_direction(point),
            Port::Dome(d) => d.inside_direction(point),
        }
    }

    /// `n_water / n_inside`: about how much the port magnifies near the axis (a flat port; a dome near its centre
    /// magnifies less).
    pub fn magnification(&self) -> f64 {
        match self {
            Port::Flat(p) => p.n_water / p.n_inside,
            Port::Dome(_) => 1.0,
        }
    }
}

/// A camera and, when it is behind one, its housing: pixels to rays in water and points in water to pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct HousedCamera {
    /// The camera (its model as calibrated in air, or refitted).
    pub camera: Camera,
    /// Its port, if any.
    pub port: Option<Port>,
}

impl HousedCamera {
    /// A camera behind a flat port.
    pub fn flat(camera: Camera, port: FlatPort) -> Self {
        HousedCamera { camera, port: Some(Port::Flat(port)) }
    }

    /// The pixel of a point (camera frame; in water when there is a port).
    pub fn project(&self, point: &Vector3<f64>) -> Option<Vector2<f64>> {
        match &self.port {
            None => self.camera.project(point),
            Some(port) => self.camera.project(&port.inside_direction(point)?),
        }
    }

    /// The solvers' model of this camera, its parameter vector and their names: the registry model for a camera in
    /// air, [`FlatPortModel`] or [`DomePortModel`] behind a port (an error for a non-central model or a flat port
    /// that does not face forward).
    pub fn solver_model(&self) -> Result<(&'static dyn CameraModel, Vec<f64>, Vec<&'static str>)> {
        match &self.port {
            None => {
                Ok((self.camera.model.model(), self.camera.params.clone(), self.camera.model.param_names().to_vec()))
            }
            Some(Port::Flat(port)) => {
                let m = FlatPortModel::of(self.camera.model)?;
                Ok((m, FlatPortModel::params(&self.camera.params, port)?, m.param_names()))
            }
            Some(Port::Dome(dome)) => {
                let m = DomePortModel::of(self.camera.model)?;
                Ok((m, DomePortModel::params(&self.camera.params, dome), m.param_names()))
            }
        }
    }

    /// The camera of a solver parameter vector ([`HousedCamera::solver_model`]'s order) with this one's model,
    /// image size and kind of port.
    pub fn with_solver_params(&self, params: &[f64]) -> Result<HousedCamera> {
        let nb = self.camera.model.num_params();
        let camera = Camera::new(
            self.camera.model,
            params[..nb.min(params.len())].to_vec(),
            self.camera.width,
            self.camera.height,
        )?;
        let port = match &self.port {
            None => None,
            Some(Port::Flat(_)) => Some(Port::Flat(FlatPortModel::of(self.camera.model)?.port(params)?)),
            Some(Port::Dome(_)) => Some(Port::Dome(DomePortModel::of(self.camera.model)?.dome(params)?)),
        };
        Ok(HousedCamera { camera, port })
    }

    /// The ray of a pixel: in water from the port's outer surface when there is a port, else the camera's own.
    pub fn unproject(&self, pixel: &Vector2<f64>) -> Option<Ray> {
        let ray = self.camera.unproject(pixel)?;
        match &self.port {
            None => Some(ray),
            Some(port) => port.ray_in_water(&ray.direction),
        }
    }
}

/// A camera's housing in the file (`crate::camera::housing`): `type: flat` with the port's `normal` (unit, out of
/// the housing, camera frame), `distance` from the camera's centre to its inner surface and `thickness`
/// (metres); `type: dome` with the dome's `centre` (its centre of curvature, camera frame), inner `radius` and
/// `thickness` (metres); both with the refractive indices `n_inside` (default 1.0), `n_glass`, `n_water` (default
/// 1.333).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum HousingEntry {
    /// A flat port.
    Flat {
        /// Unit normal, out of the housing, camera frame.
        normal: [f64; 3],
        /// Camera centre to the inner surface, metres.
        distance: f64,
        /// Glass thickness, metres.
        thickness: f64,
        /// Index inside the housing.
        #[serde(default = "default_n_inside")]
        n_inside: f64,
        /// Index of the glass.
        n_glass: f64,
        /// Index of the water.
        #[serde(default = "default_n_water")]
        n_water: f64,
    },
    /// A dome port.
    Dome {
        /// The dome's centre of curvature, camera frame, metres.
        centre: [f64; 3],
        /// Inner radius, metres.
        radius: f64,
        /// Glass thickness, metres.
        thickness: f64,
        /// Index inside the housing.
        #[serde(default = "default_n_inside")]
        n_inside: f64,
        /// Index of the glass.
        n_glass: f64,
        /// Index of the water.
        #[serde(default = "default_n_water")]
        n_water: f64,
    },
}

fn default_n_inside() -> f64 {
    1.0
}

fn default_n_water() -> f64 {
    N_WATER
}

impl HousingEntry {
    /// The entry of a flat port.
    pub fn flat(port: &FlatPort) -> Self {
        let n = port.normal;
        HousingEntry::Flat {
            normal: [n.x, n.y, n.z],
            distance: port.distance,
            thickness: port.thickness,
            n_inside: port.n_inside,
            n_glass: port.n_glass,
            n_water: port.n_water,
        }
    }

    /// The entry of a port.
    pub fn of(port: &Port) -> Self {
        match port {
            Port::Flat(p) => Self::flat(p),
            Port::Dome(d) => HousingEntry::Dome {
                centre: [d.centre.x, d.centre.y, d.centre.z],
                radius: d.radius,
                thickness: d.thickness,
                n_inside: d.n_inside,
                n_glass: d.n_glass,
                n_water: d.n_water,
            },
        }
    }

    /// The port (its checks: `FlatPort::new`, `DomePort::new`).
    pub fn port(&self) -> Result<Port> {
        match *self {
            HousingEntry::Flat { normal, distance, thickness, n_inside, n_glass, n_water } => {
                Ok(Port::Flat(FlatPort::new(Vector3::from(normal), distance, thickness, n_inside, n_glass, n_water)?))
            }
            HousingEntry::Dome { centre, radius, thickness, n_inside, n_glass, n_water } => {
                Ok(Port::Dome(DomePort::new(Vector3::from(centre), radius, thickness, n_inside, n_glass, n_water)?))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::ModelKind;

    fn port() -> FlatPort {
        FlatPort::new(Vector3::new(0.02, -0.01, 1.0), 0.012, 0.008, 1.0, 1.49, N_WATER).unwrap()
    }

    fn camera() -> Camera {
        let e = ModelKind::PinholeRadtan5.info().examples[0];
        Camera::new(ModelKind::PinholeRadtan5, e.params.to_vec(), e.width, e.height).unwrap()
    }

    #[test]
    fn snell_holds_at_both_surfaces_and_the_ray_starts_on_the_outer_one() {
        let p = port();
        let v = Vector3::new(0.3, -0.2, 1.0).normalize();
        let ray = p.ray_in_water(&v).unwrap();
        assert!((p.normal.dot(&ray.origin) - (p.distance + p.thickness)).abs() < 1e-15);
        // n_inside sin(inside) = n_water sin(water): the glass cancels for parallel surfaces.
        let sin = |a: &Vector3<f64>| a.cross(&p.normal).norm();
        assert!((p.n_inside * sin(&v) - p.n_water * sin(&ray.direction)).abs() < 1e-14);
        // The three directions lie in one plane with the normal.
        assert!(v.cross(&p.normal).normalize().dot(&ray.direction).abs() < 1e-14);
    }

    #[test]
    fn projection_inverts_unprojection_over_the_image_and_depths() {
        let cam = HousedCamera::flat(camera(), port());
        let mut worst: f64 = 0.0;
        for j in 0..12 {
            for i in 0..16 {
                let px = Vector2::new((i as f64 + 0.5) * 40.0, (j as f64 + 0.5) * 40.0);
                let ray = cam.unproject(&px).unwrap();
                for depth in [0.05, 0.5, 3.0, 40.0] {
                    let back = cam.project(&ray.at(depth)).unwrap();
                    worst = worst.max((back - px).norm());
                }
            }
        }
        eprintln!("unprojection then projection: worst {worst:.1e} px");
        assert!(worst < 1e-9, "{worst} px");
    }

    #[test]
    fn equal_indices_change_nothing_and_water_narrows_the_view() {
        let cam = camera();
        let same = FlatPort::new(Vector3::z(), 0.01, 0.0, 1.0, 1.0, 1.0).unwrap();
        let x = Vector3::new(0.4, 0.3, 2.0);
        let housed = HousedCamera::flat(cam.clone(), same);
        assert!((housed.project(&x).unwrap() - cam.project(&x).unwrap()).norm() < 1e-9);
        // Water behind a flat port magnifies: a point off the axis images farther from the centre.
        let wet = HousedCamera::flat(cam.clone(), port());
        let centre = Vector2::new(cam.params[2], cam.params[3]);
        assert!((wet.project(&x).unwrap() - centre).norm() > (cam.project(&x).unwrap() - centre).norm());
    }

    #[test]
    fn points_behind_the_port_and_bad_ports_are_refused() {
        let p = port();
        assert!(p.inside_direction(&Vector3::new(0.0, 0.0, 0.015)).is_none());
        assert!(p.ray_in_water(&Vector3::new(0.0, 0.0, -1.0)).is_none());
        assert!(FlatPort::new(Vector3::zeros(), 0.01, 0.0, 1.0, 1.5, 1.33).is_err());
        assert!(FlatPort::new(Vector3::z(), -0.01, 0.0, 1.0, 1.5, 1.33).is_err());
        let e = FlatPort::new(Vector3::z(), 0.01, 0.0, 1.0, 0.5, 1.33).unwrap_err().to_string();
        assert!(e.contains("n_glass"), "{e}");
    }
}
