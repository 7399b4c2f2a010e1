//! The recursion as printed in Yue & Wang, "Ellipsoidal State Estimation for UAV Real Time
//! Target Tracking" (IEEE Access) — **for comparison only**. It is not a valid bound:
//! - its predict uses ½·APAᵀ + ½·Q (the family λ₁A₀A₀ᵀ + λ₂A₁A₁ᵀ, λ₁ + λ₂ = 1, with λ = ½),
//!   which does not contain the Minkowski sum;
//! - its "intersection" (eq. 28) is the central-cut update of the ellipsoid method, which never
//!   looks at the measurement value y:
//!   c⁺ = c − (1/n) B p, B⁺ = n/√(n²−1) B + (n/(n+1) − n/√(n²−1)) (Bp)pᵀ,
//!   p = BᵀCᵀ/√(C B Bᵀ Cᵀ), with P = BBᵀ; for n = 1 (eq. 29) the interval is halved.
//!
//! DESIGN.md §3 gives the correct mathematics, implemented in [`super::SetMembership`].

#![allow(non_snake_case)]

use super::{Estimate, LinearModel, Measurement, Result, StateFilter, StepStatus};
use crate::geometry::{ellipsoid::symmetrise, Ellipsoid, GeometryError};
use nalgebra::{Cholesky, SVector};

/// The paper's printed recursion.
#[derive(Debug, Clone)]
pub struct PaperRecursion<const N: usize, const M: usize> {
    pub model: LinearModel<N, M>,
}

impl<const N: usize, const M: usize> PaperRecursion<N, M> {
    pub fn new(model: LinearModel<N, M>) -> Self {
        Self { model }
    }
}

impl<const N: usize, const M: usize> StateFilter<N, M> for PaperRecursion<N, M> {
    fn initial(&self, set: &Ellipsoid<N>) -> Estimate<N> {
        Estimate::from_set(set, StepStatus::Update)
    }

    fn predict(&self, prior: &Estimate<N>) -> Result<Estimate<N>> {
        let A = &self.model.A;
        Ok(Estimate {
            centre: A * prior.centre + self.model.w_centre,
            shape: symmetrise((A * prior.shape * A.transpose() + self.model.Q) * 0.5),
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
        _sigma: &SVector<f64, M>,
    ) -> Result<Estimate<N>> {
        let n = N as f64;
        let mut c = predicted.centre;
        let mut P = predicted.shape;
        let mut any = false;
        for (i, y) in z.iter().enumerate() {
            if y.is_none() {
                continue;
            }
            any = true;
            let B = Cholesky::new(P).ok_or(GeometryError::NotPositiveDefinite("paper recursion"))?.l();
            let h: SVector<f64, N> = self.model.C.row(i).transpose();
            let bth = B.transpose() * h;
            let norm = bth.norm();
            if norm.is_nan() || norm <= 0.0 {
                return Err(GeometryError::NotPositiveDefinite("paper recursion").into());
            }
            let p = bth / norm;
            let Bp = B * p;
            let Bn = if N == 1 {
                c -= Bp * 0.5;
                B * 0.5
            } else {
                c -= Bp / n;
                let r = n / (n * n - 1.0).sqrt();
                B * r + Bp * p.transpose() * (n / (n + 1.0) - r)
            };
            P = symmetrise(Bn * Bn.transpose());
        }
        Ok(Estimate { centre: c, shape: P, status: if any { StepStatus::Update } else { StepStatus::Coast } })
    }

    fn region(&self, est: &Estimate<N>) -> Ellipsoid<N> {
        est.as_set()
    }
}
