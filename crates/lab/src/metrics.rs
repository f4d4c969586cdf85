//! The metrics of EXPERIMENTS.md, one definition each, on samples
//! `(t, reference, output)` taken at the controller rate.
//!
//! - RMSE: root mean square of `e = h_d − h` over all samples.
//! - Rise time: time of the output's first crossing of 90 % of the first
//!   target (measured from the segment's start value) minus that of 10 %,
//!   each crossing interpolated linearly between samples; `None` if never.
//! - Settling time: the earliest time after which `|e| ≤ band` for the rest
//!   of the segment, from the segment start, interpolated linearly; band =
//!   2 % (a parameter) of the segment's amplitude; `None` if `|e| > band` at
//!   the segment's last sample.
//! - Overshoot: largest excursion of the output past the target, in % of
//!   the amplitude (0 if none). IAE = ∫|e| dt, ITAE = ∫ t|e| dt.

use crate::reference::Segment;

/// Root mean square of `e`.
pub fn rmse(e: &[f64]) -> f64 {
    if e.is_empty() {
        return f64::NAN;
    }
    (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt()
}

/// First time `y` crosses `level` going from `y[0]`'s side, interpolated.
fn first_crossing(t: &[f64], y: &[f64], level: f64, rising: bool) -> Option<f64> {
    let reached = |v: f64| if rising { v >= level } else { v <= level };
    if reached(*y.first()?) {
        return Some(t[0]);
    }
    for i in 1..y.len() {
        if reached(y[i]) {
            let (y0, y1) = (y[i - 1], y[i]);
            let f = if y1 != y0 { (level - y0) / (y1 - y0) } else { 1.0 };
            return Some(t[i - 1] + f * (t[i] - t[i - 1]));
        }
    }
    None
}

/// Rise time (10 % → 90 % of `target − from`) of output `y` at times `t`.
pub fn rise_time(t: &[f64], y: &[f64], from: f64, target: f64) -> Option<f64> {
    let amp = target - from;
    if amp == 0.0 || t.len() < 2 {
        return None;
    }
    let rising = amp > 0.0;
    let t10 = first_crossing(t, y, from + 0.1 * amp, rising)?;
    let t90 = first_crossing(t, y, from + 0.9 * amp, rising)?;
    Some(t90 - t10)
}

/// Settling time from `t[0]` with band `band` on the error `e`.
pub fn settling_time(t: &[f64], e: &[f64], band: f64) -> Option<f64> {
    let n = e.len();
    if n == 0 || e[n - 1].abs() > band {
        return None;
    }
    match (0..n).rev().find(|&i| e[i].abs() > band) {
        None => Some(0.0),
        Some(i) => {
            let (a, b) = (e[i].abs(), e[i + 1].abs());
            let f = if a != b { (a - band) / (a - b) } else { 1.0 };
            Some(t[i] + f * (t[i + 1] - t[i]) - t[0])
        }
    }
}

/// Overshoot past `target` in % of `|target − from|`.
pub fn overshoot_pct(y: &[f64], from: f64, target: f64) -> f64 {
    let amp = target - from;
    if amp == 0.0 {
        return 0.0;
    }
    let worst = y.iter().map(|&v| (v - target) * amp.signum()).fold(0.0f64, f64::max);
    100.0 * worst / amp.abs()
}

/// Metrics of one segment.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SegmentMetrics {
    /// The segment.
    #[serde(flatten)]
    pub segment: Segment,
    /// RMSE over the segment, m.
    pub rmse_m: f64,
    /// Rise time, s.
    pub rise_time_s: Option<f64>,
    /// Settling time from the segment start, s.
    pub settling_time_s: Option<f64>,
    /// Overshoot, %.
    pub overshoot_pct: f64,
    /// Peak |e| after settling, m.
    pub peak_error_after_settling_m: Option<f64>,
}

/// Metrics of a segment from samples `(t, h_ref, h)`.
pub fn segment_metrics(t: &[f64], r: &[f64], y: &[f64], seg: &Segment, band_frac: f64) -> SegmentMetrics {
    let idx: Vec<usize> = (0..t.len()).filter(|&i| t[i] >= seg.start && t[i] < seg.end).collect();
    let ts: Vec<f64> = idx.iter().map(|&i| t[i]).collect();
    let ys: Vec<f64> = idx.iter().map(|&i| y[i]).collect();
    let es: Vec<f64> = idx.iter().map(|&i| r[i] - y[i]).collect();
    // The output's start value is the segment's `from` level for steps
    // (the previous target), as EXPERIMENTS.md measures from the start value.
    let band = band_frac * (seg.target - seg.from).abs();
    let settle = settling_time(&ts, &es, band);
    let after = settle
        .map(|s| ts.iter().zip(&es).filter(|(tt, _)| **tt - seg.start >= s).map(|(_, e)| e.abs()).fold(0.0, f64::max));
    SegmentMetrics {
        segment: *seg,
        rmse_m: rmse(&es),
        rise_time_s: rise_time(&ts, &ys, seg.from, seg.target),
        settling_time_s: settle,
        overshoot_pct: overshoot_pct(&ys, seg.from, seg.target),
        peak_error_after_settling_m: after,
    }
}

/// The median of a set of durations, ns.
pub fn median_u64(v: &[u64]) -> u64 {
    if v.is_empty() {
        return 0;
    }
    let mut s = v.to_vec();
    s.sort_unstable();
    s[s.len() / 2]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn first_order(tau: f64) -> (Vec<f64>, Vec<f64>) {
        let t: Vec<f64> = (0..2001).map(|i| i as f64 * 0.01).collect();
        let y = t.iter().map(|&t| 1.0 - (-t / tau).exp()).collect();
        (t, y)
    }

    #[test]
    fn first_order_step_has_known_rise_and_settling() {
        let tau = 1.0;
        let (t, y) = first_order(tau);
        // 10 %→90 %: τ ln 9 = 2.1972; 2 % band: τ ln 50 = 3.9120.
        let rise = rise_time(&t, &y, 0.0, 1.0).unwrap();
        assert!((rise - tau * 9f64.ln()).abs() < 1e-4, "rise {rise}");
        let e: Vec<f64> = y.iter().map(|v| 1.0 - v).collect();
        let st = settling_time(&t, &e, 0.02).unwrap();
        assert!((st - tau * 50f64.ln()).abs() < 1e-3, "settling {st}");
        assert_eq!(overshoot_pct(&y, 0.0, 1.0), 0.0);
        assert!((rmse(&[3.0, 4.0]) - 12.5f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn a_signal_that_leaves_the_band_late_settles_late() {
        let t: Vec<f64> = (0..1001).map(|i| i as f64 * 0.01).collect();
        // In the band from 1 s, out again from 6.00 to 6.50 s.
        let e: Vec<f64> = t.iter().map(|&t| if t < 1.0 || (6.0..6.5).contains(&t) { 0.5 } else { 0.0 }).collect();
        let st = settling_time(&t, &e, 0.02).unwrap();
        assert!((st - 6.5).abs() < 0.011, "settling {st}");
    }

    #[test]
    fn a_signal_that_never_settles_has_none() {
        let t: Vec<f64> = (0..1001).map(|i| i as f64 * 0.01).collect();
        let e: Vec<f64> = t.iter().map(|&t| 0.1 * (3.0 * t).sin() + 0.05).collect();
        assert_eq!(settling_time(&t, &e, 0.02), None);
        let y: Vec<f64> = t.iter().map(|&t| 0.5 * t / 10.0).collect();
        assert_eq!(rise_time(&t, &y, 0.0, 1.0), None, "never reaches 90 %");
    }

    #[test]
    fn overshoot_of_a_damped_oscillation() {
        let t: Vec<f64> = (0..3001).map(|i| i as f64 * 0.01).collect();
        let (z, w) = (0.2f64, 2.0f64);
        let wd = w * (1.0 - z * z).sqrt();
        let y: Vec<f64> = t
            .iter()
            .map(|&t| 1.0 - (-z * w * t).exp() * ((wd * t).cos() + z / (1.0 - z * z).sqrt() * (wd * t).sin()))
            .collect();
        let os = overshoot_pct(&y, 0.0, 1.0);
        let want = 100.0 * (-z * std::f64::consts::PI / (1.0 - z * z).sqrt()).exp();
        assert!((os - want).abs() < 0.1, "overshoot {os} vs {want}");
    }
}
