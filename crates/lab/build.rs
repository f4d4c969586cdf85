//! Records the git commit the crate is built from, for the report page and
//! `hexafly --version`: `HEXAFLY_COMMIT` is the commit hash, with
//! `-modified` when tracked files differed from it at build time, or
//! `unknown` outside a git checkout (a crate tarball).

use std::path::Path;
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    // `--no-optional-locks`: `git status` must not refresh the index, whose
    // new mtime would make the next build run this script (and rebuild the
    // crate) again, for ever.
    let out = Command::new("git").arg("--no-optional-locks").args(args).output().ok()?;
    out.status.success().then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn main() {
    let commit = match git(&["rev-parse", "HEAD"]) {
        Some(hash) if !hash.is_empty() => {
            let modified = git(&["status", "--porcelain", "--untracked-files=no"]).is_some_and(|s| !s.is_empty());
            if modified {
                format!("{hash}-modified")
            } else {
                hash
            }
        }
        _ => "unknown".to_string(),
    };
    println!("cargo:rustc-env=HEXAFLY_COMMIT={commit}");
    // Re-run when HEAD moves or the index changes; the sources of this
    // crate trigger a rebuild of their own. Only files that exist: cargo
    // takes a missing one (`packed-refs` in a fresh clone) as always
    // changed, and would rebuild the crate at every build.
    if let Some(dir) = git(&["rev-parse", "--git-dir"]) {
        let dir = Path::new(&dir);
        let mut files = vec![dir.join("HEAD"), dir.join("index"), dir.join("packed-refs")];
        if let Some(head) = git(&["symbolic-ref", "-q", "HEAD"]) {
            files.push(dir.join(head));
        }
        for f in files.iter().filter(|f| f.is_file()) {
            println!("cargo:rerun-if-changed={}", f.display());
        }
    }
    println!("cargo:rerun-if-changed=build.rs");
}
