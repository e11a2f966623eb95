//! Poses as CSV: one pose per line, `frame_id,tx,ty,tz,qx,qy,qz,qw`.
//!
//! ```text
//! # base_from_gripper, metres; quaternion Hamilton, scalar last
//! frame_id,tx,ty,tz,qx,qy,qz,qw
//! im_01,0.512,-0.034,0.731,0.0121,0.9983,-0.0345,0.0452
//! ```
//! - The header line is optional; when present it is the first line that is not blank or a comment and holds
//!   exactly these names (spaces around them do not matter).
//! - Fields are separated by commas; spaces around a field are ignored and a frame id may be in double quotes.
//! - Blank lines and lines starting with `#` are skipped.
//! - The quaternion `(qx, qy, qz, qw)` is Hamilton's with the scalar last; its norm must be 1 to
//!   [`super::QUATERNION_NORM_TOLERANCE`] and it is normalised.

use nalgebra::Vector3;

use super::{checked_quaternion, number, Bad, StampedPose};
use crate::transform::Transform;

/// The column names of a pose CSV.
pub const POSE_HEADER: [&str; 8] = ["frame_id", "tx", "ty", "tz", "qx", "qy", "qz", "qw"];

/// The data lines of a CSV with the given header (optional in the file): each line's number (from 1) and its
/// fields, trimmed. The first line that is not blank or a comment is the header when a field after its first is
/// not a number, and then it must be `header`.
pub(crate) fn csv_rows<'a>(text: &'a str, header: &[&str]) -> Result<Vec<(usize, Vec<&'a str>)>, Bad> {
    let mut rows = Vec::new();
    let mut first = true;
    // A spreadsheet's byte-order mark is not part of the header.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    for (k, line) in text.lines().enumerate() {
        let line_no = k + 1;
        let body = line.trim();
        if body.is_empty() || body.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = body.split(',').map(str::trim).collect();
        if std::mem::take(&mut first) && fields[1..].iter().any(|f| f.parse::<f64>().is_err()) {
            if !fields.iter().map(|f| f.trim_matches('"')).eq(header.iter().copied()) {
                return Err((
                    Some(line_no),
                    format!(
                        "'{body}' is neither the header {} nor a line of numbers after the frame id",
                        header.join(",")
                    ),
                ));
            }
            continue;
        }
        if fields.len() != header.len() {
            return Err((
                Some(line_no),
                format!("{} fields, a line has {}: {}", fields.len(), header.len(), header.join(",")),
            ));
        }
        rows.push((line_no, fields));
    }
    Ok(rows)
}

/// A frame id field: unquoted, not empty.
pub(crate) fn frame_field(field: &str, line: usize) -> Result<String, Bad> {
    let id = field.strip_prefix('"').and_then(|f| f.strip_suffix('"')).unwrap_or(field).trim();
    if id.is_empty() {
        return Err((Some(line), "the frame id is empty".into()));
    }
    Ok(id.to_string())
}

/// The poses of a pose CSV, in file order.
pub fn parse_pose_csv(text: &str) -> Result<Vec<StampedPose>, Bad> {
    let mut poses = Vec::new();
    for (line, fields) in csv_rows(text, &POSE_HEADER)? {
        let frame = frame_field(fields[0], line)?;
        let mut v = [0.0; 7];
        for ((x, f), name) in v.iter_mut().zip(&fields[1..]).zip(&POSE_HEADER[1..]) {
            *x = number(f).map_err(|r| (Some(line), format!("{name}: {r}")))?;
        }
        let rot = checked_quaternion([v[3], v[4], v[5], v[6]]).map_err(|r| (Some(line), r))?;
        poses.push(StampedPose { frame: Some(frame), pose: Transform::new(rot, Vector3::new(v[0], v[1], v[2])), line });
    }
    Ok(poses)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_headers_and_bad_lines() {
        let text = "# c\n frame_id , tx,ty, tz,qx,qy,qz,qw\n\nim_01, 0.5, 0.1, 0.9, 0, 0, 0.7071067811865476, \
                    0.7071067811865476\n\"im 2\",1,2,3,0,0,0,-1\n";
        let p = parse_pose_csv(text).unwrap();
        assert_eq!(p.len(), 2);
        assert_eq!(
            (p[0].frame.as_deref(), p[0].line, p[1].frame.as_deref(), p[1].line),
            (Some("im_01"), 4, Some("im 2"), 5)
        );
        assert!((p[0].pose.t - Vector3::new(0.5, 0.1, 0.9)).norm() < 1e-15);
        // A quarter turn about z: x goes to y.
        assert!((p[0].pose.rot * Vector3::x() - Vector3::y()).norm() < 1e-15);
        assert!((p[1].pose.rot - nalgebra::Matrix3::identity()).amax() < 1e-15);
        // A byte-order mark and Windows line ends (a spreadsheet's export).
        let p = parse_pose_csv("\u{feff}frame_id,tx,ty,tz,qx,qy,qz,qw\r\na,1,2,3,0,0,0,1\r\n").unwrap();
        assert_eq!((p.len(), p[0].line, p[0].pose.t.z), (1, 2, 3.0));
        // Without a header.
        assert_eq!(parse_pose_csv("a,0,0,0,0,0,0,1\n").unwrap().len(), 1);
        for (bad, line, why) in [
            ("frame,tx,ty,tz,qx,qy,qz,qw\n", 1, "neither the header"),
            ("frame_id,tx,ty,tz,qx,qy,qz,qw\na,0,0,0,0,0,1\n", 2, "7 fields"),
            ("a,0,0,0,0,0,0,1\nb,0,0,x,0,0,0,1\n", 2, "tz: 'x' is not a number"),
            ("a,0,0,0,0,0,0,1\nb,0,NaN,0,0,0,0,1\n", 2, "ty: 'NaN' is not a finite"),
            ("a,0,0,0,0,0,0,1.01\n", 1, "norm 1.010000"),
            (",0,0,0,0,0,0,1\n", 1, "frame id is empty"),
        ] {
            let (l, reason) = parse_pose_csv(bad).unwrap_err();
            assert_eq!(l, Some(line), "{bad}: {reason}");
            assert!(reason.contains(why), "{bad}: {reason}");
        }
    }
}
