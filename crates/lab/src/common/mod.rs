//! The bottom layer: the words every other layer uses. Errors, controller
//! kinds and their settings (the controller factory), references, flight
//! status. Nothing here flies or writes.

mod error;
mod kind;
mod range;
mod reference;
mod settings;
mod status;

pub use error::{
    bounded_message, is_sha256_hex, open_capped, read_capped, sha256_file, sha256_hex, short, LabError,
    MAX_CONFIG_BYTES, MAX_DATA_BYTES, MAX_MESSAGE_LINE, MAX_TABLE_BYTES,
};
pub use kind::ControllerKind;
pub use range::{in_range, Interval};
pub use reference::{MissionSegment, Reference, Segment, Wave, PAPER_REFERENCES};
pub use settings::{controller, table_text, Settings};
pub use status::FlightStatus;
