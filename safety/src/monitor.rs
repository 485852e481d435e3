//! The safety monitor: watchdog over ages and loop timing, limits, the admissible workspace, all
//! feeding one [`StandstillLatch`].
//!
//! Called once per control tick with a [`SafetyInputs`] snapshot. Every watch can be switched off
//! per call (`Stamp::Off`, `None`), because what must be watched depends on the robot's mode:
//! wrench freshness and path error matter only while pushing, the load cell only once tared.
//! Checks run in a fixed order (load cell, tracking, loop timing, wrench, force, workspace, path
//! error) and the first violation is latched.

use crate::config::{SafetyConfig, SafetyConfigError};
use crate::latch::StandstillLatch;
use crate::reason::{Body, ExternalSource, LoadCellFaultKind, StandstillEvent, StandstillReason};
use crate::workspace::Workspace;
use geometry::Vec2;
use hal::Time;
use std::time::Duration;

/// The stamp of something that must stay fresh.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Stamp {
    /// Not watched now.
    #[default]
    Off,
    /// Watched, but never received: as stale as it gets.
    Never,
    /// Watched; the stamp of the newest one.
    At(Time),
}

impl Stamp {
    /// `Stamp::At` from an option (None = never received).
    pub fn watched(t: Option<Time>) -> Self {
        t.map_or(Stamp::Never, Stamp::At)
    }

    /// Age at `now`, s; `None` when off, infinite when never received.
    pub fn age_s(&self, now: Time) -> Option<f64> {
        match self {
            Stamp::Off => None,
            Stamp::Never => Some(f64::INFINITY),
            Stamp::At(t) => Some(now.saturating_since(*t).as_secs_f64()),
        }
    }
}

/// Timing of the real-time loop, as the executor reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LoopTiming {
    /// Late runs in a row up to now (0 after an on-time run).
    pub consecutive_overruns: u32,
    /// Late runs since start.
    pub total_overruns: u64,
    /// How late the latest run started after its deadline.
    pub last_lateness: Duration,
}

/// Health of the load cell, as estimation reports it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LoadCellHealth {
    /// Stamp of the newest usable sample.
    pub last_usable: Stamp,
    /// Unusable samples in a row.
    pub consecutive_rejections: u32,
    /// The latest HAL read failed.
    pub read_error: bool,
    /// How long the raw reading has repeated exactly (over samples with advancing stamps).
    pub unchanged_for: Duration,
}

/// One tick's snapshot of everything safety watches. `Default` watches nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct SafetyInputs<'a> {
    /// Current time.
    pub now: Time,
    /// Measurement stamp of the robot's newest tracked pose.
    pub robot_tracking: Stamp,
    /// Measurement stamp of the object's newest tracked pose.
    pub object_tracking: Stamp,
    /// Receive stamp of the newest wrench / force command from the logic.
    pub wrench: Stamp,
    /// Loop timing; `None` = not watched.
    pub loop_timing: Option<LoopTiming>,
    /// Load-cell health; `None` = not watched.
    pub load_cell: Option<LoadCellHealth>,
    /// Measured (tared) contact force, N; `None` = not watched.
    pub force_n: Option<f64>,
    /// Robot centre in the world frame, m; checked as a disc of `robot_radius_m`.
    pub robot_position: Option<Vec2>,
    /// Object points in the world frame (centre of mass, or its vertices), m.
    pub object_points: &'a [Vec2],
    /// Distance of the object's centre of mass to its path, m; `None` = not watched.
    pub path_error_m: Option<f64>,
}

impl SafetyInputs<'_> {
    /// A snapshot at `now` watching nothing yet.
    pub fn at(now: Time) -> Self {
        Self {
            now,
            ..Default::default()
        }
    }
}

/// `x > limit`, with NaN counting as exceeding (an unknown value is not a safe value).
fn exceeds(x: f64, limit: f64) -> bool {
    !matches!(
        x.partial_cmp(&limit),
        Some(std::cmp::Ordering::Less | std::cmp::Ordering::Equal)
    )
}

/// Watchdog, limits and the standstill latch for one robot. Allocation-free.
#[derive(Debug, Clone)]
pub struct SafetyMonitor {
    cfg: SafetyConfig,
    workspace: Workspace,
    latch: StandstillLatch,
}

impl SafetyMonitor {
    /// A monitor with an untripped latch. Errors when the config is invalid.
    pub fn new(cfg: SafetyConfig) -> Result<Self, SafetyConfigError> {
        cfg.validate()?;
        Ok(Self {
            workspace: Workspace::from_config(&cfg.workspace),
            cfg,
            latch: StandstillLatch::new(),
        })
    }

    /// The limits.
    pub fn config(&self) -> &SafetyConfig {
        &self.cfg
    }

    /// The admissible workspace (margin applied).
    pub fn workspace(&self) -> &Workspace {
        &self.workspace
    }

    /// The first violated limit in `inp`, without touching the latch.
    pub fn first_violation(&self, inp: &SafetyInputs<'_>) -> Option<StandstillReason> {
        let c = &self.cfg;
        let now = inp.now;
        if let Some(lc) = &inp.load_cell {
            if lc.read_error {
                return Some(StandstillReason::LoadCellFault {
                    kind: LoadCellFaultKind::ReadError,
                });
            }
            if lc.consecutive_rejections >= c.load_cell_max_rejections {
                return Some(StandstillReason::LoadCellFault {
                    kind: LoadCellFaultKind::Rejections {
                        consecutive: lc.consecutive_rejections,
                    },
                });
            }
            if lc
                .last_usable
                .age_s(now)
                .is_some_and(|a| a > c.load_cell_max_age_s)
            {
                return Some(StandstillReason::LoadCellFault {
                    kind: LoadCellFaultKind::Stale,
                });
            }
            if c.load_cell_stuck_after_s
                .is_some_and(|limit| lc.unchanged_for.as_secs_f64() >= limit)
            {
                return Some(StandstillReason::LoadCellFault {
                    kind: LoadCellFaultKind::Stuck {
                        unchanged_for: lc.unchanged_for,
                    },
                });
            }
        }
        for (body, stamp) in [
            (Body::Robot, inp.robot_tracking),
            (Body::Object, inp.object_tracking),
        ] {
            if let Some(age_s) = stamp.age_s(now).filter(|a| *a > c.tracking_max_age_s) {
                return Some(StandstillReason::TrackingStale { body, age_s });
            }
        }
        if let Some(t) = &inp.loop_timing {
            let lateness_s = t.last_lateness.as_secs_f64();
            if t.consecutive_overruns >= c.max_consecutive_overruns || lateness_s > c.max_lateness_s
            {
                return Some(StandstillReason::Overrun {
                    consecutive: t.consecutive_overruns,
                    lateness_s,
                });
            }
        }
        if let Some(age_s) = inp.wrench.age_s(now).filter(|a| *a > c.wrench_max_age_s) {
            return Some(StandstillReason::WrenchStale { age_s });
        }
        if let Some(force_n) = inp.force_n.filter(|f| exceeds(f.abs(), c.force_limit_n)) {
            return Some(StandstillReason::ForceLimit {
                force_n,
                limit_n: c.force_limit_n,
            });
        }
        if let Some(p) = inp
            .robot_position
            .filter(|p| !self.workspace.contains_disc(*p, c.robot_radius_m))
        {
            return Some(StandstillReason::Workspace {
                body: Body::Robot,
                x: p.x,
                y: p.y,
            });
        }
        if let Some(p) = self.workspace.first_outside(inp.object_points) {
            return Some(StandstillReason::Workspace {
                body: Body::Object,
                x: p.x,
                y: p.y,
            });
        }
        if let Some(error_m) = inp
            .path_error_m
            .filter(|e| exceeds(*e, c.path_error_limit_m))
        {
            return Some(StandstillReason::PathError {
                error_m,
                limit_m: c.path_error_limit_m,
            });
        }
        None
    }

    /// Checks `inp`, trips the latch on the first violation, and returns the latched event (new
    /// or earlier), `None` when the robot may move.
    pub fn check(&mut self, inp: &SafetyInputs<'_>) -> Option<StandstillEvent> {
        if let Some(r) = self.first_violation(inp) {
            self.latch.trip(r, inp.now);
        }
        self.latch.event()
    }

    /// Trips the latch from outside (operator, peer, logic …). Returns `true` if newly latched.
    pub fn request(&mut self, source: ExternalSource, at: Time) -> bool {
        self.latch.trip(StandstillReason::External(source), at)
    }

    /// Trips the latch with any reason. Returns `true` if newly latched.
    pub fn trip(&mut self, reason: StandstillReason, at: Time) -> bool {
        self.latch.trip(reason, at)
    }

    /// True while latched.
    pub fn is_latched(&self) -> bool {
        self.latch.is_latched()
    }

    /// The latched event.
    pub fn event(&self) -> Option<StandstillEvent> {
        self.latch.event()
    }

    /// Clears the latch (explicitly, e.g. on an operator's command); returns what was latched.
    pub fn clear(&mut self) -> Option<StandstillEvent> {
        self.latch.clear()
    }

    /// Clears the latch only if `inp` violates nothing; returns the violation that prevents it.
    pub fn try_clear(
        &mut self,
        inp: &SafetyInputs<'_>,
    ) -> Result<Option<StandstillEvent>, StandstillReason> {
        match self.first_violation(inp) {
            Some(r) => Err(r),
            None => Ok(self.latch.clear()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn monitor() -> SafetyMonitor {
        // The tests' times are in tenths of a second: a 0.1 s tracking limit.
        SafetyMonitor::new(SafetyConfig {
            tracking_max_age_s: 0.1,
            ..SafetyConfig::default()
        })
        .unwrap()
    }

    fn ms(x: u64) -> Time {
        Time::from_millis(x)
    }

    /// Everything watched and healthy at t = 1 s.
    fn healthy(objs: &[Vec2]) -> SafetyInputs<'_> {
        SafetyInputs {
            now: ms(1000),
            robot_tracking: Stamp::At(ms(980)),
            object_tracking: Stamp::At(ms(980)),
            wrench: Stamp::At(ms(900)),
            loop_timing: Some(LoopTiming::default()),
            load_cell: Some(LoadCellHealth {
                last_usable: Stamp::At(ms(1000)),
                ..Default::default()
            }),
            force_n: Some(3.0),
            robot_position: Some(Vec2::new(1.0, 1.0)),
            object_points: objs,
            path_error_m: Some(0.02),
        }
    }

    type Expect = fn(&StandstillReason) -> bool;

    const OBJ: [Vec2; 1] = [Vec2::new(1.5, 1.5)];

    #[test]
    fn healthy_inputs_do_not_trip() {
        let mut m = monitor();
        assert_eq!(m.check(&healthy(&OBJ)), None);
        assert_eq!(m.check(&SafetyInputs::at(ms(5))), None);
    }

    #[test]
    fn each_watch_trips_with_its_reason() {
        let base = healthy(&OBJ);
        let far = [Vec2::new(3.99, 1.5)];
        let cases: Vec<(SafetyInputs<'_>, Expect)> = vec![
            (
                SafetyInputs {
                    robot_tracking: Stamp::At(ms(899)),
                    ..base
                },
                |r| matches!(r, StandstillReason::TrackingStale { body: Body::Robot, age_s } if (*age_s - 0.101).abs() < 1e-9),
            ),
            (
                SafetyInputs {
                    object_tracking: Stamp::Never,
                    ..base
                },
                |r| matches!(r, StandstillReason::TrackingStale { body: Body::Object, age_s } if age_s.is_infinite()),
            ),
            (
                SafetyInputs {
                    wrench: Stamp::At(ms(400)),
                    ..base
                },
                |r| matches!(r, StandstillReason::WrenchStale { .. }),
            ),
            (
                SafetyInputs {
                    loop_timing: Some(LoopTiming {
                        consecutive_overruns: 3,
                        ..Default::default()
                    }),
                    ..base
                },
                |r| matches!(r, StandstillReason::Overrun { consecutive: 3, .. }),
            ),
            (
                SafetyInputs {
                    loop_timing: Some(LoopTiming {
                        last_lateness: Duration::from_millis(60),
                        ..Default::default()
                    }),
                    ..base
                },
                |r| matches!(r, StandstillReason::Overrun { consecutive: 0, .. }),
            ),
            (
                SafetyInputs {
                    load_cell: Some(LoadCellHealth {
                        read_error: true,
                        ..Default::default()
                    }),
                    ..base
                },
                |r| {
                    matches!(
                        r,
                        StandstillReason::LoadCellFault {
                            kind: LoadCellFaultKind::ReadError
                        }
                    )
                },
            ),
            (
                SafetyInputs {
                    load_cell: Some(LoadCellHealth {
                        last_usable: Stamp::At(ms(1000)),
                        consecutive_rejections: 5,
                        ..Default::default()
                    }),
                    ..base
                },
                |r| {
                    matches!(
                        r,
                        StandstillReason::LoadCellFault {
                            kind: LoadCellFaultKind::Rejections { consecutive: 5 }
                        }
                    )
                },
            ),
            (
                SafetyInputs {
                    load_cell: Some(LoadCellHealth {
                        last_usable: Stamp::At(ms(900)),
                        ..Default::default()
                    }),
                    ..base
                },
                |r| {
                    matches!(
                        r,
                        StandstillReason::LoadCellFault {
                            kind: LoadCellFaultKind::Stale
                        }
                    )
                },
            ),
            (
                SafetyInputs {
                    force_n: Some(8.5),
                    ..base
                },
                |r| matches!(r, StandstillReason::ForceLimit { .. }),
            ),
            (
                SafetyInputs {
                    force_n: Some(f64::NAN),
                    ..base
                },
                |r| matches!(r, StandstillReason::ForceLimit { .. }),
            ),
            (
                SafetyInputs {
                    robot_position: Some(Vec2::new(0.1, 1.0)),
                    ..base
                },
                |r| {
                    matches!(
                        r,
                        StandstillReason::Workspace {
                            body: Body::Robot,
                            ..
                        }
                    )
                },
            ),
            (
                SafetyInputs {
                    object_points: &far,
                    ..base
                },
                |r| {
                    matches!(
                        r,
                        StandstillReason::Workspace {
                            body: Body::Object,
                            ..
                        }
                    )
                },
            ),
            (
                SafetyInputs {
                    path_error_m: Some(0.2),
                    ..base
                },
                |r| matches!(r, StandstillReason::PathError { .. }),
            ),
            (
                SafetyInputs {
                    path_error_m: Some(f64::NAN),
                    ..base
                },
                |r| matches!(r, StandstillReason::PathError { .. }),
            ),
        ];
        for (k, (inp, ok)) in cases.iter().enumerate() {
            let mut m = monitor();
            let e = m
                .check(inp)
                .unwrap_or_else(|| panic!("case {k} did not trip"));
            assert!(ok(&e.reason), "case {k}: {:?}", e.reason);
            assert_eq!(e.at, ms(1000));
        }
    }

    #[test]
    fn a_load_cell_unchanged_for_the_threshold_is_stuck_and_just_below_is_not() {
        let limit = 0.5;
        let monitor = || {
            SafetyMonitor::new(SafetyConfig {
                load_cell_stuck_after_s: Some(limit),
                ..Default::default()
            })
            .unwrap()
        };
        let with = |unchanged_for: Duration| SafetyInputs {
            load_cell: Some(LoadCellHealth {
                last_usable: Stamp::At(ms(1000)),
                unchanged_for,
                ..Default::default()
            }),
            ..healthy(&OBJ)
        };
        let below = Duration::from_secs_f64(limit) - Duration::from_millis(1);
        assert_eq!(monitor().check(&with(below)), None);
        let at_limit = Duration::from_secs_f64(limit);
        assert_eq!(
            monitor().check(&with(at_limit)).map(|e| e.reason),
            Some(StandstillReason::LoadCellFault {
                kind: LoadCellFaultKind::Stuck {
                    unchanged_for: at_limit
                }
            })
        );
        // Not watched unless configured.
        assert_eq!(
            super::tests::monitor().check(&with(Duration::from_secs(60))),
            None
        );
    }

    #[test]
    fn latched_until_cleared_explicitly() {
        let mut m = monitor();
        let stale = SafetyInputs {
            robot_tracking: Stamp::At(ms(0)),
            ..healthy(&OBJ)
        };
        let e = m.check(&stale).unwrap();
        // Healthy again: still latched with the original reason.
        assert_eq!(m.check(&healthy(&OBJ)), Some(e));
        assert!(!m.request(ExternalSource::Operator, ms(1001)));
        assert_eq!(m.try_clear(&stale).unwrap_err(), e.reason);
        assert!(m.is_latched());
        assert_eq!(m.try_clear(&healthy(&OBJ)), Ok(Some(e)));
        assert_eq!(m.check(&healthy(&OBJ)), None);
        assert!(m.request(ExternalSource::Peer { robot: 3 }, ms(1002)));
        assert_eq!(
            m.event().unwrap().reason,
            StandstillReason::External(ExternalSource::Peer { robot: 3 })
        );
        assert!(m.clear().is_some() && !m.is_latched());
    }
}
