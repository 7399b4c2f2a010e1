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
}
