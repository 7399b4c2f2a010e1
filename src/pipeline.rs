//! The per-frame tracker (`Tracker::process`) and the run loop the CLI is built on.
//!
//! ```text
//! Frame ─▶ grey ─▶ EgoMotion (scene_from_image) ─▶ predict (scene) ─▶ gate (image)
//!       ─▶ Detector candidates ─▶ consistent with the set? ─▶ update / outlier / coast
//!       ─▶ FrameResult (image px) ─▶ overlay, CSV, clip
//! ```

use crate::config::{AppearanceModel, Config, DetectorConfig, DetectorKind, MotionModel};
use crate::detect::{Appearance, ColorBlobs, Dcf, DetectInput, Detection, Detector, Gate, MotionBlobs};
use crate::egomotion::{EgoMotion, EgoStep};
use crate::error::{CvContext, Error, Result};
use crate::filter::{model, AnyFilter, Estimate, FilterKind, StateFilter, StepStatus};
use crate::geometry::{Affine2, BBox, Ellipse2, Ellipsoid};
use crate::premise::{self, Evidence, Premise};
use crate::video::Frame;
use nalgebra::{SVector, Vector2};
use opencv::core::Mat;
use opencv::imgproc;
use opencv::prelude::*;

/// What the tracker did this frame (the CSV's `status`, DESIGN.md §4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum TrackStatus {
    /// The track started on this frame.
    Init,
    /// A consistent detection was applied.
    Update,
    /// No detection: predicted only.
    Coast,
    /// A detection contradicted the set and was not applied.
    Outlier,
    /// Evidence that the detector is on the target and within σ has been missing too long: the
    /// row still carries the estimate and the set, but containment is no longer claimed, and
    /// re-acquisition runs (DESIGN.md §4, "the premise").
    Uncertain,
    /// The track was re-initialised on a detection after repeated outliers or loss.
    Reset,
    /// No valid estimate (not yet acquired, or the set grew past use).
    Lost,
}

impl TrackStatus {
    pub const ALL: [TrackStatus; 7] = [
        TrackStatus::Init,
        TrackStatus::Update,
        TrackStatus::Coast,
        TrackStatus::Outlier,
        TrackStatus::Uncertain,
        TrackStatus::Reset,
        TrackStatus::Lost,
    ];

    pub fn as_str(&self) -> &'static str {
        match self {
            TrackStatus::Init => "init",
            TrackStatus::Update => "update",
            TrackStatus::Coast => "coast",
            TrackStatus::Outlier => "outlier",
            TrackStatus::Uncertain => "uncertain",
            TrackStatus::Reset => "reset",
            TrackStatus::Lost => "lost",
        }
    }

    /// True when the row vouches for its set: the ellipse contains the true centre whenever the
    /// stated bounds hold. `uncertain` and `lost` rows do not.
    pub fn vouches(&self) -> bool {
        !matches!(self, TrackStatus::Uncertain | TrackStatus::Lost)
    }

    pub fn parse(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|t| t.as_str() == s)
    }
}

/// The target's estimate in this frame's image pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetEstimate {
    pub centre_in_image: Vector2<f64>,
    /// Velocity in scene px/s.
    pub velocity_scene: Vector2<f64>,
    /// Estimated box (image px).
    pub bbox: BBox,
    /// Position ellipse in image px: the set's shadow (guaranteed for `setmember`), or the 99%
    /// region for `kalman`.
    pub ellipse_in_image: Ellipse2,
}

/// Everything known about one frame after it was processed.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameResult {
    pub index: usize,
    pub time_s: f64,
    pub status: TrackStatus,
    /// The accepted detection (image px), if any.
    pub detection: Option<BBox>,
    pub detection_score: Option<f64>,
    pub estimate: Option<TargetEstimate>,
    /// The predicted position ellipse before this frame's update (image px).
    pub predicted_in_image: Option<Ellipse2>,
    /// The Kalman baseline run on the same detections (`--compare`).
    pub compare: Option<TargetEstimate>,
    pub ego: EgoStep,
    pub frame_width: i32,
    pub frame_height: i32,
}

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

/// Options beyond the config file.
#[derive(Debug, Clone, Default)]
pub struct TrackerOptions {
    /// Frame rate of the input (sets the model's dt).
    pub fps: f64,
    /// Seed box in the first frame (OTB protocol); without it the motion detector acquires.
    pub init_box: Option<BBox>,
    /// Also run the Kalman baseline on the same detections.
    pub compare: bool,
}

/// The per-frame tracker: value in (a frame), value out (a [`FrameResult`]).
pub struct Tracker {
    cfg: Config,
    opts: TrackerOptions,
    track: AnyTrack,
    compare: Option<AnyTrack>,
    ego: EgoMotion,
    /// Template matcher: the appearance detector when `appearance_model = "ncc"`, and the
    /// whole-frame search for a lost target either way.
    appearance: Appearance,
    dcf: Dcf,
    /// The first frame's template: never learns, follows only the tracked size (long-term
    /// memory for the premise check).
    anchor: Appearance,
    premise: Premise,
    motion: MotionBlobs,
    color: ColorBlobs,
    grey: Mat,
    misses: u32,
    outliers: u32,
    box_size: (f64, f64),
    last_box: Option<BBox>,
    acquire_history: Vec<Detection>,
    /// Frames spent lost since the last track (for `reacquire_every`).
    lost_frames: u64,
    frames_seen: usize,
    /// The previous frame's time and the time step the model is built for, s.
    last_time_s: Option<f64>,
    dt: f64,
}

impl Tracker {
    pub fn new(cfg: Config, opts: TrackerOptions) -> Result<Self> {
        if !(opts.fps.is_finite() && opts.fps > 0.0) {
            return Err(Error::Usage(format!("frame rate must be positive, got {}", opts.fps)));
        }
        cfg.validate("configuration")?;
        let nominal_dt = 1.0 / opts.fps;
        let track = AnyTrack::new(&cfg, cfg.filter.kind, opts.fps)?;
        let compare = if opts.compare && cfg.filter.kind != FilterKind::Kalman {
            Some(AnyTrack::new(&cfg, FilterKind::Kalman, opts.fps)?)
        } else {
            None
        };
        Ok(Self {
            ego: EgoMotion::new(cfg.egomotion.clone()),
            appearance: Appearance::new(cfg.detector.clone()),
            dcf: Dcf::new(cfg.detector.clone()),
            anchor: Appearance::new(DetectorConfig { template_update_rate: 0.0, ..cfg.detector.clone() }),
            premise: Premise::default(),
            motion: MotionBlobs::new(cfg.detector.clone())?,
            color: ColorBlobs::new(cfg.detector.clone())?,
            cfg,
            opts,
            track,
            compare,
            grey: Mat::default(),
            misses: 0,
            outliers: 0,
            box_size: (0.0, 0.0),
            last_box: None,
            acquire_history: Vec::new(),
            lost_frames: 0,
            frames_seen: 0,
            last_time_s: None,
            dt: nominal_dt,
        })
    }

    /// Replaces the seed box before the first frame (e.g. clipped to the frame).
    pub fn replace_init_box(&mut self, b: BBox) {
        if self.frames_seen == 0 {
            self.opts.init_box = Some(b);
        }
    }

    pub fn config(&self) -> &Config {
        &self.cfg
    }

    /// Processes one frame.
    pub fn process(&mut self, frame: &Frame) -> Result<FrameResult> {
        let img = &frame.image;
        if img.empty() || img.typ() != opencv::core::CV_8UC3 {
            return Err(Error::input(format!("frame {}", frame.index + 1), "expected a non-empty 8-bit BGR image"));
        }
        let (fw, fh) = (img.cols(), img.rows());
        imgproc::cvt_color(img, &mut self.grey, imgproc::COLOR_BGR2GRAY, 0).cv("converting to grey")?;

        // Camera motion, leaving out where the target is expected.
        let ego = self.ego.update(&self.grey, self.last_box.as_ref())?;
        let scene_from_image = ego.scene_from_image;
        let image_from_scene = scene_from_image.inverse().unwrap_or_default();
        let grey = std::mem::take(&mut self.grey);
        let input = DetectInput { bgr: img, grey: &grey, image_from_prev: ego.image_from_prev };
        let first_frame = self.frames_seen == 0;
        self.frames_seen += 1;
        self.follow_time_step(frame.time_s);
        let sigma = self.sigma();

        let mut status;
        let mut accepted: Option<Detection> = None;
        let mut predicted_in_image = None;

        if !self.track.active() {
            status = TrackStatus::Lost;
            if let (true, Some(b)) = (first_frame, self.opts.init_box) {
                self.start(&input, &b, &scene_from_image, TrackStatus::Init)?;
                accepted = Some(Detection::from_box(b, 1.0));
                status = TrackStatus::Init;
            } else if self.opts.init_box.is_none() || !first_frame {
                if let Some(d) = self.acquire(&input)? {
                    let st = if self.opts.init_box.is_none() && !self.any_track_started() {
                        TrackStatus::Init
                    } else {
                        TrackStatus::Reset
                    };
                    self.start(&input, &d.bbox, &scene_from_image, st)?;
                    accepted = Some(d);
                    status = st;
                }
            }
        } else {
            self.track.predict()?;
            self.track.set_sigma(sigma);
            if let Some(c) = self.compare.as_mut() {
                c.predict()?;
                c.set_sigma(sigma);
            }
            let pred_scene = self.track.predicted_position().expect("predicted after predict");
            let pred_img = pred_scene.transformed(&image_from_scene);
            predicted_in_image = Some(pred_img);
            let gate = Gate {
                centre: pred_img.centre,
                half: Vector2::new(pred_img.shape[(0, 0)].sqrt() + sigma.x, pred_img.shape[(1, 1)].sqrt() + sigma.y),
            };
            let mut candidates = self.detect(&input, &gate)?;
            let uncertain = self.premise.uncertain(&self.cfg.tracking);
            if self.premise.unverified_frames() > 0 {
                // Without verified evidence the detector may be what drifted: let the verified
                // memory look for the target in the gate as well (a strong match only, as for a
                // whole-frame re-acquisition).
                if let Some(d) = self.memory_candidate(&input, &gate)? {
                    candidates.push(d);
                }
            }
            let min_visible = self.cfg.tracking.min_visible_fraction;
            candidates.retain(|d| d.bbox.visible_fraction(fw as f64, fh as f64) >= min_visible);
            // Among the candidates the set allows (any, once the set is no longer vouched for),
            // the one nearest the predicted centre; then the premise check on it.
            let mut best: Option<(f64, Detection)> = None;
            for d in &candidates {
                let z = scene_from_image.apply(&d.centre);
                if uncertain || self.track.consistent(z, sigma) {
                    let m = pred_scene.mahalanobis2(&z);
                    if best.as_ref().map(|b| m < b.0).unwrap_or(true) {
                        best = Some((m, *d));
                    }
                }
            }
            let judged = match best {
                Some((_, d)) => {
                    let e = self.evidence(&input, &d, sigma)?;
                    Some((d, self.premise.judge(&self.cfg.tracking, e.as_ref(), sigma)))
                }
                None => None,
            };
            match judged {
                Some((d, u)) if u.restart => {
                    // Evidence is back after too long without: start again on it.
                    self.start(&input, &d.bbox, &scene_from_image, TrackStatus::Reset)?;
                    self.detector_accepted(&input, &d)?;
                    accepted = Some(d);
                    status = TrackStatus::Reset;
                }
                Some((d, u)) => {
                    // A verified detection is bounded by σ; one the memory does not vouch for
                    // updates with `u.bound`, teaches the correlation filter (so it follows
                    // appearance the memory has not seen) but not the memory, and counts towards
                    // `uncertain`.
                    let z = scene_from_image.apply(&d.centre);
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
                            self.detector_accepted(&input, &d)?;
                            self.premise.verified();
                        } else {
                            self.detector_learns(&input, &d)?;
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
            if status == TrackStatus::Outlier && self.outliers >= self.cfg.tracking.reset_after_outliers {
                // Repeated confident detections that contradict the set: the model was violated
                // (a manoeuvre beyond the bound, a camera jump). Start again on the detection,
                // if the memory vouches for it.
                let (w, h) = (fw as f64, fh as f64);
                if let Some(d) = candidates
                    .iter()
                    .filter(|d| d.bbox.inside(w, h))
                    .max_by(|a, b| a.score.total_cmp(&b.score))
                    .copied()
                {
                    let e = self.evidence(&input, &d, sigma)?;
                    if premise::supports(&self.cfg.tracking, e.as_ref(), sigma) {
                        self.start(&input, &d.bbox, &scene_from_image, TrackStatus::Reset)?;
                        self.detector_accepted(&input, &d)?;
                        accepted = Some(d);
                        status = TrackStatus::Reset;
                    }
                }
            }
            if matches!(status, TrackStatus::Coast | TrackStatus::Outlier) {
                self.premise.missed();
            }
            if status != TrackStatus::Reset && self.premise.uncertain(&self.cfg.tracking) {
                status = TrackStatus::Uncertain;
            }
            // Lost: too many frames without a detection, or the set is too large to mean anything.
            if matches!(status, TrackStatus::Coast | TrackStatus::Outlier | TrackStatus::Uncertain) {
                let too_long = self.misses >= self.cfg.tracking.lost_after_misses;
                let est = self.track.estimate_in_image(&image_from_scene, self.box_size);
                let too_big = est
                    .map(|e| e.ellipse_in_image.area() > self.cfg.tracking.lost_area_ratio * e.bbox.area().max(1.0))
                    .unwrap_or(true);
                let outside = est
                    .map(|e| {
                        let c = e.centre_in_image;
                        c.x < 0.0 || c.y < 0.0 || c.x > fw as f64 || c.y > fh as f64
                    })
                    .unwrap_or(true);
                if too_long || too_big || outside {
                    self.track.clear();
                    if let Some(c) = self.compare.as_mut() {
                        c.clear();
                    }
                    status = TrackStatus::Lost;
                }
            }
        }

        let estimate = if status == TrackStatus::Lost {
            None
        } else {
            self.track.estimate_in_image(&image_from_scene, self.box_size)
        };
        let compare = self.compare.as_ref().and_then(|c| c.estimate_in_image(&image_from_scene, self.box_size));
        // Kept through a loss: the camera usually still points at the target, which must stay
        // out of the ego-motion estimate.
        if let Some(e) = &estimate {
            self.last_box = Some(e.bbox);
        }
        self.end_frame(&input)?;
        self.grey = grey;
        Ok(FrameResult {
            index: frame.index,
            time_s: frame.time_s,
            status,
            detection: accepted.map(|d| d.bbox),
            detection_score: accepted.map(|d| d.score),
            estimate,
            predicted_in_image,
            compare,
            ego,
            frame_width: fw,
            frame_height: fh,
        })
    }

    /// Keeps the model's time step at the frames' own spacing (variable frame rate): a step that
    /// differs from the model's by more than 1% rebuilds A and Q.
    fn follow_time_step(&mut self, time_s: f64) {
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

    /// The measurement bound per axis for the current box: `sigma_px + sigma_rel × side`.
    fn sigma(&self) -> Vector2<f64> {
        let f = &self.cfg.filter;
        Vector2::new(f.sigma_px + f.sigma_rel * self.box_size.0, f.sigma_px + f.sigma_rel * self.box_size.1)
    }

    fn any_track_started(&self) -> bool {
        self.box_size.0 > 0.0
    }

    fn start(&mut self, input: &DetectInput<'_>, b: &BBox, scene_from_image: &Affine2, st: TrackStatus) -> Result<()> {
        let (cx, cy) = b.centre();
        let z = scene_from_image.apply(&Vector2::new(cx, cy));
        self.box_size = (b.w, b.h);
        let sigma = self.sigma();
        self.track.init(&self.cfg, z, sigma);
        if let Some(c) = self.compare.as_mut() {
            c.init(&self.cfg, z, sigma);
        }
        self.appearance.seed(input, b)?;
        // The anchor is the target as first given; a reset (on verified evidence) keeps it.
        if st == TrackStatus::Init || !self.anchor.is_seeded() {
            self.anchor.seed(input, b)?;
        } else {
            self.anchor.follow(input, Vector2::new(cx, cy), self.box_size)?;
        }
        self.premise.verified();
        if self.cfg.detector.appearance_model == AppearanceModel::Dcf {
            self.dcf.seed(input, b)?;
        }
        self.misses = 0;
        self.outliers = 0;
        self.acquire_history.clear();
        self.lost_frames = 0;
        Ok(())
    }

    fn detect(&mut self, input: &DetectInput<'_>, gate: &Gate) -> Result<Vec<Detection>> {
        match self.cfg.detector.kind {
            DetectorKind::Auto | DetectorKind::Appearance => match self.cfg.detector.appearance_model {
                AppearanceModel::Dcf => self.dcf.detect(input, Some(gate)),
                AppearanceModel::Ncc => self.appearance.detect(input, Some(gate)),
            },
            DetectorKind::Motion => self.motion.detect(input, Some(gate)),
            DetectorKind::Color => self.color.detect(input, Some(gate)),
        }
    }

    /// A detection the memory did not vouch for was used (with σ × `unverified_sigma_factor`):
    /// the correlation filter still adapts to it (appearance the memory has not seen), the
    /// memory only follows the size.
    fn detector_learns(&mut self, input: &DetectInput<'_>, d: &Detection) -> Result<()> {
        if matches!(self.cfg.detector.kind, DetectorKind::Auto | DetectorKind::Appearance)
            && self.cfg.detector.appearance_model == AppearanceModel::Dcf
        {
            self.dcf.accepted(input, d)?;
            self.box_size = self.dcf.box_size();
            self.appearance.follow_size(self.box_size);
            return self.anchor.follow(input, d.centre, self.box_size);
        }
        Ok(())
    }

    fn detector_accepted(&mut self, input: &DetectInput<'_>, d: &Detection) -> Result<()> {
        if matches!(self.cfg.detector.kind, DetectorKind::Auto | DetectorKind::Appearance) {
            if self.cfg.detector.appearance_model == AppearanceModel::Dcf {
                self.dcf.accepted(input, d)?;
                self.box_size = self.dcf.box_size();
                // Keep the re-acquisition template at the tracked size, learning only what the
                // filter learned from.
                if self.dcf.learned_last() {
                    self.appearance.follow(input, d.centre, self.box_size)?;
                }
            } else {
                self.appearance.accepted(input, d)?;
                self.box_size = self.appearance.box_size();
            }
        } else {
            let a = self.cfg.detector.scale_smoothing;
            self.box_size = (self.box_size.0 * (1.0 - a) + d.bbox.w * a, self.box_size.1 * (1.0 - a) + d.bbox.h * a);
        }
        self.anchor.follow(input, d.centre, self.box_size)
    }

    /// What the long-term memory sees around a detection: the best of the anchor and (unless
    /// it is the detector itself) the template that learns only from verified frames, searched
    /// `verify_search_sigmas`·σ around the detection's centre.
    fn evidence(&mut self, input: &DetectInput<'_>, d: &Detection, sigma: Vector2<f64>) -> Result<Option<Evidence>> {
        let gate = Gate { centre: d.centre, half: sigma * self.cfg.tracking.verify_search_sigmas };
        let look = |m: &mut Appearance| -> Result<Option<Evidence>> {
            Ok(m.locate(input.grey, &gate)?.and_then(|(c, score)| {
                m.score_at(d.centre).map(|at| Evidence { score, score_at_detection: at, offset: c - d.centre })
            }))
        };
        let mut best = look(&mut self.anchor)?;
        let template_is_detector = matches!(self.cfg.detector.kind, DetectorKind::Auto | DetectorKind::Appearance)
            && self.cfg.detector.appearance_model == AppearanceModel::Ncc;
        if !template_is_detector {
            if let Some(m) = look(&mut self.appearance)? {
                if best.map(|b| m.score_at_detection > b.score_at_detection).unwrap_or(true) {
                    best = Some(m);
                }
            }
        }
        Ok(best)
    }

    /// After a frame without verified evidence: the verified memory's own strong match in the
    /// gate, as a candidate beside the detector's (which may be what drifted).
    fn memory_candidate(&mut self, input: &DetectInput<'_>, gate: &Gate) -> Result<Option<Detection>> {
        if self.cfg.detector.appearance_model == AppearanceModel::Ncc {
            return Ok(None);
        }
        let Some((centre, score)) = self.appearance.locate(input.grey, gate)? else { return Ok(None) };
        if score < self.cfg.detector.reacquire_min_score {
            return Ok(None);
        }
        let (w, h) = self.box_size;
        Ok(Some(Detection { bbox: BBox::from_centre(centre.x, centre.y, w, h), centre, score }))
    }

    /// Finds a target to start on. With a template (after a loss) only the appearance detector
    /// may re-acquire, by a whole-frame search scoring at least `reacquire_min_score`: a motion
    /// blob would replace the learned appearance by whatever moved. Without one (no `--init-box`),
    /// the largest blob that stayed near the same place for `acquire_frames` frames (motion, or
    /// colour for the colour detector). Candidates must lie wholly inside the frame.
    fn acquire(&mut self, input: &DetectInput<'_>) -> Result<Option<Detection>> {
        let (w, h) = (input.grey.cols() as f64, input.grey.rows() as f64);
        let inside = |d: &Detection| d.bbox.inside(w, h);
        if self.appearance.is_seeded()
            && matches!(self.cfg.detector.kind, DetectorKind::Auto | DetectorKind::Appearance)
        {
            // A whole-frame search is costly: while lost, try every `reacquire_every` frames.
            self.lost_frames += 1;
            if !(self.lost_frames - 1).is_multiple_of(self.cfg.tracking.reacquire_every as u64) {
                return Ok(None);
            }
            let found = self.appearance.detect(input, None)?;
            return Ok(found.into_iter().find(|d| d.score >= self.cfg.detector.reacquire_min_score && inside(d)));
        }
        let mut found = match self.cfg.detector.kind {
            DetectorKind::Color => self.color.detect(input, None)?,
            _ => self.motion.detect(input, None)?,
        };
        found.retain(inside);
        found.sort_by(|a, b| b.bbox.area().total_cmp(&a.bbox.area()));
        let Some(best) = found.into_iter().next() else {
            self.acquire_history.clear();
            return Ok(None);
        };
        // Persistence: the blob's centre moved less than half its size since the last frame.
        if let Some(last) = self.acquire_history.last() {
            let moved = (best.centre - last.centre).norm();
            if moved > 0.5 * best.bbox.w.min(best.bbox.h).max(4.0) {
                self.acquire_history.clear();
            }
        }
        self.acquire_history.push(best);
        if self.acquire_history.len() >= self.cfg.detector.acquire_frames as usize {
            Ok(Some(best))
        } else {
            Ok(None)
        }
    }

    fn end_frame(&mut self, input: &DetectInput<'_>) -> Result<()> {
        // The motion detector needs the previous frame only while it may be asked: to acquire
        // (no template yet) or as the configured detector.
        let motion_needed = self.cfg.detector.kind == DetectorKind::Motion
            || (!self.appearance.is_seeded() && self.cfg.detector.kind != DetectorKind::Color);
        if motion_needed || !self.track.active() {
            self.motion.end_frame(input)?;
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// The run loop: source → tracker → overlay → sinks, CSV, summary.

use crate::output::{AtomicFile, CsvWriter};
use crate::overlay::Overlay;
use crate::video::{FrameSink, FrameSource, PngDirSink, VideoSink};
use std::collections::BTreeMap;
use std::io::{IsTerminal, Write as _};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;

/// What `track` reads and writes.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    pub input: String,
    pub output_clip: Option<PathBuf>,
    pub csv: Option<PathBuf>,
    pub frames_dir: Option<PathBuf>,
    pub summary_json: Option<PathBuf>,
    pub mot: Option<PathBuf>,
    pub init_box: Option<BBox>,
    pub fps: Option<f64>,
    pub compare: bool,
    /// Show a progress bar (only when stderr is a terminal).
    pub progress: bool,
    /// OTB ground truth: when given, the summary carries the metrics.
    pub gt: Option<PathBuf>,
    /// Append the extension columns (detection score, camera motion) to the CSV.
    pub csv_extra: bool,
    /// The config file read (an input no output may replace).
    pub config: Option<PathBuf>,
}

/// What a run did (the JSON summary).
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunSummary {
    pub input: String,
    pub frames: usize,
    pub width: i32,
    pub height: i32,
    pub fps_input: f64,
    /// Frames processed per second of wall time (decode, track, draw, encode).
    pub fps_processing: f64,
    pub elapsed_s: f64,
    pub statuses: BTreeMap<String, usize>,
    pub interrupted: bool,
    pub filter: String,
    pub detector: String,
    pub clip_codec: Option<String>,
    /// OTB metrics, when ground truth was given.
    pub metrics: Option<crate::eval::Metrics>,
    pub config: Config,
}

/// Runs the tracker over a whole input. `interrupt` is polled between frames: when it is set,
/// the current frame is finished and every output is closed so it is complete for the frames done.
pub fn run_track(cfg: Config, opts: &RunOptions, interrupt: &AtomicBool) -> Result<RunSummary> {
    check_paths(opts)?;
    let mut source: Box<dyn FrameSource> = crate::video::open_source(&opts.input, opts.fps)?;
    let gt = opts.gt.as_deref().map(crate::eval::read_groundtruth).transpose()?;
    let mut metrics = gt.as_ref().map(|_| crate::eval::MetricsAcc::default());
    let fps = source.fps();
    // Open every file output before the first frame, so a bad path fails before any work.
    let mut csv = opts
        .csv
        .as_deref()
        .map(|p| CsvWriter::create(p, opts.csv_extra))
        .transpose()
        .map_err(|e| out_err(opts.csv.as_deref(), e))?;
    let mut mot =
        opts.mot.as_deref().map(AtomicFile::create).transpose().map_err(|e| out_err(opts.mot.as_deref(), e))?;
    let pngs = opts.frames_dir.as_deref().map(PngDirSink::create).transpose()?;
    if let Some(p) = &opts.output_clip {
        crate::video::check_clip_target(p, &cfg.output)?;
        if let Some(parent) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
            if !parent.is_dir() {
                return Err(Error::output(p.display(), "the output folder does not exist"));
            }
        }
    }
    let tracker_opts = TrackerOptions { fps, init_box: opts.init_box, compare: opts.compare };
    let detector = format!("{:?}", cfg.detector.kind).to_lowercase();
    let filter = cfg.filter.kind.name().to_string();
    let mut tracker = Tracker::new(cfg.clone(), tracker_opts)?;
    let mut overlay = Overlay::new(cfg.overlay.clone());
    let draw = opts.output_clip.is_some() || opts.frames_dir.is_some();
    let len_hint = source.len_hint();

    let bar = progress_bar(len_hint, opts.progress);
    let start = std::time::Instant::now();
    let mut statuses: BTreeMap<String, usize> = BTreeMap::new();
    let (mut width, mut height) = (0, 0);
    let mut n = 0usize;
    let mut interrupted = false;
    // Three stages on their own threads, joined by short bounded queues: decoding, tracking and
    // drawing (here), encoding. Frame buffers travel back to the reader to be reused.
    let clip_codec = std::thread::scope(|scope| -> Result<Option<String>> {
        let (frame_tx, frame_rx) = mpsc::sync_channel::<Result<Frame>>(FRAMES_IN_FLIGHT);
        let (recycle_tx, recycle_rx) = mpsc::channel::<Mat>();
        let reader = scope.spawn(move || loop {
            let mut f = Frame::default();
            if let Ok(m) = recycle_rx.try_recv() {
                f.image = m;
            }
            match source.read(&mut f) {
                Ok(true) => {
                    if frame_tx.send(Ok(f)).is_err() {
                        break;
                    }
                }
                Ok(false) => break,
                Err(e) => {
                    let _ = frame_tx.send(Err(e));
                    break;
                }
            }
        });
        let (out_tx, out_rx) = mpsc::sync_channel::<ToWriter>(FRAMES_IN_FLIGHT);
        let writer = draw.then(|| {
            let recycle = recycle_tx.clone();
            let clip_path = opts.output_clip.clone();
            let clip_cfg = cfg.output.clone();
            scope.spawn(move || write_frames(out_rx, recycle, clip_path, clip_cfg, pngs, fps))
        });
        let mut writer_gone = false;
        for item in frame_rx.iter() {
            let mut frame = item?;
            if n == 0 {
                width = frame.image.cols();
                height = frame.image.rows();
                if let Some(b) = &opts.init_box {
                    let clipped = fit_init_box(b, width, height, &opts.input)?;
                    if clipped != *b {
                        eprintln!(
                            "note: --init-box {b} overhangs the {width}x{height} first frame: clipped to {clipped}"
                        );
                        tracker.replace_init_box(clipped);
                    }
                }
            } else if frame.image.cols() != width || frame.image.rows() != height {
                return Err(Error::input(
                    &opts.input,
                    format!(
                        "frame {} is {}x{}, the first was {width}x{height}",
                        n + 1,
                        frame.image.cols(),
                        frame.image.rows()
                    ),
                ));
            }
            let r = tracker.process(&frame)?;
            *statuses.entry(r.status.as_str().to_string()).or_insert(0) += 1;
            if let (Some(m), Some(g)) = (metrics.as_mut(), gt.as_ref()) {
                m.add(g.get(r.index).copied().flatten().as_ref(), &crate::eval::row_from_result(&r));
            }
            if let Some(w) = csv.as_mut() {
                w.write(&r).map_err(|e| out_err(opts.csv.as_deref(), e))?;
            }
            if let (Some(m), Some(e)) = (mot.as_mut(), &r.estimate) {
                writeln!(
                    m,
                    "{},1,{:.2},{:.2},{:.2},{:.2},1,-1,-1,-1",
                    r.index + 1,
                    e.bbox.x,
                    e.bbox.y,
                    e.bbox.w,
                    e.bbox.h
                )
                .map_err(|e| out_err(opts.mot.as_deref(), e))?;
            }
            if draw {
                overlay.draw(&mut frame.image, &r)?;
                if out_tx.send(ToWriter::Frame(frame.image)).is_err() {
                    writer_gone = true;
                    break;
                }
            } else {
                let _ = recycle_tx.send(frame.image);
            }
            n += 1;
            bar.inc(1);
            if interrupt.load(Ordering::SeqCst) {
                interrupted = true;
                break;
            }
        }
        drop(frame_rx);
        let _ = reader.join();
        if !writer_gone {
            let _ = out_tx.send(ToWriter::Finish);
        }
        drop(out_tx);
        match writer {
            Some(h) => h.join().map_err(|_| Error::Usage("the writer thread panicked".into()))?,
            None => Ok(None),
        }
    })?;
    bar.finish_and_clear();
    if n == 0 {
        return Err(Error::input(&opts.input, "no frames could be read"));
    }
    if !interrupted {
        if let Some(len) = len_hint {
            if n + 1 < len {
                eprintln!(
                    "warning: {}: decoding stopped after {n} of {len} frames (truncated or damaged); outputs cover those {n}",
                    opts.input
                );
            }
        }
    }
    if let Some(w) = csv.take() {
        w.finish().map_err(|e| out_err(opts.csv.as_deref(), e))?;
    }
    if let Some(m) = mot.take() {
        m.commit().map_err(|e| out_err(opts.mot.as_deref(), e))?;
    }
    let elapsed = start.elapsed().as_secs_f64();
    let summary = RunSummary {
        input: opts.input.clone(),
        frames: n,
        width,
        height,
        fps_input: fps,
        fps_processing: n as f64 / elapsed.max(1e-9),
        elapsed_s: elapsed,
        statuses,
        interrupted,
        filter,
        detector,
        clip_codec,
        metrics: metrics.map(|m| m.finish()),
        config: cfg,
    };
    if let Some(p) = &opts.summary_json {
        crate::output::write_json(p, &summary).map_err(|e| out_err(Some(p), e))?;
    }
    Ok(summary)
}

/// Frames queued between the stages: enough to smooth out jitter, few enough that memory does
/// not depend on the clip.
const FRAMES_IN_FLIGHT: usize = 3;

enum ToWriter {
    Frame(Mat),
    /// Everything was sent: close the outputs and move them into place. Without it (the run
    /// failed), the sinks are dropped and leave nothing under their final names.
    Finish,
}

/// The encoding stage: writes annotated frames to the clip (opened on the first frame, when its
/// size is known) and the PNG folder; returns the clip's codec.
fn write_frames(
    rx: mpsc::Receiver<ToWriter>,
    recycle: mpsc::Sender<Mat>,
    clip_path: Option<PathBuf>,
    clip_cfg: crate::config::OutputConfig,
    mut pngs: Option<PngDirSink>,
    fps: f64,
) -> Result<Option<String>> {
    let mut clip: Option<VideoSink> = None;
    for msg in rx {
        match msg {
            ToWriter::Frame(m) => {
                if let (None, Some(p)) = (&clip, &clip_path) {
                    clip = Some(VideoSink::create_with(p, fps, m.size().cv("frame size")?, &clip_cfg)?);
                }
                if let Some(c) = clip.as_mut() {
                    c.write(&m)?;
                }
                if let Some(p) = pngs.as_mut() {
                    p.write(&m)?;
                }
                let _ = recycle.send(m);
            }
            ToWriter::Finish => {
                let codec = clip.as_ref().map(|c| c.fourcc().to_string());
                if let Some(c) = clip.take() {
                    Box::new(c).finish()?;
                }
                if let Some(p) = pngs.take() {
                    Box::new(p).finish()?;
                }
                return Ok(codec);
            }
        }
    }
    Err(Error::Usage("the run stopped before its outputs were complete".into()))
}

/// The share of an init box that must lie in the first frame for it to be clipped to the frame
/// rather than refused.
const INIT_BOX_MIN_INSIDE: f64 = 0.5;

/// An init box clipped to the frame when it is mostly inside; refused, with its overlap, when not.
fn fit_init_box(b: &BBox, width: i32, height: i32, input: &str) -> Result<BBox> {
    let (w, h) = (width as f64, height as f64);
    if b.inside(w, h) {
        return Ok(*b);
    }
    let inside = b.visible_fraction(w, h);
    if inside < INIT_BOX_MIN_INSIDE {
        return Err(Error::Usage(format!(
            "--init-box {b} lies mostly outside the {width}x{height} first frame of {input} ({:.0}% of it inside; at least {:.0}% needed)",
            inside * 100.0,
            INIT_BOX_MIN_INSIDE * 100.0
        )));
    }
    let (x0, y0) = (b.x.max(0.0), b.y.max(0.0));
    let (x1, y1) = ((b.x + b.w).min(w), (b.y + b.h).min(h));
    Ok(BBox::new(x0, y0, x1 - x0, y1 - y0))
}

/// Before any work: no output on an input or on another output, every output folder present.
fn check_paths(opts: &RunOptions) -> Result<()> {
    use crate::paths::{check, check_folder, Named};
    let input = crate::paths::input_location(&opts.input);
    let mut inputs: Vec<Named<'_>> = Vec::new();
    if let Some(p) = &input {
        inputs.push(Named::new("INPUT", p));
    }
    for (flag, p) in [("--gt", &opts.gt), ("--config", &opts.config)] {
        if let Some(p) = p {
            inputs.push(Named::new(flag, p));
        }
    }
    let outputs: Vec<Named<'_>> =
        [("-o", &opts.output_clip), ("--csv", &opts.csv), ("--mot", &opts.mot), ("--summary-json", &opts.summary_json)]
            .into_iter()
            .filter_map(|(flag, p)| p.as_deref().map(|p| Named::new(flag, p)))
            .collect();
    check(&inputs, &outputs)?;
    if let Some(d) = &opts.frames_dir {
        let mut all = inputs.clone();
        all.extend(outputs.iter().cloned());
        check_folder(&all, &Named::new("--frames-dir", d))?;
    }
    Ok(())
}

fn out_err(p: Option<&std::path::Path>, e: std::io::Error) -> Error {
    Error::output(p.map(|p| p.display().to_string()).unwrap_or_default(), e.to_string())
}

/// A progress bar on stderr that hides itself when stderr is not a terminal or when disabled,
/// so callers never branch on it.
pub fn progress_bar(len: Option<usize>, enabled: bool) -> indicatif::ProgressBar {
    if !enabled || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = match len {
        Some(n) => indicatif::ProgressBar::new(n as u64),
        None => indicatif::ProgressBar::new_spinner(),
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} frames  {per_sec}  ETA {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn init_box_is_clipped_when_mostly_inside_and_refused_otherwise() {
        let b = BBox::new(-1.0, 10.0, 20.0, 10.0);
        assert_eq!(fit_init_box(&b, 100, 50, "x").unwrap(), BBox::new(0.0, 10.0, 19.0, 10.0));
        let inside = BBox::new(5.0, 5.0, 10.0, 10.0);
        assert_eq!(fit_init_box(&inside, 100, 50, "x").unwrap(), inside);
        // 0,0,1e9,1e9 holds the frame but is almost all outside it
        let e = fit_init_box(&BBox::new(0.0, 0.0, 1e9, 1e9), 100, 50, "x").unwrap_err().to_string();
        assert!(e.contains("mostly outside") && e.contains("0% of it inside"), "{e}");
        let e = fit_init_box(&BBox::new(90.0, 0.0, 40.0, 10.0), 100, 50, "x").unwrap_err().to_string();
        assert!(e.contains("25% of it inside"), "{e}");
    }
}
