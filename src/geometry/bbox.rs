//! Axis-aligned boxes in image pixels: `x, y` is the top-left corner, `w, h` the size (the OTB
//! convention, so the centre is `(x + w/2, y + h/2)`).

use std::fmt;
use std::str::FromStr;

/// An axis-aligned box in pixels (top-left corner and size).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BBox {
    pub x: f64,
    pub y: f64,
    pub w: f64,
    pub h: f64,
}

impl BBox {
    pub fn new(x: f64, y: f64, w: f64, h: f64) -> Self {
        Self { x, y, w, h }
    }

    /// The box of size `w × h` centred on `(cx, cy)`.
    pub fn from_centre(cx: f64, cy: f64, w: f64, h: f64) -> Self {
        Self::new(cx - w / 2.0, cy - h / 2.0, w, h)
    }

    /// The image-axis box holding a `w × h` box centred on (cx, cy) whose axes are turned by
    /// `angle` (radians): `w|cos| + h|sin|` × `w|sin| + h|cos|` (the same box at 0).
    pub fn from_centre_turned(cx: f64, cy: f64, w: f64, h: f64, angle: f64) -> Self {
        let (s, c) = angle.sin_cos();
        let (s, c) = (s.abs(), c.abs());
        Self::from_centre(cx, cy, w * c + h * s, w * s + h * c)
    }

    pub fn centre(&self) -> (f64, f64) {
        (self.x + self.w / 2.0, self.y + self.h / 2.0)
    }

    pub fn area(&self) -> f64 {
        self.w.max(0.0) * self.h.max(0.0)
    }

    /// Area of the overlap with `other` (0 when disjoint).
    pub fn intersection_area(&self, other: &BBox) -> f64 {
        let x0 = self.x.max(other.x);
        let y0 = self.y.max(other.y);
        let x1 = (self.x + self.w).min(other.x + other.w);
        let y1 = (self.y + self.h).min(other.y + other.h);
        (x1 - x0).max(0.0) * (y1 - y0).max(0.0)
    }

    /// Intersection over union; 0 for disjoint or empty boxes.
    pub fn iou(&self, other: &BBox) -> f64 {
        let inter = self.intersection_area(other);
        let union = self.area() + other.area() - inter;
        if union <= 0.0 {
            0.0
        } else {
            inter / union
        }
    }

    /// Share of the box's area inside a `width × height` frame (0 for an empty box).
    pub fn visible_fraction(&self, width: f64, height: f64) -> f64 {
        if self.w <= 0.0 || self.h <= 0.0 {
            return 0.0;
        }
        self.intersection_area(&BBox::new(0.0, 0.0, width, height)) / (self.w * self.h)
    }

    /// The box with `by` px added on every side (same centre).
    pub fn grown(&self, by: f64) -> BBox {
        BBox::new(self.x - by, self.y - by, self.w + 2.0 * by, self.h + 2.0 * by)
    }

    /// True when the whole box lies inside a `width × height` image.
    pub fn inside(&self, width: f64, height: f64) -> bool {
        self.clear_of_edge(width, height, 0.0)
    }

    /// True when the box lies inside a `width × height` image at least `margin` px from each of
    /// its edges.
    pub fn clear_of_edge(&self, width: f64, height: f64, margin: f64) -> bool {
        self.x >= margin && self.y >= margin && self.x + self.w <= width - margin && self.y + self.h <= height - margin
    }

    /// True when all four numbers are finite and the size is positive.
    pub fn is_valid(&self) -> bool {
        [self.x, self.y, self.w, self.h].iter().all(|v| v.is_finite()) && self.w > 0.0 && self.h > 0.0
    }
}

impl fmt::Display for BBox {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{},{},{},{}", self.x, self.y, self.w, self.h)
    }
}

/// Why a box string did not parse.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParseBBoxError {
    #[error(
        "expected four numbers X,Y,W,H separated by commas (or a ground-truth row: VOT's eight polygon corners \
         X1,Y1,…,X4,Y4, or TLP's FRAME,X,Y,W,H,LOST), got {0:?}"
    )]
    Count(String),
    #[error("{0:?} is not a number")]
    Number(String),
    #[error("width and height must be positive, got {0}x{1}")]
    Size(f64, f64),
    #[error("the row marks the target lost (TLP's last field {0}, not 0): it holds no box")]
    Lost(f64),
}

impl FromStr for BBox {
    type Err = ParseBBoxError;

    /// Parses `X,Y,W,H` (also tab- or space-separated, as OTB files sometimes are), or a first
    /// ground-truth row in another benchmark's form ([`Annotation`]): VOT's polygon (the box
    /// holding its corners) or TLP's `FRAME,X,Y,W,H,LOST` (refused when it marks the target lost).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let parts: Vec<&str> = s.split([',', '\t', ' ']).filter(|p| !p.is_empty()).collect();
        let format = Annotation::of_fields(parts.len()).ok_or_else(|| ParseBBoxError::Count(s.trim().to_string()))?;
        let mut v = Vec::with_capacity(parts.len());
        for p in &parts {
            v.push(
                p.trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| ParseBBoxError::Number(p.trim().to_string()))?,
            );
        }
        if format == Annotation::Tlp && v[5] != 0.0 {
            return Err(ParseBBoxError::Lost(v[5]));
        }
        let b = format.bbox(&v);
        if b.w <= 0.0 || b.h <= 0.0 {
            return Err(ParseBBoxError::Size(b.w, b.h));
        }
        Ok(b)
    }
}

/// The ground-truth row forms read, told apart by their number of fields (commas, tabs or
/// spaces between them).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Annotation {
    /// `x,y,w,h`: OTB, UAV123, UAVDT's single-object files, VOT's rectangles.
    Rect,
    /// `frame,x,y,w,h,lost`: TLP and TinyTLP (Moudgil & Gandhi); the target is out of view where
    /// `lost` is not 0.
    Tlp,
    /// `x1,y1,x2,y2,x3,y3,x4,y4`: VOT's (rotated) polygons, scored by the axis-aligned box that
    /// holds the four corners.
    Polygon,
}

impl Annotation {
    /// The form of a row of `n` fields.
    pub fn of_fields(n: usize) -> Option<Self> {
        match n {
            4 => Some(Self::Rect),
            6 => Some(Self::Tlp),
            8 => Some(Self::Polygon),
            _ => None,
        }
    }

    /// How many fields a row of this form has.
    pub fn fields(self) -> usize {
        match self {
            Self::Rect => 4,
            Self::Tlp => 6,
            Self::Polygon => 8,
        }
    }

    /// The box of a row's values (`fields()` of them, finite): the rectangle itself, TLP's
    /// fields 1–4, or the polygon's bounding box. Its size may be zero or negative (an absent
    /// target in some files); the caller decides.
    pub fn bbox(self, v: &[f64]) -> BBox {
        match self {
            Self::Rect => BBox::new(v[0], v[1], v[2], v[3]),
            Self::Tlp => BBox::new(v[1], v[2], v[3], v[4]),
            Self::Polygon => {
                let (xs, ys) = (v.iter().step_by(2), v.iter().skip(1).step_by(2));
                let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
                let (y0, y1) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &y| (a.min(y), b.max(y)));
                BBox::new(x0, y0, x1 - x0, y1 - y0)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hand-computed: a 40 × 20 box turned a quarter is 20 × 40; turned 45° its corners reach
    /// (40 + 20)/√2 across both axes; unturned it is itself, bit for bit.
    #[test]
    fn a_turned_box_is_held_by_its_image_axis_hull() {
        let b = BBox::from_centre_turned(100.0, 50.0, 40.0, 20.0, std::f64::consts::FRAC_PI_2);
        assert!((b.w - 20.0).abs() < 1e-9 && (b.h - 40.0).abs() < 1e-9, "{b:?}");
        assert_eq!(b.centre(), (100.0, 50.0));
        let d = BBox::from_centre_turned(100.0, 50.0, 40.0, 20.0, -std::f64::consts::FRAC_PI_4);
        let side = 60.0 / 2f64.sqrt();
        assert!((d.w - side).abs() < 1e-9 && (d.h - side).abs() < 1e-9, "{d:?}");
        assert_eq!(BBox::from_centre_turned(100.0, 50.0, 40.0, 20.0, 0.0), BBox::from_centre(100.0, 50.0, 40.0, 20.0));
    }

    #[test]
    fn parses_commas_and_tabs() {
        assert_eq!("1,2,3,4".parse::<BBox>().unwrap(), BBox::new(1.0, 2.0, 3.0, 4.0));
        assert_eq!("1\t2\t3\t4\n".parse::<BBox>().unwrap(), BBox::new(1.0, 2.0, 3.0, 4.0));
        assert!(matches!("1,2,3".parse::<BBox>(), Err(ParseBBoxError::Count(_))));
        assert!(matches!("1,2,x,4".parse::<BBox>(), Err(ParseBBoxError::Number(_))));
        assert!(matches!("1,2,0,4".parse::<BBox>(), Err(ParseBBoxError::Size(..))));
        assert!(matches!("1,2,NaN,4".parse::<BBox>(), Err(ParseBBoxError::Number(_))));
        assert!(matches!("1,2,3,4,5".parse::<BBox>(), Err(ParseBBoxError::Count(_))), "five fields: no form");
    }

    /// Other benchmarks' first rows, by hand: VOT's polygon is scored by the box holding its
    /// corners; TLP's row is FRAME,X,Y,W,H,LOST and a lost one holds no box.
    #[test]
    fn parses_a_vot_polygon_and_a_tlp_row() {
        // A diamond: corners (10, 5), (14, 9), (10, 13), (6, 9) are held by x 6…14, y 5…13.
        assert_eq!("10,5,14,9,10,13,6,9".parse::<BBox>().unwrap(), BBox::new(6.0, 5.0, 8.0, 8.0));
        // An axis-aligned polygon is its own rectangle.
        assert_eq!("1,2,4,2,4,7,1,7".parse::<BBox>().unwrap(), BBox::new(1.0, 2.0, 3.0, 5.0));
        assert!(matches!("1,2,1,2,1,2,1,2".parse::<BBox>(), Err(ParseBBoxError::Size(..))), "a point");
        assert_eq!("1,417,312,104,52,0".parse::<BBox>().unwrap(), BBox::new(417.0, 312.0, 104.0, 52.0));
        assert_eq!("1,417,312,104,52,1".parse::<BBox>(), Err(ParseBBoxError::Lost(1.0)));
        assert!(matches!("1,417,312,nan,52,0".parse::<BBox>(), Err(ParseBBoxError::Number(_))));
    }

    #[test]
    fn iou_hand_computed() {
        let a = BBox::new(0.0, 0.0, 10.0, 10.0);
        let b = BBox::new(5.0, 0.0, 10.0, 10.0);
        // overlap 5x10 = 50, union 150
        assert!((a.iou(&b) - 50.0 / 150.0).abs() < 1e-12);
        assert_eq!(a.iou(&BBox::new(20.0, 20.0, 1.0, 1.0)), 0.0);
        assert!((a.iou(&a) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn visible_fraction_hand_computed() {
        // A 10×10 box hanging 4 px over the right edge of a 100×50 frame: 60% inside.
        assert!((BBox::new(94.0, 0.0, 10.0, 10.0).visible_fraction(100.0, 50.0) - 0.6).abs() < 1e-12);
        // Over a corner: 5×8 of 10×10 inside.
        assert!((BBox::new(-5.0, 42.0, 10.0, 10.0).visible_fraction(100.0, 50.0) - 0.4).abs() < 1e-12);
        assert_eq!(BBox::new(0.0, 0.0, 10.0, 10.0).visible_fraction(100.0, 50.0), 1.0);
        assert_eq!(BBox::new(200.0, 0.0, 10.0, 10.0).visible_fraction(100.0, 50.0), 0.0);
    }
}
