//! Who is who on the bus: the sender id of every participant, the same in the in-process run
//! and over LCM. Receivers file a message by the sender in its header (authenticated when the
//! run has a key), never by ids inside the message: a status about robot i counts only from
//! robot i's node, a wrench only from the control logic (docs/comms.md).

use comms::RobotId;

/// Bus id of organizer `index` (organizers negotiate as members 0..N).
pub fn organizer_id(index: usize) -> RobotId {
    index as RobotId
}

/// Offset of the robot nodes' ids.
const ROBOT_NODE_BASE: RobotId = 100;

/// Bus id of robot `index`'s node (its controller and, over LCM, its HAL).
pub fn robot_node_id(index: usize) -> RobotId {
    index as RobotId + ROBOT_NODE_BASE
}

/// The control logic's bus id.
pub const LOGIC_ID: RobotId = 1000;
/// Bus id of the world process (plant, load cells, motion capture).
pub const WORLD_ID: RobotId = 2000;
/// Bus id of the launcher's recorder.
pub const RECORDER_ID: RobotId = 3000;

/// True when `sender` may speak about robot `robot`: it is that robot's node.
pub fn is_robot_node(sender: RobotId, robot: u32) -> bool {
    robot < LOGIC_ID - ROBOT_NODE_BASE && sender == robot + ROBOT_NODE_BASE
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_do_not_overlap_and_statuses_need_their_robot() {
        assert!(is_robot_node(robot_node_id(3), 3));
        assert!(!is_robot_node(robot_node_id(3), 1));
        assert!(!is_robot_node(organizer_id(1), 1));
        assert!(!is_robot_node(LOGIC_ID, 900));
        assert!(!is_robot_node(WORLD_ID, 1900));
        assert!(robot_node_id(control::allocation::MAX_ROBOTS) < LOGIC_ID);
    }
}
