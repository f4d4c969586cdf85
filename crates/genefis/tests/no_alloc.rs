//! After construction, learning a sample allocates nothing — counted by a
//! global allocator over a stream in which the base fills, rules are
//! replaced and merged, and the online input ranges keep growing.

use genefis::{FwgrlsParams, GenefisParams, Regressor, Scaling};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Only the test's own thread counts (the harness's threads may allocate).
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

#[test]
fn learning_allocates_nothing_after_construction() {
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
    let before = ALLOCS.load(Ordering::SeqCst);
    COUNTED.with(|c| c.set(true));
    let mut preds = 0.0;
    for (x, y) in &data {
        preds += reg.learn_one(x, *y).unwrap().0;
    }
    for (x, _) in data.iter().take(1000) {
        preds += reg.predict(x).unwrap();
    }
    COUNTED.with(|c| c.set(false));
    let after = ALLOCS.load(Ordering::SeqCst);
    assert!(preds.is_finite());
    assert_eq!(after - before, 0, "allocations while learning and predicting");
    let c = reg.model().counts();
    println!("{c:?}");
    assert!(c.additions > 16 && c.replacements + c.merges > 0, "the base filled and made room: {c:?}");
}
