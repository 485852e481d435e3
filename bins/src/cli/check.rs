//! `cotransport check SCENARIO`: validate and summarise a scenario.

use anyhow::Result;
use scenario::path::{total_rotation, translational_length};

/// Validates the scenario (loading does) and prints what it describes.
pub fn check(arg: &str) -> Result<()> {
    let s = super::load_scenario(arg)?;
    let object = s.object()?;
    let path = s.path_poses()?;
    println!("scenario {}: ok", s.name);
    if !s.description.is_empty() {
        println!("  {}", s.description);
    }
    println!(
        "  object: {} vertices, area {:.4} m², mass {:.3} kg, inertia {:.5} kg·m², μ = {}",
        object.shape.len(),
        object.shape.area(),
        object.mass,
        object.inertia(),
        object.friction
    );
    println!(
        "  robots: {} × r = {} m, f̄ = {} N, d_min = {} m",
        s.robots.count, s.robots.radius, s.robots.max_force, s.robots.min_distance
    );
    println!(
        "  path: {} poses, {:.3} m of translation, {:.1}° of rotation",
        path.len(),
        translational_length(&path),
        total_rotation(&path).to_degrees()
    );
    // Not an error: the robots are not told the mass, and finding out is what such a run tests.
    if let Some(note) = s.too_heavy_for_team()? {
        println!("  warning: {note}");
    }
    // Not an error: a simulation study may model another robot on purpose. But a robot on
    // hardware drives by `[robot.mecanum]` and every simulated run by `[sim]`.
    let mismatches = s.model_mismatches()?;
    if !mismatches.is_empty() {
        println!(
            "  warning: the robot's own configuration differs from the robot [sim] models \
             (hardware drives by [robot.mecanum], simulation by [sim]):"
        );
        for m in mismatches {
            println!("    {m}");
        }
    }
    Ok(())
}
