//! Calibration behind a port (issue 11, `docs/underwater.md`): a flat port's normal and distance, or a dome's
//! centre, alone (the camera's intrinsics held at an air calibration, or under Gaussian priors from it) or with the
//! intrinsics, from in-water views of a board.
//!
//! The camera is its solver model (`camera::FlatPortModel`, `camera::DomePortModel`: a registry model behind the
//! port, non-central, `HousedCamera::solver_model`); the problem is the observation model's mono chain
//! `[Frame(view)]` with that model, so it runs on the one Levenberg-Marquardt driver and its tolerances like every
//! other configuration. Which parameters move is a [`ParamLayout`] over the model's parameter names: held
//! parameters keep the start's values (a flat port's glass thickness, a dome's radius and thickness and the three
//! indices are held: they are known from the housing's maker and the water; a flat port's thickness is nearly
//! interchangeable with its distance, and only a dome's offset over its radius shows in the pixels).
//!
//! Start: every view's board pose through the starting camera (`fixed::fit_board_poses_housed`); with the port's
//! distance free, the solve also starts from each distance of [`PortCalibOptions::distance_starts`] and the lowest
//! final cost is kept. Directions of the free parameters that the views do not determine are refused as
//! [`Error::Degenerate`] naming the parameters, and so is a flat port's distance whose standard deviation exceeds
//! half its value (boards all at one distance with the intrinsics free).

use nalgebra::Vector2;

use super::fixed::{fit_board_poses_housed, FixedView};
use super::observation::{CameraBlock, Prior, Problem, Solution, State};
use super::params::{FixedParam, ParamLayout};
use super::{CalibView, Loss, DEFAULT_MAX_ITERATIONS};
use crate::camera::housing::{FlatPort, HousedCamera, Port};
use crate::camera::PinholeStart;
use crate::error::{Error, Result};
use crate::transform::Transform;

/// The flat port's parameters re-estimated by default: its normal and distance.
pub const PORT_FREE: [&str; 3] = ["port_nx", "port_ny", "port_distance"];

/// The dome port's parameters re-estimated by default: its centre (the camera's offset from it; the radius,
/// thickness and indices are the maker's and the water's).
pub const DOME_FREE: [&str; 3] = ["dome_cx", "dome_cy", "dome_cz"];

/// What to estimate.
#[derive(Clone, Debug)]
pub struct PortCalibOptions {
    /// The parameters to re-estimate (names of the solver model's parameters); the others are held at the start.
    pub free: Vec<String>,
    /// The robust loss.
    pub loss: Loss,
    /// Iteration limit of each solve.
    pub max_iterations: usize,
    /// Further starting distances of the port (metres) when `port_distance` is free.
    pub distance_starts: Vec<f64>,
    /// Gaussian priors on free parameters: (name, value, standard deviation), a residual `(p - value) / sigma`
    /// each (`rigcal refit-water --prior-air`: the air calibration's values and standard deviations).
    pub priors: Vec<(String, f64, f64)>,
}

impl PortCalibOptions {
    /// A flat port's normal and distance free ([`PORT_FREE`]), or a dome's centre ([`DOME_FREE`]); the
    /// intrinsics held.
    pub fn port_only(port: &Port) -> Self {
        let free: &[&str] = match port {
            Port::Flat(_) => &PORT_FREE,
            Port::Dome(_) => &DOME_FREE,
        };
        PortCalibOptions {
            free: free.iter().map(|s| s.to_string()).collect(),
            loss: Loss::Squared,
            max_iterations: DEFAULT_MAX_ITERATIONS,
            distance_starts: vec![0.02, 0.05, 0.1, 0.2],
            priors: Vec::new(),
        }
    }

    /// The port's parameters of [`PortCalibOptions::port_only`] and every parameter of the base model free (an
    /// error for a camera without a port).
    pub fn joint(camera: &HousedCamera) -> Result<Self> {
        let port =
            camera.port.as_ref().ok_or_else(|| Error::InvalidArgument("a joint calibration needs a port".into()))?;
        let mut o = Self::port_only(port);
        o.free.splice(0..0, camera.camera.model.param_names().iter().map(|s| s.to_string()));
        Ok(o)
    }
}

/// One view's outcome.
#[derive(Clone, Debug)]
pub struct PortView {
    /// The view's name.
    pub name: String,
    /// Its board pose.
    pub cam_from_board: Transform,
    /// RMS of its corners, pixels.
    pub rms_px: f64,
    /// Projected minus measured pixel of every corner (`None` where it does not project).
    pub residuals: Vec<Option<Vector2<f64>>>,
}

/// A calibration behind a flat port.
#[derive(Clone, Debug)]
pub struct PortCalibration {
    /// The camera and its port.
    pub camera: HousedCamera,
    /// The names of the solver's parameters (`HousedCamera::solver_model`'s: the base model's, then the port's).
    pub names: Vec<&'static str>,
    /// The starting values, same order.
    pub start: Vec<f64>,
    /// The values reached, same order.
    pub params: Vec<f64>,
    /// Whether each was re-estimated.
    pub free: Vec<bool>,
    /// Standard deviation of each re-estimated parameter (`None` for a held one), scaled by the residual variance.
    pub std: Vec<Option<f64>>,
    /// Estimated standard deviation of a corner coordinate, pixels.
    pub sigma_px: f64,
    /// RMS over every corner, pixels.
    pub rms_px: f64,
    /// Per view.
    pub views: Vec<PortView>,
    /// Iterations of the kept solve.
    pub iterations: usize,
    /// Whether it met a convergence test.
    pub converged: bool,
    /// Things worth knowing.
    pub warnings: Vec<String>,
}

/// The starting camera of a joint calibration from a central calibration of the same in-water views: focal
/// lengths divided by `n_water / n_inside` (a flat port magnifies by about that near the axis), the principal
/// point kept, the distortion at the model's neutral values.
pub fn joint_start(central: &crate::camera::Camera, n_water_over_inside: f64) -> Result<crate::camera::Camera> {
    let info = central.model.info();
    let p = (info.pinhole)(&central.params);
    let s = PinholeStart { fx: p.fx / n_water_over_inside, fy: p.fy / n_water_over_inside, ..p };
    let params = (info.start)(&s)
        .ok_or_else(|| Error::InvalidArgument(format!("model {} cannot start from a pinhole", central.model.name())))?;
    crate::camera::Camera::new(central.model, params, central.width, central.height)
}

/// Calibrates the port of `start` (and the intrinsics named free) from in-water views (module documentation).
pub fn calibrate_port(start: &HousedCamera, views: &[CalibView], opts: &PortCalibOptions) -> Result<PortCalibration> {
    let port =
        start.port.ok_or_else(|| Error::InvalidArgument("calibrating a flat port needs a starting port".into()))?;
    let (model, params0, names) = start.solver_model()?;
    let model_name = start.camera.model.name();
    for f in &opts.free {
        if !names.contains(&f.as_str()) {
            return Err(Error::UnknownParam { name: f.clone(), model: model_name, known: names.join(" ") });
        }
    }
    let fixed: Vec<FixedParam> =
        names.iter().filter(|n| !opts.free.iter().any(|f| f == *n)).map(|n| FixedParam::new(n)).collect();
    let layout = ParamLayout::named(model_name, &names, &fixed, None)?;
    let mut priors = Vec::with_capacity(opts.priors.len());
    for (name, value, sigma) in &opts.priors {
        let index = names.iter().position(|n| n == name).ok_or_else(|| Error::UnknownParam {
            name: name.clone(),
            model: model_name,
            known: names.join(" "),
        })?;
        if !opts.free.contains(name) {
            return Err(Error::InvalidArgument(format!("a prior on {name}, which is held: free it or drop the prior")));
        }
        priors.push(Prior::Param { camera: 0, index, value: *value, sigma: *sigma });
    }
    if views.len() < 2 {
        return Err(Error::TooFewViews {
            usable: views.len(),
            needed: 2,
            detail: "; a port's distance and tilt need the board in at least two poses".into(),
        });
    }
    let distance_free = opts.free.iter().any(|f| f == "port_distance");
    // The starts: the given port, and for a flat port with its distance free the other distances.
    let mut starts = vec![port];
    if let (Port::Flat(flat), true) = (port, distance_free) {
        for &d in opts.distance_starts.iter().filter(|d| (*d / flat.distance - 1.0).abs() > 0.05) {
            starts.push(Port::Flat(FlatPort { distance: d, ..flat }));
        }
    }
    let mut best: Option<(Problem, Solution)> = None;
    for port_start in starts {
        let cam = HousedCamera { camera: start.camera.clone(), port: Some(port_start) };
        let fixed_views: Vec<FixedView> =
            views.iter().enumerate().map(|(frame, view)| FixedView { camera: 0, frame, view }).collect();
        let poses = fit_board_poses_housed(
            std::slice::from_ref(&cam),
            &[Transform::identity()],
            &fixed_views,
            views.len(),
            opts.loss,
        )?;
        let Some(frames) = poses.rig_from_board.iter().copied().collect::<Option<Vec<Transform>>>() else {
            continue;
        };
        let all: Vec<Vec<bool>> = views.iter().map(|v| vec![true; v.image.len()]).collect();
        let with_flags: Vec<(&CalibView, &[bool])> = views.iter().zip(&all).map(|(v, a)| (v, a.as_slice())).collect();
        let problem = super::mono_problem_of(CameraBlock { model, layout: layout.clone() }, &with_flags, opts.loss)?
            .with_priors(priors.clone())?;
        let state = State { params: vec![cam.solver_model()?.1], globals: Vec::new(), frames };
        let Ok(sol) = problem.solve(state, opts.max_iterations) else { continue };
        if !sol.final_cost.is_finite() || sol.residuals.is_empty() {
            continue;
        }
        if best.as_ref().is_none_or(|(_, b)| sol.final_cost < b.final_cost) {
            best = Some((problem, sol));
        }
    }
    let (problem, sol) = best.ok_or_else(|| {
        Error::Degenerate("no start of the port gave a solve: the board poses could not be found through it".into())
    })?;
    let free: Vec<bool> = layout.held.iter().map(|h| !h).collect();
    if !sol.null_directions.is_empty() {
        let free_names: Vec<&str> = names.iter().zip(&free).filter(|(_, f)| **f).map(|(n, _)| *n).collect();
        let mut involved = Vec::new();
        for dir in &sol.null_directions {
            for (k, name) in free_names.iter().enumerate() {
                if dir.get(k).is_some_and(|v| v.abs() > 0.1) && !involved.contains(name) {
                    involved.push(*name);
                }
            }
        }
        return Err(Error::Degenerate(format!(
            "the in-water views do not determine {} separately: put the board at more distances and tilts, or hold \
             the intrinsics at an air calibration",
            if involved.is_empty() { "the board poses".to_string() } else { involved.join(", ") }
        )));
    }
    let corners: usize = problem.corners();
    // Each prior is one more residual.
    let dof = (2 * corners + opts.priors.len()).saturating_sub(problem.num_unknowns());
    let sigma2 = if dof > 0 { 2.0 * sol.final_cost / dof as f64 } else { 0.0 };
    let params = sol.state.params[0].clone();
    let std: Vec<Option<f64>> = match &sol.cov_global {
        Some(cov) => {
            let c = problem.camera_covariance(cov, 0);
            free.iter().enumerate().map(|(i, f)| f.then(|| (c[(i, i)] * sigma2).sqrt())).collect()
        }
        None => vec![None; params.len()],
    };
    // A flat port's distance that the views leave undetermined (its standard deviation over half its value, or a
    // distance that is no distance) is refused rather than returned.
    if let (Some(i), true) = (names.iter().position(|n| *n == "port_distance"), distance_free) {
        let s = std[i].unwrap_or(f64::INFINITY);
        if !(params[i] > 0.0 && s <= 0.5 * params[i]) {
            return Err(Error::Degenerate(format!(
                "the in-water views do not determine the port's distance ({:.1} +- {:.1} mm): put the board at more \
                 distances and tilts, or hold the intrinsics at an air calibration",
                params[i] * 1e3,
                s * 1e3
            )));
        }
    }
    let camera = start.with_solver_params(&params)?;
    let mut sq = Vec::new();
    let views_out: Vec<PortView> = views
        .iter()
        .enumerate()
        .map(|(k, v)| {
            let res = sol.residuals[k].clone();
            let e: Vec<f64> = res.iter().flatten().map(|r| r.norm_squared()).collect();
            sq.extend(&e);
            PortView {
                name: v.name.clone(),
                cam_from_board: sol.state.frames[k],
                rms_px: (e.iter().sum::<f64>() / e.len().max(1) as f64).sqrt(),
                residuals: res,
            }
        })
        .collect();
    let mut warnings = Vec::new();
    if !sol.converged {
        warnings.push(format!("the solve stopped before converging ({})", sol.reason));
    }
    if let (Some(i), true) = (names.iter().position(|n| *n == "port_distance"), distance_free) {
        if let Some(s) = std[i] {
            if s > 0.25 * params[i] {
                warnings.push(format!(
                    "the port's distance is poorly determined ({:.1} +- {:.1} mm): the boards cover too narrow a range \
                     of distances and angles",
                    params[i] * 1e3,
                    s * 1e3
                ));
            }
        }
    }
    Ok(PortCalibration {
        camera,
        names,
        start: params0,
        params,
        free,
        std,
        sigma_px: sigma2.sqrt(),
        rms_px: (sq.iter().sum::<f64>() / sq.len().max(1) as f64).sqrt(),
        views: views_out,
        iterations: sol.iterations,
        converged: sol.converged,
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::housing::{FlatPort, N_WATER};
    use crate::camera::{Camera, ModelKind};
    use crate::rng::Rng;
    use nalgebra::Vector3;

    fn truth() -> HousedCamera {
        let camera = Camera::new(
            ModelKind::PinholeRadtan5,
            vec![640.0, 640.0, 639.5, 479.5, -0.03, 0.01, 0.0005, -0.0003, 0.0],
            1280,
            960,
        )
        .unwrap();
        let port = FlatPort::new(Vector3::new(0.02, -0.015, 1.0), 0.08, 0.01, 1.0, 1.49, N_WATER).unwrap();
        HousedCamera::flat(camera, port)
    }

    fn views(cam: &HousedCamera, noise: f64, seed: u64) -> Vec<CalibView> {
        let mut rng = Rng::new(seed);
        let object: Vec<Vector3<f64>> =
            (0..10).flat_map(|r| (0..10).map(move |c| Vector3::new(c as f64 * 0.03, r as f64 * 0.03, 0.0))).collect();
        (0..14)
            .map(|k| {
                let a = k as f64 * 0.9;
                let z = 0.5 + 0.12 * k as f64;
                let rot =
                    crate::transform::rotation_from_axis_angle(&Vector3::new(0.35 * a.cos(), 0.35 * a.sin(), 0.1));
                let t = Vector3::new(-0.135 + 0.1 * a.sin(), -0.135 + 0.08 * a.cos(), z);
                let pose = Transform::new(rot.to_rotation_matrix().into_inner(), t);
                let image = object
                    .iter()
                    .map(|x| cam.project(&pose.apply(x)).unwrap() + Vector2::new(rng.normal(), rng.normal()) * noise)
                    .collect();
                CalibView { name: format!("v{k}"), object: object.clone(), image }
            })
            .collect()
    }

    #[test]
    fn the_port_is_recovered_with_the_intrinsics_held_and_jointly() {
        let truth = truth();
        let vs = views(&truth, 0.02, 5);
        let Some(Port::Flat(tp)) = truth.port else { panic!("a flat port") };
        // Port only: a wrong start (the normal along z, 3 cm away).
        let mut start = truth.clone();
        start.port =
            Some(Port::Flat(FlatPort::new(Vector3::z(), 0.03, tp.thickness, 1.0, tp.n_glass, tp.n_water).unwrap()));
        let cal = calibrate_port(&start, &vs, &PortCalibOptions::port_only(&start.port.unwrap())).unwrap();
        let Some(Port::Flat(p)) = cal.camera.port else { panic!("a flat port") };
        let angle = p.normal.angle(&tp.normal).to_degrees();
        eprintln!(
            "port only: distance {:.3} mm off, normal {angle:.4} deg, rms {:.4}",
            (p.distance - tp.distance) * 1e3,
            cal.rms_px
        );
        assert!((p.distance - tp.distance).abs() < 1e-3 && angle < 0.05, "{p:?}");
        // Noise 0.02 px per coordinate: sigma_px estimates it, and the RMS of the residuals' lengths is sqrt(2) times it.
        assert!((cal.sigma_px / 0.02 - 1.0).abs() < 0.1, "sigma {}", cal.sigma_px);
        assert!((cal.rms_px / (0.02 * 2f64.sqrt()) - 1.0).abs() < 0.1, "rms {}", cal.rms_px);
        let i = cal.names.iter().position(|n| *n == "port_distance").unwrap();
        assert!(cal.std[i].unwrap() > 0.0 && cal.std[0].is_none());
        // Jointly: the intrinsics start from a central fit's focal length over n_water.
        let mut central = truth.camera.clone();
        central.params[0] *= N_WATER;
        central.params[1] *= N_WATER;
        let start = HousedCamera { camera: joint_start(&central, N_WATER).unwrap(), port: start.port };
        let joint = calibrate_port(&start, &vs, &PortCalibOptions::joint(&start).unwrap()).unwrap();
        let Some(Port::Flat(q)) = joint.camera.port else { panic!("a flat port") };
        eprintln!(
            "joint: fx {:.3}, distance {:.3} mm off, normal {:.4} deg, rms {:.4}",
            joint.camera.camera.params[0],
            (q.distance - tp.distance) * 1e3,
            q.normal.angle(&tp.normal).to_degrees(),
            joint.rms_px
        );
        assert!((joint.camera.camera.params[0] - 640.0).abs() < 2.0 && (q.distance - tp.distance).abs() < 5e-3);
        assert!((joint.sigma_px / 0.02 - 1.0).abs() < 0.1, "sigma {}", joint.sigma_px);
    }

    #[test]
    fn a_dome_centre_is_recovered_with_the_intrinsics_held_or_under_a_prior() {
        use crate::camera::DomePort;
        let mut truth = truth();
        let dome = DomePort::new(Vector3::new(0.0015, -0.001, -0.006), 0.05, 0.005, 1.0, 1.49, N_WATER).unwrap();
        truth.port = Some(Port::Dome(dome));
        let vs = views(&truth, 0.02, 9);
        let centred = DomePort { centre: Vector3::zeros(), ..dome };
        let start = HousedCamera { camera: truth.camera.clone(), port: Some(Port::Dome(centred)) };
        let opts = PortCalibOptions::port_only(&start.port.unwrap());
        assert_eq!(opts.free, DOME_FREE);
        let cal = calibrate_port(&start, &vs, &opts).unwrap();
        let Some(Port::Dome(d)) = cal.camera.port else { panic!("a dome") };
        eprintln!("dome centre {:?} mm off, sigma {:.4} px", (d.centre - dome.centre) * 1e3, cal.sigma_px);
        assert!((d.centre - dome.centre).norm() < 2e-4 && (cal.sigma_px / 0.02 - 1.0).abs() < 0.1, "{d:?}");
        // Every intrinsic free under priors at the truth: the same centre, and each prior is a residual.
        let mut o = opts.clone();
        for (n, v) in truth.camera.model.param_names().iter().zip(&truth.camera.params) {
            o.free.push(n.to_string());
            o.priors.push((n.to_string(), *v, 0.05 * (1.0 + v.abs()) * 1e-2));
        }
        let with_prior = calibrate_port(&start, &vs, &o).unwrap();
        let Some(Port::Dome(dp)) = with_prior.camera.port else { panic!("a dome") };
        assert!((dp.centre - dome.centre).norm() < 3e-4, "{dp:?}");
        // A prior on a held parameter is refused.
        let mut bad = opts.clone();
        bad.priors.push(("fx".into(), 640.0, 1.0));
        assert!(calibrate_port(&start, &vs, &bad).unwrap_err().to_string().contains("held"));
    }

    #[test]
    fn views_at_one_distance_leave_the_joint_port_distance_undetermined() {
        // Fronto-parallel boards at one distance: with the intrinsics free, a flat port's distance trades against
        // the focal length and the distortion.
        let truth = truth();
        let object: Vec<Vector3<f64>> =
            (0..10).flat_map(|r| (0..10).map(move |c| Vector3::new(c as f64 * 0.03, r as f64 * 0.03, 0.0))).collect();
        let mut rng = Rng::new(4);
        let vs: Vec<CalibView> = (0..6)
            .map(|k| {
                let a = k as f64;
                let rot = crate::transform::rotation_from_axis_angle(&Vector3::new(0.0, 0.0, 0.3 * a));
                let pose =
                    Transform::new(rot.to_rotation_matrix().into_inner(), Vector3::new(-0.1 + 0.02 * a, -0.1, 0.8));
                let image = object
                    .iter()
                    .map(|x| truth.project(&pose.apply(x)).unwrap() + Vector2::new(rng.normal(), rng.normal()) * 0.05)
                    .collect();
                CalibView { name: format!("v{k}"), object: object.clone(), image }
            })
            .collect();
        let mut central = truth.camera.clone();
        central.params[0] *= N_WATER;
        central.params[1] *= N_WATER;
        let start = HousedCamera { camera: joint_start(&central, N_WATER).unwrap(), port: truth.port };
        let outcome = calibrate_port(&start, &vs, &PortCalibOptions::joint(&start).unwrap());
        // Measured: the distance went to 0.0 +- 385 mm; refused, not returned.
        match outcome {
            Err(Error::Degenerate(why)) => assert!(why.contains("port's distance"), "{why}"),
            Err(e) => panic!("another error: {e}"),
            Ok(cal) => panic!("returned a port: {:?}, warnings {:?}", cal.camera.port, cal.warnings),
        }
    }

    #[test]
    fn too_few_views_and_unknown_parameters_are_refused() {
        let truth = truth();
        let vs = views(&truth, 0.0, 1);
        let only = PortCalibOptions::port_only(&truth.port.unwrap());
        let e = calibrate_port(&truth, &vs[..1], &only).unwrap_err();
        assert!(matches!(e, Error::TooFewViews { .. }), "{e}");
        let mut o = only.clone();
        o.free.push("port_tilt".into());
        assert!(calibrate_port(&truth, &vs, &o).unwrap_err().to_string().contains("port_tilt"));
        let air = HousedCamera { camera: truth.camera.clone(), port: None };
        assert!(calibrate_port(&air, &vs, &only).is_err());
    }
}
