//! The anchor's poses (DESIGN.md §4, "the premise"): the first frame's target turned in the
//! image plane. Seen from above (a drone, a rotating camera) a car that turns, or a camera that
//! rolls, changes the grey template's match more than anything else: after a quarter turn the
//! first frame's template no longer vouches for the car at any scale. Turning the first frame's
//! pixels keeps the anchor's property — it never learns appearance — while letting it follow
//! one geometric parameter, as it already follows the tracked size.
//!
//! The first frame's patch is kept with context (a square of the box's diagonal, so every
//! rotation of the box lies inside it); pose k is that patch turned by k × `step` degrees and
//! cropped around the turned box, at the box's area (so the scale means the same at every
//! pose; see [`turned_size`]). Pose 0 is the anchor's own template.

use crate::config::DetectorConfig;
use crate::error::{CvContext, Result};
use crate::geometry::BBox;
use crate::track::result::Gate;
use crate::vision::area::AreaResizer;
use crate::vision::detect::appearance::LOCATE_MAX_SIDE_PX;
use crate::vision::detect::Appearance;
use crate::vision::ncc::Ncc;
use nalgebra::Vector2;
use opencv::core::{self, Mat, Point2f, Rect, Scalar, Size, CV_32F};
use opencv::imgproc;
use opencv::prelude::*;
use std::collections::hash_map::{Entry, HashMap};

/// A neighbouring pose replaces the anchor's when its NCC at a verified detection is higher by
/// more than this (the poses' scores are noisy to about this degree).
const TURN_MARGIN: f64 = 0.02;
/// A target whose box's short side is below this (px) is matched in the anchor's pose only: a
/// template that small holds too little structure to tell its turn, and turned it matches any
/// vehicle of about its size.
const MIN_TURN_SIDE_PX: f64 = 16.0;
/// The smallest template side in the coarse search, px.
const MIN_SEARCH_TEMPLATE_PX: i32 = 4;
/// How far around a verified detection the poses are compared, in box sides.
const TURN_SEARCH: f64 = 0.25;
/// The most shrunk templates kept for the coarse search (a few sizes of every pose).
const MAX_SCALED_TEMPLATES: usize = 512;
/// The long side of the template in the coarse look of [`AnchorPoses::search`], px.
const SEARCH_SIDE_PX: f64 = 16.0;

/// The anchor's pose: which of the [`Poses`] it is, kept in step with the target's turning.
pub struct AnchorPoses {
    poses: Poses,
    /// The anchor's pose (index into `poses`).
    current: usize,
    /// Matches the other poses (never learns).
    probe: Appearance,
    /// Verified frames between looks at the neighbouring poses (0: never).
    every: u32,
    frames: u64,
    /// The coarse search's buffers (reused).
    small: Mat,
    /// The shrunk search windows of the current [`AnchorPoses::search`] (f32), by window and
    /// shrunk size: its look at the best pose's neighbours reuses the best scale's window.
    windows: Vec<(Rect, Size, Mat)>,
    /// Each pose's template shrunk to the coarse search's sizes, by pose and size (the poses
    /// never change once seeded; the tracked size, and so these sizes, change slowly).
    scaled: HashMap<(usize, i32, i32), Mat>,
    result: Mat,
    result_b: Mat,
    /// Matches the templates on a window of `windows`, and which one it holds.
    ncc: Ncc,
    ncc_window: Option<usize>,
    area: AreaResizer,
}

/// The best pose the search found: centre and box in image px, its NCC, the pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Found {
    pub centre: Vector2<f64>,
    pub size: (f64, f64),
    pub score: f64,
    pub pose: usize,
}

impl AnchorPoses {
    /// Poses every `step_deg` degrees (0: the anchor never turns), the neighbours looked at every
    /// `every` verified frames; `cfg` is the anchor's template configuration.
    pub fn new(cfg: &DetectorConfig, step_deg: f64, every: u32) -> Self {
        Self {
            poses: Poses::new(step_deg),
            current: 0,
            probe: Appearance::new(DetectorConfig { template_update_rate: 0.0, ..cfg.clone() }),
            every,
            frames: 0,
            small: Mat::default(),
            windows: Vec::new(),
            scaled: HashMap::new(),
            result: Mat::default(),
            result_b: Mat::default(),
            ncc: Ncc::default(),
            ncc_window: None,
            area: AreaResizer::default(),
        }
    }

    /// The anchor was seeded on `b` (the first frame): its poses are built from the same box.
    pub fn seed(&mut self, grey: &Mat, b: &BBox, anchor: &Appearance) -> Result<()> {
        self.current = 0;
        self.frames = 0;
        self.scaled.clear();
        self.poses.seed(grey, b, anchor.template_mat())
    }

    /// The anchor's pose, degrees.
    pub fn angle_deg(&self) -> f64 {
        self.poses.angle_deg(self.current)
    }

    /// Turns `anchor` to pose k (its scale kept).
    pub fn turn(&mut self, anchor: &mut Appearance, k: usize) {
        if k < self.poses.len() && k != self.current {
            anchor.set_template(self.poses.template(k).clone());
            self.current = k;
        }
    }

    /// The best NCC of pose k at `size` in `gate` (its long side shrunk to `side` px).
    fn probe(
        &mut self,
        grey: &Mat,
        gate: &Gate,
        k: usize,
        size: (f64, f64),
        side: f64,
    ) -> Result<Option<(Vector2<f64>, f64)>> {
        self.probe.set_template(self.poses.template(k).clone());
        self.probe.follow_size(size);
        self.probe.locate_shrunk(grey, gate, side)
    }

    /// The best of `poses` at size `s` with its centre in `window`, on the window shrunk so the
    /// template's long side is `SEARCH_SIDE_PX`: its NCC, pose and centre (image px).
    fn coarse(
        &mut self,
        grey: &Mat,
        window: &Gate,
        s: (f64, f64),
        poses: &[usize],
    ) -> Result<Option<(f64, usize, Vector2<f64>)>> {
        let f = (SEARCH_SIDE_PX / s.0.max(s.1).max(1.0)).min(1.0);
        let reach =
            BBox::from_centre(window.centre.x, window.centre.y, 2.0 * window.half.x + s.0, 2.0 * window.half.y + s.1);
        let Some(r) = crate::vision::pixel_rect(&reach, grey.cols(), grey.rows()) else { return Ok(None) };
        let (x0, y0, x1, y1) = (r.x, r.y, r.x + r.width, r.y + r.height);
        if x1 - x0 < s.0 as i32 || y1 - y0 < s.1 as i32 {
            return Ok(None);
        }
        let shrunk = Size::new((((x1 - x0) as f64) * f).round() as i32, (((y1 - y0) as f64) * f).round() as i32);
        let i = match self.windows.iter().position(|(wr, ws, _)| *wr == r && *ws == shrunk) {
            Some(i) => i,
            None => {
                let roi = Mat::roi(grey, r).cv("poses: search window")?;
                // As imgproc::resize(…, INTER_AREA), bit for bit.
                self.area.resize(&roi, &mut self.small, shrunk)?;
                let mut small_f = Mat::default();
                self.small.convert_to(&mut small_f, CV_32F, 1.0, 0.0).cv("poses: search window")?;
                self.windows.push((r, shrunk, small_f));
                self.windows.len() - 1
            }
        };
        if self.ncc_window != Some(i) {
            self.ncc.set_image(&self.windows[i].2)?;
            self.ncc_window = Some(i);
        }
        // The poses' templates at this size (shrunk once, kept), matched two at a time.
        if self.scaled.len() + poses.len() > MAX_SCALED_TEMPLATES {
            self.scaled.clear();
        }
        let mut looks = Vec::with_capacity(poses.len());
        for &k in poses {
            let t = self.poses.template(k);
            let a = (s.0 * s.1 / (t.cols() * t.rows()) as f64).sqrt() * f;
            let tw = ((t.cols() as f64 * a).round() as i32).max(MIN_SEARCH_TEMPLATE_PX);
            let th = ((t.rows() as f64 * a).round() as i32).max(MIN_SEARCH_TEMPLATE_PX);
            if tw > shrunk.width || th > shrunk.height {
                continue;
            }
            if let Entry::Vacant(e) = self.scaled.entry((k, tw, th)) {
                let mut m = Mat::default();
                imgproc::resize(t, &mut m, Size::new(tw, th), 0.0, 0.0, imgproc::INTER_AREA).cv("poses: scaling")?;
                e.insert(m);
            }
            looks.push((k, tw, th));
        }
        let mut best: Option<(f64, usize, Vector2<f64>)> = None;
        for pair in looks.chunks(2) {
            let other = pair.get(1).map(|key| (&self.scaled[key], &mut self.result_b));
            self.ncc.match_two(&self.scaled[&pair[0]], &mut self.result, other)?;
            for (&(k, tw, th), result) in pair.iter().zip([&self.result, &self.result_b]) {
                let mut score = 0.0;
                let mut loc = opencv::core::Point::default();
                core::min_max_loc(result, None, Some(&mut score), None, Some(&mut loc), &core::no_array())
                    .cv("poses: peak")?;
                if score.is_finite() && best.is_none_or(|b| score > b.0) {
                    let c = Vector2::new(
                        x0 as f64 + (loc.x as f64 + tw as f64 / 2.0) / f,
                        y0 as f64 + (loc.y as f64 + th as f64 / 2.0) / f,
                    );
                    best = Some((score, k, c));
                }
            }
        }
        Ok(best)
    }

    /// A verified detection at `centre` with the tracked `size`: every `every` such frames, the
    /// anchor turns to a neighbouring pose that matches there clearly better (by `TURN_MARGIN`).
    pub fn follow(
        &mut self,
        anchor: &mut Appearance,
        grey: &Mat,
        centre: Vector2<f64>,
        size: (f64, f64),
    ) -> Result<()> {
        if self.poses.len() <= 1 || self.every == 0 || size.0.min(size.1) < MIN_TURN_SIDE_PX {
            return Ok(());
        }
        self.frames += 1;
        if !self.frames.is_multiple_of(self.every as u64) {
            return Ok(());
        }
        // Each pose's best match near the detection (a turned template's peak may sit a few
        // px from the turning detector's centre).
        let gate = Gate { centre, half: Vector2::new(size.0, size.1) * TURN_SEARCH };
        let Some((_, here)) = anchor.locate(grey, &gate)? else { return Ok(()) };
        let mut best = (here + TURN_MARGIN, self.current);
        for k in self.poses.neighbours(self.current) {
            if let Some((_, s)) = self.probe(grey, &gate, k, size, LOCATE_MAX_SIDE_PX)? {
                if s > best.0 {
                    best = (s, k);
                }
            }
        }
        self.turn(anchor, best.1);
        Ok(())
    }

    /// Every pose at each of `scales` × `size` with its centre in `window`, coarse to fine
    /// (each look with the window shrunk once so the template's long side is `SEARCH_SIDE_PX`):
    /// every other pose at each scale, then the best one's two neighbouring poses at its scale,
    /// then the best pose and scale at full detail around its peak. The coarse looks at one
    /// scale share the shrunk window's spectrum ([`Ncc`]): two poses per pair of transforms.
    pub fn search(&mut self, grey: &Mat, window: &Gate, size: (f64, f64), scales: &[f64]) -> Result<Option<Found>> {
        let n = self.poses.len();
        let turns = size.0.min(size.1) >= MIN_TURN_SIDE_PX && n > 1;
        let first: Vec<usize> = if turns { (0..n).step_by(2).collect() } else { vec![self.current] };
        self.windows.clear();
        self.ncc_window = None;
        let mut best: Option<(f64, usize, f64, Vector2<f64>)> = None;
        for &rel in scales {
            if let Some((score, k, c)) = self.coarse(grey, window, (size.0 * rel, size.1 * rel), &first)? {
                if best.is_none_or(|b| score > b.0) {
                    best = Some((score, k, rel, c));
                }
            }
        }
        if let (true, Some((score0, k0, rel, _))) = (turns, best) {
            let s = (size.0 * rel, size.1 * rel);
            if let Some((score, k, c)) = self.coarse(grey, window, s, &self.poses.neighbours(k0))? {
                if score > score0 {
                    best = Some((score, k, rel, c));
                }
            }
        }
        let Some((_, k, rel, c)) = best else { return Ok(None) };
        let s = (size.0 * rel, size.1 * rel);
        // The coarse peak is good to about one shrunk pixel.
        let px = (s.0.max(s.1) / SEARCH_SIDE_PX).max(1.0);
        let near = Gate { centre: c, half: Vector2::new(px, px) };
        Ok(self.probe(grey, &near, k, s, LOCATE_MAX_SIDE_PX)?.map(|(centre, score)| Found {
            centre,
            size: self.probe.box_size(),
            score,
            pose: k,
        }))
    }
}

#[derive(Default)]
pub struct Poses {
    /// The first frame's target turned by k × `step_deg` (f32 grey); empty until seeded.
    templates: Vec<Mat>,
    step_deg: f64,
}

impl Poses {
    /// Poses every `step_deg` degrees (0: pose 0 only, the anchor never turns).
    pub fn new(step_deg: f64) -> Self {
        Self { templates: Vec::new(), step_deg }
    }

    /// Number of poses (0 until seeded).
    pub fn len(&self) -> usize {
        self.templates.len()
    }

    pub fn is_empty(&self) -> bool {
        self.templates.is_empty()
    }

    /// Pose k's template.
    pub fn template(&self, k: usize) -> &Mat {
        &self.templates[k % self.templates.len()]
    }

    /// Pose k's angle, degrees (counter-clockwise in the image).
    pub fn angle_deg(&self, k: usize) -> f64 {
        k as f64 * self.step_deg
    }

    /// The poses one step either side of k (none when there is only one).
    pub fn neighbours(&self, k: usize) -> Vec<usize> {
        let n = self.templates.len();
        match n {
            0 | 1 => Vec::new(),
            2 => vec![(k + 1) % n],
            _ => vec![(k + n - 1) % n, (k + 1) % n],
        }
    }

    /// Builds the poses from the first frame's box `b` in `grey`; `anchor` is the anchor's
    /// template (pose 0), extracted from the same box.
    pub fn seed(&mut self, grey: &Mat, b: &BBox, anchor: &Mat) -> Result<()> {
        self.templates.clear();
        self.templates.push(anchor.clone());
        let n = if self.step_deg > 0.0 { (360.0 / self.step_deg).round() as usize } else { 1 };
        if n <= 1 {
            return Ok(());
        }
        let (w, h) = (anchor.cols(), anchor.rows());
        // At least the box's diagonal, each side of the box's own parity: the context's pixels
        // then lie on the anchor's (no half-pixel resampling), and so do a quarter turn's when
        // the box's sides have one parity.
        let diagonal = ((w as f64).hypot(h as f64).ceil() as i32) + 2;
        let (sw, sh) = (diagonal + (diagonal - w).rem_euclid(2), diagonal + (diagonal - h).rem_euclid(2));
        let (cx, cy) = b.centre();
        let mut context = Mat::default();
        imgproc::get_rect_sub_pix(
            grey,
            Size::new(sw, sh),
            Point2f::new((cx - 0.5) as f32, (cy - 0.5) as f32),
            &mut context,
            CV_32F,
        )
        .cv("poses: the first frame's context")?;
        // The context's centre, in its pixel-index coordinates, is the box's centre.
        let c = Point2f::new((sw - 1) as f32 / 2.0, (sh - 1) as f32 / 2.0);
        let mut turned = Mat::default();
        for k in 1..n {
            let deg = self.angle_deg(k);
            let r = imgproc::get_rotation_matrix_2d(c, deg, 1.0).cv("poses: rotation")?;
            imgproc::warp_affine(
                &context,
                &mut turned,
                &r,
                Size::new(sw, sh),
                imgproc::INTER_LINEAR,
                core::BORDER_REPLICATE,
                Scalar::default(),
            )
            .cv("poses: turning")?;
            let (tw, th) = turned_size(w, h, deg);
            let mut crop = Mat::default();
            imgproc::get_rect_sub_pix(&turned, Size::new(tw, th), c, &mut crop, CV_32F).cv("poses: cropping")?;
            self.templates.push(crop);
        }
        Ok(())
    }
}

/// The crop of a `w`×`h` box turned by `deg`: the turned box's bounding box shrunk to the box's
/// area — (w, h) at 0°, (h, w) at 90°, a square of the same area at 45° — so it holds the turned
/// target (a car turned 45° is cut off by a crop of the box's own shape) and every pose has one
/// area (the scale means the same at all of them).
fn turned_size(w: i32, h: i32, deg: f64) -> (i32, i32) {
    let t = deg.to_radians();
    let (c, s) = (t.cos().abs(), t.sin().abs());
    let (w, h) = (w as f64, h as f64);
    let (bw, bh) = (w * c + h * s, w * s + h * c);
    let k = (w * h / (bw * bh)).sqrt();
    (((bw * k).round() as i32).max(1), ((bh * k).round() as i32).max(1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Affine2;
    use crate::vision::detect::{DetectInput, Detector};

    use opencv::core::CV_8UC1;

    /// A 200×160 grey frame with a car-like 20×36 box centred at (60, 70): a bright body, a dark
    /// windscreen across its upper third, a light patch at its lower right (so no turn of it
    /// looks like another), on a dark road.
    fn car_frame() -> Mat {
        let mut m = Mat::new_rows_cols_with_default(160, 200, CV_8UC1, Scalar::all(50.0)).unwrap();
        let fill = |m: &mut Mat, r: Rect, v: f64| {
            imgproc::rectangle(m, r, Scalar::all(v), -1, imgproc::LINE_8, 0).unwrap();
        };
        fill(&mut m, Rect::new(50, 52, 20, 36), 190.0);
        fill(&mut m, Rect::new(52, 58, 16, 8), 80.0);
        fill(&mut m, Rect::new(62, 80, 6, 6), 250.0);
        m
    }

    /// `m` turned by `deg` about (60, 70) and moved so that point lands on `to` (pixel centres:
    /// index = continuous − ½).
    fn turned_frame(m: &Mat, deg: f64, to: (f64, f64)) -> Mat {
        let mut r = imgproc::get_rotation_matrix_2d(Point2f::new(59.5, 69.5), deg, 1.0).unwrap();
        *r.at_2d_mut::<f64>(0, 2).unwrap() += to.0 - 60.0;
        *r.at_2d_mut::<f64>(1, 2).unwrap() += to.1 - 70.0;
        let mut out = Mat::default();
        imgproc::warp_affine(
            m,
            &mut out,
            &r,
            m.size().unwrap(),
            imgproc::INTER_LINEAR,
            core::BORDER_REPLICATE,
            Scalar::default(),
        )
        .unwrap();
        out
    }

    /// The first frame's car, turned 60° and moved: the poses' search finds it at pose 4 (4 ×
    /// 15°) where it was put, scoring near 1; the anchor in its first pose alone does not reach
    /// the re-acquisition bar there. A turn too small to tell (under `MIN_TURN_SIDE_PX`) is not
    /// searched.
    #[test]
    fn the_search_finds_a_turned_car_in_its_pose() {
        let first = car_frame();
        let cfg = DetectorConfig::default();
        let input =
            DetectInput { bgr: &first, grey: &first, image_from_prev: Affine2::identity(), roll_from_prev: 0.0 };
        let b = BBox::from_centre(60.0, 70.0, 20.0, 36.0);
        let mut anchor = Appearance::new(cfg.clone());
        anchor.seed(&input, &b).unwrap();
        let later = turned_frame(&first, 60.0, (120.0, 80.0));
        let window = Gate { centre: Vector2::new(115.0, 84.0), half: Vector2::new(25.0, 30.0) };
        let mut poses = AnchorPoses::new(&cfg, 15.0, 1);
        poses.seed(&first, &b, &anchor).unwrap();
        let found = poses.search(&later, &window, (20.0, 36.0), &[0.9, 1.0, 1.1]).unwrap().unwrap();
        assert_eq!(found.pose, 4, "{found:?}");
        assert!((found.centre - Vector2::new(120.0, 80.0)).norm() < 1.0, "{found:?}");
        assert!(found.score > 0.95, "{found:?}");
        let mut upright = AnchorPoses::new(&cfg, 0.0, 1);
        upright.seed(&first, &b, &anchor).unwrap();
        let only = upright.search(&later, &window, (20.0, 36.0), &[0.9, 1.0, 1.1]).unwrap().unwrap();
        assert_eq!(only.pose, 0);
        assert!(only.score < cfg.reacquire_min_score, "{only:?}");
        // Turned to the pose found, the anchor itself vouches for the car there.
        poses.turn(&mut anchor, found.pose);
        anchor.follow_size(found.size);
        let near = Gate { centre: found.centre, half: Vector2::new(2.0, 2.0) };
        let (c, score) = anchor.locate(&later, &near).unwrap().unwrap();
        assert!((c - Vector2::new(120.0, 80.0)).norm() < 1.0 && score > 0.95, "{c:?} {score}");
        assert!((poses.angle_deg() - 60.0).abs() < 1e-9);
        // Shrunk to 12×22 (a short side under 16 px), only the anchor's pose is searched.
        let small = poses.search(&later, &window, (12.0, 21.6), &[1.0]).unwrap().unwrap();
        assert_eq!(small.pose, 4, "the current pose only");
    }

    /// Every verified frame (`every` = 1) the anchor looks one step either way: following a car
    /// that turns 10° a frame, its pose keeps within a step of the car's.
    #[test]
    fn the_anchor_follows_a_turning_car() {
        let first = car_frame();
        let cfg = DetectorConfig::default();
        let input =
            DetectInput { bgr: &first, grey: &first, image_from_prev: Affine2::identity(), roll_from_prev: 0.0 };
        let b = BBox::from_centre(60.0, 70.0, 20.0, 36.0);
        let mut anchor = Appearance::new(cfg.clone());
        anchor.seed(&input, &b).unwrap();
        let mut poses = AnchorPoses::new(&cfg, 15.0, 1);
        poses.seed(&first, &b, &anchor).unwrap();
        for k in 1..=12 {
            let deg = 10.0 * k as f64;
            let f = turned_frame(&first, deg, (100.0, 80.0));
            poses.follow(&mut anchor, &f, Vector2::new(100.0, 80.0), (20.0, 36.0)).unwrap();
            assert!((poses.angle_deg() - deg).abs() <= 15.0, "car at {deg}°, anchor at {}°", poses.angle_deg());
        }
        assert!((poses.angle_deg() - 120.0).abs() < 1e-9, "ends in the car's pose");
    }

    /// An L of bright pixels on black, seeded with 90° steps: pose 1 (90° counter-clockwise)
    /// has the box's sides swapped and equals the original template turned by hand.
    #[test]
    fn a_quarter_turn_swaps_the_sides_and_turns_the_pixels() {
        let mut grey = Mat::new_rows_cols_with_default(60, 80, CV_8UC1, Scalar::all(0.0)).unwrap();
        // A 12×8 box at (30, 20): a bar along its top row and down its left column.
        imgproc::rectangle(&mut grey, Rect::new(30, 20, 12, 2), Scalar::all(200.0), -1, imgproc::LINE_8, 0).unwrap();
        imgproc::rectangle(&mut grey, Rect::new(30, 20, 2, 8), Scalar::all(200.0), -1, imgproc::LINE_8, 0).unwrap();
        let b = BBox::new(30.0, 20.0, 12.0, 8.0);
        let mut anchor = Mat::default();
        imgproc::get_rect_sub_pix(&grey, Size::new(12, 8), Point2f::new(35.5, 23.5), &mut anchor, CV_32F).unwrap();
        let mut p = Poses::new(90.0);
        p.seed(&grey, &b, &anchor).unwrap();
        assert_eq!(p.len(), 4);
        assert_eq!(p.neighbours(0), vec![3, 1]);
        let q = p.template(1);
        assert_eq!((q.cols(), q.rows()), (8, 12), "sides swapped");
        // Counter-clockwise by 90° (y down): template (x, y) goes to (y, w − 1 − x).
        let mut worst: f32 = 0.0;
        for y in 0..8 {
            for x in 0..12 {
                let a = *anchor.at_2d::<f32>(y, x).unwrap();
                let t = *q.at_2d::<f32>(11 - x, y).unwrap();
                worst = worst.max((a - t).abs());
            }
        }
        assert!(worst < 1.0, "largest difference {worst}");
        let half = p.template(2);
        assert_eq!((half.cols(), half.rows()), (12, 8));
        assert!((*half.at_2d::<f32>(7, 11).unwrap() - 200.0).abs() < 1.0, "a half turn puts the corner opposite");
        assert_eq!(Poses::new(0.0).neighbours(0), Vec::<usize>::new());
        // A 40×10 box turned 45°: its bounding box 35.36 square, shrunk to 400 px²: 20×20.
        assert_eq!(turned_size(40, 10, 45.0), (20, 20));
        assert_eq!(turned_size(40, 10, 90.0), (10, 40));
        assert_eq!(turned_size(40, 10, 180.0), (40, 10));
    }
}
