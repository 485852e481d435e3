//! All simulator parameters (the scenario's `[sim]` section) in one serde-loadable struct, with the
//! defaults of docs/architecture.md §6. Apart from the `sim` crate so that reading a scenario does not link the simulator.

#![warn(missing_docs)]

pub mod faults;
pub mod floor;

pub use floor::{FloorZone, FloorZoneError};

use geometry::boxes::{BOX_LENGTH, BOX_MASS, BOX_WIDTH};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Why a [`SimParams`] value (or a plant built from it) is not acceptable.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SimError {
    /// A parameter is out of its admissible range (or not finite).
    #[error("simulator parameter `{name}` = {value} is invalid: {reason}")]
    InvalidParam {
        /// Field name in [`SimParams`].
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// What the value must satisfy.
        reason: &'static str,
    },
    /// The support grid over the object's footprint came out empty (spacing far too coarse).
    #[error(
        "the support grid has no point inside the object (grid spacing {spacing} m too coarse?)"
    )]
    EmptySupportGrid {
        /// The grid spacing used, m.
        spacing: f64,
    },
    /// A robot index does not exist.
    #[error("robot index {index} out of range (the world has {count} robots)")]
    NoSuchRobot {
        /// The index asked for.
        index: usize,
        /// Number of robots.
        count: usize,
    },
    /// A scheduled sensor fault cannot be injected.
    #[error("{fault}: {reason}")]
    InvalidFault {
        /// Which kind of fault.
        fault: &'static str,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// A floor patch is not acceptable.
    #[error("floor zone {index}: {source}")]
    InvalidZone {
        /// Index in [`SimParams::floor_zones`].
        index: usize,
        /// What is wrong with it.
        source: FloorZoneError,
    },
    /// The centre of mass cannot be carried by the footprint: it lies outside it, or the linear
    /// pressure whose resultant passes through it would be negative somewhere (docs/sim.md).
    #[error("centre of mass ({x}, {y}) m from the footprint's centroid: {reason}")]
    CenterOfMass {
        /// Offset along the object frame's x, m.
        x: f64,
        /// Offset along y, m.
        y: f64,
        /// Why it cannot be carried.
        reason: String,
    },
    /// An initial pose is not finite.
    #[error("initial pose of {what} is not finite")]
    NonFinitePose {
        /// Which body ("object" or "robot N").
        what: String,
    },
}

impl SimParams {
    /// The support grid's spacing for a footprint of `area` m²: `grid_spacing_m`, or coarser
    /// where that would give more than `max_support_points` points, m.
    pub fn support_spacing(&self, area: f64) -> f64 {
        let coarsest = (area / self.max_support_points.max(1) as f64).sqrt();
        if coarsest.is_finite() {
            self.grid_spacing_m.max(coarsest)
        } else {
            self.grid_spacing_m
        }
    }
}

/// Simulator parameters. Every field has the design's default, so a scenario file may give only
/// the ones it changes (`#[serde(default)]`); unknown keys are rejected.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimParams {
    /// Plant integration step, s (1 ms: the plant runs at 1 kHz).
    pub dt_s: f64,
    /// Gravitational acceleration, m/s².
    pub gravity_m_s2: f64,
    /// Coulomb friction coefficient object–floor (static = kinetic), dimensionless (wood on floor
    /// 0.25–0.45).
    pub mu: f64,
    /// Areal density of the object, kg/m² (default: one 120 g box per 280 × 160 mm).
    pub areal_density_kg_m2: f64,
    /// Spacing of the support-point grid over the object's footprint, m (the finest; see
    /// `max_support_points`).
    pub grid_spacing_m: f64,
    /// Most support points an object gets: a footprint whose grid at `grid_spacing_m` would have
    /// more gets a coarser one, `√(area / max_support_points)`, so that a large object has the
    /// relative resolution of a small one rather than a cost that grows with its area.
    pub max_support_points: usize,
    /// Maximum projected Gauss–Seidel sweeps per step.
    pub pgs_iterations: usize,
    /// PGS stops early when no constraint changes a velocity by more than this in a sweep, m/s.
    pub pgs_tolerance_m_s: f64,
    /// While the object clearly slides, PGS also stops when one more sweep would change the net
    /// friction wrench by less than this fraction of `μ m g` (dimensionless).
    pub pgs_sliding_rel_tol: f64,
    /// Speed of the fastest support point above which the object counts as clearly sliding, m/s.
    pub pgs_sliding_speed_m_s: f64,
    /// Penetration tolerated before position correction starts (robot discs), m.
    pub contact_slop_m: f64,
    /// Fraction of the penetration beyond the slop removed per step (Baumgarte factor), 0–1.
    pub contact_baumgarte: f64,
    /// Largest separation speed the position correction may impose, m/s.
    pub contact_max_correction_m_s: f64,

    /// Robot disc radius, m.
    pub robot_radius_m: f64,
    /// Robot mass, kg.
    pub robot_mass_kg: f64,
    /// Robot moment of inertia about its centre, kg·m².
    pub robot_inertia_kg_m2: f64,
    /// Mecanum wheel radius, m.
    pub wheel_radius_m: f64,
    /// Half wheel-base (centre to axle, along x), m.
    pub half_wheelbase_m: f64,
    /// Half track (centre to wheel, along y), m.
    pub half_track_m: f64,
    /// Time constant of each wheel's velocity loop (first-order lag), s.
    pub wheel_lag_s: f64,
    /// Wheel-speed saturation, rad/s (commands are clamped to ±this).
    pub wheel_speed_max_rad_s: f64,
    /// Traction limit: largest total drive force the wheels transmit before slipping, N.
    pub traction_force_max_n: f64,
    /// Traction limit on the drive torque about the robot centre, N·m.
    pub traction_torque_max_nm: f64,

    /// Protrusion of the sensor tip beyond the robot disc along the robot's x-axis, m.
    pub sensor_length_m: f64,
    /// Stiffness of the sensor unit (leaf spring + foam), N/m.
    pub sensor_stiffness_n_m: f64,
    /// Damping of the sensor unit, N·s/m.
    pub sensor_damping_n_s_m: f64,
    /// Static offset of the load-cell reading (uncalibrated cell), N.
    pub sensor_offset_n: f64,
    /// Standard deviation of the load-cell noise, N.
    pub sensor_noise_std_n: f64,
    /// Load-cell sampling rate, Hz.
    pub sensor_rate_hz: f64,

    /// Tracking frame rate, Hz.
    pub tracking_rate_hz: f64,
    /// Standard deviation of tracked positions, m.
    pub tracking_pos_noise_m: f64,
    /// Standard deviation of tracked orientations, rad.
    pub tracking_angle_noise_rad: f64,
    /// Smallest tracking latency (capture to delivery), s.
    pub tracking_latency_min_s: f64,
    /// Largest tracking latency, s (each frame draws uniformly from [min, max]).
    pub tracking_latency_max_s: f64,
    /// Probability that one body is missing from one frame, 0–1.
    pub tracking_dropout_prob: f64,

    /// Patches of the floor with their own friction coefficient, lab frame; where they overlap
    /// the later one lies on top. Elsewhere the floor has `mu`. Taken from the scenario's
    /// `[[floor.zones]]` (not settable in `[sim]`).
    #[serde(skip)]
    pub floor_zones: Vec<FloorZone>,
    /// Offset of the object's centre of mass from its footprint's centroid, object frame, m.
    /// Taken from the scenario's `[object] center_of_mass` (not settable in `[sim]`).
    #[serde(skip)]
    pub center_of_mass_m: [f64; 2],
}

impl Default for SimParams {
    fn default() -> Self {
        Self {
            dt_s: 1e-3,
            gravity_m_s2: 9.81,
            mu: 0.3,
            areal_density_kg_m2: BOX_MASS / (BOX_LENGTH * BOX_WIDTH),
            grid_spacing_m: 0.04,
            max_support_points: 512,
            pgs_iterations: 12,
            pgs_tolerance_m_s: 1e-7,
            pgs_sliding_rel_tol: 1e-3,
            pgs_sliding_speed_m_s: 1e-4,
            contact_slop_m: 1e-4,
            contact_baumgarte: 0.2,
            contact_max_correction_m_s: 0.1,
            robot_radius_m: 0.135,
            robot_mass_kg: 2.0,
            robot_inertia_kg_m2: 0.5 * 2.0 * 0.135 * 0.135,
            wheel_radius_m: 0.03,
            half_wheelbase_m: 0.07,
            half_track_m: 0.09,
            wheel_lag_s: 0.05,
            wheel_speed_max_rad_s: 20.0,
            traction_force_max_n: 6.0,
            traction_torque_max_nm: 6.0 * 0.114,
            sensor_length_m: 0.03,
            sensor_stiffness_n_m: 1000.0,
            sensor_damping_n_s_m: 20.0,
            sensor_offset_n: -0.05,
            sensor_noise_std_n: 0.02,
            sensor_rate_hz: 100.0,
            tracking_rate_hz: 50.0,
            tracking_pos_noise_m: 5e-4,
            tracking_angle_noise_rad: 0.1_f64.to_radians(),
            tracking_latency_min_s: 0.010,
            tracking_latency_max_s: 0.020,
            tracking_dropout_prob: 0.01,
            floor_zones: Vec::new(),
            center_of_mass_m: [0.0, 0.0],
        }
    }
}

fn check(name: &'static str, value: f64, ok: bool, reason: &'static str) -> Result<(), SimError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(SimError::InvalidParam {
            name,
            value,
            reason,
        })
    }
}

impl SimParams {
    /// Checks every field against its admissible range.
    pub fn validate(&self) -> Result<(), SimError> {
        let pos = "must be > 0";
        let nonneg = "must be ≥ 0";
        check(
            "dt_s",
            self.dt_s,
            self.dt_s > 0.0 && self.dt_s <= 0.01,
            "must be in (0, 0.01]",
        )?;
        check(
            "gravity_m_s2",
            self.gravity_m_s2,
            self.gravity_m_s2 > 0.0,
            pos,
        )?;
        check("mu", self.mu, self.mu >= 0.0, nonneg)?;
        check(
            "areal_density_kg_m2",
            self.areal_density_kg_m2,
            self.areal_density_kg_m2 > 0.0,
            pos,
        )?;
        check(
            "grid_spacing_m",
            self.grid_spacing_m,
            self.grid_spacing_m >= 1e-3,
            "must be ≥ 1 mm",
        )?;
        check(
            "max_support_points",
            self.max_support_points as f64,
            self.max_support_points >= 16,
            "must be ≥ 16",
        )?;
        let it = self.pgs_iterations as f64;
        check(
            "pgs_iterations",
            it,
            self.pgs_iterations >= 1,
            "must be ≥ 1",
        )?;
        check(
            "pgs_tolerance_m_s",
            self.pgs_tolerance_m_s,
            self.pgs_tolerance_m_s >= 0.0,
            nonneg,
        )?;
        check(
            "contact_slop_m",
            self.contact_slop_m,
            self.contact_slop_m >= 0.0,
            nonneg,
        )?;
        let r = self.pgs_sliding_rel_tol;
        check("pgs_sliding_rel_tol", r, r >= 0.0, nonneg)?;
        let v = self.pgs_sliding_speed_m_s;
        check("pgs_sliding_speed_m_s", v, v >= 0.0, nonneg)?;
        let b = self.contact_baumgarte;
        check(
            "contact_baumgarte",
            b,
            (0.0..=1.0).contains(&b),
            "must be in [0, 1]",
        )?;
        let v = self.contact_max_correction_m_s;
        check("contact_max_correction_m_s", v, v > 0.0, pos)?;
        check(
            "robot_radius_m",
            self.robot_radius_m,
            self.robot_radius_m > 0.0,
            pos,
        )?;
        check(
            "robot_mass_kg",
            self.robot_mass_kg,
            self.robot_mass_kg > 0.0,
            pos,
        )?;
        check(
            "robot_inertia_kg_m2",
            self.robot_inertia_kg_m2,
            self.robot_inertia_kg_m2 > 0.0,
            pos,
        )?;
        check(
            "wheel_radius_m",
            self.wheel_radius_m,
            self.wheel_radius_m > 0.0,
            pos,
        )?;
        check(
            "half_wheelbase_m",
            self.half_wheelbase_m,
            self.half_wheelbase_m > 0.0,
            pos,
        )?;
        check(
            "half_track_m",
            self.half_track_m,
            self.half_track_m > 0.0,
            pos,
        )?;
        check(
            "wheel_lag_s",
            self.wheel_lag_s,
            self.wheel_lag_s >= 0.0,
            nonneg,
        )?;
        let w = self.wheel_speed_max_rad_s;
        check("wheel_speed_max_rad_s", w, w > 0.0, pos)?;
        let f = self.traction_force_max_n;
        check("traction_force_max_n", f, f > 0.0, pos)?;
        let t = self.traction_torque_max_nm;
        check("traction_torque_max_nm", t, t > 0.0, pos)?;
        check(
            "sensor_length_m",
            self.sensor_length_m,
            self.sensor_length_m > 0.0,
            pos,
        )?;
        let k = self.sensor_stiffness_n_m;
        check("sensor_stiffness_n_m", k, k > 0.0, pos)?;
        let c = self.sensor_damping_n_s_m;
        check("sensor_damping_n_s_m", c, c >= 0.0, nonneg)?;
        check(
            "sensor_offset_n",
            self.sensor_offset_n,
            true,
            "must be finite",
        )?;
        let s = self.sensor_noise_std_n;
        check("sensor_noise_std_n", s, s >= 0.0, nonneg)?;
        let r = self.sensor_rate_hz;
        check(
            "sensor_rate_hz",
            r,
            r > 0.0 && 1.0 / r >= self.dt_s * 0.999,
            "must be > 0 and ≤ 1/dt_s",
        )?;
        let r = self.tracking_rate_hz;
        check(
            "tracking_rate_hz",
            r,
            r > 0.0 && 1.0 / r >= self.dt_s * 0.999,
            "must be > 0 and ≤ 1/dt_s",
        )?;
        let s = self.tracking_pos_noise_m;
        check("tracking_pos_noise_m", s, s >= 0.0, nonneg)?;
        let s = self.tracking_angle_noise_rad;
        check("tracking_angle_noise_rad", s, s >= 0.0, nonneg)?;
        let lo = self.tracking_latency_min_s;
        check("tracking_latency_min_s", lo, lo >= 0.0, nonneg)?;
        let hi = self.tracking_latency_max_s;
        check(
            "tracking_latency_max_s",
            hi,
            hi >= lo && hi <= 1.0,
            "must be in [latency_min, 1 s]",
        )?;
        let p = self.tracking_dropout_prob;
        check(
            "tracking_dropout_prob",
            p,
            (0.0..=1.0).contains(&p),
            "must be in [0, 1]",
        )?;
        for (index, zone) in self.floor_zones.iter().enumerate() {
            zone.validate()
                .map_err(|source| SimError::InvalidZone { index, source })?;
        }
        let [x, y] = self.center_of_mass_m;
        if !(x.is_finite() && y.is_finite()) {
            return Err(SimError::CenterOfMass {
                x,
                y,
                reason: "must be finite".into(),
            });
        }
        Ok(())
    }

    /// Whether the floor has the one coefficient `mu` everywhere and the object's mass is spread
    /// evenly: the plant then runs exactly as it did before patches and offsets existed.
    pub fn uniform_object_and_floor(&self) -> bool {
        self.floor_zones.is_empty() && self.center_of_mass_m == [0.0, 0.0]
    }

    /// The same parameters with every noise, offset, latency and dropout switched off, for tests
    /// that compare against closed forms.
    pub fn noiseless(&self) -> Self {
        Self {
            sensor_offset_n: 0.0,
            sensor_noise_std_n: 0.0,
            tracking_pos_noise_m: 0.0,
            tracking_angle_noise_rad: 0.0,
            tracking_latency_min_s: 0.0,
            tracking_latency_max_s: 0.0,
            tracking_dropout_prob: 0.0,
            ..self.clone()
        }
    }

    /// Distance from robot centre to sensor tip, m.
    pub fn sensor_reach_m(&self) -> f64 {
        self.robot_radius_m + self.sensor_length_m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Up to `max_support_points` cells of `grid_spacing_m` the grid is the one asked for;
    /// beyond, the spacing gives `max_support_points` cells of the area.
    #[test]
    fn the_support_grid_coarsens_only_past_its_point_budget() {
        let p = SimParams::default();
        let budget = p.max_support_points as f64 * p.grid_spacing_m * p.grid_spacing_m;
        for area in [0.0, 0.05, 0.2240, 0.7168, budget] {
            assert_eq!(p.support_spacing(area), p.grid_spacing_m, "{area} m²");
        }
        for area in [2.1504, 6.4512, 100.0] {
            let h = p.support_spacing(area);
            assert!(h > p.grid_spacing_m);
            assert!(
                ((area / (h * h)) - p.max_support_points as f64).abs() < 1e-6,
                "{area} m²"
            );
        }
        assert_eq!(p.support_spacing(f64::NAN), p.grid_spacing_m);
    }

    #[test]
    fn defaults_are_valid_and_match_the_design() {
        let p = SimParams::default();
        p.validate().unwrap();
        assert_eq!(p.mu, 0.3);
        assert!((p.areal_density_kg_m2 * 0.28 * 0.16 - 0.12).abs() < 1e-12);
    }

    #[test]
    fn partial_toml_loads_and_unknown_keys_are_rejected() {
        let p: SimParams = toml::from_str("mu = 0.4\ndt_s = 0.0005").unwrap();
        assert_eq!(p.mu, 0.4);
        assert_eq!(p.dt_s, 0.0005);
        assert_eq!(p.robot_radius_m, 0.135);
        assert!(toml::from_str::<SimParams>("friction = 0.4").is_err());
        // Patches and the centre of mass come from `[floor]` and `[object]` only.
        assert!(toml::from_str::<SimParams>("center_of_mass_m = [0.01, 0.0]").is_err());
        assert!(toml::from_str::<SimParams>("floor_zones = []").is_err());
    }

    #[test]
    fn bad_zones_and_offsets_are_refused() {
        let zone = |mu: f64| FloorZone {
            vertices: vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]],
            friction: mu,
        };
        let p = SimParams {
            floor_zones: vec![zone(0.5), zone(-1.0)],
            ..SimParams::default()
        };
        assert!(matches!(
            p.validate(),
            Err(SimError::InvalidZone { index: 1, .. })
        ));
        let p = SimParams {
            center_of_mass_m: [f64::NAN, 0.0],
            ..SimParams::default()
        };
        assert!(matches!(p.validate(), Err(SimError::CenterOfMass { .. })));
        assert!(SimParams::default().uniform_object_and_floor());
        let p = SimParams {
            floor_zones: vec![zone(0.5)],
            ..SimParams::default()
        };
        p.validate().unwrap();
        assert!(!p.uniform_object_and_floor());
    }

    #[test]
    fn bad_values_name_the_field() {
        let p = SimParams {
            mu: -0.1,
            ..SimParams::default()
        };
        let e = p.validate().unwrap_err();
        assert!(
            matches!(e, SimError::InvalidParam { name: "mu", .. }),
            "{e}"
        );
        let p = SimParams {
            tracking_latency_max_s: 0.001,
            ..SimParams::default()
        };
        assert!(matches!(
            p.validate(),
            Err(SimError::InvalidParam {
                name: "tracking_latency_max_s",
                ..
            })
        ));
    }
}
