//! `cotransport keygen SCENARIO --out DIR`: a keystore for a lab that keeps its keys (one
//! Ed25519 key pair per participant of the scenario's team, its HIL rigs included, and the
//! roster; see [`comms::roster`] and docs/comms.md). Copy the roster and each participant's own key file
//! to its machine; `launch --keys DIR` and each process's `--keys DIR` use them.

use anyhow::{Context, Result};
use std::path::Path;

/// Writes the keystore of `scenario`'s team into `out` and says what it wrote.
pub fn keygen(scenario: &str, out: &Path) -> Result<()> {
    let s = super::load_scenario(scenario)?;
    // The rigs' keys too, so that the same keystore serves `launch --hil`.
    let participants = runtime::channels::hil_participants(s.robots.count);
    let roster = comms::roster::write_keystore(out, &participants)
        .with_context(|| format!("writing the keystore of {}", s.name))?;
    println!(
        "wrote {}/{{{}, {} private keys *.key (mode 0600)}} for {} ({} robots)",
        out.display(),
        comms::roster::ROSTER_FILE,
        roster.file().participants.len(),
        s.name,
        s.robots.count
    );
    Ok(())
}
