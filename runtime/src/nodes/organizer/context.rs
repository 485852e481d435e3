//! What every step of a reorganization reads and none changes: the robot the node serves, the
//! object it moves and the navigation grid's settings, fixed when the node is built. Apart so
//! that the steps share it without reaching into one another.

use geometry::{FeasibleSet, Polygon};
use organization::navigation::NavConfig;

/// The node's fixed facts, read by every step.
pub(super) struct Context {
    /// Robot index.
    pub index: usize,
    /// Feasible set of the object.
    pub set: FeasibleSet,
    /// Object footprint in S.
    pub shape: Polygon,
    /// Navigation grid settings (robot radius, standoff).
    pub nav: NavConfig,
}
