//! The mode timeline: one row per robot, coloured by the robot's mode over time, so a reader sees
//! at a glance who was navigating, pushing or re-forming when.

use super::ReportError;
use super::charts::{LABEL_TEXT_PX, MIN_TEXT_PX, plot_err};
use control::robot::Mode;
use plotters::prelude::*;
use runlog::{RobotMode, RunLog};

/// Colour of a robot's mode (lost grey).
pub fn mode_color(mode: RobotMode) -> RGBColor {
    let Some(mode) = mode.mode() else {
        return RGBColor(120, 120, 120);
    };
    match mode {
        Mode::Idle => RGBColor(200, 200, 200),
        Mode::Navigate => RGBColor(120, 170, 230),
        Mode::Approach => RGBColor(250, 200, 90),
        Mode::Contact => RGBColor(170, 120, 210),
        Mode::Push => RGBColor(60, 170, 90),
        Mode::Reorganize => RGBColor(240, 120, 40),
        Mode::Standstill => RGBColor(210, 30, 30),
    }
}

/// Runs of one robot's mode: `(start, end, mode)` with `end` the next run's start (the last run
/// ends at the last sample).
pub fn mode_runs(log: &RunLog, robot: usize) -> Vec<(f64, f64, RobotMode)> {
    let mut runs: Vec<(f64, f64, RobotMode)> = Vec::new();
    for s in &log.samples {
        let Some(r) = s.robots.get(robot) else {
            continue;
        };
        match runs.last_mut() {
            Some(last) if last.2 == r.mode => last.1 = s.t,
            Some(last) => {
                last.1 = s.t;
                runs.push((s.t, s.t, r.mode));
            }
            None => runs.push((s.t, s.t, r.mode)),
        }
    }
    runs
}

/// The modes that occur in the run, in code order, for the legend beside the timeline.
pub fn modes_used(log: &RunLog) -> Vec<RobotMode> {
    let mut used: Vec<RobotMode> = Vec::new();
    for s in &log.samples {
        for r in &s.robots {
            if !used.contains(&r.mode) {
                used.push(r.mode);
            }
        }
    }
    used.sort_unstable_by_key(|m| m.code());
    used
}

/// The timeline as an SVG document `width` px wide (the legend is the page's, [`modes_used`]).
pub fn mode_timeline_svg(log: &RunLog, width: u32) -> Result<String, ReportError> {
    let n = log.header.robots;
    let (t0, t1) = match (log.samples.first(), log.samples.last()) {
        (Some(a), Some(z)) if z.t > a.t => (a.t, z.t),
        (Some(a), _) => (a.t, a.t + 1.0),
        _ => (0.0, 1.0),
    };
    let row = 26u32;
    let height = 70 + row * n as u32 + 30;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let mut chart = ChartBuilder::on(&root)
            .margin(8)
            .x_label_area_size(44)
            .y_label_area_size(80)
            // Robot i's row is centred on y = n − 1 − i (robot 0 at the top).
            .build_cartesian_2d(t0..t1, -0.5..n as f64 - 0.5)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .disable_y_mesh()
            .y_labels(n)
            .y_label_formatter(&|y| {
                let row = y.round();
                if (y - row).abs() < 1e-6 && row >= 0.0 && (row as usize) < n {
                    format!("robot {}", n - 1 - row as usize)
                } else {
                    String::new()
                }
            })
            .x_desc("t [s]")
            .label_style(("sans-serif", MIN_TEXT_PX))
            .axis_desc_style(("sans-serif", LABEL_TEXT_PX))
            .draw()
            .map_err(plot_err)?;
        for id in 0..n {
            // Row 0 at the top.
            let y = (n - 1 - id) as f64;
            for (a, b, code) in mode_runs(log, id) {
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(a, y - 0.38), (b, y + 0.38)],
                        mode_color(code).filled(),
                    )))
                    .map_err(plot_err)?;
            }
        }
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}
