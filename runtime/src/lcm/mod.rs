//! The LCM side of the nodes (feature `lcm`): a robot's HAL on a simulated robot in the world
//! process, motion capture over LCM, a shared endpoint, and what every process of a
//! multi-process run shares (docs/comms.md).

pub mod bus;
pub mod hal;
pub mod process;
pub mod tracking;

pub use bus::{SharedBus, warn_auth_failures};
pub use hal::LcmRobotHal;
pub use process::{PacketAuth, ProcessArgs, install_stop_handler, stop_requested};
pub use tracking::{ClockOffset, LcmRobotTracking, LcmTracking, frame_from};
