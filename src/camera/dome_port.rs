//! A camera behind a dome port (issue 11): a spherical glass shell whose centre of curvature `c` (camera frame)
//! lies near the camera's centre. Non-central unless `c = 0` (then every ray from the camera's centre meets both
//! surfaces at right angles and nothing bends).
//!
//! **Geometry.** Inner surface `|x - c| = R`, outer `|x - c| = R + t`; refractive indices `n_inside` (air),
//! `n_glass`, `n_water`. The camera's centre must lie inside the dome: `|c| < R` ([`DomePort::new`] refuses
//! otherwise).
//!
//! **Unprojection** (pixel to a ray in water): the camera's ray `s v` leaves the inner sphere at
//! `s = v . c + sqrt((v . c)^2 - |c|^2 + R^2)`, refracts (Snell, vector form, the normal `(p - c) / R`), crosses
//! the glass to the outer sphere and refracts again; the ray in water starts on the outer surface.
//!
//! **Projection** (a point `X` in water to a pixel): the normals at both surfaces pass through `c`, so the whole
//! path lies in the plane of the origin, `c` and `X`. With `a = X / |X|` and `b` the unit part of `c` normal to
//! `a`, the inside ray is `v(θ) = cos θ a + sin θ b`, and `θ` solves `g(θ) = 0`, `g` the signed distance of `X`
//! from the traced ray in water (in the plane). Newton's method from `θ = 0`, its derivative by a central
//! difference, each step kept to a shrinking bracket once the sign changes, to `|g| <= 1e-13 (1 + |X|)` metres
//! ([`DOME_TOLERANCE`]). When `c` is along `X` (or zero) the ray along `a` goes straight through: `θ = 0`.
//!
//! **As a solver model** ([`DomePortModel`]): the base model's parameters, then `dome_cx dome_cy dome_cz
//! dome_radius dome_thickness n_inside n_glass n_water` ([`DOME_PARAMS`]). Its Jacobians come from dual numbers
//! (forward mode, one direction at a time): `θ` is solved in `f64` and corrected by one Newton step in duals,
//! `θ - g(θ) / g'(θ)`, which carries its exact derivative; the tests check them against central differences.

use nalgebra::{Matrix2x3, Matrix2xX, Vector2, Vector3};

use super::dual::{values, Dual};
use super::housing::{port_models, PortKind, PortModel};
use super::{CameraModel, ModelKind, ProjectJacobians, Ray, MODELS};
use crate::error::{Error, Result};

/// Tolerance of the projection's solve: `|g| <= DOME_TOLERANCE (1 + |X|)` metres.
pub const DOME_TOLERANCE: f64 = 1e-13;

/// The dome's parameters after the base model's, in order.
pub const DOME_PARAMS: [&str; 8] =
    ["dome_cx", "dome_cy", "dome_cz", "dome_radius", "dome_thickness", "n_inside", "n_glass", "n_water"];

/// A dome port in the camera frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DomePort {
    /// The centre of curvature, camera frame, metres.
    pub centre: Vector3<f64>,
    /// Inner radius, metres.
    pub radius: f64,
    /// Glass thickness, metres.
    pub thickness: f64,
    /// Refractive index inside the housing.
    pub n_inside: f64,
    /// Refractive index of the glass.
    pub n_glass: f64,
    /// Refractive index of the water.
    pub n_water: f64,
}

/// Scalar operations the trace needs, over `f64` and [`Dual`].
trait Num:
    Copy
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Div<Output = Self>
{
    fn k(v: f64) -> Self;
    fn sqrt(self) -> Self;
    fn re(self) -> f64;
}

impl Num for f64 {
    fn k(v: f64) -> Self {
        v
    }
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    fn re(self) -> f64 {
        self
    }
}

impl Num for Dual {
    fn k(v: f64) -> Self {
        Dual::c(v)
    }
    fn sqrt(self) -> Self {
        Dual::sqrt(self)
    }
    fn re(self) -> f64 {
        self.re
    }
}

type V3<T> = [T; 3];

fn dot<T: Num>(a: &V3<T>, b: &V3<T>) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn add<T: Num>(a: &V3<T>, b: &V3<T>, s: T) -> V3<T> {
    [a[0] + b[0] * s, a[1] + b[1] * s, a[2] + b[2] * s]
}

fn scale<T: Num>(a: &V3<T>, s: T) -> V3<T> {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// The dome's values in a scalar type: centre, radius, thickness, indices.
struct Shell<T> {
    c: V3<T>,
    r: T,
    t: T,
    n: [T; 3],
}

/// Leaves the sphere `|x - c| = radius` from `p` inside it along unit `d`: the point reached and the outward unit
/// normal there.
fn exit_sphere<T: Num>(p: &V3<T>, d: &V3<T>, c: &V3<T>, radius: T) -> (V3<T>, V3<T>) {
    let q = add(p, c, T::k(-1.0));
    let b = dot(d, &q);
    let s = T::k(0.0) - b + (b * b - dot(&q, &q) + radius * radius).sqrt();
    let x = add(p, d, s);
    let n = scale(&add(&x, c, T::k(-1.0)), T::k(1.0) / radius);
    (x, n)
}

/// Refraction of unit `v` through unit normal `n` (along the propagation) from index `n1` into `n2`; `None` at
/// total internal reflection (decided on the values).
fn refract<T: Num>(v: &V3<T>, n: &V3<T>, n1: T, n2: T) -> Option<V3<T>> {
    let eta = n1 / n2;
    let c = dot(n, v);
    let k = T::k(1.0) - eta * eta * (T::k(1.0) - c * c);
    if k.re() < 0.0 || c.re() <= 0.0 {
        return None;
    }
    let w = add(&scale(v, eta), n, T::k(0.0) - (eta * c - k.sqrt()));
    let norm = dot(&w, &w).sqrt();
    Some(scale(&w, T::k(1.0) / norm))
}

/// The ray in water of the inside unit direction `v`: origin on the outer surface, unit direction.
fn trace<T: Num>(s: &Shell<T>, v: &V3<T>) -> Option<(V3<T>, V3<T>)> {
    let zero = [T::k(0.0); 3];
    let (p1, n1) = exit_sphere(&zero, v, &s.c, s.r);
    let g = refract(v, &n1, s.n[0], s.n[1])?;
    let (p2, n2) = exit_sphere(&p1, &g, &s.c, s.r + s.t);
    let w = refract(&g, &n2, s.n[1], s.n[2])?;
    Some((p2, w))
}

/// The plane of the projection: `a = X / |X|`, `b` the unit part of `c` normal to `a` (`None` when `c` is along
/// `X`).
fn plane<T: Num>(x: &V3<T>, c: &V3<T>) -> (V3<T>, Option<V3<T>>) {
    let a = scale(x, T::k(1.0) / dot(x, x).sqrt());
    let perp = add(c, &a, T::k(0.0) - dot(c, &a));
    let pn = dot(&perp, &perp).sqrt();
    let b = (pn.re() > 1e-14 * (1.0 + dot(c, c).sqrt().re())).then(|| scale(&perp, T::k(1.0) / pn));
    (a, b)
}

/// The inside direction `cos θ a + sin θ b` (`a` alone without a plane).
fn direction(th: f64, a: &V3<f64>, b: Option<&V3<f64>>) -> Vector3<f64> {
    let a = Vector3::from(*a);
    match b {
        Some(b) => a * th.cos() + Vector3::from(*b) * th.sin(),
        None => a,
    }
}

/// `g(θ)`: the signed distance of `x` from the ray in water of `v(θ) = cos θ a + sin θ b`, in the plane (positive
/// towards `b`'s side of the ray).
fn miss<T: Num>(s: &Shell<T>, x: &V3<T>, a: &V3<T>, b: &V3<T>, cos: T, sin: T) -> Option<T> {
    let v = add(&scale(a, cos), b, sin);
    let (o, w) = trace(s, &v)?;
    let e = add(x, &o, T::k(-1.0));
    // In-plane coordinates along a and b: (w_a, w_b), (e_a, e_b); the 2-D cross product w x e.
    Some(dot(&w, a) * dot(&e, b) - dot(&w, b) * dot(&e, a))
}

impl DomePort {
    /// A dome port. Errors name the bad value: a radius that is not positive, a negative thickness, an index below
    /// 1, a camera centre outside the dome (`|c| >= radius`).
    pub fn new(
        centre: Vector3<f64>,
        radius: f64,
        thickness: f64,
        n_inside: f64,
        n_glass: f64,
        n_water: f64,
    ) -> Result<Self> {
        let bad = |name: &str, value: f64, why: &str| {
            Err(Error::InvalidArgument(format!("dome port: {name} = {value} {why}")))
        };
        if !centre.iter().all(|v| v.is_finite()) {
            return bad("|centre|", centre.norm(), "is not a point");
        }
        if !(radius.is_finite() && radius > 0.0) {
            return bad("radius", radius, "is not a positive length (metres)");
        }
        super::housing::check_glass("dome port", thickness, [n_inside, n_glass, n_water])?;
        if centre.norm() >= radius {
            return Err(Error::InvalidArgument(format!(
                "dome port: the camera's centre is outside its dome (the dome's centre is {:.4} m away, its radius \
                 {radius} m)",
                centre.norm()
            )));
        }
        Ok(DomePort { centre, radius, thickness, n_inside, n_glass, n_water })
    }

    fn shell(&self) -> Shell<f64> {
        Shell {
            c: [self.centre.x, self.centre.y, self.centre.z],
            r: self.radius,
            t: self.thickness,
            n: [self.n_inside, self.n_glass, self.n_water],
        }
    }

    /// The ray in water of the inside ray of direction `v` from the camera's centre; `None` at total internal
    /// reflection.
    pub fn ray_in_water(&self, v: &Vector3<f64>) -> Option<Ray> {
        let v = v.normalize();
        if !v.iter().all(|x| x.is_finite()) {
            return None;
        }
        let (o, w) = trace(&self.shell(), &[v.x, v.y, v.z])?;
        Some(Ray { origin: Vector3::from(o), direction: Vector3::from(w) })
    }

    /// The angle `θ` of the inside ray in the plane of the projection ([`plane`]) that reaches `x`, and the plane;
    /// `None` for a point inside the dome's outer surface or one no inside ray reaches.
    fn solve(&self, x: &Vector3<f64>) -> Option<(f64, V3<f64>, Option<V3<f64>>)> {
        let s = self.shell();
        if (x - self.centre).norm() <= self.radius + self.thickness || !x.iter().all(|v| v.is_finite()) {
            return None;
        }
        let xa = [x.x, x.y, x.z];
        let (a, b) = plane(&xa, &s.c);
        let Some(b) = b else { return Some((0.0, a, None)) };
        let g0 = |th: f64| miss(&s, &xa, &a, &b, th.cos(), th.sin());
        let h = 1e-7;
        let slope = |th: f64| Some((g0(th + h)? - g0(th - h)?) / (2.0 * h));
        // Oriented so that g grows with θ (it is monotonic over the inside rays that reach the water).
        let sign = slope(0.0)?.signum();
        let g = |th: f64| g0(th).map(|v| sign * v);
        let tol = DOME_TOLERANCE * (1.0 + x.norm());
        let (mut th, mut lo, mut hi) = (0.0f64, -1.5f64, 1.5f64);
        let mut best = (f64::INFINITY, 0.0);
        for _ in 0..60 {
            let Some(gv) = g(th) else {
                // No ray in water there (total internal reflection): back towards the middle of the bracket.
                if th > 0.0 {
                    hi = th;
                } else {
                    lo = th;
                }
                th = 0.5 * (lo + hi);
                continue;
            };
            if gv.abs() < best.0 {
                best = (gv.abs(), th);
            }
            if gv.abs() <= tol || hi - lo <= 1e-15 {
                break;
            }
            if gv > 0.0 {
                hi = hi.min(th);
            } else {
                lo = lo.max(th);
            }
            let next = slope(th).map(|d| th - gv / (sign * d));
            th = match next {
                Some(n) if n.is_finite() && n > lo && n < hi => n,
                _ => 0.5 * (lo + hi),
            };
        }
        (best.0 <= 1e-9 * (1.0 + x.norm())).then_some((best.1, a, Some(b)))
    }

    /// The unit direction from the camera's centre of the inside ray that reaches `point` (camera frame, in the
    /// water: outside the dome).
    pub fn inside_direction(&self, point: &Vector3<f64>) -> Option<Vector3<f64>> {
        let (th, a, b) = self.solve(point)?;
        Some(direction(th, &a, b.as_ref()))
    }
}

/// The dome port kind of [`PortModel`].
pub enum DomeKind {}

impl PortKind for DomeKind {
    const NAME: &'static str = "dome port";
    const PARAMS: &'static [&'static str] = &DOME_PARAMS;
}

/// A registry model behind a dome port as one parameter vector (module documentation).
pub type DomePortModel = PortModel<DomeKind>;

/// One [`DomePortModel`] per registry row.
static DOME_PORT_MODELS: [DomePortModel; MODELS.len()] = port_models();

impl DomePortModel {
    /// The model of `kind` behind a dome port; an error for a model that is not central.
    pub fn of(kind: ModelKind) -> Result<&'static DomePortModel> {
        Self::find(&DOME_PORT_MODELS, kind)
    }

    /// The parameter vector of a camera's parameters and a dome.
    pub fn params(base: &[f64], dome: &DomePort) -> Vec<f64> {
        let mut p = base.to_vec();
        p.extend([
            dome.centre.x,
            dome.centre.y,
            dome.centre.z,
            dome.radius,
            dome.thickness,
            dome.n_inside,
            dome.n_glass,
            dome.n_water,
        ]);
        p
    }

    /// The dome of a parameter vector (its checks: [`DomePort::new`]).
    pub fn dome(&self, params: &[f64]) -> Result<DomePort> {
        let q = self.port_params(params)?;
        DomePort::new(Vector3::new(q[0], q[1], q[2]), q[3], q[4], q[5], q[6], q[7])
    }
}

impl CameraModel for DomePortModel {
    fn project(&self, params: &[f64], x: &Vector3<f64>, jac: Option<&mut ProjectJacobians>) -> Option<Vector2<f64>> {
        let nb = self.num_base();
        let dome = self.dome(params).ok()?;
        let (th, a, b) = dome.solve(x)?;
        let v = direction(th, &a, b.as_ref());
        let px = self.base.project(&params[..nb], &v, None)?;
        if let Some(jac) = jac {
            let n = params.len();
            jac.d_point = Matrix2x3::zeros();
            jac.d_params = Matrix2xX::zeros(n);
            for k in 0..3 + n {
                let seed = |i: usize, v: f64| if i == k { Dual::var(v) } else { Dual::c(v) };
                let pd: Vec<Dual> = params.iter().enumerate().map(|(i, &v)| seed(3 + i, v)).collect();
                let out = self.dual_at(&pd, &[seed(0, x.x), seed(1, x.y), seed(2, x.z)], &dome, th, b.is_some())?;
                for (r, o) in out.iter().enumerate() {
                    if k < 3 {
                        jac.d_point[(r, k)] = o.eps;
                    } else {
                        jac.d_params[(r, k - 3)] = o.eps;
                    }
                }
            }
        }
        Some(px)
    }

    fn unproject(&self, params: &[f64], pixel: &Vector2<f64>) -> Option<Ray> {
        let dome = self.dome(params).ok()?;
        let ray = self.base.unproject(&params[..self.num_base()], pixel)?;
        dome.ray_in_water(&ray.direction)
    }

    fn project_dual(&self, params: &[Dual], x: &[Dual; 3]) -> Option<[Dual; 2]> {
        let dome = self.dome(&values(params)).ok()?;
        let (th, _, b) = dome.solve(&Vector3::new(x[0].re, x[1].re, x[2].re))?;
        self.dual_at(params, x, &dome, th, b.is_some())
    }
}

impl DomePortModel {
    /// [`CameraModel::project_dual`] at the angle `th` already solved for `x` (`in_plane`: whether `x` and the
    /// dome's centre span a plane), so that the Jacobians' `3 + n` directions share one solve.
    fn dual_at(&self, params: &[Dual], x: &[Dual; 3], dome: &DomePort, th: f64, in_plane: bool) -> Option<[Dual; 2]> {
        let nb = self.num_base();
        let xr = Vector3::new(x[0].re, x[1].re, x[2].re);
        let q = &params[nb..nb + 8];
        let s = Shell { c: [q[0], q[1], q[2]], r: q[3], t: q[4], n: [q[5], q[6], q[7]] };
        let (a, bd) = plane(x, &s.c);
        let v = match (in_plane, bd) {
            (true, Some(bd)) => {
                // One Newton step in duals at the solved θ: g's value is ~0, its derivative in θ by differences.
                let sf = dome.shell();
                let (af, bf) = (Vector3::new(a[0].re, a[1].re, a[2].re), Vector3::new(bd[0].re, bd[1].re, bd[2].re));
                let xa = [xr.x, xr.y, xr.z];
                let gf = |t: f64| miss(&sf, &xa, &[af.x, af.y, af.z], &[bf.x, bf.y, bf.z], t.cos(), t.sin());
                let h = 1e-6;
                let dg = (gf(th + h)? - gf(th - h)?) / (2.0 * h);
                let (c0, s0) = (th.cos(), th.sin());
                let g = miss(&s, x, &a, &bd, Dual::c(c0), Dual::c(s0))?;
                let dth = Dual::c(0.0) - g / Dual::c(dg);
                // cos and sin of θ + dth to first order.
                let cos = Dual { re: c0, eps: -s0 * dth.eps };
                let sin = Dual { re: s0, eps: c0 * dth.eps };
                add(&scale(&a, cos), &bd, sin)
            }
            // c along X (or zero): the straight ray along a. A change of c across a tilts it to first order; in
            // each of two planes through a, the same one Newton step gives that plane's part.
            _ => {
                let af = Vector3::new(a[0].re, a[1].re, a[2].re);
                let b1 = af.cross(&if af.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() }).normalize();
                let b2 = af.cross(&b1);
                let sf = dome.shell();
                let xa = [xr.x, xr.y, xr.z];
                let mut v = a;
                for b in [b1, b2] {
                    let bf = [b.x, b.y, b.z];
                    let gf = |t: f64| miss(&sf, &xa, &[af.x, af.y, af.z], &bf, t.cos(), t.sin());
                    let h = 1e-6;
                    let dg = (gf(h)? - gf(-h)?) / (2.0 * h);
                    let bd = bf.map(Dual::c);
                    let g = miss(&s, x, &a, &bd, Dual::c(1.0), Dual::c(0.0))?;
                    v = add(&v, &bd, Dual::c(0.0) - g / Dual::c(dg));
                }
                v
            }
        };
        self.base.project_dual(&params[..nb], &v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Camera;

    fn camera() -> Camera {
        Camera::new(
            ModelKind::PinholeRadtan5,
            vec![1200.0, 1201.0, 719.5, 539.5, -0.1, 0.05, 0.0004, -0.0003, 0.0],
            1440,
            1080,
        )
        .unwrap()
    }

    fn dome() -> DomePort {
        DomePort::new(Vector3::new(0.002, -0.001, 0.006), 0.05, 0.006, 1.0, 1.49, 1.333).unwrap()
    }

    #[test]
    fn snell_holds_and_the_path_stays_in_one_plane() {
        let d = dome();
        let v = Vector3::new(0.3, -0.2, 1.0).normalize();
        let ray = d.ray_in_water(&v).unwrap();
        assert!(((ray.origin - d.centre).norm() - (d.radius + d.thickness)).abs() < 1e-14);
        // The plane of the origin, the centre and v holds the ray in water.
        let normal = v.cross(&d.centre).normalize();
        assert!(normal.dot(&ray.direction).abs() < 1e-13 && normal.dot(&ray.origin).abs() < 1e-15);
        // At the outer surface: n_glass sin(glass) = n_water sin(water) about the sphere's normal.
        let n2 = (ray.origin - d.centre).normalize();
        let g = d.ray_in_water(&v).map(|_| {
            let s = d.shell();
            let (p1, n1) = exit_sphere(&[0.0; 3], &[v.x, v.y, v.z], &s.c, s.r);
            let g = refract(&[v.x, v.y, v.z], &n1, 1.0, 1.49).unwrap();
            let sin_in = Vector3::from(v).cross(&Vector3::from(n1)).norm();
            let sin_glass = Vector3::from(g).cross(&Vector3::from(n1)).norm();
            assert!((sin_in - 1.49 * sin_glass).abs() < 1e-14);
            let _ = p1;
            Vector3::from(g)
        });
        let g = g.unwrap();
        let sin_g = g.cross(&n2).norm();
        let sin_w = ray.direction.cross(&n2).norm();
        assert!((1.49 * sin_g - 1.333 * sin_w).abs() < 1e-14);
    }

    #[test]
    fn projection_inverts_unprojection_and_a_centred_dome_changes_nothing() {
        let cam = camera();
        let model = DomePortModel::of(cam.model).unwrap();
        let params = DomePortModel::params(&cam.params, &dome());
        let mut worst: f64 = 0.0;
        for j in 0..9 {
            for i in 0..12 {
                let px = Vector2::new((i as f64 + 0.5) * 120.0, (j as f64 + 0.5) * 120.0);
                let ray = model.unproject(&params, &px).unwrap();
                for depth in [0.1, 0.5, 3.0, 40.0] {
                    let back = model.project(&params, &ray.at(depth), None).unwrap();
                    worst = worst.max((back - px).norm());
                }
            }
        }
        eprintln!("dome: unprojection then projection, worst {worst:.1e} px");
        assert!(worst < 1e-9, "{worst}");
        let centred = DomePort::new(Vector3::zeros(), 0.05, 0.006, 1.0, 1.49, 1.333).unwrap();
        let p = DomePortModel::params(&cam.params, &centred);
        let x = Vector3::new(0.4, -0.3, 2.0);
        assert!((model.project(&p, &x, None).unwrap() - cam.project(&x).unwrap()).norm() < 1e-9);
    }

    #[test]
    fn jacobians_match_differences() {
        let cam = camera();
        let model = DomePortModel::of(cam.model).unwrap();
        let params = DomePortModel::params(&cam.params, &dome());
        let points = [Vector3::new(0.3, -0.2, 1.5), Vector3::new(-0.5, 0.4, 0.8), Vector3::new(0.01, 0.02, 3.0)];
        crate::camera::testing::assert_jacobians_match_differences(model, &params, &points, &model.param_names(), 1e-4);
    }

    #[test]
    fn a_centred_dome_has_the_jacobians_of_its_differences() {
        let cam = camera();
        let model = DomePortModel::of(cam.model).unwrap();
        for centre in [Vector3::zeros(), Vector3::new(0.0, 0.0, 0.004)] {
            let d = DomePort::new(centre, 0.05, 0.006, 1.0, 1.49, 1.333).unwrap();
            let params = DomePortModel::params(&cam.params, &d);
            let n = params.len();
            // On the axis (c along X) and off it.
            for x in [Vector3::new(0.0, 0.0, 1.2), Vector3::new(0.3, -0.2, 1.5)] {
                let mut jac = ProjectJacobians { d_point: Matrix2x3::zeros(), d_params: Matrix2xX::zeros(n) };
                model.project(&params, &x, Some(&mut jac)).unwrap();
                for k in 9..12 {
                    let h = 1e-6;
                    let (mut p, mut m) = (params.clone(), params.clone());
                    p[k] += h;
                    m[k] -= h;
                    let numeric =
                        (model.project(&p, &x, None).unwrap() - model.project(&m, &x, None).unwrap()) / (2.0 * h);
                    for r in 0..2 {
                        let an = jac.d_params[(r, k)];
                        assert!(
                            (an - numeric[r]).abs() < 1e-3 * (1.0 + an.abs()),
                            "c {centre:?}, X {x:?}, {k}: {an} vs {}",
                            numeric[r]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn impossible_domes_and_points_inside_are_refused() {
        let e = DomePort::new(Vector3::new(0.0, 0.0, 0.06), 0.05, 0.005, 1.0, 1.49, 1.333).unwrap_err().to_string();
        assert!(e.contains("outside its dome"), "{e}");
        assert!(DomePort::new(Vector3::zeros(), -0.05, 0.005, 1.0, 1.49, 1.333).is_err());
        assert!(DomePort::new(Vector3::zeros(), 0.05, -0.005, 1.0, 1.49, 1.333).is_err());
        assert!(DomePort::new(Vector3::zeros(), 0.05, 0.005, 1.0, 0.8, 1.333)
            .unwrap_err()
            .to_string()
            .contains("n_glass"));
        let d = dome();
        assert!(d.inside_direction(&Vector3::new(0.0, 0.0, 0.03)).is_none());
        assert!(d.inside_direction(&Vector3::new(f64::NAN, 0.0, 1.0)).is_none());
    }
}
