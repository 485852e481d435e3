//! The object on the floor against closed forms: stiction, slide-and-stop, breakaway force and
//! torque, off-centre pushes against an independent Coulomb quadrature, convergence, energy.

use geometry::boxes::{PaperObject, outline};
use geometry::{Polygon, Pose2, Vec2, cross2};
use sim::{ExternalLoad, Plant, SimParams};

const G: f64 = 9.81;

fn params() -> SimParams {
    SimParams::default().noiseless()
}

fn box_shape() -> Polygon {
    Polygon::rectangle(0.28, 0.16).unwrap()
}

fn plant(p: &SimParams, shape: &Polygon) -> Plant {
    Plant::new(p, shape, Pose2::identity(), &[]).unwrap()
}

fn push(plant: &mut Plant, f: Vec2) {
    plant.set_object_load(ExternalLoad {
        force_s: f,
        ..ExternalLoad::default()
    });
}

fn run(plant: &mut Plant, seconds: f64) {
    let n = (seconds / plant.params().dt_s).round() as usize;
    for _ in 0..n {
        plant.step();
    }
}

/// r̄ of a uniform rectangle with half-sides a, b (docs/architecture.md §6).
fn rbar_rect(a: f64, b: f64) -> f64 {
    let d = (a * a + b * b).sqrt();
    (2.0 * a * b * d + a.powi(3) * ((b + d) / a).ln() + b.powi(3) * ((a + d) / b).ln())
        / (6.0 * a * b)
}

/// Fine midpoint quadrature of a footprint: points and the area each carries.
fn quadrature(shape: &Polygon, h: f64) -> Vec<(Vec2, f64)> {
    let (lo, hi) = shape.bounds();
    let nx = ((hi.x - lo.x) / h).ceil() as usize;
    let ny = ((hi.y - lo.y) / h).ceil() as usize;
    let mut out = Vec::new();
    for i in 0..nx {
        for j in 0..ny {
            let q = Vec2::new(lo.x + (i as f64 + 0.5) * h, lo.y + (j as f64 + 0.5) * h);
            if shape.contains(q) {
                out.push((q, h * h));
            }
        }
    }
    out
}

#[test]
fn rbar_closed_form_matches_the_design() {
    assert!((rbar_rect(0.14, 0.08) - 0.0861).abs() < 1e-4);
}

#[test]
fn hold_below_breakaway_moves_less_than_a_micrometre() {
    let p = params();
    let mut pl = plant(&p, &box_shape());
    let m = pl.object_mass();
    push(&mut pl, Vec2::new(0.5 * p.mu * m * G, 0.0));
    run(&mut pl, 2.0);
    let o = pl.object();
    assert!(
        o.pose.position().norm() < 1e-6,
        "moved {:e} m",
        o.pose.position().norm()
    );
    assert!(o.pose.theta.abs() < 1e-6);
    // Also off-centre and with a torque: still below the limit surface.
    let mut pl = plant(&p, &box_shape());
    pl.set_object_load(ExternalLoad {
        force_s: Vec2::new(0.3 * p.mu * m * G, 0.2 * p.mu * m * G),
        point_s: Vec2::new(-0.14, 0.05),
        torque_nm: 0.0,
    });
    run(&mut pl, 2.0);
    assert!(pl.object().pose.position().norm() < 1e-6);
    assert!(pl.object().pose.theta.abs() < 1e-5);
}

fn slide_and_stop(p: &SimParams, f_ratio: f64, t_push: f64) -> (f64, f64) {
    let mut pl = plant(p, &box_shape());
    let m = pl.object_mass();
    let f = f_ratio * p.mu * m * G;
    push(&mut pl, Vec2::new(f, 0.0));
    run(&mut pl, t_push);
    push(&mut pl, Vec2::zeros());
    run(&mut pl, 2.0);
    assert!(pl.object().velocity.norm() < 1e-12, "comes to a true stop");
    let a = (f - p.mu * m * G) / m;
    let v = a * t_push;
    let expected = 0.5 * a * t_push * t_push + v * v / (2.0 * p.mu * G);
    (pl.object().pose.x, expected)
}

#[test]
fn slide_and_stop_matches_closed_form_within_one_percent() {
    let p = params();
    for (ratio, t) in [(1.5, 0.5), (2.0, 0.3), (1.2, 1.0)] {
        let (x, expected) = slide_and_stop(&p, ratio, t);
        let err = (x - expected).abs() / expected;
        assert!(
            err < 0.01,
            "F = {ratio} μmg, T = {t}: x = {x}, closed form {expected}, error {err}"
        );
    }
}

/// Ramps a load from 0.9 to 1.1 of `nominal` over 10 s; returns the load at which the object
/// started moving (displacement or rotation above 10 µm / 10 µrad) as a fraction of `nominal`.
fn breakaway(pl: &mut Plant, nominal: f64, apply: impl Fn(&mut Plant, f64)) -> f64 {
    let dt = pl.params().dt_s;
    let n = (10.0 / dt) as usize;
    for k in 0..n {
        let ratio = 0.9 + 0.2 * k as f64 / n as f64;
        apply(pl, ratio * nominal);
        pl.step();
        let o = pl.object();
        if o.pose.position().norm() > 1e-5 || o.pose.theta.abs() > 1e-5 {
            return ratio;
        }
    }
    f64::INFINITY
}

#[test]
fn breakaway_force_is_mu_m_g_within_one_percent() {
    let p = params();
    let shape = box_shape();
    let mut pl = plant(&p, &shape);
    let mumg = p.mu * pl.object_mass() * G;
    let ratio = breakaway(&mut pl, mumg, |pl, f| push(pl, Vec2::new(f, 0.0)));
    assert!((ratio - 1.0).abs() < 0.01, "breakaway at {ratio} μmg");
    // Bracket: 0.99 μmg holds, 1.01 μmg slides.
    let mut pl = plant(&p, &shape);
    push(&mut pl, Vec2::new(0.99 * mumg, 0.0));
    run(&mut pl, 1.0);
    assert!(pl.object().pose.position().norm() < 1e-6);
    let mut pl = plant(&p, &shape);
    push(&mut pl, Vec2::new(1.01 * mumg, 0.0));
    run(&mut pl, 1.0);
    assert!(pl.object().pose.x > 1e-3);
}

fn torque_breakaway(p: &SimParams, shape: &Polygon, nominal: f64) -> f64 {
    let mut pl = plant(p, shape);
    breakaway(&mut pl, nominal, |pl, t| {
        pl.set_object_load(ExternalLoad {
            torque_nm: t,
            ..ExternalLoad::default()
        })
    })
}

#[test]
fn breakaway_torque_of_a_box_is_mu_m_g_rbar_within_two_percent() {
    for spacing in [0.04, 0.02] {
        let p = SimParams {
            grid_spacing_m: spacing,
            // The grid asked for, however many points it takes.
            max_support_points: usize::MAX,
            ..params()
        };
        let shape = box_shape();
        let m = p.areal_density_kg_m2 * shape.area();
        let nominal = p.mu * m * G * rbar_rect(0.14, 0.08);
        let ratio = torque_breakaway(&p, &shape, nominal);
        assert!(
            (ratio - 1.0).abs() < 0.02,
            "grid {spacing}: breakaway torque at {ratio} μmg r̄"
        );
    }
}

#[test]
fn breakaway_torque_of_an_l_shape_matches_the_footprint_integral() {
    let p = SimParams {
        grid_spacing_m: 0.02,
        // The grid asked for, however many points it takes.
        max_support_points: usize::MAX,
        ..params()
    };
    let (shape, _) = outline(&PaperObject::L.layout()).unwrap().centered();
    let q = quadrature(&shape, 0.001);
    let area: f64 = q.iter().map(|(_, a)| a).sum();
    let mean_dist = |c: Vec2| q.iter().map(|(r, a)| (r - c).norm() * a).sum::<f64>() / area;
    // The brief's reference: mean distance from the centroid.
    let about_centroid = mean_dist(Vec2::zeros());
    // Under a pure torque the object turns about the point minimising the mean distance (where
    // the friction forces cancel), found by Weiszfeld iteration; it is never above the centroid's.
    let mut c = Vec2::zeros();
    for _ in 0..100 {
        let (mut num, mut den) = (Vec2::zeros(), 0.0);
        for (r, a) in &q {
            let d = (r - c).norm().max(1e-9);
            num += r * (a / d);
            den += a / d;
        }
        c = num / den;
    }
    let minimal = mean_dist(c);
    assert!(minimal <= about_centroid);
    let m = p.areal_density_kg_m2 * shape.area();
    let nominal = p.mu * m * G * about_centroid;
    let ratio = torque_breakaway(&p, &shape, nominal);
    assert!(
        (ratio - 1.0).abs() < 0.02,
        "L: breakaway torque at {ratio} of μ m g ∫|r|dA/A"
    );
    let ratio_min = ratio * about_centroid / minimal;
    assert!(
        (ratio_min - 1.0).abs() < 0.01,
        "L: {ratio_min} of the exact pure-torque limit"
    );
}

/// Coulomb friction wrench on a footprint moving with twist (v, ω) (object frame), by quadrature.
fn coulomb_wrench(q: &[(Vec2, f64)], pressure_mu: f64, v: Vec2, w: f64) -> (Vec2, f64) {
    let mut f = Vec2::zeros();
    let mut tau = 0.0;
    for (r, a) in q {
        let u = v + Vec2::new(-r.y, r.x) * w;
        let un = u.norm();
        if un > 1e-12 {
            let df = -u / un * (pressure_mu * a);
            f += df;
            tau += cross2(*r, df);
        }
    }
    (f, tau)
}

#[test]
fn off_centre_push_translates_and_rotates_consistently_with_the_limit_surface() {
    // The default 4 cm grid is within 5 %, a 2 cm grid within 2 % of the fine quadrature.
    for (spacing, tol) in [(0.04, 0.05), (0.02, 0.02)] {
        off_centre_push_case(spacing, tol);
    }
}

fn off_centre_push_case(spacing: f64, tol: f64) {
    let p = SimParams {
        grid_spacing_m: spacing,
        // The grid asked for, however many points it takes.
        max_support_points: usize::MAX,
        ..params()
    };
    let shape = box_shape();
    let mut pl = plant(&p, &shape);
    let m = pl.object_mass();
    // Push along +y on the bottom edge, right of the centre: torque > 0.
    let load = ExternalLoad {
        force_s: Vec2::new(0.0, 1.3 * p.mu * m * G),
        point_s: Vec2::new(0.07, -0.08),
        torque_nm: 0.0,
    };
    pl.set_object_load(load);
    run(&mut pl, 0.3);
    let o = *pl.object();
    let v_s = o.pose.rotate_inv(o.velocity);
    assert!(
        o.omega > 0.0,
        "turns counter-clockwise with the positive torque"
    );
    assert!(v_s.y > 0.0, "translates along the push");
    // Instantaneous centre of rotation in the object frame: (−v_y, v_x)/ω.
    let icr = Vec2::new(-v_s.y, v_s.x) / o.omega;
    assert!(
        icr.x < 0.0,
        "ICR on the side opposite the push offset: {icr:?}"
    );
    // The floor's friction wrench is the Coulomb integral at the current twist (limit surface).
    let q = quadrature(&shape, 0.001);
    let (f_ref, tau_ref) = coulomb_wrench(&q, p.mu * p.areal_density_kg_m2 * G, v_s, o.omega);
    let (f_sim_w, tau_sim) = pl.friction_wrench();
    let f_sim = o.pose.rotate_inv(f_sim_w);
    let scale = p.mu * m * G;
    assert!(
        (f_sim - f_ref).norm() < tol * scale,
        "force {f_sim:?} vs {f_ref:?}"
    );
    assert!(
        (tau_sim - tau_ref).abs() < tol * scale * 0.0861,
        "torque {tau_sim} vs {tau_ref}"
    );
}

fn off_centre_outcome(p: &SimParams) -> Pose2 {
    let shape = box_shape();
    let mut pl = plant(p, &shape);
    let m = pl.object_mass();
    pl.set_object_load(ExternalLoad {
        force_s: Vec2::new(0.0, 1.2 * p.mu * m * G),
        point_s: Vec2::new(0.07, -0.08),
        torque_nm: 0.0,
    });
    run(&mut pl, 0.3);
    pl.set_object_load(ExternalLoad::default());
    run(&mut pl, 1.0);
    pl.object().pose
}

#[test]
fn results_converge_in_time_step_and_grid_density() {
    let base = params();
    let fine_dt = SimParams {
        dt_s: 5e-4,
        ..base.clone()
    };
    let (x1, _) = slide_and_stop(&base, 1.5, 0.5);
    let (x2, _) = slide_and_stop(&fine_dt, 1.5, 0.5);
    assert!((x1 - x2).abs() / x2 < 0.01, "slide distance {x1} vs {x2}");
    let a = off_centre_outcome(&base);
    let b = off_centre_outcome(&fine_dt);
    let grid = |h: f64| SimParams {
        grid_spacing_m: h,
        // The grid asked for, however many points it takes.
        max_support_points: usize::MAX,
        ..base.clone()
    };
    let c = off_centre_outcome(&grid(0.02));
    let d = off_centre_outcome(&grid(0.01));
    for (a, other, what) in [(a, b, "dt 1 → 0.5 ms"), (c, d, "grid 2 → 1 cm")] {
        let dp = (a.position() - other.position()).norm() / other.position().norm();
        let dth = (a.theta - other.theta).abs() / other.theta.abs();
        assert!(
            dp < 0.01 && dth < 0.01,
            "{what}: {a:?} vs {other:?} ({dp}, {dth})"
        );
    }
}

#[test]
fn no_energy_gain_without_input() {
    let p = params();
    for obj in [PaperObject::Plus, PaperObject::L] {
        let shape = outline(&obj.layout()).unwrap();
        let mut pl = plant(&p, &shape);
        pl.set_object_velocity(Vec2::new(0.6, -0.3), 2.5);
        let mut e = pl.kinetic_energy();
        for _ in 0..2000 {
            pl.step();
            let e2 = pl.kinetic_energy();
            assert!(
                e2 <= e * (1.0 + 1e-12) + 1e-15,
                "{obj:?}: energy rose from {e} to {e2}"
            );
            e = e2;
        }
        assert!(e < 1e-20, "{obj:?} stops: {e}");
    }
}

#[test]
fn a_slowly_growing_load_below_the_limit_surface_never_moves_the_object() {
    // Every step changes the load, so every step must re-solve the sticking impulses. At the end
    // force 0.42 μmg and torque 0.51 μmg r̄: well inside the limit surface.
    let p = params();
    let mut pl = plant(&p, &box_shape());
    let m = pl.object_mass();
    let n = (2.0 / p.dt_s) as usize;
    for k in 0..n {
        let s = 0.4 * k as f64 / n as f64;
        pl.set_object_load(ExternalLoad {
            force_s: Vec2::new(s * p.mu * m * G, 0.3 * s * p.mu * m * G),
            point_s: Vec2::new(0.1, -0.08),
            torque_nm: 0.0,
        });
        pl.step();
    }
    assert!(
        pl.object().pose.position().norm() < 1e-6,
        "{:?}",
        pl.object().pose
    );
    assert!(pl.object().pose.theta.abs() < 1e-5);
    // The floor carries the whole load.
    let (f, _) = pl.friction_wrench();
    let s_last = 0.4 * (n - 1) as f64 / n as f64;
    assert!(
        (f + Vec2::new(1.0, 0.3) * (s_last * p.mu * m * G)).norm() < 1e-6,
        "{f:?}"
    );
}
