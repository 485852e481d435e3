//! `cotransport-natnet`: OptiTrack Motive's NatNet stream (UDP multicast or unicast) in, the
//! project's `TRACKING` message over LCM out, as the run's `world` participant (bus id 2000,
//! signed with that participant's key when given `--keys`). The configuration maps rigid
//! bodies to robots and the object (docs/tracking.md). It runs until SIGINT/SIGTERM (or
//! `--duration`) and prints what it counted when it stops.

use anyhow::{Context, Result};
use clap::Parser;
use comms::{Bus, Message};
use mocap::{Bridge, BridgeConfig, Checked, Skip};
use runtime::channels::{TRACKING, WORLD_ID};
use runtime::lcm::{ProcessArgs, install_stop_handler, stop_requested};
use socket2::{Domain, Protocol, SockAddr, Socket, Type};
use std::net::{SocketAddrV4, UdpSocket};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Motion capture (OptiTrack NatNet) into the run's tracking messages.
#[derive(Debug, Parser)]
#[command(name = "cotransport-natnet", version, about)]
struct Args {
    /// The bridge's configuration (TOML; docs/tracking.md).
    #[arg(long)]
    config: PathBuf,
    /// Check the configuration, print what it maps and exit.
    #[arg(long)]
    check: bool,
    /// LCM URL; use `?ttl=1` to reach the robots' machines.
    #[arg(long, default_value = comms::lcm::LOCAL_URL)]
    url: String,
    /// Channel prefix of the run.
    #[arg(long, default_value = "")]
    prefix: String,
    /// Run key file (shared-key authentication; docs/comms.md).
    #[arg(long)]
    key_file: Option<PathBuf>,
    /// Keystore folder: sign as the roster's `world` participant (needs `--run-id`).
    #[arg(long, conflicts_with = "key_file")]
    keys: Option<PathBuf>,
    /// The run's id, 32 hex digits.
    #[arg(long)]
    run_id: Option<comms::signed::RunId>,
    /// With `--keys`, how packets are authenticated: as the run's other processes.
    #[arg(long, value_enum, default_value_t = runtime::lcm::PacketAuth::PairMac)]
    packet_auth: runtime::lcm::PacketAuth,
    /// Stop after this many seconds (default: run until SIGINT/SIGTERM).
    #[arg(long)]
    duration: Option<f64>,
}

/// How long a receive waits, so the stop flag is looked at.
const RECEIVE_WAIT: Duration = Duration::from_millis(50);
/// How often the counters are logged, s.
const REPORT_PERIOD_S: f64 = 10.0;

/// The NatNet socket: bound to the data port with the address reusable (other NatNet clients
/// on this machine may listen too), joined to the group when it is a multicast one.
fn natnet_socket(cfg: &Checked) -> Result<UdpSocket> {
    let n = &cfg.file.natnet;
    let s = Socket::new(Domain::IPV4, Type::DGRAM, Some(Protocol::UDP))
        .context("creating the NatNet socket")?;
    s.set_reuse_address(true)
        .context("setting SO_REUSEADDR on the NatNet socket")?;
    let bind = if n.group.is_multicast() {
        SocketAddrV4::new(std::net::Ipv4Addr::UNSPECIFIED, n.port)
    } else {
        SocketAddrV4::new(n.group, n.port)
    };
    s.bind(&SockAddr::from(bind))
        .with_context(|| format!("binding the NatNet socket to {bind} (natnet.port)"))?;
    if n.group.is_multicast() {
        s.join_multicast_v4(&n.group, &n.interface)
            .with_context(|| {
                format!(
                    "joining {} on interface {} (natnet.group, natnet.interface; a multicast route \
                 is needed: docs/comms.md)",
                    n.group, n.interface
                )
            })?;
    }
    s.set_read_timeout(Some(RECEIVE_WAIT))?;
    Ok(s.into())
}

fn summary(b: &Bridge, send_errors: u64) -> String {
    let s = b.stats();
    format!(
        "natnet bridge: {} datagrams, {} tracking messages sent, {} thinned to the rate; \
         dropped: {} malformed, {} other NatNet messages, {} stale, {} without clock stamps, \
         {} with implausible latency; {} frames missed, {} restarts; {} body dropouts, {} \
         unusable poses; latency mean {} ms, max {:.2} ms; {} send errors; unmapped rigid \
         bodies {:?}",
        s.datagrams,
        s.published,
        s.thinned,
        s.malformed,
        s.not_frames,
        s.stale,
        s.no_clock_stamps,
        s.implausible_latency,
        s.missed,
        s.restarts,
        s.dropouts,
        s.bad_poses,
        s.latency_mean_s()
            .map_or("-".into(), |l| format!("{:.2}", l * 1e3)),
        s.latency_max_s * 1e3,
        send_errors,
        s.unmapped,
    )
}

fn run(a: &Args) -> Result<()> {
    let cfg = BridgeConfig::load(&a.config)?;
    if a.check {
        println!(
            "{}: NatNet {} from {}:{}; object: {}; robots: {}",
            a.config.display(),
            cfg.version,
            cfg.file.natnet.group,
            cfg.file.natnet.port,
            cfg.object
                .map_or("not tracked".into(), |(b, _)| format!("rigid body {b}")),
            cfg.robots
                .iter()
                .map(|(r, b, _)| format!("{r} = rigid body {b}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        return Ok(());
    }
    install_stop_handler();
    let socket = natnet_socket(&cfg)?;
    // The world's endpoint reads no scenario (only robots' endpoints apply its network
    // faults), so the process arguments are built without one.
    let process = ProcessArgs {
        scenario: String::new(),
        seed: None,
        organizer: organization::registry::default_organizer(),
        url: a.url.clone(),
        prefix: a.prefix.clone(),
        key_file: a.key_file.clone(),
        keys: a.keys.clone(),
        run_id: a.run_id,
        packet_auth: a.packet_auth,
    };
    let t0 = Instant::now();
    let now = move || t0.elapsed().as_secs_f64();
    let mut bus = process.open(WORLD_ID, now)?;
    let mut bridge = Bridge::new(cfg);
    let mut buf = vec![0u8; 65_536];
    let mut send_errors = 0u64;
    let mut next_report = REPORT_PERIOD_S;
    tracing::info!(config = %a.config.display(), "natnet bridge running");
    while !stop_requested() && a.duration.is_none_or(|d| now() < d) {
        let n = match socket.recv(&mut buf) {
            Ok(n) => n,
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                continue;
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e).context("receiving NatNet"),
        };
        let receipt = now();
        match bridge.on_datagram(&buf[..n], receipt) {
            Ok(m) => {
                if let Err(e) = bus.publish(TRACKING, Message::Tracking(m)) {
                    if send_errors == 0 {
                        tracing::warn!(error = %e, "publishing a tracking message failed");
                    }
                    send_errors += 1;
                }
            }
            Err(Skip::Malformed(e)) => {
                if bridge.stats().malformed == 1 {
                    tracing::warn!(error = %e, "a malformed NatNet datagram (dropped, counted)");
                }
            }
            Err(Skip::NoStamp) if bridge.stats().no_clock_stamps == 1 => {
                tracing::error!(
                    "a NatNet frame without Motive's clock stamps (playback or USB cameras): \
                     dropped; set stamps.latency_without_clock_stamps_s to pass such frames on"
                );
            }
            Err(_) => {}
        }
        if receipt >= next_report {
            next_report += REPORT_PERIOD_S;
            tracing::info!("{}", summary(&bridge, send_errors));
        }
    }
    runtime::lcm::warn_auth_failures("natnet bridge", &bus.auth_failures());
    eprintln!("{}", summary(&bridge, send_errors));
    Ok(())
}

fn main() -> std::process::ExitCode {
    runtime::lcm::process::init_tracing();
    let a = Args::parse();
    match run(&a) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("cotransport-natnet: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
