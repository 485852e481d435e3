//! Augmented-Lagrangian particle swarm optimisation (ALPSO; Sedlaczek & Eberhard 2006).
//!
//! Solves `min f(x)` subject to `g_l(x) ≤ 0`, `lo ≤ x ≤ hi` (some variables may be periodic).
//! Internally every variable is scaled to `[−1, 1]`. The augmented Lagrangian
//! `L = f + Σ λ_l θ_l + r_l θ_l²`, `θ_l = max(g_l, −λ_l/(2 r_l))`, is minimised by an inner PSO
//! loop (inertia, cognitive, social and craziness terms; guaranteed-convergence update for the
//! swarm's best particle); between inner loops `λ ← λ + 2 r θ` and the penalties are doubled when a
//! constraint got worse, halved when it is satisfied, and kept at `r ≥ ½√(|λ|/tol)`.
//!
//! The solver keeps every buffer between calls; a solve does not allocate after the first one of
//! a given size.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// A constrained minimisation problem over a box.
pub trait Problem {
    /// Number of decision variables.
    fn n_vars(&self) -> usize;
    /// Number of inequality constraints `g_l(x) ≤ 0`.
    fn n_constraints(&self) -> usize;
    /// Bounds `(lo, hi)` of variable `i`, `lo < hi`.
    fn bounds(&self, i: usize) -> (f64, f64);
    /// Whether variable `i` lives on a circle `[lo, hi)` (wraps instead of being clamped).
    fn periodic(&self, _i: usize) -> bool {
        false
    }
    /// Objective at `x` (unscaled, within bounds); writes the constraint values into `g`
    /// (`g.len() == n_constraints()`). Must not allocate if it is to be used in real time.
    fn evaluate(&mut self, x: &[f64], g: &mut [f64]) -> f64;
    /// A starting point drawn with the problem's knowledge (unscaled, within bounds, written
    /// into `x`), for the share [`AlpsoConfig::sampled_share`] of the swarm; `false` (the
    /// default) lets the solver draw uniformly in the box. Where uniform points almost never
    /// meet the constraints (robots packed round an object), a sampler that meets most of them
    /// by construction gives the swarm feasible points to start from.
    fn sample(&mut self, _rng: &mut dyn rand::RngCore, _x: &mut [f64]) -> bool {
        false
    }
}

/// ALPSO parameters (defaults after pyOpt's ALPSO).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AlpsoConfig {
    /// Particles in the swarm.
    pub swarm_size: usize,
    /// Maximum outer (multiplier update) iterations.
    pub max_outer: usize,
    /// Inner PSO iterations per outer iteration.
    pub inner_iterations: usize,
    /// Inertia weight at the first outer iteration (dimensionless).
    pub inertia_start: f64,
    /// Inertia weight at the last outer iteration (dimensionless).
    pub inertia_end: f64,
    /// Outer iterations over which the inertia decays by a factor e towards its end value.
    pub inertia_decay: f64,
    /// Cognitive (own best) acceleration (dimensionless).
    pub cognitive: f64,
    /// Social (swarm best) acceleration (dimensionless).
    pub social: f64,
    /// Probability per particle and iteration that its velocity is re-drawn at random.
    pub craziness: f64,
    /// Constraint tolerance: `g ≤ tol` counts as satisfied (units of the constraints).
    pub tol: f64,
    /// Initial penalty factor `r` (dimensionless).
    pub r_init: f64,
    /// Stop when the best feasible objective changed less than this (relative) ...
    pub rel_tol: f64,
    /// ... for this many consecutive outer iterations.
    pub stall_iterations: usize,
    /// Stop as soon as a feasible point is found (for "first feasible formation" use).
    pub stop_when_feasible: bool,
    /// Guaranteed-convergence PSO: successes before the search radius doubles.
    pub gc_successes: usize,
    /// Guaranteed-convergence PSO: failures before the search radius halves.
    pub gc_failures: usize,
    /// Share of the initial swarm drawn by [`Problem::sample`] (the rest uniformly), in [0, 1].
    pub sampled_share: f64,
}

impl Default for AlpsoConfig {
    fn default() -> Self {
        Self {
            swarm_size: 40,
            max_outer: 60,
            inner_iterations: 6,
            inertia_start: 0.99,
            inertia_end: 0.55,
            inertia_decay: 4.0,
            cognitive: 2.0,
            social: 1.0,
            craziness: 0.02,
            tol: 1e-4,
            r_init: 1.0,
            rel_tol: 1e-4,
            stall_iterations: 8,
            stop_when_feasible: false,
            gc_successes: 15,
            gc_failures: 5,
            sampled_share: 0.5,
        }
    }
}

/// What is wrong with an ALPSO configuration or problem.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum AlpsoError {
    /// A numeric parameter is out of range.
    #[error("ALPSO parameter `{field}` = {value} is out of range ({expected})")]
    BadParameter {
        /// Field name.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What is accepted.
        expected: &'static str,
    },
    /// The problem has no variables.
    #[error("the problem has no decision variables")]
    NoVariables,
    /// A variable's bounds are not finite or not increasing.
    #[error("variable {index} has bounds [{lo}, {hi}]; need finite lo < hi")]
    BadBounds {
        /// Variable index.
        index: usize,
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
}

impl AlpsoConfig {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), AlpsoError> {
        let bad = |field, value: f64, expected| {
            Err(AlpsoError::BadParameter {
                field,
                value,
                expected,
            })
        };
        if self.swarm_size < 2 {
            return bad("swarm_size", self.swarm_size as f64, "≥ 2");
        }
        if self.max_outer == 0 {
            return bad("max_outer", 0.0, "≥ 1");
        }
        if self.inner_iterations == 0 {
            return bad("inner_iterations", 0.0, "≥ 1");
        }
        for (field, v) in [
            ("inertia_start", self.inertia_start),
            ("inertia_end", self.inertia_end),
        ] {
            if !(0.0..=1.2).contains(&v) {
                return bad(field, v, "[0, 1.2]");
            }
        }
        for (field, v) in [("cognitive", self.cognitive), ("social", self.social)] {
            if !(0.0..=4.0).contains(&v) {
                return bad(field, v, "[0, 4]");
            }
        }
        for (field, v) in [
            ("craziness", self.craziness),
            ("sampled_share", self.sampled_share),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return bad(field, v, "[0, 1]");
            }
        }
        for (field, v) in [
            ("tol", self.tol),
            ("r_init", self.r_init),
            ("rel_tol", self.rel_tol),
            ("inertia_decay", self.inertia_decay),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(field, v, "> 0");
            }
        }
        Ok(())
    }
}

/// Outcome of a solve.
#[derive(Debug, Clone, PartialEq)]
pub struct AlpsoResult {
    /// Best point (unscaled): the best feasible one if any was seen, else the least infeasible.
    pub x: Vec<f64>,
    /// Objective there.
    pub f: f64,
    /// Largest constraint value there (≤ tol when feasible).
    pub max_violation: f64,
    /// Whether every constraint holds within tol.
    pub feasible: bool,
    /// Objective evaluations used.
    pub evaluations: usize,
    /// Outer iterations run.
    pub outer_iterations: usize,
}

/// Reusable solver state (buffers sized on first use).
#[derive(Debug, Clone)]
pub struct Alpso {
    config: AlpsoConfig,
    n: usize,
    m: usize,
    x: Vec<f64>,
    v: Vec<f64>,
    pbest: Vec<f64>,
    pbest_f: Vec<f64>,
    pbest_g: Vec<f64>,
    pbest_l: Vec<f64>,
    g: Vec<f64>,
    lambda: Vec<f64>,
    r: Vec<f64>,
    prev_best_g: Vec<f64>,
    unscaled: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    periodic: Vec<bool>,
    best_x: Vec<f64>,
}

impl Alpso {
    /// A solver with the given parameters.
    pub fn new(config: AlpsoConfig) -> Result<Self, AlpsoError> {
        config.validate()?;
        Ok(Self {
            config,
            n: 0,
            m: 0,
            x: Vec::new(),
            v: Vec::new(),
            pbest: Vec::new(),
            pbest_f: Vec::new(),
            pbest_g: Vec::new(),
            pbest_l: Vec::new(),
            g: Vec::new(),
            lambda: Vec::new(),
            r: Vec::new(),
            prev_best_g: Vec::new(),
            unscaled: Vec::new(),
            lo: Vec::new(),
            hi: Vec::new(),
            periodic: Vec::new(),
            best_x: Vec::new(),
        })
    }

    /// The parameters.
    pub fn config(&self) -> &AlpsoConfig {
        &self.config
    }

    fn resize<P: Problem + ?Sized>(&mut self, p: &P) -> Result<(), AlpsoError> {
        let (n, m, s) = (p.n_vars(), p.n_constraints(), self.config.swarm_size);
        if n == 0 {
            return Err(AlpsoError::NoVariables);
        }
        self.n = n;
        self.m = m;
        for (buf, len) in [
            (&mut self.x, s * n),
            (&mut self.v, s * n),
            (&mut self.pbest, s * n),
            (&mut self.pbest_f, s),
            (&mut self.pbest_g, s * m),
            (&mut self.pbest_l, s),
            (&mut self.g, m),
            (&mut self.lambda, m),
            (&mut self.r, m),
            (&mut self.prev_best_g, m),
            (&mut self.unscaled, n),
            (&mut self.lo, n),
            (&mut self.hi, n),
            (&mut self.best_x, n),
        ] {
            buf.clear();
            buf.resize(len, 0.0);
        }
        self.periodic.clear();
        for i in 0..n {
            let (lo, hi) = p.bounds(i);
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(AlpsoError::BadBounds { index: i, lo, hi });
            }
            self.lo[i] = lo;
            self.hi[i] = hi;
            self.periodic.push(p.periodic(i));
        }
        Ok(())
    }

    fn unscale_particle(&mut self, p: usize) {
        let n = self.n;
        for i in 0..n {
            let t = (self.x[p * n + i] + 1.0) * 0.5;
            let mut u = self.lo[i] + t * (self.hi[i] - self.lo[i]);
            if self.periodic[i] && u >= self.hi[i] {
                u = self.lo[i];
            }
            self.unscaled[i] = u;
        }
    }

    /// Minimises `problem`, random choices seeded by `seed`. `start`, if given, places one
    /// particle there (e.g. the current formation) so the result is never worse than keeping it.
    pub fn solve<P: Problem + ?Sized>(
        &mut self,
        problem: &mut P,
        seed: u64,
        start: Option<&[f64]>,
    ) -> Result<AlpsoResult, AlpsoError> {
        self.resize(problem)?;
        let cfg = self.config.clone();
        let (n, m, s) = (self.n, self.m, cfg.swarm_size);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut evaluations = 0usize;

        for k in 0..s * n {
            self.x[k] = rng.random_range(-1.0..=1.0);
            self.v[k] = 0.1 * rng.random_range(-1.0..=1.0);
        }
        // The problem's own samples take the swarm's last places (the first is the start's).
        let sampled = ((cfg.sampled_share * s as f64).round() as usize).min(s);
        for p in s - sampled..s {
            if problem.sample(&mut rng, &mut self.unscaled) {
                for i in 0..n {
                    let (lo, hi) = (self.lo[i], self.hi[i]);
                    self.x[p * n + i] =
                        (2.0 * (self.unscaled[i] - lo) / (hi - lo) - 1.0).clamp(-1.0, 1.0);
                }
            }
        }
        if let Some(x0) = start.filter(|x0| x0.len() == n) {
            for (i, &u0) in x0.iter().enumerate() {
                let (lo, hi) = (self.lo[i], self.hi[i]);
                let u = if self.periodic[i] {
                    lo + (u0 - lo).rem_euclid(hi - lo)
                } else {
                    u0
                };
                self.x[i] = (2.0 * (u - lo) / (hi - lo) - 1.0).clamp(-1.0, 1.0);
            }
        }
        self.lambda.fill(0.0);
        self.r.fill(cfg.r_init);
        let mut inc = Incumbent::default();
        let mut g = std::mem::take(&mut self.g);

        for p in 0..s {
            self.unscale_particle(p);
            let f = problem.evaluate(&self.unscaled, &mut g);
            evaluations += 1;
            self.pbest_f[p] = f;
            self.pbest_g[p * m..(p + 1) * m].copy_from_slice(&g);
            self.pbest[p * n..(p + 1) * n].copy_from_slice(&self.x[p * n..(p + 1) * n]);
            inc.offer(f, &g, &self.unscaled, &mut self.best_x, cfg.tol);
        }

        let mut stall = 0usize;
        let mut last_best = f64::INFINITY;
        // A feasible starting point is already what a first-feasible search asks for.
        let max_outer = if cfg.stop_when_feasible && inc.feasible {
            0
        } else {
            cfg.max_outer
        };
        let mut gc_rho = 0.5f64;
        let (mut gc_success, mut gc_failure) = (0usize, 0usize);
        let mut outer_done = 0usize;

        'outer: for outer in 0..max_outer {
            outer_done = outer + 1;
            // Exploration first, then contraction: the inertia decays towards its end value.
            let decay = (-(outer as f64) / cfg.inertia_decay).exp();
            let inertia = cfg.inertia_end + (cfg.inertia_start - cfg.inertia_end) * decay;
            // The multipliers changed, so the stored personal-best Lagrangians are stale.
            for p in 0..s {
                self.pbest_l[p] = lagrangian(
                    self.pbest_f[p],
                    &self.pbest_g[p * m..(p + 1) * m],
                    &self.lambda,
                    &self.r,
                );
            }
            let mut gbest = argmin(&self.pbest_l);
            for _ in 0..cfg.inner_iterations {
                let gbest_l_before = self.pbest_l[gbest];
                for p in 0..s {
                    let base = p * n;
                    if p == gbest {
                        // Guaranteed convergence: sample a box of radius ρ around the best.
                        for j in 0..n {
                            let i = base + j;
                            self.v[i] = -self.x[i]
                                + self.pbest[gbest * n + j]
                                + inertia * self.v[i]
                                + gc_rho * (1.0 - 2.0 * rng.random::<f64>());
                        }
                    } else {
                        for j in 0..n {
                            let i = base + j;
                            let r1: f64 = rng.random();
                            let r2: f64 = rng.random();
                            self.v[i] = inertia * self.v[i]
                                + cfg.cognitive * r1 * (self.pbest[i] - self.x[i])
                                + cfg.social * r2 * (self.pbest[gbest * n + j] - self.x[i]);
                        }
                        if rng.random::<f64>() < cfg.craziness {
                            for j in 0..n {
                                self.v[base + j] = rng.random_range(-1.0..=1.0);
                            }
                        }
                    }
                    for j in 0..n {
                        let i = base + j;
                        self.v[i] = self.v[i].clamp(-2.0, 2.0);
                        let mut xi = self.x[i] + self.v[i];
                        if self.periodic[j] {
                            xi = (xi + 1.0).rem_euclid(2.0) - 1.0;
                        } else if xi > 1.0 {
                            xi = 1.0;
                            self.v[i] = 0.0;
                        } else if xi < -1.0 {
                            xi = -1.0;
                            self.v[i] = 0.0;
                        }
                        self.x[i] = xi;
                    }
                    self.unscale_particle(p);
                    let f = problem.evaluate(&self.unscaled, &mut g);
                    evaluations += 1;
                    inc.offer(f, &g, &self.unscaled, &mut self.best_x, cfg.tol);
                    let l = lagrangian(f, &g, &self.lambda, &self.r);
                    if l < self.pbest_l[p] {
                        self.pbest_l[p] = l;
                        self.pbest_f[p] = f;
                        self.pbest_g[p * m..(p + 1) * m].copy_from_slice(&g);
                        self.pbest[base..base + n].copy_from_slice(&self.x[base..base + n]);
                    }
                }
                if cfg.stop_when_feasible && inc.feasible {
                    break 'outer;
                }
                let new_gbest = argmin(&self.pbest_l);
                if new_gbest == gbest && self.pbest_l[gbest] < gbest_l_before {
                    gc_success += 1;
                    gc_failure = 0;
                } else {
                    gc_failure += 1;
                    gc_success = 0;
                }
                if gc_success > cfg.gc_successes {
                    gc_rho *= 2.0;
                    gc_success = 0;
                } else if gc_failure > cfg.gc_failures {
                    gc_rho *= 0.5;
                    gc_failure = 0;
                }
                gc_rho = gc_rho.clamp(1e-6, 1.0);
                gbest = new_gbest;
            }
            // Multiplier and penalty update at the swarm's best.
            for l in 0..m {
                let gl = self.pbest_g[gbest * m + l];
                let theta = gl.max(-self.lambda[l] / (2.0 * self.r[l]));
                self.lambda[l] += 2.0 * self.r[l] * theta;
                if outer > 0 && gl > self.prev_best_g[l] && gl > cfg.tol {
                    self.r[l] *= 2.0;
                } else if gl <= cfg.tol {
                    self.r[l] *= 0.5;
                }
                let r_min = 0.5 * (self.lambda[l].abs() / cfg.tol).sqrt();
                self.r[l] = self.r[l].max(r_min).max(1e-6);
                self.prev_best_g[l] = gl;
            }
            if inc.feasible {
                let change = (last_best - inc.f).abs();
                if change <= cfg.rel_tol * inc.f.abs().max(1.0) {
                    stall += 1;
                } else {
                    stall = 0;
                }
                last_best = inc.f;
                if stall >= cfg.stall_iterations {
                    break;
                }
            }
        }
        self.g = g;
        Ok(AlpsoResult {
            x: self.best_x.clone(),
            f: inc.f,
            max_violation: inc.violation,
            feasible: inc.feasible,
            evaluations,
            outer_iterations: outer_done,
        })
    }
}

/// The best point seen: feasible beats infeasible; among feasible the lower objective, among
/// infeasible the smaller violation.
#[derive(Debug, Clone, Copy)]
struct Incumbent {
    f: f64,
    violation: f64,
    feasible: bool,
}

impl Default for Incumbent {
    fn default() -> Self {
        Self {
            f: f64::INFINITY,
            violation: f64::INFINITY,
            feasible: false,
        }
    }
}

impl Incumbent {
    fn offer(&mut self, f: f64, g: &[f64], x: &[f64], best_x: &mut [f64], tol: f64) {
        let violation = g.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let violation = if violation.is_nan() {
            f64::INFINITY
        } else {
            violation
        };
        let feasible = violation <= tol && f.is_finite();
        let better = match (self.feasible, feasible) {
            (false, true) => true,
            (true, false) => false,
            (true, true) => f < self.f,
            (false, false) => violation < self.violation,
        };
        if better {
            self.f = f;
            self.violation = violation;
            self.feasible = feasible;
            best_x.copy_from_slice(x);
        }
    }
}

fn lagrangian(f: f64, g: &[f64], lambda: &[f64], r: &[f64]) -> f64 {
    let mut l = f;
    for k in 0..g.len() {
        let theta = g[k].max(-lambda[k] / (2.0 * r[k]));
        l += lambda[k] * theta + r[k] * theta * theta;
    }
    if l.is_nan() { f64::INFINITY } else { l }
}

fn argmin(v: &[f64]) -> usize {
    let mut best = 0;
    for (i, &x) in v.iter().enumerate() {
        if x < v[best] {
            best = i;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Closure-backed problem for the benchmarks below.
    struct Fn2<F: FnMut(&[f64], &mut [f64]) -> f64> {
        bounds: Vec<(f64, f64)>,
        m: usize,
        f: F,
    }
    impl<F: FnMut(&[f64], &mut [f64]) -> f64> Problem for Fn2<F> {
        fn n_vars(&self) -> usize {
            self.bounds.len()
        }
        fn n_constraints(&self) -> usize {
            self.m
        }
        fn bounds(&self, i: usize) -> (f64, f64) {
            self.bounds[i]
        }
        fn evaluate(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
            (self.f)(x, g)
        }
    }

    fn solve_many<F: FnMut(&[f64], &mut [f64]) -> f64 + Clone>(
        p: Fn2<F>,
        seeds: u64,
        cfg: AlpsoConfig,
    ) -> Vec<AlpsoResult> {
        let mut solver = Alpso::new(cfg).unwrap();
        let mut p = p;
        (0..seeds)
            .map(|s| solver.solve(&mut p, s, None).unwrap())
            .collect()
    }

    #[test]
    fn quadratic_with_active_linear_constraint() {
        // min x² + y²  s.t.  x + y ≥ 1  → (½, ½), f* = ½ (KKT by hand).
        let p = Fn2 {
            bounds: vec![(-2.0, 2.0), (-2.0, 2.0)],
            m: 1,
            f: |x: &[f64], g: &mut [f64]| {
                g[0] = 1.0 - x[0] - x[1];
                x[0] * x[0] + x[1] * x[1]
            },
        };
        for r in solve_many(p, 20, AlpsoConfig::default()) {
            assert!(r.feasible);
            assert!((r.f - 0.5).abs() < 2e-3, "{r:?}");
        }
    }

    #[test]
    fn floudas_g06_known_optimum() {
        // G06 (Floudas & Pardalos): f* = −6961.81388 at (14.09500, 0.84296).
        let p = Fn2 {
            bounds: vec![(13.0, 100.0), (0.0, 100.0)],
            m: 2,
            f: |x: &[f64], g: &mut [f64]| {
                g[0] = -(x[0] - 5.0).powi(2) - (x[1] - 5.0).powi(2) + 100.0;
                g[1] = (x[0] - 6.0).powi(2) + (x[1] - 5.0).powi(2) - 82.81;
                (x[0] - 10.0).powi(3) + (x[1] - 20.0).powi(3)
            },
        };
        let cfg = AlpsoConfig {
            max_outer: 200,
            stall_iterations: 20,
            ..AlpsoConfig::default()
        };
        let results = solve_many(p, 20, cfg);
        let good = results
            .iter()
            .filter(|r| r.feasible && (r.f + 6961.81388).abs() < 0.01 * 6961.81388)
            .count();
        assert!(good >= 18, "{good}/20 within 1 %: {:?}", results[0]);
    }

    #[test]
    fn g08_multimodal_known_optimum() {
        // G08: f* = −0.095825 at (1.22797, 4.24537).
        let p = Fn2 {
            bounds: vec![(0.0, 10.0), (0.0, 10.0)],
            m: 2,
            f: |x: &[f64], g: &mut [f64]| {
                use std::f64::consts::PI;
                g[0] = x[0] * x[0] - x[1] + 1.0;
                g[1] = 1.0 - x[0] + (x[1] - 4.0).powi(2);
                -(2.0 * PI * x[0]).sin().powi(3) * (2.0 * PI * x[1]).sin()
                    / (x[0].powi(3) * (x[0] + x[1]))
            },
        };
        let results = solve_many(p, 20, AlpsoConfig::default());
        let good = results
            .iter()
            .filter(|r| r.feasible && (r.f + 0.095825).abs() < 1e-3)
            .count();
        assert!(good >= 18, "{good}/20: {:?}", results[0]);
    }

    #[test]
    fn periodic_variable_wraps() {
        // min on a circle of length 1 with optimum at the seam: f = dist(x, 0)² on the circle.
        struct Circle;
        impl Problem for Circle {
            fn n_vars(&self) -> usize {
                1
            }
            fn n_constraints(&self) -> usize {
                0
            }
            fn bounds(&self, _: usize) -> (f64, f64) {
                (0.0, 1.0)
            }
            fn periodic(&self, _: usize) -> bool {
                true
            }
            fn evaluate(&mut self, x: &[f64], _: &mut [f64]) -> f64 {
                assert!((0.0..1.0).contains(&x[0]));
                let d = x[0].min(1.0 - x[0]);
                d * d
            }
        }
        let mut solver = Alpso::new(AlpsoConfig::default()).unwrap();
        let r = solver.solve(&mut Circle, 3, Some(&[0.9])).unwrap();
        assert!(r.f < 1e-6, "{r:?}");
    }

    #[test]
    fn same_seed_same_answer_and_bad_config_rejected() {
        let mk = || Fn2 {
            bounds: vec![(-1.0, 1.0); 3],
            m: 0,
            f: |x: &[f64], _: &mut [f64]| x.iter().map(|v| (v - 0.3).powi(2)).sum(),
        };
        let mut s = Alpso::new(AlpsoConfig::default()).unwrap();
        let a = s.solve(&mut mk(), 5, None).unwrap();
        let b = s.solve(&mut mk(), 5, None).unwrap();
        assert_eq!(a, b);
        let bad = AlpsoConfig {
            swarm_size: 1,
            ..AlpsoConfig::default()
        };
        assert!(matches!(
            Alpso::new(bad),
            Err(AlpsoError::BadParameter {
                field: "swarm_size",
                ..
            })
        ));
    }
}
