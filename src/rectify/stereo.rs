//! Stereo rectification (Bouguet-style) of a pair of cameras of any central model of the registry. The
//! definitions (the rectification, the `alpha` control, the valid regions) are in the module documentation of
//! [`crate::rectify`] and in `docs/rectify.md`; a camera whose model is not central is refused with
//! [`Error::NotCentral`].

use nalgebra::{Isometry3, Matrix3, Matrix3x4, Matrix4, Rotation3, UnitQuaternion, Vector2, Vector3, Vector4};

use super::maps::UndistortMap;
use crate::camera::Camera;
use crate::error::{Error, Result};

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
            "camera {name}: its image border does not unproject in front of the rectified cameras (is the relative \
             rotation too large?)"
        )));
    }
    Ok((outer, inner))
}

/// Rectifies a pair of cameras (any central models) given `cam1_from_cam0`; `alpha` in `[0, 1]` chooses the
/// field of view (module docs), `size` the output image size (default: camera 0's). A camera whose model is not
/// central gives [`Error::NotCentral`].
pub fn stereo_rectify(
    cam0: &Camera,
    cam1: &Camera,
    cam1_from_cam0: &Isometry3<f64>,
    alpha: f64,
    size: Option<(u32, u32)>,
) -> Result<StereoRectification> {
    for (name, cam) in [("0", cam0), ("1", cam1)] {
        require_central(cam, name, "stereo rectification")?;
    }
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

/// [`Error::NotCentral`] unless `camera`'s model is central.
pub(crate) fn require_central(camera: &Camera, name: &str, what: &'static str) -> Result<()> {
    if camera.is_central() {
        Ok(())
    } else {
        Err(Error::NotCentral { what, camera: name.to_string(), model: camera.model.name() })
    }
}

impl StereoRectification {
    /// The common rectified pinhole matrix `K` (the left 3x3 block of `P1`).
    pub fn k(&self) -> Matrix3<f64> {
        self.p1.fixed_view::<3, 3>(0, 0).into_owned()
    }
    /// A source pixel of camera `index` (0 or 1) in its rectified image; `None` where the model does not
    /// unproject, the ray points behind the rectified camera, or the camera is not central (its rays have no
    /// common centre to rectify; [`stereo_rectify`] refuses such cameras).
    pub fn rectify_point(&self, camera: &Camera, index: usize, pixel: &Vector2<f64>) -> Option<Vector2<f64>> {
        if !camera.is_central() {
            return None;
        }
        let r = if index == 0 { &self.r1 } else { &self.r2 };
        let ray = r * camera.unproject(pixel)?.direction;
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
    /// The maps of camera `index` (0 or 1); [`Error::NotCentral`] for a camera whose model is not central.
    pub fn map(&self, camera: &Camera, index: usize) -> Result<UndistortMap> {
        require_central(camera, &index.to_string(), "a rectification map")?;
        let r = if index == 0 { &self.r1 } else { &self.r2 };
        UndistortMap::new(camera, &self.k(), r, self.width, self.height)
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
