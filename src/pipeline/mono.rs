//! One camera: from images, a detection JSON or corner files to views, the calibration, its report (with the
//! images where no board was found) and its calibration file.

use std::path::{Path, PathBuf};
use std::str::FromStr;

use crate::board::Board;
use crate::calib::report::{CalibReport, ModelFitReport, ReportView};
use crate::calib::{calibrate, views_from_detections, CalibOptions, CalibView, Calibration, FixedParam, Loss};
use crate::calibfile::CalibrationFile;
use crate::camera::ModelKind;
use crate::detect::{detect_files, DetectOptions};
use crate::error::{Error, FixedParamError, Result};

impl FromStr for FixedParam {
    type Err = Error;

    /// `NAME` (held at its default start) or `NAME=VALUE` (held at a finite value); spaces around are ignored.
    fn from_str(s: &str) -> Result<Self> {
        let bad = |reason| Error::FixedParam { spec: s.to_string(), reason };
        let (name, value) = match s.split_once('=') {
            Some((n, v)) => {
                let v: f64 = v.trim().parse().map_err(|_| bad(FixedParamError::NotANumber(v.to_string())))?;
                if !v.is_finite() {
                    return Err(bad(FixedParamError::NotFinite));
                }
                (n.trim(), Some(v))
            }
            None => (s.trim(), None),
        };
        if name.is_empty() {
            return Err(bad(FixedParamError::NoName));
        }
        Ok(match value {
            Some(v) => FixedParam::at(name, v),
            None => FixedParam::new(name),
        })
    }
}

/// Fixed parameters from a list of `NAME` / `NAME=VALUE` items (empty items are skipped).
pub fn parse_fixed<S: AsRef<str>>(items: &[S]) -> Result<Vec<FixedParam>> {
    items.iter().map(AsRef::as_ref).filter(|s| !s.trim().is_empty()).map(str::parse).collect()
}

/// Where the views come from.
#[derive(Clone, Debug)]
pub enum MonoSource {
    /// Image files or folders of images (not recursive), detected with `detect`.
    Images {
        /// The files or folders.
        inputs: Vec<PathBuf>,
        /// The board.
        board: Board,
        /// Detector settings.
        detect: DetectOptions,
    },
    /// A detection JSON (`rigcal detect --json`, `bench/opencv_detect.py`) of `board`.
    Detections {
        /// The file.
        path: PathBuf,
        /// The board (the file's must be the same size).
        board: Board,
    },
    /// Corner files (one per view, `u v` pairs) and the board points of all of them ([`crate::calib::corner_files`]);
    /// needs [`MonoPlan::size`].
    Corners {
        /// The corner files.
        files: Vec<PathBuf>,
        /// The model file (board points `X Y`).
        model_points: PathBuf,
    },
}

/// A mono calibration to run ([`run`]).
#[derive(Clone, Debug)]
pub struct MonoPlan {
    /// The views.
    pub source: MonoSource,
    /// Image size: needed with corner files; with images it replaces the images' size.
    pub size: Option<(u32, u32)>,
    /// The camera model.
    pub model: ModelKind,
    /// Parameters held fixed.
    pub fixed: Vec<FixedParam>,
    /// `fy / fx` held at this ratio.
    pub aspect: Option<f64>,
    /// The robust loss.
    pub loss: Loss,
    /// Set outlier views aside and solve again.
    pub drop_outlier_views: bool,
    /// Set outlier corners aside and solve again.
    pub drop_outlier_corners: bool,
    /// The camera's name in the report and the file.
    pub name: String,
    /// Further models to fit to the same views (`rigcal calibrate --model a,b,...`): the report lists every
    /// model and names the best-fitting one (lowest `sigma_px`), whose calibration is kept.
    pub compare: Vec<ModelKind>,
    /// Build the HTML report (`rigcal calibrate --html`; [`MonoOutcome::html`]).
    pub html: bool,
    /// Rank the used views by their influence on the result and by their residual (the report's `culprits`,
    /// [`super::culprits`]): one more calibration per view.
    pub culprits: bool,
    /// Start the solve here (model order) instead of Zhang's closed form (`rigcal refit-water`: the air
    /// calibration).
    pub initial: Option<Vec<f64>>,
}

impl MonoPlan {
    /// A plan with the defaults of `rigcal calibrate`: nothing fixed, squared loss, outlier views set aside,
    /// the camera named `cam0`.
    pub fn new(source: MonoSource, model: ModelKind) -> Self {
        MonoPlan {
            source,
            size: None,
            model,
            fixed: Vec::new(),
            aspect: None,
            loss: Loss::Squared,
            drop_outlier_views: true,
            drop_outlier_corners: false,
            name: "cam0".into(),
            compare: Vec::new(),
            html: false,
            culprits: false,
            initial: None,
        }
    }

    /// Checks what can be checked before any work.
    pub fn check(&self) -> Result<()> {
        self.loss.check()?;
        match &self.source {
            MonoSource::Images { inputs, .. } if inputs.is_empty() => {
                return Err(Error::InvalidArgument("no image files or folders given".into()))
            }
            MonoSource::Corners { files, .. } if files.is_empty() => {
                return Err(Error::InvalidArgument("no corner files given".into()))
            }
            MonoSource::Corners { .. } if self.size.is_none() => {
                return Err(Error::InvalidArgument("corner files need the image size".into()))
            }
            _ => {}
        }
        if let Some((w, h)) = self.size {
            if w == 0 || h == 0 {
                return Err(Error::InvalidArgument(format!("image size {w}x{h} has no pixels")));
            }
        }
        if self.name.is_empty() {
            return Err(Error::InvalidArgument("the camera needs a name".into()));
        }
        Ok(())
    }
}

/// The result of [`run`].
#[derive(Clone, Debug)]
pub struct MonoOutcome {
    /// The calibration.
    pub calibration: Calibration,
    /// Images that gave no view: (file, why).
    pub missing: Vec<(String, String)>,
    /// The calibration file.
    pub file: CalibrationFile,
    /// The report, with one entry per input image (those without a board last).
    pub report: CalibReport,
    /// The board of the views (none for corner files).
    pub board: Option<Board>,
    /// The HTML report (`plot::calibration_page`), when the plan asked for it.
    pub html: Option<String>,
    /// The views it was calibrated from (the report's view order; their measured corners).
    pub views: Vec<CalibView>,
}

impl MonoOutcome {
    /// Writes the report (when `report` is given) and then the calibration file, each atomically.
    pub fn write(&self, out: &Path, report: Option<&Path>) -> Result<()> {
        super::write_outputs(&self.file, out, report.map(|p| (p, &self.report)))
    }

    /// Writes the HTML report atomically; an error when the plan did not build one.
    pub fn write_html(&self, path: &Path) -> Result<()> {
        let html = self
            .html
            .as_deref()
            .ok_or_else(|| Error::InvalidArgument("no HTML report was built (set MonoPlan::html)".into()))?;
        crate::fsutil::write_atomic(path, html.as_bytes())
    }
}

/// The views of a source, the images without a board, the image size and the board.
type Views = (Vec<CalibView>, Vec<(String, String)>, (u32, u32), Option<Board>);

/// What a pipeline calls after each image it detected (a progress bar); `&|_| {}` for nothing.
pub type OnImage<'a> = &'a (dyn Fn(&crate::detect::ImageDetection) + Sync);

/// The views of a plan's source.
pub fn load_views(plan: &MonoPlan) -> Result<Views> {
    load_views_with(plan, &|_| {})
}

/// [`load_views`], calling `on_image` after each image detected.
pub fn load_views_with(plan: &MonoPlan, on_image: OnImage) -> Result<Views> {
    let (report, board) = match &plan.source {
        MonoSource::Corners { files, model_points } => {
            let size = plan.size.ok_or_else(|| Error::InvalidArgument("corner files need the image size".into()))?;
            let views = crate::calib::corner_files::load_corner_views(files, model_points)?;
            return Ok((views, Vec::new(), size, None));
        }
        MonoSource::Detections { path, board } => {
            (super::detections::read_detections(path, Some(board.size()))?, board)
        }
        MonoSource::Images { inputs, board, detect } => (detect_files(inputs, board.size(), detect, on_image)?, board),
    };
    let d = views_from_detections(&report, board)?;
    Ok((d.views, d.missing, plan.size.unwrap_or((d.width, d.height)), Some(*board)))
}

/// Calibrates a camera as the plan says: the views, the calibration, the report and the file. With models to
/// compare, each is fitted to the same views; the best (lowest `sigma_px`) is kept, and the report lists them all.
pub fn run(plan: &MonoPlan) -> Result<MonoOutcome> {
    run_with(plan, &|_| {})
}

/// [`run`], calling `on_image` after each image detected (`rigcal calibrate`'s progress bar).
pub fn run_with(plan: &MonoPlan, on_image: OnImage) -> Result<MonoOutcome> {
    plan.check()?;
    let (views, missing, (w, h), board) = load_views_with(plan, on_image)?;
    let options = |model: ModelKind| {
        let mut opts = CalibOptions::new(model, w, h);
        opts.fixed = plan.fixed.clone();
        opts.aspect = plan.aspect;
        opts.loss = plan.loss;
        opts.drop_outlier_views = plan.drop_outlier_views;
        opts.drop_outlier_corners = plan.drop_outlier_corners;
        if model == plan.model {
            opts.initial.clone_from(&plan.initial);
        }
        opts
    };
    let fit = |model: ModelKind| calibrate(&views, &options(model));
    let culprits = |cal: &Calibration| {
        if plan.culprits {
            super::culprits::rank(&views, cal, &options(cal.camera.model))
        } else {
            Vec::new()
        }
    };
    if plan.compare.is_empty() {
        let cal = fit(plan.model)?;
        let file = super::files::mono_file(&cal, &plan.name, board.as_ref(), missing.len());
        let mut report = report(&cal, &views, &plan.name, &missing);
        report.culprits = culprits(&cal);
        let html = plan.html.then(|| crate::plot::calibration_page(&report, &views));
        return Ok(MonoOutcome { calibration: cal, missing, file, report, board, html, views });
    }
    let mut models = vec![plan.model];
    for m in &plan.compare {
        if !models.contains(m) {
            models.push(*m);
        }
    }
    let mut results: Vec<(ModelKind, Result<Calibration>)> = models.iter().map(|&m| (m, fit(m))).collect();
    // The best: the lowest sigma among the models that used the most views (a model that set views aside is
    // measured on fewer, easier corners).
    let most = results.iter().filter_map(|(_, r)| r.as_ref().ok().map(|c| c.views_used())).max();
    let best = results
        .iter()
        .enumerate()
        .filter_map(|(i, (_, r))| r.as_ref().ok().map(|c| (i, c)))
        .filter(|(_, c)| Some(c.views_used()) == most)
        .min_by(|a, b| a.1.sigma_px.total_cmp(&b.1.sigma_px))
        .map(|(i, _)| i);
    let table: Vec<ModelFitReport> = results
        .iter()
        .map(|(m, r)| match r {
            Ok(c) => ModelFitReport {
                model: m.name().to_string(),
                rms_px: Some(c.rms_px),
                sigma_px: Some(c.sigma_px),
                views_used: c.views_used(),
                params: m.num_params(),
                warnings: c.warnings.clone(),
                error: None,
            },
            Err(e) => ModelFitReport {
                model: m.name().to_string(),
                rms_px: None,
                sigma_px: None,
                views_used: 0,
                params: m.num_params(),
                warnings: Vec::new(),
                error: Some(e.to_string()),
            },
        })
        .collect();
    let Some(best) = best else {
        let why: Vec<String> =
            table.iter().map(|t| format!("{}: {}", t.model, t.error.as_deref().unwrap_or("?"))).collect();
        return Err(Error::InvalidArgument(format!("no model could be calibrated ({})", why.join("; "))));
    };
    let mut table = table;
    comparison_warnings(&mut table, &results, best, &views);
    let (best_model, Ok(cal)) = results.swap_remove(best) else {
        return Err(Error::InvalidArgument("the best model has no calibration".into()));
    };
    let file = super::files::mono_file(&cal, &plan.name, board.as_ref(), missing.len());
    let mut report = report(&cal, &views, &plan.name, &missing);
    report.models = table;
    report.best_model = Some(best_model.name().to_string());
    report.culprits = culprits(&cal);
    let html = plan.html.then(|| crate::plot::calibration_page(&report, &views));
    Ok(MonoOutcome { calibration: cal, missing, file, report, board, html, views })
}

/// A model whose sigma exceeds the best one's by this factor is said to fit poorly.
pub const POOR_FIT_RATIO: f64 = 1.25;

/// Warns, in the comparison table (one row per entry of `results`), of every model that fits clearly worse than
/// the best (`results[best]`): by how much, and, for a model whose calibrated camera cannot image rays at 90 degrees
/// from its axis ([`crate::camera::Camera::images_ninety_degrees`]), how far from the axis the corners reach through the best
/// model.
fn comparison_warnings(
    table: &mut [ModelFitReport],
    results: &[(ModelKind, Result<Calibration>)],
    best: usize,
    views: &[CalibView],
) {
    let Ok(best) = &results[best].1 else { return };
    let widest = views
        .iter()
        .flat_map(|v| v.image.iter())
        .filter_map(|px| best.camera.unproject(px))
        .map(|r| (r.direction.z / r.direction.norm()).clamp(-1.0, 1.0).acos().to_degrees())
        .fold(0.0f64, f64::max);
    for (t, (_, r)) in table.iter_mut().zip(results) {
        let Ok(cal) = r else { continue };
        if cal.camera.model == best.camera.model || cal.sigma_px <= POOR_FIT_RATIO * best.sigma_px {
            continue;
        }
        let domain = if cal.camera.images_ninety_degrees() {
            String::new()
        } else {
            format!(
                "; it cannot image rays at or past 90 degrees from the optical axis, and the corners reach {widest:.1} \
                 degrees through {}",
                best.camera.model
            )
        };
        t.warnings.push(format!(
            "fits poorly: sigma {:.4} px is {:.1}x that of the best model ({}, {:.4} px){domain}",
            cal.sigma_px,
            cal.sigma_px / best.sigma_px,
            best.camera.model,
            best.sigma_px
        ));
    }
}

/// The report of a calibration of `views`, its camera named `name`, with the images that gave no view appended.
pub fn report(cal: &Calibration, views: &[CalibView], name: &str, missing: &[(String, String)]) -> CalibReport {
    let mut report = CalibReport::new(cal, name);
    report.figures = Some(crate::calib::figures::figures(cal, views));
    report.views.extend(missing.iter().map(|(f, note)| ReportView::not_used(f, note)));
    report.views_total += missing.len();
    report
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixed_parameters_parse_with_typed_errors() {
        assert_eq!("k3".parse::<FixedParam>().unwrap(), FixedParam::new("k3"));
        assert_eq!(" cx = 320 ".parse::<FixedParam>().unwrap(), FixedParam::at("cx", 320.0));
        let err = "cx=abc".parse::<FixedParam>().unwrap_err();
        assert!(matches!(err, Error::FixedParam { reason: FixedParamError::NotANumber(_), .. }), "{err}");
        assert_eq!(err.to_string(), "--fix cx=abc: 'abc' is not a number");
        let err = "cx=inf".parse::<FixedParam>().unwrap_err();
        assert!(matches!(err, Error::FixedParam { reason: FixedParamError::NotFinite, .. }), "{err}");
        assert!(matches!("=3".parse::<FixedParam>(), Err(Error::FixedParam { reason: FixedParamError::NoName, .. })));
        let list = parse_fixed(&["k3", "", "cy=240"]).unwrap();
        assert_eq!(list, [FixedParam::new("k3"), FixedParam::at("cy", 240.0)]);
    }

    #[test]
    fn plans_are_checked_before_work() {
        let corners = MonoSource::Corners { files: vec!["a.txt".into()], model_points: "m.txt".into() };
        let mut plan = MonoPlan::new(corners, ModelKind::PinholeRadtan5);
        assert!(plan.check().is_err(), "corner files without a size");
        plan.size = Some((640, 480));
        assert!(plan.check().is_ok());
        plan.loss = Loss::Huber(-1.0);
        assert!(plan.check().is_err());
    }
}
