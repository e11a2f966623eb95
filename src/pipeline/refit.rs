//! `rigcal refit-water`: an in-air calibration refitted for water from a few in-water views (issue 11,
//! `docs/underwater.md`).
//!
//! `--housing none` (seed 002's way): the camera stays a central model; the parameters water changes are
//! re-estimated from the in-water views, starting at their air values, and the others are held at their air
//! values (an infinitely strong prior). By default the re-estimated ones are the focal lengths and the first
//! radial coefficient the model has (`fx fy k1`; `--free` names others): a port bends the rays about its axis,
//! which a focal length and a radial term absorb, and leaves the principal point, the tangential terms and the
//! higher radial terms, which a few views determine poorly, where the air calibration put them (on the dome set,
//! freeing `k2` as well made 5-view refits worse: `docs/underwater.md`). The report
//! says which parameters moved and by how much, with both standard deviations.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::mono::{self, MonoPlan, MonoSource, OnImage};
use crate::calib::fixed::{fit_board_poses, FixedView};
use crate::calib::housed::{self, PortCalibOptions};
use crate::calib::{CalibOptions, FixedParam, Loss};
use crate::calibfile::CalibrationFile;
use crate::camera::housing::{FlatPort, HousedCamera, HousingEntry, Port};
use crate::camera::DomePort;
use crate::camera::ModelKind;
use crate::error::{Error, Result};
use crate::transform::Transform;

/// The parameters refitted by default, where the model has them.
pub const DEFAULT_FREE: [&str; 3] = ["fx", "fy", "k1"];

/// What the housing is taken to be.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RefitHousing {
    /// A central model absorbs the water (focal length and distortion refitted).
    None,
    /// A flat port modelled explicitly: the port's normal and distance are estimated from this start (its
    /// thickness and indices are held), with the intrinsics held at the air calibration's, or, without an air
    /// file, estimated with them from a central calibration of the same views (`calib::housed`).
    Flat(FlatPort),
    /// A dome port modelled explicitly: its centre (the camera's offset from it) estimated from this start (its
    /// radius, thickness and indices are held), the intrinsics as for [`RefitHousing::Flat`].
    Dome(DomePort),
}

/// A refit to run.
#[derive(Clone, Debug)]
pub struct RefitPlan {
    /// The in-air calibration file (required with [`RefitHousing::None`]; without one a flat port is calibrated
    /// jointly with the intrinsics: `rigcal calibrate --housing flat`).
    pub air: Option<PathBuf>,
    /// The model calibrated without an air file (`pinhole-radtan5` by default).
    pub model: ModelKind,
    /// The camera in it (default: its first).
    pub camera: Option<String>,
    /// The in-water views (images or a detection JSON).
    pub source: MonoSource,
    /// The housing model.
    pub housing: RefitHousing,
    /// The parameters to re-estimate (default [`DEFAULT_FREE`] where the model has them).
    pub free: Option<Vec<String>>,
    /// With a port and an air file: also re-estimate every intrinsic, each with a Gaussian prior at its air value
    /// and its air standard deviation times this factor (the air file's `std`; a parameter without one is held).
    pub prior_air: Option<f64>,
    /// Build the HTML report ([`RefitOutcome::html`]).
    pub html: bool,
}

/// One parameter in the report.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RefitParam {
    /// Its registry name.
    pub name: String,
    /// Whether it was re-estimated (else held at its air value).
    pub free: bool,
    /// In air.
    pub air: f64,
    /// Its standard deviation in the air file (null when the file has none).
    pub air_std: Option<f64>,
    /// In water.
    pub water: f64,
    /// Its standard deviation from the in-water views (null for a held parameter).
    pub water_std: Option<f64>,
    /// `water - air`.
    pub change: f64,
    /// `change` over the two standard deviations combined (null without them): how many sigmas it moved.
    pub change_sigmas: Option<f64>,
}

impl RefitParam {
    /// A parameter: its name, whether it was re-estimated, its air (or starting) value and standard deviation, its
    /// value in water and standard deviation (non-finite deviations are left out).
    fn new(name: &str, free: bool, air: (f64, Option<f64>), water: (f64, Option<f64>)) -> Self {
        let a_std = air.1.filter(|v| v.is_finite());
        let w_std = water.1.filter(|v| v.is_finite());
        let change = water.0 - air.0;
        let combined = match (a_std, w_std) {
            (Some(a), Some(w)) => Some((a * a + w * w).sqrt()),
            (None, Some(w)) => Some(w),
            _ => None,
        };
        RefitParam {
            name: name.to_string(),
            free,
            air: air.0,
            air_std: a_std,
            water: water.0,
            water_std: w_std,
            change,
            change_sigmas: combined.filter(|c| *c > 0.0).map(|c| change / c),
        }
    }
}

/// The report (`refit.json`, `docs/underwater.md`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RefitReport {
    /// Version of rigcal that wrote it.
    pub rigcal_version: String,
    /// The air file (null for a joint calibration behind a flat port).
    pub air: Option<String>,
    /// The camera.
    pub camera: String,
    /// Its model.
    pub model: String,
    /// `none`, `flat` or `dome`.
    pub housing: String,
    /// The port reached (`housing: flat` or `dome`): as in the calibration file's `cameras[].housing`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub port: Option<HousingEntry>,
    /// In-water views used, and given.
    pub views_used: usize,
    /// Images given.
    pub views_total: usize,
    /// RMS of the in-water views' corners after the refit, pixels.
    pub rms_px: f64,
    /// The same views with the air calibration unchanged (each view's board pose fitted), pixels.
    pub air_rms_px: Option<f64>,
    /// Every parameter: air, water, the change and its size in standard deviations.
    pub params: Vec<RefitParam>,
    /// Things worth knowing.
    pub warnings: Vec<String>,
}

/// What [`run_with`] gives.
#[derive(Clone, Debug)]
pub struct RefitOutcome {
    /// The report.
    pub report: RefitReport,
    /// The in-water calibration file.
    pub file: CalibrationFile,
    /// The HTML report, when the plan asked for it: the parameters' changes, then the in-water calibration's
    /// page (`plot::calibration_page`).
    pub html: Option<String>,
}

impl RefitOutcome {
    /// Writes the report (when given) and then the file, each atomically.
    pub fn write(&self, out: &std::path::Path, report: Option<&std::path::Path>) -> Result<()> {
        super::write_outputs(&self.file, out, report.map(|p| (p, &self.report)))
    }

    /// Writes the HTML report atomically (an error when the plan did not ask for it).
    pub fn write_html(&self, path: &std::path::Path) -> Result<()> {
        let html = self.html.as_ref().ok_or_else(|| Error::InvalidArgument("no HTML report was built".into()))?;
        crate::fsutil::write_atomic(path, html.as_bytes())
    }
}

/// The refit ([`RefitPlan`]), calling `on_image` after each image detected.
pub fn run_with(plan: &RefitPlan, on_image: OnImage) -> Result<RefitOutcome> {
    match plan.housing {
        RefitHousing::None => {
            let air = plan.air.as_ref().ok_or_else(|| {
                Error::InvalidArgument("a central refit (--housing none) needs the air calibration (--air)".into())
            })?;
            if plan.prior_air.is_some() {
                return Err(Error::InvalidArgument(
                    "a prior from the air calibration is built for --housing flat and dome only".into(),
                ));
            }
            run_central(plan, air, on_image)
        }
        RefitHousing::Flat(port) => run_port(plan, &Port::Flat(port), on_image),
        RefitHousing::Dome(dome) => run_port(plan, &Port::Dome(dome), on_image),
    }
}

/// `--housing none`.
fn run_central(plan: &RefitPlan, air_path: &std::path::Path, on_image: OnImage) -> Result<RefitOutcome> {
    let air_file = CalibrationFile::load(air_path)?;
    let name = plan.camera.clone().or_else(|| air_file.cameras.first().map(|c| c.name.clone())).unwrap_or_default();
    let entry = air_file.entry(&name)?;
    let air = entry.camera()?;
    let names = air.model.param_names();
    let free: Vec<String> = match &plan.free {
        Some(f) => {
            if let Some(bad) = f.iter().find(|n| !names.contains(&n.as_str())) {
                return Err(Error::InvalidArgument(format!(
                    "--free {bad}: model {} has no such parameter (it has {})",
                    air.model,
                    names.join(" ")
                )));
            }
            f.clone()
        }
        None => DEFAULT_FREE.iter().filter(|n| names.contains(n)).map(|n| n.to_string()).collect(),
    };
    if free.is_empty() {
        return Err(Error::InvalidArgument(format!(
            "model {} has none of {} to refit: name the parameters with --free",
            air.model,
            DEFAULT_FREE.join(" ")
        )));
    }
    let mut mono_plan = MonoPlan::new(plan.source.clone(), air.model);
    mono_plan.name = name.clone();
    mono_plan.initial = Some(air.params.clone());
    mono_plan.fixed = names
        .iter()
        .zip(&air.params)
        .filter(|(n, _)| !free.iter().any(|f| f == *n))
        .map(|(n, v)| FixedParam { name: n.to_string(), value: Some(*v) })
        .collect();
    // A few views: keep them all (an outlier view would leave too few).
    mono_plan.drop_outlier_views = false;
    let out = mono::run_with(&mono_plan, on_image)?;
    let cal = &out.calibration;
    if (cal.camera.width, cal.camera.height) != (air.width, air.height) {
        return Err(Error::InvalidArgument(format!(
            "the in-water images are {}x{} but {} calibrates camera {name} at {}x{}",
            cal.camera.width,
            cal.camera.height,
            air_path.display(),
            air.width,
            air.height
        )));
    }
    let air_std = entry.std.as_ref();
    let params: Vec<RefitParam> = names
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let is_free = free.iter().any(|f| f == n);
            let a_std = air_std.and_then(|m| m.get(n));
            RefitParam::new(n, is_free, (air.params[i], a_std), (cal.camera.params[i], is_free.then(|| cal.std[i])))
        })
        .collect();
    // The air calibration as it is on the same views (already detected): each view's board pose fitted.
    let fixed: Vec<FixedView> =
        out.views.iter().enumerate().map(|(frame, view)| FixedView { camera: 0, frame, view }).collect();
    let held =
        fit_board_poses(std::slice::from_ref(&air), &[Transform::identity()], &fixed, fixed.len(), Loss::Squared)
            .ok()
            .and_then(|fit| rms(fit.residuals.iter().flatten().flatten()));
    let mut warnings = cal.warnings.clone();
    if cal.views_used() < 3 {
        warnings.push(format!("only {} in-water view(s) used: the refit is unsteady", cal.views_used()));
    }
    let poses: Vec<Transform> = cal
        .views
        .iter()
        .filter(|v| v.used)
        .filter_map(|v| v.cam_from_board.as_ref())
        .map(Transform::from_isometry)
        .collect();
    warnings.extend(alike_views_warning(&poses));
    let report = RefitReport {
        rigcal_version: env!("CARGO_PKG_VERSION").to_string(),
        air: Some(air_path.display().to_string()),
        camera: name,
        model: air.model.name().to_string(),
        housing: "none".to_string(),
        port: None,
        views_used: cal.views_used(),
        views_total: out.report.views_total,
        rms_px: cal.rms_px,
        air_rms_px: held,
        params,
        warnings,
    };
    let html = plan.html.then(|| {
        let rows: Vec<(String, String)> = std::iter::once((
            "RMS".to_string(),
            format!(
                "{:.4} px after the refit, {} with the air calibration as it is, over {} in-water views",
                report.rms_px,
                report.air_rms_px.map_or("-".to_string(), |a| format!("{a:.4} px")),
                report.views_used
            ),
        ))
        .chain(report.params.iter().map(|p| {
            let what = if p.free {
                format!(
                    "{:.6} -> {:.6}{} ({:+.6}{})",
                    p.air,
                    p.water,
                    p.water_std.map_or(String::new(), |s| format!(" +- {s:.6}")),
                    p.change,
                    p.change_sigmas.map_or(String::new(), |s| format!(", {s:+.1} sigma"))
                )
            } else {
                format!("{:.6}, held at its air value", p.air)
            };
            (p.name.clone(), what)
        }))
        .collect();
        let title = format!(
            "rigcal refit-water: {} ({}) from {}",
            report.camera,
            report.model,
            report.air.as_deref().unwrap_or("-")
        );
        crate::plot::calibration_page_with(&out.report, &out.views, Some((&title, "Refit from air", &rows)))
    });
    Ok(RefitOutcome { report, file: out.file, html })
}

/// `--housing flat|dome` (module documentation of `calib::housed`).
fn run_port(plan: &RefitPlan, port: &Port, on_image: OnImage) -> Result<RefitOutcome> {
    let kind = match port {
        Port::Flat(_) => "flat",
        Port::Dome(_) => "dome",
    };
    if plan.html {
        return Err(Error::InvalidArgument(format!(
            "the HTML report is not built for a {kind} port yet: leave out --html"
        )));
    }
    let air = match &plan.air {
        Some(path) => {
            let file = CalibrationFile::load(path)?;
            let name = plan.camera.clone().or_else(|| file.cameras.first().map(|c| c.name.clone())).unwrap_or_default();
            let entry = file.entry(&name)?.clone();
            let camera = entry.camera()?;
            Some((path.clone(), name, entry, camera))
        }
        None => None,
    };
    let model = air.as_ref().map_or(plan.model, |a| a.3.model);
    let name = air.as_ref().map_or_else(|| plan.camera.clone().unwrap_or_else(|| "cam0".into()), |a| a.1.clone());
    let mut mono_plan = MonoPlan::new(plan.source.clone(), model);
    mono_plan.name = name.clone();
    let (views, missing, size, board) = mono::load_views_with(&mono_plan, on_image)?;
    let views_total = views.len() + missing.len();
    let (start_camera, mut opts, air_rms) = match &air {
        Some((path, _, _, camera)) => {
            if size != (camera.width, camera.height) {
                return Err(Error::InvalidArgument(format!(
                    "the in-water images are {}x{} but {} calibrates camera {name} at {}x{}",
                    size.0,
                    size.1,
                    path.display(),
                    camera.width,
                    camera.height
                )));
            }
            let fixed: Vec<FixedView> =
                views.iter().enumerate().map(|(frame, view)| FixedView { camera: 0, frame, view }).collect();
            let held = fit_board_poses(
                std::slice::from_ref(camera),
                &[Transform::identity()],
                &fixed,
                fixed.len(),
                Loss::Squared,
            )
            .ok()
            .and_then(|fit| rms(fit.residuals.iter().flatten().flatten()));
            (camera.clone(), PortCalibOptions::port_only(port), held)
        }
        None => {
            // The intrinsics start from a central calibration of the same views.
            let mut o = CalibOptions::new(model, size.0, size.1);
            o.drop_outlier_views = false;
            let central = crate::calib::calibrate(&views, &o)?;
            let camera = housed::joint_start(&central.camera, port.magnification())?;
            let start = HousedCamera { camera: camera.clone(), port: Some(*port) };
            (camera, PortCalibOptions::joint(&start)?, None)
        }
    };
    if let Some(f) = &plan.free {
        opts.free = f.clone();
    }
    if let Some(scale) = plan.prior_air {
        let Some((path, _, entry, camera)) = &air else {
            return Err(Error::InvalidArgument("a prior from the air calibration needs the air file (--air)".into()));
        };
        if !(scale.is_finite() && scale > 0.0) {
            return Err(Error::InvalidArgument(format!("--prior-air {scale}: the factor must be positive")));
        }
        let std = entry.std.as_ref().ok_or_else(|| {
            Error::InvalidArgument(format!("{} has no standard deviations to make a prior of", path.display()))
        })?;
        for (name, value) in camera.model.param_names().iter().zip(&camera.params) {
            if let Some(s) = std.get(name).filter(|s| s.is_finite() && *s > 0.0) {
                if !opts.free.iter().any(|f| f == name) {
                    opts.free.push(name.to_string());
                }
                opts.priors.push((name.to_string(), *value, s * scale));
            }
        }
    }
    let start = HousedCamera { camera: start_camera, port: Some(*port) };
    let cal = housed::calibrate_port(&start, &views, &opts)?;
    let air_std = air.as_ref().and_then(|a| a.2.std.clone());
    let params: Vec<RefitParam> = cal
        .names
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let a_std = air_std.as_ref().and_then(|m| m.get(n));
            RefitParam::new(n, cal.free[i], (cal.start[i], a_std), (cal.params[i], cal.std[i]))
        })
        .collect();
    let nb = cal.camera.camera.params.len();
    // Held intrinsics keep the air file's standard deviations.
    let base_std: Vec<f64> = (0..nb)
        .map(|i| match cal.std[i] {
            Some(v) => v,
            None => air_std.as_ref().and_then(|m| m.get(cal.names[i])).unwrap_or(f64::NAN),
        })
        .collect();
    let port_out = cal.camera.port.ok_or_else(|| Error::InvalidArgument("the port's solve lost its port".into()))?;
    let mut entry = crate::calibfile::CameraEntry::new(&name, &cal.camera.camera, Some(&base_std), None);
    entry.housing = Some(HousingEntry::of(&port_out));
    let file = CalibrationFile::new(
        vec![entry],
        crate::calibfile::Provenance::now(board.as_ref(), views.len(), views_total, cal.rms_px),
    );
    let mut warnings = cal.warnings.clone();
    if views.len() < 3 {
        warnings.push(format!("only {} in-water view(s): the {kind} port is unsteady", views.len()));
    }
    let poses: Vec<Transform> = cal.views.iter().map(|v| v.cam_from_board).collect();
    warnings.extend(alike_views_warning(&poses));
    for (file, why) in &missing {
        warnings.push(format!("{file}: no board ({why})"));
    }
    let report = RefitReport {
        rigcal_version: env!("CARGO_PKG_VERSION").to_string(),
        air: air.as_ref().map(|a| a.0.display().to_string()),
        camera: name,
        model: model.name().to_string(),
        housing: kind.to_string(),
        port: Some(HousingEntry::of(&port_out)),
        views_used: views.len(),
        views_total,
        rms_px: cal.rms_px,
        air_rms_px: air_rms,
        params,
        warnings,
    };
    Ok(RefitOutcome { report, file, html: None })
}

/// Below this largest angle between two views' board normals, degrees, a refit's views are too alike to tell the
/// parameters it re-estimates apart. Measured on `underwater-dome-8x6` (`docs/underwater.md`, seven sets of 5 views):
/// the four sets spanning 48 to 104 degrees refit within 8 % of the full water calibration (the dome under the air
/// prior); of the three spanning 21 to 32 degrees, two miss by 38 and 40 % and one reaches 9.6 %.
pub const ALIKE_VIEWS_DEG: f64 = 40.0;

/// The warning of views too alike ([`ALIKE_VIEWS_DEG`]), if they are.
fn alike_views_warning(poses: &[Transform]) -> Option<String> {
    let normals: Vec<nalgebra::Vector3<f64>> = poses.iter().map(|p| p.rot.column(2).into_owned()).collect();
    let spread = normals.iter().flat_map(|a| normals.iter().map(move |b| a.angle(b).to_degrees())).fold(0.0, f64::max);
    (normals.len() >= 2 && spread < ALIKE_VIEWS_DEG).then(|| {
        format!(
            "the in-water views are alike: their boards' normals span {spread:.0} degrees (under {ALIKE_VIEWS_DEG:.0}); \
             the refit may not predict other views: add views tilted differently"
        )
    })
}

/// RMS of residual vectors' lengths; `None` for none.
fn rms<'a>(r: impl Iterator<Item = &'a nalgebra::Vector2<f64>>) -> Option<f64> {
    let e: Vec<f64> = r.map(|v| v.norm_squared()).collect();
    (!e.is_empty()).then(|| (e.iter().sum::<f64>() / e.len() as f64).sqrt())
}
