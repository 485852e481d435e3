//! The least number of robots that can produce every wrench of a path, with the formations.
//!
//! For each `N` in the range (ascending) the wrenches are walked in path order: the current
//! formation is kept while it produces the next wrench with the required margin; otherwise a new
//! one is synthesized for that wrench and as many following ones (up to a window) as possible.
//! `N` is enough when every wrench got a formation. The robot radius comes from the feasible set's
//! [`ContactParams`](geometry::ContactParams), so it cannot disagree with the set.
//!
//! ALPSO is a stochastic search: "no formation found" after `restarts` seeded runs, for the
//! window and then for the wrench alone with [`CONFIRM_SEARCHES`] more seeds, is strong
//! evidence, not proof, that `N` is too few. Wrenches with `‖f_t‖ > N f̄` are skipped as
//! provably impossible without searching.

use crate::force_based::{ForceBasedConfig, mix, synthesize};
use crate::organizer::OrganizerError;
use crate::problem::{FormationEvaluator, FormationParams};
use geometry::{FeasibleSet, Vec3};
use serde::{Deserialize, Serialize};
use std::ops::RangeInclusive;
use thiserror::Error;

/// Look-ahead window: how many following wrenches one new formation tries to cover.
const WINDOW: usize = 8;

/// Seeded searches for one wrench alone, beyond the window's, before a count is judged too few
/// for it ([`robots_needed`]'s answer is evidence from a stochastic search, and a wrong "too
/// few" is the costly error).
const CONFIRM_SEARCHES: usize = 4;

/// Keeps the confirming searches' seeds apart from the window's.
const CONFIRM_SALT: u64 = 0x5eed_c0f1;

/// The question.
#[derive(Debug, Clone)]
pub struct RobotsNeededInput<'a> {
    /// The object's feasible set (carries the robot radius).
    pub set: &'a FeasibleSet,
    /// Wrenches along the path, in path order, object frame S (N, N, N·m).
    pub wrenches: &'a [Vec3],
    /// Force limit per robot `f̄`, N.
    pub f_max: f64,
    /// Least robot centre distance `d_min`, m.
    pub d_min: f64,
    /// Zonotope margin every wrench must have, wrench units.
    pub margin: f64,
    /// Seed for the searches.
    pub seed: u64,
    /// Robot counts to try, ascending.
    pub n_range: RangeInclusive<usize>,
}

/// One formation and the wrenches (indices `first..=last`) it serves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FormationSegment {
    /// First wrench served.
    pub first: usize,
    /// Last wrench served.
    pub last: usize,
    /// Positions `w_i ∈ I_e`, m.
    pub positions: Vec<f64>,
    /// Smallest margin over the wrenches served.
    pub margin: f64,
}

/// The answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotsNeeded {
    /// Least robot count that works.
    pub n: usize,
    /// Formations along the path (a change between segments is a reorganization).
    pub formations: Vec<FormationSegment>,
}

/// Why the question has no answer.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RobotsNeededError {
    /// No wrenches given.
    #[error("no wrenches given")]
    NoWrenches,
    /// The range is empty, starts at 0 or exceeds the zonotope capacity.
    #[error("robot range {start}..={end} is invalid (need 1 ≤ start ≤ end ≤ {max})", max = geometry::MAX_GENERATORS)]
    BadRange {
        /// Start.
        start: usize,
        /// End.
        end: usize,
    },
    /// Even the largest count fails.
    #[error("{n} robots cannot produce wrench {index} {wrench:?} (largest count tried)")]
    NotEnough {
        /// Largest count tried.
        n: usize,
        /// First wrench that failed with it.
        index: usize,
        /// That wrench.
        wrench: [f64; 3],
    },
    /// Bad parameters.
    #[error(transparent)]
    Organizer(#[from] OrganizerError),
}

/// Answers the question; `config` supplies the solver settings and cost weights (its `f_max`,
/// `d_min` and `required_margin` are replaced by the input's).
pub fn robots_needed(
    input: &RobotsNeededInput<'_>,
    config: &ForceBasedConfig,
) -> Result<RobotsNeeded, RobotsNeededError> {
    if input.wrenches.is_empty() {
        return Err(RobotsNeededError::NoWrenches);
    }
    let (start, end) = (*input.n_range.start(), *input.n_range.end());
    if start == 0 || start > end || end > geometry::MAX_GENERATORS {
        return Err(RobotsNeededError::BadRange { start, end });
    }
    for (index, w) in input.wrenches.iter().enumerate() {
        if !(w.x.is_finite() && w.y.is_finite() && w.z.is_finite()) {
            return Err(OrganizerError::BadWrench {
                index,
                which: "path",
                value: [w.x, w.y, w.z],
            }
            .into());
        }
    }
    let mut cfg = config.clone();
    cfg.problem = FormationParams {
        f_max: input.f_max,
        d_min: input.d_min,
        required_margin: input.margin,
        ..config.problem.clone()
    };
    cfg.validate()?;
    let mut last_failure = (0, Vec3::zeros());
    for n in start..=end {
        match plan_for(input, &cfg, n)? {
            Ok(formations) => {
                tracing::info!(n, segments = formations.len(), "robots needed");
                return Ok(RobotsNeeded { n, formations });
            }
            Err(failure) => {
                tracing::debug!(n, index = failure.0, "too few robots");
                last_failure = failure;
            }
        }
    }
    let (index, w) = last_failure;
    Err(RobotsNeededError::NotEnough {
        n: end,
        index,
        wrench: [w.x, w.y, w.z],
    })
}

type Plan = Result<Vec<FormationSegment>, (usize, Vec3)>;

fn plan_for(
    input: &RobotsNeededInput<'_>,
    cfg: &ForceBasedConfig,
    n: usize,
) -> Result<Plan, RobotsNeededError> {
    let ws = input.wrenches;
    let mut ev = FormationEvaluator::new(input.set, cfg.problem.clone())?;
    let need = cfg.problem.required_margin;
    if let Some((i, w)) = ws
        .iter()
        .enumerate()
        .find(|(_, w)| w.xy().norm() > n as f64 * input.f_max)
    {
        return Ok(Err((i, *w)));
    }
    let mut segments: Vec<FormationSegment> = Vec::new();
    let mut i = 0;
    while i < ws.len() {
        if let Some(seg) = segments.last_mut() {
            let e = ev.evaluate(&seg.positions, ws[i], &[]);
            if e.feasible && e.margin >= need - 1e-6 {
                seg.last = i;
                seg.margin = seg.margin.min(e.margin);
                i += 1;
                continue;
            }
        }
        let mut found = None;
        let mut window = WINDOW.min(ws.len() - i);
        while window >= 1 {
            let seed = mix(mix(input.seed, n as u64), (i * 31 + window) as u64);
            let p =
                synthesize(input.set, n, ws[i], &ws[i + 1..i + window], cfg, seed, None)?.proposal;
            if p.feasible && p.margin >= need - 1e-6 {
                found = Some(p);
                break;
            }
            window /= 2;
        }
        // Before concluding that `n` is too few, more seeded searches for this wrench alone: a
        // "too few" verdict can stop a team that could finish, while a search that needs more
        // tries only costs time.
        let mut attempt = 0;
        while found.is_none() && attempt < CONFIRM_SEARCHES {
            attempt += 1;
            let seed = mix(
                mix(mix(input.seed, n as u64), i as u64),
                CONFIRM_SALT + attempt as u64,
            );
            let p = synthesize(input.set, n, ws[i], &[], cfg, seed, None)?.proposal;
            if p.feasible && p.margin >= need - 1e-6 {
                found = Some(p);
            }
        }
        let Some(p) = found else {
            return Ok(Err((i, ws[i])));
        };
        let margin = ev.evaluate(&p.positions, ws[i], &[]).margin;
        segments.push(FormationSegment {
            first: i,
            last: i,
            positions: p.positions,
            margin,
        });
        i += 1;
    }
    Ok(Ok(segments))
}

#[cfg(test)]
mod tests {
    use super::*;
    use geometry::ContactParams;
    use geometry::boxes::{PaperObject, outline};

    fn plus() -> FeasibleSet {
        let (poly, _) = outline(&PaperObject::Plus.layout()).unwrap().centered();
        FeasibleSet::new(&poly, &ContactParams::default()).unwrap()
    }

    #[test]
    fn more_push_needs_more_robots_and_every_wrench_is_covered() {
        let set = plus();
        let cfg = ForceBasedConfig::default();
        let mk = |f: f64| -> Vec<Vec3> {
            (0..12)
                .map(|k| {
                    let a = k as f64 / 12.0 * std::f64::consts::TAU;
                    Vec3::new(f * a.cos(), f * a.sin(), 0.1 * a.sin())
                })
                .collect()
        };
        let mut prev = 0;
        for f in [2.0, 4.0, 8.0] {
            let ws = mk(f);
            let input = RobotsNeededInput {
                set: &set,
                wrenches: &ws,
                f_max: 5.0,
                d_min: 0.32,
                margin: 0.1,
                seed: 1,
                n_range: 1..=8,
            };
            let r = robots_needed(&input, &cfg).unwrap();
            // 8 N cannot come from one 5 N robot: ‖Σ f_i n_i‖ ≤ Σ f_i ≤ N f̄.
            assert!(r.n as f64 * 5.0 >= f, "{f} N with {} robots", r.n);
            assert!(r.n >= prev, "more force, fewer robots?");
            prev = r.n;
            // Independent check of every wrench against its segment's formation.
            let mut ev = FormationEvaluator::new(&set, FormationParams::default()).unwrap();
            let mut covered = 0;
            for s in &r.formations {
                assert_eq!(s.positions.len(), r.n);
                for (k, w) in ws.iter().enumerate().take(s.last + 1).skip(s.first) {
                    let e = ev.evaluate(&s.positions, *w, &[]);
                    assert!(e.feasible && e.margin >= 0.1 - 1e-3, "wrench {k}: {e:?}");
                    covered += 1;
                }
            }
            assert_eq!(covered, ws.len());
        }
    }

    #[test]
    fn impossible_wrench_and_bad_input_are_reported() {
        let set = plus();
        let cfg = ForceBasedConfig::default();
        let ws = [Vec3::new(100.0, 0.0, 0.0)];
        let mut input = RobotsNeededInput {
            set: &set,
            wrenches: &ws,
            f_max: 5.0,
            d_min: 0.32,
            margin: 0.1,
            seed: 0,
            n_range: 1..=6,
        };
        assert!(matches!(
            robots_needed(&input, &cfg),
            Err(RobotsNeededError::NotEnough { n: 6, index: 0, .. })
        ));
        input.n_range = 0..=3;
        assert!(matches!(
            robots_needed(&input, &cfg),
            Err(RobotsNeededError::BadRange { start: 0, end: 3 })
        ));
        input.wrenches = &[];
        assert_eq!(
            robots_needed(&input, &cfg),
            Err(RobotsNeededError::NoWrenches)
        );
    }
}
