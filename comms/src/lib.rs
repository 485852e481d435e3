#![warn(missing_docs)]
//! Communication between robots and the control logic: the message set ([`message`]), the
//! transport-neutral [`Bus`] trait with its envelope ([`bus`]), and a deterministic in-process bus
//! with injected latency, loss, duplication and reordering for tests and the default simulation
//! ([`inproc`]), with partitions and loss bursts scheduled in time ([`schedule`]). [`wire`] is the LCM encoding of every message (pure Rust, fingerprints as lcm-gen
//! computes them from `comms/lcm/*.lcm`); [`sequence`] drops duplicated and stale packets; the
//! LCM multicast transport is behind the `lcm` feature (`lcm` module, needs liblcm); [`bridge`]
//! puts a bus behind lock-free queues for a hard real-time thread; [`auth`] signs and verifies
//! packets ([`pairmac`]: one MAC per receiver with keys per pair of participants, the default;
//! [`signed`]: per-participant Ed25519 signatures against the run's [`roster`]; or one shared run
//! key). See docs/comms.md.
//!
//! Layering: `comms` depends only on `vocabulary`; `organization` sits above it
//! (docs/organization.md).

pub mod auth;
pub mod bridge;
pub mod bus;
pub mod inproc;
#[cfg(feature = "lcm")]
pub mod lcm;
pub mod message;
pub mod pairmac;
pub mod receive_faults;
pub mod robot_id;
pub mod robot_io;
pub mod roster;
pub mod runtime;
pub mod schedule;
pub mod sequence;
pub mod signed;
pub mod wire;

pub use bus::{Bus, BusError, Envelope, Receiver, RobotId};
pub use inproc::{FaultConfig, InProcessBus, InProcessNetwork};
pub use message::{Agreement, FormationProposal, Message, PositionClaim};
pub use robot_io::{ForceStatus, RobotSensorsMsg, TrackedRobot, TrackingMsg, WheelCommandMsg};
pub use runtime::{AssignmentMsg, DesiredWrenchMsg, RobotStatusMsg, StandstillMsg};
pub use schedule::{FaultSchedule, FaultScheduleError, LossBurst, NetworkWindow, Partition};
/// The shared words the messages carry, where the messages' users find them.
pub use vocabulary::{ExternalSource, Mode, StandstillKind, StandstillReason};
