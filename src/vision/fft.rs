//! Fast Fourier transforms shared by the correlation filter and the camera-motion estimate.

use rustfft::num_complex::Complex32;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// Two-dimensional FFT on a row-major `w × h` buffer (rows, then columns through a transpose).
pub struct Fft2 {
    w: usize,
    h: usize,
    row: Arc<dyn Fft<f32>>,
    col: Arc<dyn Fft<f32>>,
    row_inv: Arc<dyn Fft<f32>>,
    col_inv: Arc<dyn Fft<f32>>,
    tr: Vec<Complex32>,
    scratch: Vec<Complex32>,
}

impl Fft2 {
    pub fn new(w: usize, h: usize) -> Self {
        Self::with_planner(&mut FftPlanner::new(), w, h)
    }

    /// As [`Fft2::new`], with `p`'s plans (a planner keeps every length it has planned, so a
    /// new size whose sides were seen before costs no planning).
    pub fn with_planner(p: &mut FftPlanner<f32>, w: usize, h: usize) -> Self {
        let (row, col, row_inv, col_inv) =
            (p.plan_fft_forward(w), p.plan_fft_forward(h), p.plan_fft_inverse(w), p.plan_fft_inverse(h));
        let scratch_len =
            [&row, &col, &row_inv, &col_inv].iter().map(|f| f.get_inplace_scratch_len()).max().unwrap_or(0);
        Self {
            w,
            h,
            row,
            col,
            row_inv,
            col_inv,
            tr: vec![Complex32::default(); w * h],
            scratch: vec![Complex32::default(); scratch_len],
        }
    }

    /// The transform's width and height.
    pub fn size(&self) -> (usize, usize) {
        (self.w, self.h)
    }

    /// The forward transform of a buffer whose rows from `rows` on are zero (their row
    /// transforms, zero, are skipped).
    pub fn forward_top_rows(&mut self, data: &mut [Complex32], rows: usize) {
        self.transform(data, rows, false);
    }

    pub fn run(&mut self, data: &mut [Complex32], inverse: bool) {
        self.transform(data, self.h, inverse);
    }

    /// Rows (the first `rows` of them), then columns through a transpose; the inverse scaled.
    fn transform(&mut self, data: &mut [Complex32], rows: usize, inverse: bool) {
        let (w, h) = (self.w, self.h);
        let (row, col) = if inverse { (&self.row_inv, &self.col_inv) } else { (&self.row, &self.col) };
        row.process_with_scratch(&mut data[..rows.min(h) * w], &mut self.scratch);
        transpose::transpose(data, &mut self.tr, w, h);
        col.process_with_scratch(&mut self.tr, &mut self.scratch);
        transpose::transpose(&self.tr, data, h, w);
        if inverse {
            let k = 1.0 / (w * h) as f32;
            data.iter_mut().for_each(|v| *v *= k);
        }
    }
}

/// The smallest n' ≥ n whose prime factors are 2, 3 and 5 (fast FFT lengths).
pub fn fft_friendly(n: usize) -> usize {
    (n.max(1)..)
        .find(|&m| {
            let mut k = m;
            for p in [2, 3, 5] {
                while k % p == 0 {
                    k /= p;
                }
            }
            k == 1
        })
        .expect("2-3-5 smooth numbers are unbounded")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fft_friendly_lengths() {
        assert_eq!(fft_friendly(7), 8);
        assert_eq!(fft_friendly(53), 54);
        assert_eq!(fft_friendly(64), 64);
        assert_eq!(fft_friendly(97), 100);
    }

    #[test]
    fn fft2_round_trip_and_a_known_transform() {
        let (w, h) = (6, 4);
        let mut f = Fft2::new(w, h);
        let orig: Vec<Complex32> = (0..w * h).map(|i| Complex32::new((i * 7 % 5) as f32, 0.0)).collect();
        let mut v = orig.clone();
        f.run(&mut v, false);
        // The DC term is the sum of the values.
        let sum: f32 = orig.iter().map(|c| c.re).sum();
        assert!((v[0].re - sum).abs() < 1e-4 && v[0].im.abs() < 1e-4);
        f.run(&mut v, true);
        for (a, b) in v.iter().zip(&orig) {
            assert!((a - b).norm() < 1e-4);
        }
    }
}
