//! Writing results: the all-or-nothing staging of an output folder, flight
//! CSVs, SVG figures, `table.json` / `table.md` and the report page.

mod adaptation;
mod csv;
mod figures;
mod page;
mod plot;
mod staging;
mod table;

pub use self::csv::{
    config_toml, number as csv_number, sample_values, write_flight_csv, BATTERY_COLUMNS, FLIGHT_COLUMNS,
};
pub use adaptation::{
    format_markdown as format_adaptation, format_summary as format_adaptation_summary, Adaptation, AdaptationFlight,
    AdaptationSummary, Versus, RISE_TOLERANCE_M,
};
pub use figures::{write_figures, write_group, PackTraces, Traces, MAX_PLOT_POINTS};
pub use page::{escape, page, write_tables, Provenance, COMMIT, VERSION};
pub use plot::{line_chart, line_chart_events, line_chart_sized, Series};
pub use staging::{abandon_staging, written_by_hexafly, Staged, MANIFEST};
pub use table::{
    format_learning, format_markdown as format_ablation, format_table, score, verdict, Ablation, AblationRow,
    LearningCurve, Table, CRITERION, PAPER_TABLE,
};
