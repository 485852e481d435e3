#![warn(missing_docs)]
//! Communication between robots and the control logic: the message set ([`message`]), the
//! transport-neutral [`Bus`] trait with its envelope ([`bus`]), and a deterministic in-process bus
//! with injected latency, loss, duplication and reordering for tests and the default simulation
//! ([`inproc`]).
//!
//! Layering: `comms` depends only on `geometry`; `organization` sits above it (docs/organization.md).

pub mod bus;
pub mod inproc;
pub mod message;
pub mod runtime;

pub use bus::{Bus, BusError, Envelope, Receiver, RobotId};
pub use inproc::{FaultConfig, InProcessBus, InProcessNetwork};
pub use message::{Agreement, FormationProposal, Message, PositionClaim};
pub use runtime::{DesiredWrenchMsg, RobotStatusMsg, StandstillMsg};
