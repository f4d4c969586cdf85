//! Arbitrary bytes → a sequence of C-ABI calls on a G-controller and a PID:
//! steps with arbitrary doubles, resets, snapshots and restores of the bytes
//! themselves. Nothing may crash, and every accepted step gives u in [0, 1].
#![no_main]

use hexafly_ffi::*;
use libfuzzer_sys::fuzz_target;
use std::ptr;

fuzz_target!(|data: &[u8]| {
    unsafe {
        let mut p = std::mem::MaybeUninit::<HexaflyGcParams>::uninit();
        hexafly_gc_default_params(p.as_mut_ptr());
        let mut p = p.assume_init();
        p.precision = u32::from(data.first().copied().unwrap_or(0) & 1);
        let mut gc = ptr::null_mut();
        assert_eq!(hexafly_gc_new(&p, &mut gc), HexaflyStatus::Ok);
        let pp = HexaflyPidParams { u_ff: 0.478, kp: 0.3, ki: 0.05, kd: 0.2, d_cutoff_hz: 5.0, i_limit: 0.2 };
        let mut pid = ptr::null_mut();
        assert_eq!(hexafly_pid_new(&pp, &mut pid), HexaflyStatus::Ok);
        let mut chunks = data.get(1..).unwrap_or(&[]).chunks_exact(41);
        for c in &mut chunks {
            let f = |i: usize| f64::from_le_bytes(c[1 + 8 * i..9 + 8 * i].try_into().unwrap());
            let mut u = f64::NAN;
            match c[0] % 8 {
                0 => {
                    hexafly_gc_reset(gc);
                }
                1 => {
                    hexafly_gc_restore(gc, c.as_ptr(), c.len());
                    hexafly_pid_restore(pid, c.as_ptr(), c.len());
                }
                2 => {
                    let mut n = 0;
                    hexafly_gc_snapshot(gc, ptr::null_mut(), 0, &mut n);
                    let mut buf = vec![0u8; n];
                    assert_eq!(hexafly_gc_snapshot(gc, buf.as_mut_ptr(), n, &mut n), HexaflyStatus::Ok);
                    assert_eq!(hexafly_gc_restore(gc, buf.as_ptr(), n), HexaflyStatus::Ok);
                }
                3 => {
                    let s = hexafly_pid_step(pid, f(0), f(1), f(2), f(3), f(4), &mut u, ptr::null_mut());
                    if matches!(s, HexaflyStatus::Ok | HexaflyStatus::MissingSample) {
                        assert!((0.0..=1.0).contains(&u));
                    }
                }
                _ => {
                    let mut t = HexaflyTelemetry::default();
                    let s = hexafly_gc_step(gc, f(0), f(1), f(2), f(3), f(4), &mut u, &mut t);
                    if matches!(s, HexaflyStatus::Ok | HexaflyStatus::MissingSample) {
                        assert!((0.0..=1.0).contains(&u), "u = {u}");
                    }
                }
            }
        }
        hexafly_gc_free(gc);
        hexafly_pid_free(pid);
    }
});
