//! Camera motion between consecutive frames, composed into `scene_from_image`.
//!
//! A turntable pan (a rotation about the vertical axis with a small field of view) moves the
//! background as a near-uniform image translation, so each frame's motion is measured by phase
//! correlation of the grey frames (`cv::phaseCorrelate`, sub-pixel, invariant to exposure
//! changes). The target's gated region is left out by a smooth hole in the correlation window,
//! so the followed vehicle — nearly still in the image — does not pull the estimate to zero.
//! The estimate's error enters the filter's process bound as `filter.ego_bound_px`.

use crate::config::EgoMotionConfig;
use crate::error::{CvContext, Result};
use crate::geometry::{Affine2, BBox};
use opencv::core::{self, Mat, Rect, Scalar, Size, CV_32F};
use opencv::imgproc;
use opencv::prelude::*;

/// One frame's camera motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EgoStep {
    /// Maps pixels of the previous frame to this frame: p_k = p_{k−1} + d.
    pub image_from_prev: Affine2,
    /// Maps this frame's pixels to the scene (the first frame's pixels).
    pub scene_from_image: Affine2,
    /// Phase-correlation peak response (0…1); low means the estimate was not trusted.
    pub response: f64,
    /// False when the response was too low and the previous motion was reused.
    pub trusted: bool,
}

/// Estimates and accumulates the camera motion.
pub struct EgoMotion {
    cfg: EgoMotionConfig,
    scale: f64,
    prev: Mat,
    cur: Mat,
    small: Mat,
    hann: Mat,
    window: Mat,
    hole: Mat,
    scene_from_image: Affine2,
    last_shift: (f64, f64),
}

impl EgoMotion {
    pub fn new(cfg: EgoMotionConfig) -> Self {
        Self {
            cfg,
            scale: 1.0,
            prev: Mat::default(),
            cur: Mat::default(),
            small: Mat::default(),
            hann: Mat::default(),
            window: Mat::default(),
            hole: Mat::default(),
            scene_from_image: Affine2::identity(),
            last_shift: (0.0, 0.0),
        }
    }

    pub fn scene_from_image(&self) -> Affine2 {
        self.scene_from_image
    }

    /// Restarts with this frame as the scene reference.
    pub fn reset(&mut self) {
        self.prev = Mat::default();
        self.scene_from_image = Affine2::identity();
        self.last_shift = (0.0, 0.0);
    }

    /// Measures the motion from the previous frame to `grey` (8-bit), leaving out `exclude`
    /// (image px of this frame). The first frame gives the identity.
    pub fn update(&mut self, grey: &Mat, exclude: Option<&BBox>) -> Result<EgoStep> {
        if !self.cfg.enabled {
            return Ok(EgoStep {
                image_from_prev: Affine2::identity(),
                scene_from_image: Affine2::identity(),
                response: 1.0,
                trusted: true,
            });
        }
        let (w, h) = (grey.cols(), grey.rows());
        let mut scale = 1.0;
        while (w as f64 * scale) > self.cfg.max_width_px as f64 {
            scale *= 0.5;
        }
        // Even sizes keep the FFT fast; phaseCorrelate needs float input.
        let sw = ((w as f64 * scale) as i32).max(16) & !1;
        let sh = ((h as f64 * scale) as i32).max(16) & !1;
        if scale != 1.0 || sw != w || sh != h {
            imgproc::resize(grey, &mut self.small, Size::new(sw, sh), 0.0, 0.0, imgproc::INTER_AREA)
                .cv("ego-motion: resizing")?;
            self.small.convert_to(&mut self.cur, CV_32F, 1.0, 0.0).cv("ego-motion: converting")?;
        } else {
            grey.convert_to(&mut self.cur, CV_32F, 1.0, 0.0).cv("ego-motion: converting")?;
        }
        let first = self.prev.empty() || self.prev.size().cv("size")? != self.cur.size().cv("size")?;
        if first || scale != self.scale {
            self.scale = scale;
            imgproc::create_hanning_window(&mut self.hann, Size::new(sw, sh), CV_32F).cv("ego-motion: window")?;
        }
        if first {
            std::mem::swap(&mut self.prev, &mut self.cur);
            return Ok(EgoStep {
                image_from_prev: Affine2::identity(),
                scene_from_image: self.scene_from_image,
                response: 1.0,
                trusted: true,
            });
        }
        // Correlation window: Hann × (1 − smooth hole over the target).
        let sx = sw as f64 / w as f64;
        let sy = sh as f64 / h as f64;
        let window: &Mat = match exclude {
            Some(b) => {
                let m = self.cfg.target_margin_px;
                let x0 = ((b.x - m) * sx).floor().max(0.0) as i32;
                let y0 = ((b.y - m) * sy).floor().max(0.0) as i32;
                let x1 = ((b.x + b.w + m) * sx).ceil().min(sw as f64) as i32;
                let y1 = ((b.y + b.h + m) * sy).ceil().min(sh as f64) as i32;
                if x1 > x0 && y1 > y0 {
                    self.hole =
                        Mat::new_rows_cols_with_default(sh, sw, CV_32F, Scalar::all(1.0)).cv("ego-motion: mask")?;
                    Mat::roi_mut(&mut self.hole, Rect::new(x0, y0, x1 - x0, y1 - y0))
                        .cv("ego-motion: hole")?
                        .set_to(&Scalar::all(0.0), &core::no_array())
                        .cv("ego-motion: hole")?;
                    let mut blurred = Mat::default();
                    imgproc::blur(
                        &self.hole,
                        &mut blurred,
                        Size::new(9, 9),
                        core::Point::new(-1, -1),
                        core::BORDER_REPLICATE,
                    )
                    .cv("ego-motion: hole")?;
                    core::multiply(&self.hann, &blurred, &mut self.window, 1.0, -1).cv("ego-motion: window")?;
                    &self.window
                } else {
                    &self.hann
                }
            }
            None => &self.hann,
        };
        let mut response = 0.0;
        let shift = imgproc::phase_correlate(&self.prev, &self.cur, window, Some(&mut response))
            .cv("ego-motion: phase correlation")?;
        let trusted = response.is_finite() && response >= self.cfg.min_response;
        let (dx, dy) = if trusted { (shift.x / sx, shift.y / sy) } else { self.last_shift };
        self.last_shift = (dx, dy);
        std::mem::swap(&mut self.prev, &mut self.cur);
        let image_from_prev = Affine2::translation(dx, dy);
        // A pixel p of this frame was at p − d in the previous one.
        self.scene_from_image = self.scene_from_image.compose(&image_from_prev.inverse().unwrap_or_default());
        Ok(EgoStep { image_from_prev, scene_from_image: self.scene_from_image, response, trusted })
    }
}
