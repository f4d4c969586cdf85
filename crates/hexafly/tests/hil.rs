//! The controllers on the emulated Cortex-M4F, through the command line:
//! `run --hil` and `embedded`. They need QEMU (`qemu-system-arm`) and the
//! `thumbv7em-none-eabihf` target, so they are ignored by default; CI runs
//! them (`cargo test --release -p hexafly --test hil -- --ignored`). The
//! firmware is built here, with the cargo that runs the tests.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;
use std::time::{Duration, Instant};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hexafly"))
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").canonicalize().unwrap()
}

/// The firmware image, built once per test binary.
fn firmware() -> PathBuf {
    static FW: OnceLock<PathBuf> = OnceLock::new();
    FW.get_or_init(|| {
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let st = Command::new(cargo)
            .args(["build", "--release", "--quiet"])
            .current_dir(root().join("crates/firmware"))
            .status()
            .expect("cargo runs");
        assert!(st.success(), "the firmware builds (rustup target add thumbv7em-none-eabihf)");
        root().join("target/firmware/thumbv7em-none-eabihf/release/hexafly-firmware")
    })
    .clone()
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hexafly-hil-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// The `h` column of a flight CSV.
fn altitudes(p: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(p).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let i = head.iter().position(|c| *c == "h_m").expect("an h_m column");
    lines.map(|l| l.split(',').nth(i).unwrap().to_string()).collect()
}

#[test]
#[ignore = "needs qemu-system-arm and the thumbv7em-none-eabihf target"]
fn the_paper_step_through_the_firmware_equals_the_host_flight_bit_for_bit() {
    let d = scratch("paper");
    let scn = root().join("scenarios/paper.toml");
    let out = bin().arg("run").arg(&scn).arg("--hil").arg(firmware()).arg("--out").arg(d.join("hil")).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let h = json(&d.join("hil/hil.json"));
    let flights = h["flights"].as_array().unwrap();
    assert_eq!(flights.len(), 4);
    for f in flights {
        let (l, t) = (&f["link"], &f["host_twin"]);
        assert_eq!(t["samples"], 2000, "{l}");
        assert_eq!(t["identical_samples"], 2000, "{}: {t}", l["controller"]);
        assert_eq!(t["max_abs_dh_m"], 0.0);
        assert_eq!(l["commands"], 2000);
        assert_eq!(l["held"], 0);
        assert!(l["failure"].is_null());
        // The counter's calibration holds: 100 000 instructions, 2 500 ticks.
        assert_eq!(l["calibration"], serde_json::json!([100000, 2500]));
    }
    // Independent checks against the host's own run of the same file: the
    // PIDs and PX4, in f32 on the target, stay within 1e-4 m RMS of their
    // f64 flights.
    let out = bin().arg("run").arg(&scn).arg("--out").arg(d.join("host")).output().unwrap();
    assert!(out.status.success());
    for c in ["pid-paper", "pid-tuned", "px4"] {
        let name = format!("paper-step-{c}.csv");
        let (a, b) = (altitudes(&d.join("hil").join(&name)), altitudes(&d.join("host").join(&name)));
        assert_eq!(a.len(), b.len());
        let ss: f64 =
            a.iter().zip(&b).map(|(x, y)| (x.parse::<f64>().unwrap() - y.parse::<f64>().unwrap()).powi(2)).sum();
        let rms = (ss / a.len() as f64).sqrt();
        assert!(rms < 1e-4, "{c}: f32 on the target vs f64 on the host, RMS {rms:e} m");
    }
    let t = json(&d.join("hil/table.json"));
    assert!(t["rows"].as_array().unwrap().iter().all(|r| r["status"] == "ok"));
}

fn one_g_flight(d: &Path) -> PathBuf {
    let p = d.join("g.toml");
    std::fs::write(
        &p,
        "name = \"hil-g\"\nduration = 4.0\ncontrollers = [\"g-controller\"]\n[reference]\nkind = \"steps\"\nsteps = [[0.0, 1.0]]\n",
    )
    .unwrap();
    p
}

#[test]
#[ignore = "needs qemu-system-arm and the thumbv7em-none-eabihf target"]
fn damaged_and_lost_frames_are_detected_and_a_silent_firmware_fails_the_flight_by_name() {
    let d = scratch("faults");
    let scn = one_g_flight(&d);
    let out = bin()
        .arg("run")
        .arg(&scn)
        .arg("--hil")
        .arg(firmware())
        .args(["--hil-inject", "corrupt@50,drop@80,corrupt-reply@120"])
        .arg("--out")
        .arg(d.join("o"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let l = &json(&d.join("o/hil.json"))["flights"][0]["link"];
    assert_eq!(l["damaged_at_firmware"], 1, "{l}");
    assert_eq!(l["damaged_at_host"], 1);
    assert_eq!(l["lost_at_firmware"], 1);
    assert_eq!(l["held"], 3, "each fault holds the last command once");
    let at: Vec<u64> = l["events"].as_array().unwrap().iter().map(|e| e[0].as_u64().unwrap()).collect();
    assert_eq!(at, [50, 80, 81, 120], "{l}");
    assert!(l["failure"].is_null());
    assert_eq!(json(&d.join("o/table.json"))["rows"][0]["status"], "ok");

    // Half a frame: the firmware waits for the rest and never answers.
    let start = Instant::now();
    let out = bin()
        .arg("run")
        .arg(&scn)
        .arg("--hil")
        .arg(firmware())
        .args(["--hil-inject", "truncate@100", "--hil-timeout", "1"])
        .arg("--out")
        .arg(d.join("t"))
        .output()
        .unwrap();
    assert!(start.elapsed() < Duration::from_secs(60), "no hang");
    assert_eq!(out.status.code(), Some(1), "a failed flight exits 1");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("timeout") && err.contains("sample 100"), "{err}");
    let l = &json(&d.join("t/hil.json"))["flights"][0]["link"];
    assert!(l["failure"].as_str().unwrap().contains("no answer from the firmware to sample 100 within 1 s"), "{l}");
    assert_eq!(json(&d.join("t/table.json"))["rows"][0]["status"], "failed");
    let csv = std::fs::read_to_string(d.join("t/hil-g-g-controller.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 100, "the samples up to the failure");
}

#[test]
#[ignore = "needs qemu-system-arm and the thumbv7em-none-eabihf target"]
fn what_the_firmware_cannot_fly_is_refused_with_status_2_and_nothing_written() {
    let d = scratch("refused");
    let fw = firmware();
    let cases: [(&str, Vec<String>, &str); 6] = [
        (
            "name = \"a\"\ncontrollers = [\"ardupilot\"]\n[reference]\nkind = \"constant\"\nlevel = 1.0\n",
            vec![],
            "the firmware has no ardupilot",
        ),
        (
            "name = \"f\"\ncontrollers = [\"px4\"]\n[reference]\nkind = \"constant\"\nlevel = 1.0\n[sensors.accelerometer]\n",
            vec![],
            "no acceleration; fly it without [sensors.accelerometer]",
        ),
        (
            "name = \"b\"\n[controllers.pid-tuned]\nkp = 3.0\n[reference]\nkind = \"constant\"\nlevel = 1.0\n",
            vec![],
            "changes the controller's defaults",
        ),
        (
            "name = \"c\"\ncontrollers = [\"pid-tuned\"]\n[reference]\nkind = \"constant\"\nlevel = 1.0\n",
            vec!["--hil-inject".into(), "scramble@3".into()],
            "names no fault",
        ),
        (
            "name = \"d\"\ncontrollers = [\"pid-tuned\"]\n[reference]\nkind = \"constant\"\nlevel = 1.0\n",
            vec!["--hil-timeout".into(), "0".into()],
            "--hil-timeout",
        ),
        (
            "name = \"e\"\ncontrollers = [\"pid-tuned\"]\n[reference]\nkind = \"constant\"\nlevel = 1.0\n",
            vec!["--qemu".into(), "/nonexistent/qemu".into()],
            "QEMU could not be started",
        ),
    ];
    for (i, (text, extra, needle)) in cases.iter().enumerate() {
        let p = d.join(format!("s{i}.toml"));
        std::fs::write(&p, text).unwrap();
        let o = d.join(format!("o{i}"));
        let out = bin().arg("run").arg(&p).arg("--hil").arg(&fw).args(extra).arg("--out").arg(&o).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "case {i}: {err}");
        assert!(err.contains(needle), "case {i}: {err}");
        assert!(!o.exists(), "case {i}: nothing written");
    }
    // Not a firmware: QEMU refuses the image and says so.
    let p = d.join("s0.toml");
    std::fs::write(&p, cases[3].0).unwrap();
    let out = bin().arg("run").arg(&p).arg("--hil").arg(&p).arg("--out").arg(d.join("x")).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("QEMU exited"));
    assert!(!d.join("x").exists());
}

#[test]
#[ignore = "needs qemu-system-arm and the thumbv7em-none-eabihf target"]
fn embedded_measures_the_image_and_the_steps() {
    let d = scratch("embedded");
    let out =
        bin().arg("embedded").arg(firmware()).args(["--steps", "60"]).arg("--out").arg(d.join("e")).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let r = json(&d.join("e/embedded.json"));
    assert_eq!(r["calibration"], serde_json::json!([100000, 100000]), "ticks × 40 count instructions");
    let flash = r["flash_bytes"].as_u64().unwrap();
    let ram = r["ram_bytes"].as_u64().unwrap();
    assert!((10_000..1 << 20).contains(&flash), "fits 1 MiB of flash: {flash}");
    assert!((64 * 1024..128 * 1024).contains(&ram), "the 64 KiB heap and the rest within 128 KiB: {ram}");
    let steps = r["steps"].as_array().unwrap();
    let rules: Vec<u64> = steps.iter().map(|s| s["rules"].as_u64().unwrap()).collect();
    assert_eq!(rules, [1, 4, 16, 16, 0, 0, 0]);
    let arithmetic: Vec<&str> = steps.iter().map(|s| s["arithmetic"].as_str().unwrap()).collect();
    assert_eq!(arithmetic[4..], ["f32 (FPU)"; 3], "the PIDs and PX4 in f32");
    let median = |i: usize| steps[i]["instructions"][1].as_u64().unwrap();
    assert!(median(0) < median(1) && median(1) < median(2), "cost grows with the rules");
    assert!(median(3) > 5 * median(2), "f64 in software costs far more than f32 on the FPU");
    // The budget: 2 % of a 168 MHz M4F's 10 ms, 33 600 instructions,
    // at 16 rules in f32, by the median and by the mean (which carries the
    // settle of G's kept terms every 8 steps). Instruction counts under
    // -icount are exact, so this is a fact of the build, not a timing.
    let [median16, mean16] = [1, 2].map(|k| steps[2]["instructions"][k].as_u64().unwrap());
    assert!(median16 <= 33_600 && mean16 <= 33_600, "16 rules: median {median16}, mean {mean16}");
    for s in steps {
        let [lo, mid, mean, hi] = [0, 1, 2, 3].map(|k| s["instructions"][k].as_u64().unwrap());
        assert!(lo > 0 && lo <= mid && mid <= hi && lo <= mean && mean <= hi, "{s}");
        assert!(s["stack_bytes"].as_u64().unwrap() > 64, "{s}");
    }
    assert!(d.join("e/embedded.md").is_file());
}
