//! `cotransport-robot`: one robot's onboard controller and its replica of the control logic
//! over LCM; its HAL a simulated robot in the world process (`--hal lcm-sim`, default) or real
//! hardware in the real-time loop (`--hal can --iface can0`, `--hal rpi --pins pins.toml`; see
//! docs/cli.md). A deployed robot takes everything from its own file instead:
//! `--config robot.toml` (docs/deploy.md).

use clap::parser::ValueSource;
use clap::{ArgMatches, Command, CommandFactory, FromArgMatches, Parser};
use comms::signed::RunId;
use robot::{HwArgs, OwnRobot, RobotFile, RobotSetup, run_robot_as};
use runtime::lcm::ProcessArgs;
use std::path::PathBuf;

/// One robot of a multi-process run.
#[derive(Debug, Parser)]
#[command(name = "cotransport-robot", version, about)]
struct Args {
    /// The robot's own configuration file (docs/deploy.md): its index, scenario, hardware,
    /// base, force limit, network, keys and loop in one file, instead of the options here;
    /// only --run-id, --packet-auth, --seconds, --rt-report and --timing-file may be added to
    /// it.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    #[command(flatten)]
    common: ProcessArgs,
    /// Robot index, 0 .. N-1.
    #[arg(long)]
    index: usize,
    #[command(flatten)]
    hw: HwArgs,
}

/// The options a run adds to a robot file (the run's id and packet authentication are the
/// run's, which a launcher passes to every process).
const WITH_CONFIG: [&str; 6] = [
    "config",
    "run_id",
    "packet_auth",
    "seconds",
    "rt_report",
    "timing_file",
];

/// What to run: the robot file's setup (with the run's options over it) or the command line's.
fn setup(cmd: &Command, matches: &ArgMatches) -> anyhow::Result<RobotSetup> {
    let Some(path) = matches.get_one::<PathBuf>("config") else {
        let a = Args::from_arg_matches(matches)?;
        return Ok(RobotSetup {
            process: a.common,
            index: a.index,
            hw: a.hw,
            own: OwnRobot::default(),
        });
    };
    // One place for each setting: an option the file also says is refused, not merged.
    for arg in cmd.get_arguments() {
        let id = arg.get_id().as_str();
        if matches.value_source(id) == Some(ValueSource::CommandLine) && !WITH_CONFIG.contains(&id)
        {
            anyhow::bail!(
                "--{} cannot be combined with --config: the robot file {} says it (docs/deploy.md)",
                id.replace('_', "-"),
                path.display()
            );
        }
    }
    let mut s = RobotFile::load(path)?;
    if let Some(id) = matches.get_one::<RunId>("run_id") {
        s.process.run_id = Some(*id);
    }
    if matches.value_source("packet_auth") == Some(ValueSource::CommandLine)
        && let Some(m) = matches.get_one::<runtime::lcm::PacketAuth>("packet_auth")
    {
        s.process.packet_auth = *m;
    }
    if let Some(t) = matches.get_one::<f64>("seconds") {
        s.hw.seconds = Some(*t);
    }
    s.hw.rt_report |= matches.get_flag("rt_report");
    if let Some(f) = matches.get_one::<PathBuf>("timing_file") {
        s.hw.timing_file = Some(f.clone());
    }
    Ok(s)
}

fn main() -> std::process::ExitCode {
    runtime::lcm::process::init_tracing();
    // Before any thread: a panicking loop stops the wheels before its backtrace is resolved.
    robot::panic_report::install();
    let cmd = Args::command()
        .mut_arg("scenario", |a| {
            a.required(false).required_unless_present("config")
        })
        .mut_arg("index", |a| {
            a.required(false).required_unless_present("config")
        });
    let matches = cmd.clone().get_matches();
    let run = setup(&cmd, &matches).and_then(|s| run_robot_as(&s.process, s.index, &s.hw, &s.own));
    robot::panic_report::print_deferred();
    match run {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
