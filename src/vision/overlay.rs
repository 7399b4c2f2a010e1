//! Drawing only: the annotated frame is drawn from the [`FrameResult`] — the same values the CSV
//! holds — so the picture and the numbers never disagree.
//!
//! - red rectangle: the estimated target box;
//! - cyan ellipse: the position ellipse (the set's shadow, guaranteed under the bounds);
//! - thin grey ellipse: the prediction before this frame's update;
//! - thin green box: the accepted detection; orange ellipse: the Kalman 99% region (`--compare`);
//! - a fading trail of past centres, a velocity arrow, and a heads-up text block.
//!
//! Line widths and text scale with the frame size so 320×240 and 1280×720 both read well.

use crate::config::OverlayConfig;
use crate::error::{CvContext, Result};
use crate::geometry::{BBox, Ellipse2, MotionStage};
use crate::track::result::{FrameResult, PremiseFinding, TrackStatus};
use nalgebra::Vector2;
use opencv::core::{self, Mat, Point, Rect, Scalar, Size};
use opencv::imgproc;
use opencv::prelude::*;
use std::collections::VecDeque;

/// BGR colours.
pub const RED: Scalar = Scalar::new(0.0, 0.0, 255.0, 0.0);
pub const CYAN: Scalar = Scalar::new(255.0, 255.0, 0.0, 0.0);
pub const GREEN: Scalar = Scalar::new(0.0, 220.0, 0.0, 0.0);
pub const GREY: Scalar = Scalar::new(200.0, 200.0, 200.0, 0.0);
pub const ORANGE: Scalar = Scalar::new(0.0, 140.0, 255.0, 0.0);
pub const MAGENTA: Scalar = Scalar::new(255.0, 80.0, 255.0, 0.0);
pub const WHITE: Scalar = Scalar::new(255.0, 255.0, 255.0, 0.0);
pub const YELLOW: Scalar = Scalar::new(60.0, 220.0, 250.0, 0.0);

/// A target whose shorter side is below this many box line widths is small: its box is drawn
/// outside its edges with a thinner line, so the line does not cover the target.
const SMALL_TARGET_LINES: f64 = 4.0;

/// The velocity arrow points where the target will be this long ahead, s.
const ARROW_HORIZON_S: f64 = 0.5;

/// Brightness kept under the legend and the status panel (their background is dimmed to it).
const PANEL_DIMMING: f64 = 0.45;

/// Fractional bits for sub-pixel drawing.
const SHIFT: i32 = 4;
const ONE: f64 = (1 << SHIFT) as f64;

fn fp(p: Vector2<f64>) -> Point {
    Point::new((p.x * ONE).round() as i32, (p.y * ONE).round() as i32)
}

/// Draws annotations on frames; keeps the trail (in scene px, so it stays on the ground while
/// the camera pans).
pub struct Overlay {
    cfg: OverlayConfig,
    trail: VecDeque<Vector2<f64>>,
    blend: Mat,
}

impl Overlay {
    pub fn new(cfg: OverlayConfig) -> Self {
        Self { cfg, trail: VecDeque::new(), blend: Mat::default() }
    }

    /// Line width unit for a frame: 1 px at 320×240, 3 px at 1280×720.
    pub fn unit(width: i32, height: i32) -> f64 {
        (width.min(height) as f64 / 240.0).max(1.0)
    }

    pub fn draw(&mut self, img: &mut Mat, r: &FrameResult) -> Result<()> {
        let u = Self::unit(img.cols(), img.rows());
        // at least 2 px, so the box's colour survives 4:2:0 chroma subsampling in the clip
        let thick = (1.5 * u).round().max(2.0) as i32;
        let thin = (u * 0.6).round().max(1.0) as i32;
        let image_from_scene = r.camera.scene_from_image.inverse().unwrap_or_default();
        let scene_from_image = r.camera.scene_from_image;

        // Text first, so nothing of the target's annotation is ever hidden under a panel.
        if self.cfg.hud {
            self.draw_hud(img, r, u)?;
            self.draw_legend(img, r, u, thick, thin)?;
        }

        // trail, kept in scene px so it stays on the ground while the camera pans
        match &r.estimate {
            Some(e) => self.trail.push_back(scene_from_image.apply(&e.centre_in_image)),
            None => self.trail.clear(),
        }
        while self.trail.len() > self.cfg.trail_length {
            self.trail.pop_front();
        }
        let n = self.trail.len();
        for (i, (a, b)) in self.trail.iter().zip(self.trail.iter().skip(1)).enumerate() {
            let (a, b) = (image_from_scene.apply(a), image_from_scene.apply(b));
            let fade = (i + 1) as f64 / n.max(1) as f64;
            let c = Scalar::new(255.0 * fade, 255.0 * fade, 80.0 + 175.0 * fade, 0.0);
            imgproc::line(img, fp(a), fp(b), c, thin, imgproc::LINE_AA, SHIFT).cv("overlay: trail")?;
        }

        if self.cfg.show_prediction {
            if let Some(p) = &r.predicted_in_image {
                draw_dashed_ellipse(img, p, GREY, thin)?;
            }
        }
        if self.cfg.show_detection {
            if let Some(d) = &r.detection {
                draw_box(img, d, GREEN, thin)?;
            }
        }
        if let Some(k) = &r.compare {
            draw_ellipse(img, &k.ellipse_in_image, ORANGE, thin)?;
        }
        // `[output] lookahead_s`: where the target can be that long ahead if the camera holds.
        if let Some(l) = &r.lookahead {
            draw_dashed_ellipse(img, &l.in_last_image, YELLOW, thin)?;
        }
        if let Some(e) = &r.estimate {
            // velocity arrow: where the target will be in 0.5 s (image px/s ≈ scene px/s for a pan)
            let v = image_from_scene.m * e.velocity_scene;
            let tip = e.centre_in_image + v * ARROW_HORIZON_S;
            if (tip - e.centre_in_image).norm() > 2.0 {
                imgproc::arrowed_line(img, fp(e.centre_in_image), fp(tip), WHITE, thin, imgproc::LINE_AA, SHIFT, 0.25)
                    .cv("overlay: arrow")?;
            }
            // The two things the CSV's numbers describe, last and on top. A small target would
            // vanish under a box drawn on its edges: then the box goes just outside them and the
            // ellipse gets a thin line, as does an ellipse narrower than that (a tight set would
            // vanish under its own line, and the target with it). A set that is not vouched for
            // is dashed, in magenta.
            let small = e.bbox.w.min(e.bbox.h) < SMALL_TARGET_LINES * thick as f64;
            let narrow = 2.0 * e.ellipse_in_image.axes().1 < SMALL_TARGET_LINES * thick as f64;
            let ell_w = if small || narrow { thin } else { thick };
            if r.status.vouches() {
                draw_ellipse(img, &e.ellipse_in_image, CYAN, ell_w)?;
            } else {
                draw_dashed_ellipse(img, &e.ellipse_in_image, MAGENTA, ell_w)?;
            }
            let box_w = if small { thin.max(2) } else { thick };
            let b = if small { e.bbox.grown(box_w as f64 / 2.0 + 1.0) } else { e.bbox };
            draw_box(img, &b, RED, box_w)?;
        }
        Ok(())
    }

    /// Vehicle `n`'s number (several tracked at once) just above its box's top-left corner (below
    /// its bottom-left one at the frame's top), in the colour of its status, on a dark patch.
    pub fn number(&mut self, img: &mut Mat, r: &FrameResult, n: usize) -> Result<()> {
        let Some(e) = &r.estimate else { return Ok(()) };
        let u = Self::unit(img.cols(), img.rows());
        let (font, scale) = (imgproc::FONT_HERSHEY_SIMPLEX, 0.38 * u);
        let tt = (u * 0.9).round().max(1.0) as i32;
        let text = n.to_string();
        let mut base = 0;
        let size = imgproc::get_text_size(&text, font, scale, tt, &mut base).cv("overlay: number")?;
        let pad = (2.0 * u).round().max(1.0) as i32;
        let (w, h) = (size.width + 2 * pad, size.height + 2 * pad);
        let gap = (1.5 * u).round().max(2.0) as i32 + 1;
        let x = (e.bbox.x.round() as i32).clamp(0, (img.cols() - w).max(0));
        let above = e.bbox.y.round() as i32 - gap - h;
        let y = if above >= 0 { above } else { (e.bbox.y + e.bbox.h).round() as i32 + gap };
        let y = y.clamp(0, (img.rows() - h).max(0));
        let rect = Rect::new(x, y, w.min(img.cols() - x), h.min(img.rows() - y));
        if rect.width <= 0 || rect.height <= 0 {
            return Ok(());
        }
        {
            let mut roi = Mat::roi_mut(img, rect).cv("overlay: number")?;
            roi.convert_to(&mut self.blend, -1, PANEL_DIMMING, 0.0).cv("overlay: number")?;
            self.blend.copy_to(&mut roi).cv("overlay: number")?;
        }
        let org = Point::new(x + pad, y + pad + size.height);
        imgproc::put_text(img, &text, org, font, scale, status_colour(r.status), tt, imgproc::LINE_AA, false)
            .cv("overlay: number")
    }

    /// Colour key in the bottom-left corner; short labels when the long ones do not fit.
    fn draw_legend(&mut self, img: &mut Mat, r: &FrameResult, u: f64, thick: i32, thin: i32) -> Result<()> {
        for short in [false, true] {
            let mut items: Vec<(&str, Scalar, i32)> = if short {
                vec![("box", RED, thick), ("set", CYAN, thick), ("pred", GREY, thin), ("det", GREEN, thin)]
            } else {
                vec![
                    ("box", RED, thick),
                    ("guaranteed set", CYAN, thick),
                    ("prediction", GREY, thin),
                    ("detection", GREEN, thin),
                ]
            };
            if r.compare.is_some() {
                items.push((if short { "KF 99%" } else { "Kalman 99%" }, ORANGE, thin));
            }
            if r.lookahead.is_some() {
                items.push((if short { "ahead" } else { "look-ahead" }, YELLOW, thin));
            }
            if !r.status.vouches() && r.estimate.is_some() {
                items[1] = (if short { "set?" } else { "set, not vouched for" }, MAGENTA, thick);
            }
            if self.legend(img, &items, u)? {
                break;
            }
        }
        Ok(())
    }

    /// Draws the key when it fits the frame's width; false when it does not.
    fn legend(&mut self, img: &mut Mat, items: &[(&str, Scalar, i32)], u: f64) -> Result<bool> {
        let font = imgproc::FONT_HERSHEY_SIMPLEX;
        let scale = 0.32 * u;
        let tt = (u * 0.8).round().max(1.0) as i32;
        let mut base = 0;
        let seg = (14.0 * u) as i32;
        let gap = (6.0 * u) as i32;
        let mut widths = Vec::with_capacity(items.len());
        let mut th = 0;
        for (label, _, _) in items {
            let s = imgproc::get_text_size(label, font, scale, tt, &mut base).cv("overlay: legend")?;
            widths.push(s.width);
            th = th.max(s.height);
        }
        let total: i32 = widths.iter().map(|w| w + seg + 2 * gap).sum::<i32>() + gap;
        let h = legend_height(u)?;
        let y0 = img.rows() - h;
        if y0 <= 0 || total > img.cols() {
            return Ok(false);
        }
        {
            let mut roi = Mat::roi_mut(img, Rect::new(0, y0, total, h)).cv("overlay: legend")?;
            roi.convert_to(&mut self.blend, -1, PANEL_DIMMING, 0.0).cv("overlay: legend")?;
            self.blend.copy_to(&mut roi).cv("overlay: legend")?;
        }
        let mut x = gap;
        let ymid = y0 + h / 2;
        for ((label, colour, w), tw) in items.iter().zip(&widths) {
            imgproc::line(img, Point::new(x, ymid), Point::new(x + seg, ymid), *colour, *w, imgproc::LINE_AA, 0)
                .cv("overlay: legend")?;
            x += seg + gap / 2;
            imgproc::put_text(
                img,
                label,
                Point::new(x, ymid + th / 2),
                font,
                scale,
                WHITE,
                tt,
                imgproc::LINE_AA,
                false,
            )
            .cv("overlay: legend")?;
            x += tw + gap + gap / 2;
        }
        Ok(true)
    }

    fn draw_hud(&mut self, img: &mut Mat, r: &FrameResult, u: f64) -> Result<()> {
        let font = imgproc::FONT_HERSHEY_SIMPLEX;
        let scale = 0.38 * u;
        let tt = (u * 0.9).round().max(1.0) as i32;
        let mut base = 0;
        let room = img.cols() - (8.0 * u) as i32;
        let mut width = |t: &str| Ok(imgproc::get_text_size(t, font, scale, tt, &mut base).cv("overlay: text")?.width);
        let lines = hud_lines(r, room, &mut width)?;
        let sizes: Vec<Size> = lines
            .iter()
            .map(|(l, _)| imgproc::get_text_size(l, font, scale, tt, &mut base).cv("overlay: text"))
            .collect::<Result<_>>()?;
        let line_h = sizes.iter().map(|s| s.height).max().unwrap_or(10) + (4.0 * u) as i32;
        // At most a third of the frame's height: the status always, the numbers while they fit
        // (the CSV has them all).
        let status_lines = lines.iter().filter(|l| l.1).count();
        let fit = ((img.rows() / 3 - (4.0 * u) as i32) / line_h.max(1)).max(status_lines as i32) as usize;
        let (lines, sizes) = (&lines[..fit.min(lines.len())], &sizes[..fit.min(sizes.len())]);
        let box_w = sizes.iter().map(|s| s.width).max().unwrap_or(10) + (8.0 * u) as i32;
        let box_h = line_h * lines.len() as i32 + (4.0 * u) as i32;
        let (box_w, box_h) = (box_w.min(img.cols()), box_h.min(img.rows()));
        // Top left, or bottom left where the top would cover the target.
        let covers = |y: i32| {
            let panel = BBox::new(0.0, y as f64, box_w as f64, box_h as f64);
            [r.estimate.as_ref().map(|e| e.bbox), r.detection]
                .iter()
                .flatten()
                .any(|b| b.intersection_area(&panel) > 0.0)
        };
        let bottom = img.rows() - box_h - legend_height(u)?;
        let y0 = if bottom > 0 && covers(0) && !covers(bottom) { bottom } else { 0 };
        let rect = Rect::new(0, y0, box_w, box_h);
        // translucent dark panel
        {
            let mut roi = Mat::roi_mut(img, rect).cv("overlay: panel")?;
            roi.convert_to(&mut self.blend, -1, PANEL_DIMMING, 0.0).cv("overlay: panel")?;
            self.blend.copy_to(&mut roi).cv("overlay: panel")?;
        }
        for (i, (l, is_status)) in lines.iter().enumerate() {
            let colour = if *is_status { status_colour(r.status) } else { WHITE };
            let org = Point::new((4.0 * u) as i32, y0 + line_h * (i as i32 + 1));
            imgproc::put_text(img, l, org, font, scale, colour, tt, imgproc::LINE_AA, false).cv("overlay: text")?;
        }
        Ok(())
    }
}

/// The height of the key's strip at the bottom of the frame (its labels' height and a gap above
/// and below).
fn legend_height(u: f64) -> Result<i32> {
    let (scale, tt) = (0.32 * u, (u * 0.8).round().max(1.0) as i32);
    let mut base = 0;
    let s = imgproc::get_text_size("box", imgproc::FONT_HERSHEY_SIMPLEX, scale, tt, &mut base).cv("overlay: legend")?;
    Ok(s.height + 2 * (6.0 * u) as i32)
}

/// The HUD's lines for `r`, each with whether it is the status's (drawn in its colour), wrapped to
/// `room` px by `width`.
fn hud_lines(r: &FrameResult, room: i32, width: &mut impl FnMut(&str) -> Result<i32>) -> Result<Vec<(String, bool)>> {
    // Groups of pieces: each group starts a line, and its pieces share one while they fit in
    // the frame (a 160 px wide frame still shows the status whole, on a line of its own).
    let mut status = vec![format!("frame {}", r.index + 1), format!("t {:.2} s", r.time_s)];
    status.push(r.status.as_str().to_uppercase());
    if r.status == TrackStatus::Uncertain {
        status.push("(no bound claimed)".to_string());
    }
    let mut groups = vec![status];
    // Why the memory did not vouch for the chosen detection (the premise check's findings).
    if let Some(p) = r.premise.as_ref().filter(|p| !p.verified()) {
        // Motion beside the detection withholds the claim only (the detection was used).
        let text = if p.findings == [PremiseFinding::Motion] {
            "claim withheld: motion beside it".to_string()
        } else {
            format!("not verified: {}", p.summary())
        };
        groups.push(vec![text]);
    } else if let Some((n, k)) = r.premise.as_ref().and_then(|p| p.withheld) {
        // Verified, but the claim withheld since a disputed or vetoed detection, or a camera
        // motion the fine stage did not measure.
        groups.push(vec![format!("verified {n} of {k} in a row to claim")]);
    }
    // A camera motion the fine stage did not measure is not held to the set's bound.
    match r.camera.stage {
        MotionStage::Fine => {}
        MotionStage::Coarse => groups.push(vec!["camera motion: coarse stage only".to_string()]),
        MotionStage::Held => groups.push(vec!["camera motion: not measured".to_string()]),
    }
    match &r.estimate {
        Some(e) => {
            let s = &e.ellipse_in_image.shape;
            groups.push(vec![
                format!("x {:.1}+-{:.1}", e.centre_in_image.x, s[(0, 0)].max(0.0).sqrt()),
                format!("y {:.1}+-{:.1} px", e.centre_in_image.y, s[(1, 1)].max(0.0).sqrt()),
            ]);
            groups.push(vec![format!("speed {:.0} px/s", e.velocity_scene.norm())]);
        }
        None => groups.push(vec!["no estimate".to_string()]),
    }
    // On the ground plane (`[world] homography`), in metres.
    if let Some(w) = &r.world {
        let (c, s) = (w.ellipse.centre, &w.ellipse.shape);
        groups.push(vec![
            format!("ground x {:.2}+-{:.2}", c.x, s[(0, 0)].max(0.0).sqrt()),
            format!("y {:.2}+-{:.2} m", c.y, s[(1, 1)].max(0.0).sqrt()),
            format!("{:.1} m/s", w.velocity.norm()),
        ]);
    }
    let mut lines = Vec::new();
    for (g, pieces) in groups.iter().enumerate() {
        lines.extend(wrap(pieces, "  ", room, width)?.into_iter().map(|l| (l, g == 0)));
    }
    Ok(lines)
}

/// `pieces` joined by `sep` into as few lines as fit in `room` (by `width`), greedily in order;
/// a piece wider than `room` on its own still gets a line.
fn wrap(pieces: &[String], sep: &str, room: i32, width: &mut impl FnMut(&str) -> Result<i32>) -> Result<Vec<String>> {
    let mut lines: Vec<String> = Vec::new();
    for p in pieces {
        match lines.last_mut() {
            Some(l) if width(&format!("{l}{sep}{p}"))? <= room => {
                l.push_str(sep);
                l.push_str(p);
            }
            _ => lines.push(p.clone()),
        }
    }
    Ok(lines)
}

fn status_colour(s: TrackStatus) -> Scalar {
    match s {
        TrackStatus::Update | TrackStatus::Init => Scalar::new(120.0, 255.0, 120.0, 0.0),
        TrackStatus::Coast => Scalar::new(120.0, 230.0, 255.0, 0.0),
        TrackStatus::Outlier | TrackStatus::Reset => Scalar::new(80.0, 160.0, 255.0, 0.0),
        TrackStatus::Uncertain => MAGENTA,
        TrackStatus::Lost => Scalar::new(100.0, 100.0, 255.0, 0.0),
    }
}

/// The box's border, drawn on its edges (x, y top-left; w × h).
pub fn draw_box(img: &mut Mat, b: &BBox, colour: Scalar, thickness: i32) -> Result<()> {
    let pts = [
        Vector2::new(b.x, b.y),
        Vector2::new(b.x + b.w, b.y),
        Vector2::new(b.x + b.w, b.y + b.h),
        Vector2::new(b.x, b.y + b.h),
    ];
    let poly: core::Vector<Point> = pts.iter().map(|p| fp(*p)).collect();
    let mut polys = core::Vector::<core::Vector<Point>>::new();
    polys.push(poly);
    imgproc::polylines(img, &polys, true, colour, thickness, imgproc::LINE_AA, SHIFT).cv("overlay: box")
}

/// The ellipse's boundary; a degenerate one is drawn at least a pixel wide.
pub fn draw_ellipse(img: &mut Mat, e: &Ellipse2, colour: Scalar, thickness: i32) -> Result<()> {
    let (a, b, ang) = e.axes();
    if !(a.is_finite() && b.is_finite()) || a > 1e5 {
        return Ok(());
    }
    let axes = Size::new((a.max(0.5) * ONE).round() as i32, (b.max(0.5) * ONE).round() as i32);
    imgproc::ellipse(img, fp(e.centre), axes, ang.to_degrees(), 0.0, 360.0, colour, thickness, imgproc::LINE_AA, SHIFT)
        .cv("overlay: ellipse")
}

fn draw_dashed_ellipse(img: &mut Mat, e: &Ellipse2, colour: Scalar, thickness: i32) -> Result<()> {
    let (a, b, _) = e.axes();
    if !(a.is_finite() && b.is_finite()) || a > 1e5 {
        return Ok(());
    }
    let segments = 24;
    for k in 0..segments {
        if k % 2 == 1 {
            continue;
        }
        let t0 = k as f64 / segments as f64 * std::f64::consts::TAU;
        let t1 = (k as f64 + 1.0) / segments as f64 * std::f64::consts::TAU;
        imgproc::line(
            img,
            fp(e.boundary_point(t0)),
            fp(e.boundary_point(t1)),
            colour,
            thickness,
            imgproc::LINE_AA,
            SHIFT,
        )
        .cv("overlay: prediction")?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::track::result::TargetEstimate;
    use nalgebra::Matrix2;
    use opencv::core::{Vec3b, CV_8UC3};

    fn result(bbox: BBox, ellipse: Ellipse2) -> FrameResult {
        let estimate = TargetEstimate {
            centre_in_image: ellipse.centre,
            velocity_scene: Vector2::zeros(),
            bbox,
            ellipse_in_image: ellipse,
        };
        FrameResult::bare(0, TrackStatus::Update, Some(estimate), None)
    }

    fn px(img: &Mat, x: f64, y: f64) -> Vec3b {
        *img.at_2d::<Vec3b>(y.round() as i32, x.round() as i32).unwrap()
    }

    /// Red in BGR: the red channel high, the others low.
    fn is_red(p: Vec3b) -> bool {
        p[2] > 180 && p[1] < 90 && p[0] < 90
    }

    fn is_cyan(p: Vec3b) -> bool {
        p[0] > 150 && p[1] > 150 && p[2] < 110
    }

    #[test]
    fn box_border_is_red_and_ellipse_passes_through_its_axis_ends() {
        for (w, h) in [(320, 240), (1280, 720)] {
            let mut img = Mat::new_rows_cols_with_default(h, w, CV_8UC3, Scalar::all(60.0)).unwrap();
            let (cx, cy) = (w as f64 * 0.55, h as f64 * 0.5);
            let b = BBox::from_centre(cx, cy, w as f64 * 0.3, h as f64 * 0.3);
            // a rotated ellipse (semi-axes 30 and 12 px, 25°) inside the box
            let ang = 25f64.to_radians();
            let rot = Matrix2::new(ang.cos(), -ang.sin(), ang.sin(), ang.cos());
            let e = Ellipse2 {
                centre: Vector2::new(cx, cy),
                shape: rot * Matrix2::new(900.0, 0.0, 0.0, 144.0) * rot.transpose(),
            };
            let mut ov = Overlay::new(OverlayConfig::default());
            ov.draw(&mut img, &result(b, e)).unwrap();
            // box edges, probed at the midpoints and near the corners
            for (x, y) in [
                (b.x + b.w / 2.0, b.y),
                (b.x + b.w / 2.0, b.y + b.h),
                (b.x, b.y + b.h / 2.0),
                (b.x + b.w, b.y + b.h / 2.0),
                (b.x + 0.1 * b.w, b.y),
                (b.x + b.w, b.y + 0.9 * b.h),
            ] {
                assert!(is_red(px(&img, x, y)), "{w}x{h}: ({x:.1}, {y:.1}) is {:?}", px(&img, x, y));
            }
            // the ellipse passes through the ends of both axes
            for t in [0.0, 0.5, 1.0, 1.5] {
                let p = e.boundary_point(t * std::f64::consts::PI);
                assert!(
                    is_cyan(px(&img, p.x, p.y)),
                    "{w}x{h}: ellipse point ({:.1}, {:.1}) is {:?}",
                    p.x,
                    p.y,
                    px(&img, p.x, p.y)
                );
            }
            // and not through its centre
            assert!(!is_cyan(px(&img, cx, cy)));
        }
    }

    #[test]
    fn small_target_is_boxed_outside_its_edges_and_uncertain_sets_are_not_cyan() {
        // 1280×720: the box line is 5 px, more than a quarter of an 11×8 target's short side.
        let (w, h) = (1280, 720);
        let mut img = Mat::new_rows_cols_with_default(h, w, CV_8UC3, Scalar::all(60.0)).unwrap();
        let b = BBox::new(600.0, 300.0, 11.0, 8.0);
        let e = Ellipse2 { centre: Vector2::new(605.5, 304.0), shape: Matrix2::new(30.0, 0.0, 0.0, 20.0) };
        let mut r = result(b, e);
        r.frame_width = w;
        r.frame_height = h;
        let mut ov = Overlay::new(OverlayConfig { hud: false, ..OverlayConfig::default() });
        ov.draw(&mut img, &r).unwrap();
        // the target's own pixels just inside its edges stay free of red; the border lies outside
        assert!(!is_red(px(&img, 605.5, 300.5)), "{:?}", px(&img, 605.5, 300.5));
        assert!(!is_red(px(&img, 600.5, 304.0)));
        assert!(is_red(px(&img, 605.5, 297.5)), "{:?}", px(&img, 605.5, 297.5));
        assert!(is_red(px(&img, 613.5, 304.0)), "{:?}", px(&img, 613.5, 304.0));

        // A box of ordinary size with a narrow set (13 px across, under four 5 px lines): the
        // set's line is thin, so the set 2 px inside its boundary stays uncovered (a 5 px line covers it).
        let mut img = Mat::new_rows_cols_with_default(h, w, CV_8UC3, Scalar::all(60.0)).unwrap();
        let e = Ellipse2 { centre: Vector2::new(640.0, 360.0), shape: Matrix2::new(16.0 * 16.0, 0.0, 0.0, 6.5 * 6.5) };
        let mut r = result(BBox::from_centre(640.0, 360.0, 36.0, 27.0), e);
        r.frame_width = w;
        r.frame_height = h;
        ov.draw(&mut img, &r).unwrap();
        assert!(is_cyan(px(&img, 640.0, 366.5)), "{:?}", px(&img, 640.0, 366.5));
        assert!(!is_cyan(px(&img, 640.0, 364.0)), "{:?}", px(&img, 640.0, 364.0));

        // The same set under `uncertain`: no cyan anywhere on its boundary.
        let mut img = Mat::new_rows_cols_with_default(240, 320, CV_8UC3, Scalar::all(60.0)).unwrap();
        let e = Ellipse2 { centre: Vector2::new(160.0, 120.0), shape: Matrix2::new(1600.0, 0.0, 0.0, 900.0) };
        let mut r = result(BBox::from_centre(160.0, 120.0, 120.0, 100.0), e);
        r.status = TrackStatus::Uncertain;
        Overlay::new(OverlayConfig::default()).draw(&mut img, &r).unwrap();
        for k in 0..48 {
            let p = e.boundary_point(k as f64 / 48.0 * std::f64::consts::TAU);
            assert!(!is_cyan(px(&img, p.x, p.y)), "uncertain set drawn as guaranteed at {p:?}");
        }
    }

    /// With `[output] lookahead_s`, the look-ahead set is drawn dashed in yellow (the middle of
    /// its first dash, at 7.5° on its boundary, is yellow; without it, nothing there is).
    #[test]
    fn the_lookahead_set_is_drawn_dashed_in_yellow() {
        use crate::track::result::Lookahead;
        let is_yellow = |p: Vec3b| p[2] > 180 && p[1] > 160 && p[0] < 120;
        let e = Ellipse2 { centre: Vector2::new(160.0, 120.0), shape: Matrix2::new(100.0, 0.0, 0.0, 64.0) };
        let ahead = Ellipse2 { centre: Vector2::new(170.0, 120.0), shape: Matrix2::new(3600.0, 0.0, 0.0, 2500.0) };
        let at = ahead.boundary_point(7.5f64.to_radians());
        let draw = |lookahead: Option<Lookahead>| {
            let mut img = Mat::new_rows_cols_with_default(240, 320, CV_8UC3, Scalar::all(60.0)).unwrap();
            let mut r = result(BBox::from_centre(160.0, 120.0, 24.0, 18.0), e);
            r.lookahead = lookahead;
            Overlay::new(OverlayConfig { hud: false, ..OverlayConfig::default() }).draw(&mut img, &r).unwrap();
            img
        };
        assert!(!is_yellow(px(&draw(None), at.x, at.y)));
        let l = Lookahead { horizon_s: 0.3, scene: ahead, in_last_image: ahead, world: None, vouched: true };
        let img = draw(Some(l));
        assert!(is_yellow(px(&img, at.x, at.y)), "{:?}", px(&img, at.x, at.y));
    }

    /// Several vehicles: a vehicle's number is drawn in its status's colour on a dark patch just
    /// above its box (below it at the frame's top), clear of the box, and nothing without an
    /// estimate.
    #[test]
    fn a_vehicle_is_numbered_above_its_box_in_its_status_colour() {
        let is_green = |p: Vec3b| p[1] > 200 && p[0] < 160 && p[2] < 160;
        let grey = Scalar::all(128.0);
        let number = |b: BBox, r: Option<FrameResult>| {
            let mut img = Mat::new_rows_cols_with_default(240, 320, CV_8UC3, grey).unwrap();
            let c = Vector2::new(b.x + b.w / 2.0, b.y + b.h / 2.0);
            let r = r.unwrap_or_else(|| result(b, Ellipse2 { centre: c, shape: Matrix2::identity() }));
            Overlay::new(OverlayConfig::default()).number(&mut img, &r, 2).unwrap();
            img
        };
        let count = |img: &Mat, y0: i32, y1: i32, f: &dyn Fn(Vec3b) -> bool| {
            let mut n = 0;
            for y in y0..y1 {
                for x in 0..img.cols() {
                    n += f(*img.at_2d::<Vec3b>(y, x).unwrap()) as usize;
                }
            }
            n
        };
        let b = BBox::new(100.0, 100.0, 40.0, 20.0);
        let img = number(b, None);
        assert!(count(&img, 70, 100, &is_green) > 5, "green digits above the box");
        assert!(count(&img, 70, 100, &|p: Vec3b| p[0] < 100) > 20, "on a dark patch");
        let untouched = |p: Vec3b| p == Vec3b::from([128, 128, 128]);
        assert_eq!(count(&img, 100, 240, &|p| !untouched(p)), 0, "nothing on or below the box");
        let top = number(BBox::new(100.0, 2.0, 40.0, 20.0), None);
        assert!(count(&top, 22, 60, &is_green) > 5, "below a box at the top");
        let none = number(b, Some(FrameResult::bare(0, TrackStatus::Lost, None, None)));
        assert_eq!(count(&none, 0, 240, &|p| !untouched(p)), 0);
    }

    /// With a ground plane, the HUD adds the world position ± the set's reach per axis and the
    /// speed, in metres (by hand: a circle of radius 2 m at (55, 27.5), 10 m/s).
    #[test]
    fn the_hud_gives_the_ground_position_in_metres() {
        use crate::track::result::WorldEstimate;
        let e = Ellipse2 { centre: Vector2::new(100.0, 60.0), shape: Matrix2::identity() * 16.0 };
        let mut r = result(BBox::from_centre(100.0, 60.0, 10.0, 8.0), e);
        let mut chars = |t: &str| Ok(7 * t.chars().count() as i32);
        assert!(!hud_lines(&r, 800, &mut chars).unwrap().iter().any(|l| l.0.contains("ground")));
        let ground = Ellipse2 { centre: Vector2::new(55.0, 27.5), shape: Matrix2::identity() * 4.0 };
        r.world = Some(WorldEstimate { ellipse: ground, velocity: Vector2::new(6.0, 8.0) });
        let lines = hud_lines(&r, 800, &mut chars).unwrap();
        assert!(lines.iter().any(|l| l.0 == "ground x 55.00+-2.00  y 27.50+-2.00 m  10.0 m/s"), "{lines:?}");
    }

    #[test]
    fn hud_pieces_share_a_line_while_they_fit() {
        let pieces: Vec<String> = ["frame 7", "t 0.23 s", "UPDATE"].map(String::from).to_vec();
        let mut chars = |t: &str| Ok(10 * t.chars().count() as i32);
        // "frame 7  t 0.23 s" is 17 characters (170 px); with "  UPDATE", 25 (250 px).
        assert_eq!(wrap(&pieces, "  ", 200, &mut chars).unwrap(), ["frame 7  t 0.23 s", "UPDATE"]);
        assert_eq!(wrap(&pieces, "  ", 250, &mut chars).unwrap(), ["frame 7  t 0.23 s  UPDATE"]);
        // A piece wider than the room still gets a line of its own.
        assert_eq!(wrap(&pieces, "  ", 30, &mut chars).unwrap(), ["frame 7", "t 0.23 s", "UPDATE"]);
    }

    #[test]
    fn the_hud_status_fits_a_160_px_frame_and_keeps_one_line_on_a_wide_one() {
        let e = Ellipse2 { centre: Vector2::new(58.8, 47.6), shape: Matrix2::new(177.0, 0.0, 0.0, 137.0) };
        let mut r = result(BBox::from_centre(58.8, 47.6, 10.0, 8.0), e);
        r.index = 473;
        r.time_s = 15.77;
        r.status = TrackStatus::Uncertain;
        for (w, h) in [(160, 120), (1280, 720)] {
            let u = Overlay::unit(w, h);
            let (scale, tt) = (0.38 * u, (u * 0.9).round().max(1.0) as i32);
            let mut base = 0;
            let mut width = |t: &str| {
                Ok(imgproc::get_text_size(t, imgproc::FONT_HERSHEY_SIMPLEX, scale, tt, &mut base).cv("test")?.width)
            };
            let room = w - (8.0 * u) as i32;
            let lines = hud_lines(&r, room, &mut width).unwrap();
            for (l, _) in &lines {
                assert!(width(l).unwrap() <= room, "{w}x{h}: {l:?} is wider than {room} px");
            }
            let status: Vec<&str> = lines.iter().filter(|l| l.1).map(|l| l.0.as_str()).collect();
            assert!(status.iter().any(|l| l.contains("UNCERTAIN")), "{status:?}");
            assert!(status.iter().any(|l| l.contains("(no bound claimed)")), "{status:?}");
            if w == 1280 {
                assert_eq!(status, ["frame 474  t 15.77 s  UNCERTAIN  (no bound claimed)"]);
            } else {
                assert!(status.len() > 1, "{status:?}");
            }
        }
    }

    /// An unverified detection's findings get a line of their own below the status; a verified
    /// one adds nothing, unless the claim is withheld (then how far it is from resuming); none
    /// judged adds nothing.
    #[test]
    fn the_hud_says_why_a_detection_was_not_verified() {
        use crate::track::result::PremiseReport;
        let e = Ellipse2 { centre: Vector2::new(100.0, 100.0), shape: Matrix2::new(25.0, 0.0, 0.0, 16.0) };
        let mut r = result(BBox::from_centre(100.0, 100.0, 20.0, 10.0), e);
        let mut chars = |t: &str| Ok(7 * t.chars().count() as i32);
        let plain = hud_lines(&r, 600, &mut chars).unwrap();
        r.premise = Some(PremiseReport::default());
        assert_eq!(hud_lines(&r, 600, &mut chars).unwrap(), plain, "verified: nothing to say");
        let findings = vec![PremiseFinding::Weak, PremiseFinding::Colour];
        r.premise = Some(PremiseReport { findings, ..Default::default() });
        let lines = hud_lines(&r, 600, &mut chars).unwrap();
        assert_eq!(lines.len(), plain.len() + 1);
        assert_eq!(lines[1], ("not verified: weak+colour".to_string(), false), "{lines:?}");
        // Motion beside a detection used as verified withholds only the claim, and says so.
        r.premise = Some(PremiseReport { findings: vec![PremiseFinding::Motion], ..Default::default() });
        let lines = hud_lines(&r, 600, &mut chars).unwrap();
        assert_eq!(lines[1], ("claim withheld: motion beside it".to_string(), false), "{lines:?}");
        r.premise =
            Some(PremiseReport { findings: vec![PremiseFinding::Weak, PremiseFinding::Motion], ..Default::default() });
        let lines = hud_lines(&r, 600, &mut chars).unwrap();
        assert_eq!(lines[1], ("not verified: weak+motion".to_string(), false), "{lines:?}");
        // Verified while the claim is withheld: how far it is from being claimed again.
        r.premise = Some(PremiseReport { withheld: Some((1, 2)), ..Default::default() });
        let lines = hud_lines(&r, 600, &mut chars).unwrap();
        assert_eq!(lines.len(), plain.len() + 1);
        assert_eq!(lines[1], ("verified 1 of 2 in a row to claim".to_string(), false), "{lines:?}");
        // A camera motion the fine stage did not measure says so, on a line of its own.
        r.premise = Some(PremiseReport::default());
        for (stage, line) in [
            (MotionStage::Coarse, "camera motion: coarse stage only"),
            (MotionStage::Held, "camera motion: not measured"),
        ] {
            r.camera.stage = stage;
            let lines = hud_lines(&r, 600, &mut chars).unwrap();
            assert_eq!(lines.len(), plain.len() + 1);
            assert_eq!(lines[1], (line.to_string(), false), "{lines:?}");
        }
    }

    /// The HUD's panel dims the frame top left, unless the target is there: then bottom left,
    /// above the key's strip.
    #[test]
    fn the_hud_moves_to_the_bottom_when_it_would_cover_the_target() {
        let (w, h) = (160, 120);
        let grey = |img: &Mat, x: i32, y: i32| img.at_2d::<Vec3b>(y, x).unwrap()[1];
        let above_key = h - legend_height(1.0).unwrap() - 2;
        for (top, bottom_dimmed) in [(90.0, false), (20.0, true)] {
            let mut img = Mat::new_rows_cols_with_default(h, w, CV_8UC3, Scalar::all(100.0)).unwrap();
            let b = BBox::from_centre(30.0, top, 10.0, 8.0);
            let e = Ellipse2 { centre: Vector2::new(30.0, top), shape: Matrix2::new(9.0, 0.0, 0.0, 9.0) };
            let mut r = result(b, e);
            (r.frame_width, r.frame_height) = (w, h);
            Overlay::new(OverlayConfig::default()).draw(&mut img, &r).unwrap();
            let (corner, low) = (grey(&img, 1, 1), grey(&img, 1, above_key));
            if bottom_dimmed {
                assert!(corner == 100 && low < 100, "target at the top: corner {corner}, bottom {low}");
            } else {
                assert!(corner < 100 && low == 100, "target low: corner {corner}, bottom {low}");
            }
        }
    }
}
