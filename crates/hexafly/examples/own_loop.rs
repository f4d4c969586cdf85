//! Step the G-controller in a loop of your own (here a crude vertical
//! point mass; on hardware: your barometer and your ESC outputs):
//! `cargo run --release --example own_loop`.

use hexafly_control::{Controller, GController, GControllerParams, Measurement};

fn main() {
    let (mass, thrust_max, dt) = (3.0, 61.5, 0.01); // kg, N at full collective, s
    let u_ff = mass * 9.81 / thrust_max; // hover collective
    let mut c = GController::<f64>::new(GControllerParams::default(), u_ff).expect("default parameters");
    let (mut h, mut v) = (0.0f64, 0.0f64);
    for k in 0..1500 {
        let t = k as f64 * dt;
        // Hold 1 m, ramp to 2 m at 0.5 m/s from 5 s, hold.
        let (h_ref, h_ref_dot) = match t {
            t if t < 5.0 => (1.0, 0.0),
            t if t < 7.0 => (1.0 + 0.5 * (t - 5.0), 0.5),
            _ => (2.0, 0.0),
        };
        let tel = c.step(h_ref, h_ref_dot, &Measurement::new(h, v), dt);
        let a = tel.u * thrust_max / mass - 9.81;
        v += a * dt;
        h += v * dt;
        if k % 250 == 0 {
            println!(
                "t {t:5.2} s  h {h:6.3} m  u {:.3} = u_ff {:.3} + u_arc {:+.3} + u_robust {:+.3} + u_fuzzy {:+.3}  rules {}",
                tel.u, tel.u_ff, tel.u_feedback, tel.u_robust, tel.u_fuzzy, tel.rules
            );
        }
    }
}
