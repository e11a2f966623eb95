//! Robot poses as row-major 4x4 matrices, one per line (16 numbers separated by spaces, tabs or commas;
//! `kuka-handeye/kuka_2/RobotPosesVec.txt` is of this form), matched to the images by order. Translations in
//! metres. Blank lines and lines starting with `#` are skipped. A line that is not 16 finite numbers, whose last
//! row is not `0 0 0 1`, or whose rotation is not orthonormal with determinant +1 (to
//! [`super::ROTATION_TOLERANCE`]; within it the rotation is projected onto the nearest one) is an error naming the
//! file and the line.

use std::path::Path;

use nalgebra::{Matrix3, Vector3};

use super::{checked_rotation, number, pose_file_error, StampedPose};
use crate::error::{Error, Result};
use crate::transform::Transform;

/// The poses of a file of row-major 4x4 matrices, in file order.
pub fn read_matrix_rows(path: &Path) -> Result<Vec<Transform>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_matrix_rows(&text).map_err(|(line, reason)| pose_file_error(path, (Some(line), reason)))
}

/// The poses of the text of such a file; an error is the line (from 1) and what is wrong.
pub fn parse_matrix_rows(text: &str) -> std::result::Result<Vec<Transform>, (usize, String)> {
    Ok(parse_stamped(text)?.into_iter().map(|p| p.pose).collect())
}

/// The poses of the text of such a file with their lines (no frame ids).
pub(super) fn parse_stamped(text: &str) -> std::result::Result<Vec<StampedPose>, (usize, String)> {
    let mut poses = Vec::new();
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    for (k, line) in text.lines().enumerate() {
        let line_no = k + 1;
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let values: Vec<&str> = line.split(|c: char| c.is_whitespace() || c == ',').filter(|s| !s.is_empty()).collect();
        if values.len() != 16 {
            return Err((line_no, format!("{} numbers, a row-major 4x4 matrix has 16", values.len())));
        }
        let mut m = [0.0f64; 16];
        for (v, s) in m.iter_mut().zip(&values) {
            *v = number(s).map_err(|r| (line_no, r))?;
        }
        if m[12..] != [0.0, 0.0, 0.0, 1.0] {
            return Err((line_no, format!("the last row is {:?}, not [0, 0, 0, 1]", &m[12..])));
        }
        let r = Matrix3::new(m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]);
        let rot = checked_rotation(&r).map_err(|r| (line_no, r))?;
        poses.push(StampedPose {
            frame: None,
            pose: Transform::new(rot, Vector3::new(m[3], m[7], m[11])),
            line: line_no,
        });
    }
    Ok(poses)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_read_and_bad_lines_named() {
        let text =
            "# base_from_gripper\n1 0 0 0.5  0 0 -1 0.1  0 1 0 0.9  0 0 0 1\n\n0,1,0,0, -1,0,0,0, 0,0,1,0, 0,0,0,1\n";
        let p = parse_matrix_rows(text).unwrap();
        assert_eq!(p.len(), 2);
        assert!((p[0].t - nalgebra::Vector3::new(0.5, 0.1, 0.9)).norm() < 1e-15);
        assert!((p[0].rot[(1, 2)] + 1.0).abs() < 1e-12);
        assert_eq!(parse_stamped(text).unwrap().iter().map(|p| p.line).collect::<Vec<_>>(), [2, 4]);
        assert_eq!(parse_matrix_rows(&format!("\u{feff}{}", text.replace('\n', "\r\n"))).unwrap(), p);
        for (bad, why) in [
            ("1 0 0 0 0 1 0 0 0 0 1 0 0 0 0", "15 numbers"),
            ("1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 2", "last row"),
            ("1 0 0 0 0 1.1 0 0 0 0 1 0 0 0 0 1", "not orthonormal"),
            ("-1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1", "reflection"),
            ("1 0 0 NaN 0 1 0 0 0 0 1 0 0 0 0 1", "finite"),
            ("1 0 0 inf 0 1 0 0 0 0 1 0 0 0 0 1", "finite"),
            ("1 0 0 x 0 1 0 0 0 0 1 0 0 0 0 1", "not a number"),
        ] {
            let (line, reason) = parse_matrix_rows(&format!("# header\n{bad}\n")).unwrap_err();
            assert_eq!(line, 2, "{bad}");
            assert!(reason.contains(why), "{bad}: {reason}");
        }
    }
}
