//! Named frames: the file's `transforms` (`{to, from, R, t, std?}`, each `to_from_from`) and its cameras'
//! `cam_from_rig` (the frame [`RIG_FRAME`] to the camera's own frame, named like the camera) form a graph whose
//! edges are rigid transforms. Any `a_from_b` is resolved by composing and inverting along the chain between the
//! two frames: [`super::CalibrationFile::transform`]`("base", "cam0")` is `base_from_cam0`, whatever mix of
//! `gripper_from_cam0`, `base_from_gripper` or their inverses the file holds.
//!
//! A pair of frames joined by no chain is an error naming the frames reachable from the start; joined by several
//! chains that disagree (by more than [`CHAIN_TOLERANCE`] radians or metres) it is ambiguous, an error naming the
//! chains; chains that agree give the shortest one.

use nalgebra::{Isometry3, Matrix3};
use serde::{Deserialize, Serialize};

use crate::error::{CalibFileError, ChainConflict};
use crate::transform::RigidFile;

/// The frame that every camera's `cam_from_rig` starts from.
pub const RIG_FRAME: &str = "rig";
/// Two chains between the same frames that differ by more than this (radians, metres) make a transform ambiguous.
pub const CHAIN_TOLERANCE: f64 = 1e-6;
/// A rotation matrix whose `R^T R` differs from the identity by more than this (largest entry) is refused.
pub const ORTHONORMAL_TOLERANCE: f64 = 1e-6;
/// Chains examined between two frames at most (the graphs of calibration files are small; a larger count means
/// a heavily redundant file, reported as ambiguous).
const MAX_CHAINS: usize = 64;

/// A named transform of the file: takes points of frame `from` into frame `to` (`to_from_from`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransformEntry {
    /// The output frame.
    pub to: String,
    /// The input frame.
    pub from: String,
    /// Rotation matrix, rows.
    #[serde(rename = "R")]
    pub r: [[f64; 3]; 3],
    /// Translation, metres.
    pub t: [f64; 3],
    /// Standard deviations, when estimated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub std: Option<TransformStd>,
}

/// Standard deviations of a transform: rotation about the output frame's axes (radians), translation (metres).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransformStd {
    /// About x, y, z, radians.
    pub rotation_rad: [f64; 3],
    /// Along x, y, z, metres.
    pub translation_m: [f64; 3],
}

impl TransformEntry {
    /// The entry `to_from_from` for a transform.
    pub fn new(to: &str, from: &str, to_from_from: &Isometry3<f64>, std: Option<TransformStd>) -> Self {
        let f = RigidFile::from(to_from_from);
        TransformEntry { to: to.to_string(), from: from.to_string(), r: f.r, t: f.t, std }
    }

    /// The transform (rotation re-orthonormalised: files carry rounded numbers).
    pub fn isometry(&self) -> Isometry3<f64> {
        RigidFile { r: self.r, t: self.t }.to_isometry()
    }

    /// Checks the names and numbers.
    pub(crate) fn check(&self) -> Result<(), CalibFileError> {
        let bad =
            |reason: String| CalibFileError::BadTransform { to: self.to.clone(), from: self.from.clone(), reason };
        if self.to.trim().is_empty() || self.from.trim().is_empty() {
            return Err(bad("a frame name is empty".into()));
        }
        if self.to == self.from {
            return Err(bad("a transform from a frame to itself".into()));
        }
        let stds = self.std.iter().flat_map(|s| s.rotation_rad.iter().chain(&s.translation_m));
        if !self.r.iter().flatten().chain(&self.t).chain(stds).all(|v| v.is_finite()) {
            return Err(bad("a number is not finite".into()));
        }
        let m = Matrix3::from_fn(|i, j| self.r[i][j]);
        let off = (m.transpose() * m - Matrix3::identity()).amax();
        if off > ORTHONORMAL_TOLERANCE || m.determinant() <= 0.0 {
            return Err(bad(format!(
                "R is not a rotation (R^T R differs from the identity by {off:.1e}, det {:.6})",
                m.determinant()
            )));
        }
        Ok(())
    }
}

/// An edge of the frame graph: `to_from_from`, and where it comes from (for messages).
#[derive(Clone, Debug)]
pub(crate) struct Edge {
    pub to: String,
    pub from: String,
    pub iso: Isometry3<f64>,
}

/// `to_from_from` along the chains of `edges` (see the module documentation).
pub(crate) fn resolve(edges: &[Edge], to: &str, from: &str) -> Result<Isometry3<f64>, CalibFileError> {
    let mut frames: Vec<&str> = edges.iter().flat_map(|e| [e.to.as_str(), e.from.as_str()]).collect();
    frames.sort_unstable();
    frames.dedup();
    for name in [to, from] {
        if !frames.contains(&name) {
            return Err(CalibFileError::UnknownFrame { name: name.to_string(), known: frames.join(", ") });
        }
    }
    if to == from {
        return Ok(Isometry3::identity());
    }
    // Every simple chain from `from` to `to`, depth first, each with its composed transform.
    let mut chains: Vec<(Vec<String>, Isometry3<f64>)> = Vec::new();
    let mut path = vec![from.to_string()];
    let mut used = vec![false; edges.len()];
    walk(edges, to, &mut path, &mut used, Isometry3::identity(), &mut chains);
    if chains.is_empty() {
        let mut reached = vec![from.to_string()];
        let mut i = 0;
        while i < reached.len() {
            for e in edges {
                for (a, b) in [(&e.from, &e.to), (&e.to, &e.from)] {
                    if *a == reached[i] && !reached.contains(b) {
                        reached.push(b.clone());
                    }
                }
            }
            i += 1;
        }
        reached.sort();
        return Err(CalibFileError::MissingChain { to: to.into(), from: from.into(), reachable: reached.join(", ") });
    }
    chains.sort_by_key(|c| c.0.len());
    let (best_path, best) = &chains[0];
    for (p, c) in &chains[1..] {
        let d = best.inverse() * c;
        let (rot, tr) = (d.rotation.angle(), d.translation.vector.norm());
        if rot > CHAIN_TOLERANCE || tr > CHAIN_TOLERANCE || chains.len() >= MAX_CHAINS {
            return Err(CalibFileError::AmbiguousChain(Box::new(ChainConflict {
                to: to.into(),
                from: from.into(),
                first: best_path.join(" <- "),
                second: p.join(" <- "),
                rotation_rad: rot,
                translation_m: tr,
            })));
        }
    }
    Ok(*best)
}

/// Extends `path` (frames from the start, the last one current) along unused edges; `acc` is
/// `current_from_start`.
fn walk(
    edges: &[Edge],
    to: &str,
    path: &mut Vec<String>,
    used: &mut [bool],
    acc: Isometry3<f64>,
    chains: &mut Vec<(Vec<String>, Isometry3<f64>)>,
) {
    if chains.len() >= MAX_CHAINS {
        return;
    }
    let current = path.last().cloned().unwrap_or_default();
    if current == to {
        let mut shown = path.clone();
        shown.reverse();
        chains.push((shown, acc));
        return;
    }
    for (k, e) in edges.iter().enumerate() {
        if used[k] {
            continue;
        }
        // Along the edge (from -> to) or against it.
        let step = if e.from == current {
            Some((e.to.clone(), e.iso))
        } else if e.to == current {
            Some((e.from.clone(), e.iso.inverse()))
        } else {
            None
        };
        let Some((next, next_from_current)) = step else { continue };
        if path.contains(&next) {
            continue;
        }
        used[k] = true;
        path.push(next);
        walk(edges, to, path, used, next_from_current * acc, chains);
        path.pop();
        used[k] = false;
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    use super::*;

    fn iso(rx: f64, ry: f64, rz: f64, t: [f64; 3]) -> Isometry3<f64> {
        Isometry3::from_parts(Translation3::new(t[0], t[1], t[2]), UnitQuaternion::from_euler_angles(rx, ry, rz))
    }

    fn edge(to: &str, from: &str, i: Isometry3<f64>) -> Edge {
        Edge { to: to.into(), from: from.into(), iso: i }
    }

    #[test]
    fn chains_compose_and_invert() {
        let gripper_from_cam0 = iso(0.1, -0.2, 1.4, [0.01, -0.1, -0.08]);
        let base_from_gripper = iso(-0.4, 0.3, 0.2, [0.5, 0.1, 0.9]);
        let cam1_from_rig = iso(0.0, 0.05, 0.0, [-0.1, 0.0, 0.0]);
        let edges = vec![
            edge("gripper", "cam0", gripper_from_cam0),
            // Written the other way round in the file: gripper_from_base.
            edge("gripper", "base", base_from_gripper.inverse()),
            edge("cam0", "rig", Isometry3::identity()),
            edge("cam1", "rig", cam1_from_rig),
        ];
        let close = |a: &Isometry3<f64>, b: &Isometry3<f64>| {
            (a.inverse() * b)
                .to_homogeneous()
                .iter()
                .zip(Isometry3::<f64>::identity().to_homogeneous().iter())
                .all(|(x, y)| (x - y).abs() < 1e-12)
        };
        let base_from_cam0 = base_from_gripper * gripper_from_cam0;
        assert!(close(&resolve(&edges, "base", "cam0").unwrap(), &base_from_cam0));
        assert!(close(&resolve(&edges, "cam0", "base").unwrap(), &base_from_cam0.inverse()));
        // base_from_cam1 = base_from_cam0 * cam0_from_rig * rig_from_cam1
        let base_from_cam1 = base_from_cam0 * cam1_from_rig.inverse();
        assert!(close(&resolve(&edges, "base", "cam1").unwrap(), &base_from_cam1));
        assert!(close(&resolve(&edges, "base", "base").unwrap(), &Isometry3::identity()));
        let p = Vector3::new(0.3, -0.2, 1.0);
        let r = resolve(&edges, "cam1", "gripper").unwrap();
        assert!(
            (r * nalgebra::Point3::from(p) - cam1_from_rig * gripper_from_cam0.inverse() * nalgebra::Point3::from(p))
                .norm()
                < 1e-12
        );
    }

    #[test]
    fn missing_unknown_and_ambiguous_chains_are_errors() {
        let a = iso(0.1, 0.2, 0.3, [1.0, 2.0, 3.0]);
        let mut edges = vec![edge("b", "a", a), edge("d", "c", a)];
        match resolve(&edges, "d", "a") {
            Err(CalibFileError::MissingChain { reachable, .. }) => assert_eq!(reachable, "a, b"),
            other => panic!("{other:?}"),
        }
        assert!(matches!(resolve(&edges, "z", "a"), Err(CalibFileError::UnknownFrame { .. })));
        // A second chain that agrees is fine; one that disagrees makes the transform ambiguous.
        edges.push(edge("c", "b", Isometry3::identity()));
        edges.push(edge("c", "a", a));
        assert!(resolve(&edges, "d", "a").is_ok());
        edges.push(edge("d", "a", iso(0.0, 0.0, 0.0, [0.0, 0.0, 0.0])));
        match resolve(&edges, "d", "a") {
            Err(e @ CalibFileError::AmbiguousChain(_)) => {
                assert!(e.to_string().contains("d <- a"), "{e}");
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn entries_are_checked() {
        let ok = TransformEntry::new("gripper", "cam0", &iso(0.1, 0.2, 0.3, [0.0, 0.0, 0.1]), None);
        assert!(ok.check().is_ok());
        let mut bad = ok.clone();
        bad.r[0][0] *= 1.1;
        assert!(matches!(bad.check(), Err(CalibFileError::BadTransform { .. })));
        let mut bad = ok.clone();
        bad.t[1] = f64::NAN;
        assert!(bad.check().is_err());
        let mut bad = ok.clone();
        bad.from = "gripper".into();
        assert!(bad.check().is_err());
        let mut mirror = ok;
        mirror.r = [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        assert!(mirror.check().is_err());
    }
}
