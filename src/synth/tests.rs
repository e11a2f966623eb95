//! Tests of the renderer against analytic coverage, and of the post-processing stages.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector2, Vector3};

use super::*;
use crate::camera::ModelKind;

fn pinhole(fx: f64, cx: f64, cy: f64, w: u32, h: u32) -> Camera {
    Camera::new(ModelKind::PinholeRadtan5, vec![fx, fx, cx, cy, 0.0, 0.0, 0.0, 0.0, 0.0], w, h).unwrap()
}

/// Length of the overlap of two intervals.
fn overlap(a0: f64, a1: f64, b0: f64, b1: f64) -> f64 {
    (a1.min(b1) - a0.max(b0)).max(0.0)
}

/// The analytic average over pixel (i, j) of a fronto-parallel board (rotation identity, z = 1) seen by an
/// undistorted pinhole: rectangle overlaps in board coordinates.
fn analytic_fronto(cam: &Camera, t: &Vector3<f64>, board: &Board, look: &Appearance, i: usize, j: usize) -> f64 {
    let (fx, cx, cy) = (cam.params[0], cam.params[2], cam.params[3]);
    let s = board.square;
    // Pixel rectangle on the board plane (z = 1): x_board = (u - cx) / fx - t.x.
    let x0 = (i as f64 - 0.5 - cx) / fx - t.x;
    let x1 = (i as f64 + 0.5 - cx) / fx - t.x;
    let y0 = (j as f64 - 0.5 - cy) / fx - t.y;
    let y1 = (j as f64 + 0.5 - cy) / fx - t.y;
    let area = (x1 - x0) * (y1 - y0);
    let m = look.margin * s;
    let (px0, px1, py0, py1) = (-s - m, board.cols as f64 * s + m, -s - m, board.rows as f64 * s + m);
    let paper = overlap(x0, x1, px0, px1) * overlap(y0, y1, py0, py1);
    let mut dark = 0.0;
    for ci in -1..board.cols as i64 {
        for cj in -1..board.rows as i64 {
            if (ci + cj).rem_euclid(2) == 0 {
                let (a, b) = (ci as f64 * s, cj as f64 * s);
                dark += overlap(x0, x1, a, a + s) * overlap(y0, y1, b, b + s);
            }
        }
    }
    (look.background * (area - paper) + look.light * (paper - dark) + look.dark * dark) / area
}

#[test]
fn fronto_parallel_render_is_exact_area_coverage() {
    let cam = pinhole(100.0, 49.5, 39.5, 100, 80);
    let board = Board { cols: 5, rows: 4, square: 0.1 };
    let look = Appearance::default();
    // Edges of the paper fall at u = 8.13 and 88.13, v = 5.87 and 75.87; cell edges at .13 and .87.
    let t = Vector3::new(-0.2137, -0.1363, 1.0);
    let pose = Isometry3::from_parts(Translation3::from(t), UnitQuaternion::identity());
    for n in [1u32, 4] {
        let img = render_view_f64(&cam, &pose, &board, &look, n);
        let mut kinds = [0usize; 3];
        for j in 0..80 {
            for i in 0..100 {
                let want = analytic_fronto(&cam, &t, &board, &look, i, j);
                let got = img[j * 100 + i];
                assert!((got - want).abs() <= 1e-9 * want.abs(), "n={n} pixel ({i},{j}): {got} vs {want}");
                let k = if want == look.background {
                    0
                } else if want == look.dark || want == look.light {
                    1
                } else {
                    2
                };
                kinds[k] += 1;
            }
        }
        // The test covers background, whole-cell and mixed pixels.
        assert!(kinds.iter().all(|&k| k > 100), "{kinds:?}");
    }
    // The f32 image agrees.
    let img = render_view(&cam, &pose, &board, &look, 4);
    let want = analytic_fronto(&cam, &t, &board, &look, 8, 40);
    assert!((img.at(8, 40) as f64 - want).abs() < 1e-4);
}

/// The fine grid used for blur before pixel integration is exact too: averaging its cells over each pixel gives
/// the pixel's exact coverage (no blur), and each fine cell matches the analytic coverage of its own area.
#[test]
fn fine_grid_cells_average_to_the_exact_pixels() {
    let cam = pinhole(100.0, 49.5, 39.5, 100, 80);
    let board = Board { cols: 5, rows: 4, square: 0.1 };
    let look = Appearance::default();
    let t = Vector3::new(-0.2137, -0.1363, 1.0);
    let pose = Isometry3::from_parts(Translation3::from(t), UnitQuaternion::identity());
    let k = BLUR_SUPERSAMPLE;
    let fine = raster::render_view_scaled(&cam, &pose, &board, &look, 4, k);
    assert_eq!(fine.len(), 100 * 80 * k * k);
    for j in 0..80 {
        for i in 0..100 {
            let mut acc = 0.0;
            for b in 0..k {
                for a in 0..k {
                    acc += fine[(j * k + b) * 100 * k + i * k + a];
                }
            }
            let want = analytic_fronto(&cam, &t, &board, &look, i, j);
            assert!((acc / (k * k) as f64 - want).abs() <= 1e-9 * want, "pixel ({i},{j})");
        }
    }
    // A cell of the fine grid is the pixel of a camera with k times the focal length, centred to match.
    let fine_cam = pinhole(100.0 * k as f64, (49.5 + 0.5) * k as f64 - 0.5, (39.5 + 0.5) * k as f64 - 0.5, 400, 320);
    for (j, i) in [(33usize, 35usize), (160, 200), (23, 351), (300, 17)] {
        let want = analytic_fronto(&fine_cam, &t, &board, &look, i, j);
        let got = fine[j * 100 * k + i];
        assert!((got - want).abs() <= 1e-9 * want, "cell ({i},{j}): {got} vs {want}");
    }
    // With blur, the mean grey level over the image is unchanged (the blur and the averaging both preserve it,
    // up to the clamped border), and an unblurred plan renders the exact pixels.
    let sharp = render_view(&cam, &pose, &board, &look, 4);
    let blurred = render_blurred(&cam, &pose, &board, &look, 4, 0.7);
    let mean = |img: &GreyImage| img.data.iter().map(|&v| v as f64).sum::<f64>() / img.data.len() as f64;
    assert!((mean(&sharp) - mean(&blurred)).abs() < 0.05, "{} vs {}", mean(&sharp), mean(&blurred));
}

/// Through a fisheye that sees beyond the board plane's horizon, the fine grid still averages to the exact pixels:
/// the pixels whose corners' rays all miss the plane (most of this image, and skipped without subdivision) are
/// the background in both.
#[test]
fn fine_grid_beyond_the_board_planes_horizon_is_background() {
    // Equidistant, 40 px per radian: the image corners are 143 degrees from the axis.
    let cam =
        Camera::new(ModelKind::KannalaBrandt, vec![40.0, 40.0, 79.5, 59.5, 0.0, 0.0, 0.0, 0.0], 160, 120).unwrap();
    let board = Board { cols: 5, rows: 4, square: 0.1 };
    let look = Appearance::default();
    // The board 60 degrees off the axis, turned 50 degrees about the camera's y axis.
    let rot = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 50f64.to_radians());
    let pose = Isometry3::from_parts(Translation3::new(0.3, -0.15, 0.5), rot);
    let k = BLUR_SUPERSAMPLE;
    let fine = raster::render_view_scaled(&cam, &pose, &board, &look, 4, k);
    let sharp = render_view_f64(&cam, &pose, &board, &look, 4);
    let plane_normal = pose.rotation * Vector3::z();
    let plane_point = pose.translation.vector;
    let (mut beyond, mut board_pixels) = (0, 0);
    for j in 0..120 {
        for i in 0..160 {
            let mut acc = 0.0;
            for b in 0..k {
                for a in 0..k {
                    acc += fine[(j * k + b) * 160 * k + i * k + a];
                }
            }
            let want = sharp[j * 160 + i];
            assert!((acc / (k * k) as f64 - want).abs() <= 1e-9 * want, "pixel ({i},{j})");
            let ray = cam.unproject(&Vector2::new(i as f64, j as f64)).unwrap().direction;
            // The ray meets the plane in front of the camera when it points to the plane's side.
            if ray.dot(&plane_normal) * plane_point.dot(&plane_normal) <= 0.0 {
                beyond += 1;
                assert_eq!(want, look.background, "pixel ({i},{j})");
            } else if want != look.background {
                board_pixels += 1;
            }
        }
    }
    eprintln!("{beyond} pixels beyond the horizon, {board_pixels} on the board");
    assert!(
        beyond > 160 * 120 / 3 && board_pixels > 1000,
        "{beyond} pixels beyond the horizon, {board_pixels} on the board"
    );
}

/// Signed area of a polygon (shoelace).
#[test]
fn tilted_board_dark_area_matches_projected_squares() {
    let cam = pinhole(400.0, 159.7, 120.2, 320, 240);
    let board = Board { cols: 7, rows: 5, square: 0.03 };
    let look = Appearance { margin: 1.0, dark: 30.0, light: 220.0, background: 220.0 };
    let rot = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.6)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), -0.4)
        * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.3);
    let centre = Vector3::new(0.09, 0.06, 0.0);
    let t = Vector3::new(0.01, -0.005, 0.75) - rot * centre;
    let pose = Isometry3::from_parts(Translation3::from(t), rot);
    assert!(corners_in_view(&cam, &board, &pose, 1.5));
    let s = board.square;
    let mut projected = 0.0;
    for ci in -1..board.cols as i64 {
        for cj in -1..board.rows as i64 {
            if (ci + cj).rem_euclid(2) != 0 {
                continue;
            }
            let (a, b) = (ci as f64 * s, cj as f64 * s);
            let quad: Vec<Vector2<f64>> = [(a, b), (a + s, b), (a + s, b + s), (a, b + s)]
                .iter()
                .map(|&(x, y)| cam.project(&(pose * Point3::new(x, y, 0.0)).coords).unwrap())
                .collect();
            projected += crate::geometry::polygon_area(&quad).abs();
        }
    }
    for n in [1u32, 4] {
        let img = render_view_f64(&cam, &pose, &board, &look, n);
        let rendered: f64 = img.iter().map(|v| (look.light - v) / (look.light - look.dark)).sum();
        assert!((rendered - projected).abs() <= 1e-6 * projected, "n={n}: {rendered} vs {projected}");
    }
}

#[test]
fn distorted_render_converges_and_matches_the_board_colours() {
    let plan = SynthPlan::default_mono();
    let cam = &plan.cameras[0].camera;
    let poses = plan.rig_from_board().unwrap();
    let pose = poses[0];
    let coarse = render_view_f64(cam, &pose, &plan.board, &plan.appearance, 4);
    let fine = render_view_f64(cam, &pose, &plan.board, &plan.appearance, 16);
    let worst = coarse.iter().zip(&fine).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(worst < 0.5, "4x4 and 16x16 sub-pixels differ by {worst} grey levels");
    // The centre of square (0, 0) is dark, of (1, 0) and (0, 1) light, of (-1, -1) dark.
    let s = plan.board.square;
    let at = |x: f64, y: f64| {
        let px = cam.project(&(pose * Point3::new(x, y, 0.0)).coords).unwrap();
        coarse[px.y.round() as usize * cam.width as usize + px.x.round() as usize]
    };
    assert_eq!(at(0.5 * s, 0.5 * s), 40.0);
    assert_eq!(at(1.5 * s, 0.5 * s), 210.0);
    assert_eq!(at(0.5 * s, 1.5 * s), 210.0);
    assert_eq!(at(-0.5 * s, -0.5 * s), 40.0);
    assert_eq!(at(-1.5 * s, 0.5 * s), 210.0); // margin
}

#[test]
fn strong_barrel_distortion_renders_with_background_beyond_the_fold() {
    let board = Board { cols: 9, rows: 6, square: 0.03 };
    let look = Appearance::default();
    let strong =
        Camera::new(ModelKind::PinholeRadtan5, vec![300.0, 300.0, 319.5, 239.5, -0.35, 0.12, 0.0, 0.0, 0.0], 640, 480)
            .unwrap();
    let poses = generate_poses(&strong, &board, 3, 50.0, 5).unwrap();
    let s = board.square;
    let mut checked = 0;
    for p in &poses {
        let img = render_view(&strong, p, &board, &look, 4);
        assert!(img.data.iter().all(|v| v.is_finite() && (40.0..=210.0).contains(v)));
        let corners = project_corners(&strong, &board, p);
        assert!(corners.iter().all(|c| c.is_some_and(|c| strong.contains(&c))));
        // Where the forward projection puts a cell's centre, the render shows the cell's colour (for cells large
        // enough that the pixel there lies wholly inside them).
        for ci in -1..board.cols as i64 {
            for cj in -1..board.rows as i64 {
                let proj = |x: f64, y: f64| strong.project(&(p * Point3::new(x, y, 0.0)).coords).unwrap();
                let (x, y) = ((ci as f64 + 0.5) * s, (cj as f64 + 0.5) * s);
                let c = proj(x, y);
                let half_sides =
                    [proj(x - 0.5 * s, y), proj(x + 0.5 * s, y), proj(x, y - 0.5 * s), proj(x, y + 0.5 * s)];
                if half_sides.iter().any(|q| (q - c).norm() < 3.0) || !strong.contains(&c) {
                    continue;
                }
                let want = if (ci + cj).rem_euclid(2) == 0 { look.dark } else { look.light };
                assert_eq!(
                    img.at(c.x.round() as usize, c.y.round() as usize) as f64,
                    want,
                    "cell ({ci},{cj}) at {c:?}"
                );
                checked += 1;
            }
        }
    }
    assert!(checked > 150, "{checked}");
    // A model that folds at a normalised radius of 0.816 (distorted radius 0.544, 163 px): the image corners
    // lie beyond the fold, unproject to nothing and get the background even with the board filling the view.
    let folding =
        Camera::new(ModelKind::PinholeRadtan5, vec![300.0, 300.0, 319.5, 239.5, -0.5, 0.0, 0.0, 0.0, 0.0], 640, 480)
            .unwrap();
    assert!(folding.unproject(&Vector2::new(0.0, 0.0)).is_none());
    let big = Board { cols: 40, rows: 30, square: 0.05 };
    let near = Isometry3::from_parts(Translation3::new(-1.0, -0.75, 0.3), UnitQuaternion::identity());
    let img = render_view(&folding, &near, &big, &look, 4);
    assert_eq!(img.at(0, 0), 110.0);
    assert_eq!(img.at(639, 479), 110.0);
    assert!(img.at(320, 240) != 110.0);
}

#[test]
fn noise_has_the_requested_sigma_and_follows_the_seed() {
    let flat = GreyImage::new(256, 256, 100.0);
    let mut a = flat.clone();
    add_noise(&mut a, 2.0, 9);
    let mut b = flat.clone();
    add_noise(&mut b, 2.0, 9);
    let mut c = flat.clone();
    add_noise(&mut c, 2.0, 10);
    assert_eq!(a, b);
    assert_ne!(a, c);
    let n = a.data.len() as f64;
    let mean = a.data.iter().map(|&v| v as f64).sum::<f64>() / n;
    let sd = (a.data.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    assert!((mean - 100.0).abs() < 0.03, "{mean}");
    assert!((sd - 2.0).abs() < 0.02, "{sd}");
    // Quantised to 8 bit the spread stays close to sigma (rounding adds 1/12 to the variance).
    let q = quantise_u8(&a);
    let qm = q.iter().map(|&v| v as f64).sum::<f64>() / n;
    let qsd = (q.iter().map(|&v| (v as f64 - qm).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    assert!((qsd - (4.0f64 + 1.0 / 12.0).sqrt()).abs() < 0.03, "{qsd}");
}

/// The 50 % crossing of a row profile between its dark and light levels, by linear interpolation.
fn crossing(row: &[f32], dark: f64, light: f64) -> f64 {
    let half = 0.5 * (dark + light);
    for x in 0..row.len() - 1 {
        let (a, b) = (row[x] as f64, row[x + 1] as f64);
        if (a - half) * (b - half) <= 0.0 && a != b {
            return x as f64 + (half - a) / (b - a);
        }
    }
    f64::NAN
}

/// The edge position from the dark mass of a row (dark on the left from the image edge at -0.5).
fn mass_edge(row: &[f32], dark: f64, light: f64) -> f64 {
    -0.5 + row.iter().map(|&v| (light - v as f64) / (light - dark)).sum::<f64>()
}

#[test]
fn blur_keeps_a_step_edge_in_place() {
    let (dark, light) = (40.0f32, 210.0f32);
    for edge in [30.5, 30.0, 30.3, 29.8] {
        let mut img = GreyImage::new(64, 8, light);
        for y in 0..8 {
            for x in 0..64 {
                let cover = (edge - (x as f64 - 0.5)).clamp(0.0, 1.0) as f32; // dark share of the pixel
                img.data[y * 64 + x] = dark * cover + light * (1.0 - cover);
            }
        }
        for sigma in [0.7, 1.3, 2.5, 4.0] {
            let blurred = gaussian_blur(&img, sigma);
            for y in [0, 4, 7] {
                let row = &blurred.data[y * 64..(y + 1) * 64];
                let x = crossing(row, dark as f64, light as f64);
                // At a pixel boundary or centre the sampled profile is antisymmetric about the edge, so its 50 %
                // crossing is exactly the edge. At other positions the samples of a (blurred) ramp are not
                // symmetric about it and interpolation is off by up to a few hundredths of a pixel, blur or not;
                // there the blur must keep the edge's dark mass (its area position) in place instead.
                if edge == 30.5 || edge == 30.0 {
                    assert!((x - edge).abs() < 1e-3, "edge {edge} sigma {sigma}: crossing at {x}");
                } else {
                    assert!((x - edge).abs() < 0.05, "edge {edge} sigma {sigma}: crossing at {x}");
                }
                let m = mass_edge(row, dark as f64, light as f64);
                assert!((m - edge).abs() < 1e-3, "edge {edge} sigma {sigma}: mass edge at {m}");
            }
        }
    }
    for sigma in [0.7, 2.5] {
        // A flat image stays flat (weights sum to one, borders clamped).
        let flat = gaussian_blur(&GreyImage::new(16, 16, 77.0), sigma);
        assert!(flat.data.iter().all(|v| (v - 77.0).abs() < 1e-4));
        // Blur is separable and isotropic: a vertical edge blurs like a horizontal one.
        let mut a = GreyImage::new(20, 20, 0.0);
        let mut b = GreyImage::new(20, 20, 0.0);
        for i in 0..20 {
            for k in 0..10 {
                a.data[i * 20 + k] = 100.0;
                b.data[k * 20 + i] = 100.0;
            }
        }
        let (a, b) = (gaussian_blur(&a, sigma), gaussian_blur(&b, sigma));
        for i in 0..20 {
            for k in 0..20 {
                assert!((a.at(k, i) - b.at(i, k)).abs() < 1e-4);
            }
        }
    }
}

#[test]
fn plan_check_names_bad_settings() {
    let ok = SynthPlan::default_mono();
    ok.check().unwrap();
    type Change = Box<dyn Fn(&mut SynthPlan)>;
    let cases: Vec<(Change, &str)> = vec![
        (Box::new(|p| p.views = ViewSpec::Generated { count: 0, options: PoseOptions::default() }), "at least 1 view"),
        (Box::new(|p| p.views = ViewSpec::Explicit(vec![])), "at least 1 view"),
        (Box::new(|p| p.blur = -0.5), "blur"),
        (Box::new(|p| p.blur = f64::NAN), "blur"),
        (Box::new(|p| p.subsamples = 0), "subsamples"),
        (Box::new(|p| p.subsamples = 17), "subsamples"),
        (Box::new(|p| p.noise = -1.0), "noise"),
        (Box::new(|p| p.gradient = 1.0), "gradient"),
        (Box::new(|p| p.bit_depth = 12), "bit depth"),
        (
            Box::new(|p| {
                p.bit_depth = 16;
                p.format = OutputFormat::Jpeg { quality: 90 }
            }),
            "JPEG",
        ),
        (Box::new(|p| p.format = OutputFormat::Jpeg { quality: 0 }), "quality"),
        (Box::new(|p| p.cameras[0].camera.width = 0), "no pixels"),
        (Box::new(|p| p.cameras.clear()), "at least one camera"),
        (Box::new(|p| p.board.square = 0.0), "square"),
        (Box::new(|p| p.board.cols = 1), "inner corners"),
        (Box::new(|p| p.appearance.dark = 300.0), "dark"),
        (Box::new(|p| p.appearance.margin = -1.0), "margin"),
        (Box::new(|p| p.cameras[0].cam_from_rig = Isometry3::translation(0.1, 0.0, 0.0)), "identity"),
        (
            Box::new(|p| {
                p.views = ViewSpec::Generated {
                    count: 3,
                    options: PoseOptions { max_tilt_deg: 95.0, ..PoseOptions::default() },
                }
            }),
            "tilt",
        ),
    ];
    for (change, needle) in cases {
        let mut p = ok.clone();
        change(&mut p);
        let e = p.check().unwrap_err();
        assert!(matches!(e, Error::InvalidArgument(_)), "{e:?}");
        assert!(e.to_string().contains(needle), "expected '{needle}' in: {e}");
    }
}

#[test]
fn a_non_central_camera_renders_from_its_rays_origins() {
    // The offset pinhole is the central pinhole of a camera frame shifted by OFFSET: both must render the same
    // image (the rays' origins are used, not the camera's origin).
    use crate::camera::testing::{OFFSET, OFFSET_PINHOLE};
    let ex = OFFSET_PINHOLE.examples[0];
    let odd = Camera::new(OFFSET_PINHOLE.kind(), ex.params.to_vec(), ex.width, ex.height).unwrap();
    let central = Camera::new(ModelKind::PinholeK1k2, ex.params.to_vec(), ex.width, ex.height).unwrap();
    let board = Board { cols: 7, rows: 5, square: 0.04 };
    let look = Appearance::default();
    let pose = Isometry3::from_parts(
        Translation3::new(-0.12, -0.08, 0.5),
        UnitQuaternion::from_euler_angles(0.2, -0.15, 0.05),
    );
    let shifted = Translation3::from(-Vector3::from(OFFSET)) * pose;
    let a = render_view_f64(&odd, &pose, &board, &look, 2);
    let b = render_view_f64(&central, &shifted, &board, &look, 2);
    let worst = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    assert!(worst < 1e-6, "largest difference {worst}");
    // And the shift matters: the central camera at the unshifted pose sees another image.
    let c = render_view_f64(&central, &pose, &board, &look, 2);
    assert!(a.iter().zip(&c).any(|(x, y)| (x - y).abs() > 10.0));
}

/// A disc seen fronto-parallel by an undistorted pinhole: its image is a disc of radius `f r / z`, so the
/// rendered contrast summed over the image is that disc's area (in pixels) times the contrast, and pixels well
/// inside and outside take the exact values.
#[test]
fn planar_disc_has_the_area_of_its_image() {
    let cam = pinhole(400.0, 63.7, 64.2, 128, 128);
    let (r, z) = (0.1, 1.0);
    let disc = move |x: f64, y: f64| if x * x + y * y <= r * r { 200.0 } else { 50.0 };
    let pose = Isometry3::translation(0.013, -0.021, z);
    let img = render_planar(&cam, &pose, &disc, 10.0, 16);
    let excess: f64 = img.data.iter().map(|&v| v as f64 - 50.0).sum();
    let radius_px = 400.0 * r / z;
    let want = std::f64::consts::PI * radius_px * radius_px * 150.0;
    assert!((excess / want - 1.0).abs() < 2e-4, "area ratio {}", excess / want);
    // The centre of the image of the disc's centre, and a pixel far outside.
    let (cu, cv): (f64, f64) = (63.7 + 400.0 * 0.013, 64.2 - 400.0 * 0.021);
    assert_eq!(img.at(cu.round() as usize, cv.round() as usize), 200.0);
    assert_eq!(img.at(2, 2), 50.0);
}

/// Rays that miss the plane (behind the camera) get the background.
#[test]
fn planar_misses_get_the_background() {
    let cam = pinhole(100.0, 31.5, 31.5, 64, 64);
    // The plane seen edge-on from above its upper half: camera rotated so that half the rays go away from it.
    let pose = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 1.0),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
    );
    let img = render_planar(&cam, &pose, &|_: f64, _: f64| 100.0, 7.0, 4);
    assert!(img.data.contains(&7.0) && img.data.contains(&100.0));
}
