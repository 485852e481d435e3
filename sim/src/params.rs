//! The simulator's parameters, defined in the `sim-params` crate so that a scenario can be read
//! (and a robot process configured) without linking the simulator.

pub use sim_params::*;
