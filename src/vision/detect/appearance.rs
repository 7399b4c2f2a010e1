//! Appearance detector: normalised cross-correlation (`TM_CCOEFF_NORMED`, invariant to gain and
//! offset, so exposure drift does not matter) of a grey template inside the gated window, over a
//! few scales, with a parabolic sub-pixel peak. The template follows slow appearance changes by
//! blending in the matched patch only when the match is confident, so a passing occluder is not
//! learned.
//!
//! Pixel convention: a box's centre is `x + w/2` (OTB); pixel j covers [j, j+1), so OpenCV's
//! pixel-index coordinates are continuous coordinates minus ½.

use super::{DetectInput, Detection, Detector, Gate};
use crate::config::DetectorConfig;
use crate::error::{CvContext, Result};
use crate::geometry::BBox;
use crate::vision::area::AreaResizer;
use crate::vision::ncc::Ncc;
use nalgebra::Vector2;
use opencv::core::{self, Mat, Point2f, Rect, Size, CV_32F};
use opencv::imgproc;
use opencv::prelude::*;

/// Smallest template side in px.
const MIN_TEMPLATE_PX: i32 = 4;

/// A match's place (image px, the template's centre) and score.
type Place = (Vector2<f64>, f64);
/// Longest template side matched by [`Appearance::locate`]; larger targets are matched shrunk.
pub const LOCATE_MAX_SIDE_PX: f64 = 96.0;
/// A whole-frame search first matches the template shrunk to this long side on the frame shrunk
/// alike, then the best few of those peaks at full resolution: the score and position are the
/// full-resolution match's, at a fraction of the cost (it grows with the frame's area).
const COARSE_SIDE_PX: f64 = 20.0;
/// …and its short side to no less than this (a narrower template matches anything).
const COARSE_MIN_SHORT_PX: f64 = 8.0;
/// No coarse stage when it would shrink by less than this (little to gain).
const COARSE_MAX_FACTOR: f64 = 0.6;
/// Coarse peaks refined at full resolution, each at least half a template from the others.
const COARSE_PEAKS: usize = 5;
/// A refined peak on its window's edge is looked for again around itself at most this often
/// ([`Appearance::locate_coarse_first`], which stands for `locate`'s full map; a whole-frame
/// search takes the refined window's best as it is).
const REFINE_MOVES: usize = 3;

pub struct Appearance {
    cfg: DetectorConfig,
    /// Running template, f32 grey, at the base size.
    template: Mat,
    base_w: f64,
    base_h: f64,
    /// Current box size relative to the base size.
    scale: f64,
    /// The template scaled to the last match's size, and for which template (its generation)
    /// and size it was: a look that matches several windows at one size scales it once.
    scaled: Mat,
    scaled_for: Option<(u64, i32, i32)>,
    /// Counts the template's changes.
    generation: u64,
    roi_f: Mat,
    result: Mat,
    patch: Mat,
    patch_f: Mat,
    /// The blended template before it replaces the old one (reused).
    blended: Mat,
    /// Scale of the last match.
    last_scale: f64,
    /// Where the last result map lies: the search window's origin and the template's size.
    last_window: (i32, i32, i32, i32),
    /// The last `locate`'s shrink factor and the image px origin of its shrunk window.
    locate_scale: f64,
    locate_origin: (i32, i32),
    /// The shrunk search window (reused).
    small: Mat,
    /// The coarse stage's image (reused).
    coarse: Mat,
    area: AreaResizer,
    /// Frames matched since seeding (for `scale_search_every`).
    frames: u64,
    /// The last match's whole-frame places and scores, at every scale it matched: the best few
    /// peaks, at full resolution ([`Self::found_away_from`]); empty after a gated match.
    whole_peaks: Vec<(Vector2<f64>, f64)>,
    /// The whole-frame search's matcher of the scales matched at full resolution: the frame
    /// transformed once for all of them ([`Self::match_whole_all`]).
    whole: Ncc,
}

impl Appearance {
    pub fn new(cfg: DetectorConfig) -> Self {
        Self {
            cfg,
            template: Mat::default(),
            base_w: 0.0,
            base_h: 0.0,
            scale: 1.0,
            scaled: Mat::default(),
            scaled_for: None,
            generation: 0,
            roi_f: Mat::default(),
            result: Mat::default(),
            patch: Mat::default(),
            patch_f: Mat::default(),
            blended: Mat::default(),
            last_scale: 1.0,
            last_window: (0, 0, 0, 0),
            locate_scale: 1.0,
            locate_origin: (0, 0),
            small: Mat::default(),
            coarse: Mat::default(),
            area: AreaResizer::default(),
            frames: 0,
            whole_peaks: Vec::new(),
            whole: Ncc::default(),
        }
    }

    pub fn is_seeded(&self) -> bool {
        !self.template.empty()
    }

    /// A matcher with this one's template, size and settings and buffers of its own (a helper
    /// thread's, for [`Self::search_whole`]): what it matches, it matches as this one would.
    fn matcher(&self) -> Self {
        Self {
            template: self.template.clone(),
            base_w: self.base_w,
            base_h: self.base_h,
            scale: self.scale,
            generation: self.generation,
            ..Self::new(self.cfg.clone())
        }
    }

    /// Current box size in px.
    pub fn box_size(&self) -> (f64, f64) {
        (self.base_w * self.scale, self.base_h * self.scale)
    }

    fn extract(grey: &Mat, centre: Vector2<f64>, w: i32, h: i32, out: &mut Mat) -> Result<()> {
        imgproc::get_rect_sub_pix(
            grey,
            Size::new(w, h),
            Point2f::new((centre.x - 0.5) as f32, (centre.y - 0.5) as f32),
            out,
            CV_32F,
        )
        .cv("appearance: extracting a patch")
    }

    /// Best match of the template at relative scale `s` in the centre range of `gate`.
    fn match_at(&mut self, grey: &Mat, gate: &Gate, s: f64) -> Result<Option<(Vector2<f64>, f64)>> {
        let tw = ((self.base_w * s).round() as i32).max(MIN_TEMPLATE_PX);
        let th = ((self.base_h * s).round() as i32).max(MIN_TEMPLATE_PX);
        let Some((x0, y0, x1, y1)) = match_window(gate, self.cfg.search_margin_px, (tw, th), grey) else {
            return Ok(None);
        };
        if self.scaled_for != Some((self.generation, tw, th)) {
            imgproc::resize(&self.template, &mut self.scaled, Size::new(tw, th), 0.0, 0.0, imgproc::INTER_LINEAR)
                .cv("appearance: scaling the template")?;
            self.scaled_for = Some((self.generation, tw, th));
        }
        let roi = Mat::roi(grey, Rect::new(x0, y0, x1 - x0, y1 - y0)).cv("appearance: search window")?;
        roi.convert_to(&mut self.roi_f, CV_32F, 1.0, 0.0).cv("appearance: search window")?;
        imgproc::match_template(
            &self.roi_f,
            &self.scaled,
            &mut self.result,
            imgproc::TM_CCOEFF_NORMED,
            &core::no_array(),
        )
        .cv("appearance: matching")?;
        self.last_window = (x0, y0, tw, th);
        let Some((max_loc, max_val, dx, dy)) = super::ncc_peak(&self.result)? else {
            return Ok(None);
        };
        let centre = Vector2::new(
            x0 as f64 + max_loc.x as f64 + dx + tw as f64 / 2.0,
            y0 as f64 + max_loc.y as f64 + dy + th as f64 / 2.0,
        );
        Ok(Some((centre, max_val)))
    }

    /// The template's best match, at the tracked size, for centres in `gate` (plus the search
    /// margin, so a peak beyond the gate is seen where it is rather than clipped to its edge):
    /// the long-term memory's view of where the target is. A large target is matched on a
    /// window shrunk so the template's long side is `LOCATE_MAX_SIDE_PX` (the cost of NCC grows
    /// with the template's area; the peak is refined to sub-pixel and mapped back).
    pub fn locate(&mut self, grey: &Mat, gate: &Gate) -> Result<Option<(Vector2<f64>, f64)>> {
        self.locate_shrunk(grey, gate, LOCATE_MAX_SIDE_PX)
    }

    /// [`Self::locate`] with the template's long side shrunk to at most `max_side` px (a coarse,
    /// cheaper look: the peak's precision is about the shrink factor's inverse in image px).
    pub fn locate_shrunk(&mut self, grey: &Mat, gate: &Gate, max_side: f64) -> Result<Option<(Vector2<f64>, f64)>> {
        if !self.is_seeded() {
            return Ok(None);
        }
        let long = (self.base_w.max(self.base_h) * self.scale).max(1.0);
        let f = (max_side / long).min(1.0);
        if f >= 1.0 {
            self.locate_scale = 1.0;
            return self.match_at(grey, gate, self.scale);
        }
        // The window of image px the full-size search would cover, shrunk by f.
        let (tw, th) = (self.base_w * self.scale, self.base_h * self.scale);
        let Some((x0, y0, x1, y1)) = shrunk_window(gate, self.cfg.search_margin_px, (tw, th), grey) else {
            return Ok(None);
        };
        let roi = Mat::roi(grey, Rect::new(x0, y0, x1 - x0, y1 - y0)).cv("appearance: search window")?;
        let size = Size::new((((x1 - x0) as f64) * f).round() as i32, (((y1 - y0) as f64) * f).round() as i32);
        // As imgproc::resize(…, INTER_AREA), bit for bit.
        self.area.resize(&roi, &mut self.small, size)?;
        // Match in the shrunk window's own pixels: a gate centred on it, the margin folded in.
        let half = Vector2::new(size.width as f64 / 2.0, size.height as f64 / 2.0);
        let shrunk_gate = Gate { centre: half, half: (half - Vector2::new(tw, th) * f / 2.0).map(|v| v.max(0.0)) };
        let saved = std::mem::replace(&mut self.cfg.search_margin_px, 0.0);
        let small = std::mem::take(&mut self.small);
        let found = self.match_at(&small, &shrunk_gate, self.scale * f);
        self.small = small;
        self.cfg.search_margin_px = saved;
        self.locate_scale = f;
        self.locate_origin = (x0, y0);
        Ok(found?.map(|(c, score)| (Vector2::new(x0 as f64 + c.x / f, y0 as f64 + c.y / f), score)))
    }

    /// The last match's score for a template centred at `centre` (image px; nearest pixel of the
    /// result map, in the shrunk window after a shrunk [`Self::locate`]); `None` outside it.
    pub fn score_at(&self, centre: Vector2<f64>) -> Option<f64> {
        let (x0, y0, tw, th) = self.last_window;
        let f = self.locate_scale;
        let c = if f < 1.0 {
            let (ox, oy) = self.locate_origin;
            Vector2::new((centre.x - ox as f64) * f, (centre.y - oy as f64) * f)
        } else {
            centre
        };
        let x = (c.x - tw as f64 / 2.0 - x0 as f64).round() as i32;
        let y = (c.y - th as f64 / 2.0 - y0 as f64).round() as i32;
        if self.result.empty() || x < 0 || y < 0 || x >= self.result.cols() || y >= self.result.rows() {
            return None;
        }
        self.result.at_2d::<f32>(y, x).ok().map(|v| *v as f64)
    }

    /// The last match's best score for a template centred at least `apart` px from `centre` on
    /// one axis (x or y): the best place a look-alike could be, away from `centre`. `None` when
    /// the result map has no such place.
    pub fn best_away_from(&self, centre: Vector2<f64>, apart: (f64, f64)) -> Option<f64> {
        self.best_place_away_from(centre, apart, &[]).map(|p| p.1)
    }

    /// The last match's best place and score for a template centred at least `apart` px from
    /// `centre` on one axis (as [`Self::best_away_from`]) and from each of `taken` too: asked
    /// again with the places found so far, the next look-alike (one place per look-alike: the
    /// pixels within `apart` of a place on both axes are that place).
    pub fn best_place_away_from(
        &self,
        centre: Vector2<f64>,
        apart: (f64, f64),
        taken: &[Vector2<f64>],
    ) -> Option<(Vector2<f64>, f64)> {
        let away =
            |c: Vector2<f64>, from: Vector2<f64>| (c.x - from.x).abs() >= apart.0 || (c.y - from.y).abs() >= apart.1;
        let mut best: Option<(Vector2<f64>, f64)> = None;
        self.each_away_from(centre, apart, |c, v| {
            if best.is_none_or(|b| v > b.1) && taken.iter().all(|&t| away(c, t)) {
                best = Some((c, v));
            }
        });
        best
    }

    /// Calls `f` with every result pixel's template centre (image px) and score, for centres at
    /// least `apart` px from `centre` on one axis (x or y).
    fn each_away_from(&self, centre: Vector2<f64>, apart: (f64, f64), mut f: impl FnMut(Vector2<f64>, f64)) {
        if self.result.empty() {
            return;
        }
        let (x0, y0, tw, th) = self.last_window;
        let k = self.locate_scale;
        let (ox, oy) = if k < 1.0 { self.locate_origin } else { (0, 0) };
        // A result pixel's template centre in image px (the inverse of `score_at`'s map).
        let at = |x: i32, y: i32| {
            let c = Vector2::new(x0 as f64 + x as f64 + tw as f64 / 2.0, y0 as f64 + y as f64 + th as f64 / 2.0);
            if k < 1.0 {
                Vector2::new(ox as f64 + c.x / k, oy as f64 + c.y / k)
            } else {
                c
            }
        };
        for y in 0..self.result.rows() {
            let Ok(row) = self.result.at_row::<f32>(y) else { return };
            for (x, &v) in row.iter().enumerate() {
                let c = at(x as i32, y);
                let d = c - centre;
                if d.x.abs() >= apart.0 || d.y.abs() >= apart.1 {
                    f(c, v as f64);
                }
            }
        }
    }

    /// Follows a target tracked by another detector: the box size becomes `size` and the
    /// template blends in the patch at `centre` at `template_update_rate`.
    pub fn follow(&mut self, input: &DetectInput<'_>, centre: Vector2<f64>, size: (f64, f64)) -> Result<()> {
        if !self.is_seeded() {
            return Ok(());
        }
        self.scale = (size.0 * size.1 / (self.base_w * self.base_h)).sqrt();
        self.last_scale = self.scale;
        self.blend(input.grey, centre)
    }

    /// Replaces the template by `t` (f32 grey, e.g. the first frame's target turned), keeping
    /// the scale: the box becomes `t`'s size times the current scale.
    pub fn set_template(&mut self, t: Mat) {
        self.base_w = t.cols() as f64;
        self.base_h = t.rows() as f64;
        self.template = t;
        self.generation += 1;
    }

    /// The template (f32 grey, at the base size; empty until seeded).
    pub fn template_mat(&self) -> &Mat {
        &self.template
    }

    /// Follows the tracked size only (the template does not learn).
    pub fn follow_size(&mut self, size: (f64, f64)) {
        if self.is_seeded() {
            self.scale = (size.0 * size.1 / (self.base_w * self.base_h)).sqrt();
            self.last_scale = self.scale;
        }
    }

    fn blend(&mut self, grey: &Mat, centre: Vector2<f64>) -> Result<()> {
        let r = self.cfg.template_update_rate;
        if r <= 0.0 {
            return Ok(());
        }
        let tw = ((self.base_w * self.last_scale).round() as i32).max(MIN_TEMPLATE_PX);
        let th = ((self.base_h * self.last_scale).round() as i32).max(MIN_TEMPLATE_PX);
        Self::extract(grey, centre, tw, th, &mut self.patch)?;
        imgproc::resize(
            &self.patch,
            &mut self.patch_f,
            Size::new(self.base_w as i32, self.base_h as i32),
            0.0,
            0.0,
            imgproc::INTER_LINEAR,
        )
        .cv("appearance: template update")?;
        core::add_weighted(&self.template, 1.0 - r, &self.patch_f, r, 0.0, &mut self.blended, -1)
            .cv("appearance: template update")?;
        std::mem::swap(&mut self.template, &mut self.blended);
        self.generation += 1;
        Ok(())
    }

    /// Best match of the template at relative scale `s` anywhere in the frame, coarse to fine
    /// ([`Self::match_coarse_to_fine`]; the search margin around each coarse peak). The best few
    /// peaks it matched at full resolution are kept for [`Self::found_away_from`].
    fn match_whole(&mut self, grey: &Mat, s: f64) -> Result<Option<(Vector2<f64>, f64)>> {
        let mut peaks = std::mem::take(&mut self.whole_peaks);
        let found = self.match_coarse_to_fine_peaks(grey, s, 0, &mut peaks);
        self.whole_peaks = peaks;
        found
    }

    /// [`Self::match_whole`] at each of the relative scales `scales`, in order, as one after the
    /// other would leave it (the places seen, the result map of the last), but the scales whose
    /// template is matched at full resolution over the whole frame (too small to shrink:
    /// [`Self::full_resolution`]) share one transform of the frame and go two sizes to a
    /// transform pair ([`Ncc`]) instead of one `imgproc::match_template` each, which transforms
    /// the frame, builds its integral images and allocates its buffers on every call: a small
    /// template over 1280 × 720 took tens of ms a scale. Scales whose templates round to one
    /// size share its map (so they tie exactly, as the same match twice does). The scores are
    /// OpenCV's to float rounding (`Ncc`: 10⁻⁴). `sizes[i]` is [`Self::full_resolution`] of
    /// `scales[i]` (the caller has them: it splits the scales by them).
    fn match_whole_all(
        &mut self,
        grey: &Mat,
        scales: &[f64],
        sizes: &[Option<(i32, i32)>],
    ) -> Result<Vec<Option<Place>>> {
        let distinct = distinct_sizes(sizes);
        let mut maps: Vec<Mat> = Vec::with_capacity(distinct.len());
        if !distinct.is_empty() {
            grey.convert_to(&mut self.roi_f, CV_32F, 1.0, 0.0).cv("appearance: whole frame")?;
            self.whole.set_image(&self.roi_f)?;
            let template = |(tw, th): (i32, i32)| -> Result<Mat> {
                let mut t = Mat::default();
                imgproc::resize(&self.template, &mut t, Size::new(tw, th), 0.0, 0.0, imgproc::INTER_LINEAR)
                    .cv("appearance: scaling the template")?;
                Ok(t)
            };
            for pair in distinct.chunks(2) {
                let a = template(pair[0])?;
                let (mut ra, mut rb) = (Mat::default(), Mat::default());
                match pair.get(1) {
                    Some(&z) => {
                        let b = template(z)?;
                        self.whole.match_two(&a, &mut ra, Some((&b, &mut rb)))?;
                        maps.push(ra);
                        maps.push(rb);
                    }
                    None => {
                        self.whole.match_two(&a, &mut ra, None)?;
                        maps.push(ra);
                    }
                }
            }
        }
        let mut out = Vec::with_capacity(scales.len());
        for (i, &s) in scales.iter().enumerate() {
            let Some((tw, th)) = sizes[i] else {
                out.push(self.match_whole(grey, s)?);
                continue;
            };
            let k = distinct.iter().position(|z| *z == (tw, th)).unwrap_or_default();
            // As match_at over the whole frame, then the map's best few, as the full-resolution
            // branch of match_coarse_to_fine_peaks takes them.
            maps[k].copy_to(&mut self.result).cv("appearance: whole frame")?;
            self.last_window = (0, 0, tw, th);
            let Some((max_loc, score, dx, dy)) = super::ncc_peak(&self.result)? else {
                out.push(None);
                continue;
            };
            let centre = Vector2::new(max_loc.x as f64 + dx + tw as f64 / 2.0, max_loc.y as f64 + dy + th as f64 / 2.0);
            // take_peaks suppresses the map it reads: the map is put back after.
            let peaks = self.take_peaks(1.0, COARSE_PEAKS)?;
            self.whole_peaks.extend(peaks);
            maps[k].copy_to(&mut self.result).cv("appearance: whole frame")?;
            out.push(Some((centre, score)));
        }
        Ok(out)
    }

    /// The template's size at relative scale `s` when [`Self::match_coarse_to_fine_peaks`]
    /// matches it at full resolution over all of `grey` (shrinking would gain little), and it
    /// fits there; `None` otherwise.
    fn full_resolution(&self, grey: &Mat, s: f64) -> Option<(i32, i32)> {
        if self.coarse_shrink(grey, s).is_some() {
            return None;
        }
        let (w, h) = (
            ((self.base_w * s).round() as i32).max(MIN_TEMPLATE_PX),
            ((self.base_h * s).round() as i32).max(MIN_TEMPLATE_PX),
        );
        let fits = match_window(&Self::full_frame_gate(grey), self.cfg.search_margin_px, (w, h), grey)
            .is_some_and(|(x0, y0, x1, y1)| (x0, y0, x1, y1) == (0, 0, grey.cols(), grey.rows()));
        fits.then_some((w, h))
    }

    /// The coarse stage's shrink of `img` for the template at relative scale `s` (the factor,
    /// and the shrunk image's size), so its long side is [`COARSE_SIDE_PX`] (its short side at
    /// least [`COARSE_MIN_SHORT_PX`]); `None` when shrinking would gain little (the factor over
    /// [`COARSE_MAX_FACTOR`]) or leave a template under [`MIN_TEMPLATE_PX`] or larger than the
    /// shrunk image: it is then matched at full resolution.
    fn coarse_shrink(&self, img: &Mat, s: f64) -> Option<(f64, Size)> {
        let (tw, th) = (self.base_w * s, self.base_h * s);
        let f = (COARSE_SIDE_PX / tw.max(th)).max(COARSE_MIN_SHORT_PX / tw.min(th));
        let size = Size::new((img.cols() as f64 * f).round() as i32, (img.rows() as f64 * f).round() as i32);
        let (stw, sth) = ((tw * f).round() as i32, (th * f).round() as i32);
        let full = f > COARSE_MAX_FACTOR || stw.min(sth) < MIN_TEMPLATE_PX || size.width < stw || size.height < sth;
        (!full).then_some((f, size))
    }

    /// A whole-frame search (a re-acquisition after a loss), as [`Detector::detect`] without a
    /// gate, at every one of the template's relative scales and at `more` multiples of its size
    /// besides: out of sight, a vehicle may have grown or shrunk. The best match of them all,
    /// when it scores `reacquire_min_score` or more, with the box of the scale it scored at
    /// (steps this far apart leave no parabola to refine it by); the places it saw
    /// ([`Self::found_away_from`]) are those of every scale. With no `more`, exactly `detect`.
    pub fn search_whole(&mut self, input: &DetectInput<'_>, more: &[f64]) -> Result<Vec<Detection>> {
        if more.is_empty() {
            return self.detect(input, None);
        }
        if !self.is_seeded() {
            return Ok(Vec::new());
        }
        self.frames += 1;
        self.whole_peaks.clear();
        let mut rels = self.cfg.scales.clone();
        rels.extend(more.iter().filter(|m| !self.cfg.scales.contains(m)));
        // The scales are matched on two threads (each match of a whole frame is long: tens of
        // ms on 1280 × 720): the first few on a helper with a matcher of its own, the rest
        // here (each part's full-resolution scales through one transform of the frame:
        // match_whole_all), so this matcher's state after the search is the one-after-another
        // search's. Each scale's match does not depend on the others', and the results are
        // taken in order.
        let sizes: Vec<Option<(i32, i32)>> =
            rels.iter().map(|&r| self.full_resolution(input.grey, self.scale * r)).collect();
        let split = split_whole(&sizes);
        let (theirs, ours) = rels.split_at(split);
        let (their_sizes, our_sizes) = sizes.split_at(split);
        let grey = input.grey;
        let mut helper = self.matcher();
        let (first, rest) = std::thread::scope(|scope| {
            let job = (!theirs.is_empty()).then(|| {
                scope.spawn(|| -> Result<(Vec<_>, Vec<_>)> {
                    let scales: Vec<f64> = theirs.iter().map(|&rel| helper.scale * rel).collect();
                    let found = helper.match_whole_all(grey, &scales, their_sizes)?;
                    Ok((found, std::mem::take(&mut helper.whole_peaks)))
                })
            });
            let scales: Vec<f64> = ours.iter().map(|&rel| self.scale * rel).collect();
            let rest = self.match_whole_all(grey, &scales, our_sizes);
            let first = match job {
                Some(j) => j.join().unwrap_or_else(|e| std::panic::resume_unwind(e)),
                None => Ok((Vec::new(), Vec::new())),
            };
            (first, rest)
        });
        let ((found_first, peaks_first), found_rest) = (first?, rest?);
        let mut peaks = peaks_first;
        peaks.append(&mut self.whole_peaks);
        self.whole_peaks = peaks;
        let mut best: Option<(f64, Vector2<f64>, f64)> = None;
        for (rel, found) in rels.iter().zip(found_first.into_iter().chain(found_rest)) {
            if let Some((c, score)) = found {
                if best.is_none_or(|b| score > b.2) {
                    best = Some((*rel, c, score));
                }
            }
        }
        let Some((rel, centre, score)) = best else { return Ok(Vec::new()) };
        if score < self.cfg.reacquire_min_score {
            return Ok(Vec::new());
        }
        self.last_scale = self.scale * rel;
        let (w, h) = (self.base_w * self.last_scale, self.base_h * self.last_scale);
        Ok(vec![Detection { bbox: BBox::from_centre(centre.x, centre.y, w, h), centre, score }])
    }

    /// The best score among [`Self::found_away_from`]'s places: the best look-alike the last
    /// whole-frame search saw. `None` when it saw none there, or the last match was gated.
    pub fn best_found_away_from(&self, centre: Vector2<f64>, apart: (f64, f64)) -> Option<f64> {
        self.found_away_from(centre, apart).first().map(|p| p.1)
    }

    /// The places of the last [`Detector::detect`], when it searched the whole frame (no gate),
    /// at least `apart` px from `centre` on one axis (x or y), among the best few peaks it
    /// matched at full resolution at each scale, best first: the look-alikes it saw. Empty when
    /// it saw none there, or the last match was gated.
    pub fn found_away_from(&self, centre: Vector2<f64>, apart: (f64, f64)) -> Vec<(Vector2<f64>, f64)> {
        let mut found: Vec<(Vector2<f64>, f64)> = self
            .whole_peaks
            .iter()
            .filter(|(c, _)| (c.x - centre.x).abs() >= apart.0 || (c.y - centre.y).abs() >= apart.1)
            .copied()
            .collect();
        found.sort_by(|a, b| b.1.total_cmp(&a.1));
        found
    }

    /// The `n` best peaks of the result map (image px of the matched window, `f` its shrink),
    /// each suppressing a template's size around it; the map is left suppressed. Each peak is
    /// the first best place in row-major order, as `core::min_max_loc` finds it, from each row's
    /// best kept over the search (a suppression refreshes only the rows it touched), where one
    /// `min_max_loc` per peak read the whole map: five passes over a 1280 × 720 map a scale.
    fn take_peaks(&mut self, f: f64, n: usize) -> Result<Vec<(Vector2<f64>, f64)>> {
        let (fx, fy, ftw, fth) = self.last_window;
        let at = |x: usize, y: usize, val: f64| {
            let c = Vector2::new(fx as f64 + x as f64 + ftw as f64 / 2.0, fy as f64 + y as f64 + fth as f64 / 2.0);
            (c / f, val)
        };
        if self.result.empty() {
            return Ok(Vec::new());
        }
        let (w, h) = (self.result.cols() as usize, self.result.rows() as usize);
        let map = self.result.data_typed_mut::<f32>().cv("appearance: peak")?;
        // A row's first best place and its value (NaN never is one; none in a row of NaN).
        let best_in = |row: &[f32]| {
            let mut best: Option<(usize, f32)> = None;
            for (x, &v) in row.iter().enumerate() {
                if best.is_none_or(|(_, b)| v > b) && !v.is_nan() {
                    best = Some((x, v));
                }
            }
            best
        };
        let mut rows: Vec<Option<(usize, f32)>> = map.chunks_exact(w).map(best_in).collect();
        let mut peaks = Vec::with_capacity(n);
        for _ in 0..n {
            let mut top: Option<(usize, usize, f32)> = None;
            for (y, r) in rows.iter().enumerate() {
                if let Some((x, v)) = *r {
                    if top.is_none_or(|(_, _, b)| v > b) {
                        top = Some((x, y, v));
                    }
                }
            }
            let Some((x, y, v)) = top else { break };
            let val = v as f64;
            if !val.is_finite() || val <= -1.0 {
                break;
            }
            peaks.push(at(x, y, val));
            // The template's size around it, clipped to the map (as the Rect intersection).
            let (x0, y0) =
                ((x as i64 - (ftw / 2) as i64).max(0) as usize, (y as i64 - (fth / 2) as i64).max(0) as usize);
            let (x1, y1) = (
                ((x as i64 - (ftw / 2) as i64) + ftw as i64 + 1).clamp(0, w as i64) as usize,
                ((y as i64 - (fth / 2) as i64) + fth as i64 + 1).clamp(0, h as i64) as usize,
            );
            for yy in y0..y1.max(y0) {
                let row = &mut map[yy * w..(yy + 1) * w];
                row[x0..x1.max(x0)].fill(-2.0);
                rows[yy] = best_in(row);
            }
        }
        Ok(peaks)
    }

    /// Best match of the template at relative scale `s` anywhere in `img`, coarse to fine:
    /// the [`COARSE_PEAKS`] best peaks of the template and `img` shrunk so the template's long
    /// side is [`COARSE_SIDE_PX`] (its short side at least [`COARSE_MIN_SHORT_PX`]), each
    /// matched again at `img`'s resolution around it (±1 shrunk px and the search margin); the
    /// best of those. A place the shrunk match does not rank among its best few is not looked
    /// at. A refined best on its window's edge is looked for again around itself up to `moves`
    /// times ([`Self::refine_at`]). When shrinking would gain little, the plain match over all
    /// of `img`.
    fn match_coarse_to_fine(&mut self, img: &Mat, s: f64, moves: usize) -> Result<Option<(Vector2<f64>, f64)>> {
        self.match_coarse_to_fine_peaks(img, s, moves, &mut Vec::new())
    }

    /// [`Self::match_coarse_to_fine`], adding the refined peaks (or, matched at full resolution
    /// alone, the map's best few) with their scores to `peaks_out`.
    fn match_coarse_to_fine_peaks(
        &mut self,
        img: &Mat,
        s: f64,
        moves: usize,
        peaks_out: &mut Vec<(Vector2<f64>, f64)>,
    ) -> Result<Option<(Vector2<f64>, f64)>> {
        let Some((f, size)) = self.coarse_shrink(img, s) else {
            let found = self.match_at(img, &Self::full_frame_gate(img), s)?;
            if found.is_some() {
                // The map's best few (on a copy: score_at and best_away_from read the map).
                let map = self.result.clone();
                peaks_out.extend(self.take_peaks(1.0, COARSE_PEAKS)?);
                self.result = map;
            }
            return Ok(found);
        };
        // `img` shrunk as imgproc::resize(…, INTER_AREA), bit for bit; match_at scales the
        // template (as locate_shrunk does).
        let mut coarse_img = std::mem::take(&mut self.coarse);
        self.area.resize(img, &mut coarse_img, size)?;
        let saved = std::mem::replace(&mut self.cfg.search_margin_px, 0.0);
        let coarse = self.match_at(&coarse_img, &Self::full_frame_gate(&coarse_img), s * f);
        self.cfg.search_margin_px = saved;
        self.coarse = coarse_img;
        if coarse?.is_none() {
            return Ok(None);
        }
        // The best peaks of the coarse map, each suppressing a template's size around it.
        let peaks = self.take_peaks(f, COARSE_PEAKS)?;
        let half = Vector2::new(1.0 / f + 1.0, 1.0 / f + 1.0);
        let mut best: Option<(Vector2<f64>, f64)> = None;
        for (p, _) in peaks {
            if let Some((c, score)) = self.refine_at(img, p, half, s, moves)? {
                peaks_out.push((c, score));
                if best.is_none_or(|b| score > b.1) {
                    best = Some((c, score));
                }
            }
        }
        Ok(best)
    }

    /// The template's best match in `img` for centres within `half` of `p`; a best on the
    /// window's edge inside `img` (the peak may lie beyond it, and its sub-pixel vertex is not
    /// formed there) is looked for again around itself, up to `moves` times.
    fn refine_at(
        &mut self,
        img: &Mat,
        mut p: Vector2<f64>,
        half: Vector2<f64>,
        s: f64,
        moves: usize,
    ) -> Result<Option<(Vector2<f64>, f64)>> {
        let mut found = None;
        for _ in 0..=moves {
            let Some((c, score)) = self.match_at(img, &Gate { centre: p, half }, s)? else { return Ok(found) };
            found = Some((c, score));
            let (x0, y0, tw, th) = self.last_window;
            let (rw, rh) = (self.result.cols(), self.result.rows());
            // The peak's pixel in the result map, and whether it is on an edge the image does not cut.
            let (lx, ly) = (
                (c.x - x0 as f64 - tw as f64 / 2.0).round() as i32,
                (c.y - y0 as f64 - th as f64 / 2.0).round() as i32,
            );
            let inner_x = (lx <= 0 && x0 > 0) || (lx >= rw - 1 && x0 + rw - 1 + tw < img.cols());
            let inner_y = (ly <= 0 && y0 > 0) || (ly >= rh - 1 && y0 + rh - 1 + th < img.rows());
            if !(inner_x || inner_y) || c == p {
                break;
            }
            p = c;
        }
        Ok(found)
    }

    /// The template's best match in `gate` as [`Self::locate`] finds it, looked for coarse to
    /// fine ([`Self::match_coarse_to_fine`] on the window `locate` would match, at its
    /// resolution): a fraction of the cost on a wide gate, for a look that only asks whether
    /// the target is there, matching strongly. Where `locate`'s best lies among the coarse
    /// map's few best peaks (a strong match does), it is the same place and score (to the
    /// float rounding of a smaller window's transform); a weaker best can be missed for a
    /// lower one. [`Self::score_at`] and [`Self::best_away_from`] do not apply to it.
    pub fn locate_coarse_first(&mut self, grey: &Mat, gate: &Gate) -> Result<Option<(Vector2<f64>, f64)>> {
        if !self.is_seeded() {
            return Ok(None);
        }
        let long = (self.base_w.max(self.base_h) * self.scale).max(1.0);
        let f = (LOCATE_MAX_SIDE_PX / long).min(1.0);
        let m = self.cfg.search_margin_px;
        // The window `locate` would match: match_at's own at full size, locate_shrunk's shrunk.
        let (window, s) = if f >= 1.0 {
            let tw = ((self.base_w * self.scale).round() as i32).max(MIN_TEMPLATE_PX);
            let th = ((self.base_h * self.scale).round() as i32).max(MIN_TEMPLATE_PX);
            (match_window(gate, m, (tw, th), grey), self.scale)
        } else {
            (shrunk_window(gate, m, (self.base_w * self.scale, self.base_h * self.scale), grey), self.scale * f)
        };
        let Some((x0, y0, x1, y1)) = window else { return Ok(None) };
        let roi = Mat::roi(grey, Rect::new(x0, y0, x1 - x0, y1 - y0)).cv("appearance: search window")?;
        let mut window = std::mem::take(&mut self.small);
        if f >= 1.0 {
            roi.copy_to(&mut window).cv("appearance: search window")?;
        } else {
            let size = Size::new((((x1 - x0) as f64) * f).round() as i32, (((y1 - y0) as f64) * f).round() as i32);
            self.area.resize(&roi, &mut window, size)?;
        }
        // The window is the whole search: no margin beyond it.
        let saved = std::mem::replace(&mut self.cfg.search_margin_px, 0.0);
        let found = self.match_coarse_to_fine(&window, s, REFINE_MOVES);
        self.cfg.search_margin_px = saved;
        self.small = window;
        // score_at and best_away_from have no map of this look.
        self.result = Mat::default();
        Ok(found?.map(|(c, score)| (Vector2::new(x0 as f64 + c.x / f, y0 as f64 + c.y / f), score)))
    }

    /// Search the whole frame (re-acquisition); expensive, so only when lost.
    pub fn full_frame_gate(grey: &Mat) -> Gate {
        let (w, h) = (grey.cols() as f64, grey.rows() as f64);
        Gate { centre: Vector2::new(w / 2.0, h / 2.0), half: Vector2::new(w / 2.0, h / 2.0) }
    }
}

impl Detector for Appearance {
    fn name(&self) -> &'static str {
        "ncc"
    }

    fn box_size(&self) -> Option<(f64, f64)> {
        Some(Appearance::box_size(self))
    }

    fn template(&mut self) -> Option<&mut Appearance> {
        Some(self)
    }

    fn detect(&mut self, input: &DetectInput<'_>, gate: Option<&Gate>) -> Result<Vec<Detection>> {
        if !self.is_seeded() {
            return Ok(Vec::new());
        }
        let whole = gate.is_none();
        let full;
        let gate = match gate {
            Some(g) => g,
            None => {
                full = Self::full_frame_gate(input.grey);
                &full
            }
        };
        // Match at the current size and at the relative scales around it; the position comes
        // from the best-scoring one, the size estimate from a parabola through the scores (scores
        // are flat near the optimum, so picking the discrete best would make the size wander).
        let mut results: Vec<(f64, Vector2<f64>, f64)> = Vec::with_capacity(self.cfg.scales.len());
        let search_scales = self.frames.is_multiple_of(self.cfg.scale_search_every as u64);
        self.frames += 1;
        let n_scales = if search_scales { self.cfg.scales.len() } else { 1 };
        self.whole_peaks.clear();
        for i in 0..n_scales {
            let rel = if search_scales { self.cfg.scales[i] } else { 1.0 };
            let found = if whole {
                self.match_whole(input.grey, self.scale * rel)?
            } else {
                self.match_at(input.grey, gate, self.scale * rel)?
            };
            if let Some((c, score)) = found {
                results.push((rel, c, score));
            }
        }
        let Some(&(best_rel, centre, score)) = results.iter().max_by(|a, b| a.2.total_cmp(&b.2)) else {
            return Ok(Vec::new());
        };
        self.last_scale = self.scale * refine_scale(&results, best_rel);
        let s = self.scale * best_rel;
        let box_area = (self.base_w * self.scale) * (self.base_h * self.scale);
        let wide = 4.0 * gate.half.x * gate.half.y > self.cfg.wide_gate_area_ratio * box_area;
        let needed = if wide { self.cfg.reacquire_min_score } else { self.cfg.min_score };
        if score < needed {
            return Ok(Vec::new());
        }
        let (w, h) = (self.base_w * s, self.base_h * s);
        Ok(vec![Detection { bbox: BBox::from_centre(centre.x, centre.y, w, h), centre, score }])
    }

    fn seed(&mut self, input: &DetectInput<'_>, bbox: &BBox) -> Result<()> {
        let w = (bbox.w.round() as i32).max(MIN_TEMPLATE_PX);
        let h = (bbox.h.round() as i32).max(MIN_TEMPLATE_PX);
        let (cx, cy) = bbox.centre();
        let mut t = Mat::default();
        Self::extract(input.grey, Vector2::new(cx, cy), w, h, &mut t)?;
        self.template = t;
        self.generation += 1;
        self.base_w = w as f64;
        self.base_h = h as f64;
        self.scale = 1.0;
        self.last_scale = 1.0;
        self.frames = 0;
        Ok(())
    }

    fn accepted(&mut self, input: &DetectInput<'_>, det: &Detection) -> Result<()> {
        // The smoothing is per frame; scales are searched every `scale_search_every` frames,
        // so a search moves the size as far as that many frames of smoothing would.
        let a = 1.0 - (1.0 - self.cfg.scale_smoothing).powi(self.cfg.scale_search_every as i32);
        self.scale = self.scale * (1.0 - a) + self.last_scale * a;
        if det.score < self.cfg.template_update_min_score {
            return Ok(());
        }
        self.blend(input.grey, det.centre)
    }
}

/// The image px a match of a `tw × th` template at every centre in `gate` (plus `margin`)
/// covers, clipped to `img`: `(x0, y0, x1, y1)`, or `None` when the template no longer fits.
fn match_window(gate: &Gate, margin: f64, (tw, th): (i32, i32), img: &Mat) -> Option<(i32, i32, i32, i32)> {
    // Template top-left positions whose centre lies in the gate (plus margin).
    let lo_x = (gate.centre.x - gate.half.x - margin - tw as f64 / 2.0).floor() as i32;
    let hi_x = (gate.centre.x + gate.half.x + margin - tw as f64 / 2.0).ceil() as i32;
    let lo_y = (gate.centre.y - gate.half.y - margin - th as f64 / 2.0).floor() as i32;
    let hi_y = (gate.centre.y + gate.half.y + margin - th as f64 / 2.0).ceil() as i32;
    let (x0, y0) = (lo_x.max(0), lo_y.max(0));
    let (x1, y1) = ((hi_x + tw).min(img.cols()), (hi_y + th).min(img.rows()));
    (x1 - x0 >= tw && y1 - y0 >= th).then_some((x0, y0, x1, y1))
}

/// Where a whole-frame search splits its scales (`sizes`: each one's template size when it is
/// matched at full resolution, `None` when coarse to fine) between the helper thread (those
/// before) and this one: no full-resolution size on both sides (scales of one size share one
/// map, and so tie exactly), the costlier side as cheap as it can be (a side's full-resolution
/// sizes cost a transform of the frame and one per two sizes; a coarse-to-fine scale is taken as
/// a tenth of a transform), then the least work in all, then the split nearest the middle; the
/// last scale always here (this matcher's state after the search is the last scale's).
fn split_whole(sizes: &[Option<(i32, i32)>]) -> usize {
    let cost = |part: &[Option<(i32, i32)>]| {
        let distinct = distinct_sizes(part);
        let transforms = if distinct.is_empty() { 0 } else { 1 + distinct.len().div_ceil(2) };
        10 * transforms + part.iter().filter(|z| z.is_none()).count()
    };
    let n = sizes.len();
    (0..n)
        .filter(|&k| sizes[..k].iter().flatten().all(|z| !sizes[k..].contains(&Some(*z))))
        .min_by_key(|&k| {
            let (theirs, ours) = (cost(&sizes[..k]), cost(&sizes[k..]));
            (theirs.max(ours), theirs + ours, k.abs_diff(n / 2))
        })
        .unwrap_or(0)
}

/// The full-resolution template sizes among `sizes`, each once, in order of first appearance.
fn distinct_sizes(sizes: &[Option<(i32, i32)>]) -> Vec<(i32, i32)> {
    let mut distinct: Vec<(i32, i32)> = Vec::new();
    for z in sizes.iter().flatten() {
        if !distinct.contains(z) {
            distinct.push(*z);
        }
    }
    distinct
}

/// [`match_window`] for a template of `tw × th` image px that is matched shrunk (its sides not
/// rounded): the window of image px to shrink.
fn shrunk_window(gate: &Gate, margin: f64, (tw, th): (f64, f64), img: &Mat) -> Option<(i32, i32, i32, i32)> {
    let x0 = ((gate.centre.x - gate.half.x - margin - tw / 2.0).floor() as i32).max(0);
    let y0 = ((gate.centre.y - gate.half.y - margin - th / 2.0).floor() as i32).max(0);
    let x1 = ((gate.centre.x + gate.half.x + margin + tw / 2.0).ceil() as i32).min(img.cols());
    let y1 = ((gate.centre.y + gate.half.y + margin + th / 2.0).ceil() as i32).min(img.rows());
    (x1 - x0 >= tw as i32 && y1 - y0 >= th as i32).then_some((x0, y0, x1, y1))
}

/// Sub-step scale estimate: the vertex of the parabola through the scores at the best relative
/// scale and its two neighbours (clamped to that interval); the best scale itself otherwise.
fn refine_scale(results: &[(f64, Vector2<f64>, f64)], best: f64) -> f64 {
    let mut sorted: Vec<(f64, f64)> = results.iter().map(|r| (r.0, r.2)).collect();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let Some(i) = sorted.iter().position(|r| r.0 == best) else { return best };
    if i == 0 || i + 1 >= sorted.len() {
        return best;
    }
    let ((x0, y0), (x1, y1), (x2, y2)) = (sorted[i - 1], sorted[i], sorted[i + 1]);
    let denom = (x0 - x1) * (x0 - x2) * (x1 - x2);
    if denom.abs() < 1e-15 {
        return best;
    }
    let a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / denom;
    let b = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / denom;
    if a >= 0.0 {
        return best;
    }
    (-b / (2.0 * a)).clamp(x0, x2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;
    use crate::geometry::Affine2;
    use crate::vision::testing::{texture, turned};

    /// The coarse-first look stands for `locate`'s full map: on a textured scene moved by a
    /// sub-pixel shift, over a gate several boxes wide, both find the same place and score, for
    /// a template matched shrunk (120 × 80: its long side over `LOCATE_MAX_SIDE_PX`) and one
    /// matched at full resolution (40 × 30), the gate's edge cut by the frame or not; both shrunk
    /// again for the coarse stage (their long sides over `COARSE_SIDE_PX` / `COARSE_MAX_FACTOR`).
    #[test]
    fn the_coarse_first_look_finds_what_the_full_look_finds() {
        let first = texture(480, 360, 7, 2.5);
        let later = turned(&first, 0.0, (0.0, 0.0), (13.4, -8.7));
        let mut bgr = Mat::default();
        imgproc::cvt_color_def(&first, &mut bgr, imgproc::COLOR_GRAY2BGR).unwrap();
        for (bbox, gate) in [
            (
                BBox::new(150.0, 120.0, 120.0, 80.0),
                Gate { centre: Vector2::new(230.0, 150.0), half: Vector2::new(150.0, 110.0) },
            ),
            (
                BBox::new(200.0, 160.0, 40.0, 30.0),
                Gate { centre: Vector2::new(220.0, 160.0), half: Vector2::new(70.0, 50.0) },
            ),
            (
                BBox::new(20.0, 30.0, 40.0, 30.0),
                Gate { centre: Vector2::new(40.0, 30.0), half: Vector2::new(90.0, 60.0) },
            ),
        ] {
            let mut a = Appearance::new(Config::default().detector);
            let input =
                DetectInput { bgr: &bgr, grey: &first, image_from_prev: Affine2::default(), roll_from_prev: 0.0 };
            a.seed(&input, &bbox).unwrap();
            let (full_c, full_s) = a.locate(&later, &gate).unwrap().expect("a full look");
            let (c, score) = a.locate_coarse_first(&later, &gate).unwrap().expect("a coarse-first look");
            let (bx, by) = bbox.centre();
            let truth = Vector2::new(bx + 13.4, by - 8.7);
            assert!((full_c - truth).norm() < 1.0, "{bbox:?}: the full look finds the moved target: {full_c:?}");
            assert!((c - full_c).norm() < 1e-3, "{bbox:?}: {c:?} against {full_c:?}");
            assert!((score - full_s).abs() < 1e-4, "{bbox:?}: {score} against {full_s}");
            assert!(a.score_at(c).is_none(), "no map of a coarse-first look to read");
        }
    }

    /// The whole-frame search on two threads finds what matching its scales one after another
    /// finds: the same detection, the same places seen in the same order, and the matcher left
    /// as the last scale's match leaves it (its map read afterwards gives the same scores). On
    /// a textured frame with the target's patch copied elsewhere (look-alikes at every scale).
    #[test]
    fn the_whole_frame_search_on_two_threads_is_the_one_after_another() {
        let mut grey = texture(320, 200, 5, 2.0);
        let patch = Mat::roi(&grey, core::Rect::new(40, 50, 24, 16)).unwrap().try_clone().unwrap();
        let mut dst = Mat::roi_mut(&mut grey, core::Rect::new(200, 120, 24, 16)).unwrap();
        patch.copy_to(&mut dst).unwrap();
        let bgr = bgr_of(&grey);
        let input = DetectInput { bgr: &bgr, grey: &grey, image_from_prev: Affine2::default(), roll_from_prev: 0.0 };
        let mut a = Appearance::new(Config::default().detector);
        a.seed(&input, &BBox::new(40.0, 50.0, 24.0, 16.0)).unwrap();
        let mut b = a.matcher();
        let more = [0.8, 1.25];
        let found = a.search_whole(&input, &more).unwrap();
        // One after another, by hand.
        let mut rels = b.cfg.scales.clone();
        rels.extend(more.iter().filter(|m| !b.cfg.scales.contains(m)));
        assert!(rels.len() >= 3, "{rels:?}");
        let mut best: Option<(f64, Vector2<f64>, f64)> = None;
        for rel in &rels {
            if let Some((c, score)) = b.match_whole(&grey, b.scale * rel).unwrap() {
                if best.is_none_or(|x| score > x.2) {
                    best = Some((*rel, c, score));
                }
            }
        }
        let (rel, c, score) = best.unwrap();
        // The template (24 × 16 px on 320 × 200) is matched at full resolution, through one
        // transform of the frame (Ncc) where one after another calls imgproc::match_template:
        // the same places, their scores to float rounding.
        assert!(a.full_resolution(&grey, a.scale).is_some());
        assert_eq!(found.len(), 1);
        assert!(
            (found[0].centre - c).norm() < 1e-3 && (found[0].score - score).abs() < 1e-4,
            "{found:?} vs {c:?} {score}"
        );
        let places = [Vector2::new(52.0, 58.0), Vector2::new(212.0, 128.0)];
        assert!(places.iter().any(|p| (c - p).norm() < 0.05), "the patch or its copy: {c:?}");
        assert_eq!(a.last_scale, b.scale * rel);
        same_places(&a.whole_peaks, &b.whole_peaks);
        assert!(a.whole_peaks.len() > rels.len(), "several places at each scale");
        assert_eq!(a.last_window, b.last_window);
        let (ra, rb) = (a.result.data_typed::<f32>().unwrap(), b.result.data_typed::<f32>().unwrap());
        assert_eq!(ra.len(), rb.len());
        let worst = ra.iter().zip(rb).map(|(x, y)| (x - y).abs()).fold(0.0f32, f32::max);
        assert!(worst < 1e-4, "the last scale's map as OpenCV's, to {worst}");
    }

    /// The peaks of a map, and the map they leave, exactly as one `core::min_max_loc` per peak
    /// finds them (the first best place in row-major order, then a template's size around it
    /// suppressed): on maps of few levels, so that places tie everywhere, with peaks on the
    /// edges and corners, and templates wider than the map.
    #[test]
    fn the_peaks_are_min_max_loc_s_one_after_another() {
        let reference = |map: &mut Mat, (fx, fy, ftw, fth): (i32, i32, i32, i32), f: f64, n: usize| {
            let mut peaks = Vec::new();
            for _ in 0..n {
                let (mut val, mut loc) = (0.0, core::Point::default());
                core::min_max_loc(&*map, None, Some(&mut val), None, Some(&mut loc), &core::no_array()).unwrap();
                if !val.is_finite() || val <= -1.0 {
                    break;
                }
                let c = Vector2::new(
                    fx as f64 + loc.x as f64 + ftw as f64 / 2.0,
                    fy as f64 + loc.y as f64 + fth as f64 / 2.0,
                );
                peaks.push((c / f, val));
                let r = Rect::new(loc.x - ftw / 2, loc.y - fth / 2, ftw + 1, fth + 1)
                    & Rect::new(0, 0, map.cols(), map.rows());
                Mat::roi_mut(map, r).unwrap().set_to(&core::Scalar::all(-2.0), &core::no_array()).unwrap();
            }
            peaks
        };
        let mut seed = 12345u64;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        for (w, h, ftw, fth) in [(40, 30, 5, 3), (7, 5, 9, 9), (64, 1, 4, 4), (1, 50, 6, 2), (33, 21, 1, 1)] {
            for _ in 0..20 {
                let levels = [-1.5f32, -0.3, 0.2, 0.6, 0.8, 0.95];
                let mut map = Mat::new_rows_cols_with_default(h, w, CV_32F, 0.0.into()).unwrap();
                for v in map.data_typed_mut::<f32>().unwrap() {
                    *v = levels[(next() % levels.len() as u64) as usize];
                }
                let mut theirs = map.try_clone().unwrap();
                let window = ((next() % 50) as i32, (next() % 50) as i32, ftw, fth);
                let want = reference(&mut theirs, window, 0.5, 7);
                let mut a = Appearance::new(Config::default().detector);
                a.result = map;
                a.last_window = window;
                let got = a.take_peaks(0.5, 7).unwrap();
                assert_eq!(got, want, "{w}x{h}, template {ftw}x{fth}");
                assert_eq!(a.result.data_typed::<f32>().unwrap(), theirs.data_typed::<f32>().unwrap());
            }
        }
    }

    /// The split of a whole-frame search's scales, by hand: the small car's five (three of one
    /// size, then 0.8 and 1.25 ×) go three and two (one transform of the frame each side, and
    /// one transform pair); no size on both sides; coarse-to-fine scales alone are halved as
    /// before; the last scale is always this thread's.
    #[test]
    fn a_whole_frame_search_splits_its_scales_by_size() {
        let (s, a, b) = (Some((15, 9)), Some((12, 7)), Some((19, 11)));
        assert_eq!(split_whole(&[s, s, s, a, b]), 3);
        // Two sides would both need the size: all here.
        assert_eq!(split_whole(&[s, a, s]), 0);
        assert_eq!(split_whole(&[None; 5]), 2);
        assert_eq!(split_whole(&[None]), 0);
        // One transform pair of two sizes beats a transform each side.
        assert_eq!(split_whole(&[s, a]), 0);
        assert_eq!(split_whole(&[s, a, b, None]), 2);
    }

    /// `grey` as a BGR frame (every channel the grey level).
    fn bgr_of(grey: &Mat) -> Mat {
        let mut bgr = Mat::default();
        imgproc::cvt_color_def(grey, &mut bgr, imgproc::COLOR_GRAY2BGR).unwrap();
        bgr
    }

    /// The same places and scores, to float rounding (places that tie, a patch and its exact
    /// copy, may come in either order).
    fn same_places(a: &[(Vector2<f64>, f64)], b: &[(Vector2<f64>, f64)]) {
        assert_eq!(a.len(), b.len(), "{a:?} vs {b:?}");
        let mut left: Vec<_> = b.to_vec();
        for p in a {
            let k = left.iter().position(|q| (p.0 - q.0).norm() < 1e-3 && (p.1 - q.1).abs() < 1e-4);
            assert!(k.is_some(), "{p:?} not among {left:?}");
            left.remove(k.unwrap_or_default());
        }
    }

    /// The whole-frame search's scales matched at full resolution share one transform of the
    /// frame; those large enough to shrink are matched coarse to fine as before. A 15 × 9 px
    /// template over 640 × 360 at 0.8–1.25 × and a 60 × 40 px one (coarse to fine) find the
    /// same places, with the same scores to float rounding, as one scale after another.
    #[test]
    fn the_shared_transform_finds_what_one_match_after_another_does() {
        let grey = texture(640, 360, 11, 1.5);
        let bgr = bgr_of(&grey);
        let input = DetectInput { bgr: &bgr, grey: &grey, image_from_prev: Affine2::default(), roll_from_prev: 0.0 };
        for (seed, shrinks) in [(BBox::new(300.0, 200.0, 15.0, 9.0), false), (BBox::new(100.0, 60.0, 60.0, 40.0), true)]
        {
            let mut a = Appearance::new(Config::default().detector);
            a.seed(&input, &seed).unwrap();
            let mut b = a.matcher();
            let scales = [0.8, 0.97, 1.0, 1.03, 1.25];
            assert_eq!(a.full_resolution(&grey, 1.0).is_none(), shrinks, "{seed}");
            let sizes: Vec<_> = scales.iter().map(|&s| a.full_resolution(&grey, s)).collect();
            let together = a.match_whole_all(&grey, &scales, &sizes).unwrap();
            let alone: Vec<_> = scales.iter().map(|&s| b.match_whole(&grey, s).unwrap()).collect();
            for (t, o) in together.iter().zip(&alone) {
                let (t, o) = (t.expect("a match"), o.expect("a match"));
                assert!((t.0 - o.0).norm() < 1e-3 && (t.1 - o.1).abs() < 1e-4, "{seed}: {t:?} vs {o:?}");
            }
            if !shrinks {
                // 0.97, 1 and 1.03 × round to one 15 × 9 template: one map, an exact tie, as
                // the same match_template twice gives.
                assert_eq!((together[1], together[2]), (together[3], together[3]));
            }
            let at_seed = together[2].unwrap();
            let centre = Vector2::new(seed.centre().0, seed.centre().1);
            assert!((at_seed.0 - centre).norm() < 0.1 && at_seed.1 > 0.999, "{seed}: {at_seed:?}");
            same_places(&a.whole_peaks, &b.whole_peaks);
            assert_eq!(a.last_window, b.last_window);
        }
    }

    /// The places a look-alike could be: a textured patch copied to two other places is found
    /// at one copy, then (that place taken) at the other, then (both taken) only below them,
    /// elsewhere.
    #[test]
    fn the_next_look_alike_is_away_from_the_places_taken() {
        let mut grey = texture(200, 120, 3, 1.5);
        let patch = Mat::roi(&grey, core::Rect::new(20, 20, 20, 20)).unwrap().try_clone().unwrap();
        for (x, y) in [(100, 30), (150, 80)] {
            let mut dst = Mat::roi_mut(&mut grey, core::Rect::new(x, y, 20, 20)).unwrap();
            patch.copy_to(&mut dst).unwrap();
        }
        let bgr = bgr_of(&grey);
        let input = DetectInput { bgr: &bgr, grey: &grey, image_from_prev: Affine2::default(), roll_from_prev: 0.0 };
        let mut a = Appearance::new(Config::default().detector);
        a.seed(&input, &BBox::new(20.0, 20.0, 20.0, 20.0)).unwrap();
        let gate = Gate { centre: Vector2::new(100.0, 60.0), half: Vector2::new(100.0, 60.0) };
        a.locate(&grey, &gate).unwrap().expect("a look");
        let (own, apart) = (Vector2::new(30.0, 30.0), (20.0, 20.0));
        let copies = [Vector2::new(110.0, 40.0), Vector2::new(160.0, 90.0)];
        let (first, s1) = a.best_place_away_from(own, apart, &[]).expect("a copy");
        assert_eq!(a.best_away_from(own, apart), Some(s1));
        let (second, s2) = a.best_place_away_from(own, apart, &[first]).expect("the other copy");
        for (found, score) in [(first, s1), (second, s2)] {
            assert!(score > 0.99, "a copy scores as the patch: {score}");
            assert!(copies.iter().any(|c| (c - found).norm() < 1.0), "{found:?} is one of {copies:?}");
        }
        assert!((first - second).norm() > 20.0, "two places, not one: {first:?}, {second:?}");
        let (_, rest) = a.best_place_away_from(own, apart, &[first, second]).expect("the background");
        assert!(rest < 0.9, "with both copies taken only the background is left: {rest}");
    }

    /// Out of sight, the target grew: the first frame's patch (seeded at 24 × 24 px) is gone
    /// and a copy 1.25 times as large stands elsewhere, on another background. Matched at its
    /// own scales (0.97–1.03) the template scores under the re-acquisition bar; at 1.25 × its
    /// size it finds the copy, centred on it, with a box of the copy's size (30 × 30 px).
    #[test]
    fn a_grown_target_is_found_at_a_larger_scale() {
        let first = texture(200, 120, 5, 1.5);
        let mut grey = texture(200, 120, 9, 1.5);
        let patch = Mat::roi(&first, core::Rect::new(20, 20, 24, 24)).unwrap().try_clone().unwrap();
        let mut grown = Mat::default();
        imgproc::resize(&patch, &mut grown, core::Size::new(30, 30), 0.0, 0.0, imgproc::INTER_LINEAR).unwrap();
        let mut dst = Mat::roi_mut(&mut grey, core::Rect::new(130, 60, 30, 30)).unwrap();
        grown.copy_to(&mut dst).unwrap();
        let bgr_of = |g: &Mat| {
            let mut bgr = Mat::default();
            imgproc::cvt_color_def(g, &mut bgr, imgproc::COLOR_GRAY2BGR).unwrap();
            bgr
        };
        let (bgr0, bgr) = (bgr_of(&first), bgr_of(&grey));
        let seed_input =
            DetectInput { bgr: &bgr0, grey: &first, image_from_prev: Affine2::default(), roll_from_prev: 0.0 };
        let input = DetectInput { bgr: &bgr, grey: &grey, image_from_prev: Affine2::default(), roll_from_prev: 0.0 };
        let mut a = Appearance::new(Config::default().detector);
        a.seed(&seed_input, &BBox::new(20.0, 20.0, 24.0, 24.0)).unwrap();
        assert!(a.search_whole(&input, &[]).unwrap().is_empty(), "at its own size the copy is below the bar");
        let found = a.search_whole(&input, &[0.8, 1.25]).unwrap();
        let d = found.first().expect("found at 1.25 x");
        assert!((d.centre - Vector2::new(145.0, 75.0)).norm() < 1.5, "{:?}", d.centre);
        assert!((d.bbox.w - 30.0).abs() < 0.5 && (d.bbox.h - 30.0).abs() < 0.5, "{:?}", d.bbox);
        assert!(d.score >= Config::default().detector.reacquire_min_score);
    }

    #[test]
    fn parabola_vertex_of_scale_scores() {
        // scores −(s − 1.005)² sampled at 0.98, 1, 1.02: the vertex is 1.005
        let f = |s: f64| -(s - 1.005) * (s - 1.005);
        let r: Vec<(f64, Vector2<f64>, f64)> = [0.98, 1.0, 1.02].iter().map(|&s| (s, Vector2::zeros(), f(s))).collect();
        assert!((refine_scale(&r, 1.0) - 1.005).abs() < 1e-12);
        // the best at an end of the list cannot be refined
        assert_eq!(refine_scale(&r[1..], 1.0), 1.0);
    }
}
