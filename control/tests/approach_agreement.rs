//! The structured approach-MPC solver (`ApproachMpc`, ADMM) against its reference
//! (`ClarabelApproachMpc`, interior point) on random states and references: the cost of each
//! plan, evaluated here by rolling the double integrator out step by step (not with either
//! solver's matrices), agrees within a stated tolerance; the structured plan meets the limits;
//! both first commands agree. With a corridor (per-step position boxes in a turned frame, as the
//! approach task builds them) the same, and both plans keep to every box.

use control::approach::{ApproachMpc, ApproachMpcConfig, ClarabelApproachMpc, Corridor, MpcState};
use geometry::{Pose2, Vec2, wrap_angle};
use proptest::prelude::*;

/// Relative tolerance on the cost (and absolute below a cost of 1).
const COST_TOL: f64 = 1e-3;
/// Tolerance on the limits of every planned step, relative.
const LIMIT_TOL: f64 = 1e-3;
/// Tolerance on the first command, m/s and rad/s.
const COMMAND_TOL: f64 = 2e-3;

/// Cost and largest relative limit violation of an acceleration plan, by rollout.
fn rollout(
    c: &ApproachMpcConfig,
    p0: [f64; 3],
    v0: [f64; 3],
    reference: &[Pose2],
    accel: &[[f64; 3]],
) -> (f64, f64) {
    let (mut p, mut v) = (p0, v0);
    let (mut cost, mut violation) = (0.0, 0.0f64);
    // Orientation references unwrapped around the start heading, as the problem states.
    let mut prev = p0[2];
    for (k, (a, r)) in accel.iter().zip(reference).enumerate() {
        for j in 0..3 {
            p[j] += c.dt * v[j] + 0.5 * c.dt * c.dt * a[j];
            v[j] += c.dt * a[j];
        }
        let th = prev + wrap_angle(r.theta - prev);
        prev = th;
        let f = if k + 1 == accel.len() {
            c.terminal_factor
        } else {
            1.0
        };
        cost += f * c.position_weight * ((p[0] - r.x).powi(2) + (p[1] - r.y).powi(2));
        cost += f * c.angle_weight * (p[2] - th).powi(2);
        cost += c.velocity_weight * v.iter().map(|x| x * x).sum::<f64>();
        cost += c.accel_weight * a.iter().map(|x| x * x).sum::<f64>();
        violation = violation
            .max(v[0].hypot(v[1]) / c.max_speed - 1.0)
            .max(a[0].hypot(a[1]) / c.max_accel - 1.0)
            .max(v[2].abs() / c.max_angular_speed - 1.0)
            .max(a[2].abs() / c.max_angular_accel - 1.0);
    }
    (cost, violation)
}

fn state_strategy() -> impl Strategy<Value = MpcState> {
    (
        -1.0..1.0f64,
        -1.0..1.0f64,
        -3.1..3.1f64,
        -0.3..0.3f64,
        -0.3..0.3f64,
        -1.2..1.2f64,
    )
        .prop_map(|(x, y, th, vx, vy, w)| MpcState {
            pose_w: Pose2::new(x, y, th),
            velocity_w: Vec2::new(vx, vy),
            omega: w,
        })
}

fn check(horizon: usize, state: MpcState, reference: Vec<Pose2>) -> Result<(), TestCaseError> {
    let c = ApproachMpcConfig {
        horizon,
        ..ApproachMpcConfig::default()
    };
    let mut fast = ApproachMpc::new(c.clone()).unwrap();
    let slow = ClarabelApproachMpc::new(c.clone()).unwrap();
    let cmd = fast.track(&state, &reference).unwrap();
    let plan = slow.track(&state, &reference).unwrap();
    let v0 = [
        cmd.start_velocity_w.x,
        cmd.start_velocity_w.y,
        cmd.start_omega,
    ];
    let p0 = [state.pose_w.x, state.pose_w.y, state.pose_w.theta];
    let (j_fast, viol_fast) = rollout(&c, p0, v0, &reference, fast.planned_accelerations());
    let (j_ref, _) = rollout(&c, p0, v0, &reference, &plan.accelerations);
    prop_assert!(
        (j_fast - j_ref).abs() <= COST_TOL * j_ref.max(1.0),
        "cost {j_fast} vs clarabel {j_ref} ({} iterations)",
        fast.last_iterations()
    );
    prop_assert!(viol_fast <= LIMIT_TOL, "limits exceeded by {viol_fast}");
    prop_assert!(
        (cmd.velocity_w - plan.command.velocity_w).norm() <= COMMAND_TOL
            && (cmd.omega - plan.command.omega).abs() <= COMMAND_TOL,
        "command {cmd:?} vs {:?}",
        plan.command
    );
    // The command itself is inside the limits exactly.
    prop_assert!(cmd.velocity_w.norm() <= c.max_speed * (1.0 + 1e-12));
    prop_assert!(
        (cmd.velocity_w - cmd.start_velocity_w).norm() <= c.dt * c.max_accel * (1.0 + 1e-12)
    );
    prop_assert!(cmd.omega.abs() <= c.max_angular_speed);
    prop_assert!((cmd.omega - cmd.start_omega).abs() <= c.dt * c.max_angular_accel * (1.0 + 1e-12));
    Ok(())
}

/// Tolerance on the boxes, m.
const BOX_TOL: f64 = 1e-4;

/// Largest distance by which the positions of an acceleration plan leave their boxes, m.
fn box_violation(
    c: &ApproachMpcConfig,
    p0: [f64; 3],
    v0: [f64; 3],
    corridor: &Corridor<'_>,
    accel: &[[f64; 3]],
) -> f64 {
    let (mut p, mut v) = ([p0[0], p0[1]], [v0[0], v0[1]]);
    let (sin, cos) = corridor.angle.sin_cos();
    let mut worst = 0.0f64;
    for (k, a) in accel.iter().enumerate() {
        for j in 0..2 {
            p[j] += c.dt * v[j] + 0.5 * c.dt * c.dt * a[j];
            v[j] += c.dt * a[j];
        }
        let q = [cos * p[0] + sin * p[1], -sin * p[0] + cos * p[1]];
        for (j, qj) in q.iter().enumerate() {
            worst = worst
                .max(corridor.lower[k][j] - qj)
                .max(qj - corridor.upper[k][j]);
        }
    }
    worst
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn agrees_with_clarabel_in_a_corridor(
        state in state_strategy(),
        gx in -1.5..1.5f64, gy in -1.5..1.5f64, gth in -3.1..3.1f64,
        angle in -3.1..3.1f64,
        // Per side, how far the box reaches beyond the robot's braking reach, m.
        sides in prop::array::uniform4(0.01..0.4f64),
        // How much the boxes widen per step, m.
        widen in 0.0..0.05f64,
    ) {
        // Agreement at convergence: the robot's cap (`max_iterations`, 4000) is a real-time bound
        // whose rare misses the task reports and the fallback law covers (no hand-back in the
        // 320 runs of the paper's and the generalization set, docs/control.md §4); a tight box
        // entered at speed took more here (a corridor case found by this test needed > 4000).
        let c = ApproachMpcConfig { max_iterations: 40_000, ..ApproachMpcConfig::default() };
        let h = c.horizon;
        let (sin, cos) = f64::sin_cos(angle);
        let p = state.pose_w.position();
        let q = Vec2::new(cos * p.x + sin * p.y, -sin * p.x + cos * p.y);
        let v = state.velocity_w.norm();
        // The robot can always brake inside: its reach along any axis is below this.
        let reach = v * v / (2.0 * c.max_accel) + v * c.dt + 0.01;
        let lower: Vec<Vec2> = (0..h)
            .map(|k| q - Vec2::new(reach + sides[0], reach + sides[1]) - Vec2::repeat(widen * k as f64))
            .collect();
        let upper: Vec<Vec2> = (0..h)
            .map(|k| q + Vec2::new(reach + sides[2], reach + sides[3]) + Vec2::repeat(widen * k as f64))
            .collect();
        let corridor = Corridor { angle, lower: &lower, upper: &upper };
        let reference = vec![Pose2::new(gx, gy, gth); h];
        let mut fast = ApproachMpc::new(c.clone()).unwrap();
        let slow = ClarabelApproachMpc::new(c.clone()).unwrap();
        let cmd = fast.track_in(&state, &reference, &corridor).unwrap();
        let plan = slow.track_in(&state, &reference, &corridor).unwrap();
        let v0 = [cmd.start_velocity_w.x, cmd.start_velocity_w.y, cmd.start_omega];
        let p0 = [state.pose_w.x, state.pose_w.y, state.pose_w.theta];
        let (j_fast, viol_fast) = rollout(&c, p0, v0, &reference, fast.planned_accelerations());
        let (j_ref, _) = rollout(&c, p0, v0, &reference, &plan.accelerations);
        prop_assert!(
            (j_fast - j_ref).abs() <= COST_TOL * j_ref.max(1.0),
            "cost {j_fast} vs clarabel {j_ref} ({} iterations)",
            fast.last_iterations()
        );
        prop_assert!(viol_fast <= LIMIT_TOL, "limits exceeded by {viol_fast}");
        let out_fast = box_violation(&c, p0, v0, &corridor, fast.planned_accelerations());
        let out_ref = box_violation(&c, p0, v0, &corridor, &plan.accelerations);
        prop_assert!(out_fast <= BOX_TOL, "structured plan leaves its box by {out_fast} m");
        prop_assert!(out_ref <= BOX_TOL, "clarabel plan leaves its box by {out_ref} m");
    }

    #[test]
    fn an_empty_box_is_refused(state in state_strategy(), step in 0usize..15) {
        let c = ApproachMpcConfig::default();
        let mut lower = vec![Vec2::repeat(-10.0); c.horizon];
        let upper = vec![Vec2::repeat(10.0); c.horizon];
        lower[step].x = 11.0;
        let corridor = Corridor { angle: 0.3, lower: &lower, upper: &upper };
        let mut fast = ApproachMpc::new(c.clone()).unwrap();
        let r = fast.track_in(&state, &vec![Pose2::identity(); c.horizon], &corridor);
        prop_assert_eq!(
            r.err(),
            Some(control::approach::ApproachError::EmptyCorridor { step: step + 1 })
        );
    }

    #[test]
    fn agrees_with_clarabel_on_a_fixed_goal(
        state in state_strategy(),
        gx in -1.5..1.5f64, gy in -1.5..1.5f64, gth in -3.1..3.1f64,
        horizon in prop::sample::select(vec![5usize, 15, 20]),
    ) {
        check(horizon, state, vec![Pose2::new(gx, gy, gth); horizon])?;
    }

    #[test]
    fn agrees_with_clarabel_on_a_moving_reference(
        state in state_strategy(),
        start in (-1.0..1.0f64, -1.0..1.0f64),
        heading in -3.1..3.1f64,
        speed in 0.0..0.4f64,
        turn in -0.5..0.5f64,
    ) {
        let horizon = 15;
        let dt = ApproachMpcConfig::default().dt;
        let reference = (1..=horizon)
            .map(|k| {
                let t = k as f64 * dt;
                let dir = heading + turn * t;
                Pose2::new(start.0 + speed * t * dir.cos(), start.1 + speed * t * dir.sin(), dir)
            })
            .collect();
        check(horizon, state, reference)?;
    }
}
