//! Problem (3) as numbers: a formation's cost, zonotope margins and free distances, evaluated
//! without allocation, and the same wrapped as an [`alpso::Problem`](crate::alpso::Problem).

use crate::alpso::Problem;
use crate::organizer::OrganizerError;
use geometry::{FeasibleSet, MAX_GENERATORS, Robustness, RobustnessScale, Vec2, Vec3, Zonotope};
use serde::{Deserialize, Serialize};

/// Teams of at least this many robots start half the swarm from spread formations
/// ([`FormationProblem`]'s sampler); smaller ones start uniformly, as the paper's ALPSO.
pub const SPREAD_FROM: usize = 8;

/// The constants of problem (3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FormationParams {
    /// Force limit of one robot `f̄`, N (the paper: 5 N).
    pub f_max: f64,
    /// Least centre distance between two robots `d_min`, m (> 2 r_robot); (3c) asks for a free
    /// distance of at least `d_min − 2 r_robot`.
    pub d_min: f64,
    /// Weight of `J̃_t` in the cost (dimensionless).
    pub c1: f64,
    /// Weight of `J̃_r` in the cost (dimensionless).
    pub c2: f64,
    /// Zonotope margin the optimizer aims for on every wrench, wrench units (N or N·m along the
    /// facet normal): robustness against the wrench changing before the robots re-plan.
    pub required_margin: f64,
}

impl Default for FormationParams {
    fn default() -> Self {
        Self {
            f_max: 5.0,
            d_min: 0.32,
            c1: 1.0,
            c2: 1.0,
            required_margin: 0.1,
        }
    }
}

impl FormationParams {
    /// Checks ranges (`d_min` against the robot radius is checked where the set is known).
    pub fn validate(&self) -> Result<(), OrganizerError> {
        let bad = |field, value: f64, expected| {
            Err(OrganizerError::BadParameter {
                field,
                value,
                expected,
            })
        };
        for (field, v) in [("f_max", self.f_max), ("d_min", self.d_min)] {
            if !(v.is_finite() && v > 0.0) {
                return bad(field, v, "finite, > 0");
            }
        }
        for (field, v) in [
            ("c1", self.c1),
            ("c2", self.c2),
            ("required_margin", self.required_margin),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(field, v, "finite, ≥ 0");
            }
        }
        Ok(())
    }
}

/// How one formation does on problem (3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// Cost (3a) at `f_d`, dimensionless.
    pub cost: f64,
    /// Smallest zonotope margin over `f_d` and the look-ahead wrenches.
    pub margin: f64,
    /// Smallest free distance between two robot discs, m.
    pub min_free_distance: f64,
    /// (3b) for all wrenches and (3c) for all pairs, without the extra margin.
    pub feasible: bool,
    /// As `feasible`, and the margin reaches `required_margin`.
    pub robust: bool,
}

/// Reusable evaluator of formations for one feasible set (no allocation per evaluation).
#[derive(Debug, Clone)]
pub struct FormationEvaluator<'a> {
    set: &'a FeasibleSet,
    params: FormationParams,
    scale: RobustnessScale,
    zonotope: Zonotope,
    columns: Vec<Vec3>,
    centers: Vec<Vec2>,
    /// Centres (object frame S) of robots outside the team that stand where a slot's robot
    /// would collide with them: (3c) holds against them as against a teammate.
    occupied: Vec<Vec2>,
    /// Scratch for [`reach`](Self::reach)'s scaled look-ahead wrenches.
    scaled: Vec<Vec3>,
}

impl<'a> FormationEvaluator<'a> {
    /// An evaluator; the robustness scale is the object's default (radius of gyration, `f̄`).
    pub fn new(set: &'a FeasibleSet, params: FormationParams) -> Result<Self, OrganizerError> {
        params.validate()?;
        let scale = RobustnessScale::for_object(set.polygon(), params.f_max).map_err(|e| {
            OrganizerError::BadParameter {
                field: e.field,
                value: e.value,
                expected: "a positive robustness scale",
            }
        })?;
        Ok(Self {
            set,
            params,
            scale,
            zonotope: Zonotope::default(),
            columns: Vec::with_capacity(MAX_GENERATORS),
            centers: Vec::with_capacity(MAX_GENERATORS),
            occupied: Vec::new(),
            scaled: Vec::new(),
        })
    }

    /// The evaluator with places taken by robots outside the team (their centres in S, e.g. a
    /// robot that left the team and stopped on the object): a slot keeps the free distance of
    /// (3c) from them too. Non-finite centres are dropped (a centre never seen blocks nothing).
    pub fn with_occupied(mut self, occupied_s: &[Vec2]) -> Self {
        self.occupied = occupied_s
            .iter()
            .copied()
            .filter(|c| c.x.is_finite() && c.y.is_finite())
            .collect();
        self
    }

    /// The parameters.
    pub fn params(&self) -> &FormationParams {
        &self.params
    }

    /// The feasible set.
    pub fn set(&self) -> &'a FeasibleSet {
        self.set
    }

    /// Evaluates `positions` for the current wrench `f_d` and look-ahead wrenches.
    pub fn evaluate(&mut self, positions: &[f64], f_d: Vec3, lookahead: &[Vec3]) -> Evaluation {
        let n = positions.len().min(MAX_GENERATORS);
        self.centers.clear();
        self.columns.clear();
        for &w in &positions[..n] {
            let (center, generator) = self.set.center_and_generator(w);
            self.columns.push(generator);
            self.centers.push(center);
        }
        // Squared distances, one square root at the end: sqrt is monotone and correctly
        // rounded, so this is the same number as the smallest of the distances.
        let r = self.set.params().robot_radius;
        let mut min_d2 = f64::INFINITY;
        for i in 0..n {
            let ci = self.centers[i];
            for cj in &self.centers[i + 1..n] {
                min_d2 = min_d2.min((ci - cj).norm_squared());
            }
            for c in &self.occupied {
                min_d2 = min_d2.min((ci - c).norm_squared());
            }
        }
        let min_free = min_d2.sqrt() - 2.0 * r;
        if self
            .zonotope
            .rebuild_uniform(&self.columns, self.params.f_max)
            .is_err()
        {
            // Only non-finite generators fail here; such a formation is simply infeasible.
            return Evaluation {
                cost: f64::INFINITY,
                margin: f64::NEG_INFINITY,
                min_free_distance: min_free,
                feasible: false,
                robust: false,
            };
        }
        let rob = Robustness::evaluate(&self.zonotope, f_d);
        let mut margin = rob.margin;
        for w in lookahead {
            margin = margin.min(self.zonotope.margin(*w));
        }
        let cost = rob.cost(&self.scale, self.params.c1, self.params.c2);
        let free_ok = min_free >= self.params.d_min - 2.0 * r - 1e-9;
        let feasible = free_ok && margin >= -1e-9;
        Evaluation {
            cost,
            margin,
            min_free_distance: min_free,
            feasible,
            robust: feasible && margin >= self.params.required_margin - 1e-6,
        }
    }
}

/// Bisection steps of [`FormationEvaluator::reach`]: the part is found to `2⁻¹⁰` of the demand.
pub const REACH_STEPS: usize = 10;

impl FormationEvaluator<'_> {
    /// The largest part `α ∈ [0, 1]` of the wrenches (`f_d` and every look-ahead wrench scaled
    /// alike) that `positions` can exert with (3c) met: 1 when [`evaluate`](Self::evaluate) finds
    /// it feasible, 0 when it cannot exert even a little of them (or its robots do not fit).
    ///
    /// The formation's zonotope holds the origin (every robot idle) and is convex, so the
    /// wrenches it holds scaled by `α` are those with `α ≤ α*`: bisection finds `α*`. The scaled
    /// look-ahead goes through a buffer kept in the evaluator (no allocation once it has grown).
    pub fn reach(&mut self, positions: &[f64], f_d: Vec3, lookahead: &[Vec3]) -> f64 {
        if self.evaluate(positions, f_d, lookahead).feasible {
            return 1.0;
        }
        let mut scaled = std::mem::take(&mut self.scaled);
        let mut at = |ev: &mut Self, alpha: f64| {
            scaled.clear();
            scaled.extend(lookahead.iter().map(|w| w * alpha));
            ev.evaluate(positions, f_d * alpha, &scaled).feasible
        };
        let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
        if !at(self, 0.0) {
            self.scaled = scaled;
            return 0.0;
        }
        for _ in 0..REACH_STEPS {
            let mid = 0.5 * (lo + hi);
            if at(self, mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        self.scaled = scaled;
        lo
    }
}

/// Problem (3) for ALPSO: `n` periodic variables on `[0, L)`, two constraints
/// (margin short of `required_margin`, scaled by `f̄`; free distance short of `d_min − 2r`,
/// scaled by `d_min`).
pub struct FormationProblem<'a, 'w> {
    /// The evaluator.
    pub evaluator: FormationEvaluator<'a>,
    /// Robots (variables).
    pub n: usize,
    /// Current desired wrench.
    pub f_d: Vec3,
    /// Look-ahead wrenches.
    pub lookahead: &'w [Vec3],
}

impl Problem for FormationProblem<'_, '_> {
    fn n_vars(&self) -> usize {
        self.n
    }
    fn n_constraints(&self) -> usize {
        2
    }
    fn bounds(&self, _i: usize) -> (f64, f64) {
        (0.0, self.evaluator.set.total_length())
    }
    fn periodic(&self, _i: usize) -> bool {
        true
    }
    fn evaluate(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        let e = self.evaluator.evaluate(x, self.f_d, self.lookahead);
        let p = &self.evaluator.params;
        let r = self.evaluator.set.params().robot_radius;
        g[0] = (p.required_margin - e.margin) / p.f_max;
        // 1 mm of slack so a point within the solver's tolerance still meets (3c) exactly.
        g[1] = ((p.d_min - 2.0 * r + 1e-3) - e.min_free_distance) / p.d_min;
        if g[0].is_nan() {
            g[0] = f64::INFINITY;
        }
        e.cost
    }
    /// A spread formation: the robots in order round `I_e` with arc-length gaps of at least
    /// `d_min` (when `n d_min` fits; else equal gaps), the rest of the length shared out at
    /// random (uniform spacings), from a random first place. Two neighbours on one straight
    /// piece are then at least `d_min` apart, so (3c) can fail only across corners, where the
    /// uniform points of many robots nearly always fail it (N = 16: none of 43 000 in a run).
    fn sample(&mut self, rng: &mut dyn rand::RngCore, x: &mut [f64]) -> bool {
        use rand::Rng;
        let n = self.n.min(x.len());
        // Teams of the paper's size keep its uniform swarm (the reference): uniform points meet
        // (3c) often enough there, and with the spread half l-circle seed 10 went 4.6 cm off.
        if n < SPREAD_FROM {
            return false;
        }
        let length = self.evaluator.set.total_length();
        let gap = self.evaluator.params.d_min.min(length / n as f64);
        let slack = length - gap * n as f64;
        // Uniform spacings: exponential draws normalised to the slack (the first n of the
        // n + 1 gaps round the circle; the last closes it).
        let mut total = 0.0;
        for xi in x[..n].iter_mut() {
            let e = -(1.0 - rng.random::<f64>()).ln();
            *xi = e;
            total += e;
        }
        total += -(1.0 - rng.random::<f64>()).ln();
        let mut w = rng.random_range(0.0..length);
        for xi in x[..n].iter_mut() {
            let share = *xi / total;
            *xi = self.evaluator.set.wrap(w);
            w += gap + slack * share;
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use geometry::{ContactParams, Polygon};
    use proptest::prelude::*;

    fn square_set() -> FeasibleSet {
        let sq = Polygon::new(vec![
            Vec2::new(-0.5, -0.5),
            Vec2::new(0.5, -0.5),
            Vec2::new(0.5, 0.5),
            Vec2::new(-0.5, 0.5),
        ])
        .unwrap();
        FeasibleSet::new(&sq, &ContactParams::default()).unwrap()
    }

    /// The part of `w` inside the zonotope by its ray from the origin (the robots idle), a
    /// second reading of reach independent of the bisection.
    fn ray_part(z: &Zonotope, w: Vec3) -> f64 {
        if w.norm() == 0.0 {
            return 1.0;
        }
        (z.ray_exit(Vec3::zeros(), w) / w.norm()).clamp(0.0, 1.0)
    }

    proptest! {
        /// Against the ray exits of the formation's zonotope: the reach of a set of wrenches is
        /// the least part of any of them inside it (when the robots fit).
        #[test]
        fn reach_is_the_least_ray_part(
            places in prop::collection::vec(0.0..1.0f64, 3..6),
            wrenches in prop::collection::vec((-20.0..20.0f64, -20.0..20.0f64, -3.0..3.0f64), 1..4),
        ) {
            let set = square_set();
            let params = FormationParams { d_min: 0.3, ..FormationParams::default() };
            let positions: Vec<f64> = places.iter().map(|u| u * set.total_length()).collect();
            let mut ev = FormationEvaluator::new(&set, params.clone()).unwrap();
            let w: Vec<Vec3> = wrenches.iter().map(|(x, y, t)| Vec3::new(*x, *y, *t)).collect();
            let fits = ev.evaluate(&positions, Vec3::zeros(), &[]).feasible;
            let reach = ev.reach(&positions, w[0], &w[1..]);
            if !fits {
                prop_assert_eq!(reach, 0.0);
                return Ok(());
            }
            let columns: Vec<Vec3> = positions.iter().map(|p| set.center_and_generator(*p).1).collect();
            let z = Zonotope::with_uniform_limit(&columns, params.f_max).unwrap();
            let truth = w.iter().map(|w| ray_part(&z, *w)).fold(1.0, f64::min);
            prop_assert!((reach - truth).abs() <= 2.0 / (1 << REACH_STEPS) as f64 + 1e-6,
                "reach {reach} against the rays' {truth}");
        }
    }

    #[test]
    fn a_wrench_within_reach_is_reached_whole_and_a_pull_not_at_all() {
        let set = square_set();
        let mut ev = FormationEvaluator::new(&set, FormationParams::default()).unwrap();
        // One robot on each edge's middle: every pure force up to f̄ is within reach.
        let l = set.total_length();
        let positions = [0.125 * l, 0.375 * l, 0.625 * l, 0.875 * l];
        assert_eq!(ev.reach(&positions, Vec3::new(1.0, 0.5, 0.0), &[]), 1.0);
        let far = ev.reach(&positions, Vec3::new(20.0, 0.0, 0.0), &[]);
        assert!(far > 0.0 && far < 0.5, "{far}");
    }
}
