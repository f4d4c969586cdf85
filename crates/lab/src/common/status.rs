//! How a flight ended.

/// How a flight ended, as `table.json`, the CSVs and the tables spell it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FlightStatus {
    /// Flew the whole duration.
    #[default]
    Ok,
    /// The plant ended the flight: the ground touched without gear, a
    /// touchdown too fast, the body on the ground or tipped over.
    Crashed,
    /// The state became non-finite.
    Diverged,
    /// The controller's side ended the flight: a hardware-in-the-loop
    /// firmware stopped answering.
    Failed,
}

impl FlightStatus {
    /// The spelling: `ok`, `crashed`, `diverged`, `failed`.
    pub fn as_str(self) -> &'static str {
        match self {
            FlightStatus::Ok => "ok",
            FlightStatus::Crashed => "crashed",
            FlightStatus::Diverged => "diverged",
            FlightStatus::Failed => "failed",
        }
    }
}

impl core::fmt::Display for FlightStatus {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.as_str())
    }
}
