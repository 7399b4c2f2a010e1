//! The long-term appearance memory behind the premise check (DESIGN.md §4, "the premise"): the
//! first frame's template (the *anchor*: never learns, follows only the tracked size) and a
//! template that learns only from verified frames. When the detector is itself a template
//! matcher (`appearance_model = "ncc"`), its template is the learning one, and only the anchor
//! gives a second opinion.

use crate::config::{Config, DetectorConfig, TrackingConfig};
use crate::error::Result;
use crate::geometry::BBox;
use crate::track::premise::{self, Evidence, ExtentEvidence};
use crate::track::result::{AnchorMatch, Detection, Gate, TrackStatus};
use crate::vision::colour::ColourModel;
use crate::vision::detect::{Appearance, DetectInput, Detector};
use crate::vision::extent::ExtentModel;
use crate::vision::pose::{AnchorPoses, Found};
use nalgebra::Vector2;

/// The extent counts only when the target's colours fill at least this margin of
/// it on average and the ring just outside holds at most this share of that.
const EXTENT_MIN_FILL: f64 = 0.3;
const EXTENT_MAX_LEAK: f64 = 0.5;
/// Its sides may differ from the extent located the frame before by this factor (from the
/// tracked box's, the first time): an extent that jumps in size is not one thing seen twice.
const EXTENT_STEP: f64 = 1.25;
const EXTENT_FIRST: f64 = 1.5;
/// Disputed detections kept until the memory learns (a frame judges one, or a few while
/// `uncertain`; the latest last).
const DISPUTED_KEPT: usize = 8;
/// A restart's rival check looks at this many places at most (best first) for one with colours
/// the target could have; past them, the next place is a rival whatever its colours.
const RIVAL_PLACES: usize = 8;

pub struct Memory {
    own: Appearance,
    anchor: Appearance,
    /// The first frame's colours (never learns).
    colour: ColourModel,
    /// The first frame's object colours against the surround's: the target's extent.
    extent: ExtentModel,
    /// Whether the extent is looked at (`tracking.extent_check`).
    use_extent: bool,
    /// The extent located at the previous evidence (clear or not); none after a (re)start.
    last_extent: Option<BBox>,
    /// The anchor turned in the image plane (its pose follows a turning target).
    poses: AnchorPoses,
    reacquire_min_score: f64,
    /// The premise's settings: the memory's search (`verify_search_sigmas`), the colour bar of
    /// a re-acquisition (`verify_max_colour_distance`), the anchor's dispute
    /// ([`premise::anchor_disputes`]).
    tracking: TrackingConfig,
    /// The detections the anchor disputed since the memory last learned, each with where the
    /// learning template's own peak was around it: the template learns there, not at the
    /// detection.
    disputed: Vec<(Vector2<f64>, Vector2<f64>)>,
}

impl Memory {
    /// The memory for `cfg`'s detector, with the premise's settings from `cfg.tracking`.
    pub fn new(cfg: &Config) -> Self {
        let (d, t) = (&cfg.detector, &cfg.tracking);
        Self {
            own: Appearance::new(d.clone()),
            anchor: Appearance::new(DetectorConfig { template_update_rate: 0.0, ..d.clone() }),
            colour: ColourModel::default(),
            extent: ExtentModel::default(),
            use_extent: t.extent_check,
            last_extent: None,
            poses: AnchorPoses::new(d, t.anchor_turn_step_deg, t.anchor_turn_every),
            reacquire_min_score: d.reacquire_min_score,
            tracking: t.clone(),
            disputed: Vec::new(),
        }
    }

    /// The learning template: the detector's own when it is a template matcher.
    fn template<'a>(&'a mut self, detector: &'a mut dyn Detector) -> &'a mut Appearance {
        learning(&mut self.own, detector)
    }

    /// True once the memory holds a template of the target.
    pub fn is_seeded(&mut self, detector: &mut dyn Detector) -> bool {
        self.template(detector).is_seeded()
    }

    /// The track (re)starts on `b`: the learning template starts again from it; the anchor is
    /// the target as first given, which a reset (on verified evidence) keeps.
    pub fn start(
        &mut self,
        detector: &mut dyn Detector,
        input: &DetectInput<'_>,
        b: &BBox,
        status: TrackStatus,
        box_size: (f64, f64),
    ) -> Result<()> {
        self.disputed.clear();
        if detector.template().is_none() {
            self.own.seed(input, b)?;
        }
        if status == TrackStatus::Init || !self.colour.is_seeded() {
            self.colour.seed(input.bgr, b)?;
            self.extent.seed(input.bgr, b)?;
        }
        self.last_extent = None;
        if status == TrackStatus::Init || !self.anchor.is_seeded() {
            self.anchor.seed(input, b)?;
            self.poses.seed(input.grey, b, &self.anchor)
        } else {
            let (cx, cy) = b.centre();
            self.anchor.follow(input, Vector2::new(cx, cy), box_size)
        }
    }

    /// What the memory sees around a detection: the best of the anchor and (unless it is the
    /// detector itself) the learning template, searched `verify_search_sigmas`·σ around its centre,
    /// and the first frame's colours against the detection's box.
    pub fn evidence(
        &mut self,
        detector: &mut dyn Detector,
        input: &DetectInput<'_>,
        d: &Detection,
        sigma: Vector2<f64>,
        box_size: (f64, f64),
    ) -> Result<Option<Evidence>> {
        let gate = Gate { centre: d.centre, half: sigma * self.tracking.verify_search_sigmas };
        let look = |m: &mut Appearance| -> Result<Option<Evidence>> {
            Ok(m.locate(input.grey, &gate)?.and_then(|(c, score)| {
                m.score_at(d.centre).map(|at| Evidence {
                    score,
                    score_at_detection: at,
                    offset: c - d.centre,
                    colour_distance: None,
                    colour_beside: None,
                    extent: None,
                    anchor_dispute: None,
                    anchor: None,
                    motion: None,
                })
            }))
        };
        let anchor = look(&mut self.anchor)?;
        let mut best = anchor;
        let mut anchor_dispute = None;
        if detector.template().is_none() {
            if let Some(m) = look(&mut self.own)? {
                if best.map(|b| m.score_at_detection > b.score_at_detection).unwrap_or(true) {
                    best = Some(m);
                    // The learning template vouches: the anchor may still dispute.
                    anchor_dispute =
                        anchor.filter(|a| premise::anchor_disputes(&self.tracking, a, sigma)).map(|a| a.offset);
                    if anchor_dispute.is_some() {
                        if self.disputed.len() == DISPUTED_KEPT {
                            self.disputed.remove(0);
                        }
                        self.disputed.push((d.centre, d.centre + m.offset));
                    }
                }
            }
        }
        let colour = self.colour.distance(input.bgr, &d.bbox)?;
        let colour_beside =
            if self.tracking.colour_beside_margin < 1.0 && !premise::colour_agrees(&self.tracking, colour) {
                self.colour.beside_margin(input.bgr, &d.bbox)?
            } else {
                None
            };
        let extent = if self.use_extent { self.extent(input, d, box_size)? } else { None };
        let anchor =
            anchor.map(|a| AnchorMatch { score: a.score, score_at_detection: a.score_at_detection, offset: a.offset });
        Ok(best.map(|e| Evidence { colour_distance: colour, colour_beside, extent, anchor_dispute, anchor, ..e }))
    }

    /// The learning template's own strong match in the gate, as a candidate beside the
    /// detector's (which may be what drifted), when its box has the first frame's colours (the
    /// bar of every re-acquisition: a grey template alone matches whatever has the target's
    /// shading). None when the detector is the template. The gate is often several boxes wide
    /// (the set's, grown while unverified), so it is looked at coarse to fine
    /// ([`Appearance::locate_coarse_first`]): a strong match ranks among the coarse map's best
    /// few peaks and is found where and as strong as a full look finds it.
    pub fn candidate(
        &mut self,
        detector: &mut dyn Detector,
        input: &DetectInput<'_>,
        gate: &Gate,
        box_size: (f64, f64),
    ) -> Result<Option<Detection>> {
        if detector.template().is_some() {
            return Ok(None);
        }
        let Some((centre, score)) = self.own.locate_coarse_first(input.grey, gate)? else { return Ok(None) };
        if score < self.reacquire_min_score {
            return Ok(None);
        }
        let (w, h) = box_size;
        let bbox = BBox::from_centre(centre.x, centre.y, w, h);
        if !self.has_first_colours(input, &bbox)? {
            return Ok(None);
        }
        Ok(Some(Detection { bbox, centre, score }))
    }

    /// Where the target's colours say its box is around `d`, when they are clear about it
    /// (the margins fill the box, little leaks into the ring outside it), the box holds `d`'s
    /// centre, and its sides are close to the previous frame's extent's (or the tracked size's).
    fn extent(
        &mut self,
        input: &DetectInput<'_>,
        d: &Detection,
        box_size: (f64, f64),
    ) -> Result<Option<ExtentEvidence>> {
        let Some(e) = self.extent.locate(input.bgr, &d.bbox)? else { return Ok(None) };
        let (cx, cy) = e.bbox.centre();
        let offset = Vector2::new(cx, cy) - d.centre;
        let contains = offset.x.abs() <= e.bbox.w / 2.0 && offset.y.abs() <= e.bbox.h / 2.0;
        let ((pw, ph), limit) = match self.last_extent {
            Some(b) => ((b.w, b.h), EXTENT_STEP),
            None => (box_size, EXTENT_FIRST),
        };
        let near = |a: f64, b: f64| a <= b * limit && b <= a * limit;
        let clear = e.fill >= EXTENT_MIN_FILL && e.leak <= EXTENT_MAX_LEAK * e.fill;
        self.last_extent = Some(e.bbox);
        if !(clear && contains && near(e.bbox.w, pw) && near(e.bbox.h, ph)) {
            return Ok(None);
        }
        Ok(Some(ExtentEvidence { offset, size: Vector2::new(e.bbox.w, e.bbox.h) }))
    }

    /// The anchor's rival: the anchor (the first frame's target, never learning) matched over
    /// `window`, its score at `d` and its best score a box or more away from `d` (a look-alike
    /// the restart could as well be taken for). `None` when the window holds no match. A
    /// restart asks [`Self::restart_rival`]; a re-acquisition asks this where the anchor
    /// recognises its find.
    pub fn rival(
        &mut self,
        input: &DetectInput<'_>,
        d: &Detection,
        window: &Gate,
        box_size: (f64, f64),
    ) -> Result<Option<(f64, f64)>> {
        if self.anchor.locate(input.grey, window)?.is_none() {
            return Ok(None);
        }
        let Some(at) = self.anchor.score_at(d.centre) else { return Ok(None) };
        // Only a place scoring within verify_margin of the detection makes it ambiguous, and only
        // one whose colours could be the target's: one past rival_max_colour_distance from the
        // first frame's (a white building beside an orange truck) is not where the target is.
        let floor = at - self.tracking.verify_margin;
        Ok(look_alike(&self.anchor, &mut self.colour, &self.tracking, input, d.centre, floor, box_size)?
            .map(|away| (at, away)))
    }

    /// A restart's rival, asked of the template that vouches for it. Where the anchor vouches
    /// for `d` itself (at least `verify_min_score` there) it is [`Self::rival`]. Where it does
    /// not (the target has turned or changed since the first frame: car16_2's car, which the
    /// anchor scores 0.0–0.15, while its best place elsewhere in the frame, background, scores
    /// 0.55–0.65), the anchor's map says nothing about `d`'s being unique, only about where else
    /// the first frame's target could be: a place it recognises as strongly as a re-acquisition
    /// needs (`detector.reacquire_min_score`) is still a rival. Otherwise the learning template,
    /// whose match vouched for `d`, is matched over `window`: a place a box or more away within
    /// `verify_margin` of its score at `d`, with colours the target could have, is the rival.
    pub fn restart_rival(
        &mut self,
        detector: &mut dyn Detector,
        input: &DetectInput<'_>,
        d: &Detection,
        window: &Gate,
        box_size: (f64, f64),
    ) -> Result<Option<(f64, f64)>> {
        let anchor = self.rival(input, d, window, box_size)?;
        let Some(at) = self.anchor.score_at(d.centre) else { return Ok(anchor) };
        if !self.tracking.restart_rival_vouching || at >= self.tracking.verify_min_score {
            return Ok(anchor);
        }
        let strong = self.reacquire_min_score;
        if let Some(away) =
            look_alike(&self.anchor, &mut self.colour, &self.tracking, input, d.centre, strong, box_size)?
                .filter(|&away| away >= strong)
        {
            return Ok(Some((at, away)));
        }
        let own = learning(&mut self.own, detector);
        if own.locate(input.grey, window)?.is_none() {
            return Ok(anchor);
        }
        let Some(own_at) = own.score_at(d.centre) else { return Ok(anchor) };
        let floor = own_at - self.tracking.verify_margin;
        Ok(look_alike(own, &mut self.colour, &self.tracking, input, d.centre, floor, box_size)?
            .map(|away| (own_at, away)))
    }

    /// True when `b` has the first frame's colours: their Bhattacharyya distance is at most
    /// `verify_max_colour_distance`, or unknown (as [`premise::colour_agrees`]). The bar of every
    /// re-acquisition.
    pub fn has_first_colours(&mut self, input: &DetectInput<'_>, b: &BBox) -> Result<bool> {
        Ok(premise::colour_agrees(&self.tracking, self.colour.distance(input.bgr, b)?))
    }

    /// A whole-frame search with the learning template (re-acquisition after a loss), at its
    /// own scales and at `tracking.reacquire_scales` × its size.
    pub fn search_frame(&mut self, detector: &mut dyn Detector, input: &DetectInput<'_>) -> Result<Vec<Detection>> {
        let more = self.tracking.reacquire_scales.clone();
        self.template(detector).search_whole(input, &more)
    }

    /// The last [`Self::search_frame`]'s best score a box or more away from `d`, one of its
    /// finds: the look-alike the learning template, which found `d`, could as well have taken.
    /// As for [`Self::rival`], a place scoring within `verify_margin` of `d` whose colours lie
    /// farther than `rival_max_colour_distance` from the first frame's is not one. `None` when
    /// it saw no other place.
    pub fn search_frame_rival(
        &mut self,
        detector: &mut dyn Detector,
        input: &DetectInput<'_>,
        d: &Detection,
    ) -> Result<Option<f64>> {
        let size = (d.bbox.w, d.bbox.h);
        let found = self.template(detector).found_away_from(d.centre, size);
        let floor = d.score - self.tracking.verify_margin;
        for place in found {
            if stands_as_rival(&mut self.colour, &self.tracking, input, place, floor, size)? {
                return Ok(Some(place.1));
            }
        }
        Ok(None)
    }

    /// A verified detection was learned by the detector: the learning template follows when the
    /// detector's appearance model learned, the anchor follows the size.
    pub fn accepted(
        &mut self,
        detector: &mut dyn Detector,
        input: &DetectInput<'_>,
        d: &Detection,
        box_size: (f64, f64),
    ) -> Result<()> {
        if detector.learned_appearance() {
            // At a detection the anchor disputed, the learning template learns at its own peak:
            // learnt at the detection, it would be taken along by a detector sliding off the
            // target, and vouch for it (premise::anchor_disputes). Not everywhere: a template
            // always aligned to itself drifts on a target that turns.
            let at = self.disputed.iter().find(|(c, _)| *c == d.centre).map_or(d.centre, |&(_, peak)| peak);
            self.own.follow(input, at, box_size)?;
        }
        self.disputed.clear();
        self.extent.follow(input.bgr, &BBox::from_centre(d.centre.x, d.centre.y, box_size.0, box_size.1))?;
        self.anchor.follow(input, d.centre, box_size)?;
        self.poses.follow(&mut self.anchor, input.grey, d.centre, box_size)
    }

    /// The anchor in every pose at `scales` × `box_size` in `window` (no track vouched for):
    /// its best match, for [`Self::adopt`] once it is found good enough.
    pub fn search_poses(
        &mut self,
        input: &DetectInput<'_>,
        window: &Gate,
        box_size: (f64, f64),
        scales: &[f64],
    ) -> Result<Option<Found>> {
        if !self.anchor.is_seeded() {
            return Ok(None);
        }
        self.poses.search(input.grey, window, box_size, scales)
    }

    /// Turns the anchor to what [`Self::search_poses`] found (pose and size), so it vouches
    /// for it; returns it as a detection.
    pub fn adopt(&mut self, found: &Found) -> Detection {
        self.poses.turn(&mut self.anchor, found.pose);
        self.anchor.follow_size(found.size);
        let b = BBox::from_centre(found.centre.x, found.centre.y, found.size.0, found.size.1);
        Detection { bbox: b, centre: found.centre, score: found.score }
    }

    /// The anchor's pose, degrees.
    pub fn anchor_angle_deg(&self) -> f64 {
        self.poses.angle_deg()
    }

    /// An unverified detection taught the detector: the memory only follows the size.
    pub fn unverified(&mut self, input: &DetectInput<'_>, d: &Detection, box_size: (f64, f64)) -> Result<()> {
        self.disputed.clear();
        self.own.follow_size(box_size);
        self.anchor.follow(input, d.centre, box_size)
    }
}

/// The learning template: the detector's own when it is a template matcher, else `own` (a
/// borrow of the memory's field alone, so its other fields stay free).
fn learning<'a>(own: &'a mut Appearance, detector: &'a mut dyn Detector) -> &'a mut Appearance {
    match detector.template() {
        Some(t) => t,
        None => own,
    }
}

/// The look-alike a rival check reports from `t`'s last match: the places a box (`size`) or more
/// away from `centre`, taken best first, each once, until one stands as a rival
/// ([`stands_as_rival`]: it scores below `floor`, the best left, or has colours the target could
/// have) or [`RIVAL_PLACES`] were looked at (the next one then, whatever its colours): its score.
/// None when the map holds no place that far away.
fn look_alike(
    t: &Appearance,
    colour: &mut ColourModel,
    tracking: &TrackingConfig,
    input: &DetectInput<'_>,
    centre: Vector2<f64>,
    floor: f64,
    size: (f64, f64),
) -> Result<Option<f64>> {
    let mut taken = Vec::new();
    while let Some((c, score)) = t.best_place_away_from(centre, size, &taken) {
        if taken.len() == RIVAL_PLACES || stands_as_rival(colour, tracking, input, (c, score), floor, size)? {
            return Ok(Some(score));
        }
        taken.push(c);
    }
    Ok(None)
}

/// Whether a look-alike, taken best first, is the one a rival check reports: it scores below
/// `floor` (the best left, no rival), colours never rule a rival out
/// (`rival_max_colour_distance` = 1), or its box (`size` at its centre) has colours the target
/// could have (within the bar, or unknown).
fn stands_as_rival(
    colour: &mut ColourModel,
    tracking: &TrackingConfig,
    input: &DetectInput<'_>,
    (c, score): (Vector2<f64>, f64),
    floor: f64,
    size: (f64, f64),
) -> Result<bool> {
    let most = tracking.rival_max_colour_distance;
    if score < floor || most >= 1.0 {
        return Ok(true);
    }
    let b = BBox::from_centre(c.x, c.y, size.0, size.1);
    Ok(colour.distance(input.bgr, &b)?.is_none_or(|x| x <= most))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Affine2;
    use crate::vision::detect::build;
    use opencv::core::{Mat, Rect, Scalar, CV_8UC3};
    use opencv::imgproc;

    /// A 160×120 frame, grey but for a 20×20 square of colour `body` at (x, y) crossed by a 6 px
    /// stripe of colour `stripe` (BGR), for the template's texture.
    fn frame(x: i32, y: i32, body: (f64, f64, f64), stripe: (f64, f64, f64)) -> Mat {
        let mut m = Mat::new_rows_cols_with_default(120, 160, CV_8UC3, Scalar::new(160.0, 160.0, 160.0, 0.0)).unwrap();
        let paint = |m: &mut Mat, r: Rect, (b, g, rd): (f64, f64, f64)| {
            imgproc::rectangle(m, r, Scalar::new(b, g, rd, 0.0), -1, imgproc::LINE_8, 0).unwrap();
        };
        paint(&mut m, Rect::new(x, y, 20, 20), body);
        paint(&mut m, Rect::new(x + 7, y, 6, 20), stripe);
        m
    }

    fn grey(bgr: &Mat) -> Mat {
        let mut g = Mat::default();
        imgproc::cvt_color_def(bgr, &mut g, imgproc::COLOR_BGR2GRAY).unwrap();
        g
    }

    /// The memory's own candidate passes the colour bar that every re-acquisition passes: a
    /// square whose grey shading is the target's (so the grey template matches it) but whose
    /// hue is green instead of red is not a candidate; the red one at the same place is.
    #[test]
    fn a_candidate_of_the_memory_needs_the_first_frames_colours() {
        let cfg = Config::default();
        let mut detector = build("dcf", &cfg.detector).unwrap();
        assert!(detector.template().is_none(), "the candidate is the memory's own template's");
        let mut memory = Memory::new(&cfg);
        // Red (BGR 0,0,255: grey 76) with a dark red stripe (0,0,128: grey 38); green of the
        // same grey: 0.587·130 ≈ 76, 0.587·65 ≈ 38.
        let red = ((0.0, 0.0, 255.0), (0.0, 0.0, 128.0));
        let green = ((0.0, 130.0, 0.0), (0.0, 65.0, 0.0));
        let first = frame(30, 40, red.0, red.1);
        let g = grey(&first);
        let input = DetectInput { bgr: &first, grey: &g, image_from_prev: Affine2::default(), roll_from_prev: 0.0 };
        let b = BBox::new(30.0, 40.0, 20.0, 20.0);
        memory.start(detector.as_mut(), &input, &b, TrackStatus::Init, (20.0, 20.0)).unwrap();
        let gate = Gate { centre: Vector2::new(80.0, 60.0), half: Vector2::new(60.0, 40.0) };
        let mut look = |body: (f64, f64, f64), stripe: (f64, f64, f64)| {
            let f = frame(100, 60, body, stripe);
            let g = grey(&f);
            let input = DetectInput { bgr: &f, grey: &g, image_from_prev: Affine2::default(), roll_from_prev: 0.0 };
            memory.candidate(detector.as_mut(), &input, &gate, (20.0, 20.0)).unwrap()
        };
        let same = look(red.0, red.1).expect("the red square is a candidate");
        assert!((same.centre - Vector2::new(110.0, 70.0)).norm() < 1.0, "at the square: {:?}", same.centre);
        assert!(same.score >= cfg.detector.reacquire_min_score, "a strong match: {}", same.score);
        assert!(look(green.0, green.1).is_none(), "same shading, other colours");
    }

    /// A restart's rival is a place the target could be. The first frame's red square (grey
    /// shading only, to the templates) is matched as well by a second square of the same
    /// shading: a red one is a rival (a look-alike: the restart would be a coin toss), a green
    /// one is not (its colours are not the first frame's), unless colours never rule a rival out
    /// (`rival_max_colour_distance = 1`). Both for the anchor's look around a restart
    /// ([`Memory::rival`]) and for the learning template's whole-frame search after a loss
    /// ([`Memory::search_frame_rival`]), which finds the red square.
    #[test]
    fn a_look_alike_of_other_colours_is_no_rival() {
        let red = ((0.0, 0.0, 255.0), (0.0, 0.0, 128.0));
        let green = ((0.0, 130.0, 0.0), (0.0, 65.0, 0.0));
        // The look-alike's score, when it makes the restart ambiguous: the anchor's, the whole
        // frame's.
        let rivals = |cfg: &Config, other: ((f64, f64, f64), (f64, f64, f64))| {
            let mut detector = build("dcf", &cfg.detector).unwrap();
            let mut memory = Memory::new(cfg);
            let first = frame(30, 40, red.0, red.1);
            let g = grey(&first);
            let input = DetectInput { bgr: &first, grey: &g, image_from_prev: Affine2::default(), roll_from_prev: 0.0 };
            let size = (20.0, 20.0);
            memory
                .start(detector.as_mut(), &input, &BBox::new(30.0, 40.0, 20.0, 20.0), TrackStatus::Init, size)
                .unwrap();
            let mut later = frame(30, 40, red.0, red.1);
            for (r, c) in [(Rect::new(110, 60, 20, 20), other.0), (Rect::new(117, 60, 6, 20), other.1)] {
                imgproc::rectangle(&mut later, r, Scalar::new(c.0, c.1, c.2, 0.0), -1, imgproc::LINE_8, 0).unwrap();
            }
            let g = grey(&later);
            let input = DetectInput { bgr: &later, grey: &g, image_from_prev: Affine2::default(), roll_from_prev: 0.0 };
            let on_red = Vector2::new(40.0, 50.0);
            let d = Detection { bbox: BBox::from_centre(40.0, 50.0, 20.0, 20.0), centre: on_red, score: 1.0 };
            let frame_gate = Gate { centre: Vector2::new(80.0, 60.0), half: Vector2::new(80.0, 60.0) };
            let anchor = memory.rival(&input, &d, &frame_gate, size).unwrap();
            let (at, _) = anchor.expect("the anchor matched the frame");
            assert!(at > 0.95, "the detection is the first frame's square: {at}");
            let found = memory.search_frame(detector.as_mut(), &input).unwrap();
            let find = found.into_iter().next().expect("the whole-frame search finds a square");
            assert!(find.score > 0.95, "the find matches as the first frame's square: {}", find.score);
            // Both squares match alike, whichever comes first: the find is the red one.
            let find = Detection { centre: on_red, ..find };
            let whole = memory.search_frame_rival(detector.as_mut(), &input, &find).unwrap().map(|a| (find.score, a));
            let rival = |r: Option<(f64, f64)>| premise::ambiguous(&cfg.tracking, r).then(|| r.unwrap().1);
            (rival(anchor), rival(whole))
        };
        let cfg = Config::default();
        let (anchor, whole) = rivals(&cfg, red);
        for (who, away) in [("the anchor", anchor), ("the whole-frame search", whole)] {
            let away = away.unwrap_or_else(|| panic!("{who}: a red square of the same shading is a rival"));
            assert!(away > 0.95, "{who}: it matches as well: {away}");
        }
        assert_eq!(rivals(&cfg, green), (None, None), "a green one is not");
        let mut never = Config::default();
        never.tracking.rival_max_colour_distance = 1.0;
        let (anchor, whole) = rivals(&never, green);
        assert!(anchor.is_some() && whole.is_some(), "with colours never ruling a rival out, it is");
    }

    /// A detector whose appearance model learns from every verified detection, and nothing else.
    struct Learner;

    impl Detector for Learner {
        fn name(&self) -> &'static str {
            "learner"
        }
        fn detect(&mut self, _: &DetectInput<'_>, _: Option<&Gate>) -> Result<Vec<Detection>> {
            Ok(Vec::new())
        }
        fn seed(&mut self, _: &DetectInput<'_>, _: &BBox) -> Result<()> {
            Ok(())
        }
        fn accepted(&mut self, _: &DetectInput<'_>, _: &Detection) -> Result<()> {
            Ok(())
        }
        fn learned_appearance(&self) -> bool {
            true
        }
    }

    /// One frame of [`slide_off`]: the anchor's dispute, and where the target lies from the
    /// detection.
    type Seen = (Option<Vector2<f64>>, Vector2<f64>);

    /// A detector slides off its target a third of a pixel a frame, every detection verified and
    /// learned from, for 30 frames (10 px, half the target's side); σ = 3 px. Returns, per frame,
    /// the anchor's dispute and where the target lies from the detection, and at the end where
    /// the learning template's peak lies from the target.
    fn slide_off(cfg: &Config) -> (Vec<Seen>, Vector2<f64>) {
        let mut detector = Learner;
        let mut memory = Memory::new(cfg);
        let (body, stripe) = ((40.0, 90.0, 220.0), (20.0, 40.0, 110.0));
        let at = |x: i32| {
            let f = frame(x, 40, body, stripe);
            let g = grey(&f);
            (f, g)
        };
        let size = (20.0, 20.0);
        let sigma = Vector2::new(3.0, 3.0);
        let (f, g) = at(30);
        let input = DetectInput { bgr: &f, grey: &g, image_from_prev: Affine2::default(), roll_from_prev: 0.0 };
        memory.start(&mut detector, &input, &BBox::new(30.0, 40.0, 20.0, 20.0), TrackStatus::Init, size).unwrap();
        let mut seen = Vec::new();
        let mut truth = Vector2::new(40.0, 50.0);
        for k in 1..=30 {
            // The target moves a pixel a frame to the right; the detection runs ahead of it.
            let (f, g) = at(30 + k);
            let input = DetectInput { bgr: &f, grey: &g, image_from_prev: Affine2::default(), roll_from_prev: 0.0 };
            truth = Vector2::new(40.0 + k as f64, 50.0);
            let centre = truth + Vector2::new(k as f64 / 3.0, 0.0);
            let d = Detection { bbox: BBox::from_centre(centre.x, centre.y, 20.0, 20.0), centre, score: 1.0 };
            let e = memory.evidence(&mut detector, &input, &d, sigma, size).unwrap().expect("a match");
            memory.accepted(&mut detector, &input, &d, size).unwrap();
            seen.push((e.anchor_dispute, truth - centre));
        }
        let gate = Gate { centre: truth, half: Vector2::new(15.0, 15.0) };
        let (_, g) = at(60);
        let (peak, _) = memory.own.locate(&g, &gate).unwrap().expect("the template matches");
        (seen, peak - truth)
    }

    /// A restart's rival is asked of the template that vouches for it. The first frame's target
    /// is a red square crossed by a vertical stripe; the track restarted on it crossed by a
    /// horizontal one (it turned: the learning template starts again from it, the anchor keeps
    /// the first). The anchor scores the turned square 0 and the grey road 0 too, so on its own
    /// the road a box away is a rival; asked of the template that vouches, there is none. A
    /// second turned square is the learning template's rival, and the first frame's square (the
    /// anchor recognises it at 1) is the anchor's; with `restart_rival_vouching` off, the anchor
    /// alone decides, as before.
    #[test]
    fn a_restart_s_rival_is_asked_of_the_template_that_vouches() {
        let red = (0.0, 0.0, 255.0);
        let dark = (0.0, 0.0, 128.0);
        // A 160×120 grey frame with red 20×20 squares at `at`, each striped vertically or not.
        let scene = |squares: &[((i32, i32), bool)]| {
            let mut m =
                Mat::new_rows_cols_with_default(120, 160, CV_8UC3, Scalar::new(160.0, 160.0, 160.0, 0.0)).unwrap();
            for &((x, y), vertical) in squares {
                let stripe = if vertical { Rect::new(x + 7, y, 6, 20) } else { Rect::new(x, y + 7, 20, 6) };
                for (r, (b, g, rd)) in [(Rect::new(x, y, 20, 20), red), (stripe, dark)] {
                    imgproc::rectangle(&mut m, r, Scalar::new(b, g, rd, 0.0), -1, imgproc::LINE_8, 0).unwrap();
                }
            }
            m
        };
        let size = (20.0, 20.0);
        let b = BBox::new(30.0, 40.0, 20.0, 20.0);
        let d = Detection { bbox: b, centre: Vector2::new(40.0, 50.0), score: 1.0 };
        let whole = Gate { centre: Vector2::new(80.0, 60.0), half: Vector2::new(80.0, 60.0) };
        // (the anchor alone, the restart's check) ambiguous, with `others` beside the detection.
        let check = |cfg: &Config, others: &[((i32, i32), bool)]| {
            let mut detector = build("dcf", &cfg.detector).unwrap();
            let mut memory = Memory::new(cfg);
            for (f, status) in
                [(scene(&[((30, 40), true)]), TrackStatus::Init), (scene(&[((30, 40), false)]), TrackStatus::Reset)]
            {
                let g = grey(&f);
                let input = DetectInput { bgr: &f, grey: &g, image_from_prev: Affine2::default(), roll_from_prev: 0.0 };
                memory.start(detector.as_mut(), &input, &b, status, size).unwrap();
            }
            let f = scene(&[&[((30, 40), false)], others].concat());
            let g = grey(&f);
            let input = DetectInput { bgr: &f, grey: &g, image_from_prev: Affine2::default(), roll_from_prev: 0.0 };
            let anchor = memory.rival(&input, &d, &whole, size).unwrap();
            let (at, _) = anchor.expect("the anchor matched the frame");
            assert!(at.abs() < 0.05, "the anchor does not recognise the turned square: {at}");
            let restart = memory.restart_rival(detector.as_mut(), &input, &d, &whole, size).unwrap();
            (premise::ambiguous(&cfg.tracking, anchor), premise::ambiguous(&cfg.tracking, restart))
        };
        let cfg = Config::default();
        assert_eq!(check(&cfg, &[]), (true, false), "the road is the anchor's rival only");
        assert_eq!(check(&cfg, &[((110, 60), false)]), (true, true), "a second turned square");
        assert_eq!(check(&cfg, &[((110, 60), true)]), (true, true), "the first frame's square");
        let mut off = Config::default();
        off.tracking.restart_rival_vouching = false;
        assert_eq!(check(&off, &[]), (true, true), "the anchor alone");
    }

    /// The anchor (the first frame's template, which never learns appearance) disputes the
    /// sliding detection once it is past σ and clearly worse than the anchor's peak, and places
    /// the target where it is; and from then on the learning template learns at its own peak,
    /// so it ends nearer the target than a template that learnt at every detection (the
    /// dispute turned off: `anchor_dispute_margin = 2`), which the detector took along.
    #[test]
    fn the_anchor_disputes_a_detector_sliding_off_and_the_learning_template_stays() {
        let cfg = Config::default();
        let (seen, with) = slide_off(&cfg);
        for (k, (dispute, to_truth)) in seen.iter().enumerate() {
            if let Some(a) = dispute {
                assert!(to_truth.x.abs() > 3.0, "frame {}: a dispute within σ", k + 1);
                assert!((a - to_truth).norm() < 1.0, "frame {}: the anchor at {a:?}, the target {to_truth:?}", k + 1);
            }
        }
        let disputed = seen.iter().filter(|(d, _)| d.is_some()).count();
        assert!(disputed >= 15, "only {disputed} of the frames past σ disputed: {seen:?}");
        let mut off = Config::default();
        off.tracking.anchor_dispute_margin = 3.0;
        let (seen_off, without) = slide_off(&off);
        assert!(seen_off.iter().all(|(d, _)| d.is_none()));
        assert!(with.norm() < 1.0, "the template's peak {with:?} from the target, with the dispute");
        assert!(without.norm() > 2.0, "the template's peak {without:?} from the target, without: taken along");
    }
}
