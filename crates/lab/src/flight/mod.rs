//! Flying and measuring: the flight loop with its environment and
//! observers, the metrics of a flight (one row of `table.json`), and the
//! metrics of a long mission.

mod fly;
mod hil;
mod metrics;
mod mission;
mod stepper;

pub use fly::{fly, fly_until, nominal_hover, Flight, Observer, Sample};
pub use hil::{parse_injections, HilController, HilReport, Injection, InjectionKind, INSTRUCTIONS_PER_TICK};
pub use metrics::{
    fuzzy_share, median_u64, overshoot_pct, peak, phase_lag, rise_time, rmse, row, segment_metrics, settle_hold,
    settling_time, share_of, share_sums, undershoot_pct, window_rmse, Row, SegmentMetrics, SETTLING_BAND,
};
pub use mission::{
    format_markdown as format_missions, mission_row, mission_row_with, opt_cell, recovery_cell, settled_step_floor,
    AfterEvent, Event, EventMetrics, MissionRow, AFTER_EVENT_S, EVENT_WINDOWS, EVENT_WINDOW_S, RECOVERY_BAND_M,
    RECOVERY_HOLD_S, UNPLANNED_LANDING_M, WINDOW_S,
};
pub use stepper::{
    Environment, FlightConfig, Nominal, Outcome, Reward, RewardForm, Sensed, Step, Stepper, TrackingReward, Transition,
    MAX_FLIGHT_SAMPLES,
};
