//! All-or-nothing output folders. Every command writes its files into a
//! fresh staging folder beside the destination and moves them into place
//! only when all of them are written, so a write error or a kill midway
//! never leaves a mix of old and new files. The destination's manifest
//! (`.hexafly-files`) lists what the last run wrote; a re-used folder then
//! holds exactly the new run's files, and files the tool did not write are
//! never deleted.

use crate::common::LabError;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The manifest of an output folder: the files the last run wrote.
pub const MANIFEST: &str = ".hexafly-files";

fn werr(path: &Path) -> impl Fn(std::io::Error) -> LabError + '_ {
    move |e| LabError::Write { path: path.to_path_buf(), source: e }
}

/// A staging folder for the output folder `dest`.
#[derive(Debug)]
pub struct Staged {
    dest: PathBuf,
    tmp: PathBuf,
    done: bool,
}

/// Whether `name`, read from a manifest, can be a file this tool wrote
/// into the folder: a plain name (no separator, not `.` or `..`, not
/// hidden, not absolute). Anything else in a manifest is not ours.
fn plain_name(name: &str) -> bool {
    !name.is_empty()
        && !name.starts_with('.')
        && !name.contains(['/', '\\', '\0'])
        && Path::new(name).components().count() == 1
}

/// Rename each of `names` from folder `from` into `to`, stopping at the
/// first failure: the names moved, and how it ended.
fn move_names<'a>(names: &[&'a str], from: &Path, to: &Path) -> (Vec<&'a str>, Result<(), LabError>) {
    let mut moved = Vec::new();
    for &n in names {
        if let Err(e) = std::fs::rename(from.join(n), to.join(n)) {
            return (moved, Err(werr(&to.join(n))(e)));
        }
        moved.push(n);
    }
    (moved, Ok(()))
}

impl Staged {
    /// Create the staging folder (and `dest`'s parents). Fails before any
    /// work when the place cannot be written. An existing `dest` is staged
    /// into from inside (a hidden folder of it, so that every move stays on
    /// its file system, a mount point included).
    pub fn begin(dest: &Path) -> Result<Self, LabError> {
        let name = dest
            .file_name()
            .ok_or_else(|| LabError::Invalid(format!("{}: an output folder needs a name", dest.display())))?
            .to_string_lossy()
            .into_owned();
        if dest.exists() && !dest.is_dir() {
            return Err(LabError::Invalid(format!("{}: exists and is not a folder", dest.display())));
        }
        let parent = match dest.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent).map_err(werr(dest))?;
        let tmp = if dest.is_dir() {
            dest.join(format!(".hexafly-tmp-{}", std::process::id()))
        } else {
            parent.join(format!(".{name}.hexafly-tmp-{}", std::process::id()))
        };
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).map_err(werr(&tmp))?;
        }
        std::fs::create_dir(&tmp).map_err(werr(dest))?;
        Ok(Self { dest: dest.to_path_buf(), tmp, done: false })
    }

    /// The folder to write into.
    pub fn dir(&self) -> &Path {
        &self.tmp
    }

    /// Move the written files into `dest`. A new `dest` is the staging
    /// folder renamed. Into an existing one, the earlier run's files (those
    /// its manifest names that are plain files there) are moved aside, the
    /// new ones moved in, and only then the old ones deleted; a failure on
    /// the way puts everything back. A file or folder the tool did not
    /// write that is named like a new output refuses the commit before
    /// anything moves.
    pub fn commit(mut self) -> Result<(), LabError> {
        let mut names = BTreeSet::new();
        for e in std::fs::read_dir(&self.tmp).map_err(werr(&self.tmp))? {
            names.insert(e.map_err(werr(&self.tmp))?.file_name().to_string_lossy().into_owned());
        }
        let manifest: String = names.iter().map(|n| format!("{n}\n")).collect();
        std::fs::write(self.tmp.join(MANIFEST), manifest).map_err(werr(&self.tmp.join(MANIFEST)))?;
        if !self.dest.exists() {
            std::fs::rename(&self.tmp, &self.dest).map_err(werr(&self.dest))?;
            self.done = true;
            return Ok(());
        }
        // The earlier run's files: plain names of regular files (not links).
        let is_file = |n: &str| std::fs::symlink_metadata(self.dest.join(n)).is_ok_and(|m| m.file_type().is_file());
        let owned: BTreeSet<String> = std::fs::read_to_string(self.dest.join(MANIFEST))
            .map(|t| t.lines().filter(|n| plain_name(n) && is_file(n)).map(str::to_string).collect())
            .unwrap_or_default();
        for n in &names {
            let there = self.dest.join(n);
            if std::fs::symlink_metadata(&there).is_ok() && !owned.contains(n) {
                return Err(LabError::Invalid(format!(
                    "{}: is not a file of an earlier run (not in {MANIFEST}), and this run would write a file of that name; move it or choose another --out",
                    there.display()
                )));
            }
        }
        let aside = self.tmp.join(".earlier");
        std::fs::create_dir(&aside).map_err(werr(&aside))?;
        let mut old: Vec<&str> = owned.iter().map(String::as_str).collect();
        if is_file(MANIFEST) {
            old.push(MANIFEST);
        }
        let (moved_old, mut result) = move_names(&old, &self.dest, &aside);
        let mut moved_new = Vec::new();
        if result.is_ok() {
            let new: Vec<&str> = names.iter().map(String::as_str).chain([MANIFEST]).collect();
            (moved_new, result) = move_names(&new, &self.tmp, &self.dest);
        }
        if let Err(e) = result {
            // Put everything back: the new files into staging, the old ones home.
            for n in moved_new.iter().rev() {
                let _ = std::fs::rename(self.dest.join(n), self.tmp.join(n));
            }
            for n in moved_old.iter().rev() {
                let _ = std::fs::rename(aside.join(n), self.dest.join(n));
            }
            return Err(e);
        }
        self.done = true;
        std::fs::remove_dir_all(&self.tmp).map_err(werr(&self.tmp))
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_dir_all(&self.tmp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("hexafly-output-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn files(d: &Path) -> Vec<String> {
        let mut v: Vec<String> =
            std::fs::read_dir(d).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        v.sort();
        v
    }

    #[test]
    fn a_reused_folder_holds_exactly_the_new_files_and_keeps_foreign_ones() {
        let d = scratch("reuse");
        let out = d.join("o");
        let s = Staged::begin(&out).unwrap();
        std::fs::write(s.dir().join("a.csv"), "1").unwrap();
        std::fs::write(s.dir().join("b.csv"), "1").unwrap();
        s.commit().unwrap();
        assert_eq!(files(&out), [MANIFEST, "a.csv", "b.csv"]);
        // Second run writes only a.csv: b.csv (ours, stale) goes.
        let s = Staged::begin(&out).unwrap();
        std::fs::write(s.dir().join("a.csv"), "2").unwrap();
        s.commit().unwrap();
        assert_eq!(files(&out), [MANIFEST, "a.csv"]);
        assert_eq!(std::fs::read_to_string(out.join("a.csv")).unwrap(), "2");
        // A file the user put there stays.
        std::fs::write(out.join("notes.txt"), "mine").unwrap();
        let s = Staged::begin(&out).unwrap();
        std::fs::write(s.dir().join("c.csv"), "3").unwrap();
        s.commit().unwrap();
        assert_eq!(files(&out), [MANIFEST, "c.csv", "notes.txt"]);
        assert_eq!(files(&d), ["o"], "no staging folder left");
    }

    /// The manifest is not trusted: names with a path, hidden names and
    /// names of folders are never deleted.
    #[test]
    fn a_manifest_naming_files_elsewhere_deletes_nothing_of_them() {
        let d = scratch("manifest");
        let out = d.join("o");
        let victim = d.join("victim");
        std::fs::create_dir_all(&victim).unwrap();
        std::fs::write(victim.join("data.txt"), "keep").unwrap();
        std::fs::create_dir_all(out.join("sub")).unwrap();
        std::fs::write(out.join("sub").join("x"), "keep").unwrap();
        let abs = victim.join("data.txt").display().to_string();
        std::fs::write(out.join(MANIFEST), format!("../victim/data.txt\n{abs}\nsub\n.hidden\n")).unwrap();
        let s = Staged::begin(&out).unwrap();
        std::fs::write(s.dir().join("a.csv"), "1").unwrap();
        s.commit().unwrap();
        assert_eq!(std::fs::read_to_string(victim.join("data.txt")).unwrap(), "keep");
        assert_eq!(std::fs::read_to_string(out.join("sub").join("x")).unwrap(), "keep");
        assert_eq!(files(&out), [MANIFEST, "a.csv", "sub"]);
    }

    /// A folder of the user's named like an output file: refused before
    /// anything moves, the earlier result untouched.
    #[test]
    fn a_foreign_entry_named_like_an_output_refuses_and_keeps_the_earlier_result() {
        let d = scratch("collide");
        let out = d.join("o");
        let s = Staged::begin(&out).unwrap();
        std::fs::write(s.dir().join("a.csv"), "1").unwrap();
        s.commit().unwrap();
        std::fs::create_dir(out.join("table.md")).unwrap();
        let s = Staged::begin(&out).unwrap();
        std::fs::write(s.dir().join("a.csv"), "2").unwrap();
        std::fs::write(s.dir().join("table.md"), "t").unwrap();
        let e = s.commit().unwrap_err().to_string();
        assert!(e.contains("table.md") && e.contains("not a file of an earlier run"), "{e}");
        assert_eq!(std::fs::read_to_string(out.join("a.csv")).unwrap(), "1");
        assert_eq!(files(&out), [MANIFEST, "a.csv", "table.md"], "nothing moved, no staging left");
    }

    #[test]
    fn an_unfinished_run_changes_nothing() {
        let d = scratch("unfinished");
        let out = d.join("o");
        let s = Staged::begin(&out).unwrap();
        std::fs::write(s.dir().join("a.csv"), "1").unwrap();
        s.commit().unwrap();
        let s = Staged::begin(&out).unwrap();
        std::fs::write(s.dir().join("half.csv"), "x").unwrap();
        drop(s); // an error before commit
        assert_eq!(files(&out), [MANIFEST, "a.csv"]);
        assert_eq!(files(&d), ["o"]);
    }
}
