//! Seed 002's trackers (sections 4.2 and 4.3) and the frame-by-frame pipe estimator.
//!
//! - Edge trackers ([`AlphaBeta`]): each contour line of each camera, in Hessian normal form `(theta, rho)` on
//!   normalised coordinates, is tracked by an alpha-beta filter (alpha 0.5, beta 0.1, the paper's rates). A
//!   measured line is matched to its tracker (the assignment of the two borders with the smaller innovation);
//!   one outside the gate (`edge_gate`) is rejected and the prediction used; a tracker coasts on its prediction
//!   for at most `max_coast` frames without a measurement, then is dropped. The pose is computed from the
//!   measured lines the trackers took and the predictions of the others (the filters' smoothed states would
//!   lag a line that moves faster as the vehicle closes in: they gate, they do not smooth). When every measured
//!   line of a frame is outside its gate the view has jumped: the filters start again from the measurements.
//! - The pose tracker ([`PoseTracker`], eq. 8 as the issue corrects it): the prediction `s_bar` is the previous
//!   pose moved by the vehicle's motion (`cam_now_from_cam_before`, when given; else the tracker's own last
//!   displacement: constant velocity); a measurement farther than `gate_m` (1 m) or `gate_rad` (30 degrees)
//!   from it is rejected and `s = s_bar`; else `s_r = (1 - alpha) s_bar_r + alpha z_r` and
//!   `s_q = Slerp(s_bar_q, z_q, alpha)`. An axis-only measurement's position is the prediction's projection on
//!   the measured axis (without the vehicle's motion, the constant velocity's part along the axis then decays by
//!   0.7 a frame: unobserved, it would drift without bound). The pipe's end-to-end symmetry is resolved by taking the measured frame (or the frame
//!   turned half a turn about `z`) nearest the prediction. The tracker locks on a measurement with an end that
//!   agrees (within the gates, after the vehicle's motion) with the previous such measurement, so one wrong
//!   measurement cannot start a track; after `max_rejections` rejections in a row it locks again the same way.

use std::time::Instant;

use nalgebra::{Isometry3, Translation3, Vector3};
use rigcal::imageio::GreyImage;

use crate::pipe::{detect, measure, nearest_sign, ImageLine, PipeFrame, PipeOptions, RigCamera, ViewLines};

/// An alpha-beta filter on a line's Hessian normal form `(theta, rho)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AlphaBeta {
    /// State `(theta, rho)`.
    pub x: [f64; 2],
    /// Its rate, per second.
    pub v: [f64; 2],
    /// Frames in a row without an accepted measurement.
    pub misses: u32,
}

/// The rates and gates of the trackers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackOptions {
    /// Frames per second (the trackers' time step is its inverse).
    pub fps: f64,
    /// The edge filters' state update rate (the paper: 0.5).
    pub edge_alpha: f64,
    /// Their rate update rate (the paper: 0.1).
    pub edge_beta: f64,
    /// The edge gate: largest innovation in `theta` (radians) and `rho` (normalised units).
    pub edge_gate: [f64; 2],
    /// Frames an edge tracker coasts without a measurement.
    pub max_coast: u32,
    /// The pose tracker's innovation coefficient alpha.
    pub pose_alpha: f64,
    /// The position gate, metres (the paper: 1 m).
    pub gate_m: f64,
    /// The angle gate, radians (the paper: 30 degrees).
    pub gate_rad: f64,
    /// Rejections in a row after which the tracker locks again.
    pub max_rejections: u32,
}

impl TrackOptions {
    /// The paper's values at `fps` frames per second.
    pub fn seed002(fps: f64) -> Self {
        TrackOptions {
            fps,
            edge_alpha: 0.5,
            edge_beta: 0.1,
            edge_gate: [2f64.to_radians(), 0.01],
            max_coast: 5,
            pose_alpha: 0.5,
            gate_m: 1.0,
            gate_rad: 30f64.to_radians(),
            max_rejections: 10,
        }
    }
}

fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let a = a.rem_euclid(t);
    if a > std::f64::consts::PI {
        a - t
    } else {
        a
    }
}

impl AlphaBeta {
    /// A filter at `z`, at rest.
    pub fn new(z: [f64; 2]) -> Self {
        AlphaBeta { x: z, v: [0.0; 2], misses: 0 }
    }

    /// The state predicted `dt` seconds on.
    pub fn predict(&self, dt: f64) -> [f64; 2] {
        [wrap(self.x[0] + self.v[0] * dt), self.x[1] + self.v[1] * dt]
    }

    /// The innovation of `z` against the prediction.
    pub fn innovation(&self, z: [f64; 2], dt: f64) -> [f64; 2] {
        let p = self.predict(dt);
        [wrap(z[0] - p[0]), z[1] - p[1]]
    }

    /// One step: `z` taken when inside `gate` (returns whether it was), else the prediction kept.
    pub fn step(&mut self, z: Option<[f64; 2]>, dt: f64, opts: &TrackOptions) -> bool {
        let p = self.predict(dt);
        let r = z.map(|z| self.innovation(z, dt));
        match r {
            Some(r) if r[0].abs() <= opts.edge_gate[0] && r[1].abs() <= opts.edge_gate[1] => {
                self.x = [wrap(p[0] + opts.edge_alpha * r[0]), p[1] + opts.edge_alpha * r[1]];
                for (v, r) in self.v.iter_mut().zip(r) {
                    *v += opts.edge_beta / dt * r;
                }
                self.misses = 0;
                true
            }
            _ => {
                self.x = p;
                self.misses += 1;
                false
            }
        }
    }
}

/// The pose tracker (eq. 8).
#[derive(Clone, Debug, PartialEq)]
pub struct PoseTracker {
    state: Option<Isometry3<f64>>,
    before: Option<Isometry3<f64>>,
    rejections: u32,
    /// Without the vehicle's motion, the factor on the last displacement along the axis: 1 after a measurement
    /// with an end, times 0.7 per axis-only frame (the position along the axis is then unobserved; a constant
    /// velocity along it would drift without bound).
    along: f64,
    /// The last measurement with an end that the state did not take (carried by the vehicle's motion): a lock
    /// needs two that agree.
    candidate: Option<Isometry3<f64>>,
}

/// What a pose measurement is: the frame (rig frame) and whether its position along the axis is known.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseMeasurement {
    /// `rig_from_pipe`.
    pub pose: Isometry3<f64>,
    /// Whether only the axis was measured.
    pub axis_only: bool,
}

impl Default for PoseTracker {
    fn default() -> Self {
        Self::new()
    }
}

impl PoseTracker {
    /// A tracker not locked yet.
    pub fn new() -> Self {
        PoseTracker { state: None, before: None, rejections: 0, along: 1.0, candidate: None }
    }

    /// Whether it is locked.
    pub fn locked(&self) -> bool {
        self.state.is_some()
    }

    /// The prediction for the next frame: the state moved by `motion` (`cam_now_from_cam_before`), or by the
    /// last displacement.
    pub fn predict(&self, motion: Option<&Isometry3<f64>>) -> Option<Isometry3<f64>> {
        let s = self.state?;
        Some(match (motion, self.before) {
            (Some(m), _) => m * s,
            (None, Some(b)) => {
                let dr = s.rotation * b.rotation.inverse();
                let v = s.translation.vector - b.translation.vector;
                let y = s.rotation * Vector3::y();
                let v = v - y * (y.dot(&v) * (1.0 - self.along));
                Isometry3::from_parts(Translation3::from(s.translation.vector + v), dr * s.rotation)
            }
            (None, None) => s,
        })
    }

    /// Whether the candidate and `pose` are within the gates of each other (either end first).
    fn confirms(&self, pose: &Isometry3<f64>, opts: &TrackOptions) -> bool {
        self.candidate.is_some_and(|c| {
            let q = nearest_sign(pose.rotation, &c.rotation);
            (pose.translation.vector - c.translation.vector).norm() <= opts.gate_m
                && q.angle_to(&c.rotation) <= opts.gate_rad
        })
    }

    fn lock(&mut self, pose: Isometry3<f64>) {
        self.state = Some(pose);
        self.before = None;
        self.rejections = 0;
        self.candidate = None;
        self.along = 1.0;
    }

    /// One step; returns the pose (when locked) and whether the measurement was taken.
    pub fn step(
        &mut self,
        z: Option<PoseMeasurement>,
        motion: Option<&Isometry3<f64>>,
        opts: &TrackOptions,
    ) -> (Option<Isometry3<f64>>, bool) {
        let pred = self.predict(motion);
        if let (Some(m), Some(c)) = (motion, self.candidate.as_mut()) {
            *c = m * *c;
        }
        let Some(pred) = pred else {
            // Not locked: lock on a measurement with an end that the previous one confirms.
            if let Some(z) = z.filter(|z| !z.axis_only) {
                if self.confirms(&z.pose, opts) {
                    self.lock(z.pose);
                    return (self.state, true);
                }
                self.candidate = Some(z.pose);
            }
            return (None, false);
        };
        self.before = self.state;
        let Some(z) = z else {
            self.state = Some(pred);
            return (self.state, false);
        };
        let zq = nearest_sign(z.pose.rotation, &pred.rotation);
        let zr = if z.axis_only {
            let d = zq * Vector3::y();
            let p = z.pose.translation.vector;
            p + d * d.dot(&(pred.translation.vector - p))
        } else {
            z.pose.translation.vector
        };
        let dpos = (zr - pred.translation.vector).norm();
        let dang = zq.angle_to(&pred.rotation);
        if dpos > opts.gate_m || dang > opts.gate_rad {
            self.rejections += 1;
            if !z.axis_only {
                if self.rejections > opts.max_rejections && self.confirms(&z.pose, opts) {
                    // Lost: lock again, on two measurements that agree.
                    self.lock(z.pose);
                    return (self.state, true);
                }
                self.candidate = Some(z.pose);
            }
            self.state = Some(pred);
            return (self.state, false);
        }
        self.rejections = 0;
        self.along = if z.axis_only { self.along * 0.7 } else { 1.0 };
        let a = opts.pose_alpha;
        let r = pred.translation.vector * (1.0 - a) + zr * a;
        let q = pred.rotation.slerp(&zq, a);
        self.state = Some(Isometry3::from_parts(Translation3::from(r), q));
        (self.state, true)
    }
}

/// The trackers' options, each camera's two edge filters and the pose tracker.
type Tracking = (TrackOptions, Vec<Option<[AlphaBeta; 2]>>, PoseTracker);

/// The pipe's estimator over frames: the rig (its first camera's frame is the rig frame, as `cam_from_pipe` is
/// reported in it), the pipe's radius and length, gravity in the rig frame, and optionally the trackers.
pub struct PipeEstimator {
    rig: Vec<RigCamera>,
    radius: f64,
    length: f64,
    down: Vector3<f64>,
    opts: PipeOptions,
    tracking: Option<Tracking>,
}

impl PipeEstimator {
    /// An estimator; `track` turns the trackers on (frames then form a sequence).
    pub fn new(
        rig: Vec<RigCamera>,
        radius: f64,
        length: f64,
        down: Vector3<f64>,
        opts: PipeOptions,
        track: Option<TrackOptions>,
    ) -> Self {
        let n = rig.len();
        let down = down.try_normalize(1e-12).unwrap_or_else(Vector3::y);
        PipeEstimator {
            rig,
            radius,
            length,
            down,
            opts,
            tracking: track.map(|t| (t, vec![None; n], PoseTracker::new())),
        }
    }

    /// The rig's cameras.
    pub fn rig(&self) -> &[RigCamera] {
        &self.rig
    }

    /// One frame: an image (red, green, blue planes) per rig camera, in order (fewer images than cameras: the
    /// others see nothing), each with its hidden pixels; `motion` the vehicle's `cam_now_from_cam_before`.
    pub fn frame(
        &mut self,
        images: &[&[GreyImage; 3]],
        hidden: &[Option<&[bool]>],
        motion: Option<&Isometry3<f64>>,
    ) -> PipeFrame {
        let t0 = Instant::now();
        let views: Vec<ViewLines> = images
            .iter()
            .enumerate()
            .map(|(i, img)| detect(&self.rig[i].camera, img, hidden.get(i).copied().flatten(), &self.opts))
            .collect();
        self.frame_from_views(views, motion, t0)
    }

    /// One frame from its detections (the tests corrupt them here); `t0` the frame's start.
    pub fn frame_from_views(
        &mut self,
        mut views: Vec<ViewLines>,
        motion: Option<&Isometry3<f64>>,
        t0: Instant,
    ) -> PipeFrame {
        let mut warnings = vec![];
        for (i, v) in views.iter().enumerate() {
            for w in &v.warnings {
                warnings.push(if self.rig.len() > 1 { format!("camera {i}: {w}") } else { w.clone() });
            }
        }
        if let Some((topts, edges, _)) = self.tracking.as_mut() {
            let dt = 1.0 / topts.fps;
            let measured_all: Vec<Option<[ImageLine; 2]>> = views.iter().map(|v| v.borders).collect();
            let (mut offered, mut rejected) = (0usize, 0usize);
            for (i, v) in views.iter_mut().enumerate() {
                let slot = &mut edges[i];
                let measured = v.borders;
                let z = measured.map(|b| [b[0].hessian(), b[1].hessian()]);
                // The lines used: a measured line its tracker took, else the tracker's prediction.
                let used = match (slot.as_mut(), z) {
                    (None, Some(z)) => {
                        *slot = Some([AlphaBeta::new([z[0].0, z[0].1]), AlphaBeta::new([z[1].0, z[1].1])]);
                        measured
                    }
                    (None, None) => None,
                    (Some(tr), z) => {
                        let swap = z.is_some_and(|z| {
                            let (a, b) = ([z[0].0, z[0].1], [z[1].0, z[1].1]);
                            let cost = |t: &AlphaBeta, m: [f64; 2]| {
                                let r = t.innovation(m, dt);
                                (r[0] / topts.edge_gate[0]).powi(2) + (r[1] / topts.edge_gate[1]).powi(2)
                            };
                            cost(&tr[0], a) + cost(&tr[1], b) > cost(&tr[0], b) + cost(&tr[1], a)
                        });
                        let lines = measured.map(|b| if swap { [b[1], b[0]] } else { b });
                        let taken = [0, 1].map(|k| {
                            let zk = lines.map(|b| {
                                let (t, r) = b[k].hessian();
                                [t, r]
                            });
                            tr[k].step(zk, dt, topts)
                        });
                        if z.is_some() {
                            offered += 2;
                            rejected += taken.iter().filter(|t| !**t).count();
                        }
                        if z.is_some() && !(taken[0] && taken[1]) {
                            warnings.push(format!("camera {i}: a contour line outside its tracker's gate, predicted"));
                        }
                        let out = [0, 1].map(|k| match lines {
                            Some(b) if taken[k] => b[k],
                            _ => ImageLine::from_hessian(tr[k].x[0], tr[k].x[1], 0, 0.0),
                        });
                        if tr.iter().any(|t| t.misses > topts.max_coast) {
                            *slot = None;
                            None
                        } else {
                            Some(out)
                        }
                    }
                };
                v.borders = used;
            }
            // Every line outside its gate: not a wrong line but a jump of the view (a big motion, a new pipe):
            // the edge filters start again from the measurements and the pose tracker's gates judge the frame.
            if offered >= 2 && rejected == offered {
                warnings.push("every contour line outside its tracker's gate: the edge trackers start again".into());
                for ((v, slot), m) in views.iter_mut().zip(edges.iter_mut()).zip(&measured_all) {
                    *slot = m.map(|b| {
                        b.map(|l| {
                            let (t, r) = l.hessian();
                            AlphaBeta::new([t, r])
                        })
                    });
                    v.borders = *m;
                }
            }
        }
        let refs: Vec<Option<&ViewLines>> = views.iter().map(Some).collect();
        let m = measure(&self.rig, &refs, self.radius, self.length, self.opts.radius_weight);
        let mut out = PipeFrame {
            found: m.is_some(),
            cam_from_pipe: None,
            axis_only: m.as_ref().is_some_and(|m| !m.has_centre),
            tracked: false,
            accepted: false,
            ms: 0.0,
            warnings,
        };
        if m.is_none() && views.iter().any(|v| v.borders.is_some()) {
            out.warnings.push("the contour lines do not fit one cylinder: no measurement".into());
        }
        if let Some(m) = &m {
            out.warnings.extend(m.warnings.iter().cloned());
            if m.cameras == 1 && self.rig.len() > 1 {
                out.warnings
                    .push("the contour lines of one camera only: the axis from its two planes and the radius".into());
            }
            if m.direction.dot(&self.down).abs() > 0.998 {
                out.warnings.push("the axis is along gravity: the frame's z is taken across the line of sight".into());
            }
        }
        let measured = m.as_ref().and_then(|m| m.rig_from_pipe(&self.down).map(|p| (p, !m.has_centre)));
        match self.tracking.as_mut() {
            None => out.cam_from_pipe = measured.map(|(p, _)| p),
            Some((topts, _, tracker)) => {
                let z = measured.map(|(pose, axis_only)| PoseMeasurement { pose, axis_only });
                let (pose, taken) = tracker.step(z, motion, topts);
                out.cam_from_pipe = pose;
                out.tracked = pose.is_some();
                out.accepted = taken;
                if z.is_some() && pose.is_some() && !taken {
                    out.warnings.push("the measurement is outside the tracker's gates: the prediction kept".into());
                }
            }
        }
        if out.tracked && !out.found {
            out.warnings.push("no measurement: the prediction".into());
        }
        out.ms = t0.elapsed().as_secs_f64() * 1e3;
        out
    }
}
