//! State estimators behind one interface: the ellipsoidal set-membership filter (the product),
//! a Kalman filter (the baseline) and the paper's printed recursion (for comparison only).
//!
//! | symbol | DESIGN.md §3 | here |
//! |---|---|---|
//! | A | state transition | [`LinearModel::A`] |
//! | C | output matrix | [`LinearModel::C`] |
//! | Q | process-noise ellipsoid E(0, Q) | [`LinearModel::Q`] |
//! | σ | strip half-widths, \|y − Cx\| ≤ σ | [`LinearModel::sigma`] |
//!
//! A filter holds a model, not hidden state: `predict` and `update` take the prior estimate and
//! return the next one, and `None` measurements (no detection) are handled every step.

#![allow(non_snake_case)]

pub mod kalman;
pub mod model;
pub mod paper;
pub mod setmember;

pub use kalman::Kalman;
pub use model::LinearModel;
pub use paper::PaperRecursion;
pub use setmember::{Coast, SetMembership};

use crate::geometry::SumCriterion;

use crate::geometry::{Ellipsoid, GeometryError};
use nalgebra::SVector;

/// The estimators, one line each: the `FilterKind` variant, its name (configuration and command
/// line), its type, and one line on what it does. To add a filter: a file in this folder with a
/// type implementing [`StateFilter`] (with `new(LinearModel)`), and a line here.
macro_rules! filters {
    ($( $(#[$attr:meta])* $variant:ident = $name:literal, $ty:ident, $help:literal; )+) => {
        /// Which estimator runs.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
        pub enum FilterKind {
            $( $(#[$attr])* #[serde(rename = $name)] $variant, )+
        }

        impl FilterKind {
            pub const ALL: &'static [FilterKind] = &[$(FilterKind::$variant),+];

            /// The name in the configuration and on the command line.
            pub fn name(&self) -> &'static str {
                match self { $(FilterKind::$variant => $name,)+ }
            }

            /// One line on what it does.
            pub fn help(&self) -> &'static str {
                match self { $(FilterKind::$variant => $help,)+ }
            }
        }

        /// Any of the filters for a model, chosen at run time.
        #[derive(Debug, Clone)]
        pub enum AnyFilter<const N: usize, const M: usize> {
            $( $variant($ty<N, M>), )+
        }

        impl<const N: usize, const M: usize> AnyFilter<N, M> {
            pub fn new(kind: FilterKind, model: LinearModel<N, M>) -> Self {
                match kind { $(FilterKind::$variant => AnyFilter::$variant($ty::new(model)),)+ }
            }

            fn inner(&self) -> &dyn StateFilter<N, M> {
                match self { $(AnyFilter::$variant(f) => f,)+ }
            }

            fn inner_mut(&mut self) -> &mut dyn StateFilter<N, M> {
                match self { $(AnyFilter::$variant(f) => f,)+ }
            }
        }
    };
}

filters! {
    /// Ellipsoidal set-membership filter (README, "How the guarantee works"): the guaranteed set.
    #[default]
    SetMembership = "setmember", SetMembership, "Ellipsoidal set-membership filter: the guaranteed set";
    /// Kalman filter with covariances derived from the bounds; draws its 99% region.
    Kalman = "kalman", Kalman, "Kalman filter with covariances derived from the bounds; draws its 99% region";
    /// The paper's printed recursion (Yue & Wang), kept only to show where it fails.
    Paper = "paper", PaperRecursion, "The paper's printed recursion (Yue & Wang), kept only to show where it fails";
}

/// What the last step did with the measurement.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepStatus {
    /// The measurement was consistent and applied.
    Update,
    /// No measurement: predicted only.
    Coast,
    /// The measurement contradicts the bounds (its strip misses the set): not applied.
    Outlier,
}

/// A measurement y (one value per output row; `None` = that row is missing).
pub type Measurement<const M: usize> = [Option<f64>; M];

/// An estimate: a centre and a shape. For set-membership filters the shape is the ellipsoid
/// E(c, P) that contains the state; for the Kalman filter it is the covariance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate<const N: usize> {
    pub centre: SVector<f64, N>,
    pub shape: nalgebra::SMatrix<f64, N, N>,
    pub status: StepStatus,
}

impl<const N: usize> Estimate<N> {
    pub fn from_set(set: &Ellipsoid<N>, status: StepStatus) -> Self {
        Self { centre: set.centre, shape: set.shape, status }
    }

    pub fn as_set(&self) -> Ellipsoid<N> {
        Ellipsoid::new(self.centre, self.shape)
    }
}

/// Errors of the estimators.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FilterError {
    #[error(transparent)]
    Geometry(#[from] GeometryError),
    #[error("model: {0}")]
    Model(String),
}

pub type Result<T, E = FilterError> = std::result::Result<T, E>;

/// One estimator: initialise from a set, predict one step, update with a measurement.
pub trait StateFilter<const N: usize, const M: usize> {
    /// The estimate that stands for "the state is somewhere in `set`".
    fn initial(&self, set: &Ellipsoid<N>) -> Estimate<N>;
    /// Time update to the next step (status `Coast` until a measurement is applied).
    fn predict(&self, prior: &Estimate<N>) -> Result<Estimate<N>>;
    /// The model the filter runs.
    fn model(&self) -> &LinearModel<N, M>;
    /// The model, to change (e.g. its dynamics for a new time step).
    fn model_mut(&mut self) -> &mut LinearModel<N, M>;
    /// Measurement update of a predicted estimate, each row's error bounded by `sigma` (the
    /// bound travels with the measurement: a detector's may change with the target's size).
    fn update_within(
        &self,
        predicted: &Estimate<N>,
        z: &Measurement<M>,
        sigma: &SVector<f64, M>,
    ) -> Result<Estimate<N>>;
    /// Measurement update with the model's own bounds.
    fn update(&self, predicted: &Estimate<N>, z: &Measurement<M>) -> Result<Estimate<N>> {
        self.update_within(predicted, z, &self.model().sigma)
    }
    /// True when every present row's strip |y − cᵢx| ≤ σᵢ meets the region reported for
    /// `predicted` (the gating test of DESIGN.md §4); changes nothing.
    fn consistent(&self, predicted: &Estimate<N>, z: &Measurement<M>, sigma: &SVector<f64, M>) -> bool {
        let r = self.region(predicted);
        (0..M).all(|i| match z[i] {
            None => true,
            Some(y) => {
                let h: SVector<f64, N> = self.model().C.row(i).transpose();
                (y - h.dot(&r.centre)).abs() <= sigma[i] + r.extent_along(&h)
            }
        })
    }
    /// The region this filter reports for an estimate: the set itself, or for a Kalman filter
    /// its confidence region.
    fn region(&self, est: &Estimate<N>) -> Ellipsoid<N>;

    /// predict then update; `None` means no measurement this step.
    fn step(&self, prior: &Estimate<N>, z: Option<&Measurement<M>>) -> Result<Estimate<N>> {
        let predicted = self.predict(prior)?;
        match z {
            Some(z) => self.update(&predicted, z),
            None => Ok(predicted),
        }
    }
}

impl<const N: usize, const M: usize> AnyFilter<N, M> {
    /// The set-membership filter's weight criteria (the others have none).
    pub fn with_criteria(mut self, predict: SumCriterion, update: SumCriterion) -> Self {
        if let AnyFilter::SetMembership(f) = &mut self {
            f.predict_criterion = predict;
            f.update_criterion = update;
        }
        self
    }

    /// The set-membership filter's update with the strip weights chosen by `criterion`
    /// ([`SetMembership::update_by`]); `None` for the other filters.
    pub fn update_by(
        &self,
        predicted: &Estimate<N>,
        z: &Measurement<M>,
        sigma: &SVector<f64, M>,
        criterion: SumCriterion,
    ) -> Option<Result<Estimate<N>>> {
        match self {
            AnyFilter::SetMembership(f) => Some(f.update_by(predicted, z, sigma, criterion)),
            _ => None,
        }
    }

    /// The set-membership filter's cut of `est` by one more strip ([`SetMembership::cut_by`]);
    /// `None` for the other filters.
    pub fn cut_by(
        &self,
        est: &Estimate<N>,
        h: &SVector<f64, N>,
        y: f64,
        sigma: f64,
        criterion: SumCriterion,
    ) -> Option<Result<Option<Estimate<N>>>> {
        match self {
            AnyFilter::SetMembership(f) => Some(f.cut_by(est, h, y, sigma, criterion)),
            _ => None,
        }
    }

    /// Replaces the model's dynamics (A, Q and the process centre) for the following steps, e.g.
    /// when the time step changes; σ and C stay.
    pub fn set_dynamics(&mut self, from: &LinearModel<N, M>) {
        let m = self.inner_mut().model_mut();
        m.A = from.A;
        m.Q = from.Q;
        m.w_centre = from.w_centre;
    }
}

impl<const N: usize, const M: usize> StateFilter<N, M> for AnyFilter<N, M> {
    fn initial(&self, set: &Ellipsoid<N>) -> Estimate<N> {
        self.inner().initial(set)
    }
    fn predict(&self, prior: &Estimate<N>) -> Result<Estimate<N>> {
        self.inner().predict(prior)
    }
    fn model(&self) -> &LinearModel<N, M> {
        self.inner().model()
    }
    fn model_mut(&mut self) -> &mut LinearModel<N, M> {
        self.inner_mut().model_mut()
    }
    fn update_within(
        &self,
        predicted: &Estimate<N>,
        z: &Measurement<M>,
        sigma: &SVector<f64, M>,
    ) -> Result<Estimate<N>> {
        self.inner().update_within(predicted, z, sigma)
    }
    fn region(&self, est: &Estimate<N>) -> Ellipsoid<N> {
        self.inner().region(est)
    }
}

/// A filter run along a track, one estimate after the other. The set-membership filter's coasts
/// (predictions without a measurement) are bounded from the last measured set ([`Coast`]), not
/// compounded step by step; the other filters predict as they are.
#[derive(Debug, Clone)]
pub struct TrackFilter<const N: usize, const M: usize> {
    pub filter: AnyFilter<N, M>,
    coast: Option<Coast<N>>,
}

impl<const N: usize, const M: usize> TrackFilter<N, M> {
    pub fn new(filter: AnyFilter<N, M>) -> Self {
        Self { filter, coast: None }
    }

    /// The next step's prediction from `prior` (the previous step's estimate).
    pub fn predict(&mut self, prior: &Estimate<N>) -> Result<Estimate<N>> {
        match &self.filter {
            AnyFilter::SetMembership(f) => {
                if prior.status == StepStatus::Update || self.coast.is_none() {
                    self.coast = Some(Coast::new(prior.as_set()));
                }
                f.predict_coasting(prior, self.coast.as_mut().expect("set above"))
            }
            other => other.predict(prior),
        }
    }

    /// Forgets the coast: a new track, or new dynamics (the coast assumes one A throughout).
    pub fn restart(&mut self) {
        self.coast = None;
    }

    /// Replaces the dynamics for the following steps (see [`AnyFilter::set_dynamics`]).
    pub fn set_dynamics(&mut self, from: &LinearModel<N, M>) {
        self.filter.set_dynamics(from);
        self.restart();
    }

    /// Replaces the process bound alone (`from`'s Q; A must be the model's own): a coast goes
    /// on, its accumulated noise holding each step's own bound.
    pub fn set_process_noise(&mut self, from: &LinearModel<N, M>) {
        debug_assert_eq!(self.filter.model().A, from.A, "the same dynamics");
        self.filter.inner_mut().model_mut().Q = from.Q;
    }
}
