//! Attacks on per-participant authentication over real LCM multicast (`ttl=0`), as a device on
//! the run's network would try them (docs/comms.md, "Threat model"): forged packets without a
//! key, a key holder speaking as another participant, a recording of an earlier run replayed
//! with the same keys, a replay within the run, a flood from an unknown sender. Each in both
//! modes, pair MACs (launch's default) and Ed25519 signatures per packet. In each, the
//! receiver gets exactly what it gets without the attack, and every refused packet is counted
//! under the sender it claimed. Skipped (with the reason) where multicast does not work, except
//! under CI (`CI` set).
#![cfg(feature = "lcm")]

use comms::auth::Authenticator;
use comms::lcm::{LcmBus, LcmConfig, RawPacket};
use comms::pairmac::PairKeys;
use comms::roster::{Roster, load_private, write_keystore};
use comms::signed::{RunId, Signer, Verifier};
use comms::wire::{Header, encode_message};
use comms::*;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

const WORLD: RobotId = 2000;
const ROBOT0: RobotId = 100;
const ROBOT1: RobotId = 101;

/// How the participants authenticate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    PairMac,
    Ed25519,
}

const MODES: [Mode; 2] = [Mode::PairMac, Mode::Ed25519];

fn config(test: &str, run: RunId, mode: Mode) -> LcmConfig {
    LcmConfig {
        channel_prefix: format!("S{}_{test}_{mode:?}/", std::process::id()),
        run_id: Some(run.session_tag()),
        ..LcmConfig::default()
    }
}

/// A keystore of the world and two robots.
fn keystore(dir: &Path) -> Roster {
    write_keystore(
        dir,
        &[
            ("world".into(), vec![WORLD]),
            ("robot-0".into(), vec![ROBOT0, 1000]),
            ("robot-1".into(), vec![ROBOT1, 1001]),
        ],
    )
    .unwrap()
}

/// Participant `name`'s authenticator in `mode` (its key from keystore `dir`).
fn auth(dir: &Path, roster: &Roster, name: &str, run: RunId, mode: Mode) -> Authenticator {
    let key = load_private(dir, roster, name).unwrap();
    auth_with(roster, name, key, run, mode)
}

fn auth_with(
    roster: &Roster,
    name: &str,
    key: comms::roster::SigningKey,
    run: RunId,
    mode: Mode,
) -> Authenticator {
    let ids = roster.entry(name).unwrap().0.ids.clone();
    let r = Arc::new(roster.clone());
    let verifier = Verifier::new(r.clone(), run);
    match mode {
        Mode::Ed25519 => Authenticator::Signed {
            signer: Some(Signer::new(name, ids, key, run)),
            verifier,
        },
        Mode::PairMac => Authenticator::PairMac {
            pairs: Arc::new(PairKeys::new(r, name, &key, run).unwrap()),
            signer: Some(Signer::new(name, ids, key, run)),
            verifier,
        },
    }
}

fn skip_or_panic(e: impl std::fmt::Display) -> Option<LcmBus> {
    if std::env::var_os("CI").is_none() {
        eprintln!("SKIPPED: {e}. Add a multicast route (`ip route add 224.0.0.0/4 dev lo`).");
        return None;
    }
    panic!("LCM transport must run in CI: {e}");
}

/// Participant `name`'s endpoint `id` of run `run`.
fn endpoint(
    dir: &Path,
    roster: &Roster,
    name: &str,
    id: RobotId,
    run: RunId,
    cfg: &LcmConfig,
    mode: Mode,
) -> Option<LcmBus> {
    match LcmBus::with_auth(id, cfg, Some(auth(dir, roster, name, run, mode))) {
        Ok(b) => Some(b),
        Err(e) => skip_or_panic(e),
    }
}

/// A keyless device on the same channels: `publish_raw` sends its bytes as they are.
fn attacker(cfg: &LcmConfig) -> Option<LcmBus> {
    let cfg = LcmConfig {
        run_id: None,
        ..cfg.clone()
    };
    match LcmBus::new(7777, &cfg) {
        Ok(b) => Some(b),
        Err(e) => skip_or_panic(e),
    }
}

fn frame(stamp: f64) -> Message {
    Message::Tracking(TrackingMsg {
        stamp,
        object: Some([9.0, 9.0, 0.0]),
        robots: Vec::new(),
    })
}

fn status(robot: u32, stamp: f64) -> Message {
    Message::RobotStatus(RobotStatusMsg {
        robot,
        stamp,
        mode: comms::Mode::Push,
        formation: Some(1),
        in_contact: true,
        near_target: true,
        f_des: 1.0,
        f_meas: 1.0,
        pose: [0.0; 3],
        lateral_error: 0.0,
        orientation_error: 0.0,
        allocation_infeasible: false,
        standstill: None,
    })
}

fn standstill(source: RobotId) -> Message {
    Message::Standstill(StandstillMsg {
        source,
        reason: StandstillReason::External(ExternalSource::Operator),
    })
}

/// Bytes of `msg` as sent by `sender`, sealed by `signer` (or not) for `wire` channel.
/// The session carries the run's tag, as the genuine sender's does: only authentication can
/// refuse the packet.
fn craft(
    run: RunId,
    sender: RobotId,
    seq: u64,
    msg: &Message,
    signer: Option<&Authenticator>,
    wire: &str,
) -> Vec<u8> {
    let h = Header {
        sender,
        session: comms::sequence::session_for(Some(run.session_tag()), 0xbad0 + u64::from(sender)),
        seq,
        sent_at: 1e9,
    };
    let mut b = encode_message(&h, msg).unwrap();
    if let Some(s) = signer {
        s.seal(wire, &mut b, &mut Vec::new());
    }
    b
}

/// Everything `rx` delivers until `quiet` passes without a message.
fn drain(rx: &mut dyn Receiver, quiet: Duration) -> Vec<Envelope> {
    let mut out = Vec::new();
    let mut last = Instant::now();
    while last.elapsed() < quiet {
        match rx.try_recv() {
            Some(e) => {
                out.push(e);
                last = Instant::now();
            }
            None => std::thread::sleep(Duration::from_millis(1)),
        }
    }
    out
}

/// What the genuine sender's stream looks like at the receiver: (sender, stamp).
fn seen(envs: &[Envelope]) -> Vec<(RobotId, f64)> {
    envs.iter()
        .map(|e| match &e.msg {
            Message::Tracking(t) => (e.sender, t.stamp),
            Message::RobotStatus(s) => (e.sender, s.stamp),
            Message::Standstill(_) => (e.sender, -1.0),
            _ => (e.sender, f64::NAN),
        })
        .collect()
}

fn pace() {
    std::thread::sleep(Duration::from_micros(300));
}

#[test]
fn forged_packets_without_a_key_are_refused_and_counted_per_claimed_sender() {
    MODES.into_iter().for_each(forged_packets_without_a_key);
}

fn forged_packets_without_a_key(mode: Mode) {
    let dir = tempfile::tempdir().unwrap();
    let roster = keystore(dir.path());
    let run = RunId::random().unwrap();
    let cfg = config("forge", run, mode);
    let Some(mut world) = endpoint(dir.path(), &roster, "world", WORLD, run, &cfg, mode) else {
        return;
    };
    let Some(mut robot) = endpoint(dir.path(), &roster, "robot-0", ROBOT0, run, &cfg, mode) else {
        return;
    };
    let trailer = auth(dir.path(), &roster, "world", run, mode).trailer_len();
    let Some(mut evil) = attacker(&cfg) else {
        return;
    };
    let mut rx = robot.subscribe("TRACKING").unwrap();
    let mut rx_stop = robot.subscribe("STANDSTILL").unwrap();
    let wire = format!("{}TRACKING", cfg.channel_prefix);
    for k in 0..100u64 {
        world.publish("TRACKING", frame(k as f64 * 0.02)).unwrap();
        // The world's id, the object at the path's end, a far-future stamp: unsigned, then
        // with junk where the signature or the tags go.
        let mut forged = craft(run, WORLD, 10_000 + k, &frame(1e6), None, &wire);
        evil.publish_raw("TRACKING", &forged).unwrap();
        forged.extend(std::iter::repeat_n(0x5a, trailer));
        evil.publish_raw("TRACKING", &forged).unwrap();
        let stop = craft(run, ROBOT1, k, &standstill(ROBOT1), None, "x");
        evil.publish_raw("STANDSTILL", &stop).unwrap();
        pace();
    }
    let got = drain(rx.as_mut(), Duration::from_millis(300));
    let want: Vec<(RobotId, f64)> = (0..100).map(|k| (WORLD, k as f64 * 0.02)).collect();
    assert_eq!(seen(&got), want, "exactly the world's frames, in order");
    assert!(drain(rx_stop.as_mut(), Duration::from_millis(50)).is_empty());
    let f = robot.auth_failures();
    assert_eq!(f.by_sender.get(&WORLD), Some(&200), "{f:?}");
    assert_eq!(f.by_sender.get(&ROBOT1), Some(&100), "{f:?}");
    assert_eq!(f.total(), 300);
}

#[test]
fn a_key_holder_can_speak_only_as_itself() {
    MODES.into_iter().for_each(a_key_holder_speaks_as_itself);
}

fn a_key_holder_speaks_as_itself(mode: Mode) {
    let dir = tempfile::tempdir().unwrap();
    let roster = keystore(dir.path());
    let run = RunId::random().unwrap();
    let cfg = config("holder", run, mode);
    let Some(mut world) = endpoint(dir.path(), &roster, "world", WORLD, run, &cfg, mode) else {
        return;
    };
    let Some(mut robot0) = endpoint(dir.path(), &roster, "robot-0", ROBOT0, run, &cfg, mode) else {
        return;
    };
    let Some(mut evil) = attacker(&cfg) else {
        return;
    };
    // Robot 1's key, stolen (or robot 1 compromised).
    let stolen = auth(dir.path(), &roster, "robot-1", run, mode);
    // An endpoint cannot even be opened under another participant's id.
    let e = LcmBus::with_auth(ROBOT0, &cfg, Some(stolen.clone()))
        .err()
        .expect("robot-1's key does not open robot 0's endpoint");
    assert!(e.to_string().contains("robot-1"), "{e}");
    let mut rx_t = robot0.subscribe("TRACKING").unwrap();
    let mut rx_s = robot0.subscribe("ROBOT_STATUS").unwrap();
    let (wt, ws) = (
        format!("{}TRACKING", cfg.channel_prefix),
        format!("{}ROBOT_STATUS", cfg.channel_prefix),
    );
    for k in 0..100u64 {
        let t = k as f64 * 0.02;
        world.publish("TRACKING", frame(t)).unwrap();
        robot0.publish("ROBOT_STATUS", status(0, t)).unwrap();
        // As the world, and as robot 0 (a status about robot 0, from robot 0's id).
        let as_world = craft(run, WORLD, 50_000 + k, &frame(1e6), Some(&stolen), &wt);
        evil.publish_raw("TRACKING", &as_world).unwrap();
        let as_robot0 = craft(run, ROBOT0, 50_000 + k, &status(0, 1e6), Some(&stolen), &ws);
        evil.publish_raw("ROBOT_STATUS", &as_robot0).unwrap();
        pace();
    }
    // What robot 1's key may say: robot 1's own status, under its own id.
    let own = craft(run, ROBOT1, 0, &status(1, 5.0), Some(&stolen), &ws);
    evil.publish_raw("ROBOT_STATUS", &own).unwrap();
    let frames = drain(rx_t.as_mut(), Duration::from_millis(300));
    let want: Vec<(RobotId, f64)> = (0..100).map(|k| (WORLD, k as f64 * 0.02)).collect();
    assert_eq!(seen(&frames), want);
    let statuses = drain(rx_s.as_mut(), Duration::from_millis(100));
    let mut want: Vec<(RobotId, f64)> = (0..100).map(|k| (ROBOT0, k as f64 * 0.02)).collect();
    want.push((ROBOT1, 5.0));
    assert_eq!(seen(&statuses), want);
    let f = robot0.auth_failures();
    assert_eq!(f.by_sender.get(&WORLD), Some(&100), "{f:?}");
    assert_eq!(f.by_sender.get(&ROBOT0), Some(&100), "{f:?}");
    assert_eq!(f.total(), 200);
}

/// Sends `n` frames from the world and statuses from robot 0 in run `run`; returns what the
/// recorder's tap saw (the raw packets, as a recording holds them).
fn record_run(
    dir: &Path,
    roster: &Roster,
    run: RunId,
    cfg: &LcmConfig,
    n: u64,
    mode: Mode,
) -> Vec<RawPacket> {
    let (Some(mut world), Some(mut robot0)) = (
        endpoint(dir, roster, "world", WORLD, run, cfg, mode),
        endpoint(dir, roster, "robot-0", ROBOT0, run, cfg, mode),
    ) else {
        return Vec::new();
    };
    let mut tap = world.tap();
    for k in 0..n {
        world.publish("TRACKING", frame(1000.0 + k as f64)).unwrap();
        robot0.publish("STANDSTILL", standstill(ROBOT0)).unwrap();
        pace();
    }
    let mut out = Vec::new();
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_millis(300) {
        while let Some(p) = tap.try_recv() {
            out.push(p);
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    out
}

#[test]
fn a_recording_of_an_earlier_run_replayed_with_the_same_keys_is_refused() {
    MODES.into_iter().for_each(an_earlier_run_replayed);
}

fn an_earlier_run_replayed(mode: Mode) {
    let dir = tempfile::tempdir().unwrap();
    let roster = keystore(dir.path());
    let earlier = RunId::random().unwrap();
    // The same upper bits, so the sessions' run tags agree: only the signature tells the runs
    // apart.
    let mut now = earlier;
    now.0[15] ^= 1;
    let cfg = config("replay_runs", now, mode);
    let old = record_run(dir.path(), &roster, earlier, &cfg, 50, mode);
    if old.is_empty() {
        return;
    }
    assert_eq!(old.len(), 100, "the earlier run's packets were recorded");
    let Some(mut world) = endpoint(dir.path(), &roster, "world", WORLD, now, &cfg, mode) else {
        return;
    };
    let Some(mut robot1) = endpoint(dir.path(), &roster, "robot-1", ROBOT1, now, &cfg, mode) else {
        return;
    };
    let Some(mut evil) = attacker(&cfg) else {
        return;
    };
    let mut rx_t = robot1.subscribe("TRACKING").unwrap();
    let mut rx_s = robot1.subscribe("STANDSTILL").unwrap();
    for (k, p) in old.iter().enumerate() {
        if k % 2 == 0 {
            world.publish("TRACKING", frame(k as f64 * 0.01)).unwrap();
        }
        let ch = p.channel.strip_prefix(cfg.channel_prefix.as_str()).unwrap();
        evil.publish_raw(ch, &p.data).unwrap();
        pace();
    }
    let frames = drain(rx_t.as_mut(), Duration::from_millis(300));
    let want: Vec<(RobotId, f64)> = (0..50).map(|k| (WORLD, k as f64 * 0.02)).collect();
    assert_eq!(seen(&frames), want);
    assert!(drain(rx_s.as_mut(), Duration::from_millis(50)).is_empty());
    let f = robot1.auth_failures();
    assert_eq!(f.by_sender.get(&WORLD), Some(&50), "{f:?}");
    assert_eq!(f.by_sender.get(&ROBOT0), Some(&50), "{f:?}");
}

#[test]
fn a_replay_within_the_run_is_delivered_once() {
    MODES.into_iter().for_each(a_replay_within_the_run);
}

fn a_replay_within_the_run(mode: Mode) {
    let dir = tempfile::tempdir().unwrap();
    let roster = keystore(dir.path());
    let run = RunId::random().unwrap();
    let cfg = config("replay_within", run, mode);
    let Some(mut robot1) = endpoint(dir.path(), &roster, "robot-1", ROBOT1, run, &cfg, mode) else {
        return;
    };
    let mut rx_t = robot1.subscribe("TRACKING").unwrap();
    let mut rx_s = robot1.subscribe("STANDSTILL").unwrap();
    let genuine = record_run(dir.path(), &roster, run, &cfg, 30, mode);
    if genuine.is_empty() {
        return;
    }
    let first_t = drain(rx_t.as_mut(), Duration::from_millis(100));
    let first_s = drain(rx_s.as_mut(), Duration::from_millis(50));
    assert_eq!(first_t.len(), 30);
    assert_eq!(first_s.len(), 30);
    let Some(mut evil) = attacker(&cfg) else {
        return;
    };
    // Every packet again, twice, the second time backwards.
    for p in genuine.iter().chain(genuine.iter().rev()) {
        let ch = p.channel.strip_prefix(cfg.channel_prefix.as_str()).unwrap();
        evil.publish_raw(ch, &p.data).unwrap();
        pace();
    }
    assert!(drain(rx_t.as_mut(), Duration::from_millis(300)).is_empty());
    assert!(drain(rx_s.as_mut(), Duration::from_millis(50)).is_empty());
    let st = robot1.stats();
    assert_eq!(st.duplicates + st.stale, 120, "{st:?}");
    assert!(
        robot1.auth_failures().is_empty(),
        "replays carry valid signatures"
    );
}

#[test]
fn a_flood_from_an_unknown_sender_changes_nothing_and_is_counted() {
    MODES.into_iter().for_each(a_flood_from_an_unknown_sender);
}

fn a_flood_from_an_unknown_sender(mode: Mode) {
    let dir = tempfile::tempdir().unwrap();
    let roster = keystore(dir.path());
    let run = RunId::random().unwrap();
    let cfg = config("flood", run, mode);
    let Some(mut world) = endpoint(dir.path(), &roster, "world", WORLD, run, &cfg, mode) else {
        return;
    };
    let Some(mut robot0) = endpoint(dir.path(), &roster, "robot-0", ROBOT0, run, &cfg, mode) else {
        return;
    };
    let Some(mut evil) = attacker(&cfg) else {
        return;
    };
    let mut rx = robot0.subscribe("TRACKING").unwrap();
    let wire = format!("{}TRACKING", cfg.channel_prefix);
    // A key of its own, in no roster of the run (its own roster lists the run's participants
    // and itself, so its pair-MAC trailer has a tag for each of them).
    let key = comms::roster::new_key().unwrap();
    let mut entries: Vec<_> = (0..roster.len())
        .map(|i| {
            let (name, k) = roster.at(i);
            (
                name.to_owned(),
                roster.entry(name).unwrap().0.ids.clone(),
                *k,
            )
        })
        .collect();
    entries.push(("stranger".into(), vec![9999], key.verifying_key()));
    let own = Roster::from_keys(entries).unwrap();
    let stranger = auth_with(&own, "stranger", key, run, mode);
    let mut sent = 0u64;
    for k in 0..100u64 {
        world.publish("TRACKING", frame(k as f64 * 0.02)).unwrap();
        for j in 0..20 {
            let p = craft(run, 9999, k * 20 + j, &frame(1e6), Some(&stranger), &wire);
            evil.publish_raw("TRACKING", &p).unwrap();
            sent += 1;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    let got = drain(rx.as_mut(), Duration::from_millis(300));
    let want: Vec<(RobotId, f64)> = (0..100).map(|k| (WORLD, k as f64 * 0.02)).collect();
    assert_eq!(seen(&got), want);
    let f = robot0.auth_failures();
    assert_eq!(f.by_sender.keys().copied().collect::<Vec<_>>(), vec![9999]);
    assert_eq!(f.total(), robot0.stats().unauthenticated);
    // liblcm may drop some of a flood at the socket; what arrived was counted.
    let refused = f.by_sender[&9999];
    assert!(refused > sent / 2 && refused <= sent, "{refused} of {sent}");
}
