//! Plant steps per second in trimmed hover with the attitude loop at 1 kHz.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use hexafly_sim::{Hexacopter, Inputs, PlantParams, Preset, Vehicle, VehicleParams};
use nalgebra::Vector3;
use std::hint::black_box;

const STEPS: u64 = 1000;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("plant");
    g.throughput(Throughput::Elements(STEPS));
    // The paper preset and the realistic one (pack, motors, ground effect,
    // landing gear) on the same hover at 10 m, in one run. A P-D loop on
    // the collective holds each at its own trim (the realistic vehicle's
    // nominal hover collective is wrong by design: its thrust curve is
    // uncalibrated), so both fly the same operating point.
    for (name, preset) in
        [("vehicle_hover_1khz_x1000", Preset::Paper), ("vehicle_hover_realistic_1khz_x1000", Preset::Realistic)]
    {
        g.bench_function(name, |b| {
            let params = VehicleParams { plant: PlantParams { preset, ..Default::default() }, ..Default::default() };
            let mut v0 = Vehicle::new(params, 10.0).unwrap();
            let hold = |v: &Vehicle, trim: f64| {
                let s = v.plant().state();
                trim + 0.3 * (10.0 - s.altitude()) - 0.3 * s.climb_rate()
            };
            // Find the trim: 20 s of the loop with an integrator, then start every batch there.
            let (mut trim, mut integ) = (v0.nominal_hover_collective(), 0.0);
            for _ in 0..20_000 {
                integ += (10.0 - v0.plant().state().altitude()) * 1e-3;
                let u = hold(&v0, trim + 0.5 * integ);
                v0.step(u, Vector3::zeros(), 1e-3).unwrap();
            }
            trim += 0.5 * integ;
            b.iter(|| {
                let mut v = v0.clone();
                for _ in 0..STEPS {
                    let u = hold(&v, trim);
                    black_box(v.step(black_box(u), Vector3::zeros(), 1e-3).unwrap());
                }
                assert!(!v.plant().crashed());
            })
        });
    }
    g.bench_function("plant_only_rk4_x1000", |b| {
        let p0 = Hexacopter::new(PlantParams::default().check().unwrap(), 10.0);
        let w = p0.trim_hover_omega();
        let inp = Inputs { omega_cmd: [w; 6], throttle: [0.0; 6], slide_cmd: [0.0; 2], wind: Vector3::zeros() };
        b.iter(|| {
            let mut p = p0.clone();
            for _ in 0..STEPS {
                black_box(p.step(black_box(&inp), 1e-3).unwrap());
            }
            assert!(!p.crashed());
        })
    });
    g.throughput(Throughput::Elements(1));
    g.bench_function("rotor_solve_warm", |b| {
        let m = PlantParams::default().check().unwrap();
        let li = m.rotor.static_inflow();
        b.iter(|| black_box(m.rotor.solve(black_box(587.8), black_box(0.01), black_box(0.2), li)))
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(3)).warm_up_time(std::time::Duration::from_secs(1));
    targets = bench
}
criterion_main!(benches);
