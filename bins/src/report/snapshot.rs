//! Still images of the scene at one instant, like the paper's Fig. 4: the object's outline, the
//! robots as discs with their sensor as a white bar and the exerted force as a red overlay on it
//! (length ∝ f_meas / f̄) and their number beside them, the desired path dashed, the path covered
//! so far in orange, the lab's walls where they cross the view and a scale bar.

use super::ReportError;
use super::charts::{CAPTION_TEXT_PX, MIN_TEXT_PX, plot_err, robot_color};
use plotters::prelude::*;
use runlog::RunLog;

/// Orange of the covered path.
pub const COVERED: RGBColor = RGBColor(255, 140, 0);

/// Region `[xmin, ymin, xmax, ymax]` (m) that holds the path, the object and the robots over the
/// whole run, with room for the discs; every snapshot and the animation use it so they line up.
pub fn view_box(log: &RunLog) -> [f64; 4] {
    let h = &log.header;
    let reach = h
        .object_shape
        .iter()
        .map(|p| p[0].hypot(p[1]))
        .fold(0.0_f64, f64::max);
    let mut b = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    let mut grow = |x: f64, y: f64, r: f64| {
        if x.is_finite() && y.is_finite() {
            b = [
                b[0].min(x - r),
                b[1].min(y - r),
                b[2].max(x + r),
                b[3].max(y + r),
            ];
        }
    };
    let disc = h.robot_radius + h.sensor_length;
    for p in &h.path {
        grow(p[0], p[1], reach);
    }
    for s in &log.samples {
        grow(s.object[0], s.object[1], reach);
        for r in &s.robots {
            grow(r.pose[0], r.pose[1], disc);
        }
    }
    if !b[0].is_finite() {
        let l = h.lab;
        return [l[0][0], l[0][1], l[1][0], l[1][1]];
    }
    let m = 0.05;
    [b[0] - m, b[1] - m, b[2] + m, b[3] + m]
}

/// A round length for a scale bar about a fifth of `span` (m): 1, 2 or 5 × 10^k m.
pub fn scale_bar_length(span: f64) -> f64 {
    if !(span.is_finite() && span > 0.0) {
        return 1.0;
    }
    let target = span / 5.0;
    let p = 10f64.powf(target.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|k| k * p)
        .find(|&l| l <= target)
        .unwrap_or(p)
}

/// The lab's walls (the rectangle `lab`) as segments clipped to the view `vb`; walls outside
/// the view are left out.
pub fn lab_walls_in_view(lab: [[f64; 2]; 2], vb: [f64; 4]) -> Vec<[(f64, f64); 2]> {
    let [lo, hi] = lab;
    let clamp_x = |x: f64| x.clamp(vb[0], vb[2]);
    let clamp_y = |y: f64| y.clamp(vb[1], vb[3]);
    let mut out = Vec::new();
    for x in [lo[0], hi[0]] {
        if x >= vb[0] && x <= vb[2] && hi[1] >= vb[1] && lo[1] <= vb[3] {
            out.push([(x, clamp_y(lo[1])), (x, clamp_y(hi[1]))]);
        }
    }
    for y in [lo[1], hi[1]] {
        if y >= vb[1] && y <= vb[3] && hi[0] >= vb[0] && lo[0] <= vb[2] {
            out.push([(clamp_x(lo[0]), y), (clamp_x(hi[0]), y)]);
        }
    }
    out
}

/// The object's outline in the world at pose `[x, y, θ]`.
pub fn outline(shape: &[[f64; 2]], pose: [f64; 3]) -> Vec<(f64, f64)> {
    let (s, c) = pose[2].sin_cos();
    shape
        .iter()
        .map(|p| (pose[0] + c * p[0] - s * p[1], pose[1] + s * p[0] + c * p[1]))
        .collect()
}

/// The scene at sample `index` as an SVG document, `width` px wide (height follows the view).
pub fn snapshot_svg(log: &RunLog, index: usize, width: u32) -> Result<String, ReportError> {
    let h = &log.header;
    let Some(sample) = log.samples.get(index) else {
        return Err(ReportError::Plot(format!("no sample {index} to draw")));
    };
    let vb = view_box(log);
    let margin = 6u32;
    let inner_w = width.saturating_sub(2 * margin).max(1) as f64;
    let scale = inner_w / (vb[2] - vb[0]); // px per m
    let height = ((vb[3] - vb[1]) * scale).ceil() as u32 + 2 * margin + 22;

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!("t = {:.1} s", sample.t),
                ("sans-serif", CAPTION_TEXT_PX),
            )
            .margin(margin)
            .build_cartesian_2d(vb[0]..vb[2], vb[1]..vb[3])
            .map_err(plot_err)?;
        for wall in lab_walls_in_view(h.lab, vb) {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    wall.to_vec(),
                    RGBColor(60, 60, 60).stroke_width(3),
                )))
                .map_err(plot_err)?;
        }
        // The object first, so the paths on the floor stay visible over it.
        let mut body = outline(&h.object_shape, sample.object);
        chart
            .draw_series(std::iter::once(Polygon::new(
                body.clone(),
                RGBColor(200, 200, 200).mix(0.8).filled(),
            )))
            .map_err(plot_err)?;
        if let Some(first) = body.first().copied() {
            body.push(first);
        }
        chart
            .draw_series(std::iter::once(PathElement::new(
                body,
                BLACK.stroke_width(1),
            )))
            .map_err(plot_err)?;

        let path: Vec<(f64, f64)> = h.path.iter().map(|p| (p[0], p[1])).collect();
        chart
            .draw_series(DashedLineSeries::new(
                path,
                6,
                4,
                RGBColor(90, 90, 90).stroke_width(1),
            ))
            .map_err(plot_err)?;
        let covered: Vec<(f64, f64)> = log.samples[..=index]
            .iter()
            .map(|s| (s.object[0], s.object[1]))
            .collect();
        chart
            .draw_series(LineSeries::new(covered, COVERED.stroke_width(3)))
            .map_err(plot_err)?;

        let r_px = (h.robot_radius * scale).max(2.0) as i32;
        let bar_w = ((0.25 * h.robot_radius * scale).round() as u32).max(2);
        for (id, r) in sample.robots.iter().enumerate() {
            let (x, y, th) = (r.pose[0], r.pose[1], r.pose[2]);
            chart
                .draw_series([
                    Circle::new((x, y), r_px, robot_color(id).filled()),
                    Circle::new((x, y), r_px, BLACK.stroke_width(1)),
                ])
                .map_err(plot_err)?;
            let len = h.robot_radius + h.sensor_length;
            let (s, c) = th.sin_cos();
            let tip = (x + c * len, y + s * len);
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(x, y), tip],
                    WHITE.stroke_width(bar_w),
                )))
                .map_err(plot_err)?;
            // The number beside the disc, away from the sensor.
            let label_at = (x - c * 1.6 * len, y - s * 1.6 * len);
            chart
                .draw_series(std::iter::once(Text::new(
                    id.to_string(),
                    label_at,
                    ("sans-serif", MIN_TEXT_PX + 1)
                        .into_font()
                        .color(&BLACK)
                        .pos(plotters::style::text_anchor::Pos::new(
                            plotters::style::text_anchor::HPos::Center,
                            plotters::style::text_anchor::VPos::Center,
                        )),
                )))
                .map_err(plot_err)?;
            let share = if h.max_force > 0.0 {
                (r.f_meas / h.max_force).clamp(0.0, 1.0)
            } else {
                0.0
            };
            if share > 0.0 {
                let end = (x + c * len * share, y + s * len * share);
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(x, y), end],
                        RED.stroke_width(bar_w),
                    )))
                    .map_err(plot_err)?;
            }
        }
        let bar = scale_bar_length(vb[2] - vb[0]);
        let (bx, by) = (
            vb[0] + 0.03 * (vb[2] - vb[0]),
            vb[1] + 0.05 * (vb[3] - vb[1]),
        );
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(bx, by), (bx + bar, by)],
                BLACK.stroke_width(3),
            )))
            .map_err(plot_err)?;
        let bar_text = if bar >= 1.0 {
            format!("{bar} m")
        } else {
            format!("{} cm", (bar * 100.0).round())
        };
        chart
            .draw_series(std::iter::once(Text::new(
                bar_text,
                (bx, by + 0.03 * (vb[3] - vb[1])),
                ("sans-serif", MIN_TEXT_PX).into_font().color(&BLACK),
            )))
            .map_err(plot_err)?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}

/// Indices of `count` samples evenly spaced in time over the run, first and last included.
pub fn snapshot_indices(n_samples: usize, count: usize) -> Vec<usize> {
    match (n_samples, count) {
        (0, _) | (_, 0) => Vec::new(),
        (1, _) | (_, 1) => vec![0],
        _ => {
            let mut v: Vec<usize> = (0..count)
                .map(|k| (k * (n_samples - 1) + (count - 1) / 2) / (count - 1))
                .collect();
            v.dedup();
            v
        }
    }
}
