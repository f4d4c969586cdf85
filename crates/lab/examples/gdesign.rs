//! Development harness (temporary): fly variants of the G-controller.
use hexafly_control::{Controller, GController, GControllerParams, Premise};
use hexafly_lab::flight::{fly, Flight, FlightConfig, Nominal};
use hexafly_lab::reference::Reference;
use hexafly_lab::reproduce::row;
use hexafly_lab::scenario::Scenario;
use hexafly_sim::{Vehicle, VehicleParams};
use std::path::Path;

fn split(f: &Flight) -> f64 {
    let n = f.samples.len();
    let (mut num, mut den) = (0.0, 0.0);
    for s in &f.samples[n / 2..] {
        let c = s.u_arc + s.u_robust + s.u_fuzzy;
        num += (c - s.u_fuzzy).powi(2);
        den += c * c;
    }
    1.0 - num / den.max(1e-300)
}

fn periods(f: &Flight, period: f64) -> Vec<f64> {
    let mut out = vec![];
    let mut k = 0.0;
    loop {
        let seg: Vec<f64> = f.samples.iter().filter(|s| s.t >= k && s.t < k + period).map(|s| (s.h_ref - s.h).powi(2)).collect();
        if seg.len() < 10 { break; }
        out.push((seg.iter().sum::<f64>() / seg.len() as f64).sqrt());
        k += period;
    }
    out
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut p = GControllerParams::default();
    let mut uff_override: Option<f64> = None;
    for a in &args {
        let (k, v) = a.split_once('=').unwrap();
        let x: f64 = v.parse().unwrap_or(0.0);
        match k {
            "premise" => { p = GControllerParams { premise: match v { "motion" => Premise::Motion, "reference" => Premise::Reference, _ => Premise::Error }, rules: GControllerParams::default_rules(match v { "motion" => Premise::Motion, "reference" => Premise::Reference, _ => Premise::Error }), ..p } }
            "a1" => p.alpha_max[0] = x, "a2" => p.alpha_max[1] = x, "a3" => { p.alpha_max[2] = x; p.gamma[2] = if x > 0.0 { 1.0 } else { 0.0 } },
            "g1" => p.gamma[0] = x, "g2" => p.gamma[1] = x,
            "nu" => p.nu = x, "g0" => p.smc.g0 = x, "leak" => p.smc.leak = x,
            "band" => p.alpha_band = x, "floor" => p.alpha_floor = x, "kr" => p.robust_gain = x, "phi" => p.boundary_layer = x,
            "fuzzy" => p.fuzzy = x > 0.0, "freeze" => p.freeze_saturated = x > 0.0,
            "rmax" => p.rules.r_max = x as usize, "win" => p.rules.error_window = x as u32,
            "vs" => p.v_scale = x, "as" => p.a_scale = x, "acc" => p.accel_cutoff_hz = x,
            "uarc" => p.u_arc_max = x, "res" => p.rules.resolution = x, "cov" => p.rules.coverage = x,
            "uff" => uff_override = Some(x),
            _ => panic!("key {k}"),
        }
    }
    let vp = VehicleParams::default();
    let hover = Vehicle::new(vp.clone(), 10.0).unwrap().nominal_hover_collective();
    let mk = |uff: f64| GController::<f64>::new(p, uff).unwrap();
    let cases: Vec<(&str, Reference, f64, f64)> = vec![
        ("constant", Reference::paper("constant").unwrap(), 20.0, hover),
        ("step", Reference::paper("step").unwrap(), 20.0, hover),
        ("sine", Reference::paper("sine").unwrap(), 20.0, hover),
        ("triangle", Reference::paper("triangle").unwrap(), 20.0, hover),
        ("mf-const", Reference::paper("constant").unwrap(), 20.0, 0.5),
        ("mf-tri", Reference::paper("triangle").unwrap(), 20.0, 0.5),
        ("step3", Reference::Steps(vec![(0.0, 3.0)]), 20.0, hover),
        ("step0.25", Reference::Steps(vec![(0.0, 0.25)]), 20.0, hover),
        ("stepdn2", Reference::Steps(vec![(0.0, -2.0)]), 20.0, hover),
        ("seq", Reference::Steps(vec![(0.0, 0.5), (7.0, 1.5), (14.0, -1.0)]), 21.0, hover),
        ("chirp", Reference::Chirp { amplitude: 1.0, f0: 0.05, f1: 0.4, duration: 30.0 }, 30.0, hover),
        ("tri60", Reference::Triangle { amplitude: 2.0, freq: 0.1 }, 60.0, hover),
    ];
    println!("hover {hover:.4}");
    for (name, r, dur, uff) in cases {
        let cfg = FlightConfig { duration: dur, ..Default::default() };
        let mut c = mk(uff_override.unwrap_or(uff));
        let f = fly(&vp, &cfg, &r, &mut c as &mut dyn Controller, &mut Nominal, &mut []).unwrap();
        let m = row(name, "g", &r, &f, &cfg);
        if std::env::var("DUMP").ok().as_deref() == Some(name) { hexafly_lab::reproduce::write_flight_csv(Path::new("/tmp/dump.csv"), &f).unwrap(); }
        let os = m.segments.iter().map(|s| s.overshoot_pct).fold(0.0, f64::max);
        let per = if name.starts_with("tri") || name == "mf-tri" { periods(&f, 10.0) } else { vec![] };
        let ratio = if per.len() >= 3 { per[per.len() - 1] / per[1] } else { f64::NAN };
        println!(
            "{name:<9} rmse {:.4} os {:6.1}% split {:.2} rules {}/{} crashed {} settle {:?} per-ratio {:.2} {:?}",
            m.rmse_m, os, split(&f), m.rules_final, m.rules_peak, f.crashed, m.settling_time_s.map(|x| (x * 100.0).round() / 100.0), ratio,
            per.iter().map(|x| (x * 1000.0).round() / 1000.0).collect::<Vec<_>>()
        );
    }
    for sc in ["payload", "wind-moderate"] {
        let scn = Scenario::load(Path::new(&format!("scenarios/{sc}.toml"))).unwrap();
        let mut c = mk(uff_override.unwrap_or(scn.feed_forward()));
        let mut env = scn.environment();
        let f = fly(&scn.flown, &scn.config, &scn.reference, &mut c as &mut dyn Controller, &mut env, &mut []).unwrap();
        let m = row(sc, "g", &scn.reference, &f, &scn.config);
        let os = m.segments.iter().map(|s| s.overshoot_pct).fold(0.0, f64::max);
        if std::env::var("DUMP").ok().as_deref() == Some(sc) { hexafly_lab::reproduce::write_flight_csv(Path::new("/tmp/dump.csv"), &f).unwrap(); }
        println!("{sc:<9} rmse {:.4} os {:6.1}% split {:.2} rules {}/{} crashed {}", m.rmse_m, os, split(&f), m.rules_final, m.rules_peak, f.crashed);
    }
}
