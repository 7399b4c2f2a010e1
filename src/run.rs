//! The run loop: a [`FrameSource`] → [`Tracker`] → overlay → result sinks and frame sinks, on
//! three threads (decode, track and draw, encode). `run_track` opens the files a `track` command
//! names; [`run`] is the loop itself, over any source and sinks (a test drives it in memory).

use crate::config::Config;
use crate::error::{CvContext, Error, Result};
use crate::eval::{Metrics, MetricsAcc};
use crate::geometry::{BBox, MotionStage};
use crate::io::sinks::{CsvColumns, CsvSink, JsonSummarySink, MotSink, ResultSink};
use crate::io::video::{Frame, FrameSink, FrameSource, PngDirSink, VideoSink};
use crate::track::{FrameResult, MultiTracker, Tracker, TrackerOptions};
use crate::vision::overlay::Overlay;
use opencv::core::{Mat, Size};
use opencv::prelude::*;
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::sync::Arc;

/// What `track` reads and writes.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    pub input: String,
    pub output_clip: Option<PathBuf>,
    pub csv: Option<PathBuf>,
    pub frames_dir: Option<PathBuf>,
    pub summary_json: Option<PathBuf>,
    pub mot: Option<PathBuf>,
    pub init_box: Option<BBox>,
    /// More vehicles tracked at once (`--init-box` again): their seed boxes. Vehicle N's results
    /// go to the CSV and the JSON summary with `.targetN` before the extension ([`target_path`]),
    /// and into the one MOT file with id N.
    pub more_boxes: Vec<BBox>,
    pub fps: Option<f64>,
    pub compare: bool,
    /// Show a progress bar (only when stderr is a terminal).
    pub progress: bool,
    /// OTB ground truth: when given, the summary carries the metrics.
    pub gt: Option<PathBuf>,
    /// Append the extension columns (detection score, camera motion) to the CSV.
    pub csv_extra: bool,
    /// The config file read (an input no output may replace).
    pub config: Option<PathBuf>,
    /// Counts every frame tracked, as it is (a caller's live progress, e.g. `batch`'s bar).
    pub frames_done: Option<Arc<AtomicUsize>>,
}

/// What a run did (the JSON summary).
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunSummary {
    pub input: String,
    pub frames: usize,
    pub width: i32,
    pub height: i32,
    pub fps_input: f64,
    /// Frames processed per second of wall time (decode, track, draw, encode).
    pub fps_processing: f64,
    pub elapsed_s: f64,
    pub statuses: BTreeMap<String, usize>,
    /// Several vehicles tracked at once: the statuses of vehicles 2, 3, … (each one's own
    /// summary has its own `statuses`); absent with one.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub more_statuses: Vec<BTreeMap<String, usize>>,
    /// Frames per premise outcome of the chosen detection (`verified`, or each check it failed;
    /// as `--csv-extra`'s `premise` column), over all frames.
    pub premise: BTreeMap<String, usize>,
    /// How the camera's motion into each frame was measured, and the fine stage's own bound.
    pub camera: CameraSummary,
    pub interrupted: bool,
    pub filter: String,
    pub detector: String,
    pub clip_codec: Option<String>,
    /// OTB metrics, when ground truth was given.
    pub metrics: Option<Metrics>,
    pub config: Config,
}

/// How the camera's motion was measured over a run (`--csv-extra`'s `cam_stage` and
/// `cam_bound_px`, summed up): frames per stage, and the fine stage's own bound on its error at
/// the target on its frames (px), beside the stated one (`filter.ego_bound_px`).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct CameraSummary {
    pub fine: usize,
    pub coarse: usize,
    pub held: usize,
    /// Fine-stage frames whose own bound was above the stated one: the set grew by it.
    pub fine_above_stated: usize,
    /// The own bound's median, 90th percentile and largest value over the fine-stage frames
    /// (`None` without any).
    pub bound_median_px: Option<f64>,
    pub bound_p90_px: Option<f64>,
    pub bound_max_px: Option<f64>,
}

/// The fine stage's own bounds over a run, in memory that does not grow with its length (a live
/// camera runs for days): the count above the stated bound and the largest value exactly, the
/// quantiles from a histogram to two significant digits (HdrHistogram, at 0.001 px: within 1%
/// of the nearest rank's value, and never below it).
struct BoundTally {
    stated_px: f64,
    above: usize,
    max: Option<f64>,
    hist: hdrhistogram::Histogram<u64>,
}

/// The histogram's unit, px.
const BOUND_UNIT_PX: f64 = 0.001;

impl BoundTally {
    fn new(stated_px: f64) -> Self {
        // 0.001 px to 100 km of image: a larger value is counted at the top and still the max.
        let hist = hdrhistogram::Histogram::new_with_bounds(1, 100_000_000, 2).expect("valid bounds");
        Self { stated_px, above: 0, max: None, hist }
    }

    /// One fine-stage frame's bound (px; a non-finite one is not counted).
    fn add(&mut self, bound_px: f64) {
        if !bound_px.is_finite() {
            return;
        }
        self.above += (bound_px > self.stated_px) as usize;
        self.max = Some(self.max.map_or(bound_px, |m| m.max(bound_px)));
        // Rounded up, so a quantile read back is never below the value.
        self.hist.saturating_record((bound_px.max(0.0) / BOUND_UNIT_PX).ceil() as u64);
    }

    /// The nearest rank's value for quantile `q` to the histogram's precision (at most the
    /// largest value); None without any.
    fn quantile(&self, q: f64) -> Option<f64> {
        let max = self.max?;
        Some((self.hist.value_at_quantile(q) as f64 * BOUND_UNIT_PX).min(max))
    }
}

impl CameraSummary {
    /// From the stage of each frame's motion and the fine frames' bounds.
    fn new(stages: [usize; 3], bounds: &BoundTally) -> Self {
        Self {
            fine: stages[0],
            coarse: stages[1],
            held: stages[2],
            fine_above_stated: bounds.above,
            bound_median_px: bounds.quantile(0.5),
            bound_p90_px: bounds.quantile(0.9),
            bound_max_px: bounds.max,
        }
    }
}

/// Opens a frame sink once the frame size is known (on the first annotated frame).
pub type OpenFrameSink = Box<dyn FnOnce(Size) -> Result<Box<dyn FrameSink>> + Send>;

/// What one run reads besides its frames, and where its results go.
pub struct Job {
    /// The input's name, for messages and the summary.
    pub input: String,
    pub init_box: Option<BBox>,
    pub compare: bool,
    /// OTB ground truth, one row per frame: the summary then carries the metrics.
    pub gt: Option<Vec<Option<BBox>>>,
    /// Per-frame results (CSV, MOT, the JSON summary).
    pub results: Vec<Box<dyn ResultSink>>,
    /// Annotated frames (a clip, PNGs); none means nothing is drawn.
    pub frames: Vec<OpenFrameSink>,
    /// Show a progress bar (only when stderr is a terminal).
    pub progress: bool,
    /// Counts every frame tracked, as it is.
    pub frames_done: Option<Arc<AtomicUsize>>,
    /// More vehicles tracked at once beside the first (`init_box`, which they need).
    pub more: Vec<MoreTarget>,
}

/// Another vehicle of a [`Job`], tracked beside the first on the same camera motion.
pub struct MoreTarget {
    /// Its box in the first frame.
    pub init_box: BBox,
    /// Its per-frame results (finished with a summary of its own statuses, without metrics).
    pub results: Vec<Box<dyn ResultSink>>,
}

/// Where vehicle `n`'s (from 2) copy of the output `p` goes: `.targetN` before the extension
/// (`est.csv` → `est.target2.csv`; `out` → `out.target2`). A device (`/dev/null`) takes every
/// copy itself; standard output (`-`) cannot hold them apart and is refused by the run.
pub fn target_path(p: &Path, n: usize) -> PathBuf {
    if crate::io::output::written_directly(p) {
        return p.to_path_buf();
    }
    let stem = p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let name = match p.extension() {
        Some(e) => format!("{stem}.target{n}.{}", e.to_string_lossy()),
        None => format!("{stem}.target{n}"),
    };
    p.with_file_name(name)
}

/// One output a `track` command may name: its flag, where `RunOptions` holds it, how it opens.
type SinkEntry = (
    &'static str,
    fn(&RunOptions) -> Option<&Path>,
    fn(&Path, &RunOptions, &Config) -> std::io::Result<Box<dyn ResultSink>>,
);

/// The result sinks, in the order they are written and finished. To add an output format: a
/// [`ResultSink`] in `io/`, a flag, and one line here.
const RESULT_SINKS: &[SinkEntry] = &[
    (
        "--csv",
        |o| o.csv.as_deref(),
        |p, o, c| {
            let columns = CsvColumns {
                extra: o.csv_extra,
                world: c.world.map().is_some(),
                lookahead: c.output.lookahead_s > 0.0,
            };
            Ok(Box::new(CsvSink::create(p, columns)?))
        },
    ),
    ("--mot", |o| o.mot.as_deref(), |p, _, _| Ok(Box::new(MotSink::create(p)?))),
    ("--summary-json", |o| o.summary_json.as_deref(), |p, _, _| Ok(Box::new(JsonSummarySink::create(p)?))),
];

/// Runs the tracker over the input a `track` command names, writing every output it asks for.
/// `interrupt` is polled between frames: when it is set, the current frame is finished and every
/// output is closed so it is complete for the frames done.
pub fn run_track(cfg: Config, opts: &RunOptions, interrupt: &AtomicBool) -> Result<RunSummary> {
    check_paths(opts)?;
    let source = crate::io::video::open_source(&opts.input, opts.fps)?;
    let gt = opts.gt.as_deref().map(crate::eval::read_groundtruth).transpose()?;
    // Open every file output before the first frame, so a bad path fails before any work.
    let mut results = Vec::new();
    for (_, path, open) in RESULT_SINKS {
        if let Some(p) = path(opts) {
            results.push(open(p, opts, &cfg).map_err(|e| out_err(Some(p), e))?);
        }
    }
    let mut more = Vec::new();
    for (k, b) in opts.more_boxes.iter().enumerate() {
        let mut results = Vec::new();
        // MOT holds every vehicle in one file (its id column); the others get a file each.
        for (_, path, open) in RESULT_SINKS.iter().filter(|(flag, _, _)| *flag != "--mot") {
            if let Some(p) = path(opts) {
                let p = target_path(p, k + 2);
                results.push(open(&p, opts, &cfg).map_err(|e| out_err(Some(&p), e))?);
            }
        }
        more.push(MoreTarget { init_box: *b, results });
    }
    let mut frames: Vec<OpenFrameSink> = Vec::new();
    if let Some(p) = &opts.output_clip {
        crate::io::video::check_clip_target(p, &cfg.output)?;
        if let Some(parent) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
            if !parent.is_dir() {
                return Err(Error::output(p.display(), "the output folder does not exist"));
            }
        }
        let (p, fps, clip_cfg) = (p.clone(), source.fps(), cfg.output.clone());
        frames.push(Box::new(move |size| {
            Ok(Box::new(VideoSink::create_with(&p, fps, size, &clip_cfg)?) as Box<dyn FrameSink>)
        }));
    }
    if let Some(d) = &opts.frames_dir {
        let sink = PngDirSink::create(d)?;
        frames.push(Box::new(move |_| Ok(Box::new(sink) as Box<dyn FrameSink>)));
    }
    let job = Job {
        input: opts.input.clone(),
        init_box: opts.init_box,
        compare: opts.compare,
        gt,
        results,
        frames,
        progress: opts.progress,
        frames_done: opts.frames_done.clone(),
        more,
    };
    run(cfg, source, job, interrupt)
}

/// The run loop over any source and sinks. Results are written in frame order; sinks are
/// finished only when every frame was processed (or the run was interrupted between frames), so
/// a failed run leaves none of their outputs under a final name.
pub fn run(cfg: Config, source: Box<dyn FrameSource>, job: Job, interrupt: &AtomicBool) -> Result<RunSummary> {
    let Job { input, init_box, compare, gt, results, frames, progress, frames_done, more } = job;
    let fps = source.fps();
    let len_hint = source.len_hint();
    let tracker = if more.is_empty() {
        Trackers::One(Box::new(Tracker::new(cfg.clone(), TrackerOptions { fps, init_box, compare })?))
    } else {
        let Some(first) = init_box else {
            return Err(Error::input(&input, "more vehicles than one need a first box (--init-box) too"));
        };
        let seeds: Vec<BBox> = std::iter::once(first).chain(more.iter().map(|m| m.init_box)).collect();
        for (i, a) in seeds.iter().enumerate() {
            for (j, b) in seeds.iter().enumerate().skip(i + 1) {
                if a.iou(b) > 0.5 {
                    log::warn!(
                        "{input}: vehicles {} and {} start on boxes that mostly overlap ({a}, {b}): one vehicle twice?",
                        i + 1,
                        j + 1
                    );
                }
            }
        }
        Trackers::Many(Box::new(MultiTracker::new(
            cfg.clone(),
            TrackerOptions { fps, init_box: None, compare },
            &seeds,
        )?))
    };
    // The others are drawn without the HUD (the first's) and numbered.
    let quiet_overlay = crate::config::OverlayConfig { hud: false, ..cfg.overlay.clone() };
    let more: Vec<MoreOut> = more
        .into_iter()
        .map(|m| MoreOut {
            init_box: m.init_box,
            results: m.results,
            overlay: Overlay::new(quiet_overlay.clone()),
            statuses: BTreeMap::new(),
            premise: BTreeMap::new(),
        })
        .collect();
    let mut stage = TrackStage {
        tracker,
        more,
        overlay: Overlay::new(cfg.overlay.clone()),
        init_box,
        input,
        metrics: gt.as_ref().map(|_| MetricsAcc::default()),
        gt,
        results,
        statuses: BTreeMap::new(),
        premise: BTreeMap::new(),
        camera_stages: [0; 3],
        camera_bounds: BoundTally::new(cfg.filter.ego_bound_px),
        size: None,
        frames: 0,
        frames_done,
        lookahead_s: (cfg.output.lookahead_s > 0.0).then_some(cfg.output.lookahead_s),
    };
    let bar = progress_bar(len_hint, progress);
    let start = std::time::Instant::now();
    let (clip_codec, interrupted) = three_stages(source, frames, &mut stage, &bar, interrupt)?;
    bar.finish_and_clear();
    let TrackStage {
        input,
        metrics,
        mut results,
        statuses,
        premise,
        camera_stages,
        camera_bounds,
        size,
        frames: n,
        more,
        ..
    } = stage;
    let Some((width, height)) = size.filter(|_| n > 0) else {
        return Err(Error::input(&input, "no frames could be read"));
    };
    if let (false, Some(len)) = (interrupted, len_hint) {
        if n + 1 < len {
            log::warn!(
                "{input}: decoding stopped after {n} of {len} frames (truncated or damaged); outputs cover those {n}"
            );
        }
    }
    let elapsed = start.elapsed().as_secs_f64();
    let summary = RunSummary {
        input,
        frames: n,
        width,
        height,
        fps_input: fps,
        fps_processing: n as f64 / elapsed.max(1e-9),
        elapsed_s: elapsed,
        statuses,
        more_statuses: more.iter().map(|m| m.statuses.clone()).collect(),
        premise,
        camera: CameraSummary::new(camera_stages, &camera_bounds),
        interrupted,
        filter: cfg.filter.kind.name().to_string(),
        detector: format!("{:?}", cfg.detector.kind).to_lowercase(),
        clip_codec,
        metrics: metrics.map(|m| m.finish()),
        config: cfg,
    };
    for s in results.drain(..) {
        let p = s.path().to_path_buf();
        s.finish(&summary).map_err(|e| out_err(Some(&p), e))?;
    }
    for m in more {
        let own = RunSummary {
            statuses: m.statuses,
            more_statuses: Vec::new(),
            premise: m.premise,
            metrics: None,
            ..summary.clone()
        };
        for s in m.results {
            let p = s.path().to_path_buf();
            s.finish(&own).map_err(|e| out_err(Some(&p), e))?;
        }
    }
    Ok(summary)
}

/// One vehicle, or several on one camera.
enum Trackers {
    One(Box<Tracker>),
    Many(Box<MultiTracker>),
}

/// A vehicle beside the first: its outputs and tallies.
struct MoreOut {
    init_box: BBox,
    results: Vec<Box<dyn ResultSink>>,
    overlay: Overlay,
    statuses: BTreeMap<String, usize>,
    premise: BTreeMap<String, usize>,
}

/// Adds `r`'s status and premise outcomes to the tallies.
fn count(r: &FrameResult, statuses: &mut BTreeMap<String, usize>, premise: &mut BTreeMap<String, usize>) {
    *statuses.entry(r.status.as_str().to_string()).or_insert(0) += 1;
    if let Some(p) = &r.premise {
        for word in p.outcomes() {
            *premise.entry(word.to_string()).or_insert(0) += 1;
        }
    }
}

/// The middle stage: tracks each frame, writes its results, draws it.
struct TrackStage {
    tracker: Trackers,
    /// The vehicles beside the first (result `k + 1` of a frame is `more[k]`'s).
    more: Vec<MoreOut>,
    overlay: Overlay,
    init_box: Option<BBox>,
    input: String,
    gt: Option<Vec<Option<BBox>>>,
    metrics: Option<MetricsAcc>,
    results: Vec<Box<dyn ResultSink>>,
    statuses: BTreeMap<String, usize>,
    premise: BTreeMap<String, usize>,
    /// Frames whose camera motion the fine stage, the coarse stage alone, or neither measured,
    /// and the tally of the fine stage's own bounds on its frames.
    camera_stages: [usize; 3],
    camera_bounds: BoundTally,
    /// The first frame's size.
    size: Option<(i32, i32)>,
    frames: usize,
    frames_done: Option<Arc<AtomicUsize>>,
    /// `[output] lookahead_s` when not 0: each result carries where the target can be then.
    lookahead_s: Option<f64>,
}

impl TrackStage {
    /// Tracks one frame and writes its results; draws it when `draw`.
    fn frame(&mut self, frame: &mut Frame, draw: bool) -> Result<()> {
        self.check_size(&frame.image)?;
        let mut rs = match &mut self.tracker {
            Trackers::One(t) => {
                let mut r = t.process(frame)?;
                if let Some(h) = self.lookahead_s {
                    r.lookahead = t.lookahead(h)?;
                }
                vec![r]
            }
            Trackers::Many(m) => {
                let mut rs = m.process(frame)?;
                if let Some(h) = self.lookahead_s {
                    for (r, l) in rs.iter_mut().zip(m.lookahead(h)?) {
                        r.lookahead = l;
                    }
                }
                rs
            }
        };
        let others = rs.split_off(1);
        let r = rs.pop().expect("the first vehicle's result");
        count(&r, &mut self.statuses, &mut self.premise);
        match r.camera.stage {
            MotionStage::Fine => {
                self.camera_stages[0] += 1;
                self.camera_bounds.add(r.camera.bound_px);
            }
            MotionStage::Coarse => self.camera_stages[1] += 1,
            MotionStage::Held => self.camera_stages[2] += 1,
        }
        if let (Some(m), Some(g)) = (self.metrics.as_mut(), self.gt.as_ref()) {
            m.add(g.get(r.index).copied().flatten().as_ref(), &crate::eval::row_from_result(&r));
        }
        for s in self.results.iter_mut() {
            s.write(&r).map_err(|e| out_err(Some(s.path()), e))?;
        }
        for (k, r) in others.iter().enumerate() {
            for s in self.results.iter_mut() {
                s.write_other(r, k + 2).map_err(|e| out_err(Some(s.path()), e))?;
            }
        }
        for (m, r) in self.more.iter_mut().zip(&others) {
            count(r, &mut m.statuses, &mut m.premise);
            for s in m.results.iter_mut() {
                s.write(r).map_err(|e| out_err(Some(s.path()), e))?;
            }
        }
        if draw {
            // The others first, so the first vehicle's annotation (and the HUD) lies on top.
            for (k, (m, r)) in self.more.iter_mut().zip(&others).enumerate() {
                m.overlay.draw(&mut frame.image, r)?;
                m.overlay.number(&mut frame.image, r, k + 2)?;
            }
            self.overlay.draw(&mut frame.image, &r)?;
            if !self.more.is_empty() {
                self.overlay.number(&mut frame.image, &r, 1)?;
            }
        }
        self.frames += 1;
        if let Some(c) = &self.frames_done {
            c.fetch_add(1, Ordering::Relaxed);
        }
        Ok(())
    }

    /// The first frame fixes the size (and clips the seed box to it); later ones must keep it.
    fn check_size(&mut self, image: &Mat) -> Result<()> {
        let (w, h) = (image.cols(), image.rows());
        match self.size {
            None => {
                self.size = Some((w, h));
                let boxes: Vec<BBox> =
                    self.init_box.iter().copied().chain(self.more.iter().map(|m| m.init_box)).collect();
                for (k, b) in boxes.iter().enumerate() {
                    let clipped = fit_init_box(b, w, h, &self.input)?;
                    if clipped != *b {
                        log::info!("--init-box {b} overhangs the {w}x{h} first frame: clipped to {clipped}");
                        match &mut self.tracker {
                            Trackers::One(t) => t.replace_init_box(clipped),
                            Trackers::Many(m) => m.replace_init_box(k, clipped),
                        }
                    }
                }
                Ok(())
            }
            Some((fw, fh)) if (fw, fh) != (w, h) => {
                Err(Error::input(&self.input, format!("frame {} is {w}x{h}, the first was {fw}x{fh}", self.frames + 1)))
            }
            Some(_) => Ok(()),
        }
    }
}

/// Decoding, tracking and drawing (this thread), encoding: three stages joined by short bounded
/// queues; frame buffers travel back to the reader to be reused. Returns the clip's codec and
/// whether the run was interrupted.
fn three_stages(
    source: Box<dyn FrameSource>,
    frames: Vec<OpenFrameSink>,
    stage: &mut TrackStage,
    bar: &indicatif::ProgressBar,
    interrupt: &AtomicBool,
) -> Result<(Option<String>, bool)> {
    let draw = !frames.is_empty();
    std::thread::scope(|scope| {
        let (frame_tx, frame_rx) = mpsc::sync_channel::<Result<Frame>>(FRAMES_IN_FLIGHT);
        let (recycle_tx, recycle_rx) = mpsc::channel::<Mat>();
        let reader = scope.spawn(move || read_frames(source, frame_tx, recycle_rx));
        let (out_tx, out_rx) = mpsc::sync_channel::<ToWriter>(FRAMES_IN_FLIGHT);
        let writer = draw.then(|| {
            let recycle = recycle_tx.clone();
            scope.spawn(move || write_frames(out_rx, recycle, frames))
        });
        let mut writer_gone = false;
        let mut interrupted = false;
        for item in frame_rx.iter() {
            let mut frame = item?;
            stage.frame(&mut frame, draw)?;
            if draw {
                if out_tx.send(ToWriter::Frame(frame.image)).is_err() {
                    writer_gone = true;
                    break;
                }
            } else {
                let _ = recycle_tx.send(frame.image);
            }
            bar.inc(1);
            if interrupt.load(Ordering::SeqCst) {
                interrupted = true;
                break;
            }
        }
        drop(frame_rx);
        let _ = reader.join();
        if !writer_gone {
            let _ = out_tx.send(ToWriter::Finish);
        }
        drop(out_tx);
        let codec = match writer {
            Some(h) => h.join().map_err(|_| Error::Internal("the writer thread panicked".into()))??,
            None => None,
        };
        Ok((codec, interrupted))
    })
}

/// The decoding stage: reads frames into recycled buffers until the end, an error, or the
/// tracking stage hanging up.
fn read_frames(mut source: Box<dyn FrameSource>, tx: mpsc::SyncSender<Result<Frame>>, recycle: mpsc::Receiver<Mat>) {
    loop {
        let mut f = Frame::default();
        if let Ok(m) = recycle.try_recv() {
            f.image = m;
        }
        match source.read(&mut f) {
            Ok(true) => {
                if tx.send(Ok(f)).is_err() {
                    return;
                }
            }
            Ok(false) => return,
            Err(e) => {
                let _ = tx.send(Err(e));
                return;
            }
        }
    }
}

/// Frames queued between the stages: enough to smooth out jitter, few enough that memory does
/// not depend on the clip.
const FRAMES_IN_FLIGHT: usize = 3;

enum ToWriter {
    Frame(Mat),
    /// Everything was sent: close the outputs and move them into place. Without it (the run
    /// failed), the sinks are dropped and leave nothing under their final names.
    Finish,
}

/// The encoding stage: writes annotated frames to every frame sink (opened on the first frame,
/// when its size is known); returns the clip's codec.
fn write_frames(
    rx: mpsc::Receiver<ToWriter>,
    recycle: mpsc::Sender<Mat>,
    open: Vec<OpenFrameSink>,
) -> Result<Option<String>> {
    let mut open = Some(open);
    let mut sinks: Vec<Box<dyn FrameSink>> = Vec::new();
    for msg in rx {
        match msg {
            ToWriter::Frame(m) => {
                if let Some(open) = open.take() {
                    let size = m.size().cv("frame size")?;
                    for o in open {
                        sinks.push(o(size)?);
                    }
                }
                for s in sinks.iter_mut() {
                    s.write(&m)?;
                }
                let _ = recycle.send(m);
            }
            ToWriter::Finish => {
                let codec = sinks.iter().find_map(|s| s.codec().map(str::to_string));
                for s in sinks {
                    s.finish()?;
                }
                return Ok(codec);
            }
        }
    }
    Err(Error::Internal("the run stopped before its outputs were complete".into()))
}

/// The share of an init box that must lie in the first frame for it to be clipped to the frame
/// rather than refused.
const INIT_BOX_MIN_INSIDE: f64 = 0.5;

/// An init box clipped to the frame when it is mostly inside; refused, with its overlap, when not.
fn fit_init_box(b: &BBox, width: i32, height: i32, input: &str) -> Result<BBox> {
    let (w, h) = (width as f64, height as f64);
    if b.inside(w, h) {
        return Ok(*b);
    }
    let inside = b.visible_fraction(w, h);
    if inside < INIT_BOX_MIN_INSIDE {
        return Err(Error::Usage(format!(
            "--init-box {b} lies mostly outside the {width}x{height} first frame of {input} ({:.0}% of it inside; at least {:.0}% needed)",
            inside * 100.0,
            INIT_BOX_MIN_INSIDE * 100.0
        )));
    }
    let (x0, y0) = (b.x.max(0.0), b.y.max(0.0));
    let (x1, y1) = ((b.x + b.w).min(w), (b.y + b.h).min(h));
    Ok(BBox::new(x0, y0, x1 - x0, y1 - y0))
}

/// Before any work: no output on an input or on another output, every output folder present.
fn check_paths(opts: &RunOptions) -> Result<()> {
    use crate::io::paths::{check, check_folder, Named};
    let input = crate::io::paths::input_location(&opts.input);
    let mut inputs: Vec<Named<'_>> = Vec::new();
    if let Some(p) = &input {
        inputs.push(Named::new("INPUT", p));
    }
    for (flag, p) in [("--gt", &opts.gt), ("--config", &opts.config)] {
        if let Some(p) = p {
            inputs.push(Named::new(flag, p));
        }
    }
    let per_target = [("--csv", &opts.csv), ("--summary-json", &opts.summary_json)];
    if !opts.more_boxes.is_empty() {
        if let Some((flag, _)) = per_target.iter().find(|(_, p)| p.as_deref() == Some(Path::new("-"))) {
            return Err(Error::output(
                "-",
                format!(
                    "{flag} - cannot hold {} vehicles apart: name a file (vehicle N's gets .targetN)",
                    opts.more_boxes.len() + 1
                ),
            ));
        }
    }
    // Every vehicle's copy of an output is an output too: none may replace an input or another.
    let copies: Vec<(&'static str, PathBuf)> = (0..opts.more_boxes.len())
        .flat_map(|k| {
            per_target.iter().filter_map(move |(flag, p)| p.as_deref().map(|p| (*flag, target_path(p, k + 2))))
        })
        .collect();
    let outputs: Vec<Named<'_>> = [("-o", &opts.output_clip), ("--mot", &opts.mot)]
        .into_iter()
        .chain(per_target)
        .filter_map(|(flag, p)| p.as_deref().map(|p| Named::new(flag, p)))
        .chain(copies.iter().map(|(flag, p)| Named::new(flag, p)))
        .collect();
    check(&inputs, &outputs)?;
    if let Some(d) = &opts.frames_dir {
        let mut all = inputs.clone();
        all.extend(outputs.iter().cloned());
        check_folder(&all, &Named::new("--frames-dir", d))?;
    }
    Ok(())
}

fn out_err(p: Option<&std::path::Path>, e: std::io::Error) -> Error {
    Error::output(p.map(|p| p.display().to_string()).unwrap_or_default(), e.to_string())
}

/// A progress bar on stderr that hides itself when stderr is not a terminal or when disabled,
/// so callers never branch on it.
pub fn progress_bar(len: Option<usize>, enabled: bool) -> indicatif::ProgressBar {
    if !enabled || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = match len {
        Some(n) => indicatif::ProgressBar::new(n as u64),
        None => indicatif::ProgressBar::new_spinner(),
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} frames  {per_sec}  ETA {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar
}

#[cfg(test)]
mod tests {
    use super::*;

    /// By hand: fine-stage bounds 0.2, 0.7, 0.4 px against a stated 0.5 px: one above it, the
    /// median the 2nd of 3 (0.4), the 90th percentile the 3rd (⌈2.7⌉: 0.7); no fine frame, no
    /// figures.
    #[test]
    fn the_camera_summary_by_hand() {
        let tally = |bounds: &[f64]| {
            let mut t = BoundTally::new(0.5);
            bounds.iter().for_each(|&b| t.add(b));
            t
        };
        let c = CameraSummary::new([3, 1, 2], &tally(&[0.2, 0.7, 0.4]));
        assert_eq!((c.fine, c.coarse, c.held, c.fine_above_stated), (3, 1, 2, 1));
        // Nearest rank: the median is the second of three (0.4), the p90 the third (0.7); read
        // back to two significant digits, never below, at most 1% above (and at most the max).
        let near = |got: Option<f64>, want: f64| got.is_some_and(|g| g >= want && g <= want * 1.01);
        assert!(near(c.bound_median_px, 0.4) && near(c.bound_p90_px, 0.7), "{c:?}");
        assert_eq!(c.bound_max_px, Some(0.7));
        let none = CameraSummary::new([0, 4, 0], &tally(&[]));
        assert_eq!((none.bound_median_px, none.bound_max_px, none.fine_above_stated), (None, None, 0));
        // A non-finite bound is not counted; one past the histogram's top is still the max.
        let odd = CameraSummary::new([3, 0, 0], &tally(&[f64::NAN, 2.0e6, 0.0]));
        assert_eq!((odd.fine_above_stated, odd.bound_max_px, odd.bound_median_px), (1, Some(2.0e6), Some(0.0)));
    }

    /// Over many frames the tally's quantiles stay within 1% of the exact nearest rank's
    /// (sorting every value, as the summary did before it stopped keeping them), in a fixed
    /// amount of memory.
    #[test]
    fn the_bound_tally_keeps_its_quantiles_to_one_percent() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let values: Vec<f64> = (0..200_000).map(|_| 10f64.powf(rng.gen_range(-2.5..1.5))).collect();
        let mut t = BoundTally::new(0.5);
        let size = t.hist.distinct_values();
        values.iter().for_each(|&v| t.add(v));
        assert_eq!(t.hist.distinct_values(), size, "the histogram does not grow");
        let mut sorted = values.clone();
        sorted.sort_by(f64::total_cmp);
        for q in [0.1, 0.5, 0.9, 0.99] {
            let exact = crate::eval::nearest_rank(&sorted, q).unwrap();
            let got = t.quantile(q).unwrap();
            assert!(got >= exact && got <= exact * 1.01 + BOUND_UNIT_PX, "q {q}: {got} against {exact}");
        }
        assert_eq!(t.above, values.iter().filter(|&&v| v > 0.5).count());
        assert_eq!(t.max, sorted.last().copied());
    }

    #[test]
    fn init_box_is_clipped_when_mostly_inside_and_refused_otherwise() {
        let b = BBox::new(-1.0, 10.0, 20.0, 10.0);
        assert_eq!(fit_init_box(&b, 100, 50, "x").unwrap(), BBox::new(0.0, 10.0, 19.0, 10.0));
        let inside = BBox::new(5.0, 5.0, 10.0, 10.0);
        assert_eq!(fit_init_box(&inside, 100, 50, "x").unwrap(), inside);
        // 0,0,1e9,1e9 holds the frame but is almost all outside it
        let e = fit_init_box(&BBox::new(0.0, 0.0, 1e9, 1e9), 100, 50, "x").unwrap_err().to_string();
        assert!(e.contains("mostly outside") && e.contains("0% of it inside"), "{e}");
        let e = fit_init_box(&BBox::new(90.0, 0.0, 40.0, 10.0), 100, 50, "x").unwrap_err().to_string();
        assert!(e.contains("25% of it inside"), "{e}");
    }
}
