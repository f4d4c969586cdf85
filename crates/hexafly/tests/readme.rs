//! The README and the documentation pages ([`PAGES`]), walked as a
//! newcomer would: every `sh` block's commands and every `toml` block are
//! run in a fresh temporary folder that holds a copy of `scenarios/` (what
//! a clone gives a user), page after page in that order, so later commands
//! see what earlier ones wrote.
//!
//! - `cargo run --release -- ARGS` and `hexafly ARGS` run this build's
//!   `hexafly` binary with ARGS; `cargo run --release [-p P] --example E`
//!   runs the example binary E, which `cargo build --release --workspace
//!   --examples` builds beforehand (`.ci/run` does; the test says so when
//!   one is missing).
//! - `cargo test ...` is not run: it is the suite this test belongs to.
//! - Anything else runs with `sh -c`; a `./crates/...` path names the
//!   repository's folder (the Python package is installed from the clone).
//! - A block preceded by `<!-- readme-test: skip (reason) -->` is not run:
//!   the Slurm recipes (`.ci/run` tests them against a real Slurm), the
//!   fuzzing recipes and five of the six controller searches
//!   (`crates/lab/tests/searches.rs` runs them and asserts their results).
//! - Every campaign runs as written (250 runs of `scenarios/campaign.toml`
//!   take about 16 s on two cores), so no `--runs` is reduced.
//! - A `toml` block is written to `readme-LINE.toml` and flown with
//!   `hexafly run`; a campaign file (one with `runs`) with
//!   `hexafly campaign run --runs 4`.
//!
//! Every command must exit 0. It takes about four minutes (`reproduce`,
//! the Python package's build and the campaigns most of them), so it is
//! ignored by default:
//! `cargo build --release --workspace --examples && cargo test --release -p
//! hexafly --test readme -- --ignored`.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// Every page whose `sh` and `toml` blocks are run, in reading order: the
/// README first, then the pages it links to.
const PAGES: [&str; 12] = [
    "README.md",
    "docs/results.md",
    "docs/learner.md",
    "docs/scenarios.md",
    "docs/campaigns.md",
    "crates/py/README.md",
    "crates/ffi/README.md",
    "docs/architecture.md",
    "docs/performance.md",
    "docs/plant.md",
    "docs/metrics.md",
    "docs/controller.md",
];

struct Block {
    lang: String,
    line: usize,
    text: String,
    skip: Option<String>,
}

fn blocks(md: &str) -> Vec<Block> {
    let mut out = Vec::new();
    let lines: Vec<&str> = md.lines().collect();
    let mut i = 0;
    while i < lines.len() {
        if let Some(lang) = lines[i].strip_prefix("```") {
            let start = i;
            let mut text = String::new();
            i += 1;
            while i < lines.len() && !lines[i].starts_with("```") {
                text.push_str(lines[i]);
                text.push('\n');
                i += 1;
            }
            let skip = lines[..start]
                .iter()
                .rev()
                .find(|l| !l.trim().is_empty())
                .and_then(|l| l.trim().strip_prefix("<!-- readme-test: skip"))
                .map(|r| r.trim_end_matches("-->").trim().to_string());
            out.push(Block { lang: lang.trim().to_string(), line: start + 1, text, skip });
        }
        i += 1;
    }
    out
}

/// A shell line without its trailing comment.
fn command_of(line: &str) -> Option<String> {
    let l = line.trim();
    if l.is_empty() || l.starts_with('#') {
        return None;
    }
    let cut = l.find(" #").map_or(l, |i| &l[..i]).trim();
    Some(cut.to_string())
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            copy_dir(&p, &to.join(e.file_name()));
        } else {
            std::fs::copy(&p, to.join(e.file_name())).unwrap();
        }
    }
}

/// Run `cmd` in `dir`, killing it after `limit`; `Err` with its output
/// unless it exits 0.
fn run(mut cmd: Command, dir: &Path, limit: Duration) -> Result<Duration, String> {
    let start = Instant::now();
    let log = dir.join(".readme-test.log");
    let f = std::fs::File::create(&log).unwrap();
    let mut child = cmd
        .current_dir(dir)
        .stdout(f.try_clone().unwrap())
        .stderr(f)
        .spawn()
        .map_err(|e| format!("could not start: {e}"))?;
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let text = std::fs::read_to_string(&log).unwrap_or_default();
            return if status.success() {
                Ok(start.elapsed())
            } else {
                Err(format!(
                    "{status}\n{}",
                    text.lines().rev().take(30).collect::<Vec<_>>().into_iter().rev().collect::<Vec<_>>().join("\n")
                ))
            };
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            return Err(format!("still running after {limit:?}"));
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn words(s: &str) -> Vec<String> {
    s.split_whitespace().map(str::to_string).collect()
}

/// The process a README command line stands for, or why it is not run.
fn translate(line: &str, examples: &Path) -> Result<Command, String> {
    let hexafly = || Command::new(env!("CARGO_BIN_EXE_hexafly"));
    if let Some(args) = line.strip_prefix("cargo run --release -- ") {
        let mut c = hexafly();
        c.args(words(args));
        return Ok(c);
    }
    if let Some(args) = line.strip_prefix("hexafly ") {
        let mut c = hexafly();
        c.args(words(args));
        return Ok(c);
    }
    if line.starts_with("cargo run --release -p ") || line.starts_with("cargo run --release --example ") {
        let w = words(line);
        let ex = w.iter().position(|x| x == "--example").and_then(|i| w.get(i + 1)).ok_or("no --example")?;
        let bin = examples.join(ex);
        if !bin.is_file() {
            panic!("{} is not built: run `cargo build --release --workspace --examples` first", bin.display());
        }
        return Ok(Command::new(bin));
    }
    if line.starts_with("cargo test") {
        return Err("the test suite this test belongs to".into());
    }
    // The repository's own files (`./crates/py`) are read from the clone.
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").canonicalize().unwrap();
    let line = line.replace(" ./crates/", &format!(" {}/crates/", root.display()));
    let mut c = Command::new("sh");
    c.arg("-c").arg(line);
    Ok(c)
}

#[test]
#[ignore = "several minutes: cargo build --release --workspace --examples && cargo test --release -p hexafly --test readme -- --ignored"]
fn every_command_and_scenario_of_the_pages_works_in_a_fresh_folder() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let dir = std::env::temp_dir().join(format!("hexafly-readme-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    copy_dir(&root.join("scenarios"), &dir.join("scenarios"));
    let bin = PathBuf::from(env!("CARGO_BIN_EXE_hexafly"));
    let examples = bin.parent().unwrap().join("examples");
    let (mut ran, mut tomls, mut failures) = (0, 0, Vec::new());
    for page in PAGES {
        let text = std::fs::read_to_string(root.join(page)).unwrap_or_else(|e| panic!("{page}: {e}"));
        // A name for the page's files: `docs/plant.md` → `docs-plant`.
        let stem = page.trim_end_matches(".md").replace('/', "-");
        for b in blocks(&text) {
            if let Some(why) = &b.skip {
                eprintln!("{page}:{}: skipped {why}", b.line);
                continue;
            }
            match b.lang.as_str() {
                "sh" | "bash" | "shell" => {
                    for (k, line) in b.text.lines().enumerate() {
                        let Some(cmd) = command_of(line) else { continue };
                        let at = b.line + 1 + k;
                        match translate(&cmd, &examples) {
                            Err(why) => eprintln!("{page}:{at}: not run ({why}): {cmd}"),
                            Ok(c) => {
                                ran += 1;
                                match run(c, &dir, Duration::from_secs(900)) {
                                    Ok(t) => eprintln!("{page}:{at}: ok in {:.1} s: {cmd}", t.as_secs_f64()),
                                    Err(e) => failures.push(format!("{page}:{at}: `{cmd}` failed: {e}")),
                                }
                            }
                        }
                    }
                }
                "toml" => {
                    tomls += 1;
                    let file = format!("{stem}-{}.toml", b.line);
                    std::fs::write(dir.join(&file), &b.text).unwrap();
                    let campaign = b.text.lines().any(|l| l.trim_start().starts_with("runs"));
                    let out = format!("out/{stem}-{}", b.line);
                    let mut c = Command::new(&bin);
                    if campaign {
                        c.args(["campaign", "run", &file, "--runs", "4", "--out", &out]);
                    } else {
                        c.args(["run", &file, "--out", &out]);
                    }
                    match run(c, &dir, Duration::from_secs(300)) {
                        Ok(t) => eprintln!("{page}:{}: the TOML block flies ({:.1} s)", b.line, t.as_secs_f64()),
                        Err(e) => failures.push(format!("{page}:{}: the TOML block does not fly: {e}", b.line)),
                    }
                }
                _ => {}
            }
        }
    }
    assert!(ran >= 15 && tomls >= 3, "only {ran} commands and {tomls} TOML blocks found: the page parser is broken");
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn readme_blocks_are_found_with_their_skip_markers() {
    let md = "a\n```sh\ncargo run --release -- reproduce   # main\n```\n\n<!-- readme-test: skip (a cluster) -->\n```sh\nhexafly x\n```\n```toml\nduration = 1.0\n```\n";
    let b = blocks(md);
    assert_eq!(b.len(), 3);
    assert_eq!((b[0].lang.as_str(), b[0].line, b[0].skip.is_none()), ("sh", 2, true));
    assert_eq!(b[1].skip.as_deref(), Some("(a cluster)"));
    assert_eq!(b[2].lang, "toml");
    assert_eq!(
        command_of("cargo run --release -- reproduce   # main").as_deref(),
        Some("cargo run --release -- reproduce")
    );
    assert_eq!(command_of("  # only a comment"), None);
}

/// GitHub's anchor of a heading: lower case, punctuation dropped (but `-`
/// and `_`), spaces to `-`.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || matches!(c, ' ' | '-' | '_'))
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

fn anchors(md: &str) -> Vec<String> {
    let mut fence = false;
    let mut out = Vec::new();
    for l in md.lines() {
        if l.starts_with("```") {
            fence = !fence;
        } else if !fence && l.starts_with('#') {
            out.push(slug(l.trim_start_matches('#')));
        }
    }
    out
}

#[test]
fn every_relative_link_of_the_pages_resolves() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut pages: Vec<PathBuf> = PAGES.iter().map(|p| root.join(p)).collect();
    pages.push(root.join("docs/README.md"));
    let mut broken = Vec::new();
    for page in &pages {
        let text = std::fs::read_to_string(page).unwrap_or_else(|e| panic!("{}: {e}", page.display()));
        let mut rest = text.as_str();
        while let Some(i) = rest.find("](") {
            rest = &rest[i + 2..];
            let Some(end) = rest.find(')') else { break };
            let target = &rest[..end];
            if target.starts_with("http") || target.contains(' ') {
                continue;
            }
            let (file, anchor) = target.split_once('#').unwrap_or((target, ""));
            let path = if file.is_empty() { page.clone() } else { page.parent().unwrap().join(file) };
            match std::fs::read_to_string(&path) {
                Err(_) if !path.exists() => broken.push(format!("{}: {target} (no such file)", page.display())),
                Ok(md) if !anchor.is_empty() && !anchors(&md).iter().any(|a| a == anchor) => {
                    broken.push(format!("{}: {target} (no such heading)", page.display()))
                }
                _ => {}
            }
        }
    }
    assert!(broken.is_empty(), "{}", broken.join("\n"));
    assert_eq!(slug(" The realistic plant and missions"), "the-realistic-plant-and-missions");
    assert_eq!(slug("Python (`import hexafly`)"), "python-import-hexafly");
}
