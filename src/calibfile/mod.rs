//! The calibration file: native YAML with a schema version, read by every consumer (`docs/file-format.md`).
//!
//! ```yaml
//! rigcal_calibration: 1                 # schema version
//! cameras:
//!   - name: cam0
//!     model: pinhole-radtan5            # registry name (rigcal models)
//!     image_size: [640, 480]            # width, height in pixels
//!     params: {fx: 536.1, fy: 536.0, cx: 342.4, cy: 235.5, k1: -0.265, k2: -0.047, p1: 0.0018, p2: -0.0003, k3: 0.25}
//!     std: {fx: 0.9, ...}               # optional: standard deviations, same names
//!     cam_from_rig: {R: [[1, 0, 0], [0, 1, 0], [0, 0, 1]], t: [0, 0, 0]}   # optional
//! provenance:
//!   rigcal_version: 0.1.0
//!   date: 2026-12-12T07:40:00Z
//!   board: {cols: 9, rows: 6, square: 0.03}     # optional (absent for corner files)
//!   views_used: 13
//!   views_total: 13
//!   rms_px: 0.39
//! ```
//! Written with `serde-saphyr` (pure Rust, maintained, budgets against alias bombs; `serde_yaml` is archived).
//! [`CalibrationFile::save`] writes atomically; [`CalibrationFile::load`] checks the version, the models and that
//! every parameter is present and finite. Errors are [`Error::CalibFile`] holding a typed [`CalibFileError`] and,
//! when there is one, the file's path.
//!
//! A consumer (a pose estimator, a rectifier) needs only this module and [`crate::camera`]:
//! ```no_run
//! # fn main() -> rigcal::Result<()> {
//! use rigcal::calibfile::CalibrationFile;
//! let cam = CalibrationFile::load("rig.yaml")?.camera("cam0")?;
//! let px = cam.project(&nalgebra::Vector3::new(0.1, -0.05, 1.0));
//! # let _ = px; Ok(())
//! # }
//! ```
//! Files are made from calibrations by `rigcal::pipeline::files` (this module knows nothing of the solvers).

use std::path::Path;
use std::time::{SystemTime, UNIX_EPOCH};

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

use crate::board::Board;
use crate::camera::housing::HousedCamera;
pub use crate::camera::housing::HousingEntry;
use crate::camera::ParamMap;
use crate::camera::{Camera, ModelKind};
use crate::error::{CalibFileError, Error, Result};
use crate::fsutil::write_atomic;
use crate::rectify::{Field, Layout, PixelRect, StereoProjection, StereoRectification};
use crate::transform::RigidFile;

mod frames;

pub use frames::{TransformEntry, TransformStd, CHAIN_TOLERANCE, ORTHONORMAL_TOLERANCE, RIG_FRAME};

/// The schema version this rigcal writes and reads.
pub const SCHEMA_VERSION: u32 = 1;
/// Largest file accepted, bytes.
pub const MAX_FILE_BYTES: u64 = 16 << 20;

/// The whole file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationFile {
    /// Schema version ([`SCHEMA_VERSION`]).
    pub rigcal_calibration: u32,
    /// The cameras, camera 0 first.
    pub cameras: Vec<CameraEntry>,
    /// Where the calibration comes from.
    pub provenance: Provenance,
    /// Stereo rectifications of camera pairs (optional; absent in mono files and older rig files).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub rectification: Vec<RectificationEntry>,
    /// Named transforms between frames (`to_from_from`: hand-eye results, mounts; optional, absent in older
    /// files); resolved with the cameras' `cam_from_rig` by [`CalibrationFile::transform`].
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub transforms: Vec<TransformEntry>,
}

/// The rectification of one pair of cameras (`docs/file-format.md`; the matrices of [`crate::rectify`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RectificationEntry {
    /// Name of the pair's first camera (camera 0 of the pair: R1, P1).
    pub cam0: String,
    /// Name of the pair's second camera (R2, P2).
    pub cam1: String,
    /// The rectified projection (absent in files written before it existed: perspective).
    #[serde(default)]
    pub projection: StereoProjection,
    /// The field-of-view control used, in `[0, 1]`, when alpha chose the scale (perspective).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha: Option<f64>,
    /// The horizontal field of view across the image's width, radians, when a field of view chose the scale.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fov_rad: Option<f64>,
    /// Rectified image size `[width, height]`, pixels.
    pub image_size: [u32; 2],
    /// `rect_from_cam0` rotation, rows.
    #[serde(rename = "R1")]
    pub r1: [[f64; 3]; 3],
    /// `rect_from_cam1` rotation, rows.
    #[serde(rename = "R2")]
    pub r2: [[f64; 3]; 3],
    /// Rectified projection of camera 0, 3x4 rows (for equirectangular: `f` in pixels per radian and the centre).
    #[serde(rename = "P1")]
    pub p1: [[f64; 4]; 3],
    /// Rectified projection of camera 1, 3x4 rows.
    #[serde(rename = "P2")]
    pub p2: [[f64; 4]; 3],
    /// Disparity-to-depth matrix, 4x4 rows (perspective only).
    #[serde(rename = "Q", default, skip_serializing_if = "Option::is_none")]
    pub q: Option<[[f64; 4]; 4]>,
    /// Valid region of camera 0's rectified image `[x, y, width, height]`, pixels.
    pub valid1: [u32; 4],
    /// Valid region of camera 1's rectified image.
    pub valid2: [u32; 4],
}

fn rows<const R: usize, const C: usize>(m: &nalgebra::SMatrix<f64, R, C>) -> [[f64; C]; R] {
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)] + 0.0))
}

fn matrix<const R: usize, const C: usize>(a: &[[f64; C]; R]) -> nalgebra::SMatrix<f64, R, C> {
    nalgebra::SMatrix::from_fn(|i, j| a[i][j])
}

impl RectificationEntry {
    /// The entry of a rectification of cameras named `cam0` and `cam1`.
    pub fn new(cam0: &str, cam1: &str, r: &StereoRectification) -> Self {
        let rect = |p: &PixelRect| [p.x, p.y, p.width, p.height];
        let (alpha, fov_rad) = match r.field {
            Field::Alpha(a) => (Some(a), None),
            Field::FovRad(f) => (None, Some(f)),
        };
        RectificationEntry {
            cam0: cam0.to_string(),
            cam1: cam1.to_string(),
            projection: r.projection,
            alpha,
            fov_rad,
            image_size: [r.width, r.height],
            r1: rows(&r.r1),
            r2: rows(&r.r2),
            p1: rows(&r.p1),
            p2: rows(&r.p2),
            q: r.q.as_ref().map(rows),
            valid1: rect(&r.valid1),
            valid2: rect(&r.valid2),
        }
    }

    /// The rectification (the layout is read from P2: a column shift is horizontal). Errors as the file's check
    /// ([`CalibFileError::RectificationInvalid`]) for an entry with neither or both of `alpha` and `fov_rad`, or
    /// whose `Q` does not match its projection.
    pub fn rectification(&self) -> Result<StereoRectification> {
        let field = self.field().map_err(|reason| self.invalid(reason))?;
        let rect = |a: &[u32; 4]| PixelRect { x: a[0], y: a[1], width: a[2], height: a[3] };
        let layout = if self.p2[0][3].abs() >= self.p2[1][3].abs() { Layout::Horizontal } else { Layout::Vertical };
        Ok(StereoRectification {
            r1: matrix(&self.r1),
            r2: matrix(&self.r2),
            p1: matrix(&self.p1),
            p2: matrix(&self.p2),
            q: self.q.as_ref().map(matrix),
            valid1: rect(&self.valid1),
            valid2: rect(&self.valid2),
            width: self.image_size[0],
            height: self.image_size[1],
            field,
            projection: self.projection,
            layout,
        })
    }

    fn invalid(&self, reason: String) -> Error {
        CalibFileError::RectificationInvalid { cam0: self.cam0.clone(), cam1: self.cam1.clone(), reason }.into()
    }

    /// The field of the entry, or what is wrong with it.
    fn field(&self) -> std::result::Result<Field, String> {
        let field = match (self.alpha, self.fov_rad) {
            (Some(a), None) if (0.0..=1.0).contains(&a) => Field::Alpha(a),
            (Some(a), None) => return Err(format!("alpha {a} is not in [0, 1]")),
            (None, Some(f)) if f.is_finite() && f > 0.0 => Field::FovRad(f),
            (None, Some(f)) => return Err(format!("fov_rad {f} is not a positive angle")),
            (None, None) => return Err("neither alpha nor fov_rad says what chose its scale".into()),
            (Some(_), Some(_)) => return Err("both alpha and fov_rad: only one chose its scale".into()),
        };
        match (self.projection, field, self.q.is_some()) {
            (StereoProjection::Equirectangular, Field::Alpha(_), _) => {
                Err("alpha applies to perspective rectification only".into())
            }
            (StereoProjection::Perspective, _, false) => Err("a perspective rectification needs its Q".into()),
            (StereoProjection::Equirectangular, _, true) => {
                Err("an equirectangular rectification has no Q (its disparity is an angle)".into())
            }
            _ => Ok(field),
        }
    }

    fn check(&self, cameras: &[CameraEntry]) -> std::result::Result<(), CalibFileError> {
        let (cam0, cam1) = (self.cam0.clone(), self.cam1.clone());
        for n in [&self.cam0, &self.cam1] {
            if !cameras.iter().any(|c| &c.name == n) {
                return Err(CalibFileError::RectificationCamera { cam0, cam1, name: n.clone() });
            }
        }
        let values = self.r1.iter().flatten().chain(self.r2.iter().flatten()).chain(self.p1.iter().flatten());
        let values = values.chain(self.p2.iter().flatten()).chain(self.q.iter().flatten().flatten());
        if !values.chain(self.alpha.iter()).chain(self.fov_rad.iter()).all(|v| v.is_finite()) {
            return Err(CalibFileError::RectificationNotFinite { cam0, cam1 });
        }
        if self.image_size[0] == 0 || self.image_size[1] == 0 {
            return Err(CalibFileError::RectificationEmpty { cam0, cam1 });
        }
        self.field().map_err(|reason| CalibFileError::RectificationInvalid { cam0, cam1, reason })?;
        Ok(())
    }
}

/// One camera.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraEntry {
    /// Its name (`cam0`, `left`, ...).
    pub name: String,
    /// Registry name of the model.
    pub model: String,
    /// `[width, height]`, pixels.
    pub image_size: [u32; 2],
    /// Parameters by registry name.
    pub params: ParamMap,
    /// Standard deviations by name (a parameter missing here has no known standard deviation).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub std: Option<ParamMap>,
    /// The camera's pose in the rig, for rigs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cam_from_rig: Option<RigidFile>,
    /// The housing the camera looks through (a flat port), in the camera frame (`docs/file-format.md`); absent
    /// for a camera in air, or one whose model absorbs the water (a central refit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub housing: Option<HousingEntry>,
}

/// The board of the calibration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProvenanceBoard {
    /// Inner corners along a row.
    pub cols: u32,
    /// Inner corners along a column.
    pub rows: u32,
    /// Square side, metres.
    pub square: f64,
}

/// Where a calibration comes from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Provenance {
    /// Version of rigcal that wrote the file.
    pub rigcal_version: String,
    /// UTC date and time of the calibration, `YYYY-MM-DDTHH:MM:SSZ`.
    pub date: String,
    /// The board, when the views were images of a checkerboard.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub board: Option<ProvenanceBoard>,
    /// Views used in the final solve.
    pub views_used: usize,
    /// Views given.
    pub views_total: usize,
    /// RMS reprojection error, pixels.
    pub rms_px: f64,
}

impl CameraEntry {
    /// The file entry of a camera, with optional standard deviations (NaN ones are left out) and rig pose.
    pub fn new(name: &str, camera: &Camera, std: Option<&[f64]>, cam_from_rig: Option<&Isometry3<f64>>) -> Self {
        let names = camera.model.param_names();
        CameraEntry {
            name: name.to_string(),
            model: camera.model.name().to_string(),
            image_size: [camera.width, camera.height],
            params: ParamMap(names.iter().zip(&camera.params).map(|(n, v)| (n.to_string(), *v)).collect()),
            std: std.map(|s| {
                ParamMap(names.iter().zip(s).filter(|(_, v)| v.is_finite()).map(|(n, v)| (n.to_string(), *v)).collect())
            }),
            cam_from_rig: cam_from_rig.map(RigidFile::from),
            housing: None,
        }
    }

    /// The camera and its housing (none: a camera in air); errors name the camera.
    pub fn housed_camera(&self) -> Result<HousedCamera> {
        let camera = self.camera()?;
        let port = match &self.housing {
            Some(h) => Some(
                h.port()
                    .map_err(|e| CalibFileError::InvalidCamera { camera: self.name.clone(), source: Box::new(e) })?,
            ),
            None => None,
        };
        Ok(HousedCamera { camera, port })
    }

    /// The camera; errors ([`Error::CalibFile`]) name the camera.
    pub fn camera(&self) -> Result<Camera> {
        Ok(self.build()?)
    }

    fn build(&self) -> std::result::Result<Camera, CalibFileError> {
        let camera = self.name.clone();
        let model = ModelKind::from_name(&self.model).map_err(|e| match e {
            Error::UnknownModel { known, .. } => {
                CalibFileError::UnknownModel { camera: camera.clone(), model: self.model.clone(), known }
            }
            other => CalibFileError::InvalidCamera { camera: camera.clone(), source: Box::new(other) },
        })?;
        let names = model.param_names();
        if let Some((n, _)) = self.params.0.iter().find(|(n, _)| !names.contains(&n.as_str())) {
            return Err(CalibFileError::UnknownParam {
                camera,
                model: self.model.clone(),
                name: n.clone(),
                known: names.join(" "),
            });
        }
        let params = names
            .iter()
            .map(|n| {
                self.params.get(n).ok_or_else(|| CalibFileError::MissingParam {
                    camera: camera.clone(),
                    model: self.model.clone(),
                    name: n.to_string(),
                })
            })
            .collect::<std::result::Result<Vec<f64>, _>>()?;
        let [width, height] = self.image_size;
        if width == 0 || height == 0 {
            return Err(CalibFileError::EmptyImage { camera, width, height });
        }
        Camera::new(model, params, width, height)
            .map_err(|e| CalibFileError::InvalidCamera { camera, source: Box::new(e) })
    }
}

impl ProvenanceBoard {
    /// From a board.
    pub fn from_board(b: &Board) -> Self {
        ProvenanceBoard { cols: b.cols, rows: b.rows, square: b.square }
    }
}

impl Provenance {
    /// Provenance stamped now by this version of rigcal.
    pub fn now(board: Option<&Board>, views_used: usize, views_total: usize, rms_px: f64) -> Self {
        Provenance {
            rigcal_version: env!("CARGO_PKG_VERSION").to_string(),
            date: utc_now(),
            board: board.map(ProvenanceBoard::from_board),
            views_used,
            views_total,
            rms_px,
        }
    }
}

impl CalibrationFile {
    /// A file of these cameras (camera 0 first), without rectifications or transforms, of this schema version.
    pub fn new(cameras: Vec<CameraEntry>, provenance: Provenance) -> Self {
        CalibrationFile {
            rigcal_calibration: SCHEMA_VERSION,
            cameras,
            provenance,
            rectification: Vec::new(),
            transforms: Vec::new(),
        }
    }

    /// Reads and checks a calibration file (errors name the file).
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        // Bounded: the size is checked before reading and again while reading (a file that grows).
        let bytes = crate::fsutil::read_bounded(path, MAX_FILE_BYTES)?
            .map_err(|bytes| CalibFileError::TooLarge { bytes, limit: MAX_FILE_BYTES }.in_file(path))?;
        let text = String::from_utf8(bytes).map_err(|e| {
            CalibFileError::Syntax(format!("not UTF-8 text (byte {})", e.utf8_error().valid_up_to())).in_file(path)
        })?;
        CalibrationFile::from_yaml(&text, path)
    }

    /// Checks the file and writes it atomically (nothing is written when a check fails).
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        self.check().map_err(|e| e.in_file(path))?;
        let text = self.yaml().map_err(|e| e.in_file(path))?;
        write_atomic(path, text.as_bytes())
    }

    /// Checks the version and every camera.
    pub fn validate(&self) -> Result<()> {
        Ok(self.check()?)
    }

    fn check(&self) -> std::result::Result<(), CalibFileError> {
        if self.rigcal_calibration != SCHEMA_VERSION {
            return Err(CalibFileError::UnsupportedSchema {
                found: self.rigcal_calibration,
                supported: SCHEMA_VERSION,
            });
        }
        if self.cameras.is_empty() && self.transforms.is_empty() {
            return Err(CalibFileError::NoCameras);
        }
        for (i, c) in self.cameras.iter().enumerate() {
            c.build()?;
            if let Some(h) = &c.housing {
                h.port().map_err(|e| CalibFileError::InvalidCamera { camera: c.name.clone(), source: Box::new(e) })?;
            }
            if self.cameras[..i].iter().any(|o| o.name == c.name) {
                return Err(CalibFileError::DuplicateCamera(c.name.clone()));
            }
            if let Some(r) = &c.cam_from_rig {
                if !r.r.iter().flatten().chain(&r.t).all(|v| v.is_finite()) {
                    return Err(CalibFileError::NonFinitePose(c.name.clone()));
                }
            }
        }
        for r in &self.rectification {
            r.check(&self.cameras)?;
        }
        for t in &self.transforms {
            t.check()?;
        }
        Ok(())
    }

    /// The frame graph's edges: the named transforms and every camera's `cam_from_rig` (from [`RIG_FRAME`] to
    /// the frame named like the camera).
    fn frame_edges(&self) -> Vec<frames::Edge> {
        let named =
            self.transforms.iter().map(|t| frames::Edge { to: t.to.clone(), from: t.from.clone(), iso: t.isometry() });
        let rig = self.cameras.iter().filter_map(|c| {
            let pose = c.cam_from_rig.as_ref()?;
            Some(frames::Edge { to: c.name.clone(), from: RIG_FRAME.to_string(), iso: pose.to_isometry() })
        });
        named.chain(rig).collect()
    }

    /// `to_from_from`: the transform taking points of frame `from` into frame `to`, composed and inverted along
    /// the chain of the file's transforms and `cam_from_rig` between them (`transform("base", "cam0")` is
    /// `base_from_cam0`). Errors name an unknown frame, frames no chain joins, or chains that disagree.
    pub fn transform(&self, to: &str, from: &str) -> Result<Isometry3<f64>> {
        Ok(frames::resolve(&self.frame_edges(), to, from)?)
    }

    /// The entry of the camera named `name` ([`CalibFileError::MissingCamera`] when there is none).
    pub fn entry(&self, name: &str) -> Result<&CameraEntry> {
        self.cameras.iter().find(|c| c.name == name).ok_or_else(|| {
            CalibFileError::MissingCamera {
                name: name.to_string(),
                known: self.cameras.iter().map(|c| c.name.as_str()).collect::<Vec<_>>().join(", "),
            }
            .into()
        })
    }

    /// The camera named `name`, ready to project and unproject.
    pub fn camera(&self, name: &str) -> Result<Camera> {
        self.entry(name)?.camera()
    }

    /// The camera named `name` with its housing, if it has one: pixels to rays in water, points in water to
    /// pixels (`crate::camera::housing`).
    pub fn housed_camera(&self, name: &str) -> Result<HousedCamera> {
        self.entry(name)?.housed_camera()
    }

    /// The pose of the camera named `name` in the rig ([`CalibFileError::MissingPose`] when the file has none).
    pub fn cam_from_rig(&self, name: &str) -> Result<Isometry3<f64>> {
        let entry = self.entry(name)?;
        let pose = entry.cam_from_rig.as_ref().ok_or_else(|| CalibFileError::MissingPose(name.to_string()))?;
        Ok(pose.to_isometry())
    }

    /// The YAML text, headed by a comment.
    pub fn to_yaml(&self) -> Result<String> {
        Ok(self.yaml()?)
    }

    fn yaml(&self) -> std::result::Result<String, CalibFileError> {
        let body = serde_saphyr::to_string(self).map_err(|e| CalibFileError::Serialize(e.to_string()))?;
        Ok(format!("# rigcal calibration file (docs/file-format.md)\n{body}"))
    }

    /// Parses YAML text; `path` names the file in errors.
    pub fn from_yaml(text: &str, path: &Path) -> Result<Self> {
        let file: CalibrationFile =
            serde_saphyr::from_str(text).map_err(|e| CalibFileError::Syntax(e.to_string()).in_file(path))?;
        file.check().map_err(|e| e.in_file(path))?;
        Ok(file)
    }
}

/// Reads and checks a calibration file: [`CalibrationFile::load`], kept for existing callers.
pub fn load(path: &Path) -> Result<CalibrationFile> {
    CalibrationFile::load(path)
}

/// Checks and writes a calibration file atomically: [`CalibrationFile::save`], kept for existing callers.
pub fn save(path: &Path, file: &CalibrationFile) -> Result<()> {
    file.save(path)
}

/// The current UTC time as `YYYY-MM-DDTHH:MM:SSZ`.
pub fn utc_now() -> String {
    let secs = SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    utc_from_unix(secs)
}

/// A Unix time as `YYYY-MM-DDTHH:MM:SSZ` (proleptic Gregorian calendar, days-from-civil inverted).
pub fn utc_from_unix(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z", rem / 3600, rem % 3600 / 60, rem % 60)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unix_times_format_as_utc_dates() {
        assert_eq!(utc_from_unix(0), "1970-01-01T00:00:00Z");
        assert_eq!(utc_from_unix(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(utc_from_unix(1_700_000_000), "2023-11-14T22:13:20Z");
    }
}
