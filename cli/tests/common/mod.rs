//! Helpers shared by the CLI tests: run the built `rigcal` binary, read what it printed, find the fixtures,
//! render a small rig, check an HTML report in headless Chromium.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs `rigcal` with `args`.
pub fn rigcal(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rigcal")).args(args).output().expect("run rigcal")
}

/// Its standard output and standard error, together.
pub fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// A file or folder of the repository's `fixtures/`.
pub fn fixture(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures").join(p)
}

/// A file or folder of the project's default rendered set (`calib_sets/default`).
pub fn default_set(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../calib_sets/default").join(p)
}

/// Fails when `rigcal` panicked.
pub fn assert_no_panic(o: &Output) {
    let t = text(o);
    assert!(!t.contains("panicked") && !t.contains("RUST_BACKTRACE"), "panic: {t}");
}

/// Renders a rig of two cameras (`cam0/`, `cam1/`) of `views` views into `dir/set` and returns that folder.
pub fn render_rig(dir: &Path, views: usize, seed: u64, subsamples: u32) -> PathBuf {
    let set = dir.join("set");
    let (views, seed, subsamples) = (views.to_string(), seed.to_string(), subsamples.to_string());
    let s = set.to_str().unwrap();
    let o = rigcal(&[
        "synth",
        "-o",
        s,
        "--cameras",
        "2",
        "--views",
        &views,
        "--seed",
        &seed,
        "--subsamples",
        &subsamples,
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    set
}

/// A real data set: `$RIGCAL_DATA/SET` or `../shared/data/SET` beside the repository; `None` (with a notice on
/// stderr) when absent, so the tests that need it skip.
pub fn data_dir(set: &str) -> Option<PathBuf> {
    let root = std::env::var_os("RIGCAL_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data"));
    let dir = root.join(set);
    if dir.exists() {
        Some(dir)
    } else {
        eprintln!("SKIPPED: real data set {} not found (set RIGCAL_DATA or provide ../shared/data)", dir.display());
        None
    }
}

/// The Chromium binary, if there is one.
pub fn chromium() -> Option<&'static str> {
    ["chromium", "chromium-browser", "google-chrome"]
        .into_iter()
        .find(|b| Command::new(b).arg("--version").output().map(|o| o.status.success()).unwrap_or(false))
}

/// The `data-*` attributes of the page's `<body>` after load, as Chromium's DOM dump shows them.
pub fn body_after_load(browser: &str, page: &Path) -> String {
    let out = Command::new(browser)
        .args(["--headless", "--no-sandbox", "--disable-gpu", "--virtual-time-budget=5000", "--dump-dom"])
        .arg(format!("file://{}", page.display()))
        .output()
        .expect("chromium runs");
    let dom = String::from_utf8_lossy(&out.stdout).to_string();
    let start = dom.find("<body").unwrap_or_else(|| panic!("no <body> in the DOM dump: {dom:.300}"));
    let end = start + dom[start..].find('>').expect("body tag closes");
    dom[start..end].to_string()
}

pub fn attr(tag: &str, name: &str) -> Option<String> {
    let key = format!("{name}=\"");
    let i = tag.find(&key)? + key.len();
    Some(tag[i..i + tag[i..].find('"')?].to_string())
}

/// Checks that the page at `html` says it has `figures` figures and, in headless Chromium when there is one, that
/// every one of them drew and no script failed.
pub fn assert_page_draws(html: &Path, figures: usize, what: &str) {
    let page = std::fs::read_to_string(html).unwrap();
    let expected = attr(&page[page.find("<body").unwrap()..], "data-expected").unwrap();
    assert_eq!(expected, figures.to_string(), "{what}");
    let Some(browser) = chromium() else {
        eprintln!("notice: Chromium is not installed; the page was checked without a browser only");
        return;
    };
    let body = body_after_load(browser, html);
    assert_eq!(attr(&body, "data-drawn"), Some(figures.to_string()), "{body}");
    assert_eq!(attr(&body, "data-errors").as_deref(), Some("0"), "{body}");
}
