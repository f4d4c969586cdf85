//! The report page `index.html` of `hexafly reproduce` and `hexafly run`:
//! the metrics table with the best value of each column highlighted per
//! reference, every segment's step-response and tracking metrics, the
//! figures of each reference (altitude, error, collective, the
//! G-controller's command split and a strip of its rule count), what each
//! metric means, links to every data file, and how the page was made (the
//! command, the version and commit, and the parameters flown).

use super::adaptation::format_markdown as format_adaptation;
use super::csv::werr;
use super::table::format_markdown as format_ablation;
use super::table::{
    fmt_deg, fmt_opt, fmt_settle, format_learning, paper_cells, segment_cells, table_md, Table, CRITERION,
};
use crate::common::LabError;
use crate::flight::{format_missions, Row, AFTER_EVENT_S, RECOVERY_BAND_M, RECOVERY_HOLD_S, WINDOW_S};
use std::fmt::Write as _;
use std::path::Path;

/// The commit this build comes from (`unknown` outside a git checkout;
/// `-modified` when tracked files differed from it at build time).
pub const COMMIT: &str = env!("HEXAFLY_COMMIT");

/// `VERSION (commit COMMIT)`, as `hexafly --version` prints it.
pub const VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), " (commit ", env!("HEXAFLY_COMMIT"), ")");

/// How a page was made.
#[derive(Debug, Clone, Default)]
pub struct Provenance {
    /// The command that writes the same files.
    pub command: String,
    /// Parameter listings `(title, text)`, shown verbatim (TOML).
    pub parameters: Vec<(String, String)>,
}

/// `s` with `&`, `<`, `>` and `"` escaped for HTML text and attributes.
pub fn escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            _ => o.push(c),
        }
    }
    o
}

/// Percent-encode a file name for an `href`/`src` (a scenario name may
/// hold spaces or `#`).
fn href(name: &str) -> String {
    let mut o = String::new();
    for b in name.bytes() {
        if b.is_ascii_alphanumeric() || b"-_.~".contains(&b) {
            o.push(b as char);
        } else {
            let _ = write!(o, "%{b:02X}");
        }
    }
    o
}

const CSS: &str = "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}\
table{border-collapse:collapse;margin:0.5em 0 1em}td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}\
th{background:#f3f3f3}td.l,th.l{text-align:left}td{white-space:nowrap}td.best{font-weight:bold;background:#e3f4e3}\
td.paper{color:#666}img{width:100%;display:block;margin:0.3em 0}img.strip{width:100%}\
pre{background:#f7f7f7;padding:0.6em;overflow-x:auto;font-size:90%}dt{font-weight:bold;margin-top:0.4em}\
dd{margin-left:1.5em}.meta{color:#555;font-size:90%}code{background:#f3f3f3;padding:0 3px}";

/// A Markdown table (`| a | b |` rows, a `|---|` rule after the header) as
/// an HTML table, its first column left-aligned.
fn markdown_table(md: &str) -> String {
    let mut s = String::from("<table>\n");
    let mut header = true;
    for line in md.lines().map(str::trim).filter(|l| l.starts_with('|')) {
        let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        if cells.iter().all(|c| !c.is_empty() && c.chars().all(|ch| ch == '-' || ch == ':')) {
            header = false;
            continue;
        }
        let tag = if header { "th" } else { "td" };
        s.push_str("<tr>");
        for (i, c) in cells.iter().enumerate() {
            let class = if i == 0 { " class=\"l\"" } else { "" };
            let _ = write!(s, "<{tag}{class}>{}</{tag}>", escape(c));
        }
        s.push_str("</tr>\n");
    }
    s.push_str("</table>\n");
    s
}

/// The smallest value of a column over the `ok` rows of a group.
fn best(rows: &[&Row], pick: impl Fn(&Row) -> Option<f64>) -> Option<f64> {
    rows.iter()
        .filter(|r| r.status == crate::common::FlightStatus::Ok)
        .filter_map(|r| pick(r))
        .filter(|v| v.is_finite())
        .reduce(f64::min)
}

/// A cell, marked `best` when it shows the group's best value at the
/// digits shown (values that print the same are a tie, all marked).
fn cell(v: Option<f64>, best: Option<f64>, ok: bool, digits: usize, none: &str) -> String {
    match v {
        Some(x) => {
            let tie = best.is_some_and(|b| format!("{b:.digits$}") == format!("{x:.digits$}"));
            let class = if ok && tie { " class=\"best\"" } else { "" };
            format!("<td{class}>{x:.digits$}</td>")
        }
        None => format!("<td>{none}</td>"),
    }
}

fn metrics_table(s: &mut String, t: &Table, groups: &[String]) {
    s.push_str(
        "<table><tr><th class=\"l\">reference</th><th class=\"l\">controller</th><th>status</th><th>RMSE (m)</th>\
<th>max |e| (m)</th><th>rise (s)</th><th>settling (s)</th><th>overshoot (%)</th><th>IAE (m·s)</th>\
<th>effort</th><th>energy (J)</th><th>rules final/peak</th><th>paper RMSE</th><th>paper rise</th><th>paper settling</th></tr>\n",
    );
    for g in groups {
        let rows: Vec<&Row> = t.rows.iter().filter(|r| &r.reference == g).collect();
        let b_rmse = best(&rows, |r| Some(r.rmse_m));
        let b_max = best(&rows, |r| Some(r.max_abs_error_m));
        let b_rise = best(&rows, |r| r.rise_time_s);
        let b_set = best(&rows, |r| r.settling_time_s);
        // Overshoot only where the response reached the target: a flight
        // that never rose has no overshoot to be best at.
        let overshoot = |r: &Row| r.rise_time_s.map(|_| r.overshoot_pct);
        let b_os = best(&rows, overshoot);
        let b_iae = best(&rows, |r| Some(r.iae));
        let b_effort = best(&rows, |r| Some(r.effort));
        let b_energy = best(&rows, |r| Some(r.energy_j));
        for r in rows {
            let ok = r.status == crate::common::FlightStatus::Ok;
            let p = paper_cells(r).map_or("<td></td><td></td><td></td>".into(), |(a, b, c)| {
                format!("<td class=\"paper\">{a:.4}</td><td class=\"paper\">{b:.3}</td><td class=\"paper\">{c:.3}</td>")
            });
            let rules =
                if r.rules_peak == 0 { "—".to_string() } else { format!("{}/{}", r.rules_final, r.rules_peak) };
            let _ = writeln!(
                s,
                "<tr><td class=\"l\">{}</td><td class=\"l\">{}</td><td>{}</td>{}{}{}{}{}{}{}{}<td>{rules}</td>{p}</tr>",
                escape(&r.reference),
                escape(&r.controller),
                r.status,
                cell(Some(r.rmse_m), b_rmse, ok, 4, ""),
                cell(Some(r.max_abs_error_m), b_max, ok, 3, ""),
                cell(r.rise_time_s, b_rise, ok, 3, "—"),
                cell(r.settling_time_s, b_set, ok, 3, "not settled"),
                cell(overshoot(r), b_os, ok, 1, "— (never reached)"),
                cell(Some(r.iae), b_iae, ok, 3, ""),
                cell(Some(r.effort), b_effort, ok, 4, ""),
                cell(Some(r.energy_j), b_energy, ok, 1, ""),
            );
        }
    }
    s.push_str("</table>\n<p class=\"meta\">Best value of each column per reference in bold (among flights that did not crash; values that print the same are a tie, all bold; overshoot only for flights that reached 90 % of the step). Rise and settling are those of the first segment; on a moving reference they are the paper's definitions, kept for its Table II. The paper's numbers are for its plant, not ours.</p>\n");
}

fn segment_tables(s: &mut String, t: &Table) {
    let (tracks, steps): (Vec<_>, Vec<_>) =
        t.rows.iter().flat_map(|r| r.segments.iter().map(move |m| (r, m))).partition(|(_, m)| m.segment.tracking);
    if !steps.is_empty() {
        s.push_str("<h2 id=\"steps\">Step responses, every segment</h2>\n<table><tr><th class=\"l\">reference</th><th class=\"l\">segment</th><th class=\"l\">controller</th><th>RMSE (m)</th><th>rise (s)</th><th>peak time (s)</th><th>overshoot (%)</th><th>undershoot (%)</th><th>settling (s)</th><th>steady-state error (m)</th></tr>\n");
        for (r, m) in steps {
            s.push_str("<tr>");
            for (i, c) in segment_cells(r, m).iter().enumerate() {
                let class = if i < 3 { " class=\"l\"" } else { "" };
                let _ = write!(s, "<td{class}>{}</td>", escape(c));
            }
            s.push_str("</tr>\n");
        }
        s.push_str("</table>\n");
    }
    if !tracks.is_empty() {
        s.push_str("<h2 id=\"tracking\">Tracking</h2>\n<table><tr><th class=\"l\">reference</th><th class=\"l\">controller</th><th>RMSE (m)</th><th>max |e| (m)</th><th>phase lag (s)</th><th>phase lag (°)</th><th>rise, paper's (s)</th><th>settling, paper's (s)</th></tr>\n");
        for (r, m) in tracks {
            let _ = writeln!(
                s,
                "<tr><td class=\"l\">{}</td><td class=\"l\">{}</td><td>{:.4}</td><td>{:.3}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                escape(&r.reference),
                escape(&r.controller),
                m.rmse_m,
                m.max_abs_error_m,
                fmt_opt(m.phase_lag_s),
                fmt_deg(m.phase_lag_deg),
                fmt_opt(m.rise_time_s),
                fmt_settle(m.settling_time_s),
            );
        }
        s.push_str("</table>\n");
    }
}

const DEFINITIONS: &str = "<h2 id=\"definitions\">What the metrics mean</h2>\n<dl>\
<dt>e, RMSE, max |e|</dt><dd><code>e = h_d − h</code> at every controller sample; RMSE is its root mean square over the flight (or the segment), max |e| its largest magnitude.</dd>\
<dt>Segments</dt><dd>A step reference is measured per step: segment [start, end) from the previous level to the new one. Any other reference is one segment from 0 with its first peak as the target.</dd>\
<dt>Rise time</dt><dd>Time of the output's first crossing of 90 % of <code>target − from</code> minus that of 10 %, interpolated linearly between samples; — when it never gets there.</dd>\
<dt>Settling time</dt><dd>From the segment start, the earliest time after which |e| stays within 2 % of <code>|target − from|</code> to the end of the segment, interpolated; <em>not settled</em> when the response has not held the band for at least 1 s (a quarter of a shorter segment) before the segment ends.</dd>\
<dt>Overshoot, undershoot</dt><dd>The largest excursion past the target, and the largest move from the start level away from the target, in % of <code>|target − from|</code>.</dd>\
<dt>Peak time</dt><dd>Time from the segment start of the output's extreme beyond the target; — when it never passes the target.</dd>\
<dt>Steady-state error</dt><dd>Mean of e over the last 1 s of the segment (a quarter of a shorter one).</dd>\
<dt>Phase lag</dt><dd>For a moving reference: the delay τ that minimises the mean of <code>(h(t) − h_d(t − τ))²</code> over the second half of the flight, in seconds and in degrees of the reference's period (positive: the output lags).</dd>\
<dt>IAE, effort, energy</dt><dd><code>∫|e| dt</code>; mean |Δu| per controller sample; the rotors' shaft power integrated over the flight.</dd>\
<dt>Rules</dt><dd>The G-controller's rule count at the end and its peak.</dd>\
</dl>\n<p class=\"meta\">Where these differ from python-control's <code>step_info</code>: levels are the reference's (<code>from</code>, <code>target</code>), not the response's first and last values, so a response that settles at a wrong level is not settled; times are measured from the segment start; crossings are interpolated.</p>\n";

/// The page. `groups` are the references or scenario of the figures, in
/// order; `files` every data file the page links.
pub fn page(t: &Table, groups: &[String], title: &str, intro: &str, prov: &Provenance, files: &[String]) -> String {
    let title = escape(title);
    let mut s = format!(
        "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{title}</title><style>{CSS}</style></head><body>\n<h1>{title}</h1>\n<p>{}</p>\n<p class=\"meta\">Made by <code>{}</code> with hexafly {} (commit {}). Contents: <a href=\"#table\">table</a>",
        escape(intro),
        escape(&prov.command),
        env!("CARGO_PKG_VERSION"),
        escape(COMMIT),
    );
    for g in groups {
        let _ = write!(s, " · <a href=\"#fig-{}\">{}</a>", href(g), escape(g));
    }
    s.push_str(" · <a href=\"#definitions\">definitions</a> · <a href=\"#files\">files</a> · <a href=\"#parameters\">parameters</a></p>\n");
    s.push_str("<h2 id=\"table\">Metrics</h2>\n");
    let v = super::table::verdict(t);
    if !v.is_empty() {
        // The command line's verdict, on the page too.
        s.push_str("<p class=\"verdict\"><b>Verdict:</b> ");
        s.push_str(
            &v.lines()
                .map(|l| escape(&l.split_whitespace().collect::<Vec<_>>().join(" ")))
                .collect::<Vec<_>>()
                .join("; "),
        );
        s.push_str(".</p>\n");
    }
    metrics_table(&mut s, t, groups);
    segment_tables(&mut s, t);
    if let Some(a) = &t.ablation {
        s.push_str("<h2 id=\"ablation\">Ablation (RMSE, m)</h2>\n");
        s.push_str(&markdown_table(&format_ablation(a)));
        let _ = writeln!(
            s,
            "<p>Mean over {}: the rule base gains {:.1} % over the rule-base-off variant; told the true hover collective at every instant (oracle-trim), the rule-base-off variant gains {:.1} %. The rule-base share over the second halves of those flights together is {:.2}.</p>",
            escape(&CRITERION.join(", ")),
            100.0 * a.gain_over_rule_base_off,
            100.0 * a.oracle_trim_gain,
            a.pooled_share
        );
    }
    if let Some(l) = &t.learning {
        s.push_str("<h2 id=\"learning\">Learning</h2>\n<p>RMSE (m) per window: the 60 s triangle by period; the payload step (+50 % at 10 s) in 5 s windows from the step.</p>\n");
        s.push_str(&markdown_table(&format_learning(l)));
    }
    if let Some(a) = &t.adaptation {
        let _ = writeln!(
            s,
            "<h2 id=\"adaptation\">Adaptation</h2>\n<p>Long flights with events where a controller has to learn ({}), each controller with its one default parameter set. Recovery: the time until the error stays inside ±{} cm for {} s.</p>",
            escape(&a.flights.iter().map(|f| f.name.as_str()).collect::<Vec<_>>().join(", ")),
            a.recovery_band_m() * 100.0,
            RECOVERY_HOLD_S
        );
        s.push_str(&markdown_table(&format_adaptation(a)));
    }
    if let Some(m) = &t.missions {
        let _ = writeln!(
            s,
            "<h2 id=\"missions\">Mission</h2>\n<p>RMSE per {} s window, after each event (the next {} s), and the time until the error stays inside ±{} cm for {} s; energy drawn from the pack, final state of charge and fastest touchdown.</p>",
            WINDOW_S,
            AFTER_EVENT_S,
            RECOVERY_BAND_M * 100.0,
            RECOVERY_HOLD_S
        );
        s.push_str(&markdown_table(&format_missions(m)));
    }
    let battery = t.missions.as_ref().is_some_and(|m| m.iter().any(|r| r.final_soc.is_some()));
    for g in groups {
        let (gh, ge) = (href(g), escape(g));
        let _ = writeln!(s, "<h2 id=\"fig-{gh}\">{ge}</h2>");
        let mut kinds = vec![("altitude", "altitude"), ("error", "tracking error"), ("collective", "collective")];
        if battery {
            kinds.extend([("voltage", "pack voltage"), ("soc", "state of charge")]);
        }
        for (kind, what) in kinds {
            let _ = writeln!(s, "<img src=\"{gh}-{kind}.svg\" alt=\"{what}, {ge}\">");
        }
        if t.rows
            .iter()
            .any(|r| &r.reference == g && r.controller == crate::common::ControllerKind::GController.as_str())
        {
            let _ = writeln!(
                s,
                "<img src=\"{gh}-split.svg\" alt=\"G-controller command split, {ge}\">\n<img class=\"strip\" src=\"{gh}-rules.svg\" alt=\"G-controller rules, {ge}\">"
            );
        }
    }
    s.push_str(DEFINITIONS);
    s.push_str("<h2 id=\"files\">Files</h2>\n<ul>\n");
    for f in files {
        let _ = writeln!(s, "<li><a href=\"{}\">{}</a></li>", href(f), escape(f));
    }
    s.push_str("</ul>\n<p class=\"meta\">Flight CSV columns carry their unit as a suffix: <code>_s</code> seconds, <code>_m</code> metres, <code>_mps</code> metres per second, <code>_w</code> watts; <code>u</code> and its parts are fractions of full thrust.</p>\n");
    s.push_str("<h2 id=\"parameters\">Parameters</h2>\n");
    for (what, text) in &prov.parameters {
        let _ = writeln!(s, "<h3>{}</h3>\n<pre>{}</pre>", escape(what), escape(text));
    }
    s.push_str("</body></html>\n");
    s
}

/// Write `table.json`, `table.md` and the report page `index.html`
/// (see [`page`]), which links every CSV of `table`'s rows.
pub fn write_tables(
    out: &Path,
    table: &Table,
    groups: &[String],
    title: &str,
    intro: &str,
    prov: &Provenance,
) -> Result<(), LabError> {
    let json = serde_json::to_string_pretty(table).expect("table serialises");
    // Timings differ from run to run: their own file, so that table.json is
    // the same for the same inputs.
    let timings: Vec<serde_json::Value> = table
        .rows
        .iter()
        .map(|r| serde_json::json!({"reference": r.reference, "controller": r.controller, "step_ns_median": r.step_ns_median}))
        .collect();
    let timings = serde_json::to_string_pretty(&serde_json::json!({ "rows": timings })).expect("timings serialise");
    let mut files = vec!["table.json".to_string(), "table.md".to_string(), "timings.json".to_string()];
    files.extend(table.rows.iter().map(|r| format!("{}-{}.csv", r.reference, r.controller)));
    let page = page(table, groups, title, intro, prov, &files);
    for (name, text) in
        [("table.json", json), ("table.md", table_md(table)), ("timings.json", timings), ("index.html", page)]
    {
        let path = out.join(name);
        std::fs::write(&path, text).map_err(werr(&path))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn markdown_tables_become_html_tables() {
        let h = markdown_table("| a | b |\n|---|---|\n| x<y | 1 |\n");
        assert_eq!(h, "<table>\n<tr><th class=\"l\">a</th><th>b</th></tr>\n<tr><td class=\"l\">x&lt;y</td><td>1</td></tr>\n</table>\n");
    }

    #[test]
    fn best_marks_ties_at_the_digits_shown_and_never_a_crash() {
        assert!(cell(Some(1.0004), Some(1.0001), true, 3, "").contains("best"), "1.000 and 1.000 tie");
        assert!(!cell(Some(1.0016), Some(1.0001), true, 3, "").contains("best"));
        assert!(!cell(Some(1.0), Some(1.0), false, 3, "").contains("best"), "a crashed flight is never best");
        assert_eq!(cell(None, Some(1.0), true, 1, "— (never reached)"), "<td>— (never reached)</td>");
    }

    #[test]
    fn names_are_escaped_and_encoded() {
        assert_eq!(escape("<a & \"b\">"), "&lt;a &amp; &quot;b&quot;&gt;");
        assert_eq!(href("my run #1-g.csv"), "my%20run%20%231-g.csv");
    }
}
