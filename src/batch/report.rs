//! `ellitrack batch-report DIR`: merges every finished clip's summary under DIR into
//! `report.csv`, `report.json` and `report.png`, one row per clip in name order, with the means.
//!
//! Only what a clip's outputs determine goes in — no wall time, no processing speed, no absolute
//! path — so the report of a batch run on a laptop, on four Slurm tasks or resumed after a kill
//! is the same, byte for byte. (`fps` is the input's frame rate.)

use super::{Done, DONE_FILE, FAILED_FILE, SUMMARY_FILE};
use crate::error::{Error, Result};
use serde_json::Value;
use std::collections::BTreeMap;
use std::io::Write as _;
use std::path::Path;

pub const REPORT_CSV: &str = "report.csv";
pub const REPORT_JSON: &str = "report.json";
pub const REPORT_PNG: &str = "report.png";
/// The name of the means row in `report.csv` (not a possible clip name: it has parentheses).
pub const MEAN_ROW: &str = "(mean)";

/// Statuses, in the order of the report's columns.
pub const STATUSES: [&str; 7] = ["init", "update", "coast", "outlier", "uncertain", "reset", "lost"];
/// OTB metrics of the summary (`eval`), in column order; empty without ground truth.
pub const METRICS: [&str; 8] = [
    "success_auc",
    "precision_20px",
    "mean_centre_error_px",
    "inside_ellipse",
    "inside_ellipse_2px",
    "ellipse_le_box",
    "honest",
    "useful",
];

/// Premise outcomes (`verified`, then each failed check, as `--csv-extra`'s `premise` column),
/// in column order (`premise_<outcome>`: frames).
pub const PREMISE: [&str; 11] = [
    "verified",
    "no_match",
    "weak",
    "colour",
    "elsewhere",
    "adrift",
    "edge",
    "rival",
    "outside_set",
    "motion",
    "unconfirmed",
];

/// One finished clip.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Row {
    pub name: String,
    pub input: String,
    pub frames: usize,
    pub width: i64,
    pub height: i64,
    /// The input's frame rate.
    pub fps: f64,
    pub statuses: BTreeMap<String, usize>,
    /// Share of frames whose set is vouched for (every status but `uncertain` and `lost`).
    pub vouching: f64,
    /// The metrics, when the clip had ground truth (a metric with no frame to score is `None`).
    pub metrics: Option<BTreeMap<String, Option<f64>>>,
    /// Frames per premise outcome; `None` for a summary written before it was counted.
    pub premise: Option<BTreeMap<String, usize>>,
}

/// A clip that failed, with its one-line reason.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Failed {
    pub name: String,
    pub reason: String,
}

/// The merged report.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Report {
    pub clips: Vec<Row>,
    /// Means over the clips (metrics over the clips that have them).
    pub mean: BTreeMap<String, Option<f64>>,
    pub failed: Vec<Failed>,
    /// Clip folders with neither a `.done` nor a failure: not run yet, running, or stopped.
    pub incomplete: Vec<String>,
}

fn row_of(name: &str, dir: &Path) -> std::result::Result<Row, String> {
    let done: Done = serde_json::from_str(&std::fs::read_to_string(dir.join(DONE_FILE)).map_err(|e| e.to_string())?)
        .map_err(|e| format!("{DONE_FILE}: {e}"))?;
    let s: Value = serde_json::from_str(&std::fs::read_to_string(dir.join(SUMMARY_FILE)).map_err(|e| e.to_string())?)
        .map_err(|e| format!("{SUMMARY_FILE}: {e}"))?;
    let int = |k: &str| s.get(k).and_then(Value::as_i64).ok_or_else(|| format!("{SUMMARY_FILE} has no {k}"));
    let frames = int("frames")? as usize;
    let mut statuses: BTreeMap<String, usize> = STATUSES.iter().map(|k| (k.to_string(), 0)).collect();
    if let Some(m) = s.get("statuses").and_then(Value::as_object) {
        for (k, v) in m {
            statuses.insert(k.clone(), v.as_u64().unwrap_or(0) as usize);
        }
    }
    let not_vouching: usize = ["uncertain", "lost"].iter().map(|k| statuses.get(*k).copied().unwrap_or(0)).sum();
    let metrics = s.get("metrics").and_then(Value::as_object).map(|m| {
        METRICS.iter().map(|k| (k.to_string(), m.get(*k).and_then(Value::as_f64).filter(|v| v.is_finite()))).collect()
    });
    Ok(Row {
        name: name.to_string(),
        input: done.key.input,
        frames,
        width: int("width")?,
        height: int("height")?,
        fps: s.get("fps_input").and_then(Value::as_f64).unwrap_or(f64::NAN),
        statuses,
        vouching: if frames == 0 { 0.0 } else { (frames - not_vouching.min(frames)) as f64 / frames as f64 },
        metrics,
        premise: s.get("premise").and_then(Value::as_object).map(|m| {
            PREMISE.iter().map(|k| (k.to_string(), m.get(*k).and_then(Value::as_u64).unwrap_or(0) as usize)).collect()
        }),
    })
}

/// Reads every clip folder under `dir` (hidden ones and files aside).
pub fn collect(dir: &Path) -> Result<Report> {
    let rd = std::fs::read_dir(dir)
        .map_err(|e| Error::input(dir.display(), format!("cannot read the batch folder: {e}")))?;
    let mut names: Vec<String> = rd
        .flatten()
        .filter(|e| e.path().is_dir())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with('.'))
        .collect();
    names.sort_by(|a, b| natord::compare(a, b));
    let mut report = Report { clips: Vec::new(), mean: BTreeMap::new(), failed: Vec::new(), incomplete: Vec::new() };
    for name in names {
        let d = dir.join(&name);
        if d.join(DONE_FILE).is_file() {
            match row_of(&name, &d) {
                Ok(r) => report.clips.push(r),
                Err(e) => report.failed.push(Failed { name, reason: format!("unreadable outputs: {e}") }),
            }
        } else if let Ok(why) = std::fs::read_to_string(d.join(FAILED_FILE)) {
            report.failed.push(Failed { name, reason: why.trim().to_string() });
        } else {
            report.incomplete.push(name);
        }
    }
    report.mean = means(&report.clips);
    Ok(report)
}

fn mean(v: impl Iterator<Item = Option<f64>>) -> Option<f64> {
    let (s, n) = v.flatten().fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (n > 0).then(|| s / n as f64)
}

/// The column means: frames, each status's count, the vouching share, each metric.
fn means(rows: &[Row]) -> BTreeMap<String, Option<f64>> {
    let mut m = BTreeMap::new();
    m.insert("frames".into(), mean(rows.iter().map(|r| Some(r.frames as f64))));
    m.insert("fps".into(), mean(rows.iter().map(|r| Some(r.fps).filter(|f| f.is_finite()))));
    for s in STATUSES {
        m.insert(s.into(), mean(rows.iter().map(|r| r.statuses.get(s).map(|&n| n as f64))));
    }
    m.insert("vouching".into(), mean(rows.iter().map(|r| Some(r.vouching))));
    for k in METRICS {
        m.insert(k.into(), mean(rows.iter().map(|r| r.metrics.as_ref().and_then(|mm| mm.get(k).copied().flatten()))));
    }
    for k in PREMISE {
        let v = mean(rows.iter().map(|r| r.premise.as_ref().and_then(|p| p.get(k)).map(|&n| n as f64)));
        m.insert(format!("premise_{k}"), v);
    }
    m
}

fn fmt(v: Option<f64>, decimals: usize) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.decimals$}"),
        _ => String::new(),
    }
}

/// The report as CSV text: a header, one row per clip, then the means row.
pub fn to_csv(r: &Report) -> Result<String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["name", "input", "frames", "width", "height", "fps"];
    header.extend(STATUSES);
    header.push("vouching");
    header.extend(METRICS);
    let premise_cols: Vec<String> = PREMISE.iter().map(|k| format!("premise_{k}")).collect();
    header.extend(premise_cols.iter().map(String::as_str));
    let csv_err = |e: csv::Error| Error::Usage(format!("writing the report: {e}"));
    w.write_record(&header).map_err(csv_err)?;
    for row in &r.clips {
        let mut rec = vec![
            row.name.clone(),
            row.input.clone(),
            row.frames.to_string(),
            row.width.to_string(),
            row.height.to_string(),
            fmt(Some(row.fps), 3),
        ];
        rec.extend(STATUSES.iter().map(|s| row.statuses.get(*s).copied().unwrap_or(0).to_string()));
        rec.push(fmt(Some(row.vouching), 4));
        rec.extend(METRICS.iter().map(|k| fmt(row.metrics.as_ref().and_then(|m| m.get(*k).copied().flatten()), 4)));
        rec.extend(
            PREMISE
                .iter()
                .map(|k| row.premise.as_ref().and_then(|p| p.get(*k)).map(|n| n.to_string()).unwrap_or_default()),
        );
        w.write_record(&rec).map_err(csv_err)?;
    }
    let g = |k: &str, d: usize| fmt(r.mean.get(k).copied().flatten(), d);
    let mut rec = vec![MEAN_ROW.to_string(), String::new(), g("frames", 1), String::new(), String::new(), g("fps", 3)];
    rec.extend(STATUSES.iter().map(|s| g(s, 1)));
    rec.push(g("vouching", 4));
    rec.extend(METRICS.iter().map(|k| g(k, 4)));
    rec.extend(premise_cols.iter().map(|k| g(k, 1)));
    w.write_record(&rec).map_err(csv_err)?;
    let bytes = w.into_inner().map_err(|e| Error::Usage(format!("writing the report: {e}")))?;
    String::from_utf8(bytes).map_err(|e| Error::Usage(format!("writing the report: {e}")))
}

/// A chart of the clips: the share of vouching frames, and with ground truth the success AUC,
/// precision at 20 px and the share of useful frames, per clip (x = the clip's row).
fn plot(path: &Path, r: &Report) -> Result<()> {
    use crate::plot::{Line, Panel};
    use plotters::style::RGBColor;
    let mut panel =
        Panel::new(&format!("{} clips", r.clips.len()), "clip (row of report.csv)", "share of frames / score");
    panel.y_range = Some((0.0, 1.05));
    panel.legend_lower = true;
    type Score = dyn Fn(&Row) -> Option<f64>;
    let series: [(&str, RGBColor, &Score); 4] = [
        ("vouching frames", RGBColor(0, 150, 200), &|row| Some(row.vouching)),
        ("success AUC", RGBColor(220, 60, 40), &|row| metric(row, "success_auc")),
        ("precision @20 px", RGBColor(90, 160, 60), &|row| metric(row, "precision_20px")),
        ("useful", RGBColor(150, 80, 190), &|row| metric(row, "useful")),
    ];
    for (label, colour, f) in series {
        let points: Vec<(f64, f64)> =
            r.clips.iter().enumerate().filter_map(|(i, row)| f(row).map(|y| ((i + 1) as f64, y))).collect();
        if !points.is_empty() {
            panel.lines.push(Line { label: label.into(), colour, points, width: 2 });
        }
    }
    crate::plot::draw(path, 900, 420, 1, &[panel])
}

fn metric(row: &Row, k: &str) -> Option<f64> {
    row.metrics.as_ref().and_then(|m| m.get(k).copied().flatten())
}

/// Writes `report.csv`, `report.json` and `report.png` into `dir`, each atomically.
pub fn write(dir: &Path) -> Result<Report> {
    let r = collect(dir)?;
    let csv_path = dir.join(REPORT_CSV);
    crate::io::output::write_text(&csv_path, &to_csv(&r)?)
        .map_err(|e| Error::output(csv_path.display(), e.to_string()))?;
    let json_path = dir.join(REPORT_JSON);
    let mut f = crate::io::output::AtomicFile::create(&json_path)
        .map_err(|e| Error::output(json_path.display(), e.to_string()))?;
    serde_json::to_writer_pretty(&mut f, &r)
        .map_err(std::io::Error::from)
        .and_then(|_| writeln!(f))
        .and_then(|_| f.commit())
        .map_err(|e| Error::output(json_path.display(), e.to_string()))?;
    plot(&dir.join(REPORT_PNG), &r)?;
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(name: &str, frames: usize, auc: Option<f64>) -> Row {
        let mut statuses: BTreeMap<String, usize> = STATUSES.iter().map(|k| (k.to_string(), 0)).collect();
        statuses.insert("update".into(), frames - 1);
        statuses.insert("init".into(), 1);
        Row {
            name: name.into(),
            input: format!("{name}.avi"),
            frames,
            width: 64,
            height: 48,
            fps: 25.0,
            statuses,
            vouching: 1.0,
            metrics: auc.map(|a| METRICS.iter().map(|k| (k.to_string(), (*k == "success_auc").then_some(a))).collect()),
            premise: None,
        }
    }

    #[test]
    fn means_skip_clips_without_the_metric() {
        let rows = [row("a", 10, Some(0.5)), row("b", 30, None), row("c", 20, Some(0.8))];
        let m = means(&rows);
        assert_eq!(m["frames"], Some(20.0));
        assert_eq!(m["update"], Some(19.0));
        assert!((m["success_auc"].unwrap() - 0.65).abs() < 1e-12);
        assert_eq!(m["honest"], None);
    }

    #[test]
    fn csv_has_a_row_per_clip_and_a_means_row() {
        let mut clips = vec![row("a", 10, Some(0.5)), row("b", 30, None)];
        // Clip a's 9 judged frames: 7 verified, 2 weak (one of them also colour); b predates it.
        let counts = [("verified", 7), ("weak", 2), ("colour", 1)];
        clips[0].premise =
            Some(PREMISE.iter().map(|k| (k.to_string(), 0)).chain(counts.map(|(k, n)| (k.to_string(), n))).collect());
        let r = Report { mean: means(&clips), clips, failed: vec![], incomplete: vec![] };
        let text = to_csv(&r).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 4);
        assert!(lines[0].starts_with("name,input,frames,width,height,fps,init,update,"));
        assert!(lines[0].contains(",vouching,success_auc,precision_20px,mean_centre_error_px,inside_ellipse,inside_ellipse_2px,ellipse_le_box,honest,useful,"));
        assert!(lines[0].ends_with(",useful,premise_verified,premise_no_match,premise_weak,premise_colour,premise_elsewhere,premise_adrift,premise_edge,premise_rival,premise_outside_set,premise_motion,premise_unconfirmed"));
        assert_eq!(lines[1], "a,a.avi,10,64,48,25.000,1,9,0,0,0,0,0,1.0000,0.5000,,,,,,,,7,0,2,1,0,0,0,0,0,0,0");
        assert_eq!(lines[2], "b,b.avi,30,64,48,25.000,1,29,0,0,0,0,0,1.0000,,,,,,,,,,,,,,,,,,,");
        assert_eq!(lines[3], "(mean),,20.0,,,25.000,1.0,19.0,0.0,0.0,0.0,0.0,0.0,1.0000,0.5000,,,,,,,,7.0,0.0,2.0,1.0,0.0,0.0,0.0,0.0,0.0,0.0,0.0");
    }
}
