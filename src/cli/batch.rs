//! The `batch` and `batch-report` commands (DESIGN.md §6): their flags, and the glue from them
//! to [`ellitrack::batch`].

use anyhow::{bail, Context, Result};
use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use clap::Args;
use ellitrack::batch::report::{REPORT_CSV, REPORT_JSON, REPORT_PNG};
use ellitrack::batch::run::{auto_jobs, run_batch, BatchOptions, Outcome};
use ellitrack::batch::{choose_shard, read_manifest, select_shard, Shard};
use ellitrack::config::DetectorKind;
use ellitrack::filter::FilterKind;
use ellitrack::geometry::BBox;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

/// How many clips run at once.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Jobs {
    /// One clip per three cores (a clip decodes, tracks and encodes on three threads).
    Auto,
    N(usize),
}

impl std::str::FromStr for Jobs {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "auto" => Ok(Jobs::Auto),
            _ => match s.parse::<usize>() {
                Ok(n) if n > 0 => Ok(Jobs::N(n)),
                _ => Err(format!("expected `auto` or a number of clips at least 1, got {s:?}")),
            },
        }
    }
}

#[derive(Debug, Args)]
pub struct BatchArgs {
    /// The clips: a CSV with the header input,init_box,gt,name (only input is required; relative
    /// paths are taken from the CSV's folder; init_box is X,Y,W,H in quotes, or `gt` for the
    /// ground truth's first box), or a folder whose videos and frame folders are each a clip.
    #[arg(value_name = "MANIFEST.csv|DIR")]
    pub manifest: PathBuf,
    /// Folder for the outputs: each clip's go to OUT/NAME/ (estimates.csv, summary.json,
    /// mot.txt, and the annotated clip or frames when asked). Created when missing.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Clips run at once: a number, or `auto` (one per three cores).
    #[arg(long, value_name = "N|auto", default_value = "auto")]
    pub jobs: Jobs,
    /// Run only shard I of N (0-based): every N-th clip of the manifest in name order, from the I-th.
    #[arg(long, value_name = "I/N", conflicts_with = "shards")]
    pub shard: Option<Shard>,
    /// Cut the manifest into N shards and run the one whose index is in SLURM_ARRAY_TASK_ID or
    /// JOB_COMPLETION_INDEX (a Slurm array task, a Kubernetes Indexed Job).
    #[arg(long, value_name = "N")]
    pub shards: Option<usize>,
    /// After the clips, merge every finished clip under OUT into report.csv, report.json and
    /// report.png (as `ellitrack batch-report OUT`).
    #[arg(long)]
    pub report: bool,
    /// Write each annotated clip as OUT/NAME/annotated.EXT; EXT picks the codec (mp4, avi, mkv).
    #[arg(long, value_name = "EXT", value_parser = ["mp4", "avi", "mkv"])]
    pub clip: Option<String>,
    /// Write each clip's annotated frames as PNG into OUT/NAME/frames/.
    #[arg(long)]
    pub png_frames: bool,
    /// Append det_score, cam_dx, cam_dy, cam_roll_deg and the premise check (premise, mem_score,
    /// mem_score_at, mem_dx, mem_dy, colour_dist), the update's strip half-widths (strip_x,
    /// strip_y), the size doubt (size_doubt), the anchor's dispute (anchor_dx, anchor_dy)
    /// and the camera motion's stage (cam_stage) to each CSV (after the contract's columns).
    #[arg(long)]
    pub csv_extra: bool,
    /// First box for the clips whose manifest row gives none, as X,Y,W,H in pixels.
    #[arg(long, value_name = "X,Y,W,H", allow_hyphen_values = true)]
    pub init_box: Option<BBox>,
    /// Which detector finds the target (overrides the config).
    #[arg(long, value_parser = choice!(DetectorKind), value_name = "KIND")]
    pub detector: Option<DetectorKind>,
    /// Which estimator drives the track (overrides the config).
    #[arg(long, value_parser = choice!(FilterKind), value_name = "KIND")]
    pub filter: Option<FilterKind>,
    /// Also run the Kalman baseline on the same detections and draw its 99% ellipse.
    #[arg(long)]
    pub compare: bool,
    /// Read bounds and thresholds from this TOML file (see `ellitrack config --print-default`).
    #[arg(long, value_name = "CFG.toml")]
    pub config: Option<PathBuf>,
    /// Frame rate of every input, when the sources have none or it is wrong.
    #[arg(long, value_name = "F", allow_negative_numbers = true)]
    pub fps: Option<f64>,
    /// Print a line per clip as it ends: done, skipped, redone (and why), failed.
    #[arg(short, long)]
    pub verbose: bool,
    /// Do not show the progress bar.
    #[arg(long)]
    pub no_progress: bool,
    /// Print nothing but failures, errors and warnings.
    #[arg(short, long, conflicts_with = "verbose")]
    pub quiet: bool,
}

#[derive(Debug, Args)]
pub struct BatchReportArgs {
    /// The batch's output folder (OUT of `ellitrack batch`).
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
}

/// Runs `ellitrack batch`.
pub fn batch(a: BatchArgs, interrupt: &AtomicBool) -> Result<()> {
    let cfg = super::effective_config(a.config.as_deref(), a.detector, a.filter, a.fps)?;
    let shard = choose_shard(a.shard, a.shards, |v| std::env::var(v).ok())?;
    let all = read_manifest(&a.manifest, Some(&a.out))?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("{}: cannot create the output folder", a.out.display()))?;
    let total = all.len();
    let clips = select_shard(all, shard);
    let jobs = match a.jobs {
        Jobs::N(n) => n,
        Jobs::Auto => auto_jobs(std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)),
    };
    let opts = BatchOptions {
        out: a.out.clone(),
        jobs,
        config: cfg,
        config_path: a.config.clone(),
        clip_ext: a.clip.clone(),
        frames: a.png_frames,
        csv_extra: a.csv_extra,
        init_box: a.init_box,
        fps: a.fps,
        compare: a.compare,
        progress: !a.no_progress && !a.quiet,
        verbose: a.verbose,
    };
    let plural = |n: usize| if n == 1 { "" } else { "s" };
    let of = match shard {
        Some(s) => format!("shard {s}: {} of {total} clip{}", clips.len(), plural(total)),
        None => format!("{total} clip{}", plural(total)),
    };
    if a.verbose {
        eprintln!("batch: {of}, {jobs} at a time, into {}", a.out.display());
    }
    let results = run_batch(&clips, &opts, interrupt, &|line| eprintln!("{line}"));
    let count = |f: fn(&Outcome) -> bool| results.iter().filter(|r| f(&r.outcome)).count();
    let done = count(|o| matches!(o, Outcome::Done { .. }));
    let skipped = count(|o| matches!(o, Outcome::Skipped));
    let failed = count(|o| matches!(o, Outcome::Failed(_)));
    let stopped = count(|o| matches!(o, Outcome::Interrupted));
    if !a.quiet || failed > 0 {
        let mut line = format!("batch: {of}: {done} done, {skipped} skipped, {failed} failed");
        if stopped > 0 {
            line.push_str(&format!(", {stopped} not finished (interrupted: the same command finishes them)"));
        }
        eprintln!("{line}");
    }
    for r in &results {
        if let Outcome::Failed(why) = &r.outcome {
            eprintln!("failed {}: {why}", r.name);
        }
    }
    if a.report && !interrupt.load(Ordering::SeqCst) {
        report(&a.out, a.quiet)?;
    }
    if failed > 0 {
        bail!(
            "{failed} of {} clip{} failed (re-running the same command retries them and skips the finished ones)",
            clips.len(),
            plural(clips.len())
        );
    }
    Ok(())
}

fn report(dir: &std::path::Path, quiet: bool) -> Result<()> {
    let r = ellitrack::batch::report::write(dir)?;
    if !quiet {
        eprintln!(
            "report: {} clips in {}, {} and {} ({} failed, {} not finished)",
            r.clips.len(),
            dir.join(REPORT_CSV).display(),
            REPORT_JSON,
            REPORT_PNG,
            r.failed.len(),
            r.incomplete.len()
        );
    }
    for f in &r.failed {
        eprintln!("failed {}: {}", f.name, f.reason);
    }
    if !r.incomplete.is_empty() {
        eprintln!("not finished: {}", r.incomplete.join(", "));
    }
    Ok(())
}

/// Runs `ellitrack batch-report`.
pub fn batch_report(a: BatchReportArgs) -> Result<()> {
    if !a.dir.is_dir() {
        bail!("{}: not a folder (give the --out folder of `ellitrack batch`)", a.dir.display());
    }
    report(&a.dir, false)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jobs_parse() {
        assert_eq!("auto".parse::<Jobs>(), Ok(Jobs::Auto));
        assert_eq!("3".parse::<Jobs>(), Ok(Jobs::N(3)));
        assert!("0".parse::<Jobs>().is_err());
        assert!("many".parse::<Jobs>().is_err());
    }
}
