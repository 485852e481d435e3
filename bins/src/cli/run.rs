//! `cotransport run [SCENARIO] [--seed N] [--organizer NAME] [--out DIR]`: one
//! simulated transport, with a progress bar, the metrics printed, and `metrics.json`,
//! `log.json` and `report.html` written to the output folder.

pub use crate::report::SAMPLE_PERIOD;
pub use crate::report::summary::print_metrics;
use crate::report::write_run_outputs;
use crate::sim_run::{RunOptions, simulate_watched};
use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};
use runlog::live::{LiveOptions, LiveView};
use runlog::metrics::Metrics;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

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
        &mut |rec, t| {
            let Some(o) = live else { return Ok(()) };
            let (v, start) = match &mut view {
                Some(v) => v,
                None => {
                    let v = LiveView::start(rec.header(), o)?;
                    bar.suspend(|| {
                        eprintln!(
                            "live view: ws://{} (Foxglove: Open connection; docs/foxglove.md)",
                            v.address()
                        )
                    });
                    view.insert((v, Instant::now() - Duration::from_secs_f64(t)))
                }
            };
            v.publish_new(rec.samples(), rec.events())?;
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
    if log.outcome.end == runlog::RunEnd::Interrupted {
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
