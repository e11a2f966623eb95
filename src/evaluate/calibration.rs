//! A calibrated camera against a known true camera (rendered sets): parameter errors, their ratio to the
//! reported standard deviations, and the projection error over the image.
//!
//! ```text
//! as_is = mean over a pixel grid of |project_est(unproject_true(px)) - px|
//! ```
//! The grid holds every [`GRID_STEP`]-th pixel whose true ray exists and projects back (within the model's
//! valid domain), so the figure measures the calibration over the whole image, extrapolation included.

use nalgebra::Vector2;

use crate::calib::Calibration;
use crate::camera::Camera;

/// Spacing of the pixel grid, pixels.
pub const GRID_STEP: usize = 8;

/// The comparison.
#[derive(Clone, Debug)]
pub struct TruthComparison {
    /// Per parameter of the true camera's model present in the estimate: (name, estimate - truth, that
    /// divided by the reported standard deviation when it is known and positive).
    pub params: Vec<(String, f64, Option<f64>)>,
    /// Mean projection distance over the grid, pixels.
    pub mean_px: f64,
    /// Largest projection distance over the grid, pixels.
    pub max_px: f64,
    /// Grid pixels compared.
    pub pixels: usize,
}

/// Compares a calibration with the true camera.
pub fn compare(cal: &Calibration, truth: &Camera) -> TruthComparison {
    let est = &cal.camera;
    let names = est.model.param_names();
    let params = truth
        .model
        .param_names()
        .iter()
        .zip(&truth.params)
        .filter_map(|(n, t)| {
            let i = names.iter().position(|m| m == n)?;
            let e = est.params[i] - t;
            let s = cal.std[i];
            Some((n.to_string(), e, (s > 0.0 && s.is_finite()).then(|| e / s)))
        })
        .collect();
    let (mut sum, mut max, mut count) = (0.0, 0.0f64, 0usize);
    for j in (0..truth.height as usize).step_by(GRID_STEP) {
        for i in (0..truth.width as usize).step_by(GRID_STEP) {
            let px = Vector2::new(i as f64, j as f64);
            let Some(ray) = truth.unproject(&px) else { continue };
            let Some(p) = est.project(&ray.at(1.0)) else { continue };
            let d = (p - px).norm();
            sum += d;
            max = max.max(d);
            count += 1;
        }
    }
    TruthComparison {
        params,
        mean_px: if count > 0 { sum / count as f64 } else { f64::NAN },
        max_px: max,
        pixels: count,
    }
}
