//! The tracking lifecycle (DESIGN.md §4): start, predict and gate, pick a candidate, check the
//! premise, update / coast / outlier, reset, `uncertain`, lost, and the re-acquisition cadence.
//!
//! Pure: no OpenCV and no frames. The vision front end proposes candidate detections and answers
//! the lifecycle's questions (is this detection on the target? learn from it; start on this box)
//! through [`FrontEnd`], so the whole lifecycle runs on scripted detections in tests.

use crate::config::Config;
use crate::config::{Disputed, MotionModel, TooLargeSet};
use crate::error::Result;
use crate::filter::{model, AnyFilter, Estimate, FilterKind, LinearModel, StateFilter, StepStatus, TrackFilter};
use crate::geometry::{Affine2, BBox, Ellipse2, Ellipsoid, SumCriterion};
use crate::track::premise::{self, AcrossStrip, Evidence, Premise, Use};
use crate::track::result::{Detection, Gate, PremiseFinding, PremiseReport, TargetEstimate, TrackStatus};
use nalgebra::{SVector, Vector2};

/// One filter with its current estimate, for state size N (positions at 0, 1; velocities at 2, 3).
#[derive(Debug, Clone)]
struct Track<const N: usize> {
    filter: TrackFilter<N, 2>,
    est: Option<Estimate<N>>,
    predicted: Option<Estimate<N>>,
    /// With `filter.tight_ellipse`: the smallest box short side (px) whose reported ellipse may
    /// come from [`Self::tight`], and the smallest after a verified update.
    tight_min_side: Option<TightSides>,
    /// The position-area update of the last prediction with the last strips (the same premise
    /// as `est`'s, so it holds the state whenever `est` must), and the smallest box short side it
    /// is drawn for (the verified reach after a verified update); reported when its position set
    /// is the smaller. The recursion goes on from `est`.
    tight: Option<(Estimate<N>, f64)>,
    /// With `filter.tight_ellipse_joint_cut`: the last update's predicted position set, its
    /// measured centre and its strips' half-widths (scene px), to cut the reported set by both
    /// strips at once where [`Self::tight`] may be drawn.
    cut: Option<(Ellipse2, Vector2<f64>, Vector2<f64>)>,
    /// The half-width of the strip across the travel the last update's drawn set was cut by.
    across_cut: Option<f64>,
}

/// `filter.tight_ellipse_min_side_px`, `tight_ellipse_verified_min_side_px` and
/// `tight_ellipse_joint_cut`.
#[derive(Debug, Clone, Copy)]
struct TightSides {
    any: f64,
    verified: f64,
    joint: bool,
}

impl<const N: usize> Track<N> {
    fn new(filter: AnyFilter<N, 2>, tight_min_side: Option<TightSides>) -> Self {
        Self {
            filter: TrackFilter::new(filter),
            est: None,
            predicted: None,
            tight_min_side,
            tight: None,
            cut: None,
            across_cut: None,
        }
    }

    fn init(&mut self, centre_scene: Vector2<f64>, half_widths: SVector<f64, N>) {
        let mut c = SVector::<f64, N>::zeros();
        c[0] = centre_scene.x;
        c[1] = centre_scene.y;
        self.est = Some(self.filter.filter.initial(&Ellipsoid::from_box(c, half_widths)));
        self.predicted = None;
        self.tight = None;
        self.cut = None;
        self.across_cut = None;
        self.filter.restart();
    }

    fn predict(&mut self) -> Result<()> {
        self.predicted = match &self.est {
            Some(e) => Some(self.filter.predict(e)?),
            None => None,
        };
        Ok(())
    }

    /// The predicted region's position shadow (scene px).
    fn predicted_position(&self) -> Option<Ellipse2> {
        self.predicted.as_ref().map(|p| self.filter.filter.region(p).project2(0, 1))
    }

    /// True when the measured centre's strips meet the predicted region (DESIGN.md §4 gating).
    fn consistent(&self, z_scene: Vector2<f64>, sigma: Vector2<f64>) -> bool {
        self.predicted
            .as_ref()
            .is_some_and(|p| self.filter.filter.consistent(p, &[Some(z_scene.x), Some(z_scene.y)], &sigma))
    }

    /// The predicted set's velocity centre (scene px/s).
    fn predicted_velocity(&self) -> Option<Vector2<f64>> {
        self.predicted.as_ref().map(|p| Vector2::new(p.centre[2], p.centre[3]))
    }

    /// Applies the measured centre bounded by `sigma` (or none: the prediction stands);
    /// `verified`: the memory vouched for the detection. The set drawn after an update
    /// ([`Self::tight`]) is also cut by `across` when given (scene px: a unit normal `n`, and
    /// |n·p − y| ≤ half, the strip across the target's travel): the least-area set holding what
    /// it and that strip hold. The recursion goes on from the set the axes' strips made.
    fn apply(
        &mut self,
        z: Option<Vector2<f64>>,
        sigma: Vector2<f64>,
        verified: bool,
        across: Option<(Vector2<f64>, f64, f64)>,
    ) -> Result<StepStatus> {
        self.tight = None;
        self.cut = None;
        self.across_cut = None;
        let Some(pred) = self.predicted.take() else {
            return Ok(StepStatus::Coast);
        };
        let next = match z {
            Some(centre) => {
                let z = [Some(centre.x), Some(centre.y)];
                let f = &self.filter.filter;
                let next = f.update_within(&pred, &z, &sigma)?;
                if let (Some(m), StepStatus::Update) = (self.tight_min_side, next.status) {
                    let reach = if verified { m.any.min(m.verified) } else { m.any };
                    // A numerical failure of the second bound only leaves the first one drawn.
                    let mut drawn = f
                        .update_by(&pred, &z, &sigma, SumCriterion::Position)
                        .and_then(|r| r.ok())
                        .filter(|t| t.status == StepStatus::Update);
                    if let (Some(t), Some((n, y, half))) = (drawn.as_mut(), across) {
                        self.across_cut = cut_across(f, t, (n, y, half), centre, sigma).then_some(half);
                    }
                    self.tight = drawn.map(|t| (t, reach));
                    if m.joint {
                        let shadow = f.region(&pred).project2(0, 1);
                        self.cut = Some((shadow, centre, sigma));
                    }
                }
                next
            }
            None => pred,
        };
        let status = next.status;
        self.est = Some(next);
        Ok(status)
    }

    /// The position set (scene px) one step of `model` after the current set, under the model's
    /// bounds alone (no measurement): it holds the target's position then whenever the current
    /// set holds its state and the bounds hold over the step.
    fn lookahead(&self, model: &LinearModel<N, 2>) -> Result<Option<Ellipse2>> {
        let Some(e) = self.est.as_ref() else { return Ok(None) };
        let mut f = self.filter.clone();
        f.set_dynamics(model);
        let p = f.predict(e)?;
        Ok(Some(f.filter.region(&p).project2(0, 1)))
    }

    /// The estimate drawn and reported; `joint`: the size doubt allows the joint cut
    /// ([`Self::cut`]) of the last update's set.
    fn estimate_in_image(&self, image_from_scene: &Affine2, size: (f64, f64), joint: bool) -> Option<TargetEstimate> {
        let e = self.est.as_ref()?;
        let centre_scene = Vector2::new(e.centre[0], e.centre[1]);
        let centre_in_image = image_from_scene.apply(&centre_scene);
        let mut position = self.filter.filter.region(e).project2(0, 1);
        if let Some((t, _)) = self.tight.as_ref().filter(|(_, reach)| size.0.min(size.1) >= *reach) {
            let tight = self.filter.filter.region(t).project2(0, 1);
            if tight.area() < position.area() {
                position = tight;
            }
            // Both the prediction and the reported set hold the state within the strips' box.
            if let Some((predicted, z, half)) = self.cut.as_ref().filter(|_| joint) {
                for set in [position, *predicted] {
                    if let Some(cut) = set.within_box(z, half).filter(|c| c.area() < position.area()) {
                        position = cut;
                    }
                }
            }
        }
        let ellipse_in_image = position.transformed(image_from_scene);
        Some(TargetEstimate {
            centre_in_image,
            velocity_scene: Vector2::new(e.centre[2], e.centre[3]),
            bbox: BBox::from_centre(centre_in_image.x, centre_in_image.y, size.0, size.1),
            ellipse_in_image,
        })
    }
}

/// Rounds of the strips along and across the travel after the first cut across ([`cut_across`]).
const ALONG_ACROSS_ROUNDS: usize = 2;

/// Cuts the drawn set `t` across the target's travel (`across`: a unit normal `n` in the scene,
/// and |n·p − y| ≤ half), then by the strips along and across it in turn, each cut the least
/// area holding what the set and its strip hold. The strip along the travel is centred on the
/// axes' strips (`centre`, half-widths `sigma`) and as wide as the drawn set reached along the
/// travel before, over √2 (so the set keeps its slack along the travel, where a box on a part of
/// the vehicle is off), and at least as wide as the axes' strips reach that way (so it holds
/// whatever they hold). True when the first cut was made; a strip that misses the set, or a
/// numerical failure, leaves it as it is.
fn cut_across<const N: usize>(
    f: &AnyFilter<N, 2>,
    t: &mut Estimate<N>,
    (n, y, half): (Vector2<f64>, f64, f64),
    centre: Vector2<f64>,
    sigma: Vector2<f64>,
) -> bool {
    let in_state = |v: Vector2<f64>| {
        let mut h = SVector::<f64, N>::zeros();
        (h[0], h[1]) = (v.x, v.y);
        h
    };
    let u = Vector2::new(n.y, -n.x);
    let (h_across, h_along) = (in_state(n), in_state(u));
    let reach = premise::support(sigma, u);
    let along = reach.max(t.as_set().extent_along(&h_along) / std::f64::consts::SQRT_2);
    // A cut is kept unless it would draw more area (at the edge of cutting at all, rounding).
    let area = |e: &Estimate<N>| e.as_set().project2(0, 1).area();
    let cut = |h: &SVector<f64, N>, y: f64, half: f64, t: &mut Estimate<N>| match f.cut_by(
        t,
        h,
        y,
        half,
        SumCriterion::Position,
    ) {
        Some(Ok(Some(c))) => {
            if area(&c) <= area(t) {
                *t = c;
            }
            true
        }
        _ => false,
    };
    if !cut(&h_across, y, half, t) {
        return false;
    }
    for _ in 0..ALONG_ACROSS_ROUNDS {
        cut(&h_along, u.dot(&centre), along, t);
        cut(&h_across, y, half, t);
    }
    true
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

/// The constant-velocity and constant-acceleration models for a time step of `dt` s.
/// The camera motion's error is held to `ego_px` (at least `filter.ego_bound_px`).
fn cv_model(cfg: &Config, dt: f64, ego_px: f64) -> LinearModel<4, 2> {
    let f = &cfg.filter;
    model::constant_velocity_2d(dt, f.accel_bound_px_s2, ego_px, f.sigma_px)
}

fn ca_model(cfg: &Config, dt: f64, ego_px: f64) -> LinearModel<6, 2> {
    let f = &cfg.filter;
    model::constant_acceleration_2d(dt, f.jerk_bound_px_s3, ego_px, f.sigma_px)
}

/// The configured filter of `kind` for a model, which must be valid.
fn filter_for<const N: usize>(cfg: &Config, kind: FilterKind, m: LinearModel<N, 2>) -> Result<AnyFilter<N, 2>> {
    m.validate()?;
    Ok(AnyFilter::new(kind, m).with_criteria(cfg.filter.predict_criterion, cfg.filter.update_criterion))
}

impl AnyTrack {
    fn new(cfg: &Config, kind: FilterKind, fps: f64) -> Result<Self> {
        let dt = 1.0 / fps;
        let f = &cfg.filter;
        let tight =
            (f.tight_ellipse && kind == FilterKind::SetMembership && f.update_criterion != SumCriterion::Position)
                .then_some(TightSides {
                    any: f.tight_ellipse_min_side_px,
                    verified: f.tight_ellipse_verified_min_side_px,
                    joint: f.tight_ellipse_joint_cut,
                });
        let ego = f.ego_bound_px;
        Ok(match f.model {
            MotionModel::ConstantVelocity => {
                AnyTrack::Cv(Track::new(filter_for(cfg, kind, cv_model(cfg, dt, ego))?, tight))
            }
            MotionModel::ConstantAcceleration => {
                AnyTrack::Ca(Track::new(filter_for(cfg, kind, ca_model(cfg, dt, ego))?, tight))
            }
        })
    }

    /// Replaces the dynamics for a time step of `dt` s (a variable-frame-rate source).
    fn set_dt(&mut self, cfg: &Config, dt: f64, ego_px: f64) {
        match self {
            AnyTrack::Cv(t) => t.filter.set_dynamics(&cv_model(cfg, dt, ego_px)),
            AnyTrack::Ca(t) => t.filter.set_dynamics(&ca_model(cfg, dt, ego_px)),
        }
    }

    /// The position set `horizon_s` after the current one (scene px; see [`Track::lookahead`]).
    fn lookahead(&self, cfg: &Config, horizon_s: f64, ego_px: f64) -> Result<Option<Ellipse2>> {
        match self {
            AnyTrack::Cv(t) => t.lookahead(&cv_model(cfg, horizon_s, ego_px)),
            AnyTrack::Ca(t) => t.lookahead(&ca_model(cfg, horizon_s, ego_px)),
        }
    }

    /// Replaces the process bound for this frame's camera-motion bound `ego_px`, the time step
    /// kept (a coast goes on: its accumulated noise holds each step's own bound).
    fn set_ego_bound(&mut self, cfg: &Config, dt: f64, ego_px: f64) {
        match self {
            AnyTrack::Cv(t) => t.filter.set_process_noise(&cv_model(cfg, dt, ego_px)),
            AnyTrack::Ca(t) => t.filter.set_process_noise(&ca_model(cfg, dt, ego_px)),
        }
    }

    /// A track on a detection at `centre_scene` whose error is bounded by `sigma` per axis.
    fn init(&mut self, cfg: &Config, centre_scene: Vector2<f64>, sigma: Vector2<f64>) {
        let f = &cfg.filter;
        let (v, a) = (f.init_speed_bound_px_s, f.init_accel_bound_px_s2);
        match self {
            AnyTrack::Cv(t) => t.init(centre_scene, SVector::from([sigma.x, sigma.y, v, v])),
            AnyTrack::Ca(t) => t.init(centre_scene, SVector::from([sigma.x, sigma.y, v, v, a, a])),
        }
    }

    fn active(&self) -> bool {
        with_track!(self, t => t.est.is_some())
    }
    fn clear(&mut self) {
        with_track!(self, t => { t.est = None; t.predicted = None; t.tight = None; t.cut = None; t.across_cut = None; })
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
    fn predicted_velocity(&self) -> Option<Vector2<f64>> {
        with_track!(self, t => t.predicted_velocity())
    }
    fn across_cut(&self) -> Option<f64> {
        with_track!(self, t => t.across_cut)
    }
    /// True when an update also makes the drawn set ([`Track::tight`]).
    fn draws_tight(&self) -> bool {
        with_track!(self, t => t.tight_min_side.is_some())
    }
    fn apply(
        &mut self,
        z: Option<Vector2<f64>>,
        sigma: Vector2<f64>,
        verified: bool,
        across: Option<(Vector2<f64>, f64, f64)>,
    ) -> Result<StepStatus> {
        with_track!(self, t => t.apply(z, sigma, verified, across))
    }
    fn estimate_in_image(&self, image_from_scene: &Affine2, size: (f64, f64), joint: bool) -> Option<TargetEstimate> {
        with_track!(self, t => t.estimate_in_image(image_from_scene, size, joint))
    }
}

/// What the lifecycle asks of the vision front end.
pub trait FrontEnd {
    /// Evidence, independent of the detector's own learning, that `d` lies on the target within
    /// `sigma` (the long-term memory located around it); `None` when there is none.
    fn evidence(&mut self, d: &Detection, sigma: Vector2<f64>, box_size: (f64, f64)) -> Result<Option<Evidence>>;
    /// The track (re)starts on `b` (`status` is `Init` or `Reset`) with this box size.
    fn start(&mut self, b: &BBox, status: TrackStatus, box_size: (f64, f64)) -> Result<()>;
    /// A verified detection was applied: learn from it; returns the tracked box size.
    fn accepted(&mut self, d: &Detection, box_size: (f64, f64)) -> Result<(f64, f64)>;
    /// A detection the memory did not verify was applied; returns the tracked box size.
    fn unverified(&mut self, d: &Detection, box_size: (f64, f64)) -> Result<(f64, f64)>;
    /// About how many times larger than the tracked box the target is, by evidence the
    /// detector's size estimate does not use (1 = no doubt).
    fn size_doubt(&self) -> f64 {
        1.0
    }
    /// How well the memory's template that vouches for `d` matches at it, and at best anywhere
    /// in `window` (image px) a box or more away from it: a look-alike a restart on `d` could as
    /// well be (the anchor's where it recognises `d`, `tracking.restart_rival_vouching`). `None`
    /// when it cannot tell (no rival is then assumed).
    fn rival(&mut self, _d: &Detection, _window: &Gate, _box_size: (f64, f64)) -> Result<Option<(f64, f64)>> {
        Ok(None)
    }
}

/// The frame the lifecycle works in: its size, the camera's map to the scene, and whether that
/// map's step into this frame is held to the stated bound (`filter.ego_bound_px`: only the fine
/// stage's estimate is, [`crate::geometry::MotionStage`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    pub scene_from_image: Affine2,
    pub image_from_scene: Affine2,
    pub width: f64,
    pub height: f64,
    pub camera_measured: bool,
    /// The camera motion's own error bound for this frame, px per axis (0: none measured; the
    /// process bound takes the larger of it and `filter.ego_bound_px`).
    pub camera_bound_px: f64,
}

impl View {
    /// A frame whose camera motion was measured to its bound.
    pub fn new(scene_from_image: Affine2, width: f64, height: f64) -> Self {
        Self {
            scene_from_image,
            image_from_scene: scene_from_image.inverse().unwrap_or_default(),
            width,
            height,
            camera_measured: true,
            camera_bound_px: 0.0,
        }
    }

    /// The same frame, its camera motion measured to its bound or not.
    pub fn with_camera_measured(self, camera_measured: bool) -> Self {
        Self { camera_measured, ..self }
    }

    /// The same frame, its camera motion's own error bound `px` (per axis).
    pub fn with_camera_bound(self, px: f64) -> Self {
        Self { camera_bound_px: px, ..self }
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
    /// The set grew past `lost_area_ratio` box areas (`too_large_set = "uncertain"`): uncertain
    /// until a restart, which needs a re-acquisition's evidence.
    adrift: bool,
    /// A disputed or colour-vetoed detection updated the set, or a frame's camera motion was not
    /// measured to its bound (`tracking.disputed`, `colour_vetoed`, `unmeasured_camera` =
    /// "withhold"): nothing is vouched for until `withhold_verified_frames` verified detections
    /// in a row update it again, or a restart. Holds how many have so far.
    withheld: Option<u32>,
    /// This frame's gate (image px), from [`Self::predict`].
    gate: Option<Gate>,
    /// The detector's box axes against the image's ([`Self::set_box_angle`]).
    box_angle: f64,
    box_size: (f64, f64),
    /// The front end's size doubt after the last frame ([`FrontEnd::size_doubt`]), relative to
    /// `doubt_base`: its value at the last strong match of the memory (σ as it is), which says
    /// the box holds the whole target at the first frame's likeness, or at `init`.
    size_doubt: f64,
    doubt_base: f64,
    /// The last clear colour extent's sides over the tracked box's, per axis (1: none held), and
    /// the detections without a clear extent since (`extent_hold_frames`).
    extent_ratio: Vector2<f64>,
    since_extent: u32,
    /// Frames spent lost since the last track (for `reacquire_every`).
    lost_frames: u64,
    /// Frames spent uncertain in a row (for `reacquire_every`).
    uncertain_frames: u64,
    /// The last detection that would have restarted the track but for `restart_finds`: its
    /// scene centre, how many finds in a row it ends, and the frames judged since.
    restart_find: Option<(Vector2<f64>, u32, u32)>,
    /// The premise check of this frame's chosen detection (none judged: `None`).
    report: Option<PremiseReport>,
    /// The strips' half-widths of this frame's update (none applied: `None`).
    strip: Option<Vector2<f64>>,
    /// The half-width of the strip across the travel this frame's drawn set was also cut by.
    strip_across: Option<f64>,
    /// The previous frame's time and the time step the model is built for, s.
    last_time_s: Option<f64>,
    dt: f64,
    /// The camera motion's error bound the process bound is built for, px: the larger of
    /// `filter.ego_bound_px` and the frame's own ([`View::camera_bound_px`]).
    ego_px: f64,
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
            adrift: false,
            withheld: None,
            gate: None,
            box_angle: 0.0,
            box_size: (0.0, 0.0),
            size_doubt: 1.0,
            doubt_base: 1.0,
            extent_ratio: Vector2::new(1.0, 1.0),
            since_extent: 0,
            lost_frames: 0,
            uncertain_frames: 0,
            restart_find: None,
            report: None,
            strip: None,
            strip_across: None,
            last_time_s: None,
            dt: 1.0 / fps,
            ego_px: cfg.filter.ego_bound_px,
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

    /// The detector's error bound per axis for the current box: `sigma_px + sigma_rel × side`
    /// (what the memory's evidence is judged against), the sides those of the image-axis box
    /// holding the detector's box when its axes are turned ([`Self::set_box_angle`]).
    pub fn sigma(&self) -> Vector2<f64> {
        let (w, h) = self.box_size;
        let held = BBox::from_centre_turned(0.0, 0.0, w, h, self.box_angle);
        self.sigma_for(held.w, held.h)
    }

    /// The detector's box axes turned by `a` (radians) against the image's: σ is then taken
    /// for the image-axis box holding the turned one.
    pub fn set_box_angle(&mut self, a: f64) {
        self.box_angle = a;
    }

    /// What the size doubt D adds to a detection's bound: `sigma_size_doubt` × |D − 1| × the
    /// box's side / 2 per axis (a box on a part of a target D times its size, or D times larger
    /// than the target, is off its centre by up to that).
    pub fn doubt_px(&self) -> Vector2<f64> {
        let k = self.cfg.filter.sigma_size_doubt * (self.size_doubt - 1.0).abs() / 2.0;
        Vector2::new(self.box_size.0, self.box_size.1) * k
    }

    /// [`Self::doubt_px`] on a frame without a clear colour extent: per axis, the larger of it
    /// and what the held extent's sides say, `sigma_size_doubt` × (r − 1) × the box's side / 2
    /// (r > 1: a box on a part of a target r times its side is off its centre by up to that).
    fn held_doubt_px(&self) -> Vector2<f64> {
        let side = Vector2::new(self.box_size.0, self.box_size.1);
        let excess = self.extent_ratio.map(|r| (r - 1.0).max(0.0));
        let held = side.component_mul(&excess) * (self.cfg.filter.sigma_size_doubt / 2.0);
        self.doubt_px().zip_map(&held, f64::max)
    }

    /// The measurement bound per axis for a `w × h` box.
    pub fn sigma_for(&self, w: f64, h: f64) -> Vector2<f64> {
        let f = &self.cfg.filter;
        Vector2::new(f.sigma_px + f.sigma_rel * w, f.sigma_px + f.sigma_rel * h)
    }

    /// Keeps the model's time step at the frames' own spacing (variable frame rate): a step that
    /// differs from the model's by more than 1% rebuilds A and Q.
    pub fn follow_time_step(&mut self, time_s: f64) {
        let prev = self.last_time_s.replace(time_s);
        let Some(dt) = prev.map(|p| time_s - p).filter(|d| d.is_finite() && *d > 0.0) else { return };
        if (dt - self.dt).abs() > 0.01 * self.dt {
            self.dt = dt;
            self.track.set_dt(&self.cfg, dt, self.ego_px);
            if let Some(c) = self.compare.as_mut() {
                c.set_dt(&self.cfg, dt, self.ego_px);
            }
        }
    }

    /// The model's current time step, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Where the target can be `horizon_s` seconds after the last step, in the scene (px): the
    /// set-membership prediction over that time under the model's bounds (the acceleration
    /// bound, and the camera motion's error once, as for one frame), with no measurement. It
    /// holds the target's position then whenever the last step's set holds its state (a frame
    /// that vouches for it) and the bounds hold until then: what a pan controller needs to keep
    /// the target in view over its latency. `None` without an active track.
    pub fn lookahead(&self, horizon_s: f64) -> Result<Option<Ellipse2>> {
        if !(horizon_s.is_finite() && horizon_s > 0.0) {
            return Err(crate::error::Error::input(
                "look-ahead",
                format!("must be a positive time, got {horizon_s} s"),
            ));
        }
        self.track.lookahead(&self.cfg, horizon_s, self.ego_px)
    }

    /// While lost with a template to search for: true on the frames a whole-frame search is due
    /// (the first lost frame, then every `reacquire_every`-th).
    pub fn reacquire_due(&mut self) -> bool {
        self.lost_frames += 1;
        (self.lost_frames - 1).is_multiple_of(self.cfg.tracking.reacquire_every as u64)
    }

    /// True while the set is no longer vouched for (`uncertain`): the memory may look for the
    /// target around it.
    pub fn uncertain(&self) -> bool {
        self.active() && self.premise.uncertain(&self.cfg.tracking)
    }

    /// The premise check of the last [`Self::step`]'s chosen detection, taken (`None` when none
    /// was judged, or already taken).
    pub fn take_report(&mut self) -> Option<PremiseReport> {
        self.report.take()
    }

    /// The size doubt D the next detection's bound carries (the points' growth over the box's
    /// since the last strong match; 1: no doubt), while the track is active.
    pub fn size_doubt(&self) -> Option<f64> {
        self.active().then_some(self.size_doubt)
    }

    /// The half-widths of the strips the last [`Self::step`] updated the set with, if it did.
    pub fn take_strip(&mut self) -> Option<Vector2<f64>> {
        self.strip.take()
    }

    /// The half-width of the strip across the target's travel the last [`Self::step`] also cut
    /// the drawn set by, if it did (scene px).
    pub fn take_strip_across(&mut self) -> Option<f64> {
        self.strip_across.take()
    }

    /// The unit normal (image px) of the target's travel, the set's predicted velocity turned
    /// a quarter, when that velocity is at least `across_track_min_speed_px` a frame, the
    /// strip across it is on (`across_track_share` below 1) and there is a drawn set to cut.
    fn travel_normal(&self, view: &View) -> Option<Vector2<f64>> {
        let t = &self.cfg.tracking;
        // Only the drawn set is cut: without one there is nothing to work out.
        if t.across_track_share >= 1.0 || t.across_track_min_speed_px <= 0.0 || !self.track.draws_tight() {
            return None;
        }
        let v = view.image_from_scene.m * self.track.predicted_velocity()?;
        let speed = v.norm();
        (speed.is_finite() && speed * self.dt >= t.across_track_min_speed_px).then(|| Vector2::new(-v.y, v.x) / speed)
    }

    /// While uncertain: true on the frames the memory's wider search is due (the first
    /// uncertain frame, then every `reacquire_every`-th); false otherwise.
    pub fn uncertain_search_due(&mut self) -> bool {
        if !self.uncertain() {
            self.uncertain_frames = 0;
            return false;
        }
        self.uncertain_frames += 1;
        (self.uncertain_frames - 1).is_multiple_of(self.cfg.tracking.reacquire_every as u64)
    }

    /// Starts (or restarts) the track on `b`, bounded by σ for its size.
    pub fn start(&mut self, fe: &mut dyn FrontEnd, view: &View, b: &BBox, status: TrackStatus) -> Result<()> {
        let (cx, cy) = b.centre();
        let z = view.scene_from_image.apply(&Vector2::new(cx, cy));
        self.box_size = (b.w, b.h);
        self.adrift = false;
        self.withheld = None;
        self.restart_find = None;
        fe.start(b, status, self.box_size)?;
        // A reset keeps the doubt (the detector carries it to the new box): a re-found part of
        // the target is no evidence of its size.
        if status == TrackStatus::Init {
            self.doubt_base = fe.size_doubt();
            self.forget_extent();
        }
        self.size_doubt = fe.size_doubt() / self.doubt_base;
        let sigma = self.sigma() + self.doubt_px();
        self.track.init(&self.cfg, z, sigma);
        if let Some(c) = self.compare.as_mut() {
            c.init(&self.cfg, z, sigma);
        }
        self.premise.verified();
        if status == TrackStatus::Init {
            self.premise.forget_reference();
        }
        self.misses = 0;
        self.outliers = 0;
        self.lost_frames = 0;
        Ok(())
    }

    /// Predicts the set to this frame; returns its position shadow in image px and the gate
    /// where a detection can be consistent with it.
    pub fn predict(&mut self, view: &View) -> Result<(Ellipse2, Gate)> {
        let sigma = self.sigma();
        let ego = self.cfg.filter.ego_bound_px.max(view.camera_bound_px);
        if ego != self.ego_px {
            self.ego_px = ego;
            self.track.set_ego_bound(&self.cfg, self.dt, ego);
            if let Some(c) = self.compare.as_mut() {
                c.set_ego_bound(&self.cfg, self.dt, ego);
            }
        }
        self.track.predict()?;
        if let Some(c) = self.compare.as_mut() {
            c.predict()?;
        }
        let pred_scene = self.track.predicted_position().expect("an active track predicts");
        self.predicted_scene = Some(pred_scene);
        let pred_img = pred_scene.transformed(&view.image_from_scene);
        let gate = Gate {
            centre: pred_img.centre,
            half: Vector2::new(pred_img.shape[(0, 0)].sqrt() + sigma.x, pred_img.shape[(1, 1)].sqrt() + sigma.y),
        };
        self.gate = Some(gate);
        Ok((pred_img, gate))
    }

    /// After [`predict`](Self::predict), on a frame that repeats the previous one (a frozen or
    /// duplicated frame: no new information): the prediction stands — the set grows by the
    /// process bound and stays guaranteed — and nothing else changes. A detection on a stale
    /// image would tell the filter the target stood still while time went on (a false lock), and
    /// missing evidence that no image could have given is no sign of drift: the miss, outlier
    /// and premise counts stay as they were. Lost only when the set has grown too large.
    pub fn step_frozen(&mut self, view: &View) -> Result<Step> {
        self.predicted_scene.take().expect("step follows predict");
        let sigma = self.sigma();
        self.track.apply(None, sigma, false, None)?;
        if let Some(c) = self.compare.as_mut() {
            c.apply(None, sigma, false, None)?;
        }
        self.give_up_if_too_large(view);
        // A repeated frame never restarts the track: the rule applies as on a coast.
        self.unmeasured_camera(view, TrackStatus::Coast);
        let mut status = if self.premise.uncertain(&self.cfg.tracking) || self.withheld.is_some() {
            TrackStatus::Uncertain
        } else {
            TrackStatus::Coast
        };
        if self.lost(view) {
            self.track.clear();
            if let Some(c) = self.compare.as_mut() {
                c.clear();
            }
            status = TrackStatus::Lost;
        }
        Ok(Step { status, accepted: None })
    }

    /// After [`predict`](Self::predict): picks among `candidates` (image px), checks the premise,
    /// and updates, coasts, resets, or declares the track uncertain or lost.
    pub fn step(&mut self, fe: &mut dyn FrontEnd, view: &View, mut candidates: Vec<Detection>) -> Result<Step> {
        let pred_scene = self.predicted_scene.take().expect("step follows predict");
        self.report = None;
        self.strip = None;
        self.strip_across = None;
        // A find is followed by the next within the uncertain search's cadence, or not at all.
        let every = self.cfg.tracking.reacquire_every;
        self.restart_find = self.restart_find.map(|(z, n, age)| (z, n, age + 1)).filter(|f| f.2 <= every);
        let sigma = self.sigma();
        let doubt = self.doubt_px();
        let min_visible = self.cfg.tracking.min_visible_fraction;
        candidates.retain(|d| d.bbox.visible_fraction(view.width, view.height) >= min_visible);
        // A set too large to mean anything would take in a look-alike anywhere inside it.
        self.give_up_if_too_large(view);
        let mut strong = false;
        let mut step = match self.choose(fe, view, &pred_scene, &candidates, sigma, sigma + doubt)? {
            Some((d, e)) => {
                let mut u = self.premise.judge(&self.cfg.tracking, e.as_ref(), sigma);
                let (bw, bh) = self.box_size;
                let whole = self.cfg.tracking.weak_waived_by_extent
                    && e.and_then(|e| e.extent)
                        .is_some_and(|x| premise::extent_fits_box(&x, Vector2::new(bw, bh), sigma));
                if whole && u.verified && u.factor > 1.0 {
                    // The colours place the whole target on the box: σ as it is.
                    u.factor = 1.0;
                    u.bound = sigma;
                }
                let veto = if self.adrift && !self.reacquires(e.as_ref()) {
                    Some(PremiseFinding::Adrift)
                } else if u.restart && !restarts_clear_of_edge(&d.bbox, view.width, view.height) {
                    Some(PremiseFinding::Edge)
                } else if u.restart && self.rivalled(fe, view, &d, e.as_ref(), &[])? {
                    Some(PremiseFinding::Rival)
                } else if u.restart && self.outside_unvouched_set(view, &d, sigma + doubt) {
                    Some(PremiseFinding::OutsideSet)
                } else if u.restart && !self.confirmed(view, &d) {
                    Some(PremiseFinding::Unconfirmed)
                } else {
                    None
                };
                if veto.is_some_and(|v| v != PremiseFinding::Unconfirmed && v != PremiseFinding::Adrift) {
                    // A refused restart ends the finds in a row (a rival: the place is in doubt).
                    self.restart_find = None;
                }
                if veto.is_some() {
                    u = Use { verified: false, teaches: false, restart: false, strong: false, ..u };
                }
                self.report = Some(premise::report(&self.cfg.tracking, e.as_ref(), sigma, veto));
                strong = u.strong && !u.coast;
                if u.verified && !u.coast {
                    self.premise.observe(e.as_ref());
                }
                // Each other place the strips hold besides the detection's own (its centre and
                // bound, image px), and the doubt the detection's own bound takes: for the strip
                // across the travel.
                let mut others = Vec::new();
                let own_doubt;
                if let Some(x) = e.and_then(|e| e.extent) {
                    u.bound += doubt;
                    own_doubt = doubt;
                    let extent_sigma = self.sigma_for(x.size.x, x.size.y);
                    others.push((x.offset, extent_sigma));
                    (u.shift, u.bound) = premise::hull(u.bound, x.offset, extent_sigma);
                    self.hold_extent(x.size);
                } else {
                    // One frame without a clear extent is the extent's own gap, not evidence
                    // that the target shrank back to the box: what the last one said still holds.
                    self.since_extent = self.since_extent.saturating_add(1);
                    if self.since_extent > self.cfg.tracking.extent_hold_frames {
                        self.forget_extent();
                    }
                    own_doubt = self.held_doubt_px();
                    u.bound += own_doubt;
                    if strong {
                        self.forget_extent();
                    }
                }
                // The learning template vouched, the first frame's disputes: either may be the
                // one taken along by a drifting detector (premise::anchor_disputes). Not where
                // the set rules the anchor's place out: it held the truth while the premise did.
                let anchor = e.and_then(|e| e.anchor_dispute).filter(|&a| {
                    u.verified && self.track.consistent(view.scene_from_image.apply(&(d.centre + a)), sigma)
                });
                if let Some(a) = anchor {
                    others.push((a, sigma));
                    (u.shift, u.bound) = premise::hull_around(u.shift, u.bound, a, sigma);
                    if let Some(r) = self.report.as_mut() {
                        r.anchor_dispute = Some(a);
                    }
                }
                if u.coast {
                    // Vetoed by the colour check: a miss, as if the detector had found nothing.
                    self.unmeasured(false, sigma)?
                } else {
                    let t = &self.cfg.tracking;
                    // Evidence against the detection: the memory's clearly better peak outside
                    // the strip, colours off the vehicle's, or motion beside it, not at it (the
                    // memory disputes first).
                    let against = if !u.verified && premise::disputed(t, e.as_ref(), u.shift, u.bound) {
                        Some(t.disputed)
                    } else if !u.verified && premise::vetoed_by_colour(t, e.as_ref()) {
                        Some(t.colour_vetoed)
                    } else if self.report.as_ref().is_some_and(|r| r.findings.contains(&PremiseFinding::Motion)) {
                        // Motion beside the detection, not at it: the detection is used as the
                        // checks above decided (the track unchanged), its claim withheld.
                        Some(t.motion_disputed)
                    } else {
                        None
                    };
                    let across = self.travel_normal(view).and_then(|n| {
                        let g = premise::across_factor(&self.cfg.tracking, u.factor);
                        premise::across_strip(n, sigma, g, own_doubt, &others, (u.shift, u.bound))
                    });
                    let step = self.measured(fe, view, d, u, across)?;
                    if let (Some(rule), TrackStatus::Update) = (against, step.status) {
                        self.doubt_the_claim(rule);
                    }
                    step
                }
            }
            None => self.unmeasured(!candidates.is_empty(), sigma)?,
        };
        if step.status == TrackStatus::Outlier && self.outliers >= self.cfg.tracking.reset_after_outliers {
            if let Some(s) = self.reset_on_outliers(fe, view, &candidates, sigma)? {
                step = s;
            }
        }
        self.unmeasured_camera(view, step.status);
        // The detector's doubt after this frame (a ratio; `doubt` above is its bound in px).
        let reported = fe.size_doubt();
        if strong {
            self.doubt_base = reported;
        }
        self.size_doubt = reported / self.doubt_base;
        if matches!(step.status, TrackStatus::Coast | TrackStatus::Outlier) {
            self.premise.missed();
        }
        if step.status != TrackStatus::Reset {
            self.give_up_if_too_large(view);
        }
        if step.status != TrackStatus::Reset && self.premise.uncertain(&self.cfg.tracking) {
            step.status = TrackStatus::Uncertain;
        }
        if self.withheld.is_some() && step.status.vouches() {
            step.status = TrackStatus::Uncertain;
        }
        if let (Some(n), Some(r)) = (self.withheld, self.report.as_mut()) {
            r.withheld = Some((n, self.cfg.tracking.withhold_verified_frames));
        }
        if matches!(step.status, TrackStatus::Coast | TrackStatus::Outlier | TrackStatus::Uncertain) && self.lost(view)
        {
            self.track.clear();
            if let Some(c) = self.compare.as_mut() {
                c.clear();
            }
            step.status = TrackStatus::Lost;
        }
        Ok(step)
    }

    /// What evidence against the claim does to it (`tracking.disputed`, `colour_vetoed`,
    /// `unmeasured_camera`): nothing, withheld until verified updates in a row, or the set given
    /// up until a restart.
    fn doubt_the_claim(&mut self, rule: Disputed) {
        match rule {
            Disputed::Update => {}
            Disputed::Withhold => self.withheld = Some(0),
            Disputed::GiveUp => self.premise.give_up(&self.cfg.tracking),
        }
    }

    /// On a frame whose camera motion was not measured to its bound, after the step's `status`:
    /// the set, carried into this frame by that motion, may have left the target by its error
    /// (`tracking.unmeasured_camera`). A restart starts a new set in this frame's coordinates.
    fn unmeasured_camera(&mut self, view: &View, status: TrackStatus) {
        if view.camera_measured || !self.active() || matches!(status, TrackStatus::Reset | TrackStatus::Init) {
            return;
        }
        self.doubt_the_claim(self.cfg.tracking.unmeasured_camera);
    }

    /// A clear colour extent of `size` (px) was seen: its sides over the tracked box's are held
    /// for the following frames ([`Self::held_doubt_px`]).
    fn hold_extent(&mut self, size: Vector2<f64>) {
        self.since_extent = 0;
        let (w, h) = self.box_size;
        if w > 0.0 && h > 0.0 {
            self.extent_ratio = Vector2::new(size.x / w, size.y / h);
        }
    }

    /// No clear extent is held any more (`init`, a strong match, or `extent_hold_frames` gone by).
    fn forget_extent(&mut self) {
        self.extent_ratio = Vector2::new(1.0, 1.0);
    }

    /// Among the candidates the set allows, the one nearest the predicted centre, with the
    /// memory's evidence for it. Once the set is no longer vouched for, any candidate is allowed
    /// and the nearest one the memory vouches for is chosen (the set no longer tells the target
    /// from a detector that drifted; the memory does), else the nearest.
    fn choose(
        &self,
        fe: &mut dyn FrontEnd,
        view: &View,
        pred_scene: &Ellipse2,
        candidates: &[Detection],
        sigma: Vector2<f64>,
        bound: Vector2<f64>,
    ) -> Result<Option<(Detection, Option<Evidence>)>> {
        let uncertain = self.premise.uncertain(&self.cfg.tracking);
        let mut allowed: Vec<(f64, Detection)> = candidates
            .iter()
            .filter_map(|d| {
                let z = view.scene_from_image.apply(&d.centre);
                (uncertain || self.track.consistent(z, bound)).then(|| (pred_scene.mahalanobis2(&z), *d))
            })
            .collect();
        allowed.sort_by(|a, b| a.0.total_cmp(&b.0));
        let Some(&(_, nearest)) = allowed.first() else { return Ok(None) };
        let first = self.evidence(fe, &nearest, sigma, uncertain)?;
        if uncertain && !premise::supports(&self.cfg.tracking, first.as_ref(), sigma) {
            // A supported one further out is preferred, but not outside the set: it could only
            // restart the track, and a restart there is not taken ([`Self::outside_unvouched_set`]).
            for &(_, d) in allowed[1..].iter().filter(|(_, d)| !self.outside_unvouched_set(view, d, bound)) {
                let e = self.evidence(fe, &d, sigma, true)?;
                if premise::supports(&self.cfg.tracking, e.as_ref(), sigma) {
                    return Ok(Some((d, e)));
                }
            }
        }
        Ok(Some((nearest, first)))
    }

    /// Uses the chosen detection as the premise check said: a restart when evidence is back
    /// after too long without; else an update bounded by σ (verified: the detector and the
    /// memory learn) or by `u.bound` (unverified: the detector learns, so it follows appearance
    /// the memory has not seen; the frame counts towards `uncertain`).
    /// `across`: the strip across the target's travel the drawn set is also cut by (image px).
    fn measured(
        &mut self,
        fe: &mut dyn FrontEnd,
        view: &View,
        d: Detection,
        u: Use,
        across: Option<AcrossStrip>,
    ) -> Result<Step> {
        if u.restart {
            self.start(fe, view, &d.bbox, TrackStatus::Reset)?;
            self.box_size = fe.accepted(&d, self.box_size)?;
            return Ok(Step { status: TrackStatus::Reset, accepted: Some(d) });
        }
        let z = view.scene_from_image.apply(&(d.centre + u.shift));
        // In the scene: an image point is A·p + b, so |n·(A·p + b − d) − offset| ≤ half.
        let across_scene = across.and_then(|a| {
            let (m, b) = (view.image_from_scene.m.transpose() * a.normal, view.image_from_scene.t);
            let k = m.norm();
            (k > 0.0).then(|| (m / k, (a.normal.dot(&(d.centre - b)) + a.offset) / k, a.half / k))
        });
        let st = self.track.apply(Some(z), u.bound, u.verified, across_scene)?;
        if let Some(c) = self.compare.as_mut() {
            c.apply(Some(z), u.bound, u.verified, None)?;
        }
        if st == StepStatus::Outlier {
            self.outliers += 1;
            return Ok(Step { status: TrackStatus::Outlier, accepted: None });
        }
        if u.verified {
            // The memory learns only from a box whose colours pass the bar itself: learning
            // compounds, and the colours beside only vouch for the one frame.
            self.box_size = if u.teaches { fe.accepted(&d, self.box_size)? } else { fe.unverified(&d, self.box_size)? };
            self.premise.verified();
            // One verified frame between vetoes can be a box on the road beside the target
            // whose colours pass the bar on that frame: the claim resumes after a run of them.
            self.withheld = self.withheld.map(|n| n + 1).filter(|&n| n < self.cfg.tracking.withhold_verified_frames);
        } else {
            self.box_size = fe.unverified(&d, self.box_size)?;
            self.premise.missed();
            // In a row: an unverified update starts the count again.
            self.withheld = self.withheld.map(|_| 0);
        }
        self.outliers = 0;
        self.misses = 0;
        self.strip = Some(u.bound);
        self.strip_across = self.track.across_cut();
        Ok(Step { status: TrackStatus::Update, accepted: Some(d) })
    }

    /// No usable detection: the prediction stands; an outlier when there were candidates.
    fn unmeasured(&mut self, had_candidates: bool, sigma: Vector2<f64>) -> Result<Step> {
        self.track.apply(None, sigma, false, None)?;
        if let Some(c) = self.compare.as_mut() {
            c.apply(None, sigma, false, None)?;
        }
        self.misses += 1;
        let status = if had_candidates {
            self.outliers += 1;
            TrackStatus::Outlier
        } else {
            TrackStatus::Coast
        };
        Ok(Step { status, accepted: None })
    }

    /// Repeated confident detections that contradict the set: the model was violated (a
    /// manoeuvre beyond the bound, a camera jump). Starts again on the best detection clear of
    /// the frame's edge ([`restarts_clear_of_edge`]), if the memory vouches for it.
    fn reset_on_outliers(
        &mut self,
        fe: &mut dyn FrontEnd,
        view: &View,
        candidates: &[Detection],
        sigma: Vector2<f64>,
    ) -> Result<Option<Step>> {
        let bound = sigma + self.doubt_px();
        let Some(d) = candidates
            .iter()
            .filter(|d| restarts_clear_of_edge(&d.bbox, view.width, view.height))
            .filter(|d| !self.outside_unvouched_set(view, d, bound))
            .max_by(|a, b| a.score.total_cmp(&b.score))
            .copied()
        else {
            return Ok(None);
        };
        let e = self.evidence(fe, &d, sigma, true)?;
        if !premise::supports(&self.cfg.tracking, e.as_ref(), sigma)
            || self.rivalled(fe, view, &d, e.as_ref(), &[d.bbox])?
        {
            return Ok(None);
        }
        // While uncertain this is a restart like any other, and needs its finds in a row (this
        // frame's own is counted once: when the step already counted it, it was not enough).
        if self.uncertain() {
            let counted = self.restart_find.is_some_and(|(z, _, age)| {
                age == 0 && (view.image_from_scene.apply(&z) - d.centre).abs().max() <= 1e-9
            });
            if counted || !self.confirmed(view, &d) {
                return Ok(None);
            }
        }
        // The restart's own evidence replaces the frame's (it is the detection now applied).
        self.report = Some(premise::report(&self.cfg.tracking, e.as_ref(), sigma, None));
        self.start(fe, view, &d.bbox, TrackStatus::Reset)?;
        self.box_size = fe.accepted(&d, self.box_size)?;
        Ok(Some(Step { status: TrackStatus::Reset, accepted: Some(d) }))
    }

    /// With `too_large_set = "uncertain"`: once the set is larger than `lost_area_ratio` box
    /// areas it is given up (not vouched for) until the track restarts, which then needs a
    /// re-acquisition's evidence ([`Self::reacquires`]).
    fn give_up_if_too_large(&mut self, view: &View) {
        if self.cfg.tracking.too_large_set == TooLargeSet::Uncertain && self.too_large(view) {
            self.adrift = true;
        }
        if self.adrift {
            self.premise.give_up(&self.cfg.tracking);
        }
    }

    /// True when the position set is larger than `lost_area_ratio` box areas (or there is none).
    fn too_large(&self, view: &View) -> bool {
        let est = self.track.estimate_in_image(&view.image_from_scene, self.box_size, false);
        est.map(|e| e.ellipse_in_image.area() > self.cfg.tracking.lost_area_ratio * e.bbox.area().max(1.0))
            .unwrap_or(true)
    }

    /// With `restart_unique`: whether a restart on `d` is ambiguous — somewhere in the window
    /// the target could be in, a box or more away from `d`, the template that vouches for it
    /// (the anchor, or where the anchor no longer recognises the target the learning template,
    /// [`FrontEnd::rival`]) matches within `verify_margin` of how well it matches at `d`. A restart claims the set again on `d`; a
    /// look-alike as good elsewhere (a second small truck on the road) makes that claim a coin
    /// toss. While the set is vouched for (a reset on repeated outliers) the window is this
    /// frame's gate and `also`, widened by the box on each side; once it is not (`uncertain`),
    /// it no longer bounds where the target is, and the window is the whole frame, as for a
    /// re-acquisition after a loss (a look-alike beyond the gate takes the claim just as well:
    /// at half resolution, S1301's and Car1's restarts on another car).
    fn rivalled(
        &self,
        fe: &mut dyn FrontEnd,
        view: &View,
        d: &Detection,
        e: Option<&Evidence>,
        also: &[BBox],
    ) -> Result<bool> {
        let t = &self.cfg.tracking;
        let Some(gate) = self.gate.filter(|_| t.restart_unique && e.is_some()) else { return Ok(false) };
        if self.uncertain() {
            let half = Vector2::new(view.width / 2.0, view.height / 2.0);
            return Ok(premise::ambiguous(t, fe.rival(d, &Gate { centre: half, half }, self.box_size)?));
        }
        let (w, h) = self.box_size;
        let (mut lo, mut hi) = (gate.centre - gate.half, gate.centre + gate.half);
        for b in also {
            lo = lo.zip_map(&Vector2::new(b.x, b.y), f64::min);
            hi = hi.zip_map(&Vector2::new(b.x + b.w, b.y + b.h), f64::max);
        }
        let window = Gate { centre: (lo + hi) / 2.0, half: (hi - lo) / 2.0 + Vector2::new(w, h) };
        Ok(premise::ambiguous(t, fe.rival(d, &window, self.box_size)?))
    }

    /// With `restart_finds` > 1: whether `d`, a restart while uncertain that passed every other
    /// check, ends enough finds in a row, each within `reacquire_every` frames (the uncertain
    /// search's cadence: most finds are its) and a box of the one before in the scene.
    /// Remembers `d` when not.
    fn confirmed(&mut self, view: &View, d: &Detection) -> bool {
        let before = self.restart_find.take();
        // The last find is kept in the scene, so the camera's motion since is taken out; the
        // reach is the box's, in this frame's pixels.
        let reach = d.bbox.w.max(d.bbox.h);
        let n = match before {
            Some((p, n, _)) if (view.image_from_scene.apply(&p) - d.centre).abs().max() <= reach => n + 1,
            _ => 1,
        };
        if n >= self.cfg.tracking.restart_finds {
            return true;
        }
        self.restart_find = Some((view.scene_from_image.apply(&d.centre), n, 0));
        false
    }

    /// With `restart_within_set`: whether `d`, a restart while uncertain, lies outside the set
    /// (its strip, `bound` wide, misses the predicted set). A set given up for its size
    /// (`adrift`) bounds nothing, and a restart there is not asked.
    fn outside_unvouched_set(&self, view: &View, d: &Detection, bound: Vector2<f64>) -> bool {
        self.cfg.tracking.restart_within_set
            && self.uncertain()
            && !self.adrift
            && !self.track.consistent(view.scene_from_image.apply(&d.centre), bound)
    }

    /// The front end's evidence on `d`. A restart (`restarting`: the set is not vouched for, or
    /// outliers start it again) keeps to the colour bar itself: the colours beside the box
    /// (`tracking.colour_beside_margin`) keep a vouched track verified, never start one.
    fn evidence(
        &self,
        fe: &mut dyn FrontEnd,
        d: &Detection,
        sigma: Vector2<f64>,
        restarting: bool,
    ) -> Result<Option<Evidence>> {
        let e = fe.evidence(d, sigma, self.box_size)?;
        Ok(if restarting { e.map(|e| Evidence { colour_beside: None, ..e }) } else { e })
    }

    /// True when `evidence` is as strong as a whole-frame re-acquisition needs: the memory's
    /// score at the detection at least `detector.reacquire_min_score` (the colour check is
    /// part of the premise's own verdict).
    fn reacquires(&self, evidence: Option<&Evidence>) -> bool {
        evidence.is_some_and(|e| e.score_at_detection >= self.cfg.detector.reacquire_min_score)
    }

    /// Lost: too many frames without a detection, the set too large to mean anything (with
    /// `too_large_set = "lost"`), or its centre out of the frame.
    fn lost(&self, view: &View) -> bool {
        let too_long = self.misses >= self.cfg.tracking.lost_after_misses;
        let est = self.track.estimate_in_image(&view.image_from_scene, self.box_size, false);
        let too_big = self.cfg.tracking.too_large_set == TooLargeSet::Lost && self.too_large(view);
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
            // The joint cut draws the set without the slack of two cuts in turn: only while the
            // box's size is not in doubt (a box on one end of a vehicle that grew has a strip
            // the truth can lie outside of, and the slack has held it there).
            let joint = (self.size_doubt - 1.0).abs() <= self.cfg.filter.tight_ellipse_joint_max_doubt;
            self.track.estimate_in_image(&view.image_from_scene, self.box_size, joint)
        };
        let compare =
            self.compare.as_ref().and_then(|c| c.estimate_in_image(&view.image_from_scene, self.box_size, false));
        (estimate, compare)
    }
}

/// A restart (or a re-acquisition) starts the set on its box's centre with σ for its size, so its
/// box must hold the whole target. A match found only among boxes wholly in the frame that lies
/// against the frame's edge (within [`RESTART_EDGE_MARGIN_PX`]) may be the visible part of a
/// target partly out of view, the best box the search could place there rather than where the
/// target is: its peak is on the edge of where it was searched for, as a cut-off peak is. Such a
/// box restarts nothing (with a zoom pushing a car out of Car1's view, the restart's centre was
/// 17 px off). `width × height`: the frame's size.
pub fn restarts_clear_of_edge(b: &BBox, width: f64, height: f64) -> bool {
    b.clear_of_edge(width, height, RESTART_EDGE_MARGIN_PX)
}

/// How far from the frame's edge a restart's box must lie, px.
const RESTART_EDGE_MARGIN_PX: f64 = 1.0;

#[cfg(test)]
mod tests {
    //! The lifecycle alone, on scripted detections and a scripted memory.
    use super::*;
    use crate::track::premise::ExtentEvidence;
    use crate::track::result::MotionMatch;

    /// A front end whose memory says what the script says, and which records what it was told.
    #[derive(Default)]
    struct Script {
        /// Evidence for every detection: `true` → the memory agrees at the detection.
        verify: bool,
        /// The colour distance the evidence reports (None: unknown).
        colour: Option<f64>,
        /// How much farther from the first frame's colours the nearest box beside the
        /// detection's lies, as the evidence reports it.
        beside: Option<f64>,
        /// The target's colour extent the evidence reports (None: not clear).
        extent: Option<ExtentEvidence>,
        /// When set, the memory agrees only at a detection centred here (overrides `verify`).
        verify_at: Option<Vector2<f64>>,
        /// The memory's score at the detection (None: 0.9).
        score: Option<f64>,
        /// When set, the memory's peak is here at 0.9 wherever the detection is, and its score
        /// at the detection falls by 0.03 a pixel from it (overrides `verify`).
        peak: Option<Vector2<f64>>,
        /// The size doubt the front end reports (None: 1).
        doubt: Option<f64>,
        /// When set, the anchor disputes every detection it has evidence for, placing the
        /// target here (image px).
        anchor: Option<Vector2<f64>>,
        /// The anchor's best score a box or more from a detection (None: no look-alike), and
        /// the windows it was asked about.
        rival: Option<f64>,
        rival_windows: Vec<Gate>,
        /// When set, something moves here on the compensated frames (image px): the motion
        /// evidence peaks there (6 grey levels on a floor of 1), and at a detection more than a
        /// pixel from it is the floor.
        moving: Option<Vector2<f64>>,
        starts: Vec<(BBox, TrackStatus)>,
        accepted: usize,
        unverified: usize,
    }

    impl FrontEnd for Script {
        fn evidence(&mut self, d: &Detection, _sigma: Vector2<f64>, _size: (f64, f64)) -> Result<Option<Evidence>> {
            if let Some(p) = self.peak {
                return Ok(Some(Evidence {
                    score: 0.9,
                    score_at_detection: 0.9 - 0.03 * (p - d.centre).norm(),
                    offset: p - d.centre,
                    colour_distance: None,
                    colour_beside: None,
                    extent: None,
                    anchor_dispute: self.anchor.map(|a| a - d.centre),
                    anchor: None,
                    motion: None,
                }));
            }
            let verify = self.verify_at.map(|c| (d.centre - c).norm() < 1e-9).unwrap_or(self.verify);
            let at = self.score.unwrap_or(0.9);
            let motion = self.moving.map(|p| MotionMatch {
                peak: 6.0,
                at_detection: if (p - d.centre).norm() <= 1.0 { 6.0 } else { 1.0 },
                floor: 1.0,
                offset: p - d.centre,
                beside: Vector2::new(d.bbox.w, d.bbox.h),
            });
            Ok(verify.then_some(Evidence {
                score: at,
                score_at_detection: at,
                offset: Vector2::zeros(),
                colour_distance: self.colour,
                colour_beside: self.beside,
                extent: self.extent,
                anchor_dispute: self.anchor.map(|a| a - d.centre),
                anchor: None,
                motion,
            }))
        }
        fn start(&mut self, b: &BBox, status: TrackStatus, _box_size: (f64, f64)) -> Result<()> {
            self.starts.push((*b, status));
            Ok(())
        }
        fn accepted(&mut self, _d: &Detection, box_size: (f64, f64)) -> Result<(f64, f64)> {
            self.accepted += 1;
            Ok(box_size)
        }
        fn unverified(&mut self, _d: &Detection, box_size: (f64, f64)) -> Result<(f64, f64)> {
            self.unverified += 1;
            Ok(box_size)
        }
        fn size_doubt(&self) -> f64 {
            self.doubt.unwrap_or(1.0)
        }
        fn rival(&mut self, _d: &Detection, window: &Gate, _size: (f64, f64)) -> Result<Option<(f64, f64)>> {
            self.rival_windows.push(*window);
            Ok(self.rival.map(|r| (self.score.unwrap_or(0.9), r)))
        }
    }

    const FPS: f64 = 25.0;
    const W: f64 = 20.0;
    const H: f64 = 10.0;

    /// The default configuration but for a restart on the first find (`restart_finds` = 1):
    /// for the tests of the other rules a restart must pass.
    fn one_find() -> Config {
        let mut cfg = Config::default();
        cfg.tracking.restart_finds = 1;
        cfg
    }

    fn det(x: f64, y: f64) -> Detection {
        Detection::from_box(BBox::from_centre(x, y, W, H), 1.0)
    }

    fn view(width: f64) -> View {
        View::new(Affine2::identity(), width, 480.0)
    }

    /// A lifecycle started (as `init`) on a box centred at (x, y).
    fn started(cfg: &Config, fe: &mut Script, x: f64, y: f64) -> Lifecycle {
        let mut lc = Lifecycle::new(cfg, false, FPS).unwrap();
        assert!(!lc.active());
        lc.start(fe, &view(640.0), &BBox::from_centre(x, y, W, H), TrackStatus::Init).unwrap();
        assert!(lc.active());
        lc
    }

    /// A lifecycle started on a box centred at (100, 200) in a 640 px wide view, then given
    /// unverified detections there until it is uncertain (`uncertain_after_misses` of them).
    fn made_uncertain(cfg: &Config, fe: &mut Script) -> (Lifecycle, View) {
        let mut lc = started(cfg, fe, 100.0, 200.0);
        let v = view(640.0);
        fe.verify = false;
        for _ in 0..cfg.tracking.uncertain_after_misses {
            frame(&mut lc, fe, &v, vec![det(100.0, 200.0)]);
        }
        assert!(lc.premise.uncertain(&cfg.tracking));
        (lc, v)
    }

    /// One frame: predict, then step on `candidates`.
    fn frame(lc: &mut Lifecycle, fe: &mut Script, v: &View, candidates: Vec<Detection>) -> Step {
        lc.predict(v).unwrap();
        lc.step(fe, v, candidates).unwrap()
    }

    /// Per frame of a pan: the status, whether the set holds the car, and the set's centre.
    type Panned = Vec<(TrackStatus, bool, Vector2<f64>)>;

    /// A camera panning 5 px a frame past a car standing at (300, 200), detected (verified)
    /// where it is seen on each of frames 1…`frames`; `view(k, pan)` is frame k's view (the
    /// camera's map as measured, its true pan being `pan`).
    fn pan_past_a_standing_car(cfg: &Config, frames: u32, view: impl Fn(u32, f64) -> View) -> Panned {
        let car = Vector2::new(300.0, 200.0);
        let mut fe = Script { verify: true, colour: Some(0.2), ..Default::default() };
        let mut lc = started(cfg, &mut fe, car.x, car.y);
        (1..=frames)
            .map(|k| {
                let pan = 5.0 * k as f64;
                let v = view(k, pan);
                let seen = Vector2::new(car.x - pan, car.y);
                let s = frame(&mut lc, &mut fe, &v, vec![det(seen.x, seen.y)]);
                let (est, _) = lc.estimates(s.status, &v);
                let e = est.expect("a set every frame");
                (s.status, e.ellipse_in_image.radial_distance_outside(&seen) <= 1e-6, e.ellipse_in_image.centre)
            })
            .collect()
    }

    /// A car moving 2 px a frame and growing 1 px longer a frame from the box's W, the detector's
    /// W-wide box stuck on its rear end, verified: on frame k (1…`frames`) `script(k, fe, truth,
    /// length, detection)` sets the evidence first. Every frame must update; returns, per frame,
    /// whether the set holds the true centre.
    fn stuck_on_the_rear(
        cfg: &Config,
        frames: u32,
        mut script: impl FnMut(u32, &mut Script, Vector2<f64>, f64, &Detection),
    ) -> Vec<bool> {
        let mut fe = Script { verify: true, ..Default::default() };
        let mut lc = started(cfg, &mut fe, 100.0, 100.0);
        let v = view(640.0);
        (1..=frames)
            .map(|k| {
                let truth = Vector2::new(100.0 + 2.0 * k as f64, 100.0);
                let len = W + k as f64;
                let d = det(truth.x - (len - W) / 2.0, truth.y);
                script(k, &mut fe, truth, len, &d);
                let s = frame(&mut lc, &mut fe, &v, vec![d]);
                assert_eq!(s.status, TrackStatus::Update, "frame {k}");
                let e = lc.estimates(s.status, &v).0.unwrap();
                e.ellipse_in_image.mahalanobis2(&truth) <= 1.0 + 1e-9
            })
            .collect()
    }

    /// A car driving 2 px a frame along x, matched well for 10 frames (the template's full score
    /// is then 0.85), then weakly (0.65: σ × 2.14 on both axes) with the detector's box sliding
    /// onto its rear end (its centre error along the travel, ½ px a frame, up to 5 px: within
    /// the widened σ, 7.3 px). Across the travel the drawn set is also cut by σ × 1.57 (half the
    /// widening): it holds the true centre on every frame (the error is all along the travel),
    /// and it is narrower across the travel than without the cut (`across_track_share = 1`), as
    /// long along it, its area 15% or more smaller. The strip across is reported, its half-width
    /// by hand. The track itself is the same either way. A standing car is not cut.
    #[test]
    fn a_weak_match_on_a_moving_car_is_cut_across_its_travel() {
        // Per frame: the truth in the drawn set, its semi-axes along x and y, the strip across,
        // the set's centre.
        type Drawn = (bool, f64, f64, Option<f64>, Vector2<f64>);
        // `scene`: the scene's offset from the image (a camera that panned before the start).
        let run_in = |share: f64, scene: Vector2<f64>| -> Vec<Drawn> {
            let mut cfg = Config::default();
            cfg.tracking.across_track_share = share;
            let mut fe = Script { verify: true, ..Default::default() };
            let v = View::new(Affine2::translation(scene.x, scene.y), 640.0, 480.0);
            let mut lc = Lifecycle::new(&cfg, false, FPS).unwrap();
            lc.start(&mut fe, &v, &BBox::from_centre(100.0, 100.0, W, H), TrackStatus::Init).unwrap();
            (1..=20u32)
                .map(|k| {
                    let truth = Vector2::new(100.0 + 2.0 * k as f64, 100.0);
                    fe.score = Some(if k <= 10 { 0.95 } else { 0.65 });
                    let d = det(truth.x - 0.5 * k.saturating_sub(10) as f64, truth.y);
                    let s = frame(&mut lc, &mut fe, &v, vec![d]);
                    assert_eq!(s.status, TrackStatus::Update, "frame {k}");
                    let across = lc.take_strip_across();
                    let e = lc.estimates(s.status, &v).0.unwrap();
                    let el = e.ellipse_in_image;
                    (
                        el.mahalanobis2(&truth) <= 1.0 + 1e-9,
                        el.shape[(0, 0)].sqrt(),
                        el.shape[(1, 1)].sqrt(),
                        across,
                        e.centre_in_image,
                    )
                })
                .collect()
        };
        let run = |share: f64| run_in(share, Vector2::zeros());
        let (cut, uncut) = (run(0.5), run(1.0));
        // The strip is taken into the scene's coordinates: the same sets, seen in the image.
        for (a, b) in cut.iter().zip(&run_in(0.5, Vector2::new(37.0, -12.0))) {
            assert!((a.1 - b.1).abs() < 1e-6 && (a.2 - b.2).abs() < 1e-6 && (a.4 - b.4).norm() < 1e-6, "{a:?} {b:?}");
        }
        assert!(cut.iter().chain(&uncut).all(|f| f.0), "the truth left a set: {cut:?} {uncut:?}");
        assert!(uncut.iter().all(|f| f.3.is_none()), "no cut when off");
        let sigma_y = 1.0 + 0.12 * H;
        let f = 1.0 + 2.0 * (0.85 - 0.65) / 0.35;
        let g = 1.0 + 0.5 * (f - 1.0);
        for (k, (c, u)) in cut.iter().zip(&uncut).enumerate() {
            let k = k + 1;
            assert_eq!(c.4, u.4, "frame {k}: the track differs");
            if k <= 10 {
                assert_eq!(c.3, None, "frame {k}: a strong match is not cut");
                continue;
            }
            let half = c.3.unwrap_or_else(|| panic!("frame {k}: no cut"));
            assert!((half - g * sigma_y).abs() < 0.02 * g * sigma_y, "frame {k}: {half} against {}", g * sigma_y);
            assert!(c.2 < 0.9 * u.2, "frame {k}: across {} against {}", c.2, u.2);
            // Less area, for all that the cut keeps along the travel.
            assert!(c.1 * c.2 < 0.85 * u.1 * u.2, "frame {k}: {} × {} against {} × {}", c.1, c.2, u.1, u.2);
            // Its reach along the travel, where the error is, is kept.
            assert!(c.1 >= u.1, "frame {k}: along {} against {}", c.1, u.1);
        }
        // A standing car: no travel to cut across.
        let cfg = Config::default();
        let mut fe = Script { verify: true, ..Default::default() };
        let mut lc = started(&cfg, &mut fe, 100.0, 100.0);
        for k in 1..=20 {
            fe.score = Some(if k <= 10 { 0.95 } else { 0.65 });
            assert_eq!(frame(&mut lc, &mut fe, &view(640.0), vec![det(100.0, 100.0)]).status, TrackStatus::Update);
            assert_eq!(lc.take_strip_across(), None, "frame {k}");
        }
    }

    /// The look-ahead holds the truth: a car at 2 px a frame (50 px/s), detected exactly for 15
    /// frames, then driven on for 0.5 s with any acceleration within the bound (none, and
    /// 400 px/s² every 15°, each held throughout) is inside the set predicted 0.5 s ahead. That set reaches at least ½·400·0.5² = 50 px from its centre
    /// along each axis (it must, to hold both extreme accelerations), and it is refused for a
    /// horizon that is not a positive time.
    #[test]
    fn the_lookahead_holds_every_acceleration_within_the_bound() {
        let cfg = Config::default();
        let a_max = cfg.filter.accel_bound_px_s2;
        let mut fe = Script { verify: true, ..Default::default() };
        let mut lc = started(&cfg, &mut fe, 100.0, 100.0);
        let v = view(640.0);
        let mut truth = Vector2::new(100.0, 100.0);
        for _ in 1..=15 {
            truth.x += 2.0;
            assert_eq!(frame(&mut lc, &mut fe, &v, vec![det(truth.x, truth.y)]).status, TrackStatus::Update);
        }
        let horizon = 0.5;
        let set = lc.lookahead(horizon).unwrap().expect("an active track");
        let speed = Vector2::new(2.0 * FPS, 0.0);
        // No acceleration, and the bound's full size every 15°.
        let directions = (0..24).map(|k| (k as f64 * 15.0).to_radians()).map(|t| Vector2::new(t.cos(), t.sin()));
        for a in std::iter::once(Vector2::zeros()).chain(directions.map(|u| u * a_max)) {
            let then = truth + speed * horizon + a * (0.5 * horizon * horizon);
            assert!(set.mahalanobis2(&then) <= 1.0 + 1e-9, "a = {a:?}: {then:?} outside {set:?}");
        }
        let reach = 0.5 * a_max * horizon * horizon;
        assert!(set.shape[(0, 0)].sqrt() >= reach && set.shape[(1, 1)].sqrt() >= reach, "{set:?}");
        assert!(lc.lookahead(0.0).is_err() && lc.lookahead(f64::NAN).is_err());
    }

    #[test]
    fn verified_detections_update_and_keep_the_truth_in_the_set() {
        let cfg = Config::default();
        let mut fe = Script { verify: true, ..Default::default() };
        let mut lc = started(&cfg, &mut fe, 100.0, 100.0);
        let v = view(640.0);
        // The vehicle moves 2 px/frame = 50 px/s (within the default bounds); detections are exact.
        for k in 1..=30 {
            let x = 100.0 + 2.0 * k as f64;
            let s = frame(&mut lc, &mut fe, &v, vec![det(x, 100.0)]);
            assert_eq!(s.status, TrackStatus::Update, "frame {k}");
            let (e, _) = lc.estimates(s.status, &v);
            let e = e.unwrap();
            assert!(
                e.ellipse_in_image.mahalanobis2(&Vector2::new(x, 100.0)) <= 1.0 + 1e-9,
                "frame {k}: truth outside the set"
            );
        }
        assert_eq!((fe.accepted, fe.unverified), (30, 0));
    }

    /// A car that turns side-on grows from 20 to 50 px long while the detector's 20 px box stays
    /// on its rear end, verified all along: its centre error ramps to 15 px, past σ = 3.4. With
    /// the colour extent reporting the whole car, the set holds the true centre on every frame;
    /// without it the truth leaves the set (the test can fail).
    #[test]
    fn a_detector_stuck_on_one_end_stays_bounded_by_the_colour_extent() {
        let run = |with_extent: bool| -> Vec<bool> {
            stuck_on_the_rear(&Config::default(), 30, |_, fe, truth, len, d| {
                fe.extent =
                    with_extent.then_some(ExtentEvidence { offset: truth - d.centre, size: Vector2::new(len, H) });
            })
        };
        assert!(run(true).iter().all(|&inside| inside), "{:?}", run(true));
        assert!(run(false).iter().any(|&inside| !inside), "without the extent the drift must show");
    }

    /// The same car and stuck box, but the extent is clear only on every other frame (on the
    /// dev clips it is clear on a third to a half of them). Held over the frames between, its
    /// sides keep the bound wide enough: the set holds the true centre on every frame. With
    /// `extent_hold_frames = 0` the first frame without an extent bounds the detection by σ alone
    /// and the truth leaves the set (the test can fail).
    #[test]
    fn a_colour_extent_seen_on_every_other_frame_still_bounds_a_box_on_one_end() {
        let run = |hold: u32| -> Vec<bool> {
            let mut cfg = Config::default();
            cfg.tracking.extent_hold_frames = hold;
            stuck_on_the_rear(&cfg, 30, |k, fe, truth, len, d| {
                fe.extent =
                    (k % 2 == 1).then_some(ExtentEvidence { offset: truth - d.centre, size: Vector2::new(len, H) });
            })
        };
        let held = run(Config::default().tracking.extent_hold_frames);
        assert!(held.iter().all(|&inside| inside), "{held:?}");
        assert!(run(0).iter().any(|&inside| !inside), "without holding the extent the drift must show");
    }

    /// The same car and stuck box, the learning template vouching at the detection (a template
    /// taken along by the detector) and the anchor placing the car where it is
    /// (premise::anchor_disputes): the strip holds both places, and the set holds the true
    /// centre on every frame. Without the anchor's dispute the truth leaves the set (the test can
    /// fail).
    #[test]
    fn an_anchor_disputing_a_detector_stuck_on_one_end_keeps_the_truth_in_the_set() {
        let run = |dispute: bool| -> Vec<bool> {
            stuck_on_the_rear(&Config::default(), 30, |_, fe, truth, _, _| fe.anchor = dispute.then_some(truth))
        };
        assert!(run(true).iter().all(|&inside| inside), "{:?}", run(true));
        assert!(run(false).iter().any(|&inside| !inside), "without the dispute the drift must show");
    }

    /// The anchor's place is taken in only where the set allows it. Exact detections of a car
    /// moving 2 px a frame, verified: an anchor placing the car 3 px below each detection widens
    /// the strips (and the report says so); one placing it 200 px away, where the set (a few px
    /// wide) rules it out, leaves the strips as they are without an anchor.
    #[test]
    fn the_anchor_is_taken_in_only_where_the_set_allows_its_place() {
        let strips = |anchor: Option<Vector2<f64>>| -> Vec<(Vector2<f64>, Option<Vector2<f64>>)> {
            let cfg = Config::default();
            let mut fe = Script { verify: true, ..Default::default() };
            let mut lc = started(&cfg, &mut fe, 100.0, 100.0);
            let v = view(640.0);
            (1..=10)
                .map(|k| {
                    let d = det(100.0 + 2.0 * k as f64, 100.0);
                    fe.anchor = anchor.map(|a| d.centre + a);
                    assert_eq!(frame(&mut lc, &mut fe, &v, vec![d]).status, TrackStatus::Update, "frame {k}");
                    (lc.take_strip().expect("an update"), lc.take_report().and_then(|r| r.anchor_dispute))
                })
                .collect()
        };
        let none = strips(None);
        let near = strips(Some(Vector2::new(0.0, 3.0)));
        let far = strips(Some(Vector2::new(0.0, 200.0)));
        assert!(none.iter().all(|(_, a)| a.is_none()));
        for k in 0..10 {
            assert_eq!(near[k].1, Some(Vector2::new(0.0, 3.0)), "frame {}", k + 1);
            assert!(near[k].0.y > none[k].0.y + 1.0, "frame {}: {:?} against {:?}", k + 1, near[k].0, none[k].0);
            assert_eq!(far[k], none[k], "frame {}", k + 1);
        }
    }

    /// The held extent by hand for a 20 × 10 px box: a clear extent of 30 × 8 px (r = 1.5, 0.8)
    /// adds (1.5 − 1) × 20 / 2 = 5 px on x and nothing on y (an extent smaller than the box is not
    /// held) on the next `extent_hold_frames` frames without a clear extent, and nothing after;
    /// a strong match (σ as it is) lets it go at once.
    #[test]
    fn a_held_extent_widens_the_bound_by_hand() {
        let cfg = Config::default();
        let hold = cfg.tracking.extent_hold_frames;
        assert!(hold >= 1);
        let v = view(640.0);
        let seen = || {
            // Strong matches first, as many as the premise takes its reference scores from
            // (10): at 0.95 they put the full score at verify_full_score (0.85) for good, so
            // the later 0.8 matches are not strong.
            let mut fe = Script { verify: true, score: Some(0.95), ..Default::default() };
            let mut lc = started(&cfg, &mut fe, 100.0, 100.0);
            for _ in 0..10 {
                frame(&mut lc, &mut fe, &v, vec![det(100.0, 100.0)]);
            }
            fe.score = Some(0.8);
            fe.extent = Some(ExtentEvidence { offset: Vector2::zeros(), size: Vector2::new(30.0, 8.0) });
            frame(&mut lc, &mut fe, &v, vec![det(100.0, 100.0)]);
            fe.extent = None;
            (lc, fe)
        };
        // Matches that are not strong: the hold runs its course.
        let (mut lc, mut fe) = seen();
        for k in 1..=hold {
            assert!((lc.held_doubt_px() - Vector2::new(5.0, 0.0)).norm() < 1e-9, "frame {k}: {:?}", lc.held_doubt_px());
            frame(&mut lc, &mut fe, &v, vec![det(100.0, 100.0)]);
        }
        frame(&mut lc, &mut fe, &v, vec![det(100.0, 100.0)]);
        assert_eq!(lc.held_doubt_px(), Vector2::zeros());
        // A strong match releases it after its own frame.
        let (mut lc, mut fe) = seen();
        assert!((lc.held_doubt_px() - Vector2::new(5.0, 0.0)).norm() < 1e-9);
        fe.score = Some(0.95);
        frame(&mut lc, &mut fe, &v, vec![det(100.0, 100.0)]);
        assert_eq!(lc.held_doubt_px(), Vector2::zeros());
    }

    /// The bound by hand for a 20 × 10 px box: σ = 1 + 0.12 × side = (3.4, 2.2); a size doubt of
    /// 2.5 (the target 2.5 times the box) adds 1.5 × the side / 2 = (15, 7.5); a doubt of 0.5
    /// (the box twice the target) adds (5, 2.5).
    #[test]
    fn size_doubt_widens_the_bound_by_hand() {
        let cfg = Config::default();
        let v = view(640.0);
        for (doubt, want) in
            [(1.0, Vector2::new(3.4, 2.2)), (2.5, Vector2::new(18.4, 9.7)), (0.5, Vector2::new(8.4, 4.7))]
        {
            let mut fe = Script { verify: true, score: Some(0.8), ..Default::default() };
            let mut lc = started(&cfg, &mut fe, 100.0, 100.0);
            fe.doubt = Some(doubt);
            frame(&mut lc, &mut fe, &v, vec![det(100.0, 100.0)]);
            let bound = lc.sigma() + lc.doubt_px();
            assert!((bound - want).norm() < 1e-9, "doubt {doubt}: bound {bound:?}, want {want:?}");
            // What `--csv-extra` reports (size_doubt) is that same D.
            assert_eq!(lc.size_doubt(), Some(doubt));
            // A strong match (σ as it is) says the box holds the whole target: no doubt left.
            fe.score = Some(0.9);
            frame(&mut lc, &mut fe, &v, vec![det(100.0, 100.0)]);
            assert!(lc.doubt_px().norm() < 1e-9, "after a strong match: {:?}", lc.doubt_px());
            assert_eq!(lc.size_doubt(), Some(1.0));
        }
        // A doubt the front end reports when the track starts is its reference, not a doubt.
        let mut fe = Script { doubt: Some(2.5), ..Default::default() };
        let lc = started(&cfg, &mut fe, 100.0, 100.0);
        assert!(lc.doubt_px().norm() < 1e-9);
        assert_eq!(lc.size_doubt(), Some(1.0));
        // Without a track there is no doubt to report.
        assert_eq!(Lifecycle::new(&cfg, false, 10.0).unwrap().size_doubt(), None);
    }

    /// The growing car with the box stuck on its rear end, verified at a score falling from 0.8
    /// (the part resembles the first frame's car, never as well as the track's first matches, so
    /// nothing says the box holds all of it) and no extent:
    /// the front end's size doubt (the car's length over the box's, as a point flow measures it)
    /// keeps the true centre in the set on every frame; with sigma_size_doubt = 0 the truth
    /// leaves it.
    #[test]
    fn a_size_doubt_bounds_a_box_on_a_part() {
        let run = |weight: f64| -> Vec<bool> {
            let mut cfg = Config::default();
            cfg.filter.sigma_size_doubt = weight;
            growing_car(&cfg, 1.0).into_iter().map(|(_, inside)| inside).collect()
        };
        assert!(run(1.0).iter().all(|&inside| inside), "{:?}", run(1.0));
        assert!(run(0.0).iter().any(|&inside| !inside), "without the doubt the drift must show");
    }

    /// The growing car of [`a_size_doubt_bounds_a_box_on_a_part`] over 30 frames, its point flow
    /// measuring the share `measured` of the car's growth: per frame, the reported ellipse's area
    /// and whether it holds the true centre.
    fn growing_car(cfg: &Config, measured: f64) -> Vec<(f64, bool)> {
        let mut fe = Script { verify: true, score: Some(0.8), ..Default::default() };
        let mut lc = started(cfg, &mut fe, 100.0, 100.0);
        let v = view(640.0);
        (1..=30)
            .map(|k| {
                let truth = Vector2::new(100.0 + 2.0 * k as f64, 100.0);
                let len = W + k as f64;
                fe.score = Some(0.8 - 0.002 * k as f64);
                let s = frame(&mut lc, &mut fe, &v, vec![det(truth.x - (len - W) / 2.0, truth.y)]);
                // Measured on this frame's points, used from the next frame on.
                fe.doubt = Some(1.0 + measured * ((len + 1.0) / W - 1.0));
                assert_eq!(s.status, TrackStatus::Update, "frame {k}");
                let e = lc.estimates(s.status, &v).0.unwrap();
                (e.ellipse_in_image.area(), e.ellipse_in_image.mahalanobis2(&truth) <= 1.0 + 1e-9)
            })
            .collect()
    }

    /// `filter.tight_ellipse_joint_max_doubt`: the growing car ([`growing_car`]), its box stuck on
    /// the rear end, with a point flow that measures only 40% of the growth (as it under-measured
    /// car16_1's). While the doubt is off 1, the joint cut is not drawn: the reported ellipse is
    /// the one without it, bit for bit, and it holds the true centre; drawn regardless of the
    /// doubt, the joint cut loses it.
    #[test]
    fn the_joint_cut_waits_for_a_size_without_doubt() {
        let run = |joint_max_doubt: Option<f64>| {
            let mut cfg = Config::default();
            cfg.filter.tight_ellipse_joint_cut = joint_max_doubt.is_some();
            cfg.filter.tight_ellipse_joint_max_doubt = joint_max_doubt.unwrap_or(0.0);
            growing_car(&cfg, 0.4)
        };
        let (off, gated, ungated) = (run(None), run(Some(0.0)), run(Some(10.0)));
        // The first frame has no doubt yet (D = 1): cut. From the second on, nothing may change.
        assert!(gated[0].0 < 0.9 * off[0].0, "{:?} against {:?}", gated[0], off[0]);
        assert_eq!(gated[1..], off[1..], "the doubt is off 1 from the second frame");
        assert!(gated.iter().all(|&(_, inside)| inside), "{gated:?}");
        assert!(ungated.iter().any(|&(_, inside)| !inside), "the joint cut drawn regardless must lose the truth");
    }

    /// Detections off the truth by exactly σ (the worst case, signs alternating) of a target
    /// that speeds up and turns, for `frames` frames (verified or not) after a start: per frame,
    /// the status, the reported ellipse's area, the estimated centre and whether the ellipse
    /// holds the true centre.
    fn at_sigma(cfg: &Config, verify: bool, frames: usize) -> Vec<(TrackStatus, f64, Vector2<f64>, bool)> {
        let mut fe = Script { verify: true, ..Default::default() };
        let mut lc = started(cfg, &mut fe, 100.0, 100.0);
        fe.verify = verify;
        let v = view(640.0);
        let sigma = lc.sigma();
        (1..=frames)
            .map(|k| {
                // 75 px/s, then an acceleration of 62.5 px/s² downwards (the bound is 400).
                let truth = Vector2::new(100.0 + 3.0 * k as f64, 100.0 + 0.05 * (k * k) as f64);
                let sx = if (k / 3) % 2 == 0 { 1.0 } else { -1.0 };
                let sy = if (k / 2) % 2 == 0 { -1.0 } else { 1.0 };
                let s = frame(&mut lc, &mut fe, &v, vec![det(truth.x + sx * sigma.x, truth.y + sy * sigma.y)]);
                let e = lc.estimates(s.status, &v).0.unwrap();
                let inside = e.ellipse_in_image.mahalanobis2(&truth) <= 1.0 + 1e-9;
                (s.status, e.ellipse_in_image.area(), e.centre_in_image, inside)
            })
            .collect()
    }

    /// `filter.tight_ellipse` ([`at_sigma`], verified). The reported ellipse holds the true
    /// centre on every frame, is never larger than the recursion's set and clearly smaller on
    /// most frames, and the recursion itself (the estimated centre) is the same as without it.
    #[test]
    fn the_tight_ellipse_holds_the_truth_and_is_never_larger() {
        let run = |tight: bool| {
            let mut cfg = Config::default();
            cfg.filter.tight_ellipse = tight;
            cfg.filter.tight_ellipse_min_side_px = 0.0;
            at_sigma(&cfg, true, 60)
        };
        let (tight, plain) = (run(true), run(false));
        let mut smaller = 0;
        for (k, (t, p)) in tight.iter().zip(&plain).enumerate() {
            assert_eq!((t.0, p.0), (TrackStatus::Update, TrackStatus::Update), "frame {}", k + 1);
            assert!(t.3 && p.3, "frame {}: the truth outside (tight {}, plain {})", k + 1, t.3, p.3);
            assert!((t.2 - p.2).norm() < 1e-9, "frame {}: the recursion changed", k + 1);
            assert!(t.1 <= p.1 * (1.0 + 1e-9), "frame {}: {} > {}", k + 1, t.1, p.1);
            smaller += (t.1 < 0.95 * p.1) as usize;
        }
        assert!(smaller >= 30, "only {smaller} of 60 frames at least 5% smaller");
    }

    /// `filter.tight_ellipse_joint_cut` ([`at_sigma`]: every detection on a corner of its
    /// strips' box, the worst case the bounds allow). The reported ellipse holds the true centre
    /// on every frame, is never larger than the tight ellipse and clearly smaller on most frames
    /// (the √2 two cuts in turn lose), and the recursion is the same as without it.
    #[test]
    fn the_joint_cut_holds_the_truth_and_is_never_larger_than_the_tight_ellipse() {
        let run = |joint: bool| {
            let mut cfg = Config::default();
            cfg.filter.tight_ellipse_min_side_px = 0.0;
            cfg.filter.tight_ellipse_joint_cut = joint;
            at_sigma(&cfg, true, 60)
        };
        let (joint, tight) = (run(true), run(false));
        let mut smaller = 0;
        for (k, (j, t)) in joint.iter().zip(&tight).enumerate() {
            assert_eq!((j.0, t.0), (TrackStatus::Update, TrackStatus::Update), "frame {}", k + 1);
            assert!(j.3, "frame {}: the truth outside the joint cut", k + 1);
            assert!((j.2 - t.2).norm() < 1e-9, "frame {}: the recursion changed", k + 1);
            assert!(j.1 <= t.1 * (1.0 + 1e-9), "frame {}: {} > {}", k + 1, j.1, t.1);
            smaller += (j.1 < 0.9 * t.1) as usize;
        }
        assert!(smaller >= 30, "only {smaller} of 60 frames at least 10% smaller");
    }

    /// The strips an update applied, as reported (`--csv-extra`'s strip_x, strip_y), by hand: a
    /// verified detection the memory scores 0.9 (at least `verify_full_score`, 0.85) keeps σ;
    /// one it scores 0.675, halfway down to `verify_min_score` (0.5), gets half of the widening
    /// to `weak_sigma_factor` (3): 2σ. A frame without a detection applies none.
    #[test]
    fn the_strips_an_update_applied_are_reported() {
        let cfg = Config::default();
        let mut fe = Script { verify: true, ..Default::default() };
        let mut lc = started(&cfg, &mut fe, 100.0, 100.0);
        let v = view(640.0);
        let sigma = lc.sigma();
        assert_eq!(frame(&mut lc, &mut fe, &v, vec![det(101.0, 100.0)]).status, TrackStatus::Update);
        assert_eq!(lc.take_strip(), Some(sigma));
        assert_eq!(lc.take_strip(), None, "taken once");
        fe.score = Some(0.675);
        assert_eq!(frame(&mut lc, &mut fe, &v, vec![det(102.0, 100.0)]).status, TrackStatus::Update);
        let strip = lc.take_strip().expect("an update");
        assert!((strip - sigma * 2.0).norm() < 1e-9, "{strip:?} against 2 × {sigma:?}");
        assert_eq!(frame(&mut lc, &mut fe, &v, vec![]).status, TrackStatus::Coast);
        assert_eq!(lc.take_strip(), None);
    }

    /// `tracking.weak_waived_by_extent`, the strips by hand: a verified detection the memory
    /// scores 0.675 gets 2σ (as above), unless a clear extent of the box's own size sits on it
    /// (σ then: the extent's own σ box is the box's, so its hull adds nothing). An extent 2.5σ
    /// longer than the box (the box on a part of its target) keeps the widening, and so does an
    /// unverified detection (scored 0.45, under `verify_min_score`: 3σ); with the option off, a
    /// fitting extent keeps it too.
    #[test]
    fn an_extent_of_the_box_s_own_size_waives_the_weak_widening() {
        let strip = |waive: bool, score: f64, extent_w: f64| -> (Vector2<f64>, Vector2<f64>) {
            let mut cfg = Config::default();
            cfg.tracking.weak_waived_by_extent = waive;
            let mut fe = Script { verify: true, ..Default::default() };
            let mut lc = started(&cfg, &mut fe, 100.0, 100.0);
            let v = view(640.0);
            let sigma = lc.sigma();
            assert_eq!(frame(&mut lc, &mut fe, &v, vec![det(101.0, 100.0)]).status, TrackStatus::Update);
            fe.score = Some(score);
            fe.extent = Some(ExtentEvidence { offset: Vector2::zeros(), size: Vector2::new(extent_w, H) });
            frame(&mut lc, &mut fe, &v, vec![det(102.0, 100.0)]);
            (lc.take_strip().expect("an update"), sigma)
        };
        let (s, sigma) = strip(true, 0.675, W);
        assert!((s - sigma).norm() < 1e-9, "{s:?} against σ = {sigma:?}");
        let (s, sigma) = strip(false, 0.675, W);
        assert!((s - sigma * 2.0).norm() < 1e-9, "{s:?} against 2σ = {:?}", sigma * 2.0);
        let (s, sigma) = strip(true, 0.675, W + 5.0 * sigma.x);
        assert!(s.x >= 2.0 * sigma.x - 1e-9 && s.y >= 2.0 * sigma.y - 1e-9, "{s:?}: a longer target keeps 2σ");
        let (s, sigma) = strip(true, 0.45, W);
        assert!((s - sigma * 3.0).norm() < 1e-9, "{s:?}: unverified keeps 3σ = {:?}", sigma * 3.0);
    }

    /// `filter.tight_ellipse_verified_min_side_px`: the scripted box is 20 × 10 px, its short
    /// side under `tight_ellipse_min_side_px` (16) and within the verified reach (8). At the
    /// default settings, verified detections off the truth by σ ([`at_sigma`]) are drawn with
    /// the tight ellipse, which holds the truth and is clearly smaller on most frames; unverified
    /// ones keep the recursion's set exactly.
    #[test]
    fn a_small_box_is_drawn_tight_only_after_a_verified_update() {
        let cfg = Config::default();
        assert!(
            H < cfg.filter.tight_ellipse_min_side_px && H >= cfg.filter.tight_ellipse_verified_min_side_px,
            "the scripted box must lie between the two reaches"
        );
        let run = |tight: bool, verify: bool, frames: usize| {
            let mut cfg = Config::default();
            cfg.filter.tight_ellipse = tight;
            at_sigma(&cfg, verify, frames)
        };
        let (tight, plain) = (run(true, true, 40), run(false, true, 40));
        let mut smaller = 0;
        for (k, (t, p)) in tight.iter().zip(&plain).enumerate() {
            assert!(t.3, "frame {}: the truth outside the tight ellipse", k + 1);
            assert!(t.1 <= p.1 * (1.0 + 1e-9), "frame {}: {} > {}", k + 1, t.1, p.1);
            smaller += (t.1 < 0.95 * p.1) as usize;
        }
        assert!(smaller >= 20, "only {smaller} of 40 verified frames at least 5% smaller");
        let frames = cfg.tracking.uncertain_after_misses as usize - 1;
        let (tight, plain) = (run(true, false, frames), run(false, false, frames));
        for (k, (t, p)) in tight.iter().zip(&plain).enumerate() {
            assert_eq!(t.1, p.1, "frame {}: an unverified small box drawn tight", k + 1);
        }
    }

    /// The same car growing from 20 to 40 px with the detector's box on its rear end, the extent
    /// unclear, and the first frame's template matching the part ever more weakly: its score at
    /// the detection falls from 0.93 to 0.5 (verify_min_score) as the centre error ramps to
    /// 10 px, three times σ = 3.4. With σ widened by the evidence (to 3σ at 0.5) the set holds
    /// the true centre on every frame; with weak_sigma_factor = 1 the truth leaves it.
    #[test]
    fn a_weakening_match_widens_the_bound_it_supports() {
        let run = |factor: f64| -> Vec<bool> {
            let mut cfg = Config::default();
            cfg.tracking.weak_sigma_factor = factor;
            stuck_on_the_rear(&cfg, 20, |k, fe, _, _, _| fe.score = Some(0.95 - 0.0225 * k as f64))
        };
        let widened = run(Config::default().tracking.weak_sigma_factor);
        assert!(widened.iter().all(|&inside| inside), "{widened:?}");
        assert!(run(1.0).iter().any(|&inside| !inside), "without the widening the drift must show");
    }

    /// A block of 40 frozen frames (more than uncertain_after_misses and lost_after_misses
    /// allow for missing detections; the area limit lifted): every frame coasts, the set grows each frame and keeps
    /// the truth (the vehicle moving on at 2 px/frame), no premise count moves, and the first
    /// real frame after it updates as usual.
    #[test]
    fn a_frozen_block_coasts_without_counting_as_missing_evidence() {
        let mut cfg = Config::default();
        cfg.tracking.lost_after_misses = 20;
        cfg.tracking.uncertain_after_misses = 10;
        cfg.tracking.lost_area_ratio = 1e9;
        let mut fe = Script { verify: true, ..Default::default() };
        let mut lc = started(&cfg, &mut fe, 100.0, 100.0);
        let v = view(640.0);
        let truth = |k: usize| Vector2::new(100.0 + 2.0 * k as f64, 100.0);
        for k in 1..=5 {
            assert_eq!(frame(&mut lc, &mut fe, &v, vec![det(truth(k).x, 100.0)]).status, TrackStatus::Update);
        }
        let mut last_area = 0.0;
        for k in 6..46 {
            lc.predict(&v).unwrap();
            let s = lc.step_frozen(&v).unwrap();
            assert_eq!((s.status, s.accepted), (TrackStatus::Coast, None), "frozen frame {k}");
            let e = lc.estimates(s.status, &v).0.unwrap();
            assert!(e.ellipse_in_image.area() > last_area, "frame {k}: the set must grow");
            last_area = e.ellipse_in_image.area();
            assert!(e.ellipse_in_image.mahalanobis2(&truth(k)) <= 1.0 + 1e-9, "frame {k}: truth outside");
        }
        assert_eq!((lc.misses, lc.premise.unverified_frames()), (0, 0));
        let s = frame(&mut lc, &mut fe, &v, vec![det(truth(46).x, 100.0)]);
        assert_eq!(s.status, TrackStatus::Update);
        let e = lc.estimates(s.status, &v).0.unwrap();
        assert!(e.ellipse_in_image.mahalanobis2(&truth(46)) <= 1.0 + 1e-9);
        assert!(e.ellipse_in_image.area() < last_area, "the detection shrinks the set again");
    }

    #[test]
    fn coasting_is_lost_after_lost_after_misses_frames_without_a_detection() {
        let mut cfg = Config::default();
        cfg.tracking.lost_after_misses = 5;
        cfg.tracking.lost_area_ratio = 1e12;
        cfg.tracking.uncertain_after_misses = 100;
        let mut fe = Script { verify: true, ..Default::default() };
        let mut lc = started(&cfg, &mut fe, 300.0, 200.0);
        let v = view(640.0);
        let statuses: Vec<_> = (0..5).map(|_| frame(&mut lc, &mut fe, &v, vec![]).status).collect();
        use TrackStatus::*;
        assert_eq!(statuses, [Coast, Coast, Coast, Coast, Lost]);
        assert!(!lc.active());
        assert_eq!(lc.estimates(Lost, &v).0, None);
    }

    #[test]
    fn coasting_sets_grow_and_are_lost_once_larger_than_lost_area_ratio_boxes() {
        let mut cfg = Config::default();
        cfg.tracking.lost_after_misses = 1000;
        cfg.tracking.uncertain_after_misses = 1000;
        cfg.tracking.lost_area_ratio = 25.0;
        cfg.tracking.too_large_set = TooLargeSet::Lost;
        let mut fe = Script { verify: true, ..Default::default() };
        let mut lc = started(&cfg, &mut fe, 300.0, 200.0);
        let v = view(640.0);
        let mut last_area = 0.0;
        for k in 1..1000 {
            let s = frame(&mut lc, &mut fe, &v, vec![]);
            if s.status == TrackStatus::Lost {
                // Lost well before the miss limit, and only once the set had grown.
                assert!(k > 1 && k < 1000);
                return;
            }
            assert_eq!(s.status, TrackStatus::Coast);
            let e = lc.estimates(s.status, &v).0.unwrap();
            let area = e.ellipse_in_image.area();
            assert!(area > last_area, "frame {k}: a coasting set must grow");
            assert!(area <= 25.0 * W * H, "frame {k}: a set of {area} px² is past the limit but not lost");
            last_area = area;
        }
        panic!("never lost");
    }

    /// By default a set past `lost_area_ratio` box areas is `uncertain` (reported, not claimed),
    /// not `lost`. A look-alike anywhere inside it would pass the gate, and the memory's usual
    /// bar too (a score of 0.6): it must neither update a claimed set nor restart the track.
    /// Only a re-acquisition's evidence (0.9 ≥ `reacquire_min_score`) restarts it.
    #[test]
    fn a_set_too_large_to_mean_anything_is_uncertain_and_restarts_only_on_strong_evidence() {
        let mut cfg = one_find();
        cfg.tracking.lost_after_misses = 1000;
        cfg.tracking.uncertain_after_misses = 1000;
        cfg.tracking.lost_area_ratio = 25.0;
        assert_eq!(cfg.tracking.too_large_set, TooLargeSet::Uncertain, "the default");
        let mut fe = Script { verify: true, ..Default::default() };
        let mut lc = started(&cfg, &mut fe, 300.0, 200.0);
        let v = view(640.0);
        let mut k = 0;
        loop {
            k += 1;
            assert!(k < 1000, "the set never grew past the limit");
            let s = frame(&mut lc, &mut fe, &v, vec![]);
            let e = lc.estimates(s.status, &v).0.expect("a box and set are still reported");
            if e.ellipse_in_image.area() > 25.0 * W * H {
                assert_eq!(s.status, TrackStatus::Uncertain, "frame {k}: past the limit, no longer vouched for");
                break;
            }
            assert_eq!(s.status, TrackStatus::Coast, "frame {k}");
        }
        let s = frame(&mut lc, &mut fe, &v, vec![]);
        assert_eq!(s.status, TrackStatus::Uncertain, "still given up");
        assert!(lc.active() && lc.estimates(s.status, &v).0.is_some());
        // A look-alike 60 px away, which the memory scores as it would a drifting target.
        fe.score = Some(0.6);
        for _ in 0..5 {
            let s = frame(&mut lc, &mut fe, &v, vec![det(360.0, 200.0)]);
            assert_eq!(s.status, TrackStatus::Uncertain, "a weak match neither updates a claimed set nor restarts");
        }
        assert_eq!(fe.starts.len(), 1, "no restart on weak evidence");
        // Strong evidence restarts the track on it; updates follow as usual.
        fe.score = Some(0.9);
        let s = frame(&mut lc, &mut fe, &v, vec![det(362.0, 200.0)]);
        assert_eq!(s.status, TrackStatus::Reset);
        assert_eq!(fe.starts.last().map(|(b, st)| (b.centre(), *st)), Some(((362.0, 200.0), TrackStatus::Reset)));
        let s = frame(&mut lc, &mut fe, &v, vec![det(364.0, 200.0)]);
        assert_eq!(s.status, TrackStatus::Update, "vouched for again after the restart");
    }

    #[test]
    fn a_track_whose_centre_leaves_the_frame_is_lost() {
        let mut cfg = Config::default();
        cfg.tracking.lost_after_misses = 1000;
        cfg.tracking.uncertain_after_misses = 1000;
        cfg.tracking.lost_area_ratio = 1e12;
        // The same script in a narrow and in a wide frame: moving right at 4 px/frame, then unseen.
        let run = |width: f64| -> Option<usize> {
            let mut fe = Script { verify: true, ..Default::default() };
            let mut lc = started(&cfg, &mut fe, 100.0, 200.0);
            let v = view(width);
            for k in 1..=20 {
                let s = frame(&mut lc, &mut fe, &v, vec![det(100.0 + 4.0 * k as f64, 200.0)]);
                assert_eq!(s.status, TrackStatus::Update);
            }
            (1..=40).find(|_| frame(&mut lc, &mut fe, &v, vec![]).status == TrackStatus::Lost)
        };
        // At 4 px/frame the centre (180 px after the updates) passes x = 250 some 18 frames later.
        let lost = run(250.0).expect("lost on leaving the frame");
        assert!((14..=22).contains(&lost), "lost after {lost} coasting frames");
        assert_eq!(run(10_000.0), None, "a wide frame keeps the track");
    }

    #[test]
    fn repeated_outliers_reset_on_a_verified_detection_and_not_without_one() {
        for verify in [true, false] {
            let mut cfg = Config::default();
            cfg.tracking.reset_after_outliers = 3;
            let mut fe = Script { verify: true, ..Default::default() };
            let mut lc = started(&cfg, &mut fe, 100.0, 200.0);
            let v = view(640.0);
            for _ in 0..5 {
                assert_eq!(frame(&mut lc, &mut fe, &v, vec![det(100.0, 200.0)]).status, TrackStatus::Update);
            }
            // The target appears 300 px away, far outside the set: a violated model.
            fe.verify = verify;
            let statuses: Vec<_> = (0..3).map(|_| frame(&mut lc, &mut fe, &v, vec![det(400.0, 200.0)])).collect();
            use TrackStatus::*;
            assert_eq!(statuses[0].status, Outlier);
            assert_eq!(statuses[1].status, Outlier);
            if verify {
                assert_eq!(statuses[2].status, Reset);
                assert_eq!(statuses[2].accepted, Some(det(400.0, 200.0)));
                // Still vouched for: the look-alike is sought where the target could be, the
                // gate and the far detection's box, widened by the box on each side.
                let w = fe.rival_windows.last().copied().unwrap();
                let (lo, hi) = (w.centre - w.half, w.centre + w.half);
                assert!(lo.x > 0.0 && hi.x >= 410.0 + W && hi.x < 640.0 && lo.y > 0.0 && hi.y < 480.0, "{w:?}");
                assert_eq!(fe.starts.last(), Some(&(det(400.0, 200.0).bbox, Reset)));
                let e = lc.estimates(Reset, &v).0.unwrap();
                assert!((e.centre_in_image - Vector2::new(400.0, 200.0)).norm() < 1e-9);
            } else {
                // Without the memory's support the far detection is never started on.
                assert_eq!(statuses[2].status, Outlier);
                assert_eq!(fe.starts.len(), 1);
            }
        }
    }

    #[test]
    fn unverified_updates_become_uncertain_and_a_verified_detection_restarts() {
        let mut cfg = one_find();
        cfg.tracking.uncertain_after_misses = 4;
        let mut fe = Script { verify: false, ..Default::default() };
        let mut lc = started(&cfg, &mut fe, 100.0, 200.0);
        let v = view(640.0);
        use TrackStatus::*;
        let statuses: Vec<_> = (0..6).map(|_| frame(&mut lc, &mut fe, &v, vec![det(100.0, 200.0)]).status).collect();
        // Applied all the same (the set still follows them), but not vouched for from the 4th on.
        assert_eq!(statuses, [Update, Update, Update, Uncertain, Uncertain, Uncertain]);
        assert_eq!((fe.accepted, fe.unverified), (0, 6));
        assert!(!Uncertain.vouches());
        fe.verify = true;
        let s = frame(&mut lc, &mut fe, &v, vec![det(101.0, 200.0)]);
        assert_eq!(s.status, Reset);
        assert_eq!(fe.starts.last().map(|s| s.1), Some(Reset));
        assert_eq!(frame(&mut lc, &mut fe, &v, vec![det(101.0, 200.0)]).status, Update);
    }

    /// A restart while uncertain needs `restart_finds` (2) finds in a row: a verified detection
    /// found once is `unconfirmed`; found again within a box (W = 20 px) of it, and within
    /// `reacquire_every` (3) frames (the uncertain search's cadence), it restarts the track. A
    /// find 21 px away, a gap of 4 frames, or a rival between two finds starts the count again.
    /// With `restart_finds` = 1 the first find restarts (the test can fail).
    #[test]
    fn a_restart_while_uncertain_needs_two_finds_in_a_row_at_one_place() {
        use TrackStatus::*;
        let cfg = Config::default();
        assert_eq!((cfg.tracking.restart_finds, cfg.tracking.reacquire_every), (2, 3));
        let unconfirmed = |lc: &mut Lifecycle| lc.take_report().unwrap().findings == [PremiseFinding::Unconfirmed];
        let find = |lc: &mut Lifecycle, fe: &mut Script, v: &View, x: f64| {
            fe.verify = true;
            frame(lc, fe, v, vec![det(x, 200.0)]).status
        };
        let weak = |lc: &mut Lifecycle, fe: &mut Script, v: &View, frames: usize| {
            fe.verify = false;
            for _ in 0..frames {
                assert_eq!(frame(lc, fe, v, vec![det(100.0, 200.0)]).status, Uncertain);
            }
        };
        // Found, found 21 px away (again one), then after two weak frames 2 px from there: a restart.
        let mut fe = Script::default();
        let (mut lc, v) = made_uncertain(&cfg, &mut fe);
        assert_eq!(find(&mut lc, &mut fe, &v, 300.0), Uncertain);
        assert!(unconfirmed(&mut lc));
        assert_eq!(find(&mut lc, &mut fe, &v, 321.0), Uncertain);
        assert!(unconfirmed(&mut lc));
        weak(&mut lc, &mut fe, &v, 2);
        assert_eq!(find(&mut lc, &mut fe, &v, 323.0), Reset);
        assert_eq!(fe.starts.last().map(|s| s.1), Some(Reset));
        // Three weak frames between two finds at one place: the count starts again.
        let mut fe = Script::default();
        let (mut lc, v) = made_uncertain(&cfg, &mut fe);
        assert_eq!(find(&mut lc, &mut fe, &v, 300.0), Uncertain);
        weak(&mut lc, &mut fe, &v, 3);
        assert_eq!(find(&mut lc, &mut fe, &v, 300.0), Uncertain);
        assert!(unconfirmed(&mut lc));
        assert_eq!(find(&mut lc, &mut fe, &v, 300.0), Reset);
        // A look-alike as good between two finds (a restart refused for a rival): again.
        let mut fe = Script::default();
        let (mut lc, v) = made_uncertain(&cfg, &mut fe);
        assert_eq!(find(&mut lc, &mut fe, &v, 300.0), Uncertain);
        fe.rival = Some(0.85);
        assert_eq!(find(&mut lc, &mut fe, &v, 300.0), Uncertain);
        assert_eq!(lc.take_report().unwrap().findings, [PremiseFinding::Rival]);
        fe.rival = None;
        assert_eq!(find(&mut lc, &mut fe, &v, 300.0), Uncertain);
        assert!(unconfirmed(&mut lc));
        assert_eq!(find(&mut lc, &mut fe, &v, 300.0), Reset);
        // One find is enough with restart_finds = 1.
        let mut fe = Script::default();
        let (mut lc, v) = made_uncertain(&one_find(), &mut fe);
        assert_eq!(find(&mut lc, &mut fe, &v, 300.0), Reset);
    }

    /// A restart starts the set on its box's centre, so the box must hold the whole target: a
    /// verified detection whose box lies against the frame's edge (a car partly out of view,
    /// found by its visible part) restarts nothing, neither as evidence back after `uncertain`
    /// nor as repeated outliers; the track stays `uncertain`. The same box 2 px inside restarts
    /// it, found on two frames in a row (`restart_finds`; without the rule the first one would:
    /// the test can fail).
    #[test]
    fn a_restart_needs_a_box_clear_of_the_frames_edge() {
        let mut cfg = Config::default();
        cfg.tracking.uncertain_after_misses = 4;
        let mut fe = Script { verify: false, ..Default::default() };
        let mut lc = started(&cfg, &mut fe, 100.0, 200.0);
        let v = view(640.0);
        use TrackStatus::*;
        for _ in 0..5 {
            frame(&mut lc, &mut fe, &v, vec![det(100.0, 200.0)]);
        }
        assert!(lc.uncertain());
        fe.verify = true;
        let edge = det(W / 2.0, 200.0);
        assert_eq!(edge.bbox.x, 0.0);
        let statuses: Vec<_> = (0..4).map(|_| frame(&mut lc, &mut fe, &v, vec![edge]).status).collect();
        assert!(statuses.iter().all(|&st| st == Uncertain), "{statuses:?}");
        assert_eq!(fe.starts.len(), 1, "no restart against the edge");
        let inside = det(W / 2.0 + 2.0, 200.0);
        assert_eq!(frame(&mut lc, &mut fe, &v, vec![inside]).status, Uncertain, "found once");
        assert_eq!(frame(&mut lc, &mut fe, &v, vec![inside]).status, Reset);
        assert_eq!(fe.starts.len(), 2);
    }

    /// A detector drifting 2.5 px a frame off a car that stands still, while the memory's peak
    /// stays on the car: verified while the peak is within σ, then unverified, then disputed
    /// (the peak scores 0.1 or more above the detection, outside the strip the update uses).
    /// With `disputed = "update"` a frame still vouches for a set that has lost the car (the
    /// test can fail); with `"withhold"` no frame does from the first dispute on, and once the
    /// memory agrees with the detector again two verified detections in a row
    /// (`withhold_verified_frames`) claim the set without a restart; with `"give_up"` only a
    /// restart does.
    #[test]
    fn a_detection_the_memory_disputes_is_not_vouched_for() {
        use TrackStatus::*;
        let car = Vector2::new(100.0, 200.0);
        let run = |disputed: Disputed| {
            let mut cfg = one_find();
            cfg.tracking.disputed = disputed;
            let mut fe = Script { peak: Some(car), ..Default::default() };
            let mut lc = started(&cfg, &mut fe, car.x, car.y);
            let v = view(640.0);
            let mut out = Vec::new();
            for k in 1..=10 {
                let s = frame(&mut lc, &mut fe, &v, vec![det(car.x + 2.5 * k as f64, car.y)]);
                let held = lc.estimates(s.status, &v).0.is_some_and(|e| e.ellipse_in_image.mahalanobis2(&car) <= 1.0);
                out.push((s.status, held));
            }
            // A frozen frame claims what the last one did.
            lc.predict(&v).unwrap();
            let frozen = lc.step_frozen(&v).unwrap().status;
            // The memory now agrees with the detector (the car was there after all).
            let d = det(car.x + 27.5, car.y);
            fe.peak = Some(d.centre);
            // Twice (withhold_verified_frames = 2: the claim resumes on the second).
            let back = [(); 2].map(|_| frame(&mut lc, &mut fe, &v, vec![d]).status);
            (out, frozen, back, fe.starts.len())
        };
        let (update, frozen, back, starts) = run(Disputed::Update);
        assert!(update.iter().any(|&(st, held)| st.vouches() && !held), "the drift is claimed: {update:?}");
        assert_eq!((frozen, back, starts), (Coast, [Update; 2], 1));
        let (withhold, frozen, back, starts) = run(Disputed::Withhold);
        assert_eq!(frozen, Uncertain);
        assert_eq!(withhold[0], (Update, true), "verified");
        let first = withhold.iter().position(|&(st, _)| st == Uncertain).expect("a dispute");
        assert!(withhold[first..].iter().all(|&(st, _)| st == Uncertain), "withheld until verified: {withhold:?}");
        assert!(withhold.iter().all(|&(st, held)| !st.vouches() || held), "no claim misses: {withhold:?}");
        assert_eq!((back, starts), ([Uncertain, Update], 1), "verified again: claimed without a restart");
        let (give_up, _, back, starts) = run(Disputed::GiveUp);
        assert_eq!(give_up.iter().map(|p| p.0).collect::<Vec<_>>(), withhold.iter().map(|p| p.0).collect::<Vec<_>>());
        assert_eq!((back, starts), ([Reset, Update], 2), "given up: only a restart claims it again");
    }

    /// A restart claims the set again on one detection: with a look-alike elsewhere in the window
    /// the target could be in that the anchor scores within `verify_margin` (0.1) of it (0.85
    /// against 0.9), the track stays uncertain and claims nothing; once the rival is clearly
    /// weaker (0.7), the same evidence restarts it. Without `restart_unique` the rival is not
    /// asked. Uncertain, the set no longer bounds where the target is: the window is the whole
    /// frame (as for a re-acquisition after a loss).
    #[test]
    fn a_restart_needs_a_match_clearly_better_than_any_look_alike() {
        for unique in [true, false] {
            let mut cfg = one_find();
            cfg.tracking.uncertain_after_misses = 3;
            cfg.tracking.restart_unique = unique;
            let mut fe = Script::default();
            let (mut lc, v) = made_uncertain(&cfg, &mut fe);
            fe.verify = true;
            fe.rival = Some(0.85);
            let s = frame(&mut lc, &mut fe, &v, vec![det(101.0, 200.0)]);
            if !unique {
                assert_eq!(s.status, TrackStatus::Reset, "no uniqueness asked: evidence restarts");
                assert!(fe.rival_windows.is_empty());
                continue;
            }
            assert_eq!(s.status, TrackStatus::Uncertain, "a look-alike as good: no claim");
            assert_eq!(fe.starts.len(), 1, "no restart");
            let w = fe.rival_windows[0];
            let half = Vector2::new(320.0, 240.0);
            assert!((w.centre - half).norm() < 1e-9 && (w.half - half).norm() < 1e-9, "the whole frame: {w:?}");
            fe.rival = Some(0.7);
            assert_eq!(frame(&mut lc, &mut fe, &v, vec![det(101.0, 200.0)]).status, TrackStatus::Reset);
            assert_eq!(frame(&mut lc, &mut fe, &v, vec![det(101.0, 200.0)]).status, TrackStatus::Update);
        }
    }

    /// Each frame's report says what the premise check made of the chosen detection: verified
    /// (the memory's scores as the front end gave them), no match, the colours, a weak score, and
    /// a restart refused for a look-alike; no candidate, no report.
    /// Colours past the bar (0.7) on a box nearer the first frame's than every box beside it
    /// (the nearest 0.1 farther, past `colour_beside_margin` 0.05) keep a vouched track verified and
    /// claimed, but the memory does not learn from it (the front end is told `unverified`), and
    /// once the set is not vouched for they do not restart it: only the bar does.
    #[test]
    fn colours_beside_keep_a_vouched_track_verified_but_never_teach_or_restart() {
        let mut cfg = one_find();
        cfg.tracking.uncertain_after_misses = 3;
        let mut fe = Script { verify: true, colour: Some(0.7), beside: Some(0.1), ..Default::default() };
        let mut lc = started(&cfg, &mut fe, 100.0, 200.0);
        let v = view(640.0);
        for k in 0..5 {
            let s = frame(&mut lc, &mut fe, &v, vec![det(100.0, 200.0)]);
            assert_eq!(
                (s.status, lc.take_report().unwrap().summary().as_str()),
                (TrackStatus::Update, "verified"),
                "{k}"
            );
        }
        assert_eq!((fe.accepted, fe.unverified), (0, 5), "verified by the boxes beside: nothing learnt");
        fe.beside = Some(0.02);
        for _ in 0..3 {
            frame(&mut lc, &mut fe, &v, vec![det(100.0, 200.0)]);
        }
        assert!(lc.uncertain(), "0.02 farther beside: vetoed, and three vetoes give the set up");
        fe.beside = Some(0.1);
        for k in 0..3 {
            let s = frame(&mut lc, &mut fe, &v, vec![det(100.0, 200.0)]);
            let r = lc.take_report().unwrap();
            assert_eq!((s.status, r.summary().as_str()), (TrackStatus::Uncertain, "colour"), "no restart: {k}");
        }
        fe.colour = Some(0.4);
        assert_eq!(frame(&mut lc, &mut fe, &v, vec![det(100.0, 200.0)]).status, TrackStatus::Reset, "the bar restarts");
        // With the margin at 1 the boxes beside count for nothing: the first frame is vetoed.
        cfg.tracking.colour_beside_margin = 1.0;
        let mut fe = Script { verify: true, colour: Some(0.7), beside: Some(0.1), ..Default::default() };
        let mut lc = started(&cfg, &mut fe, 100.0, 200.0);
        assert_eq!(frame(&mut lc, &mut fe, &v, vec![det(100.0, 200.0)]).status, TrackStatus::Uncertain);
    }

    #[test]
    fn the_premise_report_names_why_a_detection_is_not_vouched_for() {
        use PremiseFinding::*;
        let mut cfg = Config::default();
        cfg.tracking.uncertain_after_misses = 3;
        let mut fe = Script { verify: true, ..Default::default() };
        let mut lc = started(&cfg, &mut fe, 100.0, 200.0);
        let v = view(640.0);
        let look = |lc: &mut Lifecycle, fe: &mut Script, c: Vec<Detection>| {
            let s = frame(lc, fe, &v, c);
            (s.status, lc.take_report())
        };
        let (st, r) = look(&mut lc, &mut fe, vec![det(100.0, 200.0)]);
        let r = r.expect("a detection was judged");
        assert_eq!((st, r.summary().as_str()), (TrackStatus::Update, "verified"));
        assert_eq!((r.score, r.score_at_detection, r.offset), (Some(0.9), Some(0.9), Some(Vector2::zeros())));
        assert_eq!(lc.take_report(), None, "taken once");
        fe.colour = Some(0.7);
        let (st, r) = look(&mut lc, &mut fe, vec![det(100.0, 200.0)]);
        let r = r.unwrap();
        // Used (colour_vetoed = "withhold"), but not vouched for.
        assert_eq!((st, r.findings.as_slice(), r.colour_distance), (TrackStatus::Uncertain, &[Colour][..], Some(0.7)));
        fe.colour = None;
        fe.score = Some(0.3);
        let (_, r) = look(&mut lc, &mut fe, vec![det(100.0, 200.0)]);
        assert_eq!(r.unwrap().summary(), "weak");
        fe.score = None;
        fe.verify = false;
        let (st, r) = look(&mut lc, &mut fe, vec![det(100.0, 200.0)]);
        let r = r.unwrap();
        assert_eq!((st, r.summary().as_str(), r.score), (TrackStatus::Uncertain, "no_match", None));
        fe.verify = true;
        fe.rival = Some(0.85);
        let (st, r) = look(&mut lc, &mut fe, vec![det(101.0, 200.0)]);
        assert_eq!(
            (st, r.unwrap().findings),
            (TrackStatus::Uncertain, vec![Rival]),
            "the memory agrees, a look-alike too"
        );
        let (st, r) = look(&mut lc, &mut fe, vec![]);
        assert_eq!((st, r), (TrackStatus::Uncertain, None), "nothing judged");
    }

    /// With `restart_within_set`, a restart while uncertain needs its detection consistent with
    /// the set: a verified, unique match 200 px from a set a few px wide (a look-alike ten boxes
    /// away) does not restart the track, and the detector's own unverified box keeps being
    /// followed; the same match where the set is restarts it. Without it (the default) the far
    /// match restarts it.
    #[test]
    fn a_restart_while_uncertain_must_lie_in_the_set() {
        for within in [true, false] {
            let mut cfg = one_find();
            cfg.tracking.uncertain_after_misses = 3;
            cfg.tracking.restart_within_set = within;
            let mut fe = Script::default();
            let (mut lc, v) = made_uncertain(&cfg, &mut fe);
            let far = det(300.0, 200.0);
            fe.verify_at = Some(far.centre);
            let s = frame(&mut lc, &mut fe, &v, vec![det(100.0, 200.0), far]);
            if !within {
                assert_eq!((s.status, s.accepted), (TrackStatus::Reset, Some(far)), "the far match restarts");
                continue;
            }
            assert_eq!(s.status, TrackStatus::Uncertain, "no restart 200 px outside the set");
            assert_eq!(s.accepted, Some(det(100.0, 200.0)), "the nearest is followed, unverified");
            assert_eq!(fe.starts.len(), 1, "no restart");
            // Alone, the far match is the nearest candidate: still no restart, neither on it nor,
            // once it is a repeated outlier (`reset_after_outliers`), on the outliers.
            for k in 0..cfg.tracking.reset_after_outliers + 1 {
                let s = frame(&mut lc, &mut fe, &v, vec![far]);
                assert_ne!(s.status, TrackStatus::Reset, "alone, frame {k}");
            }
            assert_eq!(fe.starts.len(), 1, "no restart");
            let near = det(101.0, 200.0);
            fe.verify_at = Some(near.centre);
            assert_eq!(frame(&mut lc, &mut fe, &v, vec![near, far]).status, TrackStatus::Reset, "in the set");
        }
    }

    /// A detection the colour check vetoes is a miss under `colour_veto_coasts`: the set is the
    /// prediction (coast, still vouched for), nothing learns, and it counts towards `uncertain`;
    /// a verified one updates. Without the key the vetoed one updates as unverified, and claims
    /// nothing until two verified ones in a row.
    #[test]
    fn a_colour_vetoed_detection_coasts_and_a_verified_one_updates() {
        for coasts in [true, false] {
            let mut cfg = one_find();
            cfg.tracking.colour_veto_coasts = coasts;
            cfg.tracking.uncertain_after_misses = 3;
            cfg.tracking.lost_area_ratio = 1e12;
            let mut fe = Script { verify: true, ..Default::default() };
            let mut lc = started(&cfg, &mut fe, 100.0, 200.0);
            let v = view(640.0);
            assert_eq!(frame(&mut lc, &mut fe, &v, vec![det(101.0, 200.0)]).status, TrackStatus::Update);
            let before = lc.estimates(TrackStatus::Update, &v).0.unwrap();
            // Off the vehicle by its colours (0.9 > the 0.5 bar), 3 px to the right.
            fe.colour = Some(0.9);
            let (pred, _) = lc.predict(&v).unwrap();
            let s = lc.step(&mut fe, &v, vec![det(104.0, 200.0)]).unwrap();
            let after = lc.estimates(s.status, &v).0.unwrap();
            if coasts {
                assert_eq!((s.status, s.accepted), (TrackStatus::Coast, None));
                assert!((after.ellipse_in_image.centre - pred.centre).norm() < 1e-9, "the set is the prediction");
                assert!((after.ellipse_in_image.area() - pred.area()).abs() < 1e-9 * pred.area());
                assert!(after.ellipse_in_image.area() > before.ellipse_in_image.area());
                assert_eq!((fe.accepted, fe.unverified), (1, 0), "only the verified update taught");
                // Vetoed twice more: uncertain (3 frames without a verified detection).
                for want in [TrackStatus::Coast, TrackStatus::Uncertain] {
                    assert_eq!(frame(&mut lc, &mut fe, &v, vec![det(104.0, 200.0)]).status, want);
                }
            } else {
                // Used, and the claim withheld (colour_vetoed = "withhold") until verified.
                assert_eq!(s.status, TrackStatus::Uncertain);
                assert!(after.ellipse_in_image.area() < pred.area(), "the detection cut the set");
                assert_eq!((fe.accepted, fe.unverified), (1, 1));
            }
            // Colours back: verified, and (after uncertain) a restart on it, else an update
            // whose claim is still withheld (withhold_verified_frames = 2), then one that claims.
            fe.colour = Some(0.2);
            let s = frame(&mut lc, &mut fe, &v, vec![det(102.0, 200.0)]);
            assert_eq!(s.status, if coasts { TrackStatus::Reset } else { TrackStatus::Uncertain });
            assert_eq!(s.accepted, Some(det(102.0, 200.0)));
            assert_eq!(frame(&mut lc, &mut fe, &v, vec![det(102.0, 200.0)]).status, TrackStatus::Update);
        }
    }

    /// A detector sliding 2.5 px a frame off a car that stands still, onto road whose colours
    /// are not the car's (the colour check vetoes it from the third frame), while its template
    /// still matches there (the memory would vouch): each vetoed detection updates the set.
    /// With `colour_vetoed = "update"` a frame vouches for a set that has lost the car (the test
    /// can fail); with `"withhold"` none does from the first veto on, the track itself the same
    /// (the same sets, the same learning), and once colours and memory agree with the detector
    /// again two verified detections in a row (`withhold_verified_frames`) claim the set
    /// without a restart, and a different count as configured; with `"give_up"` only a
    /// restart does.
    #[test]
    fn a_detection_the_colours_veto_is_not_vouched_for() {
        use TrackStatus::*;
        let car = Vector2::new(100.0, 200.0);
        // `then`: after the slide, frames where the memory does (true) or does not (false)
        // vouch for the detector, with the car's colours.
        let run = |rule: Disputed, k: u32, then: &[bool]| {
            let mut cfg = one_find();
            cfg.tracking.colour_vetoed = rule;
            cfg.tracking.withhold_verified_frames = k;
            cfg.tracking.lost_area_ratio = 1e12;
            let mut fe = Script { verify: true, colour: Some(0.2), ..Default::default() };
            let mut lc = started(&cfg, &mut fe, car.x, car.y);
            let v = view(640.0);
            let mut out = Vec::new();
            for k in 1..=8 {
                fe.colour = Some(if k >= 3 { 0.9 } else { 0.2 });
                let s = frame(&mut lc, &mut fe, &v, vec![det(car.x + 2.5 * k as f64, car.y)]);
                let (est, _) = lc.estimates(s.status, &v);
                let e = est.expect("a set every frame");
                out.push((s.status, e.ellipse_in_image.mahalanobis2(&car) <= 1.0, e.ellipse_in_image.centre));
            }
            // The road again, its colours still not the car's but the memory unsure (no
            // evidence): not verified, so a withheld claim stays withheld.
            fe.verify = false;
            let unsure = frame(&mut lc, &mut fe, &v, vec![det(car.x + 22.5, car.y)]).status;
            // The colours agree with the detector again (the car was there after all).
            fe.colour = Some(0.2);
            let mut reported = Vec::new();
            let back: Vec<_> = then
                .iter()
                .map(|&verified| {
                    fe.verify = verified;
                    let status = frame(&mut lc, &mut fe, &v, vec![det(car.x + 22.5, car.y)]).status;
                    reported.push(lc.take_report().and_then(|r| r.withheld));
                    status
                })
                .collect();
            (out, unsure, back, fe.starts.len(), fe.accepted, fe.unverified, reported)
        };
        let (update, unsure, back, starts, accepted, unverified, _) = run(Disputed::Update, 2, &[true, true]);
        assert!(update.iter().any(|&(st, held, _)| st.vouches() && !held), "the slide is claimed: {update:?}");
        assert_eq!((unsure, back, starts), (Update, vec![Update, Update], 1));
        let (withhold, unsure, back, starts_w, accepted_w, unverified_w, reported) =
            run(Disputed::Withhold, 2, &[true, true]);
        assert_eq!(reported, [Some((1, 2)), None], "the report says how far the claim is from resuming");
        assert_eq!(withhold[..2].iter().map(|p| p.0).collect::<Vec<_>>(), [Update, Update], "verified");
        assert!(withhold[2..].iter().all(|p| p.0 == Uncertain), "withheld from the first veto: {withhold:?}");
        assert!(withhold.iter().all(|&(st, held, _)| !st.vouches() || held), "no claim misses: {withhold:?}");
        assert_eq!(unsure, Uncertain, "withheld until verified detections");
        let same = update.iter().zip(&withhold).all(|(a, b)| (a.2 - b.2).norm() < 1e-9);
        assert!(same, "withholding the claim leaves the sets as they were");
        assert_eq!(
            (back, starts_w, accepted_w, unverified_w),
            (vec![Uncertain, Update], 1, accepted, unverified),
            "claimed again on the second verified detection in a row, without a restart"
        );
        // One verified detection is enough with withhold_verified_frames = 1; three are needed
        // with 3; an unverified one between starts the count again.
        assert_eq!(run(Disputed::Withhold, 1, &[true]).2, [Update]);
        assert_eq!(run(Disputed::Withhold, 3, &[true, true, true]).2, [Uncertain, Uncertain, Update]);
        assert_eq!(run(Disputed::Withhold, 2, &[true, false, true, true]).2, [Uncertain, Uncertain, Uncertain, Update]);
        let (give_up, _, back, starts, ..) = run(Disputed::GiveUp, 2, &[true]);
        assert!(give_up[2..].iter().all(|p| p.0 == Uncertain), "{give_up:?}");
        assert_eq!((back, starts), (vec![Reset], 2), "given up: only a restart claims it again");
    }

    /// A detector that stays on the road while the car it was on drives off at 2 px a frame (a
    /// defocused small truck's template matches the road: the memory still vouches), and the
    /// motion on the compensated frames is at the car, beside the detection. With
    /// `motion_disputed = "update"` a frame vouches for a set that has lost the car (the test can
    /// fail); with `"withhold"` none does from the first dispute on (the car 4 px away, beyond
    /// σ = 3.4 px; at 2 px it is not disputed), and once nothing moves beside the detection
    /// again, two verified detections in a row claim the set; with the check off
    /// (`motion_dispute_min_ratio = 0`) nothing is disputed. Either way every detection is used
    /// as verified: the sets are the same, only the claim differs.
    #[test]
    fn motion_beside_the_detection_withholds_the_claim() {
        use TrackStatus::*;
        let run = |rule: Disputed, ratio: f64| {
            let mut cfg = Config::default();
            cfg.tracking.motion_disputed = rule;
            cfg.tracking.motion_dispute_min_ratio = ratio;
            cfg.tracking.lost_area_ratio = 1e12;
            let mut fe = Script { verify: true, ..Default::default() };
            let mut lc = started(&cfg, &mut fe, 100.0, 200.0);
            let v = view(640.0);
            let mut out = Vec::new();
            let mut findings = Vec::new();
            for k in 1..=8 {
                let car = Vector2::new(100.0 + 2.0 * k as f64, 200.0);
                fe.moving = Some(car);
                let s = frame(&mut lc, &mut fe, &v, vec![det(100.0, 200.0)]);
                findings.push(lc.take_report().map(|r| r.summary()).unwrap_or_default());
                let e = lc.estimates(s.status, &v).0.expect("a set every frame");
                out.push((s.status, e.ellipse_in_image.mahalanobis2(&car) <= 1.0, e.ellipse_in_image.centre));
            }
            fe.moving = None;
            let back: Vec<_> = (0..2).map(|_| frame(&mut lc, &mut fe, &v, vec![det(100.0, 200.0)]).status).collect();
            (out, findings, back, fe.unverified)
        };
        let (update, findings, back, unverified) = run(Disputed::Update, 3.0);
        assert!(update.iter().any(|&(st, held, _)| st.vouches() && !held), "the drift is claimed: {update:?}");
        assert_eq!(findings[0], "verified");
        assert!(findings[1..].iter().all(|f| f == "motion"), "{findings:?}");
        assert_eq!((back, unverified), (vec![Update, Update], 0), "the detections are used as verified");
        let (withhold, _, back, unverified) = run(Disputed::Withhold, 3.0);
        assert_eq!(withhold[0].0, Update, "2 px: within σ");
        assert!(withhold[1..].iter().all(|p| p.0 == Uncertain), "withheld from the first dispute: {withhold:?}");
        assert!(withhold.iter().all(|&(st, held, _)| !st.vouches() || held), "no claim misses: {withhold:?}");
        assert_eq!((back, unverified), (vec![Uncertain, Update], 0), "claimed again on the second in a row");
        let (off, findings, back, unverified) = run(Disputed::Withhold, 0.0);
        assert!(off.iter().all(|p| p.0 == Update) && findings.iter().all(|f| f == "verified"), "{off:?}");
        assert_eq!((back, unverified), (vec![Update, Update], 0));
        let same = off.iter().zip(&withhold).all(|(a, b)| (a.2 - b.2).norm() < 1e-9);
        assert!(same, "withholding the claim leaves the sets as they were");
        // The motion three times the floor, or the detection at half the peak, still disputes
        // at the configured bars; a peak beyond the box (another vehicle passing) does not.
        let cfg = Config::default().tracking;
        let m = |peak: f64, at: f64, dx: f64| MotionMatch {
            peak,
            at_detection: at,
            floor: 2.0,
            offset: Vector2::new(dx, 0.0),
            beside: Vector2::new(20.0, 10.0),
        };
        let sigma = Vector2::new(3.4, 2.2);
        assert!(premise::motion_disputes(&cfg, &m(6.0, 3.0, 10.0), sigma));
        assert!(!premise::motion_disputes(&cfg, &m(5.9, 2.0, 10.0), sigma), "not clearly motion");
        assert!(!premise::motion_disputes(&cfg, &m(6.0, 3.1, 10.0), sigma), "the detection moves too");
        assert!(!premise::motion_disputes(&cfg, &m(6.0, 2.0, 3.4), sigma), "within σ");
        assert!(!premise::motion_disputes(&cfg, &m(6.0, 2.0, 20.5), sigma), "beyond the box");
        assert!(premise::motion_disputes(&cfg, &m(6.0, 2.0, -20.0), sigma), "a box away, either side");
    }

    /// A camera motion the fine stage did not measure carries its error into the set: the
    /// camera pans 5 px a frame past a standing car, and on frame 25 the measured motion is 30 px
    /// off (the coarse stage alone was up to 28 px off on the aerial clips), so from then on the
    /// car appears 30 px from where the set, settled on a car standing still, has it (a 15 px
    /// error the set's slack still absorbs). Under `"update"` the set cannot follow a jump the
    /// process bound rules out, and claims the old place, which misses the car, until the
    /// outliers restart it. Under `"withhold"` (the default) nothing is claimed from that frame
    /// until a restart or two verified updates in a row; the sets are the same. Under
    /// `"give_up"` only a restart claims again. A restart on an unmeasured frame is a new set,
    /// and is claimed. (A restart on the first find, `restart_finds` = 1, so that the restarts
    /// of the three rules fall on one frame.)
    #[test]
    fn a_frame_whose_camera_motion_was_not_measured_is_not_vouched_for() {
        use TrackStatus::*;
        const FRAMES: u32 = 40;
        const BAD: u32 = 25;
        // `error` px of camera-motion error from frame BAD on; `unmeasured`: the frames whose
        // motion the fine stage did not measure.
        let run = |rule: Disputed, error: f64, unmeasured: &[u32]| {
            let mut cfg = one_find();
            cfg.tracking.unmeasured_camera = rule;
            pan_past_a_standing_car(&cfg, FRAMES, |k, pan| {
                let off = if k >= BAD { error } else { 0.0 };
                View::new(Affine2::translation(pan + off, 0.0), 640.0, 480.0)
                    .with_camera_measured(!unmeasured.contains(&k))
            })
        };
        type Run = [(TrackStatus, bool, Vector2<f64>)];
        let claims = |o: &Run| o.iter().map(|p| p.0.vouches()).collect::<Vec<_>>();
        let missed = |o: &Run| o.iter().any(|&(st, held, _)| st.vouches() && !held);
        let bad = BAD as usize - 1;
        // Taken as measured to the bound, 30 px off: a frame vouches for a set that misses the car.
        let update = run(Disputed::Update, 30.0, &[BAD]);
        assert!(!missed(&update[..bad]), "{update:?}");
        assert!(missed(&update), "the error is claimed: {update:?}");
        let restart = update.iter().position(|p| p.0 == Reset).expect("the outliers restart the set");
        assert!(restart > bad, "{update:?}");
        let withhold = run(Disputed::Withhold, 30.0, &[BAD]);
        assert!(!missed(&withhold), "nothing claimed misses the car: {withhold:?}");
        assert_eq!(withhold.iter().position(|p| p.0 == Reset), Some(restart), "{withhold:?}");
        assert!(withhold[bad..restart].iter().all(|p| p.0 == Uncertain), "{withhold:?}");
        assert!(withhold[restart..].iter().all(|p| p.0.vouches()), "a restart is a new set: {withhold:?}");
        let same = update.iter().zip(&withhold).all(|(a, b)| (a.2 - b.2).norm() < 1e-9);
        assert!(same, "withholding the claim leaves the sets as they were");
        // No error at all: withheld on the unmeasured frame and on the first verified update
        // after it, claimed on the second; with every frame measured, claimed throughout.
        let mut expected = vec![true; FRAMES as usize];
        expected[bad] = false;
        expected[bad + 1] = false;
        assert_eq!(claims(&run(Disputed::Withhold, 0.0, &[BAD])), expected);
        assert_eq!(claims(&run(Disputed::Withhold, 0.0, &[])), vec![true; FRAMES as usize]);
        assert_eq!(claims(&run(Disputed::Update, 0.0, &[BAD])), vec![true; FRAMES as usize]);
        // Unmeasured again before the claim resumed: the count starts again.
        let twice = claims(&run(Disputed::Withhold, 0.0, &[BAD, BAD + 1]));
        assert_eq!(twice[bad..bad + 4], [false, false, false, true]);
        // Given up: claimed again only once a restart starts a new set.
        let give_up = run(Disputed::GiveUp, 30.0, &[BAD]);
        assert!(give_up[bad..restart].iter().all(|p| p.0 == Uncertain), "{give_up:?}");
        assert_eq!(give_up[restart].0, Reset, "{give_up:?}");
        // A restart on an unmeasured frame is claimed.
        let on_restart = run(Disputed::Withhold, 30.0, &[BAD, restart as u32 + 1]);
        assert_eq!(on_restart[restart].0, Reset, "{on_restart:?}");
    }

    /// A camera-motion error within the frame's own bound keeps the guarantee. A camera pans
    /// 5 px a frame past a standing car, seen every frame; on frame 20 the measured motion is
    /// 16 px off. Held to the stated 0.5 px alone, that frame's set vouches for a place the car
    /// is not (the detection lands at the predicted set's edge, 12 px gives a set that still
    /// holds it, 20 px an outlier); with the frame's own bound of 16 px, every set holds the car,
    /// and the frames before (own bound 0) are as without it.
    #[test]
    fn a_camera_error_within_the_frames_own_bound_is_held() {
        const FRAMES: u32 = 30;
        const BAD: u32 = 20;
        const ERROR: f64 = 16.0;
        let run = |own_bound: f64| {
            pan_past_a_standing_car(&Config::default(), FRAMES, |k, pan| {
                let (error, bound) = match k.cmp(&BAD) {
                    std::cmp::Ordering::Less => (0.0, 0.0),
                    std::cmp::Ordering::Equal => (ERROR, own_bound),
                    std::cmp::Ordering::Greater => (ERROR, 0.0),
                };
                View::new(Affine2::translation(pan + error, 0.0), 640.0, 480.0).with_camera_bound(bound)
            })
        };
        let bad = BAD as usize - 1;
        let stated = run(0.0);
        let own = run(ERROR);
        assert!(stated[bad].0.vouches() && !stated[bad].1, "the error is claimed: {stated:?}");
        assert!(own.iter().all(|&(st, held, _)| !st.vouches() || held), "{own:?}");
        assert_eq!(own[bad].0, TrackStatus::Update, "still claimed: {own:?}");
        assert_eq!(stated[..bad], own[..bad], "the frames before are unchanged");
    }

    /// Once uncertain, the set no longer tells the target from a detector that drifted: the
    /// nearest candidate the memory vouches for restarts the track, though another lies nearer
    /// the prediction; with none vouched for, the nearest is used. While the set is vouched for,
    /// a vouched-for candidate outside it is not used at all.
    #[test]
    fn once_uncertain_the_nearest_verified_candidate_restarts_the_track() {
        let mut cfg = one_find();
        cfg.tracking.uncertain_after_misses = 3;
        let at = Vector2::new(130.0, 200.0);
        let mut fe = Script { verify_at: Some(at), ..Default::default() };
        let mut lc = started(&cfg, &mut fe, 100.0, 200.0);
        let v = view(640.0);
        let both = || vec![det(100.0, 200.0), det(at.x, at.y)];
        use TrackStatus::*;
        // 30 px off is outside the set (σ ≈ 3.4 px): the unverified near one is used.
        for want in [Update, Update, Uncertain] {
            let s = frame(&mut lc, &mut fe, &v, both());
            assert_eq!((s.status, s.accepted), (want, Some(det(100.0, 200.0))));
        }
        assert_eq!(fe.starts.len(), 1);
        fe.verify_at = Some(Vector2::new(-1.0, -1.0));
        let s = frame(&mut lc, &mut fe, &v, both());
        assert_eq!((s.status, s.accepted), (Uncertain, Some(det(100.0, 200.0))), "none vouched for: the nearest");
        fe.verify_at = Some(at);
        let s = frame(&mut lc, &mut fe, &v, both());
        assert_eq!((s.status, s.accepted), (Reset, Some(det(at.x, at.y))));
        assert_eq!(fe.starts.last(), Some(&(det(at.x, at.y).bbox, Reset)));
        let e = lc.estimates(Reset, &v).0.unwrap();
        assert!((e.centre_in_image - at).norm() < 1e-9);
        assert_eq!(frame(&mut lc, &mut fe, &v, vec![det(at.x, at.y)]).status, Update);
    }

    #[test]
    fn candidates_mostly_outside_the_frame_are_not_used() {
        let cfg = Config::default();
        let mut fe = Script { verify: true, ..Default::default() };
        let mut lc = started(&cfg, &mut fe, 630.0, 200.0);
        let v = view(640.0);
        // Half of a 20 px box beyond the right edge (visible 50% < min_visible_fraction 75%).
        let s = frame(&mut lc, &mut fe, &v, vec![det(640.0, 200.0)]);
        assert_eq!(s.status, TrackStatus::Coast);
        assert_eq!(s.accepted, None);
    }

    #[test]
    fn whole_frame_searches_run_every_reacquire_every_lost_frames_from_the_first() {
        let mut cfg = Config::default();
        cfg.tracking.reacquire_every = 3;
        let mut fe = Script::default();
        let mut lc = Lifecycle::new(&cfg, false, FPS).unwrap();
        let due: Vec<bool> = (0..7).map(|_| lc.reacquire_due()).collect();
        assert_eq!(due, [true, false, false, true, false, false, true]);
        // A start restarts the count: the next loss searches on its first frame.
        lc.start(&mut fe, &view(640.0), &BBox::from_centre(100.0, 100.0, W, H), TrackStatus::Init).unwrap();
        assert!(lc.reacquire_due());
        assert!(!lc.reacquire_due());
    }

    /// The memory's wider search while uncertain: due on the first uncertain frame, then every
    /// `reacquire_every`-th, never while the set is vouched for; a restart ends it.
    #[test]
    fn uncertain_searches_run_every_reacquire_every_uncertain_frames_from_the_first() {
        let mut cfg = one_find();
        cfg.tracking.reacquire_every = 2;
        cfg.tracking.uncertain_after_misses = 2;
        let mut fe = Script::default();
        let mut lc = started(&cfg, &mut fe, 100.0, 200.0);
        let v = view(640.0);
        let mut due = Vec::new();
        for _ in 0..6 {
            due.push(lc.uncertain_search_due());
            frame(&mut lc, &mut fe, &v, vec![det(100.0, 200.0)]);
        }
        // Two unverified frames make it uncertain: the search is due on the 3rd, 5th, …
        assert_eq!(due, [false, false, true, false, true, false]);
        fe.verify = true;
        assert_eq!(frame(&mut lc, &mut fe, &v, vec![det(100.0, 200.0)]).status, TrackStatus::Reset);
        assert!(!lc.uncertain_search_due());
    }

    #[test]
    fn a_start_after_the_first_is_a_reset_and_the_kalman_baseline_runs_beside() {
        let cfg = Config::default();
        let mut fe = Script { verify: true, ..Default::default() };
        let mut lc = Lifecycle::new(&cfg, true, FPS).unwrap();
        assert!(!lc.ever_started());
        let v = view(640.0);
        lc.start(&mut fe, &v, &BBox::from_centre(100.0, 100.0, W, H), TrackStatus::Init).unwrap();
        assert!(lc.ever_started());
        let s = frame(&mut lc, &mut fe, &v, vec![det(101.0, 100.0)]);
        let (ours, kalman) = lc.estimates(s.status, &v);
        assert!(ours.is_some() && kalman.is_some());
        // σ follows the box: sigma_px + sigma_rel × side.
        let f = &cfg.filter;
        assert_eq!(lc.sigma(), Vector2::new(f.sigma_px + f.sigma_rel * W, f.sigma_px + f.sigma_rel * H));
        // A detector box turned a quarter lies with its long side along y: σ swaps axes; turned
        // 45° both axes span (W + H)/√2.
        lc.set_box_angle(std::f64::consts::FRAC_PI_2);
        let want = Vector2::new(f.sigma_px + f.sigma_rel * H, f.sigma_px + f.sigma_rel * W);
        assert!((lc.sigma() - want).norm() < 1e-9, "{:?}", lc.sigma());
        lc.set_box_angle(std::f64::consts::FRAC_PI_4);
        let side = f.sigma_px + f.sigma_rel * (W + H) / 2f64.sqrt();
        assert!((lc.sigma() - Vector2::repeat(side)).norm() < 1e-9, "{:?}", lc.sigma());
    }
}
