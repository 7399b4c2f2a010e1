//! Run configuration: every bound and threshold, as TOML (`ellitrack config --print-default`).
//! Unknown keys are rejected; values are validated with messages that name the key.

use crate::filter::FilterKind;
use crate::geometry::{Homography, SumCriterion};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The default configuration, commented. A test checks that it parses to `Config::default()`.
pub const DEFAULT_TOML: &str = include_str!("default_config.toml");

/// The whole configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    pub filter: FilterConfig,
    pub detector: DetectorConfig,
    pub egomotion: EgoMotionConfig,
    pub tracking: TrackingConfig,
    pub overlay: OverlayConfig,
    pub output: OutputConfig,
    pub world: WorldConfig,
}

/// Motion model of the target in scene coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum MotionModel {
    /// [x, y, vx, vy], bounded acceleration.
    #[default]
    ConstantVelocity,
    /// [x, y, vx, vy, ax, ay], bounded jerk.
    ConstantAcceleration,
}

/// The estimator and the noise bounds it is guaranteed under.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FilterConfig {
    /// Which estimator drives the track: setmember, kalman or paper.
    pub kind: FilterKind,
    /// constant_velocity or constant_acceleration.
    pub model: MotionModel,
    /// Bound on the target's acceleration in scene px/s² (per axis), constant-velocity model.
    pub accel_bound_px_s2: f64,
    /// Bound on the target's jerk in scene px/s³ (per axis), constant-acceleration model.
    pub jerk_bound_px_s3: f64,
    /// Bound on the detector's centre error in px (per axis): the strip half-width σ.
    pub sigma_px: f64,
    /// Part of the detector's centre error that grows with the target: each axis's strip
    /// half-width is `sigma_px + sigma_rel ×` the box's side along it.
    pub sigma_rel: f64,
    /// Weight of the size doubt D in the strip half-width: a box on a part of a target D times
    /// its size is off the target's centre by up to |D − 1| × its side / 2, added × this weight
    /// (0 = off). D comes from the detector (the correlation filter's point flow).
    pub sigma_size_doubt: f64,
    /// Bound on the per-frame camera-motion (ego-motion) error in px, added to the process bound.
    pub ego_bound_px: f64,
    /// Bound on the target's speed in scene px/s when a track starts (initial set).
    pub init_speed_bound_px_s: f64,
    /// Bound on the target's acceleration in px/s² when a track starts (constant-acceleration).
    pub init_accel_bound_px_s2: f64,
    /// Weight criterion of the predict step: volume, trace or position.
    pub predict_criterion: SumCriterion,
    /// Weight criterion of the strip update: volume, trace or position.
    pub update_criterion: SumCriterion,
    /// The reported ellipse (CSV, overlay) after an update: the smaller of the recursion's
    /// position set and that of the position-area update of the same prediction and strips
    /// (both hold the state while the bounds hold; the recursion, and so the tracking, is
    /// unchanged). Set-membership filter only.
    pub tight_ellipse: bool,
    /// …for boxes whose short side is at least this (px): below it the point flow gives no size
    /// doubt, and a box on part of a small target is bounded by nothing but σ.
    pub tight_ellipse_min_side_px: f64,
    /// …and, after a verified update (the memory vouched for the detection), for boxes whose
    /// short side is at least this (px; the point flow's reach). An unverified update of a small
    /// box (a weak match: often a box on one end of a vehicle that grew) keeps the volume set.
    pub tight_ellipse_verified_min_side_px: f64,
    /// …cut by the update's two strips at once (the least-area ellipse of the pencil of that set
    /// and the box the strips make): the same premise, without the √2 that cutting by one strip
    /// after the other loses. Off by default: it draws the set without the slack that has held
    /// the truth where a strip did not (a box on one end of a car that grew).
    pub tight_ellipse_joint_cut: bool,
    /// …only while the size doubt D (the point flow's growth against the box's since the last
    /// strong match) is within this of 1: a box whose size is in doubt may sit on one end of
    /// its target, where the strips need not hold the true centre.
    pub tight_ellipse_joint_max_doubt: f64,
}

impl Default for FilterConfig {
    fn default() -> Self {
        Self {
            kind: FilterKind::SetMembership,
            model: MotionModel::ConstantVelocity,
            accel_bound_px_s2: 400.0,
            jerk_bound_px_s3: 4000.0,
            sigma_px: 1.0,
            sigma_rel: 0.12,
            sigma_size_doubt: 1.0,
            ego_bound_px: 0.5,
            init_speed_bound_px_s: 400.0,
            init_accel_bound_px_s2: 400.0,
            predict_criterion: SumCriterion::Volume,
            update_criterion: SumCriterion::Volume,
            tight_ellipse: true,
            tight_ellipse_min_side_px: 16.0,
            tight_ellipse_verified_min_side_px: 8.0,
            tight_ellipse_joint_cut: false,
            tight_ellipse_joint_max_doubt: 0.0,
        }
    }
}

/// Which detector runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum DetectorKind {
    /// Appearance while locked, motion to acquire.
    #[default]
    Auto,
    /// Moving blobs on ego-motion-compensated frame differences.
    Motion,
    /// The appearance model (`appearance_model`: correlation filter or NCC template) in the
    /// gated window.
    Appearance,
    /// HSV colour range.
    Color,
}

impl DetectorKind {
    pub const ALL: [DetectorKind; 4] =
        [DetectorKind::Auto, DetectorKind::Motion, DetectorKind::Appearance, DetectorKind::Color];

    /// The name in the configuration and on the command line.
    pub fn name(&self) -> &'static str {
        match self {
            DetectorKind::Auto => "auto",
            DetectorKind::Motion => "motion",
            DetectorKind::Appearance => "appearance",
            DetectorKind::Color => "color",
        }
    }

    /// One line on what it does.
    pub fn help(&self) -> &'static str {
        match self {
            DetectorKind::Auto => "Appearance while locked, motion to acquire",
            DetectorKind::Motion => "Moving blobs on ego-motion-compensated frame differences",
            DetectorKind::Appearance => "The appearance model (`appearance_model`) in the gated window",
            DetectorKind::Color => "HSV colour range",
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DetectorConfig {
    /// auto, motion, appearance or color.
    pub kind: DetectorKind,
    /// Lowest normalised cross-correlation accepted as a detection (−1…1).
    pub min_score: f64,
    /// Extra pixels searched beyond the gated window, so a peak on the gate's edge is seen as
    /// such (and rejected) rather than clipped.
    pub search_margin_px: f64,
    /// Relative template scales tried every frame (1.0 = the current size).
    pub scales: Vec<f64>,
    /// Blend rate of the template towards the matched patch, per accepted frame.
    pub template_update_rate: f64,
    /// Lowest score at which the template is updated.
    pub template_update_min_score: f64,
    /// Lowest score at which a lost target is re-acquired by a whole-frame template search, and
    /// at which the memory's own match in the gate is a candidate while unverified (both with the
    /// first frame's colours).
    pub reacquire_min_score: f64,
    /// Smoothing of the box size towards the best scale (0 = never change, 1 = jump).
    pub scale_smoothing: f64,
    /// Search the other scales every this many frames (1 = every frame); the current scale is
    /// matched every frame.
    pub scale_search_every: u32,
    /// A gate larger than this many times the box's area (after coasting) needs
    /// `reacquire_min_score` instead of `min_score`: a wide search must be sure.
    pub wide_gate_area_ratio: f64,
    /// Grey-level difference that counts as motion, 0–255.
    pub motion_threshold: f64,
    /// Smallest moving blob in px².
    pub motion_min_area_px: f64,
    /// Frames a moving blob must persist, near the same place, before a track starts on it.
    pub acquire_frames: u32,
    /// HSV lower bound for the color detector (H 0–180, S and V 0–255).
    pub color_hsv_low: [f64; 3],
    /// HSV upper bound for the color detector.
    pub color_hsv_high: [f64; 3],
    /// What the appearance detector runs in the gated window: a correlation filter ("dcf") or
    /// the grey template ("ncc"). A lost target is always searched for with the template.
    pub appearance_model: AppearanceModel,
    /// Context around the target the filter sees, per side, in target sizes.
    pub dcf_padding: f64,
    /// Long side of the filter's model grid, px (its cost per frame), and its largest value for
    /// large targets (the grid grows so that one model px is at most 5 image px).
    pub dcf_window_px: u32,
    pub dcf_window_max_px: u32,
    /// Gradient-orientation channels (0 = grey only).
    pub dcf_orientations: u32,
    /// Blend rate of the filter towards each confident frame.
    pub dcf_learning_rate: f64,
    /// Lowest peak-to-sidelobe ratio accepted as a detection.
    pub dcf_min_psr: f64,
    /// Lowest peak-to-sidelobe ratio at which the filter learns (and needed after coasting,
    /// when the gate is wide).
    pub dcf_update_min_psr: f64,
    /// Samples of the scale filter (odd; 1 = fixed size) and the scale ratio between them.
    pub dcf_scales: u32,
    pub dcf_scale_step: f64,
    /// The scale filter runs every this many frames (1 = every frame).
    pub dcf_scale_every: u32,
    /// Samples of the aspect filter (odd; 1 = the seed's aspect kept) and the ratio of
    /// width-to-height ratios between them; it runs with the scale filter, at the size found.
    pub dcf_aspects: u32,
    pub dcf_aspect_step: f64,
    /// The correlation filter turns its window with the camera's roll once the roll summed over
    /// its memory (1 / `dcf_learning_rate` frames) reaches this many degrees: a sustained roll
    /// its learning cannot absorb (0: every measured roll; above 360: never).
    pub dcf_follow_roll_deg: f64,
    /// A target whose geometric-mean side √(w·h) is below this many px gets the small-target
    /// model: a window covering at least `dcf_small_window_px` image px, a filter constrained to
    /// the target's box, grey and colour channels weighted up (0 = never).
    pub dcf_small_target_px: f64,
    /// Geometric-mean side of the small-target model's window, image px.
    pub dcf_small_window_px: f64,
    /// How far a detection the memory did not verify may change the box's size: `flow` (the
    /// scale filter's estimate kept within the point flow's measured growth of the box, ± its
    /// noise; held where the flow measures nothing) or `free` (the estimate as it is).
    pub dcf_unverified_scale: UnverifiedScale,
}

/// How far an unverified detection moves the correlation filter's size.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum UnverifiedScale {
    /// Within the point flow's measured growth of the box (± its noise); held without one.
    #[default]
    Flow,
    /// The scale filter's estimate as it is (as on verified frames).
    Free,
}

/// The appearance detector's model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum AppearanceModel {
    /// Discriminative correlation filter on gradient-orientation features, with scale search.
    #[default]
    Dcf,
    /// Normalised cross-correlation of a grey template.
    Ncc,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        Self {
            kind: DetectorKind::Auto,
            min_score: 0.4,
            search_margin_px: 6.0,
            scales: vec![0.97, 1.0, 1.03],
            template_update_rate: 0.03,
            template_update_min_score: 0.85,
            reacquire_min_score: 0.8,
            scale_smoothing: 0.15,
            scale_search_every: 2,
            wide_gate_area_ratio: 6.0,
            motion_threshold: 30.0,
            motion_min_area_px: 80.0,
            acquire_frames: 3,
            color_hsv_low: [15.0, 100.0, 100.0],
            color_hsv_high: [35.0, 255.0, 255.0],
            appearance_model: AppearanceModel::Dcf,
            dcf_padding: 1.0,
            dcf_window_px: 64,
            dcf_window_max_px: 128,
            dcf_orientations: 6,
            dcf_learning_rate: 0.02,
            dcf_min_psr: 5.0,
            dcf_update_min_psr: 8.0,
            dcf_scales: 17,
            dcf_scale_step: 1.02,
            dcf_scale_every: 1,
            dcf_aspects: 1,
            dcf_aspect_step: 1.05,
            dcf_follow_roll_deg: 7.5,
            dcf_small_target_px: 15.0,
            dcf_small_window_px: 64.0,
            dcf_unverified_scale: UnverifiedScale::Flow,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EgoMotionConfig {
    /// Estimate camera motion; off means a static camera (scene = image).
    pub enabled: bool,
    /// Frames wider than this are shrunk (by powers of two) before the motion is estimated.
    pub max_width_px: u32,
    /// Lowest phase-correlation peak response trusted; below it the previous motion is reused.
    pub min_response: f64,
    /// Pixels around the target's gated region left out of the estimate.
    pub target_margin_px: f64,
    /// Background patches matched at full resolution to refine the coarse shift (0 = coarse only).
    pub refine_patches: u32,
    /// How far from the coarse shift the fine stage searches, px.
    pub refine_radius_px: f64,
    /// Lowest NCC score of a background patch that counts in the fine stage.
    pub min_patch_score: f64,
    /// Patches the camera's roll is fitted to on a frame whose short side is `roll_reference_px`
    /// or more: the translation's `refine_patches` and the next ones out, this many in all (at
    /// most `refine_patches` = the translation's alone).
    pub roll_patches: u32,
    /// Short side of the frame (px) below which the roll is fitted to more patches: a turn moves
    /// a patch in proportion to its distance from the turn's centre, so the roll's standard error
    /// from n patches a frame's side apart goes as 1 / (side·√n), and n grows as the side's
    /// inverse square (`roll_patches` × (this ÷ short side)²) to keep it. 0 = off.
    pub roll_reference_px: u32,
    /// The most patches the roll is fitted to on a small frame (the cost of a match each).
    pub roll_patches_max: u32,
    /// The fine stage's own bound on its error at the target: how far its shift is from the
    /// similarity fitted to all its patches, evaluated at the target, plus this many standard
    /// errors of that value. The process bound takes the larger of it and `filter.ego_bound_px`
    /// on each frame. 0 = off (the stated bound alone, the release before).
    pub bound_sigmas: f64,
}

impl Default for EgoMotionConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            max_width_px: 160,
            min_response: 0.03,
            target_margin_px: 12.0,
            refine_patches: 12,
            refine_radius_px: 3.0,
            min_patch_score: 0.6,
            roll_patches: 12,
            roll_reference_px: 480,
            roll_patches_max: 48,
            bound_sigmas: 3.0,
        }
    }
}

/// What an unverified detection the memory disputes does (`tracking.disputed`), and one the
/// colour check vetoes (`tracking.colour_vetoed`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Disputed {
    /// Used and vouched for as any unverified detection (the release before).
    Update,
    /// Used, but the set is not vouched for (`uncertain`) until verified detections update it
    /// again (`withhold_verified_frames` in a row): the set may have followed the detector off
    /// the target, and only the memory's agreement says it did not. The premise's own count
    /// (`uncertain_after_misses`) goes on as before, and no restart is needed.
    #[default]
    Withhold,
    /// The set is given up: `uncertain` until a restart (`reset`).
    GiveUp,
}

/// What a position set too large to mean anything (past `tracking.lost_area_ratio`) becomes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum TooLargeSet {
    /// `uncertain` until a restart: nothing is claimed, the detector keeps following (the box
    /// and set are still reported), and only a detection the anchor or the verified-frames
    /// template scores at `detector.reacquire_min_score` or more, with the first frame's colours,
    /// restarts the track (`reset`) — the bar of a whole-frame re-acquisition, since the set no
    /// longer tells the target from a look-alike.
    #[default]
    Uncertain,
    /// `lost`: no box or set until a whole-frame re-acquisition.
    Lost,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackingConfig {
    /// Consecutive outliers after which the track is re-initialised on the detection (`reset`).
    pub reset_after_outliers: u32,
    /// Consecutive frames without an accepted detection after which the track is `lost`.
    pub lost_after_misses: u32,
    /// A position set whose area exceeds this multiple of the box area no longer means anything
    /// (`too_large_set` says what follows).
    pub lost_area_ratio: f64,
    /// What a set past `lost_area_ratio` becomes: `uncertain` (nothing claimed; the detector
    /// keeps following, and the track restarts only on a match as strong as a whole-frame
    /// re-acquisition) or `lost` (no box until a whole-frame re-acquisition).
    pub too_large_set: TooLargeSet,
    /// While lost, the whole-frame re-acquisition search runs every this many frames.
    pub reacquire_every: u32,
    /// A lost track restarts on a whole-frame find only once this many searches in a row found
    /// it, each within a box of the one before (1: on the first find). Out of sight, the best
    /// match anywhere can be a patch of road that scores as well once.
    pub reacquire_finds: u32,
    /// The whole-frame search after a loss also matches the learning template at these
    /// multiples of the size lost at (out of sight, a vehicle grows or shrinks); its find is
    /// held to the same bars (empty: the template's own scales only).
    pub reacquire_scales: Vec<f64>,
    /// A restart (`reset`) on a detection needs the first frame's template to match there
    /// better, by `verify_margin`, than anywhere else in the window the target could be in (the
    /// gate widened by the box while the set is vouched for; the whole frame once it is not:
    /// `uncertain`, or after a loss), a box or more away: not a coin
    /// toss between look-alikes.
    pub restart_unique: bool,
    /// With `restart_unique`, a restart's rival is asked of the template that vouches for it:
    /// where the anchor scores the detection below `verify_min_score` (the target has turned or
    /// changed since the first frame), only a place it matches at `detector.reacquire_min_score`
    /// or more is its rival, and the learning template is asked as the anchor is (a place a box
    /// or more away within `verify_margin` of its score at the detection, with colours the
    /// target could have). false: the anchor alone, always.
    pub restart_rival_vouching: bool,
    /// While `uncertain` (the set not given up for its size), a restart needs its detection
    /// consistent with the set (its strip meets the predicted set, as an update's must). Off by
    /// default: a set that followed a drifted detector (parked on a pole) would then keep the
    /// target from restarting it (docs/aerial-record.md, "A restart inside the unvouched set, an option").
    pub restart_within_set: bool,
    /// A restart while uncertain needs this many frames in a row whose chosen detection would
    /// restart the track (verified, with the first frame's colours, clear of the edge, no rival),
    /// each within a box of the one before in the scene (1: on the first). A look-alike that
    /// wins one frame's search between rivals found on the frames around it (S1301 at CRF 38)
    /// rarely wins the next one too; the target, found, is found again where it went.
    pub restart_finds: u32,
    /// A place the anchor (or, after a loss, the learning template's whole-frame search) matches
    /// as well as a restart's detection is no rival when its colours lie farther than this from
    /// the first frame's (Bhattacharyya, 0…1; 1: colours never rule a rival out).
    pub rival_max_colour_distance: f64,
    /// A detection whose box has less than this share of its area inside the frame is not used
    /// (the target is leaving the view; its centre error is no longer bounded by σ).
    pub min_visible_fraction: f64,
    /// The premise monitor (DESIGN.md §4): a detection is used only when the long-term memory
    /// (the first frame's template and one that learns only from verified frames) finds the
    /// target near it: its best NCC score there is at least this (−1…1)…
    pub verify_min_score: f64,
    /// …and its peak lies within this many σ of the detection's centre on both axes, or scores
    /// at most `verify_margin` above the detection.
    pub verify_agree_sigmas: f64,
    pub verify_margin: f64,
    /// How far around the detection the memory is searched, in σ per axis.
    pub verify_search_sigmas: f64,
    /// A detection the memory does not vouch for updates the set with its bound widened by this
    /// factor (the correlation filter still adapts to it; the memory does not learn).
    pub unverified_sigma_factor: f64,
    /// What an unverified detection the memory disputes does: the memory's peak scores
    /// `verify_margin` or more above the detection and lies outside the strip the update uses,
    /// so one of the two is off the target and the strip holds only the detector's side.
    pub disputed: Disputed,
    /// The σ a detection supports (DESIGN.md §4): σ as it is when the memory's NCC score at the
    /// detection is at least `verify_full_score`, widened linearly with a lower score to
    /// `weak_sigma_factor` × σ at `verify_min_score` (and below, for an unverified detection).
    /// A weak match is a part of the target, or the target half turned: its centre error runs
    /// past σ far more often (measured on the aerial clips: 1% of detections scoring 0.9 or
    /// more, 8% at 0.8–0.9, 21% at 0.7–0.8, 52% at 0.5–0.6). 1 turns the widening off.
    pub verify_full_score: f64,
    pub weak_sigma_factor: f64,
    /// A verified weak match whose box the target's colours place at its own size keeps σ: a
    /// clear colour extent centred within σ of the detection, each side within 2σ of the
    /// tracked box's ([`crate::track::premise::extent_fits_box`]). The widening is for a box on
    /// a part of its target, and such an extent says the box holds the whole of it. false: the
    /// widening as the score alone calls for.
    pub weak_waived_by_extent: bool,
    /// The widening across the target's travel: a weak match is a part of a vehicle, and a
    /// vehicle is long along its travel, so its centre error runs along it. On the aerial
    /// stand-ins' weakly matched updates (the set moving half a pixel a frame or more) the error
    /// was past the widened σ on 11% of them along an image axis, and on 1% across the travel
    /// at half the widening. While the set moves at least `across_track_min_speed_px` a frame,
    /// the drawn set (`filter.tight_ellipse`) is also cut by a strip across the travel, as wide
    /// as the σ box across it × (1 + `across_track_share` × (the widening − 1)) plus the size
    /// doubt's, holding every other place the strips hold (the colour extent's, the anchor's),
    /// then by strips along and across in turn, the one along as long as the set reached along
    /// the travel (its slack there kept). The recursion is not cut: the track is the same.
    /// 1 (or a speed of 0) turns the cut off.
    pub across_track_share: f64,
    pub across_track_min_speed_px: f64,
    /// Consecutive frames without a verified detection after which the set is no longer vouched
    /// for (status `uncertain`) and the track re-acquires on the next verified detection.
    pub uncertain_after_misses: u32,
    /// The colour check (a failure mode of its own: the first frame's hue × saturation
    /// histogram, which never learns): a detection box, or a whole-frame re-acquisition, whose
    /// Bhattacharyya distance (0…1) from it exceeds this is not verified (1: no check).
    pub verify_max_colour_distance: f64,
    /// A tracked detection past `verify_max_colour_distance` still has the first frame's colours
    /// when its box is nearer them, by this margin or more, than each of the eight boxes beside
    /// it (shifted by its own sides, at every 45°); 1 = never (the bar alone). Not for a
    /// whole-frame re-acquisition, which keeps to the bar.
    pub colour_beside_margin: f64,
    /// A detection the colour check vetoes (known colours farther than
    /// `verify_max_colour_distance`) is a miss: no update (the set coasts and stays guaranteed),
    /// the detector does not learn from it, and it counts towards `uncertain`.
    pub colour_veto_coasts: bool,
    /// When `colour_veto_coasts` is off, a vetoed detection updates the set with σ × this (≥ 1),
    /// or × the widening its match's score calls for (`weak_sigma_factor`) when that is larger.
    pub colour_veto_sigma_factor: f64,
    /// What the claim does when a detection the colour check vetoes updates the set (with
    /// `colour_veto_coasts` off): the colours are evidence of being off the vehicle, so the
    /// update may have followed the detector off it. `withhold` (the default): the set is not
    /// vouched for (`uncertain`) until verified detections update it again
    /// (`withhold_verified_frames` in a row); `update`: vouched for as any unverified detection
    /// (the release before); `give_up`: until a restart.
    pub colour_vetoed: Disputed,
    /// What the claim does on a frame whose camera motion only the coarse stage measured, or
    /// neither ([`crate::geometry::MotionStage`]): the set's bound holds the camera motion's
    /// error to `filter.ego_bound_px`, and only the fine stage's estimate is held to it.
    /// `withhold` (the default): the set is not vouched for (`uncertain`) from that frame until
    /// verified detections update it again (`withhold_verified_frames` in a row); `update`:
    /// vouched for as any other frame (the release before); `give_up`: until a restart. A
    /// restart on such a frame starts the set in its own frame's coordinates and is vouched for.
    pub unmeasured_camera: Disputed,
    /// A withheld claim (`disputed`, `colour_vetoed` or `unmeasured_camera` = "withhold")
    /// resumes once this many verified detections in a row have updated the set (at least 1:
    /// the first).
    pub withhold_verified_frames: u32,
    /// The colour extent (vision::extent): when the target's colours clearly fill a box around
    /// the detection, the update uses the smallest strip holding both the detection ± σ and the
    /// extent's centre ± σ of its sides (premise::hull).
    pub extent_check: bool,
    /// The anchor disputes a detection the learning template vouched for when its peak scores
    /// `anchor_dispute_min_score` or more, `anchor_dispute_margin` or more above its score at
    /// the detection, and lies beyond `verify_agree_sigmas`·σ: the update's strip then also
    /// holds the anchor's peak ± σ where the set allows it, and the learning template learns at
    /// its own peak (premise::anchor_disputes). NCC scores differ by at most 2, so a margin above
    /// 2 (say 3) never disputes.
    pub anchor_dispute_min_score: f64,
    pub anchor_dispute_margin: f64,
    /// A clear extent larger than the tracked box says the box may be on a part of the target:
    /// its sides' excess widens the bound (as the size doubt does) on up to this many following
    /// detections without a clear extent, until a strong match (0: only on the extent's own frame).
    pub extent_hold_frames: u32,
    /// The anchor (the first frame's template) turns in the image plane in steps of this many
    /// degrees (0: never; else a divisor of 360 from 5 on): it follows a target that turns, or a
    /// camera that rolls, as it follows the tracked size, without learning appearance.
    pub anchor_turn_step_deg: f64,
    /// Every this many verified frames, the anchor turns to a neighbouring pose that matches the
    /// detection clearly better.
    pub anchor_turn_every: u32,
    /// While uncertain, every `reacquire_every` frames the anchor in every pose at these
    /// multiples of the tracked size is searched around the set (the gate widened by the box);
    /// a match of at least `detector.reacquire_min_score` with the first frame's colours is a
    /// candidate, which the turned anchor then vouches for (empty: no search).
    pub uncertain_search_scales: Vec<f64>,
    /// Motion on the camera-compensated frames, evidence with a failure mode of its own: a
    /// detector that slid off a moving vehicle onto the road sits on background that moves as
    /// the camera does. The previous frame is moved onto this one by the camera motion and
    /// their difference averaged over boxes of the detection's size (vision::moving); the
    /// motion disputes the detection when the largest average within a box and a half of it
    /// lies within a box of it and beyond `verify_agree_sigmas`·σ on an axis, is at least
    /// `motion_dispute_min_ratio` times the window's median difference (something moves), and
    /// the detection's own is at most `motion_dispute_max_share` of it. The claim is then withheld (`motion_disputed`); the
    /// detection is used as the other checks decide, so the track does not change. 0: never
    /// measured.
    pub motion_dispute_min_ratio: f64,
    pub motion_dispute_max_share: f64,
    /// What the claim does when a detection the motion disputes updates the set: as
    /// `colour_vetoed`.
    pub motion_disputed: Disputed,
}

impl Default for TrackingConfig {
    fn default() -> Self {
        Self {
            reset_after_outliers: 2,
            lost_after_misses: 60,
            lost_area_ratio: 25.0,
            too_large_set: TooLargeSet::Uncertain,
            reacquire_every: 3,
            reacquire_finds: 2,
            reacquire_scales: vec![0.8, 1.25],
            restart_unique: true,
            restart_rival_vouching: true,
            restart_within_set: false,
            restart_finds: 2,
            rival_max_colour_distance: 0.85,
            min_visible_fraction: 0.75,
            verify_min_score: 0.5,
            verify_agree_sigmas: 1.0,
            verify_margin: 0.1,
            verify_search_sigmas: 3.0,
            unverified_sigma_factor: 1.0,
            disputed: Disputed::Withhold,
            verify_full_score: 0.85,
            weak_sigma_factor: 3.0,
            weak_waived_by_extent: true,
            across_track_share: 0.5,
            across_track_min_speed_px: 0.5,
            uncertain_after_misses: 10,
            verify_max_colour_distance: 0.5,
            colour_beside_margin: 0.05,
            colour_veto_coasts: false,
            colour_veto_sigma_factor: 1.0,
            colour_vetoed: Disputed::Withhold,
            unmeasured_camera: Disputed::Withhold,
            withhold_verified_frames: 2,
            extent_check: true,
            anchor_dispute_min_score: 0.4,
            anchor_dispute_margin: 0.2,
            extent_hold_frames: 3,
            anchor_turn_step_deg: 15.0,
            anchor_turn_every: 3,
            uncertain_search_scales: vec![0.8, 1.0, 1.25],
            motion_dispute_min_ratio: 3.0,
            motion_dispute_max_share: 0.5,
            motion_disputed: Disputed::Withhold,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OverlayConfig {
    /// Past centres drawn as a trail.
    pub trail_length: usize,
    /// Draw the heads-up text.
    pub hud: bool,
    /// Draw the predicted (pre-update) ellipse.
    pub show_prediction: bool,
    /// Draw the accepted detection's box.
    pub show_detection: bool,
}

impl Default for OverlayConfig {
    fn default() -> Self {
        Self { trail_length: 30, hud: true, show_prediction: true, show_detection: true }
    }
}

/// Who encodes an H.264 clip (`.mp4`, `.m4v`, `.mov`, `.mkv`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ClipEncoder {
    /// `ffmpeg` when it is on the PATH with libx264, else OpenCV's writer (said once).
    #[default]
    Auto,
    /// The `ffmpeg` program, fed raw frames over a pipe, at `h264_preset` and `h264_crf`; a
    /// run fails when it is missing.
    Ffmpeg,
    /// OpenCV's own writer: x264 at its fixed settings (preset medium, CRF 23).
    Opencv,
}

/// x264's speed/size presets, fastest first.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum H264Preset {
    #[default]
    Ultrafast,
    Superfast,
    Veryfast,
    Faster,
    Fast,
    Medium,
    Slow,
    Slower,
    Veryslow,
}

impl H264Preset {
    pub const ALL: [H264Preset; 9] = [
        H264Preset::Ultrafast,
        H264Preset::Superfast,
        H264Preset::Veryfast,
        H264Preset::Faster,
        H264Preset::Fast,
        H264Preset::Medium,
        H264Preset::Slow,
        H264Preset::Slower,
        H264Preset::Veryslow,
    ];

    /// The name x264 and ffmpeg use.
    pub fn name(self) -> &'static str {
        match self {
            H264Preset::Ultrafast => "ultrafast",
            H264Preset::Superfast => "superfast",
            H264Preset::Veryfast => "veryfast",
            H264Preset::Faster => "faster",
            H264Preset::Fast => "fast",
            H264Preset::Medium => "medium",
            H264Preset::Slow => "slow",
            H264Preset::Slower => "slower",
            H264Preset::Veryslow => "veryslow",
        }
    }
}

impl std::str::FromStr for H264Preset {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL.into_iter().find(|p| p.name() == s).ok_or_else(|| format!("unknown x264 preset {s:?}"))
    }
}

/// How the annotated clip is encoded. `.avi` is always MJPG through OpenCV's writer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputConfig {
    /// auto, ffmpeg or opencv (see [`ClipEncoder`]).
    pub encoder: ClipEncoder,
    /// x264 preset of the ffmpeg encoder: the speed/size choice.
    pub h264_preset: H264Preset,
    /// x264 constant rate factor of the ffmpeg encoder, 0–51: lower is better and larger.
    pub h264_crf: u32,
    /// The ffmpeg program: a name looked up on the PATH, or a path.
    pub ffmpeg_program: String,
    /// The CSV's look-ahead columns: where the target can be this many seconds after each frame
    /// (a pan loop's latency; `Tracker::lookahead`); 0: none.
    pub lookahead_s: f64,
}

impl Default for OutputConfig {
    fn default() -> Self {
        Self {
            encoder: ClipEncoder::Auto,
            h264_preset: H264Preset::Ultrafast,
            h264_crf: 23,
            ffmpeg_program: "ffmpeg".into(),
            lookahead_s: 0.0,
        }
    }
}

/// Metres on the ground plane (DESIGN.md §2, the *world* space), through a homography from the
/// scene's pixels (the first frame's image pixels; with a fixed camera, every frame's).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct WorldConfig {
    /// The 3 × 3 homography, nine numbers row by row (empty: no world coordinates).
    pub homography: Vec<f64>,
}

impl WorldConfig {
    /// The homography, when one is configured (valid after [`Config::validate`]).
    pub fn map(&self) -> Option<Homography> {
        Homography::from_row_major(&self.homography)
    }

    /// Empty, or nine finite numbers of an invertible matrix.
    fn check(&self, c: &Check<'_>) -> Result<(), ConfigError> {
        if self.homography.is_empty() || self.map().is_some() {
            return Ok(());
        }
        let why = if self.homography.len() != 9 {
            format!("must be nine numbers (a 3 × 3 matrix, row by row) or empty, got {}", self.homography.len())
        } else if !self.homography.iter().all(|v| v.is_finite()) {
            "must be finite numbers".to_string()
        } else {
            "must be an invertible matrix (this one flattens the plane onto a line)".to_string()
        };
        Err(c.bad("world.homography", why))
    }
}

/// A configuration problem, naming the file or the key.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read config {path}")]
    Read { path: String, source: std::io::Error },
    #[error("config {path}: {message}")]
    Parse { path: String, message: String },
    #[error("config {path}: {key} {message}")]
    Invalid { path: String, key: &'static str, message: String },
}

impl Config {
    /// Reads and validates a TOML file; missing keys take their defaults.
    pub fn load(path: &Path) -> Result<Config, ConfigError> {
        let p = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read { path: p.clone(), source })?;
        Self::from_toml(&text, &p)
    }

    /// Parses and validates TOML text; `origin` names it in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Config, ConfigError> {
        let cfg: Config = toml::from_str(text).map_err(|e| ConfigError::Parse {
            path: origin.to_string(),
            message: e.message().to_string()
                + &e.span()
                    .map(|s| {
                        let line = text[..s.start.min(text.len())].lines().count().max(1);
                        format!(" (line {line})")
                    })
                    .unwrap_or_default(),
        })?;
        cfg.validate(origin)?;
        Ok(cfg)
    }

    /// The default configuration as commented TOML (`config --print-default`).
    pub fn default_toml() -> &'static str {
        DEFAULT_TOML
    }

    /// Checks every section's values; the first bad one is the error, naming its key.
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let c = Check { origin };
        self.filter.check(&c)?;
        self.detector.check(&c)?;
        self.egomotion.check(&c)?;
        self.output.check(&c)?;
        self.world.check(&c)?;
        self.tracking.check(&c)
    }
}

/// Value checks that name `origin` and the key in their errors.
struct Check<'a> {
    origin: &'a str,
}

impl Check<'_> {
    /// The error for a bad value of `key`.
    fn bad(&self, key: &'static str, message: String) -> ConfigError {
        ConfigError::Invalid { path: self.origin.to_string(), key, message }
    }

    /// `v` must be finite and above zero.
    fn positive(&self, key: &'static str, v: f64) -> Result<(), ConfigError> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(self.bad(key, format!("must be a positive number, got {v}")))
        }
    }

    /// `v` must be finite and zero or above.
    fn non_negative(&self, key: &'static str, v: f64) -> Result<(), ConfigError> {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(self.bad(key, format!("must be zero or positive, got {v}")))
        }
    }

    /// `v` must be finite and in `lo..=hi`; `range` is how the message shows the interval.
    fn within(&self, key: &'static str, v: f64, lo: f64, hi: f64, range: &str) -> Result<(), ConfigError> {
        if v.is_finite() && (lo..=hi).contains(&v) {
            Ok(())
        } else {
            Err(self.bad(key, format!("must be in {range}, got {v}")))
        }
    }

    /// A count or period that must not be zero.
    fn at_least_one(&self, key: &'static str, n: u32) -> Result<(), ConfigError> {
        if n == 0 {
            Err(self.bad(key, "must be at least 1".into()))
        } else {
            Ok(())
        }
    }
}

impl FilterConfig {
    /// The noise bounds are positive (the ego-motion bound may be zero), `sigma_rel` a share.
    fn check(&self, c: &Check<'_>) -> Result<(), ConfigError> {
        c.positive("filter.accel_bound_px_s2", self.accel_bound_px_s2)?;
        c.positive("filter.jerk_bound_px_s3", self.jerk_bound_px_s3)?;
        c.positive("filter.sigma_px", self.sigma_px)?;
        c.within("filter.sigma_rel", self.sigma_rel, 0.0, 1.0, "0…1")?;
        c.within("filter.sigma_size_doubt", self.sigma_size_doubt, 0.0, 1.0, "0…1")?;
        c.non_negative("filter.ego_bound_px", self.ego_bound_px)?;
        c.positive("filter.init_speed_bound_px_s", self.init_speed_bound_px_s)?;
        c.positive("filter.init_accel_bound_px_s2", self.init_accel_bound_px_s2)?;
        c.non_negative("filter.tight_ellipse_min_side_px", self.tight_ellipse_min_side_px)?;
        c.non_negative("filter.tight_ellipse_verified_min_side_px", self.tight_ellipse_verified_min_side_px)?;
        c.non_negative("filter.tight_ellipse_joint_max_doubt", self.tight_ellipse_joint_max_doubt)
    }
}

impl DetectorConfig {
    /// Scores in −1…1, rates in 0…1, the correlation filter's grid and scales within reach.
    fn check(&self, c: &Check<'_>) -> Result<(), ConfigError> {
        c.within("detector.min_score", self.min_score, -1.0, 1.0, "-1…1")?;
        c.within("detector.template_update_min_score", self.template_update_min_score, -1.0, 1.0, "-1…1")?;
        c.within("detector.reacquire_min_score", self.reacquire_min_score, -1.0, 1.0, "-1…1")?;
        c.non_negative("detector.search_margin_px", self.search_margin_px)?;
        c.positive("detector.wide_gate_area_ratio", self.wide_gate_area_ratio)?;
        if self.scales.is_empty() || self.scales.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(c.bad("detector.scales", "must be a non-empty list of positive numbers".into()));
        }
        c.within("detector.template_update_rate", self.template_update_rate, 0.0, 1.0, "0…1")?;
        c.within("detector.scale_smoothing", self.scale_smoothing, 0.0, 1.0, "0…1")?;
        c.positive("detector.motion_threshold", self.motion_threshold)?;
        c.positive("detector.motion_min_area_px", self.motion_min_area_px)?;
        c.at_least_one("detector.scale_search_every", self.scale_search_every)?;
        self.check_dcf(c)?;
        c.at_least_one("detector.acquire_frames", self.acquire_frames)
    }

    /// The correlation filter's padding, grid, channels, rates and scale samples.
    fn check_dcf(&self, c: &Check<'_>) -> Result<(), ConfigError> {
        c.positive("detector.dcf_padding", self.dcf_padding)?;
        if !(16..=512).contains(&self.dcf_window_px) {
            return Err(c.bad("detector.dcf_window_px", format!("must be in 16…512, got {}", self.dcf_window_px)));
        }
        if !(16..=512).contains(&self.dcf_window_max_px) || self.dcf_window_max_px < self.dcf_window_px {
            return Err(c.bad(
                "detector.dcf_window_max_px",
                format!("must be in dcf_window_px…512, got {}", self.dcf_window_max_px),
            ));
        }
        if self.dcf_orientations > 18 {
            return Err(
                c.bad("detector.dcf_orientations", format!("must be at most 18, got {}", self.dcf_orientations))
            );
        }
        c.within("detector.dcf_learning_rate", self.dcf_learning_rate, 0.0, 1.0, "0…1")?;
        c.non_negative("detector.dcf_min_psr", self.dcf_min_psr)?;
        c.non_negative("detector.dcf_update_min_psr", self.dcf_update_min_psr)?;
        if self.dcf_scales == 0 || self.dcf_scales > 65 {
            return Err(c.bad("detector.dcf_scales", format!("must be in 1…65, got {}", self.dcf_scales)));
        }
        c.within("detector.dcf_scale_step", self.dcf_scale_step, 1.0, 1.5, "1…1.5")?;
        if self.dcf_aspects == 0 || self.dcf_aspects > 65 {
            return Err(c.bad("detector.dcf_aspects", format!("must be in 1…65, got {}", self.dcf_aspects)));
        }
        c.within("detector.dcf_aspect_step", self.dcf_aspect_step, 1.0, 1.5, "1…1.5")?;
        c.non_negative("detector.dcf_small_target_px", self.dcf_small_target_px)?;
        c.within("detector.dcf_small_window_px", self.dcf_small_window_px, 16.0, 512.0, "16…512")?;
        c.non_negative("detector.dcf_follow_roll_deg", self.dcf_follow_roll_deg)?;
        c.at_least_one("detector.dcf_scale_every", self.dcf_scale_every)
    }
}

impl EgoMotionConfig {
    /// Thresholds and radii in range, a working width the phase correlation can use.
    fn check(&self, c: &Check<'_>) -> Result<(), ConfigError> {
        c.positive("egomotion.min_response", self.min_response.max(1e-300))?;
        c.non_negative("egomotion.target_margin_px", self.target_margin_px)?;
        c.positive("egomotion.refine_radius_px", self.refine_radius_px)?;
        c.within("egomotion.min_patch_score", self.min_patch_score, -1.0, 1.0, "-1…1")?;
        c.non_negative("egomotion.bound_sigmas", self.bound_sigmas)?;
        if self.max_width_px < 32 {
            return Err(c.bad("egomotion.max_width_px", "must be at least 32".into()));
        }
        Ok(())
    }
}

impl OutputConfig {
    /// A CRF x264 accepts and an ffmpeg program named.
    fn check(&self, c: &Check<'_>) -> Result<(), ConfigError> {
        if self.h264_crf > 51 {
            return Err(c.bad("output.h264_crf", format!("must be in 0…51, got {}", self.h264_crf)));
        }
        if self.ffmpeg_program.trim().is_empty() {
            return Err(c.bad("output.ffmpeg_program", "must name a program".into()));
        }
        c.non_negative("output.lookahead_s", self.lookahead_s)
    }
}

impl TrackingConfig {
    /// Counts at least 1, ratios and shares in range, the premise monitor's search no narrower
    /// than its agreement radius.
    fn check(&self, c: &Check<'_>) -> Result<(), ConfigError> {
        c.at_least_one("tracking.reset_after_outliers", self.reset_after_outliers)?;
        c.at_least_one("tracking.lost_after_misses", self.lost_after_misses)?;
        c.positive("tracking.lost_area_ratio", self.lost_area_ratio)?;
        c.within("tracking.min_visible_fraction", self.min_visible_fraction, 0.0, 1.0, "0…1")?;
        c.at_least_one("tracking.reacquire_every", self.reacquire_every)?;
        c.at_least_one("tracking.reacquire_finds", self.reacquire_finds)?;
        c.at_least_one("tracking.restart_finds", self.restart_finds)?;
        c.within("tracking.rival_max_colour_distance", self.rival_max_colour_distance, 0.0, 1.0, "0…1")?;
        c.within("tracking.verify_min_score", self.verify_min_score, -1.0, 1.0, "-1…1")?;
        c.positive("tracking.verify_agree_sigmas", self.verify_agree_sigmas)?;
        c.non_negative("tracking.verify_margin", self.verify_margin)?;
        c.non_negative("tracking.anchor_dispute_margin", self.anchor_dispute_margin)?;
        c.within("tracking.anchor_dispute_min_score", self.anchor_dispute_min_score, -1.0, 1.0, "-1…1")?;
        c.positive("tracking.verify_search_sigmas", self.verify_search_sigmas)?;
        if !(self.unverified_sigma_factor.is_finite() && self.unverified_sigma_factor >= 1.0) {
            return Err(c.bad(
                "tracking.unverified_sigma_factor",
                format!("must be at least 1, got {}", self.unverified_sigma_factor),
            ));
        }
        if !(self.verify_full_score.is_finite()
            && self.verify_full_score > self.verify_min_score
            && self.verify_full_score <= 1.0)
        {
            return Err(c.bad(
                "tracking.verify_full_score",
                format!(
                    "must be above verify_min_score ({}) and at most 1, got {}",
                    self.verify_min_score, self.verify_full_score
                ),
            ));
        }
        if !(self.weak_sigma_factor.is_finite() && self.weak_sigma_factor >= 1.0) {
            return Err(
                c.bad("tracking.weak_sigma_factor", format!("must be at least 1, got {}", self.weak_sigma_factor))
            );
        }
        c.within("tracking.across_track_share", self.across_track_share, 0.0, 1.0, "[0, 1]")?;
        c.non_negative("tracking.across_track_min_speed_px", self.across_track_min_speed_px)?;
        if self.verify_search_sigmas < self.verify_agree_sigmas {
            return Err(c.bad(
                "tracking.verify_search_sigmas",
                format!("must be at least verify_agree_sigmas ({})", self.verify_agree_sigmas),
            ));
        }
        c.within("tracking.verify_max_colour_distance", self.verify_max_colour_distance, 0.0, 1.0, "0…1")?;
        c.within("tracking.colour_beside_margin", self.colour_beside_margin, 0.0, 1.0, "0…1")?;
        if !(self.colour_veto_sigma_factor.is_finite() && self.colour_veto_sigma_factor >= 1.0) {
            return Err(c.bad(
                "tracking.colour_veto_sigma_factor",
                format!("must be at least 1, got {}", self.colour_veto_sigma_factor),
            ));
        }
        let step = self.anchor_turn_step_deg;
        let divides = (5.0..=180.0).contains(&step) && ((360.0 / step).round() * step - 360.0).abs() < 1e-6;
        if !(step == 0.0 || divides) {
            return Err(
                c.bad("tracking.anchor_turn_step_deg", format!("must be 0 or a divisor of 360 in 5…180, got {step}"))
            );
        }
        c.at_least_one("tracking.anchor_turn_every", self.anchor_turn_every)?;
        for (key, scales) in [
            ("tracking.uncertain_search_scales", &self.uncertain_search_scales),
            ("tracking.reacquire_scales", &self.reacquire_scales),
        ] {
            if let Some(bad) = scales.iter().find(|s| !(s.is_finite() && **s > 0.0 && **s <= 10.0)) {
                return Err(c.bad(key, format!("must be in (0, 10], got {bad}")));
            }
        }
        c.at_least_one("tracking.withhold_verified_frames", self.withhold_verified_frames)?;
        c.non_negative("tracking.motion_dispute_min_ratio", self.motion_dispute_min_ratio)?;
        c.within("tracking.motion_dispute_max_share", self.motion_dispute_max_share, 0.0, 1.0, "[0, 1]")?;
        c.at_least_one("tracking.uncertain_after_misses", self.uncertain_after_misses)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commented_default_toml_is_the_default() {
        let cfg = Config::from_toml(Config::default_toml(), "default").unwrap();
        assert_eq!(cfg, Config::default());
        // and serialising the default gives the same configuration back
        let text = toml::to_string(&Config::default()).unwrap();
        assert_eq!(Config::from_toml(&text, "serialised").unwrap(), Config::default());
    }

    #[test]
    fn rejects_unknown_keys_and_bad_bounds() {
        let e = Config::from_toml("[filter]\nsigma = 3\n", "x.toml").unwrap_err();
        assert!(e.to_string().contains("unknown field"), "{e}");
        let e = Config::from_toml("[filter]\nsigma_px = -1\n", "x.toml").unwrap_err();
        assert!(e.to_string().contains("filter.sigma_px"), "{e}");
        let e = Config::from_toml("[filter]\naccel_bound_px_s2 = 0\n", "x.toml").unwrap_err();
        assert!(e.to_string().contains("accel_bound_px_s2"), "{e}");
        let e = Config::from_toml("[filter\n", "x.toml").unwrap_err();
        assert!(e.to_string().starts_with("config x.toml:"), "{e}");
        let cfg = Config::from_toml("[filter]\nsigma_px = 2.5\n", "x.toml").unwrap();
        assert_eq!(cfg.filter.sigma_px, 2.5);
        assert_eq!(cfg.detector, DetectorConfig::default());
        let cfg = Config::from_toml("[output]\nencoder = \"opencv\"\nh264_preset = \"veryfast\"\n", "x.toml").unwrap();
        assert_eq!((cfg.output.encoder, cfg.output.h264_preset), (ClipEncoder::Opencv, H264Preset::Veryfast));
        let e = Config::from_toml("[output]\nh264_crf = 60\n", "x.toml").unwrap_err();
        assert!(e.to_string().contains("output.h264_crf"), "{e}");
        for bad in [
            "anchor_turn_step_deg = 7.0",
            "anchor_turn_step_deg = 2.0",
            "uncertain_search_scales = [1.0, 0.0]",
            "reacquire_scales = [0.8, 11.0]",
        ] {
            let e = Config::from_toml(&format!("[tracking]\n{bad}\n"), "x.toml").unwrap_err();
            assert!(e.to_string().contains(bad.split(' ').next().unwrap()), "{bad}: {e}");
        }
        for good in [
            "anchor_turn_step_deg = 0.0",
            "anchor_turn_step_deg = 22.5",
            "uncertain_search_scales = []",
            "reacquire_scales = []",
        ] {
            Config::from_toml(&format!("[tracking]\n{good}\n"), "x.toml").unwrap();
        }
        let e = Config::from_toml("[output]\nh264_preset = \"quick\"\n", "x.toml").unwrap_err();
        assert!(e.to_string().contains("unknown variant"), "{e}");
        let cfg = Config::from_toml("[filter]\nupdate_criterion = \"position\"\n", "x.toml").unwrap();
        assert_eq!(
            (cfg.filter.predict_criterion, cfg.filter.update_criterion),
            (SumCriterion::Volume, SumCriterion::Position)
        );
        let e = Config::from_toml("[filter]\nupdate_criterion = \"area\"\n", "x.toml").unwrap_err();
        assert!(e.to_string().contains("unknown variant"), "{e}");
    }
}
