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

use crate::geometry::{Ellipsoid, GeometryError};
use nalgebra::SVector;

/// Which estimator runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FilterKind {
    /// Ellipsoidal set-membership filter (README, "How the guarantee works"): the guaranteed set.
    #[default]
    #[serde(rename = "setmember")]
    SetMembership,
    /// Kalman filter with covariances derived from the bounds; draws its 99% region.
    Kalman,
    /// The paper's printed recursion (Yue & Wang), kept only to show where it fails.
    Paper,
}

impl FilterKind {
    pub const ALL: [FilterKind; 3] = [FilterKind::SetMembership, FilterKind::Kalman, FilterKind::Paper];

    /// One line on what it does.
    pub fn help(&self) -> &'static str {
        match self {
            FilterKind::SetMembership => "Ellipsoidal set-membership filter: the guaranteed set",
            FilterKind::Kalman => "Kalman filter with covariances derived from the bounds; draws its 99% region",
            FilterKind::Paper => "The paper's printed recursion (Yue & Wang), kept only to show where it fails",
        }
    }

    /// The name in the configuration and on the command line.
    pub fn name(&self) -> &'static str {
        match self {
            FilterKind::SetMembership => "setmember",
            FilterKind::Kalman => "kalman",
            FilterKind::Paper => "paper",
        }
    }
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
    /// Measurement update of a predicted estimate.
    fn update(&self, predicted: &Estimate<N>, z: &Measurement<M>) -> Result<Estimate<N>>;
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

/// Any of the three filters for a model, chosen at run time.
#[derive(Debug, Clone)]
pub enum AnyFilter<const N: usize, const M: usize> {
    SetMembership(SetMembership<N, M>),
    Kalman(Kalman<N, M>),
    Paper(PaperRecursion<N, M>),
}

impl<const N: usize, const M: usize> AnyFilter<N, M> {
    pub fn new(kind: FilterKind, model: LinearModel<N, M>) -> Self {
        match kind {
            FilterKind::SetMembership => AnyFilter::SetMembership(SetMembership::new(model)),
            FilterKind::Kalman => AnyFilter::Kalman(Kalman::new(model)),
            FilterKind::Paper => AnyFilter::Paper(PaperRecursion::new(model)),
        }
    }

    fn inner(&self) -> &dyn StateFilter<N, M> {
        match self {
            AnyFilter::SetMembership(f) => f,
            AnyFilter::Kalman(f) => f,
            AnyFilter::Paper(f) => f,
        }
    }

    /// Replaces the measurement bounds σ (one per output) for the following updates: a detector's
    /// error bound may change with the target, e.g. its size.
    pub fn set_sigma(&mut self, sigma: nalgebra::SVector<f64, M>) {
        match self {
            AnyFilter::SetMembership(f) => f.model.sigma = sigma,
            AnyFilter::Kalman(f) => f.model.sigma = sigma,
            AnyFilter::Paper(f) => f.model.sigma = sigma,
        }
    }

    /// Replaces the model's dynamics (A, Q and the process centre) for the following steps, e.g.
    /// when the time step changes; σ and C stay.
    pub fn set_dynamics(&mut self, from: &LinearModel<N, M>) {
        let m = match self {
            AnyFilter::SetMembership(f) => &mut f.model,
            AnyFilter::Kalman(f) => &mut f.model,
            AnyFilter::Paper(f) => &mut f.model,
        };
        m.A = from.A;
        m.Q = from.Q;
        m.w_centre = from.w_centre;
    }

    pub fn kind(&self) -> FilterKind {
        match self {
            AnyFilter::SetMembership(_) => FilterKind::SetMembership,
            AnyFilter::Kalman(_) => FilterKind::Kalman,
            AnyFilter::Paper(_) => FilterKind::Paper,
        }
    }
}

impl<const N: usize, const M: usize> StateFilter<N, M> for AnyFilter<N, M> {
    fn initial(&self, set: &Ellipsoid<N>) -> Estimate<N> {
        self.inner().initial(set)
    }
    fn predict(&self, prior: &Estimate<N>) -> Result<Estimate<N>> {
        self.inner().predict(prior)
    }
    fn update(&self, predicted: &Estimate<N>, z: &Measurement<M>) -> Result<Estimate<N>> {
        self.inner().update(predicted, z)
    }
    fn region(&self, est: &Estimate<N>) -> Ellipsoid<N> {
        self.inner().region(est)
    }
}
