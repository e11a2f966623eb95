//! `rigcal calibrate --html`: the HTML report opens in headless Chromium with every figure drawn and no script
//! error (issue 12 item 4). Skips with a notice when Chromium is not installed (`.ci/run` installs Debian's
//! `chromium`).

mod common;

use std::process::Command;

use common::{
    assert_no_panic, assert_page_draws, attr, body_after_load, chromium, default_set, render_rig, rigcal, text,
};

#[test]
fn the_html_report_draws_every_figure_in_headless_chromium() {
    let dir = tempfile::tempdir().unwrap();
    let html = dir.path().join("report.html");
    let o = rigcal(&[
        "calibrate",
        default_set("").to_str().unwrap(),
        "--board",
        "9x6",
        "--square",
        "0.03",
        "-o",
        dir.path().join("cam.yaml").to_str().unwrap(),
        "--html",
        html.to_str().unwrap(),
    ]);
    assert_no_panic(&o);
    assert!(o.status.success(), "{}", text(&o));
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(page.len() < 2_000_000, "{} bytes", page.len());
    // Self-contained: no resource is fetched.
    for bad in ["src=\"http", "href=\"http", "<link", "@import"] {
        assert!(!page.contains(bad), "the page refers to {bad}");
    }
    let expected: usize = attr(&page[page.find("<body").unwrap()..], "data-expected").unwrap().parse().unwrap();
    assert_eq!(expected, 7, "figures in the page");
    let Some(browser) = chromium() else {
        eprintln!("notice: Chromium is not installed; the page was checked without a browser only");
        return;
    };
    let body = body_after_load(browser, &html);
    eprintln!("after load: {body}");
    assert_eq!(attr(&body, "data-plots").as_deref(), Some("7"), "{body}");
    assert_eq!(attr(&body, "data-drawn").as_deref(), Some("7"), "{body}");
    assert_eq!(attr(&body, "data-errors").as_deref(), Some("0"), "{body}");
    // A screenshot, so a person can look (kept beside the page while the test runs), and to see it is not blank.
    let shot = dir.path().join("report.png");
    let out = Command::new(browser)
        .args(["--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--window-size=820,5200"])
        .arg(format!("--screenshot={}", shot.display()))
        .arg(format!("file://{}", html.display()))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let png = std::fs::read(&shot).unwrap();
    assert!(png.len() > 50_000, "screenshot of {} bytes", png.len());
}

#[test]
fn the_validate_html_report_draws_every_figure() {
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
        "-o",
        cam.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let html = dir.path().join("validate.html");
    let report = dir.path().join("validate.json");
    let o = rigcal(&[
        "validate",
        cam.to_str().unwrap(),
        set.to_str().unwrap(),
        "--board",
        "9x6",
        "--square",
        "0.03",
        "--html",
        html.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    assert_no_panic(&o);
    assert!(o.status.success(), "{}", text(&o));
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let c = &r["cameras"][0];
    let covered: u64 = c["figures"]["coverage"].as_array().unwrap().iter().map(|n| n.as_u64().unwrap()).sum();
    assert_eq!(covered, c["n_corners"].as_u64().unwrap(), "every held-out corner counted once in the coverage");
    assert_page_draws(
        &html,
        5,
        "per-view RMS, and the camera's residual vectors, residual field, coverage and distortion (no uncertainty map: \
         a file carries no covariance)",
    );
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(page.contains("No projection uncertainty here"), "the page says why it has no uncertainty map");
}

#[test]
fn the_rig_html_report_draws_every_figure() {
    let dir = tempfile::tempdir().unwrap();
    let set = render_rig(dir.path(), 6, 4, 2);
    let html = dir.path().join("rig.html");
    let (c0, c1) = (format!("cam0={}", set.join("cam0").display()), format!("cam1={}", set.join("cam1").display()));
    let out = dir.path().join("rig.yaml");
    let report = dir.path().join("rig.json");
    let o = rigcal(&[
        "rig",
        &c0,
        &c1,
        "--board",
        "9x6",
        "--square",
        "0.03",
        "-o",
        out.to_str().unwrap(),
        "--html",
        html.to_str().unwrap(),
        "--report",
        report.to_str().unwrap(),
    ]);
    assert_no_panic(&o);
    assert!(o.status.success(), "{}", text(&o));
    // The figures' data are in the report too: every used corner of the joint solve counted once in the coverage,
    // and each camera's own uncertainty maps.
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    for c in r["cameras"].as_array().unwrap() {
        let covered: u64 = c["figures"]["coverage"].as_array().unwrap().iter().map(|n| n.as_u64().unwrap()).sum();
        assert_eq!(covered, c["corners_used"].as_u64().unwrap(), "{}", c["name"]);
        assert_eq!(c["uncertainty"].as_array().unwrap().len(), 2, "{}", c["name"]);
    }
    assert_page_draws(
        &html,
        13,
        "per camera its per-view RMS, residual vectors, residual field, coverage, distortion and uncertainty, and the \
         rig from above",
    );
}

#[test]
fn a_failed_calibration_leaves_no_html_report() {
    let dir = tempfile::tempdir().unwrap();
    let html = dir.path().join("report.html");
    let empty = dir.path().join("no-images");
    std::fs::create_dir(&empty).unwrap();
    let o = rigcal(&[
        "calibrate",
        empty.to_str().unwrap(),
        "--board",
        "9x6",
        "--square",
        "0.03",
        "-o",
        dir.path().join("cam.yaml").to_str().unwrap(),
        "--html",
        html.to_str().unwrap(),
    ]);
    assert_no_panic(&o);
    assert!(!o.status.success());
    assert!(!html.exists(), "an HTML report was written for a failed calibration");
}
