//! Arbitrary payloads sealed as snapshots (the envelope's magic, kind,
//! version, length and CRC-32 all right, so that the bytes reach the
//! decoder and the state checks) and restored into a double and a float
//! G-controller and a PID. A restore may refuse them, never panic or
//! abort; what it accepts steps with u in [0, 1] or refuses the step.
#![no_main]

use hexafly_ffi::*;
use libfuzzer_sys::fuzz_target;
use std::ptr;

/// The envelope of `hexafly_gc_snapshot` around `payload`.
fn seal(kind: u8, payload: &[u8]) -> Vec<u8> {
    let mut out = b"HXFS".to_vec();
    out.push(kind);
    out.extend_from_slice(&2u16.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u32).to_le_bytes());
    out.extend_from_slice(payload);
    let crc = crc32fast::hash(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

fuzz_target!(|data: &[u8]| {
    let Some((&sel, rest)) = data.split_first() else { return };
    unsafe {
        let mut p = std::mem::MaybeUninit::<HexaflyGcParams>::uninit();
        hexafly_gc_default_params(p.as_mut_ptr());
        let mut p = p.assume_init();
        p.precision = u32::from(sel & 1);
        let mut gc = ptr::null_mut();
        assert_eq!(hexafly_gc_new(&p, &mut gc), HexaflyStatus::Ok);
        // Start from the controller's own snapshot half the time, with the
        // fuzzer's bytes written over its payload, so that the decoder gets
        // past its first fields.
        let mut n = 0;
        hexafly_gc_snapshot(gc, ptr::null_mut(), 0, &mut n);
        let mut own = vec![0u8; n];
        assert_eq!(hexafly_gc_snapshot(gc, own.as_mut_ptr(), n, &mut n), HexaflyStatus::Ok);
        let payload: Vec<u8> = if sel & 2 != 0 && own.len() > 15 {
            let mut body = own[11..own.len() - 4].to_vec();
            for (i, b) in rest.iter().enumerate() {
                let at = (i * 7919) % body.len().max(1);
                if let Some(x) = body.get_mut(at) {
                    *x ^= *b;
                }
            }
            body
        } else {
            rest.to_vec()
        };
        let kind = if sel & 1 == 0 { 1 } else { 2 };
        let sealed = seal(kind, &payload);
        if hexafly_gc_restore(gc, sealed.as_ptr(), sealed.len()) == HexaflyStatus::Ok {
            let mut u = f64::NAN;
            if hexafly_gc_step(gc, 1.0, 0.0, 0.3, 0.1, 0.01, &mut u, ptr::null_mut()) == HexaflyStatus::Ok {
                assert!((0.0..=1.0).contains(&u), "u = {u}");
            }
        }
        hexafly_gc_free(gc);
        let pp = HexaflyPidParams { u_ff: 0.478, kp: 0.3, ki: 0.05, kd: 0.2, d_cutoff_hz: 5.0, i_limit: 0.2 };
        let mut pid = ptr::null_mut();
        assert_eq!(hexafly_pid_new(&pp, &mut pid), HexaflyStatus::Ok);
        let sealed = seal(3, &payload);
        hexafly_pid_restore(pid, sealed.as_ptr(), sealed.len());
        hexafly_pid_free(pid);
    }
});
