//! The message set. One enum so a transport can carry any of them and new kinds are added as new
//! variants. `wire` gives each an LCM type.

use crate::robot_id::RobotId;
use serde::{Deserialize, Serialize};

/// Every message the system exchanges.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[non_exhaustive]
pub enum Message {
    /// A robot's candidate formation for a negotiation round.
    FormationProposal(FormationProposal),
    /// A robot's conclusion of a round: which proposal won and who goes where.
    Agreement(Agreement),
    /// A robot announcing the position slot it takes.
    PositionClaim(PositionClaim),
    /// A robot's status.
    RobotStatus(crate::runtime::RobotStatusMsg),
    /// The control logic's desired wrench.
    DesiredWrench(crate::runtime::DesiredWrenchMsg),
    /// Stop everything.
    Standstill(crate::runtime::StandstillMsg),
    /// A motion-capture frame (world → robots, 50 Hz).
    Tracking(crate::robot_io::TrackingMsg),
    /// Wheel speeds for a simulated robot's motors (robot → world).
    WheelCommand(crate::robot_io::WheelCommandMsg),
    /// A simulated robot's encoder and load-cell readings (world → robot).
    RobotSensors(crate::robot_io::RobotSensorsMsg),
    /// An organizer's hand-over of a formation slot and path to its robot.
    Assignment(crate::runtime::AssignmentMsg),
}

impl Message {
    /// The variant's name, for logs and errors.
    pub fn kind(&self) -> &'static str {
        match self {
            Message::FormationProposal(_) => "formation_proposal",
            Message::Agreement(_) => "agreement",
            Message::PositionClaim(_) => "position_claim",
            Message::RobotStatus(_) => "robot_status",
            Message::DesiredWrench(_) => "desired_wrench",
            Message::Standstill(_) => "standstill",
            Message::Tracking(_) => "tracking_poses",
            Message::WheelCommand(_) => "wheel_command",
            Message::RobotSensors(_) => "robot_sensors",
            Message::Assignment(_) => "assignment",
        }
    }

    /// True for state messages, where only the newest matters and an older copy arriving late is
    /// dropped; false for events (negotiation, standstill), which are all kept, once each.
    pub fn is_state(&self) -> bool {
        match self {
            Message::RobotStatus(_)
            | Message::DesiredWrench(_)
            | Message::Tracking(_)
            | Message::WheelCommand(_)
            | Message::RobotSensors(_)
            | Message::Assignment(_) => true,
            Message::FormationProposal(_)
            | Message::Agreement(_)
            | Message::PositionClaim(_)
            | Message::Standstill(_) => false,
        }
    }
}

/// A candidate formation for negotiation round `round`, with the proposer's own position so every
/// robot can compute the same assignment. A robot without a candidate sends `feasible = false`
/// and empty `positions` (it still reports its position).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FormationProposal {
    /// Negotiation round this belongs to.
    pub round: u32,
    /// Contact positions `w_i ∈ I_e` per slot, m of arc length.
    pub positions: Vec<f64>,
    /// World coordinates of each slot's target (pre-contact robot centre), m.
    pub targets: Vec<[f64; 2]>,
    /// Cost of the formation (lower is better), dimensionless.
    pub cost: f64,
    /// Whether all constraints hold.
    pub feasible: bool,
    /// Smallest constraint margin (zonotope margin, N), positive when inside.
    pub margin: f64,
    /// The proposer's current position in the world, m.
    pub robot_position: [f64; 2],
    /// Robots whose proposals for this round the sender already holds (an implicit ack).
    pub have: Vec<RobotId>,
}

/// A robot's conclusion of a round.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Agreement {
    /// Negotiation round.
    pub round: u32,
    /// Robot whose proposal was adopted.
    pub chosen: RobotId,
    /// Hash of the adopted proposal and the assignment; equal digests mean equal conclusions.
    pub digest: u64,
    /// `assignment[k]` = slot of the k-th member (members sorted by id).
    pub assignment: Vec<usize>,
    /// Robots whose matching agreements the sender already holds (an implicit ack).
    pub have: Vec<RobotId>,
    /// When the sender decided, on the world's (motion capture's) clock, s; `-∞` when it had
    /// no tracking frame yet. Every member that commits holds every member's agreement, so the
    /// latest of these is a moment they all know: the team plan's time zero.
    pub decided_at: f64,
}

/// A robot taking position slot `slot` of the adopted formation in `round`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PositionClaim {
    /// Negotiation round.
    pub round: u32,
    /// Slot index into the adopted proposal's positions.
    pub slot: usize,
    /// The slot's contact position `w ∈ I_e`, m of arc length.
    pub position: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_round_trip_through_json() {
        let msgs = vec![
            Message::FormationProposal(FormationProposal {
                round: 3,
                positions: vec![0.1, 1.2],
                targets: vec![[0.0, 1.0], [2.0, 3.0]],
                cost: -1.5,
                feasible: true,
                margin: 0.4,
                robot_position: [1.0, 2.0],
                have: vec![1, 2],
            }),
            Message::Agreement(Agreement {
                round: 3,
                chosen: 2,
                digest: 0xdead_beef,
                assignment: vec![1, 0],
                decided_at: 4.5,
                have: vec![],
            }),
            Message::PositionClaim(PositionClaim {
                round: 3,
                slot: 1,
                position: 1.2,
            }),
        ];
        for m in msgs {
            let s = serde_json::to_string(&m).unwrap();
            let back: Message = serde_json::from_str(&s).unwrap();
            assert_eq!(back, m);
        }
    }
}
