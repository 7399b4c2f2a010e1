//! Linear models x⁺ = A x + w, w ∈ E(0, Q); y = C x + v, |vᵢ| ≤ σᵢ — and the tracking models
//! built from physical bounds (DESIGN.md §3 "Tracking model").

#![allow(non_snake_case)]

use super::{FilterError, Result};
use nalgebra::{SMatrix, SVector};

/// A linear model with bounded noise.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearModel<const N: usize, const M: usize> {
    pub A: SMatrix<f64, N, N>,
    pub C: SMatrix<f64, M, N>,
    /// Process-noise ellipsoid shape (positive semidefinite).
    pub Q: SMatrix<f64, N, N>,
    /// Optional known process-noise centre (E(w̄, Q)).
    pub w_centre: SVector<f64, N>,
    /// Strip half-widths, one per output row.
    pub sigma: SVector<f64, M>,
}

impl<const N: usize, const M: usize> LinearModel<N, M> {
    /// Checks finiteness, σ > 0 and that Q is symmetric with no negative eigenvalue.
    pub fn validate(&self) -> Result<()> {
        let finite = self
            .A
            .iter()
            .chain(self.C.iter())
            .chain(self.Q.iter())
            .chain(self.sigma.iter())
            .chain(self.w_centre.iter())
            .all(|v| v.is_finite());
        if !finite {
            return Err(FilterError::Model("a matrix holds a non-finite value".into()));
        }
        if let Some(s) = self.sigma.iter().find(|s| **s <= 0.0) {
            return Err(FilterError::Model(format!("every sigma must be positive, got {s}")));
        }
        let asym = (self.Q - self.Q.transpose()).abs().max();
        if asym > 1e-9 * self.Q.abs().max().max(1.0) {
            return Err(FilterError::Model("process_shape must be symmetric".into()));
        }
        let ev = crate::geometry::ellipsoid::sym_eigenvalues(&self.Q);
        if ev[0] < -1e-9 * ev[N - 1].abs().max(1e-300) {
            return Err(FilterError::Model(format!(
                "process_shape must be positive semidefinite (eigenvalue {:.3e})",
                ev[0]
            )));
        }
        Ok(())
    }
}

/// The set of one-frame state changes (Δx − vΔt, Δv) of one axis reachable with any acceleration
/// profile |a(t)| ≤ a_max (not only a constant one), outer-bounded by an ellipse.
///
/// Math note: the reachable set is convex and its extreme points come from bang-bang controls
/// with one switch, which gives a lens between the corners ±(a dt²/2, a dt): in normalised
/// coordinates u = Δx/(a dt²/2), w = Δv/(a dt) its edges are u = w ± (1 − w²)/2. The ellipse with
/// semi-axes √2 along (1, 1)/√2 and ½ across contains it (the corners lie on it), at a third
/// of the area of the ellipse around the bounding box. (A piecewise-constant acceleration would
/// give only the lens's diagonal, the segment G·[−a, a] of DESIGN.md §3.)
pub fn accel_reachable_axis(dt: f64, accel_bound: f64) -> nalgebra::Matrix2<f64> {
    let hx = accel_bound * dt * dt / 2.0;
    let hv = accel_bound * dt;
    let s_uw = nalgebra::Matrix2::new(1.125, 0.875, 0.875, 1.125);
    let d = nalgebra::Matrix2::new(hx, 0.0, 0.0, hv);
    d * s_uw * d
}

/// Per-axis constant-velocity model in 2-D, state [x, y, vx, vy] (px, px/s), output [x, y].
///
/// Process set: the two axes' reachable sets ([`accel_reachable_axis`]) as one 4-D ellipsoid
/// (the product of two ellipses E₁ × E₂ lies in E(0, blockdiag(2P₁, 2P₂))), plus the
/// camera-motion error, a position box ±`ego_bound_px` per axis (in the disc of radius √2·e),
/// joined by a volume-optimal Minkowski sum.
pub fn constant_velocity_2d(dt: f64, accel_bound_px_s2: f64, ego_bound_px: f64, sigma_px: f64) -> LinearModel<4, 2> {
    let A = SMatrix::<f64, 4, 4>::new(
        1.0, 0.0, dt, 0.0, //
        0.0, 1.0, 0.0, dt, //
        0.0, 0.0, 1.0, 0.0, //
        0.0, 0.0, 0.0, 1.0,
    );
    let C = SMatrix::<f64, 2, 4>::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0);
    let s = accel_reachable_axis(dt, accel_bound_px_s2) * 2.0;
    let mut Qa = SMatrix::<f64, 4, 4>::zeros();
    for i in 0..2 {
        Qa[(i, i)] = s[(0, 0)];
        Qa[(i, i + 2)] = s[(0, 1)];
        Qa[(i + 2, i)] = s[(1, 0)];
        Qa[(i + 2, i + 2)] = s[(1, 1)];
    }
    let e2 = 2.0 * ego_bound_px * ego_bound_px;
    let Qe = SMatrix::from_diagonal(&SVector::<f64, 4>::new(e2, e2, 0.0, 0.0));
    let Q = match crate::geometry::ellipsoid::minkowski_weight(&Qa, &Qe, crate::geometry::SumCriterion::Volume) {
        Ok(Some(p)) => crate::geometry::ellipsoid::symmetrise(Qa * (1.0 + 1.0 / p) + Qe * (1.0 + p)),
        _ => Qa,
    };
    LinearModel { A, C, Q, w_centre: SVector::zeros(), sigma: SVector::<f64, 2>::new(sigma_px, sigma_px) }
}

/// Per-axis constant-acceleration model in 2-D, state [x, y, vx, vy, ax, ay], output [x, y];
/// the jerk is bounded by `jerk_bound_px_s3` (same box argument as [`constant_velocity_2d`]).
pub fn constant_acceleration_2d(dt: f64, jerk_bound_px_s3: f64, ego_bound_px: f64, sigma_px: f64) -> LinearModel<6, 2> {
    let mut A = SMatrix::<f64, 6, 6>::identity();
    for i in 0..2 {
        A[(i, i + 2)] = dt;
        A[(i, i + 4)] = dt * dt / 2.0;
        A[(i + 2, i + 4)] = dt;
    }
    let mut C = SMatrix::<f64, 2, 6>::zeros();
    C[(0, 0)] = 1.0;
    C[(1, 1)] = 1.0;
    let j = jerk_bound_px_s3;
    let hp = j * dt.powi(3) / 6.0 + ego_bound_px;
    let hv = j * dt * dt / 2.0;
    let ha = j * dt;
    let Q = SMatrix::from_diagonal(
        &(SVector::<f64, 6>::from([hp * hp, hp * hp, hv * hv, hv * hv, ha * ha, ha * ha]) * 6.0),
    );
    LinearModel { A, C, Q, w_centre: SVector::zeros(), sigma: SVector::<f64, 2>::new(sigma_px, sigma_px) }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Sampled one-frame motions under any acceleration profile bounded by a_max (one or several
    /// switches, random levels) lie in the reachable-set ellipse; its corners are tight.
    #[test]
    fn reachable_set_ellipse_contains_sampled_accelerations() {
        use rand::{Rng, SeedableRng};
        let (dt, a) = (0.04, 300.0);
        let s = accel_reachable_axis(dt, a);
        let si = s.try_inverse().unwrap();
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let sub = 200;
        let h = dt / sub as f64;
        let mut worst: f64 = 0.0;
        for trial in 0..3000 {
            // trial kinds: one switch (extremal), random bang-bang, random levels
            let switch = r.gen_range(0.0..dt);
            let sign = if r.gen_bool(0.5) { 1.0 } else { -1.0 };
            let (mut x, mut v) = (0.0, 0.0);
            for k in 0..sub {
                let t = k as f64 * h;
                let acc = match trial % 3 {
                    0 => {
                        if t < switch {
                            sign * a
                        } else {
                            -sign * a
                        }
                    }
                    1 => {
                        if r.gen_bool(0.5) {
                            a
                        } else {
                            -a
                        }
                    }
                    _ => r.gen_range(-a..a),
                };
                x += v * h + 0.5 * acc * h * h;
                v += acc * h;
            }
            let d = nalgebra::Vector2::new(x, v);
            let m = d.dot(&(si * d));
            worst = worst.max(m);
            assert!(m <= 1.0 + 1e-6, "trial {trial}: {m}");
        }
        // the extremal one-switch controls reach close to the boundary: the bound is tight
        assert!(worst > 0.9, "{worst}");
    }

    #[test]
    fn cv_model_validates() {
        let m = constant_velocity_2d(0.04, 200.0, 0.5, 3.0);
        m.validate().unwrap();
        assert_eq!(m.A[(0, 2)], 0.04);
        let mut bad = m.clone();
        bad.sigma[0] = 0.0;
        assert!(bad.validate().is_err());
        let mut bad = m;
        bad.Q[(0, 0)] = -1.0;
        assert!(bad.validate().is_err());
    }
}
