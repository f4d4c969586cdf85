//! A LiPo pack (`docs/plant.md`, "Battery"): `cells` in series, the
//! open-circuit voltage of Tremblay, Dessaint and Dekkiche's generic battery
//! model over the charge drawn, and a series internal resistance, so that
//! the terminal voltage sags under load and falls as the pack drains.
//!
//! Per cell, with `it` the charge drawn (Ah) and `Q` the capacity:
//! `E(it) = E0 − K Q/(Q − it) · it + A exp(−B it)` and `V = E − R i`.
//! `E0`, `K`, `A`, `B` come from three points of the discharge curve by the
//! model's own extraction: the full voltage, the end of the exponential
//! zone `(Q_exp, V_exp)` and the end of the nominal zone `(Q_nom, V_nom)`:
//! `A = V_full − V_exp`, `B = 3/Q_exp`, `E0 = V_full − A`,
//! `K = (E0 + A exp(−B Q_nom) − V_nom)(Q − Q_nom)/(Q Q_nom)`.

use crate::error::ParamError;
use crate::params::check_range;
use serde::{Deserialize, Serialize};

/// `[plant.battery]`: the pack, per cell where it says so.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BatteryParams {
    /// Whether the pack is modelled (default: on with `preset = "realistic"`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub enabled: Option<bool>,
    /// Cells in series (6: a 6S pack), 1 to 14.
    pub cells: u32,
    /// Capacity, Ah.
    pub capacity_ah: f64,
    /// Internal resistance per cell (with its share of wiring and connectors), Ω.
    pub r_cell: f64,
    /// Open-circuit voltage of a full cell, V.
    pub v_full: f64,
    /// Cell voltage at the end of the exponential zone, V.
    pub v_exp: f64,
    /// Depth of discharge at the end of the exponential zone, fraction of the capacity.
    pub dod_exp: f64,
    /// Cell voltage at the end of the nominal zone, V.
    pub v_nom: f64,
    /// Depth of discharge at the end of the nominal zone, fraction of the capacity.
    pub dod_nom: f64,
    /// State of charge at the start of a flight, in (0, 1].
    pub initial_soc: f64,
    /// Motor-and-ESC efficiency used to turn shaft power into pack power
    /// when the actuation is `ideal` (the motor model computes its own losses).
    pub drive_efficiency: f64,
}

impl Default for BatteryParams {
    fn default() -> Self {
        Self {
            enabled: None,
            cells: 6,
            capacity_ah: 5.0,
            r_cell: 0.008,
            v_full: 4.20,
            v_exp: 3.86,
            dod_exp: 0.55,
            v_nom: 3.62,
            dod_nom: 0.94,
            initial_soc: 1.0,
            drive_efficiency: 0.80,
        }
    }
}

/// The deepest discharge the voltage equation is evaluated at (the pole of
/// `Q/(Q − it)` is at `it = Q`): beyond it the pack is empty.
pub const MAX_DOD: f64 = 0.999;

/// Open-circuit cell voltage below which the pack counts as empty, V (the
/// usual LiPo discharge cut-off).
pub const CUTOFF_CELL_V: f64 = 3.0;

/// A validated pack with the derived constants of the voltage equation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Battery {
    /// Cells in series.
    pub cells: f64,
    /// Capacity, A·s (coulombs).
    pub capacity_c: f64,
    /// Pack resistance, Ω.
    pub r_pack: f64,
    /// State of charge at the start.
    pub initial_soc: f64,
    /// Drive efficiency for ideal actuation.
    pub drive_efficiency: f64,
    /// Tremblay–Dessaint constants per cell: E0 (V), K (V), A (V), B (1/Ah), Q (Ah).
    pub e0: f64,
    /// Polarisation constant K, V.
    pub k: f64,
    /// Exponential-zone amplitude A, V.
    pub a: f64,
    /// Exponential-zone inverse time constant B, 1/Ah.
    pub b: f64,
    /// Capacity Q, Ah.
    pub q_ah: f64,
}

impl BatteryParams {
    /// Validate and derive the model constants.
    pub fn check(&self) -> Result<Battery, ParamError> {
        check_range("cells", self.cells as f64, 1.0, 14.0, false, false)?;
        check_range("capacity_ah", self.capacity_ah, 0.01, 1000.0, false, false)?;
        check_range("r_cell", self.r_cell, 0.0, 1.0, false, false)?;
        check_range("v_full", self.v_full, 1.0, 5.0, false, false)?;
        check_range("v_exp", self.v_exp, 0.5, self.v_full, false, true)?;
        check_range("dod_exp", self.dod_exp, 0.0, 1.0, true, true)?;
        check_range("v_nom", self.v_nom, 0.5, self.v_exp, false, true)?;
        check_range("dod_nom", self.dod_nom, self.dod_exp, MAX_DOD, true, true)?;
        check_range("initial_soc", self.initial_soc, 0.0, 1.0, true, false)?;
        check_range("drive_efficiency", self.drive_efficiency, 0.05, 1.0, false, false)?;
        let q = self.capacity_ah;
        let a = self.v_full - self.v_exp;
        let b = 3.0 / (self.dod_exp * q);
        let e0 = self.v_full - a;
        let q_nom = self.dod_nom * q;
        // K > 0: V_nom < V_exp = E0 and the exponential term is positive.
        let k = (e0 + a * (-b * q_nom).exp() - self.v_nom) * (q - q_nom) / (q * q_nom);
        Ok(Battery {
            cells: self.cells as f64,
            capacity_c: q * 3600.0,
            r_pack: self.r_cell * self.cells as f64,
            initial_soc: self.initial_soc,
            drive_efficiency: self.drive_efficiency,
            e0,
            k,
            a,
            b,
            q_ah: q,
        })
    }
}

impl Battery {
    /// Open-circuit voltage of one cell after drawing `drawn_ah` (Ah) from a
    /// full cell; the equation is held at [`MAX_DOD`] beyond it and never
    /// goes below 0.
    #[inline]
    pub fn cell_ocv(&self, drawn_ah: f64) -> f64 {
        let it = drawn_ah.clamp(0.0, MAX_DOD * self.q_ah);
        (self.e0 - self.k * self.q_ah / (self.q_ah - it) * it + self.a * (-self.b * it).exp()).max(0.0)
    }

    /// Pack open-circuit voltage after drawing `charge_c` coulombs since the
    /// start of the flight (the start being at `initial_soc`), V.
    #[inline]
    pub fn ocv(&self, charge_c: f64) -> f64 {
        self.cells * self.cell_ocv(self.drawn_ah(charge_c))
    }

    /// The pack's open-circuit voltage as a straight line in the charge
    /// drawn around `charge_c`: `(E, dE/dq)` in V and V/C. Over one plant
    /// step (0.013 C at hover, 0.1 C at 100 A) the curvature term
    /// `E'' Δq²/2` is below 1e-9 V (4e-11 of the voltage), so the RK4
    /// stages use the line and the exponential is taken once a step.
    pub fn ocv_line(&self, charge_c: f64) -> (f64, f64) {
        let it = self.drawn_ah(charge_c);
        let q = self.q_ah;
        if it <= 0.0 || it >= MAX_DOD * q {
            return (self.ocv(charge_c), 0.0);
        }
        // One exponential and one division for both the value and the slope.
        let (ex, inv) = ((-self.b * it).exp(), 1.0 / (q - it));
        let cell = self.e0 - self.k * q * inv * it + self.a * ex;
        if cell <= 0.0 {
            return (0.0, 0.0);
        }
        // d/dit of −K Q it/(Q − it) + A exp(−B it), per Ah; per coulomb ÷ 3600.
        let slope = -self.k * q * q * inv * inv - self.a * self.b * ex;
        (self.cells * cell, self.cells * slope / 3600.0)
    }

    /// Charge drawn from a full pack, Ah.
    #[inline]
    pub fn drawn_ah(&self, charge_c: f64) -> f64 {
        (1.0 - self.initial_soc) * self.q_ah + charge_c / 3600.0
    }

    /// State of charge after drawing `charge_c` coulombs since the start, in [0, 1].
    #[inline]
    pub fn soc(&self, charge_c: f64) -> f64 {
        (1.0 - self.drawn_ah(charge_c) / self.q_ah).clamp(0.0, 1.0)
    }

    /// Whether the pack is empty: a cell's open-circuit voltage below
    /// [`CUTOFF_CELL_V`], or drawn to [`MAX_DOD`].
    #[inline]
    pub fn empty(&self, charge_c: f64) -> bool {
        self.drawn_ah(charge_c) >= MAX_DOD * self.q_ah || self.cell_ocv(self.drawn_ah(charge_c)) < CUTOFF_CELL_V
    }

    /// Pack current for an electrical load of `power` watts at open-circuit
    /// voltage `e`: the smaller root of `R I² − E I + P = 0`, and the
    /// current of the pack's maximum power `E/(2R)` beyond it.
    #[inline]
    pub fn current_for_power(&self, e: f64, power: f64) -> f64 {
        let p = power.max(0.0);
        if self.r_pack <= 0.0 {
            return if e > 0.0 { p / e } else { 0.0 };
        }
        let disc = e * e - 4.0 * self.r_pack * p;
        if disc <= 0.0 {
            e / (2.0 * self.r_pack)
        } else {
            2.0 * p / (e + disc.sqrt())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extraction_reproduces_its_three_points() {
        let p = BatteryParams::default();
        let b = p.check().unwrap();
        assert!((b.cell_ocv(0.0) - p.v_full).abs() < 1e-12);
        assert!((b.cell_ocv(p.dod_nom * p.capacity_ah) - p.v_nom).abs() < 1e-12);
        // The exponential zone has decayed by e^-3 at its end.
        let at_exp = b.cell_ocv(p.dod_exp * p.capacity_ah);
        assert!((at_exp - p.v_exp).abs() < 0.03, "{at_exp}");
    }

    #[test]
    fn ocv_line_is_the_tangent() {
        let b = BatteryParams::default().check().unwrap();
        for q in [10.0, 3000.0, 9000.0, 16000.0] {
            let (e, slope) = b.ocv_line(q);
            let h = 1e-3;
            let fd = (b.ocv(q + h) - b.ocv(q - h)) / (2.0 * h);
            assert!((e / b.ocv(q) - 1.0).abs() < 1e-15);
            assert!((slope / fd - 1.0).abs() < 1e-6, "{q}: {slope} against {fd}");
            // One hover step's charge (0.02 C) off the line by less than 1e-10 V.
            assert!((e + slope * 0.02 - b.ocv(q + 0.02)).abs() < 1e-10);
        }
    }

    #[test]
    fn refuses_out_of_range_values() {
        let e = BatteryParams { v_nom: 3.9, ..Default::default() }.check().unwrap_err();
        assert_eq!(e.name, "v_nom");
        let e = BatteryParams { cells: 0, ..Default::default() }.check().unwrap_err();
        assert_eq!(e.name, "cells");
    }
}
