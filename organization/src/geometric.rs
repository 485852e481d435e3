//! Baseline organizer without force reasoning: robots spread evenly (by arc length) over the parts
//! of `I_e` whose pushing normal points along the desired push, over all of `I_e` for pure
//! rotation. It reports cost and feasibility honestly (same evaluator as the force-based one), so
//! the two can be compared.

use crate::organizer::{
    Decision, Organizer, OrganizerError, OrganizerInput, Proposal, validate_input,
};
use crate::problem::{FormationEvaluator, FormationParams};
use crate::registry::{BuildContext, Registered};
use geometry::{FeasibleSet, Vec2};
use serde::{Deserialize, Serialize};

/// Below this ‖f_t‖ (N) the push has no direction and the robots spread over all of `I_e`.
const NO_PUSH: f64 = 1e-6;
/// An edge "faces the push" when its normal makes less than ~84° with it.
const FACING_COS: f64 = 0.1;

/// The geometric baseline.
#[derive(Debug, Clone, Default)]
pub struct GeometricOrganizer {
    params: FormationParams,
}

impl GeometricOrganizer {
    /// A baseline evaluated (not optimized) with these problem constants.
    pub fn new(params: FormationParams) -> Result<Self, OrganizerError> {
        params.validate()?;
        Ok(Self { params })
    }
}

/// Positions spread evenly over the pieces of `set` whose normal faces `push` (object frame).
pub fn spread_facing(set: &FeasibleSet, n: usize, push: Vec2) -> Vec<f64> {
    let norm = push.norm();
    let facing: Vec<_> = set
        .pieces()
        .iter()
        .filter(|p| norm < NO_PUSH || p.normal.dot(&push) / norm > FACING_COS)
        .collect();
    let facing = if facing.is_empty() {
        set.pieces().iter().collect()
    } else {
        facing
    };
    let total: f64 = facing.iter().map(|p| p.length).sum();
    (0..n)
        .map(|k| {
            let mut s = (k as f64 + 0.5) / n as f64 * total;
            for p in &facing {
                if s <= p.length {
                    return set.wrap(p.w_start + s);
                }
                s -= p.length;
            }
            // Rounding left s a hair beyond the last piece: put it at that piece's end.
            facing
                .last()
                .map_or(0.0, |p| set.wrap(p.w_start + p.length * 0.999_999))
        })
        .collect()
}

/// The baseline's section of `[organization]`: it has no settings of its own (it is evaluated
/// with the shared problem).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GeometricConfig {}

impl Registered for GeometricOrganizer {
    const NAME: &'static str = "geometric";
    const ABOUT: &'static str = "geometric baseline: robots spread over the edges facing the push";
    type Config = GeometricConfig;

    fn validate(_: &GeometricConfig) -> Result<(), OrganizerError> {
        Ok(())
    }

    fn build(_: GeometricConfig, ctx: &BuildContext) -> Result<Self, OrganizerError> {
        Self::new(ctx.problem.clone())
    }
}

impl Organizer for GeometricOrganizer {
    fn name(&self) -> &str {
        Self::NAME
    }

    fn organize(&mut self, input: &OrganizerInput<'_>) -> Result<Decision, OrganizerError> {
        validate_input(input)?;
        let positions = spread_facing(input.set, input.robots.len(), input.f_d.xy());
        let mut ev = FormationEvaluator::new(input.set, self.params.clone())?;
        if let Some(cur) = input.current {
            let mut cur_sorted = cur.to_vec();
            cur_sorted.sort_by(f64::total_cmp);
            let same = cur_sorted
                .iter()
                .zip(&positions)
                .all(|(a, b)| input.set.cyclic_distance(*a, *b) < 1e-6);
            if same {
                return Ok(Decision::Keep);
            }
        }
        let e = ev.evaluate(&positions, input.f_d, input.lookahead);
        Ok(Decision::Propose(Proposal {
            positions,
            cost: e.cost,
            feasible: e.feasible,
            margin: e.margin,
        }))
    }
}
