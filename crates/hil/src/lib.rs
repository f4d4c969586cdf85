//! # hexafly-hil
//!
//! The hardware-in-the-loop link between hexafly's plant (on the host) and
//! a controller firmware (on a microcontroller, here an emulated
//! Cortex-M4F): one framed, checksummed protocol, `no_std`, used by both
//! ends. The repository's `docs/embedded.md` describes it.
//!
//! A frame is
//!
//! ```text
//! 0xA5 0x5A | kind u8 | seq u16 LE | len u8 | payload (len bytes) | CRC-16 LE
//! ```
//!
//! with the CRC-16/CCITT-FALSE (polynomial 0x1021, initial value 0xFFFF)
//! over kind, seq, len and the payload. Numbers in payloads are
//! little-endian; floats are IEEE 754. The host speaks first; the firmware
//! answers every frame it receives whole with exactly one frame, in order.
//!
//! ```
//! use hexafly_hil::{encode, Decoder, Event, Sample, MAX_FRAME};
//!
//! let s = Sample { h_ref: 1.0, h_ref_dot: 0.0, h: 0.25, h_dot: 0.5, voltage: f64::NAN };
//! let mut buf = [0u8; MAX_FRAME];
//! let n = encode(Sample::KIND, 7, &s.to_payload(), &mut buf).unwrap();
//! let mut d = Decoder::new();
//! let ev = buf[..n].iter().find_map(|&b| d.push(b)).unwrap();
//! match ev {
//!     Event::Frame(f) => assert_eq!(Sample::from_payload(f.payload()).unwrap().h, 0.25),
//!     _ => unreachable!(),
//! }
//! ```

#![no_std]
#![warn(missing_docs)]

#[cfg(feature = "std")]
extern crate std;

#[cfg(feature = "std")]
pub mod host;

/// The two bytes that open a frame.
pub const SYNC: [u8; 2] = [0xA5, 0x5A];
/// The largest payload a frame carries.
pub const MAX_PAYLOAD: usize = 96;
/// Sync, kind, seq, len.
pub const HEADER: usize = 6;
/// The largest frame on the wire.
pub const MAX_FRAME: usize = HEADER + MAX_PAYLOAD + 2;

const CRC: crc::Crc<u16> = crc::Crc::<u16>::new(&crc::CRC_16_IBM_3740);

/// The CRC-16/CCITT-FALSE of `data` (check value 0x29B1 for `"123456789"`).
pub fn crc16(data: &[u8]) -> u16 {
    CRC.checksum(data)
}

/// Write one frame into `out`; returns its length, or `None` when the
/// payload is longer than [`MAX_PAYLOAD`].
pub fn encode(kind: u8, seq: u16, payload: &[u8], out: &mut [u8; MAX_FRAME]) -> Option<usize> {
    if payload.len() > MAX_PAYLOAD {
        return None;
    }
    out[..2].copy_from_slice(&SYNC);
    out[2] = kind;
    out[3..5].copy_from_slice(&seq.to_le_bytes());
    out[5] = payload.len() as u8;
    out[HEADER..HEADER + payload.len()].copy_from_slice(payload);
    let end = HEADER + payload.len();
    let crc = crc16(&out[2..end]);
    out[end..end + 2].copy_from_slice(&crc.to_le_bytes());
    Some(end + 2)
}

/// A whole frame whose checksum matched.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Frame {
    /// What the payload holds (one of the messages' `KIND`).
    pub kind: u8,
    /// The sender's sequence number.
    pub seq: u16,
    len: u8,
    buf: [u8; MAX_PAYLOAD],
}

impl Frame {
    /// The payload.
    pub fn payload(&self) -> &[u8] {
        &self.buf[..self.len as usize]
    }
}

/// What the decoder made of the bytes so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Event {
    /// A frame arrived whole and its checksum matched.
    Frame(Frame),
    /// A frame arrived whole but its checksum did not match: kind and seq
    /// as received (they may be the corrupted bytes).
    BadChecksum {
        /// The kind byte as received.
        kind: u8,
        /// The sequence number as received.
        seq: u16,
    },
    /// A header announced a payload longer than [`MAX_PAYLOAD`]; the
    /// decoder looks for the next sync.
    BadLength,
}

/// A byte-at-a-time frame decoder: it finds the sync, reads the header,
/// the payload and the checksum, and starts over after every frame or
/// error, so one corrupted frame costs at most that frame.
#[derive(Debug, Clone)]
pub struct Decoder {
    buf: [u8; MAX_FRAME],
    n: usize,
}

impl Default for Decoder {
    fn default() -> Self {
        Self::new()
    }
}

impl Decoder {
    /// An empty decoder, looking for a sync.
    pub const fn new() -> Self {
        Self { buf: [0; MAX_FRAME], n: 0 }
    }

    /// Whether part of a frame has been read.
    pub fn in_frame(&self) -> bool {
        self.n > 0
    }

    /// Feed one byte; returns an event when a frame (or an error) ends.
    pub fn push(&mut self, b: u8) -> Option<Event> {
        match self.n {
            0 => {
                if b == SYNC[0] {
                    self.buf[0] = b;
                    self.n = 1;
                }
                return None;
            }
            1 => {
                if b == SYNC[1] {
                    self.buf[1] = b;
                    self.n = 2;
                } else if b != SYNC[0] {
                    self.n = 0;
                }
                return None;
            }
            _ => {}
        }
        self.buf[self.n] = b;
        self.n += 1;
        if self.n == HEADER && self.buf[5] as usize > MAX_PAYLOAD {
            self.n = 0;
            return Some(Event::BadLength);
        }
        if self.n < HEADER {
            return None;
        }
        let len = self.buf[5] as usize;
        let end = HEADER + len;
        if self.n < end + 2 {
            return None;
        }
        self.n = 0;
        let kind = self.buf[2];
        let seq = u16::from_le_bytes([self.buf[3], self.buf[4]]);
        let got = u16::from_le_bytes([self.buf[end], self.buf[end + 1]]);
        if crc16(&self.buf[2..end]) != got {
            return Some(Event::BadChecksum { kind, seq });
        }
        let mut frame = Frame { kind, seq, len: len as u8, buf: [0; MAX_PAYLOAD] };
        frame.buf[..len].copy_from_slice(&self.buf[HEADER..end]);
        Some(Event::Frame(frame))
    }
}

/// A payload too short for its message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ShortPayload {
    /// The message's kind.
    pub kind: u8,
    /// Bytes it needs.
    pub need: usize,
    /// Bytes it got.
    pub got: usize,
}

struct Reader<'a> {
    b: &'a [u8],
    i: usize,
}

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let mut a = [0u8; N];
        a.copy_from_slice(&self.b[self.i..self.i + N]);
        self.i += N;
        a
    }
    fn f64(&mut self) -> f64 {
        f64::from_le_bytes(self.take())
    }
    fn f32(&mut self) -> f32 {
        f32::from_le_bytes(self.take())
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    fn u16(&mut self) -> u16 {
        u16::from_le_bytes(self.take())
    }
    fn u8(&mut self) -> u8 {
        self.take::<1>()[0]
    }
}

struct Writer<const N: usize> {
    b: [u8; N],
    i: usize,
}

impl<const N: usize> Writer<N> {
    fn new() -> Self {
        Self { b: [0; N], i: 0 }
    }
    fn put(&mut self, s: &[u8]) -> &mut Self {
        self.b[self.i..self.i + s.len()].copy_from_slice(s);
        self.i += s.len();
        self
    }
    fn done(self) -> [u8; N] {
        debug_assert_eq!(self.i, N);
        self.b
    }
}

fn check(kind: u8, need: usize, p: &[u8]) -> Result<Reader<'_>, ShortPayload> {
    if p.len() < need {
        return Err(ShortPayload { kind, need, got: p.len() });
    }
    Ok(Reader { b: p, i: 0 })
}

/// Which controller the firmware builds (its defaults, the same as the
/// host's `GControllerParams::default()`, `PidGains::TUNED`,
/// `Px4Params::default()`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum ControllerId {
    /// The G-controller in `f32` on the FPU.
    GControllerF32 = 0,
    /// The tuned PID (`f32` on the FPU).
    PidTuned = 1,
    /// The PX4 cascade with its hover-thrust estimator (`f32` on the FPU).
    Px4 = 2,
    /// The G-controller in `f64` (software double precision), for the cost
    /// comparison.
    GControllerF64 = 3,
    /// The PID matched to the paper's (`f32` on the FPU).
    PidPaper = 4,
}

impl ControllerId {
    /// From the wire byte.
    pub fn from_u8(b: u8) -> Option<Self> {
        Some(match b {
            0 => Self::GControllerF32,
            1 => Self::PidTuned,
            2 => Self::Px4,
            3 => Self::GControllerF64,
            4 => Self::PidPaper,
            _ => return None,
        })
    }
}

/// Host → firmware: build a controller; the firmware answers [`Ready`] or
/// [`Refused`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hello {
    /// [`ControllerId`] as a byte.
    pub controller: u8,
    /// The hover feed-forward.
    pub u_ff: f64,
    /// The control period, s.
    pub dt: f64,
}

impl Hello {
    /// The frame kind.
    pub const KIND: u8 = 0x01;
    const LEN: usize = 17;
    /// The payload.
    pub fn to_payload(&self) -> [u8; Self::LEN] {
        let mut w = Writer::<{ Self::LEN }>::new();
        w.put(&[self.controller]).put(&self.u_ff.to_le_bytes()).put(&self.dt.to_le_bytes());
        w.done()
    }
    /// From a payload.
    pub fn from_payload(p: &[u8]) -> Result<Self, ShortPayload> {
        let mut r = check(Self::KIND, Self::LEN, p)?;
        Ok(Self { controller: r.u8(), u_ff: r.f64(), dt: r.f64() })
    }
}

/// Host → firmware: one control sample (the controller's inputs); the
/// firmware answers [`Command`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Reference altitude, m.
    pub h_ref: f64,
    /// Reference rate, m/s.
    pub h_ref_dot: f64,
    /// Measured altitude, m (NaN when missing).
    pub h: f64,
    /// Measured climb rate, m/s (NaN without the sensor).
    pub h_dot: f64,
    /// Pack voltage, V (NaN without a pack).
    pub voltage: f64,
}

impl Sample {
    /// The frame kind.
    pub const KIND: u8 = 0x02;
    const LEN: usize = 40;
    /// The payload.
    pub fn to_payload(&self) -> [u8; Self::LEN] {
        let mut w = Writer::<{ Self::LEN }>::new();
        for v in [self.h_ref, self.h_ref_dot, self.h, self.h_dot, self.voltage] {
            w.put(&v.to_le_bytes());
        }
        w.done()
    }
    /// From a payload.
    pub fn from_payload(p: &[u8]) -> Result<Self, ShortPayload> {
        let mut r = check(Self::KIND, Self::LEN, p)?;
        Ok(Self { h_ref: r.f64(), h_ref_dot: r.f64(), h: r.f64(), h_dot: r.f64(), voltage: r.f64() })
    }
}

/// [`Command::flags`]: the sample arrived corrupted; the command is the
/// last one, held.
pub const FLAG_HELD_BAD_FRAME: u8 = 1;
/// [`Command::flags`]: the controller held its last command (a missing
/// measurement).
pub const FLAG_CONTROLLER_HELD: u8 = 2;
/// [`Command::flags`]: the controller is in its fail-safe descent.
pub const FLAG_FAILSAFE: u8 = 4;

/// Firmware → host: the collective and the controller's telemetry for one
/// sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    /// Collective in [0, 1].
    pub u: f64,
    /// Feed-forward part.
    pub u_ff: f64,
    /// Conventional feedback part.
    pub u_feedback: f64,
    /// Robust term.
    pub u_robust: f64,
    /// Rule base's signed part.
    pub u_fuzzy: f64,
    /// Sliding variable.
    pub sigma: f64,
    /// α1..α3 (f32 on the wire: the G-controller's own precision).
    pub alpha: [f32; 3],
    /// Rules in the rule base.
    pub rules: u16,
    /// `FLAG_*` bits.
    pub flags: u8,
    /// Sample frames the firmware found missing so far (gaps in seq).
    pub lost: u16,
    /// Frames the firmware received corrupted so far.
    pub bad: u16,
    /// The step's cost in SysTick ticks (see `docs/embedded.md`).
    pub ticks: u32,
}

impl Command {
    /// The frame kind.
    pub const KIND: u8 = 0x82;
    const LEN: usize = 6 * 8 + 3 * 4 + 2 + 1 + 2 + 2 + 4;
    /// The payload.
    pub fn to_payload(&self) -> [u8; Self::LEN] {
        let mut w = Writer::<{ Self::LEN }>::new();
        for v in [self.u, self.u_ff, self.u_feedback, self.u_robust, self.u_fuzzy, self.sigma] {
            w.put(&v.to_le_bytes());
        }
        for a in self.alpha {
            w.put(&a.to_le_bytes());
        }
        w.put(&self.rules.to_le_bytes())
            .put(&[self.flags])
            .put(&self.lost.to_le_bytes())
            .put(&self.bad.to_le_bytes())
            .put(&self.ticks.to_le_bytes());
        w.done()
    }
    /// From a payload.
    pub fn from_payload(p: &[u8]) -> Result<Self, ShortPayload> {
        let mut r = check(Self::KIND, Self::LEN, p)?;
        Ok(Self {
            u: r.f64(),
            u_ff: r.f64(),
            u_feedback: r.f64(),
            u_robust: r.f64(),
            u_fuzzy: r.f64(),
            sigma: r.f64(),
            alpha: [r.f32(), r.f32(), r.f32()],
            rules: r.u16(),
            flags: r.u8(),
            lost: r.u16(),
            bad: r.u16(),
            ticks: r.u32(),
        })
    }
}

/// Firmware → host: the controller is built (answer to [`Hello`]), with
/// the image's calibration of its cost counter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Ready {
    /// Instructions of the calibration loop (two per iteration).
    pub calib_instructions: u32,
    /// SysTick ticks it took.
    pub calib_ticks: u32,
    /// Heap in use after the controller was built, bytes.
    pub heap_used: u32,
    /// Heap size, bytes.
    pub heap_size: u32,
}

impl Ready {
    /// The frame kind.
    pub const KIND: u8 = 0x81;
    const LEN: usize = 16;
    /// The payload.
    pub fn to_payload(&self) -> [u8; Self::LEN] {
        let mut w = Writer::<{ Self::LEN }>::new();
        for v in [self.calib_instructions, self.calib_ticks, self.heap_used, self.heap_size] {
            w.put(&v.to_le_bytes());
        }
        w.done()
    }
    /// From a payload.
    pub fn from_payload(p: &[u8]) -> Result<Self, ShortPayload> {
        let mut r = check(Self::KIND, Self::LEN, p)?;
        Ok(Self { calib_instructions: r.u32(), calib_ticks: r.u32(), heap_used: r.u32(), heap_size: r.u32() })
    }
}

/// Host → firmware: time `steps` steps of a controller with `rules`
/// rules (the G-controller; 0 for the baselines) on the benchmark flight,
/// on the target alone; the firmware answers [`BenchReport`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Bench {
    /// [`ControllerId`] as a byte.
    pub controller: u8,
    /// Rules placed in the rule base before timing (G-controller).
    pub rules: u8,
    /// Steps to time.
    pub steps: u16,
}

impl Bench {
    /// The frame kind.
    pub const KIND: u8 = 0x03;
    const LEN: usize = 4;
    /// The payload.
    pub fn to_payload(&self) -> [u8; Self::LEN] {
        let mut w = Writer::<{ Self::LEN }>::new();
        w.put(&[self.controller, self.rules]).put(&self.steps.to_le_bytes());
        w.done()
    }
    /// From a payload.
    pub fn from_payload(p: &[u8]) -> Result<Self, ShortPayload> {
        let mut r = check(Self::KIND, Self::LEN, p)?;
        Ok(Self { controller: r.u8(), rules: r.u8(), steps: r.u16() })
    }
}

/// Firmware → host: what a [`Bench`] measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BenchReport {
    /// Rules in the rule base at the end.
    pub rules: u16,
    /// Fewest ticks of a step.
    pub min_ticks: u32,
    /// Median ticks.
    pub median_ticks: u32,
    /// Most ticks.
    pub max_ticks: u32,
    /// Mean ticks, to the nearest.
    pub mean_ticks: u32,
    /// Bytes of stack below the caller's frame that the steps touched.
    pub stack_bytes: u32,
    /// Heap in use with the controller built, bytes.
    pub heap_used: u32,
}

impl BenchReport {
    /// The frame kind.
    pub const KIND: u8 = 0x83;
    const LEN: usize = 26;
    /// The payload.
    pub fn to_payload(&self) -> [u8; Self::LEN] {
        let mut w = Writer::<{ Self::LEN }>::new();
        w.put(&self.rules.to_le_bytes());
        for v in [self.min_ticks, self.median_ticks, self.max_ticks, self.mean_ticks, self.stack_bytes, self.heap_used]
        {
            w.put(&v.to_le_bytes());
        }
        w.done()
    }
    /// From a payload.
    pub fn from_payload(p: &[u8]) -> Result<Self, ShortPayload> {
        let mut r = check(Self::KIND, Self::LEN, p)?;
        Ok(Self {
            rules: r.u16(),
            min_ticks: r.u32(),
            median_ticks: r.u32(),
            max_ticks: r.u32(),
            mean_ticks: r.u32(),
            stack_bytes: r.u32(),
            heap_used: r.u32(),
        })
    }
}

/// Firmware → host: a request it could not carry out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Refused {
    /// Why (`REFUSED_*`).
    pub code: u8,
}

/// [`Refused::code`]: an unknown frame kind.
pub const REFUSED_KIND: u8 = 1;
/// [`Refused::code`]: a payload too short for its kind.
pub const REFUSED_SHORT: u8 = 2;
/// [`Refused::code`]: a sample before any controller was built.
pub const REFUSED_NO_CONTROLLER: u8 = 3;
/// [`Refused::code`]: an unknown controller or a parameter it refused.
pub const REFUSED_CONTROLLER: u8 = 4;
/// [`Refused::code`]: the heap is too small for the controller.
pub const REFUSED_MEMORY: u8 = 5;

impl Refused {
    /// The frame kind.
    pub const KIND: u8 = 0x8F;
    /// The payload.
    pub fn to_payload(&self) -> [u8; 1] {
        [self.code]
    }
    /// From a payload.
    pub fn from_payload(p: &[u8]) -> Result<Self, ShortPayload> {
        let mut r = check(Self::KIND, 1, p)?;
        Ok(Self { code: r.u8() })
    }
    /// In words.
    pub fn reason(&self) -> &'static str {
        match self.code {
            REFUSED_KIND => "an unknown frame kind",
            REFUSED_SHORT => "a payload too short for its kind",
            REFUSED_NO_CONTROLLER => "a sample before any controller was built",
            REFUSED_CONTROLLER => "an unknown controller or one its parameters refuse",
            REFUSED_MEMORY => "the heap is too small for the controller",
            _ => "an unknown refusal code",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc_is_ccitt_false() {
        // The catalogue's check value for CRC-16/CCITT-FALSE (IBM-3740).
        assert_eq!(crc16(b"123456789"), 0x29B1);
    }

    fn decode_all(bytes: &[u8]) -> std::vec::Vec<Event> {
        let mut d = Decoder::new();
        bytes.iter().filter_map(|&b| d.push(b)).collect()
    }

    #[test]
    fn a_flipped_bit_anywhere_after_the_sync_is_caught() {
        let c = Command { u: 0.5, rules: 16, ticks: 4321, ..Default::default() };
        let mut buf = [0u8; MAX_FRAME];
        let n = encode(Command::KIND, 9, &c.to_payload(), &mut buf).unwrap();
        for i in 2..n {
            for bit in 0..8 {
                let mut b = buf;
                b[i] ^= 1 << bit;
                let evs = decode_all(&b[..n]);
                assert!(!evs.iter().any(|e| matches!(e, Event::Frame(_))), "byte {i} bit {bit}: {evs:?}");
            }
        }
    }

    #[test]
    fn the_decoder_resynchronises_after_garbage() {
        let s = Sample { h_ref: 1.0, h_ref_dot: 0.1, h: 0.9, h_dot: 0.0, voltage: 22.2 };
        let mut buf = [0u8; MAX_FRAME];
        let n = encode(Sample::KIND, 3, &s.to_payload(), &mut buf).unwrap();
        let mut bytes = std::vec![0xA5, 0xA5, 0x00, 0x5A, 0xA5];
        bytes.extend_from_slice(&buf[..n]);
        let evs = decode_all(&bytes);
        assert_eq!(evs.len(), 1, "{evs:?}");
        let Event::Frame(f) = evs[0] else { panic!("{evs:?}") };
        assert_eq!((f.kind, f.seq), (Sample::KIND, 3));
        assert_eq!(Sample::from_payload(f.payload()).unwrap(), s);
    }

    #[test]
    fn an_oversized_length_is_refused_and_the_next_frame_decodes() {
        let mut bytes = std::vec![0xA5, 0x5A, 0x02, 0, 0, (MAX_PAYLOAD + 1) as u8];
        let mut buf = [0u8; MAX_FRAME];
        let n = encode(Ready::KIND, 1, &[0; 16], &mut buf).unwrap();
        bytes.extend_from_slice(&buf[..n]);
        let evs = decode_all(&bytes);
        assert_eq!(evs[0], Event::BadLength);
        assert!(matches!(evs[1], Event::Frame(f) if f.kind == Ready::KIND));
        assert!(encode(1, 0, &[0; MAX_PAYLOAD + 1], &mut buf).is_none());
    }

    #[test]
    fn short_payloads_are_refused_by_length() {
        assert_eq!(Sample::from_payload(&[0; 39]), Err(ShortPayload { kind: Sample::KIND, need: 40, got: 39 }));
        assert!(Command::from_payload(&[0; 10]).is_err());
    }

    proptest::proptest! {
        #[test]
        fn messages_round_trip_bit_for_bit(v in proptest::array::uniform5(proptest::num::f64::ANY), seq in 0u16.., r in 0u16.., t in 0u32..) {
            let s = Sample { h_ref: v[0], h_ref_dot: v[1], h: v[2], h_dot: v[3], voltage: v[4] };
            let mut buf = [0u8; MAX_FRAME];
            let n = encode(Sample::KIND, seq, &s.to_payload(), &mut buf).unwrap();
            let evs = decode_all(&buf[..n]);
            let Event::Frame(f) = evs[0] else { panic!() };
            proptest::prop_assert_eq!(f.seq, seq);
            let back = Sample::from_payload(f.payload()).unwrap();
            proptest::prop_assert_eq!(back.to_payload(), s.to_payload());
            let c = Command { u: v[0], sigma: v[4], alpha: [v[1] as f32, 0.5, -1.0], rules: r, flags: 5, lost: r, bad: !r, ticks: t, ..Default::default() };
            let back = Command::from_payload(&c.to_payload()).unwrap();
            proptest::prop_assert_eq!(back.to_payload(), c.to_payload());
        }

        #[test]
        fn random_bytes_never_panic(bytes in proptest::collection::vec(proptest::num::u8::ANY, 0..600)) {
            let mut d = Decoder::new();
            for b in bytes {
                let _ = d.push(b);
            }
        }
    }
}
