//! One entry point for a hand-eye estimate: the closed forms, the certified solve (with the `certified` feature),
//! maximum likelihood on the poses and, when corners are given, on the corners; the checks that name what the
//! data cannot determine or what looks wrong with it.
//!
//! The default method ([`Method::Ml`]) starts from the certified solution when the crate is built with the
//! `certified` feature, else from the closed form whose poses fit best (lowest pose-likelihood cost at the noise
//! levels of the pose fit); then maximum likelihood on the poses, then, with corners, on the corners. The known-mount
//! chain (`Z` given) skips the closed forms: each view gives `X = inverse(M_i) Z inverse(C_i)` alone; their
//! chordal mean starts the same fits with `Z` held.

use super::closed::{self, ClosedForm};
use super::poses::{self, PoseFit, PoseNoise};
use super::{refine_with, HandEye, HandEyeView, RefineOptions, Setup};
use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::transform::{chordal_mean, Transform};

/// How the transforms are estimated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// A start (certified or the best closed form), then maximum likelihood (poses, then corners).
    Ml,
    /// The certified solution alone (needs the `certified` feature).
    Certified,
    /// One closed form alone.
    Closed(ClosedForm),
}

impl Method {
    /// Every method's name, as on the command line.
    pub const NAMES: [&'static str; 7] = ["ml", "certified", "tsai", "park", "daniilidis", "andreff", "shah"];

    /// Its name in reports and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Method::Ml => "ml",
            Method::Certified => "certified",
            Method::Closed(c) => c.name(),
        }
    }

    /// From its name.
    pub fn parse(name: &str) -> Option<Method> {
        match name {
            "ml" => Some(Method::Ml),
            "certified" => Some(Method::Certified),
            other => ClosedForm::ALL.iter().find(|c| c.name() == other).map(|c| Method::Closed(*c)),
        }
    }
}

/// Whether this build can compute the certified solution.
pub const CERTIFIED_AVAILABLE: bool = cfg!(feature = "certified");

/// The certificate of the certified solve, in a form that does not need the feature.
#[derive(Clone, Debug, PartialEq)]
pub struct CertificateSummary {
    /// Whether the relaxation was tight (the solution is the global optimum).
    pub tight: bool,
    /// Second over first eigenvalue of the relaxation's solution (0 for rank one).
    pub eigenvalue_ratio: f64,
    /// Relative gap between the rounded solution's cost and the relaxation's lower bound.
    pub duality_gap: f64,
    /// The solver's status.
    pub solver_status: String,
}

/// What to estimate from.
#[derive(Clone, Debug)]
pub struct EstimateInput<'a> {
    /// Where the camera and the board are.
    pub setup: Setup,
    /// The robot's `base_from_gripper` per view.
    pub base_from_gripper: Vec<Transform>,
    /// The camera's `cam_from_board` per view.
    pub cam_from_board: Vec<Transform>,
    /// The camera and each view's corners, when there are corners (same order as the poses).
    pub corners: Option<(&'a Camera, Vec<HandEyeView<'a>>)>,
    /// `Z` when it is known (the known-mount chain: `gripper_from_board` eye-to-hand).
    pub mount: Option<Transform>,
    /// The method.
    pub method: Method,
    /// Estimate the camera's parameters jointly (corners only).
    pub intrinsics: bool,
    /// A noise model of the robot's poses for the corner fit ([`RefineOptions::robot_noise`]).
    pub robot_noise: Option<PoseNoise>,
}

/// An estimate.
#[derive(Clone, Debug)]
pub struct Estimate {
    /// `X` (`gripper_from_cam` or `base_from_cam`).
    pub x: Transform,
    /// `Z` (`base_from_board` or `gripper_from_board`).
    pub z: Transform,
    /// Standard deviations of `inverse(X)` (rotation about the camera's axes in radians, translation in metres);
    /// `None` for a closed form or the certified solution alone.
    pub x_inverse_std: Option<[f64; 6]>,
    /// Standard deviations of `Z` (zero when given), as above.
    pub z_std: Option<[f64; 6]>,
    /// Every closed form's `X` (or why it failed).
    pub closed_forms: Vec<(ClosedForm, std::result::Result<Transform, String>)>,
    /// What the final solve started from (`certified`, a closed form's name, or `mount`).
    pub start: String,
    /// The certificate, when the certified solve ran.
    pub certificate: Option<CertificateSummary>,
    /// The pose fit (the noise levels it estimated), with its residuals replaced by those at the final `X`, `Z`.
    pub pose_fit: PoseFit,
    /// The views whose pose residual is [`WORST_FACTOR`] times the median or more, worst first (indices into
    /// the views; [`worst_view_indices`] of the pose fit's residuals).
    pub worst_views: Vec<usize>,
    /// The corner fit, when corners were used.
    pub corner_fit: Option<HandEye>,
    /// Things worth knowing.
    pub warnings: Vec<String>,
}

/// Residuals of a view this many times the median (rotation or translation) are named in a warning.
pub const WORST_FACTOR: f64 = 3.0;
/// The inverted robot poses fitting this many times better (estimated noise, rotation and translation) gives a
/// warning that the poses may be written the other way round.
pub const INVERSE_FACTOR: f64 = 3.0;

#[cfg(feature = "certified")]
fn certified(motions: &[Transform], cams: &[Transform]) -> Result<(Transform, Transform, CertificateSummary)> {
    let c = super::certified::solve(motions, cams, super::certified::Weights::default())?;
    let s = CertificateSummary {
        tight: c.certificate.tight,
        eigenvalue_ratio: c.certificate.eigenvalue_ratio,
        duality_gap: c.certificate.duality_gap,
        solver_status: c.certificate.solver_status.clone(),
    };
    Ok((c.x, c.z, s))
}

#[cfg(not(feature = "certified"))]
fn certified(_: &[Transform], _: &[Transform]) -> Result<(Transform, Transform, CertificateSummary)> {
    Err(Error::InvalidArgument(
        "the certified solve needs rigcal built with the `certified` feature (see the README)".into(),
    ))
}

/// Estimates the hand-eye transforms (see the module documentation).
pub fn estimate(input: &EstimateInput) -> Result<Estimate> {
    let motions: Vec<Transform> = input.base_from_gripper.iter().map(|g| input.setup.motion(g)).collect();
    let cams = &input.cam_from_board;
    if motions.len() != cams.len() {
        return Err(Error::InvalidArgument(format!("{} robot poses but {} board poses", motions.len(), cams.len())));
    }
    if let Some((_, v)) = &input.corners {
        if v.len() != cams.len() {
            return Err(Error::InvalidArgument(format!("{} views of corners but {} poses", v.len(), cams.len())));
        }
    }
    let mut warnings = Vec::new();
    let z_known = input.mount.is_some();
    let mut closed_forms = Vec::new();
    let mut certificate = None;
    let (start, sx, sz) = if let Some(z) = input.mount {
        if !matches!(input.method, Method::Ml) {
            return Err(Error::InvalidArgument(format!(
                "the known-mount chain is solved by maximum likelihood (method ml), not {}",
                input.method.name()
            )));
        }
        let each: Vec<Transform> =
            motions.iter().zip(cams).map(|(m, c)| m.inverse().compose(&z).compose(&c.inverse())).collect();
        let x = chordal_mean(&each).ok_or_else(|| Error::Degenerate("no view to place the camera from".into()))?;
        ("mount".to_string(), x, z)
    } else {
        // The closed forms: every one, for the report (and the start or the answer among them).
        closed_forms = closed::solve_all(&motions, cams)?;
        let best_closed = || -> Result<(String, Transform, Transform)> {
            let noise = PoseNoise::default();
            let mut best: Option<(f64, ClosedForm, Transform, Transform)> = None;
            for (m, r) in &closed_forms {
                let Ok((x, z)) = r else { continue };
                let cost: f64 = poses::residuals(&motions, cams, x, z)
                    .iter()
                    .map(|r| {
                        (r.rotation_rad / noise.rotation_rad).powi(2) + (r.translation_m / noise.translation_m).powi(2)
                    })
                    .sum();
                if best.as_ref().is_none_or(|b| cost < b.0) {
                    best = Some((cost, *m, *x, *z));
                }
            }
            let (_, m, x, z) = best.ok_or_else(|| {
                let why: Vec<String> = closed_forms
                    .iter()
                    .filter_map(|(m, r)| r.as_ref().err().map(|e| format!("{}: {e}", m.name())))
                    .collect();
                Error::Degenerate(format!("no closed form solved the motions ({})", why.join("; ")))
            })?;
            Ok((m.name().to_string(), x, z))
        };
        match input.method {
            Method::Closed(m) => {
                // Already solved above; solved again only to return its (typed) error when it failed.
                let (x, z) = match closed_forms.iter().find(|(c, _)| *c == m) {
                    Some((_, Ok(xz))) => *xz,
                    _ => closed::solve(m, &motions, cams)?,
                };
                (m.name().to_string(), x, z)
            }
            Method::Certified => {
                let (x, z, c) = certified(&motions, cams)?;
                certificate = Some(c);
                ("certified".to_string(), x, z)
            }
            Method::Ml if CERTIFIED_AVAILABLE => match certified(&motions, cams) {
                Ok((x, z, c)) => {
                    certificate = Some(c);
                    ("certified".to_string(), x, z)
                }
                Err(e) => {
                    warnings.push(format!("the certified solve failed ({e}); starting from the closed forms"));
                    best_closed()?
                }
            },
            Method::Ml => best_closed()?,
        }
    };
    if let Some(c) = &certificate {
        if !c.tight {
            warnings.push(format!(
                "the certificate is not tight (eigenvalue ratio {:.2e}, gap {:.2e}): the start may not be the global \
                 optimum",
                c.eigenvalue_ratio, c.duality_gap
            ));
        }
    }
    let ml = input.method == Method::Ml;
    // The pose fit: the estimate itself for ml, else only its residuals (and the noise levels) at the answer.
    let pose_fit = poses::refine_poses(&motions, cams, &sx, &sz, None, z_known)?;
    let (mut x, mut z) = if ml { (pose_fit.x, pose_fit.z) } else { (sx, sz) };
    let mut x_inverse_std = ml.then_some(pose_fit.x_inverse_std);
    let mut z_std = ml.then_some(pose_fit.z_std);
    let mut corner_fit = None;
    if let (true, Some((camera, views))) = (ml, &input.corners) {
        let opts = RefineOptions {
            z_known,
            intrinsics: input.intrinsics,
            robot_noise: input.robot_noise,
            ..RefineOptions::default()
        };
        let r = refine_with(input.setup, camera, views, &x, &z, &opts)?;
        if !r.converged {
            warnings.push("the corner refinement did not converge".into());
        }
        x = r.x;
        z = r.z;
        x_inverse_std = Some(r.x_inverse_std);
        z_std = Some(r.z_std);
        corner_fit = Some(r);
    }
    let residuals = poses::residuals(&motions, cams, &x, &z);
    let worst_views = worst_view_indices(&residuals);
    warnings.extend(worst_views_warning(&residuals, &worst_views));
    if !z_known {
        warnings.extend(inverse_check(input, &pose_fit));
    }
    Ok(Estimate {
        x,
        z,
        x_inverse_std,
        z_std,
        closed_forms: closed_forms
            .into_iter()
            .map(|(m, r)| (m, r.map(|(x, _)| x).map_err(|e| e.to_string())))
            .collect(),
        start,
        certificate,
        pose_fit: PoseFit { residuals, ..pose_fit },
        worst_views,
        corner_fit,
        warnings,
    })
}

/// Residuals below these (radians, metres) are never named: numerical noise on exact data.
pub const WORST_FLOOR: (f64, f64) = (1e-6, 1e-6);

/// Views whose residual is [`WORST_FACTOR`] times the median or more (and above [`WORST_FLOOR`]), by index
/// (0-based), worst first.
pub fn worst_view_indices(residuals: &[poses::PoseResidual]) -> Vec<usize> {
    let rot: Vec<f64> = residuals.iter().map(|r| r.rotation_rad).collect();
    let tr: Vec<f64> = residuals.iter().map(|r| r.translation_m).collect();
    let (Some(mr), Some(mt)) = (crate::stats::median(&rot), crate::stats::median(&tr)) else { return Vec::new() };
    let score = |k: usize| {
        let r = if rot[k] > WORST_FLOOR.0 { rot[k] / mr.max(1e-300) } else { 0.0 };
        let t = if tr[k] > WORST_FLOOR.1 { tr[k] / mt.max(1e-300) } else { 0.0 };
        r.max(t)
    };
    let mut bad: Vec<usize> = (0..residuals.len()).filter(|&k| score(k) >= WORST_FACTOR).collect();
    bad.sort_by(|a, b| score(*b).total_cmp(&score(*a)));
    bad
}

fn worst_views_warning(residuals: &[poses::PoseResidual], bad: &[usize]) -> Option<String> {
    if bad.is_empty() {
        return None;
    }
    let list: Vec<String> = bad
        .iter()
        .take(5)
        .map(|&k| {
            format!(
                "view {} ({:.3} deg, {:.2} mm)",
                k + 1,
                residuals[k].rotation_rad.to_degrees(),
                1e3 * residuals[k].translation_m
            )
        })
        .collect();
    Some(format!(
        "{} view(s) disagree with the others by {WORST_FACTOR} times the median pose residual or more: {}",
        bad.len(),
        list.join(", ")
    ))
}

/// Fits the inverted robot poses too; a warning when they fit much better.
fn inverse_check(input: &EstimateInput, fit: &PoseFit) -> Option<String> {
    let inverted: Vec<Transform> = input.base_from_gripper.iter().map(|g| input.setup.motion(&g.inverse())).collect();
    let cams = &input.cam_from_board;
    let (x, z) = closed::solve(ClosedForm::Park, &inverted, cams).ok()?;
    let other = poses::refine_poses(&inverted, cams, &x, &z, None, false).ok()?;
    let better_r = fit.noise.rotation_rad / other.noise.rotation_rad.max(1e-300);
    let better_t = fit.noise.translation_m / other.noise.translation_m.max(1e-300);
    (better_r > INVERSE_FACTOR && better_t > INVERSE_FACTOR).then(|| {
        format!(
            "the robot poses fit {better_r:.0}x (rotation) and {better_t:.0}x (translation) better inverted: they may be \
             gripper_from_base rather than base_from_gripper (use --invert-poses, or remove it), or the setup may be \
             the other one (eye-in-hand / eye-to-hand)"
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::handeye::poses::tests::{errors, views};

    fn input(setup: Setup, robot: Vec<Transform>, cams: Vec<Transform>, method: Method) -> EstimateInput<'static> {
        EstimateInput {
            setup,
            base_from_gripper: robot,
            cam_from_board: cams,
            corners: None,
            mount: None,
            method,
            intrinsics: false,
            robot_noise: None,
        }
    }

    #[test]
    fn every_method_and_setup_recovers_exact_data() {
        for setup in [Setup::EyeInHand, Setup::EyeToHand] {
            let (x, z, motions, cams) = views(3, 10, 0.0, 0.0);
            let robot: Vec<Transform> = motions.iter().map(|m| setup.motion(m)).collect();
            for name in Method::NAMES {
                let method = Method::parse(name).unwrap();
                assert_eq!(method.name(), name);
                let r = estimate(&input(setup, robot.clone(), cams.clone(), method));
                if method == Method::Certified && !CERTIFIED_AVAILABLE {
                    assert!(matches!(r, Err(Error::InvalidArgument(ref m)) if m.contains("certified")), "{r:?}");
                    continue;
                }
                let r = r.unwrap();
                let (dr, dt) = errors(&r.x, &x);
                assert!(dr < 1e-9 && dt < 1e-9, "{setup:?} {name}: {dr:e} {dt:e}");
                assert!(r.warnings.is_empty(), "{setup:?} {name}: {:?}", r.warnings);
                assert_eq!(r.closed_forms.len(), 5);
                assert_eq!(r.x_inverse_std.is_some(), method == Method::Ml);
            }
            // Known mount: Z given, X from the views alone.
            let mut i = input(setup, robot.clone(), cams.clone(), Method::Ml);
            i.mount = Some(z);
            let r = estimate(&i).unwrap();
            let (dr, dt) = errors(&r.x, &x);
            assert!(dr < 1e-9 && dt < 1e-9, "{setup:?} mount: {dr:e} {dt:e}");
            assert_eq!(r.start, "mount");
            i.method = Method::Closed(ClosedForm::Tsai);
            assert!(estimate(&i).is_err());
        }
        assert_eq!(Method::parse("horaud"), None);
    }

    #[test]
    fn inverted_poses_and_a_bad_view_are_named() {
        let (_, _, motions, mut cams) = views(11, 20, 0.5f64.to_radians(), 0.002);
        // A view whose board pose is 3 degrees off.
        cams[6] = Transform::new(
            cams[6].rot * nalgebra::Rotation3::new(nalgebra::Vector3::new(0.05, 0.0, 0.0)).into_inner(),
            cams[6].t,
        );
        let good = estimate(&input(Setup::EyeInHand, motions.clone(), cams.clone(), Method::Ml)).unwrap();
        assert_eq!(good.warnings.len(), 1, "{:?}", good.warnings);
        assert!(good.warnings[0].contains("view 7 ("), "{:?}", good.warnings);
        assert_eq!(worst_view_indices(&good.pose_fit.residuals), vec![6]);
        // The same poses written the other way round.
        let inverted: Vec<Transform> = motions.iter().map(Transform::inverse).collect();
        match estimate(&input(Setup::EyeInHand, inverted, cams, Method::Ml)) {
            Ok(r) => assert!(r.warnings.iter().any(|w| w.contains("better inverted")), "{:?}", r.warnings),
            Err(e) => panic!("{e}"),
        }
    }
}
