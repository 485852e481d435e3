//! The approach MPC solved by clarabel (sparse, equality-constrained form with the states as
//! variables): the reference the structured solver ([`super::ApproachMpc`]) is tested and
//! benchmarked against. Builds its problem per call, so it allocates and takes ~1 ms.

use super::{
    ApproachCommand, ApproachError, ApproachMpcConfig, Corridor, MpcState, command_from, prepare,
};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use geometry::Pose2;

/// A whole solution of the reference solver.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferencePlan {
    /// The first step's command (brought inside the limits as the structured solver's is).
    pub command: ApproachCommand,
    /// Planned accelerations (x, y, θ) for steps 0..H.
    pub accelerations: Vec<[f64; 3]>,
    /// Predicted poses for steps 1..=H.
    pub predicted: Vec<Pose2>,
}

/// The approach MPC in clarabel.
#[derive(Debug, Clone)]
pub struct ClarabelApproachMpc {
    config: ApproachMpcConfig,
    settings: DefaultSettings<f64>,
}

// Variable layout: z = [a (3H) | p (3H) | v (3H)], each block stage-major (x, y, θ per stage).
fn ia(k: usize, j: usize) -> usize {
    3 * k + j
}

impl ClarabelApproachMpc {
    /// New MPC; fails on an invalid configuration.
    pub fn new(config: ApproachMpcConfig) -> Result<Self, ApproachError> {
        config.validate()?;
        let settings = DefaultSettings {
            verbose: false,
            ..DefaultSettings::default()
        };
        Ok(Self { config, settings })
    }

    /// The configuration.
    pub fn config(&self) -> &ApproachMpcConfig {
        &self.config
    }

    /// Tracks per-step reference poses (`horizon` of them, for steps 1..=H).
    pub fn track(
        &self,
        state: &MpcState,
        reference: &[Pose2],
    ) -> Result<ReferencePlan, ApproachError> {
        self.solve(state, reference, None)
    }

    /// As [`Self::track`], every step's position inside `corridor`'s box (linear inequalities
    /// on the world positions here, not a turned frame as in the structured solver).
    pub fn track_in(
        &self,
        state: &MpcState,
        reference: &[Pose2],
        corridor: &Corridor<'_>,
    ) -> Result<ReferencePlan, ApproachError> {
        self.solve(state, reference, Some(corridor))
    }

    fn solve(
        &self,
        state: &MpcState,
        reference: &[Pose2],
        corridor: Option<&Corridor<'_>>,
    ) -> Result<ReferencePlan, ApproachError> {
        let c = &self.config;
        let h = c.horizon;
        let mut refs = vec![[0.0; 3]; h];
        let prepared = prepare(c, state, reference, &mut refs)?;
        let (p0, v0) = (prepared.p0, prepared.v0);

        let nv = 9 * h;
        let (pa, pp, pv) = (0, 3 * h, 6 * h);
        let dt = c.dt;
        // Cost (diagonal P).
        let mut pdiag = vec![0.0; nv];
        let mut q = vec![0.0; nv];
        for k in 0..h {
            let f = if k + 1 == h { c.terminal_factor } else { 1.0 };
            for j in 0..3 {
                let w = if j < 2 {
                    c.position_weight
                } else {
                    c.angle_weight
                } * f;
                pdiag[pp + ia(k, j)] = 2.0 * w;
                q[pp + ia(k, j)] = -2.0 * w * refs[k][j];
                pdiag[pv + ia(k, j)] = 2.0 * c.velocity_weight;
                pdiag[pa + ia(k, j)] = 2.0 * c.accel_weight;
            }
        }
        let p = CscMatrix::new(nv, nv, (0..=nv).collect(), (0..nv).collect(), pdiag);
        // Constraints as triplets (row, col, value), A z + s = b.
        let (mut ri, mut ci, mut vals, mut b) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut row = 0;
        let mut push = |r: usize, col: usize, v: f64| {
            ri.push(r);
            ci.push(col);
            vals.push(v);
        };
        // Dynamics (zero cone): p_{k+1} − p_k − dt v_k − ½dt² a_k = 0, v_{k+1} − v_k − dt a_k = 0,
        // with stage index k = 0..H−1 producing p/v at k+1 (stored at block index k).
        for k in 0..h {
            for j in 0..3 {
                push(row, pp + ia(k, j), 1.0);
                push(row, pa + ia(k, j), -0.5 * dt * dt);
                if k == 0 {
                    b.push(p0[j] + dt * v0[j]);
                } else {
                    push(row, pp + ia(k - 1, j), -1.0);
                    push(row, pv + ia(k - 1, j), -dt);
                    b.push(0.0);
                }
                row += 1;
                push(row, pv + ia(k, j), 1.0);
                push(row, pa + ia(k, j), -dt);
                if k == 0 {
                    b.push(v0[j]);
                } else {
                    push(row, pv + ia(k - 1, j), -1.0);
                    b.push(0.0);
                }
                row += 1;
            }
        }
        let n_eq = row;
        // Angular boxes (nonnegative cone): ±ω_k ≤ ω̄, ±α_k ≤ ᾱ.
        for k in 0..h {
            for (col, lim) in [
                (pv + ia(k, 2), c.max_angular_speed),
                (pa + ia(k, 2), c.max_angular_accel),
            ] {
                push(row, col, 1.0);
                b.push(lim);
                row += 1;
                push(row, col, -1.0);
                b.push(lim);
                row += 1;
            }
        }
        // Position boxes: lo ≤ R(−φ) p_k ≤ hi, as ±(row of R(−φ)) p_k ≤ ±bound.
        if let Some(cor) = corridor {
            if cor.lower.len() != h || cor.upper.len() != h {
                return Err(ApproachError::ReferenceLength {
                    got: cor.lower.len().min(cor.upper.len()),
                    expected: h,
                });
            }
            let (sin, cos) = cor.angle.sin_cos();
            for k in 0..h {
                for (axis, coef) in [(0, [cos, sin]), (1, [-sin, cos])] {
                    for (sign, bound) in [(1.0, cor.upper[k][axis]), (-1.0, -cor.lower[k][axis])] {
                        if bound.is_nan() {
                            return Err(ApproachError::NonFiniteInput("corridor bound"));
                        }
                        if bound.is_infinite() {
                            continue;
                        }
                        push(row, pp + ia(k, 0), sign * coef[0]);
                        push(row, pp + ia(k, 1), sign * coef[1]);
                        b.push(bound);
                        row += 1;
                    }
                }
            }
        }
        let n_box = row - n_eq;
        // Translational cones: s = [v̄; v_x; v_y] and [ā; a_x; a_y] in SOC(3).
        let mut cones = vec![
            SupportedConeT::ZeroConeT(n_eq),
            SupportedConeT::NonnegativeConeT(n_box),
        ];
        for k in 0..h {
            for (base, lim) in [(pv, c.max_speed), (pa, c.max_accel)] {
                b.push(lim);
                row += 1;
                push(row, base + ia(k, 0), -1.0);
                b.push(0.0);
                row += 1;
                push(row, base + ia(k, 1), -1.0);
                b.push(0.0);
                row += 1;
                cones.push(SupportedConeT::SecondOrderConeT(3));
            }
        }
        let a = CscMatrix::new_from_triplets(row, nv, ri, ci, vals);
        let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, self.settings.clone())
            .map_err(|e| ApproachError::Solver(e.to_string()))?;
        solver.solve();
        let x = match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => &solver.solution.x,
            s => return Err(ApproachError::Solver(format!("status {s:?}"))),
        };
        let accelerations: Vec<[f64; 3]> = (0..h)
            .map(|k| [x[pa + ia(k, 0)], x[pa + ia(k, 1)], x[pa + ia(k, 2)]])
            .collect();
        let predicted = (0..h)
            .map(|k| Pose2::new(x[pp + ia(k, 0)], x[pp + ia(k, 1)], x[pp + ia(k, 2)]))
            .collect();
        Ok(ReferencePlan {
            command: command_from(c, state, &prepared, accelerations[0]),
            accelerations,
            predicted,
        })
    }
}
