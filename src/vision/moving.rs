//! Motion on camera-compensated frames, as evidence about a detection (the premise monitor's
//! `motion` check, `tracking.motion_dispute_min_ratio`).
//!
//! The previous frame is moved onto this one by the measured camera motion (`image_from_prev`),
//! and their absolute difference, in a window around the detection, is averaged over boxes of
//! the detection's size. Where the background is, the difference is the noise floor (and the
//! camera motion's error); where a vehicle moves against it, it is not. A detector that slid off
//! a moving vehicle onto the road (a defocused small truck, a tree's shadow beside it) sits where
//! nothing moves, while the vehicle beside it still differs. The memory cannot tell: it learnt
//! from the frames along the slide, and the first frame's template of a blurred 11 × 8 px truck
//! matches the road about as well. A vehicle that stops, or a camera-motion error, moves nothing
//! beside the detection, so neither disputes it; another vehicle passing within a box does.
//!
//! Large boxes are measured on a grid of about [`GRID_PX`] px on their short side (both frames
//! resampled the same way), so the cost does not grow with the target.

use crate::error::{CvContext, Result};
use crate::geometry::{Affine2, BBox};
use crate::track::result::MotionMatch;
use nalgebra::Vector2;
use opencv::core::{Mat, Point, Scalar, Size, CV_32F};
use opencv::imgproc;
use opencv::prelude::*;

/// The box's short side on the measuring grid at most, px (smaller boxes are measured at full
/// resolution).
pub const GRID_PX: f64 = 16.0;

/// A peak with its centre within this many box sides of the detection's is beside it.
pub const SEARCH_BOXES: f64 = 1.0;

/// The peak is searched this many box sides farther out: a peak there is motion that goes on
/// beyond the box beside the detection (another vehicle passing, the road's markings), not a
/// vehicle the detector slid off, and it disputes nothing.
const BEYOND_BOXES: f64 = 0.5;

/// The lowest noise floor, grey levels: a window whose median difference is 0 still differs by
/// a level here and there (the frames are 8-bit), and a peak is measured against at least that.
const MIN_FLOOR: f64 = 1.0;

/// Reusable buffers of [`MotionCheck::measure`].
#[derive(Default)]
pub struct MotionCheck {
    cur: Mat,
    prev: Mat,
    diff: Mat,
    boxed: Mat,
}

impl MotionCheck {
    /// What moves around `det` in `grey` once `prev` (the previous frame's grey image) is moved
    /// onto it by `image_from_prev`; None without a previous frame of the same size, or when the
    /// window left inside the frame is too small to measure.
    pub fn measure(
        &mut self,
        prev: &Mat,
        grey: &Mat,
        image_from_prev: &Affine2,
        det: &BBox,
    ) -> Result<Option<MotionMatch>> {
        if prev.empty() || prev.size().cv("motion check")? != grey.size().cv("motion check")? {
            return Ok(None);
        }
        let Some(prev_from_image) = image_from_prev.inverse() else { return Ok(None) };
        let (fw, fh) = (grey.cols() as f64, grey.rows() as f64);
        let (dw, dh) = (det.w.max(1.0), det.h.max(1.0));
        let (cx, cy) = det.centre();
        // The window: the search area (SEARCH_BOXES + BEYOND_BOXES each side of the centre), a
        // half box more for the averages at its edge, two pixels of slack; clipped to the frame.
        let reach = SEARCH_BOXES + BEYOND_BOXES;
        let (hx, hy) = ((reach + 0.5) * dw + 2.0, (reach + 0.5) * dh + 2.0);
        let (x0, y0) = ((cx - hx).max(0.0).floor(), (cy - hy).max(0.0).floor());
        let (x1, y1) = ((cx + hx).min(fw).ceil(), (cy + hy).min(fh).ceil());
        let s = (GRID_PX / dw.min(dh)).min(1.0);
        let (ow, oh) = (((x1 - x0) * s).floor() as i32, ((y1 - y0) * s).floor() as i32);
        if ow < 3 || oh < 3 {
            return Ok(None);
        }
        // Grid pixel (u, v) is image point (x0 + (u + ½)/s − ½, …): the whole pixel x0 + u at s = 1.
        let off = 0.5 / s - 0.5;
        let image_from_grid = Affine2 { m: nalgebra::Matrix2::identity() / s, t: Vector2::new(x0 + off, y0 + off) };
        let size = Size::new(ow, oh);
        let flags = imgproc::INTER_LINEAR | imgproc::WARP_INVERSE_MAP;
        let border = opencv::core::BORDER_REPLICATE;
        let cur_m = super::affine_mat(&image_from_grid, "motion check: window")?;
        imgproc::warp_affine(grey, &mut self.cur, &cur_m, size, flags, border, Scalar::default())
            .cv("motion check: window")?;
        let prev_m = super::affine_mat(&prev_from_image.compose(&image_from_grid), "motion check: previous window")?;
        imgproc::warp_affine(prev, &mut self.prev, &prev_m, size, flags, border, Scalar::default())
            .cv("motion check: previous window")?;
        opencv::core::absdiff(&self.cur, &self.prev, &mut self.diff).cv("motion check: difference")?;
        let floor = median_u8(self.diff.data_bytes().cv("motion check: difference")?).max(MIN_FLOOR);
        let (kw, kh) = (((dw * s).round() as i32).max(1), ((dh * s).round() as i32).max(1));
        imgproc::box_filter(&self.diff, &mut self.boxed, CV_32F, Size::new(kw, kh), Point::new(-1, -1), true, border)
            .cv("motion check: box average")?;
        let avg = self.boxed.data_typed::<f32>().cv("motion check: box average")?;
        let (w, h) = (ow as usize, oh as usize);
        // The detection's centre on the grid, and the search area around it.
        let (gx, gy) = ((cx - x0 - off) * s, (cy - y0 - off) * s);
        let clampi = |v: f64, n: usize| (v.round().max(0.0) as usize).min(n - 1);
        let (ax0, ax1) = (clampi(gx - reach * dw * s, w), clampi(gx + reach * dw * s, w));
        let (ay0, ay1) = (clampi(gy - reach * dh * s, h), clampi(gy + reach * dh * s, h));
        let (mut best, mut at) = (f32::NEG_INFINITY, (ax0, ay0));
        for v in ay0..=ay1 {
            for (u, &a) in avg[v * w + ax0..=v * w + ax1].iter().enumerate() {
                if a > best {
                    best = a;
                    at = (ax0 + u, v);
                }
            }
        }
        let here = avg[clampi(gy, h) * w + clampi(gx, w)];
        let to_image = |g: usize, o: f64| (g as f64 + 0.5) / s - 0.5 + o;
        let offset = Vector2::new(to_image(at.0, x0 + off) - cx, to_image(at.1, y0 + off) - cy);
        let beside = Vector2::new(SEARCH_BOXES * dw, SEARCH_BOXES * dh);
        Ok(Some(MotionMatch { peak: best as f64, at_detection: here as f64, floor, offset, beside }))
    }
}

/// The median of 8-bit values (the lower of the two middle ones for an even count; 0 when empty).
fn median_u8(v: &[u8]) -> f64 {
    let mut hist = [0usize; 256];
    for &x in v {
        hist[x as usize] += 1;
    }
    let half = v.len().div_ceil(2);
    let mut seen = 0;
    for (level, &n) in hist.iter().enumerate() {
        seen += n;
        if seen >= half && n > 0 {
            return level as f64;
        }
    }
    0.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::CV_8UC1;

    /// A textured grey frame (a fixed pattern: every pixel differs from its neighbours), with
    /// a bright, textured 12 × 8 px vehicle whose top-left corner is at (vx, vy) in the scene,
    /// the whole scene shifted by (sx, sy) whole pixels (the camera's pan).
    fn frame(vx: i32, vy: i32, sx: i32, sy: i32) -> Mat {
        let (w, h) = (160, 120);
        let mut m = Mat::new_rows_cols_with_default(h, w, CV_8UC1, Scalar::all(0.0)).unwrap();
        for y in 0..h {
            for x in 0..w {
                let (u, v) = (x - sx, y - sy);
                let (a, b) = (u - vx, v - vy);
                let t = if (0..12).contains(&a) && (0..8).contains(&b) {
                    150 + (a * 53 + b * 17) % 80
                } else {
                    (u * 37 + v * 91 + (u * v) % 13).rem_euclid(64) + 64
                };
                *m.at_2d_mut::<u8>(y, x).unwrap() = t as u8;
            }
        }
        m
    }

    #[test]
    fn the_median_of_bytes_by_hand() {
        assert_eq!(median_u8(&[]), 0.0);
        assert_eq!(median_u8(&[7]), 7.0);
        assert_eq!(median_u8(&[9, 1, 5]), 5.0);
        assert_eq!(median_u8(&[4, 1, 9, 2]), 2.0);
    }

    /// The camera pans 3 px right and 2 px down while a vehicle comes into view (it was far to
    /// the left): with the pan taken out, a detection on the vehicle is where the motion is; one
    /// parked most of a box to its left, on the background, sees the vehicle's motion beside it,
    /// where the vehicle is, and nothing at itself but the floor; one parked a box and a half
    /// away sees it beyond a box (not beside it).
    #[test]
    fn the_vehicle_moves_and_the_background_does_not() {
        let prev = frame(20, 56, 0, 0);
        let grey = frame(76, 56, 3, 2);
        let pan = Affine2::translation(3.0, 2.0);
        let mut check = MotionCheck::default();
        // The vehicle in this frame: (79, 58) to (91, 66), centre (85, 62).
        let on = check.measure(&prev, &grey, &pan, &BBox::from_centre(85.0, 62.0, 12.0, 8.0)).unwrap().unwrap();
        assert!(on.floor >= MIN_FLOOR && on.floor < 2.0, "the background is compensated: {on:?}");
        assert!(on.at_detection > 3.0 * on.floor, "{on:?}");
        assert!(on.at_detection >= 0.5 * on.peak && on.offset.norm() <= 1.0, "{on:?}");
        assert_eq!(on.beside, Vector2::new(12.0, 8.0));
        let off = check.measure(&prev, &grey, &pan, &BBox::from_centre(75.0, 62.0, 12.0, 8.0)).unwrap().unwrap();
        assert!(off.peak > 3.0 * off.floor, "{off:?}");
        assert!(off.at_detection < 0.5 * off.peak, "{off:?}");
        assert!((off.offset - Vector2::new(10.0, 0.0)).norm() <= 1.0, "beside, at the vehicle: {off:?}");
        let far = check.measure(&prev, &grey, &pan, &BBox::from_centre(66.0, 62.0, 12.0, 8.0)).unwrap().unwrap();
        assert!(far.offset.x > far.beside.x && far.offset.x <= 1.5 * 12.0 + 0.5, "beyond a box: {far:?}");
        // Without the pan taken out, the whole textured window differs.
        let raw = check.measure(&prev, &grey, &Affine2::identity(), &BBox::from_centre(75.0, 62.0, 12.0, 8.0));
        let raw = raw.unwrap().unwrap();
        assert!(raw.floor > 3.0 * off.floor, "uncompensated: {raw:?} against {off:?}");
    }

    /// A vehicle that stopped moves nothing: nowhere in the window is far above the floor.
    #[test]
    fn a_standing_vehicle_gives_no_motion() {
        let prev = frame(70, 56, 0, 0);
        let grey = frame(70, 56, 3, 2);
        let m = MotionCheck::default()
            .measure(&prev, &grey, &Affine2::translation(3.0, 2.0), &BBox::from_centre(79.0, 62.0, 12.0, 8.0))
            .unwrap()
            .unwrap();
        assert!(m.peak < 2.0 * m.floor, "{m:?}");
    }

    /// A large box is measured on a coarser grid, with the same verdicts, and the peak's offset
    /// in image px; no previous frame (or one of another size) measures nothing.
    #[test]
    fn a_large_box_is_measured_on_a_grid_and_sizes_must_match() {
        let big = |vx: i32, sx: i32| {
            let small = frame(vx, 56, sx, 0);
            let mut out = Mat::default();
            imgproc::resize(&small, &mut out, Size::new(640, 480), 0.0, 0.0, imgproc::INTER_NEAREST).unwrap();
            out
        };
        let (prev, grey) = (big(20, 0), big(76, 3));
        let pan = Affine2::translation(12.0, 0.0);
        let mut check = MotionCheck::default();
        // The vehicle: 316 to 364 by 232 to 264 (centre 340, 240), 40 px right of this detection.
        let off = check.measure(&prev, &grey, &pan, &BBox::from_centre(300.0, 240.0, 48.0, 32.0)).unwrap().unwrap();
        assert!(off.peak > 3.0 * off.floor && off.at_detection < 0.5 * off.peak, "{off:?}");
        assert!((off.offset - Vector2::new(40.0, 0.0)).norm() <= 3.0, "on a 2 px grid: {off:?}");
        assert!(check
            .measure(&Mat::default(), &grey, &pan, &BBox::from_centre(256.0, 248.0, 48.0, 32.0))
            .unwrap()
            .is_none());
        let small = frame(70, 56, 0, 0);
        assert!(check.measure(&small, &grey, &pan, &BBox::from_centre(256.0, 248.0, 48.0, 32.0)).unwrap().is_none());
    }
}
