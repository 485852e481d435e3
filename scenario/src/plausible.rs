//! Ranges that come from the physics and the team, not from any one field: values each valid on
//! their own that no run could carry out, refused with the cause named (docs/scenario.md,
//! *Physical ranges*). Without them a file passed `check` and then failed for a reason that was
//! not the cause — a 1e12 kg object "did not fit on its edges", a 1e-12 kg one left the lab at
//! 1.8e7 m as the explicit steps diverged.
//!
//! - **The team can slide the object** — a warning, not a refusal: Coulomb friction holds it
//!   until the pushes exceed `μ m g`, and `N` robots push at most `N f̄` together (each contact
//!   force is at most `f̄`, their sum no more than the sum of their sizes). The robots are not
//!   told the object's mass (`[object]` is the simulator's truth), so such a scenario is a
//!   legitimate test of what they find out: the run ends in the typed standstill
//!   `ObjectTooHeavy`, naming the push the object withstood (control::logic). `check` says it
//!   beforehand ([`Scenario::too_heavy_for_team`]). Whether the team can also turn it along the
//!   path, in the formations the geometry allows, is what `analyze` and `robots-needed` search.
//! - **A robot can push as hard as its limit**: its wheels transmit at most the traction limit
//!   `sim.traction_force_max_n`; a force limit above it asks for pushes the robot cannot make.
//! - **The explicit step is stable**: the sensor unit, a spring `k` with damper `c` between a
//!   robot and the object, is integrated by semi-implicit Euler with step `h`. A spring-damper
//!   on a reduced mass `μ` is stable under that scheme only if `(h² k + 2 h c) / μ < 4` (the
//!   roots of `z² − (2 − h²k/μ − hc/μ) z + (1 − hc/μ)` inside the unit circle). With every
//!   robot on the object, at the object's farthest point, the fastest mode's `1/μ` is at most
//!   `1/m_robot + N / m_object,eff`, where `m_object,eff = m ρ² / (ρ² + R²)` is the object's
//!   mass seen at a lever arm `R` (its farthest vertex; `ρ²` its polar inertia per mass).
//! - **The navigation grid resolves a robot**: a grid cell is free only with half its diagonal
//!   of clearance beyond what the robot needs (`organization::navigation`), so a cell larger
//!   than the robots' radius inflates every obstacle by more than a robot, closing gaps the
//!   robots fit through (on rect-square, cells of 1 m leave no free cell at all and the team
//!   never sets up; 0.3–0.5 m cells still succeed, 10–30 % slower).

use crate::Scenario;
use crate::error::ScenarioError;
use crate::object::Object;

/// A figure for a message: four decimals in the range of robots' pushes, else three digits and
/// an exponent.
fn short(f: f64) -> String {
    if (1e-3..1e5).contains(&f.abs()) {
        format!("{f:.4}")
    } else {
        format!("{f:.3e}")
    }
}

/// The largest `(h² k + 2 h c) / μ` the explicit step is stable for.
const STABILITY_LIMIT: f64 = 4.0;

impl Scenario {
    /// The checks of the module docs, on the built object.
    pub(crate) fn check_physically_possible(&self, object: &Object) -> Result<(), ScenarioError> {
        self.check_force_within_traction()?;
        self.check_step_stable(object)?;
        self.check_grid_resolves_a_robot()
    }

    fn check_grid_resolves_a_robot(&self) -> Result<(), ScenarioError> {
        let cell = self.navigation.resolution;
        if cell > self.robots.radius {
            return Err(ScenarioError::invalid(
                "navigation.resolution",
                format!(
                    "cells of {cell} m are larger than a robot (robots.radius = {} m): a free cell needs half its diagonal ({:.3} m) of clearance beyond the robot's, which closes the gaps robots fit through; use cells of at most the radius",
                    self.robots.radius,
                    cell * std::f64::consts::FRAC_1_SQRT_2
                ),
            ));
        }
        Ok(())
    }

    /// Why the team cannot slide the object at all, if it cannot (module docs): what `check`
    /// warns of. The run goes ahead; its robots find out and stop with `ObjectTooHeavy`.
    pub fn too_heavy_for_team(&self) -> Result<Option<String>, ScenarioError> {
        let object = self.object()?;
        let load = self.object_load()?;
        let team = self.robots.count as f64 * self.robots.max_force;
        // NaN (an overflow of the product) warns too.
        if load.friction_force.is_nan() || load.friction_force >= team {
            return Ok(Some(format!(
                "the object needs {} N to slide (μ m g: friction {} × {} kg × g), the team can push at most {} N (robots.count {} × robots.max_force {} N): the robots will push until they find out and stop (ObjectTooHeavy)",
                short(load.friction_force),
                object.friction,
                object.mass,
                short(team),
                self.robots.count,
                self.robots.max_force
            )));
        }
        Ok(None)
    }

    fn check_force_within_traction(&self) -> Result<(), ScenarioError> {
        let traction = self.sim.traction_force_max_n;
        if self.robots.max_force > traction {
            return Err(ScenarioError::invalid(
                "robots.max_force",
                format!(
                    "{} N is more than a robot's wheels transmit (sim.traction_force_max_n = {traction} N): the robots would be asked for pushes they cannot make",
                    self.robots.max_force
                ),
            ));
        }
        Ok(())
    }

    fn check_step_stable(&self, object: &Object) -> Result<(), ScenarioError> {
        let p = &self.sim;
        let (h, k, c) = (p.dt_s, p.sensor_stiffness_n_m, p.sensor_damping_n_s_m);
        let rho2 = object.shape.polar_inertia_per_mass();
        let arm = object.shape.max_radius();
        let object_eff = object.mass * rho2 / (rho2 + arm * arm);
        let n = self.robots.count as f64;
        let inv_mu = 1.0 / p.robot_mass_kg + n / object_eff;
        let index = (h * h * k + 2.0 * h * c) * inv_mu;
        if index.is_nan() || index >= STABILITY_LIMIT {
            // The lighter side is the cause to name.
            let (field, what) = if n / object_eff >= 1.0 / p.robot_mass_kg {
                ("object.mass", format!("the object's {} kg", object.mass))
            } else {
                (
                    "sim.robot_mass_kg",
                    format!("the robots' {} kg", p.robot_mass_kg),
                )
            };
            let least_object = n
                / (STABILITY_LIMIT / (h * h * k + 2.0 * h * c) - 1.0 / p.robot_mass_kg)
                * (rho2 + arm * arm)
                / rho2;
            let hint = if least_object.is_finite() && least_object > 0.0 {
                format!(
                    "; with these robots and this step the object needs at least {least_object:.4} kg"
                )
            } else {
                String::new()
            };
            return Err(ScenarioError::invalid(
                field,
                format!(
                    "{what} is too light for the simulation's explicit step: the sensor spring (sim.sensor_stiffness_n_m = {k} N/m, damping {c} N·s/m) integrated at sim.dt_s = {h} s diverges ((h²k + 2hc)/μ = {}, stable below {STABILITY_LIMIT}){hint}",
                    short(index)
                ),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::STABILITY_LIMIT;
    use proptest::prelude::*;

    /// The scheme of `sim`'s sensor spring, on its own: velocity from the force at the old
    /// position, then position from the new velocity, `n` steps; the largest |x| reached.
    fn largest_excursion(mu: f64, k: f64, c: f64, h: f64, n: usize) -> f64 {
        let (mut x, mut v, mut most) = (1e-3, 0.0, 0.0f64);
        for _ in 0..n {
            v -= (k * x + c * v) * h / mu;
            x += v * h;
            most = most.max(x.abs());
        }
        most
    }

    proptest! {
        /// Against a brute-force integration: below the limit the excursion never grows past
        /// its start (up to the transient's overshoot), above it the step diverges.
        #[test]
        fn the_stability_limit_is_where_the_step_diverges(
            index in 0.2..7.8f64, share_c in 0.0..1.0f64,
        ) {
            prop_assume!((index - STABILITY_LIMIT).abs() > 0.05);
            let (h, mu) = (1e-3, 1.0);
            // index = (h²k + 2hc)/μ, split between the spring and the damper.
            let k = index * share_c.max(0.05) * mu / (h * h);
            let c = index * (1.0 - share_c.max(0.05)) * mu / (2.0 * h);
            let most = largest_excursion(mu, k, c, h, 20_000);
            if index < STABILITY_LIMIT {
                prop_assert!(most < 1e-3 * 50.0, "index {index}: reached {most}");
            } else {
                prop_assert!(most > 1.0, "index {index}: only {most}");
            }
        }
    }
}
