//! Altitude references `h_d(t)` relative to the start point (`docs/metrics.md`
//! lists the paper's four).

use std::f64::consts::PI;

/// The references of the paper's table, in order (see [`Reference::paper`]).
pub const PAPER_REFERENCES: [&str; 4] = ["constant", "step", "sine", "triangle"];

/// A reference trajectory.
#[derive(Debug, Clone, PartialEq)]
pub enum Reference {
    /// `level` for t ≥ 0.
    Constant {
        /// Level, m.
        level: f64,
    },
    /// Piecewise-constant: `(time, level)` pairs, sorted by time; 0 before the first.
    Steps(Vec<(f64, f64)>),
    /// `offset + amplitude sin(2π f t)`.
    Sine {
        /// Amplitude, m.
        amplitude: f64,
        /// Frequency, Hz.
        freq: f64,
    },
    /// Zero-mean triangle wave starting at 0 and rising (the sine's phase).
    Triangle {
        /// Amplitude, m.
        amplitude: f64,
        /// Frequency, Hz.
        freq: f64,
    },
    /// Square wave `±amplitude`, starting high.
    Square {
        /// Amplitude, m.
        amplitude: f64,
        /// Frequency, Hz.
        freq: f64,
    },
    /// Linear chirp `A sin(2π (f0 t + (f1 − f0) t² / (2 T)))`.
    Chirp {
        /// Amplitude, m.
        amplitude: f64,
        /// Start frequency, Hz.
        f0: f64,
        /// End frequency, Hz.
        f1: f64,
        /// Sweep duration T, s.
        duration: f64,
    },
    /// `(t, h)` samples, linearly interpolated, held at the ends.
    Table(Vec<(f64, f64)>),
    /// A mission: segments in time order, each a straight line from the
    /// previous segment's level (0 before the first) to its own, with an
    /// optional sine on top; the last level is held after the last segment.
    Mission(Vec<MissionSegment>),
}

/// One segment of a [`Reference::Mission`] (a scenario file's
/// `[[reference.segment]]`, the sine keys optional).
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissionSegment {
    /// When it ends, s (the previous segment's end, or 0, is its start).
    pub until: f64,
    /// Level reached at `until`, m.
    pub level: f64,
    /// Amplitude of a sine added over the segment, m (default 0: none).
    #[serde(default)]
    pub sine_amplitude: f64,
    /// Its frequency, Hz (default 0); it starts at phase 0 at the segment's start.
    #[serde(default)]
    pub sine_freq: f64,
}

/// The shape of a periodic reference (a scenario file's `amplitude` and
/// `freq` of `kind = "sine"`, `"triangle"` or `"square"`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wave {
    /// Amplitude, m.
    pub amplitude: f64,
    /// Frequency, Hz.
    pub freq: f64,
}

impl Reference {
    /// The paper's four references by name.
    pub fn paper(name: &str) -> Option<Reference> {
        Some(match name {
            "constant" => Reference::Constant { level: 1.0 },
            "step" => Reference::Steps(vec![(0.0, 1.0), (5.0, 2.0)]),
            "sine" => Reference::Sine { amplitude: 2.0, freq: 0.1 },
            "triangle" => Reference::Triangle { amplitude: 2.0, freq: 0.1 },
            _ => return None,
        })
    }

    /// `h_d(t)`, m.
    pub fn value(&self, t: f64) -> f64 {
        match self {
            Reference::Constant { level } => *level,
            // Sorted by time (checked): the last step at or before t, found
            // by bisection (a table of millions of rows is looked up per
            // sample).
            Reference::Steps(s) => match s.partition_point(|(ts, _)| *ts <= t) {
                0 => 0.0,
                i => s[i - 1].1,
            },
            Reference::Sine { amplitude, freq } => amplitude * (2.0 * PI * freq * t).sin(),
            Reference::Triangle { amplitude, freq } => {
                let ph = (freq * t).rem_euclid(1.0);
                amplitude
                    * if ph < 0.25 {
                        4.0 * ph
                    } else if ph < 0.75 {
                        2.0 - 4.0 * ph
                    } else {
                        4.0 * ph - 4.0
                    }
            }
            Reference::Square { amplitude, freq } => {
                if (freq * t).rem_euclid(1.0) < 0.5 {
                    *amplitude
                } else {
                    -amplitude
                }
            }
            Reference::Chirp { amplitude, f0, f1, duration } => {
                let tt = t.min(*duration);
                let phase = f0 * tt + (f1 - f0) * tt * tt / (2.0 * duration) + (t - tt) * f1;
                amplitude * (2.0 * PI * phase).sin()
            }
            Reference::Table(s) => {
                if s.is_empty() {
                    return 0.0;
                }
                if t <= s[0].0 {
                    return s[0].1;
                }
                // The first row at or after t (sorted, checked), by bisection;
                // t > the first row's time, so it has a row before it.
                match s.partition_point(|(ts, _)| *ts < t) {
                    j if j == s.len() => s[j - 1].1,
                    j => {
                        let ((t0, h0), (t1, h1)) = (s[j - 1], s[j]);
                        if t1 > t0 {
                            h0 + (h1 - h0) * (t - t0) / (t1 - t0)
                        } else {
                            h1
                        }
                    }
                }
            }
            Reference::Mission(segs) => {
                let (mut t0, mut h0) = (0.0, 0.0);
                for g in segs {
                    if t < g.until {
                        let frac = if g.until > t0 { ((t - t0) / (g.until - t0)).max(0.0) } else { 1.0 };
                        return h0
                            + (g.level - h0) * frac
                            + g.sine_amplitude * (2.0 * PI * g.sine_freq * (t - t0).max(0.0)).sin();
                    }
                    (t0, h0) = (g.until, g.level);
                }
                h0
            }
        }
    }

    /// `ḣ_d(t)` by a central difference (0 across a step's jump is fine:
    /// the controllers treat the reference rate as a feed-forward).
    pub fn rate(&self, t: f64) -> f64 {
        match self {
            Reference::Constant { .. } | Reference::Steps(_) | Reference::Square { .. } => 0.0,
            _ => {
                let h = 1e-4;
                (self.value(t + h) - self.value((t - h).max(0.0))) / (t + h - (t - h).max(0.0))
            }
        }
    }

    /// Measurement segments `[start, end)` with their target level and
    /// amplitude (for rise and settling): one per step of a step reference;
    /// one segment from 0 for the others, with the first peak as target.
    pub fn segments(&self, duration: f64) -> Vec<Segment> {
        match self {
            Reference::Steps(s) => {
                let mut out = Vec::new();
                let mut prev = 0.0;
                for (i, &(t0, level)) in s.iter().enumerate() {
                    let end = s.get(i + 1).map_or(duration, |x| x.0).min(duration);
                    if t0 < end {
                        out.push(Segment {
                            start: t0,
                            end,
                            from: prev,
                            target: level,
                            tracking: false,
                            period_s: None,
                        });
                    }
                    prev = level;
                }
                out
            }
            Reference::Constant { level } => {
                vec![Segment { start: 0.0, end: duration, from: 0.0, target: *level, tracking: false, period_s: None }]
            }
            Reference::Sine { amplitude, freq }
            | Reference::Triangle { amplitude, freq }
            | Reference::Square { amplitude, freq } => vec![Segment {
                start: 0.0,
                end: duration,
                from: 0.0,
                target: *amplitude,
                tracking: true,
                period_s: Some(1.0 / freq),
            }],
            Reference::Chirp { amplitude, .. } => vec![Segment {
                start: 0.0,
                end: duration,
                from: 0.0,
                target: *amplitude,
                tracking: true,
                period_s: None,
            }],
            Reference::Mission(segs) => {
                let peak = segs.iter().map(|g| g.level).fold(0.0f64, |m, v| if v.abs() > m.abs() { v } else { m });
                vec![Segment { start: 0.0, end: duration, from: 0.0, target: peak, tracking: true, period_s: None }]
            }
            Reference::Table(s) => {
                let peak = s.iter().map(|x| x.1).fold(0.0f64, |m, v| if v.abs() > m.abs() { v } else { m });
                vec![Segment {
                    start: 0.0,
                    end: duration,
                    from: s.first().map_or(0.0, |x| x.1),
                    target: peak,
                    tracking: true,
                    period_s: None,
                }]
            }
        }
    }
}

/// A measurement segment of a flight.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Segment {
    /// Start time, s.
    pub start: f64,
    /// End time, s.
    pub end: f64,
    /// Reference level before the segment (the start value), m.
    pub from: f64,
    /// First target level (step height, or the first peak), m.
    pub target: f64,
    /// A moving reference (sine, triangle, square, chirp, table), measured
    /// by tracking metrics beside the paper's rise and settling; `false`
    /// for a step or a constant level.
    pub tracking: bool,
    /// The reference's period when it is periodic, s (for the phase lag in degrees).
    pub period_s: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The lookups as they were, by a scan: what the bisection must equal.
    fn scanned(r: &Reference, t: f64) -> f64 {
        match r {
            Reference::Steps(s) => s.iter().take_while(|(ts, _)| *ts <= t).last().map_or(0.0, |x| x.1),
            Reference::Table(s) => {
                if t <= s[0].0 {
                    return s[0].1;
                }
                for w in s.windows(2) {
                    let ((t0, h0), (t1, h1)) = (w[0], w[1]);
                    if t <= t1 {
                        return if t1 > t0 { h0 + (h1 - h0) * (t - t0) / (t1 - t0) } else { h1 };
                    }
                }
                s[s.len() - 1].1
            }
            _ => unreachable!(),
        }
    }

    proptest! {
        /// Sorted tables with repeated times (a jump), looked up before,
        /// inside, on and after their rows: bisection gives the scan's
        /// number, bit for bit.
        #[test]
        fn bisection_equals_the_scan(
            gaps in prop::collection::vec((0u8..3, -5.0f64..5.0), 1..40),
            probes in prop::collection::vec(-1.0f64..30.0, 1..30),
        ) {
            let mut t = 0.0;
            let rows: Vec<(f64, f64)> = gaps.iter().map(|&(g, h)| { t += g as f64 * 0.5; (t, h) }).collect();
            let mut at: Vec<f64> = probes.clone();
            at.extend(rows.iter().map(|r| r.0));
            for r in [Reference::Table(rows.clone()), Reference::Steps(rows.clone())] {
                for &x in &at {
                    prop_assert_eq!(r.value(x).to_bits(), scanned(&r, x).to_bits());
                }
            }
        }
    }

    #[test]
    fn paper_references() {
        let st = Reference::paper("step").unwrap();
        assert_eq!(st.value(0.0), 1.0);
        assert_eq!(st.value(4.99), 1.0);
        assert_eq!(st.value(5.0), 2.0);
        let tri = Reference::paper("triangle").unwrap();
        assert!((tri.value(2.5) - 2.0).abs() < 1e-12, "peak at a quarter period");
        assert!((tri.value(1.25) - 1.0).abs() < 1e-12);
        assert!((tri.value(7.5) + 2.0).abs() < 1e-12);
        assert!((tri.value(10.0)).abs() < 1e-12);
        let sine = Reference::paper("sine").unwrap();
        assert!((sine.value(2.5) - 2.0).abs() < 1e-12);
        assert!((sine.rate(0.0) - 2.0 * 2.0 * PI * 0.1).abs() < 1e-6);
        let segs = st.segments(20.0);
        assert_eq!(segs.len(), 2);
        assert_eq!((segs[1].start, segs[1].from, segs[1].target), (5.0, 1.0, 2.0));
        let table = Reference::Table(vec![(0.0, 0.0), (2.0, 4.0)]);
        assert_eq!(table.value(1.0), 2.0);
        assert_eq!(table.value(5.0), 4.0);
    }

    #[test]
    fn mission_ramps_holds_and_adds_its_sine() {
        let seg = |until, level, a, f| MissionSegment { until, level, sine_amplitude: a, sine_freq: f };
        let m = Reference::Mission(vec![seg(10.0, 3.0, 0.0, 0.0), seg(20.0, 3.0, 1.0, 0.2), seg(30.0, 0.3, 0.0, 0.0)]);
        assert_eq!(m.value(0.0), 0.0);
        assert!((m.value(5.0) - 1.5).abs() < 1e-12);
        assert!((m.rate(5.0) - 0.3).abs() < 1e-9);
        assert!((m.value(11.25) - 4.0).abs() < 1e-12, "a quarter period of 0.2 Hz into the sine");
        assert!((m.value(25.0) - 1.65).abs() < 1e-12);
        assert_eq!(m.value(99.0), 0.3);
    }
}
