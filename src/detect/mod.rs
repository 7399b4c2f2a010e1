//! Detectors behind one trait (DESIGN.md §5). A detector proposes candidate boxes in image px;
//! the tracker gates them with the filter's predicted set and picks one.
//!
//! - [`dcf`]: a correlation filter on gradient-orientation features searched in the gated window
//!   (the default appearance model);
//! - [`appearance`]: normalised cross-correlation template search inside the gated window,
//!   with a scale search and a slow, score-gated template update;
//! - [`motion`]: moving blobs in ego-motion-compensated frame differences (acquisition);
//! - [`color`]: blobs in an HSV range.

pub mod appearance;
pub mod color;
pub mod dcf;
pub mod motion;

pub use appearance::Appearance;
pub use color::ColorBlobs;
pub use dcf::Dcf;
pub use motion::MotionBlobs;

use crate::error::Result;
use crate::geometry::{Affine2, BBox};
use nalgebra::Vector2;
use opencv::core::Mat;

/// Offset (−½…½) of the vertex of the parabola through (−1, l), (0, c), (1, r) from 0, when c is
/// a peak (the parabola opens downwards); 0 otherwise.
pub fn parabola_vertex(l: f64, c: f64, r: f64) -> f64 {
    let d = l - 2.0 * c + r;
    if d < 0.0 {
        (0.5 * (l - r) / d).clamp(-0.5, 0.5)
    } else {
        0.0
    }
}

/// The best match in an NCC result map: its location, its score, and the parabolic sub-pixel
/// offset of the peak in x and y (±0.5 px at most; 0 on the map's edge, where a neighbour is
/// missing). `None` for an empty or non-finite map.
pub fn ncc_peak(result: &Mat) -> Result<Option<(opencv::core::Point, f64, f64, f64)>> {
    use crate::error::CvContext;
    use opencv::prelude::*;
    let mut best = 0.0;
    let mut loc = opencv::core::Point::default();
    opencv::core::min_max_loc(result, None, Some(&mut best), None, Some(&mut loc), &opencv::core::no_array())
        .cv("NCC peak")?;
    if result.empty() || !best.is_finite() {
        return Ok(None);
    }
    let (w, h) = (result.cols(), result.rows());
    let at = |x: i32, y: i32| -> Result<f64> { Ok(*result.at_2d::<f32>(y, x).cv("NCC peak")? as f64) };
    let vertex = parabola_vertex;
    let dx = if loc.x > 0 && loc.x < w - 1 { vertex(at(loc.x - 1, loc.y)?, best, at(loc.x + 1, loc.y)?) } else { 0.0 };
    let dy = if loc.y > 0 && loc.y < h - 1 { vertex(at(loc.x, loc.y - 1)?, best, at(loc.x, loc.y + 1)?) } else { 0.0 };
    Ok(Some((loc, best, dx, dy)))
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

/// What a detector sees of a frame.
pub struct DetectInput<'a> {
    pub bgr: &'a Mat,
    pub grey: &'a Mat,
    /// Camera motion from the previous frame to this one.
    pub image_from_prev: Affine2,
}

/// One detection stage.
pub trait Detector {
    fn name(&self) -> &'static str;
    /// Candidates in this frame; a gate, when given, limits where to look.
    fn detect(&mut self, input: &DetectInput<'_>, gate: Option<&Gate>) -> Result<Vec<Detection>>;
    /// Learn the target from a known box in this frame (initialisation, reset).
    fn seed(&mut self, input: &DetectInput<'_>, bbox: &BBox) -> Result<()>;
    /// The tracker accepted `det` this frame (e.g. to update a template).
    fn accepted(&mut self, input: &DetectInput<'_>, det: &Detection) -> Result<()>;
    /// Called once per frame after detection (e.g. to remember the frame for differencing).
    fn end_frame(&mut self, _input: &DetectInput<'_>) -> Result<()> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn parabola_vertex_by_hand() {
        // −(x − 0.2)² at −1, 0, 1: the vertex is at 0.2.
        let f = |x: f64| -(x - 0.2) * (x - 0.2);
        assert!((super::parabola_vertex(f(-1.0), f(0.0), f(1.0)) - 0.2).abs() < 1e-12);
        // Not a peak (a valley or flat): no offset; far vertices are clamped to ½.
        assert_eq!(super::parabola_vertex(1.0, 0.0, 1.0), 0.0);
        assert_eq!(super::parabola_vertex(0.0, 0.0, 0.0), 0.0);
        assert_eq!(super::parabola_vertex(-10.0, 0.0, 0.0), 0.5);
    }
}
