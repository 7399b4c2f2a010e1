//! The tracking lifecycle (DESIGN.md §4): start, predict and gate, pick a candidate, check the
//! premise, update / coast / outlier, reset, `uncertain`, lost, and the re-acquisition cadence.
//!
//! Pure: no OpenCV and no frames. The vision front end proposes candidate detections and answers
//! the lifecycle's questions (is this detection on the target? learn from it; start on this box)
//! through [`FrontEnd`], so the whole lifecycle runs on scripted detections in tests.

use crate::config::Config;
use crate::config::MotionModel;
use crate::error::Result;
use crate::filter::{model, AnyFilter, Estimate, FilterKind, StateFilter, StepStatus};
use crate::geometry::{Affine2, BBox, Ellipse2, Ellipsoid};
use crate::track::premise::{self, Evidence, Premise};
use crate::track::result::{Detection, Gate, TargetEstimate, TrackStatus};
use nalgebra::{SVector, Vector2};

/// One filter with its current estimate, for state size N (positions at 0, 1; velocities at 2, 3).
#[derive(Debug, Clone)]
struct Track<const N: usize> {
    filter: AnyFilter<N, 2>,
    est: Option<Estimate<N>>,
    predicted: Option<Estimate<N>>,
    /// Set-membership only: the noise accumulated since the last measurement.
    coast: Option<crate::filter::Coast<N>>,
}

impl<const N: usize> Track<N> {
    fn new(filter: AnyFilter<N, 2>) -> Self {
        Self { filter, est: None, predicted: None, coast: None }
    }

    fn init(&mut self, centre_scene: Vector2<f64>, half_widths: SVector<f64, N>) {
        let mut c = SVector::<f64, N>::zeros();
        c[0] = centre_scene.x;
        c[1] = centre_scene.y;
        self.est = Some(self.filter.initial(&Ellipsoid::from_box(c, half_widths)));
        self.predicted = None;
        self.coast = None;
    }

    fn predict(&mut self) -> Result<()> {
        let Some(e) = &self.est else {
            self.predicted = None;
            return Ok(());
        };
        self.predicted = Some(match &self.filter {
            AnyFilter::SetMembership(f) => {
                if e.status == StepStatus::Update || self.coast.is_none() {
                    self.coast = Some(crate::filter::Coast::new(e.as_set()));
                }
                f.predict_coasting(e, self.coast.as_mut().expect("set above"))?
            }
            other => other.predict(e)?,
        });
        Ok(())
    }

    /// The predicted region's position shadow (scene px).
    fn predicted_position(&self) -> Option<Ellipse2> {
        self.predicted.as_ref().map(|p| self.filter.region(p).project2(0, 1))
    }

    /// True when the measured centre's strips meet the predicted region (DESIGN.md §4 gating).
    fn consistent(&self, z_scene: Vector2<f64>, sigma: Vector2<f64>) -> bool {
        let Some(p) = self.predicted.as_ref() else { return false };
        let r = self.filter.region(p);
        (0..2).all(|i| {
            let mut h = SVector::<f64, N>::zeros();
            h[i] = 1.0;
            (z_scene[i] - r.centre[i]).abs() <= sigma[i] + r.extent_along(&h)
        })
    }

    fn apply(&mut self, z: Option<Vector2<f64>>) -> Result<StepStatus> {
        let Some(pred) = self.predicted.take() else {
            return Ok(StepStatus::Coast);
        };
        let next = match z {
            Some(z) => self.filter.update(&pred, &[Some(z.x), Some(z.y)])?,
            None => pred,
        };
        let status = next.status;
        self.est = Some(next);
        Ok(status)
    }

    fn estimate_in_image(&self, image_from_scene: &Affine2, size: (f64, f64)) -> Option<TargetEstimate> {
        let e = self.est.as_ref()?;
        let centre_scene = Vector2::new(e.centre[0], e.centre[1]);
        let centre_in_image = image_from_scene.apply(&centre_scene);
        let ellipse_in_image = self.filter.region(e).project2(0, 1).transformed(image_from_scene);
        Some(TargetEstimate {
            centre_in_image,
            velocity_scene: Vector2::new(e.centre[2], e.centre[3]),
            bbox: BBox::from_centre(centre_in_image.x, centre_in_image.y, size.0, size.1),
            ellipse_in_image,
        })
    }
}

/// The tracking filter for the configured motion model (one per tracker, so the size difference
/// of the variants does not matter).
#[derive(Debug, Clone)]
#[allow(clippy::large_enum_variant)]
enum AnyTrack {
    Cv(Track<4>),
    Ca(Track<6>),
}

macro_rules! with_track {
    ($t:expr, $v:ident => $body:expr) => {
        match $t {
            AnyTrack::Cv($v) => $body,
            AnyTrack::Ca($v) => $body,
        }
    };
}

impl AnyTrack {
    /// Replaces the dynamics for a time step of `dt` s (a variable-frame-rate source). The
    /// anchored coast assumes one A throughout, so it restarts from the current set.
    fn set_dt(&mut self, cfg: &Config, dt: f64) {
        let f = &cfg.filter;
        match self {
            AnyTrack::Cv(t) => {
                t.filter.set_dynamics(&model::constant_velocity_2d(
                    dt,
                    f.accel_bound_px_s2,
                    f.ego_bound_px,
                    f.sigma_px,
                ));
                t.coast = None;
            }
            AnyTrack::Ca(t) => {
                t.filter.set_dynamics(&model::constant_acceleration_2d(
                    dt,
                    f.jerk_bound_px_s3,
                    f.ego_bound_px,
                    f.sigma_px,
                ));
                t.coast = None;
            }
        }
    }

    fn new(cfg: &Config, kind: FilterKind, fps: f64) -> Result<Self> {
        let f = &cfg.filter;
        let dt = 1.0 / fps;
        Ok(match f.model {
            MotionModel::ConstantVelocity => {
                let m = model::constant_velocity_2d(dt, f.accel_bound_px_s2, f.ego_bound_px, f.sigma_px);
                m.validate()?;
                let mut filt = AnyFilter::new(kind, m);
                if let AnyFilter::SetMembership(s) = &mut filt {
                    s.predict_criterion = f.predict_criterion;
                    s.update_criterion = f.update_criterion;
                }
                AnyTrack::Cv(Track::new(filt))
            }
            MotionModel::ConstantAcceleration => {
                let m = model::constant_acceleration_2d(dt, f.jerk_bound_px_s3, f.ego_bound_px, f.sigma_px);
                m.validate()?;
                let mut filt = AnyFilter::new(kind, m);
                if let AnyFilter::SetMembership(s) = &mut filt {
                    s.predict_criterion = f.predict_criterion;
                    s.update_criterion = f.update_criterion;
                }
                AnyTrack::Ca(Track::new(filt))
            }
        })
    }

    /// A track on a detection at `centre_scene` whose error is bounded by `sigma` per axis.
    fn init(&mut self, cfg: &Config, centre_scene: Vector2<f64>, sigma: Vector2<f64>) {
        let f = &cfg.filter;
        self.set_sigma(sigma);
        match self {
            AnyTrack::Cv(t) => t.init(
                centre_scene,
                SVector::from([sigma.x, sigma.y, f.init_speed_bound_px_s, f.init_speed_bound_px_s]),
            ),
            AnyTrack::Ca(t) => t.init(
                centre_scene,
                SVector::from([
                    sigma.x,
                    sigma.y,
                    f.init_speed_bound_px_s,
                    f.init_speed_bound_px_s,
                    f.init_accel_bound_px_s2,
                    f.init_accel_bound_px_s2,
                ]),
            ),
        }
    }

    fn active(&self) -> bool {
        with_track!(self, t => t.est.is_some())
    }
    fn set_sigma(&mut self, sigma: Vector2<f64>) {
        with_track!(self, t => t.filter.set_sigma(sigma))
    }
    fn clear(&mut self) {
        with_track!(self, t => { t.est = None; t.predicted = None; })
    }
    fn predict(&mut self) -> Result<()> {
        with_track!(self, t => t.predict())
    }
    fn predicted_position(&self) -> Option<Ellipse2> {
        with_track!(self, t => t.predicted_position())
    }
    fn consistent(&self, z: Vector2<f64>, sigma: Vector2<f64>) -> bool {
        with_track!(self, t => t.consistent(z, sigma))
    }
    fn apply(&mut self, z: Option<Vector2<f64>>) -> Result<StepStatus> {
        with_track!(self, t => t.apply(z))
    }
    fn estimate_in_image(&self, image_from_scene: &Affine2, size: (f64, f64)) -> Option<TargetEstimate> {
        with_track!(self, t => t.estimate_in_image(image_from_scene, size))
    }
}

/// What the lifecycle asks of the vision front end.
pub trait FrontEnd {
    /// Evidence, independent of the detector's own learning, that `d` lies on the target within
    /// `sigma` (the long-term memory located around it); `None` when there is none.
    fn evidence(&mut self, d: &Detection, sigma: Vector2<f64>) -> Result<Option<Evidence>>;
    /// The track (re)starts on `b` (`status` is `Init` or `Reset`) with this box size.
    fn start(&mut self, b: &BBox, status: TrackStatus, box_size: (f64, f64)) -> Result<()>;
    /// A verified detection was applied: learn from it; returns the tracked box size.
    fn accepted(&mut self, d: &Detection, box_size: (f64, f64)) -> Result<(f64, f64)>;
    /// A detection the memory did not verify was applied; returns the tracked box size.
    fn unverified(&mut self, d: &Detection, box_size: (f64, f64)) -> Result<(f64, f64)>;
}

/// The frame the lifecycle works in: its size and the camera's map to the scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    pub scene_from_image: Affine2,
    pub image_from_scene: Affine2,
    pub width: f64,
    pub height: f64,
}

impl View {
    pub fn new(scene_from_image: Affine2, width: f64, height: f64) -> Self {
        Self { scene_from_image, image_from_scene: scene_from_image.inverse().unwrap_or_default(), width, height }
    }
}

/// The outcome of one tracked frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    pub status: TrackStatus,
    /// The detection applied or started on, if any.
    pub accepted: Option<Detection>,
}

/// The track's state between frames.
pub struct Lifecycle {
    cfg: Config,
    track: AnyTrack,
    compare: Option<AnyTrack>,
    premise: Premise,
    misses: u32,
    outliers: u32,
    box_size: (f64, f64),
    /// Frames spent lost since the last track (for `reacquire_every`).
    lost_frames: u64,
    /// The previous frame's time and the time step the model is built for, s.
    last_time_s: Option<f64>,
    dt: f64,
    /// This frame's predicted position set (scene px), between `predict` and `step`.
    predicted_scene: Option<Ellipse2>,
}

impl Lifecycle {
    /// A lifecycle with no track yet, for frames `1/fps` s apart (until their times say otherwise).
    pub fn new(cfg: &Config, compare: bool, fps: f64) -> Result<Self> {
        let track = AnyTrack::new(cfg, cfg.filter.kind, fps)?;
        let compare = if compare && cfg.filter.kind != FilterKind::Kalman {
            Some(AnyTrack::new(cfg, FilterKind::Kalman, fps)?)
        } else {
            None
        };
        Ok(Self {
            cfg: cfg.clone(),
            track,
            compare,
            premise: Premise::default(),
            misses: 0,
            outliers: 0,
            box_size: (0.0, 0.0),
            lost_frames: 0,
            last_time_s: None,
            dt: 1.0 / fps,
            predicted_scene: None,
        })
    }

    /// True while a track runs (its estimate is valid).
    pub fn active(&self) -> bool {
        self.track.active()
    }

    /// The tracked box size (image px); (0, 0) before the first start.
    pub fn box_size(&self) -> (f64, f64) {
        self.box_size
    }

    /// True once any track has started (a later start is a `reset`).
    pub fn ever_started(&self) -> bool {
        self.box_size.0 > 0.0
    }

    /// True while the last frames brought no verified detection (the memory should search too).
    pub fn wants_memory(&self) -> bool {
        self.premise.unverified_frames() > 0
    }

    /// The measurement bound per axis for the current box: `sigma_px + sigma_rel × side`.
    pub fn sigma(&self) -> Vector2<f64> {
        let f = &self.cfg.filter;
        Vector2::new(f.sigma_px + f.sigma_rel * self.box_size.0, f.sigma_px + f.sigma_rel * self.box_size.1)
    }

    /// Keeps the model's time step at the frames' own spacing (variable frame rate): a step that
    /// differs from the model's by more than 1% rebuilds A and Q.
    pub fn follow_time_step(&mut self, time_s: f64) {
        let prev = self.last_time_s.replace(time_s);
        let Some(dt) = prev.map(|p| time_s - p).filter(|d| d.is_finite() && *d > 0.0) else { return };
        if (dt - self.dt).abs() > 0.01 * self.dt {
            self.dt = dt;
            self.track.set_dt(&self.cfg, dt);
            if let Some(c) = self.compare.as_mut() {
                c.set_dt(&self.cfg, dt);
            }
        }
    }

    /// The model's current time step, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// While lost with a template to search for: true on the frames a whole-frame search is due
    /// (the first lost frame, then every `reacquire_every`-th).
    pub fn reacquire_due(&mut self) -> bool {
        self.lost_frames += 1;
        (self.lost_frames - 1).is_multiple_of(self.cfg.tracking.reacquire_every as u64)
    }

    /// Starts (or restarts) the track on `b`, bounded by σ for its size.
    pub fn start(&mut self, fe: &mut dyn FrontEnd, view: &View, b: &BBox, status: TrackStatus) -> Result<()> {
        let (cx, cy) = b.centre();
        let z = view.scene_from_image.apply(&Vector2::new(cx, cy));
        self.box_size = (b.w, b.h);
        let sigma = self.sigma();
        self.track.init(&self.cfg, z, sigma);
        if let Some(c) = self.compare.as_mut() {
            c.init(&self.cfg, z, sigma);
        }
        fe.start(b, status, self.box_size)?;
        self.premise.verified();
        self.misses = 0;
        self.outliers = 0;
        self.lost_frames = 0;
        Ok(())
    }

    /// Predicts the set to this frame; returns its position shadow in image px and the gate
    /// where a detection can be consistent with it.
    pub fn predict(&mut self, view: &View) -> Result<(Ellipse2, Gate)> {
        let sigma = self.sigma();
        self.track.predict()?;
        self.track.set_sigma(sigma);
        if let Some(c) = self.compare.as_mut() {
            c.predict()?;
            c.set_sigma(sigma);
        }
        let pred_scene = self.track.predicted_position().expect("an active track predicts");
        self.predicted_scene = Some(pred_scene);
        let pred_img = pred_scene.transformed(&view.image_from_scene);
        let gate = Gate {
            centre: pred_img.centre,
            half: Vector2::new(pred_img.shape[(0, 0)].sqrt() + sigma.x, pred_img.shape[(1, 1)].sqrt() + sigma.y),
        };
        Ok((pred_img, gate))
    }

    /// After [`predict`](Self::predict): picks among `candidates` (image px), checks the premise,
    /// and updates, coasts, resets, or declares the track uncertain or lost.
    pub fn step(&mut self, fe: &mut dyn FrontEnd, view: &View, mut candidates: Vec<Detection>) -> Result<Step> {
        let pred_scene = self.predicted_scene.take().expect("step follows predict");
        let sigma = self.sigma();
        let tcfg = self.cfg.tracking.clone();
        let uncertain = self.premise.uncertain(&tcfg);
        candidates.retain(|d| d.bbox.visible_fraction(view.width, view.height) >= tcfg.min_visible_fraction);
        let mut status;
        let mut accepted = None;
        // Among the candidates the set allows (any, once the set is no longer vouched for),
        // the one nearest the predicted centre; then the premise check on it.
        let mut best: Option<(f64, Detection)> = None;
        for d in &candidates {
            let z = view.scene_from_image.apply(&d.centre);
            if uncertain || self.track.consistent(z, sigma) {
                let m = pred_scene.mahalanobis2(&z);
                if best.as_ref().map(|b| m < b.0).unwrap_or(true) {
                    best = Some((m, *d));
                }
            }
        }
        let judged = match best {
            Some((_, d)) => {
                let e = fe.evidence(&d, sigma)?;
                Some((d, self.premise.judge(&tcfg, e.as_ref(), sigma)))
            }
            None => None,
        };
        match judged {
            Some((d, u)) if u.restart => {
                // Evidence is back after too long without: start again on it.
                self.start(fe, view, &d.bbox, TrackStatus::Reset)?;
                self.box_size = fe.accepted(&d, self.box_size)?;
                accepted = Some(d);
                status = TrackStatus::Reset;
            }
            Some((d, u)) => {
                // A verified detection is bounded by σ; one the memory does not vouch for
                // updates with `u.bound`, teaches the detector (so it follows appearance the
                // memory has not seen) but not the memory, and counts towards `uncertain`.
                let z = view.scene_from_image.apply(&d.centre);
                self.track.set_sigma(u.bound);
                let st = self.track.apply(Some(z))?;
                self.track.set_sigma(sigma);
                if let Some(c) = self.compare.as_mut() {
                    c.set_sigma(u.bound);
                    c.apply(Some(z))?;
                    c.set_sigma(sigma);
                }
                if st == StepStatus::Outlier {
                    status = TrackStatus::Outlier;
                    self.outliers += 1;
                } else {
                    status = TrackStatus::Update;
                    if u.verified {
                        self.box_size = fe.accepted(&d, self.box_size)?;
                        self.premise.verified();
                    } else {
                        self.box_size = fe.unverified(&d, self.box_size)?;
                        self.premise.missed();
                    }
                    self.outliers = 0;
                    self.misses = 0;
                    accepted = Some(d);
                }
            }
            None => {
                self.track.apply(None)?;
                if let Some(c) = self.compare.as_mut() {
                    c.apply(None)?;
                }
                if candidates.is_empty() {
                    status = TrackStatus::Coast;
                    self.misses += 1;
                } else {
                    status = TrackStatus::Outlier;
                    self.outliers += 1;
                    self.misses += 1;
                }
            }
        }
        if status == TrackStatus::Outlier && self.outliers >= tcfg.reset_after_outliers {
            // Repeated confident detections that contradict the set: the model was violated
            // (a manoeuvre beyond the bound, a camera jump). Start again on the detection,
            // if the memory vouches for it.
            if let Some(d) = candidates
                .iter()
                .filter(|d| d.bbox.inside(view.width, view.height))
                .max_by(|a, b| a.score.total_cmp(&b.score))
                .copied()
            {
                let e = fe.evidence(&d, sigma)?;
                if premise::supports(&tcfg, e.as_ref(), sigma) {
                    self.start(fe, view, &d.bbox, TrackStatus::Reset)?;
                    self.box_size = fe.accepted(&d, self.box_size)?;
                    accepted = Some(d);
                    status = TrackStatus::Reset;
                }
            }
        }
        if matches!(status, TrackStatus::Coast | TrackStatus::Outlier) {
            self.premise.missed();
        }
        if status != TrackStatus::Reset && self.premise.uncertain(&tcfg) {
            status = TrackStatus::Uncertain;
        }
        if matches!(status, TrackStatus::Coast | TrackStatus::Outlier | TrackStatus::Uncertain) && self.lost(view) {
            self.track.clear();
            if let Some(c) = self.compare.as_mut() {
                c.clear();
            }
            status = TrackStatus::Lost;
        }
        Ok(Step { status, accepted })
    }

    /// Lost: too many frames without a detection, the set too large to mean anything, or its
    /// centre out of the frame.
    fn lost(&self, view: &View) -> bool {
        let too_long = self.misses >= self.cfg.tracking.lost_after_misses;
        let est = self.track.estimate_in_image(&view.image_from_scene, self.box_size);
        let too_big = est
            .map(|e| e.ellipse_in_image.area() > self.cfg.tracking.lost_area_ratio * e.bbox.area().max(1.0))
            .unwrap_or(true);
        let outside = est
            .map(|e| {
                let c = e.centre_in_image;
                c.x < 0.0 || c.y < 0.0 || c.x > view.width || c.y > view.height
            })
            .unwrap_or(true);
        too_long || too_big || outside
    }

    /// This frame's estimate (none when lost) and the Kalman baseline's, in image px.
    pub fn estimates(&self, status: TrackStatus, view: &View) -> (Option<TargetEstimate>, Option<TargetEstimate>) {
        let estimate = if status == TrackStatus::Lost {
            None
        } else {
            self.track.estimate_in_image(&view.image_from_scene, self.box_size)
        };
        let compare = self.compare.as_ref().and_then(|c| c.estimate_in_image(&view.image_from_scene, self.box_size));
        (estimate, compare)
    }
}
