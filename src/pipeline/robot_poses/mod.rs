//! Hand-eye input files (`docs/handeye.md`, "Input files"): robot poses, given target poses and given corners,
//! read and checked, and matched to the images' frames.
//!
//! - [`read_poses`]: `base_from_gripper` poses in one of three formats, chosen by the file's extension and
//!   content: row-major 4x4 matrices, one per line ([`read_matrix_rows`], the form of
//!   `kuka-handeye/kuka_2/RobotPosesVec.txt`, no frame ids: matched by order); CSV
//!   `frame_id,tx,ty,tz,qx,qy,qz,qw` ([`csv`]); YAML `poses: [{frame, t, q | R}]` ([`yaml`]).
//! - [`read_target_poses`]: given `cam_from_board` poses, CSV or YAML with frame ids.
//! - [`read_corners`]: given corners, CSV `frame_id,corner_id,u,v`.
//! - [`match_to_frames`]: the poses in the order of the images' frames (by frame id, or by order when the file has
//!   none).
//!
//! Translations are in metres. Every error is an [`Error::PoseFile`] naming the file and, where the error is on
//! one, the line (from 1).

pub mod corners;
pub mod csv;
pub mod matching;
mod matrix;
pub mod yaml;

use std::path::Path;

use nalgebra::{Matrix3, Quaternion, UnitQuaternion};

pub use corners::{check_corner_ids, parse_corners, read_corners, FrameCorners};
pub use matching::{frame_key, match_to_frames};
pub use matrix::{parse_matrix_rows, read_matrix_rows};

use crate::error::{Error, Result};
use crate::transform::{nearest_rotation, Transform};

/// Largest `|R^T R - I|` (any entry) of a rotation matrix in a pose file; a matrix within it is projected onto the
/// nearest rotation. Files print rotations rounded: six decimals give up to 1.6e-6 (one rotation in five above
/// 1e-6, measured on random rotations), so the limit is 1e-5; it still rejects a scaled, sheared or garbled
/// matrix.
pub const ROTATION_TOLERANCE: f64 = 1e-5;

/// Largest `|norm - 1|` of a quaternion in a pose file; a quaternion within it is normalised.
pub const QUATERNION_NORM_TOLERANCE: f64 = 1e-3;

/// One pose read from a file.
#[derive(Clone, Debug, PartialEq)]
pub struct StampedPose {
    /// Its frame id (`None` in a file without ids, whose poses are matched to the images by order).
    pub frame: Option<String>,
    /// The pose (`base_from_gripper` for robot poses, `cam_from_board` for target poses).
    pub pose: Transform,
    /// Its line in the file (from 1).
    pub line: usize,
}

/// A file's format of poses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PoseFormat {
    /// A row-major 4x4 matrix per line, no frame ids.
    MatrixRows,
    /// CSV `frame_id,tx,ty,tz,qx,qy,qz,qw`.
    Csv,
    /// YAML `poses: [{frame, t, q | R}]`.
    Yaml,
}

impl PoseFormat {
    /// The format of a file: YAML for `.yaml`/`.yml`, CSV for `.csv`; otherwise CSV when the first line that is
    /// not blank or a comment starts with `frame_id` or has 8 comma-separated fields, matrix rows when not.
    pub fn detect(path: &Path, text: &str) -> PoseFormat {
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("yaml" | "yml") => return PoseFormat::Yaml,
            Some("csv") => return PoseFormat::Csv,
            _ => {}
        }
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let first = text.lines().map(str::trim).find(|l| !l.is_empty() && !l.starts_with('#'));
        match first {
            Some(l) if l.split(',').count() == 8 || l.split(',').next().is_some_and(|f| f.trim() == "frame_id") => {
                PoseFormat::Csv
            }
            _ => PoseFormat::MatrixRows,
        }
    }
}

/// A failure inside a file: the line (from 1) where known, and what is wrong.
pub(crate) type Bad = (Option<usize>, String);

/// The error of a file.
pub(crate) fn pose_file_error(path: &Path, (line, reason): Bad) -> Error {
    Error::PoseFile { path: path.to_path_buf(), line, reason }
}

/// Reads robot poses (`base_from_gripper`: gripper coordinates into the base frame, metres), in any of the three
/// formats ([`PoseFormat::detect`]). An empty file, a bad line or entry, or two poses of one frame is an error.
pub fn read_poses(path: &Path) -> Result<Vec<StampedPose>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_poses(&text, PoseFormat::detect(path, &text)).map_err(|b| pose_file_error(path, b))
}

/// The poses of a file's text in a given format (see [`read_poses`]).
pub fn parse_poses(text: &str, format: PoseFormat) -> std::result::Result<Vec<StampedPose>, (Option<usize>, String)> {
    let poses = match format {
        PoseFormat::MatrixRows => matrix::parse_stamped(text).map_err(|(l, r)| (Some(l), r))?,
        PoseFormat::Csv => csv::parse_pose_csv(text)?,
        PoseFormat::Yaml => yaml::parse_pose_yaml(text)?,
    };
    if poses.is_empty() {
        return Err((None, "no poses in the file".into()));
    }
    matching::check_unique(&poses)?;
    Ok(poses)
}

/// Reads given target poses (`cam_from_board`: board coordinates into the camera frame, metres), CSV or YAML as
/// for [`read_poses`]; every pose needs a frame id (a file of matrix rows, which has none, is an error).
pub fn read_target_poses(path: &Path) -> Result<Vec<StampedPose>> {
    let poses = read_poses(path)?;
    if let Some(p) = poses.iter().find(|p| p.frame.is_none()) {
        return Err(pose_file_error(
            path,
            (
                Some(p.line),
                "target poses need frame ids: write them as CSV frame_id,tx,ty,tz,qx,qy,qz,qw or YAML with frame"
                    .into(),
            ),
        ));
    }
    Ok(poses)
}

/// `"'s' is not a number"` or `"'s' is not a finite number"`, or the number.
pub(crate) fn number(s: &str) -> std::result::Result<f64, String> {
    let v: f64 = s.parse().map_err(|_| format!("'{s}' is not a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("'{s}' is not a finite number"))
    }
}

/// The rotation of a matrix that is orthonormal with determinant +1 to [`ROTATION_TOLERANCE`], projected onto
/// the nearest rotation; the reason when it is not.
pub(crate) fn checked_rotation(r: &Matrix3<f64>) -> std::result::Result<Matrix3<f64>, String> {
    if r.iter().any(|v| !v.is_finite()) {
        return Err("the rotation has an entry that is not a finite number".into());
    }
    let off = (r.transpose() * r - Matrix3::identity()).amax();
    let det = r.determinant();
    if off > ROTATION_TOLERANCE || det <= 0.0 {
        let what = if off <= ROTATION_TOLERANCE { " (a reflection)" } else { "" };
        return Err(format!(
            "the rotation is not orthonormal with determinant +1{what}: R^T R differs from the identity by {off:.1e} \
             (tolerance {ROTATION_TOLERANCE:.0e}), det {det:.6}"
        ));
    }
    nearest_rotation(r).ok_or_else(|| "the rotation's SVD failed".to_string())
}

/// The rotation of a Hamilton quaternion `[qx, qy, qz, qw]` (scalar last) whose norm is 1 to
/// [`QUATERNION_NORM_TOLERANCE`], normalised; the reason when it is not.
pub(crate) fn checked_quaternion(q: [f64; 4]) -> std::result::Result<Matrix3<f64>, String> {
    let quat = Quaternion::new(q[3], q[0], q[1], q[2]);
    let norm = quat.norm();
    if !norm.is_finite() || (norm - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
        return Err(format!(
            "the quaternion [qx, qy, qz, qw] = {q:?} has norm {norm:.6}, not 1 (tolerance {QUATERNION_NORM_TOLERANCE:.0e})"
        ));
    }
    Ok(UnitQuaternion::from_quaternion(quat).to_rotation_matrix().into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_are_told_apart() {
        let p = Path::new;
        assert_eq!(PoseFormat::detect(p("a.yml"), "1 0 0"), PoseFormat::Yaml);
        assert_eq!(PoseFormat::detect(p("a.YAML"), ""), PoseFormat::Yaml);
        assert_eq!(PoseFormat::detect(p("a.csv"), "1 0 0 0"), PoseFormat::Csv);
        assert_eq!(PoseFormat::detect(p("a.txt"), "# c\n\nframe_id , tx,ty,tz,qx,qy,qz,qw\n"), PoseFormat::Csv);
        assert_eq!(PoseFormat::detect(p("a.txt"), "im_01,0,0,0,0,0,0,1\n"), PoseFormat::Csv);
        assert_eq!(PoseFormat::detect(p("a"), "\u{feff}frame_id,tx,ty,tz,qx,qy,qz,qw\r\n"), PoseFormat::Csv);
        assert_eq!(PoseFormat::detect(p("a.txt"), "1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\n"), PoseFormat::MatrixRows);
        assert_eq!(PoseFormat::detect(p("poses"), "1,0,0,0,0,1,0,0,0,0,1,0,0,0,0,1\n"), PoseFormat::MatrixRows);
    }

    #[test]
    fn rotations_and_quaternions_are_checked() {
        let r = nalgebra::Rotation3::from_euler_angles(0.3, -1.2, 2.0).into_inner();
        let rounded = r.map(|v: f64| (v * 1e6).round() / 1e6);
        let fixed = checked_rotation(&rounded).unwrap();
        assert!((fixed.transpose() * fixed - Matrix3::identity()).amax() < 1e-14);
        assert!((fixed - r).amax() < 2e-6);
        assert!(checked_rotation(&(r * 1.001)).unwrap_err().contains("not orthonormal"));
        let e = checked_rotation(&(-r)).unwrap_err();
        assert!(e.contains("reflection") && e.contains("det -1"), "{e}");
        let q = checked_quaternion([0.0, 0.0, 0.70735, 0.70735]).unwrap();
        assert!(
            (q - nalgebra::Rotation3::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2).into_inner()).amax()
                < 1e-12
        );
        assert!(checked_quaternion([0.0, 0.0, 0.0, 0.99]).unwrap_err().contains("norm 0.990000"));
        assert!(checked_quaternion([0.0, 0.0, 0.0, 0.0]).is_err());
    }
}
