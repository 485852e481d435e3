//! Partitions and loss bursts on the in-process network, counted message by message.

use comms::{
    Bus, FaultConfig, FaultSchedule, InProcessNetwork, LossBurst, Message, NetworkWindow,
    Partition, PositionClaim, Receiver,
};

fn claim(slot: usize) -> Message {
    Message::PositionClaim(PositionClaim {
        round: 0,
        slot,
        position: 0.0,
    })
}

fn slot(m: &Message) -> usize {
    match m {
        Message::PositionClaim(c) => c.slot,
        other => panic!("unexpected {other:?}"),
    }
}

#[test]
fn a_partition_drops_exactly_the_cross_side_copies_sent_in_its_window() {
    let net = InProcessNetwork::perfect();
    let window = NetworkWindow {
        from_s: 1.0,
        until_s: 2.0,
    };
    net.set_schedule(FaultSchedule {
        partitions: vec![Partition {
            side: [10, 11].into(),
            window,
        }],
        ..Default::default()
    })
    .unwrap();
    let ids = [10, 11, 20, 21];
    let mut buses: Vec<_> = ids.iter().map(|&id| net.endpoint(id)).collect();
    let mut rx: Vec<Box<dyn Receiver>> = buses
        .iter_mut()
        .map(|b| b.subscribe("X").unwrap())
        .collect();
    let side = |id: u32| id < 20;
    // Every 10 ms for 3 s each participant publishes; the message's slot encodes when.
    let mut expected = vec![Vec::new(); ids.len()];
    for tick in 0..300usize {
        net.set_time(tick as f64 * 0.01);
        let now = net.now();
        for (k, b) in buses.iter_mut().enumerate() {
            b.publish("X", claim(tick * 10 + k)).unwrap();
            for (r, &rid) in ids.iter().enumerate() {
                if !(window.contains(now) && side(ids[k]) != side(rid)) {
                    expected[r].push((ids[k], tick * 10 + k));
                }
            }
        }
    }
    for (r, rx) in rx.iter_mut().enumerate() {
        let got: Vec<_> = rx
            .drain()
            .iter()
            .map(|e| (e.sender, slot(&e.msg)))
            .collect();
        assert_eq!(got, expected[r], "receiver {}", ids[r]);
    }
    // 100 ticks in the window, 4 senders × 2 receivers on the far side each.
    assert_eq!(net.stats().partitioned, 100 * 4 * 2);
}

/// Copies lost out of `n` published to one subscriber at time `t`.
fn lost_at(net: &InProcessNetwork, t: f64, n: usize) -> u64 {
    net.set_time(t);
    let before = net.stats().lost;
    let mut a = net.endpoint(1);
    for k in 0..n {
        a.publish("X", claim(k)).unwrap();
    }
    net.stats().lost - before
}

#[test]
fn a_loss_burst_raises_the_loss_by_its_amount_only_in_its_window() {
    let make = |seed| {
        let steady = FaultConfig {
            loss: 0.1,
            ..FaultConfig::default()
        };
        let net = InProcessNetwork::new(steady, seed).unwrap();
        net.set_schedule(FaultSchedule {
            loss_bursts: vec![LossBurst {
                loss: 0.3,
                window: NetworkWindow {
                    from_s: 5.0,
                    until_s: 6.0,
                },
            }],
            ..Default::default()
        })
        .unwrap();
        let subscriber = net.endpoint(2).subscribe("X").unwrap();
        let n = 20_000;
        let rates = [1.0, 5.0, 5.999, 6.0].map(|t| lost_at(&net, t, n) as f64 / n as f64);
        (rates, subscriber)
    };
    let (rates, _rx) = make(3);
    // Binomial standard deviation at n = 20000: ≤ 0.0035; bounds at ~4σ.
    for (rate, expected) in rates.iter().zip([0.1, 0.4, 0.4, 0.1]) {
        assert!((rate - expected).abs() < 0.015, "{rates:?}");
    }
    assert_eq!(make(3).0, rates, "same seed, same losses");
}

#[test]
fn a_full_burst_on_a_lossy_network_loses_everything() {
    let steady = FaultConfig {
        loss: 0.5,
        ..FaultConfig::default()
    };
    let net = InProcessNetwork::new(steady, 1).unwrap();
    net.set_schedule(FaultSchedule {
        loss_bursts: vec![LossBurst {
            loss: 1.0,
            window: NetworkWindow {
                from_s: 0.0,
                until_s: 1.0,
            },
        }],
        ..Default::default()
    })
    .unwrap();
    let mut rx = net.endpoint(2).subscribe("X").unwrap();
    assert_eq!(lost_at(&net, 0.5, 1000), 1000);
    assert!(rx.drain().is_empty());
}
