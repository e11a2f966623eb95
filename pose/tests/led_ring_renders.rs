//! Seed 003's LED-ring estimator on renders of its scene (640x480, the equiangular model with a 60.8-degree
//! horizontal field of view, a ring of 0.17 m radius, the tail LED 0.20 m behind and 0.10 m below), against the
//! renders' ground truth, as percentages of the range (the paper's eq. 13); and the bad inputs.

use nalgebra::Vector3;
use rigcal::rng::Rng;
use rigcal_pose::circle::angle_between;
use rigcal_pose::led_ring::{colour_scores, estimate, LedRingOptions};
use rigcal_pose::scene::{equiangular_seed003, random_ring_view, render_seed003, SEED003_TARGET};

/// Errors of one frame: lateral and along-axis position (of the range), the normal's angle, the yaw, radians.
fn errors(range: f64, frames: usize, seed: u64, tail: bool) -> Vec<(f64, f64, f64, f64, bool)> {
    let camera = equiangular_seed003();
    let mut rng = Rng::new(seed);
    let mut out = Vec::new();
    for k in 0..frames {
        let pose = random_ring_view(&mut rng, range, 30f64.to_radians(), 65f64.to_radians());
        let planes = render_seed003(&camera, &pose, &SEED003_TARGET, tail, seed * 100 + k as u64);
        let (cyan, red) = colour_scores(&planes);
        let est = estimate(&camera, &cyan, Some(&red), &SEED003_TARGET, &LedRingOptions::default());
        assert!(est.found, "{range} m, frame {k}: {:?}", est.warnings);
        if !est.yaw_known {
            eprintln!("{range} m, frame {k}: {:?}", est.warnings);
        }
        let got = est.cam_from_target.unwrap();
        let dt = got.translation.vector - pose.translation.vector;
        let n_true: Vector3<f64> = pose.rotation * Vector3::z();
        let n_got: Vector3<f64> = got.rotation * Vector3::z();
        let x_true: Vector3<f64> = pose.rotation * Vector3::x();
        let x_got: Vector3<f64> = got.rotation * Vector3::x();
        // The yaw error: the angle between the x axes projected on the true plane.
        let proj = |v: Vector3<f64>| (v - n_true * n_true.dot(&v)).normalize();
        let yaw = angle_between(&proj(x_true), &proj(x_got));
        let lateral = (dt.x * dt.x + dt.y * dt.y).sqrt() / range;
        out.push((lateral, dt.z.abs() / range, angle_between(&n_true, &n_got), yaw, est.yaw_known));
    }
    out
}

fn rms(v: impl Iterator<Item = f64>) -> f64 {
    let v: Vec<f64> = v.collect();
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

/// Issue 13, item 3 (the paper's figures as bounds, on renders): position errors x <= 1.5 % of the range along
/// the axis, y and z <= 0.5 % across it; the plane (pitch and roll) within 0.6 % of 2 pi; the yaw within 1.5 %
/// of 2 pi at 7 m; the tail LED gives the yaw in every frame.
#[test]
fn led_ring_from_1_5_to_7_m() {
    for (range, seed) in [(1.5, 1), (4.0, 2), (7.0, 3)] {
        let e = errors(range, 6, seed, true);
        let (lat, along) = (rms(e.iter().map(|x| x.0)), rms(e.iter().map(|x| x.1)));
        let (plane, yaw) = (rms(e.iter().map(|x| x.2)), rms(e.iter().map(|x| x.3)));
        eprintln!(
            "{range} m: lateral {:.3} %, along {:.3} %, plane {:.3} % of 2 pi, yaw {:.3} % of 2 pi",
            lat * 100.0,
            along * 100.0,
            plane / std::f64::consts::TAU * 100.0,
            yaw / std::f64::consts::TAU * 100.0
        );
        assert!(e.iter().all(|x| x.4), "{range} m: yaw unknown in a frame");
        assert!(along <= 0.015 && lat <= 0.005, "{range} m: along {along}, lateral {lat}");
        assert!(plane <= 0.006 * std::f64::consts::TAU, "{range} m: plane {plane}");
        assert!(yaw <= 0.015 * std::f64::consts::TAU, "{range} m: yaw {yaw}");
    }
}

/// Without the tail LED: the pose without yaw, flagged, never a panic.
#[test]
fn led_ring_without_tail_is_flagged() {
    let camera = equiangular_seed003();
    let mut rng = Rng::new(9);
    let pose = random_ring_view(&mut rng, 3.0, 40f64.to_radians(), 50f64.to_radians());
    let (cyan, red) = colour_scores(&render_seed003(&camera, &pose, &SEED003_TARGET, false, 4));
    let est = estimate(&camera, &cyan, Some(&red), &SEED003_TARGET, &LedRingOptions::default());
    assert!(est.found && !est.yaw_known && !est.warnings.is_empty(), "{:?}", est.warnings);
    assert!(est.warnings[0].starts_with("no tail LED"), "{:?}", est.warnings);
    // One of the two planes is the ring's.
    let n_true: Vector3<f64> = pose.rotation * Vector3::z();
    let ring = est.ring.unwrap();
    let best = ring.iter().map(|p| angle_between(&p.normal, &n_true)).fold(f64::INFINITY, f64::min);
    assert!(best < 2f64.to_radians(), "plane error {best}");
    // An empty and a NaN image: not found.
    for img in [rigcal::imageio::GreyImage::new(640, 480, 15.0), rigcal::imageio::GreyImage::new(640, 480, f32::NAN)] {
        let est = estimate(&camera, &img, None, &SEED003_TARGET, &LedRingOptions::default());
        assert!(!est.found && !est.warnings.is_empty());
    }
}

/// Issue 13, item 5: distractors (a white lamp and a second cyan light elsewhere in the image), exposure extremes
/// (gain 3 clipped, gain 0.2) and an edge-on ring: the ring is found where it is, or not found (edge-on: not
/// found or flagged); never a wrong pose, a NaN or a panic.
#[test]
fn distractors_exposure_and_edge_on() {
    let camera = equiangular_seed003();
    let mut rng = Rng::new(12);
    let pose = random_ring_view(&mut rng, 3.0, 40f64.to_radians(), 50f64.to_radians());
    let planes = render_seed003(&camera, &pose, &SEED003_TARGET, true, 5);
    let truth = pose.translation.vector;
    let check = |name: &str, planes: &[rigcal::imageio::GreyImage; 3], must_find: bool| {
        let (cyan, red) = colour_scores(planes);
        let est = estimate(&camera, &cyan, Some(&red), &SEED003_TARGET, &LedRingOptions::default());
        eprintln!("{name}: found {} {:?}", est.found, est.warnings);
        assert!(!must_find || est.found, "{name}: not found");
        if let Some(p) = est.cam_from_target {
            let err = (p.translation.vector - truth).norm() / 3.0;
            assert!(err < 0.02, "{name}: position error {err} of the range");
        }
    };
    check("clean", &planes, true);
    // A white lamp (all three planes saturated) and a cyan light, 12 px discs far from the ring's image.
    let centre = camera.project(&pose.translation.vector).expect("the ring is in view");
    let mut lit = planes.clone();
    let (w, h) = (lit[0].width, lit[0].height);
    let far = |c: (f64, f64)| (c.0 - centre.x).hypot(c.1 - centre.y) > 150.0;
    let spots: Vec<(f64, f64)> =
        [(60.0, 60.0), (580.0, 60.0), (60.0, 420.0), (580.0, 420.0)].into_iter().filter(|&c| far(c)).collect();
    assert!(spots.len() >= 2, "no room for distractors");
    for (k, &(cx, cy)) in spots.iter().take(2).enumerate() {
        for y in 0..h {
            for x in 0..w {
                if (x as f64 - cx).hypot(y as f64 - cy) <= 12.0 {
                    let rgb = if k == 0 { [255.0, 255.0, 255.0] } else { [20.0, 200.0, 255.0] };
                    for (plane, v) in lit.iter_mut().zip(rgb) {
                        plane.data[y * w + x] = v;
                    }
                }
            }
        }
    }
    check("distractors", &lit, true);
    for gain in [3.0f32, 0.2] {
        let mut img = planes.clone();
        for plane in img.iter_mut() {
            plane.data.iter_mut().for_each(|v| *v = (*v * gain).min(255.0));
        }
        check(&format!("gain {gain}"), &img, false);
    }
    // Two helicopters in view (the frame's render and another 1.2 m to the side, brighter of the two per pixel):
    // not found, flagged, or the pose of one of them.
    let mut other = pose;
    other.translation.vector += Vector3::new(1.2, 0.3, 0.5);
    let second = render_seed003(&camera, &other, &SEED003_TARGET, true, 7);
    let mut both = planes.clone();
    for (p, q) in both.iter_mut().zip(&second) {
        p.data.iter_mut().zip(&q.data).for_each(|(a, &b)| *a = a.max(b));
    }
    let (cyan, red) = colour_scores(&both);
    let est = estimate(&camera, &cyan, Some(&red), &SEED003_TARGET, &LedRingOptions::default());
    eprintln!("two rings: found {} {:?}", est.found, est.warnings);
    if let Some(p) = est.cam_from_target {
        let d = [pose.translation.vector, other.translation.vector]
            .iter()
            .map(|t| (p.translation.vector - t).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(d / 3.0 < 0.02, "two rings: a pose {d} m from the nearer");
    }
    assert!(!est.found || est.warnings.iter().any(|w| w.contains("several ring-like traces")), "{:?}", est.warnings);
    // Edge-on: the ring's plane through the camera centre.
    let mut edge = pose;
    let to_cam = -pose.translation.vector.normalize();
    let n: Vector3<f64> = pose.rotation * Vector3::z();
    let axis = n.cross(&to_cam);
    let tilt = n.dot(&to_cam).acos() - std::f64::consts::FRAC_PI_2;
    if axis.norm() > 1e-9 {
        let r = nalgebra::UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), tilt);
        edge.rotation = r * pose.rotation;
    }
    let n_edge: Vector3<f64> = edge.rotation * Vector3::z();
    assert!(n_edge.dot(&to_cam).abs() < 1e-9, "not edge-on: {}", n_edge.dot(&to_cam));
    let planes = render_seed003(&camera, &edge, &SEED003_TARGET, true, 6);
    let (cyan, red) = colour_scores(&planes);
    let est = estimate(&camera, &cyan, Some(&red), &SEED003_TARGET, &LedRingOptions::default());
    eprintln!("edge-on: found {} {:?}", est.found, est.warnings);
    assert!(!est.found || !est.warnings.is_empty(), "edge-on: found without a warning");
    assert!(est.cam_from_target.is_none_or(|p| p.translation.vector.iter().all(|v| v.is_finite())));
}

/// Issue 13, item 4, any registered central model: seed 003's ring rendered through each model's first registry
/// example (its parameters and image size), at the nearest whole range from 1 m at which the ring and the tail LED
/// are in the image with a margin, its normal 45 degrees off the line of sight; the estimate through the same
/// model is within 2 % of the range and 1 degree of the plane.
#[test]
fn led_ring_through_every_model() {
    let t = &SEED003_TARGET;
    for kind in rigcal::camera::ModelKind::all().filter(|k| k.is_central()) {
        let Some(e) = kind.info().examples.first() else { continue };
        let camera = rigcal::camera::Camera::new(kind, e.params.to_vec(), e.width, e.height).unwrap();
        let mut rng = Rng::new(21);
        let base = random_ring_view(&mut rng, 1.0, 45f64.to_radians(), 45f64.to_radians());
        let inside = |pose: &nalgebra::Isometry3<f64>| {
            let ring = (0..16).map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 16.0;
                nalgebra::Point3::new(t.radius * a.cos(), t.radius * a.sin(), 0.0)
            });
            let tail = nalgebra::Point3::new(t.tail_led[0], t.tail_led[1], t.tail_led[2]);
            ring.chain([tail]).all(|p| {
                camera.project(&(pose * p).coords).is_some_and(|q| {
                    q.x > 10.0 && q.y > 10.0 && q.x < e.width as f64 - 11.0 && q.y < e.height as f64 - 11.0
                })
            })
        };
        let Some((range, pose)) = (1..40)
            .map(|r| {
                let mut p = base;
                p.translation.vector = base.translation.vector * r as f64;
                (r as f64, p)
            })
            .find(|(_, p)| inside(p))
        else {
            panic!("{}: no range shows the ring", kind.name());
        };
        let (cyan, red) = colour_scores(&render_seed003(&camera, &pose, t, true, 30));
        let est = estimate(&camera, &cyan, Some(&red), t, &LedRingOptions::default());
        assert!(est.found, "{}: {:?}", kind.name(), est.warnings);
        let got = est.cam_from_target.unwrap();
        let dt = (got.translation.vector - pose.translation.vector).norm() / range;
        let n_err = angle_between(&(got.rotation * Vector3::z()), &(pose.rotation * Vector3::z()));
        eprintln!(
            "{}: {range} m, position error {:.3} % of range, plane {:.2} deg",
            kind.name(),
            100.0 * dt,
            n_err.to_degrees()
        );
        assert!(dt < 0.02, "{}: position error {dt} of the range", kind.name());
        assert!(n_err < 1f64.to_radians(), "{}: plane error {n_err}", kind.name());
    }
}

/// Regression (issue 13, item 3): frame 59 of the figures' 1.5 m row, whose tail spot lies partly on the trace;
/// its wrong plane fitted the tail LED 0.4 px better than the right one and came out unflagged (plane tilt 2.87 %
/// of `2 pi` over the row). A tail spot on the trace now needs the planes' residuals apart by its radius.
#[test]
fn a_tail_spot_on_the_trace_does_not_choose_the_plane() {
    let camera = equiangular_seed003();
    let mut rng = Rng::new(3015);
    let mut pose = None;
    for _ in 0..=59 {
        pose = Some(random_ring_view(&mut rng, 1.5, 30f64.to_radians(), 65f64.to_radians()));
    }
    let pose = pose.unwrap();
    let planes = render_seed003(&camera, &pose, &SEED003_TARGET, true, 59 + 11);
    let (cyan, red) = colour_scores(&planes);
    let est = estimate(&camera, &cyan, Some(&red), &SEED003_TARGET, &LedRingOptions::default());
    let got = est.cam_from_target.expect("found");
    let tilt = angle_between(&(pose.rotation * Vector3::z()), &(got.rotation * Vector3::z()));
    assert!(
        tilt < 5f64.to_radians() || est.warnings.iter().any(|w| w.contains("both of the ring's planes")),
        "a wrong plane ({:.1} deg) unflagged: {:?}",
        tilt.to_degrees(),
        est.warnings
    );
}
