//! Rebuilding a recording without a run header (a team on hardware recorded with `lcm-logger`):
//! its channel prefix and authenticator taken from the recording itself, its description from
//! the scenario ([`crate::hardware::header_from_scenario`]), and what the log then lacks. It lives
//! under the rebuild, which alone calls it, rather than in [`crate::hardware`]: that module
//! builds the scenario's description from the rebuild's types, so with these functions there the
//! two modules would each need the other.

use super::{LogEvent, RebuildOptions, RecordedHeader, RecordingError};
use comms::auth::Authenticator;
use runtime::channels;

/// The channel prefix, description and authenticator of a recording without a run header:
/// the prefix of its first tracking frame; signatures checked against `opts.roster` for
/// `opts.run`, or tags against `opts.key`.
pub(super) fn adopt(
    events: &[LogEvent],
    path: &str,
    without: &RecordedHeader,
    opts: &RebuildOptions<'_>,
) -> Result<(String, RecordedHeader, Option<Authenticator>), RecordingError> {
    let prefix = events
        .iter()
        .find_map(|e| e.channel.strip_suffix(channels::TRACKING))
        .ok_or_else(|| RecordingError::NoTracking {
            path: path.to_owned(),
        })?;
    let auth = match (opts.roster, opts.run, opts.key) {
        (Some(r), Some(run), _) => Some(per_participant(events, path, prefix, r, run, opts)?),
        (Some(_), None, _) => {
            return Err(RecordingError::RunIdNeeded {
                path: path.to_owned(),
            });
        }
        (None, _, Some(k)) => Some(Authenticator::Shared(k.clone())),
        (None, _, None) => None,
    };
    without.validate().map_err(|e| RecordingError::BadHeader {
        path: path.to_owned(),
        reason: format!("the scenario's description: {e}"),
    })?;
    Ok((prefix.to_owned(), without.clone(), auth))
}

/// How a recording without a run header was authenticated per participant: with pair MACs
/// when the launcher's key is given and the first tracking frame verifies with it, else with
/// Ed25519 signatures (nothing names the mode without a header; a frame that verifies settles
/// it, and either check refuses what no participant sent).
fn per_participant(
    events: &[LogEvent],
    path: &str,
    prefix: &str,
    roster: &comms::roster::Roster,
    run: comms::signed::RunId,
    opts: &RebuildOptions<'_>,
) -> Result<Authenticator, RecordingError> {
    let r = std::sync::Arc::new(roster.clone());
    let verifier = comms::signed::Verifier::new(r.clone(), run);
    if let Some(key) = opts.launcher_key {
        let pairs = comms::pairmac::PairKeys::new(r, channels::LAUNCHER_PARTICIPANT, key, run)
            .map_err(|e| RecordingError::PairKeys {
                path: path.to_owned(),
                reason: format!("the launcher key given: {e}"),
            })?;
        let channel = format!("{prefix}{}", channels::TRACKING);
        let first = events.iter().find(|e| e.channel == channel);
        if first.is_some_and(|e| pairs.open(&e.channel, &e.data).is_ok()) {
            return Ok(Authenticator::PairMac {
                signer: None,
                pairs: std::sync::Arc::new(pairs),
                verifier,
            });
        }
    }
    Ok(Authenticator::Signed {
        signer: None,
        verifier,
    })
}

/// What a hardware run's log lacks, each with what it costs the report, given the tracking
/// frames used and how many of them did not see the object.
pub(super) fn lacks(frames: u64, unseen: u64) -> Vec<String> {
    vec![
        format!(
            "the simulator's truth (WORLD_TRUTH): object and robot poses, the path error, \
             trajectories and snapshots are the motion capture's, with its noise, latency and \
             dropouts ({unseen} of {frames} tracking frames did not see the object and give no \
             sample; a robot not seen has no pose in its sample)"
        ),
        "a run header (RUN_HEADER): the path, object, team and limits are the scenario \
         file's; the seed and organizer were not recorded"
            .into(),
        "the robots' sensor and wheel channels (they stay inside each robot on hardware): no \
         raw load-cell or wheel data"
            .into(),
        "the object's true friction (μ m g): the identified load, if drawn, has no truth beside \
         it"
        .into(),
    ]
}
