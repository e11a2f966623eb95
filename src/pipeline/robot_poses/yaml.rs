//! Poses as YAML: a list `poses`, each entry a frame id, a translation and either a quaternion or a rotation
//! matrix.
//!
//! ```yaml
//! # base_from_gripper, metres
//! poses:
//!   - frame: im_01                  # optional, but then on no entry (poses matched by order)
//!     t: [0.512, -0.034, 0.731]     # metres
//!     q: [0.0121, 0.9983, -0.0345, 0.0452]   # qx, qy, qz, qw: Hamilton, scalar last
//!   - frame: im_02
//!     t: [0.498, -0.051, 0.729]
//!     R: [1, 0, 0, 0, -1, 0, 0, 0, -1]       # row-major, or rows: [[1, 0, 0], [0, -1, 0], [0, 0, -1]]
//! ```
//! - An entry has `t` and exactly one of `q` and `R`; other keys are an error. A frame id is a string (quote
//!   one of digits only, `frame: "0007"`, so that YAML keeps its zeros).
//! - The checks are those of the other formats: finite numbers, a quaternion's norm 1 to
//!   [`super::QUATERNION_NORM_TOLERANCE`] (then normalised), a matrix orthonormal with determinant +1 to
//!   [`super::ROTATION_TOLERANCE`] (then projected). Errors give the entry's line.

use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;
use serde_saphyr::Spanned;

use super::{checked_quaternion, checked_rotation, Bad, StampedPose};
use crate::transform::Transform;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PoseYaml {
    poses: Vec<Spanned<EntryYaml>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct EntryYaml {
    frame: Option<FrameYaml>,
    t: Vec<f64>,
    q: Option<Vec<f64>>,
    #[serde(rename = "R")]
    r: Option<RotationYaml>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum FrameYaml {
    Name(String),
    Number(f64),
}

#[derive(Deserialize)]
#[serde(untagged)]
enum RotationYaml {
    Flat(Vec<f64>),
    Rows(Vec<Vec<f64>>),
}

/// The line and reason of a YAML syntax or schema error (serde-saphyr's first line, without its location).
fn syntax_error(e: &serde_saphyr::Error) -> Bad {
    let line = e.location().map(|l| l.line() as usize).filter(|&l| l > 0);
    let text = e.to_string();
    let first = text.lines().next().unwrap_or("").trim_start_matches("error: ");
    // "line L column C: reason" -> "column C: reason" (the line is given apart).
    let reason = match first.strip_prefix("line ").and_then(|r| r.split_once(' ')) {
        Some((_, rest)) if line.is_some() => rest.to_string(),
        _ => first.to_string(),
    };
    (line, format!("not a pose YAML (poses: [{{frame, t, q | R}}]): {reason}"))
}

/// The poses of a pose YAML, in file order.
pub fn parse_pose_yaml(text: &str) -> Result<Vec<StampedPose>, Bad> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    if text.lines().all(|l| l.trim().is_empty() || l.trim_start().starts_with('#')) {
        return Ok(Vec::new());
    }
    let file: PoseYaml = serde_saphyr::from_str(text).map_err(|e| syntax_error(&e))?;
    let mut poses = Vec::new();
    for (k, entry) in file.poses.iter().enumerate() {
        let line = entry.referenced.line() as usize;
        let at = |reason: String| {
            let l = (line > 0).then_some(line);
            (l, format!("poses[{k}]: {reason}"))
        };
        let e = &entry.value;
        let frame = match &e.frame {
            None => None,
            Some(FrameYaml::Name(s)) if !s.trim().is_empty() => Some(s.trim().to_string()),
            Some(FrameYaml::Name(_)) => return Err(at("the frame id is empty".into())),
            Some(FrameYaml::Number(v)) => {
                return Err(at(format!(
                    "frame {v} is a number: quote it (frame: \"0007\") so that its digits are kept"
                )))
            }
        };
        let finite = |name: &str, v: &[f64], n: usize| {
            if v.len() != n {
                return Err(at(format!("{name} has {} numbers, not {n}", v.len())));
            }
            match v.iter().find(|x| !x.is_finite()) {
                Some(x) => Err(at(format!("{name} has {x}, not a finite number"))),
                None => Ok(()),
            }
        };
        finite("t", &e.t, 3)?;
        let rot = match (&e.q, &e.r) {
            (Some(q), None) => {
                finite("q", q, 4)?;
                checked_quaternion([q[0], q[1], q[2], q[3]]).map_err(at)?
            }
            (None, Some(r)) => {
                let flat: Vec<f64> = match r {
                    RotationYaml::Flat(v) => v.clone(),
                    RotationYaml::Rows(rows) if rows.len() == 3 && rows.iter().all(|r| r.len() == 3) => rows.concat(),
                    RotationYaml::Rows(_) => return Err(at("R is neither 9 numbers nor 3 rows of 3".into())),
                };
                finite("R", &flat, 9)?;
                checked_rotation(&Matrix3::from_row_slice(&flat)).map_err(at)?
            }
            (Some(_), Some(_)) => return Err(at("both q and R: give one rotation".into())),
            (None, None) => return Err(at("no rotation: give q [qx, qy, qz, qw] or R".into())),
        };
        poses.push(StampedPose {
            frame,
            pose: Transform::new(rot, Vector3::new(e.t[0], e.t[1], e.t[2])),
            line: line.max(1),
        });
    }
    let named = poses.iter().filter(|p| p.frame.is_some()).count();
    if named != 0 && named != poses.len() {
        let p = poses.iter().find(|p| p.frame.is_none()).map(|p| p.line);
        return Err((p, "an entry without a frame id in a file whose other entries have one".into()));
    }
    Ok(poses)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entries_and_bad_entries() {
        let text = "# base_from_gripper\nposes:\n  - frame: im_01\n    t: [0.5, 0.1, 0.9]\n    q: [0, 0, \
                    0.7071067811865476, 0.7071067811865476]\n  - {frame: im_02, t: [1, 2, 3], R: [1, 0, 0, 0, 0, -1, 0, 1, \
                    0]}\n  - frame: '0007'\n    t: [0, 0, 0]\n    R: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\n";
        let p = parse_pose_yaml(text).unwrap();
        assert_eq!(p.iter().map(|p| p.line).collect::<Vec<_>>(), [3, 6, 7]);
        assert_eq!(p[2].frame.as_deref(), Some("0007"));
        assert!((p[0].pose.rot * Vector3::x() - Vector3::y()).norm() < 1e-15);
        assert!((p[1].pose.rot * Vector3::y() - Vector3::z()).norm() < 1e-15);
        assert!(parse_pose_yaml("# nothing\n").unwrap().is_empty());
        assert_eq!(parse_pose_yaml(&format!("\u{feff}{}", text.replace('\n', "\r\n"))).unwrap(), p);
        let pose = |body: &str| format!("poses:\n  - frame: a\n    t: [0, 0, 0]\n    q: [0, 0, 0, 1]\n  - {body}\n");
        for (bad, line, why) in [
            (pose("{frame: b, t: [0, 0], q: [0, 0, 0, 1]}"), 5, "t has 2 numbers"),
            (pose("{frame: b, t: [0, 0, .nan], q: [0, 0, 0, 1]}"), 5, "t has NaN"),
            (pose("{frame: b, t: [0, 0, 0], q: [0, 0, 0, 2]}"), 5, "norm 2.0"),
            (pose("{frame: b, t: [0, 0, 0], R: [1, 0, 0, 0, 1, 0, 0, 0, 2]}"), 5, "not orthonormal"),
            (pose("{frame: b, t: [0, 0, 0], R: [[1, 0], [0, 1]]}"), 5, "neither 9 numbers"),
            (pose("{frame: b, t: [0, 0, 0]}"), 5, "no rotation"),
            (pose("{frame: 7, t: [0, 0, 0], q: [0, 0, 0, 1]}"), 5, "quote it"),
            (pose("{t: [0, 0, 0], q: [0, 0, 0, 1]}"), 5, "without a frame id"),
            (pose("{frame: b, t: [0, 0, x], q: [0, 0, 0, 1]}"), 5, "not a pose YAML"),
            (pose("{frame: b, t: [0, 0, 0], q: [0, 0, 0, 1], w: 1}"), 5, "unknown field"),
        ] {
            let (l, reason) = parse_pose_yaml(&bad).unwrap_err();
            assert_eq!(l, Some(line), "{bad}: {reason}");
            assert!(reason.contains(why), "{bad}: {reason}");
        }
    }
}
