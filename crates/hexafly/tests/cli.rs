//! The command line, run as a user would.

use std::path::PathBuf;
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
    for key in ["additions", "prunings", "replacements", "merges", "rules_peak"] {
        assert!(v[key].is_u64(), "{key}");
    }
    let preds = std::fs::read_to_string(d.join("o2/predictions.csv")).unwrap();
    assert_eq!(preds.lines().next(), Some("target,frozen,prequential"));
    assert_eq!(preds.lines().count(), 101);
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
    assert!(err.contains("wind.turbulence should be one of none, light, moderate, severe, but is `stormy`"), "{err}");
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
