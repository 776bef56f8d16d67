//! Plane polygons for `[payload]`: the convex hull, convexity, area, centroid, second moment
//! and containment. Pure functions over vertex lists; a polygon is closed implicitly (the last
//! vertex joins the first).

use formation_core::Vec2;

#[inline]
fn cross(a: Vec2, b: Vec2) -> f64 {
    a.x * b.y - a.y * b.x
}

/// Twice the signed area's sum term of edge `a → b` (the shoelace term `a × b`).
#[inline]
fn shoelace(a: Vec2, b: Vec2) -> f64 {
    cross(a, b)
}

/// The edges `(a, b)` of a closed polygon.
fn edges(poly: &[Vec2]) -> impl Iterator<Item = (Vec2, Vec2)> + '_ {
    (0..poly.len()).map(move |k| (poly[k], poly[(k + 1) % poly.len()]))
}

/// Signed area: > 0 for counter-clockwise vertices.
pub fn signed_area(poly: &[Vec2]) -> f64 {
    edges(poly).map(|(a, b)| shoelace(a, b)).sum::<f64>() / 2.0
}

/// The area centroid (the vertex mean for a polygon of zero area).
pub fn centroid(poly: &[Vec2]) -> Vec2 {
    let a = signed_area(poly);
    if a == 0.0 || poly.is_empty() {
        return poly.iter().sum::<Vec2>() / poly.len().max(1) as f64;
    }
    let s: Vec2 = edges(poly).map(|(p, q)| (p + q) * shoelace(p, q)).sum();
    s / (6.0 * a)
}

/// Polar second moment of area `∫ ‖r − c‖² dA` about the centroid `c`, m⁴ (a uniform plate of
/// areal density ρ has the moment of inertia ρ times this).
pub fn polar_moment(poly: &[Vec2]) -> f64 {
    let a = signed_area(poly);
    let about_origin: f64 = edges(poly)
        .map(|(p, q)| shoelace(p, q) * (p.norm_squared() + p.dot(&q) + q.norm_squared()))
        .sum::<f64>()
        / 12.0;
    // Parallel axes: J_c = J_o − A ‖c‖², with both signed alike (orientation-independent).
    (about_origin - a * centroid(poly).norm_squared()).abs()
}

/// The convex hull, counter-clockwise, without collinear vertices (Andrew's monotone chain).
/// Fewer than three points, or points on one line, give a hull of fewer than three vertices.
pub fn convex_hull(points: &[Vec2]) -> Vec<Vec2> {
    let mut p: Vec<Vec2> = points.to_vec();
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let mut hull: Vec<Vec2> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &Vec2>> =
            if pass == 0 { Box::new(p.iter()) } else { Box::new(p.iter().rev()) };
        for &q in iter {
            while hull.len() >= start + 2 {
                let (a, b) = (hull[hull.len() - 2], hull[hull.len() - 1]);
                if cross(b - a, q - a) <= 0.0 {
                    hull.pop();
                } else {
                    break;
                }
            }
            hull.push(q);
        }
        hull.pop();
    }
    hull
}

/// Why a vertex list is not a usable convex polygon.
#[derive(Debug, Clone, PartialEq)]
pub enum NotConvex {
    /// Fewer than three vertices.
    TooFew(usize),
    /// The vertices enclose no area (all on one line, or repeated).
    NoArea,
    /// The turn at this vertex goes against the others (a reflex corner).
    Reflex(usize),
    /// Every turn goes one way but the boundary winds more than once (a star).
    Winds(i64),
}

/// Checks that `poly` is a convex polygon with positive area (either orientation; collinear
/// vertices are allowed) and returns it counter-clockwise.
pub fn convex(poly: &[Vec2]) -> Result<Vec<Vec2>, NotConvex> {
    let n = poly.len();
    if n < 3 {
        return Err(NotConvex::TooFew(n));
    }
    let area = signed_area(poly);
    let scale = poly.iter().map(|p| p.norm_squared()).fold(0.0, f64::max).max(1e-300);
    if area.abs() <= 1e-12 * scale {
        return Err(NotConvex::NoArea);
    }
    let sign = area.signum();
    let mut turning = 0.0;
    for k in 0..n {
        let (a, b, c) = (poly[(k + n - 1) % n], poly[k], poly[(k + 1) % n]);
        let (e1, e2) = (b - a, c - b);
        let turn = cross(e1, e2);
        if turn * sign < -1e-12 * e1.norm() * e2.norm() {
            return Err(NotConvex::Reflex(k));
        }
        if e1.norm_squared() > 0.0 && e2.norm_squared() > 0.0 {
            turning += turn.atan2(e1.dot(&e2));
        }
    }
    let windings = (turning / std::f64::consts::TAU).round() as i64;
    if windings.abs() != 1 {
        return Err(NotConvex::Winds(windings));
    }
    let mut ccw = poly.to_vec();
    if sign < 0.0 {
        ccw.reverse();
    }
    Ok(ccw)
}

/// How far `p` lies outside the counter-clockwise convex polygon `ccw` along its worst edge's
/// outward normal, m: ≤ 0 inside or on the boundary.
pub fn outside_by(ccw: &[Vec2], p: Vec2) -> f64 {
    edges(ccw)
        .filter(|(a, b)| a != b)
        .map(|(a, b)| {
            let e = b - a;
            -cross(e, p - a) / e.norm()
        })
        .fold(f64::NEG_INFINITY, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64) -> Vec2 {
        Vec2::new(x, y)
    }

    /// A 2 × 1 rectangle with a corner at the origin.
    fn rect() -> Vec<Vec2> {
        vec![v(0.0, 0.0), v(2.0, 0.0), v(2.0, 1.0), v(0.0, 1.0)]
    }

    #[test]
    fn a_rectangle_has_its_textbook_area_centroid_and_polar_moment() {
        let r = rect();
        assert_eq!(signed_area(&r), 2.0);
        assert!((centroid(&r) - v(1.0, 0.5)).norm() < 1e-15);
        // J = A (w² + h²) / 12 = 2 · 5 / 12.
        assert!((polar_moment(&r) - 10.0 / 12.0).abs() < 1e-14);
        let mut cw = r.clone();
        cw.reverse();
        assert_eq!(signed_area(&cw), -2.0);
        assert!((polar_moment(&cw) - 10.0 / 12.0).abs() < 1e-14);
    }

    #[test]
    fn an_equilateral_triangles_polar_moment_is_its_area_times_the_side_squared_over_twelve() {
        // I_x = b h³ / 36 = I_y = h b³ / 48 = √3 s⁴ / 96, so J_c = √3 s⁴ / 48 = A s² / 12.
        let s = 2.0;
        let t = [v(0.0, 0.0), v(s, 0.0), v(s / 2.0, s * 3f64.sqrt() / 2.0)];
        assert!((polar_moment(&t) - 3f64.sqrt() * s.powi(4) / 48.0).abs() < 1e-14);
        assert!((centroid(&t) - v(1.0, 3f64.sqrt() / 3.0)).norm() < 1e-15);
    }

    #[test]
    fn the_hull_drops_interior_and_collinear_points_and_turns_counter_clockwise() {
        let pts = [v(0.0, 0.0), v(1.0, 0.0), v(2.0, 0.0), v(1.0, 0.3), v(2.0, 1.0), v(0.0, 1.0), v(1.0, 1.0)];
        let h = convex_hull(&pts);
        assert_eq!(h, vec![v(0.0, 0.0), v(2.0, 0.0), v(2.0, 1.0), v(0.0, 1.0)]);
        assert!(convex_hull(&[v(0.0, 0.0), v(1.0, 1.0), v(2.0, 2.0)]).len() < 3);
    }

    #[test]
    fn convexity_names_the_reflex_corner_and_rejects_stars_and_slivers() {
        assert_eq!(convex(&rect()).unwrap(), rect());
        let mut cw = rect();
        cw.reverse();
        assert!(signed_area(&convex(&cw).unwrap()) > 0.0);
        let dart = [v(0.0, 0.0), v(2.0, 0.0), v(1.0, 0.5), v(2.0, 1.0), v(0.0, 1.0)];
        assert_eq!(convex(&dart), Err(NotConvex::Reflex(2)));
        let line = [v(0.0, 0.0), v(1.0, 0.0), v(2.0, 0.0)];
        assert_eq!(convex(&line), Err(NotConvex::NoArea));
        assert_eq!(convex(&line[..2]), Err(NotConvex::TooFew(2)));
        // A pentagram: every turn to the left, but the boundary winds twice.
        let star: Vec<Vec2> = (0..5)
            .map(|k| k as f64 * 2.0 * std::f64::consts::TAU / 5.0)
            .map(|a| v(a.cos(), a.sin()))
            .collect();
        assert_eq!(convex(&star), Err(NotConvex::Winds(2)));
    }

    #[test]
    fn containment_is_signed_distance_past_the_worst_edge() {
        let r = rect();
        assert!(outside_by(&r, v(1.0, 0.5)) < 0.0);
        assert!((outside_by(&r, v(1.0, 0.5)) + 0.5).abs() < 1e-15);
        assert_eq!(outside_by(&r, v(2.0, 0.5)), 0.0);
        assert!((outside_by(&r, v(2.25, 0.5)) - 0.25).abs() < 1e-15);
        assert!((outside_by(&r, v(1.0, -0.1)) - 0.1).abs() < 1e-15);
    }
}
