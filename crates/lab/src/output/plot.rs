//! SVG figures with plotters' SVG backend. Text is emitted as SVG `<text>`
//! (no system fonts are read); the browser renders it.

use crate::common::LabError;
use plotters::prelude::*;
use std::path::Path;

/// One line of a figure.
pub struct Series<'a> {
    /// Legend label.
    pub label: &'a str,
    /// Points `(t, y)`.
    pub points: Vec<(f64, f64)>,
    /// Colour index into the palette.
    pub colour: usize,
    /// Dashed (for the reference).
    pub dashed: bool,
}

const PALETTE: [RGBColor; 11] = [
    RGBColor(0, 0, 0),
    RGBColor(214, 39, 40),
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// A y tick with the decimals its axis needs, and never `-0.0`.
fn tick(v: f64, span: f64) -> String {
    let d = if span > 0.0 && span.is_finite() { (-(span / 10.0).log10().floor()).clamp(0.0, 6.0) as usize } else { 1 };
    let s = format!("{v:.d$}");
    match s.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => s,
    }
}

/// Each controller's colour, the same on every page: the controllers by
/// name first, then the others of a figure (ablation variants, configured
/// baselines) in order on the colours left.
pub fn colours(names: &[&str]) -> Vec<usize> {
    const FIXED: [&str; 6] = ["g-controller", "pid-paper", "pid-tuned", "px4", "ardupilot", "constant"];
    let fixed = |n: &str| FIXED.iter().position(|f| *f == n).map(|i| i + 1);
    let mut taken: Vec<usize> = names.iter().filter_map(|n| fixed(n)).collect();
    let mut next = FIXED.len() + 1;
    names
        .iter()
        .map(|n| {
            fixed(n).unwrap_or_else(|| {
                while taken.contains(&next) {
                    next += 1;
                }
                taken.push(next);
                next
            })
        })
        .collect()
}

/// Largest |value| drawn: beyond it the plotting library's tick
/// computation overflows (and at ±1.7e308 never ends), so points are
/// clamped to it and the caption says so.
pub const PLOT_LIMIT: f64 = 1e9;

/// Width of the figures, px, of which [`LEGEND_WIDTH`] is the legend panel.
pub const WIDTH: u32 = 900;
/// Width of the legend panel right of the plot: legends never cover data.
pub const LEGEND_WIDTH: u32 = 150;

/// A line chart of `series` against time, 420 px high, written to `path`.
pub fn line_chart(path: &Path, title: &str, y_label: &str, series: &[Series]) -> Result<(), LabError> {
    line_chart_sized(path, title, y_label, series, 420)
}

/// [`line_chart`] with a grey dotted vertical line and a label at each
/// event `(time, label)` (payload changes, faults, gusts).
pub fn line_chart_events(
    path: &Path,
    title: &str,
    y_label: &str,
    series: &[Series],
    events: &[(f64, String)],
) -> Result<(), LabError> {
    draw(path, title, y_label, series, 420, events)
}

/// A line chart of `series` against time, `height` px high. The legend sits
/// in its own panel right of the plot; dashed series (the reference) are
/// drawn after the solid ones, on top of them.
pub fn line_chart_sized(
    path: &Path,
    title: &str,
    y_label: &str,
    series: &[Series],
    height: u32,
) -> Result<(), LabError> {
    draw(path, title, y_label, series, height, &[])
}

fn draw(
    path: &Path,
    title: &str,
    y_label: &str,
    series: &[Series],
    height: u32,
    events: &[(f64, String)],
) -> Result<(), LabError> {
    let werr = |e: String| LabError::Write { path: path.to_path_buf(), source: std::io::Error::other(e) };
    let clamp = |(x, y): (f64, f64)| (x.clamp(-PLOT_LIMIT, PLOT_LIMIT), y.clamp(-PLOT_LIMIT, PLOT_LIMIT));
    let clamped = series.iter().flat_map(|s| &s.points).any(|&(x, y)| x.abs() > PLOT_LIMIT || y.abs() > PLOT_LIMIT);
    let title = if clamped { format!("{title} (values beyond ±1e9 clamped)") } else { title.to_string() };
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for s in series {
        for &p in &s.points {
            let (x, y) = clamp(p);
            if x.is_finite() && y.is_finite() {
                x0 = x0.min(x);
                x1 = x1.max(x);
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
        }
    }
    if x0 > x1 {
        // No finite point at all: an empty unit frame.
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    if x0 >= x1 {
        x1 = x0 + 1.0;
    }
    // Time axes end on a whole second, so that a flight's last sample
    // (19.99 s) ticks to its end (20 s) as the reference does.
    if x1 > 1.0 {
        x1 = x1.ceil();
    }
    let pad = ((y1 - y0) * 0.08).max(0.1);
    let (y0, y1) = (y0 - pad, y1 + pad);
    let root = SVGBackend::new(path, (WIDTH, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| werr(e.to_string()))?;
    let (plot, legend) = root.split_horizontally(WIDTH - LEGEND_WIDTH);
    let compact = height < 300;
    let mut chart = ChartBuilder::on(&plot)
        .caption(&title, ("sans-serif", if compact { 16 } else { 20 }))
        .margin(if compact { 6 } else { 12 })
        .x_label_area_size(if compact { 28 } else { 36 })
        .y_label_area_size(56)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| werr(e.to_string()))?;
    let mut mesh = chart.configure_mesh();
    let span = y1 - y0;
    let y_tick = move |v: &f64| tick(*v, span);
    mesh.x_desc("time (s)").y_desc(y_label).y_label_formatter(&y_tick).light_line_style(RGBColor(235, 235, 235));
    if compact {
        mesh.y_labels(4);
    }
    mesh.draw().map_err(|e| werr(e.to_string()))?;
    let style_of = |s: &Series| {
        let colour = PALETTE[s.colour % PALETTE.len()];
        ShapeStyle { color: colour.to_rgba(), filled: false, stroke_width: 2 }
    };
    for pass in [false, true] {
        for s in series.iter().filter(|s| s.dashed == pass) {
            let pts = s.points.iter().copied().filter(|p| p.0.is_finite() && p.1.is_finite()).map(clamp);
            if s.dashed {
                chart.draw_series(DashedLineSeries::new(pts, 6, 4, style_of(s))).map_err(|e| werr(e.to_string()))?;
            } else {
                chart.draw_series(LineSeries::new(pts, style_of(s))).map_err(|e| werr(e.to_string()))?;
            }
        }
    }
    let marker = ShapeStyle { color: RGBColor(130, 130, 130).to_rgba(), filled: false, stroke_width: 1 };
    for (t, label) in events.iter().filter(|e| e.0.is_finite() && (x0..=x1).contains(&e.0)) {
        chart
            .draw_series(DashedLineSeries::new([(*t, y0), (*t, y1)], 2, 3, marker))
            .map_err(|e| werr(e.to_string()))?;
        chart
            .draw_series(std::iter::once(Text::new(
                label.clone(),
                (*t, y1),
                ("sans-serif", 11).into_font().color(&RGBColor(90, 90, 90)),
            )))
            .map_err(|e| werr(e.to_string()))?;
    }
    // The legend panel: one row per series, in the given order.
    let row = if compact { 18 } else { 22 };
    for (i, s) in series.iter().enumerate() {
        let y = 40 + i as i32 * row;
        let style = style_of(s);
        if s.dashed {
            legend.draw(&PathElement::new(vec![(8, y), (16, y)], style)).map_err(|e| werr(e.to_string()))?;
            legend.draw(&PathElement::new(vec![(20, y), (28, y)], style)).map_err(|e| werr(e.to_string()))?;
        } else {
            legend.draw(&PathElement::new(vec![(8, y), (28, y)], style)).map_err(|e| werr(e.to_string()))?;
        }
        legend
            .draw(&Text::new(s.label.to_string(), (34, y - 7), ("sans-serif", 14).into_font()))
            .map_err(|e| werr(e.to_string()))?;
    }
    root.present().map_err(|e| werr(e.to_string()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_and_flat_series_still_make_a_figure() {
        let dir = std::env::temp_dir().join(format!("hexafly-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let empty = [Series { label: "none", points: vec![], colour: 1, dashed: false }];
        line_chart(&dir.join("empty.svg"), "empty", "y", &empty).unwrap();
        let flat = [Series { label: "flat", points: vec![(0.0, 2.0), (1.0, 2.0)], colour: 1, dashed: false }];
        assert_eq!(tick(-0.0001, 1.0), "0.0");
        assert_eq!(tick(-0.25, 0.1), "-0.25");
        assert_eq!(tick(12.0, 40.0), "12");
        // One colour per controller, whatever the order and company.
        assert_eq!(colours(&["pid-tuned", "g-controller"]), [3, 1]);
        assert_eq!(colours(&["g-controller", "pid-paper", "pid-tuned", "px4"]), [1, 2, 3, 4]);
        assert_eq!(colours(&["rule-base-off", "g-controller", "one-rule"]), [7, 1, 8]);
        line_chart(&dir.join("flat.svg"), "flat", "y", &flat).unwrap();
        let svg = std::fs::read_to_string(dir.join("flat.svg")).unwrap();
        assert!(svg.contains("<svg") && svg.contains("flat"));
    }

    #[test]
    fn events_are_drawn_as_labelled_markers() {
        let dir = std::env::temp_dir().join(format!("hexafly-plot-ev-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let s = [Series { label: "h", points: vec![(0.0, 0.0), (10.0, 1.0)], colour: 1, dashed: false }];
        let ev = [(4.0, "payload 1 kg".to_string()), (99.0, "outside".to_string())];
        line_chart_events(&dir.join("ev.svg"), "ev", "h", &s, &ev).unwrap();
        let svg = std::fs::read_to_string(dir.join("ev.svg")).unwrap();
        assert!(svg.contains("payload 1 kg") && !svg.contains("outside"));
    }

    /// Values near ±f64::MAX once made the tick computation loop forever.
    #[test]
    fn huge_values_are_clamped_and_said_so() {
        let dir = std::env::temp_dir().join(format!("hexafly-plot-huge-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let points = vec![(0.0, 1.7e308), (1.0, -1.7e308), (2.0, 0.0)];
        line_chart(&dir.join("huge.svg"), "huge", "h", &[Series { label: "h", points, colour: 1, dashed: false }])
            .unwrap();
        let svg = std::fs::read_to_string(dir.join("huge.svg")).unwrap();
        assert!(svg.contains("clamped"));
    }
}
