//! hexafly's controllers as a Cortex-M4F firmware (QEMU's `mps2-an386`).
//!
//! The firmware answers frames of the `hexafly-hil` protocol on UART 0:
//! `Hello` builds a controller (the defaults the host flies), `Sample`
//! steps it and answers `Command`, `Bench` times steps on the target
//! alone. Every step is timed with SysTick on the core clock; under
//! QEMU's `-icount shift=0` one instruction takes 1 ns of virtual time and
//! a tick is 40 ns (25 MHz), so ticks × 40 counts instructions (checked at
//! start by a calibration loop of known length; see `docs/embedded.md`).
//! Nothing here allocates after a controller is built.

#![no_std]
#![no_main]

extern crate alloc;

use alloc::boxed::Box;
use alloc::vec::Vec;
use core::mem::MaybeUninit;
use core::ptr::{addr_of_mut, read_volatile, write_volatile};
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m_rt::entry;
use embedded_alloc::LlffHeap as Heap;
use hexafly_control::{
    Controller, GController, GControllerParams, Measurement, Pid, PidGains, Px4Altitude, Px4Params, Telemetry,
};
use hexafly_hil as hil;
use hil::{Bench, BenchReport, Command, ControllerId, Decoder, Event, Hello, Ready, Refused, Sample};

#[global_allocator]
static HEAP: Heap = Heap::empty();
const HEAP_SIZE: usize = 64 * 1024;

/// CMSDK APB UART 0 of the MPS2 board.
const UART0: usize = 0x4000_4000;
const DATA: usize = 0x0;
const STATE: usize = 0x4;
const CTRL: usize = 0x8;
const BAUDDIV: usize = 0x10;

fn reg(off: usize) -> *mut u32 {
    (UART0 + off) as *mut u32
}

fn uart_init() {
    // SAFETY: the UART's registers, on this board at this address.
    unsafe {
        write_volatile(reg(BAUDDIV), 16);
        write_volatile(reg(CTRL), 0b11); // TX and RX enabled, no interrupts
    }
}

fn uart_read() -> u8 {
    // SAFETY: as above; bit 1 of STATE is "RX buffer full".
    unsafe {
        while read_volatile(reg(STATE)) & 2 == 0 {}
        read_volatile(reg(DATA)) as u8
    }
}

fn uart_write(bytes: &[u8]) {
    for &b in bytes {
        // SAFETY: as above; bit 0 of STATE is "TX buffer full".
        unsafe {
            while read_volatile(reg(STATE)) & 1 != 0 {}
            write_volatile(reg(DATA), b as u32);
        }
    }
}

struct Link {
    buf: [u8; hil::MAX_FRAME],
}

impl Link {
    fn send(&mut self, kind: u8, seq: u16, payload: &[u8]) {
        if let Some(n) = hil::encode(kind, seq, payload, &mut self.buf) {
            uart_write(&self.buf[..n]);
        }
    }
    fn refuse(&mut self, seq: u16, code: u8) {
        self.send(Refused::KIND, seq, &Refused { code }.to_payload());
    }
}

/// SysTick as a free-running 24-bit down-counter on the core clock.
struct Clock(cortex_m::peripheral::SYST);

impl Clock {
    fn now(&self) -> u32 {
        cortex_m::peripheral::SYST::get_current()
    }
    /// Ticks from `start` to now (one wrap at most: 0.67 s at 25 MHz).
    fn since(&self, start: u32) -> u32 {
        start.wrapping_sub(self.now()) & 0x00FF_FFFF
    }
}

/// Exactly `2 n` instructions (`subs`, `bne` per iteration).
#[inline(never)]
fn spin(n: u32) {
    if n == 0 {
        return;
    }
    // SAFETY: a counted loop on one scratch register.
    unsafe {
        core::arch::asm!("1:", "subs {0}, {0}, #1", "bne 1b", inout(reg) n => _, options(nomem, nostack));
    }
}

const PAINT: u32 = 0xC0FF_EE11;
/// Stack below the caller that `paint` fills and `touched` scans.
const PAINT_SPAN: usize = 24 * 1024;

/// Fill the stack below this function's frame with the pattern.
#[inline(never)]
fn paint(bottom: usize) {
    let sp = cortex_m::register::msp::read() as usize - 64;
    let mut a = bottom;
    while a < sp {
        // SAFETY: unused stack between `bottom` and this frame.
        unsafe { write_volatile(a as *mut u32, PAINT) };
        a += 4;
    }
}

/// The lowest address above `bottom` no longer holding the pattern.
fn touched(bottom: usize, top: usize) -> usize {
    let mut a = bottom;
    // SAFETY: reads of the stack region painted before.
    while a < top && unsafe { read_volatile(a as *const u32) } == PAINT {
        a += 4;
    }
    a
}

enum Ctl {
    G32(GController<f32>),
    G64(GController<f64>),
    Other(Box<dyn Controller>),
}

impl Ctl {
    fn build(id: ControllerId, u_ff: f64, rules: Option<u8>) -> Option<Ctl> {
        let mut p = GControllerParams::default();
        if let Some(r) = rules {
            // The benchmark's rule base: R rules kept (no pruning).
            p.rules.r_max = r.max(1) as usize;
            p.rules.k_e = Some(0.0);
        }
        Some(match id {
            ControllerId::GControllerF32 => Ctl::G32(GController::new(p, u_ff).ok()?),
            ControllerId::GControllerF64 => Ctl::G64(GController::new(p, u_ff).ok()?),
            ControllerId::PidTuned => {
                Ctl::Other(Box::new(Pid::<f32>::with_precision("pid-tuned", PidGains::TUNED, u_ff).ok()?))
            }
            ControllerId::PidPaper => {
                Ctl::Other(Box::new(Pid::<f32>::with_precision("pid-paper", PidGains::PAPER, u_ff).ok()?))
            }
            ControllerId::Px4 => {
                Ctl::Other(Box::new(Px4Altitude::<f32>::with_precision(Px4Params::default(), u_ff).ok()?))
            }
        })
    }

    /// Place `n` rules on a grid over the premise box (the criterion
    /// benchmark's rule base).
    fn seed_rules(&mut self, n: usize) {
        let inputs = GControllerParams::default().premise.inputs();
        let side = (1..=n).find(|s| s * s >= n).unwrap_or(1);
        for k in 0..n {
            let z = [(k % side) as f64 / side as f64 * 2.0 - 0.75, (k / side) as f64 / side as f64 * 2.0 - 0.75, 0.0];
            match self {
                Ctl::G32(g) => {
                    let z32 = z.map(|v| v as f32);
                    g.rule_base_mut().insert_rule(&z32[..inputs], &[0.04f32; 3][..inputs], None);
                }
                Ctl::G64(g) => {
                    g.rule_base_mut().insert_rule(&z[..inputs], &[0.04; 3][..inputs], None);
                }
                Ctl::Other(_) => {}
            }
        }
    }

    fn rules(&self) -> usize {
        match self {
            Ctl::G32(g) => g.rule_base().len(),
            Ctl::G64(g) => g.rule_base().len(),
            Ctl::Other(_) => 0,
        }
    }

    /// One step; the G-controller in f32 is stepped in its own precision
    /// (the inputs rounded to f32 exactly as its f64 interface rounds them).
    #[inline(never)]
    fn step(&mut self, s: &Sample, dt: f64) -> Telemetry {
        match self {
            Ctl::G32(g) => {
                let c = |v: f64| v as f32;
                g.step_native(c(s.h_ref), c(s.h_ref_dot), c(s.h), c(s.h_dot), c(dt)).1
            }
            Ctl::G64(g) => g.step(s.h_ref, s.h_ref_dot, &Measurement::new(s.h, s.h_dot), dt),
            Ctl::Other(c) => {
                let m = Measurement { h: s.h, h_dot: s.h_dot, voltage: s.voltage, acc_z: f64::NAN };
                c.step(s.h_ref, s.h_ref_dot, &m, dt)
            }
        }
    }
}

fn command(t: &Telemetry) -> Command {
    let mut flags = 0;
    if t.held {
        flags |= hil::FLAG_CONTROLLER_HELD;
    }
    if t.failsafe {
        flags |= hil::FLAG_FAILSAFE;
    }
    Command {
        u: t.u,
        u_ff: t.u_ff,
        u_feedback: t.u_feedback,
        u_robust: t.u_robust,
        u_fuzzy: t.u_fuzzy,
        sigma: t.sigma,
        alpha: t.alpha.map(|a| a as f32),
        rules: t.rules.min(u16::MAX as usize) as u16,
        flags,
        ..Command::default()
    }
}

/// The benchmark flight: a 2 m, 0.15 Hz sine and a vehicle lagging it by
/// 5 cm (the host's criterion benchmark).
fn bench_sample(t: f64) -> Sample {
    let w = 2.0 * core::f64::consts::PI * 0.15;
    let (r, r_dot) = (2.0 * libm::sin(w * t), 2.0 * w * libm::cos(w * t));
    Sample {
        h_ref: r,
        h_ref_dot: r_dot,
        h: r - 0.05 * libm::cos(w * t),
        h_dot: r_dot + 0.05 * w * libm::sin(w * t),
        voltage: f64::NAN,
    }
}

fn bench(b: &Bench, clock: &Clock) -> Result<BenchReport, u8> {
    let id = ControllerId::from_u8(b.controller).ok_or(hil::REFUSED_CONTROLLER)?;
    let is_g = matches!(id, ControllerId::GControllerF32 | ControllerId::GControllerF64);
    let used0 = HEAP.used();
    let mut c = Ctl::build(id, 0.478, is_g.then_some(b.rules)).ok_or(hil::REFUSED_CONTROLLER)?;
    if is_g {
        c.seed_rules(b.rules as usize);
    }
    let heap_used = (HEAP.used() - used0) as u32;
    let steps = b.steps.max(1) as usize;
    let mut ticks: Vec<u32> = Vec::with_capacity(steps);
    let sp = cortex_m::register::msp::read() as usize;
    let bottom = sp - PAINT_SPAN;
    paint(bottom);
    for k in 0..steps {
        let s = bench_sample(0.01 * (k + 1) as f64);
        let t0 = clock.now();
        let tel = c.step(&s, 0.01);
        let dt = clock.since(t0);
        core::hint::black_box(tel);
        ticks.push(dt);
    }
    let stack = (sp - touched(bottom, sp)) as u32;
    ticks.sort_unstable();
    Ok(BenchReport {
        rules: c.rules() as u16,
        min_ticks: ticks[0],
        median_ticks: ticks[steps / 2],
        max_ticks: ticks[steps - 1],
        mean_ticks: ((ticks.iter().map(|&t| t as u64).sum::<u64>() + steps as u64 / 2) / steps as u64) as u32,
        stack_bytes: stack,
        heap_used,
    })
}

#[entry]
fn main() -> ! {
    {
        static mut MEM: [MaybeUninit<u8>; HEAP_SIZE] = [MaybeUninit::uninit(); HEAP_SIZE];
        // SAFETY: called once, before any allocation; MEM is used by nothing else.
        unsafe { HEAP.init(addr_of_mut!(MEM) as usize, HEAP_SIZE) }
    }
    let cp = cortex_m::Peripherals::take().expect("taken once");
    let mut syst = cp.SYST;
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(0x00FF_FFFF);
    syst.clear_current();
    syst.enable_counter();
    let clock = Clock(syst);
    uart_init();

    // The counter's calibration: a loop of known length.
    const CALIB_LOOPS: u32 = 50_000;
    let t0 = clock.now();
    spin(CALIB_LOOPS);
    let calib_ticks = clock.since(t0);

    let mut link = Link { buf: [0; hil::MAX_FRAME] };
    let mut dec = Decoder::new();
    let mut ctl: Option<(Ctl, f64)> = None;
    let mut last = Command::default();
    let mut expected: Option<u16> = None;
    let (mut lost, mut bad) = (0u16, 0u16);
    loop {
        let ev = match dec.push(uart_read()) {
            Some(ev) => ev,
            None => continue,
        };
        let f = match ev {
            Event::Frame(f) => f,
            Event::BadChecksum { .. } | Event::BadLength => {
                // A damaged frame: hold the last command, say so.
                bad = bad.wrapping_add(1);
                let seq = expected.unwrap_or(0);
                expected = Some(seq.wrapping_add(1));
                let held = Command { flags: hil::FLAG_HELD_BAD_FRAME, lost, bad, ticks: 0, ..last };
                link.send(Command::KIND, seq, &held.to_payload());
                continue;
            }
        };
        match f.kind {
            Hello::KIND => {
                let Ok(h) = Hello::from_payload(f.payload()) else {
                    link.refuse(f.seq, hil::REFUSED_SHORT);
                    continue;
                };
                ctl = None;
                let built = ControllerId::from_u8(h.controller).and_then(|id| Ctl::build(id, h.u_ff, None));
                match built {
                    Some(c) => {
                        ctl = Some((c, h.dt));
                        last = Command::default();
                        (lost, bad, expected) = (0, 0, Some(f.seq.wrapping_add(1)));
                        let r = Ready {
                            calib_instructions: 2 * CALIB_LOOPS,
                            calib_ticks,
                            heap_used: HEAP.used() as u32,
                            heap_size: HEAP_SIZE as u32,
                        };
                        link.send(Ready::KIND, f.seq, &r.to_payload());
                    }
                    None => link.refuse(f.seq, hil::REFUSED_CONTROLLER),
                }
            }
            Sample::KIND => {
                let Ok(s) = Sample::from_payload(f.payload()) else {
                    link.refuse(f.seq, hil::REFUSED_SHORT);
                    continue;
                };
                let Some((c, dt)) = ctl.as_mut() else {
                    link.refuse(f.seq, hil::REFUSED_NO_CONTROLLER);
                    continue;
                };
                if let Some(e) = expected {
                    lost = lost.wrapping_add(f.seq.wrapping_sub(e));
                }
                expected = Some(f.seq.wrapping_add(1));
                let t0 = clock.now();
                let tel = c.step(&s, *dt);
                let ticks = clock.since(t0);
                last = Command { lost, bad, ticks, ..command(&tel) };
                link.send(Command::KIND, f.seq, &last.to_payload());
            }
            Bench::KIND => {
                let Ok(b) = Bench::from_payload(f.payload()) else {
                    link.refuse(f.seq, hil::REFUSED_SHORT);
                    continue;
                };
                ctl = None;
                match bench(&b, &clock) {
                    Ok(r) => link.send(BenchReport::KIND, f.seq, &r.to_payload()),
                    Err(code) => link.refuse(f.seq, code),
                }
            }
            _ => link.refuse(f.seq, hil::REFUSED_KIND),
        }
    }
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    // A panic ends the image: the host sees QEMU stop answering and
    // reports the timeout.
    cortex_m::asm::udf()
}
