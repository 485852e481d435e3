//! One robot's onboard runtime: the mode machine ([`mode`]) and the controller that runs it at
//! 100 Hz on a HAL.

pub mod mode;

pub use mode::{Mode, ModeInputs, ModeMachine, Transition, TransitionReason};
