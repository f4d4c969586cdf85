//! Fly the G-controller (and a PID for comparison) on a reference of your
//! own and print its metrics:
//! `cargo run --release --example fly_reference`.

use hexafly_lab::common::{controller, ControllerKind, Reference};
use hexafly_lab::flight::{fly, nominal_hover, row, FlightConfig, Nominal};
use hexafly_sim::VehicleParams;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // A reference of your own: climb 1.5 m, hold, descend to 0.5 m.
    let reference = Reference::Table(vec![(0.0, 0.0), (3.0, 1.5), (8.0, 1.5), (12.0, 0.5)]);
    let config = FlightConfig { duration: 16.0, ..FlightConfig::default() };
    let vehicle = VehicleParams::default();
    // The exact hover collective of the default vehicle (every controller
    // gets the same feed-forward).
    let u_ff = nominal_hover()?;
    for kind in [ControllerKind::GController, ControllerKind::PidTuned] {
        let mut c = controller(kind, u_ff)?;
        let flight = fly(&vehicle, &config, &reference, c.as_mut(), &mut Nominal, &mut [])?;
        let m = row("my-reference", kind.as_str(), &reference, &flight, &config);
        println!(
            "{:<13} RMSE {:.4} m, worst |e| {:.3} m, rules {}/{}, {}",
            kind.as_str(),
            m.rmse_m,
            m.max_abs_error_m,
            m.rules_final,
            m.rules_peak,
            m.status
        );
    }
    Ok(())
}
