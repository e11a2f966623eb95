use super::*;

fn cameras() -> Vec<Camera> {
    vec![
        Camera::new(ModelKind::PinholeK1k2, vec![832.5, 832.53, 303.96, 206.59, -0.228, 0.19], 640, 480).unwrap(),
        Camera::new(ModelKind::PinholeRadtan4, vec![500.0, 505.0, 320.0, 240.0, -0.2, 0.05, 0.001, -0.002], 640, 480)
            .unwrap(),
        Camera::new(
            ModelKind::PinholeRadtan5,
            vec![536.07, 536.01, 342.37, 235.53, -0.2651, -0.0466, 0.00183, -0.00031, 0.2522],
            640,
            480,
        )
        .unwrap(),
        Camera::new(
            ModelKind::PinholeRational8,
            vec![600.0, 600.0, 320.0, 240.0, 0.1, -0.05, 0.001, 0.0005, 0.01, 0.2, -0.02, 0.01],
            640,
            480,
        )
        .unwrap(),
        Camera::new(ModelKind::PinholeK1k2Skew, vec![832.5, 832.53, 303.96, 206.59, 3.2045, -0.228, 0.19], 640, 480)
            .unwrap(),
    ]
}

#[test]
fn registry_rows_are_unique_and_complete() {
    for (i, m) in MODELS.iter().enumerate() {
        assert_eq!(m.kind.info().name, m.name);
        assert_eq!(ModelKind::from_name(m.name).unwrap(), m.kind);
        assert!(MODELS.iter().skip(i + 1).all(|o| o.name != m.name && o.kind != m.kind));
    }
    assert!(ModelKind::from_name("nope").is_err());
    assert!(Camera::new(ModelKind::PinholeRadtan5, vec![1.0; 4], 10, 10).is_err());
}

#[test]
fn project_unproject_round_trip() {
    let cams = cameras();
    assert!(!cams.is_empty());
    for cam in &cams {
        let mut n = 0;
        for j in 0..=12 {
            for i in 0..=16 {
                let px = Vector2::new(i as f64 * 40.0 - 0.5, j as f64 * 40.0 - 0.5);
                let Some(ray) = cam.unproject(&px) else { continue };
                let back = cam.project(&(ray * 3.0)).expect("ray projects");
                assert!((back - px).norm() < 1e-8, "{:?}: {px} -> {back}", cam.model);
                n += 1;
            }
        }
        assert!(n > 150, "{:?}: only {n} pixels unprojected", cam.model);
    }
}

#[test]
fn jacobians_match_central_differences() {
    let cams = cameras();
    assert!(!cams.is_empty());
    let points = [Vector3::new(0.1, -0.2, 1.0), Vector3::new(-0.3, 0.25, 2.0), Vector3::new(0.02, 0.01, 0.7)];
    for cam in &cams {
        for p in &points {
            let (_, jac) = cam.project_with_jacobians(p).expect("projects");
            for k in 0..3 {
                let h = 1e-6;
                let mut a = *p;
                let mut b = *p;
                a[k] += h;
                b[k] -= h;
                let num = (cam.project(&a).unwrap() - cam.project(&b).unwrap()) / (2.0 * h);
                for r in 0..2 {
                    let an = jac.d_point[(r, k)];
                    assert!(
                        (an - num[r]).abs() < 1e-5 * (1.0 + an.abs()),
                        "{:?} d_point {r},{k}: {an} vs {}",
                        cam.model,
                        num[r]
                    );
                }
            }
            for k in 0..cam.params.len() {
                let h = 1e-7 * (1.0 + cam.params[k].abs());
                let mut a = cam.clone();
                let mut b = cam.clone();
                a.params[k] += h;
                b.params[k] -= h;
                let num = (a.project(p).unwrap() - b.project(p).unwrap()) / (2.0 * h);
                for r in 0..2 {
                    let an = jac.d_params[(r, k)];
                    assert!(
                        (an - num[r]).abs() < 1e-5 * (1.0 + an.abs()),
                        "{:?} d_params {r},{k}: {an} vs {}",
                        cam.model,
                        num[r]
                    );
                }
            }
        }
    }
}

#[test]
fn fisheye_sees_beyond_ninety_degrees() {
    let cam =
        Camera::new(ModelKind::KannalaBrandt, vec![200.0, 200.0, 320.0, 240.0, 0.0, 0.0, 0.0, 0.0], 640, 480).unwrap();
    // 100 degrees off axis: theta_d = 1.745 rad, 349 px from the centre.
    let a = 100f64.to_radians();
    let p = Vector3::new(a.sin(), 0.0, a.cos());
    let px = cam.project(&p).expect("projects");
    assert!((px.x - (320.0 + 200.0 * a)).abs() < 1e-9 && (px.y - 240.0).abs() < 1e-9);
    let ray = cam.unproject(&px).expect("unprojects");
    assert!((ray - p).norm() < 1e-9);
    // On the axis, and the Jacobian there.
    let (c, jac) = cam.project_with_jacobians(&Vector3::new(0.0, 0.0, 2.0)).unwrap();
    assert!((c - Vector2::new(320.0, 240.0)).norm() < 1e-12);
    assert!((jac.d_point[(0, 0)] - 100.0).abs() < 1e-9);
}

#[test]
fn points_beyond_the_distortion_fold_do_not_project() {
    // k1 = -0.5: r (1 - 0.5 r^2) folds at r^2 = 2/3.
    let cam = Camera::new(ModelKind::PinholeK1k2, vec![500.0, 500.0, 320.0, 240.0, -0.5, 0.0], 640, 480).unwrap();
    assert!(cam.project(&Vector3::new(0.7, 0.0, 1.0)).is_some());
    assert!(cam.project(&Vector3::new(0.9, 0.0, 1.0)).is_none());
    assert!(cam.project(&Vector3::new(0.0, 0.0, -1.0)).is_none());
}
