//! Motion detector: the previous frame is warped by the camera motion onto this one, and what
//! still differs — beyond `motion_threshold` grey levels — is a moving object. Morphology joins
//! the pieces; each outer contour's bounding box is a candidate. Works while the camera pans,
//! because the background's motion is compensated first.

use super::{DetectInput, Detection, Detector, Gate};
use crate::config::DetectorConfig;
use crate::error::{CvContext, Result};
use crate::geometry::BBox;
use opencv::core::{self, Mat, Point, Rect, Scalar, Size, Vector};
use opencv::imgproc;
use opencv::prelude::*;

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
        let open_kernel = imgproc::get_structuring_element(imgproc::MORPH_RECT, Size::new(3, 3), Point::new(-1, -1))
            .cv("motion: kernel")?;
        let close_kernel =
            imgproc::get_structuring_element(imgproc::MORPH_ELLIPSE, Size::new(9, 9), Point::new(-1, -1))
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

impl Detector for MotionBlobs {
    fn name(&self) -> &'static str {
        "motion"
    }

    fn detect(&mut self, input: &DetectInput<'_>, gate: Option<&Gate>) -> Result<Vec<Detection>> {
        if self.prev.empty() || self.prev.size().cv("size")? != input.grey.size().cv("size")? {
            return Ok(Vec::new());
        }
        let t = input.image_from_prev;
        let m = Mat::from_slice_2d(&[[t.m[(0, 0)], t.m[(0, 1)], t.t.x], [t.m[(1, 0)], t.m[(1, 1)], t.t.y]])
            .cv("motion: warp")?;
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
        let mut found = blobs(&roi, self.cfg.motion_min_area_px, Point::new(inner.x, inner.y))?;
        if let Some(g) = gate {
            found.retain(|d| {
                (d.centre.x - g.centre.x).abs() <= g.half.x + self.cfg.search_margin_px
                    && (d.centre.y - g.centre.y).abs() <= g.half.y + self.cfg.search_margin_px
            });
        }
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
