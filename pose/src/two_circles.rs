//! Seed 000's two-circles estimator (section 5): the 6-DoF pose of two coplanar circles of known radii and
//! spacing, seen through any calibrated camera.
//!
//! 1. Blobs and their sub-pixel edge points ([`crate::edges`]); a blob cut by the image border is not used.
//! 2. Each blob's edge points unprojected through the camera model to normalised coordinates and fitted with an
//!    ellipse ([`crate::ellipse`]); a blob is a circle candidate when the fit's RMS residual is below
//!    [`TwoCirclesOptions::max_residual`] of its semi-minor axis and its axis ratio above
//!    [`TwoCirclesOptions::min_axis_ratio`] (flatter ones are edge-on views, whose plane is ill-determined).
//! 3. For each ordered pair of candidates (big, small), the two poses of each circle ([`crate::circle`]) with its
//!    radius: of the four combinations of branches, the one whose normals agree best. A pair is the target when
//!    the normals agree within [`TwoCirclesOptions::max_normal_disagreement`] and the centres' distance is the
//!    spacing within [`TwoCirclesOptions::max_spacing_error`] (relative). The branch that both circles share is
//!    the plane (seed 000's "consistency constraint of the normal direction"): the wrong branches of two circles
//!    seen from different directions differ, the right ones coincide. No such pair: not found; pairs without a
//!    common circle: several targets, not found.
//! 4. The plane's normal is the two normals' mean weighted by the circles' apparent areas, its distance the big
//!    circle's, and each circle's centre is where the ray to its centre meets that plane (so the small circle's
//!    less precise distance does not go into the spacing). The target
//!    frame has its origin at the big circle's centre, `z` the normal (away from the camera), `x` the direction to
//!    the small circle's centre projected on the plane, `y = z x x` (right-handed; seed 000 says "left hand",
//!    rigcal's frames are all right-handed, `docs/conventions.md`).

use std::time::Instant;

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rigcal::camera::Camera;
use rigcal::imageio::GreyImage;

use crate::circle::{angle_between, circle_poses, normalised_points, CirclePose};
use crate::edges::{find_blobs, BlobOptions};
use crate::ellipse::{fit_ellipse, Ellipse};
use crate::target::TwoCirclesTarget;

/// Tuning of [`estimate`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoCirclesOptions {
    /// The blob finder's options (bright circles on a dark plane by default).
    pub blobs: BlobOptions,
    /// Largest RMS ellipse-fit residual, as a fraction of the semi-minor axis.
    pub max_residual: f64,
    /// Smallest semi-minor / semi-major ratio (edge-on views are refused).
    pub min_axis_ratio: f64,
    /// Largest angle between the two circles' normals, radians.
    pub max_normal_disagreement: f64,
    /// Largest relative error of the measured spacing.
    pub max_spacing_error: f64,
}

impl Default for TwoCirclesOptions {
    fn default() -> Self {
        TwoCirclesOptions {
            blobs: BlobOptions::default(),
            max_residual: 0.02,
            min_axis_ratio: 0.15,
            max_normal_disagreement: 8f64.to_radians(),
            max_spacing_error: 0.25,
        }
    }
}

/// A blob that looks like the image of a circle.
#[derive(Clone, Debug, PartialEq)]
pub struct CircleCandidate {
    /// The ellipse fitted in normalised image coordinates.
    pub ellipse: Ellipse,
    /// How many edge points it was fitted to.
    pub points: usize,
}

/// The estimate for one image.
#[derive(Clone, Debug, PartialEq)]
pub struct TwoCirclesEstimate {
    /// Whether the target was found.
    pub found: bool,
    /// The pose when found: takes target points into the camera frame.
    pub cam_from_target: Option<Isometry3<f64>>,
    /// The big circle's chosen pose and the other branch, when found.
    pub big: Option<[CirclePose; 2]>,
    /// The small circle's chosen pose and the other branch, when found.
    pub small: Option<[CirclePose; 2]>,
    /// The measured distance between the centres (on the common plane), metres.
    pub spacing: Option<f64>,
    /// The angle between the two circles' normals, radians.
    pub normal_disagreement: Option<f64>,
    /// What went wrong or looks doubtful.
    pub warnings: Vec<String>,
    /// Time of the estimate, milliseconds (not counting the image's decoding).
    pub ms: f64,
}

impl TwoCirclesEstimate {
    fn not_found(warnings: Vec<String>, start: Instant) -> Self {
        TwoCirclesEstimate {
            found: false,
            cam_from_target: None,
            big: None,
            small: None,
            spacing: None,
            normal_disagreement: None,
            warnings,
            ms: start.elapsed().as_secs_f64() * 1e3,
        }
    }
}

/// The circle candidates of an image and the warnings about the blobs left out.
pub fn candidates(camera: &Camera, image: &GreyImage, opts: &TwoCirclesOptions) -> (Vec<CircleCandidate>, Vec<String>) {
    let mut out = Vec::new();
    let (mut cut, mut edge_on) = (0usize, 0usize);
    for blob in find_blobs(image, &opts.blobs) {
        let (points, _) = normalised_points(camera, &blob.edges);
        let Ok(ellipse) = fit_ellipse(&points) else { continue };
        if ellipse.rms_residual > opts.max_residual * ellipse.semi_minor {
            continue;
        }
        if ellipse.semi_minor < opts.min_axis_ratio * ellipse.semi_major {
            edge_on += 1;
            continue;
        }
        if blob.touches_border {
            cut += 1;
            continue;
        }
        out.push(CircleCandidate { ellipse, points: points.len() });
    }
    let mut warnings = Vec::new();
    if cut > 0 {
        warnings.push(format!("{cut} elliptic blob(s) cut by the image border left out"));
    }
    if edge_on > 0 {
        warnings.push(format!("{edge_on} elliptic blob(s) too flat (seen nearly edge-on) left out"));
    }
    (out, warnings)
}

/// A pair of candidates that fits the target.
struct PairFit {
    big: usize,
    small: usize,
    big_poses: [CirclePose; 2],
    small_poses: [CirclePose; 2],
    disagreement: f64,
    score: f64,
}

/// Estimates the target's pose in one image. Never fails: a missing, partial, doubled or edge-on target gives
/// `found: false` and a warning.
pub fn estimate(
    camera: &Camera,
    image: &GreyImage,
    target: &TwoCirclesTarget,
    opts: &TwoCirclesOptions,
) -> TwoCirclesEstimate {
    let start = Instant::now();
    let (cands, mut warnings) = candidates(camera, image, opts);
    let mut fits = Vec::new();
    for (i, ci) in cands.iter().enumerate() {
        let Ok(pi) = circle_poses(&ci.ellipse.conic, target.big_radius) else { continue };
        for (j, cj) in cands.iter().enumerate() {
            if i == j {
                continue;
            }
            let Ok(pj) = circle_poses(&cj.ellipse.conic, target.small_radius) else { continue };
            let mut best: Option<(f64, usize, usize)> = None;
            for (a, pa) in pi.iter().enumerate() {
                for (b, pb) in pj.iter().enumerate() {
                    let d = angle_between(&pa.normal, &pb.normal);
                    if best.is_none_or(|(bd, ..)| d < bd) {
                        best = Some((d, a, b));
                    }
                }
            }
            let Some((disagreement, a, b)) = best else { continue };
            let spacing = (pi[a].centre - pj[b].centre).norm();
            let spacing_error = (spacing / target.spacing - 1.0).abs();
            if disagreement > opts.max_normal_disagreement || spacing_error > opts.max_spacing_error {
                continue;
            }
            let score = disagreement / opts.max_normal_disagreement + spacing_error / opts.max_spacing_error;
            fits.push(PairFit {
                big: i,
                small: j,
                big_poses: [pi[a], pi[1 - a]],
                small_poses: [pj[b], pj[1 - b]],
                disagreement,
                score,
            });
        }
    }
    fits.sort_by(|x, y| x.score.total_cmp(&y.score));
    let Some(best) = fits.first() else {
        warnings.push(match cands.len() {
            0 => "no circle found".to_string(),
            1 => "one circle found, the target has two".to_string(),
            n => format!("{n} circles found, no pair with the target's radii, spacing and a common plane"),
        });
        return TwoCirclesEstimate::not_found(warnings, start);
    };
    if fits.iter().any(|f| ![best.big, best.small].contains(&f.big) && ![best.big, best.small].contains(&f.small)) {
        warnings.push("several targets in view (disjoint pairs of circles fit it)".to_string());
        return TwoCirclesEstimate::not_found(warnings, start);
    }
    let (eb, es) = (&cands[best.big].ellipse, &cands[best.small].ellipse);
    let (wb, ws) = (eb.semi_major * eb.semi_minor, es.semi_major * es.semi_minor);
    let (big, small) = (best.big_poses[0], best.small_poses[0]);
    let normal = (big.normal * wb + small.normal * ws).normalize();
    // One plane for both, at the big circle's distance (its larger image measures it better: the small circle's
    // edge is more curved, and the blur's curvature bias shrinks it more), each centre where its ray meets it.
    let distance = big.distance;
    let on_plane = |c: &Vector3<f64>| {
        let d = normal.dot(c);
        if d > 0.0 {
            c * (distance / d)
        } else {
            *c
        }
    };
    let (big_centre, small_centre) = (on_plane(&big.centre), on_plane(&small.centre));
    let spacing = (small_centre - big_centre).norm();
    let towards = small_centre - big_centre;
    let x = towards - normal * normal.dot(&towards);
    if !(x.norm() > 1e-9 && normal.iter().all(|v| v.is_finite())) {
        warnings.push("degenerate geometry (the circles' centres coincide along the normal)".to_string());
        return TwoCirclesEstimate::not_found(warnings, start);
    }
    let x = x.normalize();
    let y = normal.cross(&x);
    let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, normal]));
    let cam_from_target =
        Isometry3::from_parts(Translation3::from(big_centre), UnitQuaternion::from_rotation_matrix(&rot));
    if let Some(n) = saturated_pixels(image) {
        warnings.push(format!(
            "the image is saturated ({n} pixels at its maximum): the edges move outwards, the circles look nearer"
        ));
    }
    if best.disagreement > 0.5 * opts.max_normal_disagreement {
        warnings.push(format!("the circles' normals differ by {:.1} degrees", best.disagreement.to_degrees()));
    }
    TwoCirclesEstimate {
        found: true,
        cam_from_target: Some(cam_from_target),
        big: Some(best.big_poses),
        small: Some(best.small_poses),
        spacing: Some(spacing),
        normal_disagreement: Some(best.disagreement),
        warnings,
        ms: start.elapsed().as_secs_f64() * 1e3,
    }
}

/// The number of pixels at the image's maximum when they are more than [`SATURATED_PIXELS`] (a clipped plateau:
/// noise leaves a few at most), else `None`.
pub fn saturated_pixels(image: &GreyImage) -> Option<usize> {
    let max = image.data.iter().copied().filter(|v| v.is_finite()).fold(f32::NEG_INFINITY, f32::max);
    let n = image.data.iter().filter(|&&v| v == max).count();
    (n > SATURATED_PIXELS).then_some(n)
}

/// Pixels at the maximum beyond which an image counts as saturated.
pub const SATURATED_PIXELS: usize = 50;

/// The distance of the target's plane from the camera centre, metres, for a pose (`z` of the target along the
/// plane's normal).
pub fn plane_distance(cam_from_target: &Isometry3<f64>) -> f64 {
    let n: Vector3<f64> = cam_from_target.rotation * Vector3::z();
    n.dot(&cam_from_target.translation.vector)
}
