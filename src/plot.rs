//! PNG charts (plotters, bitmap backend) for `simulate` and `eval --plot`: labelled panels of
//! lines, shaded bands and marked points. The font (DejaVu Sans) is embedded, so no system font
//! or fontconfig is needed.

use crate::error::{Error, Result};
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// A series of (x, y) points drawn as a line.
pub struct Line {
    pub label: String,
    pub colour: RGBColor,
    pub points: Vec<(f64, f64)>,
    pub width: u32,
}

/// A shaded band between lo and hi at each x.
pub struct Band {
    pub label: String,
    pub colour: RGBColor,
    pub points: Vec<(f64, f64, f64)>,
}

/// Points marked with small crosses (e.g. steps where the truth left the set).
pub struct Marks {
    pub label: String,
    pub colour: RGBColor,
    pub points: Vec<(f64, f64)>,
}

/// A shaded vertical span [x0, x1] over the whole height (e.g. frames of one status).
pub struct Span {
    pub x0: f64,
    pub x1: f64,
    pub colour: RGBColor,
    /// Spans sharing a label share one legend entry.
    pub label: String,
}

/// One chart with axes, labels and a legend.
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub lines: Vec<Line>,
    pub bands: Vec<Band>,
    pub marks: Vec<Marks>,
    pub spans: Vec<Span>,
    /// Fixed y range; `None` fits the data. Data beyond it are clipped.
    pub y_range: Option<(f64, f64)>,
    /// Put the legend in the lower right corner instead of the upper right.
    pub legend_lower: bool,
}

impl Panel {
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            lines: Vec::new(),
            bands: Vec::new(),
            marks: Vec::new(),
            spans: Vec::new(),
            y_range: None,
            legend_lower: false,
        }
    }

    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let xs = self
            .lines
            .iter()
            .flat_map(|l| l.points.iter().map(|p| p.0))
            .chain(self.bands.iter().flat_map(|b| b.points.iter().map(|p| p.0)));
        let ys = self
            .lines
            .iter()
            .flat_map(|l| l.points.iter().map(|p| p.1))
            .chain(self.bands.iter().flat_map(|b| b.points.iter().flat_map(|p| [p.1, p.2])))
            .chain(self.marks.iter().flat_map(|m| m.points.iter().map(|p| p.1)));
        let fold = |it: &mut dyn Iterator<Item = f64>| {
            it.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)))
        };
        let (x0, x1) = fold(&mut xs.into_iter());
        let (y0, y1) = self.y_range.unwrap_or_else(|| fold(&mut ys.into_iter()));
        let pad = |a: f64, b: f64| {
            if !(a.is_finite() && b.is_finite()) {
                (0.0, 1.0)
            } else if b - a < 1e-12 {
                (a - 0.5, b + 0.5)
            } else {
                (a, b)
            }
        };
        let (x0, x1) = pad(x0, x1);
        let (y0, y1) = pad(y0, y1);
        let m = if self.y_range.is_some() { 0.0 } else { 0.05 * (y1 - y0) };
        ((x0, x1), (y0 - m, y1 + m))
    }
}

fn fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
    });
}

/// Draws panels stacked in `rows` × `cols` into a PNG of `width` × `height` px.
pub fn draw(path: &Path, width: u32, height: u32, cols: usize, panels: &[Panel]) -> Result<()> {
    fonts();
    let name = path.display().to_string();
    let err = |e: String| Error::output(&name, format!("plot: {e}"));
    let tmp = crate::io::output::claim_partial(path);
    // The backend reports a bad path only when it saves, wrapped three errors deep: try it first.
    std::fs::File::create(&tmp).map_err(|e| err(format!("cannot create the file: {e}")))?;
    /// Removes the temporary file unless the plot was moved into place.
    struct Cleanup<'a>(&'a Path, bool);
    impl Drop for Cleanup<'_> {
        fn drop(&mut self) {
            if !self.1 {
                let _ = std::fs::remove_file(self.0);
            }
        }
    }
    let mut cleanup = Cleanup(&tmp, false);
    {
        let root = BitMapBackend::new(&tmp, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let rows = panels.len().div_ceil(cols.max(1));
        let areas = root.split_evenly((rows, cols.max(1)));
        for (panel, area) in panels.iter().zip(areas.iter()) {
            let ((x0, x1), (y0, y1)) = panel.ranges();
            let mut chart = ChartBuilder::on(area)
                .caption(&panel.title, ("sans-serif", 18).into_font())
                .margin(8)
                .x_label_area_size(36)
                .y_label_area_size(60)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(|e| err(e.to_string()))?;
            chart
                .configure_mesh()
                .x_desc(&panel.x_label)
                .y_desc(&panel.y_label)
                .label_style(("sans-serif", 13))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(|e| err(e.to_string()))?;
            let mut labelled: Vec<&str> = Vec::new();
            for sp in &panel.spans {
                let c = sp.colour;
                let series = chart
                    .draw_series(std::iter::once(Rectangle::new([(sp.x0, y0), (sp.x1, y1)], c.mix(0.25).filled())))
                    .map_err(|e| err(e.to_string()))?;
                if !labelled.contains(&sp.label.as_str()) {
                    labelled.push(&sp.label);
                    series
                        .label(&sp.label)
                        .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 16, y + 5)], c.mix(0.35).filled()));
                }
            }
            for b in &panel.bands {
                let c = b.colour;
                let upper: Vec<(f64, f64)> = b.points.iter().map(|p| (p.0, p.2)).collect();
                let lower: Vec<(f64, f64)> = b.points.iter().rev().map(|p| (p.0, p.1)).collect();
                let poly: Vec<(f64, f64)> = upper.into_iter().chain(lower).collect();
                chart
                    .draw_series(std::iter::once(Polygon::new(poly, c.mix(0.22).filled())))
                    .map_err(|e| err(e.to_string()))?
                    .label(&b.label)
                    .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 16, y + 5)], c.mix(0.3).filled()));
            }
            for l in &panel.lines {
                let c = l.colour;
                let w = l.width;
                chart
                    .draw_series(LineSeries::new(l.points.iter().copied(), c.stroke_width(w)))
                    .map_err(|e| err(e.to_string()))?
                    .label(&l.label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], c.stroke_width(w.max(2))));
            }
            for m in &panel.marks {
                let c = m.colour;
                chart
                    .draw_series(m.points.iter().map(|p| Cross::new(*p, 4, c.stroke_width(2))))
                    .map_err(|e| err(e.to_string()))?
                    .label(&m.label)
                    .legend(move |(x, y)| Cross::new((x + 8, y), 4, c.stroke_width(2)));
            }
            chart
                .configure_series_labels()
                .position(if panel.legend_lower {
                    SeriesLabelPosition::LowerRight
                } else {
                    SeriesLabelPosition::UpperRight
                })
                .background_style(WHITE.mix(0.85))
                .border_style(RGBColor(180, 180, 180))
                .label_font(("sans-serif", 13))
                .draw()
                .map_err(|e| err(e.to_string()))?;
        }
        root.present().map_err(|e| err(e.to_string()))?;
    }
    std::fs::rename(&tmp, path).map_err(|e| err(e.to_string()))?;
    cleanup.1 = true;
    Ok(())
}
