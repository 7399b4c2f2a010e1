//! Colour detector: pixels inside an HSV range (the paper's target is a yellow vehicle),
//! cleaned by morphology, each blob a candidate.

use super::{motion::blobs, DetectInput, Detection, Detector, Gate};
use crate::config::DetectorConfig;
use crate::error::{CvContext, Result};
use crate::geometry::BBox;
use opencv::core::{self, Mat, Point, Scalar, Size};
use opencv::imgproc;

/// Side of the elliptic closing that fills a coloured vehicle's gaps (windows, shadows), px.
const CLOSE_KERNEL_PX: i32 = 5;

pub struct ColorBlobs {
    cfg: DetectorConfig,
    hsv: Mat,
    mask: Mat,
    tmp: Mat,
    kernel: Mat,
}

impl ColorBlobs {
    pub fn new(cfg: DetectorConfig) -> Result<Self> {
        let kernel = imgproc::get_structuring_element(
            imgproc::MORPH_ELLIPSE,
            Size::new(CLOSE_KERNEL_PX, CLOSE_KERNEL_PX),
            Point::new(-1, -1),
        )
        .cv("color: kernel")?;
        Ok(Self { cfg, hsv: Mat::default(), mask: Mat::default(), tmp: Mat::default(), kernel })
    }
}

impl Detector for ColorBlobs {
    fn name(&self) -> &'static str {
        "color"
    }

    fn acquires(&self) -> bool {
        true
    }

    fn detect(&mut self, input: &DetectInput<'_>, gate: Option<&Gate>) -> Result<Vec<Detection>> {
        imgproc::cvt_color(input.bgr, &mut self.hsv, imgproc::COLOR_BGR2HSV, 0).cv("color: HSV")?;
        let [l0, l1, l2] = self.cfg.color_hsv_low;
        let [h0, h1, h2] = self.cfg.color_hsv_high;
        core::in_range(&self.hsv, &Scalar::new(l0, l1, l2, 0.0), &Scalar::new(h0, h1, h2, 0.0), &mut self.mask)
            .cv("color: range")?;
        imgproc::morphology_ex(
            &self.mask,
            &mut self.tmp,
            imgproc::MORPH_CLOSE,
            &self.kernel,
            Point::new(-1, -1),
            1,
            core::BORDER_CONSTANT,
            Scalar::all(0.0),
        )
        .cv("color: morphology")?;
        let mut found = blobs(&self.tmp, self.cfg.motion_min_area_px, Point::new(0, 0))?;
        super::retain_in_gate(&mut found, gate, self.cfg.search_margin_px);
        Ok(found)
    }

    fn seed(&mut self, _input: &DetectInput<'_>, _bbox: &BBox) -> Result<()> {
        Ok(())
    }

    fn accepted(&mut self, _input: &DetectInput<'_>, _det: &Detection) -> Result<()> {
        Ok(())
    }
}
