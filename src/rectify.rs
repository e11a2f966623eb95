//! Stereo rectification (Bouguet-style), undistortion / rectification maps and bilinear remap, for cameras of
//! any model of the registry.
//!
//! Conventions (`docs/conventions.md`): pixel centres at integers, the top-left pixel's centre at (0, 0);
//! transforms named `a_from_b`. The rectified frame of a pair is named `rect`: [`StereoRectification::r1`] is the
//! rotation `rect_from_cam0`, [`StereoRectification::r2`] the rotation `rect_from_cam1` (OpenCV's R1, R2).
//!
//! ## The rectification
//! Given `cam1_from_cam0 = (R, t)` with `R = exp([w]x)`:
//! 1. both cameras are turned by half of the relative rotation into a common middle frame:
//!    `mid_from_cam0 = exp([w/2]x)`, `mid_from_cam1 = exp([-w/2]x)`;
//! 2. the baseline `b` (camera 1's centre seen from camera 0, in the middle frame) is turned onto the nearest of
//!    `+-x` (horizontal pair) or `+-y` (vertical pair) by the smallest rotation `W`;
//! 3. `R1 = W mid_from_cam0`, `R2 = W mid_from_cam1`. Then the two rectified cameras differ by a translation
//!    along one axis only and corresponding points have equal rows (horizontal pair) or columns (vertical pair).
//!
//! Both rectified cameras share one pinhole `K = [[f, 0, cx], [0, f, cy], [0, 0, 1]]` (square pixels, equal
//! principal points, as OpenCV's `CALIB_ZERO_DISPARITY`): `P1 = K [I | 0]`, `P2 = K [I | -|b| e]` with `e` the
//! baseline axis, and `Q` maps `(u, v, d, 1)` to homogeneous coordinates of the point in camera 0's rectified
//! frame, `d = u0 - u1` (horizontal) or `v0 - v1` (vertical).
//!
//! ## The `alpha` control (exact definition)
//! Each camera's image border (pixel centres `0..W-1`, `0..H-1`, [`BORDER_SAMPLES`] points per side) is
//! unprojected, rotated into `rect` and put on the plane `z = 1`. Its *outer* rectangle is the bounding box of
//! those points; its *inner* rectangle is bounded by the innermost point of each side (largest `x` of the left
//! side, smallest `x` of the right side, likewise for top and bottom). Over the two cameras, `I` is the
//! intersection of the inner rectangles and `O` the union of the outer ones. With an output of `Wo x Ho` pixels:
//! - `alpha = 0`: `f0 = max(Wo / width(I), Ho / height(I))`, centred on `I`'s centre: every output pixel of
//!   both images sees a source pixel (only valid pixels);
//! - `alpha = 1`: `f1 = min(Wo / width(O), Ho / height(O))`, centred on `O`'s centre: every source pixel of both
//!   images is in the output (all source pixels);
//! - in between, `f = (1 - alpha) f0 + alpha f1` and the centre `m = (1 - alpha) centre(I) + alpha centre(O)`;
//!   then `cx = (Wo - 1) / 2 - f m.x`, `cy = (Ho - 1) / 2 - f m.y`.
//!
//! The valid-region rectangles are each camera's inner rectangle in output pixels, clipped to the image.

use std::mem::MaybeUninit;

use nalgebra::{Isometry3, Matrix3, Matrix3x4, Matrix4, Rotation3, UnitQuaternion, Vector2, Vector3, Vector4};

use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::imageio::GreyImage;

/// Points sampled along each side of a source image to find its outer and inner rectangles.
pub const BORDER_SAMPLES: usize = 64;
/// Smallest `z` of a unit ray in the rectified frame that still counts as in front (about 84 degrees off axis).
pub const MIN_RAY_Z: f64 = 0.1;
/// Shortest baseline accepted, metres.
pub const MIN_BASELINE_M: f64 = 1e-9;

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
    /// Disparity-to-depth matrix: `Q (u, v, d, 1)` is the homogeneous point in camera 0's rectified frame.
    pub q: Matrix4<f64>,
    /// Pixels of camera 0's rectified image that see a source pixel (approximately; see the module docs).
    pub valid1: PixelRect,
    /// Same for camera 1.
    pub valid2: PixelRect,
    /// Output image size, pixels.
    pub width: u32,
    /// Output image size, pixels.
    pub height: u32,
    /// The alpha used.
    pub alpha: f64,
    /// Horizontal or vertical pair.
    pub layout: Layout,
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

/// A point on the plane `z = 1` of a frame rotated by `rect_from_cam`, from a source pixel.
fn plane_point(camera: &Camera, rect_from_cam: &Matrix3<f64>, u: f64, v: f64) -> Option<Vector2<f64>> {
    let ray = rect_from_cam * camera.unproject(&Vector2::new(u, v))?;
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
            "camera {name}: its image border does not unproject in front of the rectified cameras (is the relative \
             rotation too large?)"
        )));
    }
    Ok((outer, inner))
}

/// Rectifies a pair of cameras (any models) given `cam1_from_cam0`; `alpha` in `[0, 1]` chooses the field of
/// view (module docs), `size` the output image size (default: camera 0's).
pub fn stereo_rectify(
    cam0: &Camera,
    cam1: &Camera,
    cam1_from_cam0: &Isometry3<f64>,
    alpha: f64,
    size: Option<(u32, u32)>,
) -> Result<StereoRectification> {
    if !(0.0..=1.0).contains(&alpha) {
        return Err(Error::InvalidArgument(format!("alpha {alpha} is not in [0, 1]")));
    }
    let (width, height) = size.unwrap_or((cam0.width, cam0.height));
    if width == 0 || height == 0 {
        return Err(Error::InvalidArgument(format!("output size {width}x{height} has no pixels")));
    }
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
    let r1 = turn * half;
    let r2 = turn * half.transpose();
    let baseline = b.norm();

    let (outer0, inner0) = border_rects(cam0, &r1, "0")?;
    let (outer1, inner1) = border_rects(cam1, &r2, "1")?;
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
    let k = Matrix3::new(f, 0.0, cx, 0.0, f, cy, 0.0, 0.0, 1.0);
    let mut p1 = Matrix3x4::zeros();
    p1.fixed_view_mut::<3, 3>(0, 0).copy_from(&k);
    let mut p2 = p1;
    let shift = k * (-baseline * axis);
    p2.set_column(3, &shift);
    // Q: X = (u - cx) / W', Y = (v - cy) / W', Z = f / W' with W' = d / (baseline * sign).
    let s = axis.x + axis.y; // +-1
    let mut q = Matrix4::zeros();
    q[(0, 0)] = 1.0;
    q[(0, 3)] = -cx;
    q[(1, 1)] = 1.0;
    q[(1, 3)] = -cy;
    q[(2, 3)] = f;
    q[(3, 2)] = -1.0 / (-baseline * s);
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
    Ok(StereoRectification {
        r1,
        r2,
        p1,
        p2,
        q,
        valid1: to_pixels(&inner0),
        valid2: to_pixels(&inner1),
        width,
        height,
        alpha,
        layout,
    })
}

impl StereoRectification {
    /// The common rectified pinhole matrix `K` (the left 3x3 block of `P1`).
    pub fn k(&self) -> Matrix3<f64> {
        self.p1.fixed_view::<3, 3>(0, 0).into_owned()
    }
    /// A source pixel of camera `index` (0 or 1) in its rectified image; `None` where the model does not
    /// unproject or the ray points behind the rectified camera.
    pub fn rectify_point(&self, camera: &Camera, index: usize, pixel: &Vector2<f64>) -> Option<Vector2<f64>> {
        let r = if index == 0 { &self.r1 } else { &self.r2 };
        let ray = r * camera.unproject(pixel)?;
        if ray.z <= 0.0 {
            return None;
        }
        let p = self.k() * (ray / ray.z);
        Some(Vector2::new(p.x, p.y))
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
    /// The point in camera 0's rectified frame of rectified pixel `(u, v)` with disparity `d`, through `Q`.
    pub fn reproject(&self, u: f64, v: f64, d: f64) -> Option<Vector3<f64>> {
        let h = self.q * Vector4::new(u, v, d, 1.0);
        (h.w.abs() > 0.0).then(|| Vector3::new(h.x / h.w, h.y / h.w, h.z / h.w))
    }
    /// The maps of camera `index` (0 or 1).
    pub fn map(&self, camera: &Camera, index: usize) -> Result<UndistortMap> {
        let r = if index == 0 { &self.r1 } else { &self.r2 };
        UndistortMap::new(camera, &self.k(), r, self.width, self.height)
    }
}

/// For every output pixel, the source pixel to sample (row-major); NaN where the output ray does not project
/// into the source model.
#[derive(Clone, Debug, PartialEq)]
pub struct UndistortMap {
    /// Output width, pixels.
    pub width: usize,
    /// Output height, pixels.
    pub height: usize,
    /// Source column of each output pixel.
    pub map_x: Vec<f32>,
    /// Source row of each output pixel.
    pub map_y: Vec<f32>,
}

impl UndistortMap {
    /// The map of a source camera seen through a new pinhole `new_k` (3x3, no skew needed but allowed) rotated by
    /// `new_from_cam`: output pixel `p` samples `project(new_from_cam^T K^-1 (p, 1))`. Built in parallel over rows.
    pub fn new(
        source: &Camera,
        new_k: &Matrix3<f64>,
        new_from_cam: &Matrix3<f64>,
        width: u32,
        height: u32,
    ) -> Result<Self> {
        let k_inv = new_k
            .try_inverse()
            .filter(|m| m.iter().all(|v| v.is_finite()))
            .ok_or_else(|| Error::InvalidArgument("the new camera matrix is not invertible".into()))?;
        if width == 0 || height == 0 {
            return Err(Error::InvalidArgument(format!("map size {width}x{height} has no pixels")));
        }
        let (w, h) = (width as usize, height as usize);
        // Output pixel -> ray in the source camera: one matrix.
        let m = new_from_cam.transpose() * k_inv;
        if w.checked_mul(h).is_none_or(|n| n > isize::MAX as usize / 4) {
            return Err(Error::InvalidArgument(format!("map size {width}x{height} is too large")));
        }
        let fast = FastProjection::of(source);
        let (mut map_x, mut map_y) = (Vec::new(), Vec::new());
        crate::simd::par_rows([&mut map_x, &mut map_y], w, h, |row, [mx, my]| {
            let base = m * Vector3::new(0.0, row as f64, 1.0);
            let step = m.column(0).into_owned();
            // The fast path decides most pixels in one pass the compiler can vectorise; the rest (near the edge
            // of the model's one-to-one domain, or another model) go through the model.
            let undecided = match &fast {
                Some(f) => f.project_row(&base, &step, mx, my),
                None => true,
            };
            if undecided {
                for (col, (x, y)) in mx.iter_mut().zip(my.iter_mut()).enumerate() {
                    if fast.is_some() && !x.is_nan() {
                        continue;
                    }
                    let r = base + step * col as f64;
                    if fast.as_ref().is_some_and(|f| f.decided_none(&r)) {
                        continue;
                    }
                    let (px, py) = source.project(&r).map_or((f32::NAN, f32::NAN), |p| (p.x as f32, p.y as f32));
                    *x = px;
                    *y = py;
                }
            }
        });
        Ok(Self { width: w, height: h, map_x, map_y })
    }
}

/// A model's projection without Jacobians for the map build, one output row at a time: it decides most pixels
/// (the same pixel as [`Camera::project`], computed in `f32`) and leaves NaN where the model must decide.
enum FastProjection {
    Radtan(FastRadtan),
    KannalaBrandt(FastKb),
}

impl FastProjection {
    fn of(camera: &Camera) -> Option<Self> {
        FastRadtan::of(camera).map(Self::Radtan).or_else(|| FastKb::of(camera).map(Self::KannalaBrandt))
    }

    /// Projects the row; returns whether some pixel is left to the model.
    fn project_row(&self, base: &Vector3<f64>, step: &Vector3<f64>, mx: &mut [f32], my: &mut [f32]) -> bool {
        match self {
            Self::Radtan(f) => f.project_row(base, step, mx, my),
            Self::KannalaBrandt(f) => project_row_kb(f, base, step, mx, my),
        }
    }

    /// Whether a NaN the fast path left for `ray` is its decision (no projection), not a question to the model.
    fn decided_none(&self, ray: &Vector3<f64>) -> bool {
        match self {
            // The pinhole models see nothing at or behind z = 0.
            Self::Radtan(_) => ray.z <= 0.0,
            Self::KannalaBrandt(_) => false,
        }
    }
}

/// Angles of the Kannala-Brandt domain scan, between the axis and pi.
const KB_DOMAIN_SCAN: usize = 4096;
/// The fast Kannala-Brandt path decides rays up to this fraction of the first angle where the model stops being
/// one-to-one (or pi), and rays at least this far off the axis (relative to their length).
const KB_DOMAIN_MARGIN: f64 = 1e-3;

/// The Kannala-Brandt model (`src/camera/kannala_brandt.rs`) in `f32` for the map build: `theta = atan2(r, Z)`
/// from a polynomial arctangent (error below 2e-7 rad), `theta_d = theta (1 + k1 theta^2 + ... + k4 theta^8)`.
/// It decides rays whose angle is below the first angle where `d theta_d / d theta` stops being positive (found
/// once by a fine scan, with a margin), where the model's own domain test passes too; rays near the axis or that
/// angle are left to the model.
struct FastKb {
    f: [f32; 4],
    k: [f32; 4],
    theta_max: f32,
}

impl FastKb {
    fn of(camera: &Camera) -> Option<Self> {
        if camera.model != crate::camera::ModelKind::KannalaBrandt {
            return None;
        }
        let p = &camera.params;
        let k = [p[4], p[5], p[6], p[7]];
        let slope = |t: f64| {
            let t2 = t * t;
            1.0 + t2 * (3.0 * k[0] + t2 * (5.0 * k[1] + t2 * (7.0 * k[2] + t2 * 9.0 * k[3])))
        };
        let pi = std::f64::consts::PI;
        let first_fold = (1..=KB_DOMAIN_SCAN).map(|i| pi * i as f64 / KB_DOMAIN_SCAN as f64).find(|&t| slope(t) <= 0.0);
        // The scan's step is pi / 4096: the fold lies after the last positive sample.
        let theta_max = first_fold.map_or(pi, |t| t - pi / KB_DOMAIN_SCAN as f64) * (1.0 - KB_DOMAIN_MARGIN);
        Some(Self {
            f: [p[0], p[1], p[2], p[3]].map(|v| v as f32),
            k: k.map(|v| v as f32),
            theta_max: theta_max as f32,
        })
    }
}

simd_dispatch!(
    /// [`project_row_kb_body`], vectorised where the CPU allows.
    fn project_row_kb(f: &FastKb, base: &Vector3<f64>, step: &Vector3<f64>, mx: &mut [f32], my: &mut [f32]) -> bool = project_row_kb_body
);

/// The ray `base + col * step` of an output row, summed in `f64` (the sum cancels near the principal point, which
/// in `f32` would cost up to an ulp of `|base|`) and rounded to `f32` for the rest of the projection.
#[inline(always)]
fn ray_f32(base: &Vector3<f64>, step: &Vector3<f64>, col: usize) -> (f32, f32, f32) {
    // Through i32, which converts in vector registers (rows are far shorter than 2^31).
    let c = col as i32 as f64;
    ((base.x + step.x * c) as f32, (base.y + step.y * c) as f32, (base.z + step.z * c) as f32)
}

/// `atan(a)` for `a` in `[0, 1]`: an odd polynomial of degree 15 fitted to the arctangent (least squares on
/// Chebyshev nodes; error below 5e-8 in exact arithmetic, 1.5e-7 in `f32`).
#[inline(always)]
fn atan_unit_f32(a: f32) -> f32 {
    const C: [f32; 8] = [
        9.999_994e-1,
        -3.333_010_6e-1,
        1.994_850_5e-1,
        -1.391_578e-1,
        9.656_195e-2,
        -5.606_228e-2,
        2.194_596e-2,
        -4.073_121e-3,
    ];
    let t = a * a;
    let p = C[0] + t * (C[1] + t * (C[2] + t * (C[3] + t * (C[4] + t * (C[5] + t * (C[6] + t * C[7]))))));
    a * p
}

/// [`FastProjection::project_row`] for Kannala-Brandt: branch-free, so that the loop vectorises.
#[inline(always)]
fn project_row_kb_body(f: &FastKb, base: &Vector3<f64>, step: &Vector3<f64>, mx: &mut [f32], my: &mut [f32]) -> bool {
    let [k1, k2, k3, k4] = f.k;
    let [fx, fy, cx, cy] = f.f;
    let margin = KB_DOMAIN_MARGIN as f32;
    let mut undecided = false;
    for (col, (ox, oy)) in mx.iter_mut().zip(my.iter_mut()).enumerate() {
        let (rx, ry, rz) = ray_f32(base, step, col);
        let r = (rx * rx + ry * ry).sqrt();
        let az = rz.abs();
        // theta = atan2(r, z) in [0, pi].
        let (lo, hi) = (r.min(az), r.max(az));
        let a = atan_unit_f32(lo / hi);
        let a = if r > az { std::f32::consts::FRAC_PI_2 - a } else { a };
        let theta = if rz < 0.0 { std::f32::consts::PI - a } else { a };
        let t2 = theta * theta;
        let theta_d = theta * (1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))));
        let s = theta_d / r;
        let ok = (theta < f.theta_max) & (r > margin * hi);
        undecided |= !ok;
        *ox = if ok { fx * (s * rx) + cx } else { f32::NAN };
        *oy = if ok { fy * (s * ry) + cy } else { f32::NAN };
    }
    undecided
}

/// The pinhole models with polynomial radial and tangential distortion (no rational denominator), projected
/// without Jacobians for the map build. Gives the same pixel as [`Camera::project`] where it decides, and defers
/// to it (returns `None`) near the edge of the model's one-to-one domain.
struct FastRadtan {
    f: [f64; 4],
    /// k1 k2 k3 p1 p2.
    k: [f64; 5],
}

impl FastRadtan {
    fn of(camera: &Camera) -> Option<Self> {
        use crate::camera::ModelKind as M;
        let p = &camera.params;
        let f = [p[0], p[1], p[2], p[3]];
        let k = match camera.model {
            M::PinholeK1k2 => [p[4], p[5], 0.0, 0.0, 0.0],
            M::PinholeRadtan4 => [p[4], p[5], 0.0, p[6], p[7]],
            M::PinholeRadtan5 => [p[4], p[5], p[8], p[6], p[7]],
            M::PinholeRational8 if p[9] == 0.0 && p[10] == 0.0 && p[11] == 0.0 => [p[4], p[5], p[8], p[6], p[7]],
            _ => return None,
        };
        Some(Self { f, k })
    }

    /// Projects the rays `base + col * step` of one output row into `mx`, `my`. A pixel whose ray is behind the
    /// camera gets NaN (no pinhole image); a pixel outside the radius where the radial slope's lower bound stays
    /// positive (the model's own fast test) or where the distortion's Jacobian is not positive also gets NaN but
    /// is left to the model: returns whether there is any such pixel. Straight-line code with selects only, so
    /// that the loop vectorises.
    fn project_row(&self, base: &Vector3<f64>, step: &Vector3<f64>, mx: &mut [f32], my: &mut [f32]) -> bool {
        project_row(self, base, step, mx, my)
    }
}

simd_dispatch!(
    /// [`project_row_body`], vectorised where the CPU allows.
    fn project_row(f: &FastRadtan, base: &Vector3<f64>, step: &Vector3<f64>, mx: &mut [f32], my: &mut [f32]) -> bool = project_row_body
);

/// [`FastRadtan::project_row`].
#[inline(always)]
fn project_row_body(f: &FastRadtan, base: &Vector3<f64>, step: &Vector3<f64>, mx: &mut [f32], my: &mut [f32]) -> bool {
    let [k1, k2, k3, p1, p2] = f.k.map(|v| v as f32);
    let [fx, fy, cx, cy] = f.f.map(|v| v as f32);
    let (ak1, ak2, ak3) = (3.0 * k1.abs(), 5.0 * k2.abs(), 7.0 * k3.abs());
    let mut undecided = false;
    for (col, (ox, oy)) in mx.iter_mut().zip(my.iter_mut()).enumerate() {
        let (rx, ry, rz) = ray_f32(base, step, col);
        let iz = 1.0 / rz;
        let (x, y) = (rx * iz, ry * iz);
        let r2 = x * x + y * y;
        let bound = 1.0 - r2 * (ak1 + r2 * (ak2 + r2 * ak3));
        let r4 = r2 * r2;
        let rad = 1.0 + k1 * r2 + k2 * r4 + k3 * r4 * r2;
        let drad = k1 + 2.0 * k2 * r2 + 3.0 * k3 * r4;
        let cross = 2.0 * x * y * drad + 2.0 * p1 * x + 2.0 * p2 * y;
        let jxx = rad + 2.0 * x * x * drad + 2.0 * p1 * y + 6.0 * p2 * x;
        let jyy = rad + 2.0 * y * y * drad + 6.0 * p1 * y + 2.0 * p2 * x;
        let det = jxx * jyy - cross * cross;
        let xd = x * rad + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
        let yd = y * rad + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
        let front = rz > 0.0;
        let ok = front & (bound > 1e-4) & (det > 1e-4);
        undecided |= front & !ok;
        *ox = if ok { fx * xd + cx } else { f32::NAN };
        *oy = if ok { fy * yd + cy } else { f32::NAN };
    }
    undecided
}

/// Samples `src` at every map position with bilinear interpolation; positions outside the source image's area
/// (`[-0.5, W - 0.5] x [-0.5, H - 0.5]`, the edge pixels extended by half a pixel) or NaN give `border`.
/// Parallel over rows. A map whose arrays do not hold `width * height` values gives an all-border image.
pub fn remap(src: &GreyImage, map: &UndistortMap, border: f32) -> GreyImage {
    let mut out = GreyImage { width: 0, height: 0, data: Vec::new() };
    remap_into(src, map, border, &mut out);
    out
}

/// [`remap`] into `out`, reusing its buffer (resized to the map's size): for rectifying a stream of frames
/// without allocating each time.
pub fn remap_into(src: &GreyImage, map: &UndistortMap, border: f32, out: &mut GreyImage) {
    let n = map.width * map.height;
    out.width = map.width;
    out.height = map.height;
    if n == 0 || map.map_x.len() != n || map.map_y.len() != n {
        // A map whose arrays do not match its size (built by hand): nothing to sample.
        out.data.clear();
        out.data.resize(n, border);
        return;
    }
    if src.width < 2 || src.height < 2 {
        out.data.clear();
        out.data.resize(n, border);
        // Too small to interpolate: nearest pixel.
        for ((o, &x), &y) in out.data.iter_mut().zip(&map.map_x).zip(&map.map_y) {
            *o = border;
            if src.width > 0 && x >= -0.5 && x <= src.width as f32 - 0.5 && y >= -0.5 && y <= src.height as f32 - 0.5 {
                *o = src.at(
                    (x.round().max(0.0) as usize).min(src.width - 1),
                    (y.round().max(0.0) as usize).min(src.height - 1),
                );
            }
        }
        return;
    }
    let data = &src.data[..];
    let lim = RemapLimits::new(src.width, src.height);
    let (mx, my) = (&map.map_x, &map.map_y);
    let w = map.width;
    // SAFETY: remap_row writes every value of the row it is given.
    unsafe {
        crate::simd::par_rows_uninit(&mut out.data, w, map.height, |row, line| {
            let span = row * w..(row + 1) * w;
            remap_row(data, &lim, &mx[span.clone()], &my[span], line, border);
        })
    };
}

/// Where map positions fall in a source image of at least 2x2 pixels, for bilinear sampling.
#[derive(Clone, Copy)]
struct RemapLimits {
    sw: usize,
    /// Last column / row a top-left neighbour may take (one short of the last, so that its right and lower
    /// neighbours exist; the weight of the missing one is then 1 or 0 exactly).
    x0max: f32,
    y0max: f32,
    /// The source's area: the edge pixels extended by half a pixel.
    xlim: f32,
    ylim: f32,
    /// Number of source pixels.
    len: usize,
}

impl RemapLimits {
    fn new(sw: usize, sh: usize) -> Self {
        Self {
            sw,
            x0max: (sw - 2) as f32,
            y0max: (sh - 2) as f32,
            xlim: sw as f32 - 0.5,
            ylim: sh as f32 - 0.5,
            len: sw * sh,
        }
    }

    /// Whether pixel indices fit in `i32` (and the limits are exact in `f32`).
    fn fits_i32(&self) -> bool {
        self.len < (1 << 31) && self.sw < (1 << 24) && self.len / self.sw < (1 << 24)
    }
}

/// One output row of [`remap`]: eight pixels at a time with AVX2 gathers where the CPU has them, the rest (and
/// every pixel elsewhere) by [`remap_row_body`].
fn remap_row(data: &[f32], lim: &RemapLimits, mx: &[f32], my: &[f32], line: &mut [MaybeUninit<f32>], border: f32) {
    let n = line.len().min(mx.len()).min(my.len());
    // Every value of the row is written (callers rely on it): past the map's row, the border.
    for o in &mut line[n..] {
        o.write(border);
    }
    #[cfg(target_arch = "x86_64")]
    if crate::simd::has_avx2_fma() && lim.fits_i32() && data.len() >= lim.len {
        // SAFETY: the CPU has AVX2 and FMA; the index bounds are the function's stated preconditions, checked here.
        let done = unsafe { remap_row_avx2(data, lim, &mx[..n], &my[..n], &mut line[..n], border) };
        return remap_row_body(data, lim, &mx[done..n], &my[done..n], &mut line[done..n], border);
    }
    remap_row_body(data, lim, &mx[..n], &my[..n], &mut line[..n], border)
}

/// The pixels at `idx` and `idx + 1` (in `f32` elements from `base`) for eight indices, as two vectors: the pair is
/// fetched as one 64-bit element, which halves the gathered elements (gathers cost about one cycle per element).
///
/// # Safety
/// The CPU must have AVX2; `base + idx` and `base + idx + 1` must be readable for every lane.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
unsafe fn gather_pairs(
    base: *const f32,
    idx: std::arch::x86_64::__m256i,
) -> (std::arch::x86_64::__m256, std::arch::x86_64::__m256) {
    use std::arch::x86_64::*;
    let p = base as *const i64;
    // Lanes 0-3 and 4-7: [a0 b0 a1 b1 | a2 b2 a3 b3], [a4 b4 a5 b5 | a6 b6 a7 b7] (scale 4: indices count floats).
    let lo = _mm256_castsi256_ps(_mm256_i32gather_epi64::<4>(p, _mm256_castsi256_si128(idx)));
    let hi = _mm256_castsi256_ps(_mm256_i32gather_epi64::<4>(p, _mm256_extracti128_si256::<1>(idx)));
    // Per 128-bit lane: [a0 a1 a4 a5 | a2 a3 a6 a7], then the 64-bit chunks in order 0 2 1 3.
    let a = _mm256_shuffle_ps::<0b10_00_10_00>(lo, hi);
    let b = _mm256_shuffle_ps::<0b11_01_11_01>(lo, hi);
    let order = |v: __m256| _mm256_castpd_ps(_mm256_permute4x64_pd::<0b11_01_10_00>(_mm256_castps_pd(v)));
    (order(a), order(b))
}

/// [`remap_row_body`] for the first multiple of eight pixels of a row, with AVX2 gathers; returns how many pixels
/// it wrote. The same arithmetic as the scalar body, with fused multiply-adds (results may differ in the last
/// bit).
///
/// # Safety
/// The CPU must have AVX2 and FMA; `lim.fits_i32()` and `data.len() >= lim.len`; `mx`, `my`, `line` of equal
/// length.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn remap_row_avx2(
    data: &[f32],
    lim: &RemapLimits,
    mx: &[f32],
    my: &[f32],
    line: &mut [MaybeUninit<f32>],
    border: f32,
) -> usize {
    use std::arch::x86_64::*;
    let n = line.len() / 8 * 8;
    let zero = _mm256_setzero_ps();
    let lo = _mm256_set1_ps(-0.5);
    let (xlim, ylim) = (_mm256_set1_ps(lim.xlim), _mm256_set1_ps(lim.ylim));
    let (xcmax, ycmax) = (_mm256_set1_ps(lim.x0max + 1.0), _mm256_set1_ps(lim.y0max + 1.0));
    let (x0max, y0max) = (_mm256_set1_epi32(lim.x0max as i32), _mm256_set1_epi32(lim.y0max as i32));
    let sw = _mm256_set1_epi32(lim.sw as i32);
    let border = _mm256_set1_ps(border);
    let base = data.as_ptr();
    let mut k = 0;
    while k < n {
        // SAFETY (loads and stores): k + 8 <= n <= the length of mx, my and line.
        let x = _mm256_loadu_ps(mx.as_ptr().add(k));
        let y = _mm256_loadu_ps(my.as_ptr().add(k));
        // Ordered comparisons: NaN is outside.
        let inside = _mm256_and_ps(
            _mm256_and_ps(_mm256_cmp_ps::<_CMP_GE_OQ>(x, lo), _mm256_cmp_ps::<_CMP_LE_OQ>(x, xlim)),
            _mm256_and_ps(_mm256_cmp_ps::<_CMP_GE_OQ>(y, lo), _mm256_cmp_ps::<_CMP_LE_OQ>(y, ylim)),
        );
        // maxps returns its second operand when the first is NaN: the clamped position is in the image.
        let xc = _mm256_min_ps(_mm256_max_ps(x, zero), xcmax);
        let yc = _mm256_min_ps(_mm256_max_ps(y, zero), ycmax);
        let x0 = _mm256_min_epi32(_mm256_cvttps_epi32(xc), x0max);
        let y0 = _mm256_min_epi32(_mm256_cvttps_epi32(yc), y0max);
        let fx = _mm256_sub_ps(xc, _mm256_cvtepi32_ps(x0));
        let fy = _mm256_sub_ps(yc, _mm256_cvtepi32_ps(y0));
        let i = _mm256_add_epi32(_mm256_mullo_epi32(y0, sw), x0);
        let isw = _mm256_add_epi32(i, sw);
        // SAFETY (gathers): 0 <= x0 <= sw - 2 and 0 <= y0 <= sh - 2, so every pair (i, i + 1) and (i + sw,
        // i + sw + 1) is inside the image: i + sw + 1 <= sh * sw - 1 < data.len(), and below 2^31.
        let (a, b) = gather_pairs(base, i);
        let (c, d) = gather_pairs(base, isw);
        let top = _mm256_fmadd_ps(_mm256_sub_ps(b, a), fx, a);
        let bottom = _mm256_fmadd_ps(_mm256_sub_ps(d, c), fx, c);
        let v = _mm256_fmadd_ps(_mm256_sub_ps(bottom, top), fy, top);
        // MaybeUninit<f32> has the layout of f32.
        _mm256_storeu_ps(line.as_mut_ptr().add(k) as *mut f32, _mm256_blendv_ps(border, v, inside));
        k += 8;
    }
    n
}

/// Bilinear samples of one output row. Positions outside the source's area, and NaN, give `border`. Written
/// without branches so that it vectorises (the four neighbours are gathered).
#[inline(always)]
fn remap_row_body(data: &[f32], lim: &RemapLimits, mx: &[f32], my: &[f32], line: &mut [MaybeUninit<f32>], border: f32) {
    if !lim.fits_i32() || data.len() < lim.len {
        // Beyond 2^31 pixels (far past the image loader's limit): bounds-checked indexing.
        return remap_row_checked(data, lim, mx, my, line, border);
    }
    let sw = lim.sw as i32;
    let (x0max, y0max) = (lim.x0max as i32, lim.y0max as i32);
    let n = line.len().min(mx.len()).min(my.len());
    let (line, mx, my) = (&mut line[..n], &mx[..n], &my[..n]);
    for k in 0..n {
        let (x, y) = (mx[k], my[k]);
        // NaN fails every comparison.
        let inside = (x >= -0.5) & (x <= lim.xlim) & (y >= -0.5) & (y <= lim.ylim);
        // `max` drops NaN: the clamped position is always in the image.
        let xc = x.max(0.0).min(lim.x0max + 1.0);
        let yc = y.max(0.0).min(lim.y0max + 1.0);
        // SAFETY: xc and yc are finite and in [0, 2^24) (clamped above; fits_i32), so they convert exactly;
        // non-negative, so truncation is the floor. (A plain `as` saturates, which does not vectorise.)
        let (xi, yi): (i32, i32) = unsafe { (xc.to_int_unchecked(), yc.to_int_unchecked()) };
        let x0 = xi.min(x0max);
        let y0 = yi.min(y0max);
        let fx = xc - x0 as f32;
        let fy = yc - y0 as f32;
        let i = (y0 * sw + x0) as usize;
        // SAFETY: 0 <= x0 <= sw - 2 and 0 <= y0 <= sh - 2, so i + sw + 1 <= sh * sw - 1 < len <= data.len(); and
        // sh * sw < 2^31 (fits_i32), so the index arithmetic does not overflow.
        let (a, b, c, d) = unsafe {
            (
                *data.get_unchecked(i),
                *data.get_unchecked(i + 1),
                *data.get_unchecked(i + lim.sw),
                *data.get_unchecked(i + lim.sw + 1),
            )
        };
        let top = a + (b - a) * fx;
        let bottom = c + (d - c) * fx;
        let v = top + (bottom - top) * fy;
        line[k].write(if inside { v } else { border });
    }
}

/// [`remap_row_body`] with checked indexing, for any size.
fn remap_row_checked(
    data: &[f32],
    lim: &RemapLimits,
    mx: &[f32],
    my: &[f32],
    line: &mut [MaybeUninit<f32>],
    border: f32,
) {
    let sw = lim.sw;
    for ((o, &x), &y) in line.iter_mut().zip(mx).zip(my) {
        let mut v = border;
        if x >= -0.5 && x <= lim.xlim && y >= -0.5 && y <= lim.ylim {
            let xc = x.max(0.0).min(lim.x0max + 1.0);
            let yc = y.max(0.0).min(lim.y0max + 1.0);
            let x0 = (xc as usize).min(lim.x0max as usize);
            let y0 = (yc as usize).min(lim.y0max as usize);
            let (fx, fy) = (xc - x0 as f32, yc - y0 as f32);
            if let Some(q) = data.get(y0 * sw + x0..y0 * sw + x0 + sw + 2) {
                let top = q[0] + (q[1] - q[0]) * fx;
                let bottom = q[sw] + (q[sw + 1] - q[sw]) * fx;
                v = top + (bottom - top) * fy;
            }
        }
        o.write(v);
    }
}

/// The median and 95th percentile (nearest rank) of a list of values; `None` when empty.
pub fn median_p95(values: &[f64]) -> Option<(f64, f64)> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    let median = if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) };
    let rank = ((P95 * n as f64).ceil() as usize).clamp(1, n);
    Some((median, v[rank - 1]))
}

/// The percentile reported beside the median.
const P95: f64 = 0.95;

/// The rectification of cameras `a` and `b` of a calibrated rig and the epipolar errors (pixels, one per corner)
/// of every frame both cameras saw (all the corners of their views, matched by frame id; `inputs` are the rig's
/// inputs, in the calibration's camera order).
pub fn rig_pair_epipolar(
    cal: &crate::calib::rig::RigCalibration,
    inputs: &[crate::calib::rig::RigCameraInput],
    a: usize,
    b: usize,
    alpha: f64,
) -> Result<(StereoRectification, Vec<f64>)> {
    let (Some(ca), Some(cb), Some(ia), Some(ib)) =
        (cal.cameras.get(a), cal.cameras.get(b), inputs.get(a), inputs.get(b))
    else {
        return Err(Error::InvalidArgument(format!("rig has no cameras {a} and {b}")));
    };
    let b_from_a = cb.cam_from_rig * ca.cam_from_rig.inverse();
    let rect = stereo_rectify(&ca.camera, &cb.camera, &b_from_a, alpha, None)?;
    let mut errors = Vec::new();
    for va in &ia.views {
        let Some(vb) = ib.views.iter().find(|v| v.frame == va.frame) else {
            continue;
        };
        for (pa, pb) in va.view.image.iter().zip(&vb.view.image) {
            if let Some(e) = rect.epipolar_error(&ca.camera, &cb.camera, pa, pb) {
                errors.push(e);
            }
        }
    }
    Ok((rect, errors))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::ModelKind;

    /// Rays on a grid wide enough to leave the models' one-to-one domain.
    const GRID: i32 = 60;
    /// Tangent of the widest ray's angle.
    const WIDEST: f64 = 2.0;

    #[test]
    fn fast_projection_matches_the_model() {
        let cams = [
            Camera::new(ModelKind::PinholeK1k2, vec![500.0, 501.0, 320.0, 240.0, -0.3, 0.1], 640, 480),
            Camera::new(
                ModelKind::PinholeRadtan4,
                vec![500.0, 501.0, 320.0, 240.0, -0.3, 0.1, 0.001, -0.002],
                640,
                480,
            ),
            Camera::new(
                ModelKind::PinholeRadtan5,
                vec![500.0, 501.0, 320.0, 240.0, 0.2, -0.4, 0.001, -0.002, 0.05],
                640,
                480,
            ),
            Camera::new(
                ModelKind::PinholeRational8,
                vec![500.0, 501.0, 320.0, 240.0, -0.3, 0.1, 0.001, -0.002, 0.01, 0.0, 0.0, 0.0],
                640,
                480,
            ),
        ];
        for cam in cams {
            let cam = cam.unwrap();
            let fast = FastRadtan::of(&cam).unwrap();
            let (mut decided, mut deferred) = (0, 0);
            let n = (2 * GRID + 1) as usize;
            let step = Vector3::new(WIDEST / GRID as f64, 0.0, 0.0);
            let (mut mx, mut my) = (vec![0f32; n], vec![0f32; n]);
            for j in -GRID..=GRID {
                let base = Vector3::new(-WIDEST, WIDEST * j as f64 / GRID as f64, 1.0);
                let any_deferred = fast.project_row(&base, &step, &mut mx, &mut my);
                let mut row_deferred = false;
                for (col, (&x, &y)) in mx.iter().zip(&my).enumerate() {
                    let ray = base + step * col as f64;
                    let q = cam.project(&ray);
                    match q {
                        Some(q) if !x.is_nan() => {
                            decided += 1;
                            let d = ((x as f64 - q.x).powi(2) + (y as f64 - q.y).powi(2)).sqrt();
                            // Computed in f32: a few ulps of the largest intermediate pixel value.
                            let scale = q.norm() + cam.params[0] + cam.params[2];
                            assert!(d < 1e-6 * scale, "{}: {ray:?}: ({x}, {y}) vs {q}", cam.model.name());
                        }
                        // Left to the model.
                        _ if x.is_nan() => {
                            deferred += 1;
                            row_deferred = true;
                        }
                        None => panic!("{}: {ray:?}: fast path gave ({x}, {y}), the model nothing", cam.model.name()),
                        Some(_) => unreachable!(),
                    }
                }
                assert_eq!(any_deferred, row_deferred);
            }
            assert!(decided > 0 && deferred > 0, "{decided} {deferred}");
            // Behind the camera: NaN, decided (no pixel to defer).
            let (mut bx, mut by) = ([0f32; 1], [0f32; 1]);
            assert!(!fast.project_row(&Vector3::new(0.0, 0.0, -1.0), &step, &mut bx, &mut by));
            assert!(bx[0].is_nan() && by[0].is_nan());
        }
    }

    #[test]
    fn remap_kernels_agree() {
        // Positions inside, on and past every edge, NaN and infinities, on a row whose length is not a multiple of
        // eight (the vector kernel's tail goes through the scalar one).
        let (sw, sh) = (37usize, 23usize);
        let data: Vec<f32> = (0..sw * sh).map(|i| ((i * 7919) % 251) as f32).collect();
        let lim = RemapLimits::new(sw, sh);
        let mut rng = crate::synth::rng::Rng::new(7);
        let specials = [
            -0.5,
            -0.50001,
            0.0,
            35.0,
            35.5,
            36.0,
            36.5,
            36.50001,
            21.5,
            22.0,
            22.5,
            22.6,
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            -1e9,
            1e9,
        ];
        let n = 203;
        let mut mx = Vec::with_capacity(n);
        let mut my = Vec::with_capacity(n);
        for k in 0..n {
            let pick = |r: &mut crate::synth::rng::Rng, lim: f64| {
                if k % 3 == 0 {
                    specials[(r.uniform(0.0, specials.len() as f64) as usize).min(specials.len() - 1)]
                } else {
                    r.uniform(-2.0, lim + 2.0) as f32
                }
            };
            mx.push(pick(&mut rng, sw as f64));
            my.push(pick(&mut rng, sh as f64));
        }
        let run = |kernel: &dyn Fn(&mut [MaybeUninit<f32>])| -> Vec<f32> {
            let mut out = vec![MaybeUninit::new(f32::NAN); n];
            kernel(&mut out);
            // Initialised above (and every value written by the kernel).
            out.into_iter().map(|v| unsafe { v.assume_init() }).collect()
        };
        let fast = run(&|o| remap_row(&data, &lim, &mx, &my, o, -7.0));
        let scalar = run(&|o| remap_row_body(&data, &lim, &mx, &my, o, -7.0));
        let checked = run(&|o| remap_row_checked(&data, &lim, &mx, &my, o, -7.0));
        assert!(fast.iter().chain(&scalar).chain(&checked).all(|v| !v.is_nan()), "a value was not written");
        let mut border = 0;
        for k in 0..n {
            // Fused multiply-adds round differently: a few ulps of 250.
            assert!((fast[k] - scalar[k]).abs() < 1e-4, "{k}: ({}, {}): {} vs {}", mx[k], my[k], fast[k], scalar[k]);
            assert!(
                (checked[k] - scalar[k]).abs() < 1e-4,
                "{k}: ({}, {}): {} vs {}",
                mx[k],
                my[k],
                checked[k],
                scalar[k]
            );
            let inside = mx[k] >= -0.5 && mx[k] <= 36.5 && my[k] >= -0.5 && my[k] <= 22.5;
            assert_eq!(scalar[k] == -7.0, !inside, "{k}: ({}, {})", mx[k], my[k]);
            border += usize::from(!inside);
        }
        assert!(border > 10 && border < n - 10, "{border}");
    }

    #[test]
    fn fast_kannala_brandt_matches_the_model() {
        // The ROS fisheye lens, and one whose model folds back inside the field of view.
        for k in [[-0.0321, -0.0181, 0.0011, 0.0013], [0.05, -0.3, 0.0, 0.0]] {
            let cam = Camera::new(
                ModelKind::KannalaBrandt,
                vec![290.1, 289.3, 400.0, 274.1, k[0], k[1], k[2], k[3]],
                800,
                503,
            )
            .unwrap();
            let fast = FastKb::of(&cam).unwrap();
            // Rays over the whole sphere but the poles: x from -3 to 3, y and z = +-1, in rows.
            let n = 241;
            let step = Vector3::new(6.0 / (n - 1) as f64, 0.0, 0.0);
            let (mut mx, mut my) = (vec![0f32; n], vec![0f32; n]);
            let (mut decided, mut deferred) = (0, 0);
            for z in [1.0, 0.3, -0.2, -1.0] {
                for j in -40..=40 {
                    let base = Vector3::new(-3.0, j as f64 * 0.05, z);
                    let any = project_row_kb(&fast, &base, &step, &mut mx, &mut my);
                    let mut row_deferred = false;
                    for (col, (&x, &y)) in mx.iter().zip(&my).enumerate() {
                        let ray = base + step * col as f64;
                        if x.is_nan() {
                            deferred += 1;
                            row_deferred = true;
                            continue;
                        }
                        decided += 1;
                        let q = cam.project(&ray).unwrap_or_else(|| panic!("{ray:?}: fast path gave ({x}, {y})"));
                        let d = ((x as f64 - q.x).powi(2) + (y as f64 - q.y).powi(2)).sqrt();
                        // f32 and an arctangent good to 1.5e-7 rad: about 1e-6 of the pixel's distance from the
                        // origin plus 1000 px (the rays behind the camera land thousands of pixels out).
                        assert!(d < 1e-6 * (q.norm() + 1000.0), "{k:?} {ray:?}: ({x}, {y}) vs {q}: {d:e}");
                    }
                    assert_eq!(any, row_deferred);
                }
            }
            eprintln!("{k:?}: {decided} decided, {deferred} left to the model, theta_max {}", fast.theta_max);
            // Both paths are exercised (the second lens folds back at 53 degrees: most rays go to the model).
            assert!(decided > 1000 && deferred > 0, "{decided} {deferred}");
        }
    }
}
