//! The per-frame tracker: the vision front end (camera motion, the configured detector, the
//! long-term memory) around the pure lifecycle.
//!
//! ```text
//! Frame ─▶ grey ─▶ EgoMotion (scene_from_image) ─▶ Lifecycle::predict (scene) ─▶ gate (image)
//!       ─▶ Detector candidates (+ the memory's) ─▶ Lifecycle::step: consistent with the set?
//!          premise verified? ─▶ update / outlier / coast / reset / uncertain / lost
//!       ─▶ FrameResult (image px)
//! ```

pub mod lifecycle;
pub mod multi;
pub mod premise;
pub mod result;

use crate::config::Config;
use crate::error::{CvContext, Error, Result};
use crate::geometry::{Affine2, BBox, CameraMotion, Homography};
use crate::io::video::Frame;
use crate::vision::detect::{self, DetectInput, Detector};
use crate::vision::egomotion::EgoMotion;
use crate::vision::memory::Memory;
use crate::vision::moving::MotionCheck;
use lifecycle::{restarts_clear_of_edge, FrontEnd, Lifecycle, Step, View};
pub use multi::MultiTracker;
use nalgebra::Vector2;
use opencv::core::Mat;
use opencv::imgproc;
use opencv::prelude::*;
use premise::Evidence;
pub use result::{
    Detection, FrameResult, Gate, Lookahead, PremiseFinding, PremiseReport, TargetEstimate, TrackStatus, WorldEstimate,
};

/// Options beyond the config file.
#[derive(Debug, Clone, Default)]
pub struct TrackerOptions {
    /// Frame rate of the input (sets the model's dt).
    pub fps: f64,
    /// Seed box in the first frame (OTB protocol); without it the motion detector acquires.
    pub init_box: Option<BBox>,
    /// Also run the Kalman baseline on the same detections.
    pub compare: bool,
}

/// The per-frame tracker: value in (a frame), value out (a [`FrameResult`]).
pub struct Tracker {
    cfg: Config,
    opts: TrackerOptions,
    life: Lifecycle,
    ego: EgoMotion,
    /// The configured detector (the registry's [`detect::detector_name`]).
    detector: Box<dyn Detector>,
    /// Finds a first target when the detector cannot without a seed (moving blobs).
    acquirer: Option<Box<dyn Detector>>,
    memory: Memory,
    grey: Mat,
    /// The previous frame's grey image (a frame that repeats it brings no new information).
    prev_grey: Mat,
    diff: Mat,
    /// The premise's motion check on the camera-compensated frames (None when it is off:
    /// `tracking.motion_dispute_min_ratio` = 0).
    motion: Option<MotionCheck>,
    /// The last estimated box, kept out of the camera-motion estimate.
    last_box: Option<BBox>,
    acquire_history: Vec<Detection>,
    frames_seen: usize,
    /// Whole-frame searches after a loss, counted; the last one's find that passed every check
    /// (its search's number, the find, and how many searches in a row found it, each within a
    /// box of the one before: `tracking.reacquire_finds`), forgotten while a track runs.
    searches: u64,
    last_find: Option<(u64, Detection, u32)>,
    /// `[world] homography`: the ground plane's metres from the scene's pixels.
    world: Option<Homography>,
    /// The last frame's camera motion into the scene and status (for [`Self::lookahead`]).
    last_frame: Option<(Affine2, TrackStatus)>,
    /// Several vehicles at once: the others' boxes as this frame starts ([`MultiTracker`]). A
    /// restart never takes one of them: a find within a box of another's centre is no find.
    taken: Vec<BBox>,
}

/// `frame`'s grey image into `grey`; an error naming the frame unless it is 8-bit BGR.
pub(crate) fn to_grey(frame: &Frame, grey: &mut Mat) -> Result<()> {
    let img = &frame.image;
    if img.empty() || img.typ() != opencv::core::CV_8UC3 {
        return Err(Error::input(format!("frame {}", frame.index + 1), "expected a non-empty 8-bit BGR image"));
    }
    imgproc::cvt_color(img, grey, imgproc::COLOR_BGR2GRAY, 0).cv("converting to grey")
}

/// A blob must stay within this share of its short side (at least 4 px) between frames to
/// count as the same candidate during acquisition.
const ACQUIRE_PERSISTENCE: f64 = 0.5;

/// A frame none of whose grey levels differs from the previous frame's by more than this repeats
/// it (a frozen or duplicated frame; re-encoding leaves a level or two of noise).
const FROZEN_MAX_DIFF: f64 = 3.0;

impl Tracker {
    pub fn new(cfg: Config, opts: TrackerOptions) -> Result<Self> {
        if !(opts.fps.is_finite() && opts.fps > 0.0) {
            return Err(Error::input("frame rate", format!("must be positive, got {}", opts.fps)));
        }
        cfg.validate("configuration")?;
        let detector = detect::build(detect::detector_name(&cfg.detector), &cfg.detector)?;
        let acquirer = if detector.acquires() { None } else { Some(detect::build("motion", &cfg.detector)?) };
        let motion = (cfg.tracking.motion_dispute_min_ratio > 0.0).then(MotionCheck::default);
        let cfg_world = cfg.world.map();
        Ok(Self {
            life: Lifecycle::new(&cfg, opts.compare, opts.fps)?,
            ego: EgoMotion::new(cfg.egomotion.clone()),
            memory: Memory::new(&cfg),
            detector,
            acquirer,
            cfg,
            opts,
            grey: Mat::default(),
            prev_grey: Mat::default(),
            diff: Mat::default(),
            motion,
            last_box: None,
            acquire_history: Vec::new(),
            searches: 0,
            last_find: None,
            frames_seen: 0,
            world: cfg_world,
            last_frame: None,
            taken: Vec::new(),
        })
    }

    /// Where the target can be `horizon_s` seconds after the last processed frame, under the
    /// model's bounds and no measurement (the set-membership prediction over that time; for
    /// `kalman` its 99% region): for a closed pan loop, the set to keep in view over the
    /// loop's latency. It holds the target's position then whenever the last frame vouched for
    /// its set (`vouched`) and the bounds hold until then. `None` before the first frame or
    /// without a track; an error for a horizon that is not a positive time.
    pub fn lookahead(&self, horizon_s: f64) -> Result<Option<Lookahead>> {
        let Some((scene_from_image, status)) = self.last_frame else { return Ok(None) };
        let Some(scene) = self.life.lookahead(horizon_s)? else { return Ok(None) };
        let image_from_scene = scene_from_image.inverse().unwrap_or_default();
        Ok(Some(Lookahead {
            horizon_s,
            scene,
            in_last_image: scene.transformed(&image_from_scene),
            world: self.world.as_ref().and_then(|h| h.map_ellipse(&scene)),
            vouched: status.vouches(),
        }))
    }

    /// Replaces the seed box before the first frame (e.g. clipped to the frame).
    pub fn replace_init_box(&mut self, b: BBox) {
        if self.frames_seen == 0 {
            self.opts.init_box = Some(b);
        }
    }

    /// Processes one frame.
    pub fn process(&mut self, frame: &Frame) -> Result<FrameResult> {
        to_grey(frame, &mut self.grey)?;
        // Camera motion, leaving out where the target is expected.
        let camera: CameraMotion = self.ego.update(&self.grey, self.last_box.as_slice())?;
        self.process_moved(frame, camera)
    }

    /// The box kept out of the camera-motion estimate: the last estimate's (kept through a
    /// loss: the camera usually still points at the target).
    pub fn kept_out(&self) -> Option<BBox> {
        self.last_box
    }

    /// The box another vehicle's restart may not take: the last estimate's while the track
    /// runs (not `lost`).
    pub fn claimed(&self) -> Option<BBox> {
        self.last_box.filter(|_| self.life.active())
    }

    /// Processes one frame whose grey image is `grey` and whose camera motion was measured
    /// elsewhere (several targets share one measurement, each kept out of it), with `taken` the
    /// other vehicles' boxes.
    pub(crate) fn process_shared(
        &mut self,
        frame: &Frame,
        grey: &Mat,
        camera: CameraMotion,
        taken: Vec<BBox>,
    ) -> Result<FrameResult> {
        grey.copy_to(&mut self.grey).cv("copying the grey frame")?;
        self.taken = taken;
        self.process_moved(frame, camera)
    }

    /// Whether `b` is another vehicle's: its centre within a box of another's centre on both
    /// axes.
    fn taken_by_another(&self, b: &BBox) -> bool {
        let (cx, cy) = b.centre();
        self.taken.iter().any(|o| {
            let (ox, oy) = o.centre();
            (cx - ox).abs() <= o.w && (cy - oy).abs() <= o.h
        })
    }

    /// The rest of [`Self::process`], with `self.grey` this frame's and its camera motion.
    fn process_moved(&mut self, frame: &Frame, camera: CameraMotion) -> Result<FrameResult> {
        let img = &frame.image;
        let (fw, fh) = (img.cols(), img.rows());
        let view = View::new(camera.scene_from_image, fw as f64, fh as f64)
            .with_camera_measured(camera.stage.measured())
            .with_camera_bound(camera.bound_px);
        let grey = std::mem::take(&mut self.grey);
        let input = DetectInput {
            bgr: img,
            grey: &grey,
            image_from_prev: camera.image_from_prev,
            roll_from_prev: camera.roll_rad,
        };
        let first_frame = self.frames_seen == 0;
        self.frames_seen += 1;
        self.life.follow_time_step(frame.time_s);

        let frozen = !first_frame && self.repeats_previous(&grey)?;
        let (mut premise, mut strip, mut strip_across) = (None, None, None);
        let (step, predicted_in_image) = if self.life.active() {
            let (step, predicted) = if frozen {
                let (predicted, _) = self.life.predict(&view)?;
                (self.life.step_frozen(&view)?, predicted)
            } else {
                let stepped = self.track_frame(&input, &view)?;
                premise = self.life.take_report();
                strip = self.life.take_strip();
                strip_across = self.life.take_strip_across();
                stepped
            };
            (step, Some(predicted))
        } else if frozen {
            // Nothing to acquire on a repeated image: a blob "persisting" over it is no evidence.
            (Step { status: TrackStatus::Lost, accepted: None }, None)
        } else {
            (self.start_or_acquire(&input, &view, first_frame)?, None)
        };
        let (status, accepted) = (step.status, step.accepted);
        let (mut estimate, mut compare) = self.life.estimates(status, &view);
        // The tracked size is along the detector's box axes; what is reported (and kept out of
        // the camera's motion) is the image-axis box holding it.
        let angle = self.detector.box_angle();
        if angle != 0.0 {
            for e in estimate.iter_mut().chain(compare.iter_mut()) {
                let (cx, cy) = e.bbox.centre();
                e.bbox = BBox::from_centre_turned(cx, cy, e.bbox.w, e.bbox.h, angle);
            }
        }
        // Kept through a loss: the camera usually still points at the target, which must stay
        // out of the ego-motion estimate.
        if let Some(e) = &estimate {
            self.last_box = Some(e.bbox);
        }
        if !frozen {
            self.end_frame(&input)?;
        }
        // This frame's grey becomes the previous one; the old previous buffer is reused next frame.
        self.grey = std::mem::replace(&mut self.prev_grey, grey);
        let world = self.world.as_ref().and_then(|h| estimate.as_ref().and_then(|e| WorldEstimate::of(e, &camera, h)));
        self.last_frame = Some((camera.scene_from_image, status));
        Ok(FrameResult {
            index: frame.index,
            time_s: frame.time_s,
            status,
            detection: accepted.map(|d| d.bbox),
            detection_score: accepted.map(|d| d.score),
            estimate,
            predicted_in_image,
            compare,
            camera,
            premise,
            strip,
            strip_across,
            size_doubt: self.life.size_doubt(),
            frame_width: fw,
            frame_height: fh,
            world,
            lookahead: None,
        })
    }

    /// True when `grey` repeats the previous frame: no pixel differs by more than
    /// FROZEN_MAX_DIFF grey levels (a frozen or duplicated frame, re-encoded). A moving target
    /// or camera changes some pixels by far more; a scene in which truly nothing moves gives no
    /// information about the target either.
    fn repeats_previous(&mut self, grey: &Mat) -> Result<bool> {
        if self.prev_grey.empty() || self.prev_grey.size().cv("frame size")? != grey.size().cv("frame size")? {
            return Ok(false);
        }
        opencv::core::absdiff(grey, &self.prev_grey, &mut self.diff).cv("comparing with the previous frame")?;
        let mut max = 0.0;
        opencv::core::min_max_loc(&self.diff, None, Some(&mut max), None, None, &opencv::core::no_array())
            .cv("comparing with the previous frame")?;
        Ok(max <= FROZEN_MAX_DIFF)
    }

    /// No track yet or lost: start on the seed box (first frame), or acquire one.
    fn start_or_acquire(&mut self, input: &DetectInput<'_>, view: &View, first_frame: bool) -> Result<Step> {
        let lost = Step { status: TrackStatus::Lost, accepted: None };
        let (b, status, accepted) = match (first_frame, self.opts.init_box) {
            (true, Some(b)) => (b, TrackStatus::Init, Detection::from_box(b, 1.0)),
            (true, None) | (false, _) => {
                let Some(d) = self.acquire(input)? else { return Ok(lost) };
                let st = if self.opts.init_box.is_none() && !self.life.ever_started() {
                    TrackStatus::Init
                } else {
                    TrackStatus::Reset
                };
                (d.bbox, st, d)
            }
        };
        let mut eyes = Eyes::new(input, &mut self.detector, &mut self.memory, &mut self.acquire_history, &self.cfg)
            .with_motion(&self.prev_grey, self.motion.as_mut());
        self.life.start(&mut eyes, view, &b, status)?;
        Ok(Step { status, accepted: Some(accepted) })
    }

    /// A running track: predict, detect in the gate (and let the memory look when evidence has
    /// been missing), then the lifecycle's step. Returns it and the predicted ellipse (image px).
    fn track_frame(&mut self, input: &DetectInput<'_>, view: &View) -> Result<(Step, crate::geometry::Ellipse2)> {
        // A find made before the track ran again is no evidence for the next loss.
        self.last_find = None;
        self.life.set_box_angle(self.detector.box_angle());
        let (pred_img, gate) = self.life.predict(view)?;
        let mut candidates = self.detector.detect(input, Some(&gate))?;
        if self.life.wants_memory() {
            // Without verified evidence the detector may be what drifted: let the verified
            // memory look for the target in the gate as well (a strong match only, as for a
            // whole-frame re-acquisition).
            let size = self.life.box_size();
            if let Some(d) = self.memory.candidate(self.detector.as_mut(), input, &gate, size)? {
                candidates.push(d);
            }
        }
        if self.life.uncertain_search_due() {
            if let Some(d) = self.search_around(input, &gate)? {
                candidates.push(d);
            }
        }
        let mut eyes = Eyes::new(input, &mut self.detector, &mut self.memory, &mut self.acquire_history, &self.cfg)
            .with_motion(&self.prev_grey, self.motion.as_mut());
        Ok((self.life.step(&mut eyes, view, candidates)?, pred_img))
    }

    /// No longer vouched for: the anchor in every pose, at `uncertain_search_scales` × the
    /// tracked size, in the gate widened by the box on each side (the detector may have drifted
    /// off the target, or the target turned away from the anchor's pose). A match of at least
    /// `reacquire_min_score`, clear of the frame's edge ([`lifecycle::restarts_clear_of_edge`])
    /// and with the first frame's colours, turns the anchor to it and is a candidate.
    fn search_around(&mut self, input: &DetectInput<'_>, gate: &Gate) -> Result<Option<Detection>> {
        let scales = &self.cfg.tracking.uncertain_search_scales;
        if scales.is_empty() {
            return Ok(None);
        }
        let size = self.life.box_size();
        let window = Gate { centre: gate.centre, half: gate.half + Vector2::new(size.0, size.1) };
        let Some(found) = self.memory.search_poses(input, &window, size, scales)? else { return Ok(None) };
        let b = BBox::from_centre(found.centre.x, found.centre.y, found.size.0, found.size.1);
        let (w, h) = (input.grey.cols() as f64, input.grey.rows() as f64);
        if found.score < self.cfg.detector.reacquire_min_score
            || !restarts_clear_of_edge(&b, w, h)
            || self.taken_by_another(&b)
        {
            return Ok(None);
        }
        if !self.memory.has_first_colours(input, &b)? {
            return Ok(None);
        }
        Ok(Some(self.memory.adopt(&found)))
    }

    /// Finds a target to start on. With a template (after a loss) only the appearance detector
    /// may re-acquire, by a whole-frame search scoring at least `reacquire_min_score`: a motion
    /// blob would replace the learned appearance by whatever moved. Without one (no `--init-box`),
    /// the largest blob that stayed near the same place for `acquire_frames` frames (motion, or
    /// colour for the colour detector). Candidates must lie wholly inside the frame, a
    /// re-acquisition's clear of its edge ([`lifecycle::restarts_clear_of_edge`]).
    fn acquire(&mut self, input: &DetectInput<'_>) -> Result<Option<Detection>> {
        let (w, h) = (input.grey.cols() as f64, input.grey.rows() as f64);
        let inside = |d: &Detection| d.bbox.inside(w, h);
        if !self.detector.acquires() && self.memory.is_seeded(self.detector.as_mut()) {
            // A whole-frame search is costly: while lost, try every `reacquire_every` frames.
            if !self.life.reacquire_due() {
                return Ok(None);
            }
            return self.search_frame(input);
        }
        let mut found = match self.acquirer.as_mut() {
            Some(a) => a.detect(input, None)?,
            None => self.detector.detect(input, None)?,
        };
        found.retain(|d| inside(d) && !self.taken_by_another(&d.bbox));
        found.sort_by(|a, b| b.bbox.area().total_cmp(&a.bbox.area()));
        let Some(best) = found.into_iter().next() else {
            self.acquire_history.clear();
            return Ok(None);
        };
        // Persistence: the blob's centre moved less than half its size since the last frame.
        if let Some(last) = self.acquire_history.last() {
            let moved = (best.centre - last.centre).norm();
            if moved > ACQUIRE_PERSISTENCE * best.bbox.w.min(best.bbox.h).max(4.0) {
                self.acquire_history.clear();
            }
        }
        self.acquire_history.push(best);
        if self.acquire_history.len() >= self.cfg.detector.acquire_frames as usize {
            Ok(Some(best))
        } else {
            Ok(None)
        }
    }

    /// The learning template's whole-frame search after a loss. Its find must score at least
    /// `reacquire_min_score`, lie clear of the frame's edge, have the first frame's colours (the
    /// premise's colour check) and, with `restart_unique`, no look-alike as good
    /// ([`Self::rivalled_in_frame`]): lost, the window the target could be in is the whole
    /// frame. And it must be found again: `reacquire_finds` searches in a row (one every
    /// `reacquire_every` frames) found it, each within a box of the one before. With the target
    /// out of sight, the best match anywhere can be a patch of road that scores as well, once;
    /// the target, seen, is found where it went.
    fn search_frame(&mut self, input: &DetectInput<'_>) -> Result<Option<Detection>> {
        let (w, h) = (input.grey.cols() as f64, input.grey.rows() as f64);
        self.searches += 1;
        let mut found = self.memory.search_frame(self.detector.as_mut(), input)?;
        let min_score = self.cfg.detector.reacquire_min_score;
        found.retain(|d| {
            d.score >= min_score && restarts_clear_of_edge(&d.bbox, w, h) && !self.taken_by_another(&d.bbox)
        });
        let mut find = None;
        for d in found {
            if self.memory.has_first_colours(input, &d.bbox)? {
                find = (!self.rivalled_in_frame(input, &d)?).then_some(d);
                break;
            }
        }
        let before = self.last_find.take();
        let Some(d) = find else { return Ok(None) };
        let streak = match before {
            Some((at, p, n))
                if at + 1 == self.searches && (p.centre - d.centre).abs().max() <= p.bbox.w.max(p.bbox.h) =>
            {
                n + 1
            }
            _ => 1,
        };
        self.last_find = Some((self.searches, d, streak));
        Ok((streak >= self.cfg.tracking.reacquire_finds).then_some(d))
    }

    /// With `restart_unique`: whether a re-acquisition on `d`, a find of the whole-frame search,
    /// is ambiguous. The learning template found it: it is when that search saw a place a box or
    /// more away within `verify_margin` of `d`'s score. The anchor is asked too (the lifecycle's
    /// rival check, over the whole frame) where it recognises `d` as strongly as a
    /// re-acquisition needs (`detector.reacquire_min_score`): a first frame's template that
    /// matches the target weakly (it has since changed, shrunk, or turned) matches the road
    /// about as well, and its map then says nothing about `d` (Car1 after a loss: the anchor
    /// at 0.50–0.78 on the car, 0.68–0.82 on the road).
    fn rivalled_in_frame(&mut self, input: &DetectInput<'_>, d: &Detection) -> Result<bool> {
        let t = &self.cfg.tracking;
        if !t.restart_unique {
            return Ok(false);
        }
        let own = self.memory.search_frame_rival(self.detector.as_mut(), input, d)?;
        if premise::ambiguous(t, own.map(|away| (d.score, away))) {
            return Ok(true);
        }
        let (w, h) = (input.grey.cols() as f64, input.grey.rows() as f64);
        let frame = Gate { centre: Vector2::new(w / 2.0, h / 2.0), half: Vector2::new(w / 2.0, h / 2.0) };
        let anchor = self.memory.rival(input, d, &frame, (d.bbox.w, d.bbox.h))?;
        let recognised = anchor.is_some_and(|(at, _)| at >= self.cfg.detector.reacquire_min_score);
        Ok(recognised && premise::ambiguous(t, anchor))
    }

    fn end_frame(&mut self, input: &DetectInput<'_>) -> Result<()> {
        self.detector.end_frame(input)?;
        // The acquirer needs the previous frame only while it may be asked: with no template
        // yet, or while lost.
        let needed = !self.memory.is_seeded(self.detector.as_mut()) || !self.life.active();
        if let (true, Some(a)) = (needed, self.acquirer.as_mut()) {
            a.end_frame(input)?;
        }
        Ok(())
    }
}

/// The vision front end as the lifecycle sees it, for one frame.
struct Eyes<'a, 'f> {
    input: &'a DetectInput<'f>,
    detector: &'a mut dyn Detector,
    memory: &'a mut Memory,
    acquire_history: &'a mut Vec<Detection>,
    scale_smoothing: f64,
    /// The previous frame's grey image and the motion check, when the check is on.
    motion: Option<(&'a Mat, &'a mut MotionCheck)>,
}

impl<'a, 'f> Eyes<'a, 'f> {
    fn new(
        input: &'a DetectInput<'f>,
        detector: &'a mut Box<dyn Detector>,
        memory: &'a mut Memory,
        acquire_history: &'a mut Vec<Detection>,
        cfg: &Config,
    ) -> Self {
        let scale_smoothing = cfg.detector.scale_smoothing;
        Self { input, detector: detector.as_mut(), memory, acquire_history, scale_smoothing, motion: None }
    }

    /// The premise's motion check against `prev_grey` (the previous frame), when it is on.
    fn with_motion(mut self, prev_grey: &'a Mat, check: Option<&'a mut MotionCheck>) -> Self {
        self.motion = check.map(|c| (prev_grey, c));
        self
    }
}

impl FrontEnd for Eyes<'_, '_> {
    fn evidence(&mut self, d: &Detection, sigma: Vector2<f64>, box_size: (f64, f64)) -> Result<Option<Evidence>> {
        let Some(mut e) = self.memory.evidence(self.detector, self.input, d, sigma, box_size)? else { return Ok(None) };
        if let Some((prev, check)) = self.motion.as_mut() {
            e.motion = check.measure(prev, self.input.grey, &self.input.image_from_prev, &d.bbox)?;
        }
        Ok(Some(e))
    }

    fn rival(&mut self, d: &Detection, window: &Gate, box_size: (f64, f64)) -> Result<Option<(f64, f64)>> {
        self.memory.restart_rival(self.detector, self.input, d, window, box_size)
    }

    fn start(&mut self, b: &BBox, status: TrackStatus, box_size: (f64, f64)) -> Result<()> {
        self.memory.start(self.detector, self.input, b, status, box_size)?;
        self.detector.seed(self.input, b)?;
        self.acquire_history.clear();
        Ok(())
    }

    fn accepted(&mut self, d: &Detection, box_size: (f64, f64)) -> Result<(f64, f64)> {
        self.detector.accepted(self.input, d)?;
        let size = self.detector.box_size().unwrap_or_else(|| {
            let a = self.scale_smoothing;
            (box_size.0 * (1.0 - a) + d.bbox.w * a, box_size.1 * (1.0 - a) + d.bbox.h * a)
        });
        self.memory.accepted(self.detector, self.input, d, size)?;
        Ok(size)
    }

    fn size_doubt(&self) -> f64 {
        self.detector.size_doubt()
    }

    fn unverified(&mut self, d: &Detection, box_size: (f64, f64)) -> Result<(f64, f64)> {
        if !self.detector.learns_unverified() {
            return Ok(box_size);
        }
        self.detector.unverified(self.input, d)?;
        let size = self.detector.box_size().unwrap_or(box_size);
        self.memory.unverified(self.input, d, size)?;
        Ok(size)
    }
}
