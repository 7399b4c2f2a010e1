//! Detectors behind one trait (DESIGN.md §5), built by name from [`REGISTRY`]. A detector
//! proposes candidate boxes in image px with a confidence score; the tracker gates them with the
//! filter's predicted set and picks one.
//!
//! - [`dcf`] (`"dcf"`): a correlation filter on gradient-orientation features searched in the
//!   gated window (the default appearance model); its score is the response's peak-to-sidelobe
//!   ratio (PSR);
//! - [`appearance`] (`"ncc"`): normalised cross-correlation template search inside the gated
//!   window, with a scale search and a slow, score-gated template update; its score is the NCC;
//! - [`motion`] (`"motion"`): moving blobs in ego-motion-compensated frame differences (also the
//!   acquirer for the appearance detectors); its score is the blob's fill;
//! - [`color`] (`"color"`): blobs in an HSV range.

pub mod appearance;
pub mod color;
pub mod dcf;
pub mod motion;

pub use appearance::Appearance;
pub use color::ColorBlobs;
pub use dcf::Dcf;
pub use motion::MotionBlobs;

use crate::config::{AppearanceModel, DetectorConfig, DetectorKind};
use crate::error::Result;
use crate::geometry::{Affine2, BBox};
pub use crate::track::result::{Detection, Gate};
pub use crate::vision::ncc::{ncc_peak, parabola_vertex};
use opencv::core::Mat;

/// What a detector sees of a frame.
pub struct DetectInput<'a> {
    pub bgr: &'a Mat,
    pub grey: &'a Mat,
    /// Camera motion from the previous frame to this one.
    pub image_from_prev: Affine2,
    /// The camera's roll from the previous frame to this one, radians ([`CameraMotion::roll_rad`]).
    ///
    /// [`CameraMotion::roll_rad`]: crate::geometry::CameraMotion::roll_rad
    pub roll_from_prev: f64,
}

/// One detection stage. A detector proposes candidates in image px; the tracker gates them with
/// the predicted set, checks the premise on the one it picks, and tells the detector what it used.
pub trait Detector: Send {
    fn name(&self) -> &'static str;
    /// Candidates in this frame; a gate, when given, limits where to look.
    fn detect(&mut self, input: &DetectInput<'_>, gate: Option<&Gate>) -> Result<Vec<Detection>>;
    /// Learn the target from a known box in this frame (initialisation, reset).
    fn seed(&mut self, input: &DetectInput<'_>, bbox: &BBox) -> Result<()>;
    /// The tracker applied `det` this frame and the memory verified it (e.g. update a template).
    fn accepted(&mut self, input: &DetectInput<'_>, det: &Detection) -> Result<()>;
    /// The tracker applied `det` this frame but the memory did not verify it (only called when
    /// [`learns_unverified`](Self::learns_unverified)); as [`accepted`](Self::accepted) unless
    /// the detector holds back what only verified frames may change.
    fn unverified(&mut self, input: &DetectInput<'_>, det: &Detection) -> Result<()> {
        self.accepted(input, det)
    }
    /// Called once per frame after detection (e.g. to remember the frame for differencing).
    fn end_frame(&mut self, _input: &DetectInput<'_>) -> Result<()> {
        Ok(())
    }
    /// The target's size as the detector tracks it; `None` for detectors that do not (their
    /// boxes' sizes are smoothed by the tracker).
    fn box_size(&self) -> Option<(f64, f64)> {
        None
    }
    /// About how many times larger than its box the target now is, measured independently of
    /// the detector's own size estimate (1 = no doubt; the tracker widens the bound by
    /// |D − 1| × the box's side / 2).
    fn size_doubt(&self) -> f64 {
        1.0
    }
    /// The angle (radians, from +x towards +y) of the detector's box axes against the image's:
    /// its [`box_size`](Self::box_size) is measured along them (0: the image's axes).
    fn box_angle(&self) -> f64 {
        0.0
    }
    /// True when the last [`accepted`](Self::accepted) changed the appearance model (the
    /// memory's learning template then follows).
    fn learned_appearance(&self) -> bool {
        false
    }
    /// True when the detector should also learn from detections the memory did not verify (so
    /// it follows appearance the memory has not seen); [`accepted`](Self::accepted) is called.
    fn learns_unverified(&self) -> bool {
        false
    }
    /// The detector's template, when it is itself a template matcher: it is then the memory's
    /// learning template.
    fn template(&mut self) -> Option<&mut Appearance> {
        None
    }
    /// True when the detector finds a target without having been seeded (blobs), so it may
    /// acquire one; otherwise the motion detector acquires, and the memory re-acquires.
    fn acquires(&self) -> bool {
        false
    }
}

/// Keeps the blobs whose centres lie in `gate` widened by `margin` px (all of them without a gate).
pub fn retain_in_gate(found: &mut Vec<Detection>, gate: Option<&Gate>, margin: f64) {
    if let Some(g) = gate {
        found.retain(|d| {
            (d.centre.x - g.centre.x).abs() <= g.half.x + margin && (d.centre.y - g.centre.y).abs() <= g.half.y + margin
        });
    }
}

type Factory = fn(&DetectorConfig) -> Result<Box<dyn Detector>>;

/// Every detector, by the name [`detector_name`] gives a configuration. To add one: a file in
/// this folder implementing [`Detector`], and one line here (plus its `detector.kind` name).
const REGISTRY: &[(&str, Factory)] = &[
    ("dcf", |c| Ok(Box::new(Dcf::new(c.clone())))),
    ("ncc", |c| Ok(Box::new(Appearance::new(c.clone())))),
    ("motion", |c| Ok(Box::new(MotionBlobs::new(c.clone())?))),
    ("color", |c| Ok(Box::new(ColorBlobs::new(c.clone())?))),
];

/// The registry name of the configured detector: the appearance model for `auto` and
/// `appearance`, else the kind.
pub fn detector_name(cfg: &DetectorConfig) -> &'static str {
    match (cfg.kind, cfg.appearance_model) {
        (DetectorKind::Auto | DetectorKind::Appearance, AppearanceModel::Dcf) => "dcf",
        (DetectorKind::Auto | DetectorKind::Appearance, AppearanceModel::Ncc) => "ncc",
        (DetectorKind::Motion, _) => "motion",
        (DetectorKind::Color, _) => "color",
    }
}

/// Builds the detector registered as `name`.
pub fn build(name: &str, cfg: &DetectorConfig) -> Result<Box<dyn Detector>> {
    match REGISTRY.iter().find(|(n, _)| *n == name) {
        Some((_, make)) => make(cfg),
        None => Err(crate::error::Error::Usage(format!("no detector named {name:?}"))),
    }
}
