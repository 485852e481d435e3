//! Whether the robots left after robots leave the team can finish the path: organization's
//! robots-needed search (what `cotransport robots-needed` runs on the whole path) on the part of
//! the path still ahead of the object. The organizer nodes call it when their view changes.

use anyhow::Result;
use organization::{RobotsNeededError, RobotsNeededInput, robots_needed};
use runtime::nodes::organizer::TeamSizeCheck;
use scenario::Scenario;

/// Spacing of the path's wrench samples, m (as `cotransport robots-needed`).
const SAMPLE_SPACING: f64 = 0.02;

/// The check for scenario `s`: given the robots left, the object's progress (fraction of the
/// path) and the control logic's current look-ahead wrenches (made from its estimate of the
/// object's load), `Some(need)` when they cannot exert every wrench of the rest of the path —
/// the path's wrenches from what the robots were told of the load (the prior; without one the
/// proportional law's) and the look-ahead. `need` is
/// the least count that can (searched up to the scenario's team size); when even the whole team
/// could not, it is one more than the team, a lower bound.
///
/// "Can exert" is judged without the organizer's robustness margin (`required_margin`): that
/// margin is a preference among formations, and the team sets up and pushes with less
/// (the proposal's softening). Near the zonotope's origin vertex a small wrench cannot have
/// it at all — with a robot of rect-square lost, a pure push of 0.71 N that three robots
/// exert had at most 0.091 N of the 0.1 N asked, and the team was stopped "too few" though
/// three finish the path on other seeds. A stop needs the wrench out of reach.
pub fn team_size_check(s: &Scenario) -> Result<TeamSizeCheck> {
    let path = s.logic_path()?;
    let length = path.length();
    let wrenches = control::logic::demanded_wrenches(
        &path,
        &s.logic,
        &s.prior_load()?
            .unwrap_or(control::friction::ObjectLoad::NONE),
        SAMPLE_SPACING,
    );
    let set = s.feasible_set()?;
    let cfg = s.organizer_config()?;
    let (team, f_max, d_min, seed) = (
        s.robots.count,
        s.robots.max_force,
        s.robots.min_distance,
        s.seed,
    );
    Ok(Box::new(
        move |have: usize, progress: f64, lookahead: &[geometry::Vec3]| {
            // The part still ahead: the sample at or just behind the object's progress onwards.
            let at = if progress.is_finite() {
                progress.clamp(0.0, 1.0) * length
            } else {
                0.0
            };
            let first = wrenches.iter().rposition(|(s, _)| *s <= at).unwrap_or(0);
            let ahead: Vec<_> = wrenches[first..]
                .iter()
                .map(|(_, w)| *w)
                .chain(lookahead.iter().copied().filter(|w| w.norm() > 1e-9))
                .collect();
            if have == 0 {
                return Some(1);
            }
            if ahead.is_empty() || have > geometry::MAX_GENERATORS {
                return None;
            }
            let input = RobotsNeededInput {
                set: &set,
                wrenches: &ahead,
                f_max,
                d_min,
                margin: 0.0,
                seed,
                n_range: have..=team.max(have),
            };
            match robots_needed(&input, &cfg) {
                Ok(plan) if plan.n <= have => None,
                Ok(plan) => Some(plan.n),
                Err(RobotsNeededError::NotEnough { n, .. }) => Some(n + 1),
                Err(e) => {
                    // A malformed question (the scenario was validated, so this is a bug): do not
                    // stop the team on it.
                    tracing::error!(error = %e, "robots-needed check failed");
                    None
                }
            }
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use geometry::Vec3;

    /// Three robots can push rect-square's object straight ahead with zero torque (one on the
    /// middle of the back edge suffices: a formation the evaluator calls feasible), however
    /// small the push: no seed may call them too few. A push of 0.71 N had 0.091 of the
    /// robustness margin's 0.1 N at most, and seed 5 stopped a team of three that finishes.
    #[test]
    fn a_small_push_three_robots_exert_is_never_too_few() {
        for seed in 1..=6 {
            let mut s = scenario::builtin::builtin("rect-square").unwrap();
            s.seed = seed;
            let mut check = team_size_check(&s).unwrap();
            for push in [0.5, 0.71, 0.78, 0.94] {
                let w = Vec3::new(push, 0.0, 0.0);
                assert_eq!(check(3, 0.0, &[w; 4]), None, "seed {seed}, push {push} N");
            }
        }
    }

    /// What the robots left cannot exert is still named: one robot cannot hold rect-square's
    /// object on its path (the path's turns need torque of both signs), and no team exerts
    /// more than its robots' force limits together.
    #[test]
    fn what_is_out_of_reach_is_named() {
        let s = scenario::builtin::builtin("rect-square").unwrap();
        let mut check = team_size_check(&s).unwrap();
        assert!(check(1, 0.0, &[]).is_some());
        let beyond = Vec3::new(4.0 * s.robots.max_force + 1.0, 0.0, 0.0);
        assert_eq!(check(3, 0.0, &[beyond]), Some(s.robots.count + 1));
        assert_eq!(check(0, 0.0, &[]), Some(1));
    }
}
