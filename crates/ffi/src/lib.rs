//! # hexafly-ffi
//!
//! The C ABI of the hexafly controllers: opaque handles for the
//! G-controller (in `double` or `float` arithmetic) and the PID. Every
//! function returns a status code ([`HexaflyStatus`]); on an error,
//! [`hexafly_last_error`] gives the message. Null pointers and non-finite
//! inputs return an error code, never undefined behaviour; no panic crosses
//! the boundary. A NaN or infinite *altitude* is a missing sensor sample,
//! not an error: the controller holds its last command, then fails safe,
//! and the call returns [`HexaflyStatus::MissingSample`].
//!
//! The header `include/hexafly.h` is generated from this file by cbindgen
//! (a test fails when it is stale).

#![allow(clippy::missing_safety_doc)] // every function has its own `# Safety` section
#![allow(clippy::too_many_arguments)] // C signatures: one scalar argument per quantity

use hexafly_control::{Controller, GController, GControllerParams, Measurement, Pid, PidGains, Telemetry};
use std::cell::RefCell;
use std::ffi::c_char;
use std::panic::{catch_unwind, AssertUnwindSafe};

/// Status of a call.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HexaflyStatus {
    /// Success.
    Ok = 0,
    /// Success; the altitude was missing (non-finite), the command is held or fail-safe.
    MissingSample = 1,
    /// A pointer argument was null.
    ErrNull = -1,
    /// A parameter was invalid (see `hexafly_last_error`).
    ErrParam = -2,
    /// A non-finite reference, reference rate or time step.
    ErrNonFinite = -3,
    /// A caller buffer is too small (the needed size is reported).
    ErrBuffer = -4,
    /// A snapshot that does not decode into this kind of controller.
    ErrSnapshot = -5,
    /// An internal failure (a caught panic).
    ErrInternal = -6,
}

use HexaflyStatus as S;

thread_local! {
    static LAST_ERROR: RefCell<String> = const { RefCell::new(String::new()) };
}

fn fail(status: S, msg: impl Into<String>) -> S {
    LAST_ERROR.with(|e| *e.borrow_mut() = msg.into());
    status
}

fn guard(f: impl FnOnce() -> S) -> S {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or_else(|_| fail(S::ErrInternal, "internal error (panic caught)"))
}

/// Copy the last error message of this thread into `buf` (NUL-terminated,
/// truncated to `len − 1` bytes). Returns the full message length in bytes
/// (0 when there is none).
///
/// # Safety
/// `buf` must be null or point to `len` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn hexafly_last_error(buf: *mut c_char, len: usize) -> usize {
    LAST_ERROR.with(|e| {
        let msg = e.borrow();
        if !buf.is_null() && len > 0 {
            let n = msg.len().min(len - 1);
            std::ptr::copy_nonoverlapping(msg.as_ptr(), buf as *mut u8, n);
            *buf.add(n) = 0;
        }
        msg.len()
    })
}

/// Parameters of the G-controller (the defaults come from
/// `hexafly_gc_default_params`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HexaflyGcParams {
    /// 0: double arithmetic; 1: float arithmetic (single-precision FPU).
    pub precision: u32,
    /// Hover collective feed-forward, in [0, 1].
    pub u_ff: f64,
    /// Scale of the climb-rate premises (reference and measured), m/s.
    pub v_scale: f64,
    /// Scale of the reference-acceleration premise, m/s².
    pub a_scale: f64,
    /// Initial α1..α3.
    pub alpha0: [f64; 3],
    /// 1: α starts at its working floor `alpha_floor * alpha_max` when that
    /// is above `alpha0` (the default); 0: at `alpha0`, as in the paper.
    pub warm_start: u32,
    /// Upper bounds of α1..α3.
    pub alpha_max: [f64; 3],
    /// Adaptation rates γ1..γ3.
    pub gamma: [f64; 3],
    /// Leak ν of the α law, 1/s.
    pub nu: f64,
    /// Surface size at which α grows at its full rate, m.
    pub alpha_band: f64,
    /// Working floor of α as a fraction of `alpha_max` (default 1: α held
    /// at `alpha_max` after a warm start; below 1 the α law moves it).
    pub alpha_floor: f64,
    /// Saturation U_ARC of the conventional term.
    pub u_arc_max: f64,
    /// Gain of the robust term (collective units; 0: off).
    pub robust_gain: f64,
    /// Boundary layer of the robust term, m.
    pub boundary_layer: f64,
    /// Anti-windup limit of ∫e, m·s.
    pub i_limit: f64,
    /// Error-derivative filter cut-off, Hz.
    pub d_cutoff_hz: f64,
    /// Most rules R_max.
    pub r_max: u32,
    /// Datum-significance threshold g.
    pub g: f64,
    /// Initial G block g0.
    pub g0: f64,
    /// Leak of G towards g0 I, 1/s.
    pub g_leak: f64,
    /// Nominal sample time, s.
    pub dt: f64,
    /// 1: a global trim learns beside the rules (the default); 0: only the
    /// rules' constant terms carry the trim.
    pub global_trim: u32,
}

/// What one step reports.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HexaflyTelemetry {
    /// Collective commanded, in [0, 1].
    pub u: f64,
    /// Tracking error, m.
    pub e: f64,
    /// Error rate, m/s.
    pub e_dot: f64,
    /// Sliding variable σ.
    pub sigma: f64,
    /// Feed-forward part of u.
    pub u_ff: f64,
    /// Conventional sliding term u_ARC.
    pub u_arc: f64,
    /// Robust term.
    pub u_robust: f64,
    /// The rule base's signed part of u (−u_G); before clipping
    /// u = u_ff + u_arc + u_robust + u_fuzzy.
    pub u_fuzzy: f64,
    /// Rules in the rule base.
    pub rules: u32,
    /// 1 when the command was held for a missing sample.
    pub held: u32,
    /// 1 when the controller is in its fail-safe descent.
    pub failsafe: u32,
}

impl From<Telemetry> for HexaflyTelemetry {
    fn from(t: Telemetry) -> Self {
        Self {
            u: t.u,
            e: t.e,
            e_dot: t.e_dot,
            sigma: t.sigma,
            u_ff: t.u_ff,
            u_arc: t.u_feedback,
            u_robust: t.u_robust,
            u_fuzzy: t.u_fuzzy,
            rules: t.rules as u32,
            held: t.held as u32,
            failsafe: t.failsafe as u32,
        }
    }
}

fn to_params(p: &HexaflyGcParams) -> GControllerParams {
    let mut g = GControllerParams {
        v_scale: p.v_scale,
        a_scale: p.a_scale,
        alpha0: p.alpha0,
        warm_start: p.warm_start == 1,
        alpha_max: p.alpha_max,
        gamma: p.gamma,
        nu: p.nu,
        alpha_band: p.alpha_band,
        alpha_floor: p.alpha_floor,
        u_arc_max: p.u_arc_max,
        robust_gain: p.robust_gain,
        boundary_layer: p.boundary_layer,
        i_limit: p.i_limit,
        d_cutoff_hz: p.d_cutoff_hz,
        global_trim: p.global_trim == 1,
        ..GControllerParams::default()
    };
    g.rules.r_max = p.r_max as usize;
    g.rules.g = p.g;
    g.smc.g0 = p.g0;
    g.smc.leak = p.g_leak;
    g.smc.dt = p.dt;
    g
}

/// An opaque G-controller.
pub struct HexaflyGc {
    inner: GcInner,
}

#[derive(serde::Serialize, serde::Deserialize)]
enum GcInner {
    F64(GController<f64>),
    F32(GController<f32>),
}

impl GcInner {
    fn kind(&self) -> Kind {
        match self {
            GcInner::F64(_) => Kind::Gc64,
            GcInner::F32(_) => Kind::Gc32,
        }
    }

    fn as_controller(&mut self) -> &mut dyn Controller {
        match self {
            GcInner::F64(c) => c,
            GcInner::F32(c) => c,
        }
    }
}

/// An opaque PID.
pub struct HexaflyPid {
    inner: Pid,
}

/// PID gains and feed-forward: `u = u_ff + kp e + ki ∫e − kd ḣ`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HexaflyPidParams {
    /// Hover collective feed-forward, in [0, 1].
    pub u_ff: f64,
    /// Proportional gain, 1/m.
    pub kp: f64,
    /// Integral gain, 1/(m·s).
    pub ki: f64,
    /// Derivative gain, s/m.
    pub kd: f64,
    /// Derivative filter cut-off, Hz.
    pub d_cutoff_hz: f64,
    /// Integrator limit, collective units.
    pub i_limit: f64,
}

/// Write the default G-controller parameters (double precision, hover
/// feed-forward 0.478 of the reference airframe) into `out`.
///
/// # Safety
/// `out` must be null or point to a writable `HexaflyGcParams`.
#[no_mangle]
pub unsafe extern "C" fn hexafly_gc_default_params(out: *mut HexaflyGcParams) -> HexaflyStatus {
    if out.is_null() {
        return fail(S::ErrNull, "hexafly_gc_default_params: out is null");
    }
    let d = GControllerParams::default();
    *out = HexaflyGcParams {
        precision: 0,
        u_ff: 0.478,
        v_scale: d.v_scale,
        a_scale: d.a_scale,
        alpha0: d.alpha0,
        warm_start: u32::from(d.warm_start),
        alpha_max: d.alpha_max,
        gamma: d.gamma,
        nu: d.nu,
        alpha_band: d.alpha_band,
        alpha_floor: d.alpha_floor,
        u_arc_max: d.u_arc_max,
        robust_gain: d.robust_gain,
        boundary_layer: d.boundary_layer,
        i_limit: d.i_limit,
        d_cutoff_hz: d.d_cutoff_hz,
        r_max: d.rules.r_max as u32,
        g: d.rules.g,
        g0: d.smc.g0,
        g_leak: d.smc.leak,
        dt: d.smc.dt,
        global_trim: u32::from(d.global_trim),
    };
    S::Ok
}

/// Create a G-controller with an empty rule base. Every buffer is
/// allocated here; steps allocate nothing.
///
/// # Safety
/// `params` must be null or point to a readable `HexaflyGcParams`; `out`
/// must be null or point to a writable pointer. On success `*out` owns the
/// controller until `hexafly_gc_free`.
#[no_mangle]
pub unsafe extern "C" fn hexafly_gc_new(params: *const HexaflyGcParams, out: *mut *mut HexaflyGc) -> HexaflyStatus {
    guard(|| {
        if params.is_null() || out.is_null() {
            return fail(S::ErrNull, "hexafly_gc_new: params or out is null");
        }
        let p = *params;
        if p.warm_start > 1 {
            return fail(S::ErrParam, format!("warm_start should be 0 (off) or 1 (on), but is {}", p.warm_start));
        }
        if p.global_trim > 1 {
            return fail(S::ErrParam, format!("global_trim should be 0 (off) or 1 (on), but is {}", p.global_trim));
        }
        let gp = to_params(&p);
        let inner = match p.precision {
            0 => GController::<f64>::new(gp, p.u_ff).map(GcInner::F64),
            1 => GController::<f32>::new(gp, p.u_ff).map(GcInner::F32),
            other => return fail(S::ErrParam, format!("precision should be 0 (double) or 1 (float), but is {other}")),
        };
        match inner {
            Ok(inner) => {
                *out = Box::into_raw(Box::new(HexaflyGc { inner }));
                S::Ok
            }
            Err(e) => fail(S::ErrParam, e.to_string()),
        }
    })
}

fn step_any(
    c: &mut dyn Controller,
    h_ref: f64,
    h_ref_dot: f64,
    h: f64,
    h_dot: f64,
    dt: f64,
    out_u: *mut f64,
    out_tel: *mut HexaflyTelemetry,
) -> S {
    if out_u.is_null() {
        return fail(S::ErrNull, "step: out_u is null");
    }
    if !(h_ref.is_finite() && dt.is_finite() && dt > 0.0) {
        return fail(S::ErrNonFinite, format!("step: reference {h_ref} and dt {dt} must be finite, dt > 0"));
    }
    let rate = if h_ref_dot.is_finite() { h_ref_dot } else { 0.0 };
    let t = c.step(h_ref, rate, &Measurement::new(h, if h_dot.is_finite() { h_dot } else { f64::NAN }), dt);
    // SAFETY: checked non-null above; the caller guarantees writability.
    unsafe {
        *out_u = t.u;
        if !out_tel.is_null() {
            *out_tel = t.into();
        }
    }
    if h.is_finite() {
        S::Ok
    } else {
        S::MissingSample
    }
}

/// One control step: reference `h_ref` (m) and its rate (m/s; non-finite
/// is read as 0), measured altitude `h` (m; non-finite = missing sample)
/// and vertical speed `h_dot` (m/s; non-finite = no speed sensor), sample
/// time `dt` (s). Writes the collective to `*out_u` and, if `out_tel` is
/// not null, the telemetry.
///
/// # Safety
/// `gc` must be null or a live pointer from `hexafly_gc_new`; `out_u` must be
/// null or writable; `out_tel` must be null or writable.
#[no_mangle]
pub unsafe extern "C" fn hexafly_gc_step(
    gc: *mut HexaflyGc,
    h_ref: f64,
    h_ref_dot: f64,
    h: f64,
    h_dot: f64,
    dt: f64,
    out_u: *mut f64,
    out_tel: *mut HexaflyTelemetry,
) -> HexaflyStatus {
    guard(|| {
        let Some(gc) = gc.as_mut() else { return fail(S::ErrNull, "hexafly_gc_step: gc is null") };
        step_any(gc.inner.as_controller(), h_ref, h_ref_dot, h, h_dot, dt, out_u, out_tel)
    })
}

/// Back to the state at creation (empty rule base).
///
/// # Safety
/// `gc` must be null or a live pointer from `hexafly_gc_new`.
#[no_mangle]
pub unsafe extern "C" fn hexafly_gc_reset(gc: *mut HexaflyGc) -> HexaflyStatus {
    guard(|| {
        let Some(gc) = gc.as_mut() else { return fail(S::ErrNull, "hexafly_gc_reset: gc is null") };
        gc.inner.as_controller().reset();
        S::Ok
    })
}

/// What a snapshot holds, its tag byte in the envelope.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    /// A G-controller in double arithmetic.
    Gc64 = 1,
    /// A G-controller in float arithmetic.
    Gc32 = 2,
    /// A PID.
    Pid = 3,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::Gc64 => "G-controller (double)",
            Kind::Gc32 => "G-controller (float)",
            Kind::Pid => "PID",
        }
    }
}

/// The envelope of every snapshot: `HXFS`, the kind tag, the format
/// version (u16, little-endian), the payload's length (u32), the postcard
/// payload, and a CRC-32 of everything before it. A snapshot of one kind
/// never restores into another, a damaged one fails its checksum, and a
/// trailing byte is refused.
const MAGIC: &[u8; 4] = b"HXFS";
/// Format version of the envelope and payload: 2 since the G-controller's
/// gain matrix keeps its downdates as terms (`Smc`'s fields changed); 3
/// since the G-controller carries a global trim.
const SNAPSHOT_VERSION: u16 = 3;
const HEADER: usize = 4 + 1 + 2 + 4;

fn seal(kind: Kind, payload: &[u8]) -> Option<Vec<u8>> {
    let n = u32::try_from(payload.len()).ok()?;
    let mut out = Vec::with_capacity(HEADER + payload.len() + 4);
    out.extend_from_slice(MAGIC);
    out.push(kind as u8);
    out.extend_from_slice(&SNAPSHOT_VERSION.to_le_bytes());
    out.extend_from_slice(&n.to_le_bytes());
    out.extend_from_slice(payload);
    let crc = crc32fast::hash(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    Some(out)
}

/// The payload of a sealed snapshot of `kind`, or why it is refused.
fn unseal(kind: Kind, bytes: &[u8]) -> Result<&[u8], String> {
    if bytes.len() < HEADER + 4 || &bytes[..4] != MAGIC {
        return Err("not a hexafly snapshot (no HXFS header)".into());
    }
    let tag = bytes[4];
    if tag != kind as u8 {
        let other = [Kind::Gc64, Kind::Gc32, Kind::Pid].into_iter().find(|k| *k as u8 == tag);
        return Err(match other {
            Some(o) => format!("a {} snapshot cannot restore a {}", o.name(), kind.name()),
            None => format!("unknown snapshot kind {tag}"),
        });
    }
    let version = u16::from_le_bytes([bytes[5], bytes[6]]);
    if version != SNAPSHOT_VERSION {
        return Err(format!("snapshot format version {version}, this library reads {SNAPSHOT_VERSION}"));
    }
    let n = u32::from_le_bytes([bytes[7], bytes[8], bytes[9], bytes[10]]) as usize;
    let end = HEADER.checked_add(n).filter(|&e| e.checked_add(4) == Some(bytes.len()));
    let Some(end) = end else {
        return Err(format!(
            "{} bytes, but the header says {}",
            bytes.len(),
            HEADER.saturating_add(n).saturating_add(4)
        ));
    };
    let crc = u32::from_le_bytes([bytes[end], bytes[end + 1], bytes[end + 2], bytes[end + 3]]);
    if crc32fast::hash(&bytes[..end]) != crc {
        return Err("checksum mismatch (the snapshot is damaged)".into());
    }
    Ok(&bytes[HEADER..end])
}

fn snapshot<T: serde::Serialize>(kind: Kind, v: &T, buf: *mut u8, len: usize, out_len: *mut usize) -> S {
    if out_len.is_null() {
        return fail(S::ErrNull, "snapshot: out_len is null");
    }
    let bytes = match postcard::to_allocvec(v).ok().and_then(|p| seal(kind, &p)) {
        Some(b) => b,
        None => return fail(S::ErrInternal, "snapshot: the state does not serialise"),
    };
    // SAFETY: out_len checked non-null; buf checked below.
    unsafe {
        *out_len = bytes.len();
        if buf.is_null() || len < bytes.len() {
            return fail(S::ErrBuffer, format!("snapshot needs {} bytes, the buffer has {len}", bytes.len()));
        }
        std::ptr::copy_nonoverlapping(bytes.as_ptr(), buf, bytes.len());
    }
    S::Ok
}

/// Decode a sealed snapshot of `kind` into `*slot` after `check` accepts
/// it, leaving `*slot` unchanged on any error.
///
/// # Safety
/// `buf` must be null or point to `len` readable bytes.
unsafe fn restore_into<T: serde::de::DeserializeOwned>(
    slot: &mut T,
    kind: Kind,
    buf: *const u8,
    len: usize,
    check: impl Fn(&T) -> Result<(), String>,
) -> S {
    let what = kind.name();
    if buf.is_null() {
        return fail(S::ErrNull, format!("restore: buf is null ({what})"));
    }
    let payload = match unseal(kind, std::slice::from_raw_parts(buf, len)) {
        Ok(p) => p,
        Err(why) => return fail(S::ErrSnapshot, format!("not a {what} snapshot: {why}")),
    };
    match postcard::take_from_bytes::<T>(payload) {
        Ok((v, [])) => match check(&v) {
            Ok(()) => {
                *slot = v;
                S::Ok
            }
            Err(why) => fail(S::ErrSnapshot, format!("not a {what} snapshot: {why}")),
        },
        Ok((_, rest)) => fail(S::ErrSnapshot, format!("not a {what} snapshot: {} bytes after its state", rest.len())),
        Err(e) => fail(S::ErrSnapshot, format!("not a {what} snapshot: {e}")),
    }
}

/// Serialise the whole controller (rule base, gains, filters) into `buf`.
/// `*out_len` receives the size needed; call with a null `buf` to ask.
/// The bytes are `HXFS`, a kind tag (1 double, 2 float G-controller, 3
/// PID), the format version (u16 LE), the state's length (u32 LE), the
/// state, and a CRC-32 of all before it: a restore refuses another kind,
/// another version, a wrong length and a damaged snapshot, then checks the
/// decoded state before it replaces the controller's.
///
/// # Safety
/// `gc` must be null or live; `buf` must be null or point to `len` writable
/// bytes; `out_len` must be null or writable.
#[no_mangle]
pub unsafe extern "C" fn hexafly_gc_snapshot(
    gc: *const HexaflyGc,
    buf: *mut u8,
    len: usize,
    out_len: *mut usize,
) -> HexaflyStatus {
    guard(|| {
        let Some(gc) = gc.as_ref() else { return fail(S::ErrNull, "hexafly_gc_snapshot: gc is null") };
        snapshot(gc.inner.kind(), &gc.inner, buf, len, out_len)
    })
}

/// Replace the controller's state by a snapshot (an exact replay follows).
/// On an error the controller is unchanged.
///
/// # Safety
/// `gc` must be null or live; `buf` must be null or point to `len` readable bytes.
#[no_mangle]
pub unsafe extern "C" fn hexafly_gc_restore(gc: *mut HexaflyGc, buf: *const u8, len: usize) -> HexaflyStatus {
    guard(|| {
        let Some(gc) = gc.as_mut() else { return fail(S::ErrNull, "hexafly_gc_restore: gc is null") };
        // The kind is the controller's own: a float snapshot does not turn
        // a double controller into a float one, nor the other way.
        let kind = gc.inner.kind();
        restore_into(&mut gc.inner, kind, buf, len, |v: &GcInner| {
            if v.kind() != kind {
                return Err("its arithmetic differs from the controller's".into());
            }
            match v {
                GcInner::F64(c) => c.check_restored(),
                GcInner::F32(c) => c.check_restored(),
            }
            .map_err(|e| e.to_string())
        })
    })
}

/// Free a G-controller (null is allowed and ignored).
///
/// # Safety
/// `gc` must be null or a live pointer from `hexafly_gc_new`, not used afterwards.
#[no_mangle]
pub unsafe extern "C" fn hexafly_gc_free(gc: *mut HexaflyGc) {
    if !gc.is_null() {
        let _ = catch_unwind(AssertUnwindSafe(|| drop(Box::from_raw(gc))));
    }
}

/// Create a PID.
///
/// # Safety
/// `params` must be null or readable; `out` must be null or writable. On
/// success `*out` owns the PID until `hexafly_pid_free`.
#[no_mangle]
pub unsafe extern "C" fn hexafly_pid_new(params: *const HexaflyPidParams, out: *mut *mut HexaflyPid) -> HexaflyStatus {
    guard(|| {
        if params.is_null() || out.is_null() {
            return fail(S::ErrNull, "hexafly_pid_new: params or out is null");
        }
        let p = *params;
        let fields = [("kp", p.kp), ("ki", p.ki), ("kd", p.kd), ("i_limit", p.i_limit)];
        for (name, v) in fields {
            if !(v.is_finite() && v >= 0.0) {
                return fail(S::ErrParam, format!("{name} should be in [0, inf), but is {v}"));
            }
        }
        if !(p.d_cutoff_hz.is_finite() && p.d_cutoff_hz > 0.0) {
            return fail(S::ErrParam, format!("d_cutoff_hz should be in (0, inf), but is {}", p.d_cutoff_hz));
        }
        if !(p.u_ff.is_finite() && (0.0..=1.0).contains(&p.u_ff)) {
            return fail(S::ErrParam, format!("u_ff should be in [0, 1], but is {}", p.u_ff));
        }
        // The C PID is the paper's form (no reference feed-forward).
        let gains = PidGains {
            kp: p.kp,
            ki: p.ki,
            kd: p.kd,
            d_cutoff_hz: p.d_cutoff_hz,
            i_limit: p.i_limit,
            feed_forward: false,
        };
        let inner = match Pid::new("pid", gains, p.u_ff) {
            Ok(c) => c,
            Err(e) => return fail(S::ErrParam, e.to_string()),
        };
        *out = Box::into_raw(Box::new(HexaflyPid { inner }));
        S::Ok
    })
}

/// One PID step; arguments as for `hexafly_gc_step`.
///
/// # Safety
/// `pid` must be null or live; `out_u` and `out_tel` must be null or writable.
#[no_mangle]
pub unsafe extern "C" fn hexafly_pid_step(
    pid: *mut HexaflyPid,
    h_ref: f64,
    h_ref_dot: f64,
    h: f64,
    h_dot: f64,
    dt: f64,
    out_u: *mut f64,
    out_tel: *mut HexaflyTelemetry,
) -> HexaflyStatus {
    guard(|| {
        let Some(pid) = pid.as_mut() else { return fail(S::ErrNull, "hexafly_pid_step: pid is null") };
        step_any(&mut pid.inner, h_ref, h_ref_dot, h, h_dot, dt, out_u, out_tel)
    })
}

/// Clear the PID's integrator and filters.
///
/// # Safety
/// `pid` must be null or live.
#[no_mangle]
pub unsafe extern "C" fn hexafly_pid_reset(pid: *mut HexaflyPid) -> HexaflyStatus {
    guard(|| {
        let Some(pid) = pid.as_mut() else { return fail(S::ErrNull, "hexafly_pid_reset: pid is null") };
        pid.inner.reset();
        S::Ok
    })
}

/// Serialise the PID's state; as `hexafly_gc_snapshot`.
///
/// # Safety
/// `pid` must be null or live; `buf` null or `len` writable bytes; `out_len` null or writable.
#[no_mangle]
pub unsafe extern "C" fn hexafly_pid_snapshot(
    pid: *const HexaflyPid,
    buf: *mut u8,
    len: usize,
    out_len: *mut usize,
) -> HexaflyStatus {
    guard(|| {
        let Some(pid) = pid.as_ref() else { return fail(S::ErrNull, "hexafly_pid_snapshot: pid is null") };
        snapshot(Kind::Pid, &pid.inner, buf, len, out_len)
    })
}

/// Restore the PID from a snapshot; as `hexafly_gc_restore`.
///
/// # Safety
/// `pid` must be null or live; `buf` null or `len` readable bytes.
#[no_mangle]
pub unsafe extern "C" fn hexafly_pid_restore(pid: *mut HexaflyPid, buf: *const u8, len: usize) -> HexaflyStatus {
    guard(|| {
        let Some(pid) = pid.as_mut() else { return fail(S::ErrNull, "hexafly_pid_restore: pid is null") };
        restore_into(&mut pid.inner, Kind::Pid, buf, len, |p: &Pid| p.check_restored().map_err(|e| e.to_string()))
    })
}

/// Free a PID (null is allowed and ignored).
///
/// # Safety
/// `pid` must be null or a live pointer from `hexafly_pid_new`, not used afterwards.
#[no_mangle]
pub unsafe extern "C" fn hexafly_pid_free(pid: *mut HexaflyPid) {
    if !pid.is_null() {
        let _ = catch_unwind(AssertUnwindSafe(|| drop(Box::from_raw(pid))));
    }
}
