//! Plane geometry on points in pixel (or any 2-D) coordinates: convex hulls and polygon areas, shared by the
//! calibration figures, the coverage measures and the pose estimators.

use nalgebra::Vector2;

/// The convex hull of points (Andrew's monotone chain), counter-clockwise in pixel coordinates, without collinear
/// points; fewer than three points when they all lie on one line. Points that are not finite are skipped. (The one
/// hull of the workspace: the figures' outlines, the covered area of `evaluate` and of the culprits, seed 001's
/// ellipse classifier in `rigcal-pose`.)
pub fn convex_hull(points: &[Vector2<f64>]) -> Vec<Vector2<f64>> {
    let mut p: Vec<Vector2<f64>> = points.iter().copied().filter(|q| q.x.is_finite() && q.y.is_finite()).collect();
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>| (a - o).perp(&(b - o));
    let mut hull: Vec<Vector2<f64>> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &Vector2<f64>>> =
            if pass == 0 { Box::new(p.iter()) } else { Box::new(p.iter().rev()) };
        for q in iter {
            while hull.len() >= start + 2 && cross(&hull[hull.len() - 2], &hull[hull.len() - 1], q) <= 0.0 {
                hull.pop();
            }
            hull.push(*q);
        }
        hull.pop();
    }
    hull
}

/// The signed area of a closed polygon (shoelace): positive when its points run counter-clockwise in `(x, y)`.
pub fn polygon_area(points: &[Vector2<f64>]) -> f64 {
    let Some(&o) = points.first() else { return 0.0 };
    let n = points.len();
    let mut twice = 0.0;
    for k in 0..n {
        let (a, b) = (points[k] - o, points[(k + 1) % n] - o);
        twice += a.x * b.y - a.y * b.x;
    }
    0.5 * twice
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hull_of_a_grid_is_its_four_corners() {
        let pts: Vec<Vector2<f64>> =
            (0..5).flat_map(|i| (0..4).map(move |j| Vector2::new(i as f64 * 10.0, j as f64 * 7.0))).collect();
        let hull = convex_hull(&pts);
        assert_eq!(hull.len(), 4, "{hull:?}");
        for c in [Vector2::new(0.0, 0.0), Vector2::new(40.0, 0.0), Vector2::new(40.0, 21.0), Vector2::new(0.0, 21.0)] {
            assert!(hull.contains(&c), "{c:?} not in {hull:?}");
        }
    }

    #[test]
    fn a_square_has_its_area_with_the_sign_of_its_turn() {
        let sq = [Vector2::new(0.0, 0.0), Vector2::new(2.0, 0.0), Vector2::new(2.0, 2.0), Vector2::new(0.0, 2.0)];
        assert_eq!(polygon_area(&sq), 4.0);
        let rev: Vec<_> = sq.iter().rev().copied().collect();
        assert_eq!(polygon_area(&rev), -4.0);
        assert_eq!(polygon_area(&[]), 0.0);
    }
}
