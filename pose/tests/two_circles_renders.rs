//! Seed 000's two-circles estimator on renders of its scene (a 180-degree equidistant fisheye looking down at
//! circles of 0.30 and 0.15 m radius, 0.80 m apart), against the renders' ground truth; and the bad inputs.

use nalgebra::{Vector2, Vector3};
use rigcal::rng::Rng;
use rigcal_pose::circle::angle_between;
use rigcal_pose::render::{render, Discs, Look};
use rigcal_pose::scene::{camera_above, fisheye_180, random_view, render_seed000, SEED000_TARGET};
use rigcal_pose::two_circles::{estimate, plane_distance, TwoCirclesOptions};

struct Errors {
    height: Vec<f64>,
    spacing: Vec<f64>,
    normal_deg: Vec<f64>,
    right_branch: usize,
}

fn run(height: f64, tilt_min_deg: f64, tilt_max_deg: f64, frames: usize, seed: u64) -> Errors {
    let camera = fisheye_180();
    let mut rng = Rng::new(seed);
    let mut e = Errors { height: vec![], spacing: vec![], normal_deg: vec![], right_branch: 0 };
    for k in 0..frames {
        let pose = random_view(&mut rng, height, tilt_min_deg.to_radians(), tilt_max_deg.to_radians());
        let img = render_seed000(&camera, &pose, &SEED000_TARGET, seed * 1000 + k as u64);
        let est = estimate(&camera, &img, &SEED000_TARGET, &TwoCirclesOptions::default());
        assert!(est.found, "frame {k}: not found: {:?}", est.warnings);
        let got = est.cam_from_target.unwrap();
        let n_true: Vector3<f64> = pose.rotation * Vector3::z();
        let n_got: Vector3<f64> = got.rotation * Vector3::z();
        e.height.push(plane_distance(&got) - height);
        e.spacing.push(est.spacing.unwrap() - SEED000_TARGET.spacing);
        e.normal_deg.push(angle_between(&n_true, &n_got).to_degrees());
        let big = est.big.unwrap();
        if angle_between(&big[0].normal, &n_true) < angle_between(&big[1].normal, &n_true) {
            e.right_branch += 1;
        }
        // The frame: the origin is the big circle's centre, x points to the small one.
        let small_in_cam = pose * nalgebra::Point3::new(SEED000_TARGET.spacing, 0.0, 0.0);
        let small_got = got.inverse() * small_in_cam;
        assert!((small_got.coords - Vector3::new(0.8, 0.0, 0.0)).norm() < 0.05 * height, "frame {k}: {small_got:?}");
    }
    e
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[s.len() / 2]
}

/// Issue 13, item 2, at 5 m with tilts of 5 to 15 degrees (the paper measured 488 cm for 500 and a spacing of
/// 79.80 cm): mean height error <= 3 cm, spacing 80.0 +- 0.2 cm, median normal error <= 3 degrees, the right
/// branch every time.
#[test]
fn two_circles_at_5_m() {
    let frames = 10;
    let e = run(5.0, 5.0, 15.0, frames, 5);
    let (h, s, n) = (mean(&e.height), mean(&e.spacing), median(&e.normal_deg));
    eprintln!("5 m: mean height error {:.2} cm, mean spacing error {:.3} cm, median normal error {:.2} deg, right branch {}/{frames}", h * 100.0, s * 100.0, n, e.right_branch);
    assert!(h.abs() <= 0.03, "mean height error {h}");
    assert!(s.abs() <= 0.002, "mean spacing error {s}");
    assert!(n <= 3.0, "median normal error {n}");
    assert_eq!(e.right_branch, frames);
}

/// At 3 and 8 m, fewer frames: found in every frame, height within 2 % of the height.
#[test]
fn two_circles_at_3_and_8_m() {
    for (height, seed) in [(3.0, 3), (8.0, 8)] {
        let e = run(height, 0.0, 15.0, 4, seed);
        let h = mean(&e.height);
        eprintln!(
            "{height} m: mean height error {:.2} cm, median normal error {:.2} deg",
            h * 100.0,
            median(&e.normal_deg)
        );
        assert!(h.abs() <= 0.02 * height, "{height} m: mean height error {h}");
        assert!(median(&e.normal_deg) <= 5.0);
    }
}

/// No target, one circle, two targets, inverted contrast, an edge-on view: not found, with a warning, no panic.
#[test]
fn bad_scenes_are_not_found() {
    let camera = fisheye_180();
    let pose = camera_above(5.0, 0.1, 0.3, 0.2, [0.4, 0.0]);
    let look = Look { subsamples: 4, blur: 0.8, noise: 2.0, seed: 1 };
    let opts = TwoCirclesOptions::default();
    let t = &SEED000_TARGET;
    let scenes: Vec<(&str, Discs)> = vec![
        ("empty floor", Discs { discs: vec![], plane: 40.0, extent: 10.0, background: 20.0 }),
        (
            "one circle",
            Discs { discs: vec![(Vector2::zeros(), 0.3, 200.0)], plane: 40.0, extent: 10.0, background: 20.0 },
        ),
        ("inverted contrast", Discs::two_circles(t, 40.0, 200.0, 10.0, 20.0)),
        (
            "two targets",
            Discs {
                discs: vec![
                    (Vector2::new(0.0, 0.0), 0.3, 200.0),
                    (Vector2::new(0.8, 0.0), 0.15, 200.0),
                    (Vector2::new(0.0, 1.5), 0.3, 200.0),
                    (Vector2::new(0.8, 1.5), 0.15, 200.0),
                ],
                plane: 40.0,
                extent: 10.0,
                background: 20.0,
            },
        ),
        (
            "wrong spacing",
            Discs {
                discs: vec![(Vector2::new(0.0, 0.0), 0.3, 200.0), (Vector2::new(1.6, 0.0), 0.15, 200.0)],
                plane: 40.0,
                extent: 10.0,
                background: 20.0,
            },
        ),
    ];
    for (name, discs) in &scenes {
        let img = render(&camera, &pose, discs, 20.0, &look);
        let est = estimate(&camera, &img, t, &opts);
        assert!(!est.found, "{name}: found");
        assert!(!est.warnings.is_empty(), "{name}: no warning");
        assert!(est.ms.is_finite());
        eprintln!("{name}: {:?}", est.warnings);
    }
    // Edge-on: the camera 5 cm above the floor, looking along it.
    let edge_on = camera_above(0.05, 89f64.to_radians(), 0.0, 0.0, [-4.0, 0.0]);
    let img = render(&camera, &edge_on, &Discs::two_circles(t, 200.0, 40.0, 10.0, 20.0), 20.0, &look);
    let est = estimate(&camera, &img, t, &opts);
    assert!(!est.found && !est.warnings.is_empty(), "edge-on: {:?}", est.warnings);
    // A blank and a NaN image.
    for img in [rigcal::imageio::GreyImage::new(1024, 1024, 0.0), rigcal::imageio::GreyImage::new(1024, 1024, f32::NAN)]
    {
        let est = estimate(&camera, &img, t, &opts);
        assert!(!est.found && !est.warnings.is_empty());
    }
}

/// Distractor discs of other sizes beside the target: still found, at the right pose. Over-exposure (the circles
/// clipped at 255): found, flagged as saturated (the clipped edges move outwards: the circles look 10 cm nearer). A pinhole camera that sees the big circle cut by the
/// image border: not found, with the border named.
#[test]
fn distractors_exposure_and_the_border() {
    let camera = fisheye_180();
    let t = &SEED000_TARGET;
    let pose = camera_above(5.0, 0.12, 0.7, 0.3, [0.4, 0.1]);
    let look = Look { subsamples: 8, blur: 0.8, noise: 2.0, seed: 3 };
    let mut discs = Discs::two_circles(t, 200.0, 40.0, 10.0, 20.0);
    discs.discs.extend([
        (Vector2::new(-1.5, 0.8), 0.1, 200.0),
        (Vector2::new(2.2, -1.0), 0.4, 200.0),
        (Vector2::new(0.5, 2.0), 0.22, 200.0),
    ]);
    let img = render(&camera, &pose, &discs, 20.0, &look);
    let est = estimate(&camera, &img, t, &TwoCirclesOptions::default());
    assert!(est.found, "{:?}", est.warnings);
    let got = est.cam_from_target.unwrap();
    assert!((got.translation.vector - pose.translation.vector).norm() < 0.05, "{:?}", got.translation);
    // Over-exposed: gain 3, clipped.
    let mut img = render(&camera, &pose, &Discs::two_circles(t, 200.0, 40.0, 10.0, 20.0), 20.0, &look);
    img.data.iter_mut().for_each(|v| *v = (*v * 3.0).min(255.0));
    let est = estimate(&camera, &img, t, &TwoCirclesOptions::default());
    assert!(est.found, "over-exposed: {:?}", est.warnings);
    assert!(est.warnings.iter().any(|w| w.contains("saturated")), "{:?}", est.warnings);
    let h = plane_distance(&est.cam_from_target.unwrap());
    eprintln!("over-exposed: height {h:.3} m");
    assert!((h - 5.0).abs() < 0.3, "over-exposed: height {h}");
    // A pinhole 640x480 whose image border cuts the big circle.
    let pinhole = rigcal::camera::Camera::new(
        rigcal::camera::ModelKind::from_name("pinhole-radtan5").unwrap(),
        vec![500.0, 500.0, 319.5, 239.5, 0.0, 0.0, 0.0, 0.0, 0.0],
        640,
        480,
    )
    .unwrap();
    // The big circle's centre 1.92 m to the side at 3 m: on the left border (tan 32.6 degrees = 320 / 500).
    let cut = camera_above(3.0, 0.0, 0.0, 0.0, [1.92, 0.0]);
    let img = render(&pinhole, &cut, &Discs::two_circles(t, 200.0, 40.0, 10.0, 20.0), 20.0, &look);
    let est = estimate(&pinhole, &img, t, &TwoCirclesOptions::default());
    assert!(!est.found, "border-cut: found");
    assert!(est.warnings.iter().any(|w| w.contains("border")), "{:?}", est.warnings);
}

/// Any registered central model: seed 000's circles rendered through each model's first registry example (its
/// parameters and image size), the camera above the target at the lowest whole height from 3 m at which both
/// circles are in the image, 8 degrees of tilt; the estimate through the same model finds the height within 1 %
/// and the plane within 1 degree.
#[test]
fn two_circles_through_every_model() {
    let t = &SEED000_TARGET;
    let look = Look { subsamples: 8, blur: 0.8, noise: 2.0, seed: 5 };
    for kind in rigcal::camera::ModelKind::all().filter(|k| k.is_central()) {
        let Some(e) = kind.info().examples.first() else { continue };
        let camera = rigcal::camera::Camera::new(kind, e.params.to_vec(), e.width, e.height).unwrap();
        let inside = |pose: &nalgebra::Isometry3<f64>| {
            [(-0.35, 0.0), (0.0, 0.35), (0.0, -0.35), (0.8, 0.2), (0.8, -0.2), (1.0, 0.0)].iter().all(|&(x, y)| {
                camera.project(&(pose * nalgebra::Point3::new(x, y, 0.0)).coords).is_some_and(|p| {
                    p.x > 8.0 && p.y > 8.0 && p.x < e.width as f64 - 9.0 && p.y < e.height as f64 - 9.0
                })
            })
        };
        let Some((height, pose)) = (3..30)
            .map(|h| (h as f64, camera_above(h as f64, 8f64.to_radians(), 0.4, 0.3, [0.4, 0.0])))
            .find(|(_, p)| inside(p))
        else {
            panic!("{}: no height shows the target", kind.name());
        };
        let img = render(&camera, &pose, &Discs::two_circles(t, 200.0, 40.0, 10.0, 20.0), 20.0, &look);
        let est = estimate(&camera, &img, t, &TwoCirclesOptions::default());
        assert!(est.found, "{}: {:?}", kind.name(), est.warnings);
        let got = est.cam_from_target.unwrap();
        let dh = plane_distance(&got) - height;
        let n_err = angle_between(&(got.rotation * Vector3::z()), &(pose.rotation * Vector3::z()));
        eprintln!(
            "{}: {height} m, height error {:.2} cm, plane error {:.2} deg",
            kind.name(),
            dh * 100.0,
            n_err.to_degrees()
        );
        assert!(dh.abs() < 0.01 * height, "{}: height error {dh}", kind.name());
        assert!(n_err < 1f64.to_radians(), "{}: plane error {n_err}", kind.name());
    }
}

/// The scenes' constant cameras are valid cameras of their models.
#[test]
fn the_scene_cameras_pass_the_models_checks() {
    for cam in [
        fisheye_180(),
        rigcal_pose::scene::equiangular_seed003(),
        rigcal_pose::scene::c920_720p(),
        rigcal_pose::scene::rpi_v1_480p(),
    ] {
        rigcal::camera::Camera::new(cam.model, cam.params.clone(), cam.width, cam.height).unwrap();
    }
}

/// Issue 13, item 5: two targets in view (the pair twice, 2.5 m apart on the same floor): not found, or flagged,
/// or the pose of one of them; never a pose between them, a NaN or a panic.
#[test]
fn several_targets() {
    let camera = fisheye_180();
    let t = &SEED000_TARGET;
    let pose = camera_above(5.0, 0.05, 0.3, 0.2, [0.3, 0.1]);
    let look = Look { subsamples: 8, blur: 0.8, noise: 2.0, seed: 4 };
    let mut discs = Discs::two_circles(t, 200.0, 40.0, 10.0, 20.0);
    let offset = Vector2::new(-1.0, 2.3);
    discs.discs.extend([(offset, t.big_radius, 200.0), (offset + Vector2::new(t.spacing, 0.0), t.small_radius, 200.0)]);
    let img = render(&camera, &pose, &discs, 20.0, &look);
    let est = estimate(&camera, &img, t, &TwoCirclesOptions::default());
    eprintln!("two targets: found {} {:?}", est.found, est.warnings);
    if let Some(p) = est.cam_from_target {
        assert!(p.translation.vector.iter().all(|v| v.is_finite()));
        let first = pose.translation.vector;
        let second = pose * nalgebra::Point3::new(offset.x, offset.y, 0.0);
        let d = (p.translation.vector - first).norm().min((p.translation.vector - second.coords).norm());
        assert!(d < 0.05, "the pose is of neither target: {d} m from the nearer");
    }
}
