//! Normalised cross-correlation peaks, shared by the template detectors and the camera-motion
//! estimate.

use crate::error::Result;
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
