//! The lab's layers (docs/architecture.md): every module imports only
//! modules below it. Each file and folder of `src/` has a rank among its
//! siblings; an import from A of B is allowed when, where their paths part,
//! A's side ranks above B's. A new file without a rank fails here, so that
//! whoever adds it decides where it sits.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Rank of each node among its siblings (folders and files, without `.rs`).
const RANKS: &[(&str, u32)] = &[
    // The layers.
    ("common", 0),
    ("flight", 1),
    ("output", 2),
    ("experiment", 3),
    ("learn", 3),
    ("campaign", 4),
    // Inside common.
    ("common/error", 0),
    ("common/kind", 0),
    ("common/reference", 0),
    ("common/status", 0),
    ("common/range", 1),
    ("common/settings", 2),
    // Inside flight.
    ("flight/stepper", 0),
    ("flight/hil", 0),
    ("flight/fly", 1),
    ("flight/metrics", 2),
    ("flight/mission", 3),
    // Inside output.
    ("output/staging", 0),
    ("output/adaptation", 0),
    ("output/plot", 0),
    ("output/csv", 0),
    ("output/table", 1),
    ("output/figures", 1),
    ("output/page", 2),
    // Inside experiment.
    ("experiment/scenario", 0),
    ("experiment/scenario/file", 0),
    ("experiment/scenario/table", 0),
    ("experiment/scenario/checked", 1),
    ("experiment/scenario/env", 2),
    ("experiment/scenario/hil", 2),
    ("experiment/scenario/run", 3),
    ("experiment/embedded", 1),
    ("experiment/tune", 1),
    ("experiment/ablation", 1),
    ("experiment/adaptation", 1),
    ("experiment/reproduce", 2),
    // Inside campaign and learn.
    ("campaign/monte_carlo", 0),
    ("campaign/slurm", 1),
    ("learn/data", 0),
    ("learn/suite", 1),
];

/// Layers a layer may not use although they rank below it.
const FORBIDDEN: &[(&str, &str)] = &[("learn", "flight"), ("learn", "experiment")];

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// Every `.rs` file under `dir`, as a path relative to `src/` without `.rs`.
fn files(dir: &Path, out: &mut Vec<String>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            let rel = p.strip_prefix(src()).unwrap().with_extension("");
            out.push(rel.to_string_lossy().replace('\\', "/"));
        }
    }
}

/// The code of a file without comments, string contents and its test module.
fn code(text: &str) -> String {
    let text = match text.find("#[cfg(test)]") {
        Some(i) => &text[..i],
        None => text,
    };
    let mut out = String::new();
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '/' if chars.peek() == Some(&'/') => {
                for c in chars.by_ref() {
                    if c == '\n' {
                        out.push('\n');
                        break;
                    }
                }
            }
            '"' => {
                let mut escaped = false;
                for c in chars.by_ref() {
                    if !escaped && c == '"' {
                        break;
                    }
                    escaped = !escaped && c == '\\';
                }
                out.push_str("\"\"");
            }
            _ => out.push(c),
        }
    }
    out
}

/// The paths of a `use` tree (or a plain path) starting at `s`: `a::b::{c, d::e}`
/// gives `[a, b, c]` and `[a, b, d, e]`.
fn paths(s: &[u8], mut i: usize, prefix: Vec<String>, out: &mut Vec<Vec<String>>) -> usize {
    let mut path = prefix;
    loop {
        while i < s.len() && s[i].is_ascii_whitespace() {
            i += 1;
        }
        if i < s.len() && s[i] == b'{' {
            i += 1;
            loop {
                i = paths(s, i, path.clone(), out);
                while i < s.len() && s[i].is_ascii_whitespace() {
                    i += 1;
                }
                match s.get(i) {
                    Some(b',') => i += 1,
                    Some(b'}') => return i + 1,
                    _ => return i,
                }
                while i < s.len() && s[i].is_ascii_whitespace() {
                    i += 1;
                }
                if s.get(i) == Some(&b'}') {
                    return i + 1;
                }
            }
        }
        let start = i;
        while i < s.len() && (s[i].is_ascii_alphanumeric() || s[i] == b'_' || s[i] == b'*') {
            i += 1;
        }
        if i > start {
            path.push(String::from_utf8_lossy(&s[start..i]).into_owned());
        }
        if s[i..].starts_with(b"::") {
            i += 2;
        } else {
            out.push(path);
            return i;
        }
    }
}

/// Where `segments` (after `crate::` or from folder `base`) lead: the file
/// or folder they name, relative to `src/`.
fn resolve(base: &str, segments: &[String]) -> String {
    let mut node = base.to_string();
    for seg in segments {
        let next = if node.is_empty() { seg.clone() } else { format!("{node}/{seg}") };
        let p = src().join(&next);
        if p.is_dir() {
            node = next;
        } else if p.with_extension("rs").is_file() {
            return next;
        } else {
            break;
        }
    }
    node
}

/// Every module `file` imports, relative to `src/`.
fn imports(file: &str) -> Vec<String> {
    let text = code(&std::fs::read_to_string(src().join(format!("{file}.rs"))).unwrap());
    let dir = file.rsplit_once('/').map_or("", |(d, _)| d).to_string();
    let s = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < s.len() {
        let at_word = i == 0 || !(s[i - 1].is_ascii_alphanumeric() || s[i - 1] == b'_' || s[i - 1] == b':');
        let (base, skip) = if at_word && s[i..].starts_with(b"crate::") {
            (String::new(), 7)
        } else if at_word && s[i..].starts_with(b"super::") {
            (dir.clone(), 7)
        } else {
            i += 1;
            continue;
        };
        let mut found = Vec::new();
        i = paths(s, i + skip, Vec::new(), &mut found);
        out.extend(found.iter().map(|p| resolve(&base, p)));
    }
    out.sort();
    out.dedup();
    out
}

/// Whether `from` may import `to`, or why not.
fn allowed(from: &str, to: &str, ranks: &BTreeMap<&str, u32>) -> Result<(), String> {
    let a: Vec<&str> = from.split('/').collect();
    let b: Vec<&str> = to.split('/').collect();
    let common = a.iter().zip(&b).take_while(|(x, y)| x == y).count();
    if common == b.len() {
        return Err(format!("imports its own enclosing module `{to}`: name the file (`super::file::Item`)"));
    }
    if common == a.len() {
        return Ok(()); // a file cannot contain another; unreachable for files
    }
    let side = |p: &[&str]| p[..=common].join("/");
    let (x, y) = (side(&a), side(&b));
    if FORBIDDEN.contains(&(x.as_str(), y.as_str())) {
        return Err(format!("`{x}` may not use `{y}`"));
    }
    let rank = |n: &str| ranks.get(n).copied().ok_or_else(|| format!("`{n}` has no rank in tests/layers.rs"));
    let (rx, ry) = (rank(&x)?, rank(&y)?);
    if rx > ry {
        Ok(())
    } else {
        Err(format!("`{x}` (rank {rx}) imports `{y}` (rank {ry}), which is not below it"))
    }
}

#[test]
fn no_module_of_the_lab_imports_one_above_it() {
    let ranks: BTreeMap<&str, u32> = RANKS.iter().copied().collect();
    let mut all = Vec::new();
    files(&src(), &mut all);
    let mut problems = Vec::new();
    for f in &all {
        if f == "lib" {
            continue;
        }
        if f.ends_with("/mod") {
            // A folder's mod.rs declares its files and re-exports them; it holds no code.
            let text = code(&std::fs::read_to_string(src().join(format!("{f}.rs"))).unwrap());
            for word in ["fn ", "struct ", "enum ", "impl ", "const ", "static ", "trait ", "macro_rules!"] {
                if text.contains(word) {
                    problems.push(format!("{f}.rs holds code (`{word}`); put it in a file of the folder"));
                }
            }
            continue;
        }
        if !ranks.contains_key(f.as_str()) {
            problems.push(format!("{f}.rs has no rank in tests/layers.rs"));
            continue;
        }
        for to in imports(f) {
            if to.is_empty() || to == *f {
                continue;
            }
            if let Err(why) = allowed(f, &to, &ranks) {
                problems.push(format!("{f}.rs: {why}"));
            }
        }
    }
    assert!(problems.is_empty(), "layer violations:\n{}", problems.join("\n"));
}

/// The check itself: it sees a `use` group, a path in code and `super::`, and
/// refuses an import upwards, sideways at the same rank and into the own folder.
#[test]
fn the_layer_check_finds_what_it_should() {
    let ranks: BTreeMap<&str, u32> = RANKS.iter().copied().collect();
    let mut found = Vec::new();
    let s = b"flight::{fly::Flight, metrics::{row, Row}}, x";
    paths(s, 0, Vec::new(), &mut found);
    assert_eq!(
        found,
        vec![vec!["flight", "fly", "Flight"], vec!["flight", "metrics", "row"], vec!["flight", "metrics", "Row"]]
    );
    assert_eq!(resolve("", &["flight".into(), "metrics".into(), "row".into()]), "flight/metrics");
    assert_eq!(resolve("", &["flight".into(), "Row".into()]), "flight");
    assert!(allowed("output/table", "flight", &ranks).is_ok());
    assert!(allowed("flight/metrics", "output", &ranks).is_err(), "upwards");
    assert!(allowed("flight/metrics", "flight/fly", &ranks).is_ok());
    assert!(allowed("flight/fly", "flight/metrics", &ranks).is_err(), "upwards inside a layer");
    assert!(allowed("output/csv", "output/plot", &ranks).is_err(), "sideways at one rank");
    assert!(allowed("flight/metrics", "flight", &ranks).is_err(), "through the own mod.rs");
    assert!(allowed("learn/data", "flight", &ranks).is_err(), "forbidden pair");
    assert!(allowed("learn/data", "output", &ranks).is_ok());
    assert!(imports("experiment/reproduce").contains(&"experiment/ablation".to_string()));
    assert!(imports("output/page").contains(&"output/table".to_string()));
}

/// docs/architecture.md draws these layers: it names every folder of `src/`
/// (and so a new layer cannot land without its line in the page).
#[test]
fn the_architecture_page_names_every_layer() {
    let page =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/architecture.md")).unwrap();
    for (node, _) in RANKS.iter().filter(|(n, _)| !n.contains('/')) {
        assert!(page.contains(&format!("`crates/lab/src/{node}/`")), "docs/architecture.md does not name {node}/");
    }
    let mut dirs: Vec<String> = std::fs::read_dir(src())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    dirs.sort();
    for d in dirs {
        assert!(RANKS.iter().any(|(n, _)| *n == d), "src/{d}/ has no rank");
    }
}
