//! The run loop (`ellitrack::run::run`) driven by an in-memory source and in-memory sinks: no
//! video file, no CSV. What it must do for any source: every frame once and in order, the
//! sinks finished once with the summary, nothing finished when the run fails, and a clean stop
//! between frames when interrupted.

use ellitrack::config::Config;
use ellitrack::geometry::BBox;
use ellitrack::io::sinks::{ResultSink, Summary};
use ellitrack::io::video::{Frame, FrameSink, FrameSource};
use ellitrack::run::{run, Job, OpenFrameSink};
use ellitrack::synth::{Scenario, SynthOptions};
use ellitrack::track::FrameResult;
use opencv::core::Mat;
use opencv::prelude::*;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// Frames rendered on demand from a synthetic scenario; fails at `fail_at` if set, and sets
/// `interrupt_at` (the flag a signal would set) when that frame has been read.
struct SynthSource {
    sc: Scenario,
    next: usize,
    fail_at: Option<usize>,
    interrupt_at: Option<(usize, Arc<AtomicBool>)>,
    /// Frames in this range repeat the image of its first frame (a frozen camera feed), their
    /// times going on.
    freeze: std::ops::Range<usize>,
    frozen: Mat,
}

impl FrameSource for SynthSource {
    fn read(&mut self, frame: &mut Frame) -> ellitrack::Result<bool> {
        if self.next >= self.sc.len() {
            return Ok(false);
        }
        if self.fail_at == Some(self.next) {
            return Err(ellitrack::Error::input("memory", format!("frame {} is damaged", self.next + 1)));
        }
        if self.freeze.contains(&self.next) && self.next > self.freeze.start {
            self.frozen.copy_to(&mut frame.image).unwrap();
        } else {
            self.sc.render(self.next, &mut frame.image)?;
            if self.next == self.freeze.start {
                frame.image.copy_to(&mut self.frozen).unwrap();
            }
        }
        frame.index = self.next;
        frame.time_s = self.next as f64 / self.sc.opts.fps;
        self.next += 1;
        if let Some((k, flag)) = &self.interrupt_at {
            if self.next == *k {
                flag.store(true, Ordering::SeqCst);
            }
        }
        Ok(true)
    }
    fn fps(&self) -> f64 {
        self.sc.opts.fps
    }
    fn len_hint(&self) -> Option<usize> {
        Some(self.sc.len())
    }
}

#[derive(Default)]
struct Recorded {
    results: Vec<FrameResult>,
    finished: usize,
    summary_json: String,
    frames_drawn: usize,
    frame_size: Option<(i32, i32)>,
    frames_finished: usize,
}

struct MemorySink(Arc<Mutex<Recorded>>);

impl ResultSink for MemorySink {
    fn path(&self) -> &Path {
        Path::new("memory")
    }
    fn write(&mut self, r: &FrameResult) -> std::io::Result<()> {
        self.0.lock().unwrap().results.push(r.clone());
        Ok(())
    }
    fn finish(self: Box<Self>, summary: &dyn Summary) -> std::io::Result<()> {
        let mut buf = Vec::new();
        summary.write_json(&mut buf)?;
        let mut rec = self.0.lock().unwrap();
        rec.finished += 1;
        rec.summary_json = String::from_utf8(buf).unwrap();
        Ok(())
    }
}

struct MemoryFrames(Arc<Mutex<Recorded>>);

impl FrameSink for MemoryFrames {
    fn write(&mut self, image: &Mat) -> ellitrack::Result<()> {
        let mut rec = self.0.lock().unwrap();
        rec.frames_drawn += 1;
        rec.frame_size = Some((image.cols(), image.rows()));
        Ok(())
    }
    fn finish(self: Box<Self>) -> ellitrack::Result<()> {
        self.0.lock().unwrap().frames_finished += 1;
        Ok(())
    }
}

fn job(sc: &Scenario, rec: &Arc<Mutex<Recorded>>, draw: bool) -> Job {
    let t = sc.truth()[0];
    let frames: Vec<OpenFrameSink> = if draw {
        let r = rec.clone();
        vec![Box::new(move |_size| Ok(Box::new(MemoryFrames(r)) as Box<dyn FrameSink>))]
    } else {
        vec![]
    };
    Job {
        input: "memory".into(),
        init_box: Some(BBox::new(t.box_x, t.box_y, t.box_w, t.box_h)),
        compare: false,
        gt: Some(sc.truth().iter().map(|t| Some(BBox::new(t.box_x, t.box_y, t.box_w, t.box_h))).collect()),
        results: vec![Box::new(MemorySink(rec.clone()))],
        frames,
        progress: false,
        frames_done: None,
        more: Vec::new(),
    }
}

fn scenario(frames: usize) -> Scenario {
    Scenario::new(SynthOptions { frames, seed: 3, ..SynthOptions::default() }).unwrap()
}

#[test]
fn every_frame_once_in_order_then_the_sinks_finish_once_with_the_summary() {
    let sc = scenario(40);
    let (w, h) = (sc.opts.width, sc.opts.height);
    let rec = Arc::new(Mutex::new(Recorded::default()));
    let counted = Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let j = Job { frames_done: Some(counted.clone()), ..job(&sc, &rec, true) };
    let truth = sc.truth().to_vec();
    let source = SynthSource { sc, next: 0, fail_at: None, interrupt_at: None, freeze: 0..0, frozen: Mat::default() };
    let s = run(Config::default(), Box::new(source), j, &AtomicBool::new(false)).unwrap();
    let rec = rec.lock().unwrap();
    assert_eq!(s.frames, 40);
    assert_eq!(counted.load(Ordering::SeqCst), 40, "the live frame counter");
    assert!(!s.interrupted);
    let idx: Vec<usize> = rec.results.iter().map(|r| r.index).collect();
    assert_eq!(idx, (0..40).collect::<Vec<_>>());
    assert_eq!(rec.finished, 1);
    assert_eq!((rec.frames_drawn, rec.frames_finished, rec.frame_size), (40, 1, Some((w, h))));
    // The summary the sink got is the one returned: its frame count and status counts.
    let v: serde_json::Value = serde_json::from_str(&rec.summary_json).unwrap();
    assert_eq!(v["frames"], 40);
    let counted: u64 = v["statuses"].as_object().unwrap().values().map(|n| n.as_u64().unwrap()).sum();
    assert_eq!(counted, 40);
    assert_eq!(v["metrics"]["frames"], 40);
    // And the results are the tracker's: the guarantee holds on this clean synthetic clip.
    for (r, t) in rec.results.iter().zip(&truth) {
        let e = r.estimate.expect("tracked throughout");
        let c = nalgebra::Vector2::new(t.cx, t.cy);
        assert!(e.ellipse_in_image.mahalanobis2(&c) <= 1.0 + 1e-6, "frame {}: truth outside", r.index + 1);
    }
}

#[test]
fn a_source_failing_mid_run_fails_the_run_and_finishes_no_sink() {
    let sc = scenario(30);
    let rec = Arc::new(Mutex::new(Recorded::default()));
    let j = job(&sc, &rec, true);
    let source =
        SynthSource { sc, next: 0, fail_at: Some(12), interrupt_at: None, freeze: 0..0, frozen: Mat::default() };
    let e = run(Config::default(), Box::new(source), j, &AtomicBool::new(false)).unwrap_err().to_string();
    assert!(e.contains("frame 13 is damaged"), "{e}");
    let rec = rec.lock().unwrap();
    assert_eq!(rec.results.len(), 12);
    assert_eq!((rec.finished, rec.frames_finished), (0, 0), "a failed run must not complete its outputs");
}

#[test]
fn an_interrupt_stops_between_frames_and_completes_the_outputs_for_the_frames_done() {
    let sc = scenario(60);
    let rec = Arc::new(Mutex::new(Recorded::default()));
    let flag = Arc::new(AtomicBool::new(false));
    let j = job(&sc, &rec, false);
    // The flag is set once frame 20 has been read; by then the tracker may be as far back as
    // frame 16: three frames queued (run.rs's FRAMES_IN_FLIGHT) and the one the reader holds.
    let source = SynthSource {
        sc,
        next: 0,
        fail_at: None,
        interrupt_at: Some((20, flag.clone())),
        freeze: 0..0,
        frozen: Mat::default(),
    };
    let s = run(Config::default(), Box::new(source), j, &flag).unwrap();
    let rec = rec.lock().unwrap();
    assert!(s.interrupted);
    assert!(s.frames < 60 && s.frames >= 16, "stopped after {} frames", s.frames);
    assert_eq!(rec.results.len(), s.frames);
    assert_eq!(rec.finished, 1);
    assert_eq!(rec.frames_drawn, 0, "nothing drawn without a frame sink");
}

/// A frozen feed: frames 16–21 repeat frame 16's image while time goes on. The tracker must not
/// update on them (a detection there would pin the target where it was) — they coast, the set
/// growing by the process bound — and the true centre, moving on all the while, stays in every
/// frame's set, through the block and after it; the first fresh frame updates again.
#[test]
fn a_frozen_block_coasts_and_the_truth_stays_in_the_set() {
    let sc = scenario(45);
    let rec = Arc::new(Mutex::new(Recorded::default()));
    let j = job(&sc, &rec, false);
    let truth = sc.truth().to_vec();
    let source = SynthSource { sc, next: 0, fail_at: None, interrupt_at: None, freeze: 15..21, frozen: Mat::default() };
    run(Config::default(), Box::new(source), j, &AtomicBool::new(false)).unwrap();
    let rec = rec.lock().unwrap();
    assert_eq!(rec.results.len(), 45);
    for (r, t) in rec.results.iter().zip(&truth) {
        let e = r.estimate.expect("tracked throughout");
        let c = nalgebra::Vector2::new(t.cx, t.cy);
        assert!(e.ellipse_in_image.mahalanobis2(&c) <= 1.0 + 1e-6, "frame {}: truth outside", r.index + 1);
        if (16..21).contains(&r.index) {
            assert_eq!(r.status.as_str(), "coast", "frame {}: a repeated image", r.index + 1);
            assert!(r.detection.is_none());
        }
    }
    let area = |k: usize| rec.results[k].estimate.unwrap().ellipse_in_image.area();
    assert!((16..21).all(|k| area(k) > area(k - 1)), "the set grows through the block");
    assert_eq!(rec.results[14].status.as_str(), "update");
    assert_eq!(rec.results[21].status.as_str(), "update", "the first fresh frame updates");
}
