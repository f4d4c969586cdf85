//! The host's end of the link: a firmware image started in QEMU
//! (`qemu-system-arm -M mps2-an386`, UART 0 on QEMU's standard input and
//! output, `-icount shift=0`), frames written to it and read back with a
//! wall-clock timeout, so a firmware that stops answering ends the flight
//! with a named cause instead of a hang.

use crate::{encode, Decoder, Event, Frame, MAX_FRAME};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command as Process, Stdio};
use std::string::{String, ToString};
use std::sync::mpsc::{channel, Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};
use std::vec::Vec;
use std::{format, thread};

/// Where QEMU is and how long to wait for an answer.
#[derive(Debug, Clone)]
pub struct QemuConfig {
    /// The emulator (default `qemu-system-arm` on the `PATH`).
    pub qemu: PathBuf,
    /// The board (default `mps2-an386`: a Cortex-M4 with FPU).
    pub machine: String,
    /// Longest wait for one answer, wall clock.
    pub timeout: Duration,
}

impl Default for QemuConfig {
    fn default() -> Self {
        Self { qemu: PathBuf::from("qemu-system-arm"), machine: "mps2-an386".into(), timeout: Duration::from_secs(5) }
    }
}

/// What went wrong on the link.
#[derive(Debug, Clone, PartialEq)]
pub enum LinkError {
    /// QEMU could not be started.
    Spawn(String),
    /// No answer within the timeout.
    Timeout {
        /// What the host waited for.
        waiting_for: String,
        /// The timeout, s.
        after_s: f64,
    },
    /// QEMU exited (its status and the end of its standard error).
    Exited(String),
    /// Writing to QEMU failed.
    Write(String),
    /// An answer that was damaged or not the one asked for.
    Protocol(String),
}

impl core::fmt::Display for LinkError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            LinkError::Spawn(e) => write!(f, "QEMU could not be started: {e}"),
            LinkError::Timeout { waiting_for, after_s } => {
                write!(f, "timeout: no answer from the firmware to {waiting_for} within {after_s} s")
            }
            LinkError::Exited(e) => write!(f, "QEMU exited: {e}"),
            LinkError::Write(e) => write!(f, "writing to the firmware failed: {e}"),
            LinkError::Protocol(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for LinkError {}

/// A firmware running in QEMU, spoken to in frames.
pub struct Link {
    child: Child,
    stdin: Option<ChildStdin>,
    bytes: Receiver<Vec<u8>>,
    pending: Vec<u8>,
    at: usize,
    decoder: Decoder,
    stderr: std::sync::Arc<std::sync::Mutex<Vec<u8>>>,
    seq: u16,
    timeout: Duration,
}

impl Link {
    /// Start `firmware` (an ELF image) in QEMU.
    pub fn start(firmware: &Path, cfg: &QemuConfig) -> Result<Link, LinkError> {
        let mut child = Process::new(&cfg.qemu)
            .args(["-M", &cfg.machine, "-display", "none", "-nodefaults", "-monitor", "none"])
            .args(["-chardev", "stdio,id=link,signal=off", "-serial", "chardev:link"])
            .args(["-icount", "shift=0,align=off,sleep=off"])
            .arg("-kernel")
            .arg(firmware)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| LinkError::Spawn(format!("{}: {e}", cfg.qemu.display())))?;
        let mut out = child.stdout.take().expect("piped");
        let (tx, rx) = channel();
        thread::spawn(move || {
            let mut buf = [0u8; 4096];
            loop {
                match out.read(&mut buf) {
                    Ok(0) | Err(_) => break,
                    Ok(n) => {
                        if tx.send(buf[..n].to_vec()).is_err() {
                            break;
                        }
                    }
                }
            }
        });
        let stderr = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let mut err = child.stderr.take().expect("piped");
        let keep = stderr.clone();
        thread::spawn(move || {
            let mut buf = [0u8; 1024];
            while let Ok(n) = err.read(&mut buf) {
                if n == 0 {
                    break;
                }
                if let Ok(mut k) = keep.lock() {
                    k.extend_from_slice(&buf[..n]);
                }
            }
        });
        let stdin = child.stdin.take();
        Ok(Link {
            child,
            stdin,
            bytes: rx,
            pending: Vec::new(),
            at: 0,
            decoder: Decoder::new(),
            stderr,
            seq: 0,
            timeout: cfg.timeout,
        })
    }

    /// The next sequence number the host will use.
    pub fn seq(&self) -> u16 {
        self.seq
    }

    /// Encode a frame (the next sequence number) without sending it, as the
    /// buffer and its length; the caller may damage it to test the link,
    /// then [`Link::send_raw`].
    pub fn frame(&mut self, kind: u8, payload: &[u8]) -> ([u8; MAX_FRAME], usize) {
        let mut buf = [0u8; MAX_FRAME];
        let n = encode(kind, self.seq, payload, &mut buf).expect("messages fit a frame");
        self.seq = self.seq.wrapping_add(1);
        (buf, n)
    }

    /// Skip a sequence number (a frame lost on the way).
    pub fn skip(&mut self) {
        self.seq = self.seq.wrapping_add(1);
    }

    /// Write bytes to the firmware's UART.
    pub fn send_raw(&mut self, bytes: &[u8]) -> Result<(), LinkError> {
        let w = self.stdin.as_mut().ok_or_else(|| LinkError::Write("the link is closed".into()))?;
        w.write_all(bytes).and_then(|_| w.flush()).map_err(|e| LinkError::Write(e.to_string()))
    }

    /// Send one frame.
    pub fn send(&mut self, kind: u8, payload: &[u8]) -> Result<(), LinkError> {
        let (f, n) = self.frame(kind, payload);
        self.send_raw(&f[..n])
    }

    fn exited(&mut self) -> LinkError {
        let status = match self.child.try_wait() {
            Ok(Some(s)) => s.to_string(),
            _ => "its output closed".to_string(),
        };
        thread::sleep(Duration::from_millis(50));
        let err = self.stderr.lock().map(|e| String::from_utf8_lossy(&e).trim().to_string()).unwrap_or_default();
        let tail: String =
            err.lines().rev().take(3).collect::<Vec<_>>().into_iter().rev().collect::<Vec<_>>().join("; ");
        LinkError::Exited(if tail.is_empty() { status } else { format!("{status}: {tail}") })
    }

    /// The next event from the firmware (a frame, or a damaged one), waiting
    /// at most the timeout; `waiting_for` names what for, in the error (made
    /// only then: a flight calls this every sample).
    pub fn recv(&mut self, waiting_for: &dyn Fn() -> String) -> Result<Event, LinkError> {
        let deadline = Instant::now() + self.timeout;
        loop {
            while self.at < self.pending.len() {
                let b = self.pending[self.at];
                self.at += 1;
                if let Some(ev) = self.decoder.push(b) {
                    return Ok(ev);
                }
            }
            self.pending.clear();
            self.at = 0;
            let left = deadline.saturating_duration_since(Instant::now());
            match self.bytes.recv_timeout(left) {
                Ok(chunk) => self.pending = chunk,
                Err(RecvTimeoutError::Timeout) => {
                    return Err(LinkError::Timeout { waiting_for: waiting_for(), after_s: self.timeout.as_secs_f64() })
                }
                Err(RecvTimeoutError::Disconnected) => return Err(self.exited()),
            }
        }
    }

    /// The next whole frame, skipping nothing: a damaged answer is an error
    /// here (for requests outside a flight, where nothing can be held).
    pub fn recv_frame(&mut self, waiting_for: &str) -> Result<Frame, LinkError> {
        match self.recv(&|| waiting_for.to_string())? {
            Event::Frame(f) => Ok(f),
            other => {
                Err(LinkError::Protocol(format!("the firmware's answer to {waiting_for} was damaged ({other:?})")))
            }
        }
    }
}

impl Drop for Link {
    fn drop(&mut self) {
        self.stdin.take();
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
