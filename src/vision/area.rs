//! `cv::resize(…, INTER_AREA)` for an 8-bit grey image shrunk by a non-integer factor, with
//! OpenCV 4's arithmetic reproduced bit for bit but without its latency-bound inner loop.
//!
//! OpenCV's generic area decimation (`resizeArea_<uchar, float>`) walks, for every source row,
//! a table of (destination column, source column, weight) entries and adds each weighted pixel
//! into the destination column's running sum: one long chain of dependent float additions per
//! row, so the whole-frame windows of the anchor's coarse pose search spent most of their time
//! waiting on that chain. Here each destination column's horizontal sum is formed for several
//! source rows at once (independent chains, same order of additions within each), once per
//! source row even where OpenCV forms it twice (a row on the boundary of two output rows), and
//! the vertical sums are added in OpenCV's order. The weights are OpenCV's
//! (`computeResizeAreaTab`, in double, stored as float), and the result is rounded as its
//! `saturate_cast<uchar>(float)` does (to nearest, ties to even). Integer factors (OpenCV's
//! separate "fast" path), upscaling and other types go to OpenCV itself.

use crate::error::{CvContext, Result};
use opencv::core::{Mat, Scalar, Size, ToInputArray, CV_8UC1};
use opencv::imgproc;
use opencv::prelude::*;

/// Source rows whose horizontal sums are formed together (independent addition chains).
const ROWS: usize = 8;

/// One destination cell's run of source pixels along an axis: their first index, and weights.
struct Cell {
    first: usize,
    weights: Vec<f32>,
}

/// OpenCV's `computeResizeAreaTab` for one axis, grouped by destination cell: `ssize` source
/// px onto `dsize` cells of `scale` source px each. A cell's source indices are consecutive.
fn area_tab(ssize: i32, dsize: i32, scale: f64) -> Vec<Cell> {
    let mut tab = Vec::with_capacity(dsize as usize);
    for dx in 0..dsize {
        let fsx1 = dx as f64 * scale;
        let fsx2 = fsx1 + scale;
        let cell_width = scale.min(ssize as f64 - fsx1);
        let sx2 = (fsx2.floor() as i32).min(ssize - 1);
        let sx1 = (fsx1.ceil() as i32).min(sx2);
        let mut cell = Cell { first: sx1.max(0) as usize, weights: Vec::with_capacity(scale.ceil() as usize + 2) };
        if sx1 as f64 - fsx1 > 1e-3 {
            cell.first = (sx1 - 1) as usize;
            cell.weights.push(((sx1 as f64 - fsx1) / cell_width) as f32);
        }
        for _ in sx1..sx2 {
            cell.weights.push((1.0 / cell_width) as f32);
        }
        if fsx2 - sx2 as f64 > 1e-3 {
            cell.weights.push(((fsx2 - sx2 as f64).min(1.0).min(cell_width) / cell_width) as f32);
        }
        tab.push(cell);
    }
    tab
}

/// Reusable buffers of [`resize_area`].
#[derive(Default)]
pub struct AreaResizer {
    /// Horizontal sums, one row of `dst_w` per source row.
    rows: Vec<f32>,
    sums: Vec<f32>,
    /// ROWS source rows, interleaved by column, as float.
    lanes: Vec<[f32; ROWS]>,
}

impl AreaResizer {
    /// `dst` = `src` resized to `size` as `imgproc::resize(src, dst, size, 0, 0, INTER_AREA)`
    /// does, bit for bit (see the module's docs).
    pub fn resize<S: MatTraitConst + ToInputArray>(&mut self, src: &S, dst: &mut Mat, size: Size) -> Result<()> {
        let (sw, sh, dw, dh) = (src.cols(), src.rows(), size.width, size.height);
        // OpenCV's own choice of path (cv::resize → hal::resize).
        let generic = src.typ() == CV_8UC1 && dw > 0 && dh > 0 && sw > 0 && sh > 0 && (dw, dh) != (sw, sh) && {
            let (sx, sy) = (1.0 / (dw as f64 / sw as f64), 1.0 / (dh as f64 / sh as f64));
            let fast = (sx - sx.round()).abs() < f64::EPSILON && (sy - sy.round()).abs() < f64::EPSILON;
            sx >= 1.0 && sy >= 1.0 && !fast
        };
        if !generic {
            return imgproc::resize(src, dst, size, 0.0, 0.0, imgproc::INTER_AREA).cv("area resize");
        }
        let scale_x = 1.0 / (dw as f64 / sw as f64);
        let scale_y = 1.0 / (dh as f64 / sh as f64);
        let xtab = area_tab(sw, dw, scale_x);
        let ytab = area_tab(sh, dh, scale_y);
        let (sw, sh, dw, dh) = (sw as usize, sh as usize, dw as usize, dh as usize);
        self.rows.clear();
        self.rows.resize(sh * dw, 0.0);
        // Horizontal: every source row's cell sums, ROWS rows at a time: the rows' pixels
        // interleaved (`lanes[sx]` holds column sx of the ROWS rows), so each weight is one
        // ROWS-wide multiply-add, lane r being row r's own chain of additions.
        self.lanes.clear();
        self.lanes.resize(sw, [0.0; ROWS]);
        let mut y = 0;
        while y < sh {
            let n = ROWS.min(sh - y);
            for r in 0..n {
                let p = src.ptr((y + r) as i32).cv("area resize: source row")?;
                // SAFETY: a CV_8UC1 Mat's row holds `cols` bytes from its row pointer; `src` is
                // borrowed (not written) while the slice is read.
                let row = unsafe { std::slice::from_raw_parts(p, sw) };
                for (lane, &v) in self.lanes.iter_mut().zip(row) {
                    lane[r] = v as f32;
                }
            }
            let out = &mut self.rows[y * dw..(y + n) * dw];
            for (dx, cell) in xtab.iter().enumerate() {
                let mut acc = [0f32; ROWS];
                for (lane, &a) in self.lanes[cell.first..cell.first + cell.weights.len()].iter().zip(&cell.weights) {
                    for r in 0..ROWS {
                        acc[r] += lane[r] * a;
                    }
                }
                for r in 0..n {
                    out[r * dw + dx] = acc[r];
                }
            }
            y += n;
        }
        // Vertical: each output row adds its source rows' sums in order, then rounds.
        if dst.rows() != dh as i32 || dst.cols() != dw as i32 || dst.typ() != CV_8UC1 || !dst.is_continuous() {
            *dst =
                Mat::new_rows_cols_with_default(dh as i32, dw as i32, CV_8UC1, Scalar::all(0.0)).cv("area resize")?;
        }
        self.sums.clear();
        self.sums.resize(dw, 0.0);
        let out = dst.data_bytes_mut().cv("area resize: output")?;
        for (dy, cell) in ytab.iter().enumerate() {
            self.sums.fill(0.0);
            for (i, &b) in cell.weights.iter().enumerate() {
                let row = &self.rows[(cell.first + i) * dw..][..dw];
                for (s, v) in self.sums.iter_mut().zip(row) {
                    *s += b * v;
                }
            }
            for (o, s) in out[dy * dw..(dy + 1) * dw].iter_mut().zip(&self.sums) {
                *o = (s.round_ties_even() as i32).clamp(0, 255) as u8;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::Rect;

    /// A pseudo-random grey image (xorshift), with smooth and noisy parts.
    fn image(w: i32, h: i32, seed: u64) -> Mat {
        let mut s = seed.max(1);
        let mut m = Mat::new_rows_cols_with_default(h, w, CV_8UC1, Scalar::all(0.0)).unwrap();
        for y in 0..h {
            for x in 0..w {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                let v = if (x / 17 + y / 11) % 3 == 0 { (x * 3 + y * 5) % 256 } else { (s % 256) as i32 };
                *m.at_2d_mut::<u8>(y, x).unwrap() = v as u8;
            }
        }
        m
    }

    /// Equal to OpenCV's INTER_AREA, byte for byte, on whole images and on ROIs, over shrink
    /// factors from just under 1 to about 60, and on the paths left to OpenCV.
    #[test]
    fn matches_opencv_inter_area_exactly() {
        let big = image(1280, 720, 7);
        let mut r = AreaResizer::default();
        let cases: &[(Rect, i32, i32)] = &[
            (Rect::new(0, 0, 1280, 720), 35, 20),
            (Rect::new(0, 0, 1280, 720), 41, 23),
            (Rect::new(3, 5, 701, 455), 133, 86),
            (Rect::new(100, 50, 517, 389), 96, 72),
            (Rect::new(1, 1, 99, 77), 98, 76),
            (Rect::new(9, 2, 333, 201), 16, 10),
            (Rect::new(0, 0, 640, 360), 320, 180),
            (Rect::new(0, 0, 640, 360), 213, 120),
            (Rect::new(10, 10, 57, 36), 57, 36),
            (Rect::new(10, 10, 57, 36), 80, 50),
            (Rect::new(10, 10, 57, 36), 57, 20),
            (Rect::new(0, 0, 1280, 720), 21, 12),
            (Rect::new(500, 300, 7, 5), 3, 2),
            (Rect::new(500, 300, 7, 5), 1, 1),
        ];
        for (k, &(rect, w, h)) in cases.iter().enumerate() {
            let roi = Mat::roi(&big, rect).unwrap();
            let mut want = Mat::default();
            imgproc::resize(&roi, &mut want, Size::new(w, h), 0.0, 0.0, imgproc::INTER_AREA).unwrap();
            let mut got = Mat::default();
            r.resize(&roi, &mut got, Size::new(w, h)).unwrap();
            assert_eq!((got.cols(), got.rows()), (w, h), "case {k}");
            let (a, b) = (want.data_bytes().unwrap(), got.data_bytes().unwrap());
            let diff = a.iter().zip(b).filter(|(x, y)| x != y).count();
            assert_eq!(diff, 0, "case {k}: {rect:?} → {w}×{h}: {diff} px differ");
        }
        // Every size from a 97×61 window down, against OpenCV.
        let roi = Mat::roi(&big, Rect::new(31, 17, 97, 61)).unwrap();
        for w in 1..=97 {
            for h in (1..=61).step_by(5) {
                let mut want = Mat::default();
                imgproc::resize(&roi, &mut want, Size::new(w, h), 0.0, 0.0, imgproc::INTER_AREA).unwrap();
                let mut got = Mat::default();
                r.resize(&roi, &mut got, Size::new(w, h)).unwrap();
                assert_eq!(want.data_bytes().unwrap(), got.data_bytes().unwrap(), "97×61 → {w}×{h}");
            }
        }
    }
}
