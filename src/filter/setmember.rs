//! The ellipsoidal set-membership filter (DESIGN.md §3): predict by the outer ellipsoid of the
//! Minkowski sum A·E ⊕ E(w̄, Q), update by sequential trimmed strips, one per output row.
//! Whenever the true noise lies in its bounds, the returned set contains the true state.

#![allow(non_snake_case)]

use super::{Estimate, LinearModel, Measurement, Result, StateFilter, StepStatus};
use crate::geometry::{Ellipsoid, StripOutcome, SumCriterion};
use nalgebra::SVector;

/// Default [`SetMembership::numeric_margin`].
pub const DEFAULT_NUMERIC_MARGIN: f64 = 1e-9;

/// Set-membership filter for a linear model.
#[derive(Debug, Clone)]
pub struct SetMembership<const N: usize, const M: usize> {
    pub model: LinearModel<N, M>,
    /// Weight criterion of the predict step.
    pub predict_criterion: SumCriterion,
    /// Weight criterion of the strip update.
    pub update_criterion: SumCriterion,
    /// Relative inflation of every returned shape, so that a state on the exact boundary (noise
    /// exactly at its bound) is not lost to rounding. 1e-9 changes no digit that matters.
    pub numeric_margin: f64,
}

impl<const N: usize, const M: usize> SetMembership<N, M> {
    /// The estimate cut by one more strip {x : |y − hᵀx| ≤ σ} (any direction `h` of the state
    /// space, e.g. across a target's travel), the weight chosen by `criterion`: the set holds
    /// every state of `est`'s that the strip holds. `None` when the strip misses the set (the
    /// premise it stands for contradicts the set's).
    pub fn cut_by(
        &self,
        est: &Estimate<N>,
        h: &SVector<f64, N>,
        y: f64,
        sigma: f64,
        criterion: SumCriterion,
    ) -> Result<Option<Estimate<N>>> {
        let mut set = match est.as_set().intersect_strip(h, y, sigma, criterion)? {
            StripOutcome::Cut(next) => next,
            StripOutcome::Unchanged => return Ok(Some(*est)),
            StripOutcome::Miss => return Ok(None),
        };
        set.shape *= 1.0 + self.numeric_margin;
        Ok(Some(Estimate::from_set(&set, est.status)))
    }

    pub fn new(model: LinearModel<N, M>) -> Self {
        Self {
            model,
            predict_criterion: SumCriterion::Volume,
            update_criterion: SumCriterion::Volume,
            numeric_margin: DEFAULT_NUMERIC_MARGIN,
        }
    }

    pub fn with_criteria(mut self, predict: SumCriterion, update: SumCriterion) -> Self {
        self.predict_criterion = predict;
        self.update_criterion = update;
        self
    }
}

/// Noise accumulated over several predictions without a measurement (a coast):
/// W_m ⊇ ⊕_{j<m} Aʲ E(w̄, Q), kept apart from the state set so that the large set is bounded by
/// one Minkowski sum, A^m E₀ ⊕ W_m, instead of m compounding ones.
#[derive(Debug, Clone, PartialEq)]
pub struct Coast<const N: usize> {
    /// The last set that saw a measurement.
    pub anchor: Ellipsoid<N>,
    /// A^m.
    pub A_pow: nalgebra::SMatrix<f64, N, N>,
    /// W_m (centre and shape); `None` before the first step.
    pub noise: Option<Ellipsoid<N>>,
}

impl<const N: usize> Coast<N> {
    pub fn new(anchor: Ellipsoid<N>) -> Self {
        Self { anchor, A_pow: nalgebra::SMatrix::identity(), noise: None }
    }
}

impl<const N: usize, const M: usize> SetMembership<N, M> {
    /// One more prediction without a measurement since `coast.anchor`: the smaller (by the
    /// predict criterion) of the one-step bound A·E ⊕ E(w̄, Q) from `prior` and the anchored bound
    /// A^m E₀ ⊕ W_m. Both contain the state; the anchored one does not compound the outer
    /// approximation of the large set at every step.
    pub fn predict_coasting(&self, prior: &Estimate<N>, coast: &mut Coast<N>) -> Result<Estimate<N>> {
        let one_step = self.predict(prior)?;
        let A = &self.model.A;
        coast.A_pow = A * coast.A_pow;
        coast.noise = Some(match &coast.noise {
            None => Ellipsoid::new(self.model.w_centre, self.model.Q),
            Some(w) => {
                let mapped = w.map(A);
                let summed = mapped
                    .minkowski_sum(&self.model.Q, self.predict_criterion)
                    .or_else(|_| mapped.minkowski_sum(&self.model.Q, SumCriterion::Trace))?;
                Ellipsoid::new(summed.centre + self.model.w_centre, summed.shape)
            }
        });
        let w = coast.noise.as_ref().expect("set above");
        let moved = coast.anchor.map(&coast.A_pow);
        let Ok(mut anchored) = moved.minkowski_sum(&w.shape, self.predict_criterion) else {
            return Ok(one_step);
        };
        anchored.centre += w.centre;
        anchored.shape *= 1.0 + self.numeric_margin;
        let size = |e: &Ellipsoid<N>| match self.predict_criterion {
            SumCriterion::Volume => e.log_volume().unwrap_or(f64::INFINITY),
            SumCriterion::Position => e.project2(0, 1).area(),
            SumCriterion::Trace => e.shape.trace(),
        };
        if size(&anchored) < size(&one_step.as_set()) {
            Ok(Estimate::from_set(&anchored, StepStatus::Coast))
        } else {
            Ok(one_step)
        }
    }
}

impl<const N: usize, const M: usize> StateFilter<N, M> for SetMembership<N, M> {
    fn initial(&self, set: &Ellipsoid<N>) -> Estimate<N> {
        Estimate::from_set(set, StepStatus::Update)
    }

    fn predict(&self, prior: &Estimate<N>) -> Result<Estimate<N>> {
        let mapped = prior.as_set().map(&self.model.A);
        let mut sum = mapped.minkowski_sum(&self.model.Q, self.predict_criterion)?;
        sum.centre += self.model.w_centre;
        sum.shape *= 1.0 + self.numeric_margin;
        Ok(Estimate::from_set(&sum, StepStatus::Coast))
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
        self.update_by(predicted, z, sigma, self.update_criterion)
    }

    fn region(&self, est: &Estimate<N>) -> Ellipsoid<N> {
        est.as_set()
    }
}

impl<const N: usize, const M: usize> SetMembership<N, M> {
    /// [`StateFilter::update_within`] with the strip weights chosen by `criterion` instead of
    /// `update_criterion`: every criterion gives a set that holds the state within the bounds.
    pub fn update_by(
        &self,
        predicted: &Estimate<N>,
        z: &Measurement<M>,
        sigma: &SVector<f64, M>,
        criterion: SumCriterion,
    ) -> Result<Estimate<N>> {
        let mut set = predicted.as_set();
        let mut any = false;
        for (i, y) in z.iter().enumerate() {
            let Some(y) = *y else { continue };
            any = true;
            let h: SVector<f64, N> = self.model.C.row(i).transpose();
            match set.intersect_strip(&h, y, sigma[i], criterion)? {
                StripOutcome::Cut(next) => set = next,
                StripOutcome::Unchanged => {}
                // An empty intersection: the data contradict the bounds. Nothing is applied.
                StripOutcome::Miss => return Ok(Estimate { status: StepStatus::Outlier, ..*predicted }),
            }
        }
        let status = if any { StepStatus::Update } else { StepStatus::Coast };
        set.shape *= 1.0 + self.numeric_margin;
        Ok(Estimate::from_set(&set, status))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::model::constant_velocity_2d;
    use nalgebra::Vector4;
    use rand::{Rng, SeedableRng};

    /// Worst-case bounded noise: measurement noise at ±σ, bang-bang acceleration, gaps.
    #[test]
    fn worst_case_cv_run_keeps_the_truth_inside() {
        // Both criteria that bound the drawn set tightly: the default and the position area.
        for crit in [SumCriterion::Volume, SumCriterion::Position] {
            let dt = 1.0 / 25.0;
            let (a_max, sigma) = (300.0, 3.0);
            let f = SetMembership::new(constant_velocity_2d(dt, a_max, 0.0, sigma)).with_criteria(crit, crit);
            let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(3);
            let mut x = Vector4::new(100.0, 50.0, 40.0, -10.0);
            let mut est = f.initial(&Ellipsoid::from_box(
                Vector4::new(x[0] + sigma, x[1] - sigma, 0.0, 0.0),
                Vector4::new(sigma, sigma, 100.0, 100.0),
            ));
            let (mut updates, mut tight) = (0, 0);
            for k in 0..5000 {
                // bang-bang acceleration switching within the frame (sub-steps), at the bound
                let sub = 8;
                for s in 0..sub {
                    let sign = if (k / 7 + s / 4) % 2 == 0 { 1.0 } else { -1.0 };
                    let a = [sign * a_max, -sign * a_max];
                    let h = dt / sub as f64;
                    for i in 0..2 {
                        x[i] += x[i + 2] * h + 0.5 * a[i] * h * h;
                        x[i + 2] += a[i] * h;
                    }
                }
                let z = if k % 50 < 5 {
                    None
                } else {
                    let pick = |r: &mut rand_chacha::ChaCha8Rng| if r.gen_bool(0.5) { sigma } else { -sigma };
                    Some([Some(x[0] + pick(&mut r)), Some(x[1] + pick(&mut r))])
                };
                est = f.step(&est, z.as_ref()).unwrap();
                assert_ne!(est.status, StepStatus::Outlier, "step {k}");
                assert!(est.as_set().contains(&x, 1e-7), "{crit:?}: truth left the set at step {k}");
                if z.is_some() && k > 10 {
                    updates += 1;
                    let (major, _, _) = est.as_set().project2(0, 1).axes();
                    if major <= 2.5 * sigma {
                        tight += 1;
                    }
                }
            }
            // Tight, not merely large: the exact position set lies in the σ-box around the last
            // measurement (inside a disc of radius √2σ); the recursive ellipsoidal bound may cost a
            // little more than that, but its major semi-axis should stay within 2.5σ after updates.
            assert!(tight as f64 >= 0.95 * updates as f64, "{crit:?}: {tight} of {updates}");
        }
    }

    /// One more strip in any direction of the state (across a target's travel): every sampled
    /// state of the set that the strip holds is in the cut set, which is smaller; a strip that
    /// misses the set gives `None`, one wider than the set leaves it as it is.
    #[test]
    fn a_cut_by_one_more_strip_holds_what_the_strip_holds() {
        let f = SetMembership::new(constant_velocity_2d(0.04, 300.0, 0.0, 3.0));
        let shape = nalgebra::Matrix4::new(
            40.0, 12.0, 5.0, 0.0, 12.0, 25.0, 0.0, 3.0, 5.0, 0.0, 900.0, 50.0, 0.0, 3.0, 50.0, 700.0,
        );
        let est = Estimate { centre: Vector4::new(10.0, 20.0, 30.0, -5.0), shape, status: StepStatus::Update };
        let set = est.as_set();
        // Across a travel at 30° in position space: |n·p − y| ≤ 2.
        let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
        let h = Vector4::new(-s, c, 0.0, 0.0);
        let y = h.dot(&est.centre) + 1.5;
        let mut areas = Vec::new();
        for crit in [SumCriterion::Volume, SumCriterion::Position] {
            let cut = f.cut_by(&est, &h, y, 2.0, crit).unwrap().expect("the strip meets the set");
            assert_eq!(cut.status, StepStatus::Update);
            let cut_set = cut.as_set();
            let chol = set.shape.cholesky().unwrap();
            let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(11);
            let mut held = 0;
            for _ in 0..20_000 {
                let u = Vector4::from_fn(|_, _| r.gen_range(-1.0..1.0));
                if u.norm() > 1.0 {
                    continue;
                }
                let x = est.centre + chol.l() * u;
                if (h.dot(&x) - y).abs() <= 2.0 {
                    held += 1;
                    assert!(cut_set.contains(&x, 1e-9), "{crit:?}: {x:?} in the set and the strip, not in the cut");
                }
            }
            assert!(held > 500, "{held} samples in the strip");
            if crit == SumCriterion::Volume {
                assert!(cut_set.log_volume().unwrap() < set.log_volume().unwrap(), "no smaller");
            }
            areas.push(cut_set.project2(0, 1).area());
        }
        // The position criterion draws the least area of the two, well under the set's.
        let area = set.project2(0, 1).area();
        assert!(areas[1] <= areas[0] + 1e-9 && areas[1] < 0.8 * area, "{areas:?} against {area}");
        // Beyond the set's reach along h (its extent there is √(hᵀPh) ≈ 4.3): no intersection.
        let far = h.dot(&est.centre) + 20.0;
        assert_eq!(f.cut_by(&est, &h, far, 2.0, SumCriterion::Volume).unwrap(), None);
        // A strip holding the whole set changes nothing.
        assert_eq!(f.cut_by(&est, &h, y, 100.0, SumCriterion::Volume).unwrap(), Some(est));
    }

    /// Coasting: the anchored prediction contains every state reachable under the bounds and is
    /// no larger than compounding one-step predictions.
    #[test]
    fn coasting_prediction_contains_reachable_states_and_grows_slower() {
        let dt = 0.04;
        let (a_max, sigma) = (400.0, 4.0);
        let f = SetMembership::new(constant_velocity_2d(dt, a_max, 0.0, sigma));
        let start = Ellipsoid::from_box(Vector4::new(0.0, 0.0, 100.0, 0.0), Vector4::new(3.0, 3.0, 60.0, 60.0));
        let mut plain = f.initial(&start);
        let mut anchored = plain;
        let mut coast = Coast::new(start);
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        // sampled trajectories: start anywhere in the initial box, accelerations at ±a_max
        let mut states: Vec<Vector4<f64>> = (0..400)
            .map(|_| {
                Vector4::new(
                    r.gen_range(-3.0..3.0),
                    r.gen_range(-3.0..3.0),
                    100.0 + r.gen_range(-60.0..60.0),
                    r.gen_range(-60.0..60.0),
                )
            })
            .collect();
        for step in 0..15 {
            plain = f.predict(&plain).unwrap();
            anchored = f.predict_coasting(&anchored, &mut coast).unwrap();
            for x in &mut states {
                let a = [if r.gen_bool(0.5) { a_max } else { -a_max }, if r.gen_bool(0.5) { a_max } else { -a_max }];
                for i in 0..2 {
                    x[i] += x[i + 2] * dt + 0.5 * a[i] * dt * dt;
                    x[i + 2] += a[i] * dt;
                }
                assert!(anchored.as_set().contains(x, 1e-9), "step {step}: reachable state outside");
            }
            assert!(anchored.as_set().log_volume().unwrap() <= plain.as_set().log_volume().unwrap() + 1e-9);
        }
        let (pa, pp) = (anchored.as_set().project2(0, 1).axes().0, plain.as_set().project2(0, 1).axes().0);
        assert!(pa < 0.95 * pp, "after 15 coasting steps: anchored {pa:.1} px vs compounded {pp:.1} px");
    }

    #[test]
    fn inconsistent_measurement_is_an_outlier_and_not_applied() {
        let f = SetMembership::new(constant_velocity_2d(0.04, 100.0, 0.0, 2.0));
        let est = f.initial(&Ellipsoid::from_box(Vector4::zeros(), Vector4::new(2.0, 2.0, 10.0, 10.0)));
        let pred = f.predict(&est).unwrap();
        let out = f.update(&pred, &[Some(50.0), Some(0.0)]).unwrap();
        assert_eq!(out.status, StepStatus::Outlier);
        assert_eq!(out.centre, pred.centre);
        assert_eq!(out.shape, pred.shape);
        let sigma = f.model.sigma;
        assert!(!f.consistent(&pred, &[Some(50.0), None], &sigma));
        assert!(f.consistent(&pred, &[Some(1.0), None], &sigma));
    }
}
