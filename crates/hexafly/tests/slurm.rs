//! Campaigns as Slurm array jobs, against a real Slurm: `.ci/slurm start`
//! brings up a single-node cluster, then
//! `cargo test --release -p hexafly --test slurm -- --ignored`.
//!
//! 1. A 4-shard campaign and its merge job are submitted and waited for;
//!    the merged `runs.csv` and `summary.json` equal an unsharded run's.
//! 2. The same job again with task 2 cancelled while it runs (its log shows
//!    Slurm's CANCELLED line): `merge` refuses and names shard 2; `resume`
//!    resubmits only shard 2 (and the merge), and the result again equals
//!    the unsharded files.
//! 3. With every shard complete but `merged/` removed, `resume` submits the
//!    merge job alone (no array), and the merge equals the unsharded files.
//!    With the campaign file edited, `resume` refuses (exit 2) before it
//!    submits anything.
//!
//! The cancel is sent once task 2's own `hexafly` process is running on
//! the node, and each shard flies 2 runs x 2 controllers x 1500 s of
//! simulated time (about 5 s of work), so the cancel lands inside the
//! task. Should the task still finish before the cancel reaches it (a
//! loaded machine can delay `scancel` by seconds), the attempt is repeated
//! in a fresh folder, at most three times: that race is the scheduler's,
//! not a property of the campaign code under test.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hexafly"))
}

fn ok(c: &mut Command) -> String {
    let out = c.output().unwrap();
    assert!(out.status.success(), "{c:?}: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The two job ids printed by `--submit` or `resume`.
fn ids(stdout: &str) -> (String, String) {
    let line = stdout.lines().find(|l| l.starts_with("submitted array job")).expect(stdout);
    let w: Vec<&str> = line.split_whitespace().collect();
    (w[3].to_string(), w.last().unwrap().to_string())
}

/// Wait until none of `jobs` is queued or running any more.
fn wait(jobs: &[&str]) {
    let start = Instant::now();
    loop {
        let q = ok(Command::new("squeue").args(["-h", "-o", "%i %T", "-j", &jobs.join(",")]));
        if q.trim().is_empty() {
            return;
        }
        assert!(start.elapsed() < Duration::from_secs(600), "still queued: {q}");
        std::thread::sleep(Duration::from_millis(300));
    }
}

/// Whether a `hexafly campaign run … --shard SHARD … --out SHARDS/…` process is
/// running on this machine (the single node of the test cluster).
fn shard_process_running(shards: &Path, shard: &str) -> bool {
    let Ok(procs) = std::fs::read_dir("/proc") else { return false };
    let out = shards.to_string_lossy().into_owned();
    procs.flatten().any(|p| {
        let Ok(cmd) = std::fs::read(p.path().join("cmdline")) else { return false };
        let args: Vec<String> = cmd.split(|&b| b == 0).map(|a| String::from_utf8_lossy(a).into_owned()).collect();
        args.windows(2).any(|w| w[0] == "--shard" && w[1] == shard) && args.iter().any(|a| a.starts_with(&out))
    })
}

fn same_files(a: &Path, b: &Path) {
    for f in ["runs.csv", "summary.json"] {
        assert_eq!(std::fs::read(a.join(f)).unwrap(), std::fs::read(b.join(f)).unwrap(), "{f}");
    }
}

#[test]
#[ignore = "needs a running Slurm (.ci/slurm start)"]
fn slurm_array_campaign_merges_resumes_and_equals_the_unsharded_run() {
    let d: PathBuf = std::env::temp_dir().join(format!("hexafly-slurm-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let c = d.join("c.toml");
    std::fs::write(
        &c,
        "runs = 8\nseed = 3\nduration = 1500.0\nevent_time = [1.0, 3.0]\nreferences = [\"constant\", \"sine\"]\n\
         wind = [\"none\", \"light\"]\npayload_probability = 0.5\ncontrollers = [\"g-controller\", \"pid-tuned\"]\n",
    )
    .unwrap();
    ok(bin().args(["campaign", "run"]).arg(&c).arg("--out").arg(d.join("whole")));

    // Submit the 4-shard job into `out`: (array id, merge id).
    let submit = |out: &Path| {
        ids(&ok(bin().args(["campaign", "run"]).arg(&c).args(["--slurm", "4", "--submit", "--out"]).arg(out)))
    };

    // 1. The whole job.
    let (array, merge) = submit(&d.join("job"));
    wait(&[&array, &merge]);
    same_files(&d.join("job/merged"), &d.join("whole"));

    // 2. One task cancelled while it runs.
    let mut cut = None;
    for attempt in 0..3 {
        let dir = d.join(format!("cut{attempt}"));
        let (array, merge) = submit(&dir);
        // Slurm marks a task RUNNING when it is allocated, before slurmd
        // has started its script; a cancel in that gap can miss the script
        // (seen in CI: the log said CANCELLED and the shard was written a
        // second later). So wait for the task's own process on this node.
        let start = Instant::now();
        while !shard_process_running(&dir.join("shards"), "2/4") {
            assert!(start.elapsed() < Duration::from_secs(300), "task 2 never ran");
            std::thread::sleep(Duration::from_millis(20));
        }
        ok(Command::new("scancel").arg(format!("{array}_2")));
        wait(&[&array]);
        // The merge job depends on every task succeeding: it can never run now.
        let _ = Command::new("scancel").arg(&merge).status();
        wait(&[&merge]);
        if dir.join("shards/2").exists() {
            eprintln!("attempt {attempt}: task 2 finished before the cancel reached it; again");
            continue;
        }
        let log = std::fs::read_to_string(dir.join("slurm/logs/shard-2.log")).unwrap_or_default();
        assert!(log.contains("CANCELLED"), "task 2 was not cancelled while running: {log}");
        cut = Some(dir);
        break;
    }
    let cut = cut.expect("in three attempts, task 2 always finished before scancel reached it");
    let shards: Vec<PathBuf> = (0..4).map(|k| cut.join(format!("shards/{k}"))).filter(|p| p.exists()).collect();
    assert_eq!(shards.len(), 3, "shards written: {shards:?}");
    let m = bin().args(["campaign", "merge"]).args(&shards).arg("--out").arg(cut.join("merged")).output().unwrap();
    let err = String::from_utf8_lossy(&m.stderr);
    assert_eq!(m.status.code(), Some(2), "{err}");
    assert!(err.contains("missing shard 2 of 4"), "{err}");
    assert!(!cut.join("merged").exists());
    let out = ok(bin().args(["campaign", "resume"]).arg(&cut));
    assert!(out.contains("missing or incomplete shards: 2 (of 4)"), "{out}");
    let (array, merge) = ids(&out);
    wait(&[&array, &merge]);
    same_files(&cut.join("merged"), &d.join("whole"));
    let out = ok(bin().args(["campaign", "resume"]).arg(&cut));
    assert!(out.contains("and their merge are complete; nothing to resubmit"), "{out}");

    // 3. Every shard there, the merged result gone: only the merge is resubmitted.
    std::fs::remove_dir_all(cut.join("merged")).unwrap();
    let out = ok(bin().args(["campaign", "resume"]).arg(&cut));
    assert!(!out.contains("submitted array job"), "{out}");
    let merge = out.lines().find_map(|l| l.split("submitted merge job ").nth(1)).expect(&out).trim().to_string();
    wait(&[&merge]);
    same_files(&cut.join("merged"), &d.join("whole"));
    // The campaign file edited: refused, nothing submitted.
    std::fs::remove_dir_all(cut.join("merged")).unwrap();
    let text = std::fs::read_to_string(&c).unwrap();
    std::fs::write(&c, text.replace("seed = 3", "seed = 4")).unwrap();
    let r = bin().args(["campaign", "resume"]).arg(&cut).output().unwrap();
    let err = String::from_utf8_lossy(&r.stderr);
    assert_eq!(r.status.code(), Some(2), "{err}");
    assert!(err.contains("have changed since the job was written"), "{err}");
    assert!(String::from_utf8_lossy(&r.stdout).is_empty());
    let _ = std::fs::remove_dir_all(&d);
}
