//! Negotiation over the in-process bus: one consistent, optimal assignment despite loss and delay.

use comms::{Bus, FaultConfig, InProcessNetwork};
use organization::Proposal;
use organization::assignment::hungarian;
use organization::negotiation::{NegotiationConfig, Negotiator};

struct Setup {
    positions: Vec<[f64; 2]>,
    /// (cost, feasible) per robot's candidate; targets are shared per candidate index.
    candidates: Vec<Option<(f64, bool)>>,
}

fn targets_for(k: usize, n: usize) -> Vec<[f64; 2]> {
    (0..n)
        .map(|j| {
            let a = (j as f64 + 0.3 * k as f64) / n as f64 * std::f64::consts::TAU;
            [2.0 + 0.6 * a.cos(), 1.5 + 0.5 * a.sin()]
        })
        .collect()
}

/// Runs the negotiation; returns per robot (chosen, assignment, my_slot) and the time taken.
fn run(
    setup: &Setup,
    faults: FaultConfig,
    seed: u64,
) -> (Vec<organization::negotiation::Outcome>, f64) {
    let n = setup.positions.len();
    let net = InProcessNetwork::new(faults.clone(), seed).unwrap();
    let members: Vec<u32> = (0..n as u32).map(|i| 10 + i).collect();
    let cfg = NegotiationConfig::default();
    let mut nodes: Vec<_> = members
        .iter()
        .enumerate()
        .map(|(k, &id)| {
            let mut bus = net.endpoint(id);
            let rx = bus.subscribe(&cfg.channel).unwrap();
            let mut neg = Negotiator::new(cfg.clone(), id, &members).unwrap();
            let prop = setup.candidates[k].map(|(cost, feasible)| Proposal {
                positions: (0..n).map(|j| j as f64 * 0.1 + k as f64).collect(),
                cost,
                feasible,
                margin: 0.2,
            });
            neg.set_candidate(prop, targets_for(k, n), setup.positions[k])
                .unwrap();
            (bus, rx, neg)
        })
        .collect();
    // Robot 0 notices the need first; the others join when they hear it.
    let first = nodes[0].2.start_round(0.0);
    for m in first {
        nodes[0].0.publish(&cfg.channel, m).unwrap();
    }
    let dt = 0.01;
    let mut t = 0.0;
    // When each robot committed: robots commit ticks apart under loss and delay.
    let mut committed_at = vec![f64::INFINITY; n];
    while t < 30.0 {
        t += dt;
        net.set_time(t);
        for (k, (bus, rx, neg)) in nodes.iter_mut().enumerate() {
            neg.set_world_time(t);
            if neg.committed() {
                committed_at[k] = committed_at[k].min(t);
            }
            let mut out = Vec::new();
            while let Some(env) = rx.try_recv() {
                out.extend(neg.handle(t, &env));
            }
            out.extend(neg.tick(t));
            for m in out {
                bus.publish(&cfg.channel, m).unwrap();
            }
        }
        if nodes.iter().all(|(_, _, n)| n.committed()) {
            break;
        }
    }
    // One time zero for the team, whoever committed when: the latest decision, which no
    // robot's commit can precede (each commits holding every member's agreement).
    let zeros: Vec<Option<f64>> = nodes
        .iter()
        .map(|(_, _, n)| n.outcome().and_then(|o| o.time_zero))
        .collect();
    let earliest = committed_at.iter().copied().fold(f64::INFINITY, f64::min);
    for z in &zeros {
        assert_eq!(*z, zeros[0], "time zeros {zeros:?}");
        assert!(
            z.is_some_and(|z| z <= earliest),
            "time zero {z:?}, first commit {earliest}"
        );
    }
    let stats = net.stats();
    if faults.loss > 0.0 {
        assert!(stats.lost > 0, "the fault injection did nothing: {stats:?}");
    }
    for (_, _, neg) in &nodes {
        assert_eq!(neg.conflicts(), 0, "slot conflicts seen");
        assert!(
            neg.committed(),
            "robot {} not committed after {t} s",
            neg.round()
        );
    }
    (
        nodes
            .iter()
            .map(|(_, _, n)| n.outcome().unwrap().clone())
            .collect(),
        t,
    )
}

fn check(setup: &Setup, outcomes: &[organization::negotiation::Outcome]) {
    let n = setup.positions.len();
    // Everyone concluded the same.
    for o in outcomes {
        assert_eq!(o.digest, outcomes[0].digest);
        assert_eq!(o.assignment, outcomes[0].assignment);
    }
    // The best feasible candidate (lowest cost, then lowest id) won.
    let best = setup
        .candidates
        .iter()
        .enumerate()
        .filter_map(|(k, c)| c.filter(|c| c.1).map(|c| (k, c.0)))
        .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
        .map(|(k, _)| 10 + k as u32);
    assert_eq!(outcomes[0].chosen, best);
    let Some(winner) = best else { return };
    // Everyone has the same starts for the team plan: the positions the members broadcast.
    for o in outcomes {
        assert_eq!(o.starts, setup.positions);
    }
    // Distinct slots, each robot's own slot matches the shared assignment.
    let mut slots: Vec<usize> = outcomes.iter().map(|o| o.my_slot.unwrap()).collect();
    assert_eq!(slots, outcomes[0].assignment);
    slots.sort();
    slots.dedup();
    assert_eq!(slots.len(), n, "two robots claimed one slot");
    // Minimum total travel, checked against brute force over permutations.
    let targets = targets_for((winner - 10) as usize, n);
    let dist = |a: [f64; 2], b: [f64; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
    let total: f64 = (0..n)
        .map(|k| dist(setup.positions[k], targets[outcomes[0].assignment[k]]))
        .sum();
    let cost: Vec<Vec<f64>> = setup
        .positions
        .iter()
        .map(|p| targets.iter().map(|t| dist(*p, *t)).collect())
        .collect();
    let mut perm: Vec<usize> = (0..n).collect();
    let mut best_total = f64::INFINITY;
    permute(&mut perm, 0, &mut |p| {
        best_total = best_total.min((0..n).map(|k| cost[k][p[k]]).sum());
    });
    assert!((total - best_total).abs() < 1e-9);
    assert!((hungarian(&cost).unwrap().1 - best_total).abs() < 1e-9);
}

fn permute(p: &mut Vec<usize>, k: usize, f: &mut impl FnMut(&[usize])) {
    if k == p.len() {
        f(p);
        return;
    }
    for i in k..p.len() {
        p.swap(k, i);
        permute(p, k + 1, f);
        p.swap(k, i);
    }
}

fn five() -> Setup {
    Setup {
        positions: vec![[0.3, 0.3], [3.7, 0.2], [0.2, 2.8], [3.8, 2.7], [2.0, 0.2]],
        candidates: vec![
            Some((-1.0, true)),
            Some((-2.5, true)),
            None,
            Some((-3.0, false)),
            Some((-2.5, true)),
        ],
    }
}

#[test]
fn converges_on_a_perfect_network() {
    let s = five();
    let (o, _) = run(&s, FaultConfig::default(), 0);
    check(&s, &o);
    assert_eq!(
        o[0].chosen,
        Some(11),
        "tie at −2.5 between 11 and 14 goes to the lower id"
    );
}

#[test]
fn converges_with_thirty_percent_loss() {
    let s = five();
    let faults = FaultConfig {
        loss: 0.3,
        duplication: 0.05,
        ..FaultConfig::default()
    };
    for seed in 0..20 {
        let (o, _) = run(&s, faults.clone(), seed);
        check(&s, &o);
    }
}

#[test]
fn converges_with_delays_and_reordering() {
    let s = five();
    let faults = FaultConfig {
        latency: 0.05,
        jitter: 0.1,
        reorder: 0.2,
        reorder_delay: 0.2,
        loss: 0.3,
        ..FaultConfig::default()
    };
    for seed in 0..20 {
        let (o, _) = run(&s, faults.clone(), seed);
        check(&s, &o);
    }
}

#[test]
fn no_feasible_candidate_is_an_agreed_failure() {
    let s = Setup {
        positions: vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]],
        candidates: vec![None, Some((-1.0, false)), None],
    };
    let (o, _) = run(
        &s,
        FaultConfig {
            loss: 0.3,
            ..FaultConfig::default()
        },
        3,
    );
    check(&s, &o);
    assert!(o.iter().all(|x| x.chosen.is_none() && x.my_slot.is_none()));
}

#[test]
fn seven_robots_random_positions() {
    let positions: Vec<[f64; 2]> = (0..7)
        .map(|i| [0.5 * i as f64, 0.3 * ((i * 7) % 5) as f64])
        .collect();
    let candidates = (0..7).map(|i| Some((-(i as f64 % 3.0), true))).collect();
    let s = Setup {
        positions,
        candidates,
    };
    let (o, _) = run(
        &s,
        FaultConfig {
            loss: 0.3,
            latency: 0.02,
            jitter: 0.02,
            ..FaultConfig::default()
        },
        9,
    );
    check(&s, &o);
}

#[test]
fn a_silent_member_times_out_and_is_named() {
    let net = InProcessNetwork::perfect();
    let cfg = NegotiationConfig::default();
    let members = [1, 2, 3];
    let mut buses: Vec<_> = members.iter().map(|&id| net.endpoint(id)).collect();
    let mut rxs: Vec<_> = buses
        .iter_mut()
        .map(|b| b.subscribe(&cfg.channel).unwrap())
        .collect();
    // Robot 3 never runs.
    let mut negs: Vec<_> = members[..2]
        .iter()
        .map(|&id| Negotiator::new(cfg.clone(), id, &members).unwrap())
        .collect();
    for m in negs[0].start_round(0.0) {
        buses[0].publish(&cfg.channel, m).unwrap();
    }
    let mut t = 0.0;
    while t < 5.0 {
        t += 0.01;
        net.set_time(t);
        for k in 0..2 {
            let mut out = Vec::new();
            while let Some(env) = rxs[k].try_recv() {
                out.extend(negs[k].handle(t, &env));
            }
            out.extend(negs[k].tick(t));
            for m in out {
                buses[k].publish(&cfg.channel, m).unwrap();
            }
        }
    }
    for n in &negs {
        assert!(!n.committed());
        assert!(n.timed_out(t));
        assert_eq!(n.missing(), vec![3]);
    }
}

/// A robot leaves: the others replace the members, the old round's messages (made for four
/// slots) no longer count, and a new round among the three commits on a permutation of three
/// slots, each robot's slot the one at its position in the member list.
#[test]
fn a_member_change_resets_the_round_and_renegotiates_among_the_rest() {
    let net = InProcessNetwork::new(FaultConfig::default(), 1).unwrap();
    let cfg = NegotiationConfig::default();
    let all: Vec<u32> = vec![10, 11, 12, 13];
    let proposal = |k: usize, n: usize| Proposal {
        positions: (0..n).map(|j| j as f64 * 0.1 + k as f64).collect(),
        cost: 1.0 + k as f64,
        feasible: true,
        margin: 0.2,
    };
    let mut nodes: Vec<_> = all
        .iter()
        .enumerate()
        .map(|(k, &id)| {
            let mut bus = net.endpoint(id);
            let rx = bus.subscribe(&cfg.channel).unwrap();
            let mut neg = Negotiator::new(cfg.clone(), id, &all).unwrap();
            neg.set_candidate(Some(proposal(k, 4)), targets_for(k, 4), [k as f64, 0.0])
                .unwrap();
            (bus, rx, neg)
        })
        .collect();
    let step = |nodes: &mut Vec<(comms::InProcessBus, Box<dyn comms::Receiver>, Negotiator)>,
                t: f64| {
        net.set_time(t);
        for (bus, rx, neg) in nodes.iter_mut() {
            let mut out = Vec::new();
            while let Some(env) = rx.try_recv() {
                out.extend(neg.handle(t, &env));
            }
            out.extend(neg.tick(t));
            for m in out {
                bus.publish(&cfg.channel, m).unwrap();
            }
        }
    };
    for m in nodes[0].2.start_round(0.0) {
        nodes[0].0.publish(&cfg.channel, m).unwrap();
    }
    let mut t = 0.0;
    while t < 5.0 && !nodes.iter().all(|(_, _, n)| n.committed()) {
        t += 0.01;
        step(&mut nodes, t);
    }
    assert!(nodes.iter().all(|(_, _, n)| n.committed()));
    let old_round = nodes[0].2.round();
    // Robot 11 leaves; it keeps talking in a new round of its own with four slots.
    let left = nodes.remove(1);
    let (mut left_bus, _, mut left_neg) = left;
    let rest: Vec<u32> = vec![10, 12, 13];
    for (k, (_, _, neg)) in nodes.iter_mut().enumerate() {
        neg.set_members(&rest).unwrap();
        assert!(!neg.committed() && neg.outcome().is_none() && !neg.active());
        assert!(
            neg.set_candidate(Some(proposal(k, 4)), targets_for(k, 4), [0.0; 2])
                .is_err(),
            "four slots for three members"
        );
        neg.set_candidate(Some(proposal(k, 3)), targets_for(k, 3), [k as f64, 1.0])
            .unwrap();
    }
    for m in left_neg.start_round(t) {
        left_bus.publish(&cfg.channel, m).unwrap();
    }
    for m in nodes[1].2.start_round(t) {
        nodes[1].0.publish(&cfg.channel, m).unwrap();
    }
    let t0 = t;
    while t < t0 + 5.0 && !nodes.iter().all(|(_, _, n)| n.committed()) {
        t += 0.01;
        step(&mut nodes, t);
    }
    let outcomes: Vec<_> = nodes
        .iter()
        .map(|(_, _, n)| n.outcome().cloned().expect("decided"))
        .collect();
    assert!(nodes.iter().all(|(_, _, n)| n.committed()), "not committed");
    assert!(outcomes[0].round > old_round);
    let mut slots = outcomes[0].assignment.clone();
    slots.sort_unstable();
    assert_eq!(slots, vec![0, 1, 2], "a permutation of three slots");
    for (k, o) in outcomes.iter().enumerate() {
        assert_eq!(o.digest, outcomes[0].digest);
        assert_eq!(o.positions.len(), 3);
        assert_eq!(o.my_slot, Some(o.assignment[k]), "slot by member position");
    }
    assert!(nodes.iter().all(|(_, _, n)| n.conflicts() == 0));
    // A member list without this robot is refused.
    assert!(nodes[0].2.set_members(&[12, 13]).is_err());
}
