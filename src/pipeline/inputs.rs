//! Image inputs: folders, files and `*` patterns; frame ids of a rig's images; output folders.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::calib::rig::{frame_id, FrameMatch, RigView};
use crate::calib::CalibView;
use crate::error::{Error, Result};

/// Whether the file name `name` matches `pattern`, where only `*` (any run of characters) is special.
pub fn wildcard(pattern: &str, name: &str) -> bool {
    let parts: Vec<&str> = pattern.split('*').collect();
    let (first, last) = (parts[0], parts[parts.len() - 1]);
    if parts.len() == 1 {
        return pattern == name;
    }
    if !name.starts_with(first) || !name[first.len()..].ends_with(last) || name.len() < first.len() + last.len() {
        return false;
    }
    let mut rest = &name[first.len()..name.len() - last.len()];
    for p in &parts[1..parts.len() - 1] {
        match rest.find(p) {
            Some(i) => rest = &rest[i + p.len()..],
            None => return false,
        }
    }
    true
}

/// The paths of an input: a folder or a file as given (the detector lists a folder's images), or the files of
/// the folder matching a pattern with `*` in its file name, sorted ([`Error::NoInput`] when none matches).
pub fn input_files(input: &str) -> Result<Vec<PathBuf>> {
    let path = Path::new(input);
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
    if !name.contains('*') {
        return Ok(vec![path.to_path_buf()]);
    }
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && p.file_name().and_then(|n| n.to_str()).is_some_and(|n| wildcard(name, n)))
        .collect();
    if files.is_empty() {
        return Err(Error::NoInput { path: PathBuf::from(input), reason: "no file matches".into() });
    }
    files.sort();
    Ok(files)
}

/// Every input's paths ([`input_files`]): a pattern with `*` in its file name expanded, sorted; a file or folder
/// as given (a path that is not UTF-8 is kept as it is: it cannot be a pattern).
pub fn expand_inputs<P: AsRef<Path>>(inputs: &[P]) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for i in inputs {
        match i.as_ref().to_str() {
            Some(s) => files.extend(input_files(s)?),
            None => files.push(i.as_ref().to_path_buf()),
        }
    }
    Ok(files)
}

/// A camera's views with their frame ids ([`Error::DuplicateFrame`] when two images give the same id).
pub fn frame_views(camera: &str, views: Vec<CalibView>, how: FrameMatch) -> Result<Vec<RigView>> {
    let mut ids: BTreeMap<String, String> = BTreeMap::new();
    let mut out = Vec::with_capacity(views.len());
    for view in views {
        let id = frame_id(&view.name, how)?;
        if let Some(first) = ids.insert(id.clone(), view.name.clone()) {
            return Err(Error::DuplicateFrame {
                camera: camera.to_string(),
                first,
                second: view.name.clone(),
                frame: id,
            });
        }
        out.push(RigView { frame: id, view });
    }
    Ok(out)
}

/// Checks that the folder of every output file exists ([`Error::OutputFolder`]), before any work is done.
pub fn check_output_folders<'a>(paths: impl IntoIterator<Item = &'a Path>) -> Result<()> {
    for p in paths {
        let dir = p.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
        if !dir.is_dir() {
            return Err(Error::OutputFolder { path: p.to_path_buf(), folder: dir.to_path_buf() });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wildcards() {
        assert!(wildcard("left*.jpg", "left01.jpg"));
        assert!(!wildcard("left*.jpg", "right01.jpg"));
        assert!(wildcard("*", "x"));
        assert!(wildcard("a*b*c", "aXbYc"));
        assert!(!wildcard("ab*ba", "aba"));
        assert!(wildcard("plain.png", "plain.png"));
        assert!(!wildcard("plain.png", "plain.jpg"));
    }

    #[test]
    fn frame_ids_and_duplicates() {
        let view = |name: &str| CalibView { name: name.into(), object: Vec::new(), image: Vec::new() };
        let v = frame_views("left", vec![view("images/left07.jpg"), view("left8.png")], FrameMatch::Number).unwrap();
        assert_eq!(v.iter().map(|v| v.frame.as_str()).collect::<Vec<_>>(), ["7", "8"]);
        let err = frame_views("left", vec![view("a/left07.jpg"), view("b/left7.png")], FrameMatch::Number);
        assert!(matches!(err, Err(Error::DuplicateFrame { ref frame, .. }) if frame == "7"), "{err:?}");
        let v = frame_views("c", vec![view("cam0/0007.png")], FrameMatch::Name).unwrap();
        assert_eq!(v[0].frame, "0007");
        assert!(frame_views("c", vec![view("left.png")], FrameMatch::Number).is_err());
    }

    #[test]
    fn patterns_list_matching_files_and_missing_folders_are_named() {
        let dir = tempfile::tempdir().unwrap();
        for f in ["left01.png", "left02.png", "right01.png"] {
            std::fs::write(dir.path().join(f), b"x").unwrap();
        }
        let pattern = dir.path().join("left*.png");
        let files = input_files(pattern.to_str().unwrap()).unwrap();
        assert_eq!(files, [dir.path().join("left01.png"), dir.path().join("left02.png")]);
        let none = dir.path().join("up*.png");
        assert!(matches!(input_files(none.to_str().unwrap()), Err(Error::NoInput { .. })));
        assert!(check_output_folders([dir.path().join("a.yaml").as_path()]).is_ok());
        let missing = dir.path().join("nowhere/a.yaml");
        let err = check_output_folders([missing.as_path()]).unwrap_err();
        assert!(err.to_string().contains("does not exist"), "{err}");
    }
}
