//! What a tracked frame is: the leaf every layer reads (statuses, estimates, detections, the
//! camera's motion). Plain values, no OpenCV.

use crate::geometry::{BBox, CameraMotion, Ellipse2};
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
    /// The camera's motion into this frame.
    pub camera: CameraMotion,
    pub frame_width: i32,
    pub frame_height: i32,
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
