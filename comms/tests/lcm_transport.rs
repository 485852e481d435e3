//! Two LCM endpoints in one process over real UDP multicast (`ttl=0`: nothing leaves this
//! machine). Needs a multicast route; most machines have one through their default route. Where
//! there is none, liblcm refuses to open the URL and these tests print how to add one
//! (`ip route add 224.0.0.0/4 dev lo`) and pass without running — except under CI (`CI` set),
//! where they fail instead, so CI cannot skip them silently.
#![cfg(feature = "lcm")]

use comms::lcm::{LcmBus, LcmConfig};
use comms::wire::{Header, encode_message};
use comms::*;
use std::time::{Duration, Instant};

/// A config whose channels no other test (or process) uses.
fn config(test: &str) -> LcmConfig {
    LcmConfig {
        channel_prefix: format!("T{}_{test}/", std::process::id()),
        ..LcmConfig::default()
    }
}

fn open(id: RobotId, cfg: &LcmConfig) -> Option<LcmBus> {
    match LcmBus::new(id, cfg) {
        Ok(b) => Some(b),
        Err(e) if std::env::var_os("CI").is_none() => {
            eprintln!(
                "SKIPPED: {e}. Add a multicast route (`ip route add 224.0.0.0/4 dev lo`) to run \
                 the LCM transport tests."
            );
            None
        }
        Err(e) => panic!("LCM transport must run in CI: {e}"),
    }
}

/// Polls `rx` until `n` messages arrived or 3 s passed.
fn collect(rx: &mut dyn Receiver, n: usize) -> Vec<Envelope> {
    let t0 = Instant::now();
    let mut out = Vec::new();
    while out.len() < n && t0.elapsed() < Duration::from_secs(3) {
        match rx.try_recv() {
            Some(e) => out.push(e),
            None => std::thread::sleep(Duration::from_millis(2)),
        }
    }
    out
}

/// Waits until the receive side has seen `n` packets, so counters can be checked.
fn wait_received(bus: &LcmBus, n: u64) {
    let t0 = Instant::now();
    while bus.stats().received < n && t0.elapsed() < Duration::from_secs(3) {
        std::thread::sleep(Duration::from_millis(2));
    }
}

fn claim(round: u32, slot: usize) -> Message {
    Message::PositionClaim(PositionClaim {
        round,
        slot,
        position: 0.25 * slot as f64,
    })
}

fn status(robot: RobotId, stamp: f64) -> Message {
    Message::RobotStatus(RobotStatusMsg {
        robot,
        stamp,
        mode: Mode::Contact,
        formation: Some(u64::MAX),
        in_contact: true,
        near_target: false,
        f_des: 2.5,
        f_meas: 2.4,
        pose: [1.0, -2.0, 0.5],
        lateral_error: 0.0,
        orientation_error: 0.0,
        allocation_infeasible: false,
        standstill: Some(StandstillKind::Workspace),
    })
}

#[test]
fn two_endpoints_exchange_every_message_kind() {
    let cfg = config("kinds");
    let (Some(mut a), Some(mut b)) = (open(1, &cfg), open(2, &cfg)) else {
        return;
    };
    a.set_clock(|| 42.5);
    let mut rx = b.subscribe("ROBOT_STATUS").unwrap();
    let mut rx_neg = b.subscribe("ORG_NEGOTIATION").unwrap();
    let mut rx_self = a.subscribe("ROBOT_STATUS").unwrap();
    let s = status(1, 0.1);
    assert_eq!(a.publish("ROBOT_STATUS", s.clone()).unwrap(), 0);
    let got = collect(rx.as_mut(), 1);
    assert_eq!(got.len(), 1, "nothing arrived; stats {:?}", b.stats());
    assert_eq!(
        got[0],
        Envelope {
            sender: 1,
            seq: 0,
            channel: "ROBOT_STATUS".into(),
            sent_at: 42.5,
            msg: s
        }
    );
    // Multicast loops back: the publisher's own subscription sees it too.
    assert_eq!(collect(rx_self.as_mut(), 1).len(), 1);
    // Several types on one channel, told apart by fingerprint.
    let neg = vec![
        Message::FormationProposal(FormationProposal {
            round: 7,
            positions: vec![0.1, 0.9, 1.7],
            targets: vec![[0.0, 1.0], [1.0, 0.0], [2.0, 2.0]],
            cost: f64::INFINITY,
            feasible: false,
            margin: f64::NEG_INFINITY,
            robot_position: [0.5, 0.5],
            have: vec![1, 2, 3],
        }),
        Message::Agreement(Agreement {
            round: 7,
            chosen: 3,
            digest: 0xfeed_f00d_dead_beef,
            assignment: vec![2, 0, 1],
            have: vec![2],
            decided_at: 3.25,
        }),
        claim(7, 2),
    ];
    for m in &neg {
        a.publish("ORG_NEGOTIATION", m.clone()).unwrap();
    }
    let got: Vec<Message> = collect(rx_neg.as_mut(), 3)
        .into_iter()
        .map(|e| e.msg)
        .collect();
    assert_eq!(got, neg);
    assert_eq!(b.stats().bad_packets(), 0);
}

#[test]
fn bad_packets_are_counted_and_dropped() {
    let cfg = config("bad");
    let (Some(mut a), Some(mut b)) = (open(1, &cfg), open(2, &cfg)) else {
        return;
    };
    let mut rx = b.subscribe("ROBOT_STATUS").unwrap();
    let good = encode_message(
        &Header {
            sender: 1,
            session: 9,
            seq: 0,
            sent_at: 0.0,
        },
        &status(1, 0.0),
    )
    .unwrap();
    a.publish_raw("ROBOT_STATUS", b"hello, not ours").unwrap();
    a.publish_raw("ROBOT_STATUS", &good[..good.len() - 3])
        .unwrap();
    let mut nan = good.clone();
    nan[8 + 32 + 8..8 + 32 + 16].copy_from_slice(&f64::NAN.to_be_bytes());
    a.publish_raw("ROBOT_STATUS", &nan).unwrap();
    a.publish_raw("ROBOT_STATUS", &[]).unwrap();
    a.publish_raw("ROBOT_STATUS", &good).unwrap();
    let got = collect(rx.as_mut(), 1);
    wait_received(&b, 5);
    assert_eq!(got.len(), 1);
    assert_eq!(got[0].msg, status(1, 0.0));
    let s = b.stats();
    assert_eq!((s.foreign, s.malformed, s.delivered), (1, 3, 1), "{s:?}");
    assert!(rx.try_recv().is_none());
}

#[test]
fn duplicated_and_reordered_packets_are_harmless() {
    let cfg = config("dup");
    let (Some(mut a), Some(mut b)) = (open(1, &cfg), open(2, &cfg)) else {
        return;
    };
    let mut rx_state = b.subscribe("ROBOT_STATUS").unwrap();
    let mut rx_event = b.subscribe("ORG_NEGOTIATION").unwrap();
    let packet = |seq: u64, m: &Message| {
        let h = Header {
            sender: 5,
            session: 77,
            seq,
            sent_at: seq as f64,
        };
        encode_message(&h, m).unwrap()
    };
    // States 1, 3, 3 (duplicate), 2 (late), 4: only 1, 3, 4 are delivered.
    for seq in [1u64, 3, 3, 2, 4] {
        a.publish_raw("ROBOT_STATUS", &packet(seq, &status(5, seq as f64)))
            .unwrap();
    }
    // Events 10, 12, 11 (late), 12 (duplicate): all three distinct ones, in arrival order.
    for seq in [10u64, 12, 11, 12] {
        a.publish_raw("ORG_NEGOTIATION", &packet(seq, &claim(1, seq as usize)))
            .unwrap();
    }
    let states: Vec<u64> = collect(rx_state.as_mut(), 3)
        .iter()
        .map(|e| e.seq)
        .collect();
    let events: Vec<u64> = collect(rx_event.as_mut(), 3)
        .iter()
        .map(|e| e.seq)
        .collect();
    wait_received(&b, 9);
    assert_eq!(states, vec![1, 3, 4]);
    assert_eq!(events, vec![10, 12, 11]);
    let s = b.stats();
    assert_eq!((s.duplicates, s.stale), (2, 1), "{s:?}");
    // The sender restarts: a new session numbers from 0 again and is heard.
    let h = Header {
        sender: 5,
        session: 78,
        seq: 0,
        sent_at: 0.0,
    };
    a.publish_raw(
        "ROBOT_STATUS",
        &encode_message(&h, &status(5, 9.0)).unwrap(),
    )
    .unwrap();
    assert_eq!(collect(rx_state.as_mut(), 1)[0].seq, 0);
}

#[test]
fn prefixes_separate_runs_sharing_a_group() {
    let (Some(mut a), Some(mut b)) = (open(1, &config("run1")), open(2, &config("run2"))) else {
        return;
    };
    let mut rx = b.subscribe("STANDSTILL").unwrap();
    let mut rx_a = a.subscribe("STANDSTILL").unwrap();
    a.publish(
        "STANDSTILL",
        Message::Standstill(StandstillMsg {
            source: 1,
            reason: StandstillReason::External(ExternalSource::Operator),
        }),
    )
    .unwrap();
    assert_eq!(collect(rx_a.as_mut(), 1).len(), 1);
    std::thread::sleep(Duration::from_millis(50));
    assert!(rx.try_recv().is_none());
}

fn keyed(id: RobotId, cfg: &LcmConfig, key: Option<&[u8]>) -> Option<LcmBus> {
    open(id, cfg)?; // skips (or fails under CI) where multicast does not work
    Some(LcmBus::with_key(id, cfg, key.map(|k| comms::auth::RunKey::new(k).unwrap())).unwrap())
}

/// A standstill told apart from others by `n`.
fn standstill(n: u32) -> Message {
    Message::Standstill(StandstillMsg {
        source: 1,
        reason: StandstillReason::Overrun {
            consecutive: n,
            lateness_s: 0.0,
        },
    })
}

/// With a key: packets of the same key arrive; a forged packet (no key), one signed with
/// another key and one altered on the way are counted per claimed sender and dropped.
#[test]
fn keyed_endpoints_drop_what_does_not_authenticate() {
    let cfg = config("key");
    let k1 = [1u8; 32];
    let k2 = [2u8; 32];
    let (Some(mut a), Some(mut b), Some(mut other), Some(mut plain)) = (
        keyed(1, &cfg, Some(&k1)),
        keyed(2, &cfg, Some(&k1)),
        keyed(2000, &cfg, Some(&k2)),
        keyed(7, &cfg, None),
    ) else {
        return;
    };
    assert!(a.is_keyed() && !plain.is_keyed());
    let mut rx = b.subscribe("STANDSTILL").unwrap();
    let mut rx_plain = plain.subscribe("STANDSTILL").unwrap();
    other.publish("STANDSTILL", standstill(1)).unwrap();
    plain.publish("STANDSTILL", standstill(2)).unwrap();
    // A genuine packet with one value of the reason changed (the tag no longer fits).
    let h = Header {
        sender: 1,
        session: a.session(),
        seq: 99,
        sent_at: 0.0,
    };
    let mut forged = encode_message(&h, &standstill(3)).unwrap();
    let tag = comms::auth::RunKey::new(&k1)
        .unwrap()
        .tag(&format!("{}STANDSTILL", cfg.channel_prefix), &forged);
    let n = forged.len();
    // The reason's count (`counts[0]`, before `counts[1]` and `values[3]`: 8 + 24 bytes from
    // the end), changed to another valid one: only the tag tells.
    forged[n - 33] ^= 1;
    forged.extend_from_slice(&tag);
    plain.publish_raw("STANDSTILL", &forged).unwrap();
    a.publish("STANDSTILL", standstill(3)).unwrap();
    let got = collect(rx.as_mut(), 1);
    wait_received(&b, 4);
    assert_eq!(got.len(), 1);
    assert_eq!(got[0].msg, standstill(3));
    assert_eq!(got[0].sender, 1);
    std::thread::sleep(Duration::from_millis(30));
    assert!(rx.try_recv().is_none());
    let s = b.stats();
    assert_eq!((s.unauthenticated, s.delivered), (3, 1), "{s:?}");
    let f = b.auth_failures();
    assert_eq!(f.by_sender.get(&2000), Some(&1), "{f:?}");
    assert_eq!(f.by_sender.get(&7), Some(&1), "{f:?}");
    assert_eq!(f.by_sender.get(&1), Some(&1), "{f:?}");
    assert!(
        f.summary()
            .contains("1 packets from sender 2000 failed authentication"),
        "{}",
        f.summary()
    );
    // A receiver without a key sees the tagged packets as such, not as junk.
    wait_received(&plain, 4);
    let got: Vec<Message> = collect(rx_plain.as_mut(), 1)
        .into_iter()
        .map(|e| e.msg)
        .collect();
    assert_eq!(got, vec![standstill(2)]);
    assert!(plain.stats().tagged_without_key >= 3, "{:?}", plain.stats());
}

/// Two launches on the same prefix once mixed. Endpoints with a run id take only their run's
/// packets.
#[test]
fn run_ids_separate_runs_on_the_same_prefix() {
    let base = config("runid");
    let run = |id| LcmConfig {
        run_id: Some(id),
        ..base.clone()
    };
    let (Some(mut a1), Some(mut b1), Some(mut a2)) =
        (open(1, &run(11)), open(2, &run(11)), open(1, &run(22)))
    else {
        return;
    };
    assert_eq!(comms::lcm::run_id_of(a1.session()), 11);
    let mut rx = b1.subscribe("STANDSTILL").unwrap();
    a2.publish("STANDSTILL", standstill(22)).unwrap();
    a1.publish("STANDSTILL", standstill(11)).unwrap();
    let got = collect(rx.as_mut(), 1);
    wait_received(&b1, 2);
    std::thread::sleep(Duration::from_millis(30));
    assert_eq!(got.len(), 1);
    assert_eq!(got[0].msg, standstill(11));
    assert!(rx.try_recv().is_none());
    assert_eq!(b1.stats().other_run, 1, "{:?}", b1.stats());
}

/// One packet with the world's id and a new session, or a sequence number of 2^62, once made
/// receivers drop the world's genuine packets for the rest of the run.
#[test]
fn a_stray_session_or_jump_does_not_silence_a_sender() {
    let cfg = config("stray");
    let (Some(mut world), Some(mut attacker), Some(mut b)) =
        (open(2000, &cfg), open(9, &cfg), open(2, &cfg))
    else {
        return;
    };
    let mut rx = b.subscribe("STANDSTILL").unwrap();
    world.publish("STANDSTILL", standstill(100)).unwrap();
    assert_eq!(collect(rx.as_mut(), 1).len(), 1);
    for (session, seq) in [(world.session() ^ 1, 0), (world.session(), 1u64 << 62)] {
        let h = Header {
            sender: 2000,
            session,
            seq,
            sent_at: 0.0,
        };
        attacker
            .publish_raw("STANDSTILL", &encode_message(&h, &standstill(4)).unwrap())
            .unwrap();
    }
    for k in 1..=5 {
        world.publish("STANDSTILL", standstill(100 + k)).unwrap();
    }
    let got: Vec<Message> = collect(rx.as_mut(), 6)
        .into_iter()
        .map(|e| e.msg)
        .filter(|m| *m != standstill(4))
        .collect();
    assert_eq!(got.len(), 5, "{got:?}");
    assert_eq!(b.stats().implausible, 1, "{:?}", b.stats());
}
