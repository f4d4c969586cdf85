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
