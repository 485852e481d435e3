//! The object as it is against closed forms and brute-force integrals: patches of other friction
//! on the floor (wholly on one, half over one, crossing one) and a centre of mass off the
//! footprint's centroid (the linear pressure's resultant and moment, pushes through and beside
//! the mass centre, the friction of a spin, the pure-torque breakaway).

use geometry::boxes::{PaperObject, outline};
use geometry::{Polygon, Pose2, Vec2, cross2};
use sim::{ExternalLoad, FloorZone, Plant, SimError, SimParams};

const G: f64 = 9.81;

fn params() -> SimParams {
    SimParams::default().noiseless()
}

/// A patch `[x0, x1] × [y0, y1]` of coefficient `mu`.
fn patch(x0: f64, x1: f64, y0: f64, y1: f64, mu: f64) -> FloorZone {
    FloorZone {
        vertices: vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]],
        friction: mu,
    }
}

fn plant_at(p: &SimParams, shape: &Polygon, pose: Pose2) -> Plant {
    Plant::new(p, shape, pose, &[]).unwrap()
}

fn push(pl: &mut Plant, force_s: Vec2, point_s: Vec2) {
    pl.set_object_load(ExternalLoad {
        force_s,
        point_s,
        torque_nm: 0.0,
    });
}

fn run(pl: &mut Plant, seconds: f64) {
    for _ in 0..(seconds / pl.params().dt_s).round() as usize {
        pl.step();
    }
}

#[test]
fn an_object_wholly_on_a_patch_slides_and_breaks_away_at_the_patchs_coefficient() {
    let mu_z = 0.6;
    let p = SimParams {
        mu: 0.3,
        floor_zones: vec![patch(-2.0, 2.0, -1.5, 1.5, mu_z)],
        ..params()
    };
    let shape = Polygon::rectangle(0.28, 0.16).unwrap();
    let mut pl = plant_at(&p, &shape, Pose2::identity());
    let m = pl.object_mass();
    assert!(pl.support_points().all(|s| s.mu == mu_z));
    // Slide and stop: x = ½aT² + (aT)²/(2 μ g), a = (F − μ m g)/m.
    let (f, t) = (1.5 * mu_z * m * G, 0.5);
    push(&mut pl, Vec2::new(f, 0.0), Vec2::zeros());
    run(&mut pl, t);
    push(&mut pl, Vec2::zeros(), Vec2::zeros());
    run(&mut pl, 2.0);
    assert!(pl.object().velocity.norm() < 1e-12, "comes to a true stop");
    let a = (f - mu_z * m * G) / m;
    let expected = 0.5 * a * t * t + (a * t).powi(2) / (2.0 * mu_z * G);
    let x = pl.object().pose.x;
    assert!(
        (x - expected).abs() < 0.01 * expected,
        "slid {x} m, closed form {expected} m"
    );
    // Breakaway: 0.99 μ_z m g holds, 1.01 μ_z m g slides.
    for (ratio, moves) in [(0.99, false), (1.01, true)] {
        let mut pl = plant_at(&p, &shape, Pose2::identity());
        push(&mut pl, Vec2::new(ratio * mu_z * m * G, 0.0), Vec2::zeros());
        run(&mut pl, 1.0);
        let d = pl.object().pose.position().norm();
        assert_eq!(d > 1e-3, moves, "{ratio} μ_z m g: moved {d} m");
        if !moves {
            assert!(d < 1e-6, "{d}");
        }
    }
}

/// A 320 × 160 mm box on the 4 cm grid (8 × 4 cells of equal area) with its left half on a patch
/// of `mu_left` and the right half on the floor's `mu_right`.
fn half_on_a_patch(mu_left: f64, mu_right: f64) -> (SimParams, Polygon) {
    let p = SimParams {
        mu: mu_right,
        floor_zones: vec![patch(-1.9, 0.0, -1.4, 1.4, mu_left)],
        ..params()
    };
    (p, Polygon::rectangle(0.32, 0.16).unwrap())
}

#[test]
fn a_box_half_over_a_patch_slides_against_the_sum_of_its_halves() {
    let (mu_l, mu_r, w) = (0.6, 0.2, 0.32);
    let (p, shape) = half_on_a_patch(mu_l, mu_r);
    let mut pl = plant_at(&p, &shape, Pose2::identity());
    let m = pl.object_mass();
    let on: Vec<_> = pl.support_points().collect();
    assert_eq!(on.len(), 32);
    assert!(
        on.iter()
            .all(|s| s.mu == if s.r_s.x < 0.0 { mu_l } else { mu_r })
    );
    // Sliding along the patch's edge: each half's friction μ_i (m g / 2) at its centroid ±w/4.
    // (Fast, so that the turn the uneven friction starts within the step tilts no slip much.)
    pl.set_object_velocity(Vec2::new(0.0, 5.0), 0.0);
    pl.step();
    let (f, tau) = pl.friction_wrench();
    let f_ref = Vec2::new(0.0, -(mu_l + mu_r) * m * G / 2.0);
    let tau_ref = (mu_l - mu_r) * m * G * w / 8.0;
    assert!(
        (f - f_ref).norm() < 1e-3 * f_ref.norm(),
        "{f:?} vs {f_ref:?}"
    );
    assert!((tau - tau_ref).abs() < 1e-3 * tau_ref, "{tau} vs {tau_ref}");

    // Sliding at 0.3 m/s, a push of exactly the friction through the friction centre (where
    // the halves' friction balances) keeps it sliding straight at that speed.
    let x_f = (mu_l * (-w / 4.0) + mu_r * (w / 4.0)) / (mu_l + mu_r);
    let v0 = 0.3;
    let mut pl = plant_at(&p, &shape, Pose2::identity());
    pl.set_object_velocity(Vec2::new(0.0, v0), 0.0);
    push(&mut pl, Vec2::new(0.0, f_ref.norm()), Vec2::new(x_f, 0.0));
    run(&mut pl, 1.0);
    let o = *pl.object();
    assert!(o.pose.theta.abs() < 1e-6, "turned {} rad", o.pose.theta);
    assert!(o.pose.x.abs() < 1e-6, "drifted {} m", o.pose.x);
    assert!((o.velocity.y - v0).abs() < 1e-4, "{:?}", o.velocity);
    assert!((o.pose.y - v0).abs() < 1e-3, "{} m", o.pose.y);
    // The same push through the centroid lets the rougher half lag: the box turns towards it.
    let mut pl = plant_at(&p, &shape, Pose2::identity());
    pl.set_object_velocity(Vec2::new(0.0, v0), 0.0);
    push(&mut pl, Vec2::new(0.0, f_ref.norm()), Vec2::zeros());
    run(&mut pl, 1.0);
    assert!(pl.object().pose.theta > 1e-2, "{}", pl.object().pose.theta);
}

#[test]
fn the_friction_follows_the_patch_as_the_object_slides_onto_it() {
    let (mu_floor, mu_patch) = (0.2, 0.6);
    let p = SimParams {
        mu: mu_floor,
        floor_zones: vec![patch(0.0, 1.9, -1.4, 1.4, mu_patch)],
        ..params()
    };
    let shape = Polygon::rectangle(0.32, 0.16).unwrap();
    let mut pl = plant_at(&p, &shape, Pose2::new(-0.5, 0.0, 0.0));
    let m = pl.object_mass();
    let n = pl.support_point_count() as f64;
    let levers: Vec<Vec2> = pl.support_points().map(|s| s.r_s).collect();
    pl.set_object_velocity(Vec2::new(3.0, 0.0), 0.0);
    let mut seen = std::collections::BTreeSet::new();
    while pl.object().velocity.x > 0.05 {
        // The step's friction uses the floor under the pose it starts from.
        let x = pl.object().pose.x;
        let on = levers.iter().filter(|r| x + r.x > 0.0).count();
        seen.insert(on);
        pl.step();
        let (f, tau) = pl.friction_wrench();
        let share = on as f64 / n;
        let f_ref = m * G * (mu_floor * (1.0 - share) + mu_patch * share);
        assert!(
            (f.x + f_ref).abs() < 1e-3 * f_ref && f.y.abs() < 1e-9,
            "at x = {x}: {f:?} vs {f_ref} ({on} points on the patch)"
        );
        // The patch's edge is across the motion: the front and back differ, the sides do not.
        assert!(tau.abs() < 1e-9, "{tau}");
    }
    assert!(seen.len() >= 9, "crossing seen at {seen:?} points");
    assert!(pl.object().pose.theta.abs() < 1e-9);
}

#[test]
fn a_patch_the_object_never_reaches_or_one_of_the_floors_own_coefficient_changes_nothing() {
    // Robots pushing the Plus, as in the plant benchmark: every part of the step is active.
    let shape = outline(&PaperObject::Plus.layout()).unwrap();
    let base = SimParams::default();
    let reach = base.sensor_reach_m() - 0.003;
    let robots = [
        Pose2::new(-0.42 - reach, 0.0, 0.0),
        Pose2::new(-0.25, -0.08 - reach, std::f64::consts::FRAC_PI_2),
        Pose2::new(0.25, -0.08 - reach, std::f64::consts::FRAC_PI_2),
    ];
    let trace = |p: &SimParams| {
        let mut pl = Plant::new(p, &shape, Pose2::identity(), &robots).unwrap();
        let g = pl.mecanum();
        for (i, v) in [0.06, 0.05, 0.03].iter().enumerate() {
            pl.set_wheel_command(i, g.inverse([*v, 0.0, 0.0])).unwrap();
        }
        let mut out = Vec::new();
        for _ in 0..3000 {
            pl.step();
            let o = pl.object();
            out.push([o.pose.x, o.pose.y, o.pose.theta].map(f64::to_bits));
        }
        out
    };
    let reference = trace(&base);
    let far = SimParams {
        floor_zones: vec![patch(1.0, 1.9, 1.0, 1.4, 0.9)],
        ..base.clone()
    };
    let same = SimParams {
        floor_zones: vec![patch(-1.9, 1.9, -1.4, 1.4, base.mu)],
        ..base.clone()
    };
    assert!(
        reference.last().unwrap()[0] != 0.0_f64.to_bits(),
        "the object moved"
    );
    assert!(
        trace(&far) == reference,
        "a patch out of reach changed the run"
    );
    assert!(
        trace(&same) == reference,
        "a patch of the floor's own μ changed the run"
    );
}

/// The 560 × 320 mm rectangle (rect-square's object, 0.48 kg) with its mass centre at `c`.
fn offset_rect(c: Vec2, spacing: f64) -> (SimParams, Polygon) {
    let p = SimParams {
        center_of_mass_m: [c.x, c.y],
        grid_spacing_m: spacing,
        // The grid asked for, however many points it takes.
        max_support_points: usize::MAX,
        ..params()
    };
    (p, Polygon::rectangle(0.56, 0.32).unwrap())
}

#[test]
fn the_offset_pressure_carries_the_weight_with_its_resultant_through_the_mass_centre() {
    let c = Vec2::new(0.045, 0.012);
    let (p, shape) = offset_rect(c, 0.04);
    let pl = plant_at(&p, &shape, Pose2::new(0.3, -0.2, 0.7));
    let m = pl.object_mass();
    assert!((m - 0.48).abs() < 1e-12);
    assert_eq!(pl.center_of_mass(), c);
    let pts: Vec<_> = pl.support_points().collect();
    let total: f64 = pts.iter().map(|s| s.normal_n).sum();
    let moment: Vec2 = pts.iter().map(|s| s.r_s * s.normal_n).sum();
    assert!((total - m * G).abs() < 1e-12 * m * G, "{total}");
    assert!((moment - c * (m * G)).norm() < 1e-12 * m * G, "{moment:?}");
    // The pressure (load over the cell's area: every interior cell is 16 cm²) is a + b·x: the
    // plane through three cells predicts every other, and it is lower on the far side.
    let pressure = |s: &sim::SupportState| s.normal_n / 0.0016;
    let (p0, p1, p2) = (pts[0], pts[1], pts[pts.len() - 1]);
    let grad = {
        // Solve [r1 − r0; r2 − r0] g = [P1 − P0; P2 − P0].
        let (d1, d2) = (p1.r_s - p0.r_s, p2.r_s - p0.r_s);
        let (q1, q2) = (pressure(&p1) - pressure(&p0), pressure(&p2) - pressure(&p0));
        let det = cross2(d1, d2);
        Vec2::new(q1 * d2.y - q2 * d1.y, d1.x * q2 - d2.x * q1) / det
    };
    for s in &pts {
        let predicted = pressure(&p0) + grad.dot(&(s.r_s - p0.r_s));
        assert!((pressure(s) - predicted).abs() < 1e-9 * pressure(s));
        assert!(s.normal_n > 0.0);
    }
    assert!(
        grad.x > 0.0 && grad.y > 0.0,
        "heavier towards the mass centre: {grad:?}"
    );
    // The mean pressure is the uniform one; the plate's inertia about its mass centre is
    // ∫ ρ |x − c|² dA by a 1 mm midpoint rule with ρ from the loads' plane.
    let h = 0.001;
    let mut inertia = 0.0;
    for i in 0..560 {
        for j in 0..320 {
            let x = Vec2::new(-0.28 + (i as f64 + 0.5) * h, -0.16 + (j as f64 + 0.5) * h);
            let rho = (pressure(&p0) + grad.dot(&(x - p0.r_s))) / G;
            inertia += rho * (x - c).norm_squared() * h * h;
        }
    }
    assert!(
        (pl.object_inertia() - inertia).abs() < 2e-5 * inertia,
        "{} vs {inertia}",
        pl.object_inertia()
    );
}

#[test]
fn a_push_through_the_mass_centre_slides_the_object_straight_one_beside_it_turns_it() {
    let c = Vec2::new(0.045, 0.012);
    let (p, shape) = offset_rect(c, 0.04);
    let mut pl = plant_at(&p, &shape, Pose2::identity());
    let m = pl.object_mass();
    let f = 1.5 * p.mu * m * G;
    push(&mut pl, Vec2::new(0.0, f), c);
    run(&mut pl, 0.5);
    let o = *pl.object();
    let y_ref = 0.5 * (f - p.mu * m * G) / m * 0.25;
    assert!(o.pose.theta.abs() < 1e-9, "turned {} rad", o.pose.theta);
    assert!(
        (o.pose.y - y_ref).abs() < 0.01 * y_ref,
        "{} vs {y_ref}",
        o.pose.y
    );
    // Through the centroid, left of the mass centre: the torque −c_x F turns it clockwise.
    let mut pl = plant_at(&p, &shape, Pose2::identity());
    push(&mut pl, Vec2::new(0.0, f), Vec2::zeros());
    run(&mut pl, 0.5);
    assert!(pl.object().pose.theta < -1e-2, "{}", pl.object().pose.theta);
    // The uniform object is pushed straight through its centroid.
    let (p0, _) = offset_rect(Vec2::zeros(), 0.04);
    let mut pl = plant_at(&p0, &shape, Pose2::identity());
    push(&mut pl, Vec2::new(0.0, f), Vec2::zeros());
    run(&mut pl, 0.5);
    assert!(pl.object().pose.theta.abs() < 1e-9);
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

/// The linear density `a + b·x` with mass `m` and mass centre `c`, fitted on the quadrature
/// itself (independently of the plant's fit on its support grid).
fn density_on(q: &[(Vec2, f64)], m: f64, c: Vec2) -> impl Fn(Vec2) -> f64 {
    let (mut area, mut first) = (0.0, Vec2::zeros());
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for (x, a) in q {
        area += a;
        first += x * *a;
        sxx += x.x * x.x * a;
        sxy += x.x * x.y * a;
        syy += x.y * x.y * a;
    }
    let mean = first / area;
    // Central second moments; ρ = a0 + b·(x − mean).
    let (cxx, cxy, cyy) = (
        sxx - area * mean.x * mean.x,
        sxy - area * mean.x * mean.y,
        syy - area * mean.y * mean.y,
    );
    let rhs = (c - mean) * m;
    let det = cxx * cyy - cxy * cxy;
    let b = Vec2::new(cyy * rhs.x - cxy * rhs.y, cxx * rhs.y - cxy * rhs.x) / det;
    let a0 = m / area;
    move |x: Vec2| a0 + b.dot(&(x - mean))
}

/// Coulomb friction force and torque about the origin on the footprint spinning at `w` about
/// the origin, under the areal density `rho`.
fn spin_wrench(q: &[(Vec2, f64)], rho: &dyn Fn(Vec2) -> f64, mu: f64, w: f64) -> (Vec2, f64) {
    let (mut f, mut tau) = (Vec2::zeros(), 0.0);
    for (x, a) in q {
        let u = Vec2::new(-x.y, x.x) * w;
        let n = u.norm();
        if n > 1e-12 {
            let df = -u / n * (mu * G * rho(*x) * a);
            f += df;
            tau += cross2(*x, df);
        }
    }
    (f, tau)
}

/// The plant's friction wrench (object frame, torque about the centroid) in the first step of a
/// spin at `w` about the centroid.
fn plant_spin_wrench(p: &SimParams, shape: &Polygon, w: f64) -> (Vec2, f64) {
    let mut pl = plant_at(p, shape, Pose2::identity());
    pl.set_object_velocity(Vec2::zeros(), w);
    pl.step();
    let (f, tau) = pl.friction_wrench();
    (pl.object().pose.rotate_inv(f), tau)
}

#[test]
fn spinning_about_the_centroid_meets_the_friction_of_the_linear_pressure() {
    let w = 4.0;
    // The L (no symmetry: the offset changes the torque about the centroid) and the rectangle
    // (central symmetry: ∫ (b·x)|x| dA = 0 leaves the torque, the offset adds a side force).
    let (l_shape, _) = outline(&PaperObject::L.layout()).unwrap().centered();
    let rect = Polygon::rectangle(0.56, 0.32).unwrap();
    for (shape, c) in [
        (l_shape, Vec2::new(0.02, -0.015)),
        (rect, Vec2::new(0.045, 0.012)),
    ] {
        let p = SimParams {
            center_of_mass_m: [c.x, c.y],
            grid_spacing_m: 0.02,
            // The grid asked for, however many points it takes.
            max_support_points: usize::MAX,
            ..params()
        };
        let uniform = SimParams {
            grid_spacing_m: 0.02,
            // The grid asked for, however many points it takes.
            max_support_points: usize::MAX,
            ..params()
        };
        let m = p.areal_density_kg_m2 * shape.area();
        let q = quadrature(&shape, 0.001);
        let rho = density_on(&q, m, c);
        let rho0 = density_on(&q, m, Vec2::zeros());
        let (f_ref, tau_ref) = spin_wrench(&q, &rho, p.mu, w);
        let (f0_ref, tau0_ref) = spin_wrench(&q, &rho0, p.mu, w);
        let (f, tau) = plant_spin_wrench(&p, &shape, w);
        let (f0, tau0) = plant_spin_wrench(&uniform, &shape, w);
        let scale = p.mu * m * G;
        let lever = shape.polar_inertia_per_mass().sqrt();
        assert!((f - f_ref).norm() < 0.02 * scale, "{f:?} vs {f_ref:?}");
        assert!(
            (tau - tau_ref).abs() < 0.02 * scale * lever,
            "{tau} vs {tau_ref}"
        );
        // The change the offset makes, where the grid's own error cancels.
        let (df, dtau) = (f - f0, tau - tau0);
        let (df_ref, dtau_ref) = (f_ref - f0_ref, tau_ref - tau0_ref);
        assert!(
            (df - df_ref).norm() < 0.03 * df_ref.norm(),
            "force change {df:?} vs {df_ref:?}"
        );
        assert!(
            (dtau - dtau_ref).abs() < 0.03 * dtau_ref.abs() + 1e-4 * scale * lever,
            "torque change {dtau} vs {dtau_ref}"
        );
    }
}

#[test]
fn the_pure_torque_breakaway_of_an_offset_object_is_the_weighted_minimum_over_rotation_centres() {
    let c = Vec2::new(0.045, 0.012);
    let (p, shape) = offset_rect(c, 0.02);
    let m = p.areal_density_kg_m2 * shape.area();
    let q = quadrature(&shape, 0.002);
    let rho = density_on(&q, m, c);
    // Under a pure torque the object turns about the point minimising ∫ ρ |x − q| dA (where the
    // friction forces cancel): Weiszfeld's iteration with the density as weights.
    let weighted = |z: Vec2| {
        q.iter()
            .map(|(x, a)| rho(*x) * a * (x - z).norm())
            .sum::<f64>()
    };
    let mut z = Vec2::zeros();
    for _ in 0..200 {
        let (mut num, mut den) = (Vec2::zeros(), 0.0);
        for (x, a) in &q {
            let wgt = rho(*x) * a / (x - z).norm().max(1e-9);
            num += x * wgt;
            den += wgt;
        }
        z = num / den;
    }
    assert!(
        z.x > 0.0,
        "turns about a point towards the heavier side: {z:?}"
    );
    let limit = p.mu * G * weighted(z);
    let dt = p.dt_s;
    let mut pl = plant_at(&p, &shape, Pose2::identity());
    let n = (10.0 / dt) as usize;
    let mut ratio = f64::INFINITY;
    for k in 0..n {
        let r = 0.9 + 0.2 * k as f64 / n as f64;
        pl.set_object_load(ExternalLoad {
            torque_nm: r * limit,
            ..ExternalLoad::default()
        });
        pl.step();
        let o = pl.object();
        if o.pose.position().norm() > 1e-5 || o.pose.theta.abs() > 1e-5 {
            ratio = r;
            break;
        }
    }
    assert!(
        (ratio - 1.0).abs() < 0.02,
        "breakaway at {ratio} of the limit"
    );
}

#[test]
fn neither_an_offset_nor_patches_ever_add_energy() {
    let (l_shape, _) = outline(&PaperObject::L.layout()).unwrap().centered();
    let cases = [
        SimParams {
            center_of_mass_m: [0.03, -0.02],
            ..params()
        },
        SimParams {
            floor_zones: vec![
                patch(-0.1, 0.4, -0.3, 0.2, 0.6),
                patch(0.2, 0.9, -0.5, 0.1, 0.05),
            ],
            ..params()
        },
    ];
    for p in cases {
        let mut pl = plant_at(&p, &l_shape, Pose2::identity());
        pl.set_object_velocity(Vec2::new(0.6, -0.3), 2.5);
        let mut e = pl.kinetic_energy();
        for _ in 0..3000 {
            pl.step();
            let e2 = pl.kinetic_energy();
            assert!(
                e2 <= e * (1.0 + 1e-12) + 1e-15,
                "energy rose from {e} to {e2}"
            );
            e = e2;
        }
        assert!(e < 1e-20, "stops: {e}");
    }
}

#[test]
fn a_mass_centre_the_floor_cannot_carry_and_a_bad_patch_are_refused() {
    let shape = Polygon::rectangle(0.56, 0.32).unwrap();
    for c in [[0.3, 0.0], [0.28, 0.0], [0.0, 0.12], [0.0, -0.1]] {
        let (p, _) = offset_rect(Vec2::new(c[0], c[1]), 0.04);
        match Plant::new(&p, &shape, Pose2::identity(), &[]) {
            Err(SimError::CenterOfMass { reason, .. }) => {
                assert!(
                    reason.contains("inside") || reason.contains("negative"),
                    "{reason}"
                )
            }
            other => panic!("{c:?}: {other:?}"),
        }
    }
    let p = SimParams {
        floor_zones: vec![FloorZone {
            vertices: vec![[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]],
            friction: 0.3,
        }],
        ..params()
    };
    assert!(matches!(
        Plant::new(&p, &shape, Pose2::identity(), &[]),
        Err(SimError::InvalidZone { index: 0, .. })
    ));
}
