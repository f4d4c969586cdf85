//! The flight metrics, one definition each, on samples `(t, reference,
//! output)` taken at the controller rate. `docs/metrics.md` states each in
//! words and says where we differ from python-control's `step_info`.
//!
//! Whole flight: RMSE of `e = h_d − h`, worst `|e|`, IAE `∫|e| dt`, ITAE
//! `∫ t|e| dt`. Per segment (one per step of a step reference; one from 0
//! for the other references, with the first peak as its target):
//!
//! - **Rise time**: the output's first crossing of 90 % of `target − from`
//!   minus its first crossing of 10 %, each interpolated linearly between
//!   samples; `None` if it never gets there. On a moving reference this is
//!   the paper's definition, kept for its Table II.
//! - **Settling time**: from the segment start, the earliest time after
//!   which `|e| ≤ band` to the end of the segment, interpolated linearly;
//!   band = 2 % of `|target − from|`. `None` ("not settled") when the
//!   response has not stayed inside the band for at least
//!   [`settle_hold`] before the segment ends, so a segment cut short is not
//!   counted as settled a moment before its cut.
//! - **Overshoot**, **undershoot**: the largest excursion past the target,
//!   and the largest move from `from` away from the target, each in % of
//!   `|target − from|` (0 if none).
//! - **Peak** and **peak time**: the output's extreme in the step's
//!   direction and its time from the segment start; the peak time is
//!   `None` when the output never passes the target (a monotone response
//!   has no peak, only a last sample).
//! - **Steady-state error**: the mean of `e` over the last [`settle_hold`]
//!   of the segment.
//! - **Tracking** (moving references): the segment's RMSE and worst `|e|`,
//!   and the **phase lag** — the delay `τ` that minimises the mean of
//!   `(h(t) − h_d(t − τ))²` over the second half of the segment (after the
//!   start transient), at sample resolution refined by a parabola, within
//!   ± half a period (± 2 s for a reference without one); in degrees
//!   `360 τ / period` for a periodic reference.

use super::fly::Flight;
use super::stepper::FlightConfig;
use crate::common::{FlightStatus, Reference, Segment};
use serde::Serialize;

/// Root mean square of `e`.
pub fn rmse(e: &[f64]) -> f64 {
    if e.is_empty() {
        return f64::NAN;
    }
    (e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64).sqrt()
}

/// RMSE of the tracking error `h_ref − h` over the samples in `[from, to)`
/// (NaN when none falls there).
pub fn window_rmse(samples: &[super::fly::Sample], from: f64, to: f64) -> f64 {
    let e: Vec<f64> = samples.iter().filter(|s| s.t >= from && s.t < to).map(|s| s.h_ref - s.h).collect();
    rmse(&e)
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

/// How long a response must have stayed inside the band before its
/// segment ends to count as settled, and the window of the steady-state
/// error: 1 s, or a quarter of a shorter segment.
pub fn settle_hold(duration: f64) -> f64 {
    (0.25 * duration).min(1.0)
}

/// Settling time from `t[0]` with band `band` on the error `e`, for a
/// segment that ends at `end`: `None` unless `|e|` stayed inside the band
/// for at least `hold` before `end`.
pub fn settling_time(t: &[f64], e: &[f64], band: f64, end: f64, hold: f64) -> Option<f64> {
    let n = e.len();
    if n == 0 || e[n - 1].abs() > band {
        return None;
    }
    let settled_at = match (0..n).rev().find(|&i| e[i].abs() > band) {
        None => t[0],
        Some(i) => {
            let (a, b) = (e[i].abs(), e[i + 1].abs());
            let f = if a != b { (a - band) / (a - b) } else { 1.0 };
            t[i] + f * (t[i + 1] - t[i])
        }
    };
    (settled_at <= end - hold).then_some(settled_at - t[0])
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

/// Undershoot: the largest move from `from` away from `target`, in % of
/// `|target − from|` (python-control's "Undershoot").
pub fn undershoot_pct(y: &[f64], from: f64, target: f64) -> f64 {
    let amp = target - from;
    if amp == 0.0 {
        return 0.0;
    }
    let worst = y.iter().map(|&v| (from - v) * amp.signum()).fold(0.0f64, f64::max);
    100.0 * worst / amp.abs()
}

/// The output's extreme in the direction of `target − from` and its time
/// from `t[0]`; `None` for an empty or level segment.
pub fn peak(t: &[f64], y: &[f64], from: f64, target: f64) -> Option<(f64, f64)> {
    let dir = (target - from).signum();
    if dir == 0.0 || y.is_empty() {
        return None;
    }
    let mut best = 0;
    for i in 1..y.len() {
        if (y[i] - y[best]) * dir > 0.0 {
            best = i;
        }
    }
    Some((y[best], t[best] - t[0]))
}

/// The delay `τ` (s, positive when `y` lags) that best aligns `y` with `r`
/// on uniformly sampled `t`: the minimum over whole-sample shifts within
/// `±max_lag` of the mean of `(y[i] − r[i − k])²` over the second half of
/// the samples, refined by a parabola through its neighbours. `None` when
/// there are too few samples.
pub fn phase_lag(t: &[f64], r: &[f64], y: &[f64], max_lag: f64) -> Option<f64> {
    let n = t.len();
    if n < 8 || r.len() != n || y.len() != n {
        return None;
    }
    let dt = (t[n - 1] - t[0]) / (n - 1) as f64;
    if dt.is_nan() || dt <= 0.0 {
        return None;
    }
    let half = n / 2;
    // Shifts may reach back into the first half, never past the start.
    let k_max = ((max_lag / dt).floor() as usize).min(half);
    if k_max == 0 {
        return None;
    }
    let cost = |k: isize| -> f64 {
        let mut s = 0.0;
        let mut m = 0usize;
        for (i, yi) in y.iter().enumerate().skip(half) {
            let j = i as isize - k;
            if j >= 0 && (j as usize) < n {
                let d = yi - r[j as usize];
                s += d * d;
                m += 1;
            }
        }
        if m == 0 {
            f64::INFINITY
        } else {
            s / m as f64
        }
    };
    let km = k_max as isize;
    let costs: Vec<f64> = (-km..=km).map(cost).collect();
    let (ib, _) = costs.iter().enumerate().fold((0, f64::INFINITY), |b, (i, &c)| if c < b.1 { (i, c) } else { b });
    let mut lag = (ib as isize - km) as f64;
    if ib > 0 && ib + 1 < costs.len() {
        let (a, b, c) = (costs[ib - 1], costs[ib], costs[ib + 1]);
        let den = a - 2.0 * b + c;
        if den > 0.0 {
            lag += 0.5 * (a - c) / den;
        }
    }
    Some(lag * dt)
}

/// Metrics of one segment.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SegmentMetrics {
    /// The segment.
    #[serde(flatten)]
    pub segment: Segment,
    /// RMSE over the segment, m.
    pub rmse_m: f64,
    /// Worst |e| over the segment, m.
    pub max_abs_error_m: f64,
    /// Rise time, s (the paper's definition on a moving reference).
    pub rise_time_s: Option<f64>,
    /// Settling time from the segment start, s; `None`: not settled.
    pub settling_time_s: Option<f64>,
    /// Overshoot, %.
    pub overshoot_pct: f64,
    /// Undershoot, %.
    pub undershoot_pct: f64,
    /// The output's extreme in the step's direction, m.
    pub peak_m: Option<f64>,
    /// Time of the peak from the segment start, s (`None` without overshoot).
    pub peak_time_s: Option<f64>,
    /// Mean error over the segment's last [`settle_hold`], m.
    pub steady_state_error_m: f64,
    /// Peak |e| after settling, m.
    pub peak_error_after_settling_m: Option<f64>,
    /// Phase lag of a moving reference, s (positive: the output lags).
    pub phase_lag_s: Option<f64>,
    /// The same in degrees of the reference's period.
    pub phase_lag_deg: Option<f64>,
}

/// Metrics of a segment from samples `(t, h_ref, h)`.
pub fn segment_metrics(t: &[f64], r: &[f64], y: &[f64], seg: &Segment, band_frac: f64) -> SegmentMetrics {
    let idx: Vec<usize> = (0..t.len()).filter(|&i| t[i] >= seg.start && t[i] < seg.end).collect();
    let ts: Vec<f64> = idx.iter().map(|&i| t[i]).collect();
    let ys: Vec<f64> = idx.iter().map(|&i| y[i]).collect();
    let rs: Vec<f64> = idx.iter().map(|&i| r[i]).collect();
    let es: Vec<f64> = idx.iter().map(|&i| r[i] - y[i]).collect();
    // Amplitudes are measured from the segment's `from` level (the previous
    // target for a step), not from wherever the output happens to be.
    let band = band_frac * (seg.target - seg.from).abs();
    let hold = settle_hold(seg.end - seg.start);
    let settle = settling_time(&ts, &es, band, seg.end, hold);
    let after = settle
        .map(|s| ts.iter().zip(&es).filter(|(tt, _)| **tt - seg.start >= s).map(|(_, e)| e.abs()).fold(0.0, f64::max));
    let tail: Vec<f64> = ts.iter().zip(&es).filter(|(tt, _)| **tt >= seg.end - hold).map(|(_, e)| *e).collect();
    let pk = peak(&ts, &ys, seg.from, seg.target);
    let lag = if seg.tracking { phase_lag(&ts, &rs, &ys, seg.period_s.map_or(2.0, |p| 0.5 * p)) } else { None };
    SegmentMetrics {
        segment: *seg,
        rmse_m: rmse(&es),
        max_abs_error_m: es.iter().fold(0.0, |m, x| m.max(x.abs())),
        rise_time_s: rise_time(&ts, &ys, seg.from, seg.target),
        settling_time_s: settle,
        overshoot_pct: overshoot_pct(&ys, seg.from, seg.target),
        undershoot_pct: undershoot_pct(&ys, seg.from, seg.target),
        peak_m: pk.map(|p| p.0),
        peak_time_s: pk.filter(|p| (p.0 - seg.target) * (seg.target - seg.from) > 0.0).map(|p| p.1),
        steady_state_error_m: if tail.is_empty() { f64::NAN } else { tail.iter().sum::<f64>() / tail.len() as f64 },
        peak_error_after_settling_m: after,
        phase_lag_s: lag,
        phase_lag_deg: lag.zip(seg.period_s).map(|(l, p)| 360.0 * l / p),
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

/// The settling band of the table (fraction of the amplitude).
pub const SETTLING_BAND: f64 = 0.02;

/// One row of `table.json`.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// Reference name.
    pub reference: String,
    /// Controller name.
    pub controller: String,
    /// `ok`, `crashed` (touched the ground) or `diverged` (non-finite state).
    pub status: FlightStatus,
    /// RMSE over the flight, m.
    pub rmse_m: f64,
    /// Rise time of the first segment that moves (a leading hold at the
    /// start level is skipped), s.
    pub rise_time_s: Option<f64>,
    /// Settling time of the same segment, s.
    pub settling_time_s: Option<f64>,
    /// Overshoot of the same segment, %.
    pub overshoot_pct: f64,
    /// ∫|e| dt, m·s.
    pub iae: f64,
    /// ∫ t|e| dt, m·s².
    pub itae: f64,
    /// Mean |Δu| per controller sample.
    pub effort: f64,
    /// Integrated shaft power of all rotors, J.
    pub energy_j: f64,
    /// Rules at the end.
    pub rules_final: usize,
    /// Most rules at any time.
    pub rules_peak: usize,
    /// Median controller compute time per step, ns: a timing of this run
    /// on this machine, so it is kept out of `table.json` (two runs give
    /// the same file) and written to `timings.json`.
    #[serde(skip)]
    pub step_ns_median: u64,
    /// Worst |e| over the flight, m.
    pub max_abs_error_m: f64,
    /// Phase lag of a moving reference (first segment), s.
    pub phase_lag_s: Option<f64>,
    /// Every segment's metrics.
    pub segments: Vec<SegmentMetrics>,
}

/// The metrics row of a finished flight.
pub fn row(reference: &str, controller: &str, r: &Reference, f: &Flight, cfg: &FlightConfig) -> Row {
    let t: Vec<f64> = f.samples.iter().map(|s| s.t).collect();
    let rr: Vec<f64> = f.samples.iter().map(|s| s.h_ref).collect();
    let y: Vec<f64> = f.samples.iter().map(|s| s.h).collect();
    let e: Vec<f64> = rr.iter().zip(&y).map(|(a, b)| a - b).collect();
    let segments: Vec<SegmentMetrics> =
        r.segments(cfg.duration).iter().map(|s| segment_metrics(&t, &rr, &y, s, SETTLING_BAND)).collect();
    // The row's step metrics are the first segment's that moves: a
    // leading hold at the start level (`steps = [[0, 0], [1, 2.5]]`) has
    // no rise to measure.
    let first = segments
        .iter()
        .find(|m| m.segment.tracking || m.segment.target != m.segment.from)
        .or(segments.first())
        .copied();
    let dt = cfg.control_dt;
    let du: Vec<f64> = f.samples.windows(2).map(|w| (w[1].u - w[0].u).abs()).collect();
    let ns: Vec<u64> = f.samples.iter().map(|s| s.step_ns).collect();
    Row {
        reference: reference.into(),
        controller: controller.into(),
        status: f.status(),
        rmse_m: rmse(&e),
        rise_time_s: first.and_then(|m| m.rise_time_s),
        settling_time_s: first.and_then(|m| m.settling_time_s),
        overshoot_pct: first.map_or(0.0, |m| m.overshoot_pct),
        iae: e.iter().map(|x| x.abs() * dt).sum(),
        itae: t.iter().zip(&e).map(|(t, x)| t * x.abs() * dt).sum(),
        effort: if du.is_empty() { 0.0 } else { du.iter().sum::<f64>() / du.len() as f64 },
        energy_j: f.samples.iter().map(|s| s.power * dt).sum(),
        rules_final: f.samples.last().map_or(0, |s| s.rules),
        rules_peak: f.samples.iter().map(|s| s.rules).max().unwrap_or(0),
        step_ns_median: median_u64(&ns),
        max_abs_error_m: e.iter().fold(0.0, |m, x| m.max(x.abs())),
        phase_lag_s: first.and_then(|m| m.phase_lag_s),
        segments,
    }
}

/// `(Σ(c − f)², Σc², samples)` over the second half of a flight, with
/// `c = u_arc + u_robust + u_fuzzy` and `f = u_fuzzy`.
pub fn share_sums(f: &Flight) -> (f64, f64, usize) {
    let n = f.samples.len();
    let (mut num, mut den) = (0.0, 0.0);
    for s in &f.samples[n / 2..] {
        let c = s.u_arc + s.u_robust + s.u_fuzzy;
        num += (c - s.u_fuzzy).powi(2);
        den += c * c;
    }
    (num, den, n - n / 2)
}

/// `1 − Σ(c − f)² / Σc²` over the second half of a flight.
pub fn fuzzy_share(f: &Flight) -> Option<f64> {
    share_of(share_sums(f))
}

/// The share from its sums `(Σ(c − f)², Σc², samples)`.
pub fn share_of((num, den, n): (f64, f64, usize)) -> Option<f64> {
    // Below 1e-6 collective RMS the correction is nothing to share.
    if den < 1e-12 * n as f64 {
        None
    } else {
        Some(1.0 - num / den)
    }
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
        let st = settling_time(&t, &e, 0.02, 20.01, 1.0).unwrap();
        assert!((st - tau * 50f64.ln()).abs() < 1e-3, "settling {st}");
        assert_eq!(overshoot_pct(&y, 0.0, 1.0), 0.0);
        assert!((rmse(&[3.0, 4.0]) - 12.5f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn a_signal_that_leaves_the_band_late_settles_late() {
        let t: Vec<f64> = (0..1001).map(|i| i as f64 * 0.01).collect();
        // In the band from 1 s, out again from 6.00 to 6.50 s.
        let e: Vec<f64> = t.iter().map(|&t| if t < 1.0 || (6.0..6.5).contains(&t) { 0.5 } else { 0.0 }).collect();
        let st = settling_time(&t, &e, 0.02, 10.01, 1.0).unwrap();
        assert!((st - 6.5).abs() < 0.011, "settling {st}");
    }

    #[test]
    fn a_signal_that_never_settles_has_none() {
        let t: Vec<f64> = (0..1001).map(|i| i as f64 * 0.01).collect();
        let e: Vec<f64> = t.iter().map(|&t| 0.1 * (3.0 * t).sin() + 0.05).collect();
        assert_eq!(settling_time(&t, &e, 0.02, 10.01, 1.0), None);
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

    fn step_segment(start: f64, end: f64) -> Segment {
        Segment { start, end, from: 0.0, target: 1.0, tracking: false, period_s: None }
    }

    #[test]
    fn a_segment_cut_just_after_entering_the_band_is_not_settled() {
        let t: Vec<f64> = (0..500).map(|i| i as f64 * 0.01).collect();
        // Enters the band for good at 4.94 s, 0.06 s before the cut at 5 s.
        let y: Vec<f64> = t.iter().map(|&t| if t < 4.94 { 0.5 } else { 1.0 }).collect();
        let m = segment_metrics(&t, &t.iter().map(|_| 1.0).collect::<Vec<_>>(), &y, &step_segment(0.0, 5.0), 0.02);
        assert_eq!(m.settling_time_s, None, "settled 0.06 s before the cut is not settled");
        // The same response entering at 3.5 s has held 1.5 s ≥ 1 s.
        let y: Vec<f64> = t.iter().map(|&t| if t < 3.5 { 0.5 } else { 1.0 }).collect();
        let m = segment_metrics(&t, &t.iter().map(|_| 1.0).collect::<Vec<_>>(), &y, &step_segment(0.0, 5.0), 0.02);
        let st = m.settling_time_s.unwrap();
        assert!((st - 3.5).abs() < 0.011, "settling {st}");
        assert_eq!(settle_hold(5.0), 1.0);
        assert_eq!(settle_hold(2.0), 0.5);
    }

    #[test]
    fn peak_time_of_a_damped_oscillation_is_pi_over_the_damped_frequency() {
        let t: Vec<f64> = (0..3001).map(|i| i as f64 * 0.001).collect();
        let (z, w) = (0.3f64, 4.0f64);
        let wd = w * (1.0 - z * z).sqrt();
        let y: Vec<f64> = t
            .iter()
            .map(|&t| 1.0 - (-z * w * t).exp() * ((wd * t).cos() + z / (1.0 - z * z).sqrt() * (wd * t).sin()))
            .collect();
        let (p, tp) = peak(&t, &y, 0.0, 1.0).unwrap();
        assert!((tp - std::f64::consts::PI / wd).abs() < 2e-3, "peak time {tp}");
        let want = 1.0 + (-z * std::f64::consts::PI / (1.0 - z * z).sqrt()).exp();
        assert!((p - want).abs() < 1e-4, "peak {p} vs {want}");
        assert_eq!(undershoot_pct(&y, 0.0, 1.0), 0.0);
    }

    #[test]
    fn undershoot_and_steady_state_error_of_a_hand_made_response() {
        // A non-minimum-phase dip to −0.1 m, then 0.95 m of a 1 m step.
        let t: Vec<f64> = (0..1000).map(|i| i as f64 * 0.01).collect();
        let y: Vec<f64> =
            t.iter().map(|&t| if t < 0.5 { -0.1 * (t * std::f64::consts::PI * 2.0).sin() } else { 0.95 }).collect();
        let r: Vec<f64> = t.iter().map(|_| 1.0).collect();
        let m = segment_metrics(&t, &r, &y, &step_segment(0.0, 10.0), 0.02);
        assert!((m.undershoot_pct - 10.0).abs() < 0.01, "undershoot {}", m.undershoot_pct);
        assert!((m.steady_state_error_m - 0.05).abs() < 1e-12, "steady-state error {}", m.steady_state_error_m);
        assert_eq!(m.settling_time_s, None, "5 cm off a 2 cm band");
        assert_eq!(m.overshoot_pct, 0.0);
        // A descending step: undershoot is a move up.
        let y: Vec<f64> = y.iter().map(|v| -v).collect();
        let seg = Segment { target: -1.0, ..step_segment(0.0, 10.0) };
        let m = segment_metrics(&t, &r.iter().map(|v| -v).collect::<Vec<_>>(), &y, &seg, 0.02);
        assert!((m.undershoot_pct - 10.0).abs() < 0.01);
        assert!((m.steady_state_error_m + 0.05).abs() < 1e-12);
    }

    #[test]
    fn phase_lag_recovers_a_known_delay_on_a_sine_and_a_triangle() {
        let t: Vec<f64> = (0..2000).map(|i| i as f64 * 0.01).collect();
        let (f, d) = (0.1, 0.373);
        let sine = |t: f64| 2.0 * (2.0 * std::f64::consts::PI * f * t).sin();
        let tri = |t: f64| {
            let ph = (f * t).rem_euclid(1.0);
            2.0 * if ph < 0.25 {
                4.0 * ph
            } else if ph < 0.75 {
                2.0 - 4.0 * ph
            } else {
                4.0 * ph - 4.0
            }
        };
        for (name, g) in [("sine", &sine as &dyn Fn(f64) -> f64), ("triangle", &tri)] {
            let r: Vec<f64> = t.iter().map(|&t| g(t)).collect();
            // Delayed and attenuated: the lag is still the delay.
            let y: Vec<f64> = t.iter().map(|&t| 0.8 * g(t - d)).collect();
            let seg = Segment { start: 0.0, end: 20.0, from: 0.0, target: 2.0, tracking: true, period_s: Some(10.0) };
            let m = segment_metrics(&t, &r, &y, &seg, 0.02);
            let lag = m.phase_lag_s.unwrap();
            assert!((lag - d).abs() < 2e-3, "{name}: lag {lag}");
            assert!((m.phase_lag_deg.unwrap() - 360.0 * d / 10.0).abs() < 0.1, "{name}");
            // A lead is a negative lag.
            let y: Vec<f64> = t.iter().map(|&t| g(t + d)).collect();
            let lead = phase_lag(&t, &r, &y, 5.0).unwrap();
            assert!((lead + d).abs() < 2e-3, "{name}: lead {lead}");
        }
        let seg = step_segment(0.0, 20.0);
        let r: Vec<f64> = t.iter().map(|_| 1.0).collect();
        assert_eq!(segment_metrics(&t, &r, &r, &seg, 0.02).phase_lag_s, None, "steps have no phase lag");
    }
}
