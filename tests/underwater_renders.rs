//! Renders through a flat port (issue 11): every sub-sample's ray is traced through the port's two surfaces by
//! Snell's law, and the detected corners land where the exact housed projection puts the board's corners.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector2, Vector3};
use rigcal::board::Board;
use rigcal::camera::housing::{FlatPort, HousedCamera, Port, N_WATER};
use rigcal::camera::{Camera, ModelKind};
use rigcal::detect::{detect_board, DetectOptions};
use rigcal::synth::{render_blurred, render_blurred_housed, Appearance};

#[test]
fn a_board_rendered_through_a_flat_port_is_detected_where_the_housed_camera_projects_it() {
    let camera = Camera::new(
        ModelKind::PinholeRadtan5,
        vec![400.0, 400.0, 319.5, 239.5, -0.05, 0.01, 0.0002, -0.0001, 0.0],
        640,
        480,
    )
    .unwrap();
    // Issue 11's port: 8 cm from the optical centre, 10 mm of glass, slightly tilted.
    let port = FlatPort::new(Vector3::new(0.01, -0.005, 1.0), 0.08, 0.01, 1.0, 1.49, N_WATER).unwrap();
    let housed = HousedCamera::flat(camera.clone(), port);
    let board = Board::new("9x6".parse().unwrap(), 0.03).unwrap();
    let detect = DetectOptions::precise();
    let mut errors = Vec::new();
    let mut air_errors = Vec::new();
    for (k, (axis, tilt)) in
        [([1.0, 0.0, 0.0], 0.5), ([0.0, 1.0, 0.0], -0.45), ([1.0, 1.0, 0.0], 0.35)].iter().enumerate()
    {
        // The board's centre on the axis at 0.7 m, turned about `axis`.
        let rot = UnitQuaternion::from_scaled_axis(Vector3::from(*axis).normalize() * *tilt);
        let centre = Vector3::new(board.cols as f64 - 1.0, board.rows as f64 - 1.0, 0.0) * (0.5 * board.square);
        let cam_from_board = Isometry3::from_parts(Translation3::from(Vector3::new(0.0, 0.0, 0.7) - rot * centre), rot);
        let img = render_blurred_housed(
            &camera,
            Some(Port::Flat(port)),
            &cam_from_board,
            &board,
            &Appearance::default(),
            4,
            0.7,
        );
        let found = detect_board(&img, board.size(), &detect);
        assert!(found.found(), "view {k}: {:?}", found.note);
        let air = render_blurred(&camera, &cam_from_board, &board, &Appearance::default(), 4, 0.7);
        let in_air = detect_board(&air, board.size(), &detect);
        for ((p, o), a) in found.corners.iter().zip(board.corners()).zip(&in_air.corners) {
            let truth: Vector2<f64> = housed.project(&(cam_from_board * nalgebra::Point3::from(o)).coords).unwrap();
            errors.push((p - truth).norm());
            air_errors.push((a - truth).norm());
        }
    }
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    let max = errors.iter().copied().fold(0.0, f64::max);
    let air_mean = air_errors.iter().sum::<f64>() / air_errors.len() as f64;
    eprintln!("through the port: corner error mean {mean:.4} px, max {max:.4} px; the same boards in air {air_mean:.1} px away");
    assert!(mean < 0.01 && max < 0.05, "mean {mean}, max {max}");
    // The port matters: without it the same poses image the corners tens of pixels elsewhere.
    assert!(air_mean > 10.0, "{air_mean}");
}
