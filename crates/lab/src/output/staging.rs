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

/// The folder `dest` sits in (`.` for a bare name).
fn parent_of(dest: &Path) -> PathBuf {
    match dest.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// The process id in a staging folder's name `…hexafly-tmp-PID`.
fn staging_pid(name: &str, prefix: &str) -> Option<u32> {
    name.strip_prefix(prefix)?.parse().ok()
}

/// Whether process `pid` is running (Linux `/proc`; `None` where that
/// cannot be told, and nothing is cleaned).
fn alive(pid: u32) -> Option<bool> {
    let proc = Path::new("/proc");
    proc.is_dir().then(|| pid == std::process::id() || proc.join(pid.to_string()).exists())
}

/// Put back what a run killed in the middle of its commit left: staging
/// folder `tmp` of output folder `dest`, holding the new files not yet
/// moved, the new manifest while the commit was unfinished, and
/// `.earlier` with the earlier run's files that had been moved aside.
/// Returns what was done, in words.
fn recover(dest: &Path, tmp: &Path) -> Result<String, LabError> {
    let aside = tmp.join(".earlier");
    let unfinished = tmp.join(MANIFEST).is_file();
    let what = if aside.is_dir() && unfinished {
        // The new manifest had not moved in: the earlier result comes
        // back whole. The new files already moved in are the ones the new
        // manifest lists that are in dest and no longer in staging.
        let new: Vec<String> = std::fs::read_to_string(tmp.join(MANIFEST))
            .map_err(werr(&tmp.join(MANIFEST)))?
            .lines()
            .filter(|n| plain_name(n))
            .map(str::to_string)
            .collect();
        for n in &new {
            let (there, staged) = (dest.join(n), tmp.join(n));
            let ours = std::fs::symlink_metadata(&there).is_ok_and(|m| m.file_type().is_file());
            if ours && !staged.exists() {
                std::fs::remove_file(&there).map_err(werr(&there))?;
            }
        }
        for e in std::fs::read_dir(&aside).map_err(werr(&aside))? {
            let name = e.map_err(werr(&aside))?.file_name();
            let to = dest.join(&name);
            std::fs::rename(aside.join(&name), &to).map_err(werr(&to))?;
        }
        "the earlier result, which it had started to replace, is back in place"
    } else if aside.is_dir() {
        "its new result had been moved in whole; the earlier files it kept aside are deleted"
    } else {
        "it had not started to move anything; its partial files are deleted"
    };
    std::fs::remove_dir_all(tmp).map_err(werr(tmp))?;
    Ok(what.to_string())
}

impl Staged {
    /// Find the staging folders of runs into `dest` that were killed (their
    /// process is gone), put back what an interrupted commit had moved, and
    /// delete them; one note per folder, for the user.
    pub fn clean_stale(dest: &Path) -> Result<Vec<String>, LabError> {
        let mut notes = Vec::new();
        let name = dest.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let parent = parent_of(dest);
        // Inside an existing dest, and beside a dest that did not exist yet.
        let places = [(dest.to_path_buf(), ".hexafly-tmp-".to_string()), (parent, format!(".{name}.hexafly-tmp-"))];
        for (dir, prefix) in places {
            let Ok(entries) = std::fs::read_dir(&dir) else { continue };
            for e in entries.flatten() {
                let file = e.file_name().to_string_lossy().into_owned();
                let Some(pid) = staging_pid(&file, &prefix) else { continue };
                let path = dir.join(&file);
                let is_dir = std::fs::symlink_metadata(&path).is_ok_and(|m| m.file_type().is_dir());
                if !is_dir || alive(pid) != Some(false) {
                    continue;
                }
                let what = recover(dest, &path)?;
                notes.push(format!(
                    "{}: cleaned the staging folder of a killed run (process {pid}): {what}",
                    path.display()
                ));
            }
        }
        Ok(notes)
    }

    /// Create the staging folder (and `dest`'s parents), after cleaning up
    /// after runs into `dest` that were killed ([`Staged::clean_stale`],
    /// each note printed to stderr). Fails before any work when the place
    /// cannot be written. An existing `dest` is staged into from inside (a
    /// hidden folder of it, so that every move stays on its file system, a
    /// mount point included).
    pub fn begin(dest: &Path) -> Result<Self, LabError> {
        for note in Self::clean_stale(dest)? {
            eprintln!("note: {note}");
        }
        let name = dest
            .file_name()
            .ok_or_else(|| LabError::Invalid(format!("{}: an output folder needs a name", dest.display())))?
            .to_string_lossy()
            .into_owned();
        if dest.exists() && !dest.is_dir() {
            return Err(LabError::Invalid(format!("{}: exists and is not a folder", dest.display())));
        }
        let parent = parent_of(dest);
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

    /// An earlier result: `a.csv` = "old", `b.csv` = "old", its manifest,
    /// and the user's `notes.txt`.
    fn earlier(out: &Path) {
        std::fs::create_dir_all(out).unwrap();
        for n in ["a.csv", "b.csv"] {
            std::fs::write(out.join(n), "old").unwrap();
        }
        std::fs::write(out.join(MANIFEST), "a.csv\nb.csv\n").unwrap();
        std::fs::write(out.join("notes.txt"), "mine").unwrap();
    }

    /// A process id that no process has (the kernel's limit is 2^22).
    const DEAD: u32 = 4_000_000_000;

    /// A run killed at each point of its commit (new result `a.csv`,
    /// `c.csv`): the next run finds its staging folder, names it, and puts
    /// the earlier result back whole, or keeps the new one if it was
    /// complete; the user's file is never touched and nothing is left.
    #[test]
    fn a_run_killed_mid_commit_is_recovered_by_the_next() {
        let read = |out: &Path, n: &str| std::fs::read_to_string(out.join(n)).unwrap();
        // (what had moved when it was killed, whether the earlier result comes back)
        for stage in 0..5 {
            let d = scratch(&format!("killed-{stage}"));
            let out = d.join("o");
            earlier(&out);
            let tmp = out.join(format!(".hexafly-tmp-{DEAD}"));
            std::fs::create_dir_all(&tmp).unwrap();
            for n in ["a.csv", "c.csv"] {
                std::fs::write(tmp.join(n), "new").unwrap();
            }
            if stage >= 1 {
                std::fs::write(tmp.join(MANIFEST), "a.csv\nc.csv\n").unwrap();
            }
            let aside = tmp.join(".earlier");
            if stage >= 2 {
                // The earlier files moved aside (a.csv only, at stage 2).
                std::fs::create_dir(&aside).unwrap();
                let old: &[&str] = if stage == 2 { &["a.csv"] } else { &["a.csv", "b.csv", MANIFEST] };
                for n in old {
                    std::fs::rename(out.join(n), aside.join(n)).unwrap();
                }
            }
            if stage >= 3 {
                // a.csv of the new result moved in (stage 3), then all of it (stage 4).
                std::fs::rename(tmp.join("a.csv"), out.join("a.csv")).unwrap();
                if stage == 4 {
                    std::fs::rename(tmp.join("c.csv"), out.join("c.csv")).unwrap();
                    std::fs::rename(tmp.join(MANIFEST), out.join(MANIFEST)).unwrap();
                }
            }
            let notes = Staged::clean_stale(&out).unwrap();
            assert_eq!(notes.len(), 1, "stage {stage}: {notes:?}");
            assert!(notes[0].contains(&format!("process {DEAD}")), "{}", notes[0]);
            assert!(!tmp.exists(), "stage {stage}: the staging folder is gone");
            assert_eq!(read(&out, "notes.txt"), "mine");
            if stage == 4 {
                assert_eq!(files(&out), [MANIFEST, "a.csv", "c.csv", "notes.txt"], "stage {stage}");
                assert_eq!((read(&out, "a.csv"), read(&out, "c.csv")), ("new".into(), "new".into()));
            } else {
                assert_eq!(files(&out), [MANIFEST, "a.csv", "b.csv", "notes.txt"], "stage {stage}");
                assert_eq!((read(&out, "a.csv"), read(&out, "b.csv")), ("old".into(), "old".into()));
                assert_eq!(read(&out, MANIFEST), "a.csv\nb.csv\n");
            }
            // And the next run goes through as if nothing had happened.
            let s = Staged::begin(&out).unwrap();
            std::fs::write(s.dir().join("z.csv"), "next").unwrap();
            s.commit().unwrap();
            assert_eq!(files(&out), [MANIFEST, "notes.txt", "z.csv"], "stage {stage}");
        }
    }

    /// A staging folder of a live process (this one) is left alone, and a
    /// folder merely named like one beside a different output is not ours.
    #[test]
    fn live_or_unrelated_staging_folders_are_left_alone() {
        let d = scratch("live");
        let out = d.join("o");
        earlier(&out);
        let mine = out.join(format!(".hexafly-tmp-{}", std::process::id()));
        std::fs::create_dir_all(&mine).unwrap();
        let other = d.join(format!(".p.hexafly-tmp-{DEAD}"));
        std::fs::create_dir_all(&other).unwrap();
        assert!(Staged::clean_stale(&out).unwrap().is_empty());
        assert!(mine.exists() && other.exists());
        // Beside an output that did not exist yet: a killed run's folder is cleaned.
        let fresh = d.join("p");
        let notes = Staged::clean_stale(&fresh).unwrap();
        assert_eq!(notes.len(), 1, "{notes:?}");
        assert!(!other.exists());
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
