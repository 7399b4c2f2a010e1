//! The premise monitor (DESIGN.md §4, "the premise"): pure decisions, no OpenCV.
//!
//! The set-membership guarantee holds only while the detector's centre error is within σ. A
//! detector that learns from its own output can slide off the vehicle a pixel per frame with
//! every detection inside the gate, and an outlier test never sees it. So each detection is also
//! checked against evidence that does not come from the detector's learning — a long-term
//! memory of the target that learns only from verified frames, located around the detection —
//! and the two must agree within σ:
//!
//! - verified → the detection updates the set (a bound, as stated);
//! - not verified → the frame is a miss: the set is predicted only and stays guaranteed;
//! - `uncertain_after_misses` frames in a row without a verified detection → the set is no
//!   longer vouched for (`uncertain`): the row still carries it, but nothing is claimed, and the
//!   track restarts (`reset`) on the next verified detection that no look-alike rivals
//!   (`restart_unique`; with `restart_within_set`, also one consistent with the set), checked
//!   by the lifecycle.

use crate::config::TrackingConfig;
use crate::track::result::{AnchorMatch, MotionMatch, PremiseFinding, PremiseReport};
use nalgebra::Vector2;

/// What the long-term memory saw around one detection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evidence {
    /// The memory's best NCC score near the detection (−1…1).
    pub score: f64,
    /// The memory's NCC score at the detection itself.
    pub score_at_detection: f64,
    /// Where the memory's peak lies relative to the detection's centre (image px).
    pub offset: Vector2<f64>,
    /// The Bhattacharyya distance (0…1) between the first frame's colours and the detection
    /// box's; None when unknown (no colour model, or the box outside the frame).
    pub colour_distance: Option<f64>,
    /// How much farther from the first frame's colours the nearest box beside the detection's
    /// lies than the box itself (`vision::colour::ColourModel::beside_margin`), measured only
    /// when `colour_distance` is past the bar and the check beside is on
    /// (`colour_beside_margin` < 1); None otherwise.
    pub colour_beside: Option<f64>,
    /// Where the target's colours say its box is (vision::extent), when they are clear.
    pub extent: Option<ExtentEvidence>,
    /// Where the anchor (the first frame's template) places the target, relative to the
    /// detection's centre, when it disputes a detection the learning template vouched for
    /// ([`anchor_disputes`]); None when it agrees, is unsure, or is itself the evidence.
    pub anchor_dispute: Option<Vector2<f64>>,
    /// The anchor's own match around the detection, whether or not it is the evidence (None:
    /// no anchor, or no match in the window): what the anchor says apart from the learning
    /// template.
    pub anchor: Option<AnchorMatch>,
    /// What moves around the detection on the camera-compensated frames (None: not measured).
    pub motion: Option<MotionMatch>,
}

/// The box the target's colours fill around a detection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExtentEvidence {
    /// Its centre relative to the detection's (image px).
    pub offset: Vector2<f64>,
    /// Its sides (px).
    pub size: Vector2<f64>,
}

/// The measurement a detection supports once the target's colours have placed its box: per axis
/// the smallest interval holding both hypotheses — the detection's centre within `bound`, or the
/// extent's centre (at `offset` from it) within `extent_sigma` (σ for the extent's own sides).
/// Returns the interval's centre relative to the detection's, and its half-width.
///
/// A correlation filter keeps its box's aspect and may keep its size: on a turning or
/// approaching car it sits on one end, its centre off by up to half the difference of the sides,
/// and scores well. The colour extent sees the whole car, but has failure modes of its own (a
/// shadow, cones of the car's colour). A strip holding both stays a bound as long as either
/// premise holds, at the price of the disagreement's width.
pub fn hull(bound: Vector2<f64>, offset: Vector2<f64>, extent_sigma: Vector2<f64>) -> (Vector2<f64>, Vector2<f64>) {
    hull_around(Vector2::zeros(), bound, offset, extent_sigma)
}

/// [`hull`] of a measurement already moved: per axis the smallest interval holding both
/// `centre ± bound` and `offset ± sigma` (all relative to the detection's centre). Returns the
/// interval's centre and half-width.
pub fn hull_around(
    centre: Vector2<f64>,
    bound: Vector2<f64>,
    offset: Vector2<f64>,
    sigma: Vector2<f64>,
) -> (Vector2<f64>, Vector2<f64>) {
    let lo = (centre - bound).zip_map(&(offset - sigma), f64::min);
    let hi = (centre + bound).zip_map(&(offset + sigma), f64::max);
    ((lo + hi) / 2.0, (hi - lo) / 2.0)
}

/// True when the anchor (the first frame's template, which never learns appearance) disputes a
/// detection that the learning template vouches for: the anchor's peak scores at least
/// `anchor_dispute_min_score`, `anchor_dispute_margin` or more above its own score at the
/// detection, and lies beyond `verify_agree_sigmas`·σ on an axis.
///
/// The learning template blends in the patch at each verified detection, so a detector that
/// slides off the target a fraction of a pixel a frame takes it along, and it keeps vouching
/// (on a noisy, compressed or blurred view the two peaks are flat enough to walk off together).
/// The anchor is not taken along. It often matches a turned or changed target only weakly, so
/// its dispute does not veto: the update's strip holds both places ([`hull_around`]), and stays
/// a bound as long as either premise holds.
pub fn anchor_disputes(cfg: &TrackingConfig, anchor: &Evidence, sigma: Vector2<f64>) -> bool {
    anchor.score >= cfg.anchor_dispute_min_score
        && anchor.score - anchor.score_at_detection >= cfg.anchor_dispute_margin
        && !peak_agrees(cfg, anchor.offset, sigma)
}

/// True when a memory's peak at `offset` from the detection lies within `verify_agree_sigmas`·σ
/// of it on both axes.
fn peak_agrees(cfg: &TrackingConfig, offset: Vector2<f64>, sigma: Vector2<f64>) -> bool {
    (0..2).all(|i| offset[i].abs() <= cfg.verify_agree_sigmas * sigma[i])
}

/// True when `evidence` supports a detection whose centre error bound is `sigma` (per axis):
/// the memory matches the detection well enough, and finds nothing clearly better nearby — its
/// peak lies within `verify_agree_sigmas`·σ, or scores at most `verify_margin` above the
/// detection (an NCC surface flat to that degree does not tell the two apart) — and the
/// detection box's colours agree with the first frame's ([`colour_agrees`]).
pub fn supports(cfg: &TrackingConfig, evidence: Option<&Evidence>, sigma: Vector2<f64>) -> bool {
    findings(cfg, evidence, sigma).is_empty()
}

/// Every check of [`supports`] that `evidence` fails, in [`PremiseFinding::ALL`]'s order (none:
/// it supports the detection): no match at all, a weak score at the detection, the colours, a
/// clearly better peak beyond `verify_agree_sigmas`·σ. (Motion beside the detection,
/// [`motion_disputes`], withholds the claim without touching the track, so it is not among
/// them: [`report`] names it.)
pub fn findings(cfg: &TrackingConfig, evidence: Option<&Evidence>, sigma: Vector2<f64>) -> Vec<PremiseFinding> {
    let Some(e) = evidence else { return vec![PremiseFinding::NoMatch] };
    let mut out = Vec::new();
    if !(e.score.is_finite() && e.score_at_detection.is_finite()) || e.score_at_detection < cfg.verify_min_score {
        out.push(PremiseFinding::Weak);
    }
    if !colours_agree(cfg, e) {
        out.push(PremiseFinding::Colour);
    }
    if !(peak_agrees(cfg, e.offset, sigma) || e.score - e.score_at_detection <= cfg.verify_margin) {
        out.push(PremiseFinding::Elsewhere);
    }
    out
}

/// True when what moves on the camera-compensated frames disputes the detection: the strongest
/// motion around it lies beside it (within a box on both axes, [`MotionMatch::beside`], and
/// beyond `verify_agree_sigmas`·σ on one), is clearly motion (at least
/// `motion_dispute_min_ratio` times the window's floor), and the detection's own average is at
/// most `motion_dispute_max_share` of it. Off when the ratio is 0.
pub fn motion_disputes(cfg: &TrackingConfig, m: &MotionMatch, sigma: Vector2<f64>) -> bool {
    cfg.motion_dispute_min_ratio > 0.0
        && m.peak >= cfg.motion_dispute_min_ratio * m.floor
        && m.at_detection <= cfg.motion_dispute_max_share * m.peak
        && (0..2).all(|i| m.offset[i].abs() <= m.beside[i])
        && !peak_agrees(cfg, m.offset, sigma)
}

/// The report of the premise check on one detection: `evidence`'s figures and its
/// [`findings`], then `veto` (a refused restart), if any, then `motion` when what moves on the
/// compensated frames disputes it ([`motion_disputes`]: the claim is withheld, the detection
/// used as the other checks decide).
pub fn report(
    cfg: &TrackingConfig,
    evidence: Option<&Evidence>,
    sigma: Vector2<f64>,
    veto: Option<PremiseFinding>,
) -> PremiseReport {
    let mut findings = findings(cfg, evidence, sigma);
    findings.extend(veto);
    if evidence.and_then(|e| e.motion).is_some_and(|m| motion_disputes(cfg, &m, sigma)) {
        findings.push(PremiseFinding::Motion);
    }
    PremiseReport {
        score: evidence.map(|e| e.score),
        score_at_detection: evidence.map(|e| e.score_at_detection),
        offset: evidence.map(|e| e.offset),
        colour_distance: evidence.and_then(|e| e.colour_distance),
        colour_beside: evidence.and_then(|e| e.colour_beside),
        findings,
        anchor_dispute: None,
        anchor: evidence.and_then(|e| e.anchor),
        motion: evidence.and_then(|e| e.motion),
        withheld: None,
    }
}

/// The factor on σ that `evidence` supports: 1 when the memory's score at the detection is at
/// least `full`, rising linearly to `weak_sigma_factor` at `verify_min_score` (and
/// staying there below it); 1 without evidence (nothing to judge by: the other factors apply).
/// A correlation filter on a part of the target (one end of a car that turned side-on or came
/// closer) still scores high in its own response; the first frame's template matches it only
/// weakly, and the centre error is then up to half the difference of the sides.
/// `full` is the score that keeps σ as it is: `verify_full_score`, or lower for a target the
/// first frame's template never matches that well ([`Premise::full_score`]).
pub fn weak_factor(cfg: &TrackingConfig, full: f64, evidence: Option<&Evidence>) -> f64 {
    let Some(at) = evidence.map(|e| e.score_at_detection).filter(|s| s.is_finite()) else { return 1.0 };
    let span = full - cfg.verify_min_score;
    let t = if span > 0.0 { ((full - at) / span).clamp(0.0, 1.0) } else { 0.0 };
    1.0 + (cfg.weak_sigma_factor - 1.0) * t
}

/// True when the target's colours place its box at the tracked box's own size and place: the
/// clear extent's centre within σ of the detection's on both axes, and each of its sides within
/// 2σ of the box's (half of the difference, the most a part could be off the whole's centre,
/// within σ). A weak match's widening ([`weak_factor`]) is for a box on a part of its target —
/// one end of a car that turned or came closer — and such an extent says the box holds the whole
/// of it (`tracking.weak_waived_by_extent`). An extent smaller than the box by more than 2σ
/// waives nothing either: it is a part of the target as often as the whole (a grey car's dark
/// lower half).
pub fn extent_fits_box(extent: &ExtentEvidence, box_size: Vector2<f64>, sigma: Vector2<f64>) -> bool {
    let near = extent.offset.x.abs() <= sigma.x && extent.offset.y.abs() <= sigma.y;
    let sized = (extent.size - box_size).abs();
    near && sized.x <= 2.0 * sigma.x && sized.y <= 2.0 * sigma.y
}

/// True when a box's colour distance from the first frame's target is at most
/// `verify_max_colour_distance`, or unknown (no colour model, a box outside the frame: no
/// veto). NaN never agrees.
pub fn colour_agrees(cfg: &TrackingConfig, distance: Option<f64>) -> bool {
    distance.is_none_or(|c| c <= cfg.verify_max_colour_distance)
}

/// True when `e`'s box has the first frame's colours as a tracked detection's check asks: they
/// agree ([`colour_agrees`]), or the box is nearer them than every box beside it by
/// `colour_beside_margin` or more. The first frame's colours drift away from the target's over a
/// clip (night lights change, a car turns its other side up), and the bar then rejects the true
/// box as it does the road; the boxes beside it drift alike, and a box that slid off the target
/// has the target in one of them, nearer the first frame's colours than itself.
pub fn colours_agree(cfg: &TrackingConfig, e: &Evidence) -> bool {
    colour_agrees(cfg, e.colour_distance)
        || (e.colour_distance.is_some() && e.colour_beside.is_some_and(|m| m >= cfg.colour_beside_margin))
}

/// True when a restart would be a coin toss: the anchor's best match away from the detection
/// (`rival`: its score at the detection, its best a box or more away) is within `verify_margin`
/// of its match at it.
pub fn ambiguous(cfg: &TrackingConfig, rival: Option<(f64, f64)>) -> bool {
    rival.is_some_and(|(at, away)| away >= at - cfg.verify_margin)
}

/// True when the colour check positively vetoes the detection: its box's colours are known and
/// farther than `verify_max_colour_distance` from the first frame's (not merely "the memory is
/// unsure": evidence of being off the vehicle).
pub fn vetoed_by_colour(cfg: &TrackingConfig, evidence: Option<&Evidence>) -> bool {
    evidence.is_some_and(|e| e.colour_distance.is_some() && !colours_agree(cfg, e))
}

/// How one frame's chosen detection is to be used.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Use {
    /// The memory vouched for it: the detector and the memory may learn from it.
    pub verified: bool,
    /// Verified with the box's colours within the bar itself (not only nearer the first
    /// frame's than the boxes beside it, [`colours_agree`]): the memory learns from it.
    pub teaches: bool,
    /// The strip half-widths to update the set with: σ × the widening its match supports
    /// ([`weak_factor`]) when verified; otherwise σ × the larger of that widening and
    /// `unverified_sigma_factor` (`colour_veto_sigma_factor` when the colour check vetoed it:
    /// evidence against a detection never narrows the bound its weak match calls for).
    pub bound: Vector2<f64>,
    /// The set was no longer vouched for and evidence is back: start the track again on it.
    pub restart: bool,
    /// Where the measured centre lies relative to the detection's (image px): zero, or the
    /// middle of [`hull`] when the target's colours placed its box.
    pub shift: Vector2<f64>,
    /// The colour check vetoed the detection (evidence of being off the vehicle) and
    /// `colour_veto_coasts` is set: the frame is a miss — the set is predicted only (and stays
    /// guaranteed), nothing learns from the detection, and it counts towards `uncertain`.
    pub coast: bool,
    /// A strong match: verified with σ as it is (the memory scored it at the full score or more),
    /// which says the box holds the whole target.
    pub strong: bool,
    /// The factor `bound` is σ times.
    pub factor: f64,
}

/// A strip across a target's travel, in image px: the points p with
/// |n·(p − d) − `offset`| ≤ `half`, d the detection's centre and n the unit `normal` (the travel
/// turned a quarter).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AcrossStrip {
    pub normal: Vector2<f64>,
    pub offset: f64,
    pub half: f64,
}

/// The half-width of a box of half-widths `half` along the unit vector `n`: how far it reaches
/// that way from its centre.
pub fn support(half: Vector2<f64>, n: Vector2<f64>) -> f64 {
    half.x * n.x.abs() + half.y * n.y.abs()
}

/// The strip across the travel (unit normal `n`) holding each place the update's strips allow:
/// the detection's own, its centre within σ × `across` plus `doubt` per axis (`across` the
/// widening across the travel, [`across_factor`]), and every other hypothesis the strips hold,
/// each a centre (relative to the detection) and its box of half-widths: the colour extent's, the
/// anchor's. `None` unless it is narrower than the update's strips are across (`strips`: their
/// centre and half-widths, relative to the detection), when it adds nothing.
pub fn across_strip(
    n: Vector2<f64>,
    sigma: Vector2<f64>,
    across: f64,
    doubt: Vector2<f64>,
    others: &[(Vector2<f64>, Vector2<f64>)],
    strips: (Vector2<f64>, Vector2<f64>),
) -> Option<AcrossStrip> {
    let own = support(sigma * across + doubt, n);
    let (mut lo, mut hi) = (-own, own);
    for (centre, half) in others {
        let (c, r) = (n.dot(centre), support(*half, n));
        lo = lo.min(c - r);
        hi = hi.max(c + r);
    }
    let half = (hi - lo) / 2.0;
    (half.is_finite() && half < support(strips.1, n)).then(|| AcrossStrip { normal: n, offset: (lo + hi) / 2.0, half })
}

/// The widening across the travel for a detection whose bound is σ × `factor`:
/// 1 + `across_track_share` × (`factor` − 1).
pub fn across_factor(cfg: &TrackingConfig, factor: f64) -> f64 {
    1.0 + cfg.across_track_share * (factor - 1.0).max(0.0)
}

/// The memory disputes an unverified detection used as the strip of half-widths `bound` around
/// its centre moved by `shift`: the memory's peak scores `verify_margin` or more above the
/// detection and lies outside that strip on an axis.
pub fn disputed(cfg: &TrackingConfig, evidence: Option<&Evidence>, shift: Vector2<f64>, bound: Vector2<f64>) -> bool {
    evidence.is_some_and(|e| {
        let off = e.offset - shift;
        e.score - e.score_at_detection >= cfg.verify_margin && (off.x.abs() > bound.x || off.y.abs() > bound.y)
    })
}

/// How long the track has gone without verified evidence.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Premise {
    /// Consecutive frames without a verified detection.
    unverified: u32,
    /// The memory's scores at the first REFERENCE_FRAMES verified detections of the track
    /// (since `init`; a reset keeps them: the anchor is the same).
    reference: Vec<f64>,
    /// Their median, once there are MIN_REFERENCE of them (formed when a score is added, not at
    /// every judged frame).
    median: Option<f64>,
}

/// Verified detections after `init` whose scores say how well the first frame's template
/// matches this target at best; the median of at least MIN_REFERENCE of them counts.
const REFERENCE_FRAMES: usize = 10;
const MIN_REFERENCE: usize = 3;

impl Premise {
    /// How to use a detection with bound `sigma`, given what the memory saw around it.
    pub fn judge(&self, cfg: &TrackingConfig, evidence: Option<&Evidence>, sigma: Vector2<f64>) -> Use {
        let verified = supports(cfg, evidence, sigma);
        let vetoed = !verified && vetoed_by_colour(cfg, evidence);
        let weak = weak_factor(cfg, self.full_score(cfg), evidence);
        // Unverified: the widening, or the floor the kind of miss sets when that is wider.
        let factor = match (verified, vetoed) {
            (true, _) => weak,
            (false, true) => cfg.colour_veto_sigma_factor.max(weak),
            (false, false) => cfg.unverified_sigma_factor.max(weak),
        };
        Use {
            verified,
            teaches: verified && colour_agrees(cfg, evidence.and_then(|e| e.colour_distance)),
            bound: sigma * factor,
            shift: Vector2::zeros(),
            restart: verified && self.uncertain(cfg),
            coast: vetoed && cfg.colour_veto_coasts,
            strong: verified && weak <= 1.0,
            factor,
        }
    }

    /// A verified detection updated the set (or a track started on one).
    pub fn verified(&mut self) {
        self.unverified = 0;
    }

    /// A new track (`init`): how well the template matches it is learnt again.
    pub fn forget_reference(&mut self) {
        self.reference.clear();
        self.median = None;
    }

    /// The memory's score at a verified detection, for [`Self::full_score`] (the track's first
    /// REFERENCE_FRAMES only).
    pub fn observe(&mut self, evidence: Option<&Evidence>) {
        let at = evidence.map(|e| e.score_at_detection).filter(|s| s.is_finite());
        if let (Some(at), true) = (at, self.reference.len() < REFERENCE_FRAMES) {
            self.reference.push(at);
            if self.reference.len() >= MIN_REFERENCE {
                let mut r = self.reference.clone();
                r.sort_by(f64::total_cmp);
                self.median = Some(r[r.len() / 2]);
            }
        }
    }

    /// The score from which σ holds as it is: `verify_full_score`, or the median score of the
    /// track's first verified detections when that is lower (a small or plain target whose
    /// template never matches as well as a large textured one's, even on frames where the
    /// tracker is on it), but never below `verify_min_score`.
    pub fn full_score(&self, cfg: &TrackingConfig) -> f64 {
        match self.median {
            Some(m) => m.clamp(cfg.verify_min_score, cfg.verify_full_score),
            None => cfg.verify_full_score,
        }
    }

    /// A frame went by without a verified detection.
    pub fn missed(&mut self) {
        self.unverified = self.unverified.saturating_add(1);
    }

    /// The set is no longer vouched for, however recent the last verified detection (it grew
    /// too large to mean anything).
    pub fn give_up(&mut self, cfg: &TrackingConfig) {
        self.unverified = self.unverified.max(cfg.uncertain_after_misses);
    }

    /// True when evidence has been missing too long for the set to be vouched for.
    pub fn uncertain(&self, cfg: &TrackingConfig) -> bool {
        self.unverified >= cfg.uncertain_after_misses
    }

    /// Consecutive frames without a verified detection.
    pub fn unverified_frames(&self) -> u32 {
        self.unverified
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The strip across the travel by hand: the detection's own place across it (σ × the
    /// widening across, plus the doubt) and each other place the strips hold, as one interval.
    #[test]
    fn the_strip_across_the_travel_by_hand() {
        let (sigma, doubt) = (Vector2::new(3.0, 2.0), Vector2::new(0.5, 0.5));
        // Travel along x: across is y. Own: 2 × 1.5 + 0.5 = 3.5 either side.
        let n = Vector2::new(0.0, 1.0);
        let strips = (Vector2::new(2.0, 0.5), Vector2::new(6.0, 5.0));
        let a = across_strip(n, sigma, 1.5, doubt, &[], strips).unwrap();
        assert_eq!((a.offset, a.half), (0.0, 3.5));
        // The extent 1 px across, its σ box 2 high: [−1, 3] lies inside [−3.5, 3.5].
        let extent = (Vector2::new(4.0, 1.0), Vector2::new(2.0, 2.0));
        assert_eq!(across_strip(n, sigma, 1.5, doubt, &[extent], strips).unwrap().half, 3.5);
        // An anchor 3 px across with σ's box: [1, 5] widens it to [−3.5, 5], centre 0.75.
        let anchor = (Vector2::new(0.0, 3.0), sigma);
        let a = across_strip(n, sigma, 1.5, doubt, &[extent, anchor], strips).unwrap();
        assert!((a.offset - 0.75).abs() < 1e-12 && (a.half - 4.25).abs() < 1e-12, "{a:?}");
        // No narrower than the axes' strips reach across (5): nothing to add.
        let far = (Vector2::new(0.0, 6.0), sigma);
        assert_eq!(across_strip(n, sigma, 1.5, doubt, &[far], strips), None);
        // A diagonal travel: a box reaches (3 + 2)/√2 across it.
        let d = Vector2::new(-1.0, 1.0) / 2f64.sqrt();
        assert!((support(sigma, d) - 5.0 / 2f64.sqrt()).abs() < 1e-12);
        let a = across_strip(d, sigma, 1.0, Vector2::zeros(), &[], (Vector2::zeros(), sigma * 2.0)).unwrap();
        assert!((a.half - 5.0 / 2f64.sqrt()).abs() < 1e-12);
    }

    /// An extent fits the box at σ = (3, 2) for a 20 × 10 box: its centre within (3, 2) of the
    /// detection, its sides within (6, 4) of (20, 10), bounds included; past either, or
    /// smaller than the box by more, it does not.
    #[test]
    fn an_extent_fits_the_box_by_hand() {
        let (b, sigma) = (Vector2::new(20.0, 10.0), Vector2::new(3.0, 2.0));
        let x = |ox: f64, oy: f64, w: f64, h: f64| ExtentEvidence {
            offset: Vector2::new(ox, oy),
            size: Vector2::new(w, h),
        };
        assert!(extent_fits_box(&x(0.0, 0.0, 20.0, 10.0), b, sigma));
        assert!(extent_fits_box(&x(3.0, -2.0, 26.0, 6.0), b, sigma));
        assert!(!extent_fits_box(&x(3.1, 0.0, 20.0, 10.0), b, sigma), "off the centre along x");
        assert!(!extent_fits_box(&x(0.0, 2.1, 20.0, 10.0), b, sigma), "off the centre along y");
        assert!(!extent_fits_box(&x(0.0, 0.0, 26.1, 10.0), b, sigma), "the box on a part of a longer target");
        assert!(!extent_fits_box(&x(0.0, 0.0, 20.0, 14.1), b, sigma), "a taller target");
        assert!(!extent_fits_box(&x(0.0, 0.0, 13.9, 10.0), b, sigma), "the extent a part of the box");
    }

    #[test]
    fn the_widening_across_is_a_share_of_the_widening() {
        let cfg = TrackingConfig::default();
        assert_eq!(cfg.across_track_share, 0.5);
        assert_eq!(across_factor(&cfg, 3.0), 2.0);
        assert_eq!(across_factor(&cfg, 1.0), 1.0);
        assert_eq!(across_factor(&cfg, 0.5), 1.0);
        let off = TrackingConfig { across_track_share: 1.0, ..cfg };
        assert_eq!(across_factor(&off, 2.5), 2.5);
    }

    fn ev(score: f64, at: f64, dx: f64, dy: f64) -> Evidence {
        Evidence {
            score,
            score_at_detection: at,
            offset: Vector2::new(dx, dy),
            colour_distance: None,
            colour_beside: None,
            extent: None,
            anchor_dispute: None,
            anchor: None,
            motion: None,
        }
    }

    #[test]
    fn support_needs_score_and_agreement_on_both_axes() {
        let cfg = TrackingConfig {
            verify_min_score: 0.5,
            verify_agree_sigmas: 1.0,
            verify_margin: 0.1,
            ..Default::default()
        };
        let s = Vector2::new(2.0, 3.0);
        assert!(supports(&cfg, Some(&ev(0.9, 0.9, 1.9, -2.9)), s));
        assert!(!supports(&cfg, Some(&ev(0.9, 0.49, 0.0, 0.0)), s), "score at the detection below the bar");
        assert!(!supports(&cfg, Some(&ev(0.9, 0.7, 2.1, 0.0)), s), "x beyond σx, clearly better there");
        assert!(!supports(&cfg, Some(&ev(0.9, 0.7, 0.0, -3.1)), s), "y beyond σy, clearly better there");
        assert!(supports(&cfg, Some(&ev(0.9, 0.85, 8.0, 0.0)), s), "a flat surface tells nothing apart");
        assert!(!supports(&cfg, Some(&ev(f64::NAN, 0.9, 0.0, 0.0)), s));
        assert!(!supports(&cfg, None, s), "no memory, no support");
    }

    /// Every failed check is named, in order; the ones `supports` short-circuits past too.
    #[test]
    fn findings_name_every_failed_check() {
        use PremiseFinding::*;
        let cfg = TrackingConfig {
            verify_min_score: 0.5,
            verify_agree_sigmas: 1.0,
            verify_margin: 0.1,
            verify_max_colour_distance: 0.5,
            ..Default::default()
        };
        let s = Vector2::new(2.0, 3.0);
        let f = |e: Option<Evidence>| findings(&cfg, e.as_ref(), s);
        assert_eq!(f(Some(ev(0.9, 0.9, 1.9, -2.9))), vec![]);
        assert_eq!(f(None), vec![NoMatch]);
        assert_eq!(f(Some(ev(0.9, 0.49, 0.0, 0.0))), vec![Weak]);
        assert_eq!(f(Some(Evidence { colour_distance: Some(0.6), ..ev(0.9, 0.9, 0.0, 0.0) })), vec![Colour]);
        assert_eq!(f(Some(ev(0.9, 0.7, 2.1, 0.0))), vec![Elsewhere]);
        assert_eq!(
            f(Some(Evidence { colour_distance: Some(0.6), ..ev(0.9, 0.3, 0.0, 5.0) })),
            vec![Weak, Colour, Elsewhere],
            "0.6 above the peak, 5 px off in y, the colours far"
        );
        let r = report(&cfg, Some(&ev(0.9, 0.9, 0.0, 0.0)), s, Some(Rival));
        assert_eq!((r.summary().as_str(), r.verified()), ("rival", false), "a refused restart");
        let r = report(&cfg, None, s, None);
        assert_eq!((r.summary().as_str(), r.score, r.colour_distance), ("no_match", None, None));
    }

    /// `supports` is exactly "no finding", over a grid of scores, offsets and colour distances.
    #[test]
    fn support_is_the_absence_of_findings() {
        let cfg = TrackingConfig::default();
        let s = Vector2::new(2.0, 3.0);
        let vals = [f64::NAN, -0.2, 0.3, 0.49, 0.5, 0.6, 0.85, 0.95];
        for &score in &vals {
            for &at in &vals {
                for dx in [0.0, 1.9, 2.1, 8.0] {
                    for c in [None, Some(0.3), Some(0.5), Some(0.51), Some(f64::NAN)] {
                        let e = Evidence { colour_distance: c, ..ev(score, at, dx, 0.0) };
                        let fs = findings(&cfg, Some(&e), s);
                        let colour_ok = c.is_none_or(|c| c <= cfg.verify_max_colour_distance);
                        let agrees = dx <= cfg.verify_agree_sigmas * s.x || score - at <= cfg.verify_margin;
                        let by_hand =
                            score.is_finite() && at.is_finite() && at >= cfg.verify_min_score && colour_ok && agrees;
                        assert_eq!(supports(&cfg, Some(&e), s), by_hand, "{e:?}");
                        assert_eq!(fs.is_empty(), by_hand, "{e:?}: {fs:?}");
                    }
                }
            }
        }
    }

    /// Hand-computed: bars 0.5 (verify_min_score) and 0.9 (verify_full_score), factor 3: 0.9
    /// and above keep σ, 0.7 (half way) widens it by 2, 0.5 and below by 3; verified evidence
    /// scoring 0.7 updates with 2σ, an unverified detection at 0.3 with 3σ (the larger of that
    /// and unverified_sigma_factor); no evidence, no widening.
    #[test]
    fn a_weaker_match_supports_a_wider_bound() {
        let cfg = TrackingConfig {
            verify_min_score: 0.5,
            verify_full_score: 0.9,
            weak_sigma_factor: 3.0,
            unverified_sigma_factor: 1.5,
            ..Default::default()
        };
        let f = |at: f64| weak_factor(&cfg, cfg.verify_full_score, Some(&ev(at, at, 0.0, 0.0)));
        assert_eq!((f(0.95), f(0.9)), (1.0, 1.0));
        assert!((f(0.7) - 2.0).abs() < 1e-12 && (f(0.8) - 1.5).abs() < 1e-12);
        assert_eq!((f(0.5), f(0.3)), (3.0, 3.0));
        assert_eq!(weak_factor(&cfg, 0.9, None), 1.0);
        assert_eq!(weak_factor(&cfg, 0.9, Some(&ev(f64::NAN, f64::NAN, 0.0, 0.0))), 1.0);
        // A lower full score (0.7): 0.7 keeps σ, 0.6 (half way to 0.5) widens it by 2.
        assert_eq!(weak_factor(&cfg, 0.7, Some(&ev(0.7, 0.7, 0.0, 0.0))), 1.0);
        assert!((weak_factor(&cfg, 0.7, Some(&ev(0.6, 0.6, 0.0, 0.0))) - 2.0).abs() < 1e-12);
        let s = Vector2::new(2.0, 4.0);
        let p = Premise::default();
        let u = p.judge(&cfg, Some(&ev(0.7, 0.7, 0.0, 0.0)), s);
        assert!(u.verified);
        assert!((u.bound - s * 2.0).norm() < 1e-12);
        let u = p.judge(&cfg, Some(&ev(0.3, 0.3, 0.0, 0.0)), s);
        assert!(!u.verified && (u.bound - s * 3.0).norm() < 1e-12);
        let off = TrackingConfig { weak_sigma_factor: 1.0, ..cfg };
        assert_eq!(p.judge(&off, Some(&ev(0.3, 0.3, 0.0, 0.0)), s).bound, s * 1.5);
    }

    /// The full score is verify_full_score until three verified scores are seen, then their
    /// median (capped by verify_full_score, floored by verify_min_score), from the first ten
    /// only; `init` forgets them.
    #[test]
    fn the_full_score_follows_how_well_the_template_matches_this_target() {
        let cfg = TrackingConfig { verify_min_score: 0.5, verify_full_score: 0.85, ..Default::default() };
        let mut p = Premise::default();
        let e = |at: f64| ev(at, at, 0.0, 0.0);
        p.observe(Some(&e(0.6)));
        p.observe(Some(&e(0.7)));
        assert_eq!(p.full_score(&cfg), 0.85, "too few to judge by");
        p.observe(Some(&e(0.65)));
        assert_eq!(p.full_score(&cfg), 0.65);
        p.observe(None);
        p.observe(Some(&e(f64::NAN)));
        assert_eq!(p.full_score(&cfg), 0.65, "no score, nothing learnt");
        for _ in 0..20 {
            p.observe(Some(&e(0.95)));
        }
        // Ten kept: 0.6, 0.7, 0.65 and seven 0.95 → median 0.95, capped at 0.85.
        assert_eq!(p.full_score(&cfg), 0.85);
        p.forget_reference();
        for at in [0.3, 0.4, 0.45] {
            p.observe(Some(&e(at)));
        }
        assert_eq!(p.full_score(&cfg), 0.5, "never below verify_min_score");
    }

    /// Hand-computed against a bar of 0.5: NCC evidence that alone verifies (score 0.9 at the
    /// detection, peak on it) is vetoed by colours 0.51 from the first frame's, not by 0.5;
    /// an unknown distance never vetoes, a NaN one always does.
    #[test]
    fn colours_far_from_the_first_frame_veto_a_detection() {
        let cfg = TrackingConfig { verify_max_colour_distance: 0.5, ..Default::default() };
        let s = Vector2::new(2.0, 2.0);
        let with = |c: Option<f64>| Evidence { colour_distance: c, ..ev(0.9, 0.9, 0.0, 0.0) };
        assert!(supports(&cfg, Some(&with(Some(0.5))), s));
        assert!(!supports(&cfg, Some(&with(Some(0.51))), s), "colours too far from the first frame's");
        assert!(supports(&cfg, Some(&with(None)), s), "no colour, no veto");
        assert!(!supports(&cfg, Some(&with(Some(f64::NAN))), s));
        let p = Premise::default();
        let u = p.judge(&cfg, Some(&with(Some(0.7))), s);
        assert!(!u.verified && u.coast == cfg.colour_veto_coasts);
        assert!(vetoed_by_colour(&cfg, Some(&with(Some(0.7)))));
        assert!(!vetoed_by_colour(&cfg, Some(&with(None))), "unknown colours veto nothing");
        assert!(!vetoed_by_colour(&cfg, Some(&ev(0.9, 0.3, 5.0, 0.0))), "an unsure memory is no veto");
        let keep = TrackingConfig { colour_veto_coasts: false, colour_veto_sigma_factor: 3.0, ..cfg.clone() };
        let u = p.judge(&keep, Some(&with(Some(0.7))), s);
        assert!(!u.verified && !u.coast && u.bound == s * 3.0, "vetoed, not coasting: the wider bound");
        // Vetoed and weak (0.3 at the detection, below verify_min_score: the widening is
        // weak_sigma_factor, 3): evidence against the detection never narrows the bound its weak
        // match calls for. With the default factor 1: σ × 3, not σ × 1.
        let weak_vetoed = Evidence { colour_distance: Some(0.7), ..ev(0.3, 0.3, 0.0, 0.0) };
        let u = p.judge(&cfg, Some(&weak_vetoed), s);
        assert_eq!(cfg.colour_veto_sigma_factor, 1.0);
        assert!(!u.verified && u.bound == s * cfg.weak_sigma_factor, "vetoed and weak: {:?}", u.bound);
        let u = p.judge(&cfg, Some(&with(Some(0.7))), s);
        assert!(u.bound == s, "vetoed, a full-score match: σ × the factor, 1");
        let u = p.judge(&keep, Some(&ev(0.9, 0.3, 5.0, 0.0)), s);
        // Merely unverified, and weak (0.3, below verify_min_score): the wider of the two factors.
        let wider = keep.unverified_sigma_factor.max(keep.weak_sigma_factor);
        assert!(!u.coast && u.bound == s * wider, "merely unverified");
        assert!(!supports(
            &TrackingConfig { verify_max_colour_distance: 0.0, ..cfg.clone() },
            Some(&with(Some(0.01))),
            s
        ));
        let off = TrackingConfig { verify_max_colour_distance: 1.0, ..cfg.clone() };
        assert!(colour_agrees(&off, Some(1.0)), "a bar of 1 vetoes nothing");
    }

    /// Hand-computed against a bar of 0.5 and a margin beside of 0.05: a box past the bar (0.6)
    /// whose nearest box beside lies 0.05 farther from the first frame's colours has them, one
    /// whose nearest box beside is 0.04 farther (or nearer) does not; unmeasured boxes beside,
    /// or a margin of 1, leave the bar alone.
    #[test]
    fn a_box_nearer_the_first_colours_than_every_box_beside_it_agrees() {
        let cfg = TrackingConfig { verify_max_colour_distance: 0.5, colour_beside_margin: 0.05, ..Default::default() };
        let s = Vector2::new(2.0, 2.0);
        let with =
            |c: f64, m: Option<f64>| Evidence { colour_distance: Some(c), colour_beside: m, ..ev(0.9, 0.9, 0.0, 0.0) };
        assert!(colours_agree(&cfg, &with(0.6, Some(0.05))));
        assert!(supports(&cfg, Some(&with(0.6, Some(0.05))), s));
        assert!(!vetoed_by_colour(&cfg, Some(&with(0.6, Some(0.05)))));
        assert!(!colours_agree(&cfg, &with(0.6, Some(0.04))), "0.04 farther beside");
        assert!(!colours_agree(&cfg, &with(0.6, Some(-0.3))), "the target beside the box");
        assert!(vetoed_by_colour(&cfg, Some(&with(0.6, Some(-0.3)))));
        assert!(!colours_agree(&cfg, &with(0.6, None)), "nothing beside measured: the bar");
        assert!(colours_agree(&cfg, &with(0.4, Some(-0.3))), "under the bar: agrees whatever is beside");
        let off = TrackingConfig { colour_beside_margin: 1.0, ..cfg.clone() };
        assert!(!colours_agree(&off, &with(0.6, Some(0.4))), "a margin of 1: the bar alone");
        assert_eq!(report(&cfg, Some(&with(0.6, Some(0.1))), s, None).colour_beside, Some(0.1));
    }

    /// Hand-computed: detection ±3 on x holds [−3, 3]; the extent 10 px right ±5 holds [5, 15];
    /// the hull [−3, 15] is centred 6 px right, 9 wide each side. On y the extent (±1 at 0)
    /// lies inside the detection's ±2: nothing moves, the bound stays.
    #[test]
    fn the_hull_holds_both_the_detection_and_the_extent() {
        let (shift, half) = hull(Vector2::new(3.0, 2.0), Vector2::new(10.0, 0.0), Vector2::new(5.0, 1.0));
        assert_eq!(shift, Vector2::new(6.0, 0.0));
        assert_eq!(half, Vector2::new(9.0, 2.0));
        let (shift, half) = hull(Vector2::new(3.0, 3.0), Vector2::new(-1.0, 0.5), Vector2::new(3.0, 3.0));
        assert_eq!(shift, Vector2::new(-0.5, 0.25));
        assert_eq!(half, Vector2::new(3.5, 3.25));
    }

    /// Disputed: the peak clearly better (by `verify_margin`, 0.1) and outside the strip on an
    /// axis, the strip taken around the detection moved by `shift`.
    #[test]
    fn a_peak_clearly_better_outside_the_strip_disputes_the_detection() {
        let cfg = TrackingConfig::default();
        let b = Vector2::new(3.0, 2.0);
        let z = Vector2::zeros();
        assert!(disputed(&cfg, Some(&ev(0.8, 0.6, 4.0, 0.0)), z, b));
        assert!(disputed(&cfg, Some(&ev(0.8, 0.6, 0.0, -2.5)), z, b), "outside on y alone");
        assert!(!disputed(&cfg, Some(&ev(0.8, 0.6, 2.9, 1.9)), z, b), "inside the strip");
        assert!(!disputed(&cfg, Some(&ev(0.8, 0.75, 4.0, 0.0)), z, b), "not clearly better");
        assert!(!disputed(&cfg, Some(&ev(0.8, 0.6, 4.0, 0.0)), Vector2::new(2.0, 0.0), b), "the strip moved to it");
        assert!(!disputed(&cfg, None, z, b), "no evidence: nothing disputes");
    }

    /// The anchor's dispute by hand (σ = 4 px, min score 0.4, agree 1σ, margin 0.2), and the
    /// strip holding a moved measurement and the anchor's place.
    #[test]
    fn the_anchor_disputes_a_clear_match_beyond_sigma_by_hand() {
        let cfg = TrackingConfig::default();
        let bars = (cfg.anchor_dispute_min_score, cfg.verify_agree_sigmas, cfg.anchor_dispute_margin);
        assert_eq!(bars, (0.4, 1.0, 0.2));
        let s = Vector2::new(4.0, 4.0);
        assert!(anchor_disputes(&cfg, &ev(0.6, 0.3, 6.0, 0.0), s), "a match 6 px off, 0.3 better");
        assert!(anchor_disputes(&cfg, &ev(0.45, 0.2, 0.0, -4.5), s), "beyond σ on y alone, 0.25 better");
        assert!(!anchor_disputes(&cfg, &ev(0.35, 0.0, 6.0, 0.0), s), "below the min score: no match");
        assert!(!anchor_disputes(&cfg, &ev(0.6, 0.45, 6.0, 0.0), s), "0.15 better: not clearly");
        assert!(!anchor_disputes(&cfg, &ev(0.9, 0.2, 4.0, 3.9), s), "within σ on both axes");
        let off = TrackingConfig { anchor_dispute_margin: 3.0, ..cfg.clone() };
        assert!(!anchor_disputes(&off, &ev(1.0, -1.0, 9.0, 9.0), s), "3: never");
        // x: [1 − 3, 1 + 3] ∪ [−8 − 4, −8 + 4] = [−12, 4] → centre −4, half 8; y: [0 − 2, 0 + 2]
        // ∪ [1 − 4, 1 + 4] = [−3, 5] → centre 1, half 4.
        let (c, h) = hull_around(Vector2::new(1.0, 0.0), Vector2::new(3.0, 2.0), Vector2::new(-8.0, 1.0), s);
        assert_eq!((c, h), (Vector2::new(-4.0, 1.0), Vector2::new(8.0, 4.0)));
        assert_eq!(
            hull(Vector2::new(3.0, 2.0), Vector2::new(-8.0, 1.0), s),
            hull_around(Vector2::zeros(), Vector2::new(3.0, 2.0), Vector2::new(-8.0, 1.0), s)
        );
    }

    #[test]
    fn uncertain_after_the_configured_misses_until_verified() {
        let cfg = TrackingConfig { uncertain_after_misses: 3, ..Default::default() };
        let mut p = Premise::default();
        for k in 1..=2 {
            p.missed();
            assert!(!p.uncertain(&cfg), "{k} misses");
        }
        p.missed();
        assert!(p.uncertain(&cfg));
        p.verified();
        assert!(!p.uncertain(&cfg));
        assert_eq!(p.unverified_frames(), 0);
    }

    /// A scripted run through the premise and the real set-membership filter: the target moves
    /// at constant velocity; the detector's error ramps from 0 past σ (a drift, every step inside
    /// the gate); a memory that does not drift sees the target where it is. Verified updates
    /// keep the truth in the set; every detection off by more than (1 + agree)·σ goes
    /// unverified; and from `uncertain_after_misses` frames after the drift is seen, the set is
    /// not vouched for until evidence is back.
    #[test]
    fn slow_drift_ends_uncertain_never_in_a_verified_claim() {
        use crate::filter::{model, AnyFilter, FilterKind, StateFilter};
        use crate::geometry::Ellipsoid;
        use nalgebra::SVector;
        let cfg = TrackingConfig::default();
        let (dt, sigma_px) = (0.1, 2.0);
        let sigma = Vector2::new(sigma_px, sigma_px);
        let f = AnyFilter::new(FilterKind::SetMembership, model::constant_velocity_2d(dt, 400.0, 0.0, sigma_px));
        let truth = |k: usize| Vector2::new(100.0 + 30.0 * dt * k as f64, 50.0);
        let drift_per_frame = 0.15; // px: each step far inside σ
        let mut est = f.initial(&Ellipsoid::from_box(
            SVector::from([truth(0).x, truth(0).y, 0.0, 0.0]),
            SVector::from([sigma_px, sigma_px, 400.0, 400.0]),
        ));
        let mut p = Premise::default();
        let mut first_unverified = None;
        let mut last_uncertain_free = 0;
        for k in 1..200 {
            let t = truth(k);
            let err = drift_per_frame * k as f64;
            let det = t + Vector2::new(err, 0.0);
            // The memory's peak is at the truth; its score falls as the detection leaves it.
            let e = Evidence {
                score: 0.9,
                score_at_detection: 0.9 - 0.05 * err,
                offset: t - det,
                colour_distance: None,
                colour_beside: None,
                extent: None,
                anchor_dispute: None,
                anchor: None,
                motion: None,
            };
            let u = p.judge(&cfg, Some(&e), sigma);
            if u.verified {
                assert!(err <= (1.0 + cfg.verify_agree_sigmas) * sigma_px, "frame {k}: error {err} verified");
                p.verified();
            } else {
                first_unverified.get_or_insert(k);
                p.missed();
            }
            let pred = f.predict(&est).unwrap();
            est = f.update_within(&pred, &[Some(det.x), Some(det.y)], &u.bound).unwrap();
            let inside = est.as_set().project2(0, 1).mahalanobis2(&t) <= 1.0 + 1e-9;
            if first_unverified.is_none() {
                assert!(inside, "frame {k}: verified updates lost the truth");
            }
            if !p.uncertain(&cfg) {
                last_uncertain_free = k;
            }
        }
        let seen = first_unverified.expect("the drift is seen");
        assert!(seen as f64 * drift_per_frame <= (1.0 + cfg.verify_agree_sigmas) * sigma_px);
        // Uncertain from `uncertain_after_misses` frames after the drift was seen, to the end.
        assert_eq!(last_uncertain_free, seen + cfg.uncertain_after_misses as usize - 2);
    }

    #[test]
    fn evidence_back_after_uncertain_restarts_the_track() {
        let cfg = TrackingConfig { uncertain_after_misses: 2, ..Default::default() };
        let s = Vector2::new(2.0, 2.0);
        let mut p = Premise::default();
        let good = ev(0.9, 0.9, 0.0, 0.0);
        assert!(!p.judge(&cfg, Some(&good), s).restart, "a vouched-for set is updated, not restarted");
        let bad = ev(0.9, 0.3, 5.0, 0.0);
        for _ in 0..2 {
            let u = p.judge(&cfg, Some(&bad), s);
            assert!(!u.verified && !u.restart);
            assert_eq!(u.bound, s * cfg.unverified_sigma_factor.max(cfg.weak_sigma_factor), "weak: widest");
            p.missed();
        }
        assert!(p.uncertain(&cfg));
        assert!(!p.judge(&cfg, None, s).restart, "no evidence, no restart");
        let u = p.judge(&cfg, Some(&good), s);
        assert!(u.verified && u.restart && u.bound == s);
    }
}
