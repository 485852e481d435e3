//! `cotransport run [SCENARIO] [--seed N] [--organizer NAME] [--out DIR]`: one
//! simulated transport, with a progress bar, the metrics printed, and `metrics.json`,
//! `log.json` and `report.html` written to the output folder.

use crate::report::write_run_outputs;
use crate::sim_run::{RunOptions, simulate_watched};
use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};
use runlog::live::{LiveOptions, LiveView};
use runlog::metrics::Metrics;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Default sampling period of the run log, s (the paper's motion capture ran at 50 Hz).
pub const SAMPLE_PERIOD: f64 = 0.02;

/// Runs one scenario and writes its outputs; returns the metrics.
pub fn run(
    arg: &str,
    seed: Option<u64>,
    organizer: &'static organization::Registration,
    out: Option<PathBuf>,
    quiet: bool,
) -> Result<Metrics> {
    run_with(arg, seed, organizer, out, quiet, None)
}

/// [`run`], and with `live` the run at real-time pace, its channels served to Foxglove while
/// it goes on (`runlog::live`; the address is printed on stderr as `live view: ws://…`).
pub fn run_with(
    arg: &str,
    seed: Option<u64>,
    organizer: &'static organization::Registration,
    out: Option<PathBuf>,
    quiet: bool,
    live: Option<LiveOptions>,
) -> Result<Metrics> {
    let s = super::load_scenario(arg)?;
    let seed = seed.unwrap_or(s.seed);
    let out = out.unwrap_or_else(|| {
        Path::new("out").join(format!("{}-{}-seed{seed}", s.name, organizer.name()))
    });
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::new(1000);
        b.set_style(
            ProgressStyle::with_template("{prefix} [{bar:40}] {percent:>3}% of the path  {msg}")
                .expect("the template is a literal")
                .progress_chars("=> "),
        );
        b.set_prefix(format!("{} ({}, seed {seed})", s.name, organizer.name()));
        b
    };
    let opts = RunOptions {
        seed,
        organizer,
        sample_period: SAMPLE_PERIOD,
    };
    let mut view: Option<(LiveView, Instant)> = None;
    let log = simulate_watched(
        &s,
        &opts,
        &mut |t, p| {
            bar.set_position((p * 1000.0) as u64);
            bar.set_message(format!("t = {t:.0} s"));
        },
        crate::interrupt::stop_flag(),
        &mut |log, t| {
            let Some(o) = live else { return Ok(()) };
            let (v, start) = match &mut view {
                Some(v) => v,
                None => {
                    let v = LiveView::start(&log.header, o)?;
                    bar.suspend(|| {
                        eprintln!(
                            "live view: ws://{} (Foxglove: Open connection; docs/foxglove.md)",
                            v.address()
                        )
                    });
                    view.insert((v, Instant::now() - Duration::from_secs_f64(t)))
                }
            };
            v.publish(log)?;
            // Real-time pace: simulated time t is due t after the start.
            let due = *start + Duration::from_secs_f64(t);
            if let Some(wait) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
            Ok(())
        },
    )?;
    bar.finish_and_clear();
    if let Some((v, _)) = &mut view {
        v.finish(&log)?;
    }
    let metrics = write_run_outputs(&out, &log)?;
    if !quiet {
        print_metrics(
            &s.name,
            &metrics,
            &log.outcome.reason,
            log.outcome.wall_time,
            log.outcome.end_time,
        );
        println!(
            "wrote {}/{{metrics.json, log.json, report.html, run.mcap}}",
            out.display()
        );
    }
    // The outcome went out before the outputs were written; the server stops once its clients
    // have left, or after the linger (stopping drops what it had not yet written).
    if let Some((v, _)) = view
        && let Some(w) = v.close(runlog::live::LINGER).warning()
    {
        eprintln!("warning: {w}");
    }
    if log.outcome.reason == crate::interrupt::INTERRUPTED {
        return Err(super::Interrupted {
            what: format!(
                "the run up to t = {:.1} s is in {}",
                log.outcome.end_time,
                out.display()
            ),
        }
        .into());
    }
    Ok(metrics)
}

/// Prints the metrics as a short table.
pub fn print_metrics(name: &str, m: &Metrics, reason: &str, wall: f64, simulated: f64) {
    println!(
        "{name}: {} ({reason}); path error max {:.1} cm, median {:.1} cm; completion {}; {} reorganizations, {} safety events",
        if m.success { "success" } else { "FAILURE" },
        m.path_error_max_m * 100.0,
        m.path_error_median_m * 100.0,
        m.completion_time_s
            .map_or("-".to_string(), |t| format!("{t:.1} s")),
        m.reorganizations,
        m.safety_events,
    );
    for r in &m.robots {
        println!(
            "  robot {}: force RMS {:.2} N, orientation error p95 {:.2}° max {:.2}°, max desired force {:.2} N, push time {:.1} s",
            r.id,
            r.force_rms_n,
            r.orientation_error_p95_deg,
            r.orientation_error_max_deg,
            r.max_desired_force_n,
            r.push_time_s
        );
    }
    println!(
        "  simulated {simulated:.0} s in {wall:.1} s wall time ({:.0}× real time)",
        simulated / wall.max(1e-9)
    );
}
