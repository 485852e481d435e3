//! The summary of a batch of runs: `summary.json` (one row per run and aggregates per scenario
//! and organizer) and `summary.html` (force-based and geometric figures side by side, and all
//! object paths of a scenario over its desired path, as the paper's Fig. 6 left).

use crate::report::ReportError;
use crate::report::atomic::write_files_atomically;
use crate::report::charts::{css, plot_err};
use crate::report::html::{CSS, escape};
use plotters::prelude::*;
use runlog::metrics::{Metrics, median};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::Path;

/// Name of the JSON summary in a batch folder.
pub const SUMMARY_JSON: &str = "summary.json";
/// Name of the HTML summary in a batch folder.
pub const SUMMARY_HTML: &str = "summary.html";

/// One finished run, as the batch hands it over.
#[derive(Debug, Clone, PartialEq)]
pub struct BatchRun {
    /// Scenario name.
    pub scenario: String,
    /// Seed.
    pub seed: u64,
    /// Organizer (a name of `organization::ORGANIZERS`).
    pub organizer: String,
    /// The run's figures.
    pub metrics: Metrics,
    /// The object's centre of mass over the run `[x, y]`, m.
    pub object_path: Vec<[f64; 2]>,
    /// The scenario's desired path `[x, y]`, m (the first run of a scenario that has one is drawn).
    pub desired_path: Vec<[f64; 2]>,
    /// Why the run stopped (the log's outcome).
    pub reason: String,
    /// How the run ended (the log's outcome).
    pub end: runlog::RunEnd,
    /// Whether the scenario loses a robot (a `robot-loss` fault), so the batch tells how its
    /// runs ended ([`crate::loss_table`]).
    pub loses_robot: bool,
    /// When the first robot was lost, s (`None`: none was, e.g. lost "at push" in a team that
    /// never pushed).
    pub robot_lost_at_s: Option<f64>,
}

/// A run that could not be carried out (an error or a panic, not a failed transport).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunError {
    /// Scenario name.
    pub scenario: String,
    /// Seed.
    pub seed: u64,
    /// Organizer.
    pub organizer: String,
    /// What went wrong, with its causes.
    pub error: String,
}

/// One row of `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRow {
    /// Scenario name.
    pub scenario: String,
    /// Seed.
    pub seed: u64,
    /// Organizer.
    pub organizer: String,
    /// Success flag.
    pub success: bool,
    /// Why the run stopped.
    #[serde(default)]
    pub reason: String,
    /// How the run ended, typed (what the loss table reads).
    #[serde(default)]
    pub end: runlog::RunEnd,
    /// Simulated time at the end, s.
    #[serde(default)]
    pub end_time_s: f64,
    /// Whether the scenario loses a robot.
    #[serde(default)]
    pub loses_robot: bool,
    /// When the first robot was lost, s.
    #[serde(default)]
    pub robot_lost_at_s: Option<f64>,
    /// Path error max from the first Push on, m.
    pub path_error_max_m: f64,
    /// Path error median from the first Push on, m.
    pub path_error_median_m: f64,
    /// Completion time, s.
    pub completion_time_s: Option<f64>,
    /// Number of reorganizations.
    pub reorganizations: usize,
    /// Number of formation changes (adoptions of a different formation).
    #[serde(default)]
    pub formation_changes: usize,
    /// Number of contact losses, all robots together.
    #[serde(default)]
    pub contact_losses: usize,
    /// First time the whole team was in Push, s (end of the set-up).
    #[serde(default)]
    pub all_push_start_s: Option<f64>,
    /// Share of the time after the first all-Push with a robot out of Push, in [0, 1].
    #[serde(default)]
    pub outside_push_share: Option<f64>,
    /// Number of safety events.
    pub safety_events: usize,
    /// Largest desired force of any robot, N.
    pub max_desired_force_n: f64,
    /// Largest robot orientation-error 95th percentile, degrees.
    pub orientation_error_p95_deg: f64,
}

/// Figures over all runs of one scenario with one organizer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Aggregate {
    /// Scenario name.
    pub scenario: String,
    /// Organizer.
    pub organizer: String,
    /// Number of runs.
    pub runs: usize,
    /// Number of successful runs.
    pub successes: usize,
    /// Mean over runs of the path error max, m.
    pub path_error_max_mean_m: f64,
    /// Largest path error max of any run, m.
    pub path_error_max_max_m: f64,
    /// Mean over runs of the path error median, m.
    pub path_error_median_mean_m: f64,
    /// Largest path error median of any run, m.
    pub path_error_median_max_m: f64,
    /// Mean completion time over the runs that completed, s.
    pub completion_time_mean_s: Option<f64>,
    /// Median over runs of the path error max, m.
    #[serde(default)]
    pub path_error_max_median_m: f64,
    /// Median completion time over the runs that completed, s.
    #[serde(default)]
    pub completion_time_median_s: Option<f64>,
    /// Median over runs of the contact losses.
    #[serde(default)]
    pub contact_losses_median: f64,
    /// Median over the runs whose whole team pushed of the first all-Push time, s.
    #[serde(default)]
    pub all_push_start_median_s: Option<f64>,
    /// Median over the runs whose whole team pushed of the share outside Push after it.
    #[serde(default)]
    pub outside_push_share_median: Option<f64>,
    /// Largest share outside Push of any run.
    #[serde(default)]
    pub outside_push_share_max: Option<f64>,
}

/// `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// One row per run, in the order given.
    pub runs: Vec<RunRow>,
    /// One entry per (scenario, organizer), sorted by scenario then organizer; over the runs
    /// that were carried out.
    pub aggregates: Vec<Aggregate>,
    /// The runs that could not be carried out, in job order (absent in older summaries).
    #[serde(default)]
    pub errors: Vec<RunError>,
}

impl Summary {
    /// Tabulates the runs.
    pub fn from_runs(runs: &[BatchRun]) -> Summary {
        let rows: Vec<RunRow> = runs
            .iter()
            .map(|r| RunRow {
                scenario: r.scenario.clone(),
                seed: r.seed,
                organizer: r.organizer.clone(),
                success: r.metrics.success,
                reason: r.reason.clone(),
                end: r.end,
                end_time_s: r.metrics.end_time_s,
                loses_robot: r.loses_robot,
                robot_lost_at_s: r.robot_lost_at_s,
                path_error_max_m: r.metrics.path_error_max_m,
                path_error_median_m: r.metrics.path_error_median_m,
                completion_time_s: r.metrics.completion_time_s,
                reorganizations: r.metrics.reorganizations,
                formation_changes: r.metrics.formation_changes,
                contact_losses: r.metrics.contact_losses,
                all_push_start_s: r.metrics.all_push_start_s,
                outside_push_share: r.metrics.outside_push_share,
                safety_events: r.metrics.safety_events,
                max_desired_force_n: r
                    .metrics
                    .robots
                    .iter()
                    .map(|m| m.max_desired_force_n)
                    .fold(0.0, f64::max),
                orientation_error_p95_deg: r
                    .metrics
                    .robots
                    .iter()
                    .map(|m| m.orientation_error_p95_deg)
                    .fold(0.0, f64::max),
            })
            .collect();
        let mut groups: BTreeMap<(String, String), Vec<&RunRow>> = BTreeMap::new();
        for row in &rows {
            groups
                .entry((row.scenario.clone(), row.organizer.clone()))
                .or_default()
                .push(row);
        }
        let aggregates = groups
            .into_iter()
            .map(|((scenario, organizer), g)| {
                let n = g.len() as f64;
                let mean = |f: fn(&RunRow) -> f64| g.iter().map(|r| f(r)).sum::<f64>() / n;
                let maxof = |f: fn(&RunRow) -> f64| g.iter().map(|r| f(r)).fold(0.0, f64::max);
                let done: Vec<f64> = g.iter().filter_map(|r| r.completion_time_s).collect();
                let some_median = |v: Vec<f64>| (!v.is_empty()).then(|| median(&v));
                let maxes: Vec<f64> = g.iter().map(|r| r.path_error_max_m).collect();
                let losses: Vec<f64> = g.iter().map(|r| r.contact_losses as f64).collect();
                let setups: Vec<f64> = g.iter().filter_map(|r| r.all_push_start_s).collect();
                let shares: Vec<f64> = g.iter().filter_map(|r| r.outside_push_share).collect();
                Aggregate {
                    scenario,
                    organizer,
                    runs: g.len(),
                    successes: g.iter().filter(|r| r.success).count(),
                    path_error_max_mean_m: mean(|r| r.path_error_max_m),
                    path_error_max_max_m: maxof(|r| r.path_error_max_m),
                    path_error_median_mean_m: mean(|r| r.path_error_median_m),
                    path_error_median_max_m: maxof(|r| r.path_error_median_m),
                    completion_time_mean_s: (!done.is_empty())
                        .then(|| done.iter().sum::<f64>() / done.len() as f64),
                    path_error_max_median_m: median(&maxes),
                    completion_time_median_s: some_median(done),
                    contact_losses_median: median(&losses),
                    all_push_start_median_s: some_median(setups),
                    outside_push_share_max: shares.iter().copied().reduce(f64::max),
                    outside_push_share_median: some_median(shares),
                }
            })
            .collect();
        Summary {
            runs: rows,
            aggregates,
            errors: Vec::new(),
        }
    }
}

/// Colours of the organizers' paths in the overlay plot, by registry position.
const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// Position of an organizer in `organization::ORGANIZERS`; a name it does not hold (a log
/// from another build) comes after all of them.
/// Name of a run's folder inside the batch folder (`cli::batch::run_dir` puts it there), which
/// the summary links to.
pub fn run_folder_name(scenario: &str, organizer: &str, seed: u64) -> String {
    format!("{scenario}-{organizer}-seed{seed}")
}

fn registry_index(organizer: &str) -> usize {
    organization::registry::find(organizer).map_or(organization::ORGANIZERS.len(), |r| r.index())
}

/// Colour of an organizer's paths in the overlay plot (grey for one not registered).
fn organizer_color(organizer: &str) -> RGBColor {
    match registry_index(organizer) {
        i if i < organization::ORGANIZERS.len() => PALETTE[i % PALETTE.len()],
        _ => RGBColor(127, 127, 127),
    }
}

/// Organizers in display order: registry order (the default first), unknown names after.
fn organizer_order(a: &str) -> (usize, String) {
    (registry_index(a), a.to_string())
}

/// Writes `summary.json` and `summary.html` into `dir` (created if missing), all or nothing:
/// the runs carried out and, listed with their error, those that could not be. Returns the
/// summary.
pub fn write_batch_summary(
    dir: &Path,
    runs: &[BatchRun],
    errors: &[RunError],
) -> Result<Summary, ReportError> {
    let mut summary = Summary::from_runs(runs);
    summary.errors = errors.to_vec();
    let json = serde_json::to_string_pretty(&summary)?;
    let page = render_summary(&summary, runs)?;
    write_files_atomically(
        dir,
        &[
            (SUMMARY_JSON, json.as_bytes()),
            (SUMMARY_HTML, page.as_bytes()),
        ],
    )
    .map_err(|source| ReportError::Write {
        path: dir.to_path_buf(),
        source,
    })?;
    Ok(summary)
}

/// Renders `summary.html`.
pub fn render_summary(summary: &Summary, runs: &[BatchRun]) -> Result<String, ReportError> {
    let mut page = String::new();
    let _ = write!(
        page,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>Batch summary\
         </title><style>{CSS}</style></head><body><h1>Batch summary</h1>\n"
    );

    let mut organizers: Vec<&str> = summary
        .aggregates
        .iter()
        .map(|a| a.organizer.as_str())
        .collect();
    organizers.sort_by_key(|o| organizer_order(o));
    organizers.dedup();
    let mut scenarios: Vec<&str> = summary
        .aggregates
        .iter()
        .map(|a| a.scenario.as_str())
        .collect();
    scenarios.dedup();

    page.push_str("<section id=\"comparison\"><h2>Organizers side by side</h2><table><tr><th class=\"l\" rowspan=\"2\">scenario</th>");
    for o in &organizers {
        let _ = write!(page, "<th colspan=\"7\">{}</th>", escape(o));
    }
    page.push_str("</tr><tr>");
    for _ in &organizers {
        page.push_str(
            "<th>successes / runs</th><th>largest path error, mean over runs, cm</th>\
             <th>largest path error, worst run, cm</th>\
             <th>median path error, mean over runs, cm</th>\
             <th>median path error, worst run, cm</th><th>completion time, mean, s</th>\
             <th>runs</th>",
        );
    }
    page.push_str("</tr>\n");
    for s in &scenarios {
        let _ = write!(page, "<tr><td class=\"l\">{}</td>", escape(s));
        for o in &organizers {
            match summary
                .aggregates
                .iter()
                .find(|a| a.scenario == *s && a.organizer == *o)
            {
                Some(a) => {
                    let _ = write!(
                        page,
                        "<td class=\"{}\">{} / {}</td><td>{:.2}</td><td>{:.2}</td><td>{:.2}</td>\
                         <td>{:.2}</td><td>{}</td><td>{}</td>",
                        if a.successes == a.runs { "ok" } else { "fail" },
                        a.successes,
                        a.runs,
                        100.0 * a.path_error_max_mean_m,
                        100.0 * a.path_error_max_max_m,
                        100.0 * a.path_error_median_mean_m,
                        100.0 * a.path_error_median_max_m,
                        a.completion_time_mean_s
                            .map_or_else(|| "—".to_string(), |t| format!("{t:.1}")),
                        a.runs
                    );
                }
                None => page.push_str("<td colspan=\"7\">not run</td>"),
            }
        }
        page.push_str("</tr>\n");
    }
    page.push_str("</table></section>\n");

    if !summary.errors.is_empty() {
        page.push_str(
            "<section id=\"errors\"><h2>Runs that could not be carried out</h2><table><tr>\
             <th class=\"l\">scenario</th><th>seed</th><th class=\"l\">organizer</th>\
             <th class=\"l\">error</th></tr>\n",
        );
        for e in &summary.errors {
            let _ = writeln!(
                page,
                "<tr><td class=\"l\">{}</td><td>{}</td><td class=\"l\">{}</td>\
                 <td class=\"l fail\">ERROR: {}</td></tr>",
                escape(&e.scenario),
                e.seed,
                escape(&e.organizer),
                escape(&e.error)
            );
        }
        page.push_str("</table></section>\n");
    }

    page.push_str("<section id=\"paths\"><h2>Object paths</h2><p>Desired path dashed black; each run's path at reduced opacity, coloured by organizer: ");
    for o in &organizers {
        let _ = write!(
            page,
            "<span style=\"color:{}\">■ {}</span> ",
            css(organizer_color(o)),
            escape(o)
        );
    }
    page.push_str("</p><div class=\"grid\">\n");
    for s in &scenarios {
        let of: Vec<&BatchRun> = runs.iter().filter(|r| r.scenario == *s).collect();
        let _ = writeln!(page, "<div>{}</div>", overlay_svg(s, &of)?);
    }
    page.push_str("</div></section>\n");

    page.push_str(
        "<section id=\"runs\"><h2>Runs</h2><table><tr><th class=\"l\">scenario</th><th>seed</th>\
         <th class=\"l\">organizer</th><th class=\"l\">report</th><th>success</th>\
         <th>largest path error, cm</th><th>median path error, cm</th><th>completion time, s</th>\
         <th>formation adoptions</th>\
         <th>formation changes</th><th>contact losses</th><th>all in Push at, s</th>\
         <th>outside Push after, %</th><th>safety events</th><th>largest desired force, N</th><th>orientation error p95, worst robot, °</th></tr>\n",
    );
    for r in &summary.runs {
        let _ = writeln!(
            page,
            "<tr><td class=\"l\">{}</td><td>{}</td><td class=\"l\">{}</td>\
             <td class=\"l\"><a href=\"{}/report.html\">report</a></td><td class=\"{}\">{}</td>\
             <td>{:.2}</td><td>{:.2}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>\
             <td>{}</td><td>{}</td><td>{:.2}</td><td>{:.3}</td></tr>",
            escape(&r.scenario),
            r.seed,
            escape(&r.organizer),
            escape(&run_folder_name(&r.scenario, &r.organizer, r.seed)),
            if r.success { "ok" } else { "fail" },
            if r.success { "yes" } else { "no" },
            100.0 * r.path_error_max_m,
            100.0 * r.path_error_median_m,
            r.completion_time_s
                .map_or_else(|| "—".to_string(), |t| format!("{t:.1}")),
            r.reorganizations,
            r.formation_changes,
            r.contact_losses,
            r.all_push_start_s
                .map_or_else(|| "—".to_string(), |t| format!("{t:.1}")),
            r.outside_push_share
                .map_or_else(|| "—".to_string(), |s| format!("{:.0}", 100.0 * s)),
            r.safety_events,
            r.max_desired_force_n,
            r.orientation_error_p95_deg,
        );
    }
    page.push_str("</table></section></body></html>\n");
    Ok(page)
}

/// All object paths of one scenario over its desired path, equal axis scales.
fn overlay_svg(scenario: &str, runs: &[&BatchRun]) -> Result<String, ReportError> {
    let desired: Vec<(f64, f64)> = runs
        .iter()
        .find(|r| !r.desired_path.is_empty())
        .map(|r| r.desired_path.iter().map(|p| (p[0], p[1])).collect())
        .unwrap_or_default();
    let mut b = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    let all = desired.iter().copied().chain(
        runs.iter()
            .flat_map(|r| r.object_path.iter().map(|p| (p[0], p[1]))),
    );
    for (x, y) in all.filter(|(x, y)| x.is_finite() && y.is_finite()) {
        b = [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)];
    }
    if !b[0].is_finite() {
        b = [0.0, 0.0, 1.0, 1.0];
    }
    // Equal scales: widen the shorter side around its centre.
    let pad = 0.05 * (b[2] - b[0]).max(b[3] - b[1]).max(0.1);
    let side = (b[2] - b[0]).max(b[3] - b[1]) + 2.0 * pad;
    let (cx, cy) = (0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3]));
    let (x0, x1, y0, y1) = (
        cx - side / 2.0,
        cx + side / 2.0,
        cy - side / 2.0,
        cy + side / 2.0,
    );

    let mut svg = String::new();
    {
        // A square plotting area (440 px: width − 2·margin − y labels; height − 2·margin −
        // x labels − caption) keeps the two axes' pixel scales equal.
        let root = SVGBackend::with_string(&mut svg, (520, 526)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                scenario,
                ("sans-serif", crate::report::charts::CAPTION_TEXT_PX),
            )
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_desc("x [m]")
            .y_desc("y [m]")
            .label_style(("sans-serif", crate::report::charts::MIN_TEXT_PX))
            .axis_desc_style(("sans-serif", crate::report::charts::LABEL_TEXT_PX))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(plot_err)?;
        for r in runs {
            let c = organizer_color(&r.organizer);
            chart
                .draw_series(LineSeries::new(
                    r.object_path.iter().map(|p| (p[0], p[1])),
                    c.mix(0.35).stroke_width(2),
                ))
                .map_err(plot_err)?;
        }
        chart
            .draw_series(DashedLineSeries::new(desired, 8, 5, BLACK.stroke_width(1)))
            .map_err(plot_err)?;
        root.present().map_err(plot_err)?;
    }
    Ok(svg)
}
