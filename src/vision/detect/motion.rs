//! Motion detector: the previous frame is warped by the camera motion onto this one, and what
//! still differs — beyond `motion_threshold` grey levels — is a moving object. Morphology joins
//! the pieces and nearby pieces are joined ([`merge_nearby`]); each outer contour's bounding box
//! is a candidate. Works while the camera pans, because the background's motion is compensated
//! first.

use super::{DetectInput, Detection, Detector, Gate};
use crate::config::DetectorConfig;
use crate::error::{CvContext, Result};
use crate::geometry::BBox;
use opencv::core::{self, Mat, Point, Rect, Scalar, Size, Vector};
use opencv::imgproc;
use opencv::prelude::*;

/// Side of the square opening that removes isolated changed pixels (sensor noise), px.
const OPEN_KERNEL_PX: i32 = 3;
/// Side of the elliptic closing that joins a moving vehicle's pieces into one blob, px.
const CLOSE_KERNEL_PX: i32 = 9;

pub struct MotionBlobs {
    cfg: DetectorConfig,
    prev: Mat,
    warped: Mat,
    diff: Mat,
    mask: Mat,
    tmp: Mat,
    open_kernel: Mat,
    close_kernel: Mat,
}

impl MotionBlobs {
    pub fn new(cfg: DetectorConfig) -> Result<Self> {
        let open_kernel = imgproc::get_structuring_element(
            imgproc::MORPH_RECT,
            Size::new(OPEN_KERNEL_PX, OPEN_KERNEL_PX),
            Point::new(-1, -1),
        )
        .cv("motion: kernel")?;
        let close_kernel = imgproc::get_structuring_element(
            imgproc::MORPH_ELLIPSE,
            Size::new(CLOSE_KERNEL_PX, CLOSE_KERNEL_PX),
            Point::new(-1, -1),
        )
        .cv("motion: kernel")?;
        Ok(Self {
            cfg,
            prev: Mat::default(),
            warped: Mat::default(),
            diff: Mat::default(),
            mask: Mat::default(),
            tmp: Mat::default(),
            open_kernel,
            close_kernel,
        })
    }
}

/// Bounding boxes of the outer contours of a binary mask, with their fill share as the score.
pub fn blobs(mask: &impl opencv::core::ToInputArray, min_area: f64, offset: Point) -> Result<Vec<Detection>> {
    let mut contours: Vector<Vector<Point>> = Vector::new();
    imgproc::find_contours(mask, &mut contours, imgproc::RETR_EXTERNAL, imgproc::CHAIN_APPROX_SIMPLE, offset)
        .cv("finding blobs")?;
    let mut out = Vec::new();
    for c in contours.iter() {
        let r = imgproc::bounding_rect(&c).cv("blob box")?;
        let area = (r.width * r.height) as f64;
        if area < min_area {
            continue;
        }
        let fill = imgproc::contour_area(&c, false).cv("blob area")? / area;
        out.push(Detection::from_box(BBox::new(r.x as f64, r.y as f64, r.width as f64, r.height as f64), fill));
    }
    Ok(out)
}

/// Joins blobs that are parts of one object: a frame difference of a uniformly coloured vehicle
/// lights up its leading and trailing edges as two blobs a body-length apart. Two boxes join when
/// they overlap after each grows by half the larger side of the smaller one; repeated until
/// nothing joins. The score becomes the blobs' share of the joined box.
pub fn merge_nearby(mut found: Vec<Detection>) -> Vec<Detection> {
    let near = |a: &BBox, b: &BBox| {
        let small = if a.area() < b.area() { a } else { b };
        let g = 0.5 * small.w.max(small.h);
        a.x - g < b.x + b.w + g && b.x - g < a.x + a.w + g && a.y - g < b.y + b.h + g && b.y - g < a.y + a.h + g
    };
    let mut filled: Vec<f64> = found.iter().map(|d| d.score * d.bbox.area()).collect();
    'outer: loop {
        for i in 0..found.len() {
            for j in i + 1..found.len() {
                if near(&found[i].bbox, &found[j].bbox) {
                    let (a, b) = (found[i].bbox, found[j].bbox);
                    let x0 = a.x.min(b.x);
                    let y0 = a.y.min(b.y);
                    let u = BBox::new(x0, y0, (a.x + a.w).max(b.x + b.w) - x0, (a.y + a.h).max(b.y + b.h) - y0);
                    let fill = filled[i] + filled[j];
                    found.swap_remove(j);
                    filled.swap_remove(j);
                    found[i] = Detection::from_box(u, (fill / u.area().max(1.0)).min(1.0));
                    filled[i] = fill;
                    continue 'outer;
                }
            }
        }
        return found;
    }
}

impl Detector for MotionBlobs {
    fn name(&self) -> &'static str {
        "motion"
    }

    fn acquires(&self) -> bool {
        true
    }

    fn detect(&mut self, input: &DetectInput<'_>, gate: Option<&Gate>) -> Result<Vec<Detection>> {
        if self.prev.empty() || self.prev.size().cv("size")? != input.grey.size().cv("size")? {
            return Ok(Vec::new());
        }
        let t = input.image_from_prev;
        let m = crate::vision::affine_mat(&t, "motion: warp")?;
        let size = input.grey.size().cv("size")?;
        imgproc::warp_affine(
            &self.prev,
            &mut self.warped,
            &m,
            size,
            imgproc::INTER_LINEAR,
            core::BORDER_REPLICATE,
            Scalar::default(),
        )
        .cv("motion: warp")?;
        core::absdiff(input.grey, &self.warped, &mut self.diff).cv("motion: difference")?;
        // The strip the warp had no data for is not motion.
        let bx = (t.t.x.abs().ceil() as i32 + 2).min(size.width / 2);
        let by = (t.t.y.abs().ceil() as i32 + 2).min(size.height / 2);
        let inner = Rect::new(bx, by, size.width - 2 * bx, size.height - 2 * by);
        imgproc::threshold(&self.diff, &mut self.mask, self.cfg.motion_threshold, 255.0, imgproc::THRESH_BINARY)
            .cv("motion: threshold")?;
        imgproc::morphology_ex(
            &self.mask,
            &mut self.tmp,
            imgproc::MORPH_OPEN,
            &self.open_kernel,
            Point::new(-1, -1),
            1,
            core::BORDER_CONSTANT,
            Scalar::all(0.0),
        )
        .cv("motion: morphology")?;
        imgproc::morphology_ex(
            &self.tmp,
            &mut self.mask,
            imgproc::MORPH_CLOSE,
            &self.close_kernel,
            Point::new(-1, -1),
            2,
            core::BORDER_CONSTANT,
            Scalar::all(0.0),
        )
        .cv("motion: morphology")?;
        let roi = Mat::roi(&self.mask, inner).cv("motion: roi")?;
        let mut found = merge_nearby(blobs(&roi, self.cfg.motion_min_area_px, Point::new(inner.x, inner.y))?);
        super::retain_in_gate(&mut found, gate, self.cfg.search_margin_px);
        Ok(found)
    }

    fn seed(&mut self, _input: &DetectInput<'_>, _bbox: &BBox) -> Result<()> {
        Ok(())
    }

    fn accepted(&mut self, _input: &DetectInput<'_>, _det: &Detection) -> Result<()> {
        Ok(())
    }

    fn end_frame(&mut self, input: &DetectInput<'_>) -> Result<()> {
        input.grey.copy_to(&mut self.prev).cv("motion: remembering the frame")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edges_of_one_vehicle_join_and_distant_blobs_do_not() {
        let d = |x: f64, y: f64, w: f64, h: f64| Detection::from_box(BBox::new(x, y, w, h), 1.0);
        // Two 20×14 edge blobs 19 px apart (each grows by 10): one box 0…59 × 0…14.
        // A blob 100 px away stays apart.
        let out = merge_nearby(vec![d(0.0, 0.0, 20.0, 14.0), d(39.0, 0.0, 20.0, 14.0), d(160.0, 0.0, 20.0, 14.0)]);
        assert_eq!(out.len(), 2);
        let joined = out.iter().find(|o| o.bbox.x == 0.0).unwrap();
        assert_eq!((joined.bbox.w, joined.bbox.h), (59.0, 14.0));
        assert!((joined.score - 2.0 * 280.0 / (59.0 * 14.0)).abs() < 1e-12);
        // Gap 21 px > 2 × 10: apart.
        assert_eq!(merge_nearby(vec![d(0.0, 0.0, 20.0, 14.0), d(41.0, 0.0, 20.0, 14.0)]).len(), 2);
    }
}
