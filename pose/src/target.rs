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
//! ```yaml
//! type: coded-target
//! outer_radius: 0.14   # the black disc, metres
//! inner_radius: 0.07   # the concentric white disc
//! code_radius: 0.105   # the circle the code dots' centres lie on
//! dot_radius: 0.015    # the white code dots
//! code: [1, 0, 1, 1, 0, 0, 1, 0, 0, 0]  # one per slot, counter-clockwise from +x as the camera sees it
//! ```
//!
//! All three are implemented: `two-circles` (seed 000), `led-ring` (seed 003) and `coded-target` (seed 001).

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

/// Seed 001's coded concentric target: a black disc with a concentric white inner disc, and white code dots
/// centred on a circle between the two. Its frame: origin at the centre, `z` along the normal away from the side
/// the camera sees, `x` towards code slot 0, `y = z x x`. The `n` slots are equally spaced counter-clockwise from
/// `+x` **as the camera sees the target** (looking along `+z`, from `+x` towards `-y`): slot `k` is centred at
/// `code_radius (cos a_k, -sin a_k)`, `a_k = 2 pi k / n` ([`CodedTarget::slot_centre`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CodedTarget {
    /// Radius of the black disc, metres.
    pub outer_radius: f64,
    /// Radius of the concentric white disc, metres.
    pub inner_radius: f64,
    /// Radius of the circle the code dots' centres lie on, metres.
    pub code_radius: f64,
    /// Radius of each code dot, metres.
    pub dot_radius: f64,
    /// One entry per slot: 1 a white dot, 0 none.
    pub code: Vec<u8>,
}

impl CodedTarget {
    /// The centre of slot `k` in the target frame, metres (counter-clockwise from `+x` as the camera sees it).
    pub fn slot_centre(&self, k: usize) -> [f64; 2] {
        let a = std::f64::consts::TAU * k as f64 / self.code.len() as f64;
        [self.code_radius * a.cos(), -self.code_radius * a.sin()]
    }

    /// The slots that hold a dot.
    pub fn dots(&self) -> impl Iterator<Item = usize> + '_ {
        self.code.iter().enumerate().filter(|(_, &b)| b == 1).map(|(k, _)| k)
    }

    /// The reasons it is not a valid target: positive finite radii, the inner disc smaller than the outer, the
    /// dots inside the black ring between them and apart from each other, a code of 0s and 1s with at least one
    /// dot and one gap, not the same after a rotation by a whole number of slots (the roll would be ambiguous).
    pub fn check(&self) -> std::result::Result<(), String> {
        for (name, v) in [
            ("outer_radius", self.outer_radius),
            ("inner_radius", self.inner_radius),
            ("code_radius", self.code_radius),
            ("dot_radius", self.dot_radius),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(format!("{name} = {v}: must be a positive length in metres"));
            }
        }
        if self.inner_radius >= self.outer_radius {
            return Err(format!(
                "inner_radius = {} must be smaller than outer_radius = {}",
                self.inner_radius, self.outer_radius
            ));
        }
        if !(self.code_radius > self.inner_radius && self.code_radius < self.outer_radius) {
            return Err(format!(
                "code_radius = {} must lie between inner_radius = {} and outer_radius = {} (the code ring is on the black ring)",
                self.code_radius, self.inner_radius, self.outer_radius
            ));
        }
        if self.code_radius - self.dot_radius <= self.inner_radius
            || self.code_radius + self.dot_radius >= self.outer_radius
        {
            return Err(format!(
                "dot_radius = {} does not fit on the black ring: code_radius +- dot_radius must lie strictly between inner_radius = {} and outer_radius = {}",
                self.dot_radius, self.inner_radius, self.outer_radius
            ));
        }
        let n = self.code.len();
        if n == 0 {
            return Err("code is empty: one 0 or 1 per slot".into());
        }
        if let Some(b) = self.code.iter().find(|&&b| b > 1) {
            return Err(format!("code holds {b}: each slot is 0 (no dot) or 1 (a white dot)"));
        }
        if !self.code.contains(&1) || !self.code.contains(&0) {
            return Err(format!("code {:?}: needs at least one dot (1) and one gap (0) to give the roll", self.code));
        }
        let chord = 2.0 * self.code_radius * (std::f64::consts::PI / n as f64).sin();
        if chord <= 2.0 * self.dot_radius {
            return Err(format!(
                "{n} slots of dot_radius = {} overlap on code_radius = {} (neighbouring centres {chord:.4} m apart)",
                self.dot_radius, self.code_radius
            ));
        }
        if let Some(s) = (1..n).find(|&s| (0..n).all(|k| self.code[k] == self.code[(k + s) % n])) {
            return Err(format!(
                "code {:?} is the same after a rotation by {s} slot(s): the roll would be ambiguous",
                self.code
            ));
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
    /// Seed 001's coded concentric target.
    CodedTarget(CodedTarget),
}

impl Target {
    /// The type's name in target files and in `rigcal pose <type>`.
    pub fn kind(&self) -> &'static str {
        match self {
            Target::TwoCircles(_) => "two-circles",
            Target::LedRing(_) => "led-ring",
            Target::CodedTarget(_) => "coded-target",
        }
    }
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
    let kind = value.get("type").and_then(|t| t.as_str()).ok_or("no `type` (coded-target, two-circles, led-ring)")?;
    match kind {
        "two-circles" | "led-ring" | "coded-target" => {}
        other => return Err(format!("unknown type {other:?} (known: coded-target, two-circles, led-ring)")),
    }
    let target: Target = serde_json::from_value(value).map_err(|e| e.to_string())?;
    match &target {
        Target::TwoCircles(t) => t.check()?,
        Target::LedRing(t) => t.check()?,
        Target::CodedTarget(t) => t.check()?,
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
        assert!(parse_target("type: coded-target\nouter_radius: 0.14\n").is_err());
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

    #[test]
    fn the_coded_fixture_parses_and_bad_coded_targets_are_refused() {
        let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/targets/coded-target.yaml");
        let Target::CodedTarget(t) = load_target(&fixture).unwrap() else { panic!("not coded-target") };
        assert_eq!((t.outer_radius, t.inner_radius, t.code_radius), (0.14, 0.07, 0.105));
        assert!(t.code.len() >= 8 && t.check().is_ok());
        // Slot 0 on +x, slot 1 counter-clockwise as the camera sees it (towards -y).
        let (s0, s1) = (t.slot_centre(0), t.slot_centre(1));
        assert!((s0[0] - 0.105).abs() < 1e-12 && s0[1].abs() < 1e-12);
        assert!(s1[1] < 0.0 && s1[0] > 0.0);
        let yaml = |outer: &str, inner: &str, code_r: &str, dot: &str, code: &str| {
            format!("type: coded-target\nouter_radius: {outer}\ninner_radius: {inner}\ncode_radius: {code_r}\ndot_radius: {dot}\ncode: {code}\n")
        };
        let good = "[1, 0, 1, 1, 0, 0, 1, 0]";
        assert!(parse_target(&yaml("0.14", "0.07", "0.105", "0.015", good)).is_ok());
        for (case, text, needle) in [
            ("negative", yaml("-0.14", "0.07", "0.105", "0.015", good), "outer_radius = -0.14"),
            ("zero dot", yaml("0.14", "0.07", "0.105", "0", good), "dot_radius = 0"),
            ("inner >= outer", yaml("0.14", "0.14", "0.105", "0.015", good), "inner_radius = 0.14 must be smaller"),
            ("code ring outside", yaml("0.14", "0.07", "0.15", "0.015", good), "code_radius = 0.15 must lie between"),
            ("code ring inside", yaml("0.14", "0.07", "0.05", "0.015", good), "code_radius = 0.05 must lie between"),
            ("dot too big", yaml("0.14", "0.07", "0.105", "0.04", good), "does not fit"),
            ("dots overlap", yaml("0.14", "0.07", "0.105", "0.03", "[1, 0, 1, 1, 0, 0, 1, 0, 0, 0, 1, 0]"), "overlap"),
            ("empty code", yaml("0.14", "0.07", "0.105", "0.015", "[]"), "empty"),
            ("not a bit", yaml("0.14", "0.07", "0.105", "0.015", "[1, 0, 2, 0]"), "holds 2"),
            ("no dot", yaml("0.14", "0.07", "0.105", "0.015", "[0, 0, 0, 0]"), "at least one dot"),
            ("symmetric", yaml("0.14", "0.07", "0.105", "0.015", "[1, 0, 0, 1, 0, 0]"), "rotation by 3"),
        ] {
            let e = parse_target(&text).unwrap_err();
            assert!(e.contains(needle), "{case}: {e}");
        }
        assert!(parse_target("type: coded-target\nouter_radius: 0.14\ninner_radius: 0.07\ncode_radius: 0.105\ndot_radius: 0.015\ncode: [1, 0]\nextra: 1\n").is_err());
    }
}
