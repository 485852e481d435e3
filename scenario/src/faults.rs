//! `[[faults]]`: faults a scenario declares, validated like the rest of the file, and the
//! [`FaultPlan`] a runner applies — each part where the fault lives: sensor faults in the
//! simulator ([`sim_params::faults::SensorFaults`], for `sim::SimWorld::set_sensor_faults`),
//! partitions and loss bursts in the in-process network ([`comms::FaultSchedule`]), robot losses
//! at the nodes ([`RobotLoss`]). See docs/faults.md.

mod validate;

pub use validate::{RunLimit, validate_named};

use crate::error::ScenarioError;
use hal::Time;
use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::{Deserialize, Serialize, Serializer};
use std::collections::BTreeSet;
use std::time::Duration;

/// How long after every robot is in Push a robot lost "at push" is lost (as
/// `launch --kill-robot I@push`).
pub const PUSH_LOSS_DELAY: Duration = Duration::from_millis(200);

/// When a robot is lost, as a run applies it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LossTime {
    /// [`PUSH_LOSS_DELAY`] after every robot is in Push (`at = "push"`).
    Push,
    /// At this simulated time, s (`at = 12.5`).
    Seconds(f64),
}

/// When a robot is lost, as a scenario file says it: a [`LossTime`], or a time drawn from the
/// run's seed (`at = { between = [5.0, 100.0] }`), so that a batch over seeds loses the robot at
/// as many moments — in set-up, pushing, at a corner — as it has seeds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LossAt {
    /// [`PUSH_LOSS_DELAY`] after every robot is in Push (`at = "push"`).
    Push,
    /// At this simulated time, s (`at = 12.5`).
    Seconds(f64),
    /// At a time drawn uniformly from `[from, to]` s by the run's seed
    /// ([`LossAt::resolve`]).
    Between {
        /// Earliest, s.
        from: f64,
        /// Latest, s.
        to: f64,
    },
}

impl From<LossTime> for LossAt {
    fn from(t: LossTime) -> Self {
        match t {
            LossTime::Push => LossAt::Push,
            LossTime::Seconds(s) => LossAt::Seconds(s),
        }
    }
}

impl LossAt {
    /// The time the run applies for the scenario's `seed` and the entry's index `entry`: a
    /// drawn time is the same for the same seed and entry, and differs between entries.
    pub fn resolve(&self, seed: u64, entry: usize) -> LossTime {
        match *self {
            LossAt::Push => LossTime::Push,
            LossAt::Seconds(t) => LossTime::Seconds(t),
            LossAt::Between { from, to } => {
                use rand::{Rng, SeedableRng};
                // Mixed so that neighbouring seeds and entries draw unrelated times.
                let key = seed ^ (entry as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
                let mut rng = rand::rngs::StdRng::seed_from_u64(key);
                let u: f64 = rng.random();
                LossTime::Seconds(from + u * (to - from))
            }
        }
    }
}

impl Serialize for LossAt {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            LossAt::Push => s.serialize_str("push"),
            LossAt::Seconds(t) => s.serialize_f64(*t),
            LossAt::Between { from, to } => {
                use serde::ser::SerializeMap;
                let mut m = s.serialize_map(Some(1))?;
                m.serialize_entry("between", &[*from, *to])?;
                m.end()
            }
        }
    }
}

impl<'de> Deserialize<'de> for LossAt {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = LossAt;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(
                    "at = \"push\", a number of seconds or { between = [from, to] } (seconds)",
                )
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<LossAt, E> {
                match v {
                    "push" => Ok(LossAt::Push),
                    _ => Err(E::invalid_value(de::Unexpected::Str(v), &self)),
                }
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<LossAt, E> {
                Ok(LossAt::Seconds(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<LossAt, E> {
                Ok(LossAt::Seconds(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<LossAt, E> {
                Ok(LossAt::Seconds(v as f64))
            }
            fn visit_map<A: de::MapAccess<'de>>(self, mut map: A) -> Result<LossAt, A::Error> {
                let mut window: Option<Vec<f64>> = None;
                while let Some(key) = map.next_key::<String>()? {
                    if key != "between" {
                        return Err(de::Error::unknown_field(&key, &["between"]));
                    }
                    if window.is_some() {
                        return Err(de::Error::duplicate_field("between"));
                    }
                    window = Some(map.next_value()?);
                }
                match window.as_deref() {
                    Some(&[from, to]) => Ok(LossAt::Between { from, to }),
                    Some(w) => Err(de::Error::invalid_length(w.len(), &"two times: [from, to]")),
                    None => Err(de::Error::missing_field("between")),
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// Which tracked bodies a dropout removes.
#[derive(Debug, Clone, PartialEq)]
pub enum DropoutBodies {
    /// The object and every robot (`bodies = "all"`).
    All,
    /// The object only (`bodies = "object"`).
    Object,
    /// These robots, by index (`bodies = [0, 2]`).
    Robots(Vec<usize>),
}

impl Serialize for DropoutBodies {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            DropoutBodies::All => s.serialize_str("all"),
            DropoutBodies::Object => s.serialize_str("object"),
            DropoutBodies::Robots(list) => list.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for DropoutBodies {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = DropoutBodies;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("bodies = \"all\", \"object\" or a list of robot indices")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<DropoutBodies, E> {
                match v {
                    "all" => Ok(DropoutBodies::All),
                    "object" => Ok(DropoutBodies::Object),
                    _ => Err(E::invalid_value(de::Unexpected::Str(v), &self)),
                }
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<DropoutBodies, A::Error> {
                let mut list = Vec::new();
                while let Some(i) = seq.next_element::<usize>()? {
                    list.push(i);
                }
                Ok(DropoutBodies::Robots(list))
            }
        }
        d.deserialize_any(V)
    }
}

/// What a faulty load cell reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LoadCellMode {
    /// It repeats its last reading, without noise.
    Stuck,
    /// It reads NaN.
    Nan,
    /// It reads `offset` N more than it should.
    Offset,
}

/// One `[[faults]]` entry; `kind` names the variant in kebab case.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum FaultSpec {
    /// The whole robot (its controller and its organizer) stops for good.
    RobotLoss {
        /// Robot index.
        robot: usize,
        /// When.
        at: LossAt,
    },
    /// The tracking system loses bodies for a while.
    TrackingDropout {
        /// Start, s of simulated time.
        from: f64,
        /// Length, s.
        duration: f64,
        /// Which bodies.
        bodies: DropoutBodies,
    },
    /// A robot's load cell fails and stays failed.
    LoadCellFault {
        /// Robot index.
        robot: usize,
        /// Start, s.
        from: f64,
        /// What it reports.
        mode: LoadCellMode,
        /// Added force for `mode = "offset"` (only then), N.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        offset: Option<f64>,
    },
    /// The robots listed cannot hear the others (nor they them) for a while.
    NetworkPartition {
        /// Robot indices on one side; the other robots are on the other.
        robots: Vec<usize>,
        /// Start, s.
        from: f64,
        /// Length, s.
        duration: f64,
    },
    /// Message loss rises by `loss` (on top of `[network]`'s, capped at 1) for a while.
    LossBurst {
        /// Start, s.
        from: f64,
        /// Length, s.
        duration: f64,
        /// Added loss probability, in [0, 1].
        loss: f64,
    },
}

impl FaultSpec {
    /// When the fault starts, s of simulated time (`None`: a robot loss at push or at a time
    /// drawn from the run's seed, whose instant only the run knows).
    pub fn starts_at(&self) -> Option<f64> {
        match self {
            FaultSpec::RobotLoss { at, .. } => match at {
                LossAt::Push => None,
                LossAt::Seconds(t) => Some(*t),
                LossAt::Between { .. } => None,
            },
            FaultSpec::TrackingDropout { from, .. }
            | FaultSpec::LoadCellFault { from, .. }
            | FaultSpec::NetworkPartition { from, .. }
            | FaultSpec::LossBurst { from, .. } => Some(*from),
        }
    }

    /// The `kind` as written in the file.
    pub fn kind(&self) -> &'static str {
        match self {
            FaultSpec::RobotLoss { .. } => "robot-loss",
            FaultSpec::TrackingDropout { .. } => "tracking-dropout",
            FaultSpec::LoadCellFault { .. } => "load-cell-fault",
            FaultSpec::NetworkPartition { .. } => "network-partition",
            FaultSpec::LossBurst { .. } => "loss-burst",
        }
    }
}

impl std::fmt::Display for FaultSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let kind = self.kind();
        match self {
            FaultSpec::RobotLoss { robot, at } => match at {
                LossAt::Push => write!(f, "{kind}: robot {robot} at push"),
                LossAt::Seconds(t) => write!(f, "{kind}: robot {robot} at {t} s"),
                LossAt::Between { from, to } => write!(
                    f,
                    "{kind}: robot {robot} at a time drawn from [{from}, {to}] s by the seed"
                ),
            },
            FaultSpec::TrackingDropout {
                from,
                duration,
                bodies,
            } => {
                let which = match bodies {
                    DropoutBodies::All => "all bodies".to_string(),
                    DropoutBodies::Object => "the object".to_string(),
                    DropoutBodies::Robots(list) => format!("robots {list:?}"),
                };
                write!(f, "{kind}: {which} from {from} s for {duration} s")
            }
            FaultSpec::LoadCellFault {
                robot, from, mode, ..
            } => match (mode, self.offset()) {
                (LoadCellMode::Offset, Some(o)) => {
                    write!(f, "{kind}: robot {robot} reads {o} N more from {from} s")
                }
                _ => write!(f, "{kind}: robot {robot} {mode:?} from {from} s"),
            },
            FaultSpec::NetworkPartition {
                robots,
                from,
                duration,
            } => write!(
                f,
                "{kind}: robots {robots:?} cut off from the others from {from} s for {duration} s"
            ),
            FaultSpec::LossBurst {
                from,
                duration,
                loss,
            } => write!(f, "{kind}: loss +{loss} from {from} s for {duration} s"),
        }
    }
}

impl FaultSpec {
    fn offset(&self) -> Option<f64> {
        match self {
            FaultSpec::LoadCellFault { offset, .. } => *offset,
            _ => None,
        }
    }
}

/// Robot `robot` is lost (its controller and its organizer stop for good) at `at`: the node-level
/// part of a [`FaultPlan`], which the runner applies itself.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotLoss {
    /// Robot index.
    pub robot: usize,
    /// When.
    pub at: LossTime,
}

impl RobotLoss {
    /// Whether the robot is lost by `now`, given since when every robot has been in Push
    /// (`None`: not all of them yet). A robot lost at push is lost [`PUSH_LOSS_DELAY`] after
    /// that instant, so a team that never pushes never loses it.
    pub fn is_due(&self, now: Time, every_robot_in_push_since: Option<Time>) -> bool {
        match self.at {
            LossTime::Push => {
                every_robot_in_push_since.is_some_and(|since| now >= since + PUSH_LOSS_DELAY)
            }
            LossTime::Seconds(t) => now >= Time::from_secs_f64(t),
        }
    }
}

/// A partition by robot index: the network part of a [`FaultPlan`] before the runner maps robots
/// to their participants' ids ([`FaultPlan::network_schedule`]).
#[derive(Debug, Clone, PartialEq)]
pub struct RobotPartition {
    /// Robot indices on one side.
    pub robots: Vec<usize>,
    /// When.
    pub window: comms::NetworkWindow,
}

/// Every fault of a scenario, typed for the layer that injects it. Built by
/// [`crate::Scenario::fault_plan`] from a validated scenario.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FaultPlan {
    /// Robots the runner stops ([`RobotLoss::is_due`]).
    pub robot_losses: Vec<RobotLoss>,
    /// For `sim::SimWorld::set_sensor_faults`.
    pub sensors: sim_params::faults::SensorFaults,
    /// Partitions, by robot index.
    pub partitions: Vec<RobotPartition>,
    /// Loss bursts, as the network applies them.
    pub loss_bursts: Vec<comms::LossBurst>,
}

impl FaultPlan {
    /// Builds the plan from validated specs (times in seconds of simulated time).
    /// `seed` draws the times of losses `at = { between = … }` ([`LossAt::resolve`]).
    pub(crate) fn from_specs(specs: &[FaultSpec], seed: u64) -> Result<Self, ScenarioError> {
        let mut plan = FaultPlan::default();
        let window = |from: f64, duration: f64| comms::NetworkWindow {
            from_s: from,
            until_s: from + duration,
        };
        for (i, spec) in specs.iter().enumerate() {
            match spec {
                FaultSpec::RobotLoss { robot, at } => plan.robot_losses.push(RobotLoss {
                    robot: *robot,
                    at: at.resolve(seed, i),
                }),
                FaultSpec::TrackingDropout {
                    from,
                    duration,
                    bodies,
                } => plan
                    .sensors
                    .tracking_dropouts
                    .push(sim_params::faults::TrackingDropout {
                        window: sim_params::faults::TimeWindow::from_secs(*from, *duration),
                        bodies: match bodies {
                            DropoutBodies::All => sim_params::faults::TrackedBodies::All,
                            DropoutBodies::Object => sim_params::faults::TrackedBodies::Object,
                            DropoutBodies::Robots(list) => {
                                sim_params::faults::TrackedBodies::Robots(list.clone())
                            }
                        },
                    }),
                FaultSpec::LoadCellFault {
                    robot,
                    from,
                    mode,
                    offset,
                } => plan
                    .sensors
                    .load_cell_faults
                    .push(sim_params::faults::LoadCellFault {
                        robot: *robot,
                        from: Time::from_secs_f64(*from),
                        mode: load_cell_mode(i, *mode, *offset)?,
                    }),
                FaultSpec::NetworkPartition {
                    robots,
                    from,
                    duration,
                } => plan.partitions.push(RobotPartition {
                    robots: robots.clone(),
                    window: window(*from, *duration),
                }),
                FaultSpec::LossBurst {
                    from,
                    duration,
                    loss,
                } => plan.loss_bursts.push(comms::LossBurst {
                    loss: *loss,
                    window: window(*from, *duration),
                }),
            }
        }
        Ok(plan)
    }

    /// The network part for [`comms::InProcessNetwork::set_schedule`]; `participants(i)` gives
    /// the bus ids of robot `i` (its controller's node and its organizer), which only the runner
    /// knows. Participants no robot owns (a separate control-logic node) are on the side of the
    /// robots not listed in a partition.
    pub fn network_schedule(
        &self,
        participants: impl Fn(usize) -> Vec<comms::RobotId>,
    ) -> comms::FaultSchedule {
        comms::FaultSchedule {
            partitions: self
                .partitions
                .iter()
                .map(|p| comms::Partition {
                    side: p
                        .robots
                        .iter()
                        .flat_map(|&i| participants(i))
                        .collect::<BTreeSet<_>>(),
                    window: p.window,
                })
                .collect(),
            loss_bursts: self.loss_bursts.clone(),
        }
    }
}

/// The simulator's mode of entry `i`'s load-cell fault: `offset` given exactly for
/// `mode = "offset"`, and finite.
fn load_cell_mode(
    i: usize,
    mode: LoadCellMode,
    offset: Option<f64>,
) -> Result<sim_params::faults::LoadCellFaultMode, ScenarioError> {
    let field = format!("faults[{i}].offset");
    match (mode, offset) {
        (LoadCellMode::Offset, None) => Err(ScenarioError::invalid(
            field,
            "mode = \"offset\" needs the added force: offset = N",
        )),
        (LoadCellMode::Offset, Some(o)) if !o.is_finite() => Err(ScenarioError::invalid(
            field,
            format!("must be a finite force in N, got {o}"),
        )),
        (LoadCellMode::Offset, Some(offset_n)) => {
            Ok(sim_params::faults::LoadCellFaultMode::Offset { offset_n })
        }
        (LoadCellMode::Stuck | LoadCellMode::Nan, Some(_)) => Err(ScenarioError::invalid(
            field,
            "is only for mode = \"offset\"",
        )),
        (LoadCellMode::Stuck, None) => Ok(sim_params::faults::LoadCellFaultMode::Stuck),
        (LoadCellMode::Nan, None) => Ok(sim_params::faults::LoadCellFaultMode::NotANumber),
    }
}

/// Checks every entry against a scenario of `robots` robots and time limit `time_limit`; the
/// error names the entry (`faults[i]`) and its field.
pub(crate) fn validate(
    specs: &[FaultSpec],
    robots: usize,
    time_limit: f64,
) -> Result<(), ScenarioError> {
    let limit = RunLimit {
        seconds: time_limit,
        name: "time_limit",
    };
    validate_named(specs, robots, limit, &|i, name| {
        format!("faults[{i}].{name}")
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_robot_lost_at_push_goes_200_ms_after_the_whole_team_pushes() {
        let loss = RobotLoss {
            robot: 1,
            at: LossTime::Push,
        };
        let since = Time::from_millis(30_000);
        assert!(!loss.is_due(Time::from_millis(60_000), None));
        assert!(!loss.is_due(Time::from_millis(30_199), Some(since)));
        assert!(loss.is_due(Time::from_millis(30_200), Some(since)));
        let timed = RobotLoss {
            robot: 1,
            at: LossTime::Seconds(12.5),
        };
        assert!(!timed.is_due(Time::from_millis(12_499), Some(since)));
        assert!(timed.is_due(Time::from_millis(12_500), None));
    }

    #[test]
    fn partitions_map_robots_to_all_their_participants() {
        let plan = FaultPlan::from_specs(
            &[
                FaultSpec::NetworkPartition {
                    robots: vec![0, 2],
                    from: 1.0,
                    duration: 2.0,
                },
                FaultSpec::LossBurst {
                    from: 4.0,
                    duration: 1.0,
                    loss: 0.25,
                },
            ],
            1,
        )
        .unwrap();
        let ids = |i: usize| vec![10 + i as u32, 20 + i as u32];
        let s = plan.network_schedule(ids);
        assert_eq!(s.partitions.len(), 1);
        assert_eq!(s.partitions[0].side, [10, 12, 20, 22].into());
        assert_eq!(
            (
                s.partitions[0].window.from_s,
                s.partitions[0].window.until_s
            ),
            (1.0, 3.0)
        );
        assert_eq!(s.loss_bursts[0].loss, 0.25);
        assert!(s.validate().is_ok());
    }
}
