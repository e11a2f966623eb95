//! The rectified cameras of a pair: their projection (perspective or longitude-latitude), the ray of each
//! rectified pixel ([`RectifiedRays`], an [`OutputRays`], so that dense and tiled maps are built from it), the
//! rectified pixel of a ray, and the point of a rectified pixel and its disparity.
//!
//! Both rectified cameras share one scale `f` and centre `c = (cx, cy)`; in the rectified frame (`rect`, see
//! [`crate::rectify`]) camera 1's centre is at `s B e` from camera 0's, `e` the baseline axis (`x` for a horizontal
//! pair, `y` for a vertical one), `B` the baseline and `s = +-1`.
//!
//! - **perspective**: the pinhole `K = [[f, 0, cx], [0, f, cy], [0, 0, 1]]`; ray `(a, b, 1)` with
//!   `a = (u - cx) / f`, `b = (v - cy) / f`.
//! - **equirectangular** (longitude-latitude about the baseline), `f` in pixels per radian. Horizontal pair: the
//!   ray `d = (sin a, cos a sin b, cos a cos b)` has column `u = cx + f a` (`a` in `[-90, 90]` degrees, the angle
//!   out of the plane perpendicular to the baseline) and row `v = cy + f b` (`b` in `[-180, 180]`, the angle about
//!   the baseline axis `x`). Every epipolar plane contains the baseline and so has one `b`: corresponding points
//!   share a row over the whole sphere. Vertical pair: `x` and `y` swap, `d = (cos a sin b, sin a, cos a cos b)`
//!   with row `v = cy + f a` and column `u = cx + f b` (the angle about `y`). Rows (columns) wrap at
//!   `b = +-180` degrees, straight behind the pair.
//!
//! The disparity `d = u0 - u1` (`v0 - v1` for a vertical pair) in pixels is, for equirectangular, an angle:
//! `delta = d / f = a0 - a1` is the parallax, the angle the baseline subtends at the point, and the point's distance
//! from camera 0 is `r0 = s B cos(a1) / sin(delta)` (the sine rule in the epipolar plane), so range, not depth, is
//! about inversely proportional to disparity, and more so near the epipoles (`cos a1`). [`RectifiedRays::point`]
//! computes it; perspective pairs use `Q` (`X = (u - cx) B / d`, ..., `Z = f B / d` for `s = 1`).

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{Matrix3, Vector2, Vector3};
use serde::{Deserialize, Serialize};

use super::stereo::Layout;
use super::view::OutputRays;
use crate::error::{Error, Result};

/// The projection of a rectified pair.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StereoProjection {
    /// A common pinhole: straight lines stay straight; the field of view is below 180 degrees.
    #[default]
    Perspective,
    /// Longitude-latitude about the baseline: epipolar lines are rows (columns) over the whole sphere.
    Equirectangular,
}

impl StereoProjection {
    /// The name used on the command line and in the calibration file.
    pub fn name(self) -> &'static str {
        match self {
            StereoProjection::Perspective => "perspective",
            StereoProjection::Equirectangular => "equirectangular",
        }
    }
    /// Parses [`StereoProjection::name`].
    pub fn from_name(name: &str) -> Result<Self> {
        [StereoProjection::Perspective, StereoProjection::Equirectangular]
            .into_iter()
            .find(|p| p.name() == name)
            .ok_or_else(|| {
                Error::InvalidArgument(format!(
                    "unknown rectified projection '{name}' (expected perspective or equirectangular)"
                ))
            })
    }
}

/// One rectified camera of a pair (camera 0 or 1): the ray of each of its pixels in the source camera's frame
/// ([`OutputRays`]) and the inverse ([`RectifiedRays::pixel`]). See the module's documentation for the
/// definitions.
#[derive(Clone, Debug, PartialEq)]
pub struct RectifiedRays {
    /// `rect_from_cam`: `R1` for camera 0, `R2` for camera 1.
    pub rect_from_cam: Matrix3<f64>,
    /// The projection.
    pub projection: StereoProjection,
    /// Horizontal or vertical pair (which angle runs along the rows for equirectangular).
    pub layout: Layout,
    /// Scale: pixels (perspective) or pixels per radian (equirectangular).
    pub f: f64,
    /// Centre `(cx, cy)`, pixels.
    pub c: Vector2<f64>,
    /// Output width, pixels.
    pub width: u32,
    /// Output height, pixels.
    pub height: u32,
}

impl RectifiedRays {
    /// The pinhole `K` (perspective), or the same matrix of `f` and `c` (equirectangular).
    pub fn k(&self) -> Matrix3<f64> {
        Matrix3::new(self.f, 0.0, self.c.x, 0.0, self.f, self.c.y, 0.0, 0.0, 1.0)
    }

    /// The ray in the rectified frame of pixel `(u, v)` (unit length for equirectangular, `z = 1` for
    /// perspective); `None` past the equirectangular domain (`|a| > 90`, `|b| > 180` degrees).
    pub fn ray_in_rect(&self, u: f64, v: f64) -> Option<Vector3<f64>> {
        let (x, y) = ((u - self.c.x) / self.f, (v - self.c.y) / self.f);
        match self.projection {
            StereoProjection::Perspective => Some(Vector3::new(x, y, 1.0)),
            StereoProjection::Equirectangular => {
                // (a, b): the angle out of the planes through the baseline's perpendicular, the angle about it.
                let (a, b) = match self.layout {
                    Layout::Horizontal => (x, y),
                    Layout::Vertical => (y, x),
                };
                if a.abs() > FRAC_PI_2 || b.abs() > PI {
                    return None;
                }
                let (along, across) = (a.sin(), a.cos());
                let (side, front) = (across * b.sin(), across * b.cos());
                Some(match self.layout {
                    Layout::Horizontal => Vector3::new(along, side, front),
                    Layout::Vertical => Vector3::new(side, along, front),
                })
            }
        }
    }

    /// The rectified pixel of a ray in the rectified frame: the inverse of [`RectifiedRays::ray_in_rect`].
    /// `None` for a zero or non-finite ray, and behind a perspective camera (`z <= 0`).
    pub fn pixel_of_rect_ray(&self, d: &Vector3<f64>) -> Option<Vector2<f64>> {
        if !d.iter().all(|v| v.is_finite()) {
            return None;
        }
        let (x, y) = match self.projection {
            StereoProjection::Perspective => {
                if d.z <= 0.0 {
                    return None;
                }
                (d.x / d.z, d.y / d.z)
            }
            StereoProjection::Equirectangular => {
                if d.norm() <= 0.0 {
                    return None;
                }
                match self.layout {
                    Layout::Horizontal => (d.x.atan2(d.y.hypot(d.z)), d.y.atan2(d.z)),
                    Layout::Vertical => (d.x.atan2(d.z), d.y.atan2(d.x.hypot(d.z))),
                }
            }
        };
        Some(Vector2::new(self.c.x + self.f * x, self.c.y + self.f * y))
    }

    /// The rectified pixel of a ray in the source camera's frame.
    pub fn pixel(&self, ray_in_cam: &Vector3<f64>) -> Option<Vector2<f64>> {
        self.pixel_of_rect_ray(&(self.rect_from_cam * ray_in_cam))
    }

    /// The point in camera 0's rectified frame seen at pixel `(u, v)` of camera 0 with disparity `d` (pixels,
    /// `u0 - u1` or `v0 - v1`), camera 1's centre at `signed_baseline e` (the module's documentation). For
    /// equirectangular: the sine rule; `None` where the two rays do not meet in front (`r0` not positive and
    /// finite) or the pixel is outside the projection's domain. For perspective: the intersection as `Q` gives
    /// it (`None` at zero disparity).
    pub fn point(&self, u: f64, v: f64, d: f64, signed_baseline: f64) -> Option<Vector3<f64>> {
        match self.projection {
            StereoProjection::Perspective => {
                if d == 0.0 {
                    return None;
                }
                let z = self.f * signed_baseline / d;
                Some(Vector3::new((u - self.c.x) * z / self.f, (v - self.c.y) * z / self.f, z))
            }
            StereoProjection::Equirectangular => {
                let ray = self.ray_in_rect(u, v)?;
                let a0 = match self.layout {
                    Layout::Horizontal => (u - self.c.x) / self.f,
                    Layout::Vertical => (v - self.c.y) / self.f,
                };
                let delta = d / self.f;
                let r0 = signed_baseline * (a0 - delta).cos() / delta.sin();
                (r0.is_finite() && r0 > 0.0).then(|| ray * r0)
            }
        }
    }
}

impl OutputRays for RectifiedRays {
    fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }
    fn ray(&self, u: f64, v: f64) -> Option<Vector3<f64>> {
        self.ray_in_rect(u, v).map(|d| self.rect_from_cam.transpose() * d)
    }
    fn linear(&self) -> Option<Matrix3<f64>> {
        if self.projection != StereoProjection::Perspective {
            return None;
        }
        Some(self.rect_from_cam.transpose() * self.k().try_inverse()?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rays(projection: StereoProjection, layout: Layout) -> RectifiedRays {
        let rect_from_cam = nalgebra::Rotation3::from_euler_angles(0.1, -0.2, 0.05).into_inner();
        RectifiedRays {
            rect_from_cam,
            projection,
            layout,
            f: 180.0 / PI * 2.0,
            c: Vector2::new(179.5, 179.5),
            width: 360,
            height: 360,
        }
    }

    #[test]
    fn pixels_and_rays_are_inverse_and_equirectangular_rows_are_angles_about_the_baseline() {
        for projection in [StereoProjection::Perspective, StereoProjection::Equirectangular] {
            for layout in [Layout::Horizontal, Layout::Vertical] {
                let r = rays(projection, layout);
                for (u, v) in [(0.0, 0.0), (359.0, 359.0), (12.3, 300.7), (179.5, 20.0)] {
                    let ray = r.ray(u, v).unwrap();
                    let p = r.pixel(&ray).unwrap();
                    assert!((p - Vector2::new(u, v)).norm() < 1e-9, "{projection:?} {layout:?} ({u}, {v}) -> {p}");
                }
            }
        }
        // Horizontal equirectangular: a row is a plane through the x axis (every ray of row v is perpendicular to
        // that plane's normal (0, cos b, -sin b)); the column is the angle out of the y-z plane.
        let r = rays(StereoProjection::Equirectangular, Layout::Horizontal);
        let b = (100.0 - r.c.y) / r.f;
        let normal = Vector3::new(0.0, b.cos(), -b.sin());
        for u in [0.0, 50.0, 179.5, 359.0] {
            let d = r.ray_in_rect(u, 100.0).unwrap();
            assert!(d.dot(&normal).abs() < 1e-15 && (d.norm() - 1.0).abs() < 1e-15);
            assert!((d.x.asin() - (u - r.c.x) / r.f).abs() < 1e-12);
        }
        // Vertical: a column is a plane through the y axis.
        let r = rays(StereoProjection::Equirectangular, Layout::Vertical);
        let b = (40.0 - r.c.x) / r.f;
        let normal = Vector3::new(b.cos(), 0.0, -b.sin());
        for v in [0.0, 179.5, 359.0] {
            assert!(r.ray_in_rect(40.0, v).unwrap().dot(&normal).abs() < 1e-15);
        }
        // Past the domain.
        let wide = RectifiedRays { f: 50.0, ..rays(StereoProjection::Equirectangular, Layout::Horizontal) };
        assert!(wide.ray_in_rect(179.5 + 50.0 * 1.6, 179.5).is_none());
        assert!(wide.ray_in_rect(179.5, 179.5 + 50.0 * 3.2).is_none());
        assert!(rays(StereoProjection::Perspective, Layout::Horizontal).pixel_of_rect_ray(&-Vector3::z()).is_none());
    }

    #[test]
    fn the_point_of_a_disparity_is_the_intersection_of_the_two_rays() {
        for layout in [Layout::Horizontal, Layout::Vertical] {
            for s in [1.0, -1.0] {
                let mut r = rays(StereoProjection::Equirectangular, layout);
                r.rect_from_cam = Matrix3::identity();
                let e = match layout {
                    Layout::Horizontal => Vector3::x(),
                    Layout::Vertical => Vector3::y(),
                };
                let baseline = 0.12;
                let c1 = e * (s * baseline);
                // Points all around, up to 80 degrees off axis and beyond.
                for p in [
                    Vector3::new(0.3, -0.2, 2.0),
                    Vector3::new(-4.0, 1.0, 0.5),
                    Vector3::new(2.0, 3.0, -0.4),
                    Vector3::new(0.0, 0.01, 0.3),
                ] {
                    let px0 = r.pixel_of_rect_ray(&p).unwrap();
                    let px1 = r.pixel_of_rect_ray(&(p - c1)).unwrap();
                    let d = match layout {
                        Layout::Horizontal => {
                            assert!((px0.y - px1.y).abs() < 1e-9);
                            px0.x - px1.x
                        }
                        Layout::Vertical => {
                            assert!((px0.x - px1.x).abs() < 1e-9);
                            px0.y - px1.y
                        }
                    };
                    assert!(d * s > 0.0, "{layout:?} {s}: disparity {d}");
                    let got = r.point(px0.x, px0.y, d, s * baseline).unwrap();
                    assert!((got - p).norm() < 1e-9 * p.norm(), "{layout:?} {s}: {got} vs {p}");
                    // The wrong sign of disparity meets behind.
                    assert!(r.point(px0.x, px0.y, -d, s * baseline).is_none());
                }
            }
        }
    }
}
