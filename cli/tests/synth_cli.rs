//! `rigcal synth` as a user runs it: the files it writes, given poses and rigs, and bad input.

mod common;
use common::{rigcal, text};

#[test]
fn renders_images_and_ground_truth_that_detect_matches() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("set");
    let o = rigcal(&["synth", "-o", out.to_str().unwrap(), "--views", "3", "--board", "7x5", "--seed", "4", "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    let truth: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("ground_truth.json")).unwrap()).unwrap();
    assert_eq!(truth["board"]["cols"], 7);
    assert_eq!(truth["views"].as_array().unwrap().len(), 3);
    assert_eq!(truth["cameras"][0]["params"]["fx"], 520.0);
    for v in 0..3 {
        assert!(out.join(format!("view_{v:03}.png")).exists());
    }
    let gt = out.join("ground_truth.json");
    let o = rigcal(&["detect", out.to_str().unwrap(), "--board", "7x5", "--quiet", "--truth", gt.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("3 of 3 images with a full board matched"), "{}", text(&o));
}

#[test]
fn given_poses_and_rig_are_used() {
    let dir = tempfile::tempdir().unwrap();
    let poses = dir.path().join("poses.json");
    std::fs::write(&poses, r#"[{"R": [[1,0,0],[0,1,0],[0,0,1]], "t": [-0.12, -0.075, 0.5]}]"#).unwrap();
    let rig = dir.path().join("rig.json");
    std::fs::write(
        &rig,
        r#"[{"R": [[1,0,0],[0,1,0],[0,0,1]], "t": [0,0,0]}, {"R": [[1,0,0],[0,1,0],[0,0,1]], "t": [-0.05,0,0]}]"#,
    )
    .unwrap();
    let out = dir.path().join("set");
    let o = rigcal(&[
        "synth",
        "-o",
        out.to_str().unwrap(),
        "--poses",
        poses.to_str().unwrap(),
        "--rig",
        rig.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let truth: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("ground_truth.json")).unwrap()).unwrap();
    assert_eq!(truth["views"][0]["rig_from_board"]["t"][2], 0.5);
    assert_eq!(truth["cameras"][1]["cam_from_rig"]["t"][0], -0.05);
    assert!(out.join("cam1/view_000.png").exists());
}

#[test]
fn bad_input_is_refused_without_partial_output() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, r#"[{"R": [[1,0,0],[0,1,0],[0,0,2]], "t": [0,0,1]}]"#).unwrap();
    let out = dir.path().join("set");
    for args in [
        vec!["--poses", bad.to_str().unwrap()],
        vec!["--views", "0"],
        vec!["--blur", "-1"],
        vec!["--size", "640x"],
        vec!["--model", "nope"],
        vec!["--params", "1,2,3"],
        vec!["--board", "9x0"],
    ] {
        let mut a = vec!["synth", "-o", out.to_str().unwrap(), "--quiet"];
        a.extend(args.iter());
        let o = rigcal(&a);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(text(&o).starts_with("error") || text(&o).contains("error:"), "{args:?}: {}", text(&o));
        assert!(!text(&o).contains("panicked"));
        assert!(!out.join("ground_truth.json").exists(), "{args:?} left a ground truth");
    }
    // An output path under a regular file cannot be created.
    let file = dir.path().join("file");
    std::fs::write(&file, "x").unwrap();
    let o = rigcal(&["synth", "-o", file.join("set").to_str().unwrap(), "--views", "1", "--quiet"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
}

/// `--housing flat` (issue 11): the renders go through a flat port, the ground truth records the port and puts
/// the corners where the housed camera projects them, and the detector finds them there (measured: mean 0.008 px
/// over 648 corners of 12 views with noise 2 and blur 0.7).
#[test]
fn renders_through_a_flat_port_match_the_housed_ground_truth() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("wet");
    let o = rigcal(&["synth", "-o", out.to_str().unwrap(), "--views", "6", "--housing", "flat", "--quiet"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("(6 images show every corner)"), "{}", text(&o));
    let gt = out.join("ground_truth.json");
    let truth: serde_json::Value = serde_json::from_slice(&std::fs::read(&gt).unwrap()).unwrap();
    assert_eq!(truth["cameras"][0]["housing"]["type"], "flat");
    assert_eq!(truth["cameras"][0]["housing"]["distance"], 0.08);
    let args = ["detect", out.to_str().unwrap(), "--board", "9x6", "--precise", "--quiet", "--truth"];
    let o = rigcal(&[&args[..], &[gt.to_str().unwrap()]].concat());
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    let mean: f64 = t.split("mean ").nth(1).and_then(|s| s.split(',').next()).and_then(|s| s.parse().ok()).unwrap();
    assert!(mean < 0.02, "{t}");
    // A bad port is refused with the value named.
    let o = rigcal(&["synth", "-o", out.to_str().unwrap(), "--housing", "flat", "--n-glass", "0.9", "--quiet"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("n_glass = 0.9"), "{}", text(&o));
}
