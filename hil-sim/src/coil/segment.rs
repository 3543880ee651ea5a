//! Field of straight filament segments, for rectangular loops.

use super::vec3::{add, cross, dot, norm, scale, sub};
use super::MU0;

/// Field in tesla at `point_m` of a straight segment from `from_m` to
/// `to_m` carrying `current_a` in that direction (closed-form Biot-Savart).
///
/// ```text
/// B = μ0 I / 4π · (r1 × r2) (|r1| + |r2|) / (|r1| |r2| (|r1| |r2| + r1·r2)),  r_i = P - end_i
/// ```
///
/// The denominator `|r1||r2| + r1·r2` cancels for points beside the
/// segment; there it is evaluated as `|r1 × r2|² / (|r1||r2| - r1·r2)`, the
/// same number without the subtraction. On the segment's line the field is
/// zero (outside the segment) or singular (on it); both return zero.
pub fn field(from_m: [f64; 3], to_m: [f64; 3], current_a: f64, point_m: [f64; 3]) -> [f64; 3] {
    let r1 = sub(point_m, from_m);
    let r2 = sub(point_m, to_m);
    let (n1, n2) = (norm(r1), norm(r2));
    let c = cross(r1, r2);
    let c2 = dot(c, c);
    if c2 == 0.0 || n1 == 0.0 || n2 == 0.0 {
        return [0.0; 3];
    }
    let d = dot(r1, r2);
    let p = n1 * n2;
    let den = if d >= 0.0 { p + d } else { c2 / (p - d) };
    scale(
        c,
        MU0 * current_a / (4.0 * core::f64::consts::PI) * (n1 + n2) / (p * den),
    )
}

/// Field in tesla of a closed polygon of segments through `corners_m` (the
/// last corner joins the first), current flowing in corner order.
pub fn polygon_field(corners_m: &[[f64; 3]], current_a: f64, point_m: [f64; 3]) -> [f64; 3] {
    let n = corners_m.len();
    (0..n).fold([0.0; 3], |acc, i| {
        add(
            acc,
            field(corners_m[i], corners_m[(i + 1) % n], current_a, point_m),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::PI;

    #[test]
    fn long_wire_approaches_ampere() {
        // B = μ0 I / (2π d) around an infinite wire along z; at +x it is +y.
        let b = field([0.0, 0.0, -1e4], [0.0, 0.0, 1e4], 3.0, [0.02, 0.0, 0.0]);
        let want = MU0 * 3.0 / (2.0 * PI * 0.02);
        assert!((b[1] - want).abs() < 1e-9 * want);
        assert!(b[0].abs() < 1e-20 && b[2].abs() < 1e-20);
    }

    #[test]
    fn square_loop_centre() {
        // Centre of a square of side s: B = 2√2 μ0 I / (π s).
        let s = 0.2;
        let h = s / 2.0;
        let corners = [[h, h, 0.0], [-h, h, 0.0], [-h, -h, 0.0], [h, -h, 0.0]];
        let b = polygon_field(&corners, 1.0, [0.0; 3]);
        let want = 2.0 * 2f64.sqrt() * MU0 / (PI * s);
        assert!((b[2] - want).abs() < 1e-14 * want, "{} vs {want}", b[2]);
    }

    #[test]
    fn beside_the_segment_is_finite_and_on_the_line_is_zero() {
        let b = field([0.0, 0.0, -1.0], [0.0, 0.0, 1.0], 1.0, [1e-12, 0.0, 0.0]);
        // Half-length 1 at distance d: μ0 I / (2π d) / √(1 + d²).
        let want = MU0 / (2.0 * PI * 1e-12);
        assert!((b[1] - want).abs() < 1e-6 * want);
        assert_eq!(
            field([0.0, 0.0, -1.0], [0.0, 0.0, 1.0], 1.0, [0.0, 0.0, 2.0]),
            [0.0; 3]
        );
    }
}
