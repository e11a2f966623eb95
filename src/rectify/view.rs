//! Virtual views: a virtual camera that looks through a real one (`docs/rectify.md`, "Views").
//!
//! A [`View`] is an output image of `width x height` pixels, a projection, a field of view and a direction. Its
//! pixel `(u, v)` (pixel centres at integers, `(0, 0)` the top-left one) sees the ray `d_view` in the view's frame
//! and the ray `cam_from_view d_view` in the source camera's frame, with `c = ((W - 1) / 2, (H - 1) / 2)`:
//!
//! | projection | pixel scale `f` | ray `d_view` of pixel `(u, v)`, `a = (u - c.x) / f`, `b = (v - c.y) / f` |
//! |---|---|---|
//! | `perspective` | `f = W / (2 tan(fov / 2))` pixels | `(a, b, 1)` (a pinhole `K = [[f, 0, c.x], [0, f, c.y], [0, 0, 1]]`) |
//! | `cylindrical` | `f = W / fov` pixels per radian | `(sin a, b, cos a)`: longitude `a` about the view's y axis, `b` the height on the unit cylinder |
//! | `equirectangular` | `f = W / fov` pixels per radian | `(cos b sin a, sin b, cos b cos a)`: longitude `a`, latitude `b` (down positive) |
//!
//! `fov` is the horizontal field of view spanned by the `W` pixels' area (from the left edge of pixel 0 to the
//! right edge of pixel `W - 1`); the vertical one follows from `H` with square pixels. Limits: perspective
//! below 180 degrees; cylindrical and equirectangular at most 360 degrees, and an equirectangular view at most
//! 180 degrees high.
//!
//! The direction: `cam_from_view = Ry(yaw) Rx(pitch) Rz(roll)` (rotations about the camera's y, x and z axes),
//! so that a positive yaw turns the view's axis to the right (+x of the camera), a positive pitch turns it up
//! (-y), and a positive roll turns the view's x axis towards its y axis (clockwise as the image is seen).
//! [`View::rect_from_cam`] is its transpose (`view.json`'s `R`, as OpenCV's `R` of `initUndistortRectifyMap`).

use std::f64::consts::PI;

use nalgebra::{Matrix3, Rotation3, Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// What an output image of rays is: its size and the ray of each pixel, in the source camera's frame.
///
/// [`View`] is one; so is a rectified camera of a stereo pair. The dense maps and the tiled maps of this module
/// take any of them.
pub trait OutputRays: Sync {
    /// Output width and height, pixels.
    fn size(&self) -> (u32, u32);
    /// The ray (any positive length) in the source camera's frame seen by output pixel `(u, v)`; `None` where the
    /// output has no ray there.
    fn ray(&self, u: f64, v: f64) -> Option<Vector3<f64>>;
    /// For outputs whose rays are `M (u, v, 1)` (pinholes): `M`. The maps then use the models' fast row paths.
    fn linear(&self) -> Option<Matrix3<f64>> {
        None
    }
}

/// The projection of a [`View`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Projection {
    /// A pinhole: straight lines stay straight.
    Perspective,
    /// Longitude across, height on a cylinder down: wide horizontal panoramas.
    Cylindrical,
    /// Longitude across, latitude down: any field of view up to the whole sphere.
    Equirectangular,
}

impl Projection {
    /// The name used on the command line and in `view.json`.
    pub fn name(self) -> &'static str {
        match self {
            Projection::Perspective => "perspective",
            Projection::Cylindrical => "cylindrical",
            Projection::Equirectangular => "equirectangular",
        }
    }
    /// Parses [`Projection::name`].
    pub fn from_name(name: &str) -> Result<Self> {
        [Projection::Perspective, Projection::Cylindrical, Projection::Equirectangular]
            .into_iter()
            .find(|p| p.name() == name)
            .ok_or_else(|| {
                Error::InvalidArgument(format!(
                    "unknown projection '{name}' (expected perspective, cylindrical or equirectangular)"
                ))
            })
    }
}

/// A virtual view (see the module's documentation for the exact definitions).
#[derive(Clone, Debug, PartialEq)]
pub struct View {
    /// The projection.
    pub projection: Projection,
    /// Output width, pixels.
    pub width: u32,
    /// Output height, pixels.
    pub height: u32,
    /// Pixel scale `f` (pixels, or pixels per radian).
    pub f: f64,
    /// The centre `c`, pixels.
    pub c: Vector2<f64>,
    /// `cam_from_view`.
    pub cam_from_view: Matrix3<f64>,
}

/// Largest output side of a view, pixels.
pub const MAX_VIEW_SIDE: u32 = 1 << 15;

impl View {
    /// A view of `width x height` pixels spanning `fov_deg` horizontally, turned by `yaw`, `pitch`, `roll`
    /// (degrees). Refuses fields of view the projection cannot span and empty or huge sizes.
    pub fn new(
        projection: Projection,
        fov_deg: f64,
        width: u32,
        height: u32,
        yaw_deg: f64,
        pitch_deg: f64,
        roll_deg: f64,
    ) -> Result<Self> {
        if width == 0 || height == 0 || width > MAX_VIEW_SIDE || height > MAX_VIEW_SIDE {
            return Err(Error::InvalidArgument(format!(
                "view size {width}x{height}: each side must be 1 to {MAX_VIEW_SIDE} pixels"
            )));
        }
        if ![yaw_deg, pitch_deg, roll_deg].iter().all(|a| a.is_finite()) {
            return Err(Error::InvalidArgument("view direction: yaw, pitch and roll must be finite".into()));
        }
        let max_fov = match projection {
            Projection::Perspective => 180.0,
            _ => 360.0,
        };
        let open = projection == Projection::Perspective;
        if !fov_deg.is_finite() || fov_deg <= 0.0 || fov_deg > max_fov || (open && fov_deg >= max_fov) {
            return Err(Error::InvalidArgument(format!(
                "a {} view's field of view must be above 0 and {} {max_fov} degrees, got {fov_deg}",
                projection.name(),
                if open { "below" } else { "at most" }
            )));
        }
        let fov = fov_deg.to_radians();
        let (w, h) = (width as f64, height as f64);
        let f = match projection {
            Projection::Perspective => w / (2.0 * (fov / 2.0).tan()),
            _ => w / fov,
        };
        if projection == Projection::Equirectangular && h / f > PI * (1.0 + 1e-12) {
            return Err(Error::InvalidArgument(format!(
                "an equirectangular view of {fov_deg} degrees across {width} pixels is {:.1} degrees high at {height} \
                 pixels; at most 180 degrees",
                (h / f).to_degrees()
            )));
        }
        let rot = |axis: Vector3<f64>, deg: f64| {
            Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), deg.to_radians())
        };
        let cam_from_view =
            (rot(Vector3::y(), yaw_deg) * rot(Vector3::x(), pitch_deg) * rot(Vector3::z(), roll_deg)).into_inner();
        Ok(Self { projection, width, height, f, c: Vector2::new((w - 1.0) / 2.0, (h - 1.0) / 2.0), cam_from_view })
    }

    /// `rect_from_cam`: the rotation from the source camera's frame into the view's.
    pub fn rect_from_cam(&self) -> Matrix3<f64> {
        self.cam_from_view.transpose()
    }

    /// The pinhole matrix of a perspective view; `None` for the others.
    pub fn k(&self) -> Option<Matrix3<f64>> {
        (self.projection == Projection::Perspective)
            .then(|| Matrix3::new(self.f, 0.0, self.c.x, 0.0, self.f, self.c.y, 0.0, 0.0, 1.0))
    }

    /// The ray in the view's own frame (unit length except for perspective, whose `z` is 1) of pixel `(u, v)`;
    /// `None` past the projection's domain (a longitude beyond +-180 degrees, a latitude beyond +-90).
    pub fn ray_in_view(&self, u: f64, v: f64) -> Option<Vector3<f64>> {
        let (a, b) = ((u - self.c.x) / self.f, (v - self.c.y) / self.f);
        match self.projection {
            Projection::Perspective => Some(Vector3::new(a, b, 1.0)),
            Projection::Cylindrical => (a.abs() <= PI).then(|| Vector3::new(a.sin(), b, a.cos())),
            Projection::Equirectangular => (a.abs() <= PI && b.abs() <= PI / 2.0)
                .then(|| Vector3::new(b.cos() * a.sin(), b.sin(), b.cos() * a.cos())),
        }
    }

    /// The output pixel of a ray in the source camera's frame: the inverse of [`OutputRays::ray`]. `None` for a ray
    /// the view cannot show (behind a perspective view, straight up or down for a cylinder).
    pub fn pixel(&self, ray_in_cam: &Vector3<f64>) -> Option<Vector2<f64>> {
        let d = self.rect_from_cam() * ray_in_cam;
        let (a, b) = match self.projection {
            Projection::Perspective => {
                if d.z <= 0.0 {
                    return None;
                }
                (d.x / d.z, d.y / d.z)
            }
            Projection::Cylindrical => {
                let r = d.x.hypot(d.z);
                if r <= 0.0 {
                    return None;
                }
                (d.x.atan2(d.z), d.y / r)
            }
            Projection::Equirectangular => {
                let n = d.norm();
                if n <= 0.0 {
                    return None;
                }
                (d.x.atan2(d.z), (d.y / n).clamp(-1.0, 1.0).asin())
            }
        };
        Some(Vector2::new(self.c.x + self.f * a, self.c.y + self.f * b))
    }
}

impl OutputRays for View {
    fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }
    fn ray(&self, u: f64, v: f64) -> Option<Vector3<f64>> {
        self.ray_in_view(u, v).map(|d| self.cam_from_view * d)
    }
    fn linear(&self) -> Option<Matrix3<f64>> {
        let k = self.k()?;
        Some(self.cam_from_view * k.try_inverse()?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pixels_and_rays_are_inverse_for_every_projection() {
        for projection in [Projection::Perspective, Projection::Cylindrical, Projection::Equirectangular] {
            let view = View::new(projection, 120.0, 400, 200, 20.0, -10.0, 5.0).unwrap();
            for (u, v) in [(0.0, 0.0), (399.0, 199.0), (123.4, 56.7), (199.5, 99.5)] {
                let ray = view.ray(u, v).unwrap();
                let p = view.pixel(&ray).unwrap();
                assert!((p - Vector2::new(u, v)).norm() < 1e-9, "{projection:?} ({u}, {v}) -> {p}");
            }
        }
    }

    #[test]
    fn the_field_of_view_spans_the_width_and_the_angles_turn_the_axis_as_documented() {
        let view = View::new(Projection::Perspective, 90.0, 101, 51, 0.0, 0.0, 0.0).unwrap();
        // The left edge of pixel 0 is at u = -0.5: 45 degrees left.
        let edge = view.ray(-0.5, 25.0).unwrap();
        assert!((edge.x.atan2(edge.z).to_degrees() + 45.0).abs() < 1e-9);
        let eq = View::new(Projection::Equirectangular, 360.0, 360, 180, 0.0, 0.0, 0.0).unwrap();
        let left = eq.ray(-0.5, 89.5).unwrap();
        assert!((left - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-9, "{left}");
        let c = |yaw, pitch, roll| View::new(Projection::Perspective, 60.0, 11, 11, yaw, pitch, roll).unwrap();
        let axis = c(30.0, 0.0, 0.0).ray(5.0, 5.0).unwrap();
        assert!(axis.x > 0.0 && (axis.x.atan2(axis.z).to_degrees() - 30.0).abs() < 1e-9, "yaw right: {axis}");
        let up = c(0.0, 20.0, 0.0).ray(5.0, 5.0).unwrap();
        assert!(up.y < 0.0 && ((-up.y).atan2(up.z).to_degrees() - 20.0).abs() < 1e-9, "pitch up: {up}");
        let x_axis = c(0.0, 0.0, 10.0).cam_from_view * Vector3::x();
        assert!(x_axis.y > 0.0, "roll turns x towards y: {x_axis}");
    }

    #[test]
    fn fields_of_view_a_projection_cannot_span_are_refused() {
        assert!(View::new(Projection::Perspective, 180.0, 10, 10, 0.0, 0.0, 0.0).is_err());
        assert!(View::new(Projection::Cylindrical, 361.0, 10, 10, 0.0, 0.0, 0.0).is_err());
        assert!(View::new(Projection::Equirectangular, 360.0, 100, 60, 0.0, 0.0, 0.0).is_err());
        assert!(View::new(Projection::Equirectangular, 360.0, 100, 50, 0.0, 0.0, 0.0).is_ok());
        assert!(View::new(Projection::Perspective, f64::NAN, 10, 10, 0.0, 0.0, 0.0).is_err());
        assert!(View::new(Projection::Perspective, 90.0, 0, 10, 0.0, 0.0, 0.0).is_err());
        let msg = Projection::from_name("fisheye").unwrap_err().to_string();
        assert!(msg.contains("fisheye") && msg.contains("equirectangular"), "{msg}");
    }
}
