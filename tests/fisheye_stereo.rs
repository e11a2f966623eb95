//! Fisheye stereo rectification on exact synthetic pairs: two 185-degree-plus cameras of different models
//! (Kannala-Brandt and double sphere), a known baseline and rotation. Longitude-latitude rectification puts
//! corresponding points on one row (one column for a vertical pair) over the whole field of view, and the point of a
//! rectified pixel and its angular disparity is the true point; perspective rectification of such a pair takes a
//! field of view where alpha does not apply; the maps (dense and tiled) are built from the rectified rays.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector2, Vector3};
use rigcal::camera::{Camera, ModelKind};
use rigcal::rectify::{
    stereo_rectify, stereo_rectify_with, Field, FieldChoice, Layout, OutputRays, RectifyOptions, StereoProjection,
    TileFit, TiledMap, UndistortMap, DEFAULT_PERSPECTIVE_FOV_DEG,
};

/// Largest row difference of corresponding points after rectification, pixels (the brief's bound).
const ROW_TOLERANCE_PX: f64 = 1e-6;
/// Largest distance of a reprojected point from the truth, relative to its distance.
const POINT_TOLERANCE: f64 = 1e-7;
/// Baseline, metres.
const BASELINE: f64 = 0.12;

/// A circular Kannala-Brandt fisheye: the 185-degree image circle (radius about 390 px) inside an 800x800 image.
fn kannala_brandt() -> Camera {
    Camera::new(ModelKind::KannalaBrandt, vec![240.0, 240.5, 399.2, 400.3, 0.01, -0.004, 0.0008, -0.0001], 800, 800)
        .unwrap()
}

/// A double-sphere fisheye (the TUM lens of the model's paper, scaled to 800x800): about 195 degrees.
fn double_sphere() -> Camera {
    Camera::new(
        ModelKind::from_name("double-sphere").unwrap(),
        vec![245.0, 244.9, 398.4, 401.0, -0.175, 0.5907],
        800,
        800,
    )
    .unwrap()
}

/// `cam1_from_cam0` of a pair whose camera 1 sits `BASELINE` along `axis` (in camera 0's frame, roughly), turned by
/// a few degrees about an oblique axis and moved a little off the baseline axis.
fn relative(axis: Vector3<f64>) -> Isometry3<f64> {
    let rot = UnitQuaternion::from_scaled_axis(Vector3::new(0.03, -0.06, 0.02));
    let centre1_in_cam0 = axis * BASELINE + Vector3::new(0.004, -0.006, 0.003);
    // cam1_from_cam0 = (R, t) with camera 1's centre c: t = -R c.
    Isometry3::from_parts(Translation3::from(-(rot * centre1_in_cam0)), rot)
}

/// Points in camera 0's frame on rays from the axis out to 95 degrees (every 5 degrees, 12 azimuths), at 0.4 to 12
/// metres.
fn points() -> Vec<Vector3<f64>> {
    let mut out = Vec::new();
    for (k, theta_deg) in (0..=19).map(|i| i as f64 * 5.0).enumerate() {
        for j in 0..12 {
            let phi = (j as f64 * 30.0 + k as f64 * 7.0).to_radians();
            let t = theta_deg.to_radians();
            let dir = Vector3::new(t.sin() * phi.cos(), t.sin() * phi.sin(), t.cos());
            out.push(dir * (0.4 + 1.1 * ((j + 3 * k) % 11) as f64));
        }
    }
    out
}

fn in_image(cam: &Camera, p: &Vector2<f64>) -> bool {
    p.x >= -0.5 && p.y >= -0.5 && p.x <= cam.width as f64 - 0.5 && p.y <= cam.height as f64 - 0.5
}

/// The off-axis angle of a point of camera 0, degrees.
fn off_axis_deg(p: &Vector3<f64>) -> f64 {
    p.xy().norm().atan2(p.z).to_degrees()
}

#[test]
fn equirectangular_rectification_puts_corresponding_points_on_one_row_over_the_whole_field_of_view() {
    let (c0, c1) = (kannala_brandt(), double_sphere());
    for (axis, layout) in [(Vector3::x(), Layout::Horizontal), (-Vector3::y(), Layout::Vertical)] {
        let rel = relative(axis);
        let options = RectifyOptions::default_for(StereoProjection::Equirectangular);
        let rect = stereo_rectify_with(&c0, &c1, &rel, &options).unwrap();
        assert_eq!((rect.layout, rect.projection), (layout, StereoProjection::Equirectangular));
        assert!(rect.q.is_none());
        // The cover of two fisheyes wider than 180 degrees: the whole half-space in front, 180 degrees across.
        let Field::FovRad(fov) = rect.field else { panic!("{:?}", rect.field) };
        assert!(fov.to_degrees() > 175.0 && fov.to_degrees() <= 180.0 + 1e-9, "{}", fov.to_degrees());
        let (mut worst_row, mut worst_point, mut n, mut wide, mut widest) = (0f64, 0f64, 0, 0, 0f64);
        for p0 in points() {
            let p1 = rel * nalgebra::Point3::from(p0);
            let (Some(px0), Some(px1)) = (c0.project(&p0), c1.project(&p1.coords)) else {
                continue;
            };
            if !in_image(&c0, &px0) || !in_image(&c1, &px1) {
                continue;
            }
            let r0 = rect.rectify_point(&c0, 0, &px0).unwrap();
            let r1 = rect.rectify_point(&c1, 1, &px1).unwrap();
            let (row_diff, d) = match layout {
                Layout::Horizontal => ((r0.y - r1.y).abs(), r0.x - r1.x),
                Layout::Vertical => ((r0.x - r1.x).abs(), r0.y - r1.y),
            };
            worst_row = worst_row.max(row_diff);
            // The point of the rectified pixel and its disparity, in camera 0's rectified frame.
            let truth = rect.r1 * p0;
            let got = rect.reproject(r0.x, r0.y, d).unwrap();
            worst_point = worst_point.max((got - truth).norm() / truth.norm());
            n += 1;
            let off = off_axis_deg(&p0);
            wide += usize::from(off >= 80.0);
            widest = widest.max(off);
        }
        eprintln!(
            "{layout:?} equirectangular, fov {:.2} deg, f {:.3} px/rad: {n} points (up to {widest:.0} degrees off axis, \
             {wide} at 80 or more), worst row difference {worst_row:.2e} px, worst relative point error \
             {worst_point:.2e}",
            fov.to_degrees(),
            rect.p1[(0, 0)]
        );
        assert!(n > 150 && wide >= 20 && widest >= 90.0, "{n} {wide} {widest}");
        assert!(worst_row < ROW_TOLERANCE_PX, "{layout:?}: row difference {worst_row}");
        assert!(worst_point < POINT_TOLERANCE, "{layout:?}: point error {worst_point}");
    }
}

#[test]
fn perspective_rectification_of_a_fisheye_pair_takes_a_field_of_view_where_alpha_does_not_apply() {
    let (c0, c1) = (kannala_brandt(), double_sphere());
    let rel = relative(Vector3::x());
    // Alpha needs the image borders in front of the rectified cameras: a circular fisheye's border is not.
    let err = stereo_rectify(&c0, &c1, &rel, 0.0, None).unwrap_err().to_string();
    assert!(err.contains("does not unproject"), "{err}");
    let rect =
        stereo_rectify_with(&c0, &c1, &rel, &RectifyOptions::default_for(StereoProjection::Perspective)).unwrap();
    assert_eq!(rect.field, Field::FovRad(DEFAULT_PERSPECTIVE_FOV_DEG.to_radians()));
    // f = W / (2 tan(60 deg)), centred.
    let f = 800.0 / (2.0 * 60f64.to_radians().tan());
    assert!((rect.p1[(0, 0)] - f).abs() < 1e-9 && (rect.p1[(0, 2)] - 399.5).abs() < 1e-12);
    // The 120-degree view of a 185-degree lens sees the source everywhere: the sampled valid regions are whole.
    for v in [rect.valid1, rect.valid2] {
        assert_eq!((v.x, v.y, v.width, v.height), (0, 0, 800, 800), "{v:?}");
    }
    // Rows agree for the points in front, as for any perspective pair; Q gives them back.
    let mut n = 0;
    for p0 in points() {
        let p1 = (rel * nalgebra::Point3::from(p0)).coords;
        let (Some(px0), Some(px1)) = (c0.project(&p0), c1.project(&p1)) else {
            continue;
        };
        let (Some(r0), Some(r1)) = (rect.rectify_point(&c0, 0, &px0), rect.rectify_point(&c1, 1, &px1)) else {
            continue;
        };
        assert!((r0.y - r1.y).abs() < ROW_TOLERANCE_PX, "{p0}: {} vs {}", r0.y, r1.y);
        let got = rect.reproject(r0.x, r0.y, r0.x - r1.x).unwrap();
        let truth = rect.r1 * p0;
        assert!((got - truth).norm() < POINT_TOLERANCE * truth.norm(), "{got} vs {truth}");
        n += 1;
    }
    assert!(n > 100, "{n}");
    // A given field of view; the limits of each projection.
    let fov = |projection, deg| {
        let options = RectifyOptions { projection, field: FieldChoice::FovDeg(deg), size: Some((640, 320)) };
        stereo_rectify_with(&c0, &c1, &rel, &options)
    };
    assert!(fov(StereoProjection::Perspective, 150.0).is_ok());
    assert!(fov(StereoProjection::Perspective, 180.0).is_err());
    let eq = fov(StereoProjection::Equirectangular, 180.0).unwrap();
    assert!((eq.p1[(0, 0)] - 640.0 / std::f64::consts::PI).abs() < 1e-9);
    let msg = fov(StereoProjection::Equirectangular, 200.0).unwrap_err().to_string();
    assert!(msg.contains("at most 180"), "{msg}");
    let alpha =
        RectifyOptions { projection: StereoProjection::Equirectangular, field: FieldChoice::Alpha(0.0), size: None };
    assert!(stereo_rectify_with(&c0, &c1, &rel, &alpha).unwrap_err().to_string().contains("alpha"));
}

#[test]
fn dense_and_tiled_maps_are_built_from_the_rectified_rays() {
    let (c0, c1) = (kannala_brandt(), double_sphere());
    let rel = relative(Vector3::x());
    let options = RectifyOptions {
        projection: StereoProjection::Equirectangular,
        field: FieldChoice::FovDeg(180.0),
        size: Some((480, 480)),
    };
    let rect = stereo_rectify_with(&c0, &c1, &rel, &options).unwrap();
    for (i, cam) in [(0, &c0), (1, &c1)] {
        let rays = rect.rays(i);
        let map = rect.map(cam, i).unwrap();
        assert_eq!((map.width, map.height), (480, 480));
        // Every map entry is the projection of its rectified pixel's ray, and the rectified pixel of that source
        // pixel is the map's pixel again.
        let mut checked = 0;
        for (v, u) in [(0usize, 0usize), (240, 240), (100, 400), (470, 13), (239, 1)] {
            let (x, y) = (map.map_x[v * 480 + u], map.map_y[v * 480 + u]);
            match rays.ray(u as f64, v as f64).and_then(|r| cam.project(&r)) {
                Some(p) => {
                    assert!((p.x - x as f64).abs() < 1e-3 && (p.y - y as f64).abs() < 1e-3, "{i} ({u}, {v})");
                    let back = rect.rectify_point(cam, i, &p).unwrap();
                    assert!((back - Vector2::new(u as f64, v as f64)).norm() < 1e-6, "{i} ({u}, {v}): {back}");
                    checked += 1;
                }
                None => assert!(x.is_nan() && y.is_nan()),
            }
        }
        assert!(checked >= 3, "{checked}");
        // The tiled map of the same rays meets its bound at every pixel.
        let exact = UndistortMap::exact(cam, &rays).unwrap();
        let (mut tiled, stats, _) = TiledMap::build_auto(cam, &rays, TileFit::LeastSquares, 0.05).unwrap();
        let e = tiled.verify(&exact, 0.05).unwrap();
        eprintln!(
            "camera {i}: tiled equirectangular map order {} tile {}, {} fallback tiles, max {:.4} px, {} of {} bytes",
            tiled.order,
            tiled.tile,
            stats.fallback_tiles,
            e.max_px,
            tiled.memory_bytes(),
            exact.memory_bytes()
        );
        assert!(e.max_px <= 0.05 && e.mismatched == 0, "{e:?}");
        assert!(tiled.memory_bytes() * 10 < exact.memory_bytes());
    }
}

#[test]
fn an_equirectangular_rectification_round_trips_through_the_calibration_file_and_bad_entries_are_refused() {
    use rigcal::calibfile::{CalibrationFile, CameraEntry, Provenance, RectificationEntry};
    let (c0, c1) = (kannala_brandt(), double_sphere());
    let rel = relative(Vector3::x());
    let rect =
        stereo_rectify_with(&c0, &c1, &rel, &RectifyOptions::default_for(StereoProjection::Equirectangular)).unwrap();
    let mut file = CalibrationFile::new(
        vec![
            CameraEntry::new("left", &c0, None, Some(&Isometry3::identity())),
            CameraEntry::new("right", &c1, None, Some(&rel)),
        ],
        Provenance::now(None, 0, 0, 0.0),
    );
    file.rectification.push(RectificationEntry::new("left", "right", &rect));
    let text = file.to_yaml().unwrap();
    assert!(text.contains("projection: equirectangular") && text.contains("fov_rad:"), "{text}");
    let section = &text[text.find("rectification:").unwrap()..];
    assert!(!section.contains("Q:") && !section.contains("alpha:"), "{section}");
    let back = CalibrationFile::from_yaml(&text, std::path::Path::new("fisheye.yaml")).unwrap();
    assert_eq!(back.rectification[0].rectification().unwrap(), rect);
    // Alpha with equirectangular, no field at all, and a perspective entry without Q are refused, naming the pair.
    let refused = |edit: &dyn Fn(&str) -> String, what: &str| {
        let err = CalibrationFile::from_yaml(&edit(&text), std::path::Path::new("bad.yaml")).unwrap_err().to_string();
        assert!(err.contains("bad.yaml") && err.contains("left-right") && err.contains(what), "{err}");
    };
    let with_fov_line = |t: &str, line: &str| {
        t.lines().map(|l| if l.contains("fov_rad:") { line } else { l }).collect::<Vec<_>>().join("\n")
    };
    refused(&|t| with_fov_line(t, "  alpha: 0.0"), "alpha applies to perspective");
    let without_fov = |t: &str| t.lines().filter(|l| !l.contains("fov_rad")).collect::<Vec<_>>().join("\n");
    refused(&without_fov, "neither alpha nor fov_rad");
    refused(&|t| t.replace("projection: equirectangular", "projection: perspective"), "needs its Q");
}

mod common;

#[test]
fn real_omnidirectional_pair_rectifies_both_ways_and_the_rig_no_longer_warns() {
    // OpenCV's omnidirectional stereo corners (no images), double-sphere cameras calibrated by the rig solver.
    let Some(inputs) = common::opencv_omnidir_stereo_rig_inputs(ModelKind::from_name("double-sphere").unwrap()) else {
        return;
    };
    let mut cal = rigcal::calib::rig::calibrate_rig(&inputs, &Default::default()).unwrap();
    // The rig's own rectification: alpha 0 does not apply to these cameras (their borders are beyond 84 degrees),
    // so the pair is rectified at 120 degrees instead of a warning.
    let pairs = rigcal::pipeline::rig::rectify_pairs(&mut cal, &inputs, 0.0);
    assert!(cal.warnings.is_empty(), "{:?}", cal.warnings);
    let rig_rect = pairs[0].rect.clone().unwrap();
    assert_eq!(rig_rect.field, Field::FovRad(DEFAULT_PERSPECTIVE_FOV_DEG.to_radians()));
    let (c0, c1) = (&cal.cameras[0].camera, &cal.cameras[1].camera);
    let rel = cal.cameras[1].cam_from_rig * cal.cameras[0].cam_from_rig.inverse();
    let eq =
        stereo_rectify_with(c0, c1, &rel, &RectifyOptions::default_for(StereoProjection::Equirectangular)).unwrap();
    let mut figures = Vec::new();
    for rect in [&rig_rect, &eq] {
        let mut errors = Vec::new();
        for (v0, v1) in inputs[0].views.iter().zip(&inputs[1].views) {
            for (p0, p1) in v0.view.image.iter().zip(&v1.view.image) {
                errors.extend(rect.epipolar_error(c0, c1, p0, p1));
            }
        }
        let (median, p95) = rigcal::stats::median_p95(&errors).unwrap();
        let f = rect.p1[(0, 0)];
        eprintln!(
            "opencv-omnidir-points, double sphere, rig RMS {:.4} px, baseline {:.4} m: {} ({:?}, f {f:.2}): {} of {} \
             corner pairs, epipolar error median {median:.4} px ({:.3} mrad), p95 {p95:.4} px ({:.3} mrad)",
            cal.rms_px,
            rel.translation.vector.norm(),
            rect.projection.name(),
            rect.field,
            errors.len(),
            39 * 48,
            1e3 * median / f,
            1e3 * p95 / f
        );
        assert_eq!(errors.len(), 39 * 48, "every corner pair rectifies");
        figures.push((median / f, p95 / f));
    }
    // Measured (December 2026): rig RMS 0.505 px; perspective 0.311 / 1.100 px, equirectangular 0.276 / 0.828 px.
    assert!(cal.rms_px < 0.6, "{}", cal.rms_px);
    assert!(figures[1].0 < 2e-3 && figures[1].1 < 5e-3, "{figures:?}");
    // In angle, longitude-latitude rows spread the same errors less than a pinhole's off axis.
    assert!(figures[1].1 < figures[0].1, "{figures:?}");
}
