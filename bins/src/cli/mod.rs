//! The `cotransport` command line (docs/architecture.md §10).

pub mod analyze;
pub mod batch;
pub mod check;
pub mod keygen;
pub mod launch;
pub mod report;
pub mod rt_report;
pub mod run;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use organization::Registration;
use std::path::PathBuf;

pub use crate::interrupt::{EXIT_INTERRUPTED, Interrupted};

/// Cooperative non-prehensile transport: organize, simulate and analyze.
#[derive(Debug, Parser)]
#[command(name = "cotransport", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// One simulated transport: progress bar, metrics, and metrics.json, log.json, report.html.
    Run {
        /// Scenario file or built-in name (default: the built-in rect-square).
        #[arg(default_value = scenario::builtin::DEFAULT)]
        scenario: String,
        /// Seed (default: the scenario's).
        #[arg(long)]
        seed: Option<u64>,
        /// Organizer plug-in.
        #[arg(long, default_value = organization::registry::default_organizer().name(),
              value_parser = organizer_arg())]
        organizer: &'static organization::Registration,
        /// Output folder (default: out/SCENARIO-ORGANIZER-seedN).
        #[arg(long)]
        out: Option<PathBuf>,
        /// The live view (`--live`, `--live-bind`, `--live-port`).
        #[command(flatten)]
        live: LiveArgs,
    },
    /// Validate a scenario file; exit status ≠ 0 with a clear message on error.
    Check {
        /// Scenario file, or the name of a built-in scenario (rect-square, plus-sine, t-edgy, l-circle).
        scenario: String,
    },
    /// Print the feasible contact set and, along the path, whether the scenario's robots can
    /// exert the wrench it needs.
    Analyze {
        /// Scenario file or built-in name.
        scenario: String,
        /// Seed of the formation search (default: the scenario's).
        #[arg(long)]
        seed: Option<u64>,
    },
    /// The least number of robots that can exert every wrench the path needs, with the
    /// formations; the last line is the number.
    RobotsNeeded {
        /// Scenario file or built-in name.
        scenario: String,
        /// Largest robot count tried.
        #[arg(long, default_value_t = 12)]
        max: usize,
        /// Seed of the formation search (default: the scenario's).
        #[arg(long)]
        seed: Option<u64>,
    },
    /// Many runs in parallel (scenario × seeds × organizer), each in its own folder as `run`
    /// writes it, then summary.json and summary.html.
    Batch {
        /// Scenario files or built-in names.
        #[arg(required = true)]
        scenarios: Vec<String>,
        /// Seeds 1..=N are run.
        #[arg(long, default_value_t = 10)]
        seeds: u64,
        /// Organizer plug-in(s): a name, a comma-separated list of names, or `all` (also
        /// `both`) for every registered organizer, side by side.
        #[arg(long, default_value = organization::registry::default_organizer().name(),
              value_parser = batch::parse_organizers)]
        organizer: batch::OrganizerChoice,
        /// Output folder.
        #[arg(long, default_value = "out/batch")]
        out: PathBuf,
        /// Runs at a time (default: one per available core).
        #[arg(long, default_value_t = 0)]
        jobs: usize,
        /// Go on with an interrupted sweep: runs already finished in the output folder (same
        /// scenario, seed and organizer, not interrupted) are read back, not run again.
        #[arg(long)]
        resume: bool,
    },
    /// The same transport as `run`, one OS process per robot and organizer plus the world,
    /// over LCM UDP multicast in real time; the same outputs, plus the recording run.lcmlog.
    Launch(launch::LaunchArgs),
    /// Rebuild metrics.json and report.html from a recorded log.json (or a run folder), or from
    /// an LCM event log of a `launch` run (run.lcmlog, or one lcm-logger wrote).
    Report {
        /// The log.json of a run, its folder, or an LCM event log.
        log: PathBuf,
        /// Output folder (default: the log's folder).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Run key of an authenticated recording: only events signed with it count (default:
        /// the file named by COTRANSPORT_KEY_FILE).
        #[arg(long, conflicts_with = "keys")]
        key_file: Option<PathBuf>,
        /// Keystore (or roster file) to check a signed recording's roster against: without it
        /// the recording's own roster is used, which shows who sent what relative to that
        /// roster only. A recording with pair MACs (launch's default) needs the launcher's
        /// private key from it (`DIR/launcher.key`; a launched run keeps it in `keys/`).
        #[arg(long)]
        keys: Option<PathBuf>,
        /// The scenario the team ran (file or built-in name), for a recording without a run
        /// header (a hardware run recorded with `lcm-logger`): the run's description comes from
        /// it and the samples from the tracking stream (docs/report.md).
        #[arg(long)]
        scenario: Option<String>,
        /// The run's id (32 hex digits), to verify a signed recording without a run header
        /// with `--keys`.
        #[arg(long, requires = "keys")]
        run_id: Option<comms::signed::RunId>,
    },
    /// Write a keystore for a scenario's team: one Ed25519 key pair per participant (world,
    /// launcher, each robot, each organizer), private keys readable by their owner only, and
    /// the roster (`roster.json`), for `launch --keys DIR` and each process's `--keys DIR`.
    Keygen {
        /// Scenario file or built-in name (its robot count sets the participants).
        scenario: String,
        /// Folder to write (must not hold a keystore already).
        #[arg(long)]
        out: PathBuf,
    },
    /// Period jitter of the robot's real-time loop (SCHED_FIFO, mlockall, absolute deadlines)
    /// with a robot-like tick: p50/p99/p99.9/max and overruns.
    RtReport(rt_report::RtReportArgs),
}

/// The `--organizer NAME` parser: the names in `organization::ORGANIZERS`, each listed with its
/// description in `--help`.
pub fn organizer_arg() -> impl clap::builder::TypedValueParser<Value = &'static Registration> {
    use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
    PossibleValuesParser::new(
        organization::ORGANIZERS
            .iter()
            .map(|r| PossibleValue::new(r.name()).help(r.about())),
    )
    .map(|name| {
        organization::registry::find(&name)
            .expect("PossibleValuesParser passes only the registered names it was given")
    })
}

/// Loads a scenario from a file path, or a built-in one by name.
pub fn load_scenario(arg: &str) -> Result<scenario::Scenario> {
    Ok(scenario::Scenario::from_arg(arg)?)
}

/// The live view's options (`run --live`, `launch --live`).
#[derive(Debug, Clone, Copy, clap::Args)]
pub struct LiveArgs {
    /// Serve the run's channels (those of run.mcap) to Foxglove over its WebSocket protocol
    /// while it goes on; `run` then keeps real-time pace. Off by default.
    #[arg(long)]
    pub live: bool,
    /// Address the live view listens on (127.0.0.1: this machine only; 0.0.0.0: every
    /// interface).
    #[arg(long, default_value = "127.0.0.1", requires = "live")]
    pub live_bind: std::net::IpAddr,
    /// Port of the live view (0: any free port, printed at the start).
    #[arg(long, default_value_t = runlog::live::DEFAULT_PORT, requires = "live")]
    pub live_port: u16,
}

impl LiveArgs {
    /// The live view's options, when `--live` is given.
    pub fn options(&self) -> Option<runlog::live::LiveOptions> {
        self.live.then_some(runlog::live::LiveOptions {
            bind: self.live_bind,
            port: self.live_port,
        })
    }
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    if matches!(cli.command, Command::Run { .. } | Command::Batch { .. }) {
        crate::interrupt::install().context("installing the SIGINT/SIGTERM handler")?;
    }
    match cli.command {
        Command::Check { scenario } => check::check(&scenario),
        Command::Run {
            scenario,
            seed,
            organizer,
            out,
            live,
        } => run::run_with(&scenario, seed, organizer, out, false, live.options()).map(|_| ()),
        Command::Analyze { scenario, seed } => analyze::analyze(&scenario, seed),
        Command::RobotsNeeded {
            scenario,
            max,
            seed,
        } => analyze::robots_needed_cmd(&scenario, max, seed),
        Command::Batch {
            scenarios,
            seeds,
            organizer,
            out,
            jobs,
            resume,
        } => batch::batch(&batch::BatchOptions {
            scenarios,
            seeds,
            organizers: organizer,
            out,
            jobs,
            quiet: false,
            resume,
        })
        .map(|_| ()),
        Command::Report {
            log,
            out,
            key_file,
            keys,
            scenario,
            run_id,
        } => report::report_with(
            &log,
            out,
            &report::RecordingOptions {
                key_file: key_file.as_deref(),
                keys: keys.as_deref(),
                scenario: scenario.as_deref(),
                run_id,
            },
            false,
        )
        .map(|_| ()),
        Command::Keygen { scenario, out } => keygen::keygen(&scenario, &out),
        Command::RtReport(a) => rt_report::rt_report(&a),
        Command::Launch(a) => launch::launch_cmd(&a).map(|_| ()),
    }
}

/// Logging to stderr, filtered by `RUST_LOG` (default `warn`): for every binary.
pub fn init_tracing() {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn")),
        )
        .with_writer(std::io::stderr)
        .init();
}

/// Exit status of a command that ran and failed: bad input, a failed write, a run that could
/// not be carried out.
pub const EXIT_ERROR: u8 = 1;
/// Exit status of a usage error (unknown option, missing or malformed argument): clap's.
pub const EXIT_USAGE: u8 = 2;

/// The exit status for a command's result, with `error: …` on stderr when it failed: 0 on
/// success, [`EXIT_INTERRUPTED`] for an [`Interrupted`] run, [`EXIT_ERROR`] otherwise
/// (docs/cli.md, *Exit status*). Usage errors never get here: clap exits with [`EXIT_USAGE`].
pub fn exit_code(r: Result<()>) -> std::process::ExitCode {
    match r {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            if e.downcast_ref::<Interrupted>().is_some() {
                std::process::ExitCode::from(EXIT_INTERRUPTED)
            } else {
                std::process::ExitCode::from(EXIT_ERROR)
            }
        }
    }
}
