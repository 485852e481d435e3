//! The default organizer: problem (3) solved by ALPSO, with a re-planning policy.
//!
//! Policy: if there is no current formation, or it cannot produce `f_d` and every look-ahead
//! wrench (margin < 0 or (3c) violated), search and propose the best formation found. Otherwise
//! search (the current formation seeds one particle) and propose only when the new cost beats the
//! current one by `hysteresis`; else keep. "Distributed": every robot runs its own organizer with
//! its own seed (`seed ^ robot id`), shares its proposal, and all adopt
//! [`adopt_best`](crate::organizer::adopt_best).

use crate::alpso::{Alpso, AlpsoConfig, Problem};
use crate::organizer::{
    Decision, Organizer, OrganizerError, OrganizerInput, Proposal, validate_input,
};
use crate::problem::{FormationEvaluator, FormationParams, FormationProblem};
use crate::registry::{BuildContext, Registered};
use geometry::{FeasibleSet, Vec3};
use serde::{Deserialize, Serialize};

/// Configuration of the force-based organizer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ForceBasedConfig {
    /// Problem (3) constants.
    pub problem: FormationParams,
    /// Solver parameters.
    pub alpso: AlpsoConfig,
    /// A new formation must be this much cheaper (dimensionless cost units) to replace a working one.
    pub hysteresis: f64,
    /// Independent ALPSO runs (different seeds); the best result is kept. With
    /// `alpso.stop_when_feasible` the first feasible run ends the search.
    pub restarts: usize,
    /// Finish each feasible run with a compass search (steps 4 cm → 0.5 mm) that keeps the
    /// constraints satisfied: the swarm finds the basin, the compass search its bottom.
    pub polish: bool,
    /// Base seed; each call uses `seed ^ robot_id ^ call counter` mixed.
    pub seed: u64,
}

impl Default for ForceBasedConfig {
    fn default() -> Self {
        Self {
            problem: FormationParams::default(),
            alpso: AlpsoConfig::default(),
            hysteresis: 0.05,
            restarts: 3,
            polish: true,
            seed: 0,
        }
    }
}

impl ForceBasedConfig {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), OrganizerError> {
        self.problem.validate()?;
        self.alpso.validate()?;
        if !(self.hysteresis.is_finite() && self.hysteresis >= 0.0) {
            return Err(OrganizerError::BadParameter {
                field: "hysteresis",
                value: self.hysteresis,
                expected: "finite, ≥ 0",
            });
        }
        if self.restarts == 0 {
            return Err(OrganizerError::BadParameter {
                field: "restarts",
                value: 0.0,
                expected: "≥ 1",
            });
        }
        Ok(())
    }
}

/// Result of one search.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchResult {
    /// The best proposal found (feasible if any feasible point was seen).
    pub proposal: Proposal,
    /// Objective evaluations used.
    pub evaluations: usize,
}

/// Solves problem (3) for `n` robots on `set` (no policy): best formation for `f_d` and the
/// look-ahead wrenches. `start` seeds one particle. Tries up to `restarts` seeds until feasible.
pub fn synthesize(
    set: &FeasibleSet,
    n: usize,
    f_d: Vec3,
    lookahead: &[Vec3],
    config: &ForceBasedConfig,
    seed: u64,
    start: Option<&[f64]>,
) -> Result<SearchResult, OrganizerError> {
    synthesize_around(set, n, f_d, lookahead, config, seed, start, &[])
}

/// As [`synthesize`], with places taken by robots outside the team (`occupied`, centres in S):
/// every slot keeps the free distance of (3c) from them.
#[allow(clippy::too_many_arguments)]
pub fn synthesize_around(
    set: &FeasibleSet,
    n: usize,
    f_d: Vec3,
    lookahead: &[Vec3],
    config: &ForceBasedConfig,
    seed: u64,
    start: Option<&[f64]>,
    occupied: &[geometry::Vec2],
) -> Result<SearchResult, OrganizerError> {
    config.validate()?;
    if n == 0 {
        return Err(OrganizerError::NoRobots);
    }
    if n > geometry::MAX_GENERATORS {
        return Err(OrganizerError::TooManyRobots(n));
    }
    let evaluator = FormationEvaluator::new(set, config.problem.clone())?.with_occupied(occupied);
    let mut problem = FormationProblem {
        evaluator,
        n,
        f_d,
        lookahead,
    };
    let mut solver = Alpso::new(config.alpso.clone())?;
    let mut evaluations = 0;
    let mut best: Option<Proposal> = None;
    for k in 0..config.restarts {
        let s = mix(seed, k as u64);
        let r = solver.solve(&mut problem, s, start)?;
        evaluations += r.evaluations;
        let mut positions: Vec<f64> = r.x.iter().map(|&w| set.wrap(w)).collect();
        if r.feasible && config.polish {
            evaluations += polish(&mut problem, &mut positions, config.alpso.tol);
            for w in positions.iter_mut() {
                *w = set.wrap(*w);
            }
        }
        let e = problem.evaluator.evaluate(&positions, f_d, lookahead);
        let p = Proposal {
            positions,
            cost: e.cost,
            feasible: e.feasible,
            margin: e.margin,
        };
        let better = match &best {
            None => true,
            Some(b) => match (b.feasible, p.feasible) {
                (false, true) => true,
                (true, false) => false,
                (true, true) => p.cost < b.cost,
                (false, false) => p.margin > b.margin,
            },
        };
        if better {
            best = Some(p);
        }
        if config.alpso.stop_when_feasible && best.as_ref().is_some_and(|b| b.feasible) {
            break;
        }
    }
    // restarts ≥ 1 (validated), so the loop ran and set `best`.
    let proposal = best.expect("at least one restart ran");
    tracing::debug!(
        n,
        feasible = proposal.feasible,
        cost = proposal.cost,
        margin = proposal.margin,
        evaluations,
        "formation search done"
    );
    Ok(SearchResult {
        proposal,
        evaluations,
    })
}

/// Compass search from a feasible `x`: moves one variable by ±step while that lowers the cost and
/// keeps every constraint ≤ tol; halves the step when no move helps. Returns evaluations used.
fn polish<P: Problem>(problem: &mut P, x: &mut [f64], tol: f64) -> usize {
    let mut g = [0.0; 2];
    let mut f = problem.evaluate(x, &mut g);
    let mut evaluations = 1;
    let mut step = 0.04;
    while step >= 5e-4 {
        let mut improved = false;
        for i in 0..x.len() {
            for dir in [1.0, -1.0] {
                let old = x[i];
                x[i] = old + dir * step;
                let fi = problem.evaluate(x, &mut g);
                evaluations += 1;
                if fi < f && g.iter().all(|&gl| gl <= tol) {
                    f = fi;
                    improved = true;
                } else {
                    x[i] = old;
                }
            }
        }
        if !improved {
            step *= 0.5;
        }
    }
    evaluations
}

/// SplitMix64 step: decorrelates seeds that differ in few bits (robot ids, call counters).
pub(crate) fn mix(a: u64, b: u64) -> u64 {
    let mut z = a ^ b.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The default organizer (see the module docs for the policy).
#[derive(Debug, Clone)]
pub struct ForceBasedOrganizer {
    config: ForceBasedConfig,
    robot_id: u32,
    calls: u64,
}

impl ForceBasedOrganizer {
    /// An organizer for robot `robot_id` (its id decorrelates its search from the others').
    pub fn new(config: ForceBasedConfig, robot_id: u32) -> Result<Self, OrganizerError> {
        config.validate()?;
        Ok(Self {
            config,
            robot_id,
            calls: 0,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &ForceBasedConfig {
        &self.config
    }
}

impl Registered for ForceBasedOrganizer {
    const NAME: &'static str = "force";
    const ABOUT: &'static str = "force-based formation synthesis (zonotope + ALPSO), the paper's";
    type Config = ForceBasedConfig;

    fn validate(config: &ForceBasedConfig) -> Result<(), OrganizerError> {
        config.validate()
    }

    /// The shared problem replaces the section's and the run's seed its `seed`.
    fn build(mut config: ForceBasedConfig, ctx: &BuildContext) -> Result<Self, OrganizerError> {
        config.problem = ctx.problem.clone();
        config.seed = ctx.seed;
        Self::new(config, ctx.robot_id)
    }
}

impl Organizer for ForceBasedOrganizer {
    fn name(&self) -> &str {
        Self::NAME
    }

    fn organize(&mut self, input: &OrganizerInput<'_>) -> Result<Decision, OrganizerError> {
        validate_input(input)?;
        let n = input.robots.len();
        let seed = mix(mix(self.config.seed, self.robot_id as u64), self.calls);
        self.calls += 1;
        let current_eval = match input.current {
            Some(cur) => {
                let mut ev = FormationEvaluator::new(input.set, self.config.problem.clone())?
                    .with_occupied(input.occupied);
                Some(ev.evaluate(cur, input.f_d, input.lookahead))
            }
            None => None,
        };
        let found = synthesize_around(
            input.set,
            n,
            input.f_d,
            input.lookahead,
            &self.config,
            seed,
            input.current,
            input.occupied,
        )?
        .proposal;
        match current_eval {
            Some(cur) if cur.feasible => {
                if found.feasible && found.cost < cur.cost - self.config.hysteresis {
                    tracing::info!(old = cur.cost, new = found.cost, "better formation found");
                    Ok(Decision::Propose(found))
                } else {
                    Ok(Decision::Keep)
                }
            }
            Some(cur) => {
                tracing::info!(
                    margin = cur.margin,
                    free = cur.min_free_distance,
                    new_feasible = found.feasible,
                    "current formation cannot produce the upcoming wrenches; re-planning"
                );
                Ok(Decision::Propose(found))
            }
            None => Ok(Decision::Propose(found)),
        }
    }
}
