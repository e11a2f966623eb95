//! Conversion between camera models: fit a camera of one model to a camera of another over a field of view
//! ([`fit_model`]).
//!
//! Samples: the pixels of a grid over `from`'s image (about [`GRID_COLS`] columns, square cells, pixel centres
//! inside the image) whose ray `from` unprojects and lies within `max_angle_deg` of the optical axis (`+z`), each
//! paired with `from`'s projection of its ray (so an iterative unprojection's tolerance does not enter). The
//! fitted camera minimises the sum of squared pixel differences `to.project(ray) - pixel` over those rays, by a
//! small Levenberg-Marquardt of its own (the solver of `calib` is a higher layer): the models' analytic parameter
//! Jacobians (`ProjectJacobians::d_params`), the damping `lambda diag(J^T J)` (Marquardt's, so the parameters'
//! scales do not matter), a step kept only when every sample still projects, the parameters pass the model's
//! range check and the cost goes down. It starts from `to`'s `start` hook applied to `from`'s near-axis pinhole
//! (the registry's `pinhole` hook). The image size is `from`'s.

use nalgebra::{DMatrix, DVector, Vector2, Vector3};

use super::{Camera, ModelKind};
use crate::error::{Error, Result};

/// Grid columns across the image (rows follow from the aspect ratio, with square cells).
pub const GRID_COLS: usize = 64;
/// Most Levenberg-Marquardt iterations.
const MAX_ITERATIONS: usize = 500;

/// A camera of another model fitted to a camera ([`fit_model`]), with the fit's residuals.
#[derive(Clone, Debug)]
pub struct ModelFit {
    /// The fitted camera (the target model, the source's image size).
    pub camera: Camera,
    /// Root mean square of the pixel differences (length of `to.project(ray) - pixel`) over the samples.
    pub rms_px: f64,
    /// The largest pixel difference over the samples.
    pub max_px: f64,
    /// Number of sample rays.
    pub samples: usize,
}

/// One sample: a ray of `from` and its pixel.
struct Sample {
    ray: Vector3<f64>,
    pixel: Vector2<f64>,
}

/// The sample rays of `from` within `max_angle_deg` of the axis, on a grid over its image.
fn samples(from: &Camera, max_angle_deg: f64) -> Vec<Sample> {
    let (w, h) = (from.width as f64, from.height as f64);
    let step = (w / GRID_COLS as f64).max(1.0);
    let (nx, ny) = ((w / step).round().max(2.0) as usize, (h / step).round().max(2.0) as usize);
    let cos_max = max_angle_deg.to_radians().cos();
    let mut out = Vec::with_capacity(nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            // Cell centres, the first and last half a cell in from the image's edges.
            let pixel = Vector2::new((i as f64 + 0.5) * w / nx as f64 - 0.5, (j as f64 + 0.5) * h / ny as f64 - 0.5);
            if let Some(ray) = from.unproject(&pixel) {
                let d = ray.direction;
                // The target is `from`'s projection of the ray, not the grid pixel: an iterative unprojection
                // (the rational model's) is only as exact as its tolerance, the projection is the model.
                if let (true, Some(pixel)) =
                    (d.iter().all(|v| v.is_finite()) && d.z >= cos_max * d.norm(), from.project(&d))
                {
                    out.push(Sample { ray: d, pixel });
                }
            }
        }
    }
    out
}

/// Angle of a direction from the optical axis, degrees.
fn angle_deg(d: &Vector3<f64>) -> f64 {
    (d.z / d.norm()).clamp(-1.0, 1.0).acos().to_degrees()
}

/// Residuals (2 per sample, pixels) and optionally the Jacobian; `None` when a sample does not project.
fn evaluate(
    model: ModelKind,
    params: &[f64],
    samples: &[Sample],
    jac: Option<&mut DMatrix<f64>>,
) -> Option<DVector<f64>> {
    let cam = Camera { model, params: params.to_vec(), width: 0, height: 0 };
    let mut r = DVector::zeros(2 * samples.len());
    match jac {
        Some(j) => {
            for (k, s) in samples.iter().enumerate() {
                let (px, pj) = cam.project_with_jacobians(&s.ray)?;
                r[2 * k] = px.x - s.pixel.x;
                r[2 * k + 1] = px.y - s.pixel.y;
                for c in 0..params.len() {
                    j[(2 * k, c)] = pj.d_params[(0, c)];
                    j[(2 * k + 1, c)] = pj.d_params[(1, c)];
                }
            }
        }
        None => {
            for (k, s) in samples.iter().enumerate() {
                let px = cam.project(&s.ray)?;
                r[2 * k] = px.x - s.pixel.x;
                r[2 * k + 1] = px.y - s.pixel.y;
            }
        }
    }
    r.iter().all(|v| v.is_finite()).then_some(r)
}

/// Whether the model's range check allows `params`.
fn allowed(model: ModelKind, params: &[f64], image: (u32, u32)) -> bool {
    params.iter().all(|p| p.is_finite()) && model.info().check.is_none_or(|check| check(params, image).is_none())
}

/// Fits a camera of model `to` to `from` over the rays within `max_angle_deg` of the optical axis (a half-angle:
/// 90 is the front hemisphere) that `from` images: see the module's documentation. Errors: `from` not central or
/// `to` not central ([`Error::NotCentral`]); an angle that is not in `(0, 180]`, too few sample rays, a model
/// without a start from a pinhole, or sample rays that `to` cannot image from its start (a pinhole and rays at or
/// past 90 degrees: the message names the widest angle it must image and how many rays it cannot)
/// ([`Error::InvalidArgument`]).
pub fn fit_model(from: &Camera, to: ModelKind, max_angle_deg: f64) -> Result<ModelFit> {
    for (cam, role) in [(from.model, "source"), (to, "target")] {
        if !cam.is_central() {
            return Err(Error::NotCentral {
                what: "fitting one model to another",
                camera: role.into(),
                model: cam.name(),
            });
        }
    }
    if !(max_angle_deg > 0.0 && max_angle_deg <= 180.0) {
        return Err(Error::InvalidArgument(format!(
            "model fit: the field of view {max_angle_deg} degrees from the axis is not in (0, 180]"
        )));
    }
    let samples = samples(from, max_angle_deg);
    let n = to.num_params();
    if samples.len() < n.max(8) {
        return Err(Error::InvalidArgument(format!(
            "model fit {} -> {to}: only {} sample ray(s) of the {}x{} image within {max_angle_deg} degrees of the \
             axis, too few for {n} parameters",
            from.model,
            samples.len(),
            from.width,
            from.height
        )));
    }
    let mut params = to.start(&from.model.pinhole(&from.params)).ok_or_else(|| {
        Error::InvalidArgument(format!("model fit {} -> {to}: model {to} has no start from a pinhole", from.model))
    })?;
    let start = Camera { model: to, params: params.clone(), width: from.width, height: from.height };
    let unseen: Vec<&Sample> = samples.iter().filter(|s| start.project(&s.ray).is_none()).collect();
    if !unseen.is_empty() {
        let first = unseen.iter().map(|s| angle_deg(&s.ray)).fold(f64::INFINITY, f64::min);
        let widest = unseen.iter().map(|s| angle_deg(&s.ray)).fold(0.0, f64::max);
        return Err(Error::InvalidArgument(format!(
            "model fit {} -> {to}: model {to} cannot image {} of the {} sample rays, those from {first:.1} to \
             {widest:.1} degrees off the axis: fit over a smaller field of view (below {first:.1} degrees)",
            from.model,
            unseen.len(),
            samples.len()
        )));
    }
    let mut jac = DMatrix::zeros(2 * samples.len(), n);
    let mut r = evaluate(to, &params, &samples, Some(&mut jac)).ok_or_else(|| {
        Error::InvalidArgument(format!("model fit {} -> {to}: the start does not project every sample", from.model))
    })?;
    let mut cost = r.norm_squared();
    let mut lambda = 1e-3;
    for _ in 0..MAX_ITERATIONS {
        // Columns scaled to unit norm and the damped step from the SVD of the scaled Jacobian, not from the normal
        // equations: a model with nearly dependent parameters (the rational one) keeps converging so, where
        // `J^T J` would square its condition number. Marquardt's damping in the scaled parameters.
        let scale = DVector::from_iterator(n, (0..n).map(|c| 1.0 / jac.column(c).norm().max(1e-300)));
        let mut scaled = jac.clone();
        for c in 0..n {
            scaled.column_mut(c).scale_mut(scale[c]);
        }
        let svd = scaled.svd(true, true);
        let (Some(u), Some(v_t)) = (svd.u.as_ref(), svd.v_t.as_ref()) else { break };
        let ut_r = u.transpose() * &r;
        let mut accepted = false;
        while lambda < 1e16 {
            let coeff = DVector::from_iterator(
                svd.singular_values.len(),
                svd.singular_values.iter().zip(ut_r.iter()).map(|(s, x)| -s * x / (s * s + lambda)),
            );
            let step = (v_t.transpose() * coeff).component_mul(&scale);
            let trial: Vec<f64> = params.iter().zip(step.iter()).map(|(p, s)| p + s).collect();
            if allowed(to, &trial, (from.width, from.height)) {
                if let Some(rt) = evaluate(to, &trial, &samples, None) {
                    let ct = rt.norm_squared();
                    if ct < cost {
                        let small = step.norm() <= 1e-14 * (1.0 + DVector::from_column_slice(&params).norm());
                        let gain = cost - ct;
                        params = trial;
                        cost = ct;
                        lambda = (lambda * 0.1).max(1e-12);
                        accepted = !(small || gain <= 1e-16 * cost.max(1e-300));
                        break;
                    }
                }
            }
            lambda *= 10.0;
        }
        if !accepted {
            break;
        }
        r = match evaluate(to, &params, &samples, Some(&mut jac)) {
            Some(r) => r,
            None => break,
        };
    }
    let final_r = evaluate(to, &params, &samples, None).unwrap_or(r);
    let (mut sum, mut max) = (0.0, 0.0f64);
    for k in 0..samples.len() {
        let e = Vector2::new(final_r[2 * k], final_r[2 * k + 1]).norm();
        sum += e * e;
        max = max.max(e);
    }
    let camera = Camera::new(to, params, from.width, from.height)?;
    Ok(ModelFit { camera, rms_px: (sum / samples.len() as f64).sqrt(), max_px: max, samples: samples.len() })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn example(name: &str, i: usize) -> Camera {
        let kind = ModelKind::from_name(name).unwrap();
        let e = &kind.info().examples[i];
        Camera::new(kind, e.params.to_vec(), e.width, e.height).unwrap()
    }

    #[test]
    fn fisheye_to_double_sphere_and_mei_is_sub_pixel() {
        // The second Kannala-Brandt example sees past 90 degrees in its corners.
        let kb = example("kannala-brandt", 1);
        for to in ["double-sphere", "mei", "eucm"] {
            let fit = fit_model(&kb, ModelKind::from_name(to).unwrap(), 90.0).unwrap();
            eprintln!(
                "kannala-brandt -> {to}: rms {:.4} px, max {:.4} px, {} samples",
                fit.rms_px, fit.max_px, fit.samples
            );
            assert!(fit.rms_px < 1.0 && fit.samples > 1000, "{to}: {fit:?}");
        }
    }

    #[test]
    fn the_ros_fisheye_lens_converts_between_fisheye_models() {
        // Mei's first registry example is the ros-fisheye-8x6 lens as Mei fits it (800x503), with tangential terms
        // p1 p2 that no radially symmetric model has; its radial part alone converts to a fraction of a pixel.
        let full = example("mei", 0);
        let mut radial = full.clone();
        radial.params[7..9].fill(0.0);
        for (to, tol) in [("kannala-brandt", 0.01), ("double-sphere", 0.2), ("eucm", 0.2)] {
            let fit = fit_model(&radial, ModelKind::from_name(to).unwrap(), 75.0).unwrap();
            let with_tangential = fit_model(&full, ModelKind::from_name(to).unwrap(), 75.0).unwrap();
            eprintln!(
                "mei (ros-fisheye) -> {to} over 75 degrees: radial part rms {:.4} px (max {:.4}), with p1 p2 rms {:.4} \
                 px (max {:.4}), {} samples",
                fit.rms_px, fit.max_px, with_tangential.rms_px, with_tangential.max_px, fit.samples
            );
            assert!(fit.rms_px < tol && with_tangential.rms_px > fit.rms_px, "{to}: {fit:?} {with_tangential:?}");
        }
    }

    #[test]
    fn every_model_fitted_to_itself_is_exact() {
        let mut bad = Vec::new();
        for kind in ModelKind::all() {
            for i in 0..kind.info().examples.len() {
                let cam = example(kind.name(), i);
                // Within 80 degrees: every model of the registry images that from its start.
                let fit = fit_model(&cam, kind, 80.0).unwrap();
                eprintln!("{kind} example {i}: rms {:.3e} px, max {:.3e} px", fit.rms_px, fit.max_px);
                // The rational model's six coefficients are nearly dependent over an image (a ratio of two cubics
                // in r^2 over a short range): the fit reaches its rays to a few 1e-8 px along a flat valley, not
                // its parameters.
                let tol = if kind == ModelKind::PinholeRational8 { 1e-7 } else { 1e-9 };
                if fit.rms_px.is_nan() || fit.rms_px >= tol {
                    bad.push(format!("{kind} example {i}: rms {:.3e} px", fit.rms_px));
                }
            }
        }
        assert!(bad.is_empty(), "{bad:?}");
    }

    #[test]
    fn a_pinhole_cannot_take_a_fisheye_past_90_degrees() {
        let kb = example("kannala-brandt", 1);
        for to in ["pinhole-k1k2", "fov", "equiangular"] {
            let e = fit_model(&kb, ModelKind::from_name(to).unwrap(), 100.0).unwrap_err().to_string();
            assert!(e.contains("cannot image") && e.contains("smaller field of view"), "{to}: {e}");
            eprintln!("{e}");
        }
        // Within 60 degrees it can, if not well.
        let fit = fit_model(&kb, ModelKind::PinholeK1k2, 60.0).unwrap();
        assert!(fit.rms_px.is_finite() && fit.samples > 0, "{fit:?}");
        assert!(fit_model(&kb, ModelKind::PinholeK1k2, 0.0).is_err());
    }
}
