//! Writes the synthetic hand-eye trials of issue 10 (`rigcal::synth::handeye`) for `bench/handeye_vs_opencv.py`.
//!
//! ```text
//! cargo run --release --example handeye_synth -- --out DIR [--trials 20] [--views 20] [--rot-noise-deg 0.5]
//!     [--trans-noise-m 0.002] [--pixel-noise-px 0.5] [--seed 2026]
//! ```
//!
//! For each setup (`eye-in-hand`, `eye-to-hand`) and trial `t` (seed `rng::derive_seed(SEED, [setup, t])`):
//! - `DIR/<setup>/trial_<tt>/`: the poses-only set.
//!   - `robot_poses.txt`: one row-major 4x4 `base_from_gripper` per line, tab-separated, metres (the form of
//!     `kuka_2/RobotPosesVec.txt`).
//!   - `target_poses.csv`: `frame_id,tx,ty,tz,qx,qy,qz,qw`, the measured `cam_from_board` of each view (frame ids
//!     `view_00`, ...; unit quaternion, Hamilton, scalar last; metres).
//!   - `truth.json`: `setup`, `x_name` / `z_name` (`gripper_from_cam` / `base_from_board` eye-in-hand,
//!     `base_from_cam` / `gripper_from_board` eye-to-hand), `x`, `z` and `cam_from_board_true[]` as `{R: rows, t}`,
//!     `views`, `seed`, `rot_noise_deg`, `trans_noise_m`.
//! - `DIR/<setup>/trial_<tt>/corners/`: the same trial seen through a camera (same `X`, `Z`; views whose corners
//!   leave the image drawn again): `robot_poses.txt`, `corners.csv` (`frame_id,corner_id,u,v`, pixels, noisy),
//!   `camera.json` (`model`, `param_names`, `params`, `width`, `height`), `board.json` (`cols`, `rows`, `square`)
//!   and `truth.json` (as above plus `pixel_noise_px` and `redrawn`). Its `target_poses.csv` is written by
//!   `bench/handeye_vs_opencv.py` (OpenCV's `solvePnP` on the corners), so that every solver uses the same poses.
//! - `DIR/manifest.json`: the settings and the folders.
//!
//! Numbers are written in Rust's shortest round-trip form, so reading them back gives the same `f64`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use nalgebra::{Rotation3, UnitQuaternion};
use rigcal::rng::derive_seed;
use rigcal::synth::handeye::{
    generate, generate_with_corners, HandEyeCornerConfig, HandEyeSynthConfig, HandEyeSynthSet, SynthSetup,
};
use rigcal::transform::Transform;
use serde_json::{json, Value};

struct Args {
    out: PathBuf,
    trials: usize,
    views: usize,
    rot_noise_deg: f64,
    trans_noise_m: f64,
    pixel_noise_px: f64,
    seed: u64,
}

const USAGE: &str = "usage: handeye_synth --out DIR [--trials 20] [--views 20] [--rot-noise-deg 0.5] \
                     [--trans-noise-m 0.002] [--pixel-noise-px 0.5] [--seed 2026]";

fn parse_args() -> Result<Args, String> {
    let mut a = Args {
        out: PathBuf::new(),
        trials: 20,
        views: 20,
        rot_noise_deg: 0.5,
        trans_noise_m: 0.002,
        pixel_noise_px: 0.5,
        seed: 2026,
    };
    let mut out = None;
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        if flag == "-h" || flag == "--help" {
            println!("{USAGE}");
            std::process::exit(0);
        }
        let value = it.next().ok_or_else(|| format!("{flag} needs a value\n{USAGE}"))?;
        let num = |v: &str| v.parse::<f64>().map_err(|_| format!("{flag}: '{v}' is not a number"));
        let int = |v: &str| v.parse::<u64>().map_err(|_| format!("{flag}: '{v}' is not a whole number"));
        match flag.as_str() {
            "--out" => out = Some(PathBuf::from(value)),
            "--trials" => a.trials = int(&value)? as usize,
            "--views" => a.views = int(&value)? as usize,
            "--rot-noise-deg" => a.rot_noise_deg = num(&value)?,
            "--trans-noise-m" => a.trans_noise_m = num(&value)?,
            "--pixel-noise-px" => a.pixel_noise_px = num(&value)?,
            "--seed" => a.seed = int(&value)?,
            _ => return Err(format!("unknown flag {flag}\n{USAGE}")),
        }
    }
    a.out = out.ok_or_else(|| format!("--out DIR is required\n{USAGE}"))?;
    if a.trials == 0 || a.trials > 10_000 {
        return Err(format!("--trials {}: between 1 and 10000", a.trials));
    }
    Ok(a)
}

fn rigid(t: &Transform) -> Value {
    let r: Vec<Vec<f64>> = (0..3).map(|i| (0..3).map(|j| t.rot[(i, j)]).collect()).collect();
    json!({"R": r, "t": [t.t.x, t.t.y, t.t.z]})
}

fn write(path: &Path, text: &str) -> Result<(), String> {
    std::fs::write(path, text).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

fn robot_poses(set: &HandEyeSynthSet) -> String {
    let mut s = String::new();
    for g in &set.base_from_gripper {
        let mut row = Vec::with_capacity(16);
        for i in 0..3 {
            for j in 0..3 {
                row.push(format!("{}", g.rot[(i, j)]));
            }
            row.push(format!("{}", g.t[i]));
        }
        row.extend(["0", "0", "0", "1"].map(String::from));
        let _ = writeln!(s, "{}", row.join("\t"));
    }
    s
}

fn target_poses(poses: &[Transform]) -> String {
    let mut s = String::from("frame_id,tx,ty,tz,qx,qy,qz,qw\n");
    for (v, c) in poses.iter().enumerate() {
        let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(c.rot));
        let (qv, qw) = (q.imag(), q.w);
        let _ = writeln!(s, "view_{v:02},{},{},{},{},{},{},{}", c.t.x, c.t.y, c.t.z, qv.x, qv.y, qv.z, qw);
    }
    s
}

fn truth(set: &HandEyeSynthSet, cfg: &HandEyeSynthConfig) -> Value {
    let (x_name, z_name) = match set.setup {
        SynthSetup::EyeInHand => ("gripper_from_cam", "base_from_board"),
        SynthSetup::EyeToHand => ("base_from_cam", "gripper_from_board"),
    };
    json!({
        "setup": set.setup.name(),
        "x_name": x_name,
        "z_name": z_name,
        "x": rigid(&set.x),
        "z": rigid(&set.z),
        "views": set.base_from_gripper.len(),
        "seed": cfg.seed,
        "rot_noise_deg": cfg.rot_noise_deg,
        "trans_noise_m": cfg.trans_noise_m,
        "cam_from_board_true": set.cam_from_board_true.iter().map(rigid).collect::<Vec<_>>(),
    })
}

fn pretty(v: &Value) -> String {
    serde_json::to_string_pretty(v).unwrap_or_default() + "\n"
}

fn run(a: &Args) -> Result<(), String> {
    let mut folders = Vec::new();
    for (label, setup) in [(1u64, SynthSetup::EyeInHand), (2, SynthSetup::EyeToHand)] {
        for t in 0..a.trials {
            let cfg = HandEyeSynthConfig {
                setup,
                views: a.views,
                rot_noise_deg: a.rot_noise_deg,
                trans_noise_m: a.trans_noise_m,
                seed: derive_seed(a.seed, &[label, t as u64]),
            };
            let dir = a.out.join(setup.name()).join(format!("trial_{t:02}"));
            let cdir = dir.join("corners");
            std::fs::create_dir_all(&cdir).map_err(|e| format!("cannot create {}: {e}", cdir.display()))?;
            let set = generate(&cfg).map_err(|e| e.to_string())?;
            write(&dir.join("robot_poses.txt"), &robot_poses(&set))?;
            write(&dir.join("target_poses.csv"), &target_poses(&set.cam_from_board))?;
            write(&dir.join("truth.json"), &pretty(&truth(&set, &cfg)))?;

            let cc = HandEyeCornerConfig { pixel_noise_px: a.pixel_noise_px, ..HandEyeCornerConfig::default() };
            let cs = generate_with_corners(&cfg, &cc).map_err(|e| e.to_string())?;
            write(&cdir.join("robot_poses.txt"), &robot_poses(&cs.set))?;
            let mut corners = String::from("frame_id,corner_id,u,v\n");
            for (v, view) in cs.corners.iter().enumerate() {
                for (k, px) in view.iter().enumerate() {
                    let _ = writeln!(corners, "view_{v:02},{k},{},{}", px.x, px.y);
                }
            }
            write(&cdir.join("corners.csv"), &corners)?;
            let cam = &cs.camera;
            let camera = json!({"model": cam.model.name(), "param_names": cam.model.param_names(),
                "params": cam.params, "width": cam.width, "height": cam.height});
            write(&cdir.join("camera.json"), &pretty(&camera))?;
            let board = json!({"cols": cs.board.cols, "rows": cs.board.rows, "square": cs.board.square});
            write(&cdir.join("board.json"), &pretty(&board))?;
            let mut tr = truth(&cs.set, &cfg);
            tr["pixel_noise_px"] = json!(a.pixel_noise_px);
            tr["redrawn"] = json!(cs.redrawn);
            tr["target_poses"] = json!(
                "target_poses.csv is written by bench/handeye_vs_opencv.py: OpenCV solvePnP \
                                        (SOLVEPNP_ITERATIVE) on corners.csv with camera.json's intrinsics"
            );
            write(&cdir.join("truth.json"), &pretty(&tr))?;
            folders.push(dir.strip_prefix(&a.out).unwrap_or(&dir).display().to_string());
        }
    }
    let manifest = json!({
        "generator": "rigcal::synth::handeye (examples/handeye_synth.rs)",
        "trials": a.trials, "views": a.views, "rot_noise_deg": a.rot_noise_deg, "trans_noise_m": a.trans_noise_m,
        "pixel_noise_px": a.pixel_noise_px, "seed": a.seed, "folders": folders,
    });
    write(&a.out.join("manifest.json"), &pretty(&manifest))?;
    println!("wrote {} trials per setup ({} views each) under {}", a.trials, a.views, a.out.display());
    Ok(())
}

fn main() {
    let result = parse_args().and_then(|a| run(&a));
    if let Err(e) = result {
        eprintln!("handeye_synth: {e}");
        std::process::exit(2);
    }
}
