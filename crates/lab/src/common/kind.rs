//! The controllers a flight can fly, by name: the one list of them. The
//! serde spelling (`g-controller`, `pid-paper`, `pid-tuned`, `px4`,
//! `constant`) is the one scenario files, `table.json` and the CSVs use.

use serde::{Deserialize, Serialize};

/// A controller kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControllerKind {
    /// The G-controller (GENEFIS rule base, sliding-mode consequents).
    GController,
    /// A PID matched to the paper's PID response.
    PidPaper,
    /// A PID with feed-forward, searched on the table's criterion.
    PidTuned,
    /// PX4's altitude path with its hover-thrust estimator.
    Px4,
    /// ArduCopter's altitude controller with hover-throttle learning.
    Ardupilot,
    /// A fixed collective (the hover feed-forward unless set).
    Constant,
}

impl ControllerKind {
    /// Every kind, in the order of the tables.
    pub const ALL: [ControllerKind; 6] =
        [Self::GController, Self::PidPaper, Self::PidTuned, Self::Px4, Self::Ardupilot, Self::Constant];
    /// The four of the paper's table, flown by default.
    pub const PAPER_TABLE: [ControllerKind; 4] = [Self::GController, Self::PidPaper, Self::PidTuned, Self::Px4];

    /// The name, as files spell it.
    pub const fn as_str(self) -> &'static str {
        match self {
            Self::GController => "g-controller",
            Self::PidPaper => "pid-paper",
            Self::PidTuned => "pid-tuned",
            Self::Px4 => "px4",
            Self::Ardupilot => "ardupilot",
            Self::Constant => "constant",
        }
    }

    /// Every name, comma-separated (for messages).
    pub fn names() -> String {
        Self::ALL.map(Self::as_str).join(", ")
    }
}

impl core::fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl core::str::FromStr for ControllerKind {
    type Err = String;

    /// A name, or a message that lists the names.
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL.into_iter().find(|k| k.as_str() == s).ok_or_else(|| format!("should be one of {}", Self::names()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_through_serde_and_from_str() {
        for k in ControllerKind::ALL {
            let json = serde_json::to_string(&k).unwrap();
            assert_eq!(json, format!("\"{}\"", k.as_str()));
            assert_eq!(serde_json::from_str::<ControllerKind>(&json).unwrap(), k);
            assert_eq!(k.as_str().parse::<ControllerKind>().unwrap(), k);
        }
        assert_eq!(
            "lqr".parse::<ControllerKind>().unwrap_err(),
            "should be one of g-controller, pid-paper, pid-tuned, px4, ardupilot, constant"
        );
    }
}
