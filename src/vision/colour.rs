//! A colour model of the target that never learns (DESIGN.md §4, "the premise"): the hue ×
//! saturation histogram of the first frame's box, compared with a box's by the Bhattacharyya
//! distance (0: the same distribution, 1: disjoint). Its failure mode differs from the grey
//! templates': it ignores the spatial layout that lets a template lock onto road texture, and a
//! template that learned an occluder or the road is still compared against the first frame's
//! colours.

use crate::error::{CvContext, Result};
use crate::geometry::BBox;
use opencv::core::{self, Mat, Vector};
use opencv::imgproc;
use opencv::prelude::*;

/// Hue bins (OpenCV's H is 0–180).
const HUE_BINS: i32 = 16;
/// Saturation bins (0–256).
const SAT_BINS: i32 = 8;
/// A box narrower or lower than this (px, after clipping to the frame) has no histogram.
const MIN_SIDE_PX: i32 = 2;

#[derive(Default)]
pub struct ColourModel {
    /// The first frame's histogram (empty until seeded).
    reference: Mat,
    hsv: Mat,
    hist: Mat,
}

impl ColourModel {
    pub fn is_seeded(&self) -> bool {
        !self.reference.empty()
    }

    /// Takes `b`'s colours in `bgr` as the target's, for good.
    pub fn seed(&mut self, bgr: &Mat, b: &BBox) -> Result<()> {
        if histogram(bgr, b, &mut self.hsv, &mut self.hist)? {
            self.reference = self.hist.clone();
        }
        Ok(())
    }

    /// The Bhattacharyya distance (0…1) between the first frame's colours and `b`'s; None when
    /// unseeded or `b` lies (almost) outside the frame.
    pub fn distance(&mut self, bgr: &Mat, b: &BBox) -> Result<Option<f64>> {
        if !self.is_seeded() || !histogram(bgr, b, &mut self.hsv, &mut self.hist)? {
            return Ok(None);
        }
        let d = imgproc::compare_hist(&self.reference, &self.hist, imgproc::HISTCMP_BHATTACHARYYA)
            .cv("colour: comparing histograms")?;
        Ok(d.is_finite().then_some(d.clamp(0.0, 1.0)))
    }

    /// The least distance (0…1) of the eight boxes beside `b` (its size, shifted by
    /// (w·cos θ, h·sin θ) for θ in steps of 45°) from the first frame's colours; None when
    /// unseeded or every one lies (almost) outside the frame. A box on the target is nearer the
    /// first frame's colours than any box beside it; one beside the target has the target in a
    /// box beside it, and one on the road has the road beside it.
    pub fn least_beside(&mut self, bgr: &Mat, b: &BBox) -> Result<Option<f64>> {
        let mut least: Option<f64> = None;
        for k in 0..8 {
            let (sin, cos) = (k as f64 * std::f64::consts::FRAC_PI_4).sin_cos();
            let beside = BBox { x: b.x + b.w * cos, y: b.y + b.h * sin, ..*b };
            if let Some(d) = self.distance(bgr, &beside)? {
                least = Some(least.map_or(d, |l| l.min(d)));
            }
        }
        Ok(least)
    }
}

/// The H×S histogram of `b` (clipped to the frame) into `hist`; false when too little is left.
fn histogram(bgr: &Mat, b: &BBox, hsv: &mut Mat, hist: &mut Mat) -> Result<bool> {
    if !b.is_valid() {
        return Ok(false);
    }
    let Some(r) = crate::vision::pixel_rect(b, bgr.cols(), bgr.rows()) else { return Ok(false) };
    if r.width < MIN_SIDE_PX || r.height < MIN_SIDE_PX {
        return Ok(false);
    }
    let roi = Mat::roi(bgr, r).cv("colour: box")?;
    imgproc::cvt_color(&roi, hsv, imgproc::COLOR_BGR2HSV, 0).cv("colour: HSV")?;
    let images: Vector<Mat> = Vector::from_iter([hsv.clone()]);
    imgproc::calc_hist(
        &images,
        &Vector::from_slice(&[0, 1]),
        &core::no_array(),
        hist,
        &Vector::from_slice(&[HUE_BINS, SAT_BINS]),
        &Vector::from_slice(&[0.0f32, 180.0, 0.0, 256.0]),
        false,
    )
    .cv("colour: histogram")?;
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::Rect;
    use opencv::core::{Scalar, CV_8UC3};

    /// A 60×40 frame: a red 20×20 square on a blue background (BGR).
    fn frame() -> Mat {
        let mut m = Mat::new_rows_cols_with_default(40, 60, CV_8UC3, Scalar::new(200.0, 40.0, 20.0, 0.0)).unwrap();
        imgproc::rectangle(
            &mut m,
            Rect::new(10, 10, 20, 20),
            Scalar::new(20.0, 30.0, 210.0, 0.0),
            -1,
            imgproc::LINE_8,
            0,
        )
        .unwrap();
        m
    }

    #[test]
    fn the_seed_box_matches_itself_and_another_colour_is_far() {
        let f = frame();
        let mut c = ColourModel::default();
        assert_eq!(c.distance(&f, &BBox::new(10.0, 10.0, 20.0, 20.0)).unwrap(), None, "unseeded");
        c.seed(&f, &BBox::new(10.0, 10.0, 20.0, 20.0)).unwrap();
        let same = c.distance(&f, &BBox::new(12.0, 12.0, 16.0, 16.0)).unwrap().unwrap();
        assert!(same < 0.05, "inside the red square: {same}");
        let other = c.distance(&f, &BBox::new(35.0, 5.0, 20.0, 20.0)).unwrap().unwrap();
        assert!(other > 0.9, "blue background: {other}");
        let half = c.distance(&f, &BBox::new(20.0, 10.0, 20.0, 20.0)).unwrap().unwrap();
        assert!(same < half && half < other, "half on the square: {half}");
        assert_eq!(c.distance(&f, &BBox::new(59.5, 10.0, 20.0, 20.0)).unwrap(), None, "outside the frame");
    }

    /// The light changes: half the red square turns orange and the background turns from blue to
    /// green. The square's box is then past the bar, but nearer the first frame's colours than
    /// any box beside it; a box half off the square has the square beside it.
    #[test]
    fn the_boxes_beside_a_box_on_the_target_hold_less_of_its_colours() {
        let mut c = ColourModel::default();
        assert_eq!(c.least_beside(&frame(), &BBox::new(10.0, 10.0, 20.0, 20.0)).unwrap(), None, "unseeded");
        c.seed(&frame(), &BBox::new(10.0, 10.0, 20.0, 20.0)).unwrap();
        let mut later = Mat::new_rows_cols_with_default(80, 100, CV_8UC3, Scalar::new(40.0, 200.0, 20.0, 0.0)).unwrap();
        for (rect, bgr) in
            [(Rect::new(40, 30, 20, 20), (20.0, 30.0, 210.0)), (Rect::new(40, 30, 20, 12), (20.0, 140.0, 230.0))]
        {
            imgproc::rectangle(&mut later, rect, Scalar::new(bgr.0, bgr.1, bgr.2, 0.0), -1, imgproc::LINE_8, 0)
                .unwrap();
        }
        let on = BBox::new(40.0, 30.0, 20.0, 20.0);
        let d = c.distance(&later, &on).unwrap().unwrap();
        let beside = c.least_beside(&later, &on).unwrap().unwrap();
        assert!(d > 0.5 && beside > d + 0.05, "on the square: {d}, beside it: {beside}");
        let off = BBox::new(50.0, 30.0, 20.0, 20.0);
        let (d, beside) = (c.distance(&later, &off).unwrap().unwrap(), c.least_beside(&later, &off).unwrap().unwrap());
        assert!(beside < d, "half off the square: {d}, the square beside it: {beside}");
        // Beside a box in the frame's corner only three boxes lie in the frame; a box past the
        // corner has none.
        assert!(c.least_beside(&later, &BBox::new(0.0, 0.0, 20.0, 20.0)).unwrap().is_some());
        assert_eq!(c.least_beside(&later, &BBox::new(130.0, 110.0, 20.0, 20.0)).unwrap(), None);
    }
}
