//! Plane-to-plane projective maps (homographies): the *world* space of DESIGN.md §2, metres on
//! the ground plane, from the scene's pixels.
//!
//! A homography maps a conic to a conic exactly, so the image of a position ellipse is known
//! exactly too: an ellipse while the set lies clear of the map's vanishing line (the scene points
//! it sends to infinity, the horizon of a ground plane), unbounded otherwise.

use crate::geometry::Ellipse2;
use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};

/// `p ↦ (H·[p; 1])` dehomogenised, H a 3 × 3 matrix (any non-zero multiple is the same map).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Homography {
    pub m: Matrix3<f64>,
}

impl Homography {
    /// From nine numbers, row by row; `None` unless they are finite and the matrix is invertible
    /// (a singular one flattens the plane onto a line).
    pub fn from_row_major(v: &[f64]) -> Option<Self> {
        if v.len() != 9 || !v.iter().all(|x| x.is_finite()) {
            return None;
        }
        let m = Matrix3::from_row_slice(v);
        // Invertible relative to its own size (the scale of H is arbitrary).
        let scale = m.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        (scale > 0.0 && (m / scale).determinant().abs() > 1e-12).then_some(Self { m })
    }

    /// `p`'s image and the homogeneous weight w it was divided by; `None` on the vanishing
    /// line (w = 0), which the map sends to infinity.
    fn project(&self, p: &Vector2<f64>) -> Option<(Vector2<f64>, f64)> {
        let q = self.m * Vector3::new(p.x, p.y, 1.0);
        let w = q.z;
        (w.abs() > 1e-12 * q.xy().norm().max(1.0)).then(|| (Vector2::new(q.x / w, q.y / w), w))
    }

    /// The image of `p`; `None` on the vanishing line, which the map sends to infinity.
    pub fn apply(&self, p: &Vector2<f64>) -> Option<Vector2<f64>> {
        self.project(p).map(|(q, _)| q)
    }

    /// The map's derivative at `p` (how a small step there, a velocity, maps); `None` on the
    /// vanishing line.
    pub fn jacobian(&self, p: &Vector2<f64>) -> Option<Matrix2<f64>> {
        let (q, w) = self.project(p)?;
        let (u, v) = (q.x, q.y);
        let m = &self.m;
        Some(Matrix2::new(
            (m[(0, 0)] - u * m[(2, 0)]) / w,
            (m[(0, 1)] - u * m[(2, 1)]) / w,
            (m[(1, 0)] - v * m[(2, 0)]) / w,
            (m[(1, 1)] - v * m[(2, 1)]) / w,
        ))
    }

    /// The exact image of the ellipse `e`: the conic Q = [[A, −Ac], [−cᵀA, cᵀAc − 1]]
    /// (A = S⁻¹, the points x with [x; 1]ᵀQ[x; 1] ≤ 0) becomes H⁻ᵀQH⁻¹. `Some` when that is an
    /// ellipse (its leading 2 × 2 block definite: the set clear of the vanishing line); `None`
    /// when the set reaches the vanishing line (its image is unbounded), or for a degenerate `e`.
    pub fn map_ellipse(&self, e: &Ellipse2) -> Option<Ellipse2> {
        let a = e.shape.try_inverse()?;
        let c = e.centre;
        let ac = a * c;
        let q = Matrix3::new(a[(0, 0)], a[(0, 1)], -ac.x, a[(1, 0)], a[(1, 1)], -ac.y, -ac.x, -ac.y, c.dot(&ac) - 1.0);
        let hi = self.m.try_inverse()?;
        let mut q2 = hi.transpose() * q * hi;
        // The conic's scale is arbitrary; keep its numbers near 1.
        let scale = q2.iter().fold(0.0f64, |s, x| s.max(x.abs()));
        if !(scale.is_finite() && scale > 0.0) {
            return None;
        }
        q2 /= scale;
        let a2 = Matrix2::new(q2[(0, 0)], 0.5 * (q2[(0, 1)] + q2[(1, 0)]), 0.5 * (q2[(0, 1)] + q2[(1, 0)]), q2[(1, 1)]);
        let b2 = Vector2::new(q2[(0, 2)] + q2[(2, 0)], q2[(1, 2)] + q2[(2, 1)]) * 0.5;
        // An ellipse whose inside is where the form is negative: A₂ positive definite. (The
        // sign of H⁻ᵀQH⁻¹ is Q's: a point inside stays inside.)
        if !(a2[(0, 0)] > 0.0 && a2.determinant() > 0.0) {
            return None;
        }
        let a2i = a2.try_inverse()?;
        let centre = -(a2i * b2);
        // (x − c₂)ᵀA₂(x − c₂) ≤ c₂ᵀA₂c₂ − d₂.
        let k = centre.dot(&(a2 * centre)) - q2[(2, 2)];
        if !(k.is_finite() && k > 0.0) {
            return None;
        }
        let mut shape = a2i * k;
        let off = 0.5 * (shape[(0, 1)] + shape[(1, 0)]);
        (shape[(0, 1)], shape[(1, 0)]) = (off, off);
        Some(Ellipse2 { centre, shape })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle(cx: f64, cy: f64, r: f64) -> Ellipse2 {
        Ellipse2 { centre: Vector2::new(cx, cy), shape: Matrix2::identity() * (r * r) }
    }

    /// By hand: a scale of 0.1 m/px and a shift maps a circle of radius 20 px at (100, 50) to one
    /// of radius 2 m at (10 + 3, 5 − 1); the derivative is the scale.
    #[test]
    fn a_similarity_maps_a_circle_to_a_circle() {
        let h = Homography::from_row_major(&[0.1, 0.0, 3.0, 0.0, 0.1, -1.0, 0.0, 0.0, 1.0]).unwrap();
        assert!((h.apply(&Vector2::new(100.0, 50.0)).unwrap() - Vector2::new(13.0, 4.0)).norm() < 1e-12);
        let w = h.map_ellipse(&circle(100.0, 50.0, 20.0)).unwrap();
        assert!((w.centre - Vector2::new(13.0, 4.0)).norm() < 1e-9, "{w:?}");
        assert!((w.shape - Matrix2::identity() * 4.0).norm() < 1e-9, "{w:?}");
        assert!((h.jacobian(&Vector2::new(7.0, 9.0)).unwrap() - Matrix2::identity() * 0.1).norm() < 1e-12);
        // The same map times −2 is the same map.
        let h2 = Homography { m: h.m * -2.0 };
        let w2 = h2.map_ellipse(&circle(100.0, 50.0, 20.0)).unwrap();
        assert!((w2.centre - w.centre).norm() < 1e-9 && (w2.shape - w.shape).norm() < 1e-9);
    }

    /// A ground plane seen in perspective: every point of an ellipse's boundary maps onto the
    /// boundary of the mapped ellipse, and points inside map inside (sampled); the mapped
    /// centre is not the centre's image (a homography does not keep midpoints), but holds it.
    #[test]
    fn a_perspective_map_takes_the_boundary_to_the_boundary() {
        let h = Homography::from_row_major(&[0.05, 0.01, -4.0, 0.002, 0.12, -9.0, 0.0004, 0.003, 1.0]).unwrap();
        let e = Ellipse2 { centre: Vector2::new(160.0, 150.0), shape: Matrix2::new(900.0, 200.0, 200.0, 400.0) };
        let w = h.map_ellipse(&e).unwrap();
        let (l, v) = {
            let s = nalgebra::SymmetricEigen::new(e.shape);
            (s.eigenvalues, s.eigenvectors)
        };
        for k in 0..360 {
            let t = (k as f64).to_radians();
            let p = e.centre + v * Vector2::new(l[0].sqrt() * t.cos(), l[1].sqrt() * t.sin());
            let q = h.apply(&p).unwrap();
            assert!((w.mahalanobis2(&q) - 1.0).abs() < 1e-6, "angle {k}: {}", w.mahalanobis2(&q));
            let inner = e.centre + (p - e.centre) * 0.7;
            assert!(w.mahalanobis2(&h.apply(&inner).unwrap()) < 1.0, "angle {k}: inside maps inside");
        }
        assert!(w.mahalanobis2(&h.apply(&e.centre).unwrap()) < 1.0);
    }

    /// A set that reaches the vanishing line (the scene points where H's third row gives 0)
    /// has an unbounded image: no ellipse. A singular or non-finite matrix is no homography.
    #[test]
    fn a_set_across_the_vanishing_line_has_no_ellipse() {
        // Third row (0, 0.01, 1): the vanishing line is y = −100.
        let h = Homography::from_row_major(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.01, 1.0]).unwrap();
        assert!(h.map_ellipse(&circle(0.0, -90.0, 5.0)).is_some(), "clear of the line");
        assert!(h.map_ellipse(&circle(0.0, -90.0, 15.0)).is_none(), "across the line");
        assert!(h.apply(&Vector2::new(3.0, -100.0)).is_none());
        assert!(Homography::from_row_major(&[1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 0.0, 1.0]).is_none());
        assert!(Homography::from_row_major(&[1.0, 0.0, 0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0, 1.0]).is_none());
        assert!(Homography::from_row_major(&[1.0; 8]).is_none());
    }
}
