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

/// Per-axis constant-velocity model in 2-D, state [x, y, vx, vy] (px, px/s), output [x, y].
///
/// Process bound: over one frame, any acceleration with |aᵢ(t)| ≤ a_max moves the state by
/// Δx − vΔt ∈ [−a_max dt²/2, a_max dt²/2] and Δv ∈ [−a_max dt, a_max dt] per axis (this box
/// holds for an acceleration that varies within the frame, not only a piecewise-constant one),
/// plus the camera-motion error bound on position. The 4-D box lies in diag(4·halfwidth²).
pub fn constant_velocity_2d(dt: f64, accel_bound_px_s2: f64, ego_bound_px: f64, sigma_px: f64) -> LinearModel<4, 2> {
    let A = SMatrix::<f64, 4, 4>::new(
        1.0, 0.0, dt, 0.0, //
        0.0, 1.0, 0.0, dt, //
        0.0, 0.0, 1.0, 0.0, //
        0.0, 0.0, 0.0, 1.0,
    );
    let C = SMatrix::<f64, 2, 4>::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0);
    let hp = accel_bound_px_s2 * dt * dt / 2.0 + ego_bound_px;
    let hv = accel_bound_px_s2 * dt;
    let Q = SMatrix::from_diagonal(&(SVector::<f64, 4>::new(hp * hp, hp * hp, hv * hv, hv * hv) * 4.0));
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
