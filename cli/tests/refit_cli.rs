//! `rigcal refit-water --housing none` (issue 11): an air calibration refitted from 5 in-water views of the real
//! dome-port set, judged by `rigcal validate` on the other 32; `--housing flat` and `rigcal calibrate --housing
//! flat` on renders through a flat port; bad input.

mod common;
use std::path::Path;

use common::{data_dir, default_set, rigcal, text};

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

fn images(dir: &Path) -> Vec<String> {
    let mut f: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.path().to_str().unwrap().to_string())
        .collect();
    f.sort();
    f
}

fn validate(file: &Path, views: &[String], report: &Path) -> f64 {
    validate_on(file, views, report, "8x6")
}

fn validate_on(file: &Path, views: &[String], report: &Path, board: &str) -> f64 {
    let mut args = vec!["validate", file.to_str().unwrap()];
    args.extend(views.iter().map(String::as_str));
    args.extend(["--board", board, "--square", "0.03", "--report", report.to_str().unwrap()]);
    let o = rigcal(&args);
    assert!(o.status.success(), "{}", text(&o));
    json(report)["rms_px"].as_f64().unwrap()
}

#[test]
fn five_water_views_refit_the_air_calibration() {
    let Some(set) = data_dir("underwater-dome-8x6") else { return };
    let dir = tempfile::tempdir().unwrap();
    let (air, water) = (images(&set.join("air")), images(&set.join("underwater")));
    let calibrate = |views: &[String], out: &Path| {
        let mut args = vec!["calibrate"];
        args.extend(views.iter().map(String::as_str));
        args.extend(["--board", "8x6", "--square", "0.03", "--quiet", "-o", out.to_str().unwrap()]);
        let o = rigcal(&args);
        assert!(o.status.success(), "{}", text(&o));
    };
    let (air_file, water_file) = (dir.path().join("air.yaml"), dir.path().join("water.yaml"));
    calibrate(&air, &air_file);
    calibrate(&water, &water_file);
    let (refit, report) = (dir.path().join("refit.yaml"), dir.path().join("refit.json"));
    let mut args = vec!["refit-water", "--air", air_file.to_str().unwrap()];
    args.extend(water[..5].iter().map(String::as_str));
    args.extend(["--board", "8x6", "--square", "0.03", "-o", refit.to_str().unwrap()]);
    let html = dir.path().join("refit.html");
    args.extend(["--report", report.to_str().unwrap(), "--html", html.to_str().unwrap()]);
    let o = rigcal(&args);
    assert!(o.status.success(), "{}", text(&o));
    // The page: the calibration page's 7 figures under the refit's table, drawn in headless Chromium.
    common::assert_page_draws(&html, 7, "refit-water page");
    assert!(std::fs::read_to_string(&html).unwrap().contains("Refit from air"));
    let r = json(&report);
    let moved: Vec<&str> = r["params"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| p["free"] == true)
        .map(|p| p["name"].as_str().unwrap())
        .collect();
    assert_eq!(moved, ["fx", "fy", "k1"]);
    // Views 0-4's boards span 26 degrees: the refit says they are alike.
    let warned = r["warnings"].as_array().unwrap().iter().any(|w| w.as_str().unwrap().contains("views are alike"));
    assert!(warned, "{}", r["warnings"]);
    let fx = &r["params"][0];
    // The focal length grows in water (measured +59 px, 5 sigma).
    assert!(fx["change"].as_f64().unwrap() > 20.0 && fx["change_sigmas"].as_f64().unwrap() > 3.0, "{fx}");
    assert!(
        r["params"][2]["air_std"].is_number() && r["params"][2]["water_std"].is_null(),
        "cx held: {}",
        r["params"][2]
    );
    // The other 32 water views: the refit predicts them within 10 % of the full water calibration (which saw
    // them; measured 1.080) and better than the air calibration as it is (measured 1.24). These are the first 5
    // views; other sets of 5 consecutive views give 1.06 to 2.11 (docs/underwater.md): issue 11's item 1 holds
    // for this set only, which the test pins as a regression figure, not as the item.
    let rest = &water[5..];
    let v = dir.path().join("v.json");
    let (full, refitted, as_is) =
        (validate(&water_file, rest, &v), validate(&refit, rest, &v), validate(&air_file, rest, &v));
    eprintln!("on the other 32: full water {full:.4}, refit {refitted:.4}, air as is {as_is:.4} px");
    assert!(refitted < 1.1 * full, "refit {refitted} against the full water calibration's {full}");
    assert!(refitted < as_is, "refit {refitted} against the air calibration's {as_is}");
    // The dome modelled (its centre estimated, the intrinsics under a prior from the air calibration) on views
    // 20-24: measured 1.034 of the full water calibration on the other 32, against 1.152 for the central refit
    // (docs/underwater.md has all seven sets).
    let (dome, dome_report) = (dir.path().join("dome.yaml"), dir.path().join("dome.json"));
    let mut args = vec!["refit-water", "--air", air_file.to_str().unwrap()];
    args.extend(water[20..25].iter().map(String::as_str));
    args.extend([
        "--board",
        "8x6",
        "--square",
        "0.03",
        "--housing",
        "dome",
        "--prior-air",
        "-o",
        dome.to_str().unwrap(),
    ]);
    args.extend(["--report", dome_report.to_str().unwrap()]);
    let o = rigcal(&args);
    assert!(o.status.success(), "{}", text(&o));
    let r = json(&dome_report);
    assert_eq!(r["housing"], "dome");
    // Views 20-24 span 64 degrees: no warning of alike views.
    assert!(!r["warnings"].to_string().contains("alike"), "{}", r["warnings"]);
    assert_eq!(r["port"]["type"], "dome");
    let cz = r["params"].as_array().unwrap().iter().find(|p| p["name"] == "dome_cz").unwrap();
    assert!(cz["free"] == true && cz["water_std"].as_f64().unwrap() > 0.0, "{cz}");
    let rest: Vec<String> = water[..20].iter().chain(&water[25..]).cloned().collect();
    let (full, refitted) = (validate(&water_file, &rest, &v), validate(&dome, &rest, &v));
    eprintln!("dome refit on views 20-24: {refitted:.4} px on the other 32, full water {full:.4}");
    assert!(refitted < 1.1 * full, "dome refit {refitted} against the full water calibration's {full}");
}

#[test]
fn bad_refits_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let cam = dir.path().join("cam.yaml");
    let set = default_set("");
    let o = rigcal(&[
        "calibrate",
        set.to_str().unwrap(),
        "--board",
        "9x6",
        "--square",
        "0.03",
        "--quiet",
        "-o",
        cam.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let out = dir.path().join("w.yaml");
    let base =
        ["refit-water", "--air", cam.to_str().unwrap(), set.to_str().unwrap(), "--board", "9x6", "--square", "0.03"];
    for (extra, needle) in [
        (vec!["--free", "fx,zoom"], "--free zoom: model pinhole-radtan5 has no such parameter"),
        (vec!["--housing", "dome", "--dome-radius", "0.003", "--dome-centre", "0,0,0.01"], "outside its dome"),
        (vec!["--housing", "flat", "--n-glass", "0.9"], "n_glass = 0.9 is not a refractive index"),
        (vec!["--housing", "flat", "--port-distance=-0.01"], "distance = -0.01"),
        (vec!["--camera", "nobody"], "nobody"),
    ] {
        let o = rigcal(&[&base[..], &extra[..], &["-o", out.to_str().unwrap()]].concat());
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(text(&o).contains(needle), "wanted '{needle}' in: {}", text(&o));
        assert!(!out.exists());
    }
}

/// Renders `views` views of the default camera into `dir` (through the flat port of issue 11, tilted 1.15 degrees,
/// when `flat`), 640x480, seed `seed`.
fn render(dir: &Path, views: &str, flat: bool, seed: &str) {
    let mut args = vec!["synth", "-o", dir.to_str().unwrap(), "--views", views, "--seed", seed, "--quiet"];
    if flat {
        args.extend(["--housing", "flat", "--port-normal", "0.02,0,1", "--port-distance", "0.08"]);
    }
    let o = rigcal(&args);
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn a_flat_port_is_refitted_from_air_and_calibrated_jointly_on_renders() {
    let dir = tempfile::tempdir().unwrap();
    let (air_dir, water, held) = (dir.path().join("air"), dir.path().join("water"), dir.path().join("held"));
    render(&air_dir, "10", false, "3");
    render(&water, "8", true, "4");
    render(&held, "4", true, "5");
    let air = dir.path().join("air.yaml");
    let board = ["--board", "9x6", "--square", "0.03"];
    let o = rigcal(
        &[&["calibrate", air_dir.to_str().unwrap(), "--quiet", "-o", air.to_str().unwrap()], &board[..]].concat(),
    );
    assert!(o.status.success(), "{}", text(&o));
    let truth_normal = nalgebra::Vector3::new(0.02, 0.0, 1.0).normalize();
    let check = |file: &Path, report: &Path, what: &str| {
        let r = json(report);
        assert_eq!(r["housing"], "flat", "{what}");
        let port = &r["port"];
        let n = nalgebra::Vector3::new(
            port["normal"][0].as_f64().unwrap(),
            port["normal"][1].as_f64().unwrap(),
            port["normal"][2].as_f64().unwrap(),
        );
        let distance = port["distance"].as_f64().unwrap();
        let angle = n.angle(&truth_normal).to_degrees();
        let d = r["params"].as_array().unwrap().iter().find(|p| p["name"] == "port_distance").unwrap();
        assert!(d["free"].as_bool().unwrap() && d["water_std"].as_f64().unwrap() > 0.0, "{what}: {d}");
        let yaml = std::fs::read_to_string(file).unwrap();
        assert!(yaml.contains("housing:") && yaml.contains("type: flat"), "{what}: {yaml}");
        let held_views: Vec<String> = images(&held).into_iter().filter(|f| f.ends_with(".png")).collect();
        let held_rms = validate_on(file, &held_views, &dir.path().join(format!("{what}.validate.json")), "9x6");
        eprintln!(
            "{what}: distance {:.3} mm off, normal {angle:.4} deg off, rms {:.4} px, held-out {held_rms:.4} px",
            (distance - 0.08) * 1e3,
            r["rms_px"].as_f64().unwrap()
        );
        (distance, angle, held_rms)
    };
    // Intrinsics from the air calibration, the port estimated from a start 3 cm off and facing straight ahead.
    let (out, report) = (dir.path().join("refit.yaml"), dir.path().join("refit.json"));
    let mut args = vec!["refit-water", "--air", air.to_str().unwrap(), water.to_str().unwrap()];
    args.extend(board);
    args.extend(["--housing", "flat", "--port-distance", "0.05", "-o", out.to_str().unwrap()]);
    args.extend(["--report", report.to_str().unwrap()]);
    let o = rigcal(&args);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("port: normal"), "{}", text(&o));
    let (distance, angle, held_rms) = check(&out, &report, "refit");
    assert!((distance - 0.08).abs() < 2e-3 && angle < 0.2 && held_rms < 0.05, "{distance} {angle} {held_rms}");
    // Jointly, without an air file.
    let (out, report) = (dir.path().join("joint.yaml"), dir.path().join("joint.json"));
    let mut args = vec!["calibrate", "--housing", "flat", water.to_str().unwrap(), "--quiet"];
    args.extend(board);
    args.extend(["-o", out.to_str().unwrap(), "--report", report.to_str().unwrap()]);
    let o = rigcal(&args);
    assert!(o.status.success(), "{}", text(&o));
    assert!(json(&report)["air"].is_null());
    let (_, _, held_rms) = check(&out, &report, "joint");
    assert!(held_rms < 0.08, "{held_rms}");
    // Flags that the flat-port calibration does not take are refused, and nothing is written.
    let bad = dir.path().join("bad.yaml");
    let o = rigcal(
        &[
            &[
                "calibrate",
                "--housing",
                "flat",
                water.to_str().unwrap(),
                "--html",
                "x.html",
                "-o",
                bad.to_str().unwrap(),
            ],
            &board[..],
        ]
        .concat(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--html is not built for a port"), "{}", text(&o));
    assert!(!bad.exists());
}

/// `rigcal rig --housing flat` (issue 11): a stereo rig, one flat port each, calibrated jointly from in-water renders
/// and judged by `rigcal validate` on other renders.
#[test]
fn a_stereo_rig_behind_flat_ports_is_calibrated_jointly_on_renders() {
    let dir = tempfile::tempdir().unwrap();
    let (cal, held) = (dir.path().join("cal"), dir.path().join("held"));
    for (out, views, seed) in [(&cal, "10", "7"), (&held, "4", "8")] {
        let o = rigcal(&[
            "synth",
            "-o",
            out.to_str().unwrap(),
            "--cameras",
            "2",
            "--views",
            views,
            "--seed",
            seed,
            "--housing",
            "flat",
            "--port-normal",
            "0.02,0,1",
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", text(&o));
    }
    let (file, report) = (dir.path().join("rig.yaml"), dir.path().join("rig.json"));
    let arg = |d: &Path, c: &str| format!("{c}={}", d.join(c).display());
    let o = rigcal(&[
        "rig",
        &arg(&cal, "cam0"),
        &arg(&cal, "cam1"),
        "--board",
        "9x6",
        "--square",
        "0.03",
        "--housing",
        "flat",
        "-o",
        file.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("flat port: normal") && text(&o).contains("not rectified"), "{}", text(&o));
    let r = json(&report);
    let truth = nalgebra::Vector3::new(0.02, 0.0, 1.0).normalize();
    for c in r["cameras"].as_array().unwrap() {
        let h = &c["housing"];
        let n = nalgebra::Vector3::new(
            h["normal"][0].as_f64().unwrap(),
            h["normal"][1].as_f64().unwrap(),
            h["normal"][2].as_f64().unwrap(),
        );
        let d = h["distance"].as_f64().unwrap();
        let sd = c["housing_std"]["port_distance"].as_f64().unwrap();
        eprintln!(
            "{}: distance {:.2} +- {:.2} mm, normal {:.3} deg off",
            c["name"],
            d * 1e3,
            sd * 1e3,
            n.angle(&truth).to_degrees()
        );
        // Measured 80.76 +- 0.82 and 79.25 +- 0.80 mm, 0.07 degrees.
        assert!((d - 0.08).abs() < 3e-3 && (d - 0.08).abs() < 4.0 * sd && n.angle(&truth).to_degrees() < 0.3, "{c}");
    }
    let baseline = r["pairs"][0]["baseline_m"].as_f64().unwrap();
    assert!((baseline - 0.1).abs() < 1e-3, "{baseline}");
    assert!(r["rms_px"].as_f64().unwrap() < 0.02, "{}", r["rms_px"]);
    let yaml = std::fs::read_to_string(&file).unwrap();
    assert_eq!(yaml.matches("type: flat").count(), 2, "{yaml}");
    // The held-out renders (measured 0.0088 px).
    let v = dir.path().join("v.json");
    // `rigcal validate` of a rig file on the held-out renders: the RMS.
    let validate_rig = |file: &Path| {
        let (cam0, cam1) = (arg(&held, "cam0"), arg(&held, "cam1"));
        let args = ["validate", file.to_str().unwrap(), &cam0, &cam1, "--board", "9x6", "--square", "0.03"];
        let o = rigcal(&[&args[..], &["--report", v.to_str().unwrap(), "--quiet"][..]].concat());
        assert!(o.status.success(), "{}", text(&o));
        json(&v)["rms_px"].as_f64().unwrap()
    };
    let rms = validate_rig(&file);
    assert!(rms < 0.02, "held-out {rms}");
    // The rig's refit from air: the same rig calibrated in air, then only the ports and the rig in water
    // (measured 79.53 +- 0.12 and 79.69 +- 0.09 mm, held-out 0.0087 px).
    let air_dir = dir.path().join("air");
    let o = rigcal(&[
        "synth",
        "-o",
        air_dir.to_str().unwrap(),
        "--cameras",
        "2",
        "--views",
        "12",
        "--seed",
        "9",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let air = dir.path().join("rig_air.yaml");
    let o = rigcal(&[
        "rig",
        &arg(&air_dir, "cam0"),
        &arg(&air_dir, "cam1"),
        "--board",
        "9x6",
        "--square",
        "0.03",
        "-o",
        air.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let (refit, refit_report) = (dir.path().join("rig_refit.yaml"), dir.path().join("rig_refit.json"));
    let base = [
        "refit-water",
        "--air",
        air.to_str().unwrap(),
        &arg(&cal, "cam0"),
        &arg(&cal, "cam1"),
        "--board",
        "9x6",
        "--square",
        "0.03",
        "-o",
        refit.to_str().unwrap(),
    ]
    .map(String::from);
    let mut args: Vec<&str> = base.iter().map(String::as_str).collect();
    // A central rig refit is refused, and nothing is written.
    let o = rigcal(&args);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("built for --housing flat or dome") && !refit.exists(), "{}", text(&o));
    args.extend(["--housing", "flat", "--report", refit_report.to_str().unwrap()]);
    let o = rigcal(&args);
    assert!(o.status.success(), "{}", text(&o));
    let r = json(&refit_report);
    for c in r["cameras"].as_array().unwrap() {
        let d = c["housing"]["distance"].as_f64().unwrap();
        assert!((d - 0.08).abs() < 1e-3, "{c}");
        // The intrinsics were held at the air file's: no port parameter but the port's is estimated.
        let names: Vec<&str> = c["housing_std"].as_object().unwrap().keys().map(String::as_str).collect();
        assert_eq!(names, ["port_distance", "port_nx", "port_ny"], "sorted by serde_json");
    }
    let rms = validate_rig(&refit);
    assert!(rms < 0.02, "held-out after the rig's refit {rms}");
}

/// `rigcal synth --housing dome` and `rigcal refit-water --housing dome` (issue 11): renders through a dome whose
/// centre is 6 mm behind the lens and 2 mm aside; the refit from an air calibration finds the centre, and predicts
/// other renders ten times better than the central refit.
#[test]
fn a_dome_port_is_refitted_from_air_on_renders() {
    let dir = tempfile::tempdir().unwrap();
    let d = |n: &str| dir.path().join(n);
    let dome = ["--housing", "dome", "--dome-centre", "0.002,-0.001,-0.006"];
    for (out, views, seed, wet) in [("air", "14", "21", false), ("water", "8", "22", true), ("held", "6", "23", true)] {
        let mut args: Vec<String> = vec!["synth".into(), "-o".into(), d(out).to_str().unwrap().to_string()];
        args.extend(["--views", views, "--seed", seed, "--quiet"].map(String::from));
        if wet {
            args.extend(dome.map(String::from));
        }
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = rigcal(&args);
        assert!(o.status.success(), "{}", text(&o));
    }
    let truth = json(&d("water").join("ground_truth.json"));
    assert_eq!(truth["cameras"][0]["housing"]["type"], "dome");
    let board = ["--board", "9x6", "--square", "0.03"];
    let air = d("air.yaml");
    let o = rigcal(
        &[&["calibrate", d("air").to_str().unwrap(), "--quiet", "-o", air.to_str().unwrap()], &board[..]].concat(),
    );
    assert!(o.status.success(), "{}", text(&o));
    let refit = |housing: &str, out: &str| {
        let (file, report) = (d(&format!("{out}.yaml")), d(&format!("{out}.json")));
        let o =
            rigcal(
                &[
                    &[
                        "refit-water",
                        "--air",
                        air.to_str().unwrap(),
                        d("water").to_str().unwrap(),
                        "--housing",
                        housing,
                    ][..],
                    &board[..],
                    &["-o", file.to_str().unwrap(), "--report", report.to_str().unwrap()][..],
                ]
                .concat(),
            );
        assert!(o.status.success(), "{}", text(&o));
        let held: Vec<String> = images(&d("held")).into_iter().filter(|f| f.ends_with(".png")).collect();
        (json(&report), validate_on(&file, &held, &d(&format!("{out}.v.json")), "9x6"))
    };
    let (r, held_dome) = refit("dome", "dome");
    let c = &r["port"]["centre"];
    let centre = nalgebra::Vector3::new(c[0].as_f64().unwrap(), c[1].as_f64().unwrap(), c[2].as_f64().unwrap());
    let error = (centre - nalgebra::Vector3::new(0.002, -0.001, -0.006)).norm();
    let (_, held_central) = refit("none", "central");
    eprintln!("dome centre {:.3} mm off; held-out {held_dome:.4} px, central refit {held_central:.4} px", error * 1e3);
    // Measured 0.019 mm; 0.0097 px against 0.0967.
    assert!(error < 2e-4 && held_dome < 0.02 && held_central > 5.0 * held_dome, "{error} {held_dome} {held_central}");
    // Another tool's format has no port: the conversion says so.
    let cv = d("cv.yml");
    let o = rigcal(&["convert", d("dome.yaml").to_str().unwrap(), "--to", "opencv", "-o", cv.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("looks through a dome port"), "{}", text(&o));
}
