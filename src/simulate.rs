//! `ellitrack simulate`: the paper's simulation example (Yue & Wang, §IV) — state [s, v],
//! A = [[1, δt], [0, 1]], y = [1 1]x + v with bounded noise — run through the set-membership
//! filter, the Kalman filter and the paper's printed recursion on the same data, with a CSV and
//! plots of the trajectories and of the errors against each filter's bound.
//!
//! The noise is adversarial within its bounds (the bounds' promise is only that it stays inside
//! them): the process noise spends long stretches at the edge of its ellipse and the measurement
//! noise switches between ±σ, which is where the bounds are tested.

#![allow(non_snake_case)]

use crate::error::{Error, Result};
use crate::filter::{AnyFilter, Estimate, FilterKind, LinearModel, StateFilter};
use crate::geometry::Ellipsoid;
use crate::plot::{Band, Line, Marks, Panel};
use nalgebra::{Matrix2, SMatrix, SVector, Vector2};
use plotters::style::RGBColor;
use rand::{Rng, SeedableRng};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

/// Parameters of the example.
#[derive(Debug, Clone, serde::Serialize)]
pub struct SimOptions {
    pub steps: usize,
    pub dt: f64,
    /// Semi-axes of the process-noise ellipse E(0, diag(q_s², q_v²)).
    pub q_s: f64,
    pub q_v: f64,
    /// Measurement bound |v| ≤ σ.
    pub sigma: f64,
    pub seed: u64,
}

impl Default for SimOptions {
    fn default() -> Self {
        Self { steps: 200, dt: 0.1, q_s: 0.02, q_v: 0.1, sigma: 0.5, seed: 1 }
    }
}

/// What each filter did.
#[derive(Debug, Clone, serde::Serialize)]
pub struct FilterSummary {
    pub filter: String,
    /// Share of steps whose true state lies in the reported region.
    pub contains_truth: f64,
    /// Root-mean-square error of the centre in s.
    pub rmse_s: f64,
    /// Mean half-width of the reported region along s.
    pub mean_bound_s: f64,
}

const KINDS: [FilterKind; 3] = [FilterKind::SetMembership, FilterKind::Kalman, FilterKind::Paper];
const COLOURS: [RGBColor; 3] = [RGBColor(0, 140, 200), RGBColor(230, 120, 0), RGBColor(200, 30, 60)];

fn label(k: FilterKind) -> &'static str {
    match k {
        FilterKind::SetMembership => "set-membership (ours)",
        FilterKind::Kalman => "Kalman (99% region)",
        FilterKind::Paper => "paper's recursion (as printed)",
    }
}

/// Runs the example and writes `simulate.csv`, `trajectories.png`, `errors.png` and
/// `summary.txt` into `out`; returns each filter's summary and the text of `summary.txt`.
pub fn run(opts: &SimOptions, out: &Path) -> Result<(Vec<FilterSummary>, String)> {
    std::fs::create_dir_all(out).map_err(|e| Error::output(out.display(), format!("cannot create the folder: {e}")))?;
    let model = example_model(opts);
    let (truth, ys) = simulate_data(opts, &model);
    let init = Ellipsoid::new(Vector2::zeros(), Matrix2::new(4.0, 0.0, 0.0, 4.0));
    debug_assert!(init.contains(&truth[0], 0.0));
    let regions = run_filters(&model, &init, &ys)?;
    write_csv(&out.join("simulate.csv"), opts, &truth, &ys, &regions)?;
    let summaries = summarise(opts, &truth, &regions);
    draw_trajectories(&out.join("trajectories.png"), opts, &truth, &ys, &regions)?;
    draw_errors(&out.join("errors.png"), opts.dt, &truth, &regions, &summaries)?;
    let text = summary_text(opts, &summaries);
    crate::io::output::write_text(&out.join("summary.txt"), &text)
        .map_err(|e| Error::output(out.display(), e.to_string()))?;
    Ok((summaries, text))
}

/// The paper's model: A = [[1, δt], [0, 1]], y = [1 1]x + v, Q = diag(q_s², q_v²), |v| ≤ σ.
fn example_model(opts: &SimOptions) -> LinearModel<2, 1> {
    let dt = opts.dt;
    let Q = Matrix2::new(opts.q_s * opts.q_s, 0.0, 0.0, opts.q_v * opts.q_v);
    LinearModel::<2, 1> {
        A: Matrix2::new(1.0, dt, 0.0, 1.0),
        C: SMatrix::<f64, 1, 2>::new(1.0, 1.0),
        Q,
        w_centre: SVector::zeros(),
        sigma: SVector::<f64, 1>::new(opts.sigma),
    }
}

/// The true states and the measurements, with the adversarial noise described at the top.
fn simulate_data(opts: &SimOptions, model: &LinearModel<2, 1>) -> (Vec<Vector2<f64>>, Vec<f64>) {
    let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(opts.seed);
    let mut x = Vector2::new(1.0, 0.5);
    let mut truth = Vec::with_capacity(opts.steps);
    let mut ys = Vec::with_capacity(opts.steps);
    let mut phase = 0.0f64;
    for k in 0..opts.steps {
        if k > 0 {
            // process noise on the boundary of its ellipse for stretches, inside otherwise
            phase += r.gen_range(0.0..0.6);
            let radius = if (k / 15) % 2 == 0 { 1.0 } else { r.gen_range(0.0f64..1.0).sqrt() };
            let w = Vector2::new(opts.q_s * phase.cos(), opts.q_v * phase.sin()) * radius;
            x = model.A * x + w;
        }
        let v = if (k / 7) % 3 == 0 {
            r.gen_range(-opts.sigma..opts.sigma)
        } else if r.gen_bool(0.5) {
            opts.sigma
        } else {
            -opts.sigma
        };
        truth.push(x);
        ys.push((model.C * x)[0] + v);
    }
    (truth, ys)
}

/// Each filter of `KINDS` run on the same measurements: its reported region at every step.
fn run_filters(model: &LinearModel<2, 1>, init: &Ellipsoid<2>, ys: &[f64]) -> Result<Vec<Vec<Ellipsoid<2>>>> {
    let mut regions: Vec<Vec<Ellipsoid<2>>> = Vec::new();
    for kind in KINDS {
        let f = AnyFilter::new(kind, model.clone());
        let mut est: Estimate<2> = f.initial(init);
        let mut rs = Vec::with_capacity(ys.len());
        for (k, y) in ys.iter().enumerate() {
            if k > 0 {
                est = f.predict(&est)?;
            }
            est = f.update(&est, &[Some(*y)])?;
            rs.push(f.region(&est));
        }
        regions.push(rs);
    }
    Ok(regions)
}

/// `simulate.csv`: one row per step with the truth, the measurement and each filter's centre,
/// half-widths and whether its region holds the truth.
fn write_csv(
    csv_path: &Path,
    opts: &SimOptions,
    truth: &[Vector2<f64>],
    ys: &[f64],
    regions: &[Vec<Ellipsoid<2>>],
) -> Result<()> {
    let dt = opts.dt;
    let mut f = crate::io::output::AtomicFile::create(csv_path)
        .map_err(|e| Error::output(csv_path.display(), e.to_string()))?;
    let mut header = String::from("k,t,s,v,y");
    for kind in KINDS {
        let n = kind.name();
        let _ = write!(header, ",{n}_s,{n}_v,{n}_bound_s,{n}_bound_v,{n}_inside");
    }
    let io = |e: std::io::Error| Error::output(csv_path.display(), e.to_string());
    writeln!(f, "{header}").map_err(io)?;
    for k in 0..opts.steps {
        let mut line = format!("{k},{},{},{},{}", k as f64 * dt, truth[k][0], truth[k][1], ys[k]);
        for rs in regions {
            let e = &rs[k];
            let inside = e.contains(&truth[k], 1e-9) as u8;
            let _ = write!(
                line,
                ",{},{},{},{},{inside}",
                e.centre[0],
                e.centre[1],
                e.shape[(0, 0)].sqrt(),
                e.shape[(1, 1)].sqrt()
            );
        }
        writeln!(f, "{line}").map_err(io)?;
    }
    f.commit().map_err(io)?;
    Ok(())
}

/// Each filter's share of steps holding the truth, RMSE in s and mean bound along s.
fn summarise(opts: &SimOptions, truth: &[Vector2<f64>], regions: &[Vec<Ellipsoid<2>>]) -> Vec<FilterSummary> {
    let mut summaries = Vec::new();
    for (kind, rs) in KINDS.iter().zip(regions) {
        let n = opts.steps as f64;
        let inside = rs.iter().zip(truth).filter(|(e, x)| e.contains(x, 1e-9)).count() as f64 / n;
        let rmse = (rs.iter().zip(truth).map(|(e, x)| (e.centre[0] - x[0]).powi(2)).sum::<f64>() / n).sqrt();
        let bound = rs.iter().map(|e| e.shape[(0, 0)].sqrt()).sum::<f64>() / n;
        summaries.push(FilterSummary {
            filter: kind.name().into(),
            contains_truth: inside,
            rmse_s: rmse,
            mean_bound_s: bound,
        });
    }
    summaries
}

/// `trajectories.png`: s (truth, measurement, estimates) above v (truth, estimates).
fn draw_trajectories(
    path: &Path,
    opts: &SimOptions,
    truth: &[Vector2<f64>],
    ys: &[f64],
    regions: &[Vec<Ellipsoid<2>>],
) -> Result<()> {
    let dt = opts.dt;
    let t = |k: usize| k as f64 * dt;
    let mut traj_s = Panel::new("Position s: truth, measurement, estimates", "time (s)", "s");
    let mut traj_v = Panel::new("Velocity v: truth and estimates", "time (s)", "v (per s)");
    traj_s.lines.push(Line {
        label: "measured y = s + v + noise".into(),
        colour: RGBColor(170, 170, 170),
        points: (0..opts.steps).map(|k| (t(k), ys[k])).collect(),
        width: 1,
    });
    traj_s.lines.push(Line {
        label: "true s".into(),
        colour: RGBColor(0, 0, 0),
        points: (0..opts.steps).map(|k| (t(k), truth[k][0])).collect(),
        width: 2,
    });
    traj_v.lines.push(Line {
        label: "true v".into(),
        colour: RGBColor(0, 0, 0),
        points: (0..opts.steps).map(|k| (t(k), truth[k][1])).collect(),
        width: 2,
    });
    for ((kind, rs), c) in KINDS.iter().zip(regions).zip(COLOURS) {
        traj_s.lines.push(Line {
            label: label(*kind).into(),
            colour: c,
            points: rs.iter().enumerate().map(|(k, e)| (t(k), e.centre[0])).collect(),
            width: 1,
        });
        traj_v.lines.push(Line {
            label: label(*kind).into(),
            colour: c,
            points: rs.iter().enumerate().map(|(k, e)| (t(k), e.centre[1])).collect(),
            width: 1,
        });
    }
    crate::plot::draw(path, 1100, 800, 1, &[traj_s, traj_v])
}

/// `errors.png`: one panel per filter, its error in s against its bound.
fn draw_errors(
    path: &Path,
    dt: f64,
    truth: &[Vector2<f64>],
    regions: &[Vec<Ellipsoid<2>>],
    summaries: &[FilterSummary],
) -> Result<()> {
    // One scale for ours and Kalman, set by the set-membership bound; the paper's recursion
    // diverges, so its panel is scaled to show how far.
    let ymax = regions[0].iter().skip(5).map(|e| e.shape[(0, 0)].sqrt()).fold(0.0, f64::max) * 1.5;
    let panels: Vec<Panel> = KINDS
        .iter()
        .zip(regions)
        .zip(COLOURS.iter().zip(summaries))
        .map(|((kind, rs), (c, s))| {
            let y_range = (*kind != FilterKind::Paper).then_some((-ymax, ymax));
            error_panel(*kind, *c, s, rs, truth, dt, y_range)
        })
        .collect();
    crate::plot::draw(path, 1100, 1050, 1, &panels)
}

/// One filter's error in s over time, the ± band of its bound along s, and crosses where the
/// truth left its region.
fn error_panel(
    kind: FilterKind,
    c: RGBColor,
    s: &FilterSummary,
    rs: &[Ellipsoid<2>],
    truth: &[Vector2<f64>],
    dt: f64,
    y_range: Option<(f64, f64)>,
) -> Panel {
    let t = |k: usize| k as f64 * dt;
    let mut p = Panel::new(
        &format!("{}: error in s and its bound — truth inside {:.1}% of steps", label(kind), 100.0 * s.contains_truth),
        "time (s)",
        "estimate − true s",
    );
    p.bands.push(Band {
        label: "± bound of the reported region along s".into(),
        colour: c,
        points: rs.iter().enumerate().map(|(k, e)| (t(k), -e.shape[(0, 0)].sqrt(), e.shape[(0, 0)].sqrt())).collect(),
    });
    p.lines.push(Line {
        label: "error".into(),
        colour: c,
        points: rs.iter().enumerate().map(|(k, e)| (t(k), e.centre[0] - truth[k][0])).collect(),
        width: 2,
    });
    p.marks.push(Marks {
        label: "truth outside the region".into(),
        colour: RGBColor(0, 0, 0),
        points: rs
            .iter()
            .enumerate()
            .filter(|(k, e)| !e.contains(&truth[*k], 1e-9))
            .map(|(k, e)| (t(k), e.centre[0] - truth[k][0]))
            .collect(),
    });
    p.y_range = y_range;
    p
}

/// The text of `summary.txt`: the example's parameters and one line per filter.
fn summary_text(opts: &SimOptions, summaries: &[FilterSummary]) -> String {
    let dt = opts.dt;
    let mut text = format!(
        "ellitrack simulate: the paper's example (state [s, v], A = [[1, {dt}], [0, 1]], y = s + v + noise)\n\
         {} steps, process noise in E(0, diag({}², {}²)), |measurement noise| <= {}, seed {}\n\n",
        opts.steps, opts.q_s, opts.q_v, opts.sigma, opts.seed
    );
    for s in summaries {
        let _ = writeln!(
            text,
            "{:<32} truth inside {:>6.1}% of steps   RMSE(s) {:.3}   mean bound(s) {:.3}",
            label(match s.filter.as_str() {
                "setmember" => FilterKind::SetMembership,
                "kalman" => FilterKind::Kalman,
                _ => FilterKind::Paper,
            }),
            100.0 * s.contains_truth,
            s.rmse_s,
            s.mean_bound_s
        );
    }
    text
}
