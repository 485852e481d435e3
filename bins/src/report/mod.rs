//! The outputs of one run — `metrics.json`, `log.json`, a self-contained `report.html` and the
//! MCAP recording `run.mcap` (`runlog::mcap_recording`) — written all or nothing, and the log read back for `cotransport report LOG`.

pub mod animation;
pub mod atomic;
pub mod charts;
pub mod html;
pub mod modes;
pub mod snapshot;
pub mod summary;

use runlog::metrics::{Metrics, MetricsError};
use runlog::{RUNLOG_VERSION, RunLog};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Name of the metrics file in a run folder.
pub const METRICS_FILE: &str = "metrics.json";
/// Name of the time-series log in a run folder.
pub const LOG_FILE: &str = "log.json";
/// Name of the HTML report in a run folder.
pub const REPORT_FILE: &str = "report.html";
/// Name of the MCAP recording (for Foxglove) in a run folder.
pub const MCAP_FILE: &str = runlog::mcap_recording::MCAP_FILE;

/// Default sampling period of the run log, s (the paper's motion capture ran at 50 Hz).
pub const SAMPLE_PERIOD: f64 = 0.02;

/// What went wrong while writing or reading run outputs.
#[derive(Debug, Error)]
pub enum ReportError {
    /// The log's figures could not be computed.
    #[error("cannot compute metrics: {0}")]
    Metrics(#[from] MetricsError),
    /// Serializing to JSON failed.
    #[error("cannot serialize to JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// The MCAP recording could not be built.
    #[error(transparent)]
    Mcap(#[from] runlog::mcap_recording::McapWriteError),
    /// A plot could not be drawn.
    #[error("cannot draw a plot: {0}")]
    Plot(String),
    /// Writing the run folder failed; nothing was left behind in it.
    #[error("cannot write the outputs into {}: {source}", path.display())]
    Write {
        /// The folder.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// Reading a log file failed.
    #[error("cannot read the run log {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A log file is not a valid run log.
    #[error("{} is not a valid run log: {source}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// Why.
        source: serde_json::Error,
    },
    /// A log file parses but its content is out of range or out of order.
    #[error("{} is not a usable run log: {source}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        source: runlog::LogError,
    },
    /// A log file has a format version this program does not read.
    #[error("{} has run-log version {found}, this program reads version {expected}", path.display())]
    Version {
        /// The file.
        path: PathBuf,
        /// Version in the file.
        found: u32,
        /// Version this program reads.
        expected: u32,
    },
}

/// Computes the metrics of `log` and writes `metrics.json` (pretty), `log.json` (the whole
/// [`RunLog`], compact), `report.html` and `run.mcap` into `dir` (created if missing), all or nothing: on
/// error the folder is as it was before. Returns the metrics.
pub fn write_run_outputs(dir: &Path, log: &RunLog) -> Result<Metrics, ReportError> {
    let metrics = Metrics::from_log(log)?;
    let metrics_json = serde_json::to_string_pretty(&metrics)?;
    let log_json = serde_json::to_string(log)?;
    let page = html::render_report(log, &metrics)?;
    let mcap = runlog::mcap_recording::mcap_bytes(log)?;
    atomic::write_files_atomically(
        dir,
        &[
            (METRICS_FILE, metrics_json.as_bytes()),
            (LOG_FILE, log_json.as_bytes()),
            (REPORT_FILE, page.as_bytes()),
            (MCAP_FILE, &mcap),
        ],
    )
    .map_err(|source| ReportError::Write {
        path: dir.to_path_buf(),
        source,
    })?;
    tracing::info!(dir = %dir.display(), "run outputs written");
    Ok(metrics)
}

/// Writes `metrics.json`, `report.html`, `log.json` and `run.mcap` for `log` into `out`, all or
/// nothing.
/// `original` is the log's text as read from disk: it is written back unchanged, so a report
/// rebuilt in the log's own folder leaves `log.json` byte for byte as it was; `None` serializes
/// `log` (for logs that did not come from a `log.json`).
pub fn rebuild(out: &Path, log: &RunLog, original: Option<&[u8]>) -> Result<Metrics, ReportError> {
    let metrics = Metrics::from_log(log)?;
    let metrics_json = serde_json::to_string_pretty(&metrics)?;
    let page = html::render_report(log, &metrics)?;
    let mcap = runlog::mcap_recording::mcap_bytes(log)?;
    let serialized;
    let log_json = match original {
        Some(bytes) => bytes,
        None => {
            serialized = serde_json::to_string(log)?;
            serialized.as_bytes()
        }
    };
    atomic::write_files_atomically(
        out,
        &[
            (METRICS_FILE, metrics_json.as_bytes()),
            (LOG_FILE, log_json),
            (REPORT_FILE, page.as_bytes()),
            (MCAP_FILE, &mcap),
        ],
    )
    .map_err(|source| ReportError::Write {
        path: out.to_path_buf(),
        source,
    })?;
    Ok(metrics)
}

/// Reads a run log written by [`write_run_outputs`] (`log.json`), checking its format version.
pub fn read_run_log(path: &Path) -> Result<RunLog, ReportError> {
    let text = std::fs::read_to_string(path).map_err(|source| ReportError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    // Look at the version first so an old or newer file gets a clear message rather than a
    // complaint about some missing field.
    #[derive(serde::Deserialize)]
    struct Probe {
        header: ProbeHeader,
    }
    #[derive(serde::Deserialize)]
    struct ProbeHeader {
        version: u32,
    }
    if let Ok(probe) = serde_json::from_str::<Probe>(&text)
        && probe.header.version != RUNLOG_VERSION
    {
        return Err(ReportError::Version {
            path: path.to_path_buf(),
            found: probe.header.version,
            expected: RUNLOG_VERSION,
        });
    }
    let log: RunLog = serde_json::from_str(&text).map_err(|source| ReportError::Parse {
        path: path.to_path_buf(),
        source,
    })?;
    log.validate().map_err(|source| ReportError::Invalid {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(log)
}
