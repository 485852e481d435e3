//! The cost of authentication per message (docs/comms.md, "Authentication"): signing and
//! verifying a typical robot status (the 100 Hz message every robot sends) with HMAC-SHA256,
//! tag cut to 16 bytes. Target (issue 16): sign + verify < 2 µs.

use comms::auth::RunKey;
use comms::wire::{Header, encode_message};
use comms::{Message, RobotStatusMsg};
use criterion::{Criterion, black_box, criterion_group, criterion_main};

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
        mode: 4,
        formation: 0xfeed_beef,
        in_contact: true,
        near_target: true,
        f_des: 2.5,
        f_meas: 2.4,
        pose: [1.0, -2.0, 0.5],
        lateral_error: 0.01,
        orientation_error: 0.02,
        allocation_infeasible: false,
        standstill: "".into(),
    });
    encode_message(&h, &m).expect("a valid status")
}

fn bench(c: &mut Criterion) {
    let key = RunKey::new(b"an example run key of 32 bytes!!").expect("long enough");
    let channel = "CT12345/ROBOT_STATUS";
    let payload = typical_status();
    println!("typical status: {} bytes + 16 tag", payload.len());
    let mut signed = payload.clone();
    key.sign(channel, &mut signed);
    c.bench_function("auth sign", |b| {
        b.iter(|| black_box(key.tag(black_box(channel), black_box(&payload))))
    });
    c.bench_function("auth verify", |b| {
        b.iter(|| black_box(key.verify(black_box(channel), black_box(&signed)).is_some()))
    });
    c.bench_function("auth sign + verify", |b| {
        b.iter(|| {
            let mut p = payload.clone();
            key.sign(black_box(channel), &mut p);
            black_box(key.verify(channel, &p).is_some())
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
