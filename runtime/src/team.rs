//! The team rules a robot node applies to its teammates' statuses, as pure functions of what it
//! has heard: when the whole team is ready to push, how long a silence means a teammate is gone
//! (its leaving the team is [`crate::view`]'s rule), and which teammates stand in the way. Pure
//! so that they are tested here on hand-made statuses, and so that a robot node
//! in any process (in the simulation, over LCM, on hardware) applies exactly the same rules.

use comms::RobotStatusMsg;
use control::robot::{Mode, RobotStatus};
use geometry::Vec2;

/// A teammate's status counts as current for readiness this long after its stamp, s (20 status
/// periods at 100 Hz: a few lost statuses do not drop the team out of Push).
pub const READY_STATUS_MAX_AGE_S: f64 = 0.2;

/// True when the team may push: this robot (`me`, index `index`) is in contact near its target in
/// a formation, and every other member of the team (`members`, robot indices: robots that left
/// the view do not count) has reported, within [`READY_STATUS_MAX_AGE_S`] of `now_s`, that it is
/// in Contact or Push, near its target, in the same formation.
pub fn team_ready(
    index: usize,
    me: &RobotStatus,
    team: &[Option<RobotStatusMsg>],
    members: &[usize],
    now_s: f64,
) -> bool {
    let Some(f) = me.formation_id else {
        return false;
    };
    me.near_target
        && me.in_contact
        && members.iter().all(|&i| {
            i == index
                || team.get(i).and_then(Option::as_ref).is_some_and(|s| {
                    s.formation == Some(f)
                        && (s.mode == Mode::Contact || s.mode == Mode::Push)
                        && s.near_target
                        && now_s - s.stamp < READY_STATUS_MAX_AGE_S
                })
        })
}

/// The least peer timeout, s: 15 status periods at 100 Hz (a robot that dies is noticed within
/// 0.2 s, as over LCM on a lossless link).
pub const MIN_PEER_TIMEOUT_S: f64 = 0.15;

/// Probability below which a live teammate's silence is taken to be impossible.
const FALSE_SILENCE: f64 = 1e-12;

/// The peer timeout on a network that loses each status independently with probability `loss`
/// and delays it by up to `max_delay_s`: long enough that `k` statuses in a row are lost with
/// probability below 1e-12 (`loss^k`), plus the delay, and never below [`MIN_PEER_TIMEOUT_S`].
/// Statuses come every `status_period_s`. `None` when the loss is 1 or not a probability (no
/// timeout tells a dead peer from that network).
pub fn peer_timeout_s(loss: f64, max_delay_s: f64, status_period_s: f64) -> Option<f64> {
    let usable = (0.0..1.0).contains(&loss)
        && max_delay_s.is_finite()
        && max_delay_s >= 0.0
        && status_period_s.is_finite()
        && status_period_s > 0.0;
    if !usable {
        return None;
    }
    let lost_in_a_row = if loss > 0.0 {
        (FALSE_SILENCE.ln() / loss.ln()).ceil()
    } else {
        1.0
    };
    Some((lost_in_a_row * status_period_s + max_delay_s).max(MIN_PEER_TIMEOUT_S))
}

/// The teammates with a known position, split by whether they navigate: those that do not
/// (on the object, waiting, stopped) fill the front of `standing`, those that do the front of
/// `navigating`; returns how many of each. A navigating robot gives way to both (the
/// controller's barrier, `RobotController::set_navigating_teammates`): a team plan's trajectories keep
/// clear of each other in time, but a robot off its trajectory (an MPC swinging aside, a robot
/// held up) is not where the plan has it. Teammates beyond a buffer's length are left out.
/// Allocation-free (the 100 Hz loop calls it).
pub fn teammates(
    index: usize,
    team: &[Option<RobotStatusMsg>],
    standing: &mut [Vec2],
    navigating: &mut [Vec2],
) -> (usize, usize) {
    let (mut m, mut k) = (0, 0);
    for (i, st) in team.iter().enumerate() {
        let Some(st) = st else { continue };
        if i == index || !(st.pose[0].is_finite() && st.pose[1].is_finite()) {
            continue;
        }
        let at = Vec2::new(st.pose[0], st.pose[1]);
        if st.mode != Mode::Navigate {
            if m < standing.len() {
                standing[m] = at;
                m += 1;
            }
        } else if k < navigating.len() {
            navigating[k] = at;
            k += 1;
        }
    }
    (m, k)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn status(robot: u32, mode: Mode, formation: u64, stamp: f64) -> RobotStatusMsg {
        RobotStatusMsg {
            robot,
            stamp,
            mode,
            formation: Some(formation),
            in_contact: true,
            near_target: true,
            f_des: 0.0,
            f_meas: 0.0,
            pose: [robot as f64, 0.0, 0.0],
            lateral_error: 0.0,
            orientation_error: 0.0,
            allocation_infeasible: false,
            standstill: None,
        }
    }

    fn me(formation: Option<u64>) -> RobotStatus {
        RobotStatus {
            id: 0,
            stamp: hal::Time::ZERO,
            mode: Mode::Contact,
            formation_id: formation,
            in_contact: true,
            near_target: true,
            f_des: 0.0,
            f_meas: 0.0,
            f_avg: 0.0,
            lateral_error: 0.0,
            orientation_error: 0.0,
            pose: None,
            allocation_infeasible: false,
            standstill: None,
            mpc: Default::default(),
        }
    }

    #[test]
    fn ready_needs_every_teammate_current_in_the_same_formation() {
        let team = vec![
            None,
            Some(status(1, Mode::Contact, 7, 10.0)),
            Some(status(2, Mode::Push, 7, 10.0)),
        ];
        let all = [0, 1, 2];
        assert!(team_ready(0, &me(Some(7)), &team, &all, 10.1));
        // Another formation, a stale status, a navigating teammate, no formation: not ready.
        assert!(!team_ready(0, &me(Some(8)), &team, &all, 10.1));
        assert!(!team_ready(
            0,
            &me(Some(7)),
            &team,
            &all,
            10.01 + READY_STATUS_MAX_AGE_S
        ));
        let mut nav = team.clone();
        nav[1] = Some(status(1, Mode::Navigate, 7, 10.0));
        assert!(!team_ready(0, &me(Some(7)), &nav, &all, 10.1));
        assert!(!team_ready(0, &me(None), &team, &all, 10.1));
        // A teammate never heard from is not ready.
        let mut unheard = team.clone();
        unheard[2] = None;
        assert!(!team_ready(0, &me(Some(7)), &unheard, &all, 10.1));
        // ... unless it has left the team: only members count.
        assert!(team_ready(0, &me(Some(7)), &unheard, &[0, 1], 10.1));
        assert!(team_ready(0, &me(Some(7)), &nav, &[0, 2], 10.1));
    }

    #[test]
    fn the_peer_timeout_makes_a_live_peers_silence_a_1e12_event() {
        assert_eq!(peer_timeout_s(0.0, 0.0, 0.01), Some(MIN_PEER_TIMEOUT_S));
        let t = peer_timeout_s(0.3, 0.03, 0.01).unwrap();
        // 23 losses in a row at 30 %: 0.3^23 ≈ 1e-12.
        assert!((t - 0.26).abs() < 1e-9, "{t}");
        assert!(0.3f64.powi(((t - 0.03) / 0.01).round() as i32) < 1e-12);
        assert!(peer_timeout_s(0.5, 0.0, 0.01).unwrap() > 0.39);
        assert_eq!(peer_timeout_s(1.0, 0.0, 0.01), None);
        assert_eq!(peer_timeout_s(f64::NAN, 0.0, 0.01), None);
        assert_eq!(peer_timeout_s(0.1, f64::NAN, 0.01), None);
    }

    #[test]
    fn teammates_are_split_into_standing_and_navigating() {
        let mut team = vec![
            Some(status(0, Mode::Navigate, 1, 0.0)),
            Some(status(1, Mode::Contact, 1, 0.0)),
            Some(status(2, Mode::Navigate, 1, 0.0)),
            Some(status(3, Mode::Push, 1, 0.0)),
            None,
        ];
        let (mut s, mut n) = ([Vec2::zeros(); 4], [Vec2::zeros(); 4]);
        assert_eq!(teammates(2, &team, &mut s, &mut n), (2, 1));
        assert_eq!((s[0].x, s[1].x, n[0].x), (1.0, 3.0, 0.0));
        // Itself and a teammate without a position are never in it.
        assert_eq!(teammates(1, &team, &mut s, &mut n), (1, 2));
        team[3].as_mut().unwrap().pose[0] = f64::NAN;
        team[0].as_mut().unwrap().pose[1] = f64::NAN;
        assert_eq!(teammates(2, &team, &mut s, &mut n), (1, 0));
        // A full buffer drops the rest, never panics.
        let (mut none, mut nothing): ([Vec2; 0], [Vec2; 0]) = ([], []);
        assert_eq!(teammates(1, &team, &mut none, &mut nothing), (0, 0));
    }
}
