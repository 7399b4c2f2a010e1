//! The command-line interface (DESIGN.md §6), the binary's own: clap, anyhow and the demo asset
//! stay out of the library. Names of commands, flags and CSV columns are a contract: extend
//! them, never rename them.

use anyhow::{bail, ensure, Context, Result};
use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use clap::{Args, Parser, Subcommand};

/// A value parser for a library setting chosen by name (`ALL`, `name()`, `help()`): the
/// library's types carry no clap derives.
macro_rules! choice {
    ($t:ty) => {
        PossibleValuesParser::new(<$t>::ALL.iter().map(|v| PossibleValue::new(v.name()).help(v.help())))
            .map(|s| <$t>::ALL.iter().copied().find(|v| v.name() == s).expect("clap passes only the listed names"))
    };
}

mod batch;
use ellitrack::config::{Config, DetectorKind};
use ellitrack::filter::FilterKind;
use ellitrack::geometry::BBox;
use ellitrack::io::paths::Named;
use ellitrack::run::{run_track, RunOptions};
use ellitrack::synth::{PanBehaviour, Scenario, SynthOptions};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

#[derive(Debug, Parser)]
#[command(
    name = "ellitrack",
    version,
    about = "Track a vehicle in video from a panning camera, with an ellipse guaranteed to contain it.",
    long_about = "Track a vehicle in video from a panning camera. Every frame gets a box, a velocity and an \
                  ellipse that is guaranteed to contain the vehicle's true centre as long as the noise bounds \
                  in the configuration hold (ellipsoidal set-membership estimation)."
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Track the target through a video file, a frame folder, a printf pattern or a camera.
    Track(TrackArgs),
    /// Run `track` on the embedded demo clip and write the annotated clip, CSV and a report.
    Demo(DemoArgs),
    /// Generate a synthetic turntable clip with exact ground truth.
    Synth(SynthArgs),
    /// Score an estimate CSV against ground truth (OTB's x,y,w,h rows; VOT's and TLP's too).
    Eval(EvalArgs),
    /// Run the estimator alone on a measurement CSV with a linear model (any sensor).
    Filter(FilterArgs),
    /// Reproduce the paper's simulation example with plots: ours, Kalman and the paper's recursion.
    Simulate(SimulateArgs),
    /// Print or check configuration.
    Config(ConfigArgs),
    /// Track many clips (a CSV manifest or a folder), resumable, in parallel or as cluster shards.
    Batch(batch::BatchArgs),
    /// Merge the summaries of a batch's clips into report.csv, report.json and report.png.
    BatchReport(batch::BatchReportArgs),
}

#[derive(Debug, Args)]
pub struct FilterArgs {
    /// Measurements: header k,y0,…,y{m-1}; an empty value is a missing measurement.
    #[arg(value_name = "MEAS.csv")]
    pub meas: PathBuf,
    /// Linear model: a, c, process_shape, [process_centre], sigma, init_centre, init_shape.
    #[arg(long, value_name = "MODEL.toml")]
    pub model: PathBuf,
    /// Write the sets here (k,status,x0…,p00,p01,… upper triangle); standard output without it.
    #[arg(short = 'o', long = "output", value_name = "OUT.csv")]
    pub output: Option<PathBuf>,
    /// Which estimator runs.
    #[arg(long, value_parser = choice!(FilterKind), default_value = "setmember", value_name = "KIND")]
    pub filter: FilterKind,
}

#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Folder for simulate.csv, trajectories.png, errors.png and summary.txt.
    #[arg(long, value_name = "DIR", default_value = "ellitrack-simulate")]
    pub out: PathBuf,
    /// Number of steps.
    #[arg(long, default_value_t = 200)]
    pub steps: usize,
    /// Random seed of the noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

#[derive(Debug, Args)]
pub struct TrackArgs {
    /// Video file, folder of frames (sorted by name), printf pattern like img/%04d.jpg, or camera:N.
    #[arg(value_name = "INPUT")]
    pub input: String,
    /// Write the annotated clip here; the codec follows the extension (.mp4, .avi, .mkv).
    #[arg(short = 'o', long = "output", value_name = "OUT")]
    pub output: Option<PathBuf>,
    /// Write per-frame estimates as CSV (one row per input frame; the columns and the status
    /// vocabulary, `uncertain` included, are in the README's "Per-frame CSV" section).
    #[arg(long, value_name = "EST.csv")]
    pub csv: Option<PathBuf>,
    /// Append det_score, cam_dx, cam_dy, cam_roll_deg and the premise check (premise, mem_score,
    /// mem_score_at, mem_dx, mem_dy, colour_dist), the update's strip half-widths (strip_x,
    /// strip_y), the size doubt (size_doubt), the anchor's dispute (anchor_dx, anchor_dy)
    /// and the camera motion's stage (cam_stage) to the CSV (after the contract's columns).
    #[arg(long)]
    pub csv_extra: bool,
    /// Write every annotated frame as PNG into this folder (frame_000001.png, …).
    #[arg(long, value_name = "DIR")]
    pub frames_dir: Option<PathBuf>,
    /// Write a JSON summary of the run (frames, statuses, speed, parameters).
    #[arg(long, value_name = "FILE")]
    pub summary_json: Option<PathBuf>,
    /// Write the track in MOT format (frame,id,x,y,w,h,conf,-1,-1,-1).
    #[arg(long, value_name = "FILE")]
    pub mot: Option<PathBuf>,
    /// Ground truth, one row per frame (OTB's x,y,w,h; VOT's polygons and TLP's frame,x,y,w,h,lost rows are
    /// read too): the summary then carries the metrics, and they are printed.
    #[arg(long, value_name = "GT.txt")]
    pub gt: Option<PathBuf>,
    /// Start from this box in the first frame, as X,Y,W,H in pixels (top-left corner and size), or as the
    /// first row of a VOT polygon (its bounding box) or TLP ground truth. Given again, each more
    /// box is another vehicle tracked at once (one camera-motion estimate with every vehicle kept
    /// out of it): vehicle N's results go to --csv and --summary-json with `.targetN` before the
    /// extension (est.csv → est.target2.csv) and into --mot with id N, --gt scores the first, and
    /// the clip and frames draw them all, each numbered.
    #[arg(long, value_name = "X,Y,W,H", allow_hyphen_values = true)]
    pub init_box: Vec<BBox>,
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
    /// Frame rate of the input, when the source has none or it is wrong.
    #[arg(long, value_name = "F", allow_negative_numbers = true)]
    pub fps: Option<f64>,
    /// Do not show a progress bar.
    #[arg(long)]
    pub no_progress: bool,
    /// Print nothing but errors and warnings.
    #[arg(short, long)]
    pub quiet: bool,
}

#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Folder for the demo's outputs.
    #[arg(long, value_name = "DIR", default_value = "ellitrack-demo")]
    pub out: PathBuf,
    /// Do not show a progress bar.
    #[arg(long)]
    pub no_progress: bool,
}

#[derive(Debug, Args)]
pub struct SynthArgs {
    /// Folder to write the clip, groundtruth_rect.txt and state.csv into.
    #[arg(value_name = "OUTDIR")]
    pub outdir: PathBuf,
    /// Random seed; the same options and seed give the same clip.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Number of frames.
    #[arg(long, default_value_t = 250)]
    pub frames: usize,
    /// Frame width in px.
    #[arg(long, default_value_t = 480)]
    pub width: i32,
    /// Frame height in px.
    #[arg(long, default_value_t = 270)]
    pub height: i32,
    /// Frames per second.
    #[arg(long, default_value_t = 25.0)]
    pub fps: f64,
    /// How the turntable follows the vehicle.
    #[arg(long, value_parser = choice!(PanBehaviour), default_value = "overshoot")]
    pub pan: PanBehaviour,
    /// Pan servo time constant in seconds (lag), a quarter of the overshoot period.
    #[arg(long, default_value_t = 0.35)]
    pub pan_lag: f64,
    /// Turntable jitter, px per frame (standard deviation).
    #[arg(long, default_value_t = 0.3)]
    pub pan_jitter: f64,
    /// Mean vehicle speed, scene px/s.
    #[arg(long, default_value_t = 90.0)]
    pub speed: f64,
    /// Largest vehicle acceleration, px/s².
    #[arg(long, default_value_t = 60.0)]
    pub accel: f64,
    /// Vehicle size in px, as WxH.
    #[arg(long, default_value = "56x26", value_name = "WxH")]
    pub vehicle_size: String,
    /// Sensor noise, grey levels (standard deviation).
    #[arg(long, default_value_t = 3.0)]
    pub noise: f64,
    /// Relative amplitude of the slow exposure drift (0.2 = ±20%).
    #[arg(long, default_value_t = 0.2)]
    pub exposure_drift: f64,
    /// Number of lamp posts passing in front of the vehicle.
    #[arg(long, default_value_t = 4)]
    pub occluders: usize,
    /// How much faster than the background the lamp posts shift (1 = pure rotation).
    #[arg(long, default_value_t = 1.0)]
    pub parallax: f64,
    /// Lamp-post width as a share of the vehicle's width.
    #[arg(long, default_value_t = 0.12)]
    pub post_width: f64,
    /// Relative change of the vehicle's size per second (0.1 = grows 10%/s as it approaches).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub scale_rate: f64,
    /// Another vehicle on the road at once (blue), LEAD,LANE,SPEED[,alike]: scene px ahead of the
    /// main vehicle's start, px below its path (negative: a farther lane), px/s along the road;
    /// `alike` draws it as the main vehicle is drawn (a look-alike).
    /// Repeat for more; each one's ground truth goes to groundtruth_rect.vehicleN.txt (N = 2, 3, …).
    #[arg(long = "other", value_name = "LEAD,LANE,SPEED[,alike]", allow_hyphen_values = true)]
    pub others: Vec<String>,
    /// File name of the clip inside OUTDIR; the extension picks the codec.
    #[arg(long, default_value = "clip.avi", value_name = "NAME")]
    pub clip_name: String,
}

#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Ground truth: one row per frame, OTB's x,y,w,h (VOT's x1,y1,…,x4,y4 polygons and TLP's
    /// frame,x,y,w,h,lost rows are read too; a row without a box is left out of every score).
    #[arg(long, value_name = "GT.txt")]
    pub gt: PathBuf,
    /// Estimates written by `ellitrack track --csv`; repeat to compare runs on one plot.
    #[arg(long, value_name = "EST.csv", required = true)]
    pub est: Vec<PathBuf>,
    /// Print the metrics as JSON.
    #[arg(long)]
    pub json: bool,
    /// Draw precision and success curves, centre error against the ellipse's bound, and the
    /// ellipse's area with status bands into this PNG.
    #[arg(long, value_name = "OUT.png")]
    pub plot: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct ConfigArgs {
    /// Print the whole default configuration as TOML.
    #[arg(long)]
    pub print_default: bool,
    /// Check a configuration file and say what is wrong with it.
    #[arg(long, value_name = "CFG.toml")]
    pub check: Option<PathBuf>,
}

/// The demo asset, compiled into the binary so `demo` works from anywhere.
pub const DEMO_CLIP: &[u8] = include_bytes!("../../assets/demo/clip.mp4");
pub const DEMO_GT: &str = include_str!("../../assets/demo/groundtruth_rect.txt");
pub const DEMO_CONFIG: &str = include_str!("../../assets/demo/config.toml");

/// Runs a parsed command line.
pub fn run(cli: Cli, interrupt: &AtomicBool) -> Result<()> {
    match cli.command {
        Command::Track(a) => track(a, interrupt),
        Command::Demo(a) => demo(a, interrupt),
        Command::Synth(a) => synth(a, interrupt),
        Command::Eval(a) => eval(a),
        Command::Filter(a) => filter(a),
        Command::Simulate(a) => simulate(a),
        Command::Config(a) => config(a),
        Command::Batch(a) => batch::batch(a, interrupt),
        Command::BatchReport(a) => batch::batch_report(a),
    }
}

/// The configuration `track` and `batch` run with: the file (or the defaults) with the
/// `--detector` and `--filter` overrides; `--fps`, when given, must be a positive number.
fn effective_config(
    path: Option<&Path>,
    detector: Option<DetectorKind>,
    filter: Option<FilterKind>,
    fps: Option<f64>,
) -> Result<Config> {
    let mut cfg = match path {
        Some(p) => Config::load(p)?,
        None => Config::default(),
    };
    if let Some(d) = detector {
        cfg.detector.kind = d;
    }
    if let Some(f) = filter {
        cfg.filter.kind = f;
    }
    if let Some(f) = fps {
        if !(f.is_finite() && f > 0.0) {
            bail!("--fps must be a positive number, got {f}");
        }
    }
    Ok(cfg)
}

fn track(a: TrackArgs, interrupt: &AtomicBool) -> Result<()> {
    let cfg = effective_config(a.config.as_deref(), a.detector, a.filter, a.fps)?;
    if a.output.is_none()
        && a.csv.is_none()
        && a.frames_dir.is_none()
        && a.summary_json.is_none()
        && a.mot.is_none()
        && !a.quiet
    {
        eprintln!("note: no output requested (-o, --csv, --frames-dir, --summary-json, --mot); tracking only");
    }
    let opts = RunOptions {
        input: a.input.clone(),
        output_clip: a.output.clone(),
        csv: a.csv.clone(),
        frames_dir: a.frames_dir.clone(),
        summary_json: a.summary_json.clone(),
        mot: a.mot.clone(),
        init_box: a.init_box.first().copied(),
        more_boxes: a.init_box.iter().skip(1).copied().collect(),
        fps: a.fps,
        compare: a.compare,
        progress: !a.no_progress && !a.quiet,
        gt: a.gt.clone(),
        csv_extra: a.csv_extra,
        config: a.config.clone(),
        frames_done: None,
    };
    let s = run_track(cfg, &opts, interrupt)?;
    if s.interrupted {
        eprintln!("interrupted at frame {}: outputs are complete for the {} frames processed", s.frames, s.frames);
    }
    if !a.quiet {
        // "init 1, update 249"
        let tally = |st: &std::collections::BTreeMap<String, usize>| {
            st.iter().map(|(k, v)| format!("{k} {v}")).collect::<Vec<_>>().join(", ")
        };
        eprintln!(
            "{}: {} frames ({}x{}, {:.1} fps input) in {:.1} s = {:.1} fps; {}",
            s.input,
            s.frames,
            s.width,
            s.height,
            s.fps_input,
            s.elapsed_s,
            s.fps_processing,
            tally(&s.statuses)
        );
        for (k, st) in s.more_statuses.iter().enumerate() {
            eprintln!("vehicle {}: {}", k + 2, tally(st));
        }
        if let Some(m) = &s.metrics {
            eprint!("{}", m.to_text());
        }
    }
    Ok(())
}

fn demo(a: DemoArgs, interrupt: &AtomicBool) -> Result<()> {
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let input = a.out.join("input.mp4");
    ellitrack::io::output::write_bytes(&input, DEMO_CLIP).with_context(|| format!("writing {}", input.display()))?;
    let gt_path = a.out.join("groundtruth_rect.txt");
    ellitrack::io::output::write_text(&gt_path, DEMO_GT).with_context(|| format!("writing {}", gt_path.display()))?;
    let cfg = Config::from_toml(DEMO_CONFIG, "assets/demo/config.toml")?;
    let gt = ellitrack::eval::read_groundtruth(&gt_path)?;
    let init = gt.first().copied().flatten().context("the demo ground truth has no first box")?;
    let csv = a.out.join("estimates.csv");
    let clip = a.out.join("annotated.mp4");
    let opts = RunOptions {
        input: input.display().to_string(),
        output_clip: Some(clip.clone()),
        csv: Some(csv.clone()),
        summary_json: Some(a.out.join("summary.json")),
        init_box: Some(init),
        progress: !a.no_progress,
        ..Default::default()
    };
    let opts = RunOptions { gt: Some(gt_path.clone()), ..opts };
    let s = run_track(cfg, &opts, interrupt)?;
    let m = s.metrics.clone().context("metrics missing")?;
    let est = ellitrack::eval::read_estimates(&csv)?;
    let plot = a.out.join("plot.png");
    ellitrack::eval::plot(&plot, &gt, &[("demo".to_string(), est)])?;
    let report = format!(
        "ellitrack demo: synthetic turntable clip (assets/demo), OTB protocol (--init-box from line 1)\n\
         {} frames {}x{} in {:.1} s ({:.1} fps, codec {})\n\n{}\n\
         outputs: {} (annotated), {} (per-frame CSV), {} (plots)\n",
        s.frames,
        s.width,
        s.height,
        s.elapsed_s,
        s.fps_processing,
        s.clip_codec.as_deref().unwrap_or("-"),
        m.to_text(),
        clip.display(),
        csv.display(),
        plot.display()
    );
    let report_path = a.out.join("report.txt");
    ellitrack::io::output::write_text(&report_path, &report)?;
    print!("{report}");
    if s.interrupted {
        eprintln!("interrupted at frame {}: outputs are complete for the {} frames processed", s.frames, s.frames);
    }
    Ok(())
}

fn parse_size(s: &str) -> Result<(i32, i32)> {
    let (w, h) = s.split_once(['x', 'X']).with_context(|| format!("--vehicle-size: expected WxH, got {s:?}"))?;
    Ok((
        w.trim().parse().with_context(|| format!("--vehicle-size: bad width {w:?}"))?,
        h.trim().parse().with_context(|| format!("--vehicle-size: bad height {h:?}"))?,
    ))
}

/// `--other LEAD,LANE,SPEED[,alike]`.
fn parse_other(s: &str) -> Result<ellitrack::synth::OtherVehicle> {
    let v: Vec<&str> = s.split(',').map(str::trim).collect();
    let (lead, lane, speed, look_alike) = match v[..] {
        [lead, lane, speed] => (lead, lane, speed, false),
        [lead, lane, speed, "alike"] => (lead, lane, speed, true),
        _ => bail!("--other: expected LEAD,LANE,SPEED or LEAD,LANE,SPEED,alike, got {s:?}"),
    };
    let num = |name: &str, x: &str| -> Result<f64> {
        let v: f64 = x.parse().with_context(|| format!("--other: bad {name} {x:?}"))?;
        ensure!(v.is_finite(), "--other: {name} must be finite, got {x:?}");
        Ok(v)
    };
    Ok(ellitrack::synth::OtherVehicle {
        lead_px: num("lead", lead)?,
        lane_px: num("lane", lane)?,
        speed_px_s: num("speed", speed)?,
        look_alike,
    })
}

fn synth(a: SynthArgs, interrupt: &AtomicBool) -> Result<()> {
    let (vw, vh) = parse_size(&a.vehicle_size)?;
    let opts = SynthOptions {
        seed: a.seed,
        frames: a.frames,
        width: a.width,
        height: a.height,
        fps: a.fps,
        pan: a.pan,
        pan_lag_s: a.pan_lag,
        pan_jitter_px: a.pan_jitter,
        speed_px_s: a.speed,
        accel_px_s2: a.accel,
        vehicle_w: vw,
        vehicle_h: vh,
        noise: a.noise,
        exposure_drift: a.exposure_drift,
        occluders: a.occluders,
        parallax: a.parallax,
        post_width: a.post_width,
        scale_rate: a.scale_rate,
        others: a.others.iter().map(|o| parse_other(o)).collect::<Result<_>>()?,
    };
    let mut sc = Scenario::new(opts)?;
    let out = sc.frames_out_of_view();
    if out > 0 {
        eprintln!("warning: the vehicle is partly or wholly out of view in {out} of {} frames (slow the vehicle or the pan lag)", sc.len());
    }
    let (clip, codec) = sc.write_all_until(&a.outdir, &a.clip_name, interrupt)?;
    let first = sc.truth()[0];
    eprintln!(
        "wrote {} ({} frames, {codec}), groundtruth_rect.txt and state.csv in {}; first box {:.2},{:.2},{:.2},{:.2}",
        clip.display(),
        sc.len(),
        a.outdir.display(),
        first.box_x,
        first.box_y,
        first.box_w,
        first.box_h
    );
    for j in 0..sc.opts.others.len() {
        let t = sc.other_truth(j)[0];
        eprintln!(
            "vehicle {}: groundtruth_rect.vehicle{}.txt; first box {:.2},{:.2},{:.2},{:.2}",
            j + 2,
            j + 2,
            t.box_x,
            t.box_y,
            t.box_w,
            t.box_h
        );
    }
    Ok(())
}

fn eval(a: EvalArgs) -> Result<()> {
    if let Some(p) = &a.plot {
        let mut inputs = vec![Named::new("--gt", &a.gt)];
        inputs.extend(a.est.iter().map(|e| Named::new("--est", e)));
        ellitrack::io::paths::check(&inputs, &[Named::new("--plot", p)])?;
    }
    let gt = ellitrack::eval::read_groundtruth(&a.gt)?;
    let mut runs = Vec::with_capacity(a.est.len());
    for p in &a.est {
        let name = p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| p.display().to_string());
        let est = ellitrack::eval::read_estimates(p)?;
        let last = est.iter().map(|r| r.frame).max().unwrap_or(0);
        if last > gt.len() {
            eprintln!(
                "warning: {} has {last} frames but {} only {} lines: frames {}–{last} are not scored",
                p.display(),
                a.gt.display(),
                gt.len(),
                gt.len() + 1
            );
        } else if last < gt.len() {
            // An interrupted or cut-short run writes the frames it did: scored, the rest count as
            // frames without an estimate, which lowers every share.
            eprintln!(
                "warning: {} has {last} frames but {} has {} lines: frames {}–{} are scored as having no estimate \
                 (an interrupted or cut-short run?)",
                p.display(),
                a.gt.display(),
                gt.len(),
                last + 1,
                gt.len()
            );
        }
        runs.push((name, est));
    }
    let metrics: Vec<(String, ellitrack::eval::Metrics)> =
        runs.iter().map(|(n, e)| (n.clone(), ellitrack::eval::evaluate(&gt, e))).collect();
    if a.json {
        if metrics.len() == 1 {
            println!("{}", serde_json::to_string_pretty(&metrics[0].1)?);
        } else {
            let map: std::collections::BTreeMap<_, _> = metrics.into_iter().collect();
            println!("{}", serde_json::to_string_pretty(&map)?);
        }
    } else {
        for (i, (name, m)) in metrics.iter().enumerate() {
            if metrics.len() > 1 {
                println!("{}== {name} ==", if i > 0 { "\n" } else { "" });
            }
            print!("{}", m.to_text());
        }
    }
    if let Some(p) = &a.plot {
        ellitrack::eval::plot(p, &gt, &runs)?;
    }
    Ok(())
}

fn filter(a: FilterArgs) -> Result<()> {
    if let Some(p) = &a.output {
        ellitrack::io::paths::check(
            &[Named::new("MEAS", &a.meas), Named::new("--model", &a.model)],
            &[Named::new("-o", p)],
        )?;
    }
    ellitrack::offline::filter_file(&a.model, &a.meas, a.output.as_deref(), a.filter)?;
    Ok(())
}

fn simulate(a: SimulateArgs) -> Result<()> {
    if a.steps < 2 {
        bail!("--steps must be at least 2");
    }
    let opts = ellitrack::simulate::SimOptions { steps: a.steps, seed: a.seed, ..Default::default() };
    let (_, text) = ellitrack::simulate::run(&opts, &a.out)?;
    print!("{text}");
    eprintln!("wrote simulate.csv, trajectories.png, errors.png and summary.txt in {}", a.out.display());
    Ok(())
}

fn config(a: ConfigArgs) -> Result<()> {
    if let Some(p) = &a.check {
        Config::load(p)?;
        println!("{}: ok", p.display());
        return Ok(());
    }
    if a.print_default {
        print!("{}", Config::default_toml());
        return Ok(());
    }
    bail!("config: say --print-default or --check CFG.toml")
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn verify_cli() {
        Cli::command().debug_assert();
    }

    #[test]
    fn choice_names_are_the_configuration_names() {
        // The CLI offers `name()`; the TOML file and the summary JSON use serde's names: one word each.
        let serde_name = |v: String| v.trim_matches('"').to_string();
        for k in DetectorKind::ALL {
            assert_eq!(serde_name(serde_json::to_string(&k).unwrap()), k.name());
        }
        for k in FilterKind::ALL {
            assert_eq!(serde_name(serde_json::to_string(k).unwrap()), k.name());
        }
        for k in PanBehaviour::ALL {
            assert_eq!(serde_name(serde_json::to_string(&k).unwrap()), k.name());
        }
        let a =
            Cli::try_parse_from(["ellitrack", "track", "x.mp4", "--detector", "color", "--filter", "kalman"]).unwrap();
        let Command::Track(t) = a.command else { panic!("not track") };
        assert_eq!((t.detector, t.filter), (Some(DetectorKind::Color), Some(FilterKind::Kalman)));
        assert!(Cli::try_parse_from(["ellitrack", "track", "x.mp4", "--detector", "sonar"]).is_err());
    }

    #[test]
    fn the_demo_runs_with_the_defaults_as_printed() {
        // assets/README.md: the demo's config.toml is `config --print-default`. A snapshot that
        // misses keys added since still parses (they take their defaults) but no longer shows the
        // reader what the demo runs with.
        assert!(
            DEMO_CONFIG == Config::default_toml(),
            "assets/demo/config.toml is not `config --print-default`: regenerate it (assets/README.md)"
        );
        assert_eq!(Config::from_toml(DEMO_CONFIG, "assets/demo/config.toml").unwrap(), Config::default());
    }
}
