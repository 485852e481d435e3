//! What a robot is doing: the states of its mode machine (docs/architecture.md §4 "Robot modes";
//! the machine itself is `control::robot::mode`).

use std::fmt;

/// What a robot is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// No position assigned: wheels stopped.
    Idle,
    /// Driving to the pre-contact pose in front of the assigned position along the grid path:
    /// with the approach MPC's latest command while it is fresh, with the controller's own path
    /// follower otherwise (docs/control.md §4). Left within the pre-contact neighbourhood
    /// (`pre_contact_tolerance`, `pre_contact_heading_tolerance`), where the MPC switches off.
    Navigate,
    /// The cautious approach (MPC off): slowly along the contact normal until the load cell
    /// reports contact.
    Approach,
    /// In contact, holding a small preload, waiting until every robot is in contact.
    Contact,
    /// Hybrid position/force control with the desired force from the allocation QP.
    Push,
    /// The formation changed: release and back off, then navigate to the new position.
    Reorganize,
    /// Latched stop; left only by an explicit clear.
    Standstill,
}

impl Mode {
    /// Every mode, in code order.
    pub const ALL: [Mode; 7] = [
        Mode::Idle,
        Mode::Navigate,
        Mode::Approach,
        Mode::Contact,
        Mode::Push,
        Mode::Reorganize,
        Mode::Standstill,
    ];

    /// Small integer for the wire and the run log (stable: part of both formats).
    pub fn code(self) -> u8 {
        match self {
            Mode::Idle => 0,
            Mode::Navigate => 1,
            Mode::Approach => 2,
            Mode::Contact => 3,
            Mode::Push => 4,
            Mode::Reorganize => 5,
            Mode::Standstill => 6,
        }
    }

    /// Inverse of [`Mode::code`]; `None` for a code no mode has.
    pub fn from_code(c: u8) -> Option<Mode> {
        Some(match c {
            0 => Mode::Idle,
            1 => Mode::Navigate,
            2 => Mode::Approach,
            3 => Mode::Contact,
            4 => Mode::Push,
            5 => Mode::Reorganize,
            6 => Mode::Standstill,
            _ => return None,
        })
    }

    /// The mode's name in lower case, as the logs and the report print it.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Idle => "idle",
            Mode::Navigate => "navigate",
            Mode::Approach => "approach",
            Mode::Contact => "contact",
            Mode::Push => "push",
            Mode::Reorganize => "reorganize",
            Mode::Standstill => "standstill",
        }
    }

    /// Whether the robot's sensor is meant to be on the object in this mode.
    pub fn is_in_contact_mode(self) -> bool {
        matches!(self, Mode::Contact | Mode::Push)
    }
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_round_trip_and_no_other_code_is_a_mode() {
        for (i, m) in Mode::ALL.into_iter().enumerate() {
            assert_eq!(usize::from(m.code()), i);
            assert_eq!(Mode::from_code(m.code()), Some(m));
        }
        for c in 7..=u8::MAX {
            assert_eq!(Mode::from_code(c), None);
        }
    }

    #[test]
    fn serde_writes_the_kebab_case_name() {
        assert_eq!(
            serde_json::to_string(&Mode::Reorganize).unwrap(),
            "\"reorganize\""
        );
    }
}
