//! After construction, a G-controller step allocates nothing — counted by a
//! global allocator over 100 000 steps in which rules are added and pruned —
//! and neither does a GENEFIS regressor's learning step (the controller's
//! crate holds both tests, so the counting allocator exists once).

use genefis::{FwgrlsParams, GenefisParams, Regressor, Scaling};
use hexafly_control::{Controller, GController, GControllerParams, Measurement, Pid, PidGains, Px4Altitude, Px4Params};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    /// Whether this thread's allocations are counted, and how many: only
    /// each test's own thread counts, so neither the harness's threads
    /// (which may allocate while a test runs) nor the other test can make
    /// a count flaky.
    static COUNTED: Cell<bool> = const { Cell::new(false) };
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    if COUNTED.with(|c| c.get()) {
        ALLOCS.with(|a| a.set(a.get() + 1));
    }
}

/// Allocations made by `f` on this thread.
fn allocations<R>(f: impl FnOnce() -> R) -> (usize, R) {
    let before = ALLOCS.with(|a| a.get());
    COUNTED.with(|c| c.set(true));
    let r = f();
    COUNTED.with(|c| c.set(false));
    (ALLOCS.with(|a| a.get()) - before, r)
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        count();
        System.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        System.dealloc(p, l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        count();
        System.realloc(p, l, n)
    }
}

#[global_allocator]
static A: Counting = Counting;

fn fly(c: &mut dyn Controller, steps: usize) -> (usize, usize, usize) {
    // A crude vertical plant so that errors vary like in flight.
    let (mut h, mut v, mut grew, mut pruned, mut last, mut peak) = (0.0f64, 0.0f64, 0, 0, 0, 0);
    for k in 0..steps {
        let t = k as f64 * 0.01;
        // A sine whose frequency steps every 20 s, so that the reference's
        // rate and acceleration (the default premises) keep visiting new places.
        let w = [0.1, 0.6, 0.3, 0.9][(t / 20.0) as usize % 4];
        let (r, r_dot) = (2.0 * (w * t).sin(), 2.0 * w * (w * t).cos());
        let tel = c.step(r, r_dot, &Measurement::new(h, v), 0.01);
        let a = (tel.u - 0.478) / 0.478 * 9.81 - 0.05 * v;
        v += a * 0.01;
        h += v * 0.01;
        if tel.rules > last {
            grew += 1;
        }
        if tel.rules < last {
            pruned += 1;
        }
        last = tel.rules;
        peak = peak.max(tel.rules);
    }
    (grew, pruned, peak)
}

#[test]
fn steps_allocate_nothing_after_construction() {
    let mut g64 = GController::<f64>::new(GControllerParams::default(), 0.478).unwrap();
    let mut g32 = GController::<f32>::new(GControllerParams::default(), 0.478).unwrap();
    let mut pid = Pid::new("pid-tuned", PidGains::TUNED, 0.478).unwrap();
    let mut px4 = Px4Altitude::new(Px4Params::default(), 0.478).unwrap();
    let (n, ((grew, pruned, peak), (grew32, pruned32, _))) = allocations(|| {
        let a = fly(&mut g64, 100_000);
        let b = fly(&mut g32, 100_000);
        fly(&mut pid, 10_000);
        fly(&mut px4, 10_000);
        (a, b)
    });
    assert_eq!(n, 0, "allocations during the steps");
    println!("f64: {grew} rule additions, {pruned} prunings, peak {peak}; f32: {grew32} / {pruned32}");
    assert!(grew > 10 && pruned > 10, "the rule base grew ({grew}) and was pruned ({pruned}) during the run");
    assert!(grew32 > 10 && pruned32 > 10);
}

#[test]
fn regressor_learning_allocates_nothing_after_construction() {
    let mut s = 0x2545_f491_4f6c_dd1du64;
    let mut u = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    // Inputs whose spread grows over the stream (the online ranges keep
    // re-mapping the rules) and a target that bends in every input.
    let data: Vec<([f64; 4], f64)> = (0..20_000)
        .map(|i| {
            let g = 1.0 + i as f64 / 5000.0;
            let x = [g * u(), g * u(), u(), u()];
            let y = (2.0 * x[0]).sin() * x[1] + 0.5 * x[2] * x[3];
            (x, y)
        })
        .collect();
    let params = GenefisParams { r_max: 16, ..GenefisParams::new(4) };
    let mut reg = Regressor::new(params, FwgrlsParams::default(), Scaling::Online).unwrap();
    let (n, preds) = allocations(|| {
        let mut preds = 0.0;
        for (x, y) in &data {
            preds += reg.learn_one(x, *y).unwrap().0;
        }
        for (x, _) in data.iter().take(1000) {
            preds += reg.predict(x).unwrap();
        }
        preds
    });
    assert!(preds.is_finite());
    assert_eq!(n, 0, "allocations while learning and predicting");
    let c = reg.model().counts();
    assert!(c.additions > 16 && c.replacements + c.merges > 0, "the base filled and made room: {c:?}");
    // The growing spread moves the linear fit's errors: its detector
    // declares changes, and each starts a fresh rule base beside the old.
    assert!(reg.linear_changes() > 0, "a fresh rule base was started");
}
