//! Development helper: the drift stream's windowed prequential error.
use hexafly_lab::learn::Setup;
fn main() {
    let d = hexafly_lab::suite::drift();
    let mut s = Setup::default();
    if let Ok(v) = std::env::var("DRIFT") {
        s.fwgrls.drift_ratio = v.parse().unwrap();
    }
    let mut reg = s.regressor(2).unwrap();
    let mut acc = 0.0;
    for (i, (x, &y)) in d.x.iter().zip(&d.y).enumerate() {
        let (p, info) = reg.learn_one(x, y).unwrap();
        acc += (y - p).powi(2);
        if info.added || info.pruned > 0 {
            if i > 4900 && i < 6000 {
                println!("  t={i} added={} pruned={} rules={}", info.added, info.pruned, info.rules);
            }
        }
        if (i + 1) % 250 == 0 {
            println!(
                "{:5}: rmse {:.4} rules {} resets {}",
                i + 1,
                (acc / 250.0f64).sqrt(),
                reg.model().len(),
                reg.model().counts().drifts
            );
            acc = 0.0;
        }
    }
}
