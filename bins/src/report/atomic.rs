//! Writing a set of files into a folder as one transaction: either every file gets its new
//! content, or the folder is left as it was (no half-written file, no mix of old and new).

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
