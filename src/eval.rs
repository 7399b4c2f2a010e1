//! Ground truth I/O and the OTB one-pass metrics (Wu, Lim & Yang, "Object Tracking Benchmark",
//! TPAMI 2015): precision at 20 px, success AUC over IoU thresholds 0, 0.05, …, 1, mean centre
//! error; plus what set-membership adds — the share of frames whose true centre lies in the
//! reported ellipse, and how large that ellipse is against the true box.

use crate::error::{Error, Result};
use crate::geometry::{Annotation, BBox, Ellipse2};
use crate::plot::{Band, Line, Panel, Span};
use crate::track::result::TrackStatus;
use nalgebra::{Matrix2, Vector2};
use plotters::style::RGBColor;
use std::collections::BTreeMap;
use std::path::Path;

/// Reads a ground-truth file: one row per frame, row N = frame N (blank lines skipped), its
/// fields separated by commas, tabs or spaces, in one of the forms of [`Annotation`] for the
/// whole file: OTB's `x,y,w,h` (also UAV123's, UAVDT's single-object files and VOT's
/// rectangles), VOT's polygon `x1,y1,…,x4,y4` (scored by the axis-aligned box holding its
/// corners), or TLP's `frame,x,y,w,h,lost` (its frames consecutive from the first row's). A row
/// that holds no box is `None`, to be left out of every score: non-numbers or a non-positive
/// size (OTB and UAV123 mark an absent target so, `nan,nan,nan,nan`), or TLP's `lost` not 0.
pub fn read_groundtruth(path: &Path) -> Result<Vec<Option<BBox>>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::input(path.display(), format!("cannot read: {e}")))?;
    let mut out = Vec::new();
    // The file's form (from its first row) and, for TLP, the first row's frame number.
    let mut form: Option<(Annotation, usize)> = None;
    let mut first_frame = None;
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let bad = |what: String| Error::input(path.display(), format!("line {}: {what}", i + 1));
        let parts: Vec<&str> = line.split([',', '\t', ' ']).filter(|p| !p.is_empty()).collect();
        let this = match (Annotation::of_fields(parts.len()), form) {
            (Some(f), None) => {
                form = Some((f, i + 1));
                f
            }
            (Some(f), Some((g, _))) if f == g => f,
            (_, Some((g, at))) => {
                return Err(bad(format!(
                    "{} fields where line {at} has {} ({g:?} rows), got {line:?}",
                    parts.len(),
                    g.fields()
                )))
            }
            (None, None) => {
                return Err(bad(format!(
                    "expected x,y,w,h (or VOT's x1,y1,…,x4,y4, or TLP's frame,x,y,w,h,lost), got {line:?}"
                )))
            }
        };
        let v: Vec<Option<f64>> =
            parts.iter().map(|p| p.trim().parse::<f64>().ok().filter(|x| x.is_finite())).collect();
        if this == Annotation::Tlp {
            let frame = v[0]
                .filter(|f| f.fract() == 0.0 && *f >= 0.0)
                .ok_or_else(|| bad(format!("a TLP row's first field is its frame number, got {:?}", parts[0])))?;
            let want = *first_frame.get_or_insert(frame) + out.len() as f64;
            if frame != want {
                return Err(bad(format!(
                    "TLP frame {frame} where frame {want} was expected (rows must be consecutive)"
                )));
            }
        }
        let lost = this == Annotation::Tlp && v[5] != Some(0.0);
        let values: Option<Vec<f64>> = v.iter().copied().collect();
        out.push(values.filter(|_| !lost).map(|v| this.bbox(&v)).filter(|b| b.w > 0.0 && b.h > 0.0));
    }
    if out.is_empty() {
        return Err(Error::input(path.display(), "no ground-truth lines"));
    }
    Ok(out)
}

/// One row of an estimate CSV as the evaluation needs it.
#[derive(Debug, Clone, PartialEq)]
pub struct EstRow {
    pub frame: usize,
    pub status: Option<TrackStatus>,
    pub bbox: Option<BBox>,
    pub ellipse: Option<Ellipse2>,
    /// The accepted detection (`det_*` columns; absent in CSVs without them).
    pub detection: Option<BBox>,
    /// The premise check's outcome (`--csv-extra`'s `premise` column: `verified` or its failed
    /// checks joined by `+`); `None` when absent or empty.
    pub premise: Option<String>,
}

/// Reads the per-frame CSV of DESIGN.md §6 (columns found by name).
pub fn read_estimates(path: &Path) -> Result<Vec<EstRow>> {
    let name = path.display().to_string();
    let mut rdr = csv::Reader::from_path(path).map_err(|e| Error::input(&name, format!("cannot read: {e}")))?;
    let headers = rdr.headers().map_err(|e| Error::input(&name, e.to_string()))?.clone();
    let col = |n: &str| -> Result<usize> {
        headers
            .iter()
            .position(|h| h == n)
            .ok_or_else(|| Error::input(&name, format!("missing column {n:?} (is this an ellitrack CSV?)")))
    };
    let idx: Vec<usize> =
        ["frame", "status", "box_x", "box_y", "box_w", "box_h", "ell_cx", "ell_cy", "ell_sxx", "ell_sxy", "ell_syy"]
            .iter()
            .map(|n| col(n))
            .collect::<Result<_>>()?;
    // Optional: the detection's box (other tools' CSVs may leave the columns out).
    let det_idx = ["det_x", "det_y", "det_w", "det_h"].map(|n| headers.iter().position(|h| h == n));
    let premise_idx = headers.iter().position(|h| h == "premise");
    let mut out = Vec::new();
    for (line, rec) in rdr.records().enumerate() {
        let rec = rec.map_err(|e| Error::input(&name, format!("row {}: {e}", line + 2)))?;
        let f = |i: usize| -> Option<f64> {
            rec.get(idx[i]).and_then(|s| s.trim().parse::<f64>().ok()).filter(|v| v.is_finite())
        };
        let frame = rec
            .get(idx[0])
            .and_then(|s| s.trim().parse::<usize>().ok())
            .ok_or_else(|| Error::input(&name, format!("row {}: bad frame number", line + 2)))?;
        let status = rec.get(idx[1]).and_then(TrackStatus::parse);
        let bbox = match (f(2), f(3), f(4), f(5)) {
            (Some(x), Some(y), Some(w), Some(h)) => Some(BBox::new(x, y, w, h)),
            _ => None,
        };
        let ellipse = match (f(6), f(7), f(8), f(9), f(10)) {
            (Some(cx), Some(cy), Some(a), Some(b), Some(d)) => {
                Some(Ellipse2 { centre: Vector2::new(cx, cy), shape: Matrix2::new(a, b, b, d) })
            }
            _ => None,
        };
        let g = |i: Option<usize>| i.and_then(|i| rec.get(i)).and_then(|s| s.trim().parse::<f64>().ok());
        let detection = match det_idx.map(g) {
            [Some(x), Some(y), Some(w), Some(h)] if [x, y, w, h].iter().all(|v| v.is_finite()) => {
                Some(BBox::new(x, y, w, h))
            }
            _ => None,
        };
        let premise = premise_idx.and_then(|i| rec.get(i)).map(str::trim).filter(|s| !s.is_empty()).map(str::to_string);
        out.push(EstRow { frame, status, bbox, ellipse, detection, premise });
    }
    Ok(out)
}

/// OTB and containment metrics over the frames that have ground truth.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Metrics {
    /// Frames with valid ground truth.
    pub frames: usize,
    /// Share of frames with centre error ≤ 20 px.
    pub precision_20px: f64,
    /// Mean over IoU thresholds 0, 0.05, …, 1 of the share of frames with IoU > threshold.
    pub success_auc: f64,
    /// Mean centre error over frames with an estimate, px.
    pub mean_centre_error_px: f64,
    /// Share of frames whose true centre is inside the ellipse.
    pub inside_ellipse: f64,
    /// Share of frames whose true centre is within 2 px of the ellipse.
    pub inside_ellipse_2px: f64,
    /// Share of frames whose ellipse area is at most the true box's area.
    pub ellipse_le_box: f64,
    /// Median of ellipse area ÷ true box area.
    pub median_ellipse_to_box: f64,
    /// Share of frames with the true centre inside an ellipse no larger than the true box.
    pub inside_and_tight: f64,
    /// Share of the frames that vouch for their set (every status but `uncertain` and `lost`)
    /// whose true centre is within 2 px of the ellipse: how far the guarantee can be trusted.
    /// `NaN` when no frame vouches.
    pub honest: f64,
    /// Share of all frames that vouch, hold the true centre (±2 px) and whose ellipse is no
    /// larger than the true box: how often the guarantee is worth having.
    pub useful: f64,
    /// Frames that vouch for their set.
    pub vouching: usize,
    /// Per status (scored frames only): frames, and the share within 2 px of the ellipse.
    pub by_status: BTreeMap<String, StatusScore>,
    /// Frames per status.
    pub statuses: BTreeMap<String, usize>,
    /// Frames with no estimate.
    pub no_estimate: usize,
    /// The detector's centre error against the ground truth, per axis (accepted detections,
    /// not counting the initial box): what `filter.sigma_px` and `sigma_rel` must cover.
    pub detector_error: Option<DetectorError>,
    /// Per premise outcome (`verified`, or each failed check of the `premise` column; scored
    /// frames only, empty without the column): how often a check turned away a box that was on
    /// the vehicle.
    pub premise: BTreeMap<String, PremiseScore>,
}

/// How the scored frames with one premise outcome (`verified`, or one failed check) went.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct PremiseScore {
    /// Scored frames whose premise column names it.
    pub frames: usize,
    /// Share of them whose estimated box's centre lies inside the true box (on the vehicle).
    pub on_target: f64,
    #[serde(skip)]
    on: usize,
}

/// How the frames of one status scored.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct StatusScore {
    /// Scored frames (valid ground truth) with this status.
    pub frames: usize,
    /// Share of them whose true centre is within 2 px of the ellipse (`NaN` without ellipses).
    pub within_2px: f64,
    #[serde(skip)]
    within: usize,
    #[serde(skip)]
    with_ellipse: usize,
}

/// Per-axis centre error of the accepted detections, px and relative to the true box's side.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DetectorError {
    pub detections: usize,
    pub x_p95_px: f64,
    pub x_max_px: f64,
    pub y_p95_px: f64,
    pub y_max_px: f64,
    /// Largest |dx| ÷ true width and |dy| ÷ true height.
    pub x_max_rel: f64,
    pub y_max_rel: f64,
}

/// Scores estimates against ground truth (frame N of the CSV against line N).
pub fn evaluate(gt: &[Option<BBox>], est: &[EstRow]) -> Metrics {
    let by_frame: BTreeMap<usize, &EstRow> = est.iter().map(|r| (r.frame, r)).collect();
    let mut acc = MetricsAcc::default();
    for r in est {
        acc.count_status(r.status);
    }
    for (i, g) in gt.iter().enumerate() {
        acc.add_scored(g.as_ref(), by_frame.get(&(i + 1)).copied());
    }
    acc.finish()
}

/// Streaming form of [`evaluate`]: one frame at a time, nothing kept per frame but the
/// ellipse-to-box ratio (for the median).
#[derive(Debug, Clone, Default)]
pub struct MetricsAcc {
    statuses: BTreeMap<String, usize>,
    success: [usize; 21],
    n: usize,
    prec: usize,
    inside: usize,
    inside2: usize,
    tight: usize,
    both: usize,
    vouching: usize,
    honest: usize,
    useful: usize,
    by_status: BTreeMap<String, StatusScore>,
    none: usize,
    err_sum: f64,
    err_n: usize,
    ratios: Vec<f32>,
    /// |dx|, |dy| of accepted detections and the true box's w, h.
    det_err: Vec<[f64; 4]>,
    premise: BTreeMap<String, PremiseScore>,
}

impl MetricsAcc {
    /// Adds one frame: its status, its ground truth (if any) and its estimate.
    pub fn add(&mut self, gt: Option<&BBox>, row: &EstRow) {
        self.count_status(row.status);
        self.add_scored(gt, Some(row));
    }

    fn count_status(&mut self, s: Option<TrackStatus>) {
        let k = s.map(|s| s.as_str().to_string()).unwrap_or_else(|| "unknown".into());
        *self.statuses.entry(k).or_insert(0) += 1;
    }

    fn add_scored(&mut self, gt: Option<&BBox>, row: Option<&EstRow>) {
        let Some(g) = gt else { return };
        self.n += 1;
        let (gx, gy) = g.centre();
        let gc = Vector2::new(gx, gy);
        if let Some((d, r)) = row.and_then(|r| r.detection.map(|d| (d, r))) {
            if r.status != Some(TrackStatus::Init) {
                let (dx, dy) = d.centre();
                self.det_err.push([(dx - gx).abs(), (dy - gy).abs(), g.w, g.h]);
            }
        }
        if let Some(p) = row.and_then(|r| r.premise.as_deref()) {
            let on = row.and_then(|r| r.bbox).is_some_and(|b| {
                let (bx, by) = b.centre();
                (g.x..=g.x + g.w).contains(&bx) && (g.y..=g.y + g.h).contains(&by)
            });
            for word in p.split('+') {
                let s = self.premise.entry(word.to_string()).or_default();
                s.frames += 1;
                s.on += on as usize;
            }
        }
        match row.and_then(|r| r.bbox) {
            Some(b) => {
                let (bx, by) = b.centre();
                let e = ((bx - gx).powi(2) + (by - gy).powi(2)).sqrt();
                self.err_sum += e;
                self.err_n += 1;
                self.prec += (e <= 20.0) as usize;
                let iou = b.iou(g);
                for (k, slot) in self.success.iter_mut().enumerate() {
                    if iou > k as f64 * 0.05 {
                        *slot += 1;
                    }
                }
            }
            None => self.none += 1,
        }
        let status = row.and_then(|r| r.status);
        let vouches = status.map(|s| s.vouches()).unwrap_or(false);
        let score = self.by_status.entry(status.map(|s| s.as_str()).unwrap_or("unknown").to_string()).or_default();
        score.frames += 1;
        if let Some(el) = row.and_then(|r| r.ellipse) {
            let is_in = el.mahalanobis2(&gc) <= 1.0;
            let within2 = el.radial_distance_outside(&gc) <= 2.0;
            let is_tight = el.area() <= g.area();
            self.inside += is_in as usize;
            self.inside2 += within2 as usize;
            self.tight += is_tight as usize;
            self.both += (is_in && is_tight) as usize;
            self.ratios.push((el.area() / g.area()) as f32);
            score.with_ellipse += 1;
            score.within += within2 as usize;
            if vouches {
                self.honest += within2 as usize;
                self.useful += (within2 && is_tight) as usize;
            }
        }
        // A vouching row without an ellipse claims a set it does not give: counted as not held.
        self.vouching += vouches as usize;
    }

    pub fn finish(mut self) -> Metrics {
        self.ratios.sort_by(|a, b| a.total_cmp(b));
        let n = self.n;
        let share = |k: usize| if n == 0 { 0.0 } else { k as f64 / n as f64 };
        Metrics {
            frames: n,
            precision_20px: share(self.prec),
            success_auc: self.success.iter().map(|&s| share(s)).sum::<f64>() / self.success.len() as f64,
            mean_centre_error_px: if self.err_n == 0 { f64::NAN } else { self.err_sum / self.err_n as f64 },
            inside_ellipse: share(self.inside),
            inside_ellipse_2px: share(self.inside2),
            ellipse_le_box: share(self.tight),
            median_ellipse_to_box: self.ratios.get(self.ratios.len() / 2).map(|&v| v as f64).unwrap_or(f64::NAN),
            inside_and_tight: share(self.both),
            honest: if self.vouching == 0 { f64::NAN } else { self.honest as f64 / self.vouching as f64 },
            useful: share(self.useful),
            vouching: self.vouching,
            by_status: self
                .by_status
                .into_iter()
                .map(|(k, mut v)| {
                    v.within_2px = if v.with_ellipse == 0 { f64::NAN } else { v.within as f64 / v.with_ellipse as f64 };
                    (k, v)
                })
                .collect(),
            statuses: self.statuses,
            no_estimate: self.none,
            detector_error: detector_error(&self.det_err),
            premise: self
                .premise
                .into_iter()
                .map(|(k, mut v)| {
                    v.on_target = v.on as f64 / v.frames as f64;
                    (k, v)
                })
                .collect(),
        }
    }
}

/// The nearest-rank `q` quantile (0 < q ≤ 1) of the ascending `sorted`: its ⌈q·n⌉-th value;
/// `None` when it is empty.
pub fn nearest_rank(sorted: &[f64], q: f64) -> Option<f64> {
    let n = sorted.len();
    (n > 0).then(|| sorted[((q * n as f64).ceil() as usize).clamp(1, n) - 1])
}

fn detector_error(e: &[[f64; 4]]) -> Option<DetectorError> {
    if e.is_empty() {
        return None;
    }
    let stats = |axis: usize| {
        let mut v: Vec<f64> = e.iter().map(|r| r[axis]).collect();
        v.sort_by(|a, b| a.total_cmp(b));
        let p95 = nearest_rank(&v, 0.95).expect("not empty");
        let rel = e.iter().map(|r| r[axis] / r[axis + 2].max(1.0)).fold(0.0, f64::max);
        (p95, v[v.len() - 1], rel)
    };
    let ((xp, xm, xr), (yp, ym, yr)) = (stats(0), stats(1));
    Some(DetectorError {
        detections: e.len(),
        x_p95_px: xp,
        x_max_px: xm,
        y_p95_px: yp,
        y_max_px: ym,
        x_max_rel: xr,
        y_max_rel: yr,
    })
}

/// The evaluation's view of a tracker's frame result, as the per-frame CSV holds it.
pub fn row_from_result(r: &crate::track::result::FrameResult) -> EstRow {
    // The numbers as the CSV writes them (its decimals), so that a run's own metrics (`track
    // --gt`, a batch's report) are `eval`'s on its CSV exactly: an IoU or a containment on the
    // edge of a threshold falls on the same side of it in both.
    use crate::io::sinks::as_written;
    let boxed = |b: &BBox| -> Option<BBox> {
        Some(BBox::new(as_written(b.x, 2)?, as_written(b.y, 2)?, as_written(b.w, 2)?, as_written(b.h, 2)?))
    };
    let ellipse = |el: &Ellipse2| -> Option<Ellipse2> {
        let c = Vector2::new(as_written(el.centre.x, 3)?, as_written(el.centre.y, 3)?);
        let (a, b, d) =
            (as_written(el.shape[(0, 0)], 4)?, as_written(el.shape[(0, 1)], 4)?, as_written(el.shape[(1, 1)], 4)?);
        Some(Ellipse2 { centre: c, shape: Matrix2::new(a, b, b, d) })
    };
    EstRow {
        frame: r.index + 1,
        status: Some(r.status),
        bbox: r.estimate.and_then(|e| boxed(&e.bbox)),
        ellipse: r.estimate.and_then(|e| ellipse(&e.ellipse_in_image)),
        detection: r.detection.as_ref().and_then(boxed),
        premise: r.premise.as_ref().map(|p| p.summary()),
    }
}

impl Metrics {
    /// A short human-readable table.
    pub fn to_text(&self) -> String {
        let mut s = String::new();
        s += &format!("frames with ground truth   {}\n", self.frames);
        s += &format!("precision @20 px           {:.3}\n", self.precision_20px);
        s += &format!("success AUC                {:.3}\n", self.success_auc);
        s += &format!("mean centre error          {:.2} px\n", self.mean_centre_error_px);
        s += &format!(
            "true centre in ellipse     {:.3} (within 2 px: {:.3})\n",
            self.inside_ellipse, self.inside_ellipse_2px
        );
        s += &format!(
            "ellipse area <= box area   {:.3} (median ratio {:.3})\n",
            self.ellipse_le_box, self.median_ellipse_to_box
        );
        s += &format!("inside and no larger       {:.3}\n", self.inside_and_tight);
        s += &format!(
            "honest                     {:.3} (of {} frames that vouch for their set, within 2 px)\n",
            self.honest, self.vouching
        );
        s += &format!("useful                     {:.3} (vouch, within 2 px, ellipse <= box)\n", self.useful);
        let bs: Vec<String> =
            self.by_status.iter().map(|(k, v)| format!("{k} {:.3} of {}", v.within_2px, v.frames)).collect();
        s += &format!("within 2 px by status      {}\n", bs.join(", "));
        s += &format!("frames without estimate    {}\n", self.no_estimate);
        if let Some(d) = &self.detector_error {
            s += &format!(
                "detector centre error      |dx| p95 {:.2} max {:.2} px, |dy| p95 {:.2} max {:.2} px ({} detections)\n",
                d.x_p95_px, d.x_max_px, d.y_p95_px, d.y_max_px, d.detections
            );
        }
        if !self.premise.is_empty() {
            let ps: Vec<String> =
                self.premise.iter().map(|(k, v)| format!("{k} {} ({:.2})", v.frames, v.on_target)).collect();
            s += &format!("premise (share on target)  {}\n", ps.join(", "));
        }
        let st: Vec<String> = self.statuses.iter().map(|(k, v)| format!("{k} {v}")).collect();
        s += &format!("statuses                   {}\n", st.join(", "));
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gt_file(name: &str, text: &str) -> (tempfile::TempDir, std::path::PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        (dir, p)
    }

    /// The three forms by hand: the same three frames (a box, an absent target, a box) written
    /// as OTB rectangles, as VOT polygons (the first turned 45°: its bounding box is the
    /// rectangle) and as TLP rows read to the same boxes; a file mixing forms, or TLP rows out
    /// of order, is refused naming the line.
    #[test]
    fn ground_truth_in_otb_vot_and_tlp_forms() {
        let want = vec![Some(BBox::new(6.0, 5.0, 8.0, 8.0)), None, Some(BBox::new(1.0, 2.0, 3.0, 5.0))];
        let (_d, otb) = gt_file("otb.txt", "6,5,8,8\nnan,nan,nan,nan\n\n1\t2\t3\t5\n");
        assert_eq!(read_groundtruth(&otb).unwrap(), want);
        let (_d, vot) = gt_file("vot.txt", "10,5,14,9,10,13,6,9\nnan,nan,nan,nan,nan,nan,nan,nan\n1,2,4,2,4,7,1,7\n");
        assert_eq!(read_groundtruth(&vot).unwrap(), want);
        let (_d, tlp) = gt_file("tlp.txt", "1,6,5,8,8,0\n2,40,40,9,9,1\n3,1,2,3,5,0\n");
        assert_eq!(read_groundtruth(&tlp).unwrap(), want);
        // TLP numbered from 0 is as good; a gap in the frames is not.
        let (_d, tlp0) = gt_file("tlp0.txt", "0,6,5,8,8,0\n1,40,40,9,9,1\n2,1,2,3,5,0\n");
        assert_eq!(read_groundtruth(&tlp0).unwrap(), want);
        let (_d, gap) = gt_file("gap.txt", "1,6,5,8,8,0\n3,1,2,3,5,0\n");
        let e = read_groundtruth(&gap).unwrap_err().to_string();
        assert!(e.contains("gap.txt") && e.contains("line 2") && e.contains("frame 3 where frame 2"), "{e}");
        let (_d, mixed) = gt_file("mixed.txt", "6,5,8,8\n10,5,14,9,10,13,6,9\n");
        let e = read_groundtruth(&mixed).unwrap_err().to_string();
        assert!(e.contains("mixed.txt") && e.contains("line 2") && e.contains("8 fields where line 1 has 4"), "{e}");
        let (_d, five) = gt_file("five.txt", "1,2,3,4,5\n");
        let e = read_groundtruth(&five).unwrap_err().to_string();
        assert!(e.contains("five.txt") && e.contains("line 1") && e.contains("expected x,y,w,h"), "{e}");
    }

    /// A run's own rows (what `track --gt` and a batch's report measure) are the CSV's as `eval`
    /// reads it back, number for number, on values at the edge of the CSV's decimals (x.xx5,
    /// which rounding may send either way) and on a frame without an estimate.
    #[test]
    fn rows_from_results_are_the_csv_s_rows() {
        use crate::io::sinks::{CsvSink, ResultSink};
        use crate::track::result::{FrameResult, TargetEstimate};
        let result = |i: usize, v: f64, estimate: bool| {
            let e = estimate.then(|| TargetEstimate {
                centre_in_image: Vector2::new(25.0625 + v, 40.1875),
                velocity_scene: Vector2::zeros(),
                bbox: BBox::new(10.005 + v, 20.025, 30.015, 40.0049999 + v),
                ellipse_in_image: Ellipse2 {
                    centre: Vector2::new(25.0005 + v, 40.0015),
                    shape: Matrix2::new(12.34565 + v, 0.00005, 0.00005, 7.77775),
                },
            });
            let status = if estimate { TrackStatus::Update } else { TrackStatus::Lost };
            FrameResult::bare(i, status, e, Some(BBox::new(10.005 + v, 20.015, 30.125 + v, 40.335)))
        };
        let results: Vec<FrameResult> = (0..6).map(|i| result(i, i as f64 * 0.01, i != 3)).collect();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("est.csv");
        let mut sink = Box::new(CsvSink::create(&path, Default::default()).unwrap());
        for r in &results {
            sink.write(r).unwrap();
        }
        sink.finish(&()).unwrap();
        let read = read_estimates(&path).unwrap();
        let own: Vec<EstRow> = results.iter().map(row_from_result).collect();
        assert_eq!(own, read);
        // Not the unrounded numbers: those differ in the last digits.
        assert_ne!(own[0].bbox, results[0].estimate.map(|e| e.bbox));
    }

    fn row(frame: usize, b: BBox, e: Option<Ellipse2>) -> EstRow {
        EstRow { frame, status: Some(TrackStatus::Update), bbox: Some(b), ellipse: e, detection: None, premise: None }
    }

    #[test]
    fn hand_computed_metrics() {
        // Frame 1: perfect. Frame 2: shifted by 30 px (precision miss, IoU 0 for a 10x10 box).
        // Frame 3: shifted 5 px in x on a 10x10 box: IoU = 50/150 = 1/3. Frame 4: no estimate.
        let g = BBox::new(0.0, 0.0, 10.0, 10.0);
        let gt = vec![Some(g); 4];
        let circle = |cx: f64, cy: f64, r: f64| {
            Some(Ellipse2 { centre: Vector2::new(cx, cy), shape: Matrix2::identity() * (r * r) })
        };
        let est = vec![
            row(1, g, circle(5.0, 5.0, 1.0)),
            row(2, BBox::new(30.0, 0.0, 10.0, 10.0), circle(35.0, 5.0, 1.0)),
            row(3, BBox::new(5.0, 0.0, 10.0, 10.0), circle(10.0, 5.0, 6.0)),
            EstRow {
                frame: 4,
                status: Some(TrackStatus::Lost),
                bbox: None,
                ellipse: None,
                detection: None,
                premise: None,
            },
        ];
        let m = evaluate(&gt, &est);
        assert_eq!(m.frames, 4);
        assert!((m.precision_20px - 0.5).abs() < 1e-12);
        assert!((m.mean_centre_error_px - 35.0 / 3.0).abs() < 1e-12);
        // success: t=0 → IoU>0 for frames 1 and 3 (2/4); thresholds 0.05..0.30 (6 of them) also 2/4;
        // 0.35..0.95 (13) → only frame 1 (1/4); t=1.0 → none.
        let expected = (7.0 * 0.5 + 13.0 * 0.25) / 21.0;
        assert!((m.success_auc - expected).abs() < 1e-12, "{} vs {expected}", m.success_auc);
        // inside: frame 1 (centre) and frame 3 (distance 5 < radius 6) → 2/4
        assert!((m.inside_ellipse - 0.5).abs() < 1e-12);
        // frame 3's circle (area 113) is larger than the box (100): tight on frames 1, 2
        assert!((m.ellipse_le_box - 0.5).abs() < 1e-12);
        assert!((m.inside_and_tight - 0.25).abs() < 1e-12);
        assert_eq!(m.no_estimate, 1);
        // within 2 px: frame 2's circle at distance 30 (29 px outside) fails; 2/4
        assert!((m.inside_ellipse_2px - 0.5).abs() < 1e-12);
        assert_eq!(m.detector_error, None, "no detections in these rows");
        // honest: frames 1–3 vouch (`update`), frame 4 is lost; 1 and 3 hold the centre → 2/3.
        // useful: of all 4 frames, only frame 1 vouches, holds and is no larger than the box.
        assert_eq!(m.vouching, 3);
        assert!((m.honest - 2.0 / 3.0).abs() < 1e-12);
        assert!((m.useful - 0.25).abs() < 1e-12);
        assert!((m.by_status["update"].within_2px - 2.0 / 3.0).abs() < 1e-12);
        assert_eq!(m.by_status["lost"].frames, 1);
    }

    /// Hand-computed: true box 0…10 × 0…10; a verified row on it, a `colour` row on it, a
    /// `weak+colour` row whose box centre (15, 5) lies outside, a row without a premise, and a
    /// frame without ground truth (not scored): verified 1 (all on), colour 2 (half), weak 1
    /// (none).
    #[test]
    fn premise_outcomes_by_hand() {
        let g = BBox::new(0.0, 0.0, 10.0, 10.0);
        let with =
            |frame: usize, b: BBox, p: Option<&str>| EstRow { premise: p.map(String::from), ..row(frame, b, None) };
        let est = [
            with(1, BBox::new(1.0, 1.0, 8.0, 8.0), Some("verified")),
            with(2, BBox::new(2.0, 2.0, 8.0, 8.0), Some("colour")),
            with(3, BBox::new(10.0, 0.0, 10.0, 10.0), Some("weak+colour")),
            with(4, g, None),
            with(5, g, Some("verified")),
        ];
        let m = evaluate(&[Some(g), Some(g), Some(g), Some(g), None], &est);
        let p = |k: &str| (m.premise[k].frames, m.premise[k].on_target);
        assert_eq!((p("verified"), p("colour"), p("weak")), ((1, 1.0), (2, 0.5), (1, 0.0)));
        assert_eq!(m.premise.len(), 3);
        assert!(m.to_text().contains("colour 2 (0.50)"), "{}", m.to_text());
        assert!(evaluate(&[Some(g)], &[row(1, g, None)]).premise.is_empty(), "no column, no breakdown");
    }

    #[test]
    fn uncertain_rows_do_not_vouch() {
        // The same missed ellipse as `uncertain` no longer counts against honesty, nor for use.
        let g = BBox::new(0.0, 0.0, 10.0, 10.0);
        let far = Some(Ellipse2 { centre: Vector2::new(40.0, 5.0), shape: Matrix2::identity() });
        let near = Some(Ellipse2 { centre: Vector2::new(5.0, 5.0), shape: Matrix2::identity() });
        let mut est = vec![row(1, g, near), row(2, g, far)];
        est[1].status = Some(TrackStatus::Uncertain);
        let m = evaluate(&[Some(g); 2], &est);
        assert_eq!(m.vouching, 1);
        assert_eq!(m.honest, 1.0);
        assert!((m.useful - 0.5).abs() < 1e-12);
        assert_eq!(m.by_status["uncertain"].within_2px, 0.0);
    }

    #[test]
    fn detector_error_by_hand() {
        // Truth: a 10×20 box centred at (5, 10). Detections centred 1 px right, 3 px up, then
        // 2 px left; the init row's detection is the seed box and does not count.
        let g = BBox::new(0.0, 0.0, 10.0, 20.0);
        let det = |frame: usize, dx: f64, dy: f64, status: TrackStatus| EstRow {
            frame,
            status: Some(status),
            bbox: Some(g),
            ellipse: None,
            detection: Some(BBox::new(dx, dy, 10.0, 20.0)),
            premise: None,
        };
        let est = vec![
            det(1, 7.0, 7.0, TrackStatus::Init),
            det(2, 1.0, 0.0, TrackStatus::Update),
            det(3, 0.0, -3.0, TrackStatus::Update),
            det(4, -2.0, 0.0, TrackStatus::Reset),
        ];
        let d = evaluate(&[Some(g); 4], &est).detector_error.expect("three detections");
        assert_eq!(d.detections, 3);
        assert_eq!((d.x_max_px, d.y_max_px), (2.0, 3.0));
        // nearest rank: ceil(0.95·3) = 3rd smallest = the largest
        assert_eq!((d.x_p95_px, d.y_p95_px), (2.0, 3.0));
        assert_eq!((d.x_max_rel, d.y_max_rel), (0.2, 0.15));
    }

    #[test]
    fn plotting_no_run_is_an_error_not_a_panic() {
        let dir = std::env::temp_dir().join(format!("ellitrack-plot-empty-{}", std::process::id()));
        let e = plot(&dir.join("p.png"), &[], &[]).unwrap_err().to_string();
        assert!(e.contains("nothing to plot"), "{e}");
        assert!(!dir.join("p.png").exists());
    }
}

/// Per-frame quantities for plots.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameEval {
    pub frame: usize,
    pub status: Option<TrackStatus>,
    /// Centre error, px (`None` without an estimate or ground truth).
    pub centre_error: Option<f64>,
    pub iou: Option<f64>,
    /// The ellipse's half-width along the error's direction: the error is guaranteed to stay
    /// below it whenever the bounds hold.
    pub bound_along_error: Option<f64>,
    pub ellipse_area: Option<f64>,
    pub box_area: Option<f64>,
}

/// Frame-by-frame centre error, overlap, ellipse bound and area.
pub fn per_frame(gt: &[Option<BBox>], est: &[EstRow]) -> Vec<FrameEval> {
    est.iter()
        .map(|r| {
            let g = gt.get(r.frame.wrapping_sub(1)).copied().flatten();
            let err_vec = match (g, r.bbox) {
                (Some(g), Some(b)) => {
                    let (gx, gy) = g.centre();
                    let (bx, by) = b.centre();
                    Some(Vector2::new(gx - bx, gy - by))
                }
                _ => None,
            };
            let bound = match (err_vec, r.ellipse, g) {
                (Some(_), Some(el), Some(g)) => {
                    // along the direction from the ellipse's centre to the true centre
                    let (gx, gy) = g.centre();
                    let d = Vector2::new(gx, gy) - el.centre;
                    let u = if d.norm() > 1e-9 { d / d.norm() } else { Vector2::new(1.0, 0.0) };
                    el.shape.try_inverse().map(|si| 1.0 / u.dot(&(si * u)).sqrt())
                }
                _ => None,
            };
            FrameEval {
                frame: r.frame,
                status: r.status,
                centre_error: err_vec.map(|e| e.norm()),
                iou: match (g, r.bbox) {
                    (Some(g), Some(b)) => Some(b.iou(&g)),
                    _ => None,
                },
                bound_along_error: bound,
                ellipse_area: r.ellipse.map(|e| e.area()),
                box_area: g.map(|g| g.area()),
            }
        })
        .collect()
}

/// OTB precision and success curves, centre error against the ellipse's bound, and ellipse area
/// with status bands — one PNG; several estimate files share the curves.
pub fn plot(path: &Path, gt: &[Option<BBox>], runs: &[(String, Vec<EstRow>)]) -> Result<()> {
    let Some((name0, est0)) = runs.first() else {
        return Err(Error::output(path.display(), "nothing to plot: no estimate file given"));
    };
    let (precision, success) = curve_panels(gt, runs);
    let pf = per_frame(gt, est0);
    let error = error_panel(name0, &pf);
    let area = area_panel(name0, &pf);
    crate::plot::draw(path, 1400, 1000, 2, &[precision, success, error, area])
}

/// Colours of the runs on the precision and success curves, in turn.
const RUN_COLOURS: [RGBColor; 6] = [
    RGBColor(0, 120, 200),
    RGBColor(230, 110, 0),
    RGBColor(40, 160, 60),
    RGBColor(200, 30, 60),
    RGBColor(120, 60, 180),
    RGBColor(90, 90, 90),
];

/// The OTB precision (share of frames within each error threshold, 0…50 px) and success
/// (share above each IoU threshold, 0…1) curves, one line per run.
fn curve_panels(gt: &[Option<BBox>], runs: &[(String, Vec<EstRow>)]) -> (Panel, Panel) {
    let mut precision = Panel::new("Precision (OTB one-pass)", "location error threshold (px)", "share of frames");
    let mut success = Panel::new("Success (OTB one-pass)", "overlap (IoU) threshold", "share of frames");
    precision.y_range = Some((0.0, 1.02));
    success.y_range = Some((0.0, 1.02));
    precision.legend_lower = true;
    success.legend_lower = false;
    let n_gt = gt.iter().filter(|g| g.is_some()).count().max(1) as f64;
    for (i, (name, est)) in runs.iter().enumerate() {
        let c = RUN_COLOURS[i % RUN_COLOURS.len()];
        let m = evaluate(gt, est);
        let pf = per_frame(gt, est);
        let errs: Vec<f64> = pf.iter().filter_map(|f| f.centre_error).collect();
        let ious: Vec<f64> = pf.iter().filter_map(|f| f.iou).collect();
        precision.lines.push(Line {
            label: format!("{name} [{:.3} @20 px]", m.precision_20px),
            colour: c,
            points: (0..=50)
                .map(|t| (t as f64, errs.iter().filter(|&&e| e <= t as f64).count() as f64 / n_gt))
                .collect(),
            width: 2,
        });
        success.lines.push(Line {
            label: format!("{name} [AUC {:.3}]", m.success_auc),
            colour: c,
            points: (0..=20)
                .map(|k| k as f64 * 0.05)
                .map(|t| (t, ious.iter().filter(|&&v| v > t).count() as f64 / n_gt))
                .collect(),
            width: 2,
        });
    }
    (precision, success)
}

/// The first run's centre error per frame against the ellipse's half-width along it.
fn error_panel(name0: &str, pf: &[FrameEval]) -> Panel {
    let mut error = Panel::new(&format!("{name0}: centre error and the ellipse's bound along it"), "frame", "px");
    error.bands.push(Band {
        label: "ellipse half-width along the error".into(),
        colour: RGBColor(0, 170, 200),
        points: pf.iter().filter_map(|f| f.bound_along_error.map(|b| (f.frame as f64, 0.0, b))).collect(),
    });
    error.lines.push(Line {
        label: "centre error (estimate vs ground truth)".into(),
        colour: RGBColor(200, 30, 30),
        points: pf.iter().filter_map(|f| f.centre_error.map(|e| (f.frame as f64, e))).collect(),
        width: 1,
    });
    // A scale that keeps the usual range readable; a long coast's growth is clipped.
    let mut bounds: Vec<f64> = pf.iter().filter_map(|f| f.bound_along_error).collect();
    bounds.sort_by(|a, b| a.total_cmp(b));
    let median_bound = bounds.get(bounds.len() / 2).copied().unwrap_or(10.0);
    error.y_range = Some((0.0, (4.0 * median_bound).max(25.0)));
    error
}

/// The first run's ellipse area against the true box's, clipped at 2.5 box areas, with a span
/// over every frame whose status is not a plain update.
fn area_panel(name0: &str, pf: &[FrameEval]) -> Panel {
    let max_box = pf.iter().filter_map(|f| f.box_area).fold(0.0, f64::max);
    let mut area = Panel::new(&format!("{name0}: ellipse area and status (clipped at 2.5 box areas)"), "frame", "px²");
    area.y_range = Some((0.0, 2.5 * max_box.max(1.0)));
    area.lines.push(Line {
        label: "ellipse area".into(),
        colour: RGBColor(0, 140, 190),
        points: pf.iter().filter_map(|f| f.ellipse_area.map(|a| (f.frame as f64, a))).collect(),
        width: 2,
    });
    area.lines.push(Line {
        label: "ground-truth box area".into(),
        colour: RGBColor(60, 60, 60),
        points: pf.iter().filter_map(|f| f.box_area.map(|a| (f.frame as f64, a))).collect(),
        width: 1,
    });
    for f in pf {
        let Some((label, colour)) = status_band(f.status) else { continue };
        area.spans.push(Span { x0: f.frame as f64 - 0.5, x1: f.frame as f64 + 0.5, colour, label: label.into() });
    }
    area
}

/// The label and colour of a status's span on the area panel; `None` for statuses not shown.
fn status_band(status: Option<TrackStatus>) -> Option<(&'static str, RGBColor)> {
    match status {
        Some(TrackStatus::Coast) => Some(("coast", RGBColor(240, 200, 0))),
        Some(TrackStatus::Outlier) => Some(("outlier", RGBColor(255, 120, 0))),
        Some(TrackStatus::Reset) => Some(("reset", RGBColor(160, 60, 200))),
        Some(TrackStatus::Uncertain) => Some(("uncertain", RGBColor(255, 80, 255))),
        Some(TrackStatus::Lost) => Some(("lost", RGBColor(220, 0, 0))),
        _ => None,
    }
}
