//! The bridge process end to end: synthesized NatNet frames sent over UDP multicast on this
//! machine, malformed datagrams among them, into `cotransport-natnet`; out of it, `TRACKING`
//! over LCM, authenticated as the roster's `world` participant (pair MACs, the default, and
//! Ed25519 signatures) and verified by a receiver of the same run. Skipped (with the reason) where multicast does not work, except under CI (`CI` set).
#![cfg(feature = "lcm")]

use comms::auth::Authenticator;
use comms::lcm::{LcmBus, LcmConfig};
use comms::pairmac::PairKeys;
use comms::roster::{load_private, write_keystore};
use comms::signed::{RunId, Signer, Verifier};
use comms::{Bus, Message};
use mocap::natnet::Version;
use mocap::synth::{SynthBody, SynthFrame, axis_quaternion, frame_datagram};
use runtime::lcm::PacketAuth;
use std::io::Read;
use std::net::{Ipv4Addr, UdpSocket};
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::time::{Duration, Instant};

const GROUP: Ipv4Addr = Ipv4Addr::new(239, 255, 42, 99);
const F: f64 = 10e6;

fn skip_or_panic(e: impl std::fmt::Display) {
    if std::env::var_os("CI").is_none() {
        eprintln!("SKIPPED: {e}. Add a multicast route (`ip route add 224.0.0.0/4 dev lo`).");
        return;
    }
    panic!("the bridge's end-to-end test must run in CI: {e}");
}

fn body(id: i32, x: f32, tracked: bool) -> SynthBody {
    SynthBody {
        id,
        position: [x, 0.05, -0.5],
        orientation: axis_quaternion(1, 0.25),
        tracked,
    }
}

/// The bridge's process, stopped however the test ends.
struct Bridge(std::process::Child);

impl Drop for Bridge {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn natnet_over_udp_in_tracking_with_pair_macs_over_lcm_out() {
    bridge_end_to_end(PacketAuth::PairMac);
}

#[test]
fn natnet_over_udp_in_signed_tracking_over_lcm_out() {
    bridge_end_to_end(PacketAuth::Ed25519);
}

fn bridge_end_to_end(mode: PacketAuth) {
    let dir = tempfile::tempdir().unwrap();
    let keys = dir.path().join("keys");
    let roster = write_keystore(
        &keys,
        &[
            ("world".into(), vec![2000]),
            ("launcher".into(), vec![3000]),
        ],
    )
    .unwrap();
    let run = RunId::random().unwrap();
    // A port of this test's own, so parallel runs and a real Motive on 1511 do not mix.
    let port = 20_000 + (std::process::id() % 10_000) as u16 * 2 + mode as u16;
    let config = dir.path().join("natnet.toml");
    std::fs::write(
        &config,
        format!(
            r#"
[natnet]
version = "4.1"
clock_frequency_hz = {F}
group = "{GROUP}"
port = {port}

[ground]
up_axis = "y"

[output]
max_rate_hz = 1000

[object]
rigid_body = 7

[[robots]]
robot = 0
rigid_body = 3

[[robots]]
robot = 1
rigid_body = 4
"#
        ),
    )
    .unwrap();
    let prefix = format!("NN{}{}/", std::process::id(), mode as u8);
    let cfg = LcmConfig {
        channel_prefix: prefix.clone(),
        run_id: Some(run.session_tag()),
        ..LcmConfig::default()
    };
    let ids = roster.entry("launcher").unwrap().0.ids.clone();
    let key = load_private(&keys, &roster, "launcher").unwrap();
    let roster = Arc::new(roster);
    let verifier = Verifier::new(roster.clone(), run);
    let auth = match mode {
        PacketAuth::Ed25519 => Authenticator::Signed {
            signer: Some(Signer::new("launcher", ids, key, run)),
            verifier,
        },
        PacketAuth::PairMac => Authenticator::PairMac {
            pairs: Arc::new(PairKeys::new(roster, "launcher", &key, run).unwrap()),
            signer: Some(Signer::new("launcher", ids, key, run)),
            verifier,
        },
    };
    let mut rx_bus = match LcmBus::with_auth(3000, &cfg, Some(auth)) {
        Ok(b) => b,
        Err(e) => return skip_or_panic(e),
    };
    let mut rx = rx_bus.subscribe("TRACKING").unwrap();

    let mut child = Bridge(
        Command::new(env!("CARGO_BIN_EXE_cotransport-natnet"))
            .args(["--config", config.to_str().unwrap()])
            .args(["--keys", keys.to_str().unwrap()])
            .args(["--run-id", &run.to_string(), "--prefix", &prefix])
            .args(["--packet-auth", mode.arg()])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let child = &mut child.0;
    let tx = UdpSocket::bind((Ipv4Addr::UNSPECIFIED, 0)).unwrap();
    tx.set_multicast_loop_v4(true).unwrap();
    tx.set_multicast_ttl_v4(0).unwrap();

    // Motive's clock: 5000 s ahead of ours; each frame 3 ms from exposure to transmit.
    let t0 = Instant::now();
    let motive = || 5000.0 + t0.elapsed().as_secs_f64();
    let mut number = 0;
    let mut send = |bodies: Vec<SynthBody>| {
        number += 1;
        let t = motive();
        let f = SynthFrame::new(number, bodies, t - 0.003, t, F);
        tx.send_to(&frame_datagram(&f, Version::V4_1), (GROUP, port))
            .unwrap();
    };
    // Until the bridge is up and its first message arrives.
    let up = Instant::now();
    let mut first = None;
    while first.is_none() && up.elapsed() < Duration::from_secs(20) {
        send(vec![
            body(3, 1.0, true),
            body(4, 2.0, true),
            body(7, 1.5, true),
        ]);
        std::thread::sleep(Duration::from_millis(20));
        first = rx.try_recv();
        if let Ok(Some(st)) = child.try_wait() {
            panic!("the bridge exited early: {st}");
        }
    }
    let first = first.expect("no tracking message from the bridge within 20 s");
    assert_eq!(first.sender, 2000, "the bridge speaks as the world");
    while rx.try_recv().is_some() {}

    // 40 frames at 100 Hz with damage between them; robot 1 lost in the odd ones, the object
    // in every fourth.
    let junk: [&[u8]; 4] = [&[7, 0, 50, 0, 1, 2, 3], &[], &[7, 0, 0, 0], &[1, 0, 0, 0]];
    let mut sent_junk = [0u64; 2];
    for k in 0..40 {
        send(vec![
            body(3, 1.0 + 0.01 * k as f32, true),
            body(4, 2.0, k % 2 == 0),
            body(7, 1.5, k % 4 != 0),
            body(99, 0.0, true),
        ]);
        let j = junk[k % 4];
        tx.send_to(j, (GROUP, port)).unwrap();
        sent_junk[usize::from(j.len() == 4 && j[0] == 1)] += 1;
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_millis(300));
    let mut got = Vec::new();
    while let Some(env) = rx.try_recv() {
        assert_eq!(env.sender, 2000);
        let Message::Tracking(m) = env.msg else {
            panic!("not tracking: {:?}", env.msg);
        };
        got.push((env.sent_at, m));
    }
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let st = child.wait().unwrap();
    let mut log = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut log)
        .unwrap();
    assert!(st.success(), "{st}: {log}");

    // Loopback loses nothing: every frame came through, in order.
    assert_eq!(got.len(), 40, "{log}");
    for (k, (sent_at, m)) in got.iter().enumerate() {
        let r0 = m
            .robots
            .iter()
            .find(|r| r.robot == 0)
            .expect("robot 0 seen");
        // Y up: ground (x, 0.5); heading 0.25.
        assert!(
            (r0.pose[0] - (1.0 + 0.01 * k as f64)).abs() < 1e-5,
            "{k}: {r0:?}"
        );
        assert!((r0.pose[1] - 0.5).abs() < 1e-6 && (r0.pose[2] - 0.25).abs() < 1e-6);
        assert_eq!(
            m.robots.iter().any(|r| r.robot == 1),
            k % 2 == 0,
            "frame {k}"
        );
        assert_eq!(m.object.is_some(), k % 4 != 0, "frame {k}");
        // The stamp is the exposure on the bridge's clock: at least Motive's 3 ms before the
        // bridge sent it, and not much more on an idle loopback.
        let age = sent_at - m.stamp;
        assert!((0.0029..0.25).contains(&age), "frame {k}: age {age}");
        if k > 0 {
            assert!(m.stamp > got[k - 1].1.stamp);
        }
    }
    // The counts printed at the end: the damage dropped and counted, the other message apart.
    let summary = log
        .lines()
        .find(|l| l.starts_with("natnet bridge:"))
        .unwrap_or_else(|| panic!("no summary in {log}"));
    eprintln!("{summary}");
    assert!(
        summary.contains(&format!("{} malformed", sent_junk[0])),
        "{summary}"
    );
    assert!(
        summary.contains(&format!("{} other NatNet messages", sent_junk[1])),
        "{summary}"
    );
    assert!(summary.contains("unmapped rigid bodies {99}"), "{summary}");
    assert!(summary.contains("0 send errors"), "{summary}");
    assert_eq!(rx_bus.stats().unauthenticated, 0);
}
