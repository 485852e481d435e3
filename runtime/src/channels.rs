//! The topic table of a run, the same in process and over LCM: every channel name and the
//! sender id of every participant. Receivers file a message by the sender in its header
//! (authenticated when the run has a key), never by ids inside the message: a status about robot
//! i counts only from robot i's node, a wrench only from the control logic (docs/comms.md).
//!
//! | channel | from → to | rate |
//! |---|---|---|
//! | [`STATUS`] | every robot node → all | 100 Hz |
//! | [`WRENCH`] | control logic → robots, organizers | 10 Hz |
//! | [`STANDSTILL`] | any node → all | on a stop |
//! | [`TRACKING`] | world (motion capture) → all | the tracking rate |
//! | [`wheel_channel`]`(i)` | robot i → world | 100 Hz |
//! | [`sensors_channel`]`(i)` | world → robot i | 100 Hz |
//! | [`assignment_channel`]`(i)` | organizer i → robot i | on adoption |
//!
//! In a hardware-in-the-loop run (`launch --hil`) robot i drives over CAN and its rig
//! ([`rig_id`]) takes `SENSORS_<i>` and sends `WHEEL_CMD_<i>` in its place.
//! | the negotiation's channel (`[negotiation] channel`) | organizers → organizers | 100 Hz |

use comms::RobotId;

/// Robot status broadcasts.
pub const STATUS: &str = "ROBOT_STATUS";
/// Desired wrench from the control logic.
pub const WRENCH: &str = "DESIRED_WRENCH";
/// System-wide standstill.
pub const STANDSTILL: &str = "STANDSTILL";
/// Motion-capture frames, world → everyone.
pub const TRACKING: &str = "TRACKING";

/// Wheel commands for robot `i`, robot → world.
pub fn wheel_channel(i: usize) -> String {
    format!("WHEEL_CMD_{i}")
}
/// Sensor readings of robot `i`, world → robot.
pub fn sensors_channel(i: usize) -> String {
    format!("SENSORS_{i}")
}
/// Assignments for robot `i`, organizer → robot.
pub fn assignment_channel(i: usize) -> String {
    format!("ASSIGNMENT_{i}")
}

/// Every channel of a team of `robots` whose organizers negotiate on `negotiation`, without a
/// prefix (the launcher checks their length and subscribes its recorder to them).
pub fn team_channels(robots: usize, negotiation: &str) -> Vec<String> {
    let mut names: Vec<String> = [STATUS, WRENCH, STANDSTILL, TRACKING]
        .iter()
        .map(|c| c.to_string())
        .collect();
    names.push(negotiation.to_string());
    for i in 0..robots {
        names.extend([wheel_channel(i), sensors_channel(i), assignment_channel(i)]);
    }
    names
}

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

/// The bus id of the first control logic replica (robot 0's); robot i's is [`logic_id`]`(i)`.
pub const LOGIC_ID: RobotId = 1000;

/// Bus id of the control logic replica that robot `index` runs: every robot computes the desired
/// wrench itself from its tracking and the shared path (docs/runtime.md), and publishes it under
/// its own id for its organizer and the recorder.
pub fn logic_id(index: usize) -> RobotId {
    LOGIC_ID + index as RobotId
}

/// True when `sender` is one of the control logic replicas.
pub fn is_logic(sender: RobotId) -> bool {
    (LOGIC_ID..LOGIC_ID + control::allocation::MAX_ROBOTS as RobotId).contains(&sender)
}
/// Bus id of the world process (plant, load cells, motion capture).
pub const WORLD_ID: RobotId = 2000;

/// Every bus id that speaks for robot `index` (its organizer, its node, its logic replica): the
/// participants a network fault naming the robot applies to.
pub fn participants_of(index: usize) -> Vec<RobotId> {
    vec![organizer_id(index), robot_node_id(index), logic_id(index)]
}
/// Bus id of the launcher's recorder.
pub const RECORDER_ID: RobotId = 3000;

/// Offset of the HIL rigs' ids.
const RIG_BASE: RobotId = 4000;

/// Bus id of robot `index`'s hardware-in-the-loop rig (`cotransport-hil-bridge`): in a HIL run
/// (`launch --hil`) it plays robot i's drive, so the world takes robot i's wheel commands from
/// this id, not from the robot's node (docs/comms.md, "Authentication").
pub fn rig_id(index: usize) -> RobotId {
    index as RobotId + RIG_BASE
}

/// True when `sender` is a HIL rig's id.
pub fn is_rig(sender: RobotId) -> bool {
    (RIG_BASE..RIG_BASE + control::allocation::MAX_ROBOTS as RobotId).contains(&sender)
}

/// Name of the world's participant in a roster: the world process, or in a lab the
/// motion-capture bridge that sends [`TRACKING`] under [`WORLD_ID`].
pub const WORLD_PARTICIPANT: &str = "world";
/// Name of the launcher's participant (its recorder, which also sends the run header).
pub const LAUNCHER_PARTICIPANT: &str = "launcher";

/// The participant (its keystore name) that speaks under bus id `id`: `organizer-i`,
/// `robot-i` (its node and its logic replica), `rig-i` (its HIL rig), [`WORLD_PARTICIPANT`] or
/// [`LAUNCHER_PARTICIPANT`]; `None` for an id of nobody's.
pub fn participant_of(id: RobotId) -> Option<String> {
    let max = control::allocation::MAX_ROBOTS as RobotId;
    match id {
        WORLD_ID => Some(WORLD_PARTICIPANT.into()),
        RECORDER_ID => Some(LAUNCHER_PARTICIPANT.into()),
        i if i < max => Some(format!("organizer-{i}")),
        i if (ROBOT_NODE_BASE..ROBOT_NODE_BASE + max).contains(&i) => {
            Some(format!("robot-{}", i - ROBOT_NODE_BASE))
        }
        i if is_logic(i) => Some(format!("robot-{}", i - LOGIC_ID)),
        i if is_rig(i) => Some(format!("rig-{}", i - RIG_BASE)),
        _ => None,
    }
}

/// Every participant of a run of `robots` robots with the bus ids it speaks under: what a
/// keystore's roster lists (one key pair each).
pub fn run_participants(robots: usize) -> Vec<(String, Vec<RobotId>)> {
    let mut out = vec![
        (WORLD_PARTICIPANT.to_string(), vec![WORLD_ID]),
        (LAUNCHER_PARTICIPANT.to_string(), vec![RECORDER_ID]),
    ];
    for i in 0..robots {
        out.push((format!("robot-{i}"), vec![robot_node_id(i), logic_id(i)]));
        out.push((format!("organizer-{i}"), vec![organizer_id(i)]));
    }
    out
}

/// The participants of a hardware-in-the-loop run of `robots` robots (`launch --hil`):
/// [`run_participants`] and one `rig-i` per robot, speaking under [`rig_id`]`(i)`.
pub fn hil_participants(robots: usize) -> Vec<(String, Vec<RobotId>)> {
    let mut out = run_participants(robots);
    out.extend((0..robots).map(|i| (format!("rig-{i}"), vec![rig_id(i)])));
    out
}

/// True when `sender` may speak about robot `robot`: it is that robot's node.
pub fn is_robot_node(sender: RobotId, robot: u32) -> bool {
    robot < LOGIC_ID - ROBOT_NODE_BASE && sender == robot + ROBOT_NODE_BASE
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The team's capacity is what a wire message can carry.
    #[test]
    fn the_team_capacity_is_the_wire_capacity() {
        assert_eq!(
            control::allocation::MAX_ROBOTS,
            comms::wire::types::MAX_ROBOTS
        );
        assert_eq!(control::allocation::MAX_ROBOTS, geometry::MAX_GENERATORS);
    }

    #[test]
    fn ids_do_not_overlap_and_statuses_need_their_robot() {
        assert!(is_robot_node(robot_node_id(3), 3));
        assert!(!is_robot_node(robot_node_id(3), 1));
        assert!(!is_robot_node(organizer_id(1), 1));
        assert!(!is_robot_node(LOGIC_ID, 900));
        assert!(!is_robot_node(WORLD_ID, 1900));
        assert!(robot_node_id(control::allocation::MAX_ROBOTS) < LOGIC_ID);
        assert!(is_logic(logic_id(0)) && is_logic(logic_id(control::allocation::MAX_ROBOTS - 1)));
        assert!(!is_logic(logic_id(control::allocation::MAX_ROBOTS)) && !is_logic(WORLD_ID));
        assert!(logic_id(control::allocation::MAX_ROBOTS) <= WORLD_ID);
    }

    /// Every id of a run's participants maps back to the participant that lists it, and
    /// no id is listed twice.
    #[test]
    fn participants_own_exactly_their_ids() {
        let n = control::allocation::MAX_ROBOTS;
        let ps = run_participants(n);
        let mut seen = std::collections::BTreeSet::new();
        for (name, ids) in &ps {
            for &id in ids {
                assert!(seen.insert(id), "{id} listed twice");
                assert_eq!(participant_of(id).as_deref(), Some(name.as_str()), "{id}");
            }
        }
        assert_eq!(ps.len(), 2 + 2 * n);
        let hil = hil_participants(n);
        assert_eq!(hil.len(), 2 + 3 * n);
        for (name, ids) in &hil {
            for &id in ids {
                assert_eq!(participant_of(id).as_deref(), Some(name.as_str()), "{id}");
            }
        }
        assert!(hil.iter().all(|(_, ids)| {
            ids.iter()
                .all(|id| hil.iter().filter(|(_, o)| o.contains(id)).count() == 1)
        }));
        assert_eq!(participant_of(rig_id(2)).as_deref(), Some("rig-2"));
        assert!(!is_rig(rig_id(n)) && !is_rig(RECORDER_ID) && is_rig(rig_id(0)));
        assert_eq!(participant_of(robot_node_id(3)).as_deref(), Some("robot-3"));
        assert_eq!(participant_of(logic_id(3)).as_deref(), Some("robot-3"));
        for stranger in [n as RobotId, 99, 999, 1999, 2001, 3999, 9999] {
            assert_eq!(participant_of(stranger), None, "{stranger}");
        }
    }
}
