#![warn(missing_docs)]
//! Motion capture into the project's tracking message (docs/tracking.md): OptiTrack's NatNet
//! frames ([`natnet`], parsed from the protocol's documented layout; [`synth`] writes them for
//! tests), the bridge's configuration ([`config`]: which rigid body is which robot and which is
//! the object, Motive's frame in the world), planar poses from Motive's 3-D ones ([`planar`]),
//! stamps on the bridge's clock from Motive's ([`stamp`]), and the bridge's logic ([`bridge`]:
//! datagram in, `TrackingMsg` out, everything dropped counted). The process around it —
//! `cotransport-natnet`, NatNet over UDP in and `TRACKING` over LCM out as the run's `world`
//! participant — is `src/bin/cotransport-natnet.rs` (feature `lcm`).
//!
//! Layering: on `geometry` and `comms` only; the binary adds `runtime`'s process arguments.

pub mod bridge;
pub mod config;
pub mod natnet;
pub mod planar;
pub mod stamp;
pub mod synth;

pub use bridge::{Bridge, BridgeStats, Skip};
pub use config::{BridgeConfig, Checked, ConfigError};
