//! Projection and unprojection of listed points and pixels through a calibration file's camera (`rigcal project`,
//! `rigcal unproject`), for scripts and other tools.
//!
//! Input: one point `x y z` (camera frame, metres) or one pixel `u v` per line, numbers separated by blanks
//! (spaces, tabs) or commas; blank lines and lines starting with `#` are skipped. A line that is not that is an
//! [`Error::Parse`] naming the source and the line, and nothing is computed: the whole input is read first.
//! Output: one entry per input row, `None` where the point is outside the model's domain (projection) or the pixel
//! has no ray (unprojection), never NaN.

use std::io::Read;
use std::path::{Path, PathBuf};

use nalgebra::{Vector2, Vector3};

use crate::calibfile::CalibrationFile;
use crate::camera::Camera;
use crate::error::{Error, Result};

/// What to project or unproject ([`project`], [`unproject`]).
#[derive(Clone, Debug)]
pub struct ProjectPlan {
    /// The calibration file.
    pub calibration: PathBuf,
    /// The camera's name in the file.
    pub camera: String,
    /// The input file of rows; `-` reads standard input.
    pub input: PathBuf,
}

/// The name of standard input in errors.
pub const STDIN_NAME: &str = "<stdin>";

/// The text of `input`: the file, or standard input for `-`.
pub fn read_input(input: &Path) -> Result<String> {
    if input.as_os_str() == "-" {
        let mut text = String::new();
        std::io::stdin().read_to_string(&mut text).map_err(|e| Error::io(STDIN_NAME, e))?;
        Ok(text)
    } else {
        std::fs::read_to_string(input).map_err(|e| Error::io(input, e))
    }
}

/// The rows of `text` with `N` finite numbers each (blank lines and `#` comments skipped); `source` names the
/// input in errors (`FILE: line 3: ...`). `what` names a row's fields for the message (`"x y z"`).
pub fn parse_rows<const N: usize>(text: &str, source: &Path, what: &str) -> Result<Vec<[f64; N]>> {
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let bad = |reason: String| Error::Parse {
            path: source.to_path_buf(),
            reason: format!("line {}: {reason} (expected `{what}`: {N} numbers)", i + 1),
        };
        let fields: Vec<&str> = line.split(|c: char| c.is_whitespace() || c == ',').filter(|f| !f.is_empty()).collect();
        if fields.len() != N {
            return Err(bad(format!("'{line}' has {} field(s)", fields.len())));
        }
        let mut row = [0.0; N];
        for (value, field) in row.iter_mut().zip(&fields) {
            *value = match field.parse::<f64>() {
                Ok(v) if v.is_finite() => v,
                Ok(_) => return Err(bad(format!("'{field}' is not a finite number"))),
                Err(_) => return Err(bad(format!("'{field}' is not a number"))),
            };
        }
        rows.push(row);
    }
    Ok(rows)
}

/// The pixel of every point (camera frame); `None` outside the model's domain (and for a non-finite result).
pub fn project_points(camera: &Camera, points: &[Vector3<f64>]) -> Vec<Option<Vector2<f64>>> {
    points.iter().map(|p| camera.project(p).filter(|px| px.x.is_finite() && px.y.is_finite())).collect()
}

/// The unit ray direction of every pixel; `None` where the model has no ray. A non-central camera is refused
/// ([`Error::NotCentral`]): its rays do not start at the origin, so a direction alone would not describe them.
/// `name` names the camera in that error.
pub fn unproject_pixels(camera: &Camera, name: &str, pixels: &[Vector2<f64>]) -> Result<Vec<Option<Vector3<f64>>>> {
    if !camera.is_central() {
        return Err(Error::NotCentral {
            what: "unprojection to ray directions",
            camera: name.to_string(),
            model: camera.model.name(),
        });
    }
    Ok(pixels
        .iter()
        .map(|px| camera.unproject(px).map(|r| r.direction).filter(|d| d.iter().all(|v| v.is_finite())))
        .collect())
}

/// The plan's camera and its input text, or the first error (file, camera, input).
fn load(plan: &ProjectPlan) -> Result<(Camera, String, PathBuf)> {
    let file = CalibrationFile::load(&plan.calibration)?;
    let camera = file.camera(&plan.camera).map_err(|e| match e {
        Error::CalibFile { path: None, source } => source.in_file(&plan.calibration),
        other => other,
    })?;
    let source = if plan.input.as_os_str() == "-" { PathBuf::from(STDIN_NAME) } else { plan.input.clone() };
    Ok((camera, read_input(&plan.input)?, source))
}

/// `rigcal project`: the pixel of every point `x y z` of the plan's input, in input order.
pub fn project(plan: &ProjectPlan) -> Result<Vec<Option<Vector2<f64>>>> {
    let (camera, text, source) = load(plan)?;
    let points: Vec<Vector3<f64>> =
        parse_rows::<3>(&text, &source, "x y z")?.into_iter().map(|[x, y, z]| Vector3::new(x, y, z)).collect();
    Ok(project_points(&camera, &points))
}

/// `rigcal unproject`: the unit ray direction of every pixel `u v` of the plan's input, in input order.
pub fn unproject(plan: &ProjectPlan) -> Result<Vec<Option<Vector3<f64>>>> {
    let (camera, text, source) = load(plan)?;
    let pixels: Vec<Vector2<f64>> =
        parse_rows::<2>(&text, &source, "u v")?.into_iter().map(|[u, v]| Vector2::new(u, v)).collect();
    unproject_pixels(&camera, &plan.camera, &pixels)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::ModelKind;

    #[test]
    fn rows_skip_comments_and_name_bad_lines() {
        let src = Path::new("pts.txt");
        let rows = parse_rows::<3>("# header\n\n1 2 3\n 4,5 ,6 \n\t7\t8\t9e-1\n", src, "x y z").unwrap();
        assert_eq!(rows, vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 0.9]]);
        for (text, needle) in [("1 2 3\n1 2\n", "line 2"), ("\n\n1 2 x\n", "line 3"), ("nan 1 2\n", "line 1")] {
            let e = parse_rows::<3>(text, src, "x y z").unwrap_err().to_string();
            assert!(e.starts_with("pts.txt: ") && e.contains(needle), "{e}");
        }
    }

    #[test]
    fn points_behind_a_pinhole_are_invalid() {
        let cam = Camera::new(ModelKind::PinholeK1k2, vec![500.0, 500.0, 320.0, 240.0, 0.0, 0.0], 640, 480).unwrap();
        let out = project_points(&cam, &[Vector3::new(0.0, 0.0, 1.0), Vector3::new(0.0, 0.0, -1.0)]);
        assert_eq!(out[0], Some(Vector2::new(320.0, 240.0)));
        assert_eq!(out[1], None);
        let rays = unproject_pixels(&cam, "cam0", &[Vector2::new(320.0, 240.0)]).unwrap();
        assert_eq!(rays[0], Some(Vector3::new(0.0, 0.0, 1.0)));
    }
}
