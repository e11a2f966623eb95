//! Helpers shared by the CLI tests: run the built `rigcal` binary, read what it printed, find the fixtures,
//! render a small rig.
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
