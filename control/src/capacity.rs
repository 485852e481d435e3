//! The fixed length of a path in the loop's data. Both the robot's assignment
//! ([`crate::robot`]) and the approach link ([`crate::approach`]) hold a path in fixed arrays, so
//! handing it over allocates nothing; the length is its own module because the robot runtime
//! drives the approach, and with the length in either of them each would need the other.

/// Most waypoints of a navigation path (or points of a timed trajectory: a team plan's
/// trajectory with its waits has more corners than a lone path).
pub const MAX_WAYPOINTS: usize = 64;

/// Most vertices of the object's footprint: the controller holds it (and hands it to the
/// approach task) in fixed arrays.
pub const MAX_OBJECT_VERTICES: usize = 64;
