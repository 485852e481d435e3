//! The run header a launcher publishes on `RUN_HEADER` and what it takes to trust one: its
//! fields checked, its signature against the roster it names (or a keystore's), or its tag
//! with the run key.

use super::{LogEvent, RUN_HEADER};
use crate::RunHeader;
use comms::auth::Authenticator;
use runtime::channels;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What the launcher publishes on `RUN_HEADER`: the log header plus what rebuilding the path
/// error needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordedHeader {
    /// The run log's header (sample period = the world's truth period).
    pub header: RunHeader,
    /// The control logic's characteristic radius (path metric), m.
    pub characteristic_radius: f64,
    /// Time limit of the run, s.
    pub time_limit: f64,
    /// The control logic's finish tolerance (`LogicConfig::finish_tolerance`), m: `finished`
    /// counts only with the tracked object this close to the path's end (plus
    /// [`FINISH_SLACK_M`]). Absent in recordings made before the check.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub finish_tolerance: Option<f64>,
    /// The run's id, carried by every endpoint's session (`comms::sequence::run_id_of`):
    /// packets of other runs on the same channels are left out. Absent: every run's are taken.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run_id: Option<u32>,
    /// The run's full identity, bound into every signature (docs/comms.md). Absent in
    /// recordings made before per-participant signatures.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run: Option<comms::signed::RunId>,
    /// How the run's packets were authenticated. Absent in recordings made before this was
    /// recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub auth: Option<RecordedAuth>,
    /// The launcher's clock (µs since the Unix epoch) before it started the world: no world
    /// stamp can be later than the time since then (receive times on the recorder's clock).
    /// Absent in older recordings (then stamps are not checked).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub world_started_utime: Option<i64>,
}

/// How a recorded run authenticated its packets (in its header).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "mode", rename_all = "kebab-case", deny_unknown_fields)]
pub enum RecordedAuth {
    /// Turned off on purpose (`launch --no-auth`).
    Off,
    /// One run key shared by every process (any key holder could send as anyone).
    SharedKey,
    /// Per-participant Ed25519 signatures, checked against this roster.
    Signed {
        /// The run's roster.
        roster: comms::roster::RosterFile,
    },
    /// Per-pair MACs (`comms::pairmac`) between the participants of this roster; the run
    /// header is signed with the launcher's Ed25519 key. The events are verified with the
    /// launcher's pair keys, so reading them needs the launcher's private key.
    PairMac {
        /// The run's roster.
        roster: comms::roster::RosterFile,
    },
}

/// How far a world truth frame's stamp may run ahead of the time since the world was started,
/// s (the world's clock never runs ahead of the wall clock; this covers receipt jitter and a
/// recorder on another machine whose clock is a little behind).
pub const FUTURE_SLACK_S: f64 = 1.0;

/// How far beyond the finish tolerance the true object may be when the logic, which sees the
/// tracked (noisy, late) object, declares the path finished, m.
pub const FINISH_SLACK_M: f64 = 0.03;
/// Largest time limit a recording may claim, s.
const MAX_TIME_LIMIT_S: f64 = 1e6;

impl RecordedHeader {
    /// Checks every field ([`RunHeader::validate`] and the ones added here).
    pub fn validate(&self) -> Result<(), crate::LogError> {
        if !crate::RECORDED_HEADER_VERSIONS.contains(&self.header.version) {
            return Err(crate::LogError::Version {
                found: self.header.version,
            });
        }
        self.header.validate_fields()?;
        let bad = |field: &'static str, value: f64, expected: &str| crate::LogError::Field {
            field,
            value: value.to_string(),
            expected: expected.to_string(),
        };
        if !(self.characteristic_radius.is_finite() && self.characteristic_radius > 0.0) {
            return Err(bad(
                "characteristic_radius",
                self.characteristic_radius,
                "a finite length > 0 m",
            ));
        }
        if !(self.time_limit > 0.0 && self.time_limit <= MAX_TIME_LIMIT_S) {
            return Err(bad("time_limit", self.time_limit, "a time in (0, 1e6] s"));
        }
        if let Some(t) = self.finish_tolerance
            && !(t.is_finite() && t >= 0.0)
        {
            return Err(bad("finish_tolerance", t, "a finite length ≥ 0 m"));
        }
        Ok(())
    }

    /// True when the object at `object` (`[x, y, θ]`) is at the path's end: within the finish
    /// tolerance plus [`FINISH_SLACK_M`] of its last pose, in position and (over the
    /// characteristic radius) in heading. Without a tolerance in the header, true.
    pub fn at_path_end(&self, object: [f64; 3]) -> bool {
        let Some(tol) = self.finish_tolerance else {
            return true;
        };
        let Some(end) = self.header.path.last() else {
            return false;
        };
        let tol = tol + FINISH_SLACK_M;
        let d = (object[0] - end[0]).hypot(object[1] - end[1]);
        let dtheta = geometry::wrap_angle(object[2] - end[2]).abs();
        d <= tol && dtheta <= tol / self.characteristic_radius
    }
}

/// A run header event, its signature checked against the roster it names (or `roster`), else
/// its tag with `key`; with the authenticator the rest of the recording is checked with.
pub(super) fn header_from(
    e: &LogEvent,
    key: Option<&comms::auth::RunKey>,
    roster: Option<&comms::roster::Roster>,
    launcher_key: Option<&comms::roster::SigningKey>,
) -> Result<(RecordedHeader, Option<Authenticator>), HeaderProblem> {
    use comms::signed::SIG_LEN;
    // A signed header's JSON, before the signature, names the roster and run to verify with.
    if let Some(json) = e.data.len().checked_sub(SIG_LEN).map(|n| &e.data[..n])
        && let Ok(h) = serde_json::from_slice::<RecordedHeader>(json)
        && let (
            Some(RecordedAuth::Signed { roster: file } | RecordedAuth::PairMac { roster: file }),
            Some(run),
        ) = (&h.auth, h.run)
    {
        let r = match roster {
            Some(r) if r.file() != file => return Err(HeaderProblem::OtherRoster),
            Some(r) => r.clone(),
            None => comms::roster::Roster::from_file(
                file.clone(),
                Path::new("<the run header's roster>"),
            )
            .map_err(|e| HeaderProblem::Json(e.to_string()))?,
        };
        let r = std::sync::Arc::new(r);
        let verifier = comms::signed::Verifier::new(r.clone(), run);
        if verifier
            .verify_as(&e.channel, &e.data, channels::RECORDER_ID)
            .is_err()
        {
            return Err(HeaderProblem::Unauthentic);
        }
        let a = match &h.auth {
            Some(RecordedAuth::PairMac { .. }) => {
                let key = launcher_key.ok_or_else(|| HeaderProblem::Pair(
                    "recorded with pair MACs (every event carries one tag per participant, none for a third party): verifying them needs the launcher's private key, give --keys DIR with DIR/launcher.key (a launched run keeps it in its output's keys/)".into(),
                ))?;
                let pairs =
                    comms::pairmac::PairKeys::new(r, channels::LAUNCHER_PARTICIPANT, key, run)
                        .map_err(|e| HeaderProblem::Pair(format!("the launcher key given: {e}")))?;
                Authenticator::PairMac {
                    signer: None,
                    pairs: std::sync::Arc::new(pairs),
                    verifier,
                }
            }
            _ => Authenticator::Signed {
                signer: None,
                verifier,
            },
        };
        return Ok((h, Some(a)));
    }
    let data = match key {
        Some(k) => k
            .verify(&e.channel, &e.data)
            .ok_or(HeaderProblem::Unauthentic)?,
        None => &e.data,
    };
    let h = serde_json::from_slice::<RecordedHeader>(data).map_err(|err| {
        let tagged = data.len() >= comms::auth::TAG_LEN
            && serde_json::from_slice::<RecordedHeader>(&data[..data.len() - comms::auth::TAG_LEN])
                .is_ok();
        if key.is_none() && tagged {
            HeaderProblem::Tagged
        } else {
            HeaderProblem::Json(err.to_string())
        }
    })?;
    // An unsigned header claiming a signed run, or one read with a keystore that wants them.
    if matches!(
        h.auth,
        Some(RecordedAuth::Signed { .. } | RecordedAuth::PairMac { .. })
    ) || roster.is_some()
    {
        return Err(HeaderProblem::Unauthentic);
    }
    Ok((h, key.cloned().map(Authenticator::Shared)))
}

pub(super) enum HeaderProblem {
    Unauthentic,
    OtherRoster,
    Tagged,
    Json(String),
    Pair(String),
}

/// A run header found in a recording's events: its channel prefix, the header and the
/// authenticator the rest is checked with ([`header_from`]). For [`crate::follow`], which
/// finds the header as the events come.
pub(crate) fn header_event(
    e: &LogEvent,
    key: Option<&comms::auth::RunKey>,
    roster: Option<&comms::roster::Roster>,
    launcher_key: Option<&comms::roster::SigningKey>,
    run_id: Option<u32>,
) -> Option<(String, RecordedHeader, Option<Authenticator>)> {
    let prefix = e.channel.strip_suffix(RUN_HEADER)?;
    match header_from(e, key, roster, launcher_key) {
        Ok((h, a)) if run_id.is_none() || h.run_id == run_id => Some((prefix.to_owned(), h, a)),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use crate::recording::rebuild_tests::header_for_tests;

    /// A recording made before the events were typed carries version 1 in its header: its
    /// header's fields are the same, so it is read; a version from the future is refused.
    #[test]
    fn recorded_header_versions_are_the_ones_with_these_fields() {
        let mut h = header_for_tests();
        for v in crate::RECORDED_HEADER_VERSIONS {
            h.header.version = v;
            assert_eq!(h.validate(), Ok(()), "version {v}");
        }
        h.header.version = crate::RUNLOG_VERSION + 1;
        assert_eq!(
            h.validate(),
            Err(crate::LogError::Version {
                found: crate::RUNLOG_VERSION + 1
            })
        );
        // A log.json is read in this program's version only.
        h.header.version = 1;
        assert!(h.header.validate().is_err());
    }
}
