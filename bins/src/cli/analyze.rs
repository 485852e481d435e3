//! `cotransport analyze SCENARIO` and `cotransport robots-needed SCENARIO`: where robots can push
//! the object, which wrenches the path demands, and whether (and with how many robots) a
//! formation can exert them.

use anyhow::{Context, Result};
use control::logic::demanded_wrenches;
use geometry::{Formation, Vec3, Zonotope};
use organization::{RobotsNeededError, RobotsNeededInput, robots_needed};
use scenario::Scenario;

/// Spacing of the analysed path samples, m of arc parameter.
const SAMPLE_SPACING: f64 = 0.02;

/// The wrenches the path demands, in path order (see [`control::logic::demanded_wrench`]), for
/// the object's load as the robots are told it (`[object.prior]`) or, without a prior, as the
/// scenario describes the object: what a team must be able to exert before it has identified
/// the load itself.
pub fn path_wrenches(s: &Scenario) -> Result<Vec<(f64, Vec3)>> {
    let path = s.logic_path()?;
    let load = match s.prior_load()? {
        Some(prior) => prior,
        None => s.object_load()?,
    };
    Ok(demanded_wrenches(&path, &s.logic, &load, SAMPLE_SPACING))
}

/// Prints the feasible set, the demanded wrenches and, for the scenario's robot count, which of
/// them a formation can exert (and how often the formation must change).
pub fn analyze(arg: &str, seed: Option<u64>) -> Result<()> {
    let s = super::load_scenario(arg)?;
    let set = s.feasible_set()?;
    let object = s.object()?;
    println!(
        "scenario {}: {} robots, f̄ = {} N",
        s.name, s.robots.count, s.robots.max_force
    );
    println!(
        "object: {} vertices, mass {:.3} kg; friction to overcome μmg = {:.3} N",
        object.shape.len(),
        object.mass,
        object.friction * object.mass * 9.81
    );
    println!(
        "feasible set I_e: {:.3} m in {} pieces (robot centre {:.3} m off the edges)",
        set.total_length(),
        set.pieces().len(),
        s.robots.contact_params().offset()
    );
    for (k, p) in set.pieces().iter().enumerate() {
        let a = set.point(p.w_start);
        println!(
            "  piece {k}: edge {}, w ∈ [{:.3}, {:.3}) m, inner normal ({:+.3}, {:+.3})",
            a.edge,
            p.w_start,
            p.w_end(),
            a.normal.x,
            a.normal.y
        );
    }
    let wrenches = path_wrenches(&s)?;
    let only: Vec<Vec3> = wrenches.iter().map(|(_, w)| *w).collect();
    println!(
        "path: {} wrench samples every {SAMPLE_SPACING} m; max ‖f_t‖ {:.2} N, max |τ| {:.3} N·m",
        only.len(),
        only.iter().map(|w| w.xy().norm()).fold(0.0, f64::max),
        only.iter().map(|w| w.z.abs()).fold(0.0, f64::max),
    );
    let n = s.robots.count;
    let cfg = s.organizer_config()?;
    let input = RobotsNeededInput {
        set: &set,
        wrenches: &only,
        f_max: s.robots.max_force,
        d_min: s.robots.min_distance,
        margin: cfg.problem.required_margin,
        seed: seed.unwrap_or(s.seed),
        n_range: n..=n,
    };
    match robots_needed(&input, &cfg) {
        Ok(plan) => {
            println!(
                "with {n} robots: every path wrench can be exerted; {} formation(s), {} reorganization(s)",
                plan.formations.len(),
                plan.formations.len().saturating_sub(1)
            );
            for seg in &plan.formations {
                let f = Formation::new(&set, &seg.positions);
                let z = Zonotope::with_uniform_limit(&f.columns(), s.robots.max_force)
                    .context("building the zonotope of a planned formation")?;
                let worst = (seg.first..=seg.last)
                    .map(|i| z.margin(only[i]))
                    .fold(f64::INFINITY, f64::min);
                println!(
                    "  s ∈ [{:.2}, {:.2}] m: w = {:?}, least margin {:.3}",
                    wrenches[seg.first].0,
                    wrenches[seg.last].0,
                    seg.positions
                        .iter()
                        .map(|w| (w * 1000.0).round() / 1000.0)
                        .collect::<Vec<_>>(),
                    worst
                );
            }
            println!("feasible: yes");
        }
        Err(RobotsNeededError::NotEnough { index, wrench, .. }) => {
            println!(
                "with {n} robots: the wrench at s = {:.2} m, {:?}, cannot be exerted by any formation found",
                wrenches[index].0, wrench
            );
            println!("feasible: no");
        }
        Err(e) => return Err(e.into()),
    }
    Ok(())
}

/// Prints the least number of robots that can exert every path wrench, with the formations.
/// The last line is the number alone (docs/architecture.md §10).
pub fn robots_needed_cmd(arg: &str, max: usize, seed: Option<u64>) -> Result<()> {
    let s = super::load_scenario(arg)?;
    let set = s.feasible_set()?;
    let wrenches = path_wrenches(&s)?;
    let only: Vec<Vec3> = wrenches.iter().map(|(_, w)| *w).collect();
    let cfg = s.organizer_config()?;
    let input = RobotsNeededInput {
        set: &set,
        wrenches: &only,
        f_max: s.robots.max_force,
        d_min: s.robots.min_distance,
        margin: cfg.problem.required_margin,
        seed: seed.unwrap_or(s.seed),
        n_range: 1..=max,
    };
    let plan = robots_needed(&input, &cfg)?;
    println!(
        "scenario {}: {} path wrenches; least robot count {} ({} formation(s) along the path)",
        s.name,
        only.len(),
        plan.n,
        plan.formations.len()
    );
    for seg in &plan.formations {
        println!(
            "  s ∈ [{:.2}, {:.2}] m: w = {:?}",
            wrenches[seg.first].0,
            wrenches[seg.last].0,
            seg.positions
                .iter()
                .map(|w| (w * 1000.0).round() / 1000.0)
                .collect::<Vec<_>>()
        );
    }
    println!("{}", plan.n);
    Ok(())
}
