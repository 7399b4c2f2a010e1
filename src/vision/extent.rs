//! The target's extent from its colours (DESIGN.md §4, "the premise"): an object/surround colour
//! model (after Possegger, Mauthner & Bischof, "In Defense of Color-based Model-free Tracking",
//! CVPR 2015) turns the pixels around a detection into the likelihood of being the target, and a
//! moment-based window search (CamShift's, axis-aligned) finds the box the target fills.
//!
//! A correlation filter or template keeps the box's aspect and may keep its size: when a car turns
//! or approaches, its box stays on one end of the car, and the centre error grows past σ with every
//! detection still scoring well. The colour extent sees the whole car. The object histogram is the
//! first frame's and never learns; the surround's follows the background around verified frames
//! (the camera pans), taken far enough out that a car twice the tracked size is not learned as
//! background.

use crate::error::{CvContext, Result};
use crate::geometry::BBox;
use crate::vision::pixel_rect as clip;
use opencv::core::{Mat, Rect, Vec3b};
use opencv::prelude::*;

/// Levels per BGR channel (8 × 8 × 8 bins).
const LEVELS: usize = 8;
const BINS: usize = LEVELS * LEVELS * LEVELS;
/// The surround: the ring between these multiples of the box's sides, around its centre.
const SURROUND_INNER: f64 = 2.0;
const SURROUND_OUTER: f64 = 3.0;
/// The first frame's surround: nearer (the target is where the box says).
const SEED_SURROUND_INNER: f64 = 1.0;
/// Blend rate of the surround histogram towards a verified frame's.
const SURROUND_RATE: f64 = 0.2;
/// The window search: each step looks this many times the current box around its centre.
const LOOK: f64 = 1.5;
const ITERATIONS: usize = 8;
/// The extent may not grow or shrink past these multiples of the detection's sides.
const MAX_GROWTH: f64 = 3.0;
const MIN_SHRINK: f64 = 0.5;
/// A profile's run keeps to at least this share of its upper level (80th percentile) inside the
/// box, and bridges gaps up to this share of the box's side.
const RUN_SHARE: f64 = 0.4;
const RUN_GAP: f64 = 0.15;
/// The grid the extent is searched on: a box's short side spans at least this many cells, every
/// k-th pixel (k ≤ MAX_STRIDE); histograms sample the same way.
const GRID_SIDE: f64 = 20.0;
const MAX_STRIDE: usize = 8;
/// A box with fewer pixels than this has no histogram.
const MIN_PIXELS: usize = 16;

/// What the colours say about the target's extent near a detection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extent {
    /// The box the target's colours fill.
    pub bbox: BBox,
    /// Mean target likelihood margin (0…1) inside the box.
    pub fill: f64,
    /// Mean margin in the ring just outside it (between the box and LOOK × the box).
    pub leak: f64,
}

#[derive(Default)]
pub struct ExtentModel {
    object: Vec<f64>,
    surround: Vec<f64>,
    /// P(target | bin), refreshed when a histogram changes.
    likelihood: Vec<f32>,
}

impl ExtentModel {
    pub fn is_seeded(&self) -> bool {
        !self.object.is_empty()
    }

    /// Takes `b`'s colours as the target's for good, and its surroundings as the background.
    pub fn seed(&mut self, bgr: &Mat, b: &BBox) -> Result<()> {
        let k = stride(b);
        let object = histogram(bgr, b, None, k)?;
        let surround = histogram(bgr, &scaled(b, SURROUND_OUTER), Some(&scaled(b, SEED_SURROUND_INNER)), k)?;
        if let (Some(o), Some(s)) = (object, surround) {
            self.object = o;
            self.surround = s;
            self.refresh();
        }
        Ok(())
    }

    /// A verified frame with the target at `b`: the surround follows the background.
    pub fn follow(&mut self, bgr: &Mat, b: &BBox) -> Result<()> {
        if !self.is_seeded() {
            return Ok(());
        }
        if let Some(s) = histogram(bgr, &scaled(b, SURROUND_OUTER), Some(&scaled(b, SURROUND_INNER)), stride(b))? {
            for (m, v) in self.surround.iter_mut().zip(s) {
                *m = *m * (1.0 - SURROUND_RATE) + v * SURROUND_RATE;
            }
            self.refresh();
        }
        Ok(())
    }

    fn refresh(&mut self) {
        self.likelihood = self
            .object
            .iter()
            .zip(&self.surround)
            .map(|(&o, &s)| if o + s > 0.0 { (o / (o + s)) as f32 } else { 0.5 })
            .collect();
    }

    /// The box the target's colours fill near `d` (None when unseeded or off the frame).
    pub fn locate(&self, bgr: &Mat, d: &BBox) -> Result<Option<Extent>> {
        if !self.is_seeded() || !d.is_valid() {
            return Ok(None);
        }
        let area = clip(&scaled(d, MAX_GROWTH * LOOK), bgr.cols(), bgr.rows());
        let Some(area) = area else { return Ok(None) };
        // The search runs on a grid of every k-th pixel, k such that the box's short side spans
        // at least GRID_SIDE cells: the cost no longer grows with the target's size.
        let k = stride(d);
        let map = self.margins(bgr, area, k)?;
        let (ox, oy, kf) = (area.x as f64, area.y as f64, k as f64);
        let to_grid = |b: &BBox| BBox::new((b.x - ox) / kf, (b.y - oy) / kf, b.w / kf, b.h / kf);
        let d = &to_grid(d);
        let mut b = *d;
        for _ in 0..ITERATIONS {
            let Some(next) = map.runs(&b) else { return Ok(None) };
            let next = BBox::from_centre(
                next.centre().0,
                next.centre().1,
                next.w.clamp(d.w * MIN_SHRINK, d.w * MAX_GROWTH),
                next.h.clamp(d.h * MIN_SHRINK, d.h * MAX_GROWTH),
            );
            let moved = (next.x - b.x).abs() + (next.y - b.y).abs() + (next.w - b.w).abs() + (next.h - b.h).abs();
            b = next;
            if moved < 0.5 {
                break;
            }
        }
        let fill = map.mean(&b, None);
        let leak = map.mean(&scaled(&b, LOOK), Some(&b));
        let bbox = BBox::new(ox + b.x * kf, oy + b.y * kf, b.w * kf, b.h * kf);
        Ok(Some(Extent { bbox, fill, leak }))
    }

    /// The target-likelihood margin max(P − ½, 0) × 2 of every `k`-th pixel of `area`, on a grid
    /// whose cell (i, j) is the frame's pixel (area.x + k·i, area.y + k·j).
    fn margins(&self, bgr: &Mat, area: Rect, k: usize) -> Result<Margins> {
        let (gw, gh) = ((area.width as usize).div_ceil(k), (area.height as usize).div_ceil(k));
        let mut values = Vec::with_capacity(gw * gh);
        for y in (area.y..area.y + area.height).step_by(k) {
            let row = &bgr.at_row::<Vec3b>(y).cv("extent: row")?[area.x as usize..(area.x + area.width) as usize];
            values.extend(row.iter().step_by(k).map(|p| (self.likelihood[bin(p)] - 0.5).max(0.0) * 2.0));
        }
        Ok(Margins { area: Rect::new(0, 0, gw as i32, gh as i32), values })
    }
}

/// The sampling stride for a box: its short side spans at least GRID_SIDE cells.
fn stride(b: &BBox) -> usize {
    ((b.w.min(b.h) / GRID_SIDE).floor() as usize).clamp(1, MAX_STRIDE)
}

fn bin(p: &Vec3b) -> usize {
    let q = |v: u8| v as usize * LEVELS / 256;
    (q(p[0]) * LEVELS + q(p[1])) * LEVELS + q(p[2])
}

/// `b` scaled by `k` about its centre.
fn scaled(b: &BBox, k: f64) -> BBox {
    let (cx, cy) = b.centre();
    BBox::from_centre(cx, cy, b.w * k, b.h * k)
}

/// The normalised colour histogram of every `k`-th pixel (both axes) of `outer` (clipped) not
/// in `hole`.
fn histogram(bgr: &Mat, outer: &BBox, hole: Option<&BBox>, k: usize) -> Result<Option<Vec<f64>>> {
    let Some(r) = clip(outer, bgr.cols(), bgr.rows()) else { return Ok(None) };
    let hole = hole.and_then(|h| clip(h, bgr.cols(), bgr.rows()));
    let mut hist = vec![0.0; BINS];
    let mut n = 0usize;
    for y in (r.y..r.y + r.height).step_by(k) {
        let row = bgr.at_row::<Vec3b>(y).cv("extent: histogram row")?;
        for x in (r.x..r.x + r.width).step_by(k) {
            if hole.is_some_and(|h| h.contains(opencv::core::Point::new(x, y))) {
                continue;
            }
            hist[bin(&row[x as usize])] += 1.0;
            n += 1;
        }
    }
    if n < MIN_PIXELS {
        return Ok(None);
    }
    hist.iter_mut().for_each(|v| *v /= n as f64);
    Ok(Some(hist))
}

/// The half-open run [lo, hi) of `profile` around position `centre` where it stays at least
/// RUN_SHARE of its upper level over `inside`, bridging gaps up to RUN_GAP of `inside`'s length.
fn run(profile: &[f64], centre: f64, inside: std::ops::Range<usize>) -> Option<(usize, usize)> {
    let mut level: Vec<f64> = profile[inside.clone()].to_vec();
    level.sort_by(f64::total_cmp);
    let upper = *level.get(level.len() * 4 / 5)?;
    if upper <= 0.0 {
        return None;
    }
    let thr = upper * RUN_SHARE;
    let gap = ((inside.len() as f64 * RUN_GAP).round() as usize).max(1);
    let c = (centre.floor().max(0.0) as usize).min(profile.len() - 1);
    let (mut lo, mut hi) = (None, None);
    let mut miss = 0;
    for i in (0..=c).rev() {
        if profile[i] >= thr {
            lo = Some(i);
            hi = hi.or(Some(i + 1));
            miss = 0;
        } else {
            miss += 1;
            if miss > gap {
                break;
            }
        }
    }
    miss = 0;
    for (i, &v) in profile.iter().enumerate().skip(c + 1) {
        if v >= thr {
            hi = Some(i + 1);
            lo = lo.or(Some(i));
            miss = 0;
        } else {
            miss += 1;
            if miss > gap {
                break;
            }
        }
    }
    Some((lo?, hi?))
}

/// Per-pixel margins over a window of the frame.
struct Margins {
    area: Rect,
    values: Vec<f32>,
}

impl Margins {
    /// The pixels of `b` (frame coordinates) inside the window, as a range per axis.
    fn span(&self, b: &BBox) -> Option<(std::ops::Range<i32>, std::ops::Range<i32>)> {
        let a = self.area;
        let x0 = (b.x.round() as i32).max(a.x);
        let y0 = (b.y.round() as i32).max(a.y);
        let x1 = ((b.x + b.w).round() as i32).min(a.x + a.width);
        let y1 = ((b.y + b.h).round() as i32).min(a.y + a.height);
        (x1 > x0 && y1 > y0).then_some((x0..x1, y0..y1))
    }

    fn at(&self, x: i32, y: i32) -> f64 {
        self.values[((y - self.area.y) * self.area.width + (x - self.area.x)) as usize] as f64
    }

    /// One step of the extent search: the margins' column profile over `b`'s rows and row
    /// profile over its columns, each LOOK × `b` long; the box is the run around `b`'s centre
    /// where a profile stays at least RUN_SHARE of its upper level inside `b` (gaps up to
    /// RUN_GAP of the side bridged: a windscreen, a stripe).
    fn runs(&self, b: &BBox) -> Option<BBox> {
        let (bx, by) = self.span(b)?;
        let (qx, qy) = self.span(&scaled(b, LOOK))?;
        let col: Vec<f64> =
            qx.clone().map(|x| by.clone().map(|y| self.at(x, y)).sum::<f64>() / by.len() as f64).collect();
        let row: Vec<f64> =
            qy.clone().map(|y| bx.clone().map(|x| self.at(x, y)).sum::<f64>() / bx.len() as f64).collect();
        let (cx, cy) = b.centre();
        let (x0, x1) = run(&col, cx - qx.start as f64, (bx.start - qx.start) as usize..(bx.end - qx.start) as usize)?;
        let (y0, y1) = run(&row, cy - qy.start as f64, (by.start - qy.start) as usize..(by.end - qy.start) as usize)?;
        Some(BBox::new(qx.start as f64 + x0 as f64, qy.start as f64 + y0 as f64, (x1 - x0) as f64, (y1 - y0) as f64))
    }

    /// Mean margin over the pixels of `b` not in `hole` (0 when none).
    fn mean(&self, b: &BBox, hole: Option<&BBox>) -> f64 {
        let Some((xs, ys)) = self.span(b) else { return 0.0 };
        let hole = hole.and_then(|h| self.span(h));
        let (mut s, mut n) = (0.0, 0usize);
        for y in ys {
            for x in xs.clone() {
                if hole.as_ref().is_some_and(|(hx, hy)| hx.contains(&x) && hy.contains(&y)) {
                    continue;
                }
                s += self.at(x, y);
                n += 1;
            }
        }
        if n == 0 {
            0.0
        } else {
            s / n as f64
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use opencv::core::{Scalar, CV_8UC3};
    use opencv::imgproc;

    /// A 200 × 120 frame: grey road texture (vertical stripes of two greys) with red boxes on it.
    fn frame(red: &[Rect]) -> Mat {
        let mut m = Mat::new_rows_cols_with_default(120, 200, CV_8UC3, Scalar::all(0.0)).unwrap();
        for x in (0..200).step_by(6) {
            let g = if x % 12 == 0 { 110.0 } else { 140.0 };
            imgproc::rectangle(&mut m, Rect::new(x, 0, 6, 120), Scalar::all(g), -1, imgproc::LINE_8, 0).unwrap();
        }
        for r in red {
            imgproc::rectangle(&mut m, *r, Scalar::new(30.0, 30.0, 200.0, 0.0), -1, imgproc::LINE_8, 0).unwrap();
        }
        m
    }

    fn seeded() -> ExtentModel {
        let mut m = ExtentModel::default();
        m.seed(&frame(&[Rect::new(60, 50, 20, 12)]), &BBox::new(60.0, 50.0, 20.0, 12.0)).unwrap();
        assert!(m.is_seeded());
        m
    }

    /// The car turns side-on (20 → 50 px long) while the detection's box stays on its rear end:
    /// the extent is the whole car, to a pixel; the row of small red cones beyond a gap is not
    /// taken in.
    #[test]
    fn the_extent_is_the_whole_car_not_the_detection_box() {
        let m = seeded();
        let cones: Vec<Rect> = (0..6).map(|i| Rect::new(124 + 12 * i, 54, 3, 3)).collect();
        let mut red = vec![Rect::new(60, 50, 50, 12)];
        red.extend(&cones);
        let e = m.locate(&frame(&red), &BBox::new(60.0, 50.0, 20.0, 12.0)).unwrap().unwrap();
        let b = e.bbox;
        assert!((b.x - 60.0).abs() <= 1.0 && (b.x + b.w - 110.0).abs() <= 1.0, "x extent {b:?}");
        assert!((b.y - 50.0).abs() <= 1.0 && (b.y + b.h - 62.0).abs() <= 1.0, "y extent {b:?}");
        assert!(e.fill > 0.9 && e.leak < 0.2, "fill {} leak {}", e.fill, e.leak);
    }

    /// Nothing of the target's colours near the detection (it sits on the road): the margins
    /// are zero, no extent.
    #[test]
    fn no_target_colours_no_extent() {
        let m = seeded();
        let e = m.locate(&frame(&[Rect::new(150, 20, 20, 12)]), &BBox::new(60.0, 50.0, 20.0, 12.0)).unwrap();
        assert!(e.is_none_or(|e| e.fill < 0.1), "{e:?}");
        assert!(m.locate(&frame(&[]), &BBox::new(500.0, 50.0, 20.0, 12.0)).unwrap().is_none(), "off the frame");
    }
}
