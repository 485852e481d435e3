//! Writing a set of files into a folder as one transaction: either every file gets its new
//! content, or the folder is left as it was (no half-written file, no mix of old and new) —
//! and, for outputs that grow over a whole run (`launch`'s recording and process logs), a
//! folder built aside and swapped in whole ([`StagedDir`]).

use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// Writes every `(file name, content)` into `dir`, all or nothing.
///
/// Each file is first written to a hidden `.NAME.tmp` beside its target; only when all of them
/// are on disk are they renamed into place, each old file being kept as `.NAME.old` until the
/// last rename succeeded. On any error the new files and temporaries are removed, the old files
/// restored, and `dir` itself removed again if this call created it.
pub fn write_files_atomically(dir: &Path, files: &[(&str, &[u8])]) -> io::Result<()> {
    let created = !dir.exists();
    if created {
        fs::create_dir_all(dir)?;
    }
    let result = write_then_swap(dir, files);
    if result.is_err() && created {
        // Best effort: the folder only holds what this call put there, which is already undone.
        let _ = fs::remove_dir(dir);
    }
    result
}

/// A folder written as one transaction: its contents are built in a hidden staging folder beside
/// the destination (`.NAME.stage-PID.tmp`) and [`StagedDir::commit`] swaps it in as a whole,
/// replacing a previous destination. Dropped without a commit, the staging folder is removed and
/// the destination is left exactly as it was.
#[derive(Debug)]
pub struct StagedDir {
    staging: PathBuf,
    dest: PathBuf,
    committed: bool,
}

impl StagedDir {
    /// An empty staging folder for `dest` (whose parent is created if missing).
    pub fn new(dest: &Path) -> io::Result<Self> {
        let name = dest.file_name().ok_or_else(|| {
            io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("{} names no folder", dest.display()),
            )
        })?;
        let parent = match dest.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        fs::create_dir_all(&parent)?;
        let staging = parent.join(format!(
            ".{}.stage-{}.tmp",
            name.to_string_lossy(),
            std::process::id()
        ));
        if staging.exists() {
            // Left by an earlier process with this pid that did not finish.
            fs::remove_dir_all(&staging)?;
        }
        fs::create_dir(&staging)?;
        Ok(Self {
            staging,
            dest: dest.to_path_buf(),
            committed: false,
        })
    }

    /// Where to write the contents.
    pub fn path(&self) -> &Path {
        &self.staging
    }

    /// Moves the staged folder into place: a previous destination is moved aside first and
    /// removed once the new one is in place, or put back if the move fails.
    pub fn commit(mut self) -> io::Result<()> {
        let old = self.staging.with_extension("old");
        let had_old = self.dest.exists();
        if had_old {
            fs::rename(&self.dest, &old)?;
        }
        if let Err(e) = fs::rename(&self.staging, &self.dest) {
            if had_old {
                let _ = fs::rename(&old, &self.dest);
            }
            return Err(e);
        }
        self.committed = true;
        if had_old {
            if old.is_dir() {
                fs::remove_dir_all(&old)?;
            } else {
                fs::remove_file(&old)?;
            }
        }
        Ok(())
    }
}

impl Drop for StagedDir {
    fn drop(&mut self) {
        if !self.committed {
            // Best effort: nothing of an unfinished folder is kept.
            let _ = fs::remove_dir_all(&self.staging);
        }
    }
}

fn sibling(dir: &Path, name: &str, suffix: &str) -> PathBuf {
    dir.join(format!(".{name}.{suffix}"))
}

fn write_then_swap(dir: &Path, files: &[(&str, &[u8])]) -> io::Result<()> {
    let mut temporaries = Vec::new();
    for (name, content) in files {
        let tmp = sibling(dir, name, "tmp");
        let written = fs::File::create(&tmp).and_then(|mut f| {
            f.write_all(content)?;
            f.sync_all()
        });
        if tmp.exists() {
            temporaries.push(tmp.clone());
        }
        if let Err(e) = written {
            remove_all(&temporaries);
            return Err(e);
        }
    }

    // (target, backup of the old file if there was one) for every file already swapped in.
    let mut swapped: Vec<(PathBuf, Option<PathBuf>)> = Vec::new();
    for (name, _) in files {
        let target = dir.join(name);
        let tmp = sibling(dir, name, "tmp");
        let step = (|| {
            let backup = if target.is_file() {
                let old = sibling(dir, name, "old");
                fs::rename(&target, &old)?;
                Some(old)
            } else {
                None
            };
            match fs::rename(&tmp, &target) {
                Ok(()) => Ok(backup),
                Err(e) => {
                    if let Some(old) = &backup {
                        let _ = fs::rename(old, &target);
                    }
                    Err(e)
                }
            }
        })();
        match step {
            Ok(backup) => swapped.push((target, backup)),
            Err(e) => {
                for (target, backup) in swapped.iter().rev() {
                    let _ = fs::remove_file(target);
                    if let Some(old) = backup {
                        let _ = fs::rename(old, target);
                    }
                }
                remove_all(&temporaries);
                return Err(e);
            }
        }
    }
    for (_, backup) in swapped {
        if let Some(old) = backup {
            let _ = fs::remove_file(old);
        }
    }
    Ok(())
}

fn remove_all(paths: &[PathBuf]) {
    for p in paths {
        let _ = fs::remove_file(p);
    }
}

#[cfg(test)]
mod staged_dir_tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_commit_replaces_the_previous_folder_as_a_whole() {
        let root = tempfile::tempdir().unwrap();
        let dest = root.path().join("run");
        fs::create_dir(&dest).unwrap();
        fs::write(dest.join("stale.json"), "old").unwrap();
        let staged = StagedDir::new(&dest).unwrap();
        fs::write(staged.path().join("new.json"), "new").unwrap();
        // Until the commit the destination is untouched.
        assert_eq!(names(&dest), ["stale.json"]);
        staged.commit().unwrap();
        assert_eq!(names(&dest), ["new.json"]);
        assert_eq!(names(root.path()), ["run"]);
    }

    #[test]
    fn without_a_commit_nothing_changes_and_nothing_is_left() {
        let root = tempfile::tempdir().unwrap();
        let dest = root.path().join("run");
        fs::create_dir(&dest).unwrap();
        fs::write(dest.join("run.lcmlog"), vec![7u8; 4096]).unwrap();
        {
            let staged = StagedDir::new(&dest).unwrap();
            fs::write(staged.path().join("run.lcmlog"), b"truncated").unwrap();
        }
        assert_eq!(fs::read(dest.join("run.lcmlog")).unwrap(), vec![7u8; 4096]);
        assert_eq!(names(root.path()), ["run"]);
        // And a destination that did not exist does not appear.
        let fresh = root.path().join("fresh");
        drop(StagedDir::new(&fresh).unwrap());
        assert_eq!(names(root.path()), ["run"]);
    }
}
