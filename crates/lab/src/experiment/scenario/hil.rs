//! Scenario flights in the loop through the controller firmware (`hexafly
//! run --hil`), each beside its host twin: the same controller in the same
//! precision, flown on the host. `docs/embedded.md` describes it.

use super::checked::Scenario;
use crate::common::{ControllerKind, LabError, Settings};
use crate::flight::{fly, fly_until, row, Flight, HilController, HilReport, Injection, Row};
use hexafly_control::{Controller, GController, GControllerParams, Pid, Px4Altitude};
use hexafly_hil::host::QemuConfig;
use std::path::PathBuf;

/// How to fly through a firmware.
#[derive(Debug, Clone)]
pub struct HilOptions {
    /// The firmware image (ELF).
    pub firmware: PathBuf,
    /// QEMU and the answer timeout.
    pub qemu: QemuConfig,
    /// Faults to put on the link.
    pub inject: Vec<Injection>,
}

/// A HIL flight beside its host twin.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TwinComparison {
    /// Samples compared (the shorter flight's).
    pub samples: usize,
    /// Samples whose altitude is bit-identical.
    pub identical_samples: usize,
    /// Largest |h_hil − h_host|, m.
    pub max_abs_dh_m: f64,
    /// RMS of h_hil − h_host, m.
    pub rms_dh_m: f64,
    /// Largest |u_hil − u_host|.
    pub max_abs_du: f64,
}

/// One controller's HIL flight: the link's report and the comparison.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct HilFlight {
    /// What happened on the link.
    pub link: HilReport,
    /// The same flight on the host.
    pub host_twin: TwinComparison,
}

/// Refuse what the firmware cannot fly, before anything starts: it builds
/// its controllers from their defaults, so a `[controllers.X]` table that
/// changes them is refused, and so are the controllers it does not carry.
pub fn check_scenario(scn: &Scenario) -> Result<(), LabError> {
    if scn.sensors.accelerometer.enabled {
        return Err(LabError::Invalid(format!(
            "{}: --hil: the firmware link carries altitude, climb rate and voltage but no acceleration; fly it without [sensors.accelerometer]",
            scn.name
        )));
    }
    for (kind, settings) in &scn.controllers {
        if !matches!(
            kind,
            ControllerKind::GController | ControllerKind::PidPaper | ControllerKind::PidTuned | ControllerKind::Px4
        ) {
            return Err(LabError::Invalid(format!(
                "{}: --hil: the firmware has no {kind}; it flies g-controller (f32), pid-paper, pid-tuned and px4",
                scn.name
            )));
        }
        if *settings != Settings::defaults(*kind) {
            return Err(LabError::Invalid(format!(
                "{}: --hil: [controllers.{kind}] changes the controller's defaults, but the firmware builds its defaults; fly it without the table",
                scn.name
            )));
        }
    }
    Ok(())
}

/// The host twin of a firmware controller: each in `f32`, the firmware's
/// precision.
fn twin(kind: ControllerKind, settings: &Settings, u_ff: f64) -> Result<Box<dyn Controller>, LabError> {
    let err = |e: hexafly_control::ControlError| LabError::Invalid(format!("{kind}: {e}"));
    Ok(match (kind, settings) {
        (ControllerKind::GController, _) => {
            Box::new(GController::<f32>::new(GControllerParams::default(), u_ff).map_err(err)?)
        }
        (ControllerKind::PidPaper | ControllerKind::PidTuned, Settings::Pid(g)) => {
            Box::new(Pid::<f32>::with_precision(kind.as_str(), *g, u_ff).map_err(err)?)
        }
        (ControllerKind::Px4, Settings::Px4(p)) => Box::new(Px4Altitude::<f32>::with_precision(*p, u_ff).map_err(err)?),
        _ => settings.build(kind, u_ff)?,
    })
}

fn compare(a: &Flight, b: &Flight) -> TwinComparison {
    let n = a.samples.len().min(b.samples.len());
    let (mut same, mut max_dh, mut ss, mut max_du) = (0, 0.0f64, 0.0, 0.0f64);
    for (x, y) in a.samples.iter().zip(&b.samples).take(n) {
        let dh = x.h - y.h;
        same += usize::from(x.h.to_bits() == y.h.to_bits());
        max_dh = max_dh.max(dh.abs());
        ss += dh * dh;
        max_du = max_du.max((x.u - y.u).abs());
    }
    TwinComparison {
        samples: n,
        identical_samples: same,
        max_abs_dh_m: max_dh,
        rms_dh_m: if n > 0 { (ss / n as f64).sqrt() } else { 0.0 },
        max_abs_du: max_du,
    }
}

/// Fly every controller of `scn` through the firmware, one QEMU each, and
/// its host twin; hand each to `visit` (kind, row, flight, HIL record).
pub fn fly_hil(
    scn: &Scenario,
    opts: &HilOptions,
    mut visit: impl FnMut(ControllerKind, Row, Flight, HilFlight) -> Result<(), LabError>,
) -> Result<(), LabError> {
    check_scenario(scn)?;
    let u_ff = scn.feed_forward();
    for &(kind, ref settings) in &scn.controllers {
        let mut c =
            HilController::start(&opts.firmware, &opts.qemu, kind, u_ff, scn.config.control_dt, opts.inject.clone())?;
        let failure = c.failure();
        let mut env = scn.environment();
        let f = fly_until(&scn.flown, &scn.config, &scn.reference, &mut c, &mut env, &mut [], &mut || {
            failure.borrow().clone()
        })
        .map_err(|e| LabError::Invalid(format!("{}: the flight failed: {e}", scn.name)))?;
        let link = c.report();
        drop(c);
        let mut t = twin(kind, settings, u_ff)?;
        let mut env = scn.environment();
        let tf = fly(&scn.flown, &scn.config, &scn.reference, t.as_mut(), &mut env, &mut [])
            .map_err(|e| LabError::Invalid(format!("{}: the host twin's flight failed: {e}", scn.name)))?;
        let rec = HilFlight { link, host_twin: compare(&f, &tf) };
        visit(kind, row(&scn.name, kind.as_str(), &scn.reference, &f, &scn.config), f, rec)?;
    }
    Ok(())
}
