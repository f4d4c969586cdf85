//! A CSV reference file of `t,h` rows.

use crate::common::{read_capped, short, LabError, MAX_TABLE_BYTES};
use std::path::Path;

/// Read `t,h` rows (header optional) from a CSV reference file.
pub fn load_table(path: &Path) -> Result<Vec<(f64, f64)>, LabError> {
    parse_table(&read_capped(path, MAX_TABLE_BYTES)?, path)
}

/// [`load_table`] on text already read; `path` names it in messages.
pub fn parse_table(text: &str, path: &Path) -> Result<Vec<(f64, f64)>, LabError> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line_no = i as u64 + 1;
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        if line.trim().is_empty() {
            continue;
        }
        if cells.len() != 2 {
            return Err(LabError::Data {
                file: path.to_path_buf(),
                line: line_no,
                column: "1".into(),
                what: format!("expected two fields `t,h`, found {}", cells.len()),
            });
        }
        let numbers: Vec<Option<f64>> = cells.iter().map(|c| c.parse::<f64>().ok()).collect();
        // A header is a first row whose fields are all names (`t,h`); a row
        // with a number in it is data (`2.5,hello` is a bad row, not a
        // header). `nan` or `inf` is a number, and refused below.
        if i == 0 && numbers.iter().all(Option::is_none) {
            continue;
        }
        let parsed: Vec<Option<f64>> = numbers.iter().map(|v| v.filter(|v| v.is_finite())).collect();
        match (parsed[0], parsed[1]) {
            (Some(t), Some(h)) => {
                for (col, v, lo, hi) in [("1 (t)", t, 0.0, MAX_TABLE_TIME), ("2 (h)", h, -MAX_ALTITUDE, MAX_ALTITUDE)] {
                    if !(lo..=hi).contains(&v) {
                        return Err(LabError::Data {
                            file: path.to_path_buf(),
                            line: line_no,
                            column: col.into(),
                            what: format!("should be in [{}, {}], but is {}", short(lo), short(hi), short(v)),
                        });
                    }
                }
                if let Some(&(tp, _)) = out.last() {
                    if t <= tp {
                        return Err(LabError::Data {
                            file: path.to_path_buf(),
                            line: line_no,
                            column: "1 (t)".into(),
                            what: format!("times must increase, but {t} follows {tp}"),
                        });
                    }
                }
                out.push((t, h));
            }
            (a, _) => {
                let j = usize::from(a.is_some());
                let cell: String = cells[j].chars().take(40).collect();
                let what = if cell.contains('"') {
                    format!("`{cell}` is not a number: a reference table holds plain `t,h` numbers, without quotes")
                } else {
                    format!("`{cell}` is not a finite number")
                };
                return Err(LabError::Data {
                    file: path.to_path_buf(),
                    line: line_no,
                    column: if j == 0 { "1 (t)".into() } else { "2 (h)".into() },
                    what,
                });
            }
        }
    }
    if out.is_empty() {
        return Err(LabError::File { file: path.to_path_buf(), what: "holds no `t,h` rows".into() });
    }
    Ok(out)
}

/// Largest |altitude| of any reference, m (relative to the start).
pub const MAX_ALTITUDE: f64 = 1000.0;
/// Largest time in a reference table, s.
pub const MAX_TABLE_TIME: f64 = 1e6;
