//! The vision front end (OpenCV): camera motion, the detectors behind one trait, the long-term
//! appearance memory, and the overlay drawn on annotated frames.

pub mod area;
pub mod colour;
pub mod detect;
pub mod egomotion;
pub mod extent;
pub mod fft;
pub mod flowscale;
pub mod memory;
pub mod moving;
pub mod ncc;
pub mod overlay;
pub mod phasecorr;
pub mod pose;
#[cfg(test)]
pub(crate) mod testing;

use crate::error::{CvContext, Result};
use crate::geometry::{Affine2, BBox};
use opencv::core::{Mat, Rect};

/// `a` as OpenCV's 2 × 3 matrix for `warp_affine` (`what` names the step in an error).
pub fn affine_mat(a: &Affine2, what: &str) -> Result<Mat> {
    Mat::from_slice_2d(&[[a.m[(0, 0)], a.m[(0, 1)], a.t.x], [a.m[(1, 0)], a.m[(1, 1)], a.t.y]]).cv(what)
}

/// The whole pixels `b` covers, clipped to a `w × h` frame; None when nothing is left.
pub fn pixel_rect(b: &BBox, w: i32, h: i32) -> Option<Rect> {
    let x0 = (b.x.floor() as i32).max(0);
    let y0 = (b.y.floor() as i32).max(0);
    let x1 = ((b.x + b.w).ceil() as i32).min(w);
    let y1 = ((b.y + b.h).ceil() as i32).min(h);
    (x1 > x0 && y1 > y0).then(|| Rect::new(x0, y0, x1 - x0, y1 - y0))
}
