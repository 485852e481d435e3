//! The organization pipeline across robots: every robot searches with its own seed, they negotiate
//! over a lossy bus, adopt the best proposal, split the slots and plan collision-free paths.

use comms::{Bus, FaultConfig, InProcessNetwork, Mode};
use geometry::boxes::{PaperObject, outline};
use geometry::{ContactParams, FeasibleSet, Pose2, Vec2, Vec3};
use organization::navigation::{
    NavConfig, Obstacles, OccupancyGrid, plan_on_grid, pre_contact_pose,
};
use organization::negotiation::{NegotiationConfig, Negotiator};
use organization::{
    Decision, ForceBasedConfig, ForceBasedOrganizer, KnownRobot, Organizer, OrganizerInput,
    adopt_best,
};

#[test]
fn five_robots_agree_and_drive_to_the_adopted_formation() {
    let (poly, _) = outline(&PaperObject::Plus.layout()).unwrap().centered();
    let set = FeasibleSet::new(&poly, &ContactParams::default()).unwrap();
    let object_pose = Pose2::new(2.0, 1.5, 0.2);
    let starts = [
        Vec2::new(0.3, 0.3),
        Vec2::new(3.7, 0.3),
        Vec2::new(0.3, 2.7),
        Vec2::new(3.7, 2.7),
        Vec2::new(2.0, 0.25),
    ];
    let robots: Vec<KnownRobot> = starts
        .iter()
        .enumerate()
        .map(|(i, p)| KnownRobot {
            id: i as u32,
            pose_w: Pose2::new(p.x, p.y, 0.0),
            mode: Mode::Idle,
        })
        .collect();
    let f_d = Vec3::new(2.5, 1.0, 0.15);
    let lookahead = [Vec3::new(2.5, 1.5, 0.1), Vec3::new(2.0, 2.0, 0.0)];
    let nav = NavConfig::default();

    // Each robot's own search.
    let mut proposals = Vec::new();
    for r in &robots {
        let mut org = ForceBasedOrganizer::new(ForceBasedConfig::default(), r.id).unwrap();
        let input = OrganizerInput {
            set: &set,
            object_pose_w: object_pose,
            f_d,
            lookahead: &lookahead,
            robots: &robots,
            current: None,
            occupied: &[],
        };
        let Decision::Propose(p) = org.organize(&input).unwrap() else {
            panic!("no formation yet: must propose")
        };
        assert!(p.feasible);
        proposals.push((r.id, p));
    }
    let (best_id, best) = adopt_best(&proposals).unwrap().clone();

    // Negotiation over a bus losing 30 % of the copies.
    let faults = FaultConfig {
        loss: 0.3,
        latency: 0.01,
        jitter: 0.02,
        ..FaultConfig::default()
    };
    let net = InProcessNetwork::new(faults, 42).unwrap();
    let ncfg = NegotiationConfig::default();
    let members: Vec<u32> = robots.iter().map(|r| r.id).collect();
    let mut nodes: Vec<_> = proposals
        .iter()
        .zip(&starts)
        .map(|((id, p), start)| {
            let mut bus = net.endpoint(*id);
            let rx = bus.subscribe(&ncfg.channel).unwrap();
            let mut neg = Negotiator::new(ncfg.clone(), *id, &members).unwrap();
            let targets = p
                .positions
                .iter()
                .map(|&w| {
                    let t = pre_contact_pose(&set, w, object_pose, nav.standoff).position();
                    [t.x, t.y]
                })
                .collect();
            neg.set_candidate(Some(p.clone()), targets, [start.x, start.y])
                .unwrap();
            (bus, rx, neg)
        })
        .collect();
    for (bus, _, neg) in nodes.iter_mut() {
        for m in neg.start_round(0.0) {
            bus.publish(&ncfg.channel, m).unwrap();
        }
    }
    let mut t = 0.0;
    while t < 20.0 && !nodes.iter().all(|(_, _, n)| n.committed()) {
        t += 0.01;
        net.set_time(t);
        for (bus, rx, neg) in nodes.iter_mut() {
            let mut out = Vec::new();
            while let Some(env) = rx.try_recv() {
                out.extend(neg.handle(t, &env));
            }
            out.extend(neg.tick(t));
            for m in out {
                bus.publish(&ncfg.channel, m).unwrap();
            }
        }
    }
    let outcomes: Vec<_> = nodes
        .iter()
        .map(|(_, _, n)| {
            assert!(n.committed() && n.conflicts() == 0);
            n.outcome().unwrap().clone()
        })
        .collect();
    assert_eq!(outcomes[0].chosen, Some(best_id));
    assert_eq!(outcomes[0].positions, best.positions);

    // Everyone drives to its slot, avoiding the object and the others (still at their starts).
    for (k, o) in outcomes.iter().enumerate() {
        let slot = o.my_slot.unwrap();
        let goal = Vec2::new(o.targets[slot][0], o.targets[slot][1]);
        let others: Vec<Vec2> = starts
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != k)
            .map(|(_, p)| *p)
            .collect();
        let obstacles = Obstacles::new(Some(set.polygon()), object_pose, &others).unwrap();
        let grid = OccupancyGrid::build(&nav, &obstacles).unwrap();
        let path = plan_on_grid(&nav, &grid, &obstacles, starts[k], goal).unwrap();
        assert!(
            path.windows(2)
                .all(|s| obstacles.segment_clear(&nav, s[0], s[1]))
        );
    }
}
