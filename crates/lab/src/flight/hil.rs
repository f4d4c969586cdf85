//! A controller that runs on a firmware in QEMU: each control sample goes
//! out over the emulated UART as a `Sample` frame and the `Command` frame
//! that comes back is the collective (`hexafly run --hil`). The link's
//! faults are detected and counted; a firmware that stops answering fails
//! the flight with the cause (see [`fly_until`](super::fly_until)).

use crate::common::{ControllerKind, LabError};
use hexafly_control::{Controller, Measurement, Telemetry};
use hexafly_hil as hil;
use hil::host::{Link, LinkError, QemuConfig};
use hil::{Command, ControllerId, Event, Hello, Ready, Refused, Sample};
use std::cell::RefCell;
use std::collections::BTreeMap;
use std::path::Path;
use std::rc::Rc;

/// A fault the host puts on the link, to test it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum InjectionKind {
    /// One bit of the sample frame's payload flipped on the way out: the
    /// firmware finds the checksum wrong and holds its last command.
    Corrupt,
    /// One bit of the firmware's answer flipped on the way back: the host
    /// finds the checksum wrong and holds the last command.
    CorruptReply,
    /// The sample frame is not sent: the host holds the last command and
    /// the firmware sees a gap in the sequence numbers.
    Drop,
    /// Only half of the sample frame is sent: the firmware waits for the
    /// rest and never answers; the flight fails at the timeout.
    Truncate,
}

/// A fault at one control sample (counted from 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Injection {
    /// Which fault.
    pub kind: InjectionKind,
    /// At which control sample.
    pub at: usize,
}

/// `corrupt@K,corrupt-reply@K,drop@K,truncate@K`, comma-separated.
pub fn parse_injections(s: &str) -> Result<Vec<Injection>, LabError> {
    let bad = |item: &str, why: &str| {
        LabError::Invalid(format!(
            "--hil-inject: '{item}' {why}; use KIND@SAMPLE with KIND one of corrupt, corrupt-reply, drop, truncate and SAMPLE a control sample number ≥ 0, comma-separated"
        ))
    };
    let mut out = Vec::new();
    for item in s.split(',').map(str::trim).filter(|i| !i.is_empty()) {
        let (k, at) = item.split_once('@').ok_or_else(|| bad(item, "has no @"))?;
        let kind = match k {
            "corrupt" => InjectionKind::Corrupt,
            "corrupt-reply" => InjectionKind::CorruptReply,
            "drop" => InjectionKind::Drop,
            "truncate" => InjectionKind::Truncate,
            _ => return Err(bad(item, "names no fault")),
        };
        let at = at.parse::<usize>().map_err(|_| bad(item, "has no sample number after @"))?;
        out.push(Injection { kind, at });
    }
    Ok(out)
}

/// What happened on the link during one flight.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct HilReport {
    /// The controller.
    pub controller: String,
    /// Sample frames sent.
    pub samples_sent: usize,
    /// Commands received whole.
    pub commands: usize,
    /// Sample frames the firmware received damaged (and answered with its
    /// last command, held).
    pub damaged_at_firmware: usize,
    /// Answers the host received damaged (the host held the last command).
    pub damaged_at_host: usize,
    /// Sample frames the firmware found missing (sequence gaps).
    pub lost_at_firmware: usize,
    /// Control samples at which the last command was held because of the link.
    pub held: usize,
    /// Each detected fault: control sample and what was seen.
    pub events: Vec<(usize, String)>,
    /// Why the flight failed, if it did.
    pub failure: Option<String>,
    /// The firmware's counter check: calibration instructions and ticks.
    pub calibration: (u32, u32),
    /// Heap in use on the target with the controller built, bytes.
    pub heap_used: u32,
    /// Per rule count: the steps' cost in instructions (median, max, steps).
    pub instructions_by_rules: BTreeMap<usize, (u64, u64, usize)>,
    /// The faults put on the link.
    pub injected: Vec<Injection>,
}

/// Instructions per SysTick tick on the `mps2-an386` under `-icount
/// shift=0`: 1 ns per instruction, a 25 MHz tick.
pub const INSTRUCTIONS_PER_TICK: u32 = 40;

/// One controller on the firmware (see the module docs).
pub struct HilController {
    link: Link,
    name: &'static str,
    last: Telemetry,
    k: usize,
    inject: Vec<Injection>,
    report: HilReport,
    ticks: BTreeMap<usize, Vec<u32>>,
    failure: Rc<RefCell<Option<String>>>,
}

fn link_err(e: LinkError) -> LabError {
    LabError::Invalid(format!("--hil: {e}"))
}

impl HilController {
    /// Start `firmware` in QEMU and have it build `kind` (its defaults)
    /// with hover feed-forward `u_ff` and control period `dt`.
    pub fn start(
        firmware: &Path,
        qemu: &QemuConfig,
        kind: ControllerKind,
        u_ff: f64,
        dt: f64,
        inject: Vec<Injection>,
    ) -> Result<Self, LabError> {
        let id = match kind {
            ControllerKind::GController => ControllerId::GControllerF32,
            ControllerKind::PidTuned => ControllerId::PidTuned,
            ControllerKind::PidPaper => ControllerId::PidPaper,
            ControllerKind::Px4 => ControllerId::Px4,
            other => {
                return Err(LabError::Invalid(format!(
                    "--hil: the firmware has no {other}; it flies g-controller (f32), pid-paper, pid-tuned and px4"
                )))
            }
        };
        let mut link = Link::start(firmware, qemu).map_err(link_err)?;
        link.send(Hello::KIND, &Hello { controller: id as u8, u_ff, dt }.to_payload()).map_err(link_err)?;
        let f = link.recv_frame("the first frame (Hello)").map_err(link_err)?;
        let ready = match f.kind {
            Ready::KIND => Ready::from_payload(f.payload())
                .map_err(|e| LabError::Invalid(format!("--hil: a short Ready frame: {e:?}")))?,
            Refused::KIND => {
                let why = Refused::from_payload(f.payload()).map(|r| r.reason()).unwrap_or("no reason given");
                return Err(LabError::Invalid(format!("--hil: the firmware refused to build {kind}: {why}")));
            }
            k => return Err(LabError::Invalid(format!("--hil: the firmware answered Hello with frame kind {k:#04x}"))),
        };
        let expect = ready.calib_instructions / INSTRUCTIONS_PER_TICK;
        if ready.calib_ticks.abs_diff(expect) > 2 {
            return Err(LabError::Invalid(format!(
                "--hil: the firmware's cost counter is off: {} instructions took {} ticks, not {expect} (is QEMU run with -icount shift=0?)",
                ready.calib_instructions, ready.calib_ticks
            )));
        }
        let report = HilReport {
            controller: kind.as_str().to_string(),
            calibration: (ready.calib_instructions, ready.calib_ticks),
            heap_used: ready.heap_used,
            injected: inject.clone(),
            ..HilReport::default()
        };
        Ok(Self {
            link,
            name: kind.as_str(),
            last: Telemetry { u: u_ff, u_ff, ..Telemetry::default() },
            k: 0,
            inject,
            report,
            ticks: BTreeMap::new(),
            failure: Rc::new(RefCell::new(None)),
        })
    }

    /// A handle on the failure cause, for [`fly_until`](super::fly_until).
    pub fn failure(&self) -> Rc<RefCell<Option<String>>> {
        self.failure.clone()
    }

    /// The link's report (call after the flight).
    pub fn report(&self) -> HilReport {
        let mut r = self.report.clone();
        r.failure = self.failure.borrow().clone();
        for (&rules, t) in &self.ticks {
            let mut v = t.clone();
            v.sort_unstable();
            let i = INSTRUCTIONS_PER_TICK as u64;
            r.instructions_by_rules.insert(rules, (v[v.len() / 2] as u64 * i, v[v.len() - 1] as u64 * i, v.len()));
        }
        r
    }

    fn held(&mut self) -> Telemetry {
        self.report.held += 1;
        Telemetry { held: true, ..self.last }
    }

    fn fail(&mut self, why: String) -> Telemetry {
        *self.failure.borrow_mut() = Some(why);
        self.held()
    }
}

impl Controller for HilController {
    fn name(&self) -> &str {
        self.name
    }

    fn reset(&mut self) {}

    fn step(&mut self, h_ref: f64, h_ref_dot: f64, m: &Measurement, _dt: f64) -> Telemetry {
        let k = self.k;
        self.k += 1;
        if self.failure.borrow().is_some() {
            return self.held();
        }
        let fault = self.inject.iter().find(|i| i.at == k).map(|i| i.kind);
        let s = Sample { h_ref, h_ref_dot, h: m.h, h_dot: m.h_dot, voltage: m.voltage };
        if fault == Some(InjectionKind::Drop) {
            self.link.skip();
            self.report.events.push((k, "dropped by the host (injected); the last command held".into()));
            return self.held();
        }
        let (mut frame, mut n) = self.link.frame(Sample::KIND, &s.to_payload());
        match fault {
            Some(InjectionKind::Corrupt) => frame[hil::HEADER + 3] ^= 0x10,
            Some(InjectionKind::Truncate) => n /= 2,
            _ => {}
        }
        if let Err(e) = self.link.send_raw(&frame[..n]) {
            return self.fail(format!("sample {k}: {e}"));
        }
        self.report.samples_sent += 1;
        let ev = match self.link.recv(&|| format!("sample {k}")) {
            Ok(ev) => ev,
            Err(e) => return self.fail(e.to_string()),
        };
        let ev = match (ev, fault) {
            (Event::Frame(_), Some(InjectionKind::CorruptReply)) => Event::BadChecksum { kind: Command::KIND, seq: 0 },
            (ev, _) => ev,
        };
        let f = match ev {
            Event::Frame(f) => f,
            Event::BadChecksum { .. } | Event::BadLength => {
                self.report.damaged_at_host += 1;
                self.report.events.push((k, "the firmware's answer arrived damaged; the last command held".into()));
                return self.held();
            }
        };
        if f.kind == Refused::KIND {
            let why = Refused::from_payload(f.payload()).map(|r| r.reason()).unwrap_or("no reason given");
            return self.fail(format!("sample {k}: the firmware refused it: {why}"));
        }
        let c = match (f.kind, Command::from_payload(f.payload())) {
            (Command::KIND, Ok(c)) => c,
            _ => return self.fail(format!("sample {k}: the firmware answered with frame kind {:#04x}", f.kind)),
        };
        self.report.commands += 1;
        if c.bad as usize > self.report.damaged_at_firmware {
            self.report.damaged_at_firmware = c.bad as usize;
            self.report.events.push((k, "the firmware received the sample damaged and held its last command".into()));
        }
        if c.lost as usize > self.report.lost_at_firmware {
            let n = c.lost as usize - self.report.lost_at_firmware;
            self.report.lost_at_firmware = c.lost as usize;
            self.report.events.push((k, format!("the firmware found {n} sample frame(s) missing before this one")));
        }
        if c.flags & hil::FLAG_HELD_BAD_FRAME != 0 {
            return self.held();
        }
        self.ticks.entry(c.rules as usize).or_default().push(c.ticks);
        let tel = Telemetry {
            u: c.u,
            e: h_ref - m.h,
            e_dot: 0.0,
            sigma: c.sigma,
            u_ff: c.u_ff,
            u_fuzzy: c.u_fuzzy,
            u_feedback: c.u_feedback,
            u_robust: c.u_robust,
            rules: c.rules as usize,
            alpha: c.alpha.map(f64::from),
            held: c.flags & hil::FLAG_CONTROLLER_HELD != 0,
            failsafe: c.flags & hil::FLAG_FAILSAFE != 0,
        };
        self.last = tel;
        tel
    }
}
