//! Altitude, vertical-speed and vertical-acceleration sensors: bias, white
//! noise, quantisation, latency and dropouts (a dropped sample is NaN).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::collections::VecDeque;

/// One channel's imperfections (the `[sensors.altitude]`,
/// `[sensors.climb_rate]` and `[sensors.accelerometer]` tables of a
/// scenario file).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ChannelModel {
    /// Whether the channel exists (a missing vertical-speed sensor reads NaN).
    pub enabled: bool,
    /// Constant bias.
    pub bias: f64,
    /// White-noise standard deviation.
    pub noise: f64,
    /// Quantisation step (0: none).
    pub quantum: f64,
    /// Latency in controller samples.
    pub latency: usize,
    /// Probability that a sample is dropped (NaN).
    pub dropout: f64,
}

impl Default for ChannelModel {
    fn default() -> Self {
        Self { enabled: true, bias: 0.0, noise: 0.0, quantum: 0.0, latency: 0, dropout: 0.0 }
    }
}

impl ChannelModel {
    /// A channel that is not there (reads NaN).
    pub fn absent() -> Self {
        Self { enabled: false, ..Self::default() }
    }
}

#[derive(Debug, Clone)]
struct Channel {
    model: ChannelModel,
    buf: VecDeque<f64>,
}

impl Channel {
    fn new(model: ChannelModel) -> Self {
        Self { model, buf: VecDeque::with_capacity(model.latency + 1) }
    }

    fn read(&mut self, truth: f64, rng: &mut ChaCha8Rng) -> f64 {
        let m = self.model;
        if !m.enabled {
            return f64::NAN;
        }
        let noise = if m.noise > 0.0 { Normal::new(0.0, m.noise).map(|d| d.sample(rng)).unwrap_or(0.0) } else { 0.0 };
        let mut v = truth + m.bias + noise;
        if m.quantum > 0.0 {
            v = (v / m.quantum).round() * m.quantum;
        }
        if self.buf.is_empty() {
            self.buf.extend(std::iter::repeat_n(v, m.latency));
        }
        self.buf.push_back(v);
        let out = self.buf.pop_front().unwrap_or(v);
        let dropped = m.dropout > 0.0 && rng.gen::<f64>() < m.dropout;
        if dropped {
            f64::NAN
        } else {
            out
        }
    }
}

/// Altitude, vertical-speed and (when fitted) vertical-acceleration
/// sensors sampled at the controller rate.
#[derive(Debug, Clone)]
pub struct Sensors {
    altitude: Channel,
    climb_rate: Channel,
    accelerometer: Channel,
    rng: ChaCha8Rng,
}

impl Sensors {
    /// Sensors with their own random stream, no accelerometer.
    pub fn new(altitude: ChannelModel, climb_rate: ChannelModel, seed: u64) -> Self {
        Self {
            altitude: Channel::new(altitude),
            climb_rate: Channel::new(climb_rate),
            accelerometer: Channel::new(ChannelModel::absent()),
            rng: ChaCha8Rng::seed_from_u64(seed),
        }
    }

    /// The same with a vertical accelerometer `model`. Its noise is drawn
    /// after the other two channels' from the same stream, so a disabled
    /// accelerometer leaves their readings as [`new`](Self::new) has them.
    pub fn with_accelerometer(mut self, model: ChannelModel) -> Self {
        self.accelerometer = Channel::new(model);
        self
    }

    /// Read the accelerometer for the true vertical acceleration `acc`
    /// (m/s², up positive, gravity removed); NaN without one. Read it
    /// after [`read`](Self::read) each sample.
    pub fn read_accelerometer(&mut self, acc: f64) -> f64 {
        self.accelerometer.read(acc, &mut self.rng)
    }

    /// Ideal sensors.
    pub fn ideal() -> Self {
        Self::new(ChannelModel::default(), ChannelModel::default(), 0)
    }

    /// Read both channels for true altitude `h` and vertical speed `h_dot`.
    pub fn read(&mut self, h: f64, h_dot: f64) -> (f64, f64) {
        let a = self.altitude.read(h, &mut self.rng);
        let r = self.climb_rate.read(h_dot, &mut self.rng);
        (a, r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latency_quantisation_bias_and_dropouts() {
        let alt = ChannelModel { bias: 0.1, quantum: 0.05, latency: 2, ..Default::default() };
        let mut s = Sensors::new(alt, ChannelModel::absent(), 1);
        let out: Vec<f64> = [1.0, 2.0, 3.0, 4.0].iter().map(|&h| s.read(h, 0.0).0).collect();
        assert!((out[0] - 1.1).abs() < 1e-12 && (out[1] - 1.1).abs() < 1e-12, "two samples late");
        assert!((out[2] - 1.1).abs() < 1e-12 && (out[3] - 2.1).abs() < 1e-12);
        assert!(s.read(1.0, 1.0).1.is_nan(), "no speed sensor reads NaN");
        let drop = ChannelModel { dropout: 0.3, ..Default::default() };
        let mut s = Sensors::new(drop, ChannelModel::default(), 9);
        let n = (0..10_000).filter(|_| s.read(1.0, 0.0).0.is_nan()).count();
        assert!((2700..3300).contains(&n), "{n} dropped of 10 000");
    }

    #[test]
    fn an_absent_accelerometer_leaves_the_other_channels_as_they_were() {
        let noisy = ChannelModel { noise: 0.1, ..Default::default() };
        let mut a = Sensors::new(noisy, noisy, 3);
        let mut b = Sensors::new(noisy, noisy, 3).with_accelerometer(ChannelModel::absent());
        for k in 0..100 {
            let x = k as f64;
            assert_eq!(a.read(x, x).0.to_bits(), b.read(x, x).0.to_bits());
            assert!(b.read_accelerometer(x).is_nan());
        }
        let acc = ChannelModel { bias: 0.2, noise: 0.05, ..Default::default() };
        let mut c = Sensors::new(noisy, noisy, 3).with_accelerometer(acc);
        let mean = (0..20_000).map(|_| c.read_accelerometer(1.0)).sum::<f64>() / 20_000.0;
        assert!((mean - 1.2).abs() < 0.003, "mean {mean}");
    }
}
