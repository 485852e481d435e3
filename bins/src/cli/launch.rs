//! `cotransport launch SCENARIO [--seed N] [--organizer …] [--out DIR] [--url URL] [--prefix P]`:
//! the transport as separate processes over LCM (needs the `lcm` feature; see
//! [`crate::lcm_run::launch`]).

use anyhow::Result;
use runlog::metrics::Metrics;
use std::path::PathBuf;

/// Arguments of `launch`.
#[derive(Debug, Clone, clap::Args)]
pub struct LaunchArgs {
    /// Scenario file or built-in name.
    pub scenario: String,
    /// Seed (default: the scenario's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Organizer plug-in.
    #[arg(long, default_value = organization::registry::default_organizer().name(),
          value_parser = super::organizer_arg())]
    pub organizer: &'static organization::Registration,
    /// Output folder (default: out/SCENARIO-ORGANIZER-seedN-lcm).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// LCM URL (`?ttl=1` reaches the other machines of the subnet).
    #[arg(long, default_value = "udpm://239.255.76.67:7667?ttl=0")]
    pub url: String,
    /// Channel prefix of this run (default: `CT<pid>/`, unique on this machine).
    #[arg(long)]
    pub prefix: Option<String>,
    /// Stop after this much time, s (default: the scenario's time limit).
    #[arg(long)]
    pub time_limit: Option<f64>,
    /// Run key file, passed on to every process: one key shared by all, so any key holder can
    /// speak for any participant (default: the file named by COTRANSPORT_KEY_FILE; without
    /// one, every packet is signed by its participant with keys made for this run).
    #[arg(long, conflicts_with_all = ["keys", "no_auth"])]
    pub key_file: Option<PathBuf>,
    /// Keystore of `cotransport keygen`: every process signs with its participant's key from
    /// it (default: keys made for this run).
    #[arg(long, conflicts_with = "no_auth")]
    pub keys: Option<PathBuf>,
    /// How packets are authenticated with keys (made for the run or `--keys`): `pair-mac`
    /// (default: one 8-byte MAC per participant, keyed per pair; the recording is verified
    /// with the launcher's key, kept in `keys/`) or `ed25519` (a signature per packet, ~0.1 ms
    /// to verify: too slow at 16 robots, but a recording anyone with the roster can verify).
    #[arg(long, value_enum, default_value_t = PacketAuthArg::PairMac, conflicts_with_all = ["key_file", "no_auth"])]
    pub packet_auth: PacketAuthArg,
    /// Turn authentication off (recorded in the run header): anyone on the network can then
    /// speak for any participant.
    #[arg(long)]
    pub no_auth: bool,
    /// Folder holding cotransport-world, -robot, -organizer (default: beside this binary).
    #[arg(long)]
    pub bin_dir: Option<PathBuf>,
    /// Robustness test: SIGKILL robot I's process at time T s (`I@T`), or 0.2 s after every
    /// robot is pushing (`I@push`).
    #[arg(long, value_parser = parse_kill)]
    pub kill_robot: Option<(usize, Option<f64>)>,
    /// Hardware-in-the-loop team: every robot as `cotransport-robot --hal can` (its real-time
    /// loop on the CAN node backend) against its own rig process (`cotransport-hil-bridge`)
    /// over CAN-over-UDP, the rig playing the robot's drive and load cell from the world.
    #[arg(long)]
    pub hil: bool,
    /// Exit-path test of the HIL team (`ROBOT:KIND@PHASE`, KIND panic, error, overrun or
    /// rig-lost, PHASE as --kill-robot's): robot ROBOT's loop panics, fails or overruns, or
    /// its rig is killed.
    #[arg(long, value_parser = parse_fault, requires = "hil")]
    pub fault: Option<FaultArg>,
    /// The live view (`--live`, `--live-bind`, `--live-port`).
    #[command(flatten)]
    pub live: super::LiveArgs,
}

/// `--fault`'s value (parsed by the launcher's rule when built with `lcm`).
#[cfg(feature = "lcm")]
pub type FaultArg = crate::lcm_run::hil::HilFault;
/// `--fault`'s value (without `lcm` there is nothing to launch; the text is kept).
#[cfg(not(feature = "lcm"))]
pub type FaultArg = String;

#[cfg(feature = "lcm")]
fn parse_fault(s: &str) -> Result<FaultArg, String> {
    crate::lcm_run::hil::parse_fault(s)
}

#[cfg(not(feature = "lcm"))]
fn parse_fault(s: &str) -> Result<FaultArg, String> {
    Ok(s.to_string())
}

/// `--packet-auth`: the values of `runtime::lcm::PacketAuth` (which exists with the `lcm`
/// feature only; without it `launch` refuses to run, but parses its options the same).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PacketAuthArg {
    /// One 8-byte MAC per participant, keyed per sender–receiver pair.
    PairMac,
    /// An Ed25519 signature per packet.
    Ed25519,
}

fn parse_kill(s: &str) -> Result<(usize, Option<f64>), String> {
    let (i, t) = s
        .split_once('@')
        .ok_or_else(|| format!("{s:?}: expected ROBOT@SECONDS or ROBOT@push, e.g. 1@20"))?;
    let i = i.parse().map_err(|_| format!("{i:?} is no robot index"))?;
    if t == "push" {
        return Ok((i, None));
    }
    // Its range (finite, ≥ 0, before the run's end) is the `[[faults]]` rule, checked with
    // the scenario (`scenario::faults::validate_named`).
    let t: f64 = t.parse().map_err(|_| format!("{t:?} is no time in s"))?;
    Ok((i, Some(t)))
}

/// Runs `cotransport launch`.
#[cfg(feature = "lcm")]
pub fn launch_cmd(a: &LaunchArgs) -> Result<Metrics> {
    let s = super::load_scenario(&a.scenario)?;
    let seed = a.seed.unwrap_or(s.seed);
    let out = a.out.clone().unwrap_or_else(|| {
        std::path::Path::new("out").join(format!(
            "{}-{}-seed{seed}-lcm",
            s.name,
            a.organizer.name()
        ))
    });
    let prefix = a
        .prefix
        .clone()
        .unwrap_or_else(|| format!("CT{}/", std::process::id()));
    crate::lcm_run::launch::launch(&crate::lcm_run::launch::LaunchOptions {
        process: crate::lcm_run::ProcessArgs {
            scenario: a.scenario.clone(),
            seed: Some(seed),
            organizer: a.organizer,
            url: a.url.clone(),
            prefix,
            key_file: a.key_file.clone(),
            keys: a.keys.clone(),
            run_id: None,
            packet_auth: match a.packet_auth {
                PacketAuthArg::PairMac => runtime::lcm::PacketAuth::PairMac,
                PacketAuthArg::Ed25519 => runtime::lcm::PacketAuth::Ed25519,
            },
        },
        out,
        time_limit: a.time_limit,
        bin_dir: a.bin_dir.clone(),
        kill_robot: a
            .kill_robot
            .map(|(robot, at)| crate::lcm_run::launch::KillRobot { robot, at }),
        quiet: false,
        no_auth: a.no_auth,
        hil: a.hil,
        fault: a.fault,
        live: a.live.options(),
    })
}

/// Without the `lcm` feature there is no transport to launch over.
#[cfg(not(feature = "lcm"))]
pub fn launch_cmd(_a: &LaunchArgs) -> Result<Metrics> {
    anyhow::bail!(
        "this cotransport was built without LCM: build with `cargo build --release -p cotransport --features lcm` (needs liblcm-dev)"
    )
}
