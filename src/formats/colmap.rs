//! COLMAP's `cameras.txt` (`docs/formats.md`): one camera a line, `CAMERA_ID MODEL WIDTH HEIGHT PARAMS...`, `#`
//! comments. COLMAP's pixel convention differs from rigcal's by half a pixel: the centre of its top-left pixel
//! is `(0.5, 0.5)`, so `cx_colmap = cx + 0.5`, `cy_colmap = cy + 0.5` (every other parameter is the same).
//!
//! Models: `SIMPLE_PINHOLE` (`f cx cy`), `PINHOLE` (`fx fy cx cy`), `SIMPLE_RADIAL` (`f cx cy k`), `RADIAL`
//! (`f cx cy k1 k2`) read as `pinhole-k1k2`; `OPENCV` (`fx fy cx cy k1 k2 p1 p2`) is `pinhole-radtan4`,
//! `FULL_OPENCV` (`... k3 k4 k5 k6`) is `pinhole-rational8` (`pinhole-radtan5` is written as it with
//! `k4 = k5 = k6 = 0`), `OPENCV_FISHEYE` (`fx fy cx cy k1 k2 k3 k4`) is `kannala-brandt`, `FOV`
//! (`fx fy cx cy omega`) is `fov`. The poses between a rig's cameras are COLMAP's `rig_config.json`
//! ([`super::colmap_rig`]); the images' poses (`images.txt`) are not read or written. Cameras are named `camID` on reading and numbered from 1 on writing.

use super::{camera, image_size, num, FormatCamera, Imported};
use crate::camera::Camera;
use crate::error::FormatError;

type R<T> = std::result::Result<T, FormatError>;

/// Whether a file holds the model exactly.
pub(crate) fn holds(model: &str) -> bool {
    matches!(
        model,
        "pinhole-k1k2" | "pinhole-radtan4" | "pinhole-radtan5" | "pinhole-rational8" | "kannala-brandt" | "fov"
    )
}

/// A camera as a COLMAP model name and its parameters (principal point in COLMAP's convention).
pub(crate) fn model_params(camera: &Camera) -> R<(&'static str, Vec<f64>)> {
    let mut q = camera.params.clone();
    q[2] += 0.5;
    q[3] += 0.5;
    Ok(match camera.model.name() {
        "pinhole-k1k2" => ("OPENCV", [&q[..], &[0.0, 0.0]].concat()),
        "pinhole-radtan4" => ("OPENCV", q),
        "pinhole-radtan5" => ("FULL_OPENCV", [&q[..], &[0.0, 0.0, 0.0]].concat()),
        "pinhole-rational8" => ("FULL_OPENCV", q),
        "kannala-brandt" => ("OPENCV_FISHEYE", q),
        "fov" => ("FOV", q),
        other => return Err(FormatError::NotRepresentable(format!("model {other} has no COLMAP equivalent"))),
    })
}

/// The `cameras.txt` text; camera `i` gets id `i + 1`.
pub(crate) fn text(cameras: &[FormatCamera]) -> R<String> {
    let mut s = String::from(
        "# Camera list with one line of data per camera:\n#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n",
    );
    s.push_str(&format!(
        "# Number of cameras: {} (written by rigcal: {})\n",
        cameras.len(),
        cameras.iter().map(|c| c.name.replace('\n', " ")).collect::<Vec<_>>().join(", ")
    ));
    for (i, c) in cameras.iter().enumerate() {
        let (model, params) = model_params(&c.camera)?;
        let params = params.iter().map(|v| num(*v)).collect::<Vec<_>>().join(" ");
        s.push_str(&format!("{} {model} {} {} {params}\n", i + 1, c.camera.width, c.camera.height));
    }
    Ok(s)
}

/// Parses `cameras.txt`.
pub(crate) fn parse(text: &str, _name: &str) -> R<Imported> {
    let mut out = Imported::default();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let place = format!("line {}", i + 1);
        let tok: Vec<&str> = line.split_whitespace().collect();
        if tok.len() < 4 {
            return Err(FormatError::WrongSize {
                place,
                expected: "CAMERA_ID MODEL WIDTH HEIGHT PARAMS...".into(),
                found: format!("{} fields", tok.len()),
            });
        }
        let id = tok[0];
        let nums = tok[2..]
            .iter()
            .map(|t| match t.parse::<f64>() {
                Ok(x) if x.is_finite() => Ok(x),
                _ => {
                    Err(FormatError::BadValue { place: place.clone(), reason: format!("'{t}' is not a finite number") })
                }
            })
            .collect::<R<Vec<f64>>>()?;
        let (w, h) = image_size(&place, nums[0], nums[1])?;
        let cam = camera_of(&place, tok[1], &nums[2..], w, h)?;
        out.cameras.push(FormatCamera { name: format!("cam{id}"), camera: cam, cam_from_rig: None });
    }
    if out.cameras.is_empty() {
        return Err(FormatError::Missing { place: "a camera line".into() });
    }
    Ok(out)
}

/// A camera from a COLMAP model name and its parameters (principal point in COLMAP's convention).
pub(crate) fn camera_of(place: &str, model_name: &str, p: &[f64], w: u32, h: u32) -> R<Camera> {
    let n = match model_name {
        "SIMPLE_PINHOLE" => 3,
        "PINHOLE" | "SIMPLE_RADIAL" => 4,
        "RADIAL" | "FOV" => 5,
        "OPENCV" | "OPENCV_FISHEYE" => 8,
        "FULL_OPENCV" => 12,
        other => {
            return Err(FormatError::UnsupportedModel {
                place: place.into(),
                model: other.into(),
                supported: "SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV, FULL_OPENCV, OPENCV_FISHEYE, FOV"
                    .into(),
            })
        }
    };
    if p.len() != n {
        return Err(FormatError::WrongSize {
            place: place.into(),
            expected: format!("{n} parameters for {model_name}"),
            found: p.len().to_string(),
        });
    }
    // rigcal's principal point from COLMAP's (half a pixel).
    let (model, params): (&str, Vec<f64>) = match model_name {
        "SIMPLE_PINHOLE" => ("pinhole-k1k2", vec![p[0], p[0], p[1] - 0.5, p[2] - 0.5, 0.0, 0.0]),
        "PINHOLE" => ("pinhole-k1k2", vec![p[0], p[1], p[2] - 0.5, p[3] - 0.5, 0.0, 0.0]),
        "SIMPLE_RADIAL" => ("pinhole-k1k2", vec![p[0], p[0], p[1] - 0.5, p[2] - 0.5, p[3], 0.0]),
        "RADIAL" => ("pinhole-k1k2", vec![p[0], p[0], p[1] - 0.5, p[2] - 0.5, p[3], p[4]]),
        m => {
            let model = match m {
                "OPENCV" => "pinhole-radtan4",
                "FULL_OPENCV" => "pinhole-rational8",
                "OPENCV_FISHEYE" => "kannala-brandt",
                _ => "fov",
            };
            let mut q = p.to_vec();
            q[2] -= 0.5;
            q[3] -= 0.5;
            (model, q)
        }
    };
    camera(place, model, params, w, h)
}
