//! Learn-one-sample time at k = 4 inputs and 16 rules (default parameters
//! otherwise) and at ten inputs with the defaults, and one SMC
//! (G-controller rule base) step at 2 inputs and 16 rules.

use criterion::{criterion_group, criterion_main, Criterion};
use genefis::{FwgrlsParams, Genefis, GenefisParams, Regressor, Scaling, SmcParams};
use std::hint::black_box;

/// Uniform numbers in [0, 1) from a xorshift generator seeded with `s`.
fn uniform(mut s: u64) -> impl FnMut() -> f64 {
    move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn stream(n: usize) -> Vec<([f64; 4], f64)> {
    let mut r = uniform(0x9e37_79b9_7f4a_7c15);
    let mut u = || r() * 2.0 - 1.0;
    (0..n)
        .map(|_| {
            let x = [u(), u(), u(), u()];
            let y = (2.0 * x[0]).sin() * x[1] + 0.5 * x[2] * x[3];
            (x, y)
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let data = stream(4096);
    // The default parameters at R_max = 16: this uniform 4-input stream
    // keeps the base full (growth then merges or replaces at R_max). The
    // second is the same without the input relevance: the relevance's cost
    // is the difference, measured in one run.
    let params = GenefisParams { r_max: 16, ..GenefisParams::new(4) };
    for (name, relevance) in [("learn_one_k4_r16", true), ("learn_one_k4_r16_no_relevance", false)] {
        let reg = Regressor::new(params, FwgrlsParams::default(), Scaling::Fixed(vec![(-1.0, 1.0); 4])).unwrap();
        let mut reg = if relevance { reg } else { reg.without_input_relevance() };
        for (x, y) in &data {
            reg.learn_one(x, *y).unwrap();
        }
        eprintln!("{name}: {} rules after warm-up", reg.model().len());
        let mut i = 0;
        c.bench_function(name, |b| {
            b.iter(|| {
                let (x, y) = &data[i & 4095];
                i += 1;
                black_box(reg.learn_one(black_box(x), *y).unwrap())
            })
        });
        eprintln!("{name}: {} rules after the benchmark", reg.model().len());
    }

    // Ten inputs, Friedman's function of five of them (river's and
    // scikit-learn's `Friedman #1`), default parameters (R_max 32): the
    // ten-input streams of crates/py/bench/learners.py.
    let mut u = uniform(0x1234_5678_9abc_def1);
    let wide: Vec<([f64; 10], f64)> = (0..4096)
        .map(|_| {
            let x: [f64; 10] = core::array::from_fn(|_| u());
            let pi = std::f64::consts::PI;
            let y =
                10.0 * (pi * x[0] * x[1]).sin() + 20.0 * (x[2] - 0.5).powi(2) + 10.0 * x[3] + 5.0 * x[4] + u() - 0.5;
            (x, y)
        })
        .collect();
    let mut reg =
        Regressor::new(GenefisParams::new(10), FwgrlsParams::default(), Scaling::Fixed(vec![(0.0, 1.0); 10])).unwrap();
    for (x, y) in &wide {
        reg.learn_one(x, *y).unwrap();
    }
    eprintln!("learn_one_k10_r32: {} rules after warm-up", reg.model().len());
    let mut i = 0;
    c.bench_function("learn_one_k10_r32", |b| {
        b.iter(|| {
            let (x, y) = &wide[i & 4095];
            i += 1;
            black_box(reg.learn_one(black_box(x), *y).unwrap())
        })
    });

    let p = GenefisParams { r_max: 16, k_e: Some(0.0), ..GenefisParams::new(2) }.check().unwrap();
    let mut smc = Genefis::smc(p, SmcParams::default());
    for k in 0..16 {
        let z = [(k % 4) as f64 / 2.0 - 0.75, (k / 4) as f64 / 2.0 - 0.75];
        smc.insert_rule(&z, &[0.04, 0.04], None);
    }
    let mut j = 0;
    c.bench_function("smc_predict_learn_k2_r16", |b| {
        b.iter(|| {
            let (x, _) = &data[j & 4095];
            j += 1;
            let z = [x[0], x[1]];
            let u = smc.predict(&z).unwrap();
            black_box(smc.learn(&z, 0.1 * x[2], 0.0).unwrap());
            black_box(u)
        })
    });
    eprintln!("smc rule base: {} rules", smc.len());
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(3)).warm_up_time(std::time::Duration::from_secs(1));
    targets = bench
}
criterion_main!(benches);
