//! Learn a CSV stream with GENEFIS in one pass, then score it frozen on
//! the rows after it, as `hexafly learn` does:
//!
//! ```text
//! cargo run --release --example learn_csv -- data.csv   # header row, target last
//! cargo run --release --example learn_csv               # writes and reads a demo CSV
//! ```
//!
//! The first 80 % of the rows train (predict, then learn, each), the rest
//! test with the model frozen.

use hexafly_lab::learn::{evaluate, load_csv, Setup};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = match std::env::args_os().nth(1) {
        Some(p) => PathBuf::from(p),
        None => {
            // y = sin(x1) + x1 x2 on 3500 rows, written as a user's file would be.
            let p = std::env::temp_dir().join(format!("hexafly-learn-csv-{}.csv", std::process::id()));
            let mut text = String::from("x1,x2,y\n");
            for i in 0..3500 {
                let (a, b) = ((i as f64 * 0.37).sin() * 2.0, (i as f64 * 0.11).cos());
                text += &format!("{a},{b},{}\n", a.sin() + a * b);
            }
            std::fs::write(&p, text)?;
            println!("no file given: wrote and read the demo stream {}", p.display());
            p
        }
    };
    let data = load_csv(&path, None)?;
    let cut = data.y.len() * 4 / 5;
    let (train, test) = (data.slice(0..cut), data.slice(cut..data.len()));
    let s = evaluate(&Setup::default(), &train, Some(&test))?;
    println!("file            {} ({} → {})", path.display(), data.inputs.join(", "), data.target);
    println!("rows            {} train, {} test", s.samples_train, s.samples_test);
    println!(
        "frozen test     RMSE {:.4}, NDEI {:.4}",
        s.rmse_frozen.unwrap_or(f64::NAN),
        s.ndei_frozen.unwrap_or(f64::NAN)
    );
    println!("prequential     NDEI {:.4} over the training rows", s.ndei_prequential_train);
    println!("rules           {} at the end, {} at most", s.rules_final, s.rules_peak);
    for w in &s.warnings {
        println!("warning         {w}");
    }
    Ok(())
}
