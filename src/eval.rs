//! Ground truth I/O and the OTB one-pass metrics (Wu, Lim & Yang, "Object Tracking Benchmark",
//! TPAMI 2015): precision at 20 px, success AUC over IoU thresholds 0, 0.05, …, 1, mean centre
//! error; plus what set-membership adds — the share of frames whose true centre lies in the
//! reported ellipse, and how large that ellipse is against the true box.

use crate::error::{Error, Result};
use crate::geometry::{BBox, Ellipse2};
use crate::pipeline::TrackStatus;
use nalgebra::{Matrix2, Vector2};
use std::collections::BTreeMap;
use std::path::Path;

/// Reads an OTB ground-truth file: one `x,y,w,h` line per frame (commas, tabs or spaces).
/// A line with a non-positive size or non-numbers (OTB marks absent targets so) is `None`.
pub fn read_groundtruth(path: &Path) -> Result<Vec<Option<BBox>>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::input(path.display(), format!("cannot read: {e}")))?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let parts: Vec<&str> = line.split([',', '\t', ' ']).filter(|p| !p.is_empty()).collect();
        if parts.len() != 4 {
            return Err(Error::input(path.display(), format!("line {}: expected x,y,w,h, got {line:?}", i + 1)));
        }
        let v: Vec<Option<f64>> =
            parts.iter().map(|p| p.trim().parse::<f64>().ok().filter(|x| x.is_finite())).collect();
        out.push(match (v[0], v[1], v[2], v[3]) {
            (Some(x), Some(y), Some(w), Some(h)) if w > 0.0 && h > 0.0 => Some(BBox::new(x, y, w, h)),
            _ => None,
        });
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
        out.push(EstRow { frame, status, bbox, ellipse });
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
    /// Frames per status.
    pub statuses: BTreeMap<String, usize>,
    /// Frames with no estimate.
    pub no_estimate: usize,
}

/// Scores estimates against ground truth (frame N of the CSV against line N).
pub fn evaluate(gt: &[Option<BBox>], est: &[EstRow]) -> Metrics {
    let by_frame: BTreeMap<usize, &EstRow> = est.iter().map(|r| (r.frame, r)).collect();
    let mut statuses = BTreeMap::new();
    for r in est {
        let k = r.status.map(|s| s.as_str().to_string()).unwrap_or_else(|| "unknown".into());
        *statuses.entry(k).or_insert(0) += 1;
    }
    let thresholds: Vec<f64> = (0..=20).map(|i| i as f64 * 0.05).collect();
    let mut success = vec![0usize; thresholds.len()];
    let (mut n, mut prec, mut inside, mut inside2, mut tight, mut both, mut none) = (0, 0, 0, 0, 0, 0, 0);
    let mut err_sum = 0.0;
    let mut err_n = 0;
    let mut ratios = Vec::new();
    for (i, g) in gt.iter().enumerate() {
        let Some(g) = g else { continue };
        n += 1;
        let (gx, gy) = g.centre();
        let gc = Vector2::new(gx, gy);
        let row = by_frame.get(&(i + 1));
        match row.and_then(|r| r.bbox) {
            Some(b) => {
                let (bx, by) = b.centre();
                let e = ((bx - gx).powi(2) + (by - gy).powi(2)).sqrt();
                err_sum += e;
                err_n += 1;
                if e <= 20.0 {
                    prec += 1;
                }
                let iou = b.iou(g);
                for (k, t) in thresholds.iter().enumerate() {
                    if iou > *t {
                        success[k] += 1;
                    }
                }
            }
            None => none += 1,
        }
        if let Some(el) = row.and_then(|r| r.ellipse) {
            let is_in = el.mahalanobis2(&gc) <= 1.0;
            let is_tight = el.area() <= g.area();
            inside += is_in as usize;
            inside2 += (el.radial_distance_outside(&gc) <= 2.0) as usize;
            tight += is_tight as usize;
            both += (is_in && is_tight) as usize;
            ratios.push(el.area() / g.area());
        }
    }
    ratios.sort_by(|a, b| a.total_cmp(b));
    let share = |k: usize| if n == 0 { 0.0 } else { k as f64 / n as f64 };
    Metrics {
        frames: n,
        precision_20px: share(prec),
        success_auc: success.iter().map(|&s| share(s)).sum::<f64>() / thresholds.len() as f64,
        mean_centre_error_px: if err_n == 0 { f64::NAN } else { err_sum / err_n as f64 },
        inside_ellipse: share(inside),
        inside_ellipse_2px: share(inside2),
        ellipse_le_box: share(tight),
        median_ellipse_to_box: ratios.get(ratios.len() / 2).copied().unwrap_or(f64::NAN),
        inside_and_tight: share(both),
        statuses,
        no_estimate: none,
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
        s += &format!("frames without estimate    {}\n", self.no_estimate);
        let st: Vec<String> = self.statuses.iter().map(|(k, v)| format!("{k} {v}")).collect();
        s += &format!("statuses                   {}\n", st.join(", "));
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(frame: usize, b: BBox, e: Option<Ellipse2>) -> EstRow {
        EstRow { frame, status: Some(TrackStatus::Update), bbox: Some(b), ellipse: e }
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
            EstRow { frame: 4, status: Some(TrackStatus::Lost), bbox: None, ellipse: None },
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
    }
}
