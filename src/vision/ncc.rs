//! Normalised cross-correlation: the matcher of the anchor's pose search ([`Ncc`]), and the
//! peaks of NCC maps, shared by the template detectors and the camera-motion estimate.

use crate::error::{CvContext, Result};
use crate::vision::fft::{fft_friendly, Fft2};
use opencv::core::{Mat, CV_32F};
use opencv::prelude::*;
use rustfft::num_complex::Complex32;
use rustfft::FftPlanner;

/// Transforms kept for the sizes last used (a pose search looks at three window sizes).
const KEPT_PLANS: usize = 4;

/// OpenCV's `TM_CCOEFF_NORMED` of templates over one image (both f32 grey), through FFTs that
/// share the image's spectrum: the image is transformed once ([`Ncc::set_image`]), and every
/// two templates cost one forward and one inverse transform ([`Ncc::match_two`]), where
/// `imgproc::match_template` transforms the image, the template and the product on each call.
/// The anchor's pose search matches some 40 templates on one window.
///
/// Two real templates a, b ride in one complex transform Z = F(a + i·b). With the image real,
/// F(a)(−k) = conj F(a)(k), so F(I)(k)·Z(−k) = F(I)·conj F(a) + i·F(I)·conj F(b): the inverse
/// transform's real part is the correlation with a, its imaginary part the one with b. The
/// image is shifted by its mean first, which a zero-mean template does not see and which keeps
/// f32's rounding small; the window sums of the normalisation are integral images in f64. A
/// correlation at a valid place reads no pixel beyond the image, so the transform's wrap-around
/// never enters (the image is padded only to a fast length).
///
/// The score's rules are OpenCV's (`common_matchTemplate`): a constant template scores 1
/// everywhere; a place whose numerator exceeds its denominator by rounding scores ±1 within
/// 12.5 %, 0 beyond (a flat window). The scores agree with OpenCV's to 10⁻⁴ for templates of
/// 4 px a side or more (the smallest the pose search uses). Where a window is nearly flat, both
/// are rounding noise: a 2 px template on two pixels 0.4 grey levels apart scores 1.0 here
/// and 0 in OpenCV.
pub struct Ncc {
    /// The transforms of the last few padded sizes, the latest first (search windows change
    /// size as the set does; each transform holds buffers of its size).
    plans: Vec<Fft2>,
    planner: FftPlanner<f32>,
    /// The image's size, its padded size, and its spectrum (shifted by its mean).
    w: usize,
    h: usize,
    pw: usize,
    ph: usize,
    spec: Vec<Complex32>,
    buf: Vec<Complex32>,
    /// Integral images of the values and their squares, `(w + 1) × (h + 1)`.
    sum: Vec<f64>,
    sq: Vec<f64>,
}

/// One template's zero-mean values (f32, row-major) and the root of their sum of squares.
struct Centred {
    w: usize,
    h: usize,
    values: Vec<f32>,
    norm: f64,
}

impl Centred {
    fn of(t: &Mat) -> Result<Self> {
        let (w, h) = (t.cols().max(0) as usize, t.rows().max(0) as usize);
        let mut values = Vec::with_capacity(w * h);
        for y in 0..h as i32 {
            values.extend_from_slice(t.at_row::<f32>(y).cv("NCC: template")?);
        }
        let n = values.len().max(1) as f64;
        let mean = values.iter().map(|&v| v as f64).sum::<f64>() / n;
        let norm = values.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>().sqrt();
        values.iter_mut().for_each(|v| *v = (*v as f64 - mean) as f32);
        Ok(Self { w, h, values, norm })
    }
}

impl Default for Ncc {
    fn default() -> Self {
        Self {
            plans: Vec::new(),
            planner: FftPlanner::new(),
            w: 0,
            h: 0,
            pw: 0,
            ph: 0,
            spec: Vec::new(),
            buf: Vec::new(),
            sum: Vec::new(),
            sq: Vec::new(),
        }
    }
}

impl Ncc {
    /// The image the next matches run over (f32 grey, one channel).
    pub fn set_image(&mut self, img: &Mat) -> Result<()> {
        if img.typ() != CV_32F {
            return Err(crate::error::Error::Internal("NCC: the image is not f32 grey".into()));
        }
        let (w, h) = (img.cols().max(0) as usize, img.rows().max(0) as usize);
        let (pw, ph) = (fft_friendly(w), fft_friendly(h));
        (self.w, self.h, self.pw, self.ph) = (w, h, pw, ph);
        self.sum.clear();
        self.sum.resize((w + 1) * (h + 1), 0.0);
        self.sq.clear();
        self.sq.resize((w + 1) * (h + 1), 0.0);
        let mut total = 0.0;
        for y in 0..h {
            let row = img.at_row::<f32>(y as i32).cv("NCC: image")?;
            let (mut s, mut q) = (0.0, 0.0);
            for (x, &v) in row.iter().enumerate() {
                let v = v as f64;
                s += v;
                q += v * v;
                let i = (y + 1) * (w + 1) + x + 1;
                self.sum[i] = self.sum[i - w - 1] + s;
                self.sq[i] = self.sq[i - w - 1] + q;
            }
            total += s;
        }
        let mean = total / (w * h).max(1) as f64;
        self.spec.clear();
        self.spec.resize(pw * ph, Complex32::default());
        for y in 0..h {
            let row = img.at_row::<f32>(y as i32).cv("NCC: image")?;
            for (o, &v) in self.spec[y * pw..y * pw + w].iter_mut().zip(row) {
                o.re = (v as f64 - mean) as f32;
            }
        }
        let mut spec = std::mem::take(&mut self.spec);
        self.plan().run(&mut spec, false);
        self.spec = spec;
        Ok(())
    }

    /// The transform of the padded size `pw × ph`, moved to the front of the kept ones.
    fn plan(&mut self) -> &mut Fft2 {
        let (pw, ph) = (self.pw, self.ph);
        match self.plans.iter().position(|f| f.size() == (pw, ph)) {
            Some(i) => self.plans[..=i].rotate_right(1),
            None => {
                self.plans.truncate(KEPT_PLANS - 1);
                self.plans.insert(0, Fft2::with_planner(&mut self.planner, pw, ph));
            }
        }
        &mut self.plans[0]
    }

    /// The scores of template `a` (and `b`, if given) at every place it fits in the image, into
    /// `ra` (and `rb`): f32 maps of `(w − tw + 1) × (h − th + 1)`, as `imgproc::match_template`
    /// with `TM_CCOEFF_NORMED`. A template larger than the image is an error.
    pub fn match_two(&mut self, a: &Mat, ra: &mut Mat, b: Option<(&Mat, &mut Mat)>) -> Result<()> {
        let ta = Centred::of(a)?;
        let (tb, rb) = match b {
            Some((b, rb)) => (Some(Centred::of(b)?), Some(rb)),
            None => (None, None),
        };
        for t in std::iter::once(&ta).chain(&tb) {
            if t.w == 0 || t.h == 0 || t.w > self.w || t.h > self.h {
                return Err(crate::error::Error::Internal("NCC: the template does not fit the image".into()));
            }
        }
        let (pw, ph) = (self.pw, self.ph);
        self.buf.clear();
        self.buf.resize(pw * ph, Complex32::default());
        for (y, row) in ta.values.chunks_exact(ta.w).enumerate() {
            for (o, &v) in self.buf[y * pw..].iter_mut().zip(row) {
                o.re = v;
            }
        }
        if let Some(tb) = &tb {
            for (y, row) in tb.values.chunks_exact(tb.w).enumerate() {
                for (o, &v) in self.buf[y * pw..].iter_mut().zip(row) {
                    o.im = v;
                }
            }
        }
        let mut buf = std::mem::take(&mut self.buf);
        let rows = ta.h.max(tb.as_ref().map_or(0, |t| t.h));
        self.plan().forward_top_rows(&mut buf, rows);
        // buf(k) ← F(I)(k) · Z(−k), in place, a bin and its mirror together.
        for ky in 0..ph {
            let my = if ky == 0 { 0 } else { ph - ky };
            for kx in 0..pw {
                let mx = if kx == 0 { 0 } else { pw - kx };
                let (k, m) = (ky * pw + kx, my * pw + mx);
                if m < k {
                    continue;
                }
                let (zk, zm) = (buf[k], buf[m]);
                buf[k] = self.spec[k] * zm;
                buf[m] = self.spec[m] * zk;
            }
        }
        self.plan().run(&mut buf, true);
        self.scores(&ta, &buf, |c| c.re, ra)?;
        if let (Some(tb), Some(rb)) = (&tb, rb) {
            self.scores(tb, &buf, |c| c.im, rb)?;
        }
        self.buf = buf;
        Ok(())
    }

    /// Normalises template `t`'s correlations (`part` of `corr`) into `out`.
    fn scores(&self, t: &Centred, corr: &[Complex32], part: impl Fn(&Complex32) -> f32, out: &mut Mat) -> Result<()> {
        let (rw, rh) = (self.w - t.w + 1, self.h - t.h + 1);
        // SAFETY: a plain f32 matrix, every element written below.
        unsafe { out.create_rows_cols(rh as i32, rw as i32, CV_32F) }.cv("NCC: result")?;
        if t.norm < f64::EPSILON {
            out.set_to(&opencv::core::Scalar::all(1.0), &opencv::core::no_array()).cv("NCC: result")?;
            return Ok(());
        }
        let n = (t.w * t.h) as f64;
        let stride = self.w + 1;
        for y in 0..rh {
            let row = out.at_row_mut::<f32>(y as i32).cv("NCC: result")?;
            // The window sums from four rows of each integral image (a window at x spans
            // columns x … x + tw of rows y and y + th).
            let (s0, s1) = (&self.sum[y * stride..][..stride], &self.sum[(y + t.h) * stride..][..stride]);
            let (q0, q1) = (&self.sq[y * stride..][..stride], &self.sq[(y + t.h) * stride..][..stride]);
            let corr = &corr[y * self.pw..][..rw];
            for (x, (o, c)) in row.iter_mut().zip(corr).enumerate() {
                let num = part(c) as f64;
                let s = s1[x + t.w] - s0[x + t.w] - s1[x] + s0[x];
                let var = ((q1[x + t.w] - q0[x + t.w] - q1[x] + q0[x]) - s * s / n).max(0.0);
                let d = var.sqrt() * t.norm;
                *o = if num.abs() < d {
                    (num / d) as f32
                } else if num.abs() < d * 1.125 {
                    num.signum() as f32
                } else {
                    0.0
                };
            }
        }
        Ok(())
    }
}

/// Offset (−½…½) of the vertex of the parabola through (−1, l), (0, c), (1, r) from 0, when c is
/// a peak (the parabola opens downwards); 0 otherwise.
pub fn parabola_vertex(l: f64, c: f64, r: f64) -> f64 {
    let d = l - 2.0 * c + r;
    if d < 0.0 {
        (0.5 * (l - r) / d).clamp(-0.5, 0.5)
    } else {
        0.0
    }
}

/// A rectangle of an 8-bit single-channel image, read in place row by row.
pub struct GreyRect<'a> {
    data: &'a [u8],
    stride: usize,
    w: usize,
    h: usize,
}

impl<'a> GreyRect<'a> {
    /// `rect` of the continuous 8-bit grey `m`; an error when `m` is of another kind or `rect`
    /// does not lie inside it.
    pub fn of(m: &'a Mat, rect: opencv::core::Rect) -> Result<Self> {
        let inside = rect.x >= 0
            && rect.y >= 0
            && rect.width > 0
            && rect.height > 0
            && rect.x + rect.width <= m.cols()
            && rect.y + rect.height <= m.rows();
        if m.typ() != opencv::core::CV_8UC1 || !m.is_continuous() || !inside {
            return Err(crate::error::Error::Internal(format!(
                "NCC: {rect:?} is not inside a continuous 8-bit grey image"
            )));
        }
        let stride = m.cols() as usize;
        let data = &m.data_bytes().cv("NCC: image")?[rect.y as usize * stride + rect.x as usize..];
        Ok(Self { data, stride, w: rect.width as usize, h: rect.height as usize })
    }

    fn row(&self, y: usize) -> &'a [u8] {
        &self.data[y * self.stride..y * self.stride + self.w]
    }
}

/// The scores of a [`match_grey`] and the integral images it builds, kept from one match to the
/// next (the camera motion matches dozens of patches a frame).
#[derive(Default)]
pub struct GreyMatch {
    pub scores: Vec<f64>,
    sum: Vec<i64>,
    sq: Vec<i64>,
}

/// `TM_CCOEFF_NORMED` of the 8-bit template `t` at every place it fits in the 8-bit image
/// `img`, computed directly: every sum is an exact integer and each score one division in f64,
/// where `imgproc::match_template` transforms both (and allocates) on each call, its cost
/// dominated by that on the small patches of the camera motion's fine stage (a dozen to
/// four dozen 12–32 px templates a frame, searched a few px around). A flat template or window
/// scores 0, as OpenCV's rounding rules give for an exact zero (a constant template is not
/// matched here: OpenCV scores it 1 everywhere). The scores go into `out.scores`, row-major,
/// and the map's size `(w − tw + 1, h − th + 1)` is returned; a template larger than the image
/// gives an empty map.
pub fn match_grey(img: &GreyRect<'_>, t: &GreyRect<'_>, out: &mut GreyMatch) -> (usize, usize) {
    let GreyMatch { scores: out, sum, sq } = out;
    out.clear();
    if t.w > img.w || t.h > img.h {
        return (0, 0);
    }
    let (mw, mh) = (img.w - t.w + 1, img.h - t.h + 1);
    let n = (t.w * t.h) as i64;
    let (mut st, mut stt) = (0i64, 0i64);
    for y in 0..t.h {
        for &v in t.row(y) {
            st += v as i64;
            stt += v as i64 * v as i64;
        }
    }
    let var_t = (n * stt - st * st) as f64;
    // The windows' sums and sums of squares from integral images of the image, `(w + 1)²`.
    let iw = img.w + 1;
    for t in [&mut *sum, &mut *sq] {
        t.clear();
        t.resize(iw * (img.h + 1), 0);
    }
    for y in 0..img.h {
        let (mut rs, mut rq) = (0i64, 0i64);
        for (x, &v) in img.row(y).iter().enumerate() {
            rs += v as i64;
            rq += v as i64 * v as i64;
            let i = (y + 1) * iw + x + 1;
            sum[i] = sum[i - iw] + rs;
            sq[i] = sq[i - iw] + rq;
        }
    }
    let (tw, th) = (t.w, t.h);
    let window = |t: &[i64], u: usize, v: usize| {
        let (x1, y1) = (u + tw, v + th);
        t[y1 * iw + x1] - t[v * iw + x1] - t[y1 * iw + u] + t[v * iw + u]
    };
    for v in 0..mh {
        for u in 0..mw {
            let mut stw = 0i64;
            for y in 0..th {
                // 255² × a row of up to 66,000 px fits a u32.
                let row: u32 = img.row(v + y)[u..u + tw].iter().zip(t.row(y)).map(|(&a, &b)| a as u32 * b as u32).sum();
                stw += row as i64;
            }
            let (sw, sww) = (window(sum, u, v), window(sq, u, v));
            let num = (n * stw - st * sw) as f64;
            let den = (var_t * (n * sww - sw * sw) as f64).sqrt();
            out.push(if den > 0.0 { (num / den).clamp(-1.0, 1.0) } else { 0.0 });
        }
    }
    (mw, mh)
}

/// [`ncc_peak`] of a map held as a slice (`w × h`, row-major): the first best place in
/// row-major order, as `core::min_max_loc` finds it.
pub fn ncc_peak_in(map: &[f64], w: usize, h: usize) -> Option<(opencv::core::Point, f64, f64, f64)> {
    let (mut k, mut best) = (None, f64::NEG_INFINITY);
    for (i, &v) in map.iter().enumerate().take(w * h) {
        if v > best {
            (k, best) = (Some(i), v);
        }
    }
    let k = k?;
    let (x, y) = (k % w, k / w);
    let at = |x: usize, y: usize| map[y * w + x];
    let dx = if x > 0 && x + 1 < w { parabola_vertex(at(x - 1, y), best, at(x + 1, y)) } else { 0.0 };
    let dy = if y > 0 && y + 1 < h { parabola_vertex(at(x, y - 1), best, at(x, y + 1)) } else { 0.0 };
    Some((opencv::core::Point::new(x as i32, y as i32), best, dx, dy))
}

/// The best match in an NCC result map: its location, its score, and the parabolic sub-pixel
/// offset of the peak in x and y (±0.5 px at most; 0 on the map's edge, where a neighbour is
/// missing). `None` for an empty or non-finite map.
pub fn ncc_peak(result: &Mat) -> Result<Option<(opencv::core::Point, f64, f64, f64)>> {
    use crate::error::CvContext;
    use opencv::prelude::*;
    let mut best = 0.0;
    let mut loc = opencv::core::Point::default();
    opencv::core::min_max_loc(result, None, Some(&mut best), None, Some(&mut loc), &opencv::core::no_array())
        .cv("NCC peak")?;
    if result.empty() || !best.is_finite() {
        return Ok(None);
    }
    let (w, h) = (result.cols(), result.rows());
    let at = |x: i32, y: i32| -> Result<f64> { Ok(*result.at_2d::<f32>(y, x).cv("NCC peak")? as f64) };
    let vertex = parabola_vertex;
    let dx = if loc.x > 0 && loc.x < w - 1 { vertex(at(loc.x - 1, loc.y)?, best, at(loc.x + 1, loc.y)?) } else { 0.0 };
    let dy = if loc.y > 0 && loc.y < h - 1 { vertex(at(loc.x, loc.y - 1)?, best, at(loc.x, loc.y + 1)?) } else { 0.0 };
    Ok(Some((loc, best, dx, dy)))
}

#[cfg(test)]
mod tests {
    use super::Ncc;
    use opencv::core::{Mat, Rect, CV_32F};
    use opencv::prelude::*;

    /// An f32 image of `w × h` from `f(x, y)`.
    fn image(w: i32, h: i32, f: impl Fn(i32, i32) -> f32) -> Mat {
        let mut m = Mat::new_rows_cols_with_default(h, w, CV_32F, 0.0.into()).unwrap();
        for y in 0..h {
            for x in 0..w {
                *m.at_2d_mut::<f32>(y, x).unwrap() = f(x, y);
            }
        }
        m
    }

    /// Grey noise with some structure (two gradients), from a seed.
    fn noise(w: i32, h: i32, seed: u64) -> Mat {
        let n = crate::vision::testing::noise_f32(w, h, seed);
        image(w, h, |x, y| {
            0.5 * *n.at_2d::<f32>(y, x).unwrap() + 60.0 * ((x as f32 * 0.3).sin() + (y as f32 * 0.2).cos()) + 100.0
        })
    }

    /// Draws in 0 … n − 1 from a xorshift generator seeded with `s` (sizes and places of the
    /// random cases).
    fn draws(mut s: u64) -> impl FnMut(i32) -> i32 {
        move |n: i32| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s % n as u64) as i32
        }
    }

    fn opencv_map(img: &Mat, t: &Mat) -> Mat {
        let mut r = Mat::default();
        opencv::imgproc::match_template(img, t, &mut r, opencv::imgproc::TM_CCOEFF_NORMED, &opencv::core::no_array())
            .unwrap();
        r
    }

    fn max_diff(a: &Mat, b: &Mat) -> f64 {
        assert_eq!((a.rows(), a.cols()), (b.rows(), b.cols()));
        let mut d: f64 = 0.0;
        for y in 0..a.rows() {
            for (p, q) in a.at_row::<f32>(y).unwrap().iter().zip(b.at_row::<f32>(y).unwrap()) {
                d = d.max((*p as f64 - *q as f64).abs());
            }
        }
        d
    }

    #[test]
    fn two_templates_in_one_transform_score_as_opencv_does() {
        // Sizes that are not fast FFT lengths (the image is padded), templates of two sizes,
        // one cut from the image (a peak of 1) and one from elsewhere.
        let img = noise(97, 61, 1);
        let a = img.roi(Rect::new(30, 20, 16, 9)).unwrap().try_clone().unwrap();
        let b = noise(11, 14, 2);
        let mut ncc = Ncc::default();
        ncc.set_image(&img).unwrap();
        let (mut ra, mut rb) = (Mat::default(), Mat::default());
        ncc.match_two(&a, &mut ra, Some((&b, &mut rb))).unwrap();
        assert!(max_diff(&ra, &opencv_map(&img, &a)) < 1e-4);
        assert!(max_diff(&rb, &opencv_map(&img, &b)) < 1e-4);
        // The cut-out template matches itself exactly where it was cut.
        assert!((*ra.at_2d::<f32>(20, 30).unwrap() - 1.0).abs() < 1e-4);
        // One template alone gives the same map.
        let mut ra1 = Mat::default();
        ncc.match_two(&a, &mut ra1, None).unwrap();
        assert!(max_diff(&ra, &ra1) < 1e-5);
    }

    #[test]
    fn every_size_of_image_and_template_scores_as_opencv_does() {
        // Images from 4 px to 90 px a side (fast FFT lengths and not), templates from 4 px (the
        // smallest the pose search uses) to the whole image.
        let mut next = draws(0x9e3779b97f4a7c15);
        let mut ncc = Ncc::default();
        for case in 0..200 {
            let (w, h) = (4 + next(87), 4 + next(57));
            let img = noise(w, h, case);
            ncc.set_image(&img).unwrap();
            let (aw, ah, bw, bh) = (4 + next(w - 3), 4 + next(h - 3), 4 + next(w - 3), 4 + next(h - 3));
            let a = noise(aw, ah, 100 + case);
            let b = img.roi(Rect::new(next(w - bw + 1), next(h - bh + 1), bw, bh)).unwrap().try_clone().unwrap();
            let (mut ra, mut rb) = (Mat::default(), Mat::default());
            ncc.match_two(&a, &mut ra, Some((&b, &mut rb))).unwrap();
            let what = format!("case {case}: {w}x{h}, templates {aw}x{ah} and {bw}x{bh}");
            assert!(max_diff(&ra, &opencv_map(&img, &a)) < 1e-4, "{what}");
            assert!(max_diff(&rb, &opencv_map(&img, &b)) < 1e-4, "{what}");
        }
    }

    #[test]
    fn a_flat_window_scores_0_and_a_flat_template_1() {
        // Left half flat, right half a ramp: a template with structure scores 0 where the
        // window has none (OpenCV's rule), and a constant template scores 1 everywhere.
        let img = image(40, 20, |x, y| if x < 20 { 50.0 } else { (x * 3 + y * 7) as f32 });
        let t = image(6, 5, |x, y| (x * y) as f32);
        let flat = image(6, 5, |_, _| 9.0);
        let mut ncc = Ncc::default();
        ncc.set_image(&img).unwrap();
        let (mut r, mut rf) = (Mat::default(), Mat::default());
        ncc.match_two(&t, &mut r, Some((&flat, &mut rf))).unwrap();
        assert_eq!(*r.at_2d::<f32>(3, 5).unwrap(), 0.0);
        assert!(max_diff(&r, &opencv_map(&img, &t)) < 1e-4);
        assert!(rf.at_row::<f32>(0).unwrap().iter().all(|&v| v == 1.0));
        // A template larger than the image is refused.
        assert!(ncc.match_two(&image(41, 5, |x, _| x as f32), &mut r, None).is_err());
    }

    /// The 8-bit direct match (the camera motion's patches) against OpenCV's on the same pixels:
    /// random textures and sizes from 4 px to the whole image, a copy cut from the image found at
    /// its place with a score of 1 (exactly: its sums are integers), and the peak as OpenCV's
    /// `min_max_loc` with the same sub-pixel offsets.
    #[test]
    fn the_direct_8_bit_match_scores_as_opencv_does() {
        use super::{match_grey, ncc_peak, ncc_peak_in, GreyMatch, GreyRect};
        let mut next = draws(0x2545f4914f6cdd1d);
        let mut m = GreyMatch::default();
        for case in 0..300 {
            let (w, h) = (4 + next(45), 4 + next(45));
            let img = crate::vision::testing::texture(w, h, case, 0.5 + next(3) as f64);
            let (tw, th) = (4 + next(w - 3), 4 + next(h - 3));
            let (tx, ty) = (next(w - tw + 1), next(h - th + 1));
            let what = format!("case {case}: {w}x{h}, template {tw}x{th} at ({tx}, {ty})");
            let t = img.roi(Rect::new(tx, ty, tw, th)).unwrap().try_clone().unwrap();
            let whole = Rect::new(0, 0, w, h);
            let (mw, mh) = match_grey(
                &GreyRect::of(&img, whole).unwrap(),
                &GreyRect::of(&t, Rect::new(0, 0, tw, th)).unwrap(),
                &mut m,
            );
            assert_eq!((mw, mh), ((w - tw + 1) as usize, (h - th + 1) as usize), "{what}");
            let (mut imf, mut tf) = (Mat::default(), Mat::default());
            img.convert_to(&mut imf, CV_32F, 1.0, 0.0).unwrap();
            t.convert_to(&mut tf, CV_32F, 1.0, 0.0).unwrap();
            let theirs = opencv_map(&imf, &tf);
            for y in 0..mh {
                for x in 0..mw {
                    let d = (m.scores[y * mw + x] - *theirs.at_2d::<f32>(y as i32, x as i32).unwrap() as f64).abs();
                    assert!(d < 1e-4, "{what}: ({x}, {y}) differs by {d}");
                }
            }
            let (loc, best, dx, dy) = ncc_peak_in(&m.scores, mw, mh).unwrap();
            assert!((best - 1.0).abs() < 1e-12, "{what}: the copy scores {best}");
            assert_eq!((loc.x, loc.y), (tx, ty), "{what}");
            let (l2, b2, dx2, dy2) = ncc_peak(&theirs).unwrap().unwrap();
            assert_eq!((l2.x, l2.y), (tx, ty), "{what}: OpenCV's peak");
            assert!((b2 - best).abs() < 1e-4 && (dx2 - dx).abs() < 1e-3 && (dy2 - dy).abs() < 1e-3, "{what}");
        }
        // A flat window scores 0; a template larger than the image gives no map.
        let img = image(20, 10, |x, y| if x < 10 { 50.0 } else { (x * 3 + y * 7) as f32 });
        let mut img8 = Mat::default();
        img.convert_to(&mut img8, opencv::core::CV_8U, 1.0, 0.0).unwrap();
        let t8 = img8.roi(Rect::new(12, 2, 5, 5)).unwrap().try_clone().unwrap();
        let t = GreyRect::of(&t8, Rect::new(0, 0, 5, 5)).unwrap();
        assert_eq!(match_grey(&GreyRect::of(&img8, Rect::new(0, 0, 20, 10)).unwrap(), &t, &mut m), (16, 6));
        assert_eq!(m.scores[0], 0.0);
        assert_eq!(match_grey(&GreyRect::of(&img8, Rect::new(0, 0, 4, 10)).unwrap(), &t, &mut m), (0, 0));
        assert!(m.scores.is_empty() && ncc_peak_in(&m.scores, 0, 0).is_none());
        // A rectangle outside the image, or of another kind, is refused.
        assert!(GreyRect::of(&img8, Rect::new(16, 0, 5, 5)).is_err());
        assert!(GreyRect::of(&img, Rect::new(0, 0, 5, 5)).is_err());
    }

    #[test]
    fn parabola_vertex_by_hand() {
        // −(x − 0.2)² at −1, 0, 1: the vertex is at 0.2.
        let f = |x: f64| -(x - 0.2) * (x - 0.2);
        assert!((super::parabola_vertex(f(-1.0), f(0.0), f(1.0)) - 0.2).abs() < 1e-12);
        // Not a peak (a valley or flat): no offset; far vertices are clamped to ½.
        assert_eq!(super::parabola_vertex(1.0, 0.0, 1.0), 0.0);
        assert_eq!(super::parabola_vertex(0.0, 0.0, 0.0), 0.0);
        assert_eq!(super::parabola_vertex(-10.0, 0.0, 0.0), 0.5);
    }
}
