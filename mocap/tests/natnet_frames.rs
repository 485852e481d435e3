//! The NatNet parser and the bridge against synthesized frames (`mocap::synth`, written from
//! the protocol's layout): every section walked, every truncation and random damage a typed
//! error, the mapping, the world frame, dropouts, ordering, pacing and stamps.

use mocap::natnet::{NatNetError, Version, parse_frame};
use mocap::synth::{SynthBody, SynthFrame, axis_quaternion, frame_datagram};
use mocap::{Bridge, BridgeConfig, Skip};
use proptest::prelude::*;

const F: f64 = 10e6;
const V40: Version = Version { major: 4, minor: 0 };

fn body(id: i32, position: [f32; 3], yaw: f64, tracked: bool) -> SynthBody {
    SynthBody {
        id,
        position,
        orientation: axis_quaternion(1, yaw),
        tracked,
    }
}

fn cluttered(number: i32) -> SynthFrame {
    let mut f = SynthFrame::new(
        number,
        vec![
            body(1, [0.5, 0.1, -1.0], 0.3, true),
            body(2, [1.5, 0.1, -2.0], -1.2, false),
            body(10, [1.0, 0.2, -1.5], 0.0, true),
        ],
        100.0,
        100.004,
        F,
    );
    f.clutter = true;
    f
}

#[test]
fn every_version_round_trips_past_the_sections_it_does_not_keep() {
    for v in [
        Version::V3_0,
        V40,
        Version::V4_1,
        Version { major: 4, minor: 2 },
    ] {
        let f = cluttered(42);
        let got = parse_frame(&frame_datagram(&f, v), v).unwrap();
        assert_eq!(got.number, 42);
        assert_eq!(got.rigid_bodies.len(), 3, "{v}");
        for (g, w) in got.rigid_bodies.iter().zip(&f.bodies) {
            assert_eq!(
                (g.id, g.position, g.orientation, g.tracked),
                (w.id, w.position, w.orientation, w.tracked)
            );
        }
        assert_eq!(got.stamps.timestamp, 100.0);
        assert_eq!(
            [
                got.stamps.mid_exposure,
                got.stamps.data_received,
                got.stamps.transmit
            ],
            f.ticks
        );
    }
}

#[test]
fn the_wrong_version_is_a_typed_error_not_a_wrong_frame() {
    let f = cluttered(1);
    for (sent, read) in [
        (Version::V4_1, V40),
        (V40, Version::V4_1),
        (Version::V3_0, Version::V4_1),
    ] {
        assert!(
            parse_frame(&frame_datagram(&f, sent), read).is_err(),
            "{sent} read as {read}"
        );
    }
}

#[test]
fn every_truncation_is_refused() {
    for v in [Version::V3_0, Version::V4_1] {
        let d = frame_datagram(&cluttered(7), v);
        for cut in 0..d.len() {
            let mut t = d[..cut].to_vec();
            // With the header's length fixed up too, so the walk itself finds the cut.
            if t.len() >= 4 {
                let n = (t.len() - 4) as u16;
                t[2..4].copy_from_slice(&n.to_le_bytes());
            }
            assert!(
                parse_frame(&t, v).is_err(),
                "{v}: cut at {cut} of {}",
                d.len()
            );
            assert!(parse_frame(&d[..cut], v).is_err());
        }
        let mut long = d.clone();
        long.push(0);
        let n = (long.len() - 4) as u16;
        long[2..4].copy_from_slice(&n.to_le_bytes());
        assert_eq!(parse_frame(&long, v), Err(NatNetError::Trailing(1)));
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        let _ = parse_frame(&bytes, Version::V4_1);
        let _ = parse_frame(&bytes, Version::V3_0);
    }

    #[test]
    fn damaged_frames_never_panic_and_are_counted(
        flips in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8),
        v41 in any::<bool>(),
    ) {
        let v = if v41 { Version::V4_1 } else { Version::V3_0 };
        let mut d = frame_datagram(&cluttered(9), v);
        for (i, x) in &flips {
            let k = i.index(d.len());
            d[k] ^= x;
        }
        let mut b = Bridge::new(config(if v41 { "4.1" } else { "3.0" }, ""));
        let r = b.on_datagram(&d, 1.0);
        let s = b.stats();
        prop_assert_eq!(s.datagrams, 1);
        // Exactly one outcome is counted.
        prop_assert_eq!(
            s.not_frames + s.malformed + s.no_clock_stamps + s.implausible_latency + s.published,
            1
        );
        if let Ok(m) = r {
            prop_assert!(m.stamp.is_finite());
            for p in m.robots.iter().map(|r| r.pose).chain(m.object) {
                prop_assert!(p.iter().all(|x| x.is_finite()));
            }
        }
    }
}

fn config(version: &str, extra: &str) -> mocap::Checked {
    BridgeConfig::from_toml_str(&format!(
        r#"
[natnet]
version = "{version}"
clock_frequency_hz = {F}

[ground]
up_axis = "y"
world_from_motive = [1.0, 0.0, 1.5707963267948966]

[object]
rigid_body = 10
offset = [0.1, 0.0, 0.0]

[[robots]]
robot = 0
rigid_body = 1

[[robots]]
robot = 3
rigid_body = 2
{extra}
"#
    ))
    .unwrap()
}

#[test]
fn bodies_become_robots_and_the_object_in_the_world_and_dropouts_stay_dropouts() {
    let mut b = Bridge::new(config("4.1", ""));
    let f = cluttered(5);
    // Received 1 ms after Motive sent it.
    let m = b
        .on_datagram(&frame_datagram(&f, Version::V4_1), 50.0)
        .unwrap();
    // Robot 0: ground (0.5, 1.0) heading 0.3; the world is the ground turned 90° about
    // (1, 0): (1 − 1.0, 0.5), heading 0.3 + π/2.
    assert_eq!(m.robots.len(), 1, "robot 3's body is not tracked: absent");
    let r = m.robots[0];
    assert_eq!(r.robot, 0);
    let want = [0.0, 0.5, 0.3 + std::f64::consts::FRAC_PI_2];
    for k in 0..3 {
        assert!(
            (r.pose[k] - want[k]).abs() < 1e-6,
            "{:?} vs {want:?}",
            r.pose
        );
    }
    // The object: ground (1.0, 1.5) heading 0, offset 0.1 along its x → world (1 − 1.5,
    // 1.0 + 0.1), heading π/2.
    let o = m.object.unwrap();
    let want = [-0.5, 1.1, std::f64::consts::FRAC_PI_2];
    for k in 0..3 {
        assert!((o[k] - want[k]).abs() < 1e-6, "{o:?} vs {want:?}");
    }
    // The stamp is the exposure: 4 ms before Motive sent it, which (the only frame so far)
    // defines the link's offset: latency 4 ms.
    assert!((50.0 - m.stamp - 0.004).abs() < 1e-6, "{}", m.stamp);
    let s = b.stats();
    assert_eq!((s.published, s.dropouts, s.bad_poses), (1, 1, 0));
    assert!(
        s.unmapped.is_empty(),
        "skeleton and asset bodies are not rigid bodies"
    );

    // The object lost: the next frame has no object, never the old pose.
    let mut g = SynthFrame::new(
        6,
        vec![body(1, [0.5, 0.1, -1.0], 0.3, true)],
        100.02,
        100.024,
        F,
    );
    g.bodies.push(body(99, [0.0; 3], 0.0, true));
    let m = b
        .on_datagram(&frame_datagram(&g, Version::V4_1), 50.02)
        .unwrap();
    assert_eq!(m.object, None);
    assert_eq!(m.robots.len(), 1);
    let s = b.stats();
    assert_eq!(s.dropouts, 1 + 2);
    assert_eq!(s.unmapped.iter().copied().collect::<Vec<_>>(), [99]);
    // A tilted body is a bad pose, absent too.
    let mut t = SynthFrame::new(7, vec![], 100.04, 100.044, F);
    t.bodies.push(SynthBody {
        id: 1,
        position: [0.0; 3],
        orientation: axis_quaternion(0, 0.6),
        tracked: true,
    });
    let m = b
        .on_datagram(&frame_datagram(&t, Version::V4_1), 50.04)
        .unwrap();
    assert!(m.robots.is_empty());
    assert_eq!(b.stats().bad_poses, 1);
}

#[test]
fn order_restarts_and_missed_frames() {
    let mut b = Bridge::new(config("4.1", "[output]\nmax_rate_hz = 1000\n"));
    let mut t = 100.0;
    let mut send = |b: &mut Bridge, n: i32| {
        t += 0.01;
        let f = SynthFrame::new(n, vec![body(1, [0.0; 3], 0.0, true)], t, t + 0.003, F);
        b.on_datagram(&frame_datagram(&f, Version::V4_1), t - 99.0)
    };
    assert!(send(&mut b, 5010).is_ok());
    assert_eq!(send(&mut b, 5010), Err(Skip::Stale));
    // Late by far less than a restart's step.
    assert_eq!(
        send(&mut b, 5009 - mocap::bridge::RESTART_STEP + 2),
        Err(Skip::Stale)
    );
    assert!(send(&mut b, 5014).is_ok());
    assert_eq!(b.stats().missed, 3);
    // Motive restarted: frame numbers from 1 again.
    assert!(send(&mut b, 1).is_ok());
    assert!(send(&mut b, 2).is_ok());
    let s = b.stats();
    assert_eq!((s.stale, s.restarts, s.published), (2, 1, 4));
}

#[test]
fn frames_are_thinned_to_the_rate() {
    let mut b = Bridge::new(config("4.1", ""));
    let mut stamps = Vec::new();
    // 2 s of Motive at 120 Hz, each frame 2.5 ms in Motive and 0.5 ms on the wire.
    for n in 0..240 {
        let exp = 10.0 + f64::from(n) / 120.0;
        let f = SynthFrame::new(n, vec![body(1, [0.0; 3], 0.0, true)], exp, exp + 0.0025, F);
        if let Ok(m) = b.on_datagram(&frame_datagram(&f, Version::V4_1), exp - 9.0 + 0.003) {
            stamps.push(m.stamp);
        }
    }
    let s = b.stats();
    assert_eq!(s.published + s.thinned, 240);
    // 50 Hz: 100 in 2 s, give or take the slot at the end.
    assert!((99..=101).contains(&s.published), "{}", s.published);
    for w in stamps.windows(2) {
        let dt = w[1] - w[0];
        assert!(dt > 0.0 && dt < 0.0251, "{dt}");
    }
    // Every frame is 3 ms old on arrival, and the link's offset is taken from it: 2.5 ms
    // (Motive) + 0 (no transit above the fastest).
    assert!(
        (s.latency_max_s - 0.0025).abs() < 1e-6,
        "{}",
        s.latency_max_s
    );
    assert!((s.latency_mean_s().unwrap() - 0.0025).abs() < 1e-6);
}

#[test]
fn a_slow_packet_carries_its_extra_transit_in_its_latency() {
    let mut b = Bridge::new(config("4.1", "[output]\nmax_rate_hz = 1000\n"));
    let frame = |n: i32, exp: f64| {
        frame_datagram(
            &SynthFrame::new(n, vec![body(1, [0.0; 3], 0.0, true)], exp, exp + 0.002, F),
            Version::V4_1,
        )
    };
    // Motive's clock is 1000 s ahead of the bridge's; the first frame takes 1 ms on the wire.
    let fast = b.on_datagram(&frame(1, 1000.0), 0.003).unwrap();
    assert!((0.003 - fast.stamp - 0.002).abs() < 1e-6);
    // The second is 6 ms on the wire: latency 2 + 5 ms.
    let slow = b.on_datagram(&frame(2, 1000.01), 0.018).unwrap();
    assert!(
        (0.018 - slow.stamp - 0.007).abs() < 1e-6,
        "{}",
        0.018 - slow.stamp
    );
    // Its stamp is still the exposure on the bridge's clock: 10 ms after the first.
    assert!((slow.stamp - fast.stamp - 0.01).abs() < 1e-6);
}

#[test]
fn frames_without_clock_stamps_need_an_assumed_latency() {
    let mut f = SynthFrame::new(1, vec![body(1, [0.0; 3], 0.0, true)], 5.0, 5.0, F);
    f.ticks = [0, 0, 0];
    let d = frame_datagram(&f, Version::V4_1);
    let mut b = Bridge::new(config("4.1", ""));
    assert_eq!(b.on_datagram(&d, 3.0), Err(Skip::NoStamp));
    assert_eq!(b.stats().no_clock_stamps, 1);
    let mut b = Bridge::new(config(
        "4.1",
        "[stamps]\nlatency_without_clock_stamps_s = 0.008\n",
    ));
    let m = b.on_datagram(&d, 3.0).unwrap();
    assert!((m.stamp - 2.992).abs() < 1e-12);
    // Exposure after transmit, or older than the limit: dropped.
    let mut b = Bridge::new(config("4.1", ""));
    let mut late = SynthFrame::new(1, vec![], 5.0, 4.0, F);
    late.ticks[1] = late.ticks[0];
    assert!(matches!(
        b.on_datagram(&frame_datagram(&late, Version::V4_1), 3.0),
        Err(Skip::Latency(_))
    ));
    let old = SynthFrame::new(2, vec![], 5.0, 5.2, F);
    assert!(matches!(
        b.on_datagram(&frame_datagram(&old, Version::V4_1), 3.0),
        Err(Skip::Latency(l)) if (l - 0.2).abs() < 1e-6
    ));
    assert_eq!(b.stats().implausible_latency, 2);
}

#[test]
fn other_messages_and_malformed_datagrams_are_counted_apart() {
    let mut b = Bridge::new(config("4.1", ""));
    // NAT_SERVERINFO (1) is another message, not damage.
    assert_eq!(b.on_datagram(&[1, 0, 0, 0], 1.0), Err(Skip::NotAFrame));
    assert!(matches!(
        b.on_datagram(&[7, 0, 200, 0, 1, 2], 1.0),
        Err(Skip::Malformed(_))
    ));
    assert!(matches!(b.on_datagram(&[], 1.0), Err(Skip::Malformed(_))));
    let s = b.stats();
    assert_eq!(
        (s.datagrams, s.not_frames, s.malformed, s.published),
        (3, 1, 2, 0)
    );
}
