//! Stereo rectification (Bouguet-style) of a pair of cameras of any central model of the registry, perspective or
//! longitude-latitude. The definitions (the rectification, the projections, the field-of-view choices, the valid
//! regions) are in the module documentation of [`crate::rectify`] and in `docs/rectify.md`; a camera whose model
//! is not central is refused with [`Error::NotCentral`].

use nalgebra::{Isometry3, Matrix3, Matrix3x4, Matrix4, Rotation3, UnitQuaternion, Vector2, Vector3, Vector4};

use super::maps::UndistortMap;
use super::rectified::{RectifiedRays, StereoProjection};
use super::view::OutputRays;
use crate::camera::Camera;
use crate::error::{Error, Result};

/// Points sampled along each side of a source image to find its outer and inner rectangles.
pub const BORDER_SAMPLES: usize = 64;
/// Smallest `z` of a unit ray in the rectified frame that still counts as in front (about 84 degrees off axis).
pub const MIN_RAY_Z: f64 = 0.1;
/// Shortest baseline accepted, metres.
pub const MIN_BASELINE_M: f64 = 1e-9;
/// The horizontal field of view of a perspective rectification when `alpha` does not apply
/// ([`FieldChoice::AlphaOrFovDeg`]'s usual fallback), degrees.
pub const DEFAULT_PERSPECTIVE_FOV_DEG: f64 = 120.0;
/// Pixels sampled along each side of a source image (a `(n + 1) x (n + 1)` grid) for [`FieldChoice::Cover`].
pub const COVER_SAMPLES: usize = 64;
/// Most samples along the longer side of the output for the valid regions of a rectification chosen by a field of
/// view (every `ceil(max(W, H) / VALID_SAMPLES)` pixels, and the last one).
pub const VALID_SAMPLES: usize = 256;

/// A rectangle of output pixels: columns `x .. x + width - 1`, rows `y .. y + height - 1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct PixelRect {
    /// First column.
    pub x: u32,
    /// First row.
    pub y: u32,
    /// Number of columns (0 when empty).
    pub width: u32,
    /// Number of rows (0 when empty).
    pub height: u32,
}

/// Whether the baseline of a rectified pair is along the image rows or columns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// Cameras side by side: corresponding points share a row.
    Horizontal,
    /// Cameras one above the other: corresponding points share a column.
    Vertical,
}

/// The rectification of a pair of cameras.
#[derive(Clone, Debug, PartialEq)]
pub struct StereoRectification {
    /// `rect_from_cam0` rotation.
    pub r1: Matrix3<f64>,
    /// `rect_from_cam1` rotation.
    pub r2: Matrix3<f64>,
    /// Projection of camera 0's rectified camera: `K [I | 0]`.
    pub p1: Matrix3x4<f64>,
    /// Projection of camera 1's rectified camera: `K [I | -baseline e]` (in camera 0's rectified frame).
    pub p2: Matrix3x4<f64>,
    /// Disparity-to-depth matrix: `Q (u, v, d, 1)` is the homogeneous point in camera 0's rectified frame
    /// (perspective; `None` for equirectangular, whose disparity is an angle: [`StereoRectification::reproject`]).
    pub q: Option<Matrix4<f64>>,
    /// Pixels of camera 0's rectified image that see a source pixel (approximately; see the module docs).
    pub valid1: PixelRect,
    /// Same for camera 1.
    pub valid2: PixelRect,
    /// Output image size, pixels.
    pub width: u32,
    /// Output image size, pixels.
    pub height: u32,
    /// What chose the scale and the centre: `alpha` or a field of view.
    pub field: Field,
    /// The rectified projection.
    pub projection: StereoProjection,
    /// Horizontal or vertical pair.
    pub layout: Layout,
}

/// How [`stereo_rectify_with`] chooses the rectified cameras' scale `f` and centre `c`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FieldChoice {
    /// Perspective only: OpenCV's `alpha` in `[0, 1]`, from the image borders (module docs). Fails when a border
    /// does not unproject in front of the rectified cameras (fisheyes), or the two images share no valid region.
    Alpha(f64),
    /// The horizontal field of view in degrees spanned by the output's width (from the left edge of pixel 0 to the
    /// right edge of pixel `W - 1`), centred (`c = ((W - 1) / 2, (H - 1) / 2)`, square pixels): perspective
    /// `f = W / (2 tan(fov / 2))`, below 180 degrees; equirectangular `f = W / fov`, at most 180 degrees along the
    /// angle `a` and 360 along `b` (`crate::rectify` module docs).
    FovDeg(f64),
    /// Perspective only: `alpha` where it applies, else the field of view `fov_deg` (the default of `rigcal
    /// rectify` and `rigcal rig`: alpha 0, else [`DEFAULT_PERSPECTIVE_FOV_DEG`]).
    AlphaOrFovDeg {
        /// The alpha tried first.
        alpha: f64,
        /// The field of view, degrees, when alpha does not apply.
        fov_deg: f64,
    },
    /// Equirectangular only: the smallest centred field of view that holds every sampled pixel of both images
    /// whose ray is in front of the rectified pair (`z > 0` in `rect`; a grid of `(COVER_SAMPLES + 1)^2` pixel
    /// centres per image, those that unproject): `f = min(W / (2 A_u), H / (2 A_v))`, `A_u` and `A_v` the largest
    /// angles (radians) of those rays along the columns and the rows, then raised where needed so that the angle
    /// `a` spans at most 180 degrees and `b` at most 360 (`f >= W / pi` across a horizontal pair).
    Cover,
}

/// What chose a rectification's scale and centre (stored in the calibration file).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Field {
    /// `alpha` (perspective).
    Alpha(f64),
    /// The horizontal field of view spanned by the output's width, radians, centred.
    FovRad(f64),
}

/// The options of [`stereo_rectify_with`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RectifyOptions {
    /// The rectified projection.
    pub projection: StereoProjection,
    /// How the field of view is chosen.
    pub field: FieldChoice,
    /// Output size (default: camera 0's).
    pub size: Option<(u32, u32)>,
}

impl RectifyOptions {
    /// The default of a projection: perspective with alpha 0, else [`DEFAULT_PERSPECTIVE_FOV_DEG`];
    /// equirectangular covering both images ([`FieldChoice::Cover`]); camera 0's size.
    pub fn default_for(projection: StereoProjection) -> Self {
        let field = match projection {
            StereoProjection::Perspective => {
                FieldChoice::AlphaOrFovDeg { alpha: 0.0, fov_deg: DEFAULT_PERSPECTIVE_FOV_DEG }
            }
            StereoProjection::Equirectangular => FieldChoice::Cover,
        };
        Self { projection, field, size: None }
    }
}

/// An axis-aligned rectangle on the plane `z = 1` of the rectified frame.
#[derive(Clone, Copy, Debug)]
struct PlaneRect {
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
}

impl PlaneRect {
    fn width(&self) -> f64 {
        self.x1 - self.x0
    }
    fn height(&self) -> f64 {
        self.y1 - self.y0
    }
    fn centre(&self) -> Vector2<f64> {
        Vector2::new(0.5 * (self.x0 + self.x1), 0.5 * (self.y0 + self.y1))
    }
}

/// A point on the plane `z = 1` of a frame rotated by `rect_from_cam`, from a source pixel of a central camera
/// (checked by the callers: the ray's origin is the camera's centre).
fn plane_point(camera: &Camera, rect_from_cam: &Matrix3<f64>, u: f64, v: f64) -> Option<Vector2<f64>> {
    let ray = rect_from_cam * camera.unproject(&Vector2::new(u, v))?.direction;
    (ray.z >= MIN_RAY_Z * ray.norm()).then(|| Vector2::new(ray.x / ray.z, ray.y / ray.z))
}

/// The outer and inner rectangles of a camera's image border rotated by `rect_from_cam`.
fn border_rects(camera: &Camera, rect_from_cam: &Matrix3<f64>, name: &str) -> Result<(PlaneRect, PlaneRect)> {
    let (w, h) = (camera.width as f64 - 1.0, camera.height as f64 - 1.0);
    let mut outer = PlaneRect { x0: f64::INFINITY, y0: f64::INFINITY, x1: f64::NEG_INFINITY, y1: f64::NEG_INFINITY };
    let mut inner = PlaneRect { x0: f64::NEG_INFINITY, y0: f64::NEG_INFINITY, x1: f64::INFINITY, y1: f64::INFINITY };
    let n = BORDER_SAMPLES;
    for i in 0..=n {
        let s = i as f64 / n as f64;
        let sides = [(0.0, s * h, 0), (w, s * h, 1), (s * w, 0.0, 2), (s * w, h, 3)];
        for (u, v, side) in sides {
            let Some(p) = plane_point(camera, rect_from_cam, u, v) else {
                continue;
            };
            outer.x0 = outer.x0.min(p.x);
            outer.x1 = outer.x1.max(p.x);
            outer.y0 = outer.y0.min(p.y);
            outer.y1 = outer.y1.max(p.y);
            match side {
                0 => inner.x0 = inner.x0.max(p.x),
                1 => inner.x1 = inner.x1.min(p.x),
                2 => inner.y0 = inner.y0.max(p.y),
                _ => inner.y1 = inner.y1.min(p.y),
            }
        }
    }
    let ok =
        |r: &PlaneRect| [r.x0, r.x1, r.y0, r.y1].iter().all(|v| v.is_finite()) && r.width() > 0.0 && r.height() > 0.0;
    if !ok(&outer) || !ok(&inner) {
        return Err(Error::Rectification(format!(
            "camera {name}: its image border does not unproject in front of the rectified cameras (a fisheye, or a \
             relative rotation too large?): alpha does not apply; choose a field of view"
        )));
    }
    Ok((outer, inner))
}

/// Rectifies a pair of cameras (any central models) given `cam1_from_cam0`, perspective; `alpha` in `[0, 1]`
/// chooses the field of view (module docs), `size` the output image size (default: camera 0's). A camera whose
/// model is not central gives [`Error::NotCentral`]. [`stereo_rectify_with`] chooses the projection and the field
/// of view.
pub fn stereo_rectify(
    cam0: &Camera,
    cam1: &Camera,
    cam1_from_cam0: &Isometry3<f64>,
    alpha: f64,
    size: Option<(u32, u32)>,
) -> Result<StereoRectification> {
    let options = RectifyOptions { projection: StereoProjection::Perspective, field: FieldChoice::Alpha(alpha), size };
    stereo_rectify_with(cam0, cam1, cam1_from_cam0, &options)
}

/// The rotations of a rectified pair and its baseline.
struct Rotations {
    r1: Matrix3<f64>,
    r2: Matrix3<f64>,
    layout: Layout,
    /// The baseline axis `e` (`+-x` or `+-y`): camera 1's centre is at `baseline e` in camera 0's rectified frame.
    axis: Vector3<f64>,
    baseline: f64,
}

fn rotations(cam1_from_cam0: &Isometry3<f64>) -> Result<Rotations> {
    let t = cam1_from_cam0.translation.vector;
    if !t.iter().all(|v| v.is_finite()) || t.norm() < MIN_BASELINE_M {
        return Err(Error::Rectification(format!("the baseline {:.3e} m is too short (or not finite)", t.norm())));
    }
    let w = cam1_from_cam0.rotation.scaled_axis();
    let half = UnitQuaternion::from_scaled_axis(w * 0.5).to_rotation_matrix().into_inner();
    // Camera 1's centre seen from camera 0, in the middle frame: half * (-R^T t) = -half^T t.
    let b = -(half.transpose() * t);
    let (layout, axis) = if b.x.abs() >= b.y.abs() {
        (Layout::Horizontal, Vector3::new(b.x.signum(), 0.0, 0.0))
    } else {
        (Layout::Vertical, Vector3::new(0.0, b.y.signum(), 0.0))
    };
    let turn = Rotation3::rotation_between(&b, &axis).map(|r| r.into_inner()).unwrap_or_else(Matrix3::identity);
    Ok(Rotations { r1: turn * half, r2: turn * half.transpose(), layout, axis, baseline: b.norm() })
}

/// Scale, centre and valid regions chosen by alpha from the image borders (module docs).
fn alpha_field(
    cam0: &Camera,
    cam1: &Camera,
    rot: &Rotations,
    alpha: f64,
    (width, height): (u32, u32),
) -> Result<(f64, Vector2<f64>, PixelRect, PixelRect)> {
    let (outer0, inner0) = border_rects(cam0, &rot.r1, "0")?;
    let (outer1, inner1) = border_rects(cam1, &rot.r2, "1")?;
    let inner = PlaneRect {
        x0: inner0.x0.max(inner1.x0),
        y0: inner0.y0.max(inner1.y0),
        x1: inner0.x1.min(inner1.x1),
        y1: inner0.y1.min(inner1.y1),
    };
    if inner.width() <= 0.0 || inner.height() <= 0.0 {
        return Err(Error::Rectification("the two rectified images have no common valid region".into()));
    }
    let outer = PlaneRect {
        x0: outer0.x0.min(outer1.x0),
        y0: outer0.y0.min(outer1.y0),
        x1: outer0.x1.max(outer1.x1),
        y1: outer0.y1.max(outer1.y1),
    };
    let (wf, hf) = (width as f64, height as f64);
    let f0 = (wf / inner.width()).max(hf / inner.height());
    let f1 = (wf / outer.width()).min(hf / outer.height());
    let f = (1.0 - alpha) * f0 + alpha * f1;
    let m = inner.centre() * (1.0 - alpha) + outer.centre() * alpha;
    let cx = 0.5 * (wf - 1.0) - f * m.x;
    let cy = 0.5 * (hf - 1.0) - f * m.y;
    let to_pixels = |r: &PlaneRect| {
        let u0 = (f * r.x0 + cx).ceil().max(0.0);
        let v0 = (f * r.y0 + cy).ceil().max(0.0);
        let u1 = (f * r.x1 + cx).floor().min(wf - 1.0);
        let v1 = (f * r.y1 + cy).floor().min(hf - 1.0);
        if u1 < u0 || v1 < v0 {
            PixelRect { x: 0, y: 0, width: 0, height: 0 }
        } else {
            PixelRect { x: u0 as u32, y: v0 as u32, width: (u1 - u0) as u32 + 1, height: (v1 - v0) as u32 + 1 }
        }
    };
    Ok((f, Vector2::new(cx, cy), to_pixels(&inner0), to_pixels(&inner1)))
}

/// The scale of a centred field of view `fov` (radians) across `width` pixels, checked against the projection's
/// limits (the angle `a` spans at most 180 degrees, `b` at most 360, a perspective view less than 180).
fn fov_scale(projection: StereoProjection, layout: Layout, fov: f64, (width, height): (u32, u32)) -> Result<f64> {
    use std::f64::consts::PI;
    let deg = fov.to_degrees();
    let (w, h) = (width as f64, height as f64);
    match projection {
        StereoProjection::Perspective => {
            if !(fov.is_finite() && fov > 0.0 && fov < PI) {
                return Err(Error::InvalidArgument(format!(
                    "a perspective rectification's field of view must be above 0 and below 180 degrees, got {deg}"
                )));
            }
            Ok(w / (2.0 * (fov / 2.0).tan()))
        }
        StereoProjection::Equirectangular => {
            if !(fov.is_finite() && fov > 0.0) {
                return Err(Error::InvalidArgument(format!(
                    "an equirectangular rectification's field of view must be positive, got {deg} degrees"
                )));
            }
            let f = w / fov;
            // The spans along the angle a (at most 180 degrees) and the angle b about the baseline (at most 360).
            let (span_a, span_b, a_side, b_side) = match layout {
                Layout::Horizontal => (w / f, h / f, "across", "high"),
                Layout::Vertical => (h / f, w / f, "high", "across"),
            };
            let tol = 1.0 + 1e-12;
            if span_a > PI * tol || span_b > 2.0 * PI * tol {
                return Err(Error::InvalidArgument(format!(
                    "an equirectangular rectification of {deg} degrees across {width} pixels spans {:.1} degrees {a_side} \
                     (at most 180: the angle out of the planes perpendicular to the baseline) and {:.1} degrees \
                     {b_side} (at most 360: the angle about the baseline) at {width}x{height}",
                    span_a.to_degrees(),
                    span_b.to_degrees()
                )));
            }
            Ok(f)
        }
    }
}

/// [`FieldChoice::Cover`]: the scale that holds every sampled pixel of both images in front of the pair.
fn cover_scale(cameras: [&Camera; 2], rays: [&RectifiedRays; 2], (width, height): (u32, u32)) -> Result<f64> {
    let (mut max_col, mut max_row) = (0.0f64, 0.0f64);
    let mut any = false;
    for (camera, rays) in cameras.into_iter().zip(rays) {
        // Angles as the pixel offsets of a unit scale and centre 0.
        let unit = RectifiedRays { f: 1.0, c: Vector2::zeros(), ..rays.clone() };
        let (w, h) = (camera.width as f64 - 1.0, camera.height as f64 - 1.0);
        let n = COVER_SAMPLES;
        for j in 0..=n {
            for i in 0..=n {
                let px = Vector2::new(w * i as f64 / n as f64, h * j as f64 / n as f64);
                let Some(ray) = camera.unproject(&px) else {
                    continue;
                };
                let d = rays.rect_from_cam * ray.direction;
                if d.z <= 0.0 {
                    continue;
                }
                if let Some(p) = unit.pixel_of_rect_ray(&d) {
                    max_col = max_col.max(p.x.abs());
                    max_row = max_row.max(p.y.abs());
                    any = true;
                }
            }
        }
    }
    if !any || max_col <= 0.0 || max_row <= 0.0 {
        return Err(Error::Rectification(
            "no pixel of either image unprojects in front of the rectified pair: nothing to cover".into(),
        ));
    }
    Ok((width as f64 / (2.0 * max_col)).min(height as f64 / (2.0 * max_row)))
}

/// The valid region of a rectified camera chosen by a field of view: the largest rectangle of a grid of output
/// pixels (every `ceil(max(W, H) / VALID_SAMPLES)` pixels and the last ones) whose rays all project into the
/// source image's area, in output pixels (approximately: the pixels between samples are not checked).
fn sampled_valid_region(camera: &Camera, rays: &RectifiedRays) -> PixelRect {
    let (w, h) = (rays.width as usize, rays.height as usize);
    let step = w.max(h).div_ceil(VALID_SAMPLES).max(1);
    let samples = |n: usize| {
        let mut v: Vec<usize> = (0..n).step_by(step).collect();
        if v.last() != Some(&(n - 1)) {
            v.push(n - 1);
        }
        v
    };
    let (xs, ys) = (samples(w), samples(h));
    let (sw, sh) = (camera.width as f64 - 0.5, camera.height as f64 - 0.5);
    let sees = |u: usize, v: usize| {
        rays.ray(u as f64, v as f64)
            .and_then(|r| camera.project(&r))
            .is_some_and(|p| p.x >= -0.5 && p.x <= sw && p.y >= -0.5 && p.y <= sh)
    };
    // Largest all-valid rectangle of the sample grid: per row, the histogram of valid runs upwards and a stack.
    let mut heights = vec![0usize; xs.len()];
    let mut best = (0usize, [0usize; 4]); // (area in pixels, [i0, j0, i1, j1] sample indices)
    for (j, &v) in ys.iter().enumerate() {
        for (i, &u) in xs.iter().enumerate() {
            heights[i] = if sees(u, v) { heights[i] + 1 } else { 0 };
        }
        let mut stack: Vec<usize> = Vec::new();
        for i in 0..=xs.len() {
            let hi = if i < xs.len() { heights[i] } else { 0 };
            while let Some(&top) = stack.last() {
                if heights[top] < hi {
                    break;
                }
                stack.pop();
                let height = heights[top];
                if height == 0 {
                    continue;
                }
                let i0 = stack.last().map_or(0, |&s| s + 1);
                let (i1, j0) = (i - 1, j + 1 - height);
                let area = (xs[i1] - xs[i0] + 1) * (ys[j] - ys[j0] + 1);
                if area > best.0 {
                    best = (area, [i0, j0, i1, j]);
                }
            }
            stack.push(i);
        }
    }
    if best.0 == 0 {
        return PixelRect { x: 0, y: 0, width: 0, height: 0 };
    }
    let [i0, j0, i1, j1] = best.1;
    PixelRect {
        x: xs[i0] as u32,
        y: ys[j0] as u32,
        width: (xs[i1] - xs[i0] + 1) as u32,
        height: (ys[j1] - ys[j0] + 1) as u32,
    }
}

/// Rectifies a pair of cameras (any central models) given `cam1_from_cam0`, with the projection, the field of view
/// and the size of `options` (module docs and [`FieldChoice`]). Refuses a camera whose model is not central
/// ([`Error::NotCentral`]), a baseline too short, alpha with equirectangular and a cover with perspective
/// ([`Error::InvalidArgument`]), a field of view the projection cannot span, and alpha where it does not apply
/// ([`Error::Rectification`], with [`FieldChoice::Alpha`]).
pub fn stereo_rectify_with(
    cam0: &Camera,
    cam1: &Camera,
    cam1_from_cam0: &Isometry3<f64>,
    options: &RectifyOptions,
) -> Result<StereoRectification> {
    for (name, cam) in [("0", cam0), ("1", cam1)] {
        require_central(cam, name, "stereo rectification")?;
    }
    let projection = options.projection;
    let perspective = projection == StereoProjection::Perspective;
    match options.field {
        FieldChoice::Alpha(a) | FieldChoice::AlphaOrFovDeg { alpha: a, .. } => {
            if !perspective {
                return Err(Error::InvalidArgument(
                    "alpha applies to perspective rectification only; give an equirectangular one a field of view"
                        .into(),
                ));
            }
            if !(0.0..=1.0).contains(&a) {
                return Err(Error::InvalidArgument(format!("alpha {a} is not in [0, 1]")));
            }
        }
        FieldChoice::Cover if perspective => {
            return Err(Error::InvalidArgument(
                "covering both images applies to equirectangular rectification only; give a perspective one alpha \
                 or a field of view"
                    .into(),
            ));
        }
        _ => {}
    }
    let (width, height) = options.size.unwrap_or((cam0.width, cam0.height));
    if width == 0 || height == 0 {
        return Err(Error::InvalidArgument(format!("output size {width}x{height} has no pixels")));
    }
    let rot = rotations(cam1_from_cam0)?;
    let size = (width, height);
    let centred = Vector2::new(0.5 * (width as f64 - 1.0), 0.5 * (height as f64 - 1.0));
    let rays_of = |f: f64, c: Vector2<f64>| {
        [rot.r1, rot.r2].map(|rect_from_cam| RectifiedRays {
            rect_from_cam,
            projection,
            layout: rot.layout,
            f,
            c,
            width,
            height,
        })
    };
    // A centred field of view: its scale, then the valid regions sampled.
    let by_fov = |f: f64| -> (f64, Vector2<f64>, PixelRect, PixelRect, Field) {
        let [a, b] = rays_of(f, centred);
        let fov = match projection {
            StereoProjection::Perspective => 2.0 * (width as f64 / (2.0 * f)).atan(),
            StereoProjection::Equirectangular => width as f64 / f,
        };
        (f, centred, sampled_valid_region(cam0, &a), sampled_valid_region(cam1, &b), Field::FovRad(fov))
    };
    let (f, c, valid1, valid2, field) = match options.field {
        FieldChoice::Alpha(alpha) => {
            let (f, c, v1, v2) = alpha_field(cam0, cam1, &rot, alpha, size)?;
            (f, c, v1, v2, Field::Alpha(alpha))
        }
        FieldChoice::AlphaOrFovDeg { alpha, fov_deg } => match alpha_field(cam0, cam1, &rot, alpha, size) {
            Ok((f, c, v1, v2)) => (f, c, v1, v2, Field::Alpha(alpha)),
            // Alpha's border-based definition does not apply (fisheyes): the field of view.
            Err(Error::Rectification(_)) => by_fov(fov_scale(projection, rot.layout, fov_deg.to_radians(), size)?),
            Err(e) => return Err(e),
        },
        FieldChoice::FovDeg(fov_deg) => by_fov(fov_scale(projection, rot.layout, fov_deg.to_radians(), size)?),
        FieldChoice::Cover => {
            let [a, b] = rays_of(1.0, Vector2::zeros());
            let f = cover_scale([cam0, cam1], [&a, &b], size)?;
            // No wider than the projection spans: a at most 180 degrees, b at most 360.
            let (w, h) = (width as f64, height as f64);
            let (span_a, span_b) = match rot.layout {
                Layout::Horizontal => (w, h),
                Layout::Vertical => (h, w),
            };
            let f = f.max(span_a / std::f64::consts::PI).max(span_b / (2.0 * std::f64::consts::PI));
            by_fov(fov_scale(projection, rot.layout, w / f, size)?)
        }
    };
    let k = Matrix3::new(f, 0.0, c.x, 0.0, f, c.y, 0.0, 0.0, 1.0);
    let mut p1 = Matrix3x4::zeros();
    p1.fixed_view_mut::<3, 3>(0, 0).copy_from(&k);
    let mut p2 = p1;
    p2.set_column(3, &(k * (-rot.baseline * rot.axis)));
    // Q: X = (u - cx) / W', Y = (v - cy) / W', Z = f / W' with W' = d / (baseline * sign).
    let q = perspective.then(|| {
        let s = rot.axis.x + rot.axis.y; // +-1
        let mut q = Matrix4::zeros();
        q[(0, 0)] = 1.0;
        q[(0, 3)] = -c.x;
        q[(1, 1)] = 1.0;
        q[(1, 3)] = -c.y;
        q[(2, 3)] = f;
        q[(3, 2)] = -1.0 / (-rot.baseline * s);
        q
    });
    Ok(StereoRectification {
        r1: rot.r1,
        r2: rot.r2,
        p1,
        p2,
        q,
        valid1,
        valid2,
        width,
        height,
        field,
        projection,
        layout: rot.layout,
    })
}

/// [`Error::NotCentral`] unless `camera`'s model is central.
pub(crate) fn require_central(camera: &Camera, name: &str, what: &'static str) -> Result<()> {
    if camera.is_central() {
        Ok(())
    } else {
        Err(Error::NotCentral { what, camera: name.to_string(), model: camera.model.name() })
    }
}

impl StereoRectification {
    /// The common rectified matrix `K` (the left 3x3 block of `P1`): the pinhole of a perspective pair; for
    /// equirectangular, `f` in pixels per radian and the centre `c` of the angles.
    pub fn k(&self) -> Matrix3<f64> {
        self.p1.fixed_view::<3, 3>(0, 0).into_owned()
    }
    /// The baseline along the baseline axis `e` (`x` or `y` of the rectified frame), signed: camera 1's centre is at
    /// `signed_baseline() e` in camera 0's rectified frame (read from `P2 = K [I | -b e]`).
    pub fn signed_baseline(&self) -> f64 {
        let f = self.p1[(0, 0)];
        match self.layout {
            Layout::Horizontal => -self.p2[(0, 3)] / f,
            Layout::Vertical => -self.p2[(1, 3)] / f,
        }
    }
    /// The rays of rectified camera `index` (0 or 1): what its maps are built from ([`UndistortMap::for_rays`],
    /// [`crate::rectify::TiledMap::build`]) and the rectified pixel of a ray ([`RectifiedRays::pixel`]).
    pub fn rays(&self, index: usize) -> RectifiedRays {
        let k = self.k();
        RectifiedRays {
            rect_from_cam: if index == 0 { self.r1 } else { self.r2 },
            projection: self.projection,
            layout: self.layout,
            f: k[(0, 0)],
            c: Vector2::new(k[(0, 2)], k[(1, 2)]),
            width: self.width,
            height: self.height,
        }
    }
    /// A source pixel of camera `index` (0 or 1) in its rectified image; `None` where the model does not
    /// unproject, the ray points behind a perspective rectified camera, or the camera is not central (its rays
    /// have no common centre to rectify; [`stereo_rectify`] refuses such cameras).
    pub fn rectify_point(&self, camera: &Camera, index: usize, pixel: &Vector2<f64>) -> Option<Vector2<f64>> {
        if !camera.is_central() {
            return None;
        }
        self.rays(index).pixel(&camera.unproject(pixel)?.direction)
    }
    /// The epipolar error of corresponding pixels: `|v0 - v1|` of their rectified positions (`|u0 - u1|` for a
    /// vertical pair). `None` when either does not rectify.
    pub fn epipolar_error(&self, cam0: &Camera, cam1: &Camera, px0: &Vector2<f64>, px1: &Vector2<f64>) -> Option<f64> {
        let a = self.rectify_point(cam0, 0, px0)?;
        let b = self.rectify_point(cam1, 1, px1)?;
        Some(match self.layout {
            Layout::Horizontal => (a.y - b.y).abs(),
            Layout::Vertical => (a.x - b.x).abs(),
        })
    }
    /// The point in camera 0's rectified frame of rectified pixel `(u, v)` with disparity `d` (`u0 - u1`, or
    /// `v0 - v1` for a vertical pair): through `Q` for perspective; for equirectangular, where `d / f` is the
    /// parallax angle, by [`RectifiedRays::point`] (`None` where the rays do not meet in front).
    pub fn reproject(&self, u: f64, v: f64, d: f64) -> Option<Vector3<f64>> {
        match &self.q {
            Some(q) => {
                let h = q * Vector4::new(u, v, d, 1.0);
                (h.w.abs() > 0.0).then(|| Vector3::new(h.x / h.w, h.y / h.w, h.z / h.w))
            }
            None => self.rays(0).point(u, v, d, self.signed_baseline()),
        }
    }
    /// The maps of camera `index` (0 or 1); [`Error::NotCentral`] for a camera whose model is not central.
    pub fn map(&self, camera: &Camera, index: usize) -> Result<UndistortMap> {
        require_central(camera, &index.to_string(), "a rectification map")?;
        UndistortMap::for_rays(camera, &self.rays(index))
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::Translation3;

    use super::*;
    use crate::camera::testing::OFFSET_PINHOLE;
    use crate::camera::ModelKind;

    #[test]
    fn a_camera_that_is_not_central_is_refused_by_name() {
        let ex = OFFSET_PINHOLE.examples[0];
        let odd = Camera::new(OFFSET_PINHOLE.kind(), ex.params.to_vec(), ex.width, ex.height).unwrap();
        let central = Camera::new(ModelKind::PinholeK1k2, ex.params.to_vec(), ex.width, ex.height).unwrap();
        let cam1_from_cam0 = Isometry3::from_parts(Translation3::new(-0.1, 0.0, 0.0), Default::default());
        let not_central = |e: Error, which: &str| match e {
            Error::NotCentral { camera, model, .. } => {
                assert_eq!((camera.as_str(), model), (which, OFFSET_PINHOLE.name));
            }
            other => panic!("expected NotCentral, got {other}"),
        };
        not_central(stereo_rectify(&central, &odd, &cam1_from_cam0, 0.0, None).unwrap_err(), "1");
        not_central(stereo_rectify(&odd, &central, &cam1_from_cam0, 0.0, None).unwrap_err(), "0");
        let msg = stereo_rectify(&odd, &central, &cam1_from_cam0, 0.0, None).unwrap_err().to_string();
        assert!(msg.contains("test-offset-pinhole") && msg.contains("not central"), "{msg}");
        // The central pair rectifies; its maps and points refuse the other camera.
        let rect = stereo_rectify(&central, &central, &cam1_from_cam0, 0.0, None).unwrap();
        not_central(rect.map(&odd, 1).unwrap_err(), "1");
        not_central(UndistortMap::new(&odd, &rect.k(), &rect.r1, 64, 48).unwrap_err(), "source");
        assert!(rect.rectify_point(&odd, 0, &Vector2::new(320.0, 240.0)).is_none());
        assert!(rect.rectify_point(&central, 0, &Vector2::new(320.0, 240.0)).is_some());
    }
}
