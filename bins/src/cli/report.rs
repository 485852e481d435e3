//! `cotransport report LOG [--out DIR]`: `metrics.json` and `report.html` rebuilt from a
//! recorded run, without simulating again. LOG is a `log.json` written by `run` or `batch`, or the
//! run folder holding one; DIR defaults to the log's folder.
//!
//! LOG may also be an LCM event log (`run.lcmlog` of `launch`, or one `lcm-logger` recorded):
//! the run log is rebuilt from its messages first ([`runlog::recording`]).

pub use crate::report::rebuild;
use crate::report::{LOG_FILE, read_run_log};
use anyhow::{Context, Result};
use runlog::metrics::Metrics;
use std::path::{Path, PathBuf};

/// The log file a LOG argument names: the file itself, or `log.json` inside a folder.
pub fn log_path(arg: &Path) -> PathBuf {
    if arg.is_dir() {
        arg.join(LOG_FILE)
    } else {
        arg.to_path_buf()
    }
}

/// Runs `cotransport report`; returns the metrics. Prints them unless `quiet`. An LCM event
/// log (told by its sync word) is turned into a run log first ([`runlog::recording`]), its
/// events verified with the run key if one is given (`key_file`, else the file named by
/// `COTRANSPORT_KEY_FILE`); what was wrong with it is printed as warnings (even when `quiet`).
pub fn report(
    arg: &Path,
    out: Option<PathBuf>,
    key_file: Option<&Path>,
    quiet: bool,
) -> Result<Metrics> {
    report_with(
        arg,
        out,
        &RecordingOptions {
            key_file,
            ..RecordingOptions::default()
        },
        quiet,
    )
}

/// How an LCM recording is read: its key or keystore, and for a recording without a run
/// header (a hardware run) the scenario the team ran and the run's id.
#[derive(Debug, Clone, Copy, Default)]
pub struct RecordingOptions<'a> {
    /// The run key file (else the file named by COTRANSPORT_KEY_FILE).
    pub key_file: Option<&'a Path>,
    /// A keystore (or roster file) the recording's roster must be.
    pub keys: Option<&'a Path>,
    /// The scenario file or built-in name the team ran: the run's description when the
    /// recording has no run header.
    pub scenario: Option<&'a str>,
    /// The run's id, to verify a signed recording without a run header with `keys`.
    pub run_id: Option<comms::signed::RunId>,
}

/// [`report`] with a keystore (or roster file) `keys` that a signed recording's roster must
/// be (every event's signature is checked against the roster, and what failed is printed per
/// sender), and for a recording without a run header the scenario the team ran
/// ([`runlog::hardware`]: samples from the tracking stream).
pub fn report_with(
    arg: &Path,
    out: Option<PathBuf>,
    rec: &RecordingOptions<'_>,
    quiet: bool,
) -> Result<Metrics> {
    let path = log_path(arg);
    let (log, original) = if runlog::recording::is_event_log(&path) {
        let key = comms::auth::RunKey::from_option_or_env(rec.key_file)?.map(|(k, _)| k);
        let roster = rec.keys.map(comms::roster::Roster::load).transpose()?;
        let launcher_key = match (rec.keys, &roster) {
            (Some(dir), Some(r)) => launcher_key(dir, r)?,
            _ => None,
        };
        let without_header = match rec.scenario {
            Some(arg) => Some(
                runlog::hardware::header_from_scenario(&super::load_scenario(arg)?)
                    .with_context(|| format!("the run's description from the scenario {arg}"))?,
            ),
            None => None,
        };
        let rebuilt = runlog::recording::read_recording(
            &path,
            runlog::recording::RebuildOptions {
                key: key.as_ref(),
                run_id: None,
                roster: roster.as_ref(),
                without_header: without_header.as_ref(),
                run: rec.run_id,
                launcher_key: launcher_key.as_ref(),
            },
        )?;
        for w in &rebuilt.warnings {
            eprintln!("warning: {w}");
        }
        if let Some(note) = &rebuilt.auth_note {
            eprintln!("{note}");
        }
        // The rebuilt log is held to the rules of a log.json (a forged packet may carry any
        // mode code or progress).
        rebuilt
            .log
            .validate()
            .map_err(|source| crate::report::ReportError::Invalid {
                path: path.clone(),
                source,
            })?;
        (rebuilt.log, None)
    } else {
        let log = read_run_log(&path)?;
        let original = std::fs::read(&path)
            .with_context(|| format!("cannot read the run log {}", path.display()))?;
        (log, Some(original))
    };
    let out = out.unwrap_or_else(|| match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    });
    let metrics = rebuild(&out, &log, original.as_deref())?;
    if !quiet {
        super::run::print_metrics(
            &log.header.scenario,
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
    Ok(metrics)
}

/// The launcher's private key in keystore `dir`, if it holds one (a pair-MAC recording is
/// verified with it): checked like every private key (its permissions, its match with the
/// roster).
fn launcher_key(
    dir: &Path,
    roster: &comms::roster::Roster,
) -> Result<Option<comms::roster::SigningKey>> {
    let name = runtime::channels::LAUNCHER_PARTICIPANT;
    if !dir.is_dir() || !comms::roster::key_path(dir, name).exists() {
        return Ok(None);
    }
    Ok(Some(comms::roster::load_private(dir, roster, name)?))
}
