//! Who a participant is. The id is its own module because everything stands on it: the messages
//! name senders and robots by it, and the bus stamps envelopes with it while carrying the
//! messages; with the id in the bus, the bus and the message set would each need the other.

/// Identifier of a participant (robot or control-logic node). Lower ids win ties.
pub type RobotId = u32;
