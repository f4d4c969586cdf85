//! The command line, run as a user would.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hexafly"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hexafly-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn learn_reports_and_writes_predictions() {
    let d = scratch("learn");
    let mut body = String::from("x1,x2,y\n");
    for i in 0..400 {
        let (a, b) = ((i as f64 * 0.37).sin(), (i as f64 * 0.11).cos());
        body += &format!("{a},{b},{}\n", a * b + 0.5 * a);
    }
    std::fs::write(d.join("train.csv"), &body).unwrap();
    let out = bin()
        .args(["learn", "--train"])
        .arg(d.join("train.csv"))
        .arg("--json")
        .arg("--out")
        .arg(d.join("o"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["samples_train"], 400);
    assert!(v["ndei_prequential_train"].as_f64().unwrap() < 1.0, "better than the mean");
    assert!(v["rules_final"].as_u64().unwrap() >= 1);
    assert!(v["ndei_frozen"].is_null(), "no test file: no frozen score");
    assert_eq!(v["warnings"], serde_json::json!([]), "a good fit says nothing");
    let preds = std::fs::read_to_string(d.join("o/predictions.csv")).unwrap();
    assert_eq!(preds.lines().count(), 401);
    // With a test file: frozen and prequential scores side by side.
    std::fs::write(d.join("test.csv"), body.lines().take(101).collect::<Vec<_>>().join("\n")).unwrap();
    let out = bin()
        .args(["learn", "--train"])
        .arg(d.join("train.csv"))
        .arg("--test")
        .arg(d.join("test.csv"))
        .arg("--json")
        .arg("--out")
        .arg(d.join("o2"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in ["ndei_frozen", "ndei_prequential", "rmse_frozen", "rmse_prequential"] {
        assert!(v[key].as_f64().unwrap() < 0.5, "{key} = {}", v[key]);
    }
    for key in
        ["additions", "prunings", "replacements", "merges", "rules_peak", "linear_changes", "rule_bases_replaced"]
    {
        assert!(v[key].is_u64(), "{key}");
    }
    // A smooth two-input surface: the output is mostly the rule base's.
    let w = v["stack_weight"].as_f64().unwrap();
    assert!((0.5..=1.0).contains(&w), "stack_weight = {w}");
    // One entry per input column, each in [0.02, 1].
    let rel = v["input_relevance"].as_array().unwrap();
    assert_eq!(rel.len(), 2);
    for r in rel {
        let r = r[1].as_f64().unwrap();
        assert!((0.02..=1.0).contains(&r), "relevance {r}");
    }
    let preds = std::fs::read_to_string(d.join("o2/predictions.csv")).unwrap();
    assert_eq!(preds.lines().next(), Some("target,frozen,prequential"));
    assert_eq!(preds.lines().count(), 101);
}

#[test]
fn learn_refits_on_request_and_refuses_bad_refit_settings() {
    let d = scratch("learn-refit");
    let mut body = String::from("x1,x2,y\n");
    for i in 0..1500 {
        let (a, b) = ((i as f64 * 0.37).sin(), (i as f64 * 0.11).cos());
        body += &format!("{a},{b},{}\n", a * b + 0.5 * a);
    }
    std::fs::write(d.join("train.csv"), &body).unwrap();
    let learn = |extra: &[&str], out: &str| {
        bin()
            .args(["learn", "--json", "--train"])
            .arg(d.join("train.csv"))
            .arg("--out")
            .arg(d.join(out))
            .args(extra)
            .output()
            .unwrap()
    };
    let out = learn(&[], "plain");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["refits"], 0, "off by default");
    let out = learn(&["--refit-every", "100", "--refit-window", "1000"], "refit");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["refits"].as_u64().unwrap() >= 5, "{}", v["refits"]);
    assert!(v["refit_changes"].is_u64());
    for (extra, needle) in [
        (&["--refit-every", "0"][..], "--refit-every"),
        (&["--refit-every", "ten"][..], "--refit-every"),
        (&["--refit-window", "100"][..], "--refit-every"),
        (&["--refit-every", "10", "--refit-window", "0"][..], "--refit-window"),
    ] {
        let out = learn(extra, "bad");
        assert_eq!(out.status.code(), Some(2), "{extra:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{extra:?}: {err}");
        assert!(!d.join("bad").exists(), "nothing written");
    }
}

#[test]
fn learn_refuses_a_bad_file_with_status_2_and_writes_nothing() {
    let d = scratch("bad");
    std::fs::write(d.join("bad.csv"), "a,b,y\n1,2,3\n1,oops,3\n").unwrap();
    let out = bin().args(["learn", "--train"]).arg(d.join("bad.csv")).arg("--out").arg(d.join("o")).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.csv: line 3, column 2 (b)"), "{err}");
    assert!(!d.join("o").exists(), "nothing written");
    let out = bin().args(["learn", "--train", "/no/such/file.csv"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    // A target whose square overflows (issue 25: JSON `null` scores, exit 0).
    std::fs::write(d.join("huge.csv"), "a,y\n1,3\n2,1.5e308\n").unwrap();
    let out = bin().args(["learn", "--train"]).arg(d.join("huge.csv")).arg("--out").arg(d.join("o")).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("huge.csv: line 3, column 2 (y)") && err.contains("magnitude at most 1e150"), "{err}");
    assert!(!d.join("o").exists(), "nothing written");
}

/// Issue 25: `learn` on a file whose rows cannot fit in the memory the
/// process may use aborted (a 250 MB CSV under a 4 GB limit). It is now
/// refused before any work, naming the file, its lines and both amounts,
/// and a file that fits is read as a stream into row-major numbers.
#[test]
fn learn_refuses_a_file_that_cannot_fit_before_any_work() {
    let d = scratch("learn-memory");
    // 12 million short rows (72 MB): about 1.15 GB to learn, under a 700 MB
    // address-space limit.
    let row = "1,2,3\n";
    let mut body = String::with_capacity(6 + row.len() * 12_000_000);
    body.push_str("a,b,y\n");
    for _ in 0..12_000_000 {
        body.push_str(row);
    }
    std::fs::write(d.join("big.csv"), &body).unwrap();
    drop(body);
    let exe = env!("CARGO_BIN_EXE_hexafly");
    let cmd = format!(
        "ulimit -v 700000 && exec '{exe}' learn --train '{}' --out '{}'",
        d.join("big.csv").display(),
        d.join("o").display()
    );
    let out = Command::new("sh").arg("-c").arg(&cmd).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("big.csv") && err.contains("12000001 lines of 3 columns") && err.contains("needs about"),
        "{err}"
    );
    assert!(!d.join("o").exists(), "nothing written");
    // The first 400 000 rows fit under the same limit and are learned.
    std::fs::write(d.join("part.csv"), &std::fs::read(d.join("big.csv")).unwrap()[..6 + 6 * 400_000]).unwrap();
    std::fs::remove_file(d.join("big.csv")).unwrap();
    let cmd = format!(
        "ulimit -v 700000 && exec '{exe}' learn --train '{}' --json --out '{}'",
        d.join("part.csv").display(),
        d.join("o2").display()
    );
    let out = Command::new("sh").arg("-c").arg(&cmd).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["samples_train"], 400_000);
}

#[test]
fn run_refuses_a_bad_scenario_with_status_2_and_writes_nothing() {
    let d = scratch("run-bad");
    std::fs::write(
        d.join("bad.toml"),
        "[reference]\nkind = \"constant\"\nlevel = 1.0\n[wind]\nturbulence = \"stormy\"\n",
    )
    .unwrap();
    let out = bin().arg("run").arg(d.join("bad.toml")).arg("--out").arg(d.join("o")).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    // The level is a serde enum: the parser names the line, the column and the allowed spellings.
    assert!(err.contains("bad.toml: TOML parse error at line 5, column 14"), "{err}");
    assert!(err.contains("unknown variant `stormy`, expected one of `none`, `light`, `moderate`, `severe`"), "{err}");
    assert!(!d.join("o").exists(), "nothing written");
    std::fs::write(d.join("unknown.toml"), "colour = \"red\"\n[reference]\nkind = \"constant\"\nlevel = 1.0\n")
        .unwrap();
    let out = bin().arg("run").arg(d.join("unknown.toml")).arg("--out").arg(d.join("o")).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown field `colour`"));
    let out = bin().args(["run", "/no/such/scenario.toml"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn run_flies_a_scenario_and_writes_its_files() {
    let d = scratch("run-ok");
    std::fs::write(
        d.join("s.toml"),
        "duration = 4.0\ncontrollers = [\"px4\", \"constant\"]\n[reference]\nkind = \"square\"\namplitude = 0.5\nfreq = 0.5\n",
    )
    .unwrap();
    let out = bin().arg("run").arg(d.join("s.toml")).arg("--out").arg(d.join("o")).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for f in ["table.json", "table.md", "index.html", "s-px4.csv", "s-constant.csv", "s-altitude.svg"] {
        assert!(d.join("o").join(f).exists(), "{f}");
    }
}

#[test]
fn reproduce_refuses_an_unwritable_folder() {
    let out = bin().args(["reproduce", "--out", "/proc/hexafly-cannot-write"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/proc/hexafly-cannot-write"));
}

#[test]
fn a_campaign_refuses_an_unwritable_folder_before_it_flies() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let start = std::time::Instant::now();
    let out = bin()
        .args(["campaign", "run"])
        .arg(root.join("scenarios/campaign.toml"))
        .args(["--runs", "2000", "--out", "/proc/hexafly-cannot-write"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/proc/hexafly-cannot-write"));
    // 2000 runs × 4 controllers would fly for over a minute.
    assert!(start.elapsed() < std::time::Duration::from_secs(10), "refused before flying");
}

/// Run `hexafly <args>` expecting status 2, a message holding every one of
/// `needles`, and an output folder `o` inside `d` that was never created.
fn refused(d: &std::path::Path, args: &[&std::ffi::OsStr], needles: &[&str]) {
    let out = bin().args(args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: `{n}` not in: {err}");
    }
    assert!(!d.join("o").exists(), "{args:?}: wrote {}", d.join("o").display());
}

fn run_refused(d: &std::path::Path, scenario: &str, needles: &[&str]) {
    let f = d.join("s.toml");
    std::fs::write(&f, scenario).unwrap();
    let o = d.join("o");
    refused(d, &["run".as_ref(), f.as_os_str(), "--out".as_ref(), o.as_os_str()], needles);
}

const REF: &str = "[reference]\nkind = \"constant\"\nlevel = 1.0\n";

#[test]
fn scenario_names_are_file_name_components() {
    let d = scratch("names");
    for name in ["../../x", "/tmp/abs", "a/b", "", ".hidden", "a\\\\b", &"n".repeat(65)] {
        run_refused(&d, &format!("name = \"{name}\"\n{REF}"), &["name should be 1 to 64 characters"]);
    }
    assert!(!d.parent().unwrap().join("x-g-controller.csv").exists());
}

#[test]
fn rates_must_divide_and_flights_must_fit_the_sample_budget() {
    let d = scratch("rates");
    run_refused(&d, &format!("[rates]\nplant_hz = 1000.0\ncontrol_hz = 300.0\n{REF}"), &["should divide", "3.333"]);
    run_refused(
        &d,
        &format!("duration = 3600.0\n[rates]\nplant_hz = 100000.0\ncontrol_hz = 100000.0\n{REF}"),
        &["recorded samples", "1.44e9"],
    );
    run_refused(&d, &format!("duration = 0.005\n{REF}"), &["at least two control periods"]);
}

#[test]
fn conflicting_or_repeated_settings_are_refused() {
    let d = scratch("conflicts");
    run_refused(
        &d,
        &format!("{REF}[[fault]]\ntime = 1.0\nrotor = 0\nefficiency = 0.5\nstuck = 100.0\n"),
        &["fault[0] needs exactly one of"],
    );
    run_refused(&d, &format!("controllers = [\"px4\", \"px4\"]\n{REF}"), &["controllers[1] names `px4` a second time"]);
    let mut gusts = String::from(REF);
    for _ in 0..10_001 {
        gusts += "[[gust]]\nt0 = 1.0\nlength = 1.0\namplitude = 1.0\naxis = \"up\"\n";
    }
    run_refused(&d, &gusts, &["gust should hold at most 10000 entries"]);
    // Numbers in messages are short.
    run_refused(&d, &format!("{REF}[uncertainty]\nmass = 1e300\n"), &["uncertainty.mass", "but is 1e300"]);
}

#[test]
fn reference_tables_are_bounded_regular_files_of_numbers() {
    let d = scratch("tables");
    let csv = |body: &str| {
        std::fs::write(d.join("ref.csv"), body).unwrap();
        "[reference]\nkind = \"csv\"\nfile = \"ref.csv\"\n".to_string()
    };
    run_refused(&d, &csv("nan,5\n1,2\n"), &["line 1", "not a finite number"]);
    // A first row with a number in it is data, not a header to drop.
    run_refused(&d, &csv("2.5,hello\n3,1\n"), &["line 1", "column 2 (h)", "`hello` is not a finite number"]);
    // Issue 25: a quote was reported as a bad number, without saying why.
    run_refused(&d, &csv("t,h\n0,0\n1,\"2\n"), &["line 3", "column 2 (h)", "`\"2` is not a number", "without quotes"]);
    run_refused(&d, &csv("t,h\n0,0\n1,1.7e308\n"), &["line 3", "column 2 (h)", "[-1000, 1000]", "1.7e308"]);
    // A sparse file larger than the cap is refused without being read.
    let big = std::fs::File::create(d.join("ref.csv")).unwrap();
    big.set_len(65 << 20).unwrap();
    drop(big);
    run_refused(&d, "[reference]\nkind = \"csv\"\nfile = \"ref.csv\"\n", &["larger than the 64 MiB limit"]);
    // A FIFO would block a reader forever: it is refused up front.
    let fifo = d.join("fifo.csv");
    let made = Command::new("mkfifo").arg(&fifo).status().map(|s| s.success()).unwrap_or(false);
    if made {
        run_refused(&d, "[reference]\nkind = \"csv\"\nfile = \"fifo.csv\"\n", &["not a regular file"]);
    }
}

#[test]
fn campaign_counts_and_conflicts_are_refused() {
    let d = scratch("campaign-limits");
    let c = d.join("c.toml");
    std::fs::write(&c, "runs = 4\nreferences = [\"constant\"]\n").unwrap();
    let o = d.join("o");
    let base = |extra: &[&str]| {
        let mut v: Vec<std::ffi::OsString> =
            vec!["campaign".into(), "run".into(), c.clone().into(), "--out".into(), o.clone().into()];
        v.extend(extra.iter().map(|s| s.into()));
        v
    };
    let call = |extra: &[&str], needles: &[&str]| {
        let args = base(extra);
        let refs: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_os_str()).collect();
        refused(&d, &refs, needles);
    };
    call(&["--runs", "0"], &["--runs should be in [1, 10000000], but is 0"]);
    call(&["--runs", "1000000000000"], &["--runs should be in [1, 10000000]"]);
    call(&["--jobs", "100000"], &["--jobs should be in [1, 256]"]);
    call(&["--runs", "2", "--shard", "3/4"], &["shard 3 holds no runs"]);
    call(&["--runs", "4", "--shard", "1/5"], &["N should be at most the number of runs (4)"]);
    std::fs::write(d.join("s.toml"), REF).unwrap();
    std::fs::write(&c, "scenario = \"s.toml\"\nwind = [\"severe\"]\n").unwrap();
    call(&[], &["would be ignored beside it", "wind"]);
    std::fs::write(&c, "controllers = [\"px4\", \"px4\"]\n").unwrap();
    call(&[], &["controllers[1] names `px4` a second time"]);
    std::fs::write(&c, format!("references = [{}]\n", vec!["\"sine\""; 101].join(", "))).unwrap();
    call(&[], &["references should hold 1 to 100 entries, but holds 101"]);
}

/// A campaign's base scenario resolves its reference CSV against its own
/// folder, not the campaign file's.
#[test]
fn relative_paths_resolve_against_the_file_that_names_them() {
    let d = scratch("relative");
    std::fs::create_dir_all(d.join("sub")).unwrap();
    std::fs::write(d.join("sub/ref.csv"), "0,1\n20,1\n").unwrap();
    // A decoy of the same name beside the campaign file: must not be read.
    std::fs::write(d.join("ref.csv"), "not,a,table\n").unwrap();
    std::fs::write(
        d.join("sub/s.toml"),
        "duration = 2.0\ncontrollers = [\"pid-tuned\"]\n[reference]\nkind = \"csv\"\nfile = \"ref.csv\"\n",
    )
    .unwrap();
    std::fs::write(d.join("c.toml"), "runs = 2\nscenario = \"sub/s.toml\"\n").unwrap();
    let out = bin().args(["campaign", "run"]).arg(d.join("c.toml")).arg("--out").arg(d.join("o")).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

/// A re-used `--out` holds exactly the new run's files (the earlier run's
/// CSV of a controller not flown again is gone), keeps a file the user put
/// there, and no staging folder is left beside it.
#[test]
fn a_reused_out_folder_holds_exactly_the_new_run() {
    let d = scratch("reuse");
    let s = d.join("s.toml");
    let o = d.join("o");
    let run = |controllers: &str| {
        std::fs::write(&s, format!("duration = 1.0\ncontrollers = [{controllers}]\n{REF}")).unwrap();
        let out = bin().arg("run").arg(&s).arg("--out").arg(&o).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    };
    run("\"px4\", \"pid-tuned\"");
    assert!(o.join("s-pid-tuned.csv").exists());
    // A file the user put there: refused before any work (issue 25), nothing changed.
    std::fs::write(o.join("my-notes.txt"), "mine").unwrap();
    std::fs::write(&s, format!("duration = 1.0\ncontrollers = [\"px4\"]\n{REF}")).unwrap();
    let out = bin().arg("run").arg(&s).arg("--out").arg(&o).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("holds `my-notes.txt`, which no earlier run of hexafly wrote there"), "{err}");
    assert!(o.join("s-pid-tuned.csv").exists() && out.stdout.is_empty());
    std::fs::rename(o.join("my-notes.txt"), d.join("my-notes.txt")).unwrap();
    run("\"px4\"");
    assert!(o.join("s-px4.csv").exists());
    assert!(!o.join("s-pid-tuned.csv").exists(), "a stale CSV of the earlier run");
    let left: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("hexafly-tmp"))
        .collect();
    assert!(left.is_empty(), "staging left: {left:?}");
}

/// Messages name the file, line and column: a bad cell in a shard's
/// `runs.csv`, a learn file with too many input columns, a tiny mass.
#[test]
fn messages_name_the_place() {
    let d = scratch("places");
    std::fs::create_dir_all(d.join("shard")).unwrap();
    std::fs::write(
        d.join("shard/runs.csv"),
        "run,controller,scenario,status,rmse_m,max_abs_error_m\n0,px4,s,ok,abc,0.1\n",
    )
    .unwrap();
    std::fs::write(
        d.join("shard/shard.json"),
        r#"{"campaign_sha256": "0000000000000000000000000000000000000000000000000000000000000000", "seed": 0, "runs": 1, "shard": 0, "shards": 1, "version": "0"}"#,
    )
    .unwrap();
    let (shard, o) = (d.join("shard"), d.join("o"));
    refused(
        &d,
        &["campaign".as_ref(), "merge".as_ref(), shard.as_os_str(), "--out".as_ref(), o.as_os_str()],
        &["runs.csv: line 2, column 5 (rmse_m)"],
    );
    let header: Vec<String> = (0..201).map(|j| format!("x{j}")).collect();
    let row: Vec<String> = (0..201).map(|j| j.to_string()).collect();
    std::fs::write(d.join("wide.csv"), format!("{}\n{}\n", header.join(","), row.join(","))).unwrap();
    let wide = d.join("wide.csv");
    refused(
        &d,
        &["learn".as_ref(), "--train".as_ref(), wide.as_os_str(), "--out".as_ref(), o.as_os_str()],
        &["wide.csv: has 200 input columns besides the target; at most 64"],
    );
    run_refused(
        &d,
        &format!("{REF}[plant]\nmass = 1e-300\n"),
        &["plant.mass should be in [0.001, 10000], but is 1e-300"],
    );
}

/// A path that would break out of a generated job script (a newline in
/// `--out` once ran an injected command; `%` is a Slurm filename pattern)
/// is refused before anything is written.
#[test]
fn slurm_refuses_paths_that_would_be_read_as_script() {
    let d = scratch("slurm-inject");
    let c = d.join("c.toml");
    std::fs::write(&c, "runs = 4\nreferences = [\"constant\"]\n").unwrap();
    for (name, needle) in [("x\ntouch pwned", "the control character '\\n'"), ("y%A", "`%` (a Slurm filename pattern)")]
    {
        let out =
            bin().args(["campaign", "run"]).arg(&c).args(["--slurm", "2", "--out"]).arg(d.join(name)).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains("--out: a path in a Slurm job may not hold") && err.contains(needle), "{err}");
        assert!(!d.join(name).exists() && !d.join("pwned").exists());
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// Issue 25: a `job.json` edited to 1e12 shards made `campaign resume`
/// loop over them for ever. Sizes this tool could not have written are
/// refused by name before any shard is looked at (no scheduler needed).
#[test]
fn resume_refuses_a_job_whose_sizes_it_could_not_have_written() {
    let d = scratch("resume-sizes");
    let c = d.join("c.toml");
    std::fs::write(&c, "runs = 4\nreferences = [\"constant\"]\n").unwrap();
    let job = d.join("job");
    let out = bin().args(["campaign", "run"]).arg(&c).args(["--slurm", "2", "--out"]).arg(&job).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let path = job.join("slurm/job.json");
    let good = std::fs::read_to_string(&path).unwrap();
    for (from, to, needle) in [
        ("\"shards\": 2", "\"shards\": 1000000000000", "shards should be in [1, 4]"),
        ("\"runs\": 4", "\"runs\": 0", "runs should be in [1, 10000000]"),
    ] {
        assert!(good.contains(from), "{good}");
        std::fs::write(&path, good.replace(from, to)).unwrap();
        let start = std::time::Instant::now();
        let out = bin().args(["campaign", "resume"]).arg(&job).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains("job.json") && err.contains(needle), "{err}");
        assert!(start.elapsed() < std::time::Duration::from_secs(10), "no loop over the shards");
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// Issue 25: after the campaign's inputs changed (the campaign file, or a
/// reference CSV its base scenario reads), `resume` submitted tasks that all
/// refused to run and a merge that never started. It refuses first, naming
/// the file and both hashes (no scheduler needed: it stops before sbatch).
#[test]
fn resume_refuses_a_job_whose_campaign_inputs_changed() {
    let d = scratch("resume-changed");
    std::fs::write(d.join("r.csv"), "t,h\n0,0\n5,1\n").unwrap();
    std::fs::write(d.join("s.toml"), "[reference]\nkind = \"csv\"\nfile = \"r.csv\"\n").unwrap();
    let c = d.join("c.toml");
    std::fs::write(&c, "runs = 4\nscenario = \"s.toml\"\n").unwrap();
    let job = d.join("job");
    let out = bin().args(["campaign", "run"]).arg(&c).args(["--slurm", "2", "--out"]).arg(&job).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for (file, text) in [("r.csv", "t,h\n0,0\n5,2\n"), ("c.toml", "runs = 4\nseed = 1\nscenario = \"s.toml\"\n")] {
        let before = std::fs::read(d.join(file)).unwrap();
        std::fs::write(d.join(file), text).unwrap();
        let out = bin().args(["campaign", "resume"]).arg(&job).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{file}: {err}");
        assert!(err.contains("c.toml") && err.contains("have changed since the job was written"), "{file}: {err}");
        assert!(!err.contains("sbatch") && out.stdout.is_empty(), "{file}: {err}");
        std::fs::write(d.join(file), before).unwrap();
    }
    // Restored, it gets as far as the scheduler (kept off PATH: nothing is submitted).
    let out = bin().args(["campaign", "resume"]).arg(&job).env("PATH", d.join("no-bin")).output().unwrap();
    let all = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(all.contains("missing or incomplete shards: 0, 1 (of 2)") && all.contains("cannot run sbatch"), "{all}");
    let _ = std::fs::remove_dir_all(&d);
}

/// Issue 25: `campaign run --scenario S --expect-sha256 WRONG` flew anyway.
#[test]
fn a_wrong_expect_sha256_is_refused_with_a_scenario_too() {
    let d = scratch("expect-scenario");
    std::fs::write(d.join("s.toml"), "duration = 2.0\n[reference]\nkind = \"constant\"\nlevel = 1.0\n").unwrap();
    let out = bin()
        .args(["campaign", "run", "--scenario"])
        .arg(d.join("s.toml"))
        .args(["--runs", "2", "--expect-sha256", &"0".repeat(64), "--out"])
        .arg(d.join("o"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("s.toml: the scenario's inputs are not the expected ones"), "{err}");
    assert!(!d.join("o").exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// `--slurm N` writes the job without a scheduler; a task whose campaign
/// file was edited, or that finds another binary, refuses to run.
#[test]
fn slurm_tasks_refuse_an_edited_campaign_or_another_binary() {
    let d = scratch("slurm-script");
    let c = d.join("c.toml");
    std::fs::write(&c, "runs = 4\nreferences = [\"constant\"]\n").unwrap();
    let out =
        bin().args(["campaign", "run"]).arg(&c).args(["--slurm", "2", "--out"]).arg(d.join("job")).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("sbatch --parsable") && stdout.contains("--dependency=afterok:$ARRAY"), "{stdout}");
    let script = d.join("job/slurm/array.sh");
    let text = std::fs::read_to_string(&script).unwrap();
    assert!(text.contains("#SBATCH --array=0-1") && text.contains("--shard \"$k/2\""), "{text}");
    // An edited campaign file.
    std::fs::write(&c, "runs = 4\nreferences = [\"sine\"]\n").unwrap();
    let task = |script: &Path| Command::new("bash").arg(script).env("SLURM_ARRAY_TASK_ID", "0").output().unwrap();
    let r = task(&script);
    assert_eq!(r.status.code(), Some(2), "{}", String::from_utf8_lossy(&r.stderr));
    assert!(String::from_utf8_lossy(&r.stderr).contains("have changed since the job was written"));
    assert!(!d.join("job/shards/0").exists());
    // Another binary in the job's place.
    let other = d.join("other.sh");
    let bin_path = env!("CARGO_BIN_EXE_hexafly");
    std::fs::write(&other, text.replace(&format!("bin='{bin_path}'"), "bin='/bin/true'")).unwrap();
    let r = task(&other);
    assert_eq!(r.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&r.stderr).contains("is not the binary this job was written for"));
}

/// `[controllers.<name>]` tables set a controller's parameters over its
/// defaults: they fly, and a bad key or value is refused by name.
#[test]
fn scenario_files_set_controller_parameters() {
    let d = scratch("settings");
    let s = d.join("s.toml");
    std::fs::write(
        &s,
        format!(
            "duration = 3.0\n{REF}[controllers.pid-tuned]\nki = 0.0\n[controllers.g-controller]\nsmc.g0 = 3.0\nrules.r_max = 4\n[controllers.px4]\n"
        ),
    )
    .unwrap();
    let out = bin().arg("run").arg(&s).arg("--out").arg(d.join("ok")).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let table = std::fs::read_to_string(d.join("ok/table.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&table).unwrap();
    let names: Vec<&str> = v["rows"].as_array().unwrap().iter().map(|r| r["controller"].as_str().unwrap()).collect();
    assert_eq!(names, ["pid-tuned", "g-controller", "px4"], "file order");
    run_refused(
        &d,
        &format!("{REF}[controllers.pid-tuned]\nkq = 1.0\n"),
        &["controllers.pid-tuned.kq is not a setting"],
    );
    run_refused(
        &d,
        &format!("{REF}[controllers.g-controller]\nnu = -1.0\n"),
        &["controllers.g-controller: nu should be in [0, inf)"],
    );
    run_refused(&d, &format!("{REF}[controllers.pid-9]\n"), &["controllers[0] should be one of"]);
}

/// A file given to the wrong subcommand is recognised and named; a run in
/// which every controller crashed exits 1 (its files are written).
#[test]
fn wrong_files_are_named_and_all_crashed_is_not_success() {
    let d = scratch("wrong-file");
    let c = d.join("c.toml");
    std::fs::write(&c, "runs = 3\nreferences = [\"sine\"]\n").unwrap();
    let o = d.join("o");
    refused(
        &d,
        &["run".as_ref(), c.as_os_str(), "--out".as_ref(), o.as_os_str()],
        &["this is a campaign file", "hexafly campaign"],
    );
    let s = d.join("s.toml");
    std::fs::write(&s, REF).unwrap();
    refused(
        &d,
        &["campaign".as_ref(), "run".as_ref(), s.as_os_str(), "--out".as_ref(), o.as_os_str()],
        &["this is a scenario file", "--scenario"],
    );
    std::fs::write(&s, format!("duration = 5.0\ncontrollers = [\"constant\"]\n[constant]\nu = 0.0\n{REF}")).unwrap();
    let out = bin().arg("run").arg(&s).arg("--out").arg(&o).output().unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("every controller crashed"));
    assert!(o.join("table.json").exists());
}

#[test]
fn campaign_merge_and_resume_have_their_own_help() {
    for (word, needles) in [
        ("merge", &["Usage: hexafly campaign merge", "[SHARDS]...", "--job <JOB>", "--out"][..]),
        ("resume", &["Usage: hexafly campaign resume", "<JOB>", "missing or incomplete"][..]),
    ] {
        let out = bin().args(["campaign", word, "--help"]).output().unwrap();
        assert!(out.status.success());
        let text = String::from_utf8_lossy(&out.stdout);
        for n in needles {
            assert!(text.contains(n), "`campaign {word} --help` lacks `{n}`:\n{text}");
        }
        assert!(!text.contains("--scenario"), "`campaign {word} --help` shows the campaign help:\n{text}");
    }
}

#[test]
fn version_names_the_commit() {
    let out = bin().arg("--version").output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && text.starts_with("hexafly 0.") && text.contains("(commit "), "{text}");
}

#[test]
fn run_flies_several_files_after_checking_them_all() {
    let d = scratch("several");
    let short = |level: f64| {
        format!("duration = 2.0\ncontrollers = [\"pid-tuned\"]\n[reference]\nkind = \"constant\"\nlevel = {level}\n")
    };
    std::fs::write(d.join("a.toml"), short(1.0)).unwrap();
    std::fs::write(d.join("b.toml"), short(2.0)).unwrap();
    std::fs::write(d.join("bad.toml"), "duration = -1.0\n[reference]\nkind = \"constant\"\nlevel = 1.0\n").unwrap();
    // A bad file anywhere: exit 2, nothing flown or written.
    let out = bin().current_dir(&d).args(["run", "a.toml", "bad.toml", "--out", "o"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("bad.toml: duration should be in (0, 3600]"));
    assert!(!d.join("o").exists());
    // Two good files: one folder each under --out.
    let out = bin().current_dir(&d).args(["run", "a.toml", "b.toml", "--out", "o"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(d.join("o/a/table.json").is_file() && d.join("o/b/table.json").is_file());
    // The same stem twice would share a folder.
    std::fs::create_dir_all(d.join("x")).unwrap();
    std::fs::write(d.join("x/a.toml"), short(1.0)).unwrap();
    let out = bin().current_dir(&d).args(["run", "a.toml", "x/a.toml"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("would write the same folder a"));
    let _ = std::fs::remove_dir_all(&d);
}

/// A 4-run campaign flown as shards `s0` and `s1` inside `d`.
fn two_shards(d: &std::path::Path) {
    let c = d.join("c.toml");
    std::fs::write(&c, "runs = 4\nseed = 1\nduration = 2.0\nevent_time = [0.5, 1.5]\nreferences = [\"constant\"]\ncontrollers = [\"constant\"]\n").unwrap();
    for k in 0..2 {
        let out = bin()
            .args(["campaign", "run"])
            .arg(&c)
            .args(["--shard", &format!("{k}/2"), "--out"])
            .arg(d.join(format!("s{k}")))
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
}

/// `campaign merge` refuses to write its result over one of its inputs.
#[test]
fn merge_refuses_an_output_that_is_one_of_its_shards() {
    let d = scratch("merge-into-shard");
    two_shards(&d);
    let before = std::fs::read(d.join("s1").join("runs.csv")).unwrap();
    let out = bin()
        .args(["campaign", "merge"])
        .arg(d.join("s0"))
        .arg(d.join("s1"))
        .arg("--out")
        .arg(d.join("s1"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("is one of the shard folders it reads"));
    assert_eq!(std::fs::read(d.join("s1").join("runs.csv")).unwrap(), before, "the shard is untouched");
}

/// A hand-edited `shard.json` is refused by name before anything is sized
/// by it (issue 25: `shards` 1e15 aborted on a 16 PB allocation, a
/// non-ASCII hash panicked), and nothing is written.
#[test]
fn merge_refuses_shard_identities_no_campaign_writes() {
    let d = scratch("merge-bad-identity");
    two_shards(&d);
    let good = std::fs::read_to_string(d.join("s0").join("shard.json")).unwrap();
    let sha = good.split('"').nth(3).unwrap().to_string();
    for (edit, needle) in [
        (good.replace("\"shards\": 2", "\"shards\": 1000000000000000"), "shards should be in [1, runs = 4]"),
        (good.replace("\"runs\": 4", "\"runs\": 1000000000000000"), "runs should be in [1, 10000000]"),
        (good.replace(&sha, &"é".repeat(32)), "campaign_sha256 should be 64 lowercase hexadecimal digits"),
        (good.replace(&sha, "abc"), "campaign_sha256 should be 64 lowercase hexadecimal digits, but is `abc`"),
        (good.replace("\"shard\": 0", "\"shard\": 7"), "shard should be in [0, shards = 2), but is 7"),
    ] {
        std::fs::write(d.join("s0").join("shard.json"), &edit).unwrap();
        let out = bin()
            .args(["campaign", "merge"])
            .arg(d.join("s0"))
            .arg(d.join("s1"))
            .arg("--out")
            .arg(d.join("m"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains("shard.json") && err.contains(needle), "{needle}: {err}");
        assert!(!d.join("m").exists(), "nothing written");
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// Every file of folder `d` with its bytes, hidden staging folders listed
/// by name (their contents are the killed run's).
fn snapshot_dir(d: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(d)
        .unwrap()
        .flatten()
        .map(|e| {
            let n = e.file_name().to_string_lossy().into_owned();
            let bytes = if e.path().is_file() { std::fs::read(e.path()).unwrap() } else { Vec::new() };
            (n, bytes)
        })
        .collect();
    v.sort();
    v
}

/// Crash injection (issue 25): a command writing into `out`, which holds
/// an earlier result (written by `old`), beside a file of the user's, is
/// killed with SIGKILL at `kills` seeded moments: at `T (from + u span)`
/// after it starts, with `T` an uninterrupted run's wall time and `u` a
/// seeded draw in [0, 1) (so that the moments cover where it writes and
/// commits, which is at its end). Each
/// time, the next run of `new` succeeds, and `out` then holds exactly the
/// complete new result (the user's file untouched), every file byte for byte as
/// an uninterrupted run writes it. Returns how many kills left something
/// the next run reported and cleaned.
fn killed_at_random_moments(
    out: &std::path::Path,
    old: &dyn Fn() -> Command,
    new: &dyn Fn() -> Command,
    kills: usize,
    from: f64,
    span: f64,
    seed: u64,
) -> usize {
    let quiet = |mut c: Command| c.stdout(std::process::Stdio::null()).stderr(std::process::Stdio::null()).spawn();
    // The new result as an uninterrupted run writes it.
    let _ = std::fs::remove_dir_all(out);
    let t0 = std::time::Instant::now();
    assert!(new().output().unwrap().status.success());
    let full = t0.elapsed().as_secs_f64();
    let reference = snapshot_dir(out);
    std::fs::remove_dir_all(out).unwrap();
    let (mut state, mut recovered) = (seed, 0);
    for k in 0..kills {
        assert!(old().output().unwrap().status.success(), "kill {k}: the earlier result");
        let notes = out.parent().unwrap().join("notes.txt");
        std::fs::write(&notes, "mine").unwrap();
        // A seeded delay (xorshift) within the span, where the command writes and commits.
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let u = (state >> 11) as f64 / (1u64 << 53) as f64;
        let delay = std::time::Duration::from_secs_f64(full * (from + u * span));
        let mut child = quiet(new()).unwrap();
        std::thread::sleep(delay);
        let _ = child.kill();
        let _ = child.wait();
        let next = new().output().unwrap();
        let err = String::from_utf8_lossy(&next.stderr);
        assert!(next.status.success(), "kill {k} after {delay:?}: {err}");
        if err.contains("cleaned the staging folder of a killed run") {
            recovered += 1;
        }
        let got = snapshot_dir(out);
        assert_eq!(std::fs::read(&notes).unwrap(), b"mine", "the user's file stays");
        let names = |v: &[(String, Vec<u8>)]| v.iter().map(|f| f.0.clone()).collect::<Vec<_>>();
        assert_eq!(names(&got), names(&reference), "kill {k} after {delay:?}: not the complete new result");
        for ((n, a), (_, b)) in got.iter().zip(&reference) {
            // Step timings (timings.json, the page, and so their hashes in
            // the manifest) vary; everything else is deterministic.
            let listed = |m: &[u8]| -> Vec<String> {
                String::from_utf8_lossy(m).lines().filter_map(|l| l.split_once("  ").map(|x| x.1.to_string())).collect()
            };
            if n == "index.html" || n == "timings.json" {
                assert!(!a.is_empty(), "kill {k}: {n} is empty");
            } else if n == ".hexafly-files" {
                assert_eq!(listed(a), listed(b), "kill {k}: the manifest lists other files");
            } else {
                assert!(a == b, "kill {k}: {n} differs from an uninterrupted run's");
            }
        }
        std::fs::remove_dir_all(out).unwrap();
    }
    recovered
}

/// `hexafly run`, killed at 50 seeded moments in its first 60 ms.
#[test]
fn runs_killed_at_random_moments_leave_nothing_the_next_run_cannot_restore() {
    let d = scratch("kill9");
    let (a, b) = (d.join("a.toml"), d.join("b.toml"));
    std::fs::write(
        &a,
        "duration = 1.0\ncontrollers = [\"pid-tuned\"]\n[reference]\nkind = \"constant\"\nlevel = 1.0\n",
    )
    .unwrap();
    std::fs::write(&b, "duration = 3.0\ncontrollers = [\"pid-tuned\", \"px4\"]\n[reference]\nkind = \"sine\"\namplitude = 1.0\nfreq = 0.2\n").unwrap();
    let out = d.join("o");
    let run = |s: &std::path::Path| {
        let mut c = bin();
        c.arg("run").arg(s).arg("--out").arg(&out);
        c
    };
    let recovered = killed_at_random_moments(&out, &|| run(&a), &|| run(&b), 50, 0.0, 1.1, 0x2545_f491_4f6c_dd1d);
    eprintln!("run: {recovered} of 50 kills left something the next run cleaned");
    assert!(recovered > 0, "no kill landed while a run was writing");
    let _ = std::fs::remove_dir_all(&d);
}

/// `campaign run` and `campaign merge`, killed at 25 seeded moments each
/// (a campaign of 8 flights takes about 50 ms here, a merge about 7 ms;
/// both write their few files through the same staged commit in their last
/// millisecond, so the campaign's moments are drawn around its end).
#[test]
fn campaigns_and_merges_killed_at_random_moments_leave_nothing_the_next_run_cannot_restore() {
    let d = scratch("kill9-campaign");
    let campaign = |runs: usize| {
        let p = d.join(format!("c{runs}.toml"));
        std::fs::write(&p, format!("runs = {runs}\nseed = 1\nduration = 2.0\nevent_time = [0.5, 1.5]\nreferences = [\"constant\"]\ncontrollers = [\"constant\", \"pid-tuned\"]\n")).unwrap();
        p
    };
    let (c4, c8) = (campaign(4), campaign(8));
    let out = d.join("o");
    let run = |c: &std::path::Path, out: &std::path::Path, shard: Option<&str>| {
        let mut cmd = bin();
        cmd.args(["campaign", "run"]).arg(c).arg("--out").arg(out);
        if let Some(s) = shard {
            cmd.args(["--shard", s]);
        }
        cmd
    };
    let flown = killed_at_random_moments(
        &out,
        &|| run(&c4, &out, None),
        &|| run(&c8, &out, None),
        25,
        0.85,
        0.3,
        0x9e37_79b9_7f4a_7c15,
    );
    // Merges: the earlier result merges c4's shards, the new one c8's.
    for (c, tag) in [(&c4, "4"), (&c8, "8")] {
        for k in 0..2 {
            let s = d.join(format!("s{tag}-{k}"));
            assert!(run(c, &s, Some(&format!("{k}/2"))).output().unwrap().status.success());
        }
    }
    let merge = |tag: &str| {
        let mut cmd = bin();
        cmd.args(["campaign", "merge"])
            .arg(d.join(format!("s{tag}-0")))
            .arg(d.join(format!("s{tag}-1")))
            .arg("--out")
            .arg(&out);
        cmd
    };
    let merged = killed_at_random_moments(&out, &|| merge("4"), &|| merge("8"), 25, 0.3, 0.9, 0x1234_5678_9abc_def1);
    eprintln!("campaign: {flown} of 25 kills, merge: {merged} of 25 left something the next run cleaned");
    assert!(flown + merged > 0, "no kill landed while a campaign or a merge was writing");
    let _ = std::fs::remove_dir_all(&d);
}

/// `reproduce`, killed at 6 seeded moments around the end of an
/// uninterrupted run (where it writes and commits). Ignored by
/// default: each kill costs two full runs (about a minute);
/// `cargo test --release -p hexafly --test cli -- --ignored reproduce_killed`.
#[test]
#[ignore = "about six minutes: two full reproduce runs per kill"]
fn reproduce_killed_at_random_moments_leaves_nothing_the_next_run_cannot_restore() {
    let d = scratch("kill9-reproduce");
    let out = d.join("o");
    let reproduce = || {
        let mut c = bin();
        c.arg("reproduce").arg("--out").arg(&out);
        c
    };
    // Within the last 10 % of an uninterrupted run and 5 % past it. The
    // earlier and the new result are the same command's here (it has no
    // input), so this checks that the next run restores a complete result
    // and keeps the user's file, not which of the two it is.
    let recovered = killed_at_random_moments(&out, &reproduce, &reproduce, 6, 0.9, 0.15, 0x0bad_cafe_f00d_d00d);
    eprintln!("reproduce: {recovered} of 6 kills left something the next run cleaned");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn shards_flown_from_a_changed_base_scenario_or_table_are_not_merged() {
    let d = scratch("shard-inputs");
    std::fs::write(d.join("profile.csv"), "0,0\n1,1\n20,1\n").unwrap();
    let base = |level: f64| {
        format!("name = \"b\"\nduration = 2.0\ncontrollers = [\"pid-tuned\"]\n[reference]\nkind = \"csv\"\nfile = \"profile.csv\"\n# {level}\n")
    };
    std::fs::write(d.join("base.toml"), base(1.0)).unwrap();
    std::fs::write(d.join("camp.toml"), "scenario = \"base.toml\"\nruns = 2\nseed = 1\n").unwrap();
    let shard = |k: u32, out: &str| {
        let o = bin()
            .args(["campaign", "run"])
            .arg(d.join("camp.toml"))
            .args(["--shard", &format!("{k}/2"), "--out"])
            .arg(d.join(out))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let merge = |a: &str, b: &str| {
        bin().args(["campaign", "merge"]).arg(d.join(a)).arg(d.join(b)).arg("--out").arg(d.join("m")).output().unwrap()
    };
    shard(0, "a");
    shard(1, "b");
    assert!(merge("a", "b").status.success(), "the same inputs merge");
    let _ = std::fs::remove_dir_all(d.join("m"));
    // The base scenario changes between the shards: not one campaign.
    std::fs::write(d.join("base.toml"), base(2.0)).unwrap();
    shard(1, "c");
    let o = merge("a", "c");
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("is from another campaign"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // Nor does the reference table it reads.
    std::fs::write(d.join("base.toml"), base(1.0)).unwrap();
    std::fs::write(d.join("profile.csv"), "0,0\n1,2\n20,2\n").unwrap();
    shard(1, "e");
    assert_eq!(merge("a", "e").status.code(), Some(2));
    assert!(!d.join("m").exists(), "a refused merge writes nothing");
}

#[test]
fn merge_checks_every_row_of_every_shard() {
    let d = scratch("merge-rows");
    std::fs::write(
        d.join("b.toml"),
        "name = \"b\"\nduration = 1.0\ncontrollers = [\"pid-tuned\", \"px4\"]\n[reference]\nkind = \"constant\"\nlevel = 1.0\n",
    )
    .unwrap();
    for k in 0..2 {
        let o = bin()
            .args(["campaign", "run", "--scenario"])
            .arg(d.join("b.toml"))
            .args(["--runs", "4", "--shard", &format!("{k}/2"), "--out"])
            .arg(d.join(format!("s{k}")))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let runs = std::fs::read_to_string(d.join("s1/runs.csv")).unwrap();
    let edited = "is not as `campaign run` wrote it";
    let first = runs.lines().nth(1).unwrap().to_string();
    let fields: Vec<&str> = first.split(',').collect();
    let with = |k: usize, v: &str| {
        let mut f = fields.clone();
        f[k] = v;
        runs.replacen(&first, &f.join(","), 1)
    };
    let edits: Vec<(&str, String, &str)> = vec![
        ("an RMSE made NaN", with(4, "NaN"), edited),
        ("an RMSE halved", with(4, "0.01"), edited),
        ("a status flipped", with(3, "crashed"), edited),
        ("a run id written 01", runs.replacen("\n1,", "\n01,", 1), edited),
        ("a column added", runs.replace('\n', ",x\n"), edited),
        (
            "a row dropped",
            runs.lines().take(runs.lines().count() - 1).map(|l| format!("{l}\n")).collect(),
            "has the controllers",
        ),
        ("a run of shard 0", runs.replacen("\n1,", "\n0,", 1), "is not one of shard 1 of 2"),
        (
            "a run gone",
            runs.lines().filter(|l| !l.starts_with("3,")).map(|l| format!("{l}\n")).collect(),
            "run 3 of shard 1 is missing",
        ),
    ];
    assert_eq!((fields[3], fields[4].parse::<f64>().is_ok()), ("ok", true), "{first}");
    for (what, text, needle) in edits {
        let s = d.join("edited");
        let _ = std::fs::remove_dir_all(&s);
        std::fs::create_dir_all(&s).unwrap();
        for f in std::fs::read_dir(d.join("s1")).unwrap() {
            let f = f.unwrap().path();
            std::fs::copy(&f, s.join(f.file_name().unwrap())).unwrap();
        }
        std::fs::write(s.join("runs.csv"), text).unwrap();
        let o =
            bin().args(["campaign", "merge"]).arg(d.join("s0")).arg(&s).arg("--out").arg(d.join("m")).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{what}: {err}");
        assert!(err.contains(needle), "{what}: {err}");
        assert!(!d.join("m").exists(), "{what}: nothing written");
    }
}

/// Issue 25: SIGINT, SIGTERM and SIGHUP delete the run's staging folder
/// before the process exits (with 128 + the signal, naming what it
/// deleted): nothing is left beside or inside `--out`, and an earlier
/// result there is untouched.
#[test]
fn a_signal_deletes_the_unfinished_output_and_keeps_the_earlier_result() {
    let d = scratch("signals");
    let scenario = d.join("long.toml");
    std::fs::write(
        &scenario,
        "duration = 600.0\ncontrollers = [\"g-controller\"]\n[reference]\nkind = \"sine\"\namplitude = 1.0\nfreq = 0.1\n",
    )
    .unwrap();
    let short = d.join("short.toml");
    std::fs::write(&short, "name = \"long\"\nduration = 1.0\ncontrollers = [\"pid-tuned\"]\n[reference]\nkind = \"constant\"\nlevel = 1.0\n").unwrap();
    for (sig, code, earlier) in [("INT", 130, false), ("TERM", 143, true), ("HUP", 129, true)] {
        let out = d.join(format!("out-{sig}"));
        if earlier {
            assert!(bin().arg("run").arg(&short).arg("--out").arg(&out).output().unwrap().status.success());
        }
        let before = earlier.then(|| snapshot_dir(&out));
        let child = bin()
            .arg("run")
            .arg(&scenario)
            .arg("--out")
            .arg(&out)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // Wait for the staging folder (inside an existing --out, beside a new one).
        let staging = || {
            let inside = std::fs::read_dir(&out).into_iter().flatten().flatten();
            let beside = std::fs::read_dir(&d).unwrap().flatten();
            inside.chain(beside).any(|e| e.file_name().to_string_lossy().contains("hexafly-tmp-"))
        };
        let t0 = std::time::Instant::now();
        while !staging() {
            assert!(t0.elapsed().as_secs() < 60, "{sig}: no staging folder appeared");
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        std::thread::sleep(std::time::Duration::from_millis(300));
        assert!(Command::new("kill").arg(format!("-{sig}")).arg(child.id().to_string()).status().unwrap().success());
        let got = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&got.stderr);
        assert_eq!(got.status.code(), Some(code), "{sig}: {err}");
        assert!(
            err.contains("interrupted: deleted the unfinished output") && err.contains("hexafly-tmp-"),
            "{sig}: {err}"
        );
        assert!(!staging(), "{sig}: a staging folder is left");
        match before {
            Some(before) => assert!(snapshot_dir(&out) == before, "{sig}: the earlier result changed"),
            None => assert!(!out.exists(), "{sig}: a new --out appeared"),
        }
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// Issue 25: a Slurm job's merge script names the job folder, not every
/// shard, so it stays short for any array (100,000 shards gave a 3 MB
/// script whose command line exceeded the kernel's limit); run by hand
/// task by task, the scripts give the unsharded result byte for byte. A
/// log path with white space, which sbatch would split, is refused.
#[test]
fn a_slurm_job_merges_by_its_folder_for_any_number_of_shards() {
    let d = scratch("merge-job");
    let c = d.join("c.toml");
    std::fs::write(&c, "runs = 3\nseed = 4\nduration = 1.0\nreferences = [\"constant\"]\ncontrollers = [\"pid-tuned\"]\nevent_time = [0.2, 0.8]\n").unwrap();
    let ok = |cmd: &mut Command| {
        let o = cmd.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    ok(bin().args(["campaign", "run"]).arg(&c).arg("--out").arg(d.join("whole")));
    let job = d.join("job");
    ok(bin().args(["campaign", "run"]).arg(&c).args(["--slurm", "3", "--out"]).arg(&job));
    for k in 0..3 {
        ok(Command::new("bash").arg(job.join("slurm/array.sh")).env("SLURM_ARRAY_TASK_ID", k.to_string()));
    }
    let merge = std::fs::read_to_string(job.join("slurm/merge.sh")).unwrap();
    assert!(merge.contains("campaign merge --job '"), "{merge}");
    ok(Command::new("bash").arg(job.join("slurm/merge.sh")));
    for f in ["runs.csv", "summary.json", "shard.json"] {
        assert!(
            std::fs::read(job.join("merged").join(f)).unwrap() == std::fs::read(d.join("whole").join(f)).unwrap(),
            "{f}"
        );
    }
    // A huge array: the script does not grow with it.
    let big = d.join("big");
    ok(bin().args(["campaign", "run"]).arg(&c).args(["--runs", "100000", "--slurm", "100000", "--out"]).arg(&big));
    let len = std::fs::metadata(big.join("slurm/merge.sh")).unwrap().len();
    assert!(len < 2048, "merge.sh is {len} bytes");
    let o =
        bin().args(["campaign", "run"]).arg(&c).args(["--slurm", "2", "--out"]).arg(d.join("a b")).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("white space"), "{err}");
    assert!(!d.join("a b").exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// Issue 25: a parser's message quotes the offending line; a 900 kB line
/// under the 1 MiB cap printed a 900 kB message. Each line is cut.
#[test]
fn a_huge_offending_line_gives_a_short_message() {
    let d = scratch("huge-line");
    let f = d.join("huge.toml");
    std::fs::write(&f, format!("duration = 2.0\n[reference]\nkind = \"constant\"\nlevel = {}\n", "1".repeat(900_000)))
        .unwrap();
    let o = bin().arg("run").arg(&f).arg("--out").arg(d.join("o")).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("huge.toml: TOML parse error at line 4") && err.contains("more characters)"), "{err}");
    assert!(err.len() < 4000, "{} bytes", err.len());
    assert!(!d.join("o").exists());
    let _ = std::fs::remove_dir_all(&d);
}
