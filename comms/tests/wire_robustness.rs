//! Every decoder refuses malformed or foreign bytes with a typed error, never a panic; whatever
//! encodes, decodes to the same message.

use comms::wire::{DecodeError, EncodeError, Header, decode_message, encode_message};
use comms::*;
use proptest::prelude::*;

fn finite() -> impl Strategy<Value = f64> {
    -1e6..1e6f64
}

fn id() -> impl Strategy<Value = RobotId> {
    any::<u32>()
}

fn header() -> impl Strategy<Value = Header> {
    (id(), any::<u64>(), 0..=i64::MAX as u64, finite()).prop_map(|(sender, session, seq, t)| {
        Header {
            sender,
            session,
            seq,
            sent_at: t,
        }
    })
}

fn mode() -> impl Strategy<Value = Mode> {
    prop::sample::select(Mode::ALL.to_vec())
}

fn standstill_kind() -> impl Strategy<Value = Option<StandstillKind>> {
    proptest::option::of(prop::sample::select(StandstillKind::ALL.to_vec()))
}

/// A reason of any kind, its values anywhere their types allow (ages may be infinite).
fn reason() -> impl Strategy<Value = StandstillReason> {
    use StandstillReason as R;
    use vocabulary::{Body, LoadCellFaultKind, LoopFailure};
    let body = || prop::sample::select(vec![Body::Robot, Body::Object]);
    let age = || prop_oneof![finite(), Just(f64::INFINITY)];
    let fault = prop_oneof![
        any::<u32>().prop_map(|consecutive| LoadCellFaultKind::Rejections { consecutive }),
        Just(LoadCellFaultKind::Stale),
        Just(LoadCellFaultKind::ReadError),
        (any::<u32>(), 0..1_000_000_000u32).prop_map(|(s, n)| LoadCellFaultKind::Stuck {
            unchanged_for: std::time::Duration::new(u64::from(s), n),
        }),
    ];
    let source = prop_oneof![
        Just(ExternalSource::Operator),
        id().prop_map(|robot| ExternalSource::Peer { robot }),
        Just(ExternalSource::Logic),
        Just(ExternalSource::Comms),
        Just(ExternalSource::Motors),
    ];
    prop_oneof![
        (body(), age()).prop_map(|(body, age_s)| R::TrackingStale { body, age_s }),
        age().prop_map(|age_s| R::WrenchStale { age_s }),
        (any::<u32>(), finite()).prop_map(|(consecutive, lateness_s)| R::Overrun {
            consecutive,
            lateness_s
        }),
        fault.prop_map(|kind| R::LoadCellFault { kind }),
        (finite(), finite()).prop_map(|(force_n, limit_n)| R::ForceLimit { force_n, limit_n }),
        (body(), finite(), finite()).prop_map(|(body, x, y)| R::Workspace { body, x, y }),
        (finite(), finite()).prop_map(|(error_m, limit_m)| R::PathError { error_m, limit_m }),
        (any::<u32>(), any::<u32>()).prop_map(|(need, have)| R::TooFewRobots { need, have }),
        (finite(), finite()).prop_map(|(withstood_n, team_limit_n)| R::ObjectTooHeavy {
            withstood_n,
            team_limit_n
        }),
        (finite(), finite(), finite()).prop_map(|(pushed_s, advanced_m, min_advance_m)| {
            R::NoProgress {
                pushed_s,
                advanced_m,
                min_advance_m,
            }
        }),
        (id(), finite()).prop_map(|(robot, progress)| R::PathObstructed { robot, progress }),
        (any::<u32>(), proptest::option::of(id()), finite()).prop_map(
            |(have, place_taken_by, searched_s)| R::CannotPush {
                have,
                place_taken_by,
                searched_s
            }
        ),
        source.prop_map(R::External),
        prop::sample::select(vec![LoopFailure::TaskError, LoopFailure::Panic])
            .prop_map(|failure| R::LoopFailed { failure }),
    ]
}

fn message() -> impl Strategy<Value = Message> {
    let v3 = || [finite(), finite(), finite()];
    let v2 = || [finite(), finite()];
    prop_oneof![
        (
            id(),
            finite(),
            mode(),
            proptest::option::of(1..=u64::MAX),
            any::<[bool; 3]>(),
            finite(),
            finite(),
            (v3(), finite(), finite()),
            standstill_kind()
        )
            .prop_map(
                |(robot, stamp, mode, formation, b, f_des, f_meas, (pose, lat, ori), s)| {
                    Message::RobotStatus(RobotStatusMsg {
                        robot,
                        stamp,
                        mode,
                        formation,
                        in_contact: b[0],
                        near_target: b[1],
                        f_des,
                        f_meas,
                        pose,
                        lateral_error: lat,
                        orientation_error: ori,
                        allocation_infeasible: b[2],
                        standstill: s,
                    })
                }
            ),
        (
            finite(),
            proptest::option::of(v3()),
            proptest::collection::vec((id(), v3()), 0..8)
        )
            .prop_map(|(stamp, object, r)| Message::Tracking(TrackingMsg {
                stamp,
                object,
                robots: r
                    .into_iter()
                    .map(|(robot, pose)| TrackedRobot { robot, pose })
                    .collect(),
            })),
        (
            finite(),
            v3(),
            proptest::collection::vec(v3(), 0..20),
            finite(),
            any::<bool>()
        )
            .prop_map(|(stamp, f_d, lookahead, progress, finished)| {
                Message::DesiredWrench(DesiredWrenchMsg {
                    stamp,
                    f_d,
                    lookahead,
                    progress,
                    finished,
                })
            }),
        (
            any::<u32>(),
            proptest::collection::vec(finite(), 0..6),
            proptest::collection::vec(v2(), 0..6),
            prop_oneof![finite(), Just(f64::INFINITY)],
            any::<bool>(),
            prop_oneof![finite(), Just(f64::NEG_INFINITY)],
            v2(),
            proptest::collection::vec(id(), 0..6)
        )
            .prop_map(
                |(round, positions, targets, cost, feasible, margin, robot_position, have)| {
                    Message::FormationProposal(FormationProposal {
                        round,
                        positions,
                        targets,
                        cost,
                        feasible,
                        margin,
                        robot_position,
                        have,
                    })
                }
            ),
        (
            any::<u32>(),
            id(),
            any::<u64>(),
            proptest::collection::vec(0usize..64, 0..6),
            proptest::collection::vec(id(), 0..6),
            prop_oneof![finite(), Just(f64::NEG_INFINITY)]
        )
            .prop_map(|(round, chosen, digest, assignment, have, decided_at)| {
                Message::Agreement(Agreement {
                    round,
                    chosen,
                    digest,
                    assignment,
                    have,
                    decided_at,
                })
            }),
        (any::<u32>(), 0usize..1000, finite()).prop_map(|(round, slot, position)| {
            Message::PositionClaim(PositionClaim {
                round,
                slot,
                position,
            })
        }),
        (id(), finite(), [finite(), finite(), finite(), finite()]).prop_map(
            |(robot, stamp, rad_s)| Message::WheelCommand(WheelCommandMsg {
                robot,
                stamp,
                rad_s
            })
        ),
        (
            id(),
            finite(),
            [finite(), finite(), finite(), finite()],
            finite(),
            finite(),
            0u8..3
        )
            .prop_map(|(robot, ws, w, fs, f, st)| {
                Message::RobotSensors(RobotSensorsMsg {
                    robot,
                    wheel_stamp: ws,
                    wheel_rad_s: w,
                    force_stamp: fs,
                    force_n: f,
                    // 0..3 are exactly the known codes.
                    force_status: ForceStatus::from_code(st).unwrap(),
                })
            }),
        (id(), reason())
            .prop_map(|(source, reason)| Message::Standstill(StandstillMsg { source, reason })),
        (
            id(),
            any::<u64>(),
            proptest::collection::vec((finite(), finite()), 1..6),
            any::<prop::sample::Index>(),
            proptest::collection::vec((v2(), 0.001..10.0f64), 0..20),
            finite(),
            any::<bool>()
        )
            .prop_map(|(robot, formation, pf, slot, legs, time_zero, timed)| {
                // A timed trajectory's times: the running sum of positive steps.
                let times = legs
                    .iter()
                    .scan(0.0, |t, (_, dt)| {
                        *t += dt;
                        Some(*t)
                    })
                    .collect();
                Message::Assignment(AssignmentMsg {
                    robot,
                    formation,
                    slot: slot.index(pf.len()),
                    positions: pf.iter().map(|p| p.0).collect(),
                    f_max: pf.iter().map(|p| p.1).collect(),
                    waypoints: legs.iter().map(|l| l.0).collect(),
                    time_zero: if timed { time_zero } else { 0.0 },
                    times: if timed { times } else { Vec::new() },
                })
            }),
    ]
}

fn encoded() -> impl Strategy<Value = (Header, Message, Vec<u8>)> {
    (header(), message()).prop_map(|(h, m)| {
        let b = encode_message(&h, &m).expect("generated messages are valid");
        (h, m, b)
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn encode_then_decode_is_identity((h, m, b) in encoded()) {
        let (h2, m2) = decode_message(&b).unwrap();
        prop_assert_eq!(h2, h);
        prop_assert_eq!(m2, m);
    }

    #[test]
    fn random_bytes_are_refused_without_panic(b in proptest::collection::vec(any::<u8>(), 0..600)) {
        // Random bytes almost never carry one of our fingerprints; either way no panic.
        let _ = decode_message(&b);
    }

    #[test]
    fn random_bytes_after_a_valid_fingerprint_never_panic(
        (_, _, valid) in encoded(),
        tail in proptest::collection::vec(any::<u8>(), 0..600),
    ) {
        let mut b = valid[..8].to_vec();
        b.extend(tail);
        let _ = decode_message(&b);
    }

    #[test]
    fn every_truncation_is_refused((_, _, b) in encoded()) {
        for n in 0..b.len() {
            prop_assert!(
                matches!(decode_message(&b[..n]), Err(DecodeError::Truncated { .. })),
                "prefix of {} of {} bytes", n, b.len()
            );
        }
    }

    #[test]
    fn trailing_bytes_are_refused((_, _, mut b) in encoded(), extra in 1usize..9) {
        b.extend(std::iter::repeat_n(0u8, extra));
        prop_assert_eq!(
            decode_message(&b).unwrap_err(),
            DecodeError::TrailingBytes(extra, "message")
        );
    }

    #[test]
    fn bit_flips_decode_or_fail_cleanly((_, _, b) in encoded(), bit in any::<prop::sample::Index>()) {
        let mut c = b.clone();
        let i = bit.index(c.len() * 8);
        c[i / 8] ^= 1 << (i % 8);
        match decode_message(&c) {
            // A flip in the fingerprint makes it foreign.
            Err(DecodeError::UnknownFingerprint(_)) => prop_assert!(i < 64),
            Err(_) => {}
            // A flip in a value can give another valid message: it must re-encode, and to the
            // same bytes except where the wire holds don't-care values (an unseen object's pose).
            Ok((h, m)) => {
                let again = encode_message(&h, &m).unwrap();
                let unseen = matches!(&m, Message::Tracking(t) if t.object.is_none());
                prop_assert!(again == c || unseen);
                prop_assert_eq!(decode_message(&again).unwrap(), (h, m));
            }
        }
    }
}

fn sample_header() -> Header {
    Header {
        sender: 1,
        session: 2,
        seq: 3,
        sent_at: 4.0,
    }
}

fn status() -> RobotStatusMsg {
    RobotStatusMsg {
        robot: 1,
        stamp: 0.5,
        mode: Mode::Approach,
        formation: None,
        in_contact: false,
        near_target: true,
        f_des: 1.0,
        f_meas: 0.9,
        pose: [0.0, 1.0, 0.1],
        lateral_error: 0.01,
        orientation_error: -0.02,
        allocation_infeasible: false,
        standstill: None,
    }
}

/// Byte offset of `pose[0]` in an encoded status: fingerprint 8, header 32, robot 8, stamp 8,
/// mode 1, formation 8, two booleans, f_des 8, f_meas 8.
const STATUS_POSE: usize = 8 + 32 + 8 + 8 + 1 + 8 + 2 + 8 + 8;

/// Byte offset of `mode` in an encoded status: fingerprint 8, header 32, robot 8, stamp 8.
const STATUS_MODE: usize = 8 + 32 + 8 + 8;

#[test]
fn unknown_modes_standstill_kinds_and_reasons_are_typed_errors() {
    let h = sample_header();
    let mut b = encode_message(&h, &Message::RobotStatus(status())).unwrap();
    for code in [7u8, 200, 255] {
        b[STATUS_MODE] = code;
        assert_eq!(
            decode_message(&b).unwrap_err(),
            DecodeError::OutOfRange {
                field: "robot_status.mode",
                value: i64::from(code),
                min: 0,
                max: 6,
            }
        );
    }
    // The standstill name is the last member: "" becomes a name no kind has, same length.
    let mut s = status();
    s.standstill = Some(StandstillKind::Overrun);
    let mut b = encode_message(&h, &Message::RobotStatus(s)).unwrap();
    let at = b.len() - 1 - "Overrun".len();
    b[at..at + 7].copy_from_slice(b"Overrum");
    assert!(matches!(
        decode_message(&b),
        Err(DecodeError::UnknownName {
            field: "robot_status.standstill",
            ..
        })
    ));
    // A standstill's kind sits right after the source.
    let stop = Message::Standstill(StandstillMsg {
        source: 1,
        reason: StandstillReason::WrenchStale { age_s: 0.5 },
    });
    let mut b = encode_message(&h, &stop).unwrap();
    b[8 + 32 + 8] = 14;
    assert!(matches!(
        decode_message(&b),
        Err(DecodeError::OutOfRange {
            field: "standstill.kind",
            value: 14,
            ..
        })
    ));
}

#[test]
fn nan_is_refused_on_both_sides() {
    let mut m = status();
    m.pose[1] = f64::NAN;
    assert!(matches!(
        encode_message(&sample_header(), &Message::RobotStatus(m)),
        Err(EncodeError::NotFinite {
            field: "robot_status.pose",
            ..
        })
    ));
    let mut b = encode_message(&sample_header(), &Message::RobotStatus(status())).unwrap();
    b[STATUS_POSE..STATUS_POSE + 8].copy_from_slice(&f64::NAN.to_be_bytes());
    assert!(matches!(
        decode_message(&b),
        Err(DecodeError::NotFinite {
            field: "robot_status.pose",
            ..
        })
    ));
    // Infinite cost is how an infeasible proposal says so; NaN is not.
    let p = FormationProposal {
        round: 0,
        positions: vec![],
        targets: vec![],
        cost: f64::NAN,
        feasible: false,
        margin: f64::NEG_INFINITY,
        robot_position: [0.0; 2],
        have: vec![],
    };
    assert!(matches!(
        encode_message(&sample_header(), &Message::FormationProposal(p)),
        Err(EncodeError::NotFinite {
            field: "formation_proposal.cost",
            ..
        })
    ));
}

#[test]
fn oversized_and_negative_arrays_are_refused_before_allocating() {
    let m = Message::DesiredWrench(DesiredWrenchMsg {
        stamp: 0.0,
        f_d: [0.0; 3],
        lookahead: vec![],
        progress: 0.0,
        finished: false,
    });
    let b = encode_message(&sample_header(), &m).unwrap();
    // num_lookahead sits after fingerprint, header, stamp and f_d.
    let at = 8 + 32 + 8 + 24;
    for (len, want) in [
        (i32::MAX, "too long"),
        (-1, "negative"),
        (1025, "too long"),
        (1000, "truncated"),
    ] {
        let mut c = b.clone();
        c[at..at + 4].copy_from_slice(&len.to_be_bytes());
        let e = decode_message(&c).unwrap_err();
        let ok = match want {
            "too long" => matches!(e, DecodeError::TooLong { max: 1024, .. }),
            "negative" => matches!(e, DecodeError::NegativeLength { len: -1, .. }),
            _ => matches!(e, DecodeError::Truncated { .. }),
        };
        assert!(ok, "{len}: {e}");
    }
    let too_many = Message::DesiredWrench(DesiredWrenchMsg {
        stamp: 0.0,
        f_d: [0.0; 3],
        lookahead: vec![[0.0; 3]; 1025],
        progress: 0.0,
        finished: false,
    });
    assert!(matches!(
        encode_message(&sample_header(), &too_many),
        Err(EncodeError::TooLong { max: 1024, .. })
    ));
}

fn timed_assignment() -> AssignmentMsg {
    AssignmentMsg {
        robot: 2,
        formation: 9,
        slot: 0,
        positions: vec![0.5],
        f_max: vec![5.0],
        waypoints: vec![[0.0, 0.0], [0.5, 0.0], [0.5, 0.0]],
        time_zero: 12.0,
        times: vec![0.0, 2.0, 3.5],
    }
}

/// Byte offset of `time_zero` in the encoded [`timed_assignment`]: fingerprint 8, header 32,
/// robot 8, formation 8, slot 4, num_positions 4, one position and one force limit 16,
/// num_waypoints 4, three waypoints 48.
const ASSIGNMENT_TIME_ZERO: usize = 8 + 32 + 8 + 8 + 4 + 4 + 16 + 4 + 48;

#[test]
fn malformed_timed_assignments_are_refused_on_both_sides() {
    let h = sample_header();
    let good = timed_assignment();
    let b = encode_message(&h, &Message::Assignment(good.clone())).unwrap();
    assert_eq!(
        decode_message(&b).unwrap().1,
        Message::Assignment(good.clone())
    );
    // The sender refuses what no receiver would accept.
    let refuse = |m: AssignmentMsg| encode_message(&h, &Message::Assignment(m)).unwrap_err();
    let e = refuse(AssignmentMsg {
        times: vec![0.0, 2.0],
        ..good.clone()
    });
    assert!(
        matches!(
            e,
            EncodeError::Mismatch {
                field: "assignment.times",
                len: 2,
                expected: 3
            }
        ),
        "{e}"
    );
    let e = refuse(AssignmentMsg {
        times: vec![0.0, 2.0, 2.0],
        ..good.clone()
    });
    assert!(
        matches!(e, EncodeError::NotIncreasing { index: 2, .. }),
        "{e}"
    );
    let e = refuse(AssignmentMsg {
        time_zero: f64::NAN,
        ..good.clone()
    });
    assert!(
        matches!(
            e,
            EncodeError::NotFinite {
                field: "assignment.time_zero",
                ..
            }
        ),
        "{e}"
    );
    // The receiver refuses damaged bytes with the member named.
    let at = ASSIGNMENT_TIME_ZERO;
    let mut c = b.clone();
    c[at..at + 8].copy_from_slice(&f64::INFINITY.to_be_bytes());
    assert!(matches!(
        decode_message(&c),
        Err(DecodeError::NotFinite {
            field: "assignment.time_zero",
            ..
        })
    ));
    // num_times neither 0 nor num_waypoints (the bytes after it still hold two times).
    let mut c = b.clone();
    c[at + 8..at + 12].copy_from_slice(&2i32.to_be_bytes());
    c.truncate(c.len() - 8);
    assert!(matches!(
        decode_message(&c),
        Err(DecodeError::LengthMismatch {
            field: "assignment.num_times",
            len: 2,
            expected: 3
        })
    ));
    // Times out of order, a NaN time.
    let times = at + 12;
    let mut c = b.clone();
    c[times + 8..times + 16].copy_from_slice(&(-1.0f64).to_be_bytes());
    assert!(matches!(
        decode_message(&c),
        Err(DecodeError::NotIncreasing {
            field: "assignment.times",
            index: 1
        })
    ));
    let mut c = b.clone();
    c[times + 16..times + 24].copy_from_slice(&f64::NAN.to_be_bytes());
    assert!(matches!(
        decode_message(&c),
        Err(DecodeError::NotFinite {
            field: "assignment.times",
            ..
        })
    ));
    // A count larger than the bytes left is refused before anything is allocated.
    let mut c = b.clone();
    c[at + 8..at + 12].copy_from_slice(&1000i32.to_be_bytes());
    assert!(matches!(
        decode_message(&c),
        Err(DecodeError::Truncated { .. })
    ));
    // A path carries no times.
    let path = AssignmentMsg {
        time_zero: 0.0,
        times: Vec::new(),
        ..good
    };
    let b = encode_message(&h, &Message::Assignment(path.clone())).unwrap();
    assert_eq!(decode_message(&b).unwrap().1, Message::Assignment(path));
}

#[test]
fn foreign_and_wrong_type_packets_are_typed_errors() {
    use comms::wire::LcmType;
    use comms::wire::types::{RobotStatusLcm, StandstillLcm};
    assert!(matches!(
        decode_message(&0xdead_beef_u64.to_be_bytes()),
        Err(DecodeError::UnknownFingerprint(0xdead_beef))
    ));
    let s = StandstillLcm {
        header: sample_header(),
        body: StandstillMsg {
            source: 1,
            reason: StandstillReason::WrenchStale { age_s: 1.0 },
        },
    };
    let b = s.encode().unwrap();
    assert_eq!(StandstillLcm::decode(&b).unwrap(), s);
    assert!(matches!(
        RobotStatusLcm::decode(&b),
        Err(DecodeError::WrongFingerprint {
            type_name: "cotransport.robot_status",
            ..
        })
    ));
}

#[test]
fn bad_booleans_strings_ids_and_codes_are_refused() {
    let b = encode_message(&sample_header(), &Message::RobotStatus(status())).unwrap();
    // in_contact
    let mut c = b.clone();
    c[8 + 32 + 8 + 8 + 1 + 8] = 2;
    assert!(matches!(
        decode_message(&c),
        Err(DecodeError::BadBool { value: 2, .. })
    ));
    // An empty string still carries its NUL (length 1, byte 0): make the NUL a letter.
    let mut c = b.clone();
    let last = c.len() - 1;
    c[last] = b'a';
    assert!(matches!(
        decode_message(&c),
        Err(DecodeError::BadString { .. })
    ));
    // Sender id above u32.
    let mut c = b.clone();
    c[8..16].copy_from_slice(&(1i64 << 40).to_be_bytes());
    assert!(matches!(
        decode_message(&c),
        Err(DecodeError::OutOfRange {
            field: "header.sender",
            ..
        })
    ));
    // Negative sequence number.
    let mut c = b.clone();
    c[24..32].copy_from_slice(&(-5i64).to_be_bytes());
    assert!(matches!(
        decode_message(&c),
        Err(DecodeError::OutOfRange {
            field: "header.seq",
            ..
        })
    ));
    // Unknown load-cell status code; NaN force only with a fault.
    let sensors = |force_n, force_status| {
        Message::RobotSensors(RobotSensorsMsg {
            robot: 0,
            wheel_stamp: 0.0,
            wheel_rad_s: [0.0; 4],
            force_stamp: 0.0,
            force_n,
            force_status,
        })
    };
    let mut c = encode_message(&sample_header(), &sensors(1.0, ForceStatus::Valid)).unwrap();
    let last = c.len() - 1;
    c[last] = 3;
    assert!(matches!(
        decode_message(&c),
        Err(DecodeError::OutOfRange {
            field: "robot_sensors.force_status",
            ..
        })
    ));
    let c = encode_message(&sample_header(), &sensors(f64::NAN, ForceStatus::Fault)).unwrap();
    assert!(decode_message(&c).is_ok());
    assert!(encode_message(&sample_header(), &sensors(f64::NAN, ForceStatus::Stale)).is_err());
}
