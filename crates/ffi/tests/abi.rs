//! The C ABI: a fresh header, the C example compiled and flown, snapshots,
//! and arbitrary floats and call orders that must never crash.

use hexafly_ffi::*;
use proptest::prelude::*;
use std::path::PathBuf;
use std::ptr;

fn crate_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn header_is_fresh() {
    let mut out = Vec::new();
    let config = cbindgen::Config::from_file(crate_dir().join("cbindgen.toml")).unwrap();
    cbindgen::Builder::new()
        .with_crate(crate_dir())
        .with_config(config)
        .generate()
        .expect("cbindgen generates the header")
        .write(&mut out);
    let path = crate_dir().join("include/hexafly.h");
    if std::env::var_os("HEXAFLY_BLESS").is_some() {
        std::fs::write(&path, &out).unwrap();
    }
    let checked_in = std::fs::read(&path).unwrap_or_default();
    assert!(checked_in == out, "include/hexafly.h is stale: run HEXAFLY_BLESS=1 cargo test -p hexafly-ffi header");
}

fn staticlib() -> Option<PathBuf> {
    // target/<profile>/deps/hexafly_ffi-*.rlib sits next to the staticlib.
    let exe = std::env::current_exe().ok()?;
    let deps = exe.parent()?;
    let profile = deps.parent()?;
    [profile.join("libhexafly_ffi.a"), deps.join("libhexafly_ffi.a")].into_iter().find(|p| p.exists()).or_else(|| {
        std::fs::read_dir(deps).ok()?.flatten().map(|e| e.path()).find(|p| {
            p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.starts_with("libhexafly_ffi") && n.ends_with(".a"))
        })
    })
}

#[test]
fn c_example_links_the_static_library_and_tracks_a_step() {
    let lib = staticlib().expect("libhexafly_ffi.a is built with the tests");
    let out = std::env::temp_dir().join(format!("hexafly-closed-loop-{}", std::process::id()));
    let status = std::process::Command::new(std::env::var("CC").unwrap_or_else(|_| "cc".into()))
        .arg("-std=c99")
        .arg("-Wall")
        .arg("-Werror")
        .arg("-I")
        .arg(crate_dir().join("include"))
        .arg(crate_dir().join("examples/closed_loop.c"))
        .arg(&lib)
        .args(["-lpthread", "-ldl", "-lm", "-o"])
        .arg(&out)
        .status()
        .expect("a C compiler");
    assert!(status.success(), "the C example compiles and links");
    let run = std::process::Command::new(&out).output().unwrap();
    let text = String::from_utf8_lossy(&run.stdout);
    println!("{text}");
    assert!(run.status.success(), "closed loop failed: {text}{}", String::from_utf8_lossy(&run.stderr));
    assert!(text.contains("tracked"), "{text}");
}

fn new_gc(precision: u32) -> *mut HexaflyGc {
    let mut p = std::mem::MaybeUninit::<HexaflyGcParams>::uninit();
    unsafe {
        assert_eq!(hexafly_gc_default_params(p.as_mut_ptr()), HexaflyStatus::Ok);
        let mut p = p.assume_init();
        p.precision = precision;
        let mut gc = ptr::null_mut();
        assert_eq!(hexafly_gc_new(&p, &mut gc), HexaflyStatus::Ok);
        gc
    }
}

fn last_error() -> String {
    let mut buf = [0 as std::ffi::c_char; 256];
    unsafe {
        let n = hexafly_last_error(buf.as_mut_ptr(), buf.len());
        assert!(n > 0);
        std::ffi::CStr::from_ptr(buf.as_ptr()).to_string_lossy().into_owned()
    }
}

#[test]
fn invalid_parameters_and_null_pointers_are_error_codes() {
    unsafe {
        let mut p = std::mem::MaybeUninit::<HexaflyGcParams>::uninit();
        hexafly_gc_default_params(p.as_mut_ptr());
        let mut p = p.assume_init();
        p.g = 1.5;
        let mut gc = ptr::null_mut();
        assert_eq!(hexafly_gc_new(&p, &mut gc), HexaflyStatus::ErrParam);
        assert_eq!(last_error(), "g should be in (0, 1], but is 1.5");
        assert!(gc.is_null());
        p.g = 0.5;
        p.warm_start = 2;
        assert_eq!(hexafly_gc_new(&p, &mut gc), HexaflyStatus::ErrParam);
        assert_eq!(last_error(), "warm_start should be 0 (off) or 1 (on), but is 2");
        assert!(gc.is_null());
        p.warm_start = 1;
        p.global_trim = 3;
        assert_eq!(hexafly_gc_new(&p, &mut gc), HexaflyStatus::ErrParam);
        assert_eq!(last_error(), "global_trim should be 0 (off) or 1 (on), but is 3");
        assert!(gc.is_null());
        // Off and on both build; the default is on, as in Rust.
        let mut d = std::mem::MaybeUninit::<HexaflyGcParams>::uninit();
        hexafly_gc_default_params(d.as_mut_ptr());
        let mut d = d.assume_init();
        assert_eq!(d.warm_start, 1);
        for w in [0, 1] {
            d.warm_start = w;
            let mut ok = ptr::null_mut();
            assert_eq!(hexafly_gc_new(&d, &mut ok), HexaflyStatus::Ok);
            hexafly_gc_free(ok);
        }
        assert_eq!(hexafly_gc_new(ptr::null(), &mut gc), HexaflyStatus::ErrNull);
        let mut u = 0.0;
        assert_eq!(
            hexafly_gc_step(ptr::null_mut(), 1.0, 0.0, 0.0, 0.0, 0.01, &mut u, ptr::null_mut()),
            HexaflyStatus::ErrNull
        );
        let gc = new_gc(0);
        assert_eq!(
            hexafly_gc_step(gc, f64::NAN, 0.0, 0.0, 0.0, 0.01, &mut u, ptr::null_mut()),
            HexaflyStatus::ErrNonFinite
        );
        assert_eq!(
            hexafly_gc_step(gc, 1.0, 0.0, 0.0, 0.0, 0.01, ptr::null_mut(), ptr::null_mut()),
            HexaflyStatus::ErrNull
        );
        assert_eq!(
            hexafly_gc_step(gc, 1.0, 0.0, f64::NAN, 0.0, 0.01, &mut u, ptr::null_mut()),
            HexaflyStatus::MissingSample
        );
        assert!(u.is_finite());
        assert_eq!(hexafly_gc_restore(gc, [1u8, 2, 3].as_ptr(), 3), HexaflyStatus::ErrSnapshot);
        hexafly_gc_free(gc);
        hexafly_gc_free(ptr::null_mut());
        let pp = HexaflyPidParams { u_ff: 0.478, kp: -1.0, ki: 0.0, kd: 0.0, d_cutoff_hz: 5.0, i_limit: 0.2 };
        let mut pid = ptr::null_mut();
        assert_eq!(hexafly_pid_new(&pp, &mut pid), HexaflyStatus::ErrParam);
        assert_eq!(last_error(), "kp should be in [0, inf), but is -1");
    }
}

#[test]
fn snapshot_and_restore_replay_exactly() {
    for precision in [0, 1] {
        unsafe {
            let a = new_gc(precision);
            let mut u = 0.0;
            for k in 0..500 {
                let h = 0.5 * (k as f64 * 0.01).sin();
                hexafly_gc_step(a, 1.0, 0.0, h, 0.0, 0.01, &mut u, ptr::null_mut());
            }
            let mut need = 0usize;
            assert_eq!(hexafly_gc_snapshot(a, ptr::null_mut(), 0, &mut need), HexaflyStatus::ErrBuffer);
            let mut buf = vec![0u8; need];
            assert_eq!(hexafly_gc_snapshot(a, buf.as_mut_ptr(), buf.len(), &mut need), HexaflyStatus::Ok);
            let b = new_gc(precision);
            assert_eq!(hexafly_gc_restore(b, buf.as_ptr(), need), HexaflyStatus::Ok);
            for k in 0..500 {
                let h = 0.3 * (k as f64 * 0.02).cos();
                let (mut ua, mut ub) = (0.0, 0.0);
                hexafly_gc_step(a, 1.0, 0.0, h, 0.0, 0.01, &mut ua, ptr::null_mut());
                hexafly_gc_step(b, 1.0, 0.0, h, 0.0, 0.01, &mut ub, ptr::null_mut());
                assert_eq!(ua.to_bits(), ub.to_bits(), "precision {precision}, step {k}");
            }
            hexafly_gc_free(a);
            hexafly_gc_free(b);
        }
    }
}

#[derive(Debug, Clone)]
enum Call {
    Step(f64, f64, f64, f64, f64),
    Reset,
    Snapshot,
    Restore(Vec<u8>),
    RestoreOwn,
}

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(f64::MIN_POSITIVE / 4.0),
        Just(-0.0),
        Just(1e300),
        Just(-1e300),
        -10.0..10.0f64,
        any::<f64>(),
    ]
}

fn call() -> impl Strategy<Value = Call> {
    prop_oneof![
        8 => (any_f64(), any_f64(), any_f64(), any_f64(), any_f64()).prop_map(|(a, b, c, d, e)| Call::Step(a, b, c, d, e)),
        1 => Just(Call::Reset),
        1 => Just(Call::Snapshot),
        1 => proptest::collection::vec(any::<u8>(), 0..64).prop_map(Call::Restore),
        1 => Just(Call::RestoreOwn),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn arbitrary_floats_and_call_orders_never_crash(calls in proptest::collection::vec(call(), 1..120), precision in 0u32..2, pid in any::<bool>()) {
        unsafe {
            let gc = new_gc(precision);
            let pp = HexaflyPidParams { u_ff: 0.478, kp: 0.3, ki: 0.05, kd: 0.2, d_cutoff_hz: 5.0, i_limit: 0.2 };
            let mut p = ptr::null_mut();
            prop_assert_eq!(hexafly_pid_new(&pp, &mut p), HexaflyStatus::Ok);
            let mut snap: Vec<u8> = Vec::new();
            for c in &calls {
                match c {
                    Call::Step(r, rd, h, hd, dt) => {
                        let mut u = f64::NAN;
                        let mut t = HexaflyTelemetry::default();
                        let s = if pid { hexafly_pid_step(p, *r, *rd, *h, *hd, *dt, &mut u, &mut t) } else { hexafly_gc_step(gc, *r, *rd, *h, *hd, *dt, &mut u, &mut t) };
                        if matches!(s, HexaflyStatus::Ok | HexaflyStatus::MissingSample) {
                            prop_assert!(u.is_finite() && (0.0..=1.0).contains(&u), "u = {}", u);
                        }
                    }
                    Call::Reset => { hexafly_gc_reset(gc); hexafly_pid_reset(p); }
                    Call::Snapshot => {
                        let mut need = 0;
                        hexafly_gc_snapshot(gc, ptr::null_mut(), 0, &mut need);
                        snap = vec![0; need];
                        prop_assert_eq!(hexafly_gc_snapshot(gc, snap.as_mut_ptr(), snap.len(), &mut need), HexaflyStatus::Ok);
                    }
                    Call::Restore(bytes) => { hexafly_gc_restore(gc, bytes.as_ptr(), bytes.len()); hexafly_pid_restore(p, bytes.as_ptr(), bytes.len()); }
                    Call::RestoreOwn => if !snap.is_empty() {
                        prop_assert_eq!(hexafly_gc_restore(gc, snap.as_ptr(), snap.len()), HexaflyStatus::Ok);
                    },
                }
            }
            hexafly_gc_free(gc);
            hexafly_pid_free(p);
        }
    }
}

/// A G-controller that has learned some rules, and its snapshot.
fn trained(precision: u32) -> (*mut HexaflyGc, Vec<u8>) {
    unsafe {
        let gc = new_gc(precision);
        let mut u = 0.0;
        for k in 0..800 {
            let t = k as f64 * 0.01;
            hexafly_gc_step(
                gc,
                (0.7 * t).sin(),
                0.7 * (0.7 * t).cos(),
                0.9 * (0.7 * t).sin(),
                0.0,
                0.01,
                &mut u,
                ptr::null_mut(),
            );
        }
        let mut need = 0usize;
        hexafly_gc_snapshot(gc, ptr::null_mut(), 0, &mut need);
        let mut buf = vec![0u8; need];
        assert_eq!(hexafly_gc_snapshot(gc, buf.as_mut_ptr(), buf.len(), &mut need), HexaflyStatus::Ok);
        (gc, buf)
    }
}

/// Issue 25: a snapshot says what it is. A G-controller snapshot does not
/// restore a PID, a float one does not turn a double controller into a
/// float one, a trailing byte is refused, and every single-bit flip fails
/// the checksum, so a damaged snapshot never leaves a controller that
/// answers ERR_INTERNAL; the controller keeps its state and steps on.
#[test]
fn snapshots_carry_their_kind_version_and_checksum() {
    unsafe {
        let (gc, snap) = trained(0);
        let pp = HexaflyPidParams { u_ff: 0.478, kp: 0.3, ki: 0.05, kd: 0.2, d_cutoff_hz: 5.0, i_limit: 0.2 };
        let mut pid = ptr::null_mut();
        assert_eq!(hexafly_pid_new(&pp, &mut pid), HexaflyStatus::Ok);
        assert_eq!(hexafly_pid_restore(pid, snap.as_ptr(), snap.len()), HexaflyStatus::ErrSnapshot);
        assert_eq!(last_error(), "not a PID snapshot: a G-controller (double) snapshot cannot restore a PID");
        let single = new_gc(1);
        assert_eq!(hexafly_gc_restore(single, snap.as_ptr(), snap.len()), HexaflyStatus::ErrSnapshot);
        assert_eq!(
            last_error(),
            "not a G-controller (float) snapshot: a G-controller (double) snapshot cannot restore a G-controller (float)"
        );
        let mut longer = snap.clone();
        longer.push(0);
        assert_eq!(hexafly_gc_restore(gc, longer.as_ptr(), longer.len()), HexaflyStatus::ErrSnapshot);
        assert!(last_error().contains("but the header says"), "{}", last_error());
        let mut u = 0.0;
        for bit in 0..snap.len() * 8 {
            let mut bad = snap.clone();
            bad[bit / 8] ^= 1 << (bit % 8);
            assert_eq!(hexafly_gc_restore(gc, bad.as_ptr(), bad.len()), HexaflyStatus::ErrSnapshot, "bit {bit}");
            assert_eq!(hexafly_gc_step(gc, 1.0, 0.0, 0.9, 0.0, 0.01, &mut u, ptr::null_mut()), HexaflyStatus::Ok);
        }
        // The undamaged snapshot still restores, into a fresh controller too.
        let fresh = new_gc(0);
        assert_eq!(hexafly_gc_restore(fresh, snap.as_ptr(), snap.len()), HexaflyStatus::Ok);
        hexafly_gc_free(gc);
        hexafly_gc_free(single);
        hexafly_gc_free(fresh);
        hexafly_pid_free(pid);
    }
}

/// Past the checksum (a snapshot re-sealed after a bit flip in its state,
/// as a hostile writer would), the decoded state is still checked: every
/// flip restores a controller that steps, or is refused; none leaves one
/// that answers ERR_INTERNAL (issue 25 found eleven that did, even after
/// `hexafly_gc_reset`).
#[test]
fn resealed_damaged_state_is_checked_before_use() {
    unsafe {
        for precision in [0, 1] {
            let (gc, snap) = trained(precision);
            let (header, tail) = (11, 4);
            let (mut ok, mut refused) = (0, 0);
            for bit in (header * 8..(snap.len() - tail) * 8).step_by(3) {
                let mut bad = snap.clone();
                bad[bit / 8] ^= 1 << (bit % 8);
                let end = bad.len() - tail;
                let crc = crc32fast::hash(&bad[..end]).to_le_bytes();
                bad[end..].copy_from_slice(&crc);
                let probe = new_gc(precision);
                match hexafly_gc_restore(probe, bad.as_ptr(), bad.len()) {
                    HexaflyStatus::Ok => ok += 1,
                    HexaflyStatus::ErrSnapshot => refused += 1,
                    other => panic!("bit {bit}: {other:?}"),
                }
                let mut u = 0.0;
                for k in 0..20 {
                    let s = hexafly_gc_step(probe, 1.0, 0.0, 0.9, 0.0, 0.01, &mut u, ptr::null_mut());
                    assert!(
                        matches!(s, HexaflyStatus::Ok | HexaflyStatus::MissingSample),
                        "bit {bit}, step {k}: {s:?} ({})",
                        last_error()
                    );
                    assert!((0.0..=1.0).contains(&u), "bit {bit}: u = {u}");
                }
                hexafly_gc_free(probe);
            }
            assert!(ok > 0 && refused > 0, "precision {precision}: {ok} restored, {refused} refused");
            hexafly_gc_free(gc);
        }
    }
}
