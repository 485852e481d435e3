//! CAN backend: the frame layout ([`protocol`]), the [`CanBus`] abstraction with an in-memory
//! implementation, and the robot-side [`CanMotors`] / [`CanLoadCell`] over one bus. The HIL rig
//! speaks the same [`protocol`] from the other end. A socketcan adapter implements [`CanBus`]
//! on Linux where a (v)can interface exists.

mod bus;
mod frame;
mod node;
pub mod protocol;

pub use bus::{CanBus, InMemoryBus};
pub use frame::CanFrame;
pub use node::{CanLoadCell, CanMotors, CanNode, CanNodeConfig, CanNodeConfigError, CanParts};
