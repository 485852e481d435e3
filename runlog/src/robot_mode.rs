//! A robot's mode as the log records it, one per sample and robot: one of the robot's own modes,
//! or lost. Its own module because the figures of merit ([`crate::metrics`]) and the approach
//! figures they include ([`crate::approach_metrics`]) both read it: with it in `metrics`, the two
//! would each need the other.

use control::robot::Mode;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;

/// What a robot was doing at a sample: what it said of itself, or lost.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RobotMode {
    /// The mode the robot was in.
    Mode(Mode),
    /// The run stopped the robot (a `robot-loss` fault, `launch --kill-robot`), or the recording
    /// stopped hearing its statuses ([`crate::recording::STATUS_SILENCE_S`]). A lost robot's
    /// samples count for none of its figures (its push time stops at its loss), and the team's
    /// "every robot in Push" is every robot not lost.
    Lost,
}

/// The code log.json writes for [`RobotMode::Lost`]: beyond every code of [`Mode::code`], so
/// that the numbers logs have always held keep their meaning.
const LOST_CODE: u8 = u8::MAX;

impl RobotMode {
    /// Every value, the modes in code order and then lost.
    pub const ALL: [RobotMode; 8] = [
        RobotMode::Mode(Mode::Idle),
        RobotMode::Mode(Mode::Navigate),
        RobotMode::Mode(Mode::Approach),
        RobotMode::Mode(Mode::Contact),
        RobotMode::Mode(Mode::Push),
        RobotMode::Mode(Mode::Reorganize),
        RobotMode::Mode(Mode::Standstill),
        RobotMode::Lost,
    ];

    /// The robot pushed (force and orientation figures are taken only then, as the paper does:
    /// "while the hybrid controller is active").
    pub fn is_push(self) -> bool {
        self == RobotMode::Mode(Mode::Push)
    }

    /// The robot is lost.
    pub fn is_lost(self) -> bool {
        self == RobotMode::Lost
    }

    /// The robot's mode, `None` when lost.
    pub fn mode(self) -> Option<Mode> {
        match self {
            RobotMode::Mode(m) => Some(m),
            RobotMode::Lost => None,
        }
    }

    /// The number log.json (and the MCAP recording's `mode_code`) holds: [`Mode::code`], or
    /// 255 for lost.
    pub fn code(self) -> u8 {
        self.mode().map_or(LOST_CODE, Mode::code)
    }

    /// Inverse of [`RobotMode::code`]; `None` for a number that is neither.
    pub fn from_code(code: u8) -> Option<RobotMode> {
        match code {
            LOST_CODE => Some(RobotMode::Lost),
            c => Mode::from_code(c).map(RobotMode::Mode),
        }
    }

    /// Lower-case name, for plots and tables.
    pub fn name(self) -> &'static str {
        self.mode().map_or("lost", Mode::name)
    }
}

impl From<Mode> for RobotMode {
    fn from(m: Mode) -> Self {
        RobotMode::Mode(m)
    }
}

impl fmt::Display for RobotMode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl Serialize for RobotMode {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u8(self.code())
    }
}

impl<'de> Deserialize<'de> for RobotMode {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let code = u8::deserialize(d)?;
        RobotMode::from_code(code).ok_or_else(|| {
            serde::de::Error::custom(format!(
                "robot mode code {code} is no mode (0 ..= {} or {LOST_CODE} for lost)",
                Mode::Standstill.code()
            ))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_value_round_trips_through_its_code_and_log_json() {
        for m in RobotMode::ALL {
            assert_eq!(RobotMode::from_code(m.code()), Some(m));
            let json = serde_json::to_string(&m).unwrap();
            assert_eq!(json, m.code().to_string());
            assert_eq!(serde_json::from_str::<RobotMode>(&json).unwrap(), m);
        }
        assert_eq!(RobotMode::Lost.code(), 255);
        assert_eq!(RobotMode::Mode(Mode::Push).code(), 4);
    }

    #[test]
    fn a_number_no_mode_has_is_refused_by_name() {
        for bad in ["7", "254", "256", "-1", "\"push\""] {
            let e = serde_json::from_str::<RobotMode>(bad)
                .unwrap_err()
                .to_string();
            assert!(e.contains("mode") || e.contains("invalid"), "{bad}: {e}");
        }
        let e = serde_json::from_str::<RobotMode>("9")
            .unwrap_err()
            .to_string();
        assert!(e.contains("robot mode code 9 is no mode"), "{e}");
    }
}
