//! Residuals, and the views and corners whose residuals stand out.
//!
//! - A view is an outlier when the median error of its corners exceeds [`VIEW_OUTLIER_FACTOR`] times the median
//!   over all corners and [`VIEW_OUTLIER_MIN_PX`]: a board whose corners were found in the wrong order, a moved
//!   camera, a bad frame. (The median, not the RMS: one gross corner makes its corner an outlier, not its view.)
//! - A corner is an outlier when its error exceeds [`CORNER_OUTLIER_SIGMAS`] robust standard deviations and
//!   [`CORNER_OUTLIER_MIN_PX`]. The robust standard deviation of a coordinate is the median corner error
//!   divided by `sqrt(2 ln 2)` (the median of a 2D Gaussian error's length, Rayleigh-distributed). A gross
//!   corner drags its view's pose and so its neighbours' errors: corners are flagged one at a time, worst first,
//!   the view's pose refitted without the flagged ones each time (see [`super::calibrate`]).

use nalgebra::Vector2;

use super::observation;
use super::CalibView;
use crate::camera::ModelKind;
use crate::stats;
use crate::transform::Transform;

/// A view is an outlier when its median corner error is above this multiple of the median over all corners ...
pub const VIEW_OUTLIER_FACTOR: f64 = 4.0;
/// ... and above this, pixels.
pub const VIEW_OUTLIER_MIN_PX: f64 = 1.0;
/// A corner is an outlier above this many robust standard deviations ...
pub const CORNER_OUTLIER_SIGMAS: f64 = 5.0;
/// ... and above this error, pixels.
pub const CORNER_OUTLIER_MIN_PX: f64 = 0.5;

/// Diagonal of the bounding box of pixels.
pub fn extent(px: &[Vector2<f64>]) -> f64 {
    let (mut lo, mut hi) = (Vector2::repeat(f64::MAX), Vector2::repeat(f64::MIN));
    for p in px {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    (hi - lo).norm().max(f64::MIN_POSITIVE)
}

/// Projected minus measured pixel of every corner of a view (`None` where it does not project, or without a pose).
pub fn residuals(
    model: ModelKind,
    params: &[f64],
    cam_from_board: &Option<Transform>,
    view: &CalibView,
) -> Vec<Option<Vector2<f64>>> {
    match cam_from_board {
        Some(p) => observation::residuals(model.model(), params, p, &view.object, &view.image),
        None => vec![None; view.image.len()],
    }
}

/// The flags of one solve.
pub struct Flags {
    /// Per view, why it is an outlier.
    pub views: Vec<Option<String>>,
    /// Per view, the corners above the limit (before any refit of the view's pose).
    pub corners: Vec<Vec<usize>>,
    /// The corner error above which a corner is an outlier, pixels.
    pub corner_limit: f64,
}

/// Flags outlier views and corners among the active corners of the solved views.
pub fn find(residuals: &[Vec<Option<Vector2<f64>>>], active: &[&[bool]]) -> Flags {
    let mut view_median = Vec::with_capacity(residuals.len());
    let mut all = Vec::new();
    for (res, act) in residuals.iter().zip(active) {
        let errs: Vec<f64> = res
            .iter()
            .zip(act.iter())
            .filter(|(_, &on)| on)
            .map(|(r, _)| r.map_or(f64::INFINITY, |r| r.norm()))
            .collect();
        all.extend(errs.iter().copied().filter(|e| e.is_finite()));
        view_median.push(stats::median(&errs).unwrap_or(f64::INFINITY));
    }
    let med_all = stats::median(&all).unwrap_or(0.0);
    let sigma = med_all / (2.0 * std::f64::consts::LN_2).sqrt();
    let views = view_median
        .iter()
        .map(|&m| {
            (m > VIEW_OUTLIER_FACTOR * med_all && m > VIEW_OUTLIER_MIN_PX).then(|| {
                format!(
                    "its median corner error {m:.2} px is more than {VIEW_OUTLIER_FACTOR} times the median over all \
                     corners ({med_all:.2} px)"
                )
            })
        })
        .collect();
    let limit = (CORNER_OUTLIER_SIGMAS * sigma).max(CORNER_OUTLIER_MIN_PX);
    let corners = residuals
        .iter()
        .map(|res| res.iter().enumerate().filter(|(_, r)| r.is_none_or(|r| r.norm() > limit)).map(|(k, _)| k).collect())
        .collect();
    Flags { views, corners, corner_limit: limit }
}
