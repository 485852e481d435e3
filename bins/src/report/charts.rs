//! Time-series line charts (Figs. 5 and 6 right) as inline SVG, drawn with plotters.

use super::ReportError;
use plotters::prelude::*;
use runlog::EventKind;

/// Colour of robot `id` in every plot, CSS hex; red and orange are kept for the force and the
/// covered path, as in the paper.
pub fn robot_color(id: usize) -> RGBColor {
    const PALETTE: [RGBColor; 8] = [
        RGBColor(31, 119, 180),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(23, 190, 207),
        RGBColor(188, 189, 34),
        RGBColor(127, 127, 127),
    ];
    PALETTE[id % PALETTE.len()]
}

/// CSS `#rrggbb` of a colour, for the HTML and the animation.
pub fn css(c: RGBColor) -> String {
    format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2)
}

/// One curve of a chart.
pub struct Series {
    /// Legend text.
    pub label: String,
    /// `(x, y)` points in x order.
    pub points: Vec<(f64, f64)>,
    /// Stroke colour.
    pub color: RGBColor,
    /// Stroke opacity in [0, 1].
    pub opacity: f64,
    /// Stroke width, px.
    pub width: u32,
    /// Dashed instead of solid.
    pub dashed: bool,
}

/// Smallest font size in the charts, as given to plotters, px. Its SVG text comes out at about
/// 0.8 of it: 16 renders at 13 px, so ticks and legends stay legible at 100 % zoom
/// (`scripts/check-report.sh` fails a report whose chart text renders below 12 px).
pub const MIN_TEXT_PX: u32 = 16;
/// Font size of axis descriptions, px (as given to plotters).
pub const LABEL_TEXT_PX: u32 = 18;
/// Font size of a chart's caption, px (as given to plotters).
pub const CAPTION_TEXT_PX: u32 = 20;

/// A moment marked on a time chart with a vertical line (a reorganization, a contact loss, a
/// standstill).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Marker {
    /// Time, s.
    pub t: f64,
    /// What happened.
    pub kind: MarkerKind,
}

/// What a [`Marker`] marks; each has its colour and its legend text.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MarkerKind {
    /// A formation adopted.
    Formation,
    /// A robot lost contact.
    ContactLost,
    /// A standstill.
    Standstill,
}

impl MarkerKind {
    /// Colour of the line.
    pub fn color(self) -> RGBColor {
        match self {
            MarkerKind::Formation => RGBColor(0, 150, 60),
            MarkerKind::ContactLost => RGBColor(230, 140, 0),
            MarkerKind::Standstill => RGBColor(200, 0, 0),
        }
    }

    /// Legend text.
    pub fn label(self) -> &'static str {
        match self {
            MarkerKind::Formation => "formation adopted",
            MarkerKind::ContactLost => "contact lost",
            MarkerKind::Standstill => "standstill",
        }
    }
}

/// The markers of a run: formation adoptions, contact losses (a mode change for the reason
/// "contact lost", as `runlog::metrics` counts them) and standstills (`safety` events).
pub fn markers(log: &runlog::RunLog) -> Vec<Marker> {
    log.events
        .iter()
        .filter_map(|e| {
            let kind = match &e.kind {
                EventKind::Formation { .. } => MarkerKind::Formation,
                EventKind::Safety { .. } => MarkerKind::Standstill,
                EventKind::Mode {
                    reason:
                        Some(runlog::ModeCause::Transition(
                            control::robot::TransitionReason::ContactLost,
                        )),
                    ..
                } => MarkerKind::ContactLost,
                _ => return None,
            };
            Some(Marker { t: e.t, kind })
        })
        .collect()
}

/// Axis texts and size of a chart.
pub struct ChartSpec<'a> {
    /// Caption above the plot.
    pub title: &'a str,
    /// Text of the x axis.
    pub x_label: &'a str,
    /// Text of the y axis.
    pub y_label: &'a str,
    /// Size in px.
    pub size: (u32, u32),
    /// Moments marked with vertical lines.
    pub markers: &'a [Marker],
}

/// Converts any plotters error into ours, keeping its text.
pub fn plot_err<E: std::fmt::Display>(e: E) -> ReportError {
    ReportError::Plot(e.to_string())
}

/// Draws the series into one SVG document (a string starting with `<svg`).
pub fn line_chart(spec: &ChartSpec, series: &[Series]) -> Result<String, ReportError> {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, 0.0_f64, 0.0_f64);
    for (x, y) in series.iter().flat_map(|s| s.points.iter()) {
        if x.is_finite() && y.is_finite() {
            x0 = x0.min(*x);
            x1 = x1.max(*x);
            y0 = y0.min(*y);
            y1 = y1.max(*y);
        }
    }
    if !x0.is_finite() || !x1.is_finite() || x0 >= x1 {
        // No data, or a single instant: still draw a frame rather than fail.
        x0 = if x0.is_finite() { x0 } else { 0.0 };
        x1 = x0 + 1.0;
    }
    if y1 - y0 < 1e-12 {
        y1 = y0 + 1.0;
    }
    let pad = 0.05 * (y1 - y0);
    let (y0, y1) = (if y0 < 0.0 { y0 - pad } else { y0 }, y1 + pad);

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, spec.size).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(spec.title, ("sans-serif", CAPTION_TEXT_PX))
            .margin(8)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc(spec.x_label)
            .y_desc(spec.y_label)
            .label_style(("sans-serif", MIN_TEXT_PX))
            .axis_desc_style(("sans-serif", LABEL_TEXT_PX))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(plot_err)?;
        for s in series {
            let style = s.color.mix(s.opacity).stroke_width(s.width);
            let color = s.color;
            let anno = if s.dashed {
                chart
                    .draw_series(DashedLineSeries::new(s.points.iter().copied(), 6, 4, style))
                    .map_err(plot_err)?
            } else {
                chart
                    .draw_series(LineSeries::new(s.points.iter().copied(), style))
                    .map_err(plot_err)?
            };
            anno.label(s.label.clone()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
        }
        // One legend entry per kind of marker that occurs.
        let mut seen = Vec::new();
        for m in spec.markers {
            if !(m.t.is_finite() && m.t >= x0 && m.t <= x1) {
                continue;
            }
            let color = m.kind.color();
            let anno = chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(m.t, y0), (m.t, y1)],
                    color.mix(0.7).stroke_width(1),
                )))
                .map_err(plot_err)?;
            if !seen.contains(&m.kind) {
                seen.push(m.kind);
                anno.label(m.kind.label()).legend(move |(x, y)| {
                    PathElement::new(vec![(x + 9, y - 6), (x + 9, y + 6)], color.stroke_width(2))
                });
            }
        }
        chart
            .configure_series_labels()
            .label_font(("sans-serif", MIN_TEXT_PX))
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .draw()
            .map_err(plot_err)?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// Thins a curve to at most about `max_points` points, keeping each bucket's minimum and maximum
/// so spikes (contact force chatter) stay visible.
pub fn decimate_min_max(points: &[(f64, f64)], max_points: usize) -> Vec<(f64, f64)> {
    if points.len() <= max_points || max_points < 4 {
        return points.to_vec();
    }
    let buckets = max_points / 2;
    let size = points.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets);
    for chunk in points.chunks(size) {
        let (mut lo, mut hi) = (0, 0);
        for (i, p) in chunk.iter().enumerate() {
            if p.1 < chunk[lo].1 {
                lo = i;
            }
            if p.1 > chunk[hi].1 {
                hi = i;
            }
        }
        let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        out.push(chunk[a]);
        if b != a {
            out.push(chunk[b]);
        }
    }
    out
}
