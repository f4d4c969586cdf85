//! One G-controller step (the default premise inputs, 16 rules kept by
//! disabling pruning), and the default G-controller, PID and PX4 steps.

use criterion::{criterion_group, criterion_main, Criterion};
use genefis::GenefisParams;
use hexafly_control::{Controller, GController, GControllerParams, Measurement, Pid, PidGains, Px4Altitude, Px4Params};
use std::hint::black_box;

/// A 2 m, 0.15 Hz sine reference (ḣ_d up to 1.9 m/s, ḧ_d up to 1.8 m/s²,
/// so the premises sweep the rule grid) and a vehicle lagging it by 5 cm.
fn flight(t: f64) -> (f64, f64, Measurement) {
    let w = 2.0 * std::f64::consts::PI * 0.15;
    let (r, r_dot) = (2.0 * (w * t).sin(), 2.0 * w * (w * t).cos());
    (r, r_dot, Measurement::new(r - 0.05 * (w * t).cos(), r_dot + 0.05 * w * (w * t).sin()))
}

fn bench(c: &mut Criterion) {
    let u_ff = 0.478;
    let params = GControllerParams {
        rules: GenefisParams { r_max: 16, k_e: Some(0.0), ..GControllerParams::default().rules },
        ..Default::default()
    };
    let inputs = params.premise.inputs();
    let mut g = GController::<f64>::new(params, u_ff).unwrap();
    for k in 0..16 {
        let z = [(k % 4) as f64 / 2.0 - 0.75, (k / 4) as f64 / 2.0 - 0.75, 0.0];
        g.rule_base_mut().insert_rule(&z[..inputs], &[0.04; 3][..inputs], None);
    }
    let mut t = 0.0f64;
    c.bench_function("g_controller_step_r16", |b| {
        b.iter(|| {
            t += 0.01;
            let (r, r_dot, m) = flight(t);
            black_box(g.step(black_box(r), r_dot, &m, 0.01))
        })
    });
    eprintln!("rules during the benchmark: {}", g.rule_base().len());
    let mut g32 = GController::<f32>::new(params, u_ff).unwrap();
    for k in 0..16 {
        let z = [(k % 4) as f32 / 2.0 - 0.75, (k / 4) as f32 / 2.0 - 0.75, 0.0];
        g32.rule_base_mut().insert_rule(&z[..inputs], &[0.04; 3][..inputs], None);
    }
    c.bench_function("g_controller_step_r16_f32", |b| {
        b.iter(|| {
            t += 0.01;
            let (r, r_dot, m) = flight(t);
            black_box(g32.step(black_box(r), r_dot, &m, 0.01))
        })
    });
    {
        let l = g32.rule_base().learner();
        let n = l.dim();
        let sub = (0..n * n)
            .filter(|&i| {
                let v = l.g(i / n, i % n);
                v != 0.0 && v.abs() < f32::MIN_POSITIVE
            })
            .count();
        let omega_sub = l.omega().iter().filter(|v| **v != 0.0 && v.abs() < f32::MIN_POSITIVE).count();
        let lam_sub = g32.rule_base().firing().iter().filter(|v| **v != 0.0 && v.abs() < f32::MIN_POSITIVE).count();
        eprintln!("f32 subnormals: G {sub} of {}, omega {omega_sub}, lambda {lam_sub}", n * n);
    }
    eprintln!(
        "state at R_max = 16: f64 {} bytes, f32 {} bytes (rules now {} / {}, G resets {} / {})",
        g.state_bytes(),
        g32.state_bytes(),
        g.rule_base().len(),
        g32.rule_base().len(),
        genefis::Smc::resets(g.rule_base().learner()),
        genefis::Smc::resets(g32.rule_base().learner())
    );
    let mut others: Vec<Box<dyn Controller>> = vec![
        Box::new(GController::<f64>::new(GControllerParams::default(), u_ff).unwrap()),
        Box::new(Pid::new("pid-tuned", PidGains::TUNED, u_ff).unwrap()),
        Box::new(Px4Altitude::new(Px4Params::default(), u_ff).unwrap()),
    ];
    for ctl in others.iter_mut() {
        let name = format!("{}_step_default", ctl.name());
        c.bench_function(&name, |b| {
            b.iter(|| {
                t += 0.01;
                let m = Measurement::new(0.5 * (0.7 * t).sin(), 0.35 * (0.7 * t).cos());
                black_box(ctl.step(black_box(1.0), 0.0, &m, 0.01))
            })
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(2)).warm_up_time(std::time::Duration::from_millis(500));
    targets = bench
}
criterion_main!(benches);
