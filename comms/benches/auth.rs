//! The cost of authentication per message (docs/comms.md, "Authentication"): sealing and
//! verifying a typical robot status (the 100 Hz message every robot sends) with the shared run
//! key (HMAC-SHA256, tag cut to 16 bytes), with a participant's Ed25519 key, and with pair MACs
//! (what `launch` uses by default) for rosters of 4, 16 and 64 participants (the sender tags
//! for every one; a receiver checks its own tag). All in one run, so their ratios hold even on
//! a loaded machine. docs/comms.md turns these into the CPU share of a 16-robot run.

use comms::auth::RunKey;
use comms::pairmac::PairKeys;
use comms::roster::Roster;
use comms::signed::{RunId, Signer, Verifier};
use comms::wire::{Header, encode_message};
use comms::{Message, RobotStatusMsg};
use criterion::{Criterion, black_box, criterion_group, criterion_main};
use ed25519_dalek::SigningKey;
use std::sync::Arc;

fn typical_status() -> Vec<u8> {
    let h = Header {
        sender: 101,
        session: 0x1234_5678_9abc_def0,
        seq: 123_456,
        sent_at: 17.25,
    };
    let m = Message::RobotStatus(RobotStatusMsg {
        robot: 1,
        stamp: 17.25,
        mode: comms::Mode::Push,
        formation: Some(0xfeed_beef),
        in_contact: true,
        near_target: true,
        f_des: 2.5,
        f_meas: 2.4,
        pose: [1.0, -2.0, 0.5],
        lateral_error: 0.01,
        orientation_error: 0.02,
        allocation_infeasible: false,
        standstill: None,
    });
    encode_message(&h, &m).expect("a valid status")
}

fn bench(c: &mut Criterion) {
    let key = RunKey::new(b"an example run key of 32 bytes!!").expect("long enough");
    let channel = "CT12345/ROBOT_STATUS";
    let payload = typical_status();
    println!(
        "typical status: {} bytes + 16 tag or 64 signature",
        payload.len()
    );
    let mut signed = payload.clone();
    key.sign(channel, &mut signed);
    c.bench_function("auth sign", |b| {
        b.iter(|| black_box(key.tag(black_box(channel), black_box(&payload))))
    });
    c.bench_function("auth verify", |b| {
        b.iter(|| black_box(key.verify(black_box(channel), black_box(&signed)).is_some()))
    });

    let run = RunId([9; 16]);
    let sk = SigningKey::from_bytes(&[7; 32]);
    // A 16-robot roster, so the lookup is the real one.
    let mut entries = vec![("robot-1".to_string(), vec![101, 1001], sk.verifying_key())];
    for i in 0..40u32 {
        let k = SigningKey::from_bytes(&[i as u8 + 20; 32]).verifying_key();
        entries.push((format!("p{i}"), vec![5000 + i], k));
    }
    let roster = Arc::new(Roster::from_keys(entries).expect("a valid roster"));
    let signer = Signer::new("robot-1", vec![101, 1001], sk, run);
    let verifier = Verifier::new(roster, run);
    let mut scratch = Vec::new();
    let mut sig = payload.clone();
    signer.sign(channel, &mut sig, &mut scratch);
    assert!(verifier.verify(channel, &sig).is_ok());
    c.bench_function("ed25519 sign", |b| {
        b.iter(|| {
            let mut p = payload.clone();
            signer.sign(black_box(channel), &mut p, &mut scratch);
            black_box(p)
        })
    });
    c.bench_function("ed25519 verify", |b| {
        b.iter(|| black_box(verifier.verify(black_box(channel), black_box(&sig)).is_ok()))
    });
    // Pair MACs: a roster of n participants, the sender robot-1 (index 0), the receiver the
    // last one (its tag sits at the end of the trailer).
    for n in [4usize, 16, 64] {
        let secrets: Vec<SigningKey> = (0..n)
            .map(|i| SigningKey::from_bytes(&[i as u8 + 1; 32]))
            .collect();
        let entries = (0..n)
            .map(|i| {
                let ids = if i == 0 {
                    vec![101, 1001]
                } else {
                    vec![5000 + i as u32]
                };
                (format!("p{i}"), ids, secrets[i].verifying_key())
            })
            .collect();
        let roster = Arc::new(Roster::from_keys(entries).expect("a valid roster"));
        let sender = PairKeys::new(roster.clone(), "p0", &secrets[0], run).expect("keys");
        let receiver =
            PairKeys::new(roster, &format!("p{}", n - 1), &secrets[n - 1], run).expect("keys");
        let mut sealed = payload.clone();
        sender.seal(channel, &mut sealed);
        assert!(receiver.open(channel, &sealed).is_ok());
        let mut buf = Vec::with_capacity(payload.len() + sender.trailer_len());
        c.bench_function(&format!("pairmac seal {n} receivers"), |b| {
            b.iter(|| {
                buf.clear();
                buf.extend_from_slice(&payload);
                sender.seal(black_box(channel), &mut buf);
                black_box(buf.len())
            })
        });
        c.bench_function(&format!("pairmac verify {n} receivers"), |b| {
            b.iter(|| {
                black_box(
                    receiver
                        .open(black_box(channel), black_box(&sealed))
                        .is_ok(),
                )
            })
        });
    }
    let mut stranger = sig.clone();
    // An unknown sender id is refused before any curve arithmetic.
    stranger[8..16].copy_from_slice(&9999i64.to_be_bytes());
    c.bench_function("ed25519 refuse unknown sender", |b| {
        b.iter(|| {
            black_box(
                verifier
                    .verify(black_box(channel), black_box(&stranger))
                    .is_err(),
            )
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
