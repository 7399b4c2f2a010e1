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
//!   track restarts (`reset`) on the next verified detection.

use crate::config::TrackingConfig;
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
}

/// True when `evidence` supports a detection whose centre error bound is `sigma` (per axis):
/// the memory matches the detection well enough, and finds nothing clearly better nearby — its
/// peak lies within `verify_agree_sigmas`·σ, or scores at most `verify_margin` above the
/// detection (an NCC surface flat to that degree does not tell the two apart).
pub fn supports(cfg: &TrackingConfig, evidence: Option<&Evidence>, sigma: Vector2<f64>) -> bool {
    let Some(e) = evidence else { return false };
    if !(e.score.is_finite() && e.score_at_detection.is_finite()) || e.score_at_detection < cfg.verify_min_score {
        return false;
    }
    let agrees = (0..2).all(|i| e.offset[i].abs() <= cfg.verify_agree_sigmas * sigma[i]);
    agrees || e.score - e.score_at_detection <= cfg.verify_margin
}

/// How long the track has gone without verified evidence.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Premise {
    /// Consecutive frames without a verified detection.
    unverified: u32,
}

impl Premise {
    /// A verified detection updated the set (or a track started on one).
    pub fn verified(&mut self) {
        self.unverified = 0;
    }

    /// A frame went by without a verified detection.
    pub fn missed(&mut self) {
        self.unverified = self.unverified.saturating_add(1);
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

    fn ev(score: f64, at: f64, dx: f64, dy: f64) -> Evidence {
        Evidence { score, score_at_detection: at, offset: Vector2::new(dx, dy) }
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
}
