//! COLMAP's rig configuration, `rig_config.json` (`colmap rig_configurator --rig_config_path`, COLMAP 3.12 and
//! later; `docs/formats.md`): a JSON list of rigs, each `{"cameras": [...]}`, a camera
//! `{"image_prefix", "ref_sensor"?, "cam_from_rig_rotation"?, "cam_from_rig_translation"?, "camera_model_name"?,
//! "camera_params"?}`. The rotation is a unit quaternion `[w, x, y, z]`; the reference sensor (`ref_sensor: true`,
//! exactly one per rig) defines the rig frame and carries no pose. Camera models and parameters are those of
//! `cameras.txt` ([`super::colmap`]), with COLMAP's principal point half a pixel from rigcal's.
//!
//! Written: one rig, the first camera as the reference sensor (the others' `cam_from_rig` re-expressed relative to
//! it when its own is not the identity), every camera with its model and parameters, `image_prefix` the camera's
//! name and a `/`. Read: the file holds no image sizes, so the reader is given one (`rigcal convert --size WxH`);
//! cameras are named by their `image_prefix` without its trailing `/`.

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use serde_json::{json, Value};

use super::{colmap, finite, num, FormatCamera, Imported};
use crate::error::FormatError;

type R<T> = std::result::Result<T, FormatError>;

/// A quaternion read is normalised when its norm is within this of 1 (files written with few digits), and refused
/// beyond it.
pub const QUATERNION_NORM_TOLERANCE: f64 = 1e-3;

/// The `rig_config.json` text of one rig of `cameras`, the first the reference sensor.
pub(crate) fn text(cameras: &[FormatCamera]) -> R<String> {
    let ref_from_rig = cameras.first().and_then(|c| c.cam_from_rig).unwrap_or_else(Isometry3::identity);
    let mut entries = Vec::new();
    for (i, c) in cameras.iter().enumerate() {
        let (model, params) = colmap::model_params(&c.camera)?;
        // Numbers as rigcal writes them everywhere: the shortest text that reads back to the same value.
        let numbers = |v: &[f64]| -> Value {
            Value::Array(
                v.iter().map(|x| num(*x).parse::<serde_json::Number>().map_or(Value::Null, Value::Number)).collect(),
            )
        };
        let mut e = json!({
            "image_prefix": format!("{}/", c.name),
            "camera_model_name": model,
            "camera_params": numbers(&params),
        });
        if i == 0 {
            e["ref_sensor"] = Value::Bool(true);
        } else if let Some(cam_from_rig) = c.cam_from_rig {
            let cam_from_ref = cam_from_rig * ref_from_rig.inverse();
            let q = cam_from_ref.rotation;
            let t = cam_from_ref.translation.vector;
            e["cam_from_rig_rotation"] = numbers(&[q.w, q.i, q.j, q.k]);
            e["cam_from_rig_translation"] = numbers(&[t.x, t.y, t.z]);
        }
        entries.push(e);
    }
    let mut s = serde_json::to_string_pretty(&json!([{ "cameras": entries }]))
        .map_err(|e| FormatError::Syntax(e.to_string()))?;
    s.push('\n');
    Ok(s)
}

/// A list of finite numbers at `place`.
fn numbers(place: &str, v: &Value) -> R<Vec<f64>> {
    let list =
        v.as_array().ok_or_else(|| FormatError::BadValue { place: place.into(), reason: "not a list".into() })?;
    let out = list
        .iter()
        .enumerate()
        .map(|(i, x)| {
            x.as_f64().ok_or_else(|| FormatError::BadValue {
                place: format!("{place}[{i}]"),
                reason: format!("{x} is not a number"),
            })
        })
        .collect::<R<Vec<f64>>>()?;
    finite(place, &out)?;
    Ok(out)
}

/// Parses `rig_config.json`; every camera has `size` (the file holds none).
pub(crate) fn parse(text: &str, size: Option<(u32, u32)>) -> R<Imported> {
    let root: Value = serde_json::from_str(text).map_err(|e| FormatError::Syntax(e.to_string()))?;
    let rigs = root
        .as_array()
        .ok_or_else(|| FormatError::BadValue { place: "the top level".into(), reason: "not a list of rigs".into() })?;
    let rig = match rigs.as_slice() {
        [rig] => rig,
        [] => return Err(FormatError::Missing { place: "a rig".into() }),
        more => {
            return Err(FormatError::NotRepresentable(format!(
                "the file holds {} rigs; a rigcal file holds one rig (split the file)",
                more.len()
            )))
        }
    };
    let cams = rig
        .get("cameras")
        .and_then(Value::as_array)
        .ok_or_else(|| FormatError::Missing { place: "rig 0: cameras".into() })?;
    if cams.is_empty() {
        return Err(FormatError::Missing { place: "rig 0: a camera".into() });
    }
    let refs: Vec<usize> =
        (0..cams.len()).filter(|&i| cams[i].get("ref_sensor").and_then(Value::as_bool) == Some(true)).collect();
    if refs.len() != 1 {
        return Err(FormatError::BadValue {
            place: "rig 0: ref_sensor".into(),
            reason: format!("{} cameras are the reference sensor; a rig has exactly one", refs.len()),
        });
    }
    let Some((w, h)) = size else {
        return Err(FormatError::Missing {
            place: "the image size (a COLMAP rig configuration holds none: give it, `rigcal convert --size WxH`)"
                .into(),
        });
    };
    let mut out = Imported::default();
    for (i, c) in cams.iter().enumerate() {
        let place = format!("rig 0: camera {i}");
        let field = |name: &str| {
            c.get(name).ok_or_else(|| FormatError::Missing {
                place: format!(
                    "{place}: {name}{}",
                    if name.starts_with("camera_") {
                        " (a rigcal file needs the intrinsics; this camera's are left to COLMAP's reconstruction)"
                    } else {
                        ""
                    }
                ),
            })
        };
        let prefix = field("image_prefix")?.as_str().ok_or_else(|| FormatError::BadValue {
            place: format!("{place}: image_prefix"),
            reason: "not text".into(),
        })?;
        let name = match prefix.trim_end_matches('/') {
            "" => format!("cam{i}"),
            p => p.to_string(),
        };
        let model = field("camera_model_name")?.as_str().ok_or_else(|| FormatError::BadValue {
            place: format!("{place}: camera_model_name"),
            reason: "not text".into(),
        })?;
        let params = numbers(&format!("{place}: camera_params"), field("camera_params")?)?;
        let camera = colmap::camera_of(&format!("{place}: camera_params"), model, &params, w, h)?;
        let pose = match (c.get("cam_from_rig_rotation"), c.get("cam_from_rig_translation")) {
            _ if i == refs[0] => Some(Isometry3::identity()),
            (Some(r), Some(t)) => {
                let (rp, tp) =
                    (format!("{place}: cam_from_rig_rotation"), format!("{place}: cam_from_rig_translation"));
                let q = numbers(&rp, r)?;
                let t = numbers(&tp, t)?;
                super::sized(&rp, &q, 4)?;
                super::sized(&tp, &t, 3)?;
                let q = Quaternion::new(q[0], q[1], q[2], q[3]);
                if (q.norm() - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
                    return Err(FormatError::BadValue {
                        place: rp,
                        reason: format!("norm {} is not 1: not a rotation", q.norm()),
                    });
                }
                Some(Isometry3::from_parts(
                    Translation3::from(Vector3::new(t[0], t[1], t[2])),
                    UnitQuaternion::from_quaternion(q),
                ))
            }
            (None, None) => None,
            _ => {
                return Err(FormatError::Missing {
                    place: format!(
                        "{place}: cam_from_rig_rotation and cam_from_rig_translation (one without the other)"
                    ),
                })
            }
        };
        if out.cameras.iter().any(|c| c.name == name) {
            return Err(FormatError::BadValue {
                place: format!("{place}: image_prefix"),
                reason: format!("camera name '{name}' given twice"),
            });
        }
        out.cameras.push(FormatCamera { name, camera, cam_from_rig: pose });
    }
    if out.cameras.iter().any(|c| c.cam_from_rig.is_none()) {
        out.notes.push(
            "cameras without cam_from_rig_rotation/_translation (left to COLMAP to derive) are written without a \
             pose"
                .into(),
        );
    }
    // The reference sensor first, as rigcal's rig frame is its first camera's.
    out.cameras.rotate_left(refs[0]);
    Ok(out)
}
