//! The desired wrench scaled into the formation's reach when (4b) cannot be met even softened.
//!
//! The paper softens (4b) by a rhombus round `f_t,des` because "the exerted force's direction is
//! more crucial than its absolute value due to friction and slippage". When even the softened
//! constraint fails — the control logic asks for more than the formation can give, e.g. while it
//! still believes a prior that overstates the object's friction — the direction is still what
//! matters: the robots exert the largest part `α f_d` (`0 ≤ α ≤ 1`) of the wrench that the
//! softened constraint admits, so the object is moved slowly the way the logic wants instead of
//! being pushed by the box-only optimum, whose least-squares compromise turns and side-slips it.
//!
//! The admissible scales form an interval `[0, α*]`: `α f_d` is admissible exactly when it lies in
//! `Z − R` (the formation's wrench zonotope minus the rhombus round the origin), a convex set
//! that holds the origin (all forces zero, `f_d` zero). So `α*` is found by bisection on the
//! allocator's own feasibility verdict, and the result is the allocator's optimum at `α*`.

use super::{AllocationError, AllocationProblem, AllocationStatus, ForceAllocator};

/// Bisection steps on the scale: `α*` is found to `2⁻¹⁰` of the demand (under 0.1 %).
pub const REACH_BISECTION_STEPS: usize = 10;

/// What [`allocate_within_reach`] exerted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reach {
    /// `Optimal`: the whole demand (softened) is exerted; `Infeasible`: only `scale` of it —
    /// organization should look for a formation that reaches further.
    pub status: AllocationStatus,
    /// The part of `f_d` the forces exert, in `[0, 1]` (1 when `Optimal`).
    pub scale: f64,
}

/// Solves (4) for `problem`; when (4b) is infeasible even softened, solves it for the largest
/// part `α f_d` that is feasible (to [`REACH_BISECTION_STEPS`] bisection steps) and writes
/// those forces into `out`. Allocation-free when `allocator` is.
pub fn allocate_within_reach<A: ForceAllocator + ?Sized>(
    allocator: &mut A,
    problem: &AllocationProblem<'_>,
    out: &mut [f64],
) -> Result<Reach, AllocationError> {
    if allocator.allocate(problem, out)? == AllocationStatus::Optimal {
        return Ok(Reach {
            status: AllocationStatus::Optimal,
            scale: 1.0,
        });
    }
    let scaled = |alpha: f64| AllocationProblem {
        f_d: problem.f_d * alpha,
        ..*problem
    };
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    for _ in 0..REACH_BISECTION_STEPS {
        let mid = 0.5 * (lo + hi);
        if allocator.allocate(&scaled(mid), out)? == AllocationStatus::Optimal {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    // The last solve may have been an infeasible one: the forces are those at `lo`.
    if allocator.allocate(&scaled(lo), out)? != AllocationStatus::Optimal {
        // Only rounding at `lo = 0` can land here (the zero wrench is met by zero forces): the
        // box-only optimum of the full demand is the best there is.
        allocator.allocate(problem, out)?;
        lo = 0.0;
    }
    Ok(Reach {
        status: AllocationStatus::Infeasible,
        scale: lo,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::allocation::{
        ActiveSetAllocator, AllocationConfig, ClarabelAllocator, Softening, wrench,
    };
    use geometry::Vec3;
    use proptest::prelude::*;

    fn config(along: f64, across: f64, torque: f64) -> AllocationConfig {
        AllocationConfig {
            softening: Softening {
                along,
                across,
                torque,
            },
            ..AllocationConfig::default()
        }
    }

    /// One robot pushing along +x through the centre: it reaches `f̄ + a` of a demand along x
    /// (the rhombus lets the exerted force fall short by its half-diagonal `a`).
    #[test]
    fn one_robot_reaches_its_limit_plus_the_rhombus() {
        let cfg = config(0.5, 0.2, 0.05);
        let mut a = ActiveSetAllocator::new(cfg).unwrap();
        let grasp = [Vec3::new(1.0, 0.0, 0.0)];
        let p = AllocationProblem {
            grasp: &grasp,
            f_d: Vec3::new(10.0, 0.0, 0.0),
            f_max: &[5.0],
        };
        let mut f = [0.0];
        let r = allocate_within_reach(&mut a, &p, &mut f).unwrap();
        assert_eq!(r.status, AllocationStatus::Infeasible);
        // α* 10 = 5 + 0.5.
        assert!((r.scale - 0.55).abs() < 2e-3, "{r:?}");
        assert!((f[0] - 5.0).abs() < 1e-6, "{f:?}");
    }

    #[test]
    fn a_demand_within_reach_is_met_whole() {
        let mut a = ActiveSetAllocator::new(AllocationConfig::default()).unwrap();
        let grasp = [Vec3::new(1.0, 0.0, 0.1), Vec3::new(1.0, 0.0, -0.1)];
        let p = AllocationProblem {
            grasp: &grasp,
            f_d: Vec3::new(3.0, 0.0, 0.0),
            f_max: &[5.0, 5.0],
        };
        let mut f = [0.0; 2];
        let r = allocate_within_reach(&mut a, &p, &mut f).unwrap();
        assert_eq!(
            r,
            Reach {
                status: AllocationStatus::Optimal,
                scale: 1.0
            }
        );
    }

    /// A wrench no push can give (pulling): nothing of it is in reach.
    #[test]
    fn a_pull_is_out_of_reach_entirely() {
        let mut a = ActiveSetAllocator::new(config(0.0, 0.0, 0.0)).unwrap();
        let grasp = [Vec3::new(1.0, 0.0, 0.0)];
        let p = AllocationProblem {
            grasp: &grasp,
            f_d: Vec3::new(-2.0, 0.0, 0.0),
            f_max: &[5.0],
        };
        let mut f = [1.0];
        let r = allocate_within_reach(&mut a, &p, &mut f).unwrap();
        assert_eq!(r.status, AllocationStatus::Infeasible);
        assert_eq!(r.scale, 0.0);
        assert!(f[0].abs() < 1e-9);
    }

    proptest! {
        /// Against the interior-point reference: the scale found is feasible for clarabel, and a
        /// scale one bisection step larger is not (the largest feasible part, to the step).
        #[test]
        fn the_scale_is_the_largest_feasible_one(
            normals in prop::collection::vec(-std::f64::consts::PI..std::f64::consts::PI, 2..6),
            arms in prop::collection::vec(-0.2..0.2f64, 6),
            fx in -15.0..15.0f64, fy in -15.0..15.0f64, tau in -1.5..1.5f64,
        ) {
            let grasp: Vec<Vec3> = normals
                .iter()
                .zip(&arms)
                .map(|(a, l)| Vec3::new(a.cos(), a.sin(), *l))
                .collect();
            let f_max = vec![5.0; grasp.len()];
            let cfg = AllocationConfig::default();
            let p = AllocationProblem { grasp: &grasp, f_d: Vec3::new(fx, fy, tau), f_max: &f_max };
            let mut a = ActiveSetAllocator::new(cfg.clone()).unwrap();
            let mut f = vec![0.0; grasp.len()];
            let r = allocate_within_reach(&mut a, &p, &mut f).unwrap();
            prop_assert!((0.0..=1.0).contains(&r.scale));
            prop_assert!(f.iter().zip(&f_max).all(|(x, m)| *x >= -1e-9 && *x <= m + 1e-9));
            if r.status == AllocationStatus::Infeasible {
                let mut reference = ClarabelAllocator::new(cfg).unwrap();
                let mut g = vec![0.0; grasp.len()];
                let at = |s: f64| AllocationProblem { f_d: p.f_d * s, ..p };
                // A margin of the reference solver's tolerance either side of the step.
                let step = 1.0 / (1 << REACH_BISECTION_STEPS) as f64;
                if r.scale > 0.01 {
                    let s = reference.allocate(&at(r.scale * 0.999), &mut g).unwrap();
                    prop_assert_eq!(s, AllocationStatus::Optimal);
                }
                let beyond = (r.scale + 2.0 * step).min(1.0);
                if beyond < 1.0 {
                    let s = reference.allocate(&at(beyond * 1.001), &mut g).unwrap();
                    prop_assert_eq!(s, AllocationStatus::Infeasible, "scale {}", r.scale);
                }
                // The forces exert the scaled wrench within the rhombus.
                let w = wrench(&grasp, &f);
                let rows = crate::allocation::SofteningRows::new(p.f_d * r.scale, &AllocationConfig::default().softening);
                prop_assert!(rows.contains(w, 1e-6), "{w:?} vs {:?}", p.f_d * r.scale);
            }
        }
    }
}
