//! A colour model of the target that never learns (DESIGN.md §4, "the premise"): the hue ×
//! saturation histogram of the first frame's box, compared with a box's by the Bhattacharyya
//! distance (0: the same distribution, 1: disjoint). Its failure mode differs from the grey
//! templates': it ignores the spatial layout that lets a template lock onto road texture, and a
//! template that learned an occluder or the road is still compared against the first frame's
//! colours.

use crate::error::{CvContext, Result};
use crate::geometry::BBox;
use opencv::core::{self, Mat, Size, Vector};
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
    /// The region around a box, sampled (the boxes beside it).
    sampled: Mat,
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

    /// How much farther from the first frame's colours the nearest of the eight boxes beside
    /// `b` lies than `b` itself (−1…1): the boxes are `b`'s size, shifted by (w·cos θ, h·sin θ)
    /// for θ in steps of 45°. A box on the target is nearer the first frame's colours than any
    /// box beside it; one beside the target has the target in a box beside it, and one on the
    /// road has the road beside it. The region the nine boxes cover is sampled once, every k-th
    /// pixel (k = the short side / [`BESIDE_GRID_SIDE`], 1…[`BESIDE_MAX_STRIDE`]), and `b` is
    /// measured on the same samples as the boxes beside it. None when unseeded, `b` lies
    /// (almost) outside the frame, or every box beside it does.
    pub fn beside_margin(&mut self, bgr: &Mat, b: &BBox) -> Result<Option<f64>> {
        if !self.is_seeded() || !b.is_valid() {
            return Ok(None);
        }
        let region = BBox { x: b.x - b.w, y: b.y - b.h, w: 3.0 * b.w, h: 3.0 * b.h };
        let Some(r) = crate::vision::pixel_rect(&region, bgr.cols(), bgr.rows()) else { return Ok(None) };
        let k = ((b.w.min(b.h) / BESIDE_GRID_SIDE).floor() as i32).clamp(1, BESIDE_MAX_STRIDE);
        let roi = Mat::roi(bgr, r).cv("colour: the boxes beside")?;
        if k > 1 {
            let size = Size::new((r.width / k).max(1), (r.height / k).max(1));
            imgproc::resize(&roi, &mut self.sampled, size, 0.0, 0.0, imgproc::INTER_NEAREST)
                .cv("colour: sampling the boxes beside")?;
            imgproc::cvt_color(&self.sampled, &mut self.hsv, imgproc::COLOR_BGR2HSV, 0).cv("colour: HSV")?;
        } else {
            // Every pixel: converted where it is, without a copy first.
            imgproc::cvt_color(&roi, &mut self.hsv, imgproc::COLOR_BGR2HSV, 0).cv("colour: HSV")?;
        }
        // A box in the sampled region's pixels.
        let (sx, sy) = (self.hsv.cols() as f64 / r.width as f64, self.hsv.rows() as f64 / r.height as f64);
        let local =
            |x: &BBox| BBox { x: (x.x - r.x as f64) * sx, y: (x.y - r.y as f64) * sy, w: x.w * sx, h: x.h * sy };
        let Some(own) = hsv_distance(&self.reference, &self.hsv, &local(b), &mut self.hist)? else { return Ok(None) };
        let mut least: Option<f64> = None;
        for n in 0..8 {
            let (sin, cos) = (n as f64 * std::f64::consts::FRAC_PI_4).sin_cos();
            let beside = BBox { x: b.x + b.w * cos, y: b.y + b.h * sin, ..*b };
            if let Some(d) = hsv_distance(&self.reference, &self.hsv, &local(&beside), &mut self.hist)? {
                least = Some(least.map_or(d, |l| l.min(d)));
            }
        }
        Ok(least.map(|l| l - own))
    }
}

/// A box's short side spans at least this many samples when the boxes beside it are measured.
const BESIDE_GRID_SIDE: f64 = 20.0;
/// The largest sampling stride of the boxes beside, px.
const BESIDE_MAX_STRIDE: i32 = 8;

/// The Bhattacharyya distance (0…1) of `reference` from the H×S histogram of `b` in `hsv` (an
/// HSV image; `b` clipped to it); None when too little of `b` is left.
fn hsv_distance(reference: &Mat, hsv: &Mat, b: &BBox, hist: &mut Mat) -> Result<Option<f64>> {
    let Some(r) = crate::vision::pixel_rect(b, hsv.cols(), hsv.rows()) else { return Ok(None) };
    if r.width < MIN_SIDE_PX || r.height < MIN_SIDE_PX {
        return Ok(None);
    }
    // hs_histogram copies the region it is given: no copy of its own first.
    let roi = Mat::roi(hsv, r).cv("colour: box")?;
    hs_histogram(&roi, hist)?;
    let d =
        imgproc::compare_hist(reference, hist, imgproc::HISTCMP_BHATTACHARYYA).cv("colour: comparing histograms")?;
    Ok(d.is_finite().then_some(d.clamp(0.0, 1.0)))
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
    hs_histogram(hsv, hist)?;
    Ok(true)
}

/// The H×S histogram of all of `hsv` (an HSV image, or a region of one: copied) into `hist`.
fn hs_histogram(hsv: &impl MatTraitConst, hist: &mut Mat) -> Result<()> {
    let images: Vector<Mat> = Vector::from_iter([hsv.try_clone().cv("colour: histogram")?]);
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
    Ok(())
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
        assert_eq!(c.beside_margin(&frame(), &BBox::new(10.0, 10.0, 20.0, 20.0)).unwrap(), None, "unseeded");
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
        let margin = c.beside_margin(&later, &on).unwrap().unwrap();
        assert!(d > 0.5 && margin > 0.05, "on the square: {d}, the nearest box beside {margin} farther");
        let off = BBox::new(50.0, 30.0, 20.0, 20.0);
        let margin = c.beside_margin(&later, &off).unwrap().unwrap();
        assert!(margin < 0.0, "half off the square, the square beside it: {margin}");
        // Sampled every 2nd pixel (a short side of 40 px): the same verdicts.
        let big = |b: &BBox| BBox::new(b.x * 2.0, b.y * 2.0, b.w * 2.0, b.h * 2.0);
        let mut large = Mat::default();
        imgproc::resize(&later, &mut large, Size::new(200, 160), 0.0, 0.0, imgproc::INTER_NEAREST).unwrap();
        assert!(c.beside_margin(&large, &big(&on)).unwrap().unwrap() > 0.05);
        assert!(c.beside_margin(&large, &big(&off)).unwrap().unwrap() < 0.0);
        // Beside a box in the frame's corner only three boxes lie in the frame; a box past the
        // corner has none.
        assert!(c.beside_margin(&later, &BBox::new(0.0, 0.0, 20.0, 20.0)).unwrap().is_some());
        assert_eq!(c.beside_margin(&later, &BBox::new(130.0, 110.0, 20.0, 20.0)).unwrap(), None);
    }
}
