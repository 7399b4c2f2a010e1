//! Kalman filter baseline (DESIGN.md §3): the same A and C, with the covariances of the bounded
//! noise taken as uniform — E(0, Q) in n dimensions has covariance Q/(n+2), [−σ, σ] has σ²/3.
//! Its reported region is the 99% chi-square ellipse of the position (χ²₂ = 9.21): a confidence
//! region, not a guarantee.

#![allow(non_snake_case)]

use super::{Estimate, LinearModel, Measurement, Result, StateFilter, StepStatus};
use crate::geometry::{ellipsoid::symmetrise, Ellipsoid, GeometryError};
use nalgebra::SVector;

/// χ² quantile with 2 degrees of freedom at 99%.
pub const CHI2_2DOF_99: f64 = 9.210_340_371_976_18;

/// χ² quantiles at 99% for 1…8 degrees of freedom.
const CHI2_99: [f64; 8] =
    [6.634_897, 9.210_340, 11.344_867, 13.276_704, 15.086_272, 16.811_894, 18.475_307, 20.090_235];

/// The 99% χ² quantile for `dof` degrees of freedom (1…8): the scale of a `dof`-dimensional
/// 99% region of a Kalman covariance.
pub fn chi2_99(dof: usize) -> f64 {
    CHI2_99[dof.clamp(1, CHI2_99.len()) - 1]
}

/// Kalman filter; an estimate's `shape` is its covariance.
#[derive(Debug, Clone)]
pub struct Kalman<const N: usize, const M: usize> {
    pub model: LinearModel<N, M>,
    /// Scale from covariance to the reported region.
    pub region_scale: f64,
}

impl<const N: usize, const M: usize> Kalman<N, M> {
    pub fn new(model: LinearModel<N, M>) -> Self {
        Self { model, region_scale: CHI2_2DOF_99 }
    }
}

impl<const N: usize, const M: usize> StateFilter<N, M> for Kalman<N, M> {
    fn initial(&self, set: &Ellipsoid<N>) -> Estimate<N> {
        Estimate { centre: set.centre, shape: set.shape / (N as f64 + 2.0), status: StepStatus::Update }
    }

    fn predict(&self, prior: &Estimate<N>) -> Result<Estimate<N>> {
        let A = &self.model.A;
        let Qkf = self.model.Q / (N as f64 + 2.0);
        Ok(Estimate {
            centre: A * prior.centre + self.model.w_centre,
            shape: symmetrise(A * prior.shape * A.transpose() + Qkf),
            status: StepStatus::Coast,
        })
    }

    fn model(&self) -> &LinearModel<N, M> {
        &self.model
    }

    fn model_mut(&mut self) -> &mut LinearModel<N, M> {
        &mut self.model
    }

    fn update_within(
        &self,
        predicted: &Estimate<N>,
        z: &Measurement<M>,
        sigma: &SVector<f64, M>,
    ) -> Result<Estimate<N>> {
        // Sequential scalar updates (the noise rows are independent), Joseph form.
        let mut x = predicted.centre;
        let mut P = predicted.shape;
        let mut any = false;
        for (i, y) in z.iter().enumerate() {
            let Some(y) = *y else { continue };
            any = true;
            let h: SVector<f64, N> = self.model.C.row(i).transpose();
            let r = sigma[i] * sigma[i] / 3.0;
            let Ph = P * h;
            let s = h.dot(&Ph) + r;
            if s.is_nan() || s <= 0.0 || !s.is_finite() {
                return Err(GeometryError::NotPositiveDefinite("Kalman innovation variance").into());
            }
            let K = Ph / s;
            x += K * (y - h.dot(&x));
            let IKh = nalgebra::SMatrix::<f64, N, N>::identity() - K * h.transpose();
            P = symmetrise(IKh * P * IKh.transpose() + K * K.transpose() * r);
        }
        Ok(Estimate { centre: x, shape: P, status: if any { StepStatus::Update } else { StepStatus::Coast } })
    }

    fn region(&self, est: &Estimate<N>) -> Ellipsoid<N> {
        Ellipsoid::new(est.centre, est.shape * self.region_scale)
    }
}
