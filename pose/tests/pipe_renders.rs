//! Seed 002's pipe (issue 14, items 2, 3, 6 and 7): the cylinder geometry against ground truth, the trackers'
//! gates, single stereo frames at 2 m by day and by night, a short approach sequence, and the bad inputs.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rigcal_pose::pipe::ImageLine;
use rigcal_pose::pipe::{axis_angle, measure, PipeOptions, RigCamera, ViewLines};
use rigcal_pose::pipe_scene::{
    approach, contour_lines, down_in_pitched_cam, level_pipe, render, render_with_mask, run_sequence,
    seed002_rig_cameras, Lighting, PipeScene, RayTable, SEED002_LENGTH, SEED002_PITCH, SEED002_RADIUS,
};
use rigcal_pose::pipe_track::{AlphaBeta, PipeEstimator, PoseMeasurement, PoseTracker, TrackOptions};

fn rig() -> (Vec<RigCamera>, Isometry3<f64>) {
    let rig = seed002_rig_cameras().unwrap();
    let right_from_left = rig[1].cam_from_rig;
    (rig, right_from_left)
}

fn views_of(lines: &[Option<[Vector3<f64>; 2]>]) -> Vec<ViewLines> {
    lines
        .iter()
        .map(|l| ViewLines {
            borders: l.map(|l| l.map(|n| ImageLine { n, points: 100, rms: 0.0 })),
            ends: None,
            centre_ray: None,
            warnings: vec![],
        })
        .collect()
}

/// The shifted-plane construction (the correction of eqs. 2 and 6) gives the true axis from the true
/// contour lines, with both cameras and with one (the radius known); the literal eqs. (the tangent planes
/// themselves) would put the axis about a metre off, the corrected ones within a micrometre.
#[test]
fn the_axis_from_true_contour_lines_is_exact() {
    let (rig, right_from_left) = rig();
    let down = down_in_pitched_cam(SEED002_PITCH);
    for (k, yaw) in [-70.0f64, -20.0, 0.0, 35.0, 80.0].into_iter().enumerate() {
        let pose = level_pipe(1.0 + 0.5 * k as f64, 0.05, -0.03, yaw.to_radians(), SEED002_PITCH);
        let truth_axis = pose.rotation * Vector3::y();
        let l = contour_lines(&pose, SEED002_RADIUS);
        let r = contour_lines(&(right_from_left * pose), SEED002_RADIUS);
        for (views, name) in [(views_of(&[l, r]), "stereo"), (views_of(&[l, None]), "left only")] {
            let refs: Vec<Option<&ViewLines>> = views.iter().map(Some).collect();
            let m = measure(&rig, &refs, SEED002_RADIUS, SEED002_LENGTH, 0.3).expect("an axis");
            let angle = axis_angle(&m.direction, &truth_axis);
            // The distance of the true centre from the measured axis line.
            let w = pose.translation.vector - m.point;
            let off = (w - m.direction * m.direction.dot(&w)).norm();
            assert!(angle < 1e-7 && off < 1e-6, "{name}, yaw {yaw}: {angle} rad, {off} m");
            assert!((m.apparent_radius - SEED002_RADIUS).abs() < 1e-7 && !m.has_centre);
            let frame = m.rig_from_pipe(&down).unwrap();
            assert!((frame.rotation * Vector3::z()).dot(&down) > 0.99, "z is gravity for a level pipe");
        }
    }
}

/// A wrong contour line (turned 5 degrees) among four is left out with a warning; the axis stays true.
#[test]
fn one_wrong_contour_line_is_left_out() {
    let (rig, right_from_left) = rig();
    let pose = level_pipe(2.0, 0.02, 0.0, 30f64.to_radians(), SEED002_PITCH);
    let l = contour_lines(&pose, SEED002_RADIUS).unwrap();
    let mut r = contour_lines(&(right_from_left * pose), SEED002_RADIUS).unwrap();
    let rot = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), 5f64.to_radians());
    let turned = rot * Vector3::new(r[1].x, r[1].y, 0.0);
    r[1] = Vector3::new(turned.x, turned.y, r[1].z);
    let views = views_of(&[Some(l), Some(r)]);
    let refs: Vec<Option<&ViewLines>> = views.iter().map(Some).collect();
    let m = measure(&rig, &refs, SEED002_RADIUS, SEED002_LENGTH, 0.3).expect("an axis without the wrong line");
    assert!(m.warnings.iter().any(|w| w.contains("left out")), "{:?}", m.warnings);
    assert!(axis_angle(&m.direction, &(pose.rotation * Vector3::y())) < 1e-6);
}

/// The pose tracker: locks on two agreeing measurements with an end, not on one nor on an axis-only one; rejects a measurement over
/// 1 m or 30 degrees from the prediction (keeping the prediction); blends one inside the gates by alpha; takes
/// an axis-only measurement's position from the prediction; locks again after `max_rejections` rejections.
#[test]
fn the_pose_tracker_gates_and_locks_again() {
    let opts = TrackOptions::seed002(10.0);
    let at = |x: f64, deg: f64| {
        Isometry3::from_parts(
            Translation3::new(x, 0.0, 2.0),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), deg.to_radians()),
        )
    };
    let mut t = PoseTracker::new();
    let (p, taken) = t.step(Some(PoseMeasurement { pose: at(0.0, 0.0), axis_only: true }), None, &opts);
    assert!(p.is_none() && !taken && !t.locked(), "no lock on the axis only");
    let (p, taken) = t.step(Some(PoseMeasurement { pose: at(3.0, 0.0), axis_only: false }), None, &opts);
    assert!(p.is_none() && !taken, "no lock on one measurement");
    let (p, taken) = t.step(Some(PoseMeasurement { pose: at(0.0, 0.0), axis_only: false }), None, &opts);
    assert!(p.is_none() && !taken, "no lock on two that disagree (3 m apart)");
    let (p, taken) = t.step(Some(PoseMeasurement { pose: at(0.0, 0.0), axis_only: false }), None, &opts);
    assert!(taken && p.unwrap().translation.vector.x == 0.0, "a lock on two that agree");
    for (x, deg) in [(1.2, 0.0), (0.0, 35.0)] {
        let (p, taken) = t.step(Some(PoseMeasurement { pose: at(x, deg), axis_only: false }), None, &opts);
        let p = p.unwrap();
        assert!(!taken && p.translation.vector.x.abs() < 1e-12 && p.rotation.angle() < 1e-12, "{x} m, {deg} deg");
    }
    let (p, taken) = t.step(Some(PoseMeasurement { pose: at(0.2, 10.0), axis_only: false }), None, &opts);
    let p = p.unwrap();
    assert!(
        taken && (p.translation.vector.x - 0.1).abs() < 1e-9 && (p.rotation.angle().to_degrees() - 5.0).abs() < 1e-6
    );
    // The pipe seen end for end (y reversed) is the same pose.
    let flipped = at(0.1, 5.0) * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI);
    let (_, taken) = t.step(Some(PoseMeasurement { pose: flipped, axis_only: false }), None, &opts);
    assert!(taken, "a reversed axis is not a 180-degree jump");
    // A moving vehicle: the prediction is the state carried by the motion, so the same pipe is taken.
    let motion = Isometry3::translation(0.0, 0.0, -0.5);
    let state = t.predict(Some(&Isometry3::identity())).unwrap();
    let (p, taken) = t.step(Some(PoseMeasurement { pose: motion * state, axis_only: false }), Some(&motion), &opts);
    assert!(taken && (p.unwrap().translation.vector - (motion * state).translation.vector).norm() < 1e-9);
    // Far away for longer than max_rejections: lock again there.
    let far = at(5.0, 0.0);
    let mut last = None;
    for _ in 0..=opts.max_rejections + 1 {
        last = Some(t.step(Some(PoseMeasurement { pose: far, axis_only: false }), Some(&Isometry3::identity()), &opts));
    }
    let (p, taken) = last.unwrap();
    assert!(taken && (p.unwrap().translation.vector.x - 5.0).abs() < 1e-9);
}

/// The edge filter follows a line moving at a constant rate, rejects a jump outside its gate (predicting
/// through it) and coasts without a measurement.
#[test]
fn the_edge_filter_tracks_and_rejects() {
    let opts = TrackOptions::seed002(10.0);
    let dt = 0.1;
    let mut f = AlphaBeta::new([0.3, 0.1]);
    for k in 1..60 {
        let z = [0.3 + 0.002 * k as f64, 0.1 + 0.0005 * k as f64];
        if k == 30 {
            assert!(!f.step(Some([z[0] + 0.2, z[1]]), dt, &opts), "a 11-degree jump is outside the gate");
            continue;
        }
        assert!(f.step(Some(z), dt, &opts), "frame {k}");
    }
    let z = [0.3 + 0.002 * 59.0, 0.1 + 0.0005 * 59.0];
    assert!((f.x[0] - z[0]).abs() < 5e-4 && (f.x[1] - z[1]).abs() < 2e-4, "{:?} vs {z:?}", f.x);
    assert!(!f.step(None, dt, &opts) && f.misses == 1);
}

fn stats(v: &mut [f64]) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    (v[v.len() / 2], v[((v.len() - 1) as f64 * 0.95).round() as usize])
}

/// Item 2 on renders: single stereo frames at 2 m with an end visible, by day and by night with the same
/// parameters: every frame found, the axis within 0.5 degrees (median) and 1.5 (p95), the centre within 2 cm
/// and 5 cm. (`examples/pipe_figures.rs` runs 200 frames; this is a smaller sample of the same scene.)
#[test]
fn single_frames_at_two_metres_by_day_and_night() {
    let (rig, right_from_left) = rig();
    let tables = [RayTable::new(&rig[0].camera), RayTable::new(&rig[1].camera)];
    let down = down_in_pitched_cam(SEED002_PITCH);
    for lighting in [Lighting::Day, Lighting::Night] {
        let mut rng = rigcal::rng::Rng::new(21);
        let (mut axis, mut centre) = (vec![], vec![]);
        for k in 0..16 {
            let yaw = rng.uniform(-60f64, 60.0).to_radians();
            let pose = level_pipe(2.0, rng.uniform(-0.14, 0.14), rng.uniform(-0.09, 0.09), yaw, SEED002_PITCH);
            let scene = PipeScene::seed002(pose, down, lighting, 100 + k);
            let l = render(&tables[0], &Isometry3::identity(), &scene);
            let r = render(&tables[1], &right_from_left, &scene);
            let mut est =
                PipeEstimator::new(rig.clone(), SEED002_RADIUS, SEED002_LENGTH, down, PipeOptions::default(), None);
            let f = est.frame(&[&l, &r], &[None, None], None);
            let p = f.cam_from_pipe.unwrap_or_else(|| panic!("{lighting:?} frame {k}: {:?}", f.warnings));
            assert!(f.found && !f.axis_only, "{lighting:?} frame {k}: {:?}", f.warnings);
            axis.push(axis_angle(&(p.rotation * Vector3::y()), &(pose.rotation * Vector3::y())).to_degrees());
            centre.push((p.translation.vector - pose.translation.vector).norm());
        }
        let (am, a95) = stats(&mut axis);
        let (cm, c95) = stats(&mut centre);
        eprintln!(
            "{lighting:?}: axis median {am:.3} p95 {a95:.3} deg, centre median {:.2} p95 {:.2} cm",
            cm * 100.0,
            c95 * 100.0
        );
        assert!(am <= 0.5 && a95 <= 1.5 && cm <= 0.02 && c95 <= 0.05, "{lighting:?}");
    }
}

/// Item 3, shortened (the example runs 300 frames): an approach across the pipe from 3 m to 0.8 m at 10 Hz,
/// the arm over the ends in 80 % of the frames, 5 % of the lines corrupted: a pose every frame after the
/// lock, >= 95 % of them within 1.5x item 2's bounds, no jump over 1 m or 30 degrees, hidden ends said.
#[test]
fn a_short_sequence_has_a_pose_every_frame() {
    let seq = approach(40, false, 0.8, 4);
    let s = run_sequence(&seq, Lighting::Day, 0.05, true, 9).unwrap();
    eprintln!("{s:?}");
    assert!(s.locked_at.is_some_and(|k| k < 10) && s.missing_after_lock == 0, "{s:?}");
    assert!(s.within(2.25, 0.075) >= 0.95, "{}", s.within(2.25, 0.075));
    assert!(s.max_jump.0 < 1.0 && s.max_jump.1 < 30.0 && s.hidden_not_axis_only == 0 && s.axis_only > 0);
    assert!(s.corrupted > 0, "the sequence corrupted some lines");
}

/// Item 6: bad inputs give no NaN and no panic.
#[test]
fn bad_inputs_never_give_nan() {
    let (rig, right_from_left) = rig();
    let tables = [RayTable::new(&rig[0].camera), RayTable::new(&rig[1].camera)];
    let down = down_in_pitched_cam(SEED002_PITCH);
    let finite = |p: &Option<Isometry3<f64>>| {
        p.is_none_or(|p| p.translation.vector.iter().chain(p.rotation.coords.iter()).all(|x| x.is_finite()))
    };
    let run = |scene: &PipeScene, cameras: usize, masks: bool| {
        let (l, lm) = render_with_mask(&tables[0], &Isometry3::identity(), scene);
        let (r, rm) = render_with_mask(&tables[1], &right_from_left, scene);
        let mut est = PipeEstimator::new(
            rig[..cameras].to_vec(),
            SEED002_RADIUS,
            SEED002_LENGTH,
            down,
            PipeOptions::default(),
            None,
        );
        let hidden = [masks.then_some(lm.as_slice()), masks.then_some(rm.as_slice())];
        let imgs = [&l, &r];
        est.frame(&imgs[..cameras], &hidden[..cameras], None)
    };
    let base = level_pipe(2.0, 0.0, 0.0, 20f64.to_radians(), SEED002_PITCH);
    // Empty images.
    let black = [0, 1, 2].map(|_| rigcal::imageio::GreyImage::new(1292, 964, 0.0));
    let mut est = PipeEstimator::new(rig.clone(), SEED002_RADIUS, SEED002_LENGTH, down, PipeOptions::default(), None);
    let f = est.frame(&[&black, &black], &[None, None], None);
    assert!(!f.found && f.cam_from_pipe.is_none() && !f.warnings.is_empty());
    // No pipe: the pipe far behind the camera.
    let mut none = PipeScene::seed002(Isometry3::translation(0.0, 0.0, -5.0) * base, down, Lighting::Day, 1);
    none.floor_below = 3.0;
    let f = run(&none, 2, false);
    assert!(!f.found && finite(&f.cam_from_pipe), "{:?}", f.warnings);
    // The wrong colour: a blue pipe.
    let mut blue = PipeScene::seed002(base, down, Lighting::Day, 2);
    blue.pipe_colour = [0.1, 0.2, 0.9];
    let f = run(&blue, 2, false);
    assert!(!f.found, "a blue pipe is not the yellow one: {:?}", f.warnings);
    // ... and a red one is found with a red hue range (wrapping through 0).
    let mut red = PipeScene::seed002(base, down, Lighting::Day, 2);
    red.pipe_colour = [0.9, 0.08, 0.1];
    let (l, _) = render_with_mask(&tables[0], &Isometry3::identity(), &red);
    let (r, _) = render_with_mask(&tables[1], &right_from_left, &red);
    let opts = PipeOptions { hue_deg: (330.0, 30.0), ..PipeOptions::default() };
    let mut est = PipeEstimator::new(rig.clone(), SEED002_RADIUS, SEED002_LENGTH, down, opts, None);
    let f = est.frame(&[&l, &r], &[None, None], None);
    let p = f.cam_from_pipe.unwrap_or_else(|| panic!("a red pipe with a red hue range: {:?}", f.warnings));
    assert!((p.translation.vector - base.translation.vector).norm() < 0.05, "{:?}", f.warnings);
    // Partly outside the view: both ends out (at 0.7 m, across): the axis only.
    let close = level_pipe(0.7, 0.0, 0.0, 0.0, SEED002_PITCH);
    let f = run(&PipeScene::seed002(close, down, Lighting::Day, 3), 2, false);
    assert!(f.found && f.axis_only && finite(&f.cam_from_pipe), "{:?}", f.warnings);
    let p = f.cam_from_pipe.unwrap();
    assert!(axis_angle(&(p.rotation * Vector3::y()), &(close.rotation * Vector3::y())).to_degrees() < 0.5);
    // The ends masked (the arm): the axis only.
    let mut armed = PipeScene::seed002(base, down, Lighting::Day, 4);
    armed.occluders = rigcal_pose::pipe_scene::arm_over_ends(&armed);
    let f = run(&armed, 2, true);
    assert!(f.found && f.axis_only, "{:?}", f.warnings);
    // One camera only: the axis from its two planes and the radius, the centre from the end.
    let f = run(&PipeScene::seed002(base, down, Lighting::Day, 5), 1, false);
    let p = f.cam_from_pipe.expect("mono");
    assert!(axis_angle(&(p.rotation * Vector3::y()), &(base.rotation * Vector3::y())).to_degrees() < 1.0);
    assert!((p.translation.vector - base.translation.vector).norm() < 0.05, "mono centre");
    // The axis through the left camera's centre: the pipe end-on, a disc and a sliver of side: no measurement
    // (the right camera's lines alone do not fit one cylinder with the left's).
    let end_on = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 2.0),
        UnitQuaternion::rotation_between(&Vector3::y(), &Vector3::z()).unwrap(),
    );
    let f = run(&PipeScene::seed002(end_on, down, Lighting::Day, 6), 2, false);
    assert!(finite(&f.cam_from_pipe) && !f.found, "end-on: {:?}", f.warnings);
    // A vertical axis (along gravity): found, z taken across the line of sight, a warning.
    let vertical = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 2.0),
        UnitQuaternion::rotation_between(&Vector3::y(), &down).unwrap(),
    );
    let mut v = PipeScene::seed002(vertical, down, Lighting::Day, 7);
    v.floor_below = 3.0;
    let f = run(&v, 2, false);
    let p = f.cam_from_pipe.unwrap_or_else(|| panic!("vertical: {:?}", f.warnings));
    assert!(finite(&f.cam_from_pipe) && f.warnings.iter().any(|w| w.contains("along gravity")), "{:?}", f.warnings);
    assert!(axis_angle(&(p.rotation * Vector3::y()), &down).to_degrees() < 0.5);
}
