//! `rigcal detect` as a user runs it: bad inputs (issue 2, item 4) give a clear message naming the file and the
//! reason, a non-zero exit where nothing usable remains, and no panic; one bad file in a folder is skipped.

mod common;
use common::{assert_no_panic, default_set, fixture, rigcal, text};

#[test]
fn each_bad_file_is_named_with_its_reason() {
    for (file, reason) in [
        ("bad/empty.png", "empty file"),
        ("bad/truncated.jpg", "truncated JPEG"),
        ("bad/text.png", "not an image"),
        ("bad/huge_header.png", "60000x60000"),
    ] {
        let path = fixture(file);
        let o = rigcal(&["detect", path.to_str().unwrap(), "--board", "9x6"]);
        assert_no_panic(&o);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{file}: {t}");
        assert!(t.contains(file.rsplit('/').next().unwrap()) && t.contains(reason), "{file}: {t}");
    }
}

#[test]
fn empty_folder_is_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let o = rigcal(&["detect", dir.path().to_str().unwrap(), "--board", "9x6"]);
    assert_no_panic(&o);
    assert_eq!(o.status.code(), Some(2));
    let t = text(&o);
    assert!(t.contains(&dir.path().display().to_string()) && t.contains("no image files"), "{t}");
}

#[test]
fn folder_without_a_board_says_not_found_and_exits_1() {
    let dir = fixture("noboard");
    let json = tempfile::tempdir().unwrap();
    let out = json.path().join("d.json");
    let o = rigcal(&["detect", dir.to_str().unwrap(), "--board", "9x6", "--json", out.to_str().unwrap()]);
    assert_no_panic(&o);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("not found"));
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let images = report["images"].as_array().unwrap();
    assert_eq!(images.len(), 2);
    assert!(images.iter().all(|i| i["found"] == false && i["corners"].as_array().unwrap().is_empty()));
}

#[test]
fn bad_board_specs_are_refused() {
    for spec in ["9x0", "abc", "1x5", "9x"] {
        let o = rigcal(&["detect", fixture("noboard").to_str().unwrap(), "--board", spec]);
        assert_no_panic(&o);
        assert_eq!(o.status.code(), Some(2), "{spec}");
        assert!(text(&o).contains(&format!("invalid board '{spec}'")), "{spec}: {}", text(&o));
    }
}

#[test]
fn a_bad_file_among_good_ones_is_skipped_and_reported() {
    let dir = tempfile::tempdir().unwrap();
    let good = default_set("");
    let mut n_good = 0;
    for e in std::fs::read_dir(&good).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "png") && n_good < 2 {
            std::fs::copy(&p, dir.path().join(p.file_name().unwrap())).unwrap();
            n_good += 1;
        }
    }
    assert_eq!(n_good, 2, "calib_sets/default must hold rendered views");
    std::fs::copy(fixture("bad/truncated.jpg"), dir.path().join("broken.jpg")).unwrap();
    let out = dir.path().join("out.json");
    let o = rigcal(&["detect", dir.path().to_str().unwrap(), "--board", "9x6", "--json", out.to_str().unwrap()]);
    assert_no_panic(&o);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(text(&o).contains("broken.jpg") && text(&o).contains("truncated"));
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let images = report["images"].as_array().unwrap();
    assert_eq!(images.len(), 3);
    assert_eq!(images.iter().filter(|i| i["found"] == true).count(), 2);
    let broken = images.iter().find(|i| i["file"].as_str().unwrap().ends_with("broken.jpg")).unwrap();
    assert!(broken["error"].as_str().unwrap().contains("truncated"));
}

#[test]
fn json_output_follows_the_documented_schema() {
    let good = default_set("view_000.png");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("d.json");
    let o = rigcal(&["detect", good.to_str().unwrap(), "--board", "9x6", "--json", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    assert_eq!(r["board"]["cols"], 9);
    assert_eq!(r["board"]["rows"], 6);
    let img = &r["images"][0];
    for key in ["file", "width", "height", "found", "corners", "ms"] {
        assert!(img.get(key).is_some(), "missing {key}");
    }
    assert_eq!(img["width"], 640);
    assert_eq!(img["corners"].as_array().unwrap().len(), 54);
    assert_eq!(img["corners"][0].as_array().unwrap().len(), 2);
}

#[test]
fn unwritable_json_path_fails_without_leaving_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("missing-folder").join("d.json");
    let o =
        rigcal(&["detect", fixture("noboard").to_str().unwrap(), "--board", "9x6", "--json", out.to_str().unwrap()]);
    assert_no_panic(&o);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("d.json"), "{}", text(&o));
    assert!(!out.exists());
}

#[test]
fn precise_flag_gives_the_corners_calibrate_detects() {
    let good = default_set("view_000.png");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("d.json");
    let o = rigcal(&["detect", good.to_str().unwrap(), "--board", "9x6", "--precise", "--json", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let cli: Vec<[f64; 2]> = serde_json::from_value(r["images"][0]["corners"].clone()).unwrap();
    let opts = rigcal::detect::DetectOptions::precise();
    let lib =
        rigcal::detect::detect_files(std::slice::from_ref(&good), "9x6".parse().unwrap(), &opts, &|_| {}).unwrap();
    assert_eq!(cli.len(), 54);
    assert_eq!(cli, lib.images[0].corners, "rigcal detect --precise must reproduce DetectOptions::precise");
    let fast = rigcal::detect::detect_files(&[good], "9x6".parse().unwrap(), &Default::default(), &|_| {}).unwrap();
    assert_ne!(cli, fast.images[0].corners);
}
