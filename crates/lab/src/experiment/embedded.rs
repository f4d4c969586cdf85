//! The controller firmware's cost on the emulated Cortex-M4F (`hexafly
//! embedded`): flash and RAM by section, stack and heap of a step, and its
//! instructions at 1, 4 and 16 rules. Flights through the firmware are
//! `hexafly run --hil` (`scenario/hil.rs`). `docs/embedded.md` describes
//! both.

use crate::common::LabError;
use crate::flight::INSTRUCTIONS_PER_TICK;
use hexafly_hil as hil;
use hil::host::{Link, QemuConfig};
use hil::{Bench, BenchReport, ControllerId, Refused};
use std::path::Path;

/// One section of the image.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Section {
    /// Its name.
    pub name: String,
    /// Bytes.
    pub size: u64,
    /// Where it lives: `flash`, `ram` or `flash+ram` (initialised data).
    pub memory: &'static str,
}

/// A step's cost on the target.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StepCost {
    /// The controller.
    pub controller: &'static str,
    /// Arithmetic: `f32 (FPU)` or `f64 (software)`.
    pub arithmetic: &'static str,
    /// Rules in the rule base while timed.
    pub rules: u16,
    /// Steps timed.
    pub steps: u16,
    /// Instructions per step: fewest, median, mean (to the nearest
    /// tick), most.
    pub instructions: [u64; 4],
    /// Median and mean share of a 168 MHz Cortex-M4F's 10 ms period, %,
    /// counting one instruction per cycle.
    pub budget_pct: [f64; 2],
    /// Stack the steps used below the caller's frame, bytes.
    pub stack_bytes: u32,
    /// Heap the controller holds, bytes.
    pub heap_bytes: u32,
}

/// What `hexafly embedded` measures.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EmbeddedReport {
    /// The image.
    pub firmware: String,
    /// Its sections with their sizes.
    pub sections: Vec<Section>,
    /// Flash: code, read-only data, the vector table and the initial values of `.data`, bytes.
    pub flash_bytes: u64,
    /// Static RAM: `.data`, `.bss`, `.uninit` (the heap is a static there), bytes.
    pub ram_bytes: u64,
    /// The counter check: instructions of the calibration loop and ticks × 40.
    pub calibration: (u32, u64),
    /// The steps' costs.
    pub steps: Vec<StepCost>,
}

/// Cycles in a 10 ms period at 168 MHz.
pub const BUDGET_CYCLES: f64 = 168e6 * 0.01;

/// Flash and RAM of an ELF image, by section.
pub fn sections(firmware: &Path) -> Result<Vec<Section>, LabError> {
    use object::{Object, ObjectSection, SectionFlags, SectionKind};
    let data = std::fs::read(firmware).map_err(|e| LabError::Invalid(format!("{}: {e}", firmware.display())))?;
    let file = object::File::parse(&*data)
        .map_err(|e| LabError::Invalid(format!("{}: not an ELF image: {e}", firmware.display())))?;
    let mut out = Vec::new();
    for s in file.sections() {
        let alloc = match s.flags() {
            SectionFlags::Elf { sh_flags } => sh_flags & u64::from(object::elf::SHF_ALLOC) != 0,
            _ => false,
        };
        if !alloc || s.size() == 0 {
            continue;
        }
        let name = s.name().unwrap_or("?").to_string();
        let memory = match s.kind() {
            SectionKind::UninitializedData | SectionKind::UninitializedTls => "ram",
            SectionKind::Data if name == ".data" => "flash+ram",
            _ if s.address() >= 0x2000_0000 => "ram",
            _ => "flash",
        };
        out.push(Section { name, size: s.size(), memory });
    }
    Ok(out)
}

fn bench_once(firmware: &Path, qemu: &QemuConfig, b: Bench) -> Result<BenchReport, LabError> {
    let e = |e: hil::host::LinkError| LabError::Invalid(format!("embedded: {e}"));
    let mut link = Link::start(firmware, qemu).map_err(e)?;
    link.send(Bench::KIND, &b.to_payload()).map_err(e)?;
    let f = link.recv_frame("a Bench request").map_err(e)?;
    match f.kind {
        BenchReport::KIND => BenchReport::from_payload(f.payload())
            .map_err(|x| LabError::Invalid(format!("embedded: a short BenchReport: {x:?}"))),
        Refused::KIND => Err(LabError::Invalid(format!(
            "embedded: the firmware refused the benchmark: {}",
            Refused::from_payload(f.payload()).map(|r| r.reason()).unwrap_or("no reason given")
        ))),
        k => Err(LabError::Invalid(format!("embedded: the firmware answered with frame kind {k:#04x}"))),
    }
}

/// Measure the image: its sections, and the steps of the G-controller
/// (f32 at 1, 4 and 16 rules; f64 at 16), the PIDs and PX4 on the
/// benchmark flight, each in a fresh QEMU.
pub fn measure(firmware: &Path, qemu: &QemuConfig, steps: u16) -> Result<EmbeddedReport, LabError> {
    let sections = sections(firmware)?;
    let flash_bytes = sections.iter().filter(|s| s.memory != "ram").map(|s| s.size).sum();
    let ram_bytes = sections.iter().filter(|s| s.memory != "flash").map(|s| s.size).sum();
    // The calibration is what a Hello's Ready reports.
    let calibration = {
        let e = |e: hil::host::LinkError| LabError::Invalid(format!("embedded: {e}"));
        let mut link = Link::start(firmware, qemu).map_err(e)?;
        let h = hil::Hello { controller: ControllerId::PidTuned as u8, u_ff: 0.478, dt: 0.01 };
        link.send(hil::Hello::KIND, &h.to_payload()).map_err(e)?;
        let f = link.recv_frame("a Hello").map_err(e)?;
        let r = hil::Ready::from_payload(f.payload())
            .map_err(|x| LabError::Invalid(format!("embedded: a short Ready: {x:?}")))?;
        (r.calib_instructions, r.calib_ticks as u64 * INSTRUCTIONS_PER_TICK as u64)
    };
    let plan: [(ControllerId, &'static str, &'static str, u8); 7] = [
        (ControllerId::GControllerF32, "g-controller", "f32 (FPU)", 1),
        (ControllerId::GControllerF32, "g-controller", "f32 (FPU)", 4),
        (ControllerId::GControllerF32, "g-controller", "f32 (FPU)", 16),
        (ControllerId::GControllerF64, "g-controller", "f64 (software)", 16),
        (ControllerId::PidTuned, "pid-tuned", "f32 (FPU)", 0),
        (ControllerId::PidPaper, "pid-paper", "f32 (FPU)", 0),
        (ControllerId::Px4, "px4", "f32 (FPU)", 0),
    ];
    let mut out = Vec::new();
    for (id, name, arithmetic, rules) in plan {
        let r = bench_once(firmware, qemu, Bench { controller: id as u8, rules, steps })?;
        let i = INSTRUCTIONS_PER_TICK as u64;
        let instructions =
            [r.min_ticks as u64 * i, r.median_ticks as u64 * i, r.mean_ticks as u64 * i, r.max_ticks as u64 * i];
        out.push(StepCost {
            controller: name,
            arithmetic,
            rules: r.rules,
            steps,
            instructions,
            budget_pct: [1, 2].map(|k| 100.0 * instructions[k] as f64 / BUDGET_CYCLES),
            stack_bytes: r.stack_bytes,
            heap_bytes: r.heap_used,
        });
    }
    Ok(EmbeddedReport {
        firmware: firmware.display().to_string(),
        sections,
        flash_bytes,
        ram_bytes,
        calibration,
        steps: out,
    })
}

/// The report as Markdown: the sections, then the steps.
pub fn format_markdown(r: &EmbeddedReport) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "Image `{}`: {} bytes of flash, {} bytes of static RAM (the 64 KiB heap included).\n\n",
        r.firmware, r.flash_bytes, r.ram_bytes
    ));
    s.push_str("| section | bytes | memory |\n|---|---|---|\n");
    for x in &r.sections {
        s.push_str(&format!("| `{}` | {} | {} |\n", x.name, x.size, x.memory));
    }
    s.push_str(&format!(
        "\nCounter check: a loop of {} instructions counted {} (ticks × {INSTRUCTIONS_PER_TICK}).\n\n",
        r.calibration.0, r.calibration.1
    ));
    s.push_str("| controller | arithmetic | rules | instructions per step (min / median / mean / max) | % of 10 ms at 168 MHz (median / mean) | stack, bytes | heap, bytes |\n|---|---|---|---|---|---|---|\n");
    for c in &r.steps {
        s.push_str(&format!(
            "| {} | {} | {} | {} / {} / {} / {} | {:.3} / {:.3} | {} | {} |\n",
            c.controller,
            c.arithmetic,
            c.rules,
            c.instructions[0],
            c.instructions[1],
            c.instructions[2],
            c.instructions[3],
            c.budget_pct[0],
            c.budget_pct[1],
            c.stack_bytes,
            c.heap_bytes
        ));
    }
    s
}
