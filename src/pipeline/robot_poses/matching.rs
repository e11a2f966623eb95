//! Poses matched to the images' frames.
//!
//! An image's frame id is its file name without folder and extension (`im_01` for `kuka_2/im_01.png`; the rule
//! [`crate::calib::rig::FrameMatch::Name`] of the rig). A pose's frame id is compared with it through
//! [`frame_key`], so a file may also give the image's file name (`im_01.png`) and ids of digits only compare as
//! numbers (`0007` is frame `7`, as `--match number` names `left0007.png`).

use std::collections::HashMap;
use std::path::Path;

use super::{pose_file_error, Bad, StampedPose};
use crate::error::Result;
use crate::imageio::has_image_extension;
use crate::transform::Transform;

/// How many missing or extra frames an error lists.
pub const LISTED_FRAMES: usize = 5;

/// The key a frame id is matched by: without a folder and without an image file extension
/// ([`crate::imageio::IMAGE_EXTENSIONS`]); digits only without their leading zeros.
pub fn frame_key(id: &str) -> String {
    let name = id.rsplit(['/', '\\']).next().unwrap_or(id);
    let stem = if has_image_extension(Path::new(name)) {
        Path::new(name).file_stem().and_then(|s| s.to_str()).unwrap_or(name)
    } else {
        name
    };
    if !stem.is_empty() && stem.bytes().all(|b| b.is_ascii_digit()) {
        let digits = stem.trim_start_matches('0');
        return if digits.is_empty() { "0".into() } else { digits.into() };
    }
    stem.to_string()
}

/// An error when two poses have one frame (by [`frame_key`]), at the second one's line.
pub(super) fn check_unique(poses: &[StampedPose]) -> std::result::Result<(), Bad> {
    let mut seen: HashMap<String, (&str, usize)> = HashMap::new();
    for p in poses {
        let Some(frame) = &p.frame else { continue };
        if let Some((first, line)) = seen.insert(frame_key(frame), (frame, p.line)) {
            let same = if first == frame { String::new() } else { format!(" as '{first}'") };
            return Err((
                Some(p.line),
                format!("a second pose of frame '{frame}' (the same frame{same} on line {line})"),
            ));
        }
    }
    Ok(())
}

/// A list of at most [`LISTED_FRAMES`] names, with "..." when there are more.
fn listed<'a>(names: impl Iterator<Item = &'a str>) -> String {
    let names: Vec<&str> = names.collect();
    let mut s = names.iter().take(LISTED_FRAMES).map(|n| format!("'{n}'")).collect::<Vec<_>>().join(", ");
    if names.len() > LISTED_FRAMES {
        s.push_str(", ...");
    }
    s
}

/// The poses of a file (`path`, for errors) in the order of the images' `frames`; `what` names them in errors
/// ("robot poses", "target poses").
///
/// - Poses with frame ids (CSV, YAML) are matched by [`frame_key`]. An image without a pose is an error naming the
///   first [`LISTED_FRAMES`] of them and their count; so is a pose whose frame has no image (a pose file and an
///   image folder that disagree are more often a mistake, such as the wrong folder, than a wish).
/// - Two frames with one key (`7` and `007`) are an error then.
/// - Poses without ids (4x4 matrix rows) are matched by order, and their count must be the images'.
pub fn match_to_frames(frames: &[String], poses: &[StampedPose], what: &str, path: &Path) -> Result<Vec<Transform>> {
    let err = |reason: String| pose_file_error(path, (None, reason));
    let named = poses.iter().filter(|p| p.frame.is_some()).count();
    if named == 0 {
        if poses.len() != frames.len() {
            return Err(err(format!(
                "{} {what} for {} images (the file has no frame ids: one pose per image, in the images' order)",
                poses.len(),
                frames.len()
            )));
        }
        return Ok(poses.iter().map(|p| p.pose).collect());
    }
    if named != poses.len() {
        return Err(err(format!("{} of the {} {what} have no frame id", poses.len() - named, poses.len())));
    }
    let by_key: HashMap<String, &StampedPose> =
        poses.iter().filter_map(|p| p.frame.as_deref().map(|f| (frame_key(f), p))).collect();
    let keys: Vec<String> = frames.iter().map(|f| frame_key(f)).collect();
    let mut first_of: HashMap<&str, &str> = HashMap::new();
    for (f, k) in frames.iter().zip(&keys) {
        if let Some(first) = first_of.insert(k, f) {
            return Err(err(format!(
                "the images' frames '{first}' and '{f}' are one frame: {what} cannot tell them apart"
            )));
        }
    }
    let missing: Vec<&str> =
        frames.iter().zip(&keys).filter(|(_, k)| !by_key.contains_key(*k)).map(|(f, _)| f.as_str()).collect();
    if !missing.is_empty() {
        return Err(err(format!(
            "no {what} for {} of the {} images: {}",
            missing.len(),
            frames.len(),
            listed(missing.into_iter())
        )));
    }
    let image_keys: std::collections::HashSet<&str> = keys.iter().map(String::as_str).collect();
    let extra: Vec<&StampedPose> = poses
        .iter()
        .filter(|p| p.frame.as_deref().is_some_and(|f| !image_keys.contains(frame_key(f).as_str())))
        .collect();
    if !extra.is_empty() {
        return Err(err(format!(
            "{what} of frames without an image ({} of {}): {} (first on line {}); remove them or add their images",
            extra.len(),
            poses.len(),
            listed(extra.iter().filter_map(|p| p.frame.as_deref())),
            extra[0].line
        )));
    }
    Ok(keys.iter().map(|k| by_key[k].pose).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn pose(frame: Option<&str>, x: f64, line: usize) -> StampedPose {
        StampedPose {
            frame: frame.map(str::to_string),
            pose: Transform::new(nalgebra::Matrix3::identity(), Vector3::new(x, 0.0, 0.0)),
            line,
        }
    }

    #[test]
    fn keys() {
        assert_eq!(frame_key("im_01"), "im_01");
        assert_eq!(frame_key("images/im_01.PNG"), "im_01");
        assert_eq!(frame_key("0007"), "7");
        assert_eq!(frame_key("000"), "0");
        assert_eq!(frame_key("left0007.png"), "left0007");
        assert_eq!(frame_key("1699999.123"), "1699999.123");
    }

    #[test]
    fn by_name_by_order_and_their_errors() {
        let frames: Vec<String> = ["im_01", "im_02", "im_03"].map(String::from).to_vec();
        let path = Path::new("p.csv");
        let named = [pose(Some("im_03.png"), 3.0, 1), pose(Some("im_01"), 1.0, 2), pose(Some("im_02"), 2.0, 3)];
        let m = match_to_frames(&frames, &named, "robot poses", path).unwrap();
        assert_eq!(m.iter().map(|t| t.t.x).collect::<Vec<_>>(), [1.0, 2.0, 3.0]);
        let e = match_to_frames(&frames, &named[..2], "robot poses", path).unwrap_err().to_string();
        assert_eq!(e, "p.csv: no robot poses for 1 of the 3 images: 'im_02'");
        let e = match_to_frames(&frames[..2], &named, "robot poses", path).unwrap_err().to_string();
        assert!(e.contains("robot poses of frames without an image (1 of 3): 'im_03.png' (first on line 1)"), "{e}");
        let many: Vec<String> = (0..8).map(|i| format!("f{i}")).collect();
        let e = match_to_frames(&many, &named, "robot poses", path).unwrap_err().to_string();
        assert!(e.contains("for 8 of the 8 images: 'f0', 'f1', 'f2', 'f3', 'f4', ...") && !e.contains("f5"), "{e}");
        let ordered = [pose(None, 1.0, 1), pose(None, 2.0, 2), pose(None, 3.0, 3)];
        let m = match_to_frames(&frames, &ordered, "robot poses", path).unwrap();
        assert_eq!(m.iter().map(|t| t.t.x).collect::<Vec<_>>(), [1.0, 2.0, 3.0]);
        let e = match_to_frames(&frames, &ordered[..2], "robot poses", path).unwrap_err().to_string();
        assert!(e.starts_with("p.csv: 2 robot poses for 3 images"), "{e}");
        let e = match_to_frames(&["7".into(), "007".into()], &named, "robot poses", path).unwrap_err().to_string();
        assert!(e.contains("frames '7' and '007' are one frame"), "{e}");
        let mixed = [pose(None, 1.0, 1), pose(Some("im_02"), 2.0, 2), pose(None, 3.0, 3)];
        assert!(match_to_frames(&frames, &mixed, "robot poses", path).is_err());
    }

    #[test]
    fn duplicates_by_key() {
        assert!(check_unique(&[pose(Some("a"), 0.0, 1), pose(Some("b"), 0.0, 2)]).is_ok());
        let (l, r) =
            check_unique(&[pose(Some("7"), 0.0, 1), pose(Some("b"), 0.0, 2), pose(Some("007"), 0.0, 3)]).unwrap_err();
        assert_eq!(l, Some(3));
        assert!(r.contains("'007' (the same frame as '7' on line 1)"), "{r}");
    }
}
