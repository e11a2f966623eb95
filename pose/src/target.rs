//! Target files: YAML with a `type` and lengths in metres (`docs/pose.md`).
//!
//! ```yaml
//! type: two-circles
//! big_radius: 0.30     # metres
//! small_radius: 0.15
//! spacing: 0.80        # between the circles' centres
//! ```
//!
//! ```yaml
//! type: led-ring
//! radius: 0.17            # the circle the rotor-tip LEDs trace, metres
//! tail_led: [0.20, 0.0, -0.10]  # the tail LED in the target frame, metres
//! ```
//!
//! `two-circles` (seed 000) and `led-ring` (seed 003) are implemented; `coded-target` (seed 001) is refused with
//! an error that says so.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{PoseError, Result};

/// Largest target file read, bytes.
pub const MAX_TARGET_BYTES: u64 = 1 << 20;

/// Seed 000's target: two coplanar circles of different radii. Its frame: origin at the big circle's centre,
/// `x` towards the small circle's centre, `z` along the plane's normal away from the side the camera sees,
/// `y = z x x`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TwoCirclesTarget {
    /// Radius of the big circle, metres.
    pub big_radius: f64,
    /// Radius of the small circle, metres.
    pub small_radius: f64,
    /// Distance between the centres, metres.
    pub spacing: f64,
}

impl TwoCirclesTarget {
    /// The reasons it is not a valid target: radii and spacing positive and finite, the small radius below the
    /// big one, the circles apart.
    pub fn check(&self) -> std::result::Result<(), String> {
        for (name, v) in
            [("big_radius", self.big_radius), ("small_radius", self.small_radius), ("spacing", self.spacing)]
        {
            if !(v > 0.0 && v.is_finite()) {
                return Err(format!("{name} = {v}: must be a positive length in metres"));
            }
        }
        if self.small_radius >= self.big_radius {
            return Err(format!(
                "small_radius = {} must be smaller than big_radius = {}",
                self.small_radius, self.big_radius
            ));
        }
        if self.spacing <= self.big_radius + self.small_radius {
            return Err(format!(
                "spacing = {} must exceed big_radius + small_radius = {} (the circles must not overlap)",
                self.spacing,
                self.big_radius + self.small_radius
            ));
        }
        Ok(())
    }
}

/// Seed 003's target: LEDs at the rotor-blade tips trace a circle during one exposure, and a tail LED off it.
/// Its frame: origin at the LED circle's centre, `z` along the circle's normal away from the side the camera
/// sees, `x` towards the tail LED's projection on the plane, `y = z x x`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LedRingTarget {
    /// Radius of the LED circle, metres.
    pub radius: f64,
    /// The tail LED in the target frame, metres (its `y` is 0 by the frame's definition, its `x` positive).
    pub tail_led: [f64; 3],
}

impl LedRingTarget {
    /// The reasons it is not a valid target: a positive finite radius, a finite tail LED on `+x` off the circle's
    /// centre.
    pub fn check(&self) -> std::result::Result<(), String> {
        if !(self.radius > 0.0 && self.radius.is_finite()) {
            return Err(format!("radius = {}: must be a positive length in metres", self.radius));
        }
        if !self.tail_led.iter().all(|v| v.is_finite()) || !(self.tail_led[0] > 0.0) {
            return Err(format!("tail_led = {:?}: must be finite with x > 0 (x points to the tail)", self.tail_led));
        }
        if self.tail_led[1] != 0.0 {
            return Err(format!("tail_led = {:?}: y must be 0 (x points to the tail)", self.tail_led));
        }
        Ok(())
    }
}

/// A target file's content.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case")]
pub enum Target {
    /// Seed 000's two circles.
    TwoCircles(TwoCirclesTarget),
    /// Seed 003's LED ring and tail LED.
    LedRing(LedRingTarget),
}

/// Reads and checks a target file; every error names the file.
pub fn load_target(path: &Path) -> Result<Target> {
    let bad = |message: String| PoseError::Target { path: path.to_path_buf(), message };
    let bytes = match rigcal::fsutil::read_bounded(path, MAX_TARGET_BYTES)? {
        Ok(b) => b,
        Err(size) => return Err(bad(format!("{size} bytes, more than the {MAX_TARGET_BYTES} a target file may have"))),
    };
    let text = String::from_utf8(bytes).map_err(|_| bad("not UTF-8 text".into()))?;
    parse_target(&text).map_err(bad)
}

/// Parses and checks a target's YAML text.
pub fn parse_target(text: &str) -> std::result::Result<Target, String> {
    let value: serde_json::Value = serde_saphyr::from_str(text).map_err(|e| e.to_string())?;
    let kind = value.get("type").and_then(|t| t.as_str()).ok_or("no `type` (two-circles, led-ring)")?;
    match kind {
        "two-circles" | "led-ring" => {}
        "coded-target" => {
            return Err(format!("type {kind}: not implemented yet (two-circles and led-ring are)"));
        }
        other => return Err(format!("unknown type {other:?} (known: two-circles, led-ring)")),
    }
    let target: Target = serde_json::from_value(value).map_err(|e| e.to_string())?;
    match &target {
        Target::TwoCircles(t) => t.check()?,
        Target::LedRing(t) => t.check()?,
    }
    Ok(target)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fixture_parses_and_bad_targets_are_refused() {
        let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/targets/two-circles.yaml");
        let Target::TwoCircles(t) = load_target(&fixture).unwrap() else { panic!("not two-circles") };
        assert_eq!((t.big_radius, t.small_radius, t.spacing), (0.30, 0.15, 0.80));
        let negative = "type: two-circles\nbig_radius: -0.3\nsmall_radius: 0.15\nspacing: 0.8\n";
        assert!(parse_target(negative).unwrap_err().contains("big_radius = -0.3"));
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("neg.yaml");
        std::fs::write(&path, negative).unwrap();
        let e = load_target(&path).unwrap_err().to_string();
        assert!(e.contains("neg.yaml") && e.contains("big_radius"), "{e}");
        assert!(parse_target("type: coded-target\nouter_radius: 0.14\n").unwrap_err().contains("not implemented"));
        let ring = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/targets/led-ring.yaml");
        let Target::LedRing(r) = load_target(&ring).unwrap() else { panic!("not led-ring") };
        assert_eq!((r.radius, r.tail_led), (0.17, [0.20, 0.0, -0.10]));
        assert!(parse_target("type: led-ring\nradius: -0.17\ntail_led: [0.2, 0, -0.1]\n")
            .unwrap_err()
            .contains("radius"));
        assert!(parse_target("type: led-ring\nradius: 0.17\ntail_led: [-0.2, 0, -0.1]\n").is_err());
        assert!(parse_target("type: led-ring\nradius: 0.17\n").is_err());
        assert!(parse_target("type: two-circles\nbig_radius: 0.3\nsmall_radius: 0.15\n").is_err());
        assert!(parse_target("type: two-circles\nbig_radius: 0.3\nsmall_radius: 0.15\nspacing: 0.8\nx: 1\n").is_err());
        assert!(parse_target("type: two-circles\nbig_radius: 0.1\nsmall_radius: 0.15\nspacing: 0.8\n").is_err());
        assert!(parse_target("big_radius: 0.1\n").unwrap_err().contains("type"));
        assert!(load_target(&dir.path().join("missing.yaml")).unwrap_err().to_string().contains("missing.yaml"));
    }
}
