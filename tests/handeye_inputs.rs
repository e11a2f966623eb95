//! Hand-eye input files (`docs/handeye.md`, "Input files"): the fixtures of `fixtures/handeye/` (written by its
//! seeded `make_fixtures.py`: six robot poses in three formats, and bad files with one fault each), matching to
//! frames, and the KUKA set's pose file (skipped when the data is absent).

mod common;

use std::path::{Path, PathBuf};

use rigcal::error::Error;
use rigcal::pipeline::robot_poses::{
    check_corner_ids, match_to_frames, read_corners, read_matrix_rows, read_poses, read_target_poses, StampedPose,
};
use rigcal::transform::Transform;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/handeye").join(name)
}

fn frames() -> Vec<String> {
    (1..=6).map(|i| format!("im_{i:02}")).collect()
}

fn max_diff(a: &Transform, b: &Transform) -> f64 {
    (a.rot - b.rot).amax().max((a.t - b.t).amax())
}

#[test]
fn the_three_formats_give_the_same_poses() {
    let rows = read_poses(&fixture("poses.txt")).unwrap();
    let csv = read_poses(&fixture("poses.csv")).unwrap();
    let yaml = read_poses(&fixture("poses.yaml")).unwrap();
    assert_eq!(rows.len(), 6);
    assert!(rows.iter().all(|p| p.frame.is_none()));
    assert_eq!(rows.iter().map(|p| p.line).collect::<Vec<_>>(), [2, 3, 4, 5, 6, 7]);
    assert_eq!(csv.iter().map(|p| p.frame.clone().unwrap()).collect::<Vec<_>>(), frames());
    assert_eq!(csv.iter().map(|p| p.line).collect::<Vec<_>>(), [3, 4, 5, 6, 7, 8]);
    assert_eq!(yaml.iter().map(|p| p.frame.clone().unwrap()).collect::<Vec<_>>(), frames());
    assert_eq!(yaml.iter().map(|p| p.line).collect::<Vec<_>>(), [3, 6, 9, 12, 15, 18]);
    let mut worst = 0.0f64;
    for ((r, c), y) in rows.iter().zip(&csv).zip(&yaml) {
        for p in [&r.pose, &c.pose, &y.pose] {
            assert!((p.rot.transpose() * p.rot - nalgebra::Matrix3::identity()).amax() < 1e-14);
            assert!((p.rot.determinant() - 1.0).abs() < 1e-14);
        }
        worst = worst.max(max_diff(&r.pose, &c.pose)).max(max_diff(&r.pose, &y.pose));
    }
    eprintln!("largest difference between the formats: {worst:.1e}");
    assert!(worst < 1e-12, "{worst}");
    // The old reader gives the same poses.
    let old = read_matrix_rows(&fixture("poses.txt")).unwrap();
    assert!(old.iter().zip(&rows).all(|(a, b)| a == &b.pose));
    // Given target poses need frame ids: CSV and YAML do, matrix rows do not.
    assert_eq!(read_target_poses(&fixture("poses.csv")).unwrap(), csv);
    let e = read_target_poses(&fixture("poses.txt")).unwrap_err().to_string();
    assert!(e.contains("poses.txt: line 2: target poses need frame ids"), "{e}");
}

#[test]
fn poses_are_matched_by_name_or_by_order() {
    let rows = read_poses(&fixture("poses.txt")).unwrap();
    let reordered_path = fixture("poses_reordered.csv");
    let reordered = read_poses(&reordered_path).unwrap();
    assert_eq!(reordered[0].frame.as_deref(), Some("im_04.png"));
    let by_order = match_to_frames(&frames(), &rows, "robot poses", &fixture("poses.txt")).unwrap();
    let by_name = match_to_frames(&frames(), &reordered, "robot poses", &reordered_path).unwrap();
    for (a, b) in by_order.iter().zip(&by_name) {
        assert!(max_diff(a, b) < 1e-12);
    }
    // The images in another order take their own poses.
    let mut shuffled = frames();
    shuffled.reverse();
    let m = match_to_frames(&shuffled, &reordered, "robot poses", &reordered_path).unwrap();
    assert!(max_diff(&m[0], &by_order[5]) < 1e-12 && max_diff(&m[5], &by_order[0]) < 1e-12);
    // Counts of an ordered file must agree.
    let e = match_to_frames(&frames()[..5], &rows, "robot poses", &fixture("poses.txt")).unwrap_err().to_string();
    assert!(e.ends_with("poses.txt: 6 robot poses for 5 images (the file has no frame ids: one pose per image, in the images' order)"), "{e}");
    // A frame without a pose, and a pose without an image.
    let path = fixture("missing_frame.csv");
    let missing = read_poses(&path).unwrap();
    let e = match_to_frames(&frames(), &missing, "robot poses", &path).unwrap_err();
    assert!(matches!(&e, Error::PoseFile { line: None, .. }), "{e:?}");
    let e = e.to_string();
    assert!(e.contains("missing_frame.csv: no robot poses for 1 of the 6 images: 'im_04'"), "{e}");
    let e = match_to_frames(&frames()[1..], &reordered, "target poses", &reordered_path).unwrap_err().to_string();
    assert!(
        e.contains(
            "poses_reordered.csv: target poses of frames without an image (1 of 6): 'im_01.png' (first on line 3)"
        ),
        "{e}"
    );
}

/// The error of a bad fixture: a `PoseFile` naming the file, at the line.
fn bad(name: &str, read: fn(&Path) -> rigcal::Result<Vec<StampedPose>>, line: Option<usize>, why: &str) {
    let path = fixture(name);
    let e = read(&path).unwrap_err();
    eprintln!("{e}");
    match &e {
        Error::PoseFile { path: p, line: l, reason } => {
            assert_eq!(p, &path);
            assert_eq!(*l, line, "{name}: {e}");
            assert!(reason.contains(why), "{name}: {e}");
        }
        other => panic!("{name}: {other:?}"),
    }
    let text = e.to_string();
    let at = line.map(|l| format!(": line {l}: ")).unwrap_or_else(|| ": ".into());
    assert!(text.starts_with(&format!("{}{at}", path.display())), "{text}");
}

#[test]
fn bad_pose_files_are_named_with_their_lines() {
    bad("bad_rotation.txt", read_poses, Some(3), "not orthonormal");
    bad("bad_bottom_row.txt", read_poses, Some(2), "the last row is [0.0, 0.0, 1.0, 1.0], not [0, 0, 0, 1]");
    bad("bad_rotation.yaml", read_poses, Some(6), "poses[1]: the rotation is not orthonormal");
    bad("nan.csv", read_poses, Some(4), "ty: 'NaN' is not a finite number");
    bad("bad_quaternion.csv", read_poses, Some(4), "has norm 0.980000, not 1");
    bad("wrong_count.csv", read_poses, Some(5), "7 fields, a line has 8: frame_id,tx,ty,tz,qx,qy,qz,qw");
    bad("duplicate_frame.csv", read_poses, Some(7), "a second pose of frame 'im_02' (the same frame on line 4)");
    bad("duplicate_frame.csv", read_target_poses, Some(7), "a second pose of frame 'im_02'");
    bad("empty.csv", read_poses, None, "no poses in the file");
    let e = read_poses(&fixture("absent.csv")).unwrap_err();
    assert!(matches!(e, Error::Io { .. }), "{e:?}");
}

#[test]
fn corners_are_read_grouped_and_checked() {
    let path = fixture("corners.csv");
    let c = read_corners(&path).unwrap();
    assert_eq!(c.iter().map(|f| f.frame.as_str()).collect::<Vec<_>>(), ["im_01", "im_02"]);
    assert_eq!(c[0].ids, [0, 1, 2, 3, 4, 5]);
    assert_eq!(c[1].ids, [5, 4, 3, 0, 1, 2]);
    assert_eq!(c[1].lines, [8, 9, 10, 11, 12, 13]);
    assert_eq!(c[1].pixels[3], nalgebra::Vector2::new(230.75, 190.0));
    check_corner_ids(&c, 6, &path).unwrap();
    let e = check_corner_ids(&c, 5, &path).unwrap_err().to_string();
    assert!(e.starts_with(&format!("{}: line 7: corner_id 5 of frame 'im_01'", path.display())), "{e}");
    let path = fixture("corners_duplicate.csv");
    let e = read_corners(&path).unwrap_err();
    assert!(matches!(&e, Error::PoseFile { line: Some(14), .. }), "{e:?}");
    assert!(e.to_string().contains("corner 2 of frame 'im_01' again (first on line 4)"), "{e}");
}

#[test]
fn kuka_2_poses_read_in_every_format() {
    let Some(dir) = common::data_dir("kuka-handeye/kuka_2") else { return };
    let path = dir.join("RobotPosesVec.txt");
    let poses = read_poses(&path).unwrap();
    assert_eq!(poses.len(), 28);
    assert!(poses.iter().all(|p| p.frame.is_none()));
    let images: Vec<String> = (1..=28).map(|i| format!("im_{i:02}")).collect();
    let by_order = match_to_frames(&images, &poses, "robot poses", &path).unwrap();
    let e = match_to_frames(&images[..27], &poses, "robot poses", &path).unwrap_err().to_string();
    assert!(e.contains("28 robot poses for 27 images"), "{e}");
    // The same poses written as CSV (quaternions) and as YAML (matrices), in reverse order, matched by name.
    let tmp = tempfile::tempdir().unwrap();
    let mut csv = String::from("frame_id,tx,ty,tz,qx,qy,qz,qw\n");
    let mut yaml = String::from("poses:\n");
    for (name, p) in images.iter().zip(&by_order).rev() {
        let q = nalgebra::UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(p.rot));
        let (t, v) = (p.t, q.as_vector());
        csv.push_str(&format!("{name}.png,{:e},{:e},{:e},{:e},{:e},{:e},{:e}\n", t.x, t.y, t.z, v.x, v.y, v.z, v.w));
        let r: Vec<String> = p.rot.transpose().iter().map(|x| format!("{x:e}")).collect();
        yaml.push_str(&format!(
            "  - frame: {name}\n    t: [{:e}, {:e}, {:e}]\n    R: [{}]\n",
            t.x,
            t.y,
            t.z,
            r.join(", ")
        ));
    }
    for (file, text) in [("poses.csv", csv), ("poses.yaml", yaml)] {
        let p = tmp.path().join(file);
        std::fs::write(&p, text).unwrap();
        let read = read_poses(&p).unwrap();
        let matched = match_to_frames(&images, &read, "robot poses", &p).unwrap();
        let worst = matched.iter().zip(&by_order).map(|(a, b)| max_diff(a, b)).fold(0.0, f64::max);
        assert!(worst < 1e-12, "{file}: {worst}");
    }
}
