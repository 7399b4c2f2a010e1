//! Runs the clips of a batch: `jobs` workers take clips in manifest order, each through
//! [`run_track`] — the function behind `track`, so a clip's outputs are the ones `track` would
//! write with the same options — and one clip's failure is recorded, never fatal to the others.
//! One progress bar counts clips and frames for the whole batch.

use super::{
    decide, Clip, Decision, Done, InitBox, Key, Stamp, CLIP_STEM, CSV_FILE, DONE_FILE, FAILED_FILE, FRAMES_DIR,
};
use super::{MOT_FILE, SUMMARY_FILE};
use crate::config::Config;
use crate::error::{Error, Result};
use crate::geometry::BBox;
use crate::run::{run_track, RunOptions};
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// Threads one clip keeps busy: decoding, tracking with drawing, encoding (`run_track`).
pub const THREADS_PER_CLIP: usize = 3;

/// Clips run at once by default: one per [`THREADS_PER_CLIP`] cores, rounded up, at least one.
pub fn auto_jobs(cores: usize) -> usize {
    cores.div_ceil(THREADS_PER_CLIP).max(1)
}

/// What every clip of a batch shares: the `track` options.
#[derive(Debug, Clone, Default)]
pub struct BatchOptions {
    pub out: PathBuf,
    pub jobs: usize,
    /// The configuration after `--config`, `--detector` and `--filter`.
    pub config: Config,
    /// The config file read, if any (an input no output may replace).
    pub config_path: Option<PathBuf>,
    /// Write the annotated clip as `annotated.EXT` (mp4, avi, mkv).
    pub clip_ext: Option<String>,
    /// Write annotated PNG frames into `frames/`.
    pub frames: bool,
    pub csv_extra: bool,
    /// The first box of clips whose manifest gives none.
    pub init_box: Option<BBox>,
    pub fps: Option<f64>,
    pub compare: bool,
    /// Show the progress bar (only when stderr is a terminal).
    pub progress: bool,
    /// A line per clip as it finishes (done, skipped with why it was not redone, failed).
    pub verbose: bool,
}

/// How one clip ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    Done {
        frames: usize,
    },
    Skipped,
    /// The one-line reason.
    Failed(String),
    /// Stopped by a signal before its end: no `.done`, the next run redoes it.
    Interrupted,
}

#[derive(Debug, Clone)]
pub struct ClipResult {
    pub name: String,
    pub outcome: Outcome,
}

/// The options that change a clip's outputs, with the whole configuration: the key's settings.
fn settings_text(opts: &BatchOptions, clip: &Clip, init_box: Option<&BBox>) -> String {
    let v = serde_json::json!({
        "config": opts.config,
        "init_box": init_box.map(|b| b.to_string()),
        "init_box_from": match clip.init_box { InitBox::Default => "default", InitBox::Given(_) => "manifest", InitBox::FromGt => "gt" },
        "more_boxes": clip.more_boxes.iter().map(|b| b.to_string()).collect::<Vec<_>>(),
        "fps": opts.fps,
        "compare": opts.compare,
        "csv_extra": opts.csv_extra,
        "clip": opts.clip_ext,
        "frames": opts.frames,
    });
    v.to_string()
}

/// The key of a clip now. The first box may come from the ground truth, which is read for it.
fn key_of(opts: &BatchOptions, clip: &Clip) -> Result<(Key, Option<BBox>)> {
    let init_box = match &clip.init_box {
        InitBox::Default => opts.init_box,
        InitBox::Given(b) => Some(*b),
        InitBox::FromGt => {
            let gt = clip.gt.as_deref().ok_or_else(|| Error::Usage("init_box `gt` needs a gt file".into()))?;
            let boxes = crate::eval::read_groundtruth(gt)?;
            Some(
                boxes
                    .first()
                    .copied()
                    .flatten()
                    .ok_or_else(|| Error::input(gt.display(), "the first line holds no box (init_box is `gt`)"))?,
            )
        }
    };
    let input_stamp = crate::io::paths::input_location(&clip.input).as_deref().and_then(Stamp::of);
    let key = Key {
        version: env!("CARGO_PKG_VERSION").to_string(),
        input: clip.input_given.clone(),
        input_stamp,
        gt: clip.gt_given.clone(),
        gt_stamp: clip.gt.as_deref().and_then(Stamp::of),
        settings: settings_text(opts, clip, init_box.as_ref()),
    };
    Ok((key, init_box))
}

/// Size of a clip output now; `frames/` counts its files.
fn output_size(dir: &Path, name: &str) -> Option<u64> {
    let p = dir.join(name.trim_end_matches('/'));
    if name.ends_with('/') {
        Some(std::fs::read_dir(p).ok()?.flatten().filter(|e| !e.file_name().to_string_lossy().starts_with('.')).count()
            as u64)
    } else {
        std::fs::metadata(p).ok().filter(|m| m.is_file()).map(|m| m.len())
    }
}

fn read_done(dir: &Path) -> Option<std::result::Result<Done, String>> {
    let text = match std::fs::read_to_string(dir.join(DONE_FILE)) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return None,
        Err(e) => return Some(Err(e.to_string())),
    };
    Some(serde_json::from_str(&text).map_err(|e| e.to_string()))
}

/// The annotated clip's name for an extension.
pub fn clip_file(ext: &str) -> String {
    format!("{CLIP_STEM}.{ext}")
}

/// Removes what a previous run of the clip may have left that this run would not replace:
/// the record first (so a run stopped half way is never taken for done), the failure note,
/// an annotated clip of another extension, the PNG frames.
fn clear_clip(dir: &Path, opts: &BatchOptions) -> std::io::Result<()> {
    for f in [DONE_FILE, FAILED_FILE] {
        match std::fs::remove_file(dir.join(f)) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(e),
            _ => {}
        }
    }
    let keep = opts.clip_ext.as_deref().map(clip_file);
    for ext in ["mp4", "avi", "mkv"] {
        let f = clip_file(ext);
        if Some(&f) != keep.as_ref() {
            let _ = std::fs::remove_file(dir.join(&f));
        }
    }
    let frames = dir.join(FRAMES_DIR);
    if frames.is_dir() {
        std::fs::remove_dir_all(&frames)?;
    }
    // A former run's outputs of more vehicles (`est.target2.csv`): this run writes its own.
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        if is_vehicle_copy(&name) && path.is_file() {
            std::fs::remove_file(&path)?;
        }
    }
    Ok(())
}

/// Whether `name` is another vehicle's copy of a clip's output ([`crate::run::target_path`] of
/// the CSV or the summary): `STEM.targetN.EXT`.
fn is_vehicle_copy(name: &str) -> bool {
    [CSV_FILE, SUMMARY_FILE].iter().any(|f| {
        let (stem, ext) = f.rsplit_once('.').unwrap_or((f, ""));
        name.strip_prefix(stem)
            .and_then(|r| r.strip_prefix(".target"))
            .and_then(|r| r.strip_suffix(ext))
            .and_then(|r| r.strip_suffix('.'))
            .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()))
    })
}

/// Runs one clip (or skips it). `Err` is its failure, one line.
fn run_clip(
    clip: &Clip,
    opts: &BatchOptions,
    interrupt: &AtomicBool,
    say: &dyn Fn(String),
    frames_done: &Arc<AtomicUsize>,
) -> Result<Outcome> {
    let dir = opts.out.join(&clip.name);
    let (key, init_box) = key_of(opts, clip)?;
    let had_files = std::fs::read_dir(&dir).map(|mut d| d.next().is_some()).unwrap_or(false);
    match decide(read_done(&dir), &key, |f| output_size(&dir, f)) {
        Decision::Skip => return Ok(Outcome::Skipped),
        Decision::Run(why) => {
            if had_files {
                say(format!("redo {}: {why}", clip.name));
            }
        }
    }
    std::fs::create_dir_all(&dir)
        .map_err(|e| Error::output(dir.display(), format!("cannot create the folder: {e}")))?;
    clear_clip(&dir, opts).map_err(|e| Error::output(dir.display(), format!("cannot clear the previous run: {e}")))?;
    let run = RunOptions {
        input: clip.input.clone(),
        output_clip: opts.clip_ext.as_deref().map(|e| dir.join(clip_file(e))),
        csv: Some(dir.join(CSV_FILE)),
        frames_dir: opts.frames.then(|| dir.join(FRAMES_DIR)),
        summary_json: Some(dir.join(SUMMARY_FILE)),
        mot: Some(dir.join(MOT_FILE)),
        init_box,
        more_boxes: clip.more_boxes.clone(),
        fps: opts.fps,
        compare: opts.compare,
        progress: false,
        gt: clip.gt.clone(),
        csv_extra: opts.csv_extra,
        config: opts.config_path.clone(),
        frames_done: Some(frames_done.clone()),
    };
    let summary = run_track(opts.config.clone(), &run, interrupt)?;
    if summary.interrupted {
        return Ok(Outcome::Interrupted);
    }
    let mut names = vec![CSV_FILE.to_string(), SUMMARY_FILE.to_string(), MOT_FILE.to_string()];
    for k in 0..clip.more_boxes.len() {
        for f in [CSV_FILE, SUMMARY_FILE] {
            let copy = crate::run::target_path(Path::new(f), k + 2);
            names.push(copy.display().to_string());
        }
    }
    names.extend(opts.clip_ext.as_deref().map(clip_file));
    if opts.frames {
        names.push(format!("{FRAMES_DIR}/"));
    }
    let mut outputs = BTreeMap::new();
    for n in names {
        // A track with no estimate writes an empty MOT file; every output exists after a run.
        let size =
            output_size(&dir, &n).ok_or_else(|| Error::output(dir.join(&n).display(), "missing after the run"))?;
        outputs.insert(n, size);
    }
    let done = Done { key, outputs };
    let p = dir.join(DONE_FILE);
    crate::io::output::write_json(&p, &done).map_err(|e| Error::output(p.display(), e.to_string()))?;
    Ok(Outcome::Done { frames: summary.frames })
}

/// An error's chain on one line.
fn one_line(e: &dyn std::fmt::Display) -> String {
    e.to_string().split_whitespace().collect::<Vec<_>>().join(" ")
}

/// Runs (or skips) every clip with `opts.jobs` workers, in order; results come back in the
/// clips' order. With `opts.verbose`, a line per clip goes to `print`. Between clips and between frames `interrupt` is polled: when set, running clips
/// stop at the current frame (their outputs are not recorded as done) and no new clip starts.
pub fn run_batch(
    clips: &[Clip],
    opts: &BatchOptions,
    interrupt: &AtomicBool,
    print: &(dyn Fn(&str) + Sync),
) -> Vec<ClipResult> {
    let bar = clip_bar(clips.len(), opts.progress);
    let say = |line: String| {
        if opts.verbose {
            bar.suspend(|| print(&line));
        }
    };
    let next = AtomicUsize::new(0);
    let frames = Arc::new(AtomicUsize::new(0));
    let finished = AtomicBool::new(false);
    let failed = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<ClipResult>>> = Mutex::new(vec![None; clips.len()]);
    std::thread::scope(|scope| {
        // Frames move the bar's message as they are tracked, not only when a clip ends.
        scope.spawn(|| {
            while !finished.load(Ordering::SeqCst) {
                bar.set_message(frames_message(&frames, &failed));
                std::thread::sleep(std::time::Duration::from_millis(200));
            }
        });
        let workers: Vec<_> = (0..opts.jobs.clamp(1, clips.len().max(1)))
            .map(|_| {
                scope.spawn(|| loop {
                    if interrupt.load(Ordering::SeqCst) {
                        break;
                    }
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    let Some(clip) = clips.get(i) else { break };
                    let start = std::time::Instant::now();
                    let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                        run_clip(clip, opts, interrupt, &say, &frames)
                    }));
                    let outcome = match run {
                        Ok(Ok(o)) => o,
                        Ok(Err(e)) => Outcome::Failed(one_line(&e)),
                        Err(_) => Outcome::Failed("internal error (a panic; please report it)".into()),
                    };
                    match &outcome {
                        Outcome::Done { frames: n } => {
                            say(format!("done {}: {n} frames in {:.1} s", clip.name, start.elapsed().as_secs_f64()));
                        }
                        Outcome::Skipped => say(format!("skipped {}: up to date", clip.name)),
                        Outcome::Failed(why) => {
                            failed.fetch_add(1, Ordering::SeqCst);
                            // Kept for `batch-report` (which may run elsewhere, after other shards);
                            // a record of an earlier success no longer holds.
                            let dir = opts.out.join(&clip.name);
                            if std::fs::create_dir_all(&dir).is_ok() {
                                let _ = std::fs::remove_file(dir.join(DONE_FILE));
                                let _ = crate::io::output::write_text(&dir.join(FAILED_FILE), &format!("{why}\n"));
                            }
                            say(format!("failed {}: {why}", clip.name));
                        }
                        Outcome::Interrupted => say(format!("interrupted {}: will be redone", clip.name)),
                    }
                    bar.inc(1);
                    bar.set_message(frames_message(&frames, &failed));
                    if let Ok(mut r) = results.lock() {
                        r[i] = Some(ClipResult { name: clip.name.clone(), outcome });
                    }
                })
            })
            .collect();
        for w in workers {
            let _ = w.join();
        }
        finished.store(true, Ordering::SeqCst);
    });
    bar.finish_and_clear();
    let results = results.into_inner().unwrap_or_default();
    clips
        .iter()
        .zip(results)
        .map(|(c, r)| r.unwrap_or_else(|| ClipResult { name: c.name.clone(), outcome: Outcome::Interrupted }))
        .collect()
}

/// The bar's message: frames tracked so far, and failures.
fn frames_message(frames: &AtomicUsize, failed: &AtomicUsize) -> String {
    match failed.load(Ordering::SeqCst) {
        0 => format!("{} frames tracked", frames.load(Ordering::SeqCst)),
        n => format!("{} frames tracked, {n} failed", frames.load(Ordering::SeqCst)),
    }
}

/// The batch's bar: clips done of all, and frames tracked so far.
fn clip_bar(len: usize, enabled: bool) -> indicatif::ProgressBar {
    if !enabled || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} clips  {msg}  ETA {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.enable_steady_tick(std::time::Duration::from_millis(500));
    bar
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_former_runs_vehicle_copies_are_recognised() {
        for yes in ["estimates.target2.csv", "summary.target12.json"] {
            assert!(is_vehicle_copy(yes), "{yes}");
        }
        for no in [
            "estimates.csv",
            "summary.json",
            "estimates.target.csv",
            "estimates.targetx.csv",
            "mot.target2.txt",
            "a.target2.csv",
        ] {
            assert!(!is_vehicle_copy(no), "{no}");
        }
    }

    #[test]
    fn auto_jobs_gives_a_clip_three_cores() {
        assert_eq!(auto_jobs(1), 1);
        assert_eq!(auto_jobs(2), 1);
        assert_eq!(auto_jobs(4), 2);
        assert_eq!(auto_jobs(12), 4);
        assert_eq!(auto_jobs(0), 1);
    }

    #[test]
    fn one_line_joins_a_multi_line_message() {
        assert_eq!(one_line(&"a\n  b\tc"), "a b c");
    }
}
