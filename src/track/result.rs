//! What a tracked frame is: the leaf every layer reads (statuses, estimates, detections, the
//! camera's motion). Plain values, no OpenCV.

use crate::geometry::{BBox, CameraMotion, Ellipse2, Homography};
use nalgebra::Vector2;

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

/// One way a frame's chosen detection failed the premise check (DESIGN.md §4, "the premise"):
/// why the memory did not vouch for it, or why a restart on it was refused. The `premise` column
/// of `--csv-extra` names them, joined by `+`, or says `verified`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PremiseFinding {
    /// The memory found no match around the detection.
    NoMatch,
    /// The memory's score at the detection is below `verify_min_score`.
    Weak,
    /// The box's colours are farther than `verify_max_colour_distance` from the first frame's.
    Colour,
    /// The memory's peak lies beyond `verify_agree_sigmas`·σ and scores over `verify_margin` more.
    Elsewhere,
    /// The set was given up for its size: any claim needs a re-acquisition's score
    /// (`reacquire_min_score`), and the memory's is lower.
    Adrift,
    /// A restart needs its box clear of the frame's edge.
    Edge,
    /// A restart needs no look-alike as good (`restart_unique`).
    Rival,
    /// A restart while uncertain needs its detection in the set (`restart_within_set`).
    OutsideSet,
    /// What moves on the camera-compensated frames moves beside the detection, not at it
    /// ([`MotionMatch`]; `motion_dispute_min_ratio`).
    Motion,
    /// A restart while uncertain waits for as good a find on the next frame, within a box of
    /// this one (`restart_finds`).
    Unconfirmed,
}

impl PremiseFinding {
    pub const ALL: [PremiseFinding; 10] = [
        PremiseFinding::NoMatch,
        PremiseFinding::Weak,
        PremiseFinding::Colour,
        PremiseFinding::Elsewhere,
        PremiseFinding::Adrift,
        PremiseFinding::Edge,
        PremiseFinding::Rival,
        PremiseFinding::OutsideSet,
        PremiseFinding::Motion,
        PremiseFinding::Unconfirmed,
    ];

    pub fn as_str(&self) -> &'static str {
        match self {
            PremiseFinding::NoMatch => "no_match",
            PremiseFinding::Weak => "weak",
            PremiseFinding::Colour => "colour",
            PremiseFinding::Elsewhere => "elsewhere",
            PremiseFinding::Adrift => "adrift",
            PremiseFinding::Edge => "edge",
            PremiseFinding::Rival => "rival",
            PremiseFinding::OutsideSet => "outside_set",
            PremiseFinding::Motion => "motion",
            PremiseFinding::Unconfirmed => "unconfirmed",
        }
    }
}

/// The anchor's (the first frame's template, which never learns appearance) match around one
/// detection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnchorMatch {
    /// Its best NCC score in the window (−1…1).
    pub score: f64,
    /// Its NCC score at the detection itself.
    pub score_at_detection: f64,
    /// Where its peak lies relative to the detection's centre (image px).
    pub offset: Vector2<f64>,
}

/// What moves around one detection once the camera's motion is taken out: the previous frame
/// moved onto this one by the camera motion, their absolute difference averaged over boxes of
/// the detection's size (grey levels). A detector that slid off a moving vehicle onto the road
/// sits on background that moves as the camera does, where the difference is the noise floor;
/// the vehicle beside it still differs (vision::moving).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionMatch {
    /// The largest box average with its centre within a box and a half of the detection's.
    pub peak: f64,
    /// The box average at the detection itself.
    pub at_detection: f64,
    /// The median difference over the window: the noise floor (at least one grey level).
    pub floor: f64,
    /// Where the peak lies relative to the detection's centre (image px).
    pub offset: Vector2<f64>,
    /// How far from the detection's centre a peak is beside it, per axis (a box side, image
    /// px): one farther out is motion that goes on past the box beside the detection.
    pub beside: Vector2<f64>,
}

/// What the premise check saw of the frame's chosen detection: the memory's evidence (absent
/// parts `None`) and every check that failed (none: verified).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PremiseReport {
    /// The memory's best NCC score near the detection, and its score at the detection.
    pub score: Option<f64>,
    pub score_at_detection: Option<f64>,
    /// Where the memory's peak lies relative to the detection's centre (image px).
    pub offset: Option<Vector2<f64>>,
    /// The Bhattacharyya distance (0…1) of the box's colours from the first frame's.
    pub colour_distance: Option<f64>,
    /// How much farther from the first frame's colours the nearest box beside the detection's
    /// lies than the box itself, when it was measured (the box's own past the bar,
    /// `tracking.colour_beside_margin` < 1).
    pub colour_beside: Option<f64>,
    /// The failed checks, in [`PremiseFinding::ALL`]'s order; empty when verified. `Motion`
    /// withholds the claim only: a report naming it alone was used as verified.
    pub findings: Vec<PremiseFinding>,
    /// Where the anchor placed the target, relative to the detection's centre (image px), when
    /// it disputed a verified detection and the update's strip took that place in
    /// (premise::anchor_disputes).
    pub anchor_dispute: Option<Vector2<f64>>,
    /// The anchor's own match around the detection ([`AnchorMatch`]), whether or not it
    /// was the evidence; None without one.
    pub anchor: Option<AnchorMatch>,
    /// What moves around the detection on the compensated frames ([`MotionMatch`]); None when
    /// not measured (the check off, no previous frame, or no memory match).
    pub motion: Option<MotionMatch>,
    /// The claim is withheld after a disputed or colour-vetoed detection updated the set, or a
    /// frame's camera motion was not measured to its bound: the verified updates in a row since,
    /// and how many resume it (`withhold_verified_frames`).
    pub withheld: Option<(u32, u32)>,
}

impl PremiseReport {
    pub fn verified(&self) -> bool {
        self.findings.is_empty()
    }

    /// The outcome's words: `verified`, or each finding's name in order.
    pub fn outcomes(&self) -> impl Iterator<Item = &'static str> + '_ {
        let verified = self.verified().then_some("verified");
        verified.into_iter().chain(self.findings.iter().map(PremiseFinding::as_str))
    }

    /// [`Self::outcomes`] joined by `+` (the `premise` column).
    pub fn summary(&self) -> String {
        self.outcomes().collect::<Vec<_>>().join("+")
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

/// The target on the ground plane (`[world] homography`, DESIGN.md §2's *world* space), metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorldEstimate {
    /// The position set's exact image on the plane (m, m²): it holds the true position whenever
    /// the image set does and the homography is the plane's.
    pub ellipse: Ellipse2,
    /// The velocity (m/s): the scene velocity through the map's derivative at the estimate's
    /// centre (to first order; no bound is claimed for it).
    pub velocity: Vector2<f64>,
}

impl WorldEstimate {
    /// The estimate `e` of a frame whose camera motion is `camera`, through `world` (from the
    /// scene's pixels). `None` when the position set reaches the map's vanishing line (its image
    /// is unbounded: a ground plane's horizon).
    pub fn of(e: &TargetEstimate, camera: &CameraMotion, world: &Homography) -> Option<Self> {
        let scene = e.ellipse_in_image.transformed(&camera.scene_from_image);
        let ellipse = world.map_ellipse(&scene)?;
        let centre = camera.scene_from_image.apply(&e.centre_in_image);
        let velocity = world.jacobian(&centre)? * e.velocity_scene;
        Some(Self { ellipse, velocity })
    }
}

/// Where the target can be some time after the last frame (`Tracker::lookahead`; with
/// `[output] lookahead_s`, every frame's [`FrameResult::lookahead`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lookahead {
    /// Seconds after the last frame.
    pub horizon_s: f64,
    /// The position set then, in the scene (px).
    pub scene: Ellipse2,
    /// The same set in the last frame's image pixels: where the target can be then if the camera
    /// holds still (a pan controller adds the motion it commands).
    pub in_last_image: Ellipse2,
    /// With `[world] homography`: on the ground plane (m, m²; `None` where the set reaches the
    /// map's vanishing line).
    pub world: Option<Ellipse2>,
    /// The last frame vouched for its set (`TrackStatus::vouches`): only then is the look-ahead
    /// claimed to hold the target.
    pub vouched: bool,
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
    /// The camera's motion into this frame.
    pub camera: CameraMotion,
    /// The premise check of the frame's chosen detection; `None` when none was judged (no
    /// candidate, a start, a repeated frame, no track).
    pub premise: Option<PremiseReport>,
    /// The half-widths per axis (scene px) of the strips this frame's update applied: σ, as
    /// widened by the evidence and the size doubt (How the guarantee works); `None` when no
    /// detection updated the set.
    pub strip: Option<Vector2<f64>>,
    /// The half-width (scene px) of the strip across the target's travel this frame's drawn set
    /// was also cut by (`tracking.across_track_share`); `None` when it was not.
    pub strip_across: Option<f64>,
    /// The size doubt D after this frame, the ratio the next detection's bound is widened by
    /// (How the guarantee works); `None` without an active track.
    pub size_doubt: Option<f64>,
    pub frame_width: i32,
    pub frame_height: i32,
    /// The estimate on the ground plane, with `[world] homography` (`None` without one, without
    /// an estimate, or when the set reaches the map's vanishing line).
    pub world: Option<WorldEstimate>,
    /// Where the target can be `[output] lookahead_s` after this frame (`None` when that is 0,
    /// or without a track); the run loop fills it in ([`Lookahead`]).
    pub lookahead: Option<Lookahead>,
}

#[cfg(test)]
impl FrameResult {
    /// A frame's result with only its status, estimate and detection (no premise, strips or
    /// comparison, a still camera, 25 fps, a 320 × 240 frame): for the tests of what is made from
    /// results (the overlay, the CSV, the metrics).
    pub fn bare(index: usize, status: TrackStatus, estimate: Option<TargetEstimate>, detection: Option<BBox>) -> Self {
        FrameResult {
            index,
            time_s: index as f64 / 25.0,
            status,
            detection,
            detection_score: None,
            estimate,
            predicted_in_image: None,
            compare: None,
            camera: CameraMotion::identity(),
            premise: None,
            strip: None,
            strip_across: None,
            size_doubt: None,
            frame_width: 320,
            frame_height: 240,
            world: None,
            lookahead: None,
        }
    }
}

/// A candidate target in image px.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detection {
    pub bbox: BBox,
    /// Centre in image px (for the appearance detector, the sub-pixel correlation peak).
    pub centre: Vector2<f64>,
    /// Detector-specific confidence (NCC score, or blob fill).
    pub score: f64,
}

impl Detection {
    pub fn from_box(bbox: BBox, score: f64) -> Self {
        let (cx, cy) = bbox.centre();
        Self { bbox, centre: Vector2::new(cx, cy), score }
    }
}

/// Where the target may be this frame: centres in `centre ± half` (image px) are consistent with
/// the predicted set and the measurement bound.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gate {
    pub centre: Vector2<f64>,
    pub half: Vector2<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Affine2;
    use nalgebra::Matrix2;

    /// By hand: a circle of radius 4 px at (100, 60) in a frame the camera has moved so that
    /// scene = image + (10, −5), through 0.5 m a scene pixel: a circle of radius 2 m at
    /// (55, 27.5); 20 px/s along x is 10 m/s.
    #[test]
    fn the_world_estimate_by_hand() {
        let e = TargetEstimate {
            centre_in_image: Vector2::new(100.0, 60.0),
            velocity_scene: Vector2::new(20.0, 0.0),
            bbox: BBox::from_centre(100.0, 60.0, 10.0, 8.0),
            ellipse_in_image: Ellipse2 { centre: Vector2::new(100.0, 60.0), shape: Matrix2::identity() * 16.0 },
        };
        let camera = CameraMotion { scene_from_image: Affine2::translation(10.0, -5.0), ..CameraMotion::identity() };
        let h = Homography::from_row_major(&[0.5, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 1.0]).unwrap();
        let w = WorldEstimate::of(&e, &camera, &h).unwrap();
        assert!((w.ellipse.centre - Vector2::new(55.0, 27.5)).norm() < 1e-9, "{w:?}");
        assert!((w.ellipse.shape - Matrix2::identity() * 4.0).norm() < 1e-9, "{w:?}");
        assert!((w.velocity - Vector2::new(10.0, 0.0)).norm() < 1e-9, "{w:?}");
        // The set is y 51…59 in the scene: a map whose vanishing line is y = 57 crosses it (no
        // world estimate), one whose line is y = 60 does not.
        let horizon = |y: f64| Homography::from_row_major(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, -1.0 / y, 1.0]).unwrap();
        assert!(WorldEstimate::of(&e, &camera, &horizon(57.0)).is_none());
        assert!(WorldEstimate::of(&e, &camera, &horizon(60.0)).is_some());
    }
}
