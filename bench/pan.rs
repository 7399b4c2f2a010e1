//! A camera that pans off the target and back, made from a recorded clip: a stand-in for the
//! out-of-view stretches of UAV123 (the target leaves the frame and comes back), which
//! ../shared/data lacks (bench/uav_variants.sh, `UAV_PAN=1`, `-v`).
//!
//! The output is a window of the recorded frames (a crop, no resampling): `FRACTION` of the
//! frame's width and height, whose centre follows the ground truth's centre averaged over a
//! second (so the target wanders in the view as a cameraman's pan leaves it), kept inside the
//! frame. From the first valid row at or after the clip's middle, the window swings away along
//! the axis with the most room: over half a second (a raised cosine) until the target's box is
//! a box side beyond the window's edge, holds there for `HOLD_S` seconds, and swings back as
//! fast. A row whose box is less than a quarter inside the window becomes `nan` (out of view,
//! left out of every score, as the UAV123 toolkit does); the others are moved with the window.
//! A clip whose frame leaves no room for such a swing at `FRACTION` uses a smaller window (down
//! to 0.3). The frames go to stdout as raw BGR (for ffmpeg's `-f rawvideo -pix_fmt bgr24`), their
//! size on stderr as `WxH`.
//!
//!   pan INPUT GT OUT_GT FPS [FRACTION [HOLD_S]] > frames.bgr

use ellitrack::io::video::{open_source, Frame};
use opencv::core::{Mat, Rect};
use opencv::prelude::*;
use std::io::Write;

/// Seconds the window takes to swing away (and back).
const SWING_S: f64 = 0.5;
/// Share of a box that must lie inside the window for its row to be kept.
const MIN_VISIBLE: f64 = 0.25;
/// Smallest window fraction tried when the frame leaves no room for the swing.
const MIN_FRACTION: f64 = 0.3;

type Row = Option<[f64; 4]>;

/// The path of the window's centre, before the swing: each valid row's centre averaged over the
/// rows within `half` frames of it (a row without truth takes the nearest average before it).
fn smoothed_centres(rows: &[Row], half: usize) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(rows.len());
    let mut last = rows.iter().flatten().next().map(|r| (r[0] + r[2] / 2.0, r[1] + r[3] / 2.0)).unwrap_or((0.0, 0.0));
    for i in 0..rows.len() {
        let (lo, hi) = (i.saturating_sub(half), (i + half + 1).min(rows.len()));
        let valid: Vec<_> = rows[lo..hi].iter().flatten().map(|r| (r[0] + r[2] / 2.0, r[1] + r[3] / 2.0)).collect();
        if rows[i].is_some() && !valid.is_empty() {
            let n = valid.len() as f64;
            last = (valid.iter().map(|c| c.0).sum::<f64>() / n, valid.iter().map(|c| c.1).sum::<f64>() / n);
        }
        out.push(last);
    }
    out
}

/// The swing: a shift of the window by `amount` along `axis` (0: x, 1: y), weighted per frame.
struct Swing {
    axis: usize,
    amount: f64,
    start: usize,
    ramp: usize,
    hold: usize,
}

impl Swing {
    /// The share of the full shift at frame `n` (0 before and after, 1 while held).
    fn weight(&self, n: usize) -> f64 {
        let ramp = |k: usize| 0.5 - 0.5 * (std::f64::consts::PI * k as f64 / self.ramp as f64).cos();
        let k = match n.checked_sub(self.start) {
            Some(k) => k,
            None => return 0.0,
        };
        if k < self.ramp {
            ramp(k)
        } else if k < self.ramp + self.hold {
            1.0
        } else if k < 2 * self.ramp + self.hold {
            ramp(2 * self.ramp + self.hold - 1 - k)
        } else {
            0.0
        }
    }
}

/// The window's top-left corner for a centre, kept inside a `frame` of `win` windows.
fn corner(c: (f64, f64), win: (i32, i32), frame: (i32, i32)) -> (i32, i32) {
    let x = (c.0 - win.0 as f64 / 2.0).round() as i32;
    let y = (c.1 - win.1 as f64 / 2.0).round() as i32;
    (x.clamp(0, frame.0 - win.0), y.clamp(0, frame.1 - win.1))
}

/// The share of box `b` inside the window at `o` of size `win`.
fn visible(b: &[f64; 4], o: (i32, i32), win: (i32, i32)) -> f64 {
    let ix = (b[0] + b[2]).min((o.0 + win.0) as f64) - b[0].max(o.0 as f64);
    let iy = (b[1] + b[3]).min((o.1 + win.1) as f64) - b[1].max(o.1 as f64);
    (ix.max(0.0) * iy.max(0.0)) / (b[2] * b[3])
}

/// Plans the window (size and swing) for `rows` in a `frame`-sized clip, whose window centres
/// before the swing are `centres` ([`smoothed_centres`]); `None` when no window of at least
/// [`MIN_FRACTION`] can swing the target out of view.
fn plan(
    rows: &[Row],
    centres: &[(f64, f64)],
    frame: (i32, i32),
    fps: f64,
    fraction: f64,
    hold_s: f64,
) -> Option<((i32, i32), Swing)> {
    let start = (rows.len() / 2..rows.len()).find(|&i| rows[i].is_some())?;
    let b = rows[start]?;
    let ramp = ((SWING_S * fps).round() as usize).max(1);
    let hold = ((hold_s * fps).round() as usize).max(1);
    let mut f = fraction;
    while f >= MIN_FRACTION - 1e-9 {
        let win = (((frame.0 as f64 * f) as i32) & !1, ((frame.1 as f64 * f) as i32) & !1);
        let c = centres[start];
        // Per axis and direction: the shift that puts the box a side beyond the window's edge,
        // and the shift the frame allows.
        let mut best: Option<(f64, usize, f64)> = None;
        for axis in 0..2 {
            let (pos, side, w, full) = if axis == 0 {
                (b[0] + b[2] / 2.0, b[2], win.0 as f64, frame.0 as f64)
            } else {
                (b[1] + b[3] / 2.0, b[3], win.1 as f64, frame.1 as f64)
            };
            let centre = if axis == 0 { c.0 } else { c.1 };
            let centre = centre.clamp(w / 2.0, full - w / 2.0);
            for dir in [-1.0, 1.0] {
                // Moving the window by +s takes its near edge (centre − w/2 + s) past the box's
                // far side (pos + side/2) by a side; by −s, its far edge below the box's near side.
                let need = if dir > 0.0 {
                    pos + 1.5 * side - (centre - w / 2.0)
                } else {
                    (centre + w / 2.0) - (pos - 1.5 * side)
                };
                let room = if dir > 0.0 { full - w / 2.0 - centre } else { centre - w / 2.0 };
                if need > 0.0 && room >= need && best.is_none_or(|(r, _, _)| room / need > r) {
                    best = Some((room / need, axis, dir * need));
                }
            }
        }
        if let Some((_, axis, amount)) = best {
            return Some((win, Swing { axis, amount, start, ramp, hold }));
        }
        f -= 0.05;
    }
    None
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let (input, gt, out_gt, fps) = match args.as_slice() {
        [_, i, g, o, f, ..] => (i, g, o, f.parse::<f64>()?),
        _ => return Err("usage: pan INPUT GT OUT_GT FPS [FRACTION [HOLD_S]] > frames.bgr".into()),
    };
    let fraction: f64 = args.get(5).map(|s| s.parse()).transpose()?.unwrap_or(0.5);
    let hold_s: f64 = args.get(6).map(|s| s.parse()).transpose()?.unwrap_or(1.5);
    let rows: Vec<Row> = ellitrack::eval::read_groundtruth(std::path::Path::new(gt))?
        .into_iter()
        .map(|b| b.map(|b| [b.x, b.y, b.w, b.h]))
        .collect();
    let mut src = open_source(input, None)?;
    let mut frame = Frame::default();
    if !src.read(&mut frame)? {
        return Err(format!("{input}: no frames").into());
    }
    let size = (frame.image.cols(), frame.image.rows());
    let centres = smoothed_centres(&rows, (fps / 2.0).round() as usize);
    let (win, swing) =
        plan(&rows, &centres, size, fps, fraction, hold_s).ok_or(format!("{input}: no room to pan off the target"))?;
    eprintln!("{}x{}", win.0, win.1);
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    let mut mapped = Vec::with_capacity(rows.len());
    let mut crop = Mat::default();
    let mut n = 0usize;
    loop {
        let mut c = centres.get(n).copied().unwrap_or_else(|| *centres.last().expect("rows"));
        let shift = swing.amount * swing.weight(n);
        if swing.axis == 0 {
            c.0 = c.0.clamp(win.0 as f64 / 2.0, (size.0 - win.0 / 2) as f64) + shift;
        } else {
            c.1 = c.1.clamp(win.1 as f64 / 2.0, (size.1 - win.1 / 2) as f64) + shift;
        }
        let o = corner(c, win, size);
        Mat::roi(&frame.image, Rect::new(o.0, o.1, win.0, win.1))?.copy_to(&mut crop)?;
        out.write_all(crop.data_bytes()?)?;
        if let Some(row) = rows.get(n) {
            mapped.push(match row {
                Some(b) if visible(b, o, win) >= MIN_VISIBLE => {
                    format!("{:.3},{:.3},{:.3},{:.3}", b[0] - o.0 as f64, b[1] - o.1 as f64, b[2], b[3])
                }
                _ => "nan,nan,nan,nan".into(),
            });
        }
        n += 1;
        if !src.read(&mut frame)? {
            break;
        }
    }
    out.flush()?;
    // Written whole, then renamed: an interrupted run leaves no short ground truth.
    ellitrack::io::output::write_text(std::path::Path::new(&out_gt), &(mapped.join("\n") + "\n"))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The swing rises from 0 to 1 over the ramp, holds, and falls back symmetrically.
    #[test]
    fn the_swing_goes_out_holds_and_comes_back() {
        let s = Swing { axis: 0, amount: 10.0, start: 5, ramp: 4, hold: 3 };
        assert_eq!(s.weight(4), 0.0);
        assert_eq!(s.weight(5), 0.0);
        assert!((s.weight(7) - 0.5).abs() < 1e-12);
        assert_eq!(s.weight(9), 1.0);
        assert_eq!(s.weight(11), 1.0);
        assert!((s.weight(14) - s.weight(6)).abs() < 1e-12);
        assert_eq!(s.weight(16), 0.0);
    }

    /// A 10 × 10 box in the left half of a 200 × 100 frame: the 100 × 50 window swings right by
    /// enough to leave the box a side beyond its left edge, which the frame allows.
    #[test]
    fn the_plan_swings_the_box_out_of_the_window() {
        let rows: Vec<Row> = (0..20).map(|_| Some([45.0, 45.0, 10.0, 10.0])).collect();
        let centres = smoothed_centres(&rows, 5);
        let (win, s) = plan(&rows, &centres, (200, 100), 10.0, 0.5, 1.0).unwrap();
        assert_eq!(win, (100, 50));
        let o = corner((50.0 + s.amount, 50.0), win, (200, 100));
        assert_eq!(visible(&[45.0, 45.0, 10.0, 10.0], o, win), 0.0, "{o:?} {}", s.amount);
        assert_eq!(visible(&[45.0, 45.0, 10.0, 10.0], corner((50.0, 50.0), win, (200, 100)), win), 1.0);
    }
}
