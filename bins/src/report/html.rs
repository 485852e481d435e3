//! The self-contained `report.html` of one run: header and metrics, Fig. 4-like snapshots, path
//! error (Fig. 5) and the object's heading error beside it, a mode timeline per robot, per-robot
//! forces (Fig. 6 right), an animation and the event list in words. The time charts mark
//! formation adoptions, contact losses and standstills. Everything is
//! inline (SVG, CSS, JS, JSON); the page loads nothing from anywhere.

use super::ReportError;
use super::animation::{PLAYER_JS, animation_data};
use super::charts::{
    ChartSpec, Marker, Series, css, decimate_min_max, line_chart, markers, robot_color,
};
use super::modes::{mode_color, mode_timeline_svg, modes_used};
use super::snapshot::{snapshot_indices, snapshot_svg};
use plotters::style::RGBColor;
use runlog::RunLog;
use runlog::metrics::{
    Metrics, centred_moving_average, moving_average_window, object_heading_errors,
};
use std::fmt::Write;

/// Number of still images (the paper's Fig. 4 shows four to six per run).
pub const SNAPSHOTS: usize = 6;

/// Most points per curve in the static plots (min/max thinning keeps the spikes).
const MAX_PLOT_POINTS: usize = 2000;

/// Escapes text for HTML element content and attribute values.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// JSON that can sit inside `<script type="application/json">`: `<` only occurs inside JSON
/// strings, where `\u003c` means the same, so `</script>` in a text cannot end the element.
pub fn json_for_script<T: serde::Serialize>(value: &T) -> Result<String, ReportError> {
    Ok(serde_json::to_string(value)?.replace('<', "\\u003c"))
}

/// Page style shared by the run report and the batch summary.
pub const CSS: &str = "body{font-family:sans-serif;margin:1.5em;max-width:1250px;color:#222}\
table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ccc;padding:3px 8px;\
text-align:right}th{background:#f0f0f0}td.l,th.l{text-align:left}.ok{color:#080;font-weight:bold}\
.fail{color:#b00;font-weight:bold}.grid{display:flex;flex-wrap:wrap;gap:8px}\
.grid>div{border:1px solid #ddd}section{margin-bottom:2em}canvas{border:1px solid #ccc}\
.legend span{display:inline-block;width:14px;height:14px;margin:0 4px 0 12px;vertical-align:middle}\
.pair{display:flex;flex-wrap:wrap;gap:8px}";

fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "—".to_string(), |x| format!("{x:.digits$}"))
}

/// Renders the report page of a run whose metrics are already computed.
pub fn render_report(log: &RunLog, metrics: &Metrics) -> Result<String, ReportError> {
    let h = &log.header;
    let mut page = String::new();
    let title = format!("{} — seed {} — {}", h.scenario, h.seed, h.organizer);
    let outcome = if log.outcome.success {
        "<span class=\"ok\">success</span>"
    } else {
        "<span class=\"fail\">failure</span>"
    };
    // Writing into a String cannot fail; the `let _` below are for `fmt::Result` only.
    let _ = write!(
        page,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title>\
         <style>{CSS}</style></head><body>\n",
        escape(&title)
    );
    let _ = write!(
        page,
        "<section id=\"summary\"><h1>{}</h1><table>\
         <tr><th class=\"l\">scenario</th><td class=\"l\">{}</td></tr>\
         <tr><th class=\"l\">seed</th><td class=\"l\">{}</td></tr>\
         <tr><th class=\"l\">organizer</th><td class=\"l\">{}</td></tr>\
         <tr><th class=\"l\">outcome</th><td class=\"l\">{} ({})</td></tr>\
         <tr><th class=\"l\">robots</th><td class=\"l\">{}</td></tr>\
         <tr><th class=\"l\">simulated / wall time</th><td class=\"l\">{:.2} s / {:.2} s</td></tr>\
         </table></section>",
        escape(&title),
        escape(&h.scenario),
        h.seed,
        escape(&h.organizer),
        outcome,
        escape(&log.outcome.reason),
        h.robots,
        log.outcome.end_time,
        log.outcome.wall_time,
    );
    provenance_section(&mut page, log);
    metrics_section(&mut page, metrics);
    snapshots_section(&mut page, log)?;
    let marks = markers(log);
    path_error_section(&mut page, log, metrics, &marks)?;
    modes_section(&mut page, log)?;
    load_section(&mut page, log, &marks)?;
    forces_section(&mut page, log, &marks)?;
    animation_section(&mut page, log)?;
    events_section(&mut page, log);
    page.push_str("</body></html>\n");
    Ok(page)
}

/// For a log without the simulator's truth (a hardware run): which figures come from the
/// tracking stream, and what the record lacks.
fn provenance_section(page: &mut String, log: &RunLog) {
    let Some(p) = &log.header.provenance else {
        return;
    };
    let _ = write!(
        page,
        "<section id=\"provenance\"><h2>Where the figures come from</h2>\
         <p class=\"fail\">No simulator's truth: every pose — the object's and the robots' in \
         the snapshots, the animation and the trajectories, the path error and its maxima and \
         medians, the completion at the path's end — is from <b>{}</b>, the motion capture as \
         the robots saw it. Modes, forces, wrenches and events are the robots' own statuses.</p>\
         <p>The recording lacks:</p><ul>",
        escape(&p.poses_from)
    );
    for l in &p.lacks {
        let _ = write!(page, "<li>{}</li>", escape(l));
    }
    page.push_str("</ul></section>");
}

fn metrics_section(page: &mut String, m: &Metrics) {
    let _ = write!(
        page,
        "<section id=\"metrics\"><h2>Metrics</h2><table>\
         <tr><th class=\"l\">path error max (from first Push)</th><td>{:.2} cm</td></tr>\
         <tr><th class=\"l\">path error median (from first Push)</th><td>{:.2} cm</td></tr>\
         <tr><th class=\"l\">path error max / median (all samples)</th><td>{:.2} / {:.2} cm</td></tr>\
         <tr><th class=\"l\">first Push at</th><td>{} s</td></tr>\
         <tr><th class=\"l\">success</th><td>{}</td></tr>\
         <tr><th class=\"l\">completion time</th><td>{} s</td></tr>\
         <tr><th class=\"l\">reorganizations</th><td>{}</td></tr>\
         <tr><th class=\"l\">safety events</th><td>{}</td></tr></table>",
        100.0 * m.path_error_max_m,
        100.0 * m.path_error_median_m,
        100.0 * m.path_error_max_all_m,
        100.0 * m.path_error_median_all_m,
        fmt_opt(m.push_start_s, 2),
        m.success,
        fmt_opt(m.completion_time_s, 2),
        m.reorganizations,
        m.safety_events,
    );
    page.push_str(
        "<table><tr><th>robot</th><th>force RMS (250 ms avg − desired), N</th>\
         <th>orientation error p95, °</th><th>orientation error max, °</th>\
         <th>lateral error p95, cm</th><th>max desired force, N</th>\
         <th>max measured force, N</th><th>time in Push, s</th></tr>\n",
    );
    for r in &m.robots {
        let _ = writeln!(
            page,
            "<tr><td>{}</td><td>{:.3}</td><td>{:.3}</td><td>{:.3}</td><td>{:.2}</td>\
             <td>{:.2}</td><td>{:.2}</td><td>{:.1}</td></tr>",
            r.id,
            r.force_rms_n,
            r.orientation_error_p95_deg,
            r.orientation_error_max_deg,
            100.0 * r.lateral_error_p95_m,
            r.max_desired_force_n,
            r.max_measured_force_n,
            r.push_time_s,
        );
    }
    page.push_str("</table></section>\n");
}

fn snapshots_section(page: &mut String, log: &RunLog) -> Result<(), ReportError> {
    page.push_str(
        "<section id=\"snapshots\"><h2>Snapshots</h2><p>Object outline, robots as discs \
         (sensor white, measured force red, full bar = f̄), desired path dashed, path covered \
         so far orange.</p><div class=\"grid\">\n",
    );
    for i in snapshot_indices(log.samples.len(), SNAPSHOTS) {
        let _ = writeln!(page, "<div>{}</div>", snapshot_svg(log, i, 390)?);
    }
    page.push_str("</div></section>\n");
    Ok(())
}

fn path_error_section(
    page: &mut String,
    log: &RunLog,
    m: &Metrics,
    marks: &[Marker],
) -> Result<(), ReportError> {
    let points: Vec<(f64, f64)> = log
        .samples
        .iter()
        .map(|s| (s.t, 100.0 * s.path_error))
        .collect();
    let mut series = vec![Series {
        label: "path error".into(),
        points: decimate_min_max(&points, MAX_PLOT_POINTS),
        color: RGBColor(31, 119, 180),
        opacity: 1.0,
        width: 1,
        dashed: false,
    }];
    let (t0, t1) = (
        log.samples.first().map_or(0.0, |s| s.t),
        log.samples.last().map_or(0.0, |s| s.t),
    );
    series.push(Series {
        label: format!(
            "median from first Push {:.2} cm",
            100.0 * m.path_error_median_m
        ),
        points: vec![
            (m.push_start_s.unwrap_or(t0), 100.0 * m.path_error_median_m),
            (t1, 100.0 * m.path_error_median_m),
        ],
        color: RGBColor(0, 0, 0),
        opacity: 0.7,
        width: 1,
        dashed: true,
    });
    let svg = line_chart(
        &ChartSpec {
            title: "Path error (distance of the centre of mass to the path)",
            x_label: "t [s]",
            y_label: "path error [cm]",
            size: (610, 340),
            markers: marks,
        },
        &series,
    )?;
    let heading: Vec<(f64, f64)> = log
        .samples
        .iter()
        .zip(object_heading_errors(log))
        .map(|(s, e)| (s.t, e.to_degrees()))
        .collect();
    let heading_svg = line_chart(
        &ChartSpec {
            title: "Heading error (object against the path there)",
            x_label: "t [s]",
            y_label: "heading error [°]",
            size: (610, 340),
            markers: marks,
        },
        &[Series {
            label: "heading error".into(),
            points: decimate_min_max(&heading, MAX_PLOT_POINTS),
            color: RGBColor(148, 103, 189),
            opacity: 1.0,
            width: 1,
            dashed: false,
        }],
    )?;
    let _ = writeln!(
        page,
        "<section id=\"path-error\"><h2>Path and heading error</h2><div class=\"pair\">\
         <div id=\"path-error-chart\">{svg}</div><div id=\"heading-error-chart\">{heading_svg}</div>\
         </div></section>"
    );
    Ok(())
}

/// What the robots believed the object needs to slide (robot 0's logic, or the first live
/// robot's: the replicas agree), with one standard deviation, beside the simulator's truth when
/// the log has it. Nothing when the run recorded no estimate (an LCM recording).
fn load_section(page: &mut String, log: &RunLog, marks: &[Marker]) -> Result<(), ReportError> {
    let estimates: Vec<(f64, [f64; 3])> = log
        .samples
        .iter()
        .filter_map(|s| s.load_estimate.map(|e| (s.t, e)))
        .filter(|(_, e)| e.iter().all(|v| v.is_finite()))
        .collect();
    if estimates.is_empty() {
        return Ok(());
    }
    let line = |label: String, points: Vec<(f64, f64)>, color, opacity, dashed| Series {
        label,
        points: decimate_min_max(&points, MAX_PLOT_POINTS),
        color,
        opacity,
        width: 1,
        dashed,
    };
    // A standard deviation above a few newtons means "nothing known yet": drawn capped.
    let cap = |f: f64, sd: f64| (f + sd.min(5.0), (f - sd.min(5.0)).max(0.0));
    let mut series = vec![
        line(
            "estimated sliding force F̂".into(),
            estimates.iter().map(|(t, e)| (*t, e[0])).collect(),
            RGBColor(214, 39, 40),
            1.0,
            false,
        ),
        line(
            "F̂ + σ".into(),
            estimates
                .iter()
                .map(|(t, e)| (*t, cap(e[0], e[2]).0))
                .collect(),
            RGBColor(214, 39, 40),
            0.35,
            true,
        ),
        line(
            "F̂ − σ".into(),
            estimates
                .iter()
                .map(|(t, e)| (*t, cap(e[0], e[2]).1))
                .collect(),
            RGBColor(214, 39, 40),
            0.35,
            true,
        ),
    ];
    if let Some(truth) = log.header.object_friction_force.filter(|f| f.is_finite()) {
        let (t0, t1) = (estimates[0].0, estimates[estimates.len() - 1].0);
        series.push(line(
            format!("true μ m g {truth:.2} N (not told)"),
            vec![(t0, truth), (t1, truth)],
            RGBColor(0, 0, 0),
            0.8,
            true,
        ));
    }
    let svg = line_chart(
        &ChartSpec {
            title: "The object's load as the robots identify it",
            x_label: "t [s]",
            y_label: "sliding force [N]",
            size: (1230, 300),
            markers: marks,
        },
        &series,
    )?;
    let _ = writeln!(
        page,
        "<section id=\"load\"><h2>Identified load</h2><div id=\"load-chart\">{svg}</div></section>"
    );
    Ok(())
}

fn modes_section(page: &mut String, log: &RunLog) -> Result<(), ReportError> {
    let svg = mode_timeline_svg(log, 1230)?;
    let mut legend = String::new();
    for mode in modes_used(log) {
        let _ = write!(
            legend,
            "<span style=\"background:{}\"></span>{}",
            css(mode_color(mode)),
            mode.name()
        );
    }
    let _ = writeln!(
        page,
        "<section id=\"modes\"><h2>Modes</h2><p class=\"legend\">{legend}</p>{svg}</section>"
    );
    Ok(())
}

fn forces_section(page: &mut String, log: &RunLog, marks: &[Marker]) -> Result<(), ReportError> {
    let h = &log.header;
    let window = moving_average_window(h.sample_period);
    page.push_str(
        "<section id=\"forces\"><h2>Forces</h2><p>Desired force red, measured force in the \
         robot's colour, its centred 250 ms moving average black, f̄ dashed.</p>\n",
    );
    let (t0, t1) = (
        log.samples.first().map_or(0.0, |s| s.t),
        log.samples.last().map_or(0.0, |s| s.t),
    );
    for id in 0..h.robots {
        let t: Vec<f64> = log.samples.iter().map(|s| s.t).collect();
        let meas: Vec<f64> = log.samples.iter().map(|s| s.robots[id].f_meas).collect();
        let avg = centred_moving_average(&meas, window);
        let zip = |v: &[f64]| -> Vec<(f64, f64)> {
            decimate_min_max(
                &t.iter().copied().zip(v.iter().copied()).collect::<Vec<_>>(),
                MAX_PLOT_POINTS,
            )
        };
        let des: Vec<f64> = log.samples.iter().map(|s| s.robots[id].f_des).collect();
        let series = [
            Series {
                label: "measured".into(),
                points: zip(&meas),
                color: robot_color(id),
                opacity: 0.6,
                width: 1,
                dashed: false,
            },
            Series {
                label: "desired".into(),
                points: zip(&des),
                color: RGBColor(230, 0, 0),
                opacity: 1.0,
                width: 2,
                dashed: false,
            },
            Series {
                label: "250 ms average".into(),
                points: zip(&avg),
                color: RGBColor(0, 0, 0),
                opacity: 1.0,
                width: 1,
                dashed: false,
            },
            Series {
                label: "f̄".into(),
                points: vec![(t0, h.max_force), (t1, h.max_force)],
                color: RGBColor(120, 120, 120),
                opacity: 1.0,
                width: 1,
                dashed: true,
            },
        ];
        let title = format!("Robot {id}");
        let svg = line_chart(
            &ChartSpec {
                title: &title,
                x_label: "t [s]",
                y_label: "force [N]",
                size: (1230, 280),
                markers: marks,
            },
            &series,
        )?;
        let _ = writeln!(page, "<div class=\"robot-force\">{svg}</div>");
    }
    page.push_str("</section>\n");
    Ok(())
}

fn animation_section(page: &mut String, log: &RunLog) -> Result<(), ReportError> {
    let data = json_for_script(&animation_data(log))?;
    let _ = write!(
        page,
        "<section id=\"animation\"><h2>Animation</h2><div><button id=\"play\">play</button> \
         <input id=\"slider\" type=\"range\" min=\"0\" max=\"0\" value=\"0\" style=\"width:60%\"> \
         speed <select id=\"speed\"><option value=\"1\">1×</option><option value=\"2\">2×</option>\
         <option value=\"5\" selected>5×</option><option value=\"10\">10×</option></select> \
         <span id=\"clock\"></span></div><canvas id=\"anim\" width=\"1100\" height=\"600\"></canvas>\
         \n<script type=\"application/json\" id=\"run-data\">{data}</script>\n\
         <script>{PLAYER_JS}</script></section>\n"
    );
    Ok(())
}

fn events_section(page: &mut String, log: &RunLog) {
    const MAX_EVENTS: usize = 1000;
    let _ = write!(
        page,
        "<section id=\"events\"><h2>Events</h2><p>{} events{}.</p><table>\
         <tr><th>time, s</th><th class=\"l\">who</th><th class=\"l\">what</th>\
         <th class=\"l\">details</th></tr>",
        log.events.len(),
        if log.events.len() > MAX_EVENTS {
            format!(", the first {MAX_EVENTS} shown")
        } else {
            String::new()
        }
    );
    for e in log.events.iter().take(MAX_EVENTS) {
        let _ = writeln!(
            page,
            "<tr><td>{:.2}</td><td>{}</td><td class=\"l\">{}</td><td class=\"l\">{}</td></tr>",
            e.t,
            e.robot
                .map_or_else(|| "the team".to_string(), |r| format!("robot {r}")),
            escape(e.kind.words()),
            escape(&e.kind.to_string())
        );
    }
    page.push_str("</table></section>\n");
}
