//! The robot modes as the log records them: one code per sample and robot. Its own module because
//! the figures of merit ([`crate::metrics`]) and the approach figures they include
//! ([`crate::approach_metrics`]) both read the codes: with the codes in `metrics`, the two would
//! each need the other.

/// Mode code of Push (`control::robot::Mode::code`); force and orientation figures are taken
/// only while a robot is in it, as the paper does ("while the hybrid controller is active").
pub const MODE_PUSH: u8 = 4;

/// Mode code of a robot that is lost: the run stopped it (a `robot-loss` fault, `launch
/// --kill-robot`), or the recording stopped hearing its statuses
/// ([`crate::recording::STATUS_SILENCE_S`]). No mode of `control::robot::Mode` has it. A lost
/// robot's samples count for none of its figures (its push time stops at its loss), and the
/// team's "every robot in Push" is every robot not lost.
pub const MODE_LOST: u8 = u8::MAX;

/// Human-readable name of a mode code, for plots and tables.
pub fn mode_name(code: u8) -> &'static str {
    match code {
        0 => "idle",
        1 => "navigate",
        2 => "approach",
        3 => "contact",
        4 => "push",
        5 => "reorganize",
        6 => "standstill",
        MODE_LOST => "lost",
        _ => "unknown",
    }
}
