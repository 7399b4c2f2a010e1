//! Several vehicles at once: one camera-motion measurement per frame with every target kept out
//! of it, and one [`Tracker`] per target on that shared motion.
//!
//! ```text
//! Frame ─▶ grey ─▶ EgoMotion (every target's box kept out) ─▶ CameraMotion
//!       ─▶ Tracker 1 … Tracker n (each: predict, detect, premise, lifecycle) ─▶ FrameResult each
//! ```
//!
//! Each target keeps its own set, detector, memory and status; what they share is the camera
//! (one scene frame for all, so their sets and world coordinates are comparable), that none of
//! them is taken for background, and that a lost one's restart never takes another's vehicle (a
//! look-alike): a find within a box of a running track's last box is no find. With one target
//! the results are [`Tracker`]'s, value for value.

use super::{to_grey, Lookahead, Tracker, TrackerOptions};
use crate::config::Config;
use crate::error::{Error, Result};
use crate::geometry::BBox;
use crate::io::video::Frame;
use crate::track::FrameResult;
use crate::vision::egomotion::EgoMotion;
use opencv::core::Mat;

/// Trackers of several targets on one camera: value in (a frame), a value per target out.
pub struct MultiTracker {
    ego: EgoMotion,
    grey: Mat,
    targets: Vec<Tracker>,
}

impl MultiTracker {
    /// One target per seed box of the first frame (in order: result `k` of every frame is
    /// target `k`'s), all with `cfg` and `opts` (whose own `init_box` is not used).
    pub fn new(cfg: Config, opts: TrackerOptions, seeds: &[BBox]) -> Result<Self> {
        if seeds.is_empty() {
            return Err(Error::input("targets", "at least one seed box is needed"));
        }
        let targets = seeds
            .iter()
            .map(|b| Tracker::new(cfg.clone(), TrackerOptions { init_box: Some(*b), ..opts.clone() }))
            .collect::<Result<Vec<_>>>()?;
        Ok(Self { ego: EgoMotion::new(cfg.egomotion.clone()), grey: Mat::default(), targets })
    }

    /// The number of targets.
    pub fn len(&self) -> usize {
        self.targets.len()
    }

    /// Always false: there is at least one target.
    pub fn is_empty(&self) -> bool {
        self.targets.is_empty()
    }

    /// Replaces target `k`'s seed box before the first frame (e.g. clipped to the frame).
    pub fn replace_init_box(&mut self, k: usize, b: BBox) {
        if let Some(t) = self.targets.get_mut(k) {
            t.replace_init_box(b);
        }
    }

    /// Processes one frame: the camera's motion with every target's last box kept out, then
    /// each target on it. Result `k` is target `k`'s.
    pub fn process(&mut self, frame: &Frame) -> Result<Vec<FrameResult>> {
        to_grey(frame, &mut self.grey)?;
        let kept_out: Vec<BBox> = self.targets.iter().filter_map(Tracker::kept_out).collect();
        let camera = self.ego.update(&self.grey, &kept_out)?;
        let claimed: Vec<Option<BBox>> = self.targets.iter().map(Tracker::claimed).collect();
        let others = |k: usize| claimed.iter().enumerate().filter(|(j, _)| *j != k).filter_map(|(_, b)| *b).collect();
        self.targets
            .iter_mut()
            .enumerate()
            .map(|(k, t)| t.process_shared(frame, &self.grey, camera, others(k)))
            .collect()
    }

    /// [`Tracker::lookahead`] of every target, in order.
    pub fn lookahead(&self, horizon_s: f64) -> Result<Vec<Option<Lookahead>>> {
        self.targets.iter().map(|t| t.lookahead(horizon_s)).collect()
    }

    /// Target `k`'s tracker.
    pub fn target(&self, k: usize) -> Option<&Tracker> {
        self.targets.get(k)
    }
}
