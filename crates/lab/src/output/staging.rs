//! All-or-nothing output folders. Every command writes its files into a
//! fresh staging folder beside the destination and moves them into place
//! only when all of them are written, so a write error or a kill midway
//! never leaves a mix of old and new files. The destination's manifest
//! (`.hexafly-files`) lists what the last run wrote; a re-used folder then
//! holds exactly the new run's files, and files the tool did not write are
//! never deleted.

use crate::common::{is_sha256_hex, sha256_file, LabError};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard, PoisonError};

/// This process's staging folders that have not been committed or dropped,
/// for [`abandon_staging`]. A commit holds the lock while it moves files.
static LIVE: Mutex<Vec<(PathBuf, PathBuf)>> = Mutex::new(Vec::new());

fn live() -> MutexGuard<'static, Vec<(PathBuf, PathBuf)>> {
    LIVE.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Delete this process's staging folders, for a handler of SIGINT or
/// SIGTERM that exits right after: an interrupted run leaves its `--out`
/// as it was and nothing beside it. A commit under way finishes first (it
/// holds the registry), so the output is the old result or the new one,
/// never a mix. Returns each staging folder deleted, with its `--out`.
pub fn abandon_staging() -> Vec<(PathBuf, PathBuf)> {
    let mut live = live();
    let gone = live.drain(..).filter(|(tmp, _)| std::fs::remove_dir_all(tmp).is_ok()).collect();
    // Held until the process exits: no new staging folder, no commit.
    std::mem::forget(live);
    gone
}

/// The manifest of an output folder: the files the last run wrote, a line
/// each, `SHA256  NAME` (the `sha256sum` format). A name counts as the last
/// run's only when the file there still has that hash: a manifest written
/// or edited by anyone else (a name without its hash, a wrong one, a file
/// changed since) claims nothing, and nothing it names is moved or deleted.
pub const MANIFEST: &str = ".hexafly-files";

/// The `(hash, name)` entries of a manifest's text; lines of another form
/// are skipped.
fn entries(text: &str) -> Vec<(&str, &str)> {
    text.lines()
        .filter_map(|l| {
            let (hash, name) = l.split_once("  ")?;
            is_sha256_hex(hash).then_some((hash, name))
        })
        .collect()
}

/// The names of `manifest` (in folder `dir`) that are this tool's: plain
/// names of regular files (not links) whose content has the listed hash.
fn owned_in(dir: &Path, manifest: &str) -> BTreeSet<String> {
    entries(manifest)
        .into_iter()
        .filter(|(hash, name)| {
            let path = dir.join(name);
            plain_name(name)
                && std::fs::symlink_metadata(&path).is_ok_and(|m| m.file_type().is_file())
                && sha256_file(&path).is_ok_and(|h| h == *hash)
        })
        .map(|(_, name)| name.to_string())
        .collect()
}

/// The files of folder `dir` that its manifest (a regular file, not a
/// link) owns ([`owned_in`]); none without one.
fn owned(dir: &Path) -> BTreeSet<String> {
    let manifest = dir.join(MANIFEST);
    match std::fs::symlink_metadata(&manifest) {
        Ok(m) if m.file_type().is_file() => {
            owned_in(dir, &String::from_utf8_lossy(&std::fs::read(&manifest).unwrap_or_default()))
        }
        _ => BTreeSet::new(),
    }
}

/// Why the manifest of folder `dir` cannot be one this tool wrote, if it
/// cannot: every line it writes is a SHA-256 (or `-` for a folder), two
/// spaces and a plain name ([`plain_name`]), in UTF-8. A manifest that
/// names a path or holds anything else was written by someone else, and the
/// folder is not this tool's output. `None` without a manifest.
fn manifest_fault(dir: &Path) -> Option<String> {
    let path = dir.join(MANIFEST);
    if !std::fs::symlink_metadata(&path).is_ok_and(|m| m.file_type().is_file()) {
        return None;
    }
    let Ok(bytes) = std::fs::read(&path) else {
        return Some(format!("{}: cannot be read", path.display()));
    };
    let Ok(text) = std::str::from_utf8(&bytes) else {
        return Some(format!("{}: is not UTF-8, so hexafly did not write it", path.display()));
    };
    text.lines().enumerate().find_map(|(i, line)| {
        let ok = line
            .split_once("  ")
            .is_some_and(|(hash, name)| (hash == "-" || is_sha256_hex(hash)) && plain_name(name));
        (!ok).then(|| {
            let shown: String = line.chars().take(80).collect();
            let cut = if shown.len() < line.len() { "…" } else { "" };
            format!(
                "{}: line {} (`{}{cut}`) is not one hexafly writes (a SHA-256 or `-`, two spaces and a plain file name, no path), so this folder is not hexafly's output: move it away or choose another --out",
                path.display(),
                i + 1,
                shown.escape_debug(),
            )
        })
    })
}

/// What in the existing folder `dest` is not this tool's: every entry but
/// its manifest (a regular file), the files the manifest owns ([`owned`])
/// and this process's own staging folder `own_tmp`. A live run's staging
/// folder counts as foreign: two runs into one folder at once are refused.
/// Sorted.
fn foreign_entries(dest: &Path, own_tmp: &str) -> Result<Vec<String>, LabError> {
    let owned = owned(dest);
    let mut foreign = Vec::new();
    for e in std::fs::read_dir(dest).map_err(werr(dest))? {
        let e = e.map_err(werr(dest))?;
        let n = e.file_name().to_string_lossy().into_owned();
        let is_manifest = n == MANIFEST && e.file_type().is_ok_and(|t| t.is_file());
        if !(is_manifest || n == own_tmp || owned.contains(&n)) {
            foreign.push(n);
        }
    }
    foreign.sort();
    Ok(foreign)
}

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
        // manifest lists that are in dest, with their hash, and no longer
        // in staging.
        let text = std::fs::read_to_string(tmp.join(MANIFEST)).map_err(werr(&tmp.join(MANIFEST)))?;
        for n in &owned_in(dest, &text) {
            let there = dest.join(n);
            if !tmp.join(n).exists() {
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

/// Whether file `name` of folder `dir` is as this tool wrote it: the
/// folder's manifest is well-formed and lists it with its current SHA-256.
/// For inputs that are an earlier result (a campaign shard): a hand edit or
/// a damaged copy shows.
pub fn written_by_hexafly(dir: &Path, name: &str) -> bool {
    manifest_fault(dir).is_none() && owned(dir).contains(name)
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
        let own_tmp = format!(".hexafly-tmp-{}", std::process::id());
        let existing = dest.is_dir();
        if existing {
            if let Some(fault) = manifest_fault(dest) {
                return Err(LabError::Invalid(fault));
            }
            let foreign = foreign_entries(dest, &own_tmp)?;
            if !foreign.is_empty() {
                let shown: Vec<String> = foreign.iter().take(5).map(|n| format!("`{n}`")).collect();
                let more = if foreign.len() > 5 { format!(" and {} more", foreign.len() - 5) } else { String::new() };
                return Err(LabError::Invalid(format!(
                    "{}: holds {}{more}, which no earlier run of hexafly wrote there ({MANIFEST} does not list {} with its SHA-256); an output folder must be new, empty or hexafly's own earlier result: move {} away or choose another --out",
                    dest.display(),
                    shown.join(", "),
                    if foreign.len() == 1 { "it" } else { "each" },
                    if foreign.len() == 1 { "it" } else { "them" },
                )));
            }
        }
        let parent = parent_of(dest);
        // A new `dest` is made in a folder that exists: when that cannot be
        // written, the message names it (not `dest`, which is not there).
        let blocked = |e: std::io::Error| {
            let at = parent.ancestors().find(|a| a.as_os_str().is_empty() || a.exists()).unwrap_or(Path::new("/"));
            let at = if at.as_os_str().is_empty() { Path::new(".") } else { at };
            let why = if at.is_dir() { format!("cannot be written ({e})") } else { "is not a folder".into() };
            LabError::Invalid(format!("{}: cannot be created, because {} {why}", dest.display(), at.display()))
        };
        std::fs::create_dir_all(&parent).map_err(blocked)?;
        let tmp = if existing { dest.join(&own_tmp) } else { parent.join(format!(".{name}{own_tmp}")) };
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).map_err(werr(&tmp))?;
        }
        let made = std::fs::create_dir(&tmp);
        if existing {
            made.map_err(werr(dest))?;
        } else {
            made.map_err(blocked)?;
        }
        live().push((tmp.clone(), dest.to_path_buf()));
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
        let mut live = live();
        let result = self.commit_files();
        if result.is_ok() {
            live.retain(|(p, _)| p != &self.tmp);
        }
        drop(live);
        result
    }

    fn commit_files(&mut self) -> Result<(), LabError> {
        let mut names = BTreeSet::new();
        for e in std::fs::read_dir(&self.tmp).map_err(werr(&self.tmp))? {
            names.insert(e.map_err(werr(&self.tmp))?.file_name().to_string_lossy().into_owned());
        }
        let mut manifest = String::new();
        for n in &names {
            let path = self.tmp.join(n);
            // A folder (a Slurm job's logs/) is listed without a hash: it is
            // never claimed, as a folder never was.
            if path.is_dir() {
                manifest.push_str(&format!("-  {n}\n"));
                continue;
            }
            let hash = sha256_file(&path).map_err(|_| {
                LabError::Invalid(format!("{}: cannot be read back to record it in {MANIFEST}", path.display()))
            })?;
            manifest.push_str(&format!("{hash}  {n}\n"));
        }
        std::fs::write(self.tmp.join(MANIFEST), manifest).map_err(werr(&self.tmp.join(MANIFEST)))?;
        if !self.dest.exists() {
            std::fs::rename(&self.tmp, &self.dest).map_err(werr(&self.dest))?;
            self.done = true;
            return Ok(());
        }
        // The earlier run's files: plain names of regular files (not
        // links) that still have the content the manifest hashed.
        let is_file = |n: &str| std::fs::symlink_metadata(self.dest.join(n)).is_ok_and(|m| m.file_type().is_file());
        let owned = owned(&self.dest);
        for n in &names {
            let there = self.dest.join(n);
            if std::fs::symlink_metadata(&there).is_ok() && !owned.contains(n) {
                return Err(LabError::Invalid(format!(
                    "{}: is not a file of an earlier run ({MANIFEST} does not list it with its SHA-256: another program or an older hexafly wrote it, or it changed since), and this run would write a file of that name; move it or choose another --out",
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
        live().retain(|(p, _)| p != &self.tmp);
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

    /// The manifest this tool writes for `names` in `dir`.
    fn manifest_of(dir: &Path, names: &[&str]) -> String {
        names.iter().map(|n| format!("{}  {n}\n", sha256_file(&dir.join(n)).unwrap())).collect()
    }

    /// An earlier result: `a.csv` = "old", `b.csv` = "old", its manifest;
    /// and the user's `notes.txt` beside it.
    fn earlier(out: &Path) {
        std::fs::create_dir_all(out).unwrap();
        for n in ["a.csv", "b.csv"] {
            std::fs::write(out.join(n), "old").unwrap();
        }
        std::fs::write(out.join(MANIFEST), manifest_of(out, &["a.csv", "b.csv"])).unwrap();
        std::fs::write(out.parent().unwrap().join("notes.txt"), "mine").unwrap();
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
                std::fs::write(tmp.join(MANIFEST), manifest_of(&tmp, &["a.csv", "c.csv"])).unwrap();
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
            assert_eq!(read(&d, "notes.txt"), "mine");
            if stage == 4 {
                assert_eq!(files(&out), [MANIFEST, "a.csv", "c.csv"], "stage {stage}");
                assert_eq!((read(&out, "a.csv"), read(&out, "c.csv")), ("new".into(), "new".into()));
            } else {
                assert_eq!(files(&out), [MANIFEST, "a.csv", "b.csv"], "stage {stage}");
                assert_eq!((read(&out, "a.csv"), read(&out, "b.csv")), ("old".into(), "old".into()));
                assert_eq!(read(&out, MANIFEST), manifest_of(&out, &["a.csv", "b.csv"]));
            }
            // And the next run goes through as if nothing had happened.
            let s = Staged::begin(&out).unwrap();
            std::fs::write(s.dir().join("z.csv"), "next").unwrap();
            s.commit().unwrap();
            assert_eq!(files(&out), [MANIFEST, "z.csv"], "stage {stage}");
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
    fn a_reused_folder_holds_exactly_the_new_files_and_refuses_foreign_ones() {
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
        // A file the user put there: the next run is refused before any
        // work, naming it, and nothing changes.
        std::fs::write(out.join("notes.txt"), "mine").unwrap();
        let e = Staged::begin(&out).unwrap_err().to_string();
        assert!(e.contains("holds `notes.txt`, which no earlier run of hexafly wrote there"), "{e}");
        assert_eq!(files(&out), [MANIFEST, "a.csv", "notes.txt"]);
        // So is a result file the user edited since: it is no longer the run's.
        std::fs::remove_file(out.join("notes.txt")).unwrap();
        std::fs::write(out.join("a.csv"), "edited").unwrap();
        let e = Staged::begin(&out).unwrap_err().to_string();
        assert!(e.contains("holds `a.csv`"), "{e}");
        assert_eq!(std::fs::read_to_string(out.join("a.csv")).unwrap(), "edited");
        // Many foreign entries are counted, not all listed.
        for i in 0..7 {
            std::fs::write(out.join(format!("u{i}")), "").unwrap();
        }
        let e = Staged::begin(&out).unwrap_err().to_string();
        assert!(e.contains("`a.csv`, `u0`, `u1`, `u2`, `u3` and 3 more"), "{e}");
        assert_eq!(files(&d), ["o"], "no staging folder left");
    }

    /// A manifest claims only files that still have the content it hashed:
    /// the user's file listed by name alone (an older or a forged manifest),
    /// with a wrong hash, or changed since the run, is not the tool's, and
    /// the folder is refused before anything is written; the right hash
    /// claims a file.
    #[test]
    fn a_manifest_claims_only_files_with_its_hash() {
        let d = scratch("hashed");
        let out = d.join("o");
        std::fs::create_dir_all(&out).unwrap();
        for n in ["notes.txt", "plain.txt", "changed.csv", "ours.csv"] {
            std::fs::write(out.join(n), "mine").unwrap();
        }
        let wrong = "0".repeat(64);
        let changed = manifest_of(&out, &["changed.csv"]);
        let ours = manifest_of(&out, &["ours.csv"]);
        std::fs::write(out.join("changed.csv"), "edited since").unwrap();
        std::fs::write(out.join(MANIFEST), format!("{wrong}  notes.txt\n{changed}{ours}")).unwrap();
        let e = Staged::begin(&out).unwrap_err().to_string();
        assert!(e.contains("holds `changed.csv`, `notes.txt`, `plain.txt`, which no earlier run"), "{e}");
        assert_eq!(files(&out), [MANIFEST, "changed.csv", "notes.txt", "ours.csv", "plain.txt"]);
        for n in ["notes.txt", "plain.txt"] {
            assert_eq!(std::fs::read_to_string(out.join(n)).unwrap(), "mine");
        }
        assert_eq!(std::fs::read_to_string(out.join("changed.csv")).unwrap(), "edited since");
        // With only the tool's own file left, the run replaces it.
        for n in ["notes.txt", "plain.txt", "changed.csv"] {
            std::fs::rename(out.join(n), d.join(n)).unwrap();
        }
        let s = Staged::begin(&out).unwrap();
        std::fs::write(s.dir().join("a.csv"), "1").unwrap();
        s.commit().unwrap();
        assert_eq!(files(&out), [MANIFEST, "a.csv"]);
    }

    /// The manifest is not trusted: one that names a path, a hidden name
    /// or a line of another form is not this tool's, and the folder is
    /// refused before any work, naming the line; nothing it names is
    /// touched.
    #[test]
    fn a_manifest_naming_files_elsewhere_is_refused_and_deletes_nothing() {
        let d = scratch("manifest");
        let out = d.join("o");
        let victim = d.join("victim");
        std::fs::create_dir_all(&victim).unwrap();
        std::fs::write(victim.join("data.txt"), "keep").unwrap();
        let abs = victim.join("data.txt").display().to_string();
        let hash = sha256_file(&victim.join("data.txt")).unwrap();
        let s = Staged::begin(&out).unwrap();
        std::fs::write(s.dir().join("a.csv"), "1").unwrap();
        s.commit().unwrap();
        let ours = std::fs::read_to_string(out.join(MANIFEST)).unwrap();
        for (forged, line) in [
            (format!("{ours}{hash}  ../victim/data.txt\n"), 2),
            (format!("{hash}  {abs}\n{ours}"), 1),
            (format!("{ours}{hash}  sub/../../victim/data.txt\n"), 2),
            (format!("{ours}{hash}  .hidden\n"), 2),
            (format!("{ours}a.csv\n"), 2),
            (format!("{ours}{hash} a.csv\n"), 2),
        ] {
            std::fs::write(out.join(MANIFEST), &forged).unwrap();
            let e = Staged::begin(&out).unwrap_err().to_string();
            assert!(e.contains(&format!("{MANIFEST}: line {line} (`")) && e.contains("not one hexafly writes"), "{e}");
            assert_eq!(std::fs::read_to_string(victim.join("data.txt")).unwrap(), "keep");
            assert_eq!(files(&out), [MANIFEST, "a.csv"]);
        }
        std::fs::write(out.join(MANIFEST), b"\xff\xfe  a.csv\n").unwrap();
        let e = Staged::begin(&out).unwrap_err().to_string();
        assert!(e.contains("is not UTF-8"), "{e}");
        // Its own manifest back: the folder is hexafly's again.
        std::fs::write(out.join(MANIFEST), &ours).unwrap();
        let s = Staged::begin(&out).unwrap();
        std::fs::write(s.dir().join("b.csv"), "2").unwrap();
        s.commit().unwrap();
        assert_eq!(files(&out), [MANIFEST, "b.csv"]);
        assert_eq!(std::fs::read_to_string(victim.join("data.txt")).unwrap(), "keep");
    }

    /// A folder of the user's named like an output file: refused before
    /// any work, the earlier result untouched; one that appears during the
    /// run is refused by the commit before anything moves.
    #[test]
    fn a_foreign_entry_named_like_an_output_refuses_and_keeps_the_earlier_result() {
        let d = scratch("collide");
        let out = d.join("o");
        let s = Staged::begin(&out).unwrap();
        std::fs::write(s.dir().join("a.csv"), "1").unwrap();
        s.commit().unwrap();
        std::fs::create_dir(out.join("table.md")).unwrap();
        let e = Staged::begin(&out).unwrap_err().to_string();
        assert!(e.contains("holds `table.md`"), "{e}");
        std::fs::remove_dir(out.join("table.md")).unwrap();
        let s = Staged::begin(&out).unwrap();
        std::fs::write(s.dir().join("a.csv"), "2").unwrap();
        std::fs::write(s.dir().join("table.md"), "t").unwrap();
        std::fs::create_dir(out.join("table.md")).unwrap();
        let e = s.commit().unwrap_err().to_string();
        assert!(e.contains("table.md") && e.contains("not a file of an earlier run"), "{e}");
        assert_eq!(std::fs::read_to_string(out.join("a.csv")).unwrap(), "1");
        assert_eq!(files(&out), [MANIFEST, "a.csv", "table.md"], "nothing moved, no staging left");
    }

    /// Issue 25: a new `--out` that cannot be made blamed `--out` itself;
    /// the message names the folder in the way. (A read-only parent is
    /// checked by hand as root, who may write anywhere: a tmpfs remounted
    /// read-only gives `cannot be created, because P cannot be written
    /// (Read-only file system …)`.)
    #[test]
    fn a_new_folder_that_cannot_be_made_names_what_is_in_the_way() {
        let d = scratch("in-the-way");
        std::fs::write(d.join("file"), "user data").unwrap();
        let e = Staged::begin(&d.join("file/sub/out")).expect_err("refused").to_string();
        assert!(e.contains("out: cannot be created, because ") && e.contains("file is not a folder"), "{e}");
        assert_eq!(std::fs::read_to_string(d.join("file")).unwrap(), "user data");
        let _ = std::fs::remove_dir_all(&d);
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
