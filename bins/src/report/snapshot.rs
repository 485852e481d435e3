//! Still images of the scene at one instant, like the paper's Fig. 4: the object's outline, the
//! robots as discs with their sensor as a white bar and the exerted force as a red overlay on it
//! (length ∝ f_meas / f̄), the desired path dashed and the path covered so far in orange.

use super::ReportError;
use super::charts::{plot_err, robot_color};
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
            .caption(format!("t = {:.1} s", sample.t), ("sans-serif", 14))
            .margin(margin)
            .build_cartesian_2d(vb[0]..vb[2], vb[1]..vb[3])
            .map_err(plot_err)?;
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
