//! Phase correlation of two windowed frames: the shift between them and the strength of its
//! peak, as `cv::phaseCorrelate` gives them (OpenCV 4.6, `imgproc/src/phasecorr.cpp`), on
//! rustfft.
//!
//! OpenCV forms both spectra with two real DFTs, then the normalised cross-power spectrum, its
//! inverse, the peak and a 5 × 5 weighted centroid around it. Here the two real frames go into
//! one complex FFT as its real and imaginary parts and are told apart by the transform's
//! symmetry, so a frame costs two complex FFTs instead of three transforms and OpenCV's
//! per-element spectrum helpers (which work in double precision; 0.5–0.7 ms on a 160 × 120
//! frame, a tenth of the tracker's time on a 320 × 240 clip). The arithmetic differs in rounding
//! only: the tests hold the two to 10⁻³ px and 10⁻³ of the response.

use crate::vision::fft::{fft_friendly, Fft2};
use rustfft::num_complex::Complex32;

/// The side of the weighted centroid around the peak (as OpenCV's).
const CENTROID_SIDE: usize = 5;

/// Buffers of the phase correlation (reused while the frame size stays).
#[derive(Default)]
pub struct PhaseCorrelation {
    fft: Option<Fft2>,
    /// Padded size (OpenCV's `getOptimalDFTSize`: the next 2·3·5-smooth length).
    size: (usize, usize),
    z: Vec<Complex32>,
    c: Vec<Complex32>,
    surface: Vec<f32>,
}

impl PhaseCorrelation {
    /// The shift of `b` relative to `a` (both `w × h`, row-major, already windowed) and the
    /// peak's response (1 for a pure shift of a periodic frame), as
    /// `cv::phaseCorrelate(a, b, no window)`: frames of other than 2·3·5-smooth sides are padded
    /// with zeros.
    pub fn run(&mut self, a: &[f32], b: &[f32], w: usize, h: usize) -> ((f64, f64), f64) {
        assert!(a.len() == w * h && b.len() == w * h, "phase correlation: frames of {w}x{h} px expected");
        let (pw, ph) = (fft_friendly(w), fft_friendly(h));
        if self.size != (pw, ph) || self.fft.is_none() {
            self.fft = Some(Fft2::new(pw, ph));
            self.size = (pw, ph);
            self.z = vec![Complex32::default(); pw * ph];
            self.c = vec![Complex32::default(); pw * ph];
            self.surface = vec![0.0; pw * ph];
        }
        let fft = self.fft.as_mut().expect("planned above");
        self.z.fill(Complex32::default());
        for y in 0..h {
            let row = &mut self.z[y * pw..y * pw + w];
            for ((z, &p), &q) in row.iter_mut().zip(&a[y * w..(y + 1) * w]).zip(&b[y * w..(y + 1) * w]) {
                *z = Complex32::new(p, q);
            }
        }
        fft.run(&mut self.z, false);
        // Z = A + iB with A, B the spectra of real frames: A(k) = (Z(k) + Z*(−k)) / 2 and
        // B(k) = (Z(k) − Z*(−k)) / 2i. The cross-power A·B* normalised to unit magnitude (with
        // OpenCV's ε: P·|P| / (|P|² + ε)).
        for ky in 0..ph {
            let my = if ky == 0 { 0 } else { ph - ky };
            let (row, mirror) = (&self.z[ky * pw..(ky + 1) * pw], &self.z[my * pw..(my + 1) * pw]);
            for (kx, (c, zk)) in self.c[ky * pw..(ky + 1) * pw].iter_mut().zip(row).enumerate() {
                let zm = mirror[if kx == 0 { 0 } else { pw - kx }].conj();
                let fa = (zk + zm) * 0.5;
                let fb = (zk - zm) * Complex32::new(0.0, -0.5);
                let p = fa * fb.conj();
                let mag = p.norm();
                *c = p * (mag / (mag * mag + f32::EPSILON));
            }
        }
        fft.run(&mut self.c, true);
        // The correlation surface with the zero shift in the middle (OpenCV's fftShift), scaled
        // as OpenCV's unscaled inverse divided by the frame's area.
        let (hx, hy) = (pw / 2, ph / 2);
        for y in 0..ph {
            let (src, to) = (&self.c[y * pw..(y + 1) * pw], (y + hy) % ph);
            let dst = &mut self.surface[to * pw..(to + 1) * pw];
            // Column x goes to (x + hx) mod pw: the row's two parts swap.
            for (d, v) in dst[hx..].iter_mut().zip(&src[..pw - hx]) {
                *d = v.re;
            }
            for (d, v) in dst[..hx].iter_mut().zip(&src[pw - hx..]) {
                *d = v.re;
            }
        }
        // The first highest value (row-major, as minMaxLoc), then the centroid of the 5 × 5
        // values around it, clipped to the surface.
        let mut peak = 0;
        for (i, v) in self.surface.iter().enumerate() {
            if *v > self.surface[peak] {
                peak = i;
            }
        }
        let (px, py) = (peak % pw, peak / pw);
        let r = CENTROID_SIDE / 2;
        let (x0, x1) = (px.saturating_sub(r), (px + r).min(pw - 1));
        let (y0, y1) = (py.saturating_sub(r), (py + r).min(ph - 1));
        let (mut cx, mut cy, mut sum) = (0.0f64, 0.0f64, 0.0f64);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let v = self.surface[y * pw + x] as f64;
                cx += x as f64 * v;
                cy += y as f64 * v;
                sum += v;
            }
        }
        let response = sum;
        let sum = sum + f64::EPSILON;
        let shift = (pw as f64 / 2.0 - cx / sum, ph as f64 / 2.0 - cy / sum);
        (shift, response)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::{Mat, CV_32F};
    use opencv::imgproc;
    use opencv::prelude::*;
    use rand::{Rng, SeedableRng};

    /// A random texture (noise smoothed over 3 × 3 px), `w × h`, moved by `(dx, dy)` px (bilinear).
    fn texture(seed: u64, w: usize, h: usize, dx: f64, dy: f64) -> Vec<f32> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let (bw, bh, m) = (w + 24, h + 24, 12.0);
        let noise: Vec<f64> = (0..bw * bh).map(|_| rng.gen_range(0.0..255.0)).collect();
        let smooth = |x: usize, y: usize| {
            let mut s = 0.0;
            for j in y.saturating_sub(1)..=(y + 1).min(bh - 1) {
                for i in x.saturating_sub(1)..=(x + 1).min(bw - 1) {
                    s += noise[j * bw + i];
                }
            }
            s / 9.0
        };
        let big: Vec<f64> = (0..bw * bh).map(|i| smooth(i % bw, i / bw)).collect();
        let mut v = Vec::with_capacity(w * h);
        for y in 0..h {
            for x in 0..w {
                let (u, t) = (x as f64 - dx + m, y as f64 - dy + m);
                let (x0, y0) = (u.floor() as usize, t.floor() as usize);
                let (fx, fy) = (u - u.floor(), t - t.floor());
                let at = |i: usize, j: usize| big[j * bw + i];
                let top = at(x0, y0) * (1.0 - fx) + at(x0 + 1, y0) * fx;
                let bottom = at(x0, y0 + 1) * (1.0 - fx) + at(x0 + 1, y0 + 1) * fx;
                v.push((top * (1.0 - fy) + bottom * fy) as f32);
            }
        }
        v
    }

    fn mat(v: &[f32], w: usize, h: usize) -> Mat {
        Mat::new_rows_cols_with_data(h as i32, w as i32, v).unwrap().clone_pointee()
    }

    /// Against OpenCV's own `phaseCorrelate`, the reference it replaces, on windowed textures
    /// moved by whole and fractional shifts, at sizes that need no padding and sizes that do.
    #[test]
    fn agrees_with_opencv_phase_correlate() {
        let mut pc = PhaseCorrelation::default();
        for (i, &(w, h, dx, dy)) in [
            (160, 120, 3.0, -2.0),
            (160, 120, -0.4, 1.7),
            (120, 66, 5.25, 0.5),
            (97, 61, -1.0, -0.75),
            (160, 90, 0.0, 0.0),
        ]
        .iter()
        .enumerate()
        {
            let mut win = Mat::default();
            imgproc::create_hanning_window(&mut win, opencv::core::Size::new(w as i32, h as i32), CV_32F).unwrap();
            let wv = win.data_typed::<f32>().unwrap().to_vec();
            let a: Vec<f32> = texture(i as u64, w, h, 0.0, 0.0).iter().zip(&wv).map(|(p, q)| p * q).collect();
            let b: Vec<f32> = texture(i as u64, w, h, dx, dy).iter().zip(&wv).map(|(p, q)| p * q).collect();
            let mut resp = 0.0;
            let want =
                imgproc::phase_correlate(&mat(&a, w, h), &mat(&b, w, h), &Mat::default(), Some(&mut resp)).unwrap();
            let (got, got_resp) = pc.run(&a, &b, w, h);
            assert!(
                (got.0 - want.x).abs() < 1e-3 && (got.1 - want.y).abs() < 1e-3,
                "{w}x{h} moved ({dx}, {dy}): ours {got:?}, OpenCV ({}, {})",
                want.x,
                want.y
            );
            assert!((got_resp - resp).abs() < 1e-3, "{w}x{h}: response {got_resp} vs OpenCV {resp}");
            // And the shift is the one applied (to the centroid's accuracy on a windowed frame).
            assert!((got.0 - dx).abs() < 0.35 && (got.1 - dy).abs() < 0.35, "{w}x{h}: {got:?} vs ({dx}, {dy})");
        }
    }
}
