//! Appearance detector: a discriminative correlation filter (DCF) on dense gradient-orientation
//! features, with a scale search — the MOSSE/DSST family (Bolme et al. 2010; Danelljan et al.
//! 2014), set-gated: the response peak is searched only where the filter's predicted set allows.
//!
//! - **Window.** The filter sees the target padded by `dcf_padding` on each side, resampled to a
//!   model grid whose long side is `dcf_window_px` (a small target is upsampled, a large one
//!   shrunk, so the cost hardly depends on the target's size), growing up to `dcf_window_max_px`
//!   for large targets so that a model px is at most 5 image px.
//! - **Features.** Zero-mean grey plus `dcf_orientations` channels of gradient magnitude binned by
//!   unsigned orientation, pooled over 3×3 and divided by the local gradient energy (as in HOG):
//!   a car driving into a shadow keeps its edges' directions while its grey levels change.
//! - **Filter.** Per frequency, numerator Aᶜ = Ĝ·conj(F̂ᶜ) and denominator B = Σᶜ|F̂ᶜ|², blended at
//!   `dcf_learning_rate`; the response to a patch Z is F⁻¹(Σᶜ Aᶜ Ẑᶜ / (B + λ)), a Gaussian peaked at
//!   the target's displacement.
//! - **Confidence.** The peak-to-sidelobe ratio (PSR). Below `dcf_min_psr` there is no detection
//!   (the tracker coasts); the filter learns only at `dcf_update_min_psr` or more, so an occluder
//!   or a drift is not learned.
//! - **Small targets.** A target whose geometric-mean side is below `dcf_small_target_px` (a
//!   truck of 11×8 px seen from a high drone) fills little of a window padded in target sizes,
//!   so the filter above learns the road around it and follows the road. For such a target the
//!   window instead covers at least `dcf_small_window_px` image px (context in px, so the clutter
//!   the filter must tell apart is in view; at the default grid that is about one model px per
//!   image px, no upsampling blur), the filter is constrained to the target's box (its spatial
//!   support, solved by ADMM as in CSR-DCF, Lukežič et al. 2017: the background is in the
//!   training window as negatives only), and grey plus two opponent-colour channels are weighted
//!   up to the gradient channels' typical energy: a few px of object carry more in their colour
//!   and brightness than in their edges' directions.
//! - **Scale.** A separate one-dimensional filter over `dcf_scales` samples of the target at
//!   scales `dcf_scale_step^i` around the current one (DSST's scale filter), taken every
//!   `dcf_scale_every` frames at the new position; its peak is the size change, used as it is.
//! - **Aspect** (`dcf_aspects` > 1; off by default). The same kind of filter over samples whose
//!   width-to-height ratio differs by `dcf_aspect_step^i` at a constant area, run after the scale
//!   filter at the size it found: the box follows a car turning from its side to its rear part
//!   of the way (it lags as the scale filter does). Over the aerial stand-ins it made more
//!   claims miss than it mended (docs/aerial-record.md, "An aspect filter, left off"), so the box keeps the seed's
//!   aspect unless asked.
//! - **Size doubt.** The scale filter learns at the sizes it estimated, so once behind it keeps
//!   preferring the size it lags at (a car approaching fast keeps a box on its front half). The
//!   growth of what is in the box, measured by points tracked on it since the previous frame
//!   (boxes of 8 px or more; [`crate::vision::flowscale`], which learns nothing), accumulated
//!   over the track and divided by the box's own growth, is the *size doubt* D: about how many
//!   times larger than the box the target now is. It does not move the box (that trades honest
//!   bounds for overlap on the aerial clips); the tracker widens the bound by it
//!   ([`Detector::size_doubt`]).
//! - **Unverified size.** On a detection the memory did not verify ([`Detector::unverified`]:
//!   a weak match, an uncertain track) the scale filter's estimate is kept within the points'
//!   measured growth ± their noise, and the size held where they measure nothing
//!   (`dcf_unverified_scale`): a filter that lost its target and learns the background at the
//!   sizes it estimated can otherwise grow the box without end.
//!
//! Pixel convention as in [`super::appearance`]: a box's centre is `x + w/2`; OpenCV pixel indices
//! are continuous coordinates minus ½.

use super::{DetectInput, Detection, Detector, Gate};
use crate::config::{DetectorConfig, UnverifiedScale};
use crate::error::{CvContext, Result};
use crate::geometry::BBox;
use crate::vision::fft::{fft_friendly, Fft2};
use crate::vision::flowscale::{FlowScale, Growth};
use nalgebra::Vector2;
use opencv::core::{Mat, Size, CV_32F};
use opencv::imgproc;
use opencv::prelude::*;
use rustfft::num_complex::Complex32;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// Native px per model px beyond which a large target's model grid grows (to
/// `dcf_window_max_px`): a coarse grid localises a big target poorly.
const MAX_NATIVE_PER_MODEL: f64 = 5.0;
/// Ridge regulariser of the filter (features are O(1)).
const LAMBDA: f32 = 1e-4;
/// Width of the label Gaussian relative to the target's size in model px.
const LABEL_SIGMA: f64 = 0.1;
/// Half-side of the region around the peak left out of the PSR's sidelobe, model px.
const PSR_EXCLUDE: i64 = 5;
/// Gradient energy below which orientation channels are damped (grey units of 1/255 per px).
const NORM_EPS: f32 = 0.02;
/// Weights of the grey channel and of the two opponent-colour channels in the small-target
/// model: they bring each cue's mean energy in a Hann-windowed patch to about that of the six
/// orientation channels together (measured on the first frames of the UAV123 clips and their
/// downscaled copies: orientations ≈ 0.025, grey ≈ 0.0015, colour ≈ 0.0003 per px; √(0.025 /
/// 0.0015) ≈ 4, √(0.025 / 0.0003) ≈ 9). Fixed, not per clip: a grey scene's colour channels stay
/// weak instead of amplifying chroma noise.
const SMALL_GREY_WEIGHT: f32 = 4.0;
const SMALL_COLOUR_WEIGHT: f32 = 9.0;
/// ADMM of the box-constrained filter (as in CSR-DCF): iterations, and the penalty's start,
/// growth per iteration and cap, in units of the mean of the filter's denominator (CSR-DCF uses
/// 5, ×3, 20 on features whose mean spectral energy is about 5).
const ADMM_ITERATIONS: usize = 4;
const ADMM_MU: f64 = 1.0;
const ADMM_BETA: f64 = 3.0;
const ADMM_MU_MAX: f64 = 4.0;
/// Shortest box side (px) whose points' flow gives a scale change. Down to 8 px the grid's points
/// still span pairs `MIN_PAIR_PX` (4 px) apart in both directions; a small target's box is the
/// one that lags most (a 12 px car approaching ends with a box 0.6 of its size), so its doubt
/// is the one most needed.
const FLOW_MIN_SIDE_PX: f64 = 8.0;
/// Growth per frame (log) the point flow must show to count for the size doubt, and how many of
/// its own standard errors: below that the estimate is within its noise and bias (about 0.5% a
/// frame on a 35 px car at night; more on a 20 px box, whose points are a px or two apart).
const FLOW_CLEAR_GROWTH: f64 = 0.01;
const FLOW_CLEAR_ERRORS: f64 = 3.0;

/// The size change an unverified detection may make: the scale filter's `proposed` growth kept
/// within the point flow's measured growth ± its noise floor ([`flow_noise`], in logarithms),
/// or none without a flow measurement. The scale filter learns at the sizes it estimated, so
/// once it follows the background nothing stops its growth; the flow of points on the box
/// learns nothing. (Bounding only the change away from 1, so that the
/// flow never forces one, measured worse: docs/aerial-record.md, "An unverified box grows only
/// as its points do".)
fn unverified_growth(proposed: f64, flow: Option<Growth>) -> f64 {
    match flow {
        Some(g) => {
            let (centre, tol) = (g.scale.ln(), flow_noise(&g));
            proposed.ln().clamp(centre - tol, centre + tol).exp()
        }
        None => 1.0,
    }
}

/// A point-flow growth's noise floor, in logarithms: max([`FLOW_CLEAR_GROWTH`],
/// [`FLOW_CLEAR_ERRORS`] standard errors).
fn flow_noise(g: &Growth) -> f64 {
    FLOW_CLEAR_GROWTH.max(FLOW_CLEAR_ERRORS * g.stderr)
}

/// True when a point-flow growth is clear of its noise ([`flow_noise`]).
fn clear_growth(g: &Growth) -> bool {
    g.scale.ln().abs() >= flow_noise(g)
}

/// Range the aspect (width-to-height ratio against the seed's) is kept in: a car seen from its
/// side and then from its rear changes it about 2.5 times.
const ASPECT_RANGE: (f64, f64) = (0.25, 4.0);

/// Range the size doubt is kept in (beyond it the bound is far wider than the frame anyway).
const DOUBT_RANGE: (f64, f64) = (0.125, 8.0);

/// The grey frame and its 2× reductions (built on demand, once per frame). A window is resampled
/// bilinearly, with its exact fractional size and centre, from the finest level whose pixels are
/// no more than 2× smaller than the output's, so shrinking does not alias.
#[derive(Default)]
struct Pyramid {
    /// Levels 1, 2, … (level 0 is the frame itself).
    levels: Vec<Mat>,
    built: usize,
    tmp: Mat,
    /// The 2×3 warp of the last sample (reused).
    warp: Option<Mat>,
}

/// Coarsest pyramid level used.
const MAX_LEVEL: usize = 3;

impl Pyramid {
    /// A new frame: the reductions of the previous one are stale.
    fn new_frame(&mut self) {
        self.built = 0;
    }

    /// The level to sample a window from when it shrinks by `shrink`.
    fn level_for(shrink: f64) -> usize {
        if shrink >= 2.0 {
            (shrink.log2().floor() as usize).min(MAX_LEVEL)
        } else {
            0
        }
    }

    /// Resamples the `native.0 × native.1` window centred on `centre` (image px), its axes turned
    /// by `angle` (radians, from +x towards +y), to `out_size` px, into `out` (f32), from pyramid
    /// `level` (see [`Pyramid::level_for`]; the samples of one scale search share a level, so
    /// they differ only in scale, not in blur).
    #[allow(clippy::too_many_arguments)]
    fn sample(
        &mut self,
        grey: &Mat,
        centre: Vector2<f64>,
        angle: f64,
        native: (f64, f64),
        out_size: (usize, usize),
        level: usize,
        out: &mut Mat,
    ) -> Result<()> {
        let (ow, oh) = (out_size.0 as f64, out_size.1 as f64);
        let mut level = level;
        while self.built < level {
            if self.levels.len() <= self.built {
                self.levels.push(Mat::default());
            }
            let (done, rest) = self.levels.split_at_mut(self.built);
            let src = if self.built == 0 { grey } else { &done[self.built - 1] };
            if src.cols() < 16 || src.rows() < 16 {
                break;
            }
            imgproc::pyr_down(src, &mut rest[0], Size::default(), opencv::core::BORDER_REPLICATE).cv("dcf: pyramid")?;
            self.built += 1;
        }
        level = level.min(self.built);
        let src = if level == 0 { grey } else { &self.levels[level - 1] };
        let ls = 0.5f64.powi(level as i32);
        let (kx, ky) = (native.0 * ls / ow, native.1 * ls / oh);
        let (cx, cy) = (centre.x * ls, centre.y * ls);
        // Output pixel j's centre (j + ½) maps to cx + (j + ½ − ow/2)·kx, an index ½ below that
        // (turned: the offsets (j + ½ − ow/2)·kx, (i + ½ − oh/2)·ky rotated by the angle).
        let rows = if angle == 0.0 {
            [[kx, 0.0, cx + (0.5 - ow / 2.0) * kx - 0.5], [0.0, ky, cy + (0.5 - oh / 2.0) * ky - 0.5]]
        } else {
            let (sn, cs) = angle.sin_cos();
            let (u, v) = ((0.5 - ow / 2.0) * kx, (0.5 - oh / 2.0) * ky);
            [[cs * kx, -sn * ky, cx + cs * u - sn * v - 0.5], [sn * kx, cs * ky, cy + sn * u + cs * v - 0.5]]
        };
        let m = match &mut self.warp {
            Some(m) => m,
            slot => slot.insert(Mat::from_slice_2d(&rows).cv("dcf: window")?),
        };
        for (r, row) in rows.iter().enumerate() {
            for (c, v) in row.iter().enumerate() {
                *m.at_2d_mut::<f64>(r as i32, c as i32).cv("dcf: window")? = *v;
            }
        }
        imgproc::warp_affine(
            src,
            &mut self.tmp,
            &*m,
            Size::new(out_size.0 as i32, out_size.1 as i32),
            imgproc::INTER_LINEAR | imgproc::WARP_INVERSE_MAP,
            opencv::core::BORDER_REPLICATE,
            opencv::core::Scalar::default(),
        )
        .cv("dcf: window")?;
        self.tmp.convert_to(out, CV_32F, 1.0, 0.0).cv("dcf: window")
    }
}

/// The Hann window's i-th of n weights (0 at both ends, 1 in the middle).
fn hann(i: usize, n: usize) -> f64 {
    0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / (n as f64 - 1.0)).cos()
}

/// The scale filter (DSST): a one-dimensional correlation filter over `n` samples of the target
/// (no context) at relative scales `step^i`, i = −(n−1)/2 … (n−1)/2, each resampled to a fixed
/// grid and flattened into a feature column. Its response peaks at the scale change.
///
/// Every feature row is real, so its spectrum along the scale index is conjugate-symmetric: only
/// the `n/2 + 1` bins k ≤ n/2 are formed (a direct DFT, bin-major so it runs along the
/// features), learnt from and correlated; the response's other bins are their conjugates.
struct ScaleFilter {
    n: usize,
    /// Spectral bins kept, `n/2 + 1`.
    bins_kept: usize,
    /// The ratio between neighbouring samples, and each sample's factors on the box's width and
    /// height ([`Stretch`]).
    step: f64,
    factors: Vec<(f64, f64)>,
    window: Vec<f32>,
    /// Sample grid (px) and its feature length.
    sw: usize,
    sh: usize,
    dim: usize,
    /// DFT weights, `cos(2πks/n)` and `−sin(2πks/n)` at `k·n + s`.
    dft_re: Vec<f32>,
    dft_im: Vec<f32>,
    ifft: Arc<dyn Fft<f32>>,
    label_hat: Vec<Complex32>,
    /// Per spectral bin k: `dim` values at `k·dim …`.
    num: Vec<Complex32>,
    den: Vec<f32>,
    /// The windowed samples' features by scale index (slot s at `s·dim …`), and their spectra.
    samples: Vec<f32>,
    spec: Vec<Complex32>,
    resp: Vec<Complex32>,
    scratch: Vec<Complex32>,
    patch_m: Mat,
    blurred: Mat,
    /// The Gaussian of `SCALE_SAMPLE_BLUR` (OpenCV's own kernel for f32 images, 9 taps).
    blur_kernel: Mat,
    feat: Vec<f32>,
    work: Vec<f32>,
}

/// Ridge regulariser of the scale filter (as in DSST).
const SCALE_LAMBDA: f32 = 1e-2;
/// Gaussian blur (σ, px of the sample grid) applied to every scale sample.
const SCALE_SAMPLE_BLUR: f64 = 1.0;
/// Largest sample grid of the scale filter, px² (as in DSST).
const SCALE_MODEL_AREA: f64 = 512.0;
/// Features transformed together by the scale filter's DFT (a block stays in the L1 cache).
const SCALE_DFT_BLOCK: usize = 64;

/// How the samples of a [`ScaleFilter`] differ: in size (both sides by the factor: DSST's scale
/// filter), or in aspect (the width by its square root, the height by the inverse: the area kept,
/// the width-to-height ratio changed by the factor — a car turning from its side to its rear).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stretch {
    Size,
    Aspect,
}

impl ScaleFilter {
    fn new(n: usize, step: f64, base_w: f64, base_h: f64, bins: usize, stretch: Stretch) -> Result<Self> {
        let n = n.max(3) | 1;
        let half = (n / 2) as i32;
        let bins_kept = n / 2 + 1;
        let factors = (0..n as i32)
            .map(|i| {
                let f = step.powi(i - half);
                match stretch {
                    Stretch::Size => (f, f),
                    Stretch::Aspect => (f.sqrt(), 1.0 / f.sqrt()),
                }
            })
            .collect();
        let window = (0..n).map(|i| hann(i, n) as f32).collect();
        let k = (SCALE_MODEL_AREA / (base_w * base_h).max(1.0)).sqrt().min(1.0);
        let (sw, sh) = (((base_w * k).floor() as usize).max(4), ((base_h * k).floor() as usize).max(4));
        let dim = (1 + bins) * sw * sh;
        let mut p = FftPlanner::new();
        let (fft, ifft) = (p.plan_fft_forward(n), p.plan_fft_inverse(n));
        let scratch = vec![Complex32::default(); ifft.get_inplace_scratch_len()];
        let angle = |i: usize| 2.0 * std::f64::consts::PI * ((i / n) * (i % n) % n) as f64 / n as f64;
        let dft_re = (0..bins_kept * n).map(|i| angle(i).cos() as f32).collect();
        let dft_im = (0..bins_kept * n).map(|i| -angle(i).sin() as f32).collect();
        // Gaussian label over the scale index, σ = √n / 4, peaked at index 0 (circularly).
        let sigma = (n as f64).sqrt() / 4.0;
        let mut label_hat: Vec<Complex32> = (0..n)
            .map(|i| {
                let d = i.min(n - i) as f64;
                Complex32::new((-(d * d) / (2.0 * sigma * sigma)).exp() as f32, 0.0)
            })
            .collect();
        fft.process(&mut label_hat);
        label_hat.truncate(bins_kept);
        // GaussianBlur's own size for a float image: 4σ each side.
        let taps = ((SCALE_SAMPLE_BLUR * 8.0 + 1.0).round() as i32) | 1;
        let blur_kernel = imgproc::get_gaussian_kernel(taps, SCALE_SAMPLE_BLUR, CV_32F).cv("dcf: scale filter")?;
        Ok(Self {
            n,
            bins_kept,
            step,
            factors,
            window,
            sw,
            sh,
            dim,
            dft_re,
            dft_im,
            ifft,
            label_hat,
            num: vec![Complex32::default(); dim * bins_kept],
            den: vec![0.0; bins_kept],
            samples: vec![0.0; dim * n],
            spec: vec![Complex32::default(); dim * bins_kept],
            resp: vec![Complex32::default(); n],
            scratch,
            patch_m: Mat::default(),
            blurred: Mat::default(),
            blur_kernel,
            feat: Vec::new(),
            work: Vec::new(),
        })
    }

    /// Samples the target at `centre` with size `size` × sample i's factors into `spec` (spectra
    /// along the scale index, bin-major). Sample i sits at index (i − (n−1)/2) mod n, so the
    /// current size is index 0.
    #[allow(clippy::too_many_arguments)]
    fn sample(
        &mut self,
        pyr: &mut Pyramid,
        grey: &Mat,
        centre: Vector2<f64>,
        angle: f64,
        size: (f64, f64),
        bins: usize,
    ) -> Result<()> {
        let (n, half, dim) = (self.n, self.n / 2, self.dim);
        let level = Pyramid::level_for((size.0 / self.sw as f64).min(size.1 / self.sh as f64));
        for i in 0..n {
            let (fx, fy) = self.factors[i];
            pyr.sample(grey, centre, angle, (size.0 * fx, size.1 * fy), (self.sw, self.sh), level, &mut self.patch_m)?;
            // Resampling blurs the wider samples more; a common blur on top makes the samples
            // differ in scale only (otherwise a model blurred by averaging prefers wide ones).
            // As imgproc::gaussian_blur(…, SCALE_SAMPLE_BLUR, BORDER_REPLICATE), bit for bit: its
            // own separable filter, with the kernel made once instead of on every call.
            imgproc::sep_filter_2d(
                &self.patch_m,
                &mut self.blurred,
                CV_32F,
                &self.blur_kernel,
                &self.blur_kernel,
                opencv::core::Point::new(-1, -1),
                0.0,
                opencv::core::BORDER_REPLICATE,
            )
            .cv("dcf: scale sample")?;
            let px = self.blurred.data_typed::<f32>().cv("dcf: scale sample")?;
            features(px, self.sw, self.sh, bins, &mut self.feat, &mut self.work);
            let slot = (i + n - half) % n;
            let wgt = self.window[i];
            for (o, v) in self.samples[slot * dim..(slot + 1) * dim].iter_mut().zip(&self.feat) {
                *o = v * wgt;
            }
        }
        scale_dft(&self.samples, n, dim, self.bins_kept, &self.dft_re, &self.dft_im, &mut self.spec);
        Ok(())
    }

    fn learn(&mut self, rate: f32) {
        let dim = self.dim;
        for (k, (num, spec)) in self.num.chunks_exact_mut(dim).zip(self.spec.chunks_exact(dim)).enumerate() {
            let g = self.label_hat[k];
            let mut energy = 0.0;
            for (slot, f) in num.iter_mut().zip(spec) {
                *slot = *slot * (1.0 - rate) + g * f.conj() * rate;
                energy += f.norm_sqr();
            }
            self.den[k] = self.den[k] * (1.0 - rate) + energy * rate;
        }
    }

    /// Relative change of the sampled target (its size, or its width-to-height ratio): the
    /// response's peak, refined by a parabola, as a power of the step.
    fn estimate(&mut self) -> f64 {
        let (n, dim) = (self.n, self.dim);
        for k in 0..self.bins_kept {
            let (num, spec) = (&self.num[k * dim..(k + 1) * dim], &self.spec[k * dim..(k + 1) * dim]);
            let acc: Complex32 = num.iter().zip(spec).map(|(a, b)| a * b).sum();
            self.resp[k] = acc / (self.den[k] + SCALE_LAMBDA);
        }
        // The response is real: its bins above n/2 are the conjugates of those below.
        for k in self.bins_kept..n {
            self.resp[k] = self.resp[n - k].conj();
        }
        self.ifft.process_with_scratch(&mut self.resp, &mut self.scratch);
        let at = |k: usize| self.resp[k % n].re as f64;
        let best = (0..n).max_by(|&a, &b| at(a).total_cmp(&at(b))).unwrap_or(0);
        let (l, c, r) = (at(best + n - 1), at(best), at(best + 1));
        let sub = super::parabola_vertex(l, c, r);
        let half = n / 2;
        let index = if best <= half { best as f64 } else { best as f64 - n as f64 } + sub;
        self.step.powf(index)
    }
}

/// The DFT along the scale index of `n` real feature columns (`samples`, slot-major, `dim`
/// each): bins 0 … `bins_kept − 1` into `spec` (bin-major), by the weights `re`/`im` at `k·n + s`.
/// A block of features at a time, so every bin's sums run over the block (vectorised).
fn scale_dft(samples: &[f32], n: usize, dim: usize, bins_kept: usize, re: &[f32], im: &[f32], spec: &mut [Complex32]) {
    let mut acc_re = [0.0f32; SCALE_DFT_BLOCK];
    let mut acc_im = [0.0f32; SCALE_DFT_BLOCK];
    for start in (0..dim).step_by(SCALE_DFT_BLOCK) {
        let len = SCALE_DFT_BLOCK.min(dim - start);
        for k in 0..bins_kept {
            let (ar, ai) = (&mut acc_re[..len], &mut acc_im[..len]);
            ar.fill(0.0);
            ai.fill(0.0);
            for s in 0..n {
                let (c, si) = (re[k * n + s], im[k * n + s]);
                let col = &samples[s * dim + start..s * dim + start + len];
                for ((r, i), v) in ar.iter_mut().zip(ai.iter_mut()).zip(col) {
                    *r += c * v;
                    *i += si * v;
                }
            }
            let out = &mut spec[k * dim + start..k * dim + start + len];
            for ((o, r), i) in out.iter_mut().zip(ar.iter()).zip(ai.iter()) {
                *o = Complex32::new(*r, *i);
            }
        }
    }
}

/// The filter constrained to a spatial support (the target's box): its spectra, solved from the
/// learnt statistics after each update, and the ADMM's buffers.
struct Constraint {
    /// Support of the filter in its own (correlation-kernel) coordinates, 0…1 per model px.
    mask: Vec<f32>,
    /// Per channel, the constrained filter's spectrum (used in place of num / (den + λ)).
    filt: Vec<Complex32>,
    h: Vec<Complex32>,
    g: Vec<Complex32>,
    l: Vec<Complex32>,
}

impl Constraint {
    fn new(mask: Vec<f32>, channels: usize) -> Self {
        let n = mask.len();
        Self {
            mask,
            filt: vec![Complex32::default(); channels * n],
            h: vec![Complex32::default(); n],
            g: vec![Complex32::default(); n],
            l: vec![Complex32::default(); n],
        }
    }

    /// The filter supported on the mask that best fits per-channel numerators `num` over the
    /// shared denominator `den` (the unconstrained filter is num / den): ADMM on
    /// min Σ den·|G|² − 2 Re(conj(G)·num) subject to G = F(mask ⊙ h), started from the
    /// unconstrained filter cut to the mask.
    fn solve(&mut self, fft: &mut Fft2, num: &[Complex32], den: &[f32]) {
        let n = self.mask.len();
        let mean_den = den.iter().map(|&d| d as f64).sum::<f64>() / n as f64;
        let (mu0, mu_max) = ((ADMM_MU * mean_den) as f32, (ADMM_MU_MAX * mean_den) as f32);
        let lambda = mu0 / 100.0;
        for (c, num) in num.chunks_exact(n).enumerate() {
            let (h, g, l, mask) = (&mut self.h, &mut self.g, &mut self.l, &self.mask);
            for i in 0..n {
                h[i] = num[i] / (den[i] + LAMBDA);
            }
            project(fft, h, mask, 1.0);
            l.fill(Complex32::default());
            let mut mu = mu0;
            for _ in 0..ADMM_ITERATIONS {
                for i in 0..n {
                    g[i] = (num[i] + h[i] * mu - l[i]) / (den[i] + mu);
                    h[i] = g[i] * mu + l[i];
                }
                project(fft, h, mask, 1.0 / (lambda + mu));
                for i in 0..n {
                    l[i] += (g[i] - h[i]) * mu;
                }
                mu = (mu * ADMM_BETA as f32).min(mu_max);
            }
            self.filt[c * n..(c + 1) * n].copy_from_slice(h);
        }
    }
}

/// Replaces the spectrum `h` by that of its real spatial part times `mask` times `k`.
fn project(fft: &mut Fft2, h: &mut [Complex32], mask: &[f32], k: f32) {
    fft.run(h, true);
    for (v, m) in h.iter_mut().zip(mask) {
        *v = Complex32::new(v.re * m * k, 0.0);
    }
    fft.run(h, false);
}

/// The support of a filter for a target `box_w × box_h` model px centred in an `mw × mh` window,
/// in the filter's coordinates: each model px's share covered by the box (the box's centre is
/// the window's, continuous coordinate mw/2, mh/2 with px j spanning [j, j+1]), flipped (the
/// response is the correlation Σ_t w(t)·z(t+s) with the template w, whose spectrum the filter
/// is the conjugate of: kernel(t) = w(−t)).
fn support_mask(mw: usize, mh: usize, box_w: f64, box_h: f64) -> Vec<f32> {
    let cover = |j: usize, len: usize, side: f64| {
        let (lo, hi) = (len as f64 / 2.0 - side / 2.0, len as f64 / 2.0 + side / 2.0);
        ((j as f64 + 1.0).min(hi) - (j as f64).max(lo)).clamp(0.0, 1.0)
    };
    let mut mask = vec![0.0f32; mw * mh];
    for y in 0..mh {
        for x in 0..mw {
            let (fx, fy) = ((mw - x) % mw, (mh - y) % mh);
            mask[fy * mw + fx] = (cover(x, mw, box_w) * cover(y, mh, box_h)) as f32;
        }
    }
    mask
}

/// Two zero-mean opponent-colour channels of a BGR window (0–255) into `out` (2·n values):
/// (R − G)/√2 and (R + G − 2B)/√6, /255, times `weight`.
fn opponent_colour(bgr: &[opencv::core::Vec3f], weight: f32, out: &mut [f32]) {
    let n = bgr.len();
    let (o1, o2) = out.split_at_mut(n);
    for (i, p) in bgr.iter().enumerate() {
        let (b, g, r) = (p[0], p[1], p[2]);
        o1[i] = (r - g) / (std::f32::consts::SQRT_2 * 255.0);
        o2[i] = (r + g - 2.0 * b) / (6f32.sqrt() * 255.0);
    }
    for ch in [o1, o2] {
        let mean = ch.iter().sum::<f32>() / n as f32;
        ch.iter_mut().for_each(|v| *v = (*v - mean) * weight);
    }
}

/// One response map's best peak.
#[derive(Debug, Clone, Copy)]
struct Peak {
    /// Displacement of the target from the window centre, native px.
    shift: Vector2<f64>,
    psr: f64,
}

pub struct Dcf {
    cfg: DetectorConfig,
    /// Model grid (FFT size).
    mw: usize,
    mh: usize,
    /// Target size in native px at scale 1 (the seed's box).
    base_w: f64,
    base_h: f64,
    /// Native px per model px at scale 1.
    native_per_model: f64,
    /// Current size relative to the seed, and width-to-height ratio relative to the seed's.
    scale: f64,
    aspect: f64,
    channels: usize,
    /// Small-target model (see the module's docs): set at seeding.
    small: bool,
    constraint: Option<Constraint>,
    num: Vec<Complex32>,
    den: Vec<f32>,
    label_hat: Vec<Complex32>,
    hann: Vec<f32>,
    fft: Option<Fft2>,
    scale_filter: Option<ScaleFilter>,
    /// The aspect filter (`dcf_aspects` > 1): as the scale filter, over width-to-height ratios.
    aspect_filter: Option<ScaleFilter>,
    pyr: Pyramid,
    /// The colour frame's pyramid (small-target model).
    pyr_bgr: Pyramid,
    // Buffers reused every frame.
    patch_m: Mat,
    patch_bgr: Mat,
    feat: Vec<f32>,
    spec: Vec<Complex32>,
    resp: Vec<Complex32>,
    work: Vec<f32>,
    /// Scale, aspect and PSR of the last detection, for [`Detector::accepted`].
    last_scale: f64,
    last_aspect: f64,
    last_psr: f64,
    /// Frames detected since seeding, and whether this frame's detection ran the scale filter.
    frames: u64,
    scaled_now: bool,
    /// The model window's axes against the image's (radians, from +x towards +y): the camera's
    /// roll since seeding, so a turning view keeps the target upright in the model. Whether this
    /// frame's roll is in it yet.
    roll: f64,
    rolled: bool,
    /// The camera's last rolls (the filter's memory of frames), until their sum reaches
    /// `dcf_follow_roll_deg`; from then on (for the clip) the window follows every roll.
    recent_rolls: std::collections::VecDeque<f64>,
    follows_roll: bool,
    /// The point-flow scale step, the previous frame (grey) and the box accepted in it (`None`
    /// when the previous frame had no accepted box), and the box accepted in this frame.
    flow: FlowScale,
    prev_grey: Mat,
    prev_box: Option<BBox>,
    box_now: Option<BBox>,
    /// The size doubt (module docs), and what it becomes if this frame's detection is accepted.
    doubt: f64,
    doubt_next: f64,
    /// This frame's point-flow growth of the previous box, when measured.
    last_flow: Option<Growth>,
}

impl Dcf {
    pub fn new(cfg: DetectorConfig) -> Self {
        let channels = 1 + cfg.dcf_orientations as usize;
        Self {
            cfg,
            mw: 0,
            mh: 0,
            base_w: 0.0,
            base_h: 0.0,
            native_per_model: 1.0,
            scale: 1.0,
            aspect: 1.0,
            channels,
            small: false,
            constraint: None,
            num: Vec::new(),
            den: Vec::new(),
            label_hat: Vec::new(),
            hann: Vec::new(),
            fft: None,
            scale_filter: None,
            aspect_filter: None,
            pyr: Pyramid::default(),
            pyr_bgr: Pyramid::default(),
            patch_m: Mat::default(),
            patch_bgr: Mat::default(),
            feat: Vec::new(),
            spec: Vec::new(),
            resp: Vec::new(),
            work: Vec::new(),
            last_scale: 1.0,
            last_aspect: 1.0,
            last_psr: 0.0,
            frames: 0,
            scaled_now: false,
            roll: 0.0,
            rolled: false,
            recent_rolls: std::collections::VecDeque::new(),
            follows_roll: false,
            flow: FlowScale::default(),
            prev_grey: Mat::default(),
            prev_box: None,
            box_now: None,
            doubt: 1.0,
            doubt_next: 1.0,
            last_flow: None,
        }
    }

    /// The size doubt once the box grows by `grown` this frame: the points' growth over it when
    /// the flow measured a clear one, else as it was.
    fn doubt_after(&self, grown: f64) -> f64 {
        match self.last_flow.filter(clear_growth) {
            Some(g) => (self.doubt * g.scale / grown).clamp(DOUBT_RANGE.0, DOUBT_RANGE.1),
            None => self.doubt,
        }
    }

    pub fn is_seeded(&self) -> bool {
        self.fft.is_some()
    }

    /// Current box size in px.
    pub fn box_size(&self) -> (f64, f64) {
        self.size_at(self.scale, self.aspect)
    }

    /// The box size at relative `scale` and `aspect` (the seed's box at 1, 1): the aspect
    /// stretches the width by its square root and shrinks the height by as much.
    fn size_at(&self, scale: f64, aspect: f64) -> (f64, f64) {
        let r = aspect.sqrt();
        (self.base_w * scale * r, self.base_h * scale / r)
    }

    /// True when the last accepted detection was confident enough to learn from.
    /// Turns the model's axes by this frame's camera roll, once a frame, once the camera's roll
    /// is sustained (`dcf_follow_roll_deg` over the filter's memory).
    fn follow_roll(&mut self, input: &DetectInput<'_>) {
        if self.rolled {
            return;
        }
        self.rolled = true;
        let r = input.roll_from_prev;
        if !self.follows_roll {
            let rate = self.cfg.dcf_learning_rate;
            let memory = if rate > 0.0 { (1.0 / rate).round().max(1.0) as usize } else { usize::MAX };
            self.recent_rolls.push_back(r);
            if self.recent_rolls.len() > memory {
                self.recent_rolls.pop_front();
            }
            let sum: f64 = self.recent_rolls.iter().sum();
            self.follows_roll = sum.abs().to_degrees() >= self.cfg.dcf_follow_roll_deg && r != 0.0;
        }
        if self.follows_roll {
            self.roll += r;
        }
    }

    pub fn learned_last(&self) -> bool {
        self.last_psr >= self.cfg.dcf_update_min_psr && self.cfg.dcf_learning_rate > 0.0
    }

    /// A scale or aspect filter of `samples` samples `step` apart, learnt from `bbox` (centred on
    /// `centre`); `None` when it is off (one sample, or a step of 1).
    fn stretch_filter(
        &mut self,
        input: &DetectInput<'_>,
        centre: Vector2<f64>,
        bbox: &BBox,
        samples: u32,
        step: f64,
        stretch: Stretch,
    ) -> Result<Option<ScaleFilter>> {
        if samples <= 1 || step <= 1.0 {
            return Ok(None);
        }
        let bins = self.cfg.dcf_orientations as usize;
        let mut f = ScaleFilter::new(samples as usize, step, bbox.w, bbox.h, bins, stretch)?;
        f.sample(&mut self.pyr, input.grey, centre, self.roll, (bbox.w, bbox.h), bins)?;
        f.learn(1.0);
        Ok(Some(f))
    }

    /// Features of the window centred on `centre` (image px) at relative scale `s`, into
    /// `self.spec` (their 2-D spectra, channel after channel).
    fn extract(&mut self, input: &DetectInput<'_>, centre: Vector2<f64>, s: f64) -> Result<()> {
        let (mw, mh) = (self.mw, self.mh);
        let k = self.native_per_model * s;
        let level = Pyramid::level_for(k);
        let native = (mw as f64 * k, mh as f64 * k);
        self.pyr.sample(input.grey, centre, self.roll, native, (mw, mh), level, &mut self.patch_m)?;
        let px = self.patch_m.data_typed::<f32>().cv("dcf: window data")?;
        features(px, mw, mh, self.cfg.dcf_orientations as usize, &mut self.feat, &mut self.work);
        let n = mw * mh;
        if self.small {
            self.feat[..n].iter_mut().for_each(|v| *v *= SMALL_GREY_WEIGHT);
            self.pyr_bgr.sample(input.bgr, centre, self.roll, native, (mw, mh), level, &mut self.patch_bgr)?;
            let bgr = self.patch_bgr.data_typed::<opencv::core::Vec3f>().cv("dcf: colour window")?;
            let base = self.feat.len();
            self.feat.resize(base + 2 * n, 0.0);
            opponent_colour(bgr, SMALL_COLOUR_WEIGHT, &mut self.feat[base..]);
        }
        self.spec.resize(self.channels * n, Complex32::default());
        let fft = self.fft.as_mut().expect("seeded");
        for c in 0..self.channels {
            let f = &self.feat[c * n..(c + 1) * n];
            let out = &mut self.spec[c * n..(c + 1) * n];
            for i in 0..n {
                out[i] = Complex32::new(f[i] * self.hann[i], 0.0);
            }
            fft.run(out, false);
        }
        Ok(())
    }

    /// Blends the filter towards the spectra in `self.spec` at `rate` (1 = replace).
    fn learn(&mut self, rate: f32) {
        let n = self.mw * self.mh;
        for i in 0..n {
            let mut d = 0.0;
            for c in 0..self.channels {
                let f = self.spec[c * n + i];
                let a = self.label_hat[i] * f.conj();
                let slot = &mut self.num[c * n + i];
                *slot = *slot * (1.0 - rate) + a * rate;
                d += f.norm_sqr();
            }
            self.den[i] = self.den[i] * (1.0 - rate) + d * rate;
        }
        if let Some(c) = self.constraint.as_mut() {
            c.solve(self.fft.as_mut().expect("seeded"), &self.num, &self.den);
        }
    }

    /// The response to the window at `centre`, scale `s`, and its best peak among displacements
    /// that put the centre inside `gate` (plus the search margin).
    fn respond(&mut self, input: &DetectInput<'_>, centre: Vector2<f64>, s: f64, gate: &Gate) -> Result<Option<Peak>> {
        self.extract(input, centre, s)?;
        let (mw, mh) = (self.mw, self.mh);
        let n = mw * mh;
        self.resp.clear();
        self.resp.resize(n, Complex32::default());
        match &self.constraint {
            Some(con) => {
                for i in 0..n {
                    self.resp[i] = (0..self.channels).map(|c| con.filt[c * n + i] * self.spec[c * n + i]).sum();
                }
            }
            None => {
                for i in 0..n {
                    let mut acc = Complex32::default();
                    for c in 0..self.channels {
                        acc += self.num[c * n + i] * self.spec[c * n + i];
                    }
                    self.resp[i] = acc / (self.den[i] + LAMBDA);
                }
            }
        }
        self.fft.as_mut().expect("seeded").run(&mut self.resp, true);
        let (kx, ky) = (self.native_per_model * s, self.native_per_model * s);
        let signed = |i: usize, len: usize| if i <= len / 2 { i as i64 } else { i as i64 - len as i64 };
        let m = self.cfg.search_margin_px;
        let (sn, cs) = self.roll.sin_cos();
        // A model offset in image px: the window's axes are turned by the roll.
        let turn = |v: Vector2<f64>| Vector2::new(cs * v.x - sn * v.y, sn * v.x + cs * v.y);
        let allowed = |dx: i64, dy: i64| {
            let c = centre + turn(Vector2::new(dx as f64 * kx, dy as f64 * ky));
            (c.x - gate.centre.x).abs() <= gate.half.x + m && (c.y - gate.centre.y).abs() <= gate.half.y + m
        };
        let mut best: Option<(usize, usize, f32)> = None;
        for y in 0..mh {
            let dy = signed(y, mh);
            for x in 0..mw {
                let v = self.resp[y * mw + x].re;
                if best.map(|b| v > b.2).unwrap_or(true) && allowed(signed(x, mw), dy) {
                    best = Some((x, y, v));
                }
            }
        }
        let Some((bx, by, peak)) = best else { return Ok(None) };
        let at = |x: usize, y: usize| self.resp[y * mw + x].re as f64;
        let vertex = super::parabola_vertex;
        let p = peak as f64;
        let sx = vertex(at((bx + mw - 1) % mw, by), p, at((bx + 1) % mw, by));
        let sy = vertex(at(bx, (by + mh - 1) % mh), p, at(bx, (by + 1) % mh));
        // Sidelobe: everything but a square around the peak (circular distance).
        let (mut sum, mut sum2, mut count) = (0.0f64, 0.0f64, 0usize);
        for y in 0..mh {
            let ddy = signed((y + mh - by) % mh, mh).abs();
            for x in 0..mw {
                let ddx = signed((x + mw - bx) % mw, mw).abs();
                if ddx <= PSR_EXCLUDE && ddy <= PSR_EXCLUDE {
                    continue;
                }
                let v = self.resp[y * mw + x].re as f64;
                sum += v;
                sum2 += v * v;
                count += 1;
            }
        }
        let psr = if count > 1 {
            let mean = sum / count as f64;
            let sd = (sum2 / count as f64 - mean * mean).max(0.0).sqrt();
            (p - mean) / sd.max(1e-9)
        } else {
            0.0
        };
        let shift = turn(Vector2::new((signed(bx, mw) as f64 + sx) * kx, (signed(by, mh) as f64 + sy) * ky));
        Ok(Some(Peak { shift, psr }))
    }
}

/// Dense features of a `w × h` grey window (0–255) into `out` (`1 + bins` channels, each
/// `w·h`, channel-major): zero-mean grey /255, then gradient magnitude soft-binned by unsigned
/// orientation, pooled 3×3 and divided by the local (5×5) mean magnitude plus [`NORM_EPS`].
///
/// The gradients are formed a row at a time (central differences, one-sided at the edges) so
/// they vectorise; every value is computed with the same operations in the same order as the
/// plain per-pixel loop (kept in the tests as the reference), so the result is bit for bit
/// the same.
fn features(px: &[f32], w: usize, h: usize, bins: usize, out: &mut Vec<f32>, work: &mut Vec<f32>) {
    let n = w * h;
    out.clear();
    out.resize((1 + bins) * n, 0.0);
    let mean = px.iter().sum::<f32>() / n as f32;
    for (o, p) in out[..n].iter_mut().zip(px) {
        *o = (p - mean) / 255.0;
    }
    work.clear();
    work.resize(4 * n, 0.0);
    let (mag, rest) = work.split_at_mut(n);
    let (tmp, rest) = rest.split_at_mut(n);
    let (gxs, gys) = rest.split_at_mut(n);
    for y in 0..h {
        let (ym, yp) = (y.saturating_sub(1), (y + 1).min(h - 1));
        let row = &px[y * w..(y + 1) * w];
        let gx = &mut gxs[y * w..(y + 1) * w];
        if w >= 3 {
            for ((g, a), b) in gx[1..w - 1].iter_mut().zip(&row[2..]).zip(&row[..w - 2]) {
                *g = (a - b) / 510.0;
            }
        }
        for x in [0, w - 1] {
            let (xm, xp) = (x.saturating_sub(1), (x + 1).min(w - 1));
            gx[x] = (row[xp] - row[xm]) / 510.0;
        }
        let (up, down) = (&px[yp * w..(yp + 1) * w], &px[ym * w..(ym + 1) * w]);
        for ((g, a), b) in gys[y * w..(y + 1) * w].iter_mut().zip(up).zip(down) {
            *g = (a - b) / 510.0;
        }
    }
    for ((m, gx), gy) in mag.iter_mut().zip(gxs.iter()).zip(gys.iter()) {
        *m = (gx * gx + gy * gy).sqrt();
    }
    if bins > 0 {
        let k = bins as f32;
        for i in 0..n {
            let m = mag[i];
            if m == 0.0 {
                continue;
            }
            let theta = unsigned_orientation(gxs[i], gys[i]);
            let pos = theta / std::f32::consts::PI * k;
            // pos ≥ 0 (or −0): truncation is its floor (no libm call), and a −0 floor only
            // changes the sign of a zero weight, which adds nothing.
            let fl = (pos as u32) as f32;
            let b0 = (pos as usize) % bins;
            let f = pos - fl;
            out[(1 + b0) * n + i] += m * (1.0 - f);
            out[(1 + (b0 + 1) % bins) * n + i] += m * f;
        }
    }
    for b in 0..bins {
        let ch = &mut out[(1 + b) * n..(2 + b) * n];
        box_blur(ch, tmp, w, h, 1);
    }
    box_blur(mag, tmp, w, h, 2);
    for b in 0..bins {
        let ch = &mut out[(1 + b) * n..(2 + b) * n];
        for (c, m) in ch.iter_mut().zip(mag.iter()) {
            *c /= m + NORM_EPS;
        }
    }
}

/// In-place mean over a (2r+1)² square, edges clamped; `tmp` holds `w·h` values.
fn box_blur(v: &mut [f32], tmp: &mut [f32], w: usize, h: usize, r: usize) {
    let k = 1.0 / (2 * r + 1) as f32;
    let clamp = |i: isize, len: usize| i.clamp(0, len as isize - 1) as usize;
    // Rows: a running sum each, four rows side by side (independent chains of additions).
    let mut y = 0;
    while y + 4 <= h {
        let rows: [&[f32]; 4] = std::array::from_fn(|j| &v[(y + j) * w..(y + j + 1) * w]);
        let mut s: [f32; 4] = std::array::from_fn(|j| (-(r as isize)..=r as isize).map(|d| rows[j][clamp(d, w)]).sum());
        for x in 0..w {
            let (add, sub) = (clamp(x as isize + r as isize + 1, w), clamp(x as isize - r as isize, w));
            for j in 0..4 {
                tmp[(y + j) * w + x] = s[j] * k;
                s[j] += rows[j][add] - rows[j][sub];
            }
        }
        y += 4;
    }
    for (row, out) in v[y * w..].chunks_exact(w).zip(tmp[y * w..].chunks_exact_mut(w)) {
        let mut s: f32 = (-(r as isize)..=r as isize).map(|d| row[clamp(d, w)]).sum();
        for x in 0..w {
            out[x] = s * k;
            s += row[clamp(x as isize + r as isize + 1, w)] - row[clamp(x as isize - r as isize, w)];
        }
    }
    // Columns: whole rows added at once (vectorised).
    for y in 0..h {
        let out = &mut v[y * w..(y + 1) * w];
        out.fill(0.0);
        for d in -(r as isize)..=r as isize {
            let src = &tmp[clamp(y as isize + d, h) * w..][..w];
            for (o, s) in out.iter_mut().zip(src) {
                *o += s * k;
            }
        }
    }
}

/// Orientation of (x, y) folded into [0, π), to about 0.005 rad (a polynomial arctangent).
fn unsigned_orientation(x: f32, y: f32) -> f32 {
    use std::f32::consts::{FRAC_PI_2, PI};
    let (ax, ay) = (x.abs(), y.abs());
    let (num, den) = if ax >= ay { (ay, ax) } else { (ax, ay) };
    let t = if den > 0.0 { num / den } else { 0.0 };
    // atan(t) on [0, 1]
    let a = t * (std::f32::consts::FRAC_PI_4 + 0.273 * (1.0 - t));
    let a = if ax >= ay { a } else { FRAC_PI_2 - a };
    // Quadrant, then fold by π.
    let full = match (x >= 0.0, y >= 0.0) {
        (true, true) => a,
        (false, true) => PI - a,
        (false, false) => -PI + a,
        (true, false) => -a,
    };
    if full < 0.0 {
        full + PI
    } else if full >= PI {
        full - PI
    } else {
        full
    }
}

impl Detector for Dcf {
    fn name(&self) -> &'static str {
        "dcf"
    }

    fn box_size(&self) -> Option<(f64, f64)> {
        Some(Dcf::box_size(self))
    }

    fn learned_appearance(&self) -> bool {
        self.learned_last()
    }

    fn learns_unverified(&self) -> bool {
        true
    }

    /// A gate is required: the filter searches one window around the predicted centre. Without
    /// one (a whole-frame search) it returns nothing; re-acquisition uses the template matcher.
    fn detect(&mut self, input: &DetectInput<'_>, gate: Option<&Gate>) -> Result<Vec<Detection>> {
        let Some(gate) = gate else { return Ok(Vec::new()) };
        if !self.is_seeded() {
            return Ok(Vec::new());
        }
        self.follow_roll(input);
        self.pyr.new_frame();
        self.pyr_bgr.new_frame();
        let Some(best) = self.respond(input, gate.centre, self.scale, gate)? else {
            return Ok(Vec::new());
        };
        self.last_psr = best.psr;
        self.last_scale = self.scale;
        self.last_aspect = self.aspect;
        self.scaled_now = self.frames.is_multiple_of(self.cfg.dcf_scale_every as u64);
        self.frames += 1;
        let centre = gate.centre + best.shift;
        let size = self.box_size();
        let bins = self.cfg.dcf_orientations as usize;
        if let (true, Some(sf)) = (self.scaled_now, self.scale_filter.as_mut()) {
            sf.sample(&mut self.pyr, input.grey, centre, self.roll, size, bins)?;
            self.last_scale = self.scale * sf.estimate();
        }
        // The aspect at the new size (the two searches in turn, each one-dimensional).
        let sized = self.size_at(self.last_scale, self.aspect);
        if let (true, Some(af)) = (self.scaled_now, self.aspect_filter.as_mut()) {
            af.sample(&mut self.pyr, input.grey, centre, self.roll, sized, bins)?;
            let (lo, hi) = ASPECT_RANGE;
            self.last_aspect = (self.aspect * af.estimate()).clamp(lo, hi);
        }
        self.last_flow = None;
        if let Some(pb) = self.prev_box.as_ref() {
            let (px, py) = pb.centre();
            let shift = centre - Vector2::new(px, py);
            self.last_flow = self.flow.estimate(&self.prev_grey, input.grey, pb, shift, FLOW_MIN_SIDE_PX)?;
        }
        self.doubt_next = self.doubt_after(self.last_scale / self.scale);
        let box_area = self.base_w * self.base_h * self.scale * self.scale;
        let wide = 4.0 * gate.half.x * gate.half.y > self.cfg.wide_gate_area_ratio * box_area;
        let needed = if wide { self.cfg.dcf_update_min_psr } else { self.cfg.dcf_min_psr };
        if best.psr < needed {
            return Ok(Vec::new());
        }
        let (w, h) = self.size_at(self.last_scale, self.last_aspect);
        Ok(vec![Detection { bbox: BBox::from_centre(centre.x, centre.y, w, h), centre, score: best.psr }])
    }

    fn seed(&mut self, input: &DetectInput<'_>, bbox: &BBox) -> Result<()> {
        // The doubt is about the target's size: carried to the new box, relative to its size.
        if self.is_seeded() {
            let (w, h) = self.box_size();
            let ratio = ((w * h) / (bbox.w * bbox.h).max(1e-9)).sqrt();
            self.doubt = (self.doubt * ratio).clamp(DOUBT_RANGE.0, DOUBT_RANGE.1);
        }
        self.box_now = Some(*bbox);
        self.frames = 0;
        // The model's axes are the image's from here on.
        self.roll = 0.0;
        self.rolled = true;
        self.pyr.new_frame();
        self.pyr_bgr.new_frame();
        let side = (bbox.w.max(1.0) * bbox.h.max(1.0)).sqrt();
        self.small = side < self.cfg.dcf_small_target_px;
        let mut pad = 1.0 + 2.0 * self.cfg.dcf_padding;
        if self.small {
            pad = pad.max(self.cfg.dcf_small_window_px / side);
        }
        let (ww, wh) = (bbox.w.max(1.0) * pad, bbox.h.max(1.0) * pad);
        // Long side of the model grid: at most MAX_NATIVE_PER_MODEL native px per model px while
        // the grid stays within [dcf_window_px, dcf_window_max_px].
        let (lo, hi) = (self.cfg.dcf_window_px as f64, self.cfg.dcf_window_max_px.max(self.cfg.dcf_window_px) as f64);
        let long = (ww.max(wh) / MAX_NATIVE_PER_MODEL).clamp(lo, hi);
        self.native_per_model = ww.max(wh) / long;
        self.mw = fft_friendly((ww / self.native_per_model).round() as usize).max(8);
        self.mh = fft_friendly((wh / self.native_per_model).round() as usize).max(8);
        self.base_w = bbox.w;
        self.base_h = bbox.h;
        self.scale = 1.0;
        self.last_scale = 1.0;
        self.aspect = 1.0;
        self.last_aspect = 1.0;
        let (mw, mh) = (self.mw, self.mh);
        let n = mw * mh;
        self.hann = (0..n).map(|i| (hann(i % mw, mw) * hann(i / mw, mh)) as f32).collect();
        let mut fft = Fft2::new(mw, mh);
        let sigma = LABEL_SIGMA * (bbox.w * bbox.h).sqrt() / self.native_per_model;
        let circ = |i: usize, len: usize| i.min(len - i) as f64;
        let mut label: Vec<Complex32> = (0..n)
            .map(|i| {
                let (dx, dy) = (circ(i % mw, mw), circ(i / mw, mh));
                Complex32::new((-(dx * dx + dy * dy) / (2.0 * sigma * sigma)).exp() as f32, 0.0)
            })
            .collect();
        fft.run(&mut label, false);
        self.label_hat = label;
        self.fft = Some(fft);
        self.channels = 1 + self.cfg.dcf_orientations as usize + if self.small { 2 } else { 0 };
        self.num = vec![Complex32::default(); self.channels * n];
        self.den = vec![0.0; n];
        self.constraint = self.small.then(|| {
            let (bw, bh) = (bbox.w.max(1.0) / self.native_per_model, bbox.h.max(1.0) / self.native_per_model);
            Constraint::new(support_mask(mw, mh, bw, bh), self.channels)
        });
        let (cx, cy) = bbox.centre();
        let centre = Vector2::new(cx, cy);
        self.extract(input, centre, 1.0)?;
        self.learn(1.0);
        let (scales, aspects) = (self.cfg.dcf_scales, self.cfg.dcf_aspects);
        let (scale_step, aspect_step) = (self.cfg.dcf_scale_step, self.cfg.dcf_aspect_step);
        self.scale_filter = self.stretch_filter(input, centre, bbox, scales, scale_step, Stretch::Size)?;
        self.aspect_filter = self.stretch_filter(input, centre, bbox, aspects, aspect_step, Stretch::Aspect)?;
        Ok(())
    }

    fn size_doubt(&self) -> f64 {
        self.doubt
    }

    fn box_angle(&self) -> f64 {
        self.roll
    }

    fn end_frame(&mut self, input: &DetectInput<'_>) -> Result<()> {
        self.follow_roll(input);
        self.rolled = false;
        // Only a box the flow can measure needs the frame kept (a smaller one gives no estimate).
        self.prev_box = self.box_now.take().filter(|b| b.w.min(b.h) >= FLOW_MIN_SIDE_PX);
        if self.prev_box.is_some() {
            input.grey.copy_to(&mut self.prev_grey).cv("dcf: keeping the frame")?;
        }
        Ok(())
    }

    /// An unverified detection changes the size only as far as the point flow measured
    /// (`unverified_growth`; `detector.dcf_unverified_scale`), and the size doubt follows the
    /// growth taken.
    fn unverified(&mut self, input: &DetectInput<'_>, det: &Detection) -> Result<()> {
        if self.cfg.dcf_unverified_scale == UnverifiedScale::Flow {
            let grown = unverified_growth(self.last_scale / self.scale, self.last_flow);
            self.last_scale = self.scale * grown;
            self.doubt_next = self.doubt_after(grown);
        }
        self.accepted(input, det)
    }

    fn accepted(&mut self, input: &DetectInput<'_>, det: &Detection) -> Result<()> {
        // The scale filter's estimate is taken as it is (as in DSST): smoothing it would make the
        // filter learn at a lagging size and lock the size in.
        self.scale = self.last_scale;
        self.aspect = self.last_aspect;
        self.doubt = self.doubt_next;
        let (w, h) = self.box_size();
        self.box_now = Some(BBox::from_centre(det.centre.x, det.centre.y, w, h));
        if self.last_psr < self.cfg.dcf_update_min_psr || self.cfg.dcf_learning_rate <= 0.0 {
            return Ok(());
        }
        let rate = self.cfg.dcf_learning_rate as f32;
        self.extract(input, det.centre, self.scale)?;
        self.learn(rate);
        let size = self.box_size();
        let bins = self.cfg.dcf_orientations as usize;
        if let (true, Some(sf)) = (self.scaled_now, self.scale_filter.as_mut()) {
            // Re-sampled at the new size: learning from the samples the estimate was taken from
            // (centred on the old size) biases the filter towards "no change".
            sf.sample(&mut self.pyr, input.grey, det.centre, self.roll, size, bins)?;
            sf.learn(rate);
        }
        if let (true, Some(af)) = (self.scaled_now, self.aspect_filter.as_mut()) {
            af.sample(&mut self.pyr, input.grey, det.centre, self.roll, size, bins)?;
            af.learn(rate);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A verified small box is drawn with the tight ellipse down to the sides the point flow
    /// measures a size doubt on (`filter.tight_ellipse_verified_min_side_px`): below them a box
    /// on a part of the target has nothing but σ.
    #[test]
    fn the_verified_tight_ellipse_reaches_as_far_as_the_point_flow() {
        let f = crate::config::Config::default().filter;
        assert_eq!(f.tight_ellipse_verified_min_side_px, FLOW_MIN_SIDE_PX);
        assert!(f.tight_ellipse_verified_min_side_px <= f.tight_ellipse_min_side_px);
    }

    /// By hand: the flow's growth ± max(1%, 3 standard errors), in logarithms.
    #[test]
    fn an_unverified_growth_stays_within_the_flow() {
        let g = |scale, stderr| Some(Growth { scale, stderr });
        // No flow: no change, whatever the scale filter proposes.
        assert_eq!(unverified_growth(1.3, None), 1.0);
        // A still box (flow 1, stderr 0.001: the 1% floor): 5% growth is cut to e^0.01.
        assert!((unverified_growth(1.05, g(1.0, 0.001)) - 0.01f64.exp()).abs() < 1e-12);
        assert!((unverified_growth(0.9, g(1.0, 0.001)) - (-0.01f64).exp()).abs() < 1e-12);
        // Flow 1.1 with stderr 0.01 (3 errors: 0.03): 20% growth is cut to 1.1 · e^0.03, and no
        // change is raised to 1.1 · e^-0.03 (the box keeps up with what its points do).
        assert!((unverified_growth(1.2, g(1.1, 0.01)) - 1.1 * 0.03f64.exp()).abs() < 1e-12);
        assert!((unverified_growth(1.0, g(1.1, 0.01)) - 1.1 * (-0.03f64).exp()).abs() < 1e-12);
        // A proposal within the range is taken as it is.
        assert!((unverified_growth(1.09, g(1.1, 0.01)) - 1.09).abs() < 1e-12);
    }

    /// The plain per-pixel features (the reference [`features`] must equal bit for bit): dense features of a `w × h` grey window (0–255) into `out` (`1 + bins` channels, each
    /// `w·h`, channel-major): zero-mean grey /255, then gradient magnitude soft-binned by unsigned
    /// orientation, pooled 3×3 and divided by the local (5×5) mean magnitude plus [`NORM_EPS`].
    fn features_reference(px: &[f32], w: usize, h: usize, bins: usize, out: &mut Vec<f32>, work: &mut Vec<f32>) {
        let n = w * h;
        out.clear();
        out.resize((1 + bins) * n, 0.0);
        let mean = px.iter().sum::<f32>() / n as f32;
        for i in 0..n {
            out[i] = (px[i] - mean) / 255.0;
        }
        work.clear();
        work.resize(2 * n, 0.0);
        let (mag, tmp) = work.split_at_mut(n);
        let idx = |x: usize, y: usize| y * w + x;
        for y in 0..h {
            let (ym, yp) = (y.saturating_sub(1), (y + 1).min(h - 1));
            for x in 0..w {
                let (xm, xp) = (x.saturating_sub(1), (x + 1).min(w - 1));
                let gx = (px[idx(xp, y)] - px[idx(xm, y)]) / 510.0;
                let gy = (px[idx(x, yp)] - px[idx(x, ym)]) / 510.0;
                let m = (gx * gx + gy * gy).sqrt();
                mag[idx(x, y)] = m;
                if bins == 0 || m == 0.0 {
                    continue;
                }
                let theta = unsigned_orientation(gx, gy);
                let pos = theta / std::f32::consts::PI * bins as f32;
                let b0 = (pos.floor() as usize) % bins;
                let f = pos - pos.floor();
                out[(1 + b0) * n + idx(x, y)] += m * (1.0 - f);
                out[(1 + (b0 + 1) % bins) * n + idx(x, y)] += m * f;
            }
        }
        for b in 0..bins {
            let ch = &mut out[(1 + b) * n..(2 + b) * n];
            box_blur_reference(ch, tmp, w, h, 1);
        }
        box_blur_reference(mag, tmp, w, h, 2);
        for b in 0..bins {
            let ch = &mut out[(1 + b) * n..(2 + b) * n];
            for i in 0..n {
                ch[i] /= mag[i] + NORM_EPS;
            }
        }
    }

    /// In-place mean over a (2r+1)² square, edges clamped; `tmp` holds `w·h` values.
    fn box_blur_reference(v: &mut [f32], tmp: &mut [f32], w: usize, h: usize, r: usize) {
        let k = 1.0 / (2 * r + 1) as f32;
        let clamp = |i: isize, len: usize| i.clamp(0, len as isize - 1) as usize;
        // Rows: a running sum.
        for (row, out) in v.chunks_exact(w).zip(tmp.chunks_exact_mut(w)) {
            let mut s: f32 = (-(r as isize)..=r as isize).map(|d| row[clamp(d, w)]).sum();
            for x in 0..w {
                out[x] = s * k;
                s += row[clamp(x as isize + r as isize + 1, w)] - row[clamp(x as isize - r as isize, w)];
            }
        }
        // Columns: whole rows added at once (vectorised).
        for y in 0..h {
            let out = &mut v[y * w..(y + 1) * w];
            out.fill(0.0);
            for d in -(r as isize)..=r as isize {
                let src = &tmp[clamp(y as isize + d, h) * w..][..w];
                for (o, s) in out.iter_mut().zip(src) {
                    *o += s * k;
                }
            }
        }
    }

    #[test]
    fn features_equal_the_plain_loop_bit_for_bit() {
        let mut s: u64 = 88172645463325252;
        let mut rnd = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s % 256) as f32
        };
        for &(w, h) in &[(28usize, 18usize), (8, 8), (45, 30), (1, 5), (5, 1), (2, 2), (3, 7), (64, 40)] {
            // Flat runs (zero gradients), ramps and noise.
            let px: Vec<f32> = (0..w * h)
                .map(|i| {
                    if i % 11 < 3 {
                        100.0
                    } else if i % 7 == 0 {
                        (i % w) as f32
                    } else {
                        rnd()
                    }
                })
                .collect();
            for bins in [0usize, 1, 2, 6, 9] {
                let (mut a, mut b, mut wa, mut wb) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
                features(&px, w, h, bins, &mut a, &mut wa);
                features_reference(&px, w, h, bins, &mut b, &mut wb);
                assert_eq!(a.len(), b.len());
                for (i, (x, y)) in a.iter().zip(&b).enumerate() {
                    assert!(
                        x.to_bits() == y.to_bits() || (*x == 0.0 && *y == 0.0),
                        "{w}×{h}, {bins} bins, value {i}: {x} vs {y}"
                    );
                }
            }
            for r in 1..=3 {
                let (mut a, mut b) = (px.clone(), px.clone());
                let mut tmp = vec![0.0; w * h];
                box_blur(&mut a, &mut tmp, w, h, r);
                box_blur_reference(&mut b, &mut tmp, w, h, r);
                assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()), "{w}×{h} box blur r {r}");
            }
        }
    }

    #[test]
    fn fast_orientation_agrees_with_atan2() {
        for i in 0..3600 {
            let a = i as f32 * 0.1f32.to_radians();
            let (x, y) = (a.cos() * 3.0, a.sin() * 3.0);
            let mut want = y.atan2(x);
            if want < 0.0 {
                want += std::f32::consts::PI;
            }
            let got = unsigned_orientation(x, y);
            let d = (got - want).abs();
            let d = d.min(std::f32::consts::PI - d);
            assert!(d < 0.006, "angle {a}: {got} vs {want}");
        }
    }

    /// Hand-computed: 0.1° a frame for the filter's memory (50 frames at the default learning
    /// rate) sums to 5°, under the 7.5° of a sustained roll, so the window is not turned; at
    /// 0.5° a frame after that, the last 50 frames sum to 5 + 0.4·k degrees after k of them,
    /// 7.5° or more from the 7th on, which is followed: after 10, the window has turned by the
    /// last 4 rolls, 2°, and keeps following (1° a frame for 5 more: 7°).
    #[test]
    fn the_window_follows_the_roll_once_it_is_sustained() {
        let mut d = Dcf::new(DetectorConfig::default());
        let m = Mat::default();
        let frame = |d: &mut Dcf, deg: f64| {
            let input = DetectInput {
                bgr: &m,
                grey: &m,
                image_from_prev: crate::geometry::Affine2::identity(),
                roll_from_prev: deg.to_radians(),
            };
            d.end_frame(&input).unwrap();
        };
        for _ in 0..50 {
            frame(&mut d, 0.1);
        }
        assert_eq!(d.box_angle(), 0.0);
        for _ in 0..10 {
            frame(&mut d, 0.5);
        }
        assert!((d.box_angle().to_degrees() - 2.0).abs() < 1e-9, "{}", d.box_angle().to_degrees());
        for _ in 0..5 {
            frame(&mut d, 1.0);
        }
        assert!((d.box_angle().to_degrees() - 7.0).abs() < 1e-9, "{}", d.box_angle().to_degrees());
    }

    /// A window sampled with its axes turned by the angle the image turned shows what the
    /// unturned window showed before (to the interpolation's error), and an unturned one does
    /// not: the model of a target seen by a rolling camera stays upright.
    #[test]
    fn a_turned_window_on_a_turned_image_is_the_unturned_window() {
        use crate::vision::testing::{texture, turned};
        let a = texture(240, 240, 11, 2.5);
        let c = (120.0, 120.0);
        let p = Vector2::new(140.0, 105.0);
        for deg in [8.0f64, -15.0] {
            let (sn, cs) = deg.to_radians().sin_cos();
            let b = turned(&a, deg, c, (0.0, 0.0));
            // Pixel centres are at index + ½: the map above acts on indices, so turn p − ½.
            let (ux, uy) = (p.x - 0.5 - c.0, p.y - 0.5 - c.1);
            let q = Vector2::new(c.0 + cs * ux - sn * uy + 0.5, c.1 + sn * ux + cs * uy + 0.5);
            let mut pyr = Pyramid::default();
            let (mut want, mut same, mut plain) = (Mat::default(), Mat::default(), Mat::default());
            pyr.sample(&a, p, 0.0, (48.0, 36.0), (48, 36), 0, &mut want).unwrap();
            pyr.sample(&b, q, deg.to_radians(), (48.0, 36.0), (48, 36), 0, &mut same).unwrap();
            pyr.sample(&b, q, 0.0, (48.0, 36.0), (48, 36), 0, &mut plain).unwrap();
            let diff = |x: &Mat| {
                let (u, v) = (x.data_typed::<f32>().unwrap(), want.data_typed::<f32>().unwrap());
                u.iter().zip(v).map(|(a, b)| (a - b).abs() as f64).sum::<f64>() / u.len() as f64
            };
            let spread = {
                let v = want.data_typed::<f32>().unwrap();
                let mean = v.iter().map(|&x| x as f64).sum::<f64>() / v.len() as f64;
                (v.iter().map(|&x| (x as f64 - mean).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
            };
            assert!(diff(&same) < 0.15 * spread, "{deg}°: turned window off by {} (texture sd {spread})", diff(&same));
            assert!(diff(&plain) > 3.0 * diff(&same), "{deg}°: unturned {} vs turned {}", diff(&plain), diff(&same));
        }
    }

    #[test]
    fn scale_sample_blur_is_gaussian_blur_bit_for_bit() {
        for (seed, (w, h)) in [(22, 23), (4, 4), (31, 16), (45, 11)].into_iter().enumerate() {
            let m = crate::vision::testing::noise_f32(w, h, seed as u64);
            let mut want = Mat::default();
            imgproc::gaussian_blur(
                &m,
                &mut want,
                Size::new(0, 0),
                SCALE_SAMPLE_BLUR,
                0.0,
                opencv::core::BORDER_REPLICATE,
            )
            .unwrap();
            let k = imgproc::get_gaussian_kernel(9, SCALE_SAMPLE_BLUR, CV_32F).unwrap();
            let mut got = Mat::default();
            imgproc::sep_filter_2d(
                &m,
                &mut got,
                CV_32F,
                &k,
                &k,
                opencv::core::Point::new(-1, -1),
                0.0,
                opencv::core::BORDER_REPLICATE,
            )
            .unwrap();
            assert_eq!(want.data_typed::<f32>().unwrap(), got.data_typed::<f32>().unwrap(), "{w}x{h}");
        }
    }

    #[test]
    fn box_blur_matches_a_direct_sum() {
        let (w, h, r) = (7, 5, 2);
        let v0: Vec<f32> = (0..w * h).map(|i| ((i * 13) % 7) as f32).collect();
        let mut v = v0.clone();
        let mut tmp = vec![0.0; w * h];
        box_blur(&mut v, &mut tmp, w, h, r);
        for y in 0..h {
            for x in 0..w {
                let mut s = 0.0;
                for dy in -2i32..=2 {
                    for dx in -2i32..=2 {
                        let xx = (x as i32 + dx).clamp(0, w as i32 - 1) as usize;
                        let yy = (y as i32 + dy).clamp(0, h as i32 - 1) as usize;
                        s += v0[yy * w + xx];
                    }
                }
                assert!((v[y * w + x] - s / 25.0).abs() < 1e-4);
            }
        }
    }

    /// The scale filter's direct DFT is rustfft's transform of every feature row along the
    /// scale index, bins 0 … n/2 (a length that is not a multiple of the block, so the last
    /// block is partial).
    #[test]
    fn scale_dft_equals_the_fft_of_each_feature_row() {
        let (n, dim) = (17, 150);
        let sf = ScaleFilter::new(n, 1.02, 40.0, 30.0, 6, Stretch::Size).unwrap();
        let samples: Vec<f32> = (0..n * dim).map(|i| (i * 37 % 101) as f32 / 50.0 - 1.0).collect();
        let mut spec = vec![Complex32::default(); dim * sf.bins_kept];
        scale_dft(&samples, n, dim, sf.bins_kept, &sf.dft_re, &sf.dft_im, &mut spec);
        let fft = FftPlanner::new().plan_fft_forward(n);
        for d in 0..dim {
            let mut row: Vec<Complex32> = (0..n).map(|s| Complex32::new(samples[s * dim + d], 0.0)).collect();
            fft.process(&mut row);
            for k in 0..sf.bins_kept {
                assert!((spec[k * dim + d] - row[k]).norm() < 1e-4, "feature {d}, bin {k}");
            }
        }
    }

    #[test]
    fn support_mask_of_a_box_by_hand() {
        // A 3 × 2 model px box centred at (4, 3) of an 8 × 6 window covers x in [2.5, 5.5]
        // (px 2 and 5 half, 3 and 4 whole) and y in [2, 4] (px 2 and 3). In the filter's
        // coordinates px x goes to (8 − x) mod 8 and y to (6 − y) mod 6: x 2, 3, 4, 5 → 6, 5, 4, 3
        // and y 2, 3 → 4, 3.
        let m = support_mask(8, 6, 3.0, 2.0);
        let mut want = [0.0f32; 48];
        for (x, v) in [(3, 0.5), (4, 1.0), (5, 1.0), (6, 0.5)] {
            for y in [3, 4] {
                want[y * 8 + x] = v;
            }
        }
        assert_eq!(m, want);
    }

    #[test]
    fn constrained_filter_lives_on_its_mask_and_peaks_at_no_shift() {
        // One sample: a bright 3 × 3 blob in the middle of an 16 × 12 window over a ramp. Learnt
        // with a 5 × 5 support, the filter's kernel is zero off the support, and its response to
        // its own training sample is largest at zero displacement (where the label peaks).
        let (w, h) = (16, 12);
        let n = w * h;
        let mut fft = Fft2::new(w, h);
        let mut x: Vec<Complex32> = (0..n)
            .map(|i| {
                let (px, py) = (i % w, i / w);
                let blob = if (7..10).contains(&px) && (5..8).contains(&py) { 1.0 } else { 0.0 };
                Complex32::new(blob + 0.02 * px as f32, 0.0)
            })
            .collect();
        fft.run(&mut x, false);
        let circ = |i: usize, len: usize| i.min(len - i) as f64;
        let mut label: Vec<Complex32> = (0..n)
            .map(|i| {
                let (dx, dy) = (circ(i % w, w), circ(i / w, h));
                Complex32::new((-(dx * dx + dy * dy) / 2.0).exp() as f32, 0.0)
            })
            .collect();
        fft.run(&mut label, false);
        let num: Vec<Complex32> = (0..n).map(|i| label[i] * x[i].conj()).collect();
        let den: Vec<f32> = x.iter().map(|v| v.norm_sqr()).collect();
        let mut c = Constraint::new(support_mask(w, h, 5.0, 5.0), 1);
        c.solve(&mut fft, &num, &den);
        let mut kernel = c.filt.clone();
        fft.run(&mut kernel, true);
        let mut inside = 0.0f32;
        for (k, m) in kernel.iter().zip(&c.mask) {
            if *m == 0.0 {
                assert!(k.norm() < 1e-4, "kernel off its support: {k}");
            } else {
                inside += k.norm();
            }
        }
        assert!(inside > 1e-3, "the kernel is not zero on its support");
        let mut r: Vec<Complex32> = (0..n).map(|i| c.filt[i] * x[i]).collect();
        fft.run(&mut r, true);
        let best = (0..n).max_by(|&a, &b| r[a].re.total_cmp(&r[b].re)).unwrap();
        assert_eq!(best, 0, "response peak at ({}, {})", best % w, best / w);
    }

    #[test]
    fn opponent_colour_by_hand() {
        use opencv::core::Vec3f;
        // Two px, pure red and pure blue (BGR order). Red: (R − G)/√2 = 255/√2, (R + G − 2B)/√6
        // = 255/√6; blue: 0 and −510/√6. Per channel minus the mean, /255, × 2.
        let px = [Vec3f::from([0.0, 0.0, 255.0]), Vec3f::from([255.0, 0.0, 0.0])];
        let mut out = [0.0f32; 4];
        opponent_colour(&px, 2.0, &mut out);
        let (r2, r6) = (std::f32::consts::SQRT_2, 6f32.sqrt());
        let want = [1.0 / r2, -1.0 / r2, 3.0 / r6, -3.0 / r6];
        for (g, w) in out.iter().zip(want) {
            assert!((g - w).abs() < 1e-5, "{out:?} vs {want:?}");
        }
    }

    #[test]
    fn orientation_channels_of_a_vertical_edge() {
        // A vertical step edge has a horizontal gradient: orientation 0, all in bin 0.
        let (w, h) = (12, 10);
        let px: Vec<f32> = (0..w * h).map(|i| if i % w < 6 { 50.0 } else { 200.0 }).collect();
        let (mut out, mut work) = (Vec::new(), Vec::new());
        features(&px, w, h, 4, &mut out, &mut work);
        let n = w * h;
        let at = |c: usize, x: usize, y: usize| out[c * n + y * w + x];
        assert!(at(1, 6, 5) > 0.5, "bin 0 on the edge: {}", at(1, 6, 5));
        for c in 2..5 {
            assert!(at(c, 6, 5).abs() < 1e-6);
        }
        // Far from the edge there is no gradient.
        assert_eq!(at(1, 0, 5), 0.0);
        // Grey channel is zero-mean.
        assert!(out[..n].iter().sum::<f32>().abs() < 1e-3);
    }
}
