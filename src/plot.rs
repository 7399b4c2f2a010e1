//! PNG charts (plotters, bitmap backend) for `simulate` and `eval --plot`: labelled panels of
//! lines, shaded bands and marked points. The font (DejaVu Sans) is embedded, so no system font
//! or fontconfig is needed.

use crate::error::{Error, Result};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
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
    let tmp = crate::io::output::claim_partial(path);
    // The backend reports a bad path only when it saves, wrapped three errors deep: try it first.
    std::fs::File::create(&tmp).map_err(|e| plot_error(&name, format!("cannot create the file: {e}")))?;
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
    render(&tmp, (width, height), cols, panels, &name)?;
    std::fs::rename(&tmp, path).map_err(|e| plot_error(&name, e))?;
    cleanup.1 = true;
    Ok(())
}

/// A plotting failure for the PNG `name`.
fn plot_error(name: &str, e: impl std::fmt::Display) -> Error {
    Error::output(name, format!("plot: {e}"))
}

/// A panel's chart: f64 axes on the bitmap backend.
type Chart<'a, 'b> = ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Draws the panels on a white page of `size` px, split evenly into rows of `cols`, and saves
/// it as PNG at `file`; `name` is the path errors report.
fn render(file: &Path, size: (u32, u32), cols: usize, panels: &[Panel], name: &str) -> Result<()> {
    let root = BitMapBackend::new(file, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_error(name, e))?;
    let rows = panels.len().div_ceil(cols.max(1));
    let areas = root.split_evenly((rows, cols.max(1)));
    for (panel, area) in panels.iter().zip(areas.iter()) {
        draw_panel(area, panel, name)?;
    }
    root.present().map_err(|e| plot_error(name, e))
}

/// One panel: caption, axes and mesh, then spans, bands, lines and marks (in that order, so
/// lines are drawn over the shading), then the legend.
fn draw_panel(area: &DrawingArea<BitMapBackend<'_>, Shift>, panel: &Panel, name: &str) -> Result<()> {
    let err = |e: String| plot_error(name, e);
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
    draw_spans(&mut chart, &panel.spans, (y0, y1)).map_err(err)?;
    draw_bands(&mut chart, &panel.bands).map_err(err)?;
    draw_lines(&mut chart, &panel.lines).map_err(err)?;
    draw_marks(&mut chart, &panel.marks).map_err(err)?;
    chart
        .configure_series_labels()
        .position(if panel.legend_lower { SeriesLabelPosition::LowerRight } else { SeriesLabelPosition::UpperRight })
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(180, 180, 180))
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(|e| err(e.to_string()))?;
    Ok(())
}

/// Vertical spans over the whole height `(y0, y1)`; spans sharing a label get one legend entry.
fn draw_spans(chart: &mut Chart<'_, '_>, spans: &[Span], (y0, y1): (f64, f64)) -> std::result::Result<(), String> {
    let mut labelled: Vec<&str> = Vec::new();
    for sp in spans {
        let c = sp.colour;
        let series = chart
            .draw_series(std::iter::once(Rectangle::new([(sp.x0, y0), (sp.x1, y1)], c.mix(0.25).filled())))
            .map_err(|e| e.to_string())?;
        if !labelled.contains(&sp.label.as_str()) {
            labelled.push(&sp.label);
            series
                .label(&sp.label)
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 16, y + 5)], c.mix(0.35).filled()));
        }
    }
    Ok(())
}

/// Shaded bands, each one polygon: along the upper edge and back along the lower.
fn draw_bands(chart: &mut Chart<'_, '_>, bands: &[Band]) -> std::result::Result<(), String> {
    for b in bands {
        let c = b.colour;
        let upper: Vec<(f64, f64)> = b.points.iter().map(|p| (p.0, p.2)).collect();
        let lower: Vec<(f64, f64)> = b.points.iter().rev().map(|p| (p.0, p.1)).collect();
        let poly: Vec<(f64, f64)> = upper.into_iter().chain(lower).collect();
        chart
            .draw_series(std::iter::once(Polygon::new(poly, c.mix(0.22).filled())))
            .map_err(|e| e.to_string())?
            .label(&b.label)
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 16, y + 5)], c.mix(0.3).filled()));
    }
    Ok(())
}

/// Lines, each with its legend entry (at least 2 px wide there, so thin lines stay visible).
fn draw_lines(chart: &mut Chart<'_, '_>, lines: &[Line]) -> std::result::Result<(), String> {
    for l in lines {
        let c = l.colour;
        let w = l.width;
        chart
            .draw_series(LineSeries::new(l.points.iter().copied(), c.stroke_width(w)))
            .map_err(|e| e.to_string())?
            .label(&l.label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], c.stroke_width(w.max(2))));
    }
    Ok(())
}

/// Marked points as small crosses.
fn draw_marks(chart: &mut Chart<'_, '_>, marks: &[Marks]) -> std::result::Result<(), String> {
    for m in marks {
        let c = m.colour;
        chart
            .draw_series(m.points.iter().map(|p| Cross::new(*p, 4, c.stroke_width(2))))
            .map_err(|e| e.to_string())?
            .label(&m.label)
            .legend(move |(x, y)| Cross::new((x + 8, y), 4, c.stroke_width(2)));
    }
    Ok(())
}
