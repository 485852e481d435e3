//! What every process of a multi-process run shares: its command-line arguments (the launcher
//! passes the same to all), the stop signal, and the process's start-up and exit.

use anyhow::{Context, Result};
use comms::RobotId;
use comms::auth::{Authenticator, RunKey};
use comms::lcm::{LcmBus, LcmConfig};
use comms::signed::RunId;
use organization::Registration;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

/// Arguments every process of a run takes (the launcher passes the same to all).
#[derive(Debug, Clone, clap::Args)]
pub struct ProcessArgs {
    /// Scenario file or built-in name.
    #[arg(long)]
    pub scenario: String,
    /// Seed (default: the scenario's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Organizer plug-in.
    #[arg(long, default_value = organization::registry::default_organizer().name(),
          value_parser = organizer_arg())]
    pub organizer: &'static organization::Registration,
    /// LCM URL; use `?ttl=1` to reach other machines of the subnet.
    #[arg(long, default_value = comms::lcm::LOCAL_URL)]
    pub url: String,
    /// Channel prefix, so independent runs can share one multicast group.
    #[arg(long, default_value = "")]
    pub prefix: String,
    /// Run key file: sign every packet and take only packets signed with the same key
    /// (docs/comms.md; default: the file named by COTRANSPORT_KEY_FILE, else no key).
    #[arg(long)]
    pub key_file: Option<PathBuf>,
    /// Keystore folder (`cotransport keygen`): sign with this participant's own key and take
    /// only packets signed by the roster's participant of their sender id, for this run id
    /// (docs/comms.md). Needs `--run-id`; excludes `--key-file`.
    #[arg(long, conflicts_with = "key_file")]
    pub keys: Option<PathBuf>,
    /// Run id, 32 hex digits: bound into every signature (with `--keys`) and carried in this
    /// run's sessions, so packets of other runs are dropped (`launch` gives every run a random
    /// one).
    #[arg(long)]
    pub run_id: Option<RunId>,
    /// With `--keys`, how every packet is authenticated (docs/comms.md, "Authentication").
    #[arg(long, value_enum, default_value_t = PacketAuth::PairMac)]
    pub packet_auth: PacketAuth,
}

/// How a run with a keystore authenticates its packets (the run header records it). Written
/// `pair-mac` or `ed25519` on a command line and in a robot file.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum PacketAuth {
    /// One 8-byte MAC per participant of the roster in every packet, keyed per (sender,
    /// receiver) pair from the roster's keys and the run id (`comms::pairmac`): about a
    /// microsecond to check. A recording is verified with the launcher's private key.
    PairMac,
    /// An Ed25519 signature per packet (`comms::signed`): ~0.1 ms to check, too slow for 16
    /// robots on a robot's computer, but anyone with the roster can verify a recording.
    Ed25519,
}

impl PacketAuth {
    /// The option's value on a command line.
    pub fn arg(self) -> &'static str {
        match self {
            PacketAuth::PairMac => "pair-mac",
            PacketAuth::Ed25519 => "ed25519",
        }
    }
}

impl ProcessArgs {
    /// The scenario.
    pub fn scenario(&self) -> Result<scenario::Scenario> {
        Ok(scenario::Scenario::from_arg(&self.scenario)?)
    }

    /// The LCM configuration.
    pub fn lcm(&self) -> LcmConfig {
        LcmConfig {
            url: self.url.clone(),
            channel_prefix: self.prefix.clone(),
            run_id: self.run_id.map(|r| r.session_tag()),
            ..LcmConfig::default()
        }
    }

    /// The run key (`--key-file`, else COTRANSPORT_KEY_FILE) and the file it came from; `None`
    /// when neither is given.
    pub fn key(&self) -> Result<Option<(RunKey, PathBuf)>> {
        Ok(RunKey::from_option_or_env(self.key_file.as_deref())?)
    }

    /// How endpoint `id` authenticates: with `--keys`, as its participant of the keystore's
    /// roster for `--run-id` (pair MACs or Ed25519 signatures, `--packet-auth`); else the run
    /// key if there is one; else not at all.
    pub fn authenticator(&self, id: RobotId) -> Result<Option<Authenticator>> {
        let Some(dir) = &self.keys else {
            return Ok(self.key()?.map(|(k, _)| Authenticator::Shared(k)));
        };
        let run = self
            .run_id
            .context("--keys needs --run-id (the run's id, as `launch` prints it)")?;
        let name = crate::channels::participant_of(id)
            .with_context(|| format!("bus id {id} belongs to no participant of a run"))?;
        let roster = comms::roster::Roster::load(dir)?;
        let (entry, _) = roster
            .entry(&name)
            .with_context(|| format!("the keystore {} has no participant {name}", dir.display()))?;
        let ids = entry.ids.clone();
        let key = comms::roster::load_private(dir, &roster, &name)?;
        let roster = std::sync::Arc::new(roster);
        let verifier = comms::signed::Verifier::new(roster.clone(), run);
        Ok(Some(match self.packet_auth {
            PacketAuth::Ed25519 => Authenticator::Signed {
                signer: Some(comms::signed::Signer::new(&name, ids, key, run)),
                verifier,
            },
            PacketAuth::PairMac => Authenticator::PairMac {
                pairs: std::sync::Arc::new(comms::pairmac::PairKeys::new(
                    roster, &name, &key, run,
                )?),
                signer: Some(comms::signed::Signer::new(&name, ids, key, run)),
                verifier,
            },
        }))
    }

    /// Opens an endpoint with id `id`, messages stamped with `clock`, signed with its
    /// participant's key ([`ProcessArgs::authenticator`]) or the run key if there is one.
    ///
    /// A robot's endpoints (organizer, node, logic) also apply the scenario's network faults
    /// (partitions, loss bursts) to what they receive, on the world's clock
    /// ([`comms::receive_faults`]): over LCM nothing else simulates them. The world's and the
    /// recorder's endpoints do not, nor a HIL rig's (they are cameras and cables, not the
    /// robots' radio).
    pub fn open(&self, id: RobotId, clock: impl Fn() -> f64 + Send + 'static) -> Result<LcmBus> {
        let auth = self.authenticator(id)?;
        let mut bus = LcmBus::with_auth(id, &self.lcm(), auth)
            .with_context(|| format!("opening LCM endpoint {id} on {}", self.url))?;
        bus.set_clock(clock);
        if id != crate::channels::WORLD_ID
            && id != crate::channels::RECORDER_ID
            && !crate::channels::is_rig(id)
        {
            let s = self.scenario()?;
            let schedule = s
                .fault_plan()?
                .network_schedule(crate::channels::participants_of);
            if !(schedule.partitions.is_empty() && schedule.loss_bursts.is_empty()) {
                let seed = self.seed.unwrap_or(s.seed) ^ (u64::from(id) << 32);
                bus.set_receive_faults(comms::receive_faults::ReceiveFaults::new(
                    schedule,
                    id,
                    crate::channels::WORLD_ID,
                    seed,
                ));
            }
        }
        Ok(bus)
    }

    /// The arguments as command-line words, for a child process.
    pub fn to_args(&self, seed: u64) -> Vec<String> {
        let mut args = vec![
            "--scenario".into(),
            self.scenario.clone(),
            "--seed".into(),
            seed.to_string(),
            "--organizer".into(),
            self.organizer.name().into(),
            "--url".into(),
            self.url.clone(),
            "--prefix".into(),
            self.prefix.clone(),
        ];
        if let Some(k) = &self.key_file {
            args.extend(["--key-file".into(), k.display().to_string()]);
        }
        if let Some(k) = &self.keys {
            args.extend(["--keys".into(), k.display().to_string()]);
        }
        if let Some(r) = self.run_id {
            args.extend(["--run-id".into(), r.to_string()]);
        }
        args.extend(["--packet-auth".into(), self.packet_auth.arg().into()]);
        args
    }
}

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    STOP.store(true, Ordering::SeqCst);
}

/// Makes SIGINT and SIGTERM set the stop flag instead of killing the process, so loops finish
/// their tick, stop the motors and exit.
pub fn install_stop_handler() {
    let handler = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    unsafe {
        libc::signal(libc::SIGINT, handler);
        libc::signal(libc::SIGTERM, handler);
    }
}

/// True once SIGINT or SIGTERM arrived.
pub fn stop_requested() -> bool {
    STOP.load(Ordering::SeqCst)
}

/// The `--organizer` value parser: the names of the registered organizers.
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

/// Logs to stderr at the level of `RUST_LOG` (default `warn`).
pub fn init_tracing() {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn")),
        )
        .with_writer(std::io::stderr)
        .init();
}
