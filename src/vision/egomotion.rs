//! Camera motion between consecutive frames, composed into `scene_from_image`.
//!
//! A turntable pan (a rotation about the vertical axis with a small field of view) moves the
//! background as a near-uniform image translation, measured in two stages:
//! 1. **coarse**: phase correlation ([`PhaseCorrelation`], as `cv::phaseCorrelate`; invariant to
//!    exposure changes) of frames shrunk to at most `max_width_px`; the target's region is left out by a smooth hole in
//!    the correlation window, so the followed vehicle — nearly still in the image — does not pull
//!    the estimate to zero;
//! 2. **fine**: the most textured background patches of the previous full-resolution frame,
//!    away from the target, are found again by normalised cross-correlation (computed directly
//!    on the 8-bit pixels, exactly: [`match_grey`]) within a few pixels
//!    of the coarse shift, with a parabolic sub-pixel peak; the median of their shifts is the
//!    motion (robust to a lamp post or a passing object covering a few patches).
//!
//! The estimate's error enters the filter's process bound as `filter.ego_bound_px`.
//!
//! The same patches (and the next ones out, with `roll_patches` above `refine_patches` or on a
//! frame smaller than `roll_reference_px`: a turn moves a patch in proportion to its distance
//! from the turn's centre) give the camera's **roll** ([`CameraMotion::roll_rad`]): a drone that
//! turns its view turns the target's appearance, which the correlation filter compensates (its
//! window turned with the view). The patches nearest the target already give the roll's effect
//! on the target's position, so the motion handed to the filter stays a translation.

use crate::config::EgoMotionConfig;
use crate::error::{CvContext, Result};
use crate::geometry::{Affine2, BBox, CameraMotion, MotionStage};
use crate::vision::area::AreaResizer;
use crate::vision::ncc::{match_grey, ncc_peak_in, GreyMatch, GreyRect};
use crate::vision::phasecorr::PhaseCorrelation;
use opencv::core::{self, Mat, Rect, Scalar, Size, CV_32F};
use opencv::imgproc;
use opencv::prelude::*;

/// How much wider the fine stage searches when the first search finds too few patches.
const WIDE_REFINE_FACTOR: f64 = 3.0;

/// Grey-level standard deviation below which a patch is too flat to locate.
const MIN_PATCH_STDDEV: f64 = 3.0;

/// Side of the box blur that softens the edge of the hole over the target, px (shrunk frame).
const HOLE_BLUR_PX: i32 = 9;

/// Fine-stage patches are a 1/`PATCH_FRACTION` of the frame's short side, within
/// `PATCH_PX_RANGE` px: small enough for a direct (FFT-free) NCC, large enough to locate.
const PATCH_FRACTION: f64 = 16.0;
const PATCH_PX_RANGE: (i32, i32) = (12, 32);

/// Fewest patches whose median shift is trusted.
const MIN_AGREEING_PATCHES: usize = 3;

/// The roll's fit: reweighting rounds, Tukey's constant (in robust spreads of the residuals),
/// the least spread assumed (px: the sub-pixel peaks' precision), the fewest patches with
/// weight, and how many standard errors from 0 a turn must be.
const ROLL_ITERATIONS: usize = 5;
const TUKEY_C: f64 = 4.685;
const ROLL_MIN_SPREAD_PX: f64 = 0.05;
const ROLL_MIN_PATCHES: usize = 6;
const ROLL_SIGNIFICANCE: f64 = 4.0;
/// Rolls under this (radians a frame) are left to the appearance models' own learning, and a
/// still camera's rolls stay exactly 0.
const ROLL_MIN_RAD: f64 = 0.1 * std::f64::consts::PI / 180.0;

/// Estimates and accumulates the camera motion.
pub struct EgoMotion {
    cfg: EgoMotionConfig,
    prev_full: Mat,
    /// The fine stage's NCC map of one patch, with its buffers.
    ncc: GreyMatch,
    scale: f64,
    prev: Mat,
    cur: Mat,
    small: Mat,
    area: AreaResizer,
    hann: Mat,
    window: Mat,
    hole: Mat,
    hole_blurred: Mat,
    phase: PhaseCorrelation,
    /// Both frames weighted by the correlation window.
    weighted: (Vec<f32>, Vec<f32>),
    scene_from_image: Affine2,
    last_shift: (f64, f64),
}

impl EgoMotion {
    pub fn new(cfg: EgoMotionConfig) -> Self {
        Self {
            cfg,
            prev_full: Mat::default(),
            ncc: GreyMatch::default(),
            scale: 1.0,
            prev: Mat::default(),
            cur: Mat::default(),
            small: Mat::default(),
            area: AreaResizer::default(),
            hann: Mat::default(),
            window: Mat::default(),
            hole: Mat::default(),
            hole_blurred: Mat::default(),
            phase: PhaseCorrelation::default(),
            weighted: (Vec::new(), Vec::new()),
            scene_from_image: Affine2::identity(),
            last_shift: (0.0, 0.0),
        }
    }

    /// Measures the motion from the previous frame to `grey` (a continuous 8-bit grey frame, as
    /// `cvt_color` makes it), leaving out the targets `exclude` (image px of this frame; none,
    /// one, or several vehicles tracked at once). The first frame gives the identity. With
    /// targets, the background patches nearest to one are used first, and the motion's bound
    /// (`bound_px`) is the largest at any of them, so it holds at each.
    pub fn update(&mut self, grey: &Mat, exclude: &[BBox]) -> Result<CameraMotion> {
        if !self.cfg.enabled {
            return Ok(CameraMotion::identity());
        }
        let small = self.shrink(grey)?;
        let first = self.prev.empty() || self.prev.size().cv("size")? != self.cur.size().cv("size")?;
        if first || small.scale != self.scale {
            self.scale = small.scale;
            imgproc::create_hanning_window(&mut self.hann, small.size, CV_32F).cv("ego-motion: window")?;
        }
        if first {
            std::mem::swap(&mut self.prev, &mut self.cur);
            grey.copy_to(&mut self.prev_full).cv("ego-motion: remembering the frame")?;
            return Ok(CameraMotion { scene_from_image: self.scene_from_image, ..CameraMotion::identity() });
        }
        let (coarse, coarse_ok) = self.coarse_shift(&small, exclude)?;
        // A coarse estimate off by more than the fine stage's reach (a repetitive texture, a
        // blurred frame) gets a second, wider search before the coarse value is used alone.
        let r = self.cfg.refine_radius_px;
        let fine = match self.refine(grey, coarse, exclude, r)? {
            Some(f) => Some(f),
            None => self.refine(grey, coarse, exclude, WIDE_REFINE_FACTOR * r)?,
        };
        let stage = match (&fine, coarse_ok) {
            (Some(_), _) => MotionStage::Fine,
            (None, true) => MotionStage::Coarse,
            (None, false) => MotionStage::Held,
        };
        let Fine { shift: (dx, dy), roll_rad, bound_px } =
            fine.unwrap_or(Fine { shift: coarse, roll_rad: 0.0, bound_px: 0.0 });
        grey.copy_to(&mut self.prev_full).cv("ego-motion: remembering the frame")?;
        self.last_shift = (dx, dy);
        std::mem::swap(&mut self.prev, &mut self.cur);
        let image_from_prev = Affine2::translation(dx, dy);
        // A pixel p of this frame was at p − d in the previous one.
        self.scene_from_image = self.scene_from_image.compose(&image_from_prev.inverse().unwrap_or_default());
        Ok(CameraMotion { image_from_prev, scene_from_image: self.scene_from_image, roll_rad, stage, bound_px })
    }

    /// Shrinks `grey` by powers of two to at most `max_width_px` (even sizes keep the FFT fast)
    /// into `cur`, as float (the phase correlation works on float).
    fn shrink(&mut self, grey: &Mat) -> Result<Shrunk> {
        let (w, h) = (grey.cols(), grey.rows());
        let mut scale = 1.0;
        while (w as f64 * scale) > self.cfg.max_width_px as f64 {
            scale *= 0.5;
        }
        let sw = ((w as f64 * scale) as i32).max(16) & !1;
        let sh = ((h as f64 * scale) as i32).max(16) & !1;
        if scale != 1.0 || sw != w || sh != h {
            // As imgproc::resize(…, INTER_AREA), bit for bit (a non-integer factor, e.g. 540 rows
            // onto 66, takes OpenCV's slow generic path).
            self.area.resize(grey, &mut self.small, Size::new(sw, sh))?;
            self.small.convert_to(&mut self.cur, CV_32F, 1.0, 0.0).cv("ego-motion: converting")?;
        } else {
            grey.convert_to(&mut self.cur, CV_32F, 1.0, 0.0).cv("ego-motion: converting")?;
        }
        Ok(Shrunk { scale, size: Size::new(sw, sh), sx: sw as f64 / w as f64, sy: sh as f64 / h as f64 })
    }

    /// Coarse stage: phase correlation of the shrunk frames, in full-resolution px, and whether
    /// its peak was strong enough to trust; the previous shift when it was not.
    fn coarse_shift(&mut self, small: &Shrunk, exclude: &[BBox]) -> Result<((f64, f64), bool)> {
        let holed = !exclude.is_empty() && self.punch_holes(exclude, small)?;
        let window = if holed { &self.window } else { &self.hann };
        // Both frames weighted by this frame's window (the hole where the target is now).
        // OpenCV 4.6's cv::phaseCorrelate, used before, weighted its inputs in place when the
        // frame needed no padding, so the previous frame kept carried two windows. Over the 32
        // reference runs one window is as good: 17 frames vouching for a set that misses the
        // truth against 16, mean AUC 0.447 against 0.443.
        let (w, h) = (small.size.width as usize, small.size.height as usize);
        let wv = window.data_typed::<f32>().cv("ego-motion: window")?;
        let weigh = |m: &Mat, out: &mut Vec<f32>| -> Result<()> {
            let px = m.data_typed::<f32>().cv("ego-motion: frame")?;
            out.clear();
            out.extend(px.iter().zip(wv).map(|(v, k)| v * k));
            Ok(())
        };
        weigh(&self.prev, &mut self.weighted.0)?;
        weigh(&self.cur, &mut self.weighted.1)?;
        let ((sx, sy), response) = self.phase.run(&self.weighted.0, &self.weighted.1, w, h);
        let coarse_ok = response.is_finite() && response >= self.cfg.min_response;
        Ok(if coarse_ok { ((sx / small.sx, sy / small.sy), true) } else { (self.last_shift, false) })
    }

    /// Correlation window: Hann × (1 − smooth hole over each target and its margin), into
    /// `window`. False (use the plain Hann window) when every hole would be empty.
    fn punch_holes(&mut self, targets: &[BBox], small: &Shrunk) -> Result<bool> {
        let (sw, sh) = (small.size.width, small.size.height);
        let (sx, sy) = (small.sx, small.sy);
        let m = self.cfg.target_margin_px;
        let holes: Vec<Rect> = targets
            .iter()
            .filter_map(|b| {
                let x0 = ((b.x - m) * sx).floor().max(0.0) as i32;
                let y0 = ((b.y - m) * sy).floor().max(0.0) as i32;
                let x1 = ((b.x + b.w + m) * sx).ceil().min(sw as f64) as i32;
                let y1 = ((b.y + b.h + m) * sy).ceil().min(sh as f64) as i32;
                (x1 > x0 && y1 > y0).then(|| Rect::new(x0, y0, x1 - x0, y1 - y0))
            })
            .collect();
        if holes.is_empty() {
            return Ok(false);
        }
        // reuse the mask buffer: refill it rather than allocate one per frame
        if self.hole.rows() != sh || self.hole.cols() != sw {
            self.hole = Mat::new_rows_cols_with_default(sh, sw, CV_32F, Scalar::all(1.0)).cv("ego-motion: mask")?;
        } else {
            self.hole.set_to(&Scalar::all(1.0), &core::no_array()).cv("ego-motion: mask")?;
        }
        for r in holes {
            Mat::roi_mut(&mut self.hole, r)
                .cv("ego-motion: hole")?
                .set_to(&Scalar::all(0.0), &core::no_array())
                .cv("ego-motion: hole")?;
        }
        imgproc::blur(
            &self.hole,
            &mut self.hole_blurred,
            Size::new(HOLE_BLUR_PX, HOLE_BLUR_PX),
            core::Point::new(-1, -1),
            core::BORDER_REPLICATE,
        )
        .cv("ego-motion: hole")?;
        core::multiply(&self.hann, &self.hole_blurred, &mut self.window, 1.0, -1).cv("ego-motion: window")?;
        Ok(true)
    }

    /// Fine stage: median shift of the most textured background patches, found again by NCC
    /// within `refine_radius_px` of `coarse`, the roll their shifts show ([`roll`]), and the
    /// bound on the shift's error at the target they show ([`motion_bound`]). `None` when fewer
    /// than three patches are found.
    fn refine(&mut self, grey: &Mat, coarse: (f64, f64), exclude: &[BBox], radius: f64) -> Result<Option<Fine>> {
        let n_patches = self.cfg.refine_patches as usize;
        if n_patches == 0 || self.prev_full.empty() {
            return Ok(None);
        }
        let (w, h) = (grey.cols(), grey.rows());
        // small patches keep the NCC direct (no FFT) and cheap; a dozen of them is plenty
        let grid = PatchGrid {
            p: ((w.min(h) as f64 / PATCH_FRACTION).round() as i32).clamp(PATCH_PX_RANGE.0, PATCH_PX_RANGE.1),
            r: radius.ceil() as i32,
            c: (coarse.0.round() as i32, coarse.1.round() as i32),
        };
        let mut cands = self.patch_candidates(&grid, (w, h), coarse, exclude)?;
        rank_candidates(&mut cands, exclude);
        let mut shifts_x = Vec::with_capacity(n_patches);
        let mut shifts_y = Vec::with_capacity(n_patches);
        // The roll is fitted to these and the next ones out (more on a small frame: a turn moves
        // a patch in proportion to its distance from the turn's centre; `roll_patch_count`).
        let n_roll = n_patches.max(roll_patch_count(&self.cfg, w.min(h)));
        let mut moved = Vec::with_capacity(n_roll);
        for (k, (_, rect)) in cands.into_iter().take(n_roll).enumerate() {
            if let Some((dx, dy)) = self.patch_shift(grey, rect, &grid)? {
                if k < n_patches {
                    shifts_x.push(dx);
                    shifts_y.push(dy);
                }
                let at = (rect.x as f64 + rect.width as f64 / 2.0, rect.y as f64 + rect.height as f64 / 2.0);
                moved.push(Moved { at, shift: (dx, dy) });
            }
        }
        if shifts_x.len() < MIN_AGREEING_PATCHES {
            return Ok(None);
        }
        let sim = Similarity::fit(&moved);
        let shift = (median(&mut shifts_x), median(&mut shifts_y));
        let bound_px = if self.cfg.bound_sigmas > 0.0 {
            let at =
                |b: &BBox| motion_bound(sim.as_ref(), shift, b.centre(), &shifts_x, &shifts_y, self.cfg.bound_sigmas);
            exclude.iter().map(at).fold(0.0, f64::max)
        } else {
            0.0
        };
        Ok(Some(Fine { shift, roll_rad: roll(sim.as_ref()), bound_px }))
    }

    /// Candidate patches of the previous frame on a grid, inside the frame in both images at
    /// the coarse shift and off the target, each with its grey-level standard deviation.
    fn patch_candidates(
        &self,
        g: &PatchGrid,
        (w, h): (i32, i32),
        coarse: (f64, f64),
        exclude: &[BBox],
    ) -> Result<Vec<(f64, Rect)>> {
        let (p, r, (cx, cy)) = (g.p, g.r, g.c);
        let margin = self.cfg.target_margin_px;
        let mut cands: Vec<(f64, Rect)> = Vec::new();
        let step = p + p / 2;
        let mut y = r + cy.abs() + 1;
        while y + p + r + cy.abs() + 1 < h {
            let mut x = r + cx.abs() + 1;
            while x + p + r + cx.abs() + 1 < w {
                let rect = Rect::new(x, y, p, p);
                if exclude.iter().all(|b| off_target(b, margin, &rect, coarse)) {
                    cands.push((patch_stddev(&self.prev_full, rect)?, rect));
                }
                x += step;
            }
            y += step;
        }
        Ok(cands)
    }

    /// Where the previous frame's patch `rect` is in `grey`, searched within the grid's radius
    /// of the coarse shift: its shift with a sub-pixel peak, `None` when the match is weak or
    /// on the search window's edge.
    fn patch_shift(&mut self, grey: &Mat, rect: Rect, g: &PatchGrid) -> Result<Option<(f64, f64)>> {
        let (p, r, (cx, cy)) = (g.p, g.r, g.c);
        let search = Rect::new(rect.x + cx - r, rect.y + cy - r, p + 2 * r, p + 2 * r);
        let patch = GreyRect::of(&self.prev_full, rect)?;
        let (rw, rh) = match_grey(&GreyRect::of(grey, search)?, &patch, &mut self.ncc);
        let Some((loc, best, fx, fy)) = ncc_peak_in(&self.ncc.scores, rw, rh) else { return Ok(None) };
        let (rw, rh) = (rw as i32, rh as i32);
        // a peak on the search window's edge may be cut off: not trusted
        if best < self.cfg.min_patch_score || loc.x <= 0 || loc.y <= 0 || loc.x >= rw - 1 || loc.y >= rh - 1 {
            return Ok(None);
        }
        Ok(Some(((cx - r + loc.x) as f64 + fx, (cy - r + loc.y) as f64 + fy)))
    }
}

/// The fine stage's measurement: the shift where the target is, the roll, and the bound on the
/// shift's error it shows (px per axis; 0 when not asked for).
struct Fine {
    shift: (f64, f64),
    roll_rad: f64,
    bound_px: f64,
}

/// How far the camera motion `shift` (the median of the patches nearest the target, at
/// `target`) may be from the ground's true motion at the target, by the patches' own evidence:
/// its distance from the similarity fitted to all of them, evaluated at the target (a roll, a
/// zoom or a perspective the patches' median does not follow), plus `sigmas` standard errors of
/// that fitted value (the patches' scatter about the fit, and how far the target is from their
/// centre). Without a fit (too few patches), `sigmas` standard errors of the median of the
/// nearest ones (1.2533 × their spread about it ÷ √n). Per axis, the larger.
fn motion_bound(
    sim: Option<&Similarity>,
    shift: (f64, f64),
    target: (f64, f64),
    xs: &[f64],
    ys: &[f64],
    sigmas: f64,
) -> f64 {
    match sim {
        Some(s) => {
            let ((fx, fy), se) = s.shift_at(target);
            (shift.0 - fx).abs().max((shift.1 - fy).abs()) + sigmas * se
        }
        None => {
            let n = xs.len() as f64;
            let ss: f64 = xs.iter().zip(ys).map(|(x, y)| (x - shift.0).powi(2) + (y - shift.1).powi(2)).sum();
            let spread = (ss / (2.0 * n - 2.0).max(1.0)).max(ROLL_MIN_SPREAD_PX.powi(2)).sqrt();
            sigmas * 1.2533 * spread / n.sqrt()
        }
    }
}

/// The shrunk frame of the coarse stage: its scale, size, and the actual ratios of its sides to
/// the full frame's.
struct Shrunk {
    scale: f64,
    size: Size,
    sx: f64,
    sy: f64,
}

/// The fine stage's layout: patch side `p`, search radius `r` and the coarse shift rounded, `c`.
struct PatchGrid {
    p: i32,
    r: i32,
    c: (i32, i32),
}

/// The grey-level standard deviation of `rect` in the 8-bit grey `m`, as `core::mean_std_dev`
/// gives it bit for bit (its sums are exact integers, then the same double arithmetic), without
/// a call into OpenCV for each of the hundreds of patches a frame has.
fn patch_stddev(m: &Mat, rect: Rect) -> Result<f64> {
    let inside = rect.x >= 0 && rect.y >= 0 && rect.x + rect.width <= m.cols() && rect.y + rect.height <= m.rows();
    if m.typ() != core::CV_8UC1 || !m.is_continuous() || !inside || rect.width <= 0 || rect.height <= 0 {
        let roi = Mat::roi(m, rect).cv("ego-motion: patch")?;
        let (mut mean, mut sd) = (Scalar::default(), Scalar::default());
        core::mean_std_dev(&roi, &mut mean, &mut sd, &core::no_array()).cv("ego-motion: texture")?;
        return Ok(sd[0]);
    }
    let data = m.data_bytes().cv("ego-motion: texture")?;
    let cols = m.cols() as usize;
    let (x, w) = (rect.x as usize, rect.width as usize);
    let (mut sum, mut sq) = (0u64, 0u64);
    for y in rect.y as usize..(rect.y + rect.height) as usize {
        let row = &data[y * cols + x..y * cols + x + w];
        // 255² × a row of up to 66,000 px fits a u32.
        sum += row.iter().map(|&v| v as u32).sum::<u32>() as u64;
        sq += row.iter().map(|&v| v as u32 * v as u32).sum::<u32>() as u64;
    }
    let scale = 1.0 / (w * rect.height as usize) as f64;
    let mean = sum as f64 * scale;
    Ok((sq as f64 * scale - mean * mean).max(0.0).sqrt())
}

/// Whether the patch avoids the target `b` (grown by `margin`) where it was and where it is
/// now, i.e. also shifted by the coarse motion.
fn off_target(b: &BBox, margin: f64, rect: &Rect, coarse: (f64, f64)) -> bool {
    let (x0, y0, x1, y1) = (b.x - margin, b.y - margin, b.x + b.w + margin, b.y + b.h + margin);
    let (px0, py0, px1, py1) =
        (rect.x as f64, rect.y as f64, (rect.x + rect.width) as f64, (rect.y + rect.height) as f64);
    px1 < x0 - coarse.0.abs() || px0 > x1 + coarse.0.abs() || py1 < y0 - coarse.1.abs() || py0 > y1 + coarse.1.abs()
}

/// Textured patches only; with targets, the nearest to one first, since what the filter needs
/// is the camera's motion where the targets are (under a perspective pan the image motion varies
/// across the frame); without one, the most textured first.
fn rank_candidates(cands: &mut Vec<(f64, Rect)>, exclude: &[BBox]) {
    cands.retain(|c| c.0 >= MIN_PATCH_STDDEV);
    if exclude.is_empty() {
        cands.sort_by(|a, b| b.0.total_cmp(&a.0));
        return;
    }
    let d = |r: &Rect| {
        let (px, py) = (r.x as f64 + r.width as f64 / 2.0, r.y as f64 + r.height as f64 / 2.0);
        exclude
            .iter()
            .map(|b| {
                let (tx, ty) = b.centre();
                (px - tx).powi(2) + (py - ty).powi(2)
            })
            .fold(f64::INFINITY, f64::min)
    };
    cands.sort_by(|a, b| d(&a.1).total_cmp(&d(&b.1)));
}

/// The image's roll (radians, from +x towards +y) shown by the similarity fitted to the patches
/// found again ([`Similarity::fit`]): a similarity (turn, scale, translation) fitted to their shifts by iteratively
/// reweighted least squares (Tukey's biweight, starting from the median shift, so a few patches
/// on a moving object or a fixed screen inset carry no weight), in its linear form
/// `shift = t + a·u + b·u⊥` about the weighted centre (`u` a patch's offset from it, `u⊥` that
/// turned a quarter; roll = atan2(b, 1 + a)). A zoom or a perspective's spreading is its scale,
/// not a turn. 0 unless clearly measured: at least `ROLL_MIN_PATCHES` patches with weight, `b`
/// at least `ROLL_SIGNIFICANCE` standard errors from 0 (the weighted residuals' spread over the
/// patches' spread), and a roll of at least `ROLL_MIN_RAD`.
fn roll(sim: Option<&Similarity>) -> f64 {
    match sim {
        Some(s) if s.fit.b.abs() >= ROLL_SIGNIFICANCE * s.se_b() => {
            let phi = s.fit.b.atan2(1.0 + s.fit.a);
            if phi.abs() >= ROLL_MIN_RAD {
                phi
            } else {
                0.0
            }
        }
        _ => 0.0,
    }
}

/// A similarity fitted to the patches' shifts (see [`roll`]), with what its standard errors need.
struct Similarity {
    fit: Fit,
    /// The weighted residuals' spread per coordinate, px (at least `ROLL_MIN_SPREAD_PX`).
    spread: f64,
    /// The weights' sum and Σ w·|u|² about the weighted centre.
    sw: f64,
    suu: f64,
}

impl Similarity {
    /// The fit by iteratively reweighted least squares; `None` when fewer than
    /// `ROLL_MIN_PATCHES` patches keep a weight, or they all sit at one point.
    fn fit(moved: &[Moved]) -> Option<Similarity> {
        if moved.is_empty() {
            return None;
        }
        let mut xs: Vec<f64> = moved.iter().map(|m| m.shift.0).collect();
        let mut ys: Vec<f64> = moved.iter().map(|m| m.shift.1).collect();
        let t0 = (median(&mut xs), median(&mut ys));
        // Each round refits from the last one's residuals (the first: the median shift's).
        let mut s = Similarity { fit: Fit { cx: 0.0, cy: 0.0, t: t0, a: 0.0, b: 0.0 }, spread: 0.0, sw: 0.0, suu: 0.0 };
        let mut w = vec![1.0; moved.len()];
        for _ in 0..ROLL_ITERATIONS {
            let r: Vec<f64> = moved.iter().map(|m| s.fit.residual(m)).collect();
            let spread = (1.4826 * median(&mut r.clone())).max(ROLL_MIN_SPREAD_PX);
            let c = TUKEY_C * spread;
            for (wi, ri) in w.iter_mut().zip(&r) {
                *wi = if *ri < c { (1.0 - (*ri / c).powi(2)).powi(2) } else { 0.0 };
            }
            let sw: f64 = w.iter().sum();
            if w.iter().filter(|&&v| v > 0.0).count() < ROLL_MIN_PATCHES || sw <= 0.0 {
                return None;
            }
            let mean = |f: fn(&Moved) -> f64| moved.iter().zip(&w).map(|(m, wi)| wi * f(m)).sum::<f64>() / sw;
            let (cx, cy) = (mean(|m| m.at.0), mean(|m| m.at.1));
            // About the weighted centre, t is the weighted mean shift and (a, b) decouple from it.
            let (tx, ty) = (mean(|m| m.shift.0), mean(|m| m.shift.1));
            let (mut suu, mut sa, mut sb) = (0.0, 0.0, 0.0);
            for (m, wi) in moved.iter().zip(&w) {
                let (ux, uy) = (m.at.0 - cx, m.at.1 - cy);
                let (ex, ey) = (m.shift.0 - tx, m.shift.1 - ty);
                suu += wi * (ux * ux + uy * uy);
                sa += wi * (ux * ex + uy * ey);
                sb += wi * (ux * ey - uy * ex);
            }
            if suu <= 0.0 {
                return None;
            }
            let fit = Fit { cx, cy, t: (tx, ty), a: sa / suu, b: sb / suu };
            // Residual variance per coordinate (4 parameters fitted), weighted.
            let rss: f64 = moved.iter().zip(&w).map(|(m, wi)| wi * fit.residual(m).powi(2)).sum();
            let dof = (2.0 * sw - 4.0).max(1.0);
            let spread = (rss / dof).max(ROLL_MIN_SPREAD_PX.powi(2)).sqrt();
            s = Similarity { fit, spread, sw, suu };
        }
        Some(s)
    }

    /// The standard error of the turn's coefficient `b`.
    fn se_b(&self) -> f64 {
        self.spread / self.suu.sqrt()
    }

    /// The fitted shift at `p` (previous frame's px) and its standard error per coordinate: the
    /// centred parameters are uncorrelated, var t = s²/Σw per coordinate and var a = var b =
    /// s²/Σw|u|², so var = s²·(1/Σw + |u_p|²/Σw|u|²).
    fn shift_at(&self, p: (f64, f64)) -> ((f64, f64), f64) {
        let f = &self.fit;
        let (ux, uy) = (p.0 - f.cx, p.1 - f.cy);
        let shift = (f.t.0 + f.a * ux - f.b * uy, f.t.1 + f.b * ux + f.a * uy);
        (shift, self.spread * (1.0 / self.sw + (ux * ux + uy * uy) / self.suu).sqrt())
    }
}

/// The patches the roll is fitted to on a frame whose short side is `short` px: `roll_patches`,
/// times (`roll_reference_px` ÷ `short`)² on a smaller frame (the roll's standard error kept as
/// the patches' distances shrink with the frame), at most `roll_patches_max`.
fn roll_patch_count(cfg: &EgoMotionConfig, short: i32) -> usize {
    let base = cfg.roll_patches as usize;
    if cfg.roll_reference_px == 0 || short <= 0 || short as u32 >= cfg.roll_reference_px {
        return base;
    }
    let grown = base as f64 * (cfg.roll_reference_px as f64 / short as f64).powi(2);
    (grown.round() as usize).clamp(base, base.max(cfg.roll_patches_max as usize))
}

/// A patch of the previous frame centred `at` (px), found again `shift` px away.
#[derive(Clone, Copy)]
struct Moved {
    at: (f64, f64),
    shift: (f64, f64),
}

/// A similarity in its linear form about (cx, cy): shift = t + a·u + b·u⊥.
struct Fit {
    cx: f64,
    cy: f64,
    t: (f64, f64),
    a: f64,
    b: f64,
}

impl Fit {
    /// How far the patch's shift is from the fitted one, px.
    fn residual(&self, m: &Moved) -> f64 {
        let (ux, uy) = (m.at.0 - self.cx, m.at.1 - self.cy);
        let (px, py) = (self.t.0 + self.a * ux - self.b * uy, self.t.1 + self.b * ux + self.a * uy);
        (m.shift.0 - px).hypot(m.shift.1 - py)
    }
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The patch texture measure is OpenCV's meanStdDev, bit for bit, on random frames and
    /// patches (including the frame's edges and one-pixel patches).
    #[test]
    fn patch_stddev_is_mean_std_dev_bit_for_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for (w, h) in [(97, 61), (320, 240), (40, 33)] {
            let px: Vec<u8> = (0..w * h).map(|_| rng.gen_range(0..=255u8)).collect();
            let m = Mat::new_rows_cols_with_data(h, w, &px).unwrap().clone_pointee();
            for _ in 0..500 {
                let (pw, ph) = (rng.gen_range(1..=32.min(w)), rng.gen_range(1..=32.min(h)));
                let rect = Rect::new(rng.gen_range(0..=w - pw), rng.gen_range(0..=h - ph), pw, ph);
                let roi = Mat::roi(&m, rect).unwrap();
                let (mut mean, mut sd) = (Scalar::default(), Scalar::default());
                core::mean_std_dev(&roi, &mut mean, &mut sd, &core::no_array()).unwrap();
                assert_eq!(patch_stddev(&m, rect).unwrap().to_bits(), sd[0].to_bits(), "{rect:?} in {w}x{h}");
            }
        }
    }

    /// A quarter degree a frame on a small, noisy frame (320 × 240, as vot13_car, with grey
    /// noise of ±24 levels on each frame) is found within 25% on each of five frames by the
    /// default, which fits the roll to 12 × (480 / 240)² = 48 patches on a frame this small; with
    /// the translation's nearest dozen alone (`roll_reference_px = 0`) it is within their noise,
    /// so 0, on at least three of the five.
    #[test]
    fn a_slow_roll_on_a_small_noisy_frame_is_measured() {
        use crate::vision::testing::{texture, turned};
        use rand::Rng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let mut noisy = |m: &Mat| -> Mat {
            let px = m.data_bytes().unwrap();
            let v: Vec<u8> = px.iter().map(|&p| (p as i32 + rng.gen_range(-24..=24)).clamp(0, 255) as u8).collect();
            Mat::new_rows_cols_with_data(m.rows(), m.cols(), &v).unwrap().clone_pointee()
        };
        let scene = texture(320, 240, 21, 2.0);
        let target = BBox::from_centre(170.0, 120.0, 40.0, 26.0);
        let views: Vec<Mat> =
            (0..=5).map(|k| noisy(&turned(&scene, 0.25 * k as f64, (160.0, 120.0), (0.0, 0.0)))).collect();
        let rolls = |cfg: EgoMotionConfig| -> Vec<f64> {
            let mut ego = EgoMotion::new(cfg);
            ego.update(&views[0], std::slice::from_ref(&target)).unwrap();
            views[1..]
                .iter()
                .map(|v| ego.update(v, std::slice::from_ref(&target)).unwrap().roll_rad.to_degrees())
                .collect()
        };
        let wide = rolls(EgoMotionConfig::default());
        assert!(wide.iter().all(|r| (r - 0.25).abs() < 0.25 * 0.25), "default: {wide:?} for 0.25° a frame");
        let near = rolls(EgoMotionConfig { roll_reference_px: 0, ..EgoMotionConfig::default() });
        assert!(near.iter().filter(|&&r| r == 0.0).count() >= 3, "the nearest dozen: {near:?}");
    }

    /// The patch count by hand: 12 × (480 / side)², rounded, between 12 and 48.
    #[test]
    fn the_roll_patches_grow_as_the_frame_shrinks() {
        let cfg = EgoMotionConfig::default();
        let count = |side| roll_patch_count(&cfg, side);
        // 720 and 480 px: at or above the reference, the dozen.
        assert_eq!((count(720), count(540), count(480)), (12, 12, 12));
        // 360 px: 12 × (4/3)² = 21.3; 270 px: 12 × 3.16 = 37.9; 240 px: 12 × 4 = 48.
        assert_eq!((count(360), count(270), count(240)), (21, 38, 48));
        // 120 px: 12 × 16 = 192, capped at 48.
        assert_eq!(count(120), 48);
        // Growth off, or a count set at the cap already: as set.
        let off = EgoMotionConfig { roll_reference_px: 0, ..EgoMotionConfig::default() };
        assert_eq!(roll_patch_count(&off, 240), 12);
        let wide = EgoMotionConfig { roll_patches: 48, ..EgoMotionConfig::default() };
        assert_eq!((roll_patch_count(&wide, 720), roll_patch_count(&wide, 240)), (48, 48));
    }

    /// Which stage measured the motion is said: the fine stage's patches on a shifted texture;
    /// the coarse stage alone when the fine one finds nothing (here: it is off, and on a frame of
    /// fresh noise, whose patches match nowhere); neither when the phase correlation's peak is
    /// below the bar too (here: a bar no peak reaches), the previous motion held.
    #[test]
    fn the_stage_that_measured_the_motion_is_said() {
        use crate::vision::testing::{texture, turned};
        let a = texture(320, 240, 5, 2.0);
        let b = turned(&a, 0.0, (160.0, 120.0), (3.0, -2.0));
        let target = BBox::from_centre(200.0, 110.0, 30.0, 20.0);
        let measure = |cfg: EgoMotionConfig, frames: &[&Mat]| -> Vec<CameraMotion> {
            let mut ego = EgoMotion::new(cfg);
            frames.iter().map(|f| ego.update(f, std::slice::from_ref(&target)).unwrap()).collect()
        };
        let shift = |m: &CameraMotion| m.image_from_prev.apply(&nalgebra::Vector2::zeros());
        let fine = measure(EgoMotionConfig::default(), &[&a, &b]);
        assert_eq!(
            (fine[0].stage, fine[1].stage),
            (MotionStage::Fine, MotionStage::Fine),
            "nothing to measure, then the patches"
        );
        assert!((shift(&fine[1]) - nalgebra::Vector2::new(3.0, -2.0)).norm() < 0.2, "{:?}", shift(&fine[1]));
        let coarse = measure(EgoMotionConfig { refine_patches: 0, ..EgoMotionConfig::default() }, &[&a, &b]);
        assert_eq!(coarse[1].stage, MotionStage::Coarse);
        assert!((shift(&coarse[1]) - nalgebra::Vector2::new(3.0, -2.0)).norm() < 1.0, "{:?}", shift(&coarse[1]));
        let unrelated = texture(320, 240, 6, 0.5);
        assert_eq!(measure(EgoMotionConfig::default(), &[&a, &unrelated])[1].stage, MotionStage::Coarse);
        // No peak trusted and no patch: the previous shift (the first frame's none) held.
        let neither = EgoMotionConfig { refine_patches: 0, min_response: 1.1, ..EgoMotionConfig::default() };
        let held = measure(neither, &[&a, &b, &a]);
        assert_eq!((held[1].stage, held[2].stage), (MotionStage::Held, MotionStage::Held));
        assert_eq!(shift(&held[2]), nalgebra::Vector2::zeros(), "the previous motion, held");
        assert!(held.iter().map(|m| m.stage.measured()).eq([true, false, false]));
    }

    /// The roll of a view turned by a known angle is found, with its sign, near the target;
    /// a view only shifted has a roll of exactly 0.
    #[test]
    fn a_turned_view_has_its_roll_and_a_shifted_one_none() {
        use crate::vision::testing::{texture, turned};
        let a = texture(320, 240, 7, 2.0);
        let target = BBox::from_centre(200.0, 110.0, 30.0, 20.0);
        for (deg, shift) in [(0.8, (2.0, -1.0)), (-0.6, (0.0, 1.5)), (0.0, (3.0, 2.0))] {
            let b = turned(&a, deg, (160.0, 120.0), shift);
            let mut ego = EgoMotion::new(EgoMotionConfig::default());
            ego.update(&a, std::slice::from_ref(&target)).unwrap();
            let m = ego.update(&b, std::slice::from_ref(&target)).unwrap();
            let got = m.roll_rad.to_degrees();
            if deg == 0.0 {
                assert_eq!(got, 0.0, "a shifted view");
            } else {
                assert!((got - deg).abs() < 0.1 * deg.abs(), "turned {deg}°: measured {got}°");
            }
        }
    }

    /// The fine stage's own bound covers what its median misses. A view turned by 1° about its
    /// top-left corner, the target in the bottom-right corner: the patches nearest it lie on one
    /// side, so their median is not the motion at the target (by the turn's geometry,
    /// q − p = R(p − c) + c + t − p), and here it is off by more than the stated 0.5 px; the
    /// bound holds that error. A view only shifted gets a bound well under the stated one.
    #[test]
    fn the_motion_bound_holds_what_the_median_misses() {
        use crate::vision::testing::{texture, turned};
        let a = texture(320, 240, 11, 2.0);
        let target = BBox::from_centre(290.0, 212.0, 24.0, 16.0);
        let measure = |b: &Mat| {
            let mut ego = EgoMotion::new(EgoMotionConfig::default());
            ego.update(&a, std::slice::from_ref(&target)).unwrap();
            ego.update(b, std::slice::from_ref(&target)).unwrap()
        };
        let (deg, c, t) = (1.0f64, (0.0, 0.0), (1.0, -1.0));
        let m = measure(&turned(&a, deg, c, t));
        assert_eq!(m.stage, MotionStage::Fine);
        let (sn, cs) = deg.to_radians().sin_cos();
        let p = target.centre();
        let truth = (
            cs * (p.0 - c.0) - sn * (p.1 - c.1) + c.0 + t.0 - p.0,
            sn * (p.0 - c.0) + cs * (p.1 - c.1) + c.1 + t.1 - p.1,
        );
        let got = (m.image_from_prev.t.x, m.image_from_prev.t.y);
        let error = (got.0 - truth.0).abs().max((got.1 - truth.1).abs());
        assert!(error > 0.5, "the median is off by more than the stated bound: {error} px");
        assert!(m.bound_px >= error, "bound {} px, error {error} px", m.bound_px);
        assert!(m.bound_px < 4.0 * error, "and not far above it: {} px for {error} px", m.bound_px);
        let shifted = measure(&turned(&a, 0.0, c, (2.0, 1.0)));
        assert!(shifted.bound_px < 0.25, "a shift: {} px", shifted.bound_px);
        let off = EgoMotion::new(EgoMotionConfig { bound_sigmas: 0.0, ..EgoMotionConfig::default() });
        let mut off = off;
        off.update(&a, std::slice::from_ref(&target)).unwrap();
        assert_eq!(off.update(&turned(&a, deg, c, t), std::slice::from_ref(&target)).unwrap().bound_px, 0.0, "off");
    }

    /// The bound by hand. Eight patches on a ring of radius 10 about (100, 100), all moved by
    /// exactly (1, 1): the fit is exact, so its spread is the floor (0.05 px), Σw = 8 and
    /// Σw|u|² = 800; at a target 20 px from the centre the standard error is
    /// 0.05·√(1/8 + 400/800) = 0.0395 px, and with the median at (1.3, 1) the bound is
    /// 0.3 + 3 × 0.0395. Without a fit (three patches at x shifts 1, 2, 3): the spread is
    /// √((1 + 1)/(2·3 − 2)) = 0.7071, and three standard errors of the median 3 × 1.2533 ×
    /// 0.7071 / √3 = 1.535 px.
    #[test]
    fn the_motion_bound_by_hand() {
        let ring: Vec<Moved> = (0..8)
            .map(|k| {
                let a = k as f64 * std::f64::consts::FRAC_PI_4;
                Moved { at: (100.0 + 10.0 * a.cos(), 100.0 + 10.0 * a.sin()), shift: (1.0, 1.0) }
            })
            .collect();
        let sim = Similarity::fit(&ring).expect("eight patches fit");
        let se = 0.05 * (1.0f64 / 8.0 + 400.0 / 800.0).sqrt();
        let ((fx, fy), got_se) = sim.shift_at((120.0, 100.0));
        assert!((fx - 1.0).abs() < 1e-12 && (fy - 1.0).abs() < 1e-12, "({fx}, {fy})");
        assert!((got_se - se).abs() < 1e-12, "{got_se} against {se}");
        let b = motion_bound(Some(&sim), (1.3, 1.0), (120.0, 100.0), &[], &[], 3.0);
        assert!((b - (0.3 + 3.0 * se)).abs() < 1e-12, "{b}");
        let b = motion_bound(None, (2.0, 0.0), (0.0, 0.0), &[1.0, 2.0, 3.0], &[0.0, 0.0, 0.0], 3.0);
        assert!((b - 3.0 * 1.2533 * 0.5f64.sqrt() / 3.0f64.sqrt()).abs() < 1e-12, "{b}");
        assert!((b - 1.535).abs() < 1e-3, "{b}");
    }
}
