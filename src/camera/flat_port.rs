//! A camera behind a flat port as one parameter vector: the solvers' view of [`super::housing::FlatPort`]
//! (issue 11). Non-central: a pixel's ray starts on the port's outer surface.
//!
//! ```text
//! pixel = base(params_base, v(X)),   v = u r_hat + sqrt(1 - u^2) n
//! n = (port_nx, port_ny, 1) / |(port_nx, port_ny, 1)|,  z = n . X,  rho = X - z n,  r = |rho|,  r_hat = rho / r
//! F(u) = d T(u) + t T(kg u) + (z - d - t) T(kw u) - r = 0,  T(s) = s / sqrt(1 - s^2),
//! kg = n_inside / n_glass,  kw = n_inside / n_water
//! ```
//! `v` is the unit direction, in the camera frame, of the ray inside the housing that reaches the point `X` in the
//! water after refracting at the inner (`n . x = d`) and outer (`n . x = d + t`) surfaces; `u` is the sine of its
//! angle to the port's normal, solved by [`FlatPort::inside_direction`]. The base model is any central model of the
//! registry (as calibrated in air).
//!
//! **Parameter order:** the base model's parameters, then `port_nx port_ny port_distance port_thickness n_inside
//! n_glass n_water` ([`PORT_PARAMS`]): the normal as its slopes `n_x / n_z`, `n_y / n_z` (a port faces forward,
//! `n_z > 0`), the distance `d` from the camera's centre to the inner surface and the thickness `t` in metres,
//! the three refractive indices.
//!
//! **Jacobians** by the implicit function theorem: `du/dθ = -F_θ / F_u` for every quantity `θ` that `F` depends
//! on (`r`, `z`, `d`, `t`, `kg`, `kw`), then the chain rule through `v`, `r_hat`, `n` and the base model's own
//! Jacobians. [`CameraModel::project_dual`] is the same projection over dual numbers (the solved `u` corrected by
//! one Newton step in duals, which carries the exact derivative); the tests check one against the other.
//!
//! Not in the registry ([`super::MODELS`]): a calibration file keeps the base model and its `housing` entry apart,
//! so every reader sees the camera as calibrated in air and the port (`docs/file-format.md`). The solvers take
//! [`FlatPortModel::of`] and [`FlatPortModel::params`] as they take a registry model.

use nalgebra::{Matrix2x3, Matrix2xX, Matrix3, Vector2, Vector3};

use super::dual::{values, Dual};
use super::housing::{port_models, FlatPort, PortKind, PortModel};
use super::{CameraModel, ModelKind, ProjectJacobians, Ray, MODELS};
use crate::error::{Error, Result};

/// The port's parameters after the base model's, in order.
pub const PORT_PARAMS: [&str; 7] =
    ["port_nx", "port_ny", "port_distance", "port_thickness", "n_inside", "n_glass", "n_water"];

/// The flat port kind of [`PortModel`].
pub enum FlatKind {}

impl PortKind for FlatKind {
    const NAME: &'static str = "flat port";
    const PARAMS: &'static [&'static str] = &PORT_PARAMS;
}

/// A registry model behind a flat port (see the module documentation).
pub type FlatPortModel = PortModel<FlatKind>;

/// One [`FlatPortModel`] per registry row, in the registry's order.
static FLAT_PORT_MODELS: [FlatPortModel; MODELS.len()] = port_models();

impl FlatPortModel {
    /// The model of `kind` behind a flat port; an error for a model that is not central.
    pub fn of(kind: ModelKind) -> Result<&'static FlatPortModel> {
        Self::find(&FLAT_PORT_MODELS, kind)
    }

    /// The parameter vector of a camera's parameters and a port; an error for a port that does not face forward
    /// (`n_z <= 0`).
    pub fn params(base: &[f64], port: &FlatPort) -> Result<Vec<f64>> {
        let n = port.normal;
        if n.z <= 1e-9 {
            return Err(Error::InvalidArgument(format!(
                "flat port: the normal ({:.4}, {:.4}, {:.4}) does not face forward (n_z > 0)",
                n.x, n.y, n.z
            )));
        }
        let mut p = base.to_vec();
        p.extend([n.x / n.z, n.y / n.z, port.distance, port.thickness, port.n_inside, port.n_glass, port.n_water]);
        Ok(p)
    }

    /// The port of a parameter vector (its checks: [`FlatPort::new`]).
    pub fn port(&self, params: &[f64]) -> Result<FlatPort> {
        let q = self.port_params(params)?;
        FlatPort::new(Vector3::new(q[0], q[1], 1.0), q[2], q[3], q[4], q[5], q[6])
    }
}

/// `T(s) = tan(asin(s))`, `T'(s)`.
fn tan_sine(s: f64) -> (f64, f64) {
    let c2 = 1.0 - s * s;
    let c = c2.sqrt();
    (s / c, 1.0 / (c2 * c))
}

impl CameraModel for FlatPortModel {
    fn project(&self, params: &[f64], x: &Vector3<f64>, jac: Option<&mut ProjectJacobians>) -> Option<Vector2<f64>> {
        let nb = self.num_base();
        let port = self.port(params).ok()?;
        let v = port.inside_direction(x)?;
        let Some(jac) = jac else {
            return self.base.project(&params[..nb], &v, None);
        };
        let mut bj = ProjectJacobians { d_point: Matrix2x3::zeros(), d_params: Matrix2xX::zeros(nb) };
        let px = self.base.project(&params[..nb], &v, Some(&mut bj))?;
        let (dv_dx, dv_dport) =
            inside_direction_jacobians(&port, &Vector3::new(params[nb], params[nb + 1], 1.0), x, &v);
        jac.d_point = bj.d_point * dv_dx;
        jac.d_params = Matrix2xX::zeros(nb + 7);
        jac.d_params.columns_mut(0, nb).copy_from(&bj.d_params);
        for k in 0..7 {
            let col = bj.d_point * dv_dport.column(k);
            jac.d_params.set_column(nb + k, &col);
        }
        Some(px)
    }

    fn unproject(&self, params: &[f64], pixel: &Vector2<f64>) -> Option<Ray> {
        let port = self.port(params).ok()?;
        let ray = self.base.unproject(&params[..self.num_base()], pixel)?;
        port.ray_in_water(&ray.direction)
    }

    fn project_dual(&self, params: &[Dual], x: &[Dual; 3]) -> Option<[Dual; 2]> {
        let nb = self.num_base();
        let re = values(params);
        let port = self.port(&re).ok()?;
        let xr = Vector3::new(x[0].re, x[1].re, x[2].re);
        let v = port.inside_direction(&xr)?;
        let q = &params[nb..nb + 7];
        let norm = (q[0] * q[0] + q[1] * q[1] + 1.0).sqrt();
        let n = [q[0] / norm, q[1] / norm, Dual::c(1.0) / norm];
        let z = n[0] * x[0] + n[1] * x[1] + n[2] * x[2];
        let rho = [x[0] - z * n[0], x[1] - z * n[1], x[2] - z * n[2]];
        let r = (rho[0] * rho[0] + rho[1] * rho[1] + rho[2] * rho[2]).sqrt();
        let (d, t) = (q[2], q[3]);
        let (kg, kw) = (q[4] / q[5], q[4] / q[6]);
        if r.re <= 1e-12 * (1.0 + xr.norm()) {
            // On the port's axis |rho| has no derivative (v has one: the analytic Jacobians' own branch).
            return None;
        }
        let u0 = v.dot(&(xr - port.normal * port.normal.dot(&xr))) / r.re;
        let tan = |s: Dual| s / (1.0 - s * s).sqrt();
        // F at the solved u (value ~0); one Newton step in duals gives u's exact derivative.
        let uc = Dual::c(u0);
        let f = d * tan(uc) + t * tan(kg * uc) + (z - d - t) * tan(kw * uc) - r;
        let (kgr, kwr) = (kg.re, kw.re);
        let fu = d.re * tan_sine(u0).1
            + t.re * kgr * tan_sine(kgr * u0).1
            + (z.re - d.re - t.re) * kwr * tan_sine(kwr * u0).1;
        let u = uc - f / Dual::c(fu);
        let c = (1.0 - u * u).sqrt();
        let dir = [u * rho[0] / r + c * n[0], u * rho[1] / r + c * n[1], u * rho[2] / r + c * n[2]];
        self.base.project_dual(&params[..nb], &dir)
    }
}

/// `d v / d X` (3x3) and `d v / d (port_nx port_ny port_distance port_thickness n_inside n_glass n_water)` (3x7)
/// of the inside direction `v` of the point `x` (module documentation); `m` is the unnormalised normal
/// `(port_nx, port_ny, 1)`.
fn inside_direction_jacobians(
    port: &FlatPort,
    m: &Vector3<f64>,
    x: &Vector3<f64>,
    v: &Vector3<f64>,
) -> (Matrix3<f64>, nalgebra::Matrix3xX<f64>) {
    let n = port.normal;
    let (d, t) = (port.distance, port.thickness);
    let (ni, ng, nw) = (port.n_inside, port.n_glass, port.n_water);
    let (kg, kw) = (ni / ng, ni / nw);
    let z = n.dot(x);
    let depth = z - d - t;
    let rho = x - n * z;
    let r = rho.norm();
    let on_axis = r <= 1e-12 * (1.0 + x.norm());
    let u = if on_axis { 0.0 } else { v.dot(&rho) / r };
    let (ti, dti) = tan_sine(u);
    let (tg, dtg) = tan_sine(kg * u);
    let (tw, dtw) = tan_sine(kw * u);
    let fu = d * dti + t * kg * dtg + depth * kw * dtw;
    let c = (1.0 - u * u).sqrt();
    let eye = Matrix3::identity();
    let nnt = n * n.transpose();
    // d n / d (port_nx, port_ny): (I - n n^T) / |m| applied to e_x and e_y.
    let dn_dm = (eye - nnt) / m.norm();
    let mut dport = nalgebra::Matrix3xX::zeros(7);
    if on_axis {
        // On the axis: v = n + rho / F_u to first order.
        let dv_dx = (eye - nnt) / fu;
        let dv_dn = eye - (eye * z + n * x.transpose()) / fu;
        let dvm = dv_dn * dn_dm;
        dport.set_column(0, &dvm.column(0));
        dport.set_column(1, &dvm.column(1));
        return (dv_dx, dport);
    }
    let rh = rho / r;
    // d v / d u, and the projector onto the plane normal to r_hat and n.
    let dv_du = rh - n * (u / c);
    let perp = eye - rh * rh.transpose() - nnt;
    // Point: du/dX = (r_hat - T(kw u) n)^T / F_u; d r_hat / dX = (I - r r^T - n n^T) / r.
    let du_dx = (rh - n * tw).transpose() / fu;
    let dv_dx = dv_du * du_dx + perp * (u / r);
    // Normal: d rho / dn = -(z I + n X^T), dr = -z r_hat^T dn, dz = X^T dn.
    let drho_dn = -(eye * z + n * x.transpose());
    let du_dn = -(rh * z + x * tw).transpose() / fu;
    let drh_dn = (eye - rh * rh.transpose()) * drho_dn / r;
    let dv_dn = dv_du * du_dn + drh_dn * u + eye * c;
    let dvm = dv_dn * dn_dm;
    dport.set_column(0, &dvm.column(0));
    dport.set_column(1, &dvm.column(1));
    // Distance, thickness: F_d = T(u) - T(kw u), F_t = T(kg u) - T(kw u).
    dport.set_column(2, &(dv_du * (-(ti - tw) / fu)));
    dport.set_column(3, &(dv_du * (-(tg - tw) / fu)));
    // Indices through kg = ni / ng, kw = ni / nw: F_kg = t u T'(kg u), F_kw = depth u T'(kw u).
    let (fkg, fkw) = (t * u * dtg, depth * u * dtw);
    let du_dni = -(fkg / ng + fkw / nw) / fu;
    let du_dng = fkg * ni / (ng * ng) / fu;
    let du_dnw = fkw * ni / (nw * nw) / fu;
    dport.set_column(4, &(dv_du * du_dni));
    dport.set_column(5, &(dv_du * du_dng));
    dport.set_column(6, &(dv_du * du_dnw));
    (dv_dx, dport)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::housing::{HousedCamera, N_WATER};
    use crate::camera::Camera;

    fn camera() -> Camera {
        Camera::new(
            ModelKind::PinholeRadtan5,
            vec![640.0, 641.0, 642.0, 478.0, -0.05, 0.02, 0.0004, -0.0003, 0.0],
            1280,
            960,
        )
        .unwrap()
    }

    fn port() -> FlatPort {
        FlatPort::new(Vector3::new(0.03, -0.02, 1.0), 0.08, 0.01, 1.0, 1.49, N_WATER).unwrap()
    }

    fn points() -> Vec<Vector3<f64>> {
        let mut p = vec![Vector3::new(0.0, 0.0, 1.0), Vector3::new(1e-14, 0.0, 0.7)];
        for (i, z) in [0.3, 0.9, 2.5].iter().enumerate() {
            for k in 0..6 {
                let a = k as f64 * 1.1 + i as f64;
                p.push(Vector3::new(0.45 * z * a.cos(), 0.3 * z * a.sin(), *z));
            }
        }
        p
    }

    #[test]
    fn the_model_projects_and_unprojects_as_the_housed_camera() {
        let (cam, port) = (camera(), port());
        let model = FlatPortModel::of(cam.model).unwrap();
        let params = FlatPortModel::params(&cam.params, &port).unwrap();
        assert_eq!(model.param_names().len(), params.len());
        let housed = HousedCamera::flat(cam.clone(), port);
        for x in points() {
            let a = model.project(&params, &x, None).unwrap();
            assert!((a - housed.project(&x).unwrap()).norm() < 1e-12);
            let ray = model.unproject(&params, &a).unwrap();
            let back = model.project(&params, &ray.at((x - ray.origin).norm()), None).unwrap();
            assert!((back - a).norm() < 1e-9, "{x:?}");
        }
    }

    #[test]
    fn jacobians_match_dual_numbers_and_differences() {
        let (cam, port) = (camera(), port());
        let model = FlatPortModel::of(cam.model).unwrap();
        let params = FlatPortModel::params(&cam.params, &port).unwrap();
        let names = model.param_names();
        let n = params.len();
        // A point on the port's axis takes the analytic Jacobians' first-order branch (no dual numbers there).
        let on_axis = port.normal * 0.8;
        let all: Vec<Vector3<f64>> = points().into_iter().chain([on_axis]).collect();
        crate::camera::testing::assert_jacobians_match_differences(model, &params, &all, &names, 1e-4);
        for x in all {
            let mut jac = ProjectJacobians { d_point: Matrix2x3::zeros(), d_params: Matrix2xX::zeros(n) };
            let px = model.project(&params, &x, Some(&mut jac)).unwrap();
            for k in 0..3 + n {
                let seed = |i: usize, v: f64| if i == k { Dual::var(v) } else { Dual::c(v) };
                let pd: Vec<Dual> = params.iter().enumerate().map(|(i, &v)| seed(3 + i, v)).collect();
                let out = model.project_dual(&pd, &[seed(0, x.x), seed(1, x.y), seed(2, x.z)]);
                assert_eq!(out.is_none(), x == on_axis, "{x:?}");
                let Some(out) = out else { continue };
                for row in 0..2 {
                    let an = if k < 3 { jac.d_point[(row, k)] } else { jac.d_params[(row, k - 3)] };
                    let what = if k < 3 { ["X", "Y", "Z"][k] } else { names[k - 3] };
                    assert!((out[row].re - px[row]).abs() < 1e-9);
                    assert!(
                        (an - out[row].eps).abs() < 1e-7 * (1.0 + an.abs()),
                        "d pixel {row} / d {what} at {x:?}: analytic {an}, dual {}",
                        out[row].eps
                    );
                }
            }
        }
    }

    #[test]
    fn a_port_facing_away_and_a_non_central_base_are_refused() {
        let p = FlatPort::new(Vector3::new(0.0, 1.0, -0.1), 0.08, 0.01, 1.0, 1.49, N_WATER).unwrap();
        let e = FlatPortModel::params(&camera().params, &p).unwrap_err().to_string();
        assert!(e.contains("does not face forward"), "{e}");
        for kind in ModelKind::all().filter(|k| !k.is_central()) {
            assert!(FlatPortModel::of(kind).is_err());
        }
        for kind in ModelKind::all().filter(|k| k.is_central()) {
            assert_eq!(FlatPortModel::of(kind).unwrap().num_base(), kind.num_params());
        }
    }
}
