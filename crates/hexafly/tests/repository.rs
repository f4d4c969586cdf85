//! The repository's pages hold together: every relative link in its
//! Markdown points at a file that exists in it.

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").canonicalize().unwrap()
}

/// Every file of the repository: `git ls-files` when git is there (what a
/// clone holds), else a walk that skips build output and hidden folders.
fn files() -> Vec<PathBuf> {
    let root = root();
    if let Ok(out) = std::process::Command::new("git").arg("-C").arg(&root).args(["ls-files", "-z"]).output() {
        if out.status.success() && !out.stdout.is_empty() {
            return out
                .stdout
                .split(|&b| b == 0)
                .filter(|s| !s.is_empty())
                .map(|s| root.join(String::from_utf8_lossy(s).as_ref()))
                .filter(|p| p.is_file())
                .collect();
        }
    }
    let mut out = Vec::new();
    let mut stack = vec![root];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') && name != ".ci" || name == "target" {
                continue;
            }
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p);
            }
        }
    }
    out
}

#[test]
fn every_relative_markdown_link_names_a_file_in_the_repository() {
    let root = root();
    let mut broken = Vec::new();
    let mut checked = 0;
    for f in files().into_iter().filter(|f| f.extension().is_some_and(|e| e == "md")) {
        let text = std::fs::read_to_string(&f).unwrap();
        let mut rest = text.as_str();
        while let Some(i) = rest.find("](") {
            rest = &rest[i + 2..];
            let Some(j) = rest.find(')') else { break };
            let target = &rest[..j];
            rest = &rest[j..];
            if target.contains("://") || target.starts_with('#') || target.starts_with("mailto:") || target.is_empty() {
                continue;
            }
            let path = target.split('#').next().unwrap();
            let full = f.parent().unwrap().join(path);
            checked += 1;
            let inside = full.canonicalize().map(|p| p.starts_with(&root)).unwrap_or(false);
            if !inside {
                broken.push(format!("{}: `{target}`", f.strip_prefix(&root).unwrap().display()));
            }
        }
    }
    assert!(checked >= 8, "only {checked} links checked: the parser finds nothing");
    assert!(broken.is_empty(), "links to no file in the repository:\n{}", broken.join("\n"));
}
