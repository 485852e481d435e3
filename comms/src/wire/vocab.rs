//! The shared vocabulary (`vocabulary`) on the wire, in this one place: a robot's [`Mode`] as its
//! code byte, a status's [`StandstillKind`] as its name ("" for none), and a [`StandstillReason`]
//! as the standstill message's structured fields. Whatever a packet holds decodes to a typed
//! value or a [`DecodeError`], never a panic; and every value encodes to the one byte string that
//! decodes back to it (the fuzz corpus test re-encodes what decodes and compares bytes), so the
//! slots a kind does not use must read 0.

use super::codec::{DecodeError, EncodeError};
use vocabulary::{
    Body as TrackedBody, ExternalSource, LoadCellFaultKind, LoopFailure, Mode, StandstillKind,
    StandstillReason,
};

/// `robot_status.mode`: the mode's code.
pub fn mode_to_wire(mode: Mode) -> u8 {
    mode.code()
}

/// Inverse of [`mode_to_wire`]; a code no mode has is out of range.
pub fn mode_from_wire(field: &'static str, code: u8) -> Result<Mode, DecodeError> {
    Mode::from_code(code).ok_or(DecodeError::OutOfRange {
        field,
        value: i64::from(code),
        min: 0,
        max: i64::from(Mode::Standstill.code()),
    })
}

/// `robot_status.formation`: the digest, 0 for none (a digest is never 0).
pub fn formation_to_wire(formation: Option<u64>) -> u64 {
    formation.unwrap_or(0)
}

/// Inverse of [`formation_to_wire`].
pub fn formation_from_wire(bits: u64) -> Option<u64> {
    (bits != 0).then_some(bits)
}

/// `robot_status.standstill`: the kind's name, "" for none (borrowed: a status is sent at the
/// control rate without formatting or allocating).
pub fn standstill_kind_to_wire(kind: Option<StandstillKind>) -> &'static str {
    kind.map_or("", StandstillKind::name)
}

/// Inverse of [`standstill_kind_to_wire`]; a name no kind has is refused.
pub fn standstill_kind_from_wire(
    field: &'static str,
    name: String,
) -> Result<Option<StandstillKind>, DecodeError> {
    if name.is_empty() {
        return Ok(None);
    }
    StandstillKind::from_name(&name)
        .map(Some)
        .ok_or(DecodeError::UnknownName { field, value: name })
}

/// A [`StandstillReason`] as the members of `cotransport.standstill` (comms/lcm/standstill.lcm):
/// the kind's code, the code of its sub-kind (which body, which load-cell fault, who asked,
/// what failed), and its integer and real values in a kind's fixed order, 0 where unused.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WireReason {
    /// [`StandstillKind::code`].
    pub kind: u8,
    /// The sub-kind's code ([`TrackedBody`], [`LoadCellFaultKind`], [`ExternalSource`],
    /// [`LoopFailure`]), 0 for kinds without one.
    pub detail: u8,
    /// Counts, robot ids and durations' seconds and nanoseconds.
    pub counts: [i64; 2],
    /// Forces, lengths, times and fractions in SI units.
    pub values: [f64; 3],
}

/// The field names the standstill's members are checked under.
pub const KIND: &str = "standstill.kind";
/// See [`KIND`].
pub const DETAIL: &str = "standstill.detail";
/// See [`KIND`].
pub const COUNTS: &str = "standstill.counts";
/// See [`KIND`].
pub const VALUES: &str = "standstill.values";

fn body_code(b: TrackedBody) -> u8 {
    match b {
        TrackedBody::Robot => 0,
        TrackedBody::Object => 1,
    }
}

fn source_code(s: ExternalSource) -> (u8, i64) {
    match s {
        ExternalSource::Operator => (0, 0),
        ExternalSource::Peer { robot } => (1, i64::from(robot)),
        ExternalSource::Logic => (2, 0),
        ExternalSource::Comms => (3, 0),
        ExternalSource::Motors => (4, 0),
    }
}

impl WireReason {
    /// The members for `reason`; a duration too long for the wire's `int64_t` seconds is refused.
    pub fn from_reason(reason: &StandstillReason) -> Result<WireReason, EncodeError> {
        use StandstillReason as R;
        let (detail, counts, values): (u8, [i64; 2], [f64; 3]) = match *reason {
            R::TrackingStale { body, age_s } => (body_code(body), [0; 2], [age_s, 0.0, 0.0]),
            R::WrenchStale { age_s } => (0, [0; 2], [age_s, 0.0, 0.0]),
            R::Overrun {
                consecutive,
                lateness_s,
            } => (0, [i64::from(consecutive), 0], [lateness_s, 0.0, 0.0]),
            R::LoadCellFault { kind } => match kind {
                LoadCellFaultKind::Rejections { consecutive } => {
                    (0, [i64::from(consecutive), 0], [0.0; 3])
                }
                LoadCellFaultKind::Stale => (1, [0; 2], [0.0; 3]),
                LoadCellFaultKind::ReadError => (2, [0; 2], [0.0; 3]),
                LoadCellFaultKind::Stuck { unchanged_for } => {
                    let secs = unchanged_for.as_secs();
                    let secs = i64::try_from(secs).map_err(|_| EncodeError::OutOfRange {
                        field: COUNTS,
                        value: secs,
                        max: i64::MAX as u64,
                    })?;
                    (3, [secs, i64::from(unchanged_for.subsec_nanos())], [0.0; 3])
                }
            },
            R::ForceLimit { force_n, limit_n } => (0, [0; 2], [force_n, limit_n, 0.0]),
            R::Workspace { body, x, y } => (body_code(body), [0; 2], [x, y, 0.0]),
            R::PathError { error_m, limit_m } => (0, [0; 2], [error_m, limit_m, 0.0]),
            R::TooFewRobots { need, have } => (0, [i64::from(need), i64::from(have)], [0.0; 3]),
            R::ObjectTooHeavy {
                withstood_n,
                team_limit_n,
            } => (0, [0; 2], [withstood_n, team_limit_n, 0.0]),
            R::NoProgress {
                pushed_s,
                advanced_m,
                min_advance_m,
            } => (0, [0; 2], [pushed_s, advanced_m, min_advance_m]),
            R::PathObstructed { robot, progress } => {
                (0, [i64::from(robot), 0], [progress, 0.0, 0.0])
            }
            R::CannotPush {
                have,
                place_taken_by,
                searched_s,
            } => (
                0,
                [i64::from(have), place_taken_by.map_or(-1, i64::from)],
                [searched_s, 0.0, 0.0],
            ),
            R::External(source) => {
                let (code, robot) = source_code(source);
                (code, [robot, 0], [0.0; 3])
            }
            R::LoopFailed { failure } => (
                match failure {
                    LoopFailure::TaskError => 0,
                    LoopFailure::Panic => 1,
                },
                [0; 2],
                [0.0; 3],
            ),
        };
        Ok(WireReason {
            kind: reason.kind().code(),
            detail,
            counts,
            values,
        })
    }

    /// The reason these members say, checking every code, range and unused slot.
    pub fn to_reason(&self) -> Result<StandstillReason, DecodeError> {
        use StandstillKind as K;
        use StandstillReason as R;
        let kind = StandstillKind::from_code(self.kind).ok_or(DecodeError::OutOfRange {
            field: KIND,
            value: i64::from(self.kind),
            min: 0,
            max: StandstillKind::ALL.len() as i64 - 1,
        })?;
        let body = || match self.detail {
            0 => Ok(TrackedBody::Robot),
            1 => Ok(TrackedBody::Object),
            d => Err(detail_out_of_range(d, 1)),
        };
        let no_detail = || match self.detail {
            0 => Ok(()),
            d => Err(detail_out_of_range(d, 0)),
        };
        let u32_at = |i: usize| -> Result<u32, DecodeError> {
            let v = self.counts[i];
            u32::try_from(v).map_err(|_| DecodeError::OutOfRange {
                field: COUNTS,
                value: v,
                min: 0,
                max: i64::from(u32::MAX),
            })
        };
        // `used` counts and values carry data; the rest must be 0, bit for bit.
        let check_unused = |counts: usize, values: usize| -> Result<(), DecodeError> {
            if let Some(&v) = self.counts[counts..].iter().find(|&&v| v != 0) {
                return Err(DecodeError::OutOfRange {
                    field: COUNTS,
                    value: v,
                    min: 0,
                    max: 0,
                });
            }
            if let Some(&v) = self.values[..values].iter().find(|v| v.is_nan()) {
                return Err(DecodeError::NotFinite {
                    field: VALUES,
                    value: v,
                    rule: "not NaN",
                });
            }
            match self.values[values..].iter().find(|v| v.to_bits() != 0) {
                Some(&v) => Err(DecodeError::NotFinite {
                    field: VALUES,
                    value: v,
                    rule: "0 where its kind holds no value",
                }),
                None => Ok(()),
            }
        };
        let [v0, v1, v2] = self.values;
        let reason = match kind {
            K::TrackingStale => {
                check_unused(0, 1)?;
                R::TrackingStale {
                    body: body()?,
                    age_s: v0,
                }
            }
            K::WrenchStale => {
                no_detail()?;
                check_unused(0, 1)?;
                R::WrenchStale { age_s: v0 }
            }
            K::Overrun => {
                no_detail()?;
                check_unused(1, 1)?;
                R::Overrun {
                    consecutive: u32_at(0)?,
                    lateness_s: v0,
                }
            }
            K::LoadCellFault => R::LoadCellFault {
                kind: match self.detail {
                    0 => {
                        check_unused(1, 0)?;
                        LoadCellFaultKind::Rejections {
                            consecutive: u32_at(0)?,
                        }
                    }
                    1 => {
                        check_unused(0, 0)?;
                        LoadCellFaultKind::Stale
                    }
                    2 => {
                        check_unused(0, 0)?;
                        LoadCellFaultKind::ReadError
                    }
                    3 => {
                        check_unused(2, 0)?;
                        let [secs, nanos] = self.counts;
                        let secs = u64::try_from(secs).map_err(|_| DecodeError::OutOfRange {
                            field: COUNTS,
                            value: secs,
                            min: 0,
                            max: i64::MAX,
                        })?;
                        let nanos = u32::try_from(nanos)
                            .ok()
                            .filter(|&n| n < 1_000_000_000)
                            .ok_or(DecodeError::OutOfRange {
                                field: COUNTS,
                                value: nanos,
                                min: 0,
                                max: 999_999_999,
                            })?;
                        LoadCellFaultKind::Stuck {
                            unchanged_for: std::time::Duration::new(secs, nanos),
                        }
                    }
                    d => return Err(detail_out_of_range(d, 3)),
                },
            },
            K::ForceLimit => {
                no_detail()?;
                check_unused(0, 2)?;
                R::ForceLimit {
                    force_n: v0,
                    limit_n: v1,
                }
            }
            K::Workspace => {
                check_unused(0, 2)?;
                R::Workspace {
                    body: body()?,
                    x: v0,
                    y: v1,
                }
            }
            K::PathError => {
                no_detail()?;
                check_unused(0, 2)?;
                R::PathError {
                    error_m: v0,
                    limit_m: v1,
                }
            }
            K::TooFewRobots => {
                no_detail()?;
                check_unused(2, 0)?;
                R::TooFewRobots {
                    need: u32_at(0)?,
                    have: u32_at(1)?,
                }
            }
            K::ObjectTooHeavy => {
                no_detail()?;
                check_unused(0, 2)?;
                R::ObjectTooHeavy {
                    withstood_n: v0,
                    team_limit_n: v1,
                }
            }
            K::NoProgress => {
                no_detail()?;
                check_unused(0, 3)?;
                R::NoProgress {
                    pushed_s: v0,
                    advanced_m: v1,
                    min_advance_m: v2,
                }
            }
            K::PathObstructed => {
                no_detail()?;
                check_unused(1, 1)?;
                R::PathObstructed {
                    robot: u32_at(0)?,
                    progress: v0,
                }
            }
            K::CannotPush => {
                no_detail()?;
                check_unused(2, 1)?;
                R::CannotPush {
                    have: u32_at(0)?,
                    place_taken_by: match self.counts[1] {
                        -1 => None,
                        _ => Some(u32_at(1).map_err(|_| DecodeError::OutOfRange {
                            field: COUNTS,
                            value: self.counts[1],
                            min: -1,
                            max: i64::from(u32::MAX),
                        })?),
                    },
                    searched_s: v0,
                }
            }
            K::External => {
                let source = match self.detail {
                    0 => ExternalSource::Operator,
                    1 => ExternalSource::Peer { robot: u32_at(0)? },
                    2 => ExternalSource::Logic,
                    3 => ExternalSource::Comms,
                    4 => ExternalSource::Motors,
                    d => return Err(detail_out_of_range(d, 4)),
                };
                check_unused(usize::from(self.detail == 1), 0)?;
                R::External(source)
            }
            K::LoopFailed => {
                check_unused(0, 0)?;
                R::LoopFailed {
                    failure: match self.detail {
                        0 => LoopFailure::TaskError,
                        1 => LoopFailure::Panic,
                        d => return Err(detail_out_of_range(d, 1)),
                    },
                }
            }
        };
        Ok(reason)
    }
}

fn detail_out_of_range(detail: u8, max: i64) -> DecodeError {
    DecodeError::OutOfRange {
        field: DETAIL,
        value: i64::from(detail),
        min: 0,
        max,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn a_formation_or_none_round_trips_and_none_is_zero() {
        for f in [None, Some(1), Some(0xdead_beef), Some(u64::MAX)] {
            assert_eq!(formation_from_wire(formation_to_wire(f)), f);
        }
        assert_eq!(formation_to_wire(None), 0);
    }

    /// One reason of every kind and sub-kind, with values in every slot a kind uses.
    pub(crate) fn every_reason() -> Vec<StandstillReason> {
        use StandstillReason as R;
        let mut v = vec![
            R::TrackingStale {
                body: TrackedBody::Robot,
                age_s: f64::INFINITY,
            },
            R::TrackingStale {
                body: TrackedBody::Object,
                age_s: 0.25,
            },
            R::WrenchStale { age_s: 0.5 },
            R::Overrun {
                consecutive: 3,
                lateness_s: 0.002,
            },
            R::LoadCellFault {
                kind: LoadCellFaultKind::Rejections { consecutive: 9 },
            },
            R::LoadCellFault {
                kind: LoadCellFaultKind::Stale,
            },
            R::LoadCellFault {
                kind: LoadCellFaultKind::ReadError,
            },
            R::LoadCellFault {
                kind: LoadCellFaultKind::Stuck {
                    unchanged_for: Duration::new(2, 500_000_001),
                },
            },
            R::ForceLimit {
                force_n: 12.5,
                limit_n: 10.0,
            },
            R::Workspace {
                body: TrackedBody::Object,
                x: -0.5,
                y: 3.25,
            },
            R::PathError {
                error_m: 0.11,
                limit_m: 0.1,
            },
            R::TooFewRobots {
                need: 4,
                have: u32::MAX,
            },
            R::ObjectTooHeavy {
                withstood_n: 20.0,
                team_limit_n: 15.0,
            },
            R::NoProgress {
                pushed_s: 60.0,
                advanced_m: 0.004,
                min_advance_m: 0.01,
            },
            R::PathObstructed {
                robot: 2,
                progress: 0.75,
            },
            R::CannotPush {
                have: 3,
                place_taken_by: Some(0),
                searched_s: 4.5,
            },
            R::CannotPush {
                have: 3,
                place_taken_by: None,
                searched_s: 4.5,
            },
            R::LoopFailed {
                failure: LoopFailure::TaskError,
            },
            R::LoopFailed {
                failure: LoopFailure::Panic,
            },
        ];
        v.extend(
            [
                ExternalSource::Operator,
                ExternalSource::Peer { robot: 7 },
                ExternalSource::Logic,
                ExternalSource::Comms,
                ExternalSource::Motors,
            ]
            .map(R::External),
        );
        v
    }

    #[test]
    fn every_reason_round_trips_and_every_kind_is_covered() {
        let reasons = every_reason();
        for r in &reasons {
            let w = WireReason::from_reason(r).unwrap();
            assert_eq!(w.to_reason().unwrap(), *r, "{w:?}");
        }
        for k in StandstillKind::ALL {
            assert!(reasons.iter().any(|r| r.kind() == k), "{k} not covered");
        }
    }

    #[test]
    fn modes_and_status_kinds_round_trip() {
        for m in Mode::ALL {
            assert_eq!(mode_from_wire("m", mode_to_wire(m)), Ok(m));
        }
        for k in StandstillKind::ALL.map(Some).into_iter().chain([None]) {
            let name = standstill_kind_to_wire(k).to_string();
            assert_eq!(standstill_kind_from_wire("s", name), Ok(k));
        }
    }

    #[test]
    fn unknown_codes_and_names_and_used_slots_are_errors() {
        assert!(matches!(
            mode_from_wire("m", 7),
            Err(DecodeError::OutOfRange { value: 7, .. })
        ));
        assert!(matches!(
            standstill_kind_from_wire("s", "watchdog".into()),
            Err(DecodeError::UnknownName { .. })
        ));
        let ok = WireReason::from_reason(&StandstillReason::WrenchStale { age_s: 1.0 }).unwrap();
        let bad = [
            WireReason { kind: 14, ..ok },
            WireReason { kind: 255, ..ok },
            WireReason { detail: 1, ..ok },
            WireReason {
                counts: [1, 0],
                ..ok
            },
            WireReason {
                values: [1.0, -0.0, 0.0],
                ..ok
            },
            WireReason {
                values: [f64::NAN, 0.0, 0.0],
                ..ok
            },
            WireReason {
                kind: StandstillKind::CannotPush.code(),
                counts: [3, -2],
                ..ok
            },
            WireReason {
                kind: StandstillKind::External.code(),
                detail: 5,
                values: [0.0; 3],
                ..ok
            },
            WireReason {
                kind: StandstillKind::LoadCellFault.code(),
                detail: 3,
                counts: [1, 1_000_000_000],
                values: [0.0; 3],
            },
        ];
        for w in bad {
            assert!(w.to_reason().is_err(), "{w:?}");
        }
    }
}
