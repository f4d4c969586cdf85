//! Train GENEFIS on a data stream (here a generated one, as `hexafly learn`
//! would read from a CSV) in one pass, then score it frozen on later data:
//! `cargo run --release -p hexafly-lab --example learn_csv`.

use genefis::{FwgrlsParams, GenefisParams, Regressor, Scaling};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // y = sin(x1) + x1 x2, a stream of 3000 samples to learn and 500 to test.
    let sample = |i: usize| {
        let (a, b) = ((i as f64 * 0.37).sin() * 2.0, (i as f64 * 0.11).cos());
        ([a, b], a.sin() + a * b)
    };
    let mut model = Regressor::<f64>::new(GenefisParams::new(2), FwgrlsParams::default(), Scaling::Online)?;
    for i in 0..3000 {
        let (x, y) = sample(i);
        model.learn_one(&x, y)?;
    }
    let mut se = 0.0;
    for i in 3000..3500 {
        let (x, y) = sample(i);
        se += (model.predict(&x)? - y).powi(2);
    }
    println!("{} rules, frozen test RMSE {:.4}", model.model().len(), (se / 500.0).sqrt());
    Ok(())
}
