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

impl Staged {
    /// Create the staging folder (and `dest`'s parents). Fails before any
    /// work when the place cannot be written.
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
        let tmp = parent.join(format!(".{name}.hexafly-tmp-{}", std::process::id()));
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

    /// Move the written files into `dest`. When `dest` is new or holds only
    /// files of an earlier run, the whole folder is swapped by two renames;
    /// otherwise the earlier run's files are removed and the new ones moved
    /// in beside the foreign ones.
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
        let owned: BTreeSet<String> = std::fs::read_to_string(self.dest.join(MANIFEST))
            .map(|t| t.lines().map(str::to_string).collect())
            .unwrap_or_default();
        let mut foreign = false;
        for e in std::fs::read_dir(&self.dest).map_err(werr(&self.dest))? {
            let n = e.map_err(werr(&self.dest))?.file_name().to_string_lossy().into_owned();
            foreign |= n != MANIFEST && !owned.contains(&n);
        }
        if !foreign {
            let old = self.tmp.with_extension("old");
            std::fs::rename(&self.dest, &old).map_err(werr(&self.dest))?;
            std::fs::rename(&self.tmp, &self.dest).map_err(werr(&self.dest))?;
            self.done = true;
            return std::fs::remove_dir_all(&old).map_err(werr(&old));
        }
        for n in &owned {
            match std::fs::remove_file(self.dest.join(n)) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(werr(&self.dest.join(n))(e)),
                _ => {}
            }
        }
        for n in names.iter().map(String::as_str).chain([MANIFEST]) {
            std::fs::rename(self.tmp.join(n), self.dest.join(n)).map_err(werr(&self.dest.join(n)))?;
        }
        self.done = true;
        std::fs::remove_dir(&self.tmp).map_err(werr(&self.tmp))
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
