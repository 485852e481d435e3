//! CAN backend: the frame layout ([`protocol`]), the [`CanBus`] abstraction with an in-memory
//! implementation, and the robot-side [`CanMotors`] / [`CanLoadCell`] / [`CanTracking`] over one bus. The HIL rig
//! speaks the same [`protocol`] from the other end. With feature `can`, `SocketCanBus` implements
//! [`CanBus`] on a Linux SocketCAN interface; [`UdpCanBus`] implements it over UDP in the
//! [`cannelloni`] format (no kernel CAN needed).

mod bus;
pub mod cannelloni;
mod frame;
mod node;
pub mod protocol;
#[cfg(feature = "can")]
mod socket;
mod udp;

pub use bus::{CanBus, InMemoryBus};
pub use frame::CanFrame;
pub use node::{
    CanLoadCell, CanMotors, CanNode, CanNodeConfig, CanNodeConfigError, CanParts,
    CanPartsWithTracking, CanTracking,
};
#[cfg(feature = "can")]
pub use socket::SocketCanBus;
pub use udp::{UdpCanBus, UdpCanStats};
