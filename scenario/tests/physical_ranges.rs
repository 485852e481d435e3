//! Physically implausible values are refused by `check` with their true cause (once, a
//! 1e12 kg object or a 1e-9 N force limit "did not fit on the edges", a 1e-12 kg object made the
//! simulation diverge). Over the whole range of masses and force limits, a scenario loads
//! exactly when the closed forms of docs/cli.md (*Physical ranges*), computed here on their own,
//! say the team can slide the object, each robot can push as hard as its limit and the explicit
//! step is stable; a refusal names the cause.

use proptest::prelude::*;
use scenario::Scenario;

const RECT: &str = include_str!("../../scenarios/rect-square.toml");

/// rect-square with the object's mass and the robots' force limit set.
fn with(mass: f64, max_force: f64) -> Result<Scenario, String> {
    let text = RECT
        .replace(
            "friction = 0.3",
            &format!("friction = 0.3\nmass = {mass:e}"),
        )
        .replace("max_force = 5.0", &format!("max_force = {max_force:e}"));
    Scenario::from_toml_str(&text, "test").map_err(|e| e.to_string())
}

/// The defaults of `[sim]` (rect-square changes none of these).
const DT: f64 = 1e-3;
const K: f64 = 1000.0;
const C: f64 = 20.0;
const ROBOT_MASS: f64 = 2.0;
const TRACTION: f64 = 6.0;
const ROBOTS: f64 = 4.0;
/// The 560 × 320 mm block: ρ² = (w² + h²)/12, farthest vertex R² = (w² + h²)/4.
const RHO2_OVER_R2_PLUS_RHO2: f64 = 0.25;

fn slides(mass: f64, max_force: f64) -> bool {
    0.3 * mass * 9.81 < ROBOTS * max_force
}

/// `check`'s warning for a scenario of this mass and force limit (which loads).
fn too_heavy(mass: f64, max_force: f64) -> Option<String> {
    with(mass, max_force).unwrap().too_heavy_for_team().unwrap()
}

fn stable(mass: f64) -> bool {
    let object_eff = mass * RHO2_OVER_R2_PLUS_RHO2;
    (DT * DT * K + 2.0 * DT * C) * (1.0 / ROBOT_MASS + ROBOTS / object_eff) < 4.0
}

#[test]
fn the_implausible_cases_name_their_cause() {
    // Too heavy for the team: run (the robots find out), and `check` warns with the cause.
    let heavy = too_heavy(1e12, 5.0).expect("warned");
    assert!(
        heavy.contains("to slide") && heavy.contains("20.0000 N"),
        "{heavy}"
    );
    let weak = too_heavy(0.48, 1e-9).expect("warned");
    assert!(
        weak.contains("the team can push at most") && weak.contains("robots.max_force"),
        "{weak}"
    );
    assert_eq!(too_heavy(0.48, 5.0), None);
    let light = with(1e-12, 5.0).unwrap_err();
    assert!(
        light.contains("object.mass") && light.contains("explicit step"),
        "{light}"
    );
    let strong = with(0.48, 7.0).unwrap_err();
    assert!(
        strong.contains("robots.max_force") && strong.contains("traction"),
        "{strong}"
    );
    with(0.48, 5.0).unwrap();
}

/// A navigation grid coarser than a robot is refused by name (10 m cells once gave 719
/// reorganizations, then "no free grid cell"); one as fine as the robot's radius loads.
#[test]
fn a_grid_coarser_than_a_robot_is_refused() {
    let grid = |cell: f64| {
        let text = RECT.replace(
            "[organization]",
            &format!("[navigation]\nresolution = {cell}\n\n[organization]"),
        );
        Scenario::from_toml_str(&text, "test").map_err(|e| e.to_string())
    };
    for cell in [10.0, 1.0, 0.136] {
        let e = grid(cell).unwrap_err();
        assert!(
            e.contains("navigation.resolution") && e.contains("robots.radius"),
            "{cell}: {e}"
        );
    }
    for cell in [0.135, 0.02, 0.005] {
        grid(cell).unwrap();
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    /// Masses from 1e-15 to 1e15 kg and force limits from 1e-12 to 1e3 N.
    #[test]
    fn loads_exactly_when_the_physics_allows(
        log_mass in -15.0..15.0f64,
        log_force in -12.0..3.0f64,
    ) {
        let (mass, force) = (10f64.powf(log_mass), 10f64.powf(log_force));
        let possible = force <= TRACTION && stable(mass);
        match with(mass, force) {
            Ok(s) => {
                prop_assert!(possible, "m = {mass} kg, f̄ = {force} N accepted");
                let warned = s.too_heavy_for_team().unwrap().is_some();
                prop_assert_eq!(warned, !slides(mass, force), "m = {} kg, f̄ = {} N", mass, force);
            }
            Err(e) => {
                prop_assert!(!possible, "m = {mass} kg, f̄ = {force} N refused: {e}");
                let named = (force > TRACTION && e.contains("traction"))
                    || (!stable(mass) && e.contains("explicit step"));
                prop_assert!(named, "m = {mass} kg, f̄ = {force} N: the cause is not named: {e}");
            }
        }
    }
}
