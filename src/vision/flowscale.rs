//! The target's scale change between consecutive frames from the motion of points on it
//! (the scale step of Kalal et al.'s Median Flow): a grid of points in the previous box is
//! tracked forward by pyramidal Lucas–Kanade (`cv::calcOpticalFlowPyrLK`) and back again; the
//! points that return to within the median forward–backward error are kept, and the median ratio
//! of their pairwise distances after and before is the scale change.
//!
//! It learns nothing: unlike a scale filter trained on its own track (which, trained at a lagging
//! size, keeps preferring that size), it measures the expansion of what is in the box, so a car
//! that approaches grows its box at its own rate even when the box covers only part of it.

use crate::error::{CvContext, Result};
use crate::geometry::BBox;
use nalgebra::Vector2;
use opencv::core::{Mat, Point2f, Rect, Size, TermCriteria, ToInputArray, Vector};
use opencv::prelude::*;
use opencv::video;

/// Points per side of the grid in the box.
const GRID: usize = 10;
/// Fewest points kept after the forward–backward check for the estimate to count.
const MIN_POINTS: usize = 10;
/// Largest forward–backward error of a kept point, px.
const MAX_FB_PX: f32 = 1.5;
/// Side of the Lucas–Kanade window, px, and its pyramid levels.
const WINDOW_PX: i32 = 11;
const LEVELS: i32 = 3;
/// Pairs closer than this in the previous frame are left out (their ratio is mostly noise), px.
const MIN_PAIR_PX: f32 = 4.0;

/// A scale change and its standard error (of its logarithm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Growth {
    pub scale: f64,
    pub stderr: f64,
}

/// Reusable buffers of the estimate.
#[derive(Default)]
pub struct FlowScale {
    prev_pyr: Vector<Mat>,
    cur_pyr: Vector<Mat>,
    prev_pts: Vector<Point2f>,
    next_pts: Vector<Point2f>,
    back_pts: Vector<Point2f>,
    status: Vector<u8>,
    status_back: Vector<u8>,
    err: Vector<f32>,
    fb: Vec<f32>,
    kept: Vec<(Point2f, Point2f)>,
    ratios: Vec<f32>,
}

impl FlowScale {
    /// The scale change of the target from `prev` (where it filled `prev_box`) to `cur`, where its
    /// centre moved by about `shift`, with its standard error; `None` when the box is smaller than `min_side_px` or too few
    /// points were tracked reliably. Both images are whole 8-bit grey frames of one size; the
    /// flow is computed on a region around the box only.
    pub fn estimate(
        &mut self,
        prev: &Mat,
        cur: &Mat,
        prev_box: &BBox,
        shift: Vector2<f64>,
        min_side_px: f64,
    ) -> Result<Option<Growth>> {
        if prev_box.w.min(prev_box.h) < min_side_px || prev.size().cv("flow")? != cur.size().cv("flow")? {
            return Ok(None);
        }
        let (fw, fh) = (cur.cols(), cur.rows());
        // One region for both frames: the box and where it went, with room for the window.
        let margin = (WINDOW_PX << LEVELS) as f64 / 2.0;
        let (x0, x1) = (
            prev_box.x.min(prev_box.x + shift.x) - margin,
            (prev_box.x + prev_box.w).max(prev_box.x + prev_box.w + shift.x) + margin,
        );
        let (y0, y1) = (
            prev_box.y.min(prev_box.y + shift.y) - margin,
            (prev_box.y + prev_box.h).max(prev_box.y + prev_box.h + shift.y) + margin,
        );
        let (rx0, ry0) = (x0.floor().max(0.0) as i32, y0.floor().max(0.0) as i32);
        let (rx1, ry1) = ((x1.ceil() as i32).min(fw), (y1.ceil() as i32).min(fh));
        if rx1 - rx0 < 2 * WINDOW_PX || ry1 - ry0 < 2 * WINDOW_PX {
            return Ok(None);
        }
        let rect = Rect::new(rx0, ry0, rx1 - rx0, ry1 - ry0);
        let prev_roi = Mat::roi(prev, rect).cv("flow: region")?;
        let cur_roi = Mat::roi(cur, rect).cv("flow: region")?;
        self.prev_pts.clear();
        self.next_pts.clear();
        let inset = 0.1;
        for j in 0..GRID {
            for i in 0..GRID {
                let fx = inset + (1.0 - 2.0 * inset) * i as f64 / (GRID - 1) as f64;
                let fy = inset + (1.0 - 2.0 * inset) * j as f64 / (GRID - 1) as f64;
                let (px, py) = (prev_box.x + fx * prev_box.w - rx0 as f64, prev_box.y + fy * prev_box.h - ry0 as f64);
                self.prev_pts.push(Point2f::new(px as f32, py as f32));
                self.next_pts.push(Point2f::new((px + shift.x) as f32, (py + shift.y) as f32));
            }
        }
        // Both regions' pyramids (with their gradients) built once for the two passes, as
        // calcOpticalFlowPyrLK builds them from images itself (the same borders and levels).
        pyramid(&prev_roi, &mut self.prev_pyr).cv("flow: pyramid")?;
        pyramid(&cur_roi, &mut self.cur_pyr).cv("flow: pyramid")?;
        lucas_kanade(
            &self.prev_pyr,
            &self.cur_pyr,
            &self.prev_pts,
            &mut self.next_pts,
            &mut self.status,
            &mut self.err,
        )
        .cv("flow: forward")?;
        self.back_pts.clear();
        self.back_pts.extend(self.prev_pts.iter());
        lucas_kanade(
            &self.cur_pyr,
            &self.prev_pyr,
            &self.next_pts,
            &mut self.back_pts,
            &mut self.status_back,
            &mut self.err,
        )
        .cv("flow: backward")?;
        self.fb.clear();
        self.kept.clear();
        for k in 0..self.prev_pts.len() {
            let (ok_f, ok_b) = (self.status.get(k).cv("flow")? != 0, self.status_back.get(k).cv("flow")? != 0);
            let (p, q, b) =
                (self.prev_pts.get(k).cv("flow")?, self.next_pts.get(k).cv("flow")?, self.back_pts.get(k).cv("flow")?);
            let e = ((p.x - b.x).powi(2) + (p.y - b.y).powi(2)).sqrt();
            if ok_f && ok_b && e.is_finite() && e <= MAX_FB_PX {
                self.fb.push(e);
                self.kept.push((p, q));
            }
        }
        if self.kept.len() < MIN_POINTS {
            return Ok(None);
        }
        // The ratios' buffer holds a copy of the errors for their median (it is refilled below).
        self.ratios.clear();
        self.ratios.extend_from_slice(&self.fb);
        let median_fb = median(&mut self.ratios);
        let mut errors = self.fb.iter();
        self.kept.retain(|_| errors.next().is_some_and(|&e| e <= median_fb));
        let kept = &self.kept;
        if kept.len() < MIN_POINTS / 2 {
            return Ok(None);
        }
        self.ratios.clear();
        for (a, (p1, q1)) in kept.iter().enumerate() {
            for (p2, q2) in &kept[a + 1..] {
                let d0 = ((p1.x - p2.x).powi(2) + (p1.y - p2.y).powi(2)).sqrt();
                if d0 < MIN_PAIR_PX {
                    continue;
                }
                let d1 = ((q1.x - q2.x).powi(2) + (q1.y - q2.y).powi(2)).sqrt();
                self.ratios.push(d1 / d0);
            }
        }
        if self.ratios.len() < MIN_POINTS {
            return Ok(None);
        }
        let s = median(&mut self.ratios) as f64;
        if !s.is_finite() || s <= 0.0 {
            return Ok(None);
        }
        // Its standard error: the spread of the log ratios (1.4826 × MAD), as for a median
        // (× 1.253) of as many independent values as points (the pairs share their points).
        let ln_s = s.ln() as f32;
        self.ratios.iter_mut().for_each(|r| *r = (r.ln() - ln_s).abs());
        let mad = median(&mut self.ratios) as f64;
        let stderr = 1.4826 * mad * 1.253 / (kept.len() as f64).sqrt();
        Ok(Some(Growth { scale: s, stderr }))
    }
}

/// The pyramid of `img` (with gradients) for [`lucas_kanade`]'s window and levels.
fn pyramid(img: &impl ToInputArray, out: &mut Vector<Mat>) -> opencv::Result<i32> {
    video::build_optical_flow_pyramid(
        img,
        out,
        Size::new(WINDOW_PX, WINDOW_PX),
        LEVELS,
        true,
        opencv::core::BORDER_REFLECT_101,
        opencv::core::BORDER_CONSTANT,
        true,
    )
}

/// Pyramidal Lucas–Kanade from `from` to `to` of `pts`, starting at (and writing to) `guess`.
fn lucas_kanade(
    from: &impl ToInputArray,
    to: &impl ToInputArray,
    pts: &Vector<Point2f>,
    guess: &mut Vector<Point2f>,
    status: &mut Vector<u8>,
    err: &mut Vector<f32>,
) -> opencv::Result<()> {
    let criteria = TermCriteria::new(opencv::core::TermCriteria_COUNT + opencv::core::TermCriteria_EPS, 20, 0.03)?;
    let win = Size::new(WINDOW_PX, WINDOW_PX);
    video::calc_optical_flow_pyr_lk(
        from,
        to,
        pts,
        guess,
        status,
        err,
        win,
        LEVELS,
        criteria,
        video::OPTFLOW_USE_INITIAL_FLOW,
        1e-4,
    )
}

/// The median of `v` (the upper one of an even count), reordering it.
fn median(v: &mut [f32]) -> f32 {
    let k = v.len() / 2;
    *v.select_nth_unstable_by(k, |a, b| a.total_cmp(b)).1
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::{Scalar, CV_8UC1};
    use opencv::imgproc;

    /// A textured grey frame: a smooth pattern of blobs, scaled by `s` about `(cx, cy)`.
    fn scene(s: f64, cx: f64, cy: f64) -> Mat {
        let (w, h) = (240, 180);
        let mut m = Mat::new_rows_cols_with_default(h, w, CV_8UC1, Scalar::all(0.0)).unwrap();
        for y in 0..h {
            for x in 0..w {
                // Texture coordinates before scaling.
                let (u, v) = ((x as f64 - cx) / s, (y as f64 - cy) / s);
                let val = 128.0 + 50.0 * (u / 5.0).sin() * (v / 7.0).cos() + 40.0 * ((u + v) / 11.0).sin();
                *m.at_2d_mut::<u8>(y, x).unwrap() = val.clamp(0.0, 255.0) as u8;
            }
        }
        let mut out = Mat::default();
        imgproc::gaussian_blur(&m, &mut out, Size::new(0, 0), 1.0, 0.0, opencv::core::BORDER_REPLICATE).unwrap();
        out
    }

    #[test]
    fn a_growing_texture_gives_its_scale_change() {
        let prev = scene(1.0, 120.0, 90.0);
        let b = BBox::from_centre(120.0, 90.0, 60.0, 40.0);
        for s in [0.95, 1.0, 1.04, 1.08] {
            let cur = scene(s, 120.0, 90.0);
            let got = FlowScale::default().estimate(&prev, &cur, &b, Vector2::zeros(), 8.0).unwrap().unwrap();
            assert!((got.scale - s).abs() < 0.005, "scale {s}: estimated {got:?}");
            // Its error is about what it says it is (and small on a clean texture).
            assert!(got.stderr < 0.005 && (got.scale.ln() - s.ln()).abs() < 3.0 * got.stderr + 1e-3, "{got:?}");
        }
    }

    #[test]
    fn a_shifted_and_grown_texture_with_the_shift_given() {
        let prev = scene(1.0, 100.0, 80.0);
        let cur = scene(1.05, 112.0, 86.0);
        let b = BBox::from_centre(100.0, 80.0, 50.0, 50.0);
        let got = FlowScale::default().estimate(&prev, &cur, &b, Vector2::new(12.0, 6.0), 8.0).unwrap().unwrap();
        assert!((got.scale - 1.05).abs() < 0.006, "estimated {got:?}");
    }

    #[test]
    fn small_or_flat_boxes_give_no_estimate() {
        let prev = scene(1.0, 120.0, 90.0);
        let small = BBox::from_centre(120.0, 90.0, 10.0, 8.0);
        assert!(FlowScale::default().estimate(&prev, &prev, &small, Vector2::zeros(), 16.0).unwrap().is_none());
        let flat = Mat::new_rows_cols_with_default(180, 240, CV_8UC1, Scalar::all(90.0)).unwrap();
        let b = BBox::from_centre(120.0, 90.0, 60.0, 40.0);
        assert!(FlowScale::default().estimate(&flat, &flat, &b, Vector2::zeros(), 8.0).unwrap().is_none());
    }
}
