//! Errors of the lab: each says what to change.

use std::path::PathBuf;

/// A failure the user can fix (bad file, bad value) or an I/O failure.
#[derive(Debug, thiserror::Error)]
pub enum LabError {
    /// A data or scenario file with a problem at a place.
    #[error("{file}: line {line}, column {column}: {what}")]
    Data {
        /// The file.
        file: PathBuf,
        /// 1-based line.
        line: u64,
        /// 1-based column (or the column's name).
        column: String,
        /// What is wrong.
        what: String,
    },
    /// A file-level problem (missing, empty, unreadable).
    #[error("{file}: {what}")]
    File {
        /// The file.
        file: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// An invalid value: names the key and its allowed range.
    #[error("{0}")]
    Invalid(String),
    /// An output folder or file that cannot be written.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The path.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

/// Longest line of a message shown to the user, characters: a parser's
/// message quotes the offending line, which may be a megabyte long.
pub const MAX_MESSAGE_LINE: usize = 1000;

/// `message` with every line cut to [`MAX_MESSAGE_LINE`] characters, saying
/// how much was left out.
pub fn bounded_message(message: &str) -> String {
    let mut out = String::with_capacity(message.len().min(64 * MAX_MESSAGE_LINE));
    for (i, line) in message.split('\n').enumerate() {
        if i > 0 {
            out.push('\n');
        }
        match line.char_indices().nth(MAX_MESSAGE_LINE) {
            Some((cut, _)) => {
                out.push_str(&line[..cut]);
                out.push_str(&format!("… ({} more characters)", line[cut..].chars().count()));
            }
            None => out.push_str(line),
        }
    }
    out
}

/// Largest scenario or campaign file read, bytes (1 MiB).
pub const MAX_CONFIG_BYTES: u64 = 1 << 20;
/// Largest reference CSV read, bytes (64 MiB).
pub const MAX_TABLE_BYTES: u64 = 64 << 20;
/// Largest `learn` data file read, bytes (1 GiB).
pub const MAX_DATA_BYTES: u64 = 1 << 30;

/// Read a regular file of at most `cap` bytes as UTF-8 text. A FIFO, a
/// device or a folder is refused before it is opened for reading (a FIFO
/// would block); the read stops one byte past the cap, so an endless file
/// costs no more than the cap.
pub fn read_capped(path: &std::path::Path, cap: u64) -> Result<String, LabError> {
    use std::io::Read;
    let file_err = |what: String| LabError::File { file: path.to_path_buf(), what };
    let too_big = || file_err(format!("is larger than the {} limit", short_bytes(cap)));
    let (f, _) = open_capped(path, cap)?;
    let mut bytes = Vec::new();
    f.take(cap + 1).read_to_end(&mut bytes).map_err(|e| file_err(format!("cannot read: {e}")))?;
    if bytes.len() as u64 > cap {
        return Err(too_big());
    }
    String::from_utf8(bytes).map_err(|e| file_err(format!("is not UTF-8 text (byte {})", e.utf8_error().valid_up_to())))
}

/// `path` opened for reading if it is a regular file (a FIFO, a device or
/// a folder is refused before it is opened) of at most `cap` bytes, and its
/// size.
pub fn open_capped(path: &std::path::Path, cap: u64) -> Result<(std::fs::File, u64), LabError> {
    let file_err = |what: String| LabError::File { file: path.to_path_buf(), what };
    let meta = std::fs::metadata(path).map_err(|e| file_err(format!("cannot read: {e}")))?;
    if !meta.is_file() {
        return Err(file_err("is not a regular file".into()));
    }
    if meta.len() > cap {
        return Err(file_err(format!("is larger than the {} limit", short_bytes(cap))));
    }
    let f = std::fs::File::open(path).map_err(|e| file_err(format!("cannot read: {e}")))?;
    Ok((f, meta.len()))
}

/// SHA-256 of `bytes` in lower-case hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// SHA-256 of the file at `path` (read whole), as [`sha256_hex`] writes it.
pub fn sha256_file(path: &std::path::Path) -> std::io::Result<String> {
    std::fs::read(path).map(|b| sha256_hex(&b))
}

/// Whether `s` is a SHA-256 as [`sha256_hex`] writes it: 64 lower-case
/// hexadecimal digits.
pub fn is_sha256_hex(s: &str) -> bool {
    s.len() == 64 && s.bytes().all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b))
}

fn short_bytes(n: u64) -> String {
    match n {
        n if n >= 1 << 30 && n % (1 << 30) == 0 => format!("{} GiB", n >> 30),
        n if n >= 1 << 20 && n % (1 << 20) == 0 => format!("{} MiB", n >> 20),
        n => format!("{n} bytes"),
    }
}

pub use hexafly_param::short;

#[cfg(test)]
mod message_tests {
    use super::*;

    #[test]
    fn long_lines_are_cut_and_say_how_much() {
        let long = "é".repeat(MAX_MESSAGE_LINE + 7);
        let m = bounded_message(&format!("a.toml: bad\n{long}\n  |  ^"));
        let lines: Vec<&str> = m.lines().collect();
        assert_eq!(lines[0], "a.toml: bad");
        assert_eq!(lines[1], format!("{}… (7 more characters)", "é".repeat(MAX_MESSAGE_LINE)));
        assert_eq!(lines[2], "  |  ^");
        assert_eq!(bounded_message("short\nlines"), "short\nlines");
    }
}
