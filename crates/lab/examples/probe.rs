use hexafly_control::*;
use hexafly_lab::{flight::*, metrics::*, reference::Reference};
use hexafly_sim::VehicleParams;
fn main() {
    let env = |n: &str, d: f64| std::env::var(n).ok().and_then(|v| v.parse().ok()).unwrap_or(d);
    let vp = VehicleParams::default();
    let u_ff = 3.0 * 9.81 / (6.0 * 10.2572);
    let which = std::env::var("C").unwrap_or("g".into());
    for name in ["constant", "step", "sine", "triangle"] {
        let r = Reference::paper(name).unwrap();
        let mut c: Box<dyn Controller> = match which.as_str() {
            "pid" => Box::new(Pid::new("pid", PidGains::PAPER, u_ff)),
            "tuned" => Box::new(Pid::new("pid", PidGains::TUNED, u_ff)),
            "px4" => Box::new(Px4Altitude::new(Px4Params::default(), u_ff)),
            _ => {
                let mut p = GControllerParams::default();
                p.gamma = [env("G1", p.gamma[0]), env("G2", p.gamma[1]), env("G3", p.gamma[2])];
                p.alpha_max = [env("A1", p.alpha_max[0]), env("A2", p.alpha_max[1]), env("A3", p.alpha_max[2])];
                p.nu = env("NU", p.nu);
                p.smc.g0 = env("G0", p.smc.g0);
                Box::new(GController::new(p, u_ff).unwrap())
            }
        };
        let f = fly(&vp, &FlightConfig::default(), &r, c.as_mut(), &mut Nominal, &mut []).unwrap();
        let t: Vec<f64> = f.samples.iter().map(|s| s.t).collect();
        let rr: Vec<f64> = f.samples.iter().map(|s| s.h_ref).collect();
        let y: Vec<f64> = f.samples.iter().map(|s| s.h).collect();
        let e: Vec<f64> = rr.iter().zip(&y).map(|(a, b)| a - b).collect();
        let seg = r.segments(20.0)[0];
        let m = segment_metrics(&t, &rr, &y, &seg, 0.02);
        let last = f.samples.last().unwrap();
        println!(
            "{name:9} e_end {:.4} ufz {:.4} rmse {:.4} rise {:?} settle {:?} os {:.1}% crashed {} rules {} alpha {:?}",
            e.last().unwrap(),
            last.u_fuzzy,
            rmse(&e),
            m.rise_time_s.map(|x| (x * 1000.0).round() / 1000.0),
            m.settling_time_s.map(|x| (x * 1000.0).round() / 1000.0),
            m.overshoot_pct,
            f.crashed,
            last.rules,
            last.alpha.map(|a| (a * 1e4).round() / 1e4)
        );
    }
}
#[allow(dead_code)]
fn _unused() {}
