//! After construction, a G-controller step allocates nothing — counted by a
//! global allocator over 100 000 steps in which rules are added and pruned.

use hexafly_control::{Controller, GController, GControllerParams, Measurement, Pid, PidGains, Px4Altitude, Px4Params};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Whether this thread's allocations are counted: only the test's own
    /// thread counts, so the test harness's threads (which may allocate
    /// while the test runs, e.g. when its main thread first blocks on the
    /// result channel under load) cannot make the count flaky.
    static COUNTED: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

fn count() {
    if COUNTED.with(|c| c.get()) {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
    }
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
        let tel = c.step(r, r_dot, &Measurement { h, h_dot: v }, 0.01);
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
    let mut pid = Pid::new("pid-tuned", PidGains::TUNED, 0.478);
    let mut px4 = Px4Altitude::new(Px4Params::default(), 0.478);
    let before = ALLOCS.load(Ordering::SeqCst);
    COUNTED.with(|c| c.set(true));
    let (grew, pruned, peak) = fly(&mut g64, 100_000);
    let (grew32, pruned32, _) = fly(&mut g32, 100_000);
    fly(&mut pid, 10_000);
    fly(&mut px4, 10_000);
    COUNTED.with(|c| c.set(false));
    let after = ALLOCS.load(Ordering::SeqCst);
    assert_eq!(after - before, 0, "allocations during the steps");
    println!("f64: {grew} rule additions, {pruned} prunings, peak {peak}; f32: {grew32} / {pruned32}");
    assert!(grew > 10 && pruned > 10, "the rule base grew ({grew}) and was pruned ({pruned}) during the run");
    assert!(grew32 > 10 && pruned32 > 10);
}
