//! A run's roster (who may speak under which bus ids, with which public key) and the keystore
//! folder that holds it with the participants' private keys (docs/comms.md,
//! "Authentication").
//!
//! A keystore is a folder with `roster.json` (public: participant names, their bus ids, their
//! Ed25519 public keys in hex) and one `NAME.key` per participant (its 32-byte secret seed in
//! hex, readable by its owner only). On a lab's machines each process needs the roster and its
//! own key file only. A private key file that others can read is refused, as ssh refuses one.

use crate::bus::RobotId;
pub use ed25519_dalek::SigningKey;
use ed25519_dalek::VerifyingKey;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The roster's file name in a keystore.
pub const ROSTER_FILE: &str = "roster.json";
/// The roster format's version.
const VERSION: u32 = 1;
/// Largest roster or key file read, bytes (refuses a wrong path early).
const MAX_FILE: u64 = 1 << 20;
/// Most participants a roster may list.
const MAX_PARTICIPANTS: usize = 256;

/// One participant as the roster lists it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RosterEntry {
    /// Its name (`world`, `robot-0`, `organizer-0`, `launcher`, …): its key file's stem.
    pub name: String,
    /// The bus ids it sends under.
    pub ids: Vec<RobotId>,
    /// Its Ed25519 public key, 64 hex digits.
    pub public_key: String,
}

/// The roster as stored: what is recorded in a run's header too.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RosterFile {
    /// Format version (1).
    pub version: u32,
    /// The participants.
    pub participants: Vec<RosterEntry>,
}

/// Why a roster or keystore could not be used.
#[derive(Debug, Error)]
pub enum RosterError {
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The roster is not valid.
    #[error("roster {}: {reason}", path.display())]
    Invalid {
        /// The file (or `<recorded>` for a run header's).
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A private key file others can read or write.
    #[error(
        "{} is accessible by others (mode {mode:04o}): a private key must be readable by its owner only; run `chmod 600 {}`",
        path.display(),
        path.display()
    )]
    Exposed {
        /// The key file.
        path: PathBuf,
        /// Its permission bits.
        mode: u32,
    },
    /// A private key file that holds no key.
    #[error("{}: not a private key (expected 64 hexadecimal digits)", path.display())]
    BadKey {
        /// The key file.
        path: PathBuf,
    },
    /// A private key that is not the roster's key of its participant.
    #[error(
        "{}: its public key is not the one the roster lists for {name} (a key of another keystore?)",
        path.display()
    )]
    Mismatch {
        /// The key file.
        path: PathBuf,
        /// The participant.
        name: String,
    },
    /// The roster has no such participant.
    #[error("the roster {} lists no participant {name:?}", path.display())]
    NoParticipant {
        /// The roster.
        path: PathBuf,
        /// The participant looked for.
        name: String,
    },
    /// The keystore folder already holds a roster.
    #[error("{} already holds a keystore: choose another folder (keys are never overwritten)", path.display())]
    Exists {
        /// The folder.
        path: PathBuf,
    },
    /// The system's random source failed.
    #[error("no randomness for a key: {0}")]
    Random(String),
}

/// A run's roster, checked and indexed by bus id.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Roster {
    file: RosterFile,
    keys: Vec<VerifyingKey>,
    by_id: BTreeMap<RobotId, usize>,
}

impl Roster {
    /// Checks a stored roster: version, names (`[a-z0-9-]`, unique), ids (not shared between
    /// participants), keys (valid Ed25519 points).
    pub fn from_file(file: RosterFile, path: &Path) -> Result<Self, RosterError> {
        let bad = |reason: String| RosterError::Invalid {
            path: path.to_path_buf(),
            reason,
        };
        if file.version != VERSION {
            return Err(bad(format!(
                "version {} (this build reads {VERSION})",
                file.version
            )));
        }
        if file.participants.is_empty() || file.participants.len() > MAX_PARTICIPANTS {
            return Err(bad(format!(
                "{} participants (1 to {MAX_PARTICIPANTS} expected)",
                file.participants.len()
            )));
        }
        let mut keys = Vec::new();
        let mut by_id = BTreeMap::new();
        let mut names = std::collections::BTreeSet::new();
        for (i, p) in file.participants.iter().enumerate() {
            let name_ok = !p.name.is_empty()
                && p.name.len() <= 64
                && p.name
                    .bytes()
                    .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'-');
            if !name_ok {
                return Err(bad(format!(
                    "participant name {:?}: use 1 to 64 of a-z, 0-9 and -",
                    p.name
                )));
            }
            if !names.insert(p.name.clone()) {
                return Err(bad(format!("participant {:?} listed twice", p.name)));
            }
            if p.ids.is_empty() {
                return Err(bad(format!("participant {:?} has no bus id", p.name)));
            }
            for &id in &p.ids {
                if let Some(j) = by_id.insert(id, i) {
                    return Err(bad(format!(
                        "bus id {id} belongs to both {:?} and {:?}",
                        file.participants[j].name, p.name
                    )));
                }
            }
            let mut b = [0u8; 32];
            hex::decode_to_slice(&p.public_key, &mut b)
                .ok()
                .and_then(|()| VerifyingKey::from_bytes(&b).ok())
                .map(|k| keys.push(k))
                .ok_or_else(|| {
                    bad(format!(
                        "the public key of {:?} is not 64 hex digits of an Ed25519 key",
                        p.name
                    ))
                })?;
        }
        Ok(Self { file, keys, by_id })
    }

    /// A roster of `(name, ids, public key)`.
    pub fn from_keys(
        entries: Vec<(String, Vec<RobotId>, VerifyingKey)>,
    ) -> Result<Self, RosterError> {
        let file = RosterFile {
            version: VERSION,
            participants: entries
                .into_iter()
                .map(|(name, ids, k)| RosterEntry {
                    name,
                    ids,
                    public_key: hex::encode(k.as_bytes()),
                })
                .collect(),
        };
        Self::from_file(file, Path::new("<new>"))
    }

    /// Reads `roster.json` of keystore `dir` (or the file `dir` itself).
    pub fn load(dir: &Path) -> Result<Self, RosterError> {
        let path = if dir.is_dir() {
            dir.join(ROSTER_FILE)
        } else {
            dir.to_path_buf()
        };
        let bytes = read_bounded(&path)?;
        let file: RosterFile =
            serde_json::from_slice(&bytes).map_err(|e| RosterError::Invalid {
                path: path.clone(),
                reason: e.to_string(),
            })?;
        Self::from_file(file, &path)
    }

    /// The stored form.
    pub fn file(&self) -> &RosterFile {
        &self.file
    }

    /// The public key of the participant speaking under bus id `id`.
    pub fn key_of(&self, id: RobotId) -> Option<&VerifyingKey> {
        self.by_id.get(&id).map(|&i| &self.keys[i])
    }

    /// The name of the participant speaking under bus id `id`.
    pub fn name_of(&self, id: RobotId) -> Option<&str> {
        self.by_id
            .get(&id)
            .map(|&i| self.file.participants[i].name.as_str())
    }

    /// The roster index of the participant speaking under bus id `id` (its slot in a
    /// packet's pair-MAC trailer, [`crate::pairmac`]).
    pub fn index_of(&self, id: RobotId) -> Option<usize> {
        self.by_id.get(&id).copied()
    }

    /// How many participants the roster lists.
    pub fn len(&self) -> usize {
        self.keys.len()
    }

    /// True when the roster lists nobody (never, for a checked roster).
    pub fn is_empty(&self) -> bool {
        self.keys.is_empty()
    }

    /// The name and public key of the participant at roster index `i` (`i < len()`).
    pub fn at(&self, i: usize) -> (&str, &VerifyingKey) {
        (self.file.participants[i].name.as_str(), &self.keys[i])
    }

    /// Participant `name`'s roster index, entry and public key.
    pub fn participant(&self, name: &str) -> Option<(usize, &RosterEntry, &VerifyingKey)> {
        let i = self.file.participants.iter().position(|p| p.name == name)?;
        Some((i, &self.file.participants[i], &self.keys[i]))
    }

    /// The entry of participant `name`.
    pub fn entry(&self, name: &str) -> Option<(&RosterEntry, &VerifyingKey)> {
        let i = self.file.participants.iter().position(|p| p.name == name)?;
        Some((&self.file.participants[i], &self.keys[i]))
    }
}

fn read_bounded(path: &Path) -> Result<Vec<u8>, RosterError> {
    let io = |source| RosterError::Io {
        path: path.to_path_buf(),
        source,
    };
    let len = std::fs::metadata(path).map_err(io)?.len();
    if len > MAX_FILE {
        return Err(RosterError::Invalid {
            path: path.to_path_buf(),
            reason: format!("{len} bytes: not a roster or key file"),
        });
    }
    std::fs::read(path).map_err(io)
}

/// The key file of participant `name` in keystore `dir`.
pub fn key_path(dir: &Path, name: &str) -> PathBuf {
    dir.join(format!("{name}.key"))
}

/// Reads participant `name`'s private key from keystore `dir` and checks it against the
/// roster: refused when others may read or write the file (mode & 0o077 ≠ 0), when it holds no
/// key, or when its public half is not the roster's.
pub fn load_private(dir: &Path, roster: &Roster, name: &str) -> Result<SigningKey, RosterError> {
    use std::os::unix::fs::PermissionsExt;
    let path = key_path(dir, name);
    let meta = std::fs::metadata(&path).map_err(|source| RosterError::Io {
        path: path.clone(),
        source,
    })?;
    let mode = meta.permissions().mode() & 0o7777;
    if mode & 0o077 != 0 {
        return Err(RosterError::Exposed { path, mode });
    }
    let bytes = read_bounded(&path)?;
    let mut seed = [0u8; 32];
    hex::decode_to_slice(bytes.trim_ascii(), &mut seed)
        .map_err(|_| RosterError::BadKey { path: path.clone() })?;
    let key = SigningKey::from_bytes(&seed);
    let (_, public) = roster
        .entry(name)
        .ok_or_else(|| RosterError::NoParticipant {
            path: dir.join(ROSTER_FILE),
            name: name.to_owned(),
        })?;
    if key.verifying_key() != *public {
        return Err(RosterError::Mismatch {
            path,
            name: name.to_owned(),
        });
    }
    Ok(key)
}

/// A fresh key from the operating system's random source.
pub fn new_key() -> Result<SigningKey, RosterError> {
    let mut seed = [0u8; 32];
    getrandom::fill(&mut seed).map_err(|e| RosterError::Random(e.to_string()))?;
    Ok(SigningKey::from_bytes(&seed))
}

/// Writes a new keystore into `dir` (created with mode 0700 if missing; refused if it already
/// holds a roster): a fresh key pair per participant `(name, ids)`, private keys with mode
/// 0600, and the roster. Returns the roster.
pub fn write_keystore(
    dir: &Path,
    participants: &[(String, Vec<RobotId>)],
) -> Result<Roster, RosterError> {
    use std::io::Write;
    use std::os::unix::fs::{DirBuilderExt, OpenOptionsExt};
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| RosterError::Io { path, source }
    };
    if dir.join(ROSTER_FILE).exists() {
        return Err(RosterError::Exists {
            path: dir.to_path_buf(),
        });
    }
    std::fs::DirBuilder::new()
        .recursive(true)
        .mode(0o700)
        .create(dir)
        .map_err(io(dir))?;
    let mut entries = Vec::new();
    let mut secrets = Vec::new();
    for (name, ids) in participants {
        let k = new_key()?;
        entries.push((name.clone(), ids.clone(), k.verifying_key()));
        secrets.push((name, k));
    }
    let roster = Roster::from_keys(entries)?;
    for (name, k) in secrets {
        let path = key_path(dir, name);
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .mode(0o600)
            .open(&path)
            .map_err(io(&path))?;
        writeln!(f, "{}", hex::encode(k.to_bytes())).map_err(io(&path))?;
    }
    let path = dir.join(ROSTER_FILE);
    let json = serde_json::to_vec_pretty(roster.file()).map_err(|e| RosterError::Invalid {
        path: path.clone(),
        reason: e.to_string(),
    })?;
    std::fs::write(&path, json).map_err(io(&path))?;
    Ok(roster)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::PermissionsExt;

    fn team() -> Vec<(String, Vec<RobotId>)> {
        vec![
            ("world".into(), vec![2000]),
            ("robot-0".into(), vec![100, 1000]),
            ("organizer-0".into(), vec![0]),
        ]
    }

    #[test]
    fn a_keystore_round_trips_and_its_keys_match_the_roster() {
        let dir = tempfile::tempdir().unwrap();
        let ks = dir.path().join("keys");
        let r = write_keystore(&ks, &team()).unwrap();
        assert_eq!(Roster::load(&ks).unwrap(), r);
        assert_eq!(r.name_of(1000), Some("robot-0"));
        assert_eq!(r.name_of(1), None);
        let mode = std::fs::metadata(&ks).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o700);
        for (name, _) in team() {
            let k = load_private(&ks, &r, &name).unwrap();
            assert_eq!(&k.verifying_key(), r.entry(&name).unwrap().1);
        }
        // Never overwritten.
        assert!(matches!(
            write_keystore(&ks, &team()),
            Err(RosterError::Exists { .. })
        ));
        // Another keystore's key for the same name is named as such.
        let other = dir.path().join("other");
        write_keystore(&other, &team()).unwrap();
        std::fs::copy(key_path(&other, "world"), key_path(&ks, "world")).unwrap();
        let e = load_private(&ks, &r, "world").unwrap_err();
        assert!(matches!(e, RosterError::Mismatch { .. }), "{e}");
        let e = load_private(&ks, &r, "robot-9").unwrap_err();
        assert!(matches!(e, RosterError::Io { .. }), "{e}");
    }

    #[test]
    fn a_key_file_others_can_read_is_refused_with_the_reason() {
        let dir = tempfile::tempdir().unwrap();
        let r = write_keystore(dir.path(), &team()).unwrap();
        let p = key_path(dir.path(), "robot-0");
        for mode in [0o644, 0o640, 0o604, 0o620, 0o602] {
            std::fs::set_permissions(&p, std::fs::Permissions::from_mode(mode)).unwrap();
            let e = load_private(dir.path(), &r, "robot-0").unwrap_err();
            assert!(
                matches!(e, RosterError::Exposed { mode: m, .. } if m == mode),
                "{e}"
            );
            let msg = e.to_string();
            assert!(
                msg.contains(&format!("{mode:04o}")) && msg.contains("chmod 600"),
                "{msg}"
            );
        }
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o400)).unwrap();
        load_private(dir.path(), &r, "robot-0").unwrap();
        std::fs::write(dir.path().join("junk.key"), "nothex\n").unwrap();
        std::fs::set_permissions(
            dir.path().join("junk.key"),
            std::fs::Permissions::from_mode(0o600),
        )
        .unwrap();
        assert!(matches!(
            load_private(dir.path(), &r, "junk"),
            Err(RosterError::BadKey { .. })
        ));
    }

    #[test]
    fn bad_rosters_are_refused_naming_the_fault() {
        let k = new_key().unwrap().verifying_key();
        let e = Roster::from_keys(vec![("a".into(), vec![1], k), ("b".into(), vec![2, 1], k)])
            .unwrap_err();
        assert!(e.to_string().contains("bus id 1 belongs to both"), "{e}");
        let e = Roster::from_keys(vec![("A b".into(), vec![1], k)]).unwrap_err();
        assert!(e.to_string().contains("participant name"), "{e}");
        let e = Roster::from_keys(vec![("a".into(), vec![], k)]).unwrap_err();
        assert!(e.to_string().contains("no bus id"), "{e}");
        let mut f = Roster::from_keys(vec![("a".into(), vec![1], k)])
            .unwrap()
            .file()
            .clone();
        f.participants[0].public_key = "00".repeat(31);
        let e = Roster::from_file(f.clone(), Path::new("r.json")).unwrap_err();
        assert!(e.to_string().contains("public key"), "{e}");
        f.participants[0].public_key = hex::encode(k.as_bytes());
        f.version = 2;
        assert!(Roster::from_file(f, Path::new("r.json")).is_err());
    }
}
