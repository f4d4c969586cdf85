//! Campaigns as Slurm array jobs, against a real Slurm: `.ci/slurm start`
//! brings up a single-node cluster, then
//! `cargo test --release -p hexafly --test slurm -- --ignored`.
//!
//! 1. A 4-shard campaign and its merge job are submitted and waited for;
//!    the merged `runs.csv` and `summary.json` equal an unsharded run's.
//! 2. The same job again with task 2 cancelled while it runs: `merge` refuses and names
//!    shard 2; `resume` resubmits only shard 2 (and the merge), and the
//!    result again equals the unsharded files.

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
        "runs = 8\nseed = 3\nduration = 300.0\nevent_time = [1.0, 3.0]\nreferences = [\"constant\", \"sine\"]\n\
         wind = [\"none\", \"light\"]\npayload_probability = 0.5\ncontrollers = [\"g-controller\", \"pid-tuned\"]\n",
    )
    .unwrap();
    ok(bin().arg("campaign").arg(&c).arg("--out").arg(d.join("whole")));

    // 1. The whole job.
    let out = ok(bin().arg("campaign").arg(&c).args(["--slurm", "4", "--submit", "--out"]).arg(d.join("job")));
    let (array, merge) = ids(&out);
    wait(&[&array, &merge]);
    same_files(&d.join("job/merged"), &d.join("whole"));

    // 2. One task cancelled while it runs (each shard flies 1200 s of
    // simulated time, a few seconds of work).
    let out = ok(bin().arg("campaign").arg(&c).args(["--slurm", "4", "--submit", "--out"]).arg(d.join("cut")));
    let (array, merge) = ids(&out);
    let task = format!("{array}_2");
    let start = Instant::now();
    while ok(Command::new("squeue").args(["-h", "-o", "%T", "-j", &task])).trim() != "RUNNING" {
        assert!(start.elapsed() < Duration::from_secs(300), "task 2 never ran");
        std::thread::sleep(Duration::from_millis(50));
    }
    ok(Command::new("scancel").arg(&task));
    wait(&[&array]);
    // The merge job depends on every task succeeding: it can never run now.
    let _ = Command::new("scancel").arg(&merge).status();
    wait(&[&merge]);
    let shards: Vec<PathBuf> = (0..4).map(|k| d.join(format!("cut/shards/{k}"))).filter(|p| p.exists()).collect();
    assert_eq!(shards.len(), 3, "shards written: {shards:?}");
    let m = bin().args(["campaign", "merge"]).args(&shards).arg("--out").arg(d.join("cut/merged")).output().unwrap();
    let err = String::from_utf8_lossy(&m.stderr);
    assert_eq!(m.status.code(), Some(2), "{err}");
    assert!(err.contains("missing shard 2 of 4"), "{err}");
    assert!(!d.join("cut/merged").exists());
    let out = ok(bin().args(["campaign", "resume"]).arg(d.join("cut")));
    assert!(out.contains("missing or incomplete shards: 2 (of 4)"), "{out}");
    let (array, merge) = ids(&out);
    wait(&[&array, &merge]);
    same_files(&d.join("cut/merged"), &d.join("whole"));
    let out = ok(bin().args(["campaign", "resume"]).arg(d.join("cut")));
    assert!(out.contains("nothing to resubmit"), "{out}");
}
