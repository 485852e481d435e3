//! How a launched run authenticates (docs/comms.md, "Authentication"): by default the launcher
//! makes a fresh keystore for the run (one Ed25519 key pair per participant and the roster) and
//! passes it to every process, which authenticate every packet with pair MACs derived from it
//! (or `--packet-auth ed25519`: a signature per packet); `--keys DIR` uses a lab's keystore
//! instead (`cotransport keygen`); `--key-file` the older shared run key; `--no-auth` turns it
//! off, which the run header records. Every run gets a fresh random run id, bound into every
//! signature and pair key.

use super::common::ProcessArgs;
use anyhow::{Context, Result, bail};
use comms::roster::{ROSTER_FILE, Roster};
use comms::signed::RunId;
use runlog::recording::RecordedAuth;
use runtime::lcm::PacketAuth;
use std::path::{Path, PathBuf};

/// How this run's packets are authenticated.
#[derive(Debug, Clone)]
pub enum RunTrust {
    /// Off on purpose (`--no-auth`).
    Off,
    /// One run key shared by every process (`--key-file`).
    SharedKey,
    /// Per-participant keys: pair MACs or Ed25519 signatures.
    Signed {
        /// The run's roster.
        roster: Roster,
        /// The keystore the launcher made for this run (its private keys are deleted after
        /// the run but the launcher's, which reads the recording of a pair-MAC run; the roster
        /// stays), `None` for a keystore given with `--keys`.
        generated: Option<PathBuf>,
        /// The keystore's folder.
        dir: PathBuf,
        /// How packets are authenticated with the keys.
        mode: PacketAuth,
    },
}

impl RunTrust {
    /// What the run header records.
    pub fn recorded(&self) -> RecordedAuth {
        match self {
            RunTrust::Off => RecordedAuth::Off,
            RunTrust::SharedKey => RecordedAuth::SharedKey,
            RunTrust::Signed {
                roster,
                mode: PacketAuth::Ed25519,
                ..
            } => RecordedAuth::Signed {
                roster: roster.file().clone(),
            },
            RunTrust::Signed {
                roster,
                mode: PacketAuth::PairMac,
                ..
            } => RecordedAuth::PairMac {
                roster: roster.file().clone(),
            },
        }
    }

    /// The roster, for a signed run.
    pub fn roster(&self) -> Option<&Roster> {
        match self {
            RunTrust::Signed { roster, .. } => Some(roster),
            _ => None,
        }
    }

    /// The launcher's private key, which reads the recording of a pair-MAC run.
    pub fn launcher_key(&self) -> Result<Option<comms::roster::SigningKey>> {
        match self {
            RunTrust::Signed {
                roster,
                dir,
                mode: PacketAuth::PairMac,
                ..
            } => Ok(Some(comms::roster::load_private(
                dir,
                roster,
                runtime::channels::LAUNCHER_PARTICIPANT,
            )?)),
            _ => Ok(None),
        }
    }

    /// One line for the operator.
    pub fn describe(&self, run: Option<RunId>) -> String {
        let run = run.map_or_else(String::new, |r| format!("run {r}: "));
        match self {
            RunTrust::Off => format!(
                "{run}authentication OFF (--no-auth): anyone on the network can speak for any participant"
            ),
            RunTrust::SharedKey => format!(
                "{run}authentication with one shared run key: any key holder can speak for any participant"
            ),
            RunTrust::Signed {
                roster,
                generated,
                mode,
                ..
            } => format!(
                "{run}every packet {} ({} in the roster, {})",
                match mode {
                    PacketAuth::PairMac =>
                        "authenticated for each participant by a MAC with a key of that sender and receiver only",
                    PacketAuth::Ed25519 => "signed by its participant",
                },
                roster.file().participants.len(),
                if generated.is_some() {
                    "keys made for this run"
                } else {
                    "keys of --keys"
                }
            ),
        }
    }

    /// After the run: a keystore made for it keeps only its roster, and with pair MACs the
    /// launcher's key, which reads the recording (`report --keys DIR`): it can forge packets to
    /// the launcher only, i.e. a recording of this run, which its recorder could write anyway.
    pub fn forget_private_keys(&self) -> Result<()> {
        let RunTrust::Signed {
            generated: Some(dir),
            mode,
            ..
        } = self
        else {
            return Ok(());
        };
        let launcher = comms::roster::key_path(dir, runtime::channels::LAUNCHER_PARTICIPANT);
        let keep = |p: &Path| {
            p.file_name().is_some_and(|n| n == ROSTER_FILE)
                || (*mode == PacketAuth::PairMac && p == launcher)
        };
        for e in std::fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))? {
            let p = e?.path();
            if !keep(&p) {
                std::fs::remove_file(&p).with_context(|| format!("removing {}", p.display()))?;
            }
        }
        Ok(())
    }
}

/// The participants of a run of `robots` robots: with `hil`, a rig per robot too
/// ([`runtime::channels::hil_participants`]).
pub fn participants(robots: usize, hil: bool) -> Vec<(String, Vec<comms::RobotId>)> {
    if hil {
        runtime::channels::hil_participants(robots)
    } else {
        runtime::channels::run_participants(robots)
    }
}

/// Checks that `roster` lists every participant of a run of `robots` robots (with `hil`, their
/// rigs too) with the bus ids it speaks under.
pub fn check_roster_covers(roster: &Roster, robots: usize, hil: bool, dir: &Path) -> Result<()> {
    for (name, ids) in participants(robots, hil) {
        let Some((entry, _)) = roster.entry(&name) else {
            bail!(
                "the keystore {} has no participant {name} (a scenario with more robots needs `cotransport keygen` for it)",
                dir.display()
            );
        };
        if entry.ids != ids {
            bail!(
                "the keystore {} gives {name} the bus ids {:?}; this run's are {ids:?}",
                dir.display(),
                entry.ids
            );
        }
    }
    Ok(())
}

/// Settles how the run authenticates and fills in `process` (its run id, and the keystore
/// every process is started with): see the module documentation. A made keystore goes into
/// `staging/keys`; with `hil` it holds a key for each robot's rig.
pub fn prepare(
    process: &mut ProcessArgs,
    no_auth: bool,
    robots: usize,
    hil: bool,
    staging: &Path,
) -> Result<RunTrust> {
    process.run_id = Some(match process.run_id {
        Some(r) => r,
        None => RunId::random().context("no randomness for the run id")?,
    });
    if no_auth {
        if process.keys.is_some() || process.key_file.is_some() {
            bail!("--no-auth turns authentication off: drop --keys / --key-file");
        }
        // The processes would take the key from the environment and refuse each other.
        if std::env::var_os(comms::auth::KEY_FILE_ENV).is_some_and(|v| !v.is_empty()) {
            bail!(
                "--no-auth, but {} names a run key: unset it, or drop --no-auth",
                comms::auth::KEY_FILE_ENV
            );
        }
        return Ok(RunTrust::Off);
    }
    if let Some(dir) = &process.keys {
        let roster = Roster::load(dir)?;
        check_roster_covers(&roster, robots, hil, dir)?;
        // The launcher's own key is checked here, before any process starts.
        comms::roster::load_private(dir, &roster, runtime::channels::LAUNCHER_PARTICIPANT)?;
        return Ok(RunTrust::Signed {
            roster,
            generated: None,
            dir: dir.clone(),
            mode: process.packet_auth,
        });
    }
    if let Some((_, path)) = process.key()? {
        process.key_file = Some(path);
        return Ok(RunTrust::SharedKey);
    }
    let dir = staging.join("keys");
    let roster = comms::roster::write_keystore(&dir, &participants(robots, hil))?;
    process.keys = Some(dir.clone());
    Ok(RunTrust::Signed {
        roster,
        generated: Some(dir.clone()),
        dir,
        mode: process.packet_auth,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args() -> ProcessArgs {
        ProcessArgs {
            scenario: "rect-square".into(),
            seed: None,
            organizer: organization::registry::default_organizer(),
            url: comms::lcm::LOCAL_URL.into(),
            prefix: "T/".into(),
            key_file: None,
            keys: None,
            run_id: None,
            packet_auth: runtime::lcm::PacketAuth::PairMac,
        }
    }

    #[test]
    fn by_default_a_run_gets_its_own_keys_and_a_fresh_id() {
        let dir = tempfile::tempdir().unwrap();
        let (mut a, mut b) = (args(), args());
        let ta = prepare(&mut a, false, 4, false, &dir.path().join("a")).unwrap();
        let tb = prepare(&mut b, false, 4, false, &dir.path().join("b")).unwrap();
        assert_ne!(a.run_id, b.run_id);
        let (ra, rb) = (ta.roster().unwrap(), tb.roster().unwrap());
        assert_ne!(ra, rb, "fresh keys per run");
        check_roster_covers(ra, 4, false, dir.path()).unwrap();
        // A HIL run needs the rigs' keys: this keystore has none.
        let e = check_roster_covers(ra, 4, true, dir.path()).unwrap_err();
        assert!(e.to_string().contains("no participant rig-0"), "{e}");
        // Every process of the run can open its participant's signer.
        for id in [2000, 3000, 0, 3, 100, 103, 1000, 1003] {
            let auth = a.authenticator(id).unwrap().unwrap();
            assert!(auth.signer().unwrap().speaks_as(id), "{id}");
        }
        assert!(matches!(ta.recorded(), RecordedAuth::PairMac { .. }));
        assert!(matches!(
            a.authenticator(3000).unwrap(),
            Some(comms::auth::Authenticator::PairMac { .. })
        ));
        let launcher = ta.launcher_key().unwrap().unwrap();
        ta.forget_private_keys().unwrap();
        let left = |p: &ProcessArgs| {
            let mut v: Vec<_> = std::fs::read_dir(p.keys.as_ref().unwrap())
                .unwrap()
                .map(|e| e.unwrap().file_name().into_string().unwrap())
                .collect();
            v.sort();
            v
        };
        // With pair MACs the launcher's key stays: it reads the recording.
        assert_eq!(
            left(&a),
            vec!["launcher.key".to_string(), ROSTER_FILE.into()]
        );
        assert_eq!(ta.launcher_key().unwrap().unwrap(), launcher);
        // With per-packet signatures no private key stays.
        let mut c = args();
        c.packet_auth = PacketAuth::Ed25519;
        let tc = prepare(&mut c, false, 2, false, &dir.path().join("c")).unwrap();
        assert!(matches!(tc.recorded(), RecordedAuth::Signed { .. }));
        assert!(matches!(
            c.authenticator(100).unwrap(),
            Some(comms::auth::Authenticator::Signed { .. })
        ));
        assert!(tc.launcher_key().unwrap().is_none());
        tc.forget_private_keys().unwrap();
        assert_eq!(left(&c), vec![ROSTER_FILE.to_string()]);
    }

    /// A HIL run's own keys, in both modes: every rig authenticates as its participant, under
    /// its id only, and the world takes a rig's wheel command from that rig and no other.
    #[test]
    fn a_hil_run_gets_a_key_per_rig() {
        for mode in [PacketAuth::PairMac, PacketAuth::Ed25519] {
            let dir = tempfile::tempdir().unwrap();
            let mut a = args();
            a.packet_auth = mode;
            let t = prepare(&mut a, false, 4, true, &dir.path().join("k")).unwrap();
            check_roster_covers(t.roster().unwrap(), 4, true, dir.path()).unwrap();
            let world = a
                .authenticator(runtime::channels::WORLD_ID)
                .unwrap()
                .unwrap();
            let command = |sender: u32| {
                let h = comms::wire::Header {
                    sender,
                    session: 1,
                    seq: 0,
                    sent_at: 0.0,
                };
                let m = comms::Message::Standstill(comms::StandstillMsg {
                    source: sender,
                    reason: comms::StandstillReason::External(comms::ExternalSource::Motors),
                });
                comms::wire::encode_message(&h, &m).unwrap()
            };
            for i in 0..4 {
                let id = runtime::channels::rig_id(i);
                let auth = a.authenticator(id).unwrap().unwrap();
                assert_eq!(
                    matches!(auth, comms::auth::Authenticator::PairMac { .. }),
                    mode == PacketAuth::PairMac
                );
                let signer = auth.signer().unwrap();
                assert!(signer.speaks_as(id), "{id}");
                assert!(!signer.speaks_as(runtime::channels::robot_node_id(i)));
                let ch = format!("T/WHEEL_CMD_{i}");
                let payload = command(id);
                let mut p = payload.clone();
                auth.seal(&ch, &mut p, &mut Vec::new());
                assert_eq!(world.open(&ch, &p), Some(&payload[..]), "{mode:?} rig-{i}");
                // The rig's key speaking as another rig: refused.
                let mut forged = command(runtime::channels::rig_id((i + 1) % 4));
                auth.seal(&ch, &mut forged, &mut Vec::new());
                assert_eq!(
                    world.open(&ch, &forged),
                    None,
                    "{mode:?} rig-{i} as another"
                );
            }
        }
    }

    #[test]
    fn a_keystore_must_cover_the_team_and_no_auth_takes_no_keys() {
        let dir = tempfile::tempdir().unwrap();
        let ks = dir.path().join("ks");
        comms::roster::write_keystore(&ks, &runtime::channels::run_participants(2)).unwrap();
        let mut a = args();
        a.keys = Some(ks.clone());
        let e = prepare(&mut a, false, 4, false, dir.path()).unwrap_err();
        assert!(e.to_string().contains("no participant robot-2"), "{e}");
        let t = prepare(&mut a, false, 2, false, dir.path()).unwrap();
        assert!(matches!(
            t,
            RunTrust::Signed {
                generated: None,
                ..
            }
        ));
        let e = prepare(&mut a, true, 2, false, dir.path()).unwrap_err();
        assert!(e.to_string().contains("--no-auth"), "{e}");
        let mut off = args();
        assert!(matches!(
            prepare(&mut off, true, 2, false, dir.path()).unwrap(),
            RunTrust::Off
        ));
        assert_eq!(off.keys, None);
    }
}
