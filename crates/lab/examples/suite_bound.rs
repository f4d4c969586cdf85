//! Development helper: frozen NDEI with the learned premises and
//! consequents fitted offline (global least squares and per-rule weighted LS).
use hexafly_lab::learn::Setup;
fn main() {
    for b in hexafly_lab::suite::benchmarks() {
        let mut reg = Setup::default().regressor(b.train.inputs.len()).unwrap();
        for (x, &y) in b.train.x.iter().zip(&b.train.y) {
            reg.learn_one(x, y).unwrap();
        }
        let k = b.train.inputs.len();
        let r = reg.model().len();
        let p = (k + 1) * r;
        let ranges: Vec<(f64, f64)> = reg.ranges().collect();
        let feats = |reg: &mut genefis::Regressor<f64>, x: &[f64]| -> Vec<f64> {
            reg.predict(x).unwrap();
            let lam = reg.model().firing().to_vec();
            let z: Vec<f64> = x.iter().zip(&ranges).map(|(v, (lo, hi))| 2.0 * (v - lo) / (hi - lo) - 1.0).collect();
            let mut f = Vec::with_capacity(p);
            for l in &lam {
                f.push(*l);
                for zj in &z {
                    f.push(l * zj);
                }
            }
            f
        };
        let n = b.train.y.len();
        let rows: Vec<Vec<f64>> = b.train.x.iter().map(|x| feats(&mut reg, x)).collect();
        let a = nalgebra::DMatrix::from_fn(n, p, |i, j| rows[i][j]);
        let y = nalgebra::DVector::from_column_slice(&b.train.y);
        let w = a.clone().svd(true, true).solve(&y, 1e-9).unwrap();
        let te: Vec<(f64, f64)> = b
            .test
            .x
            .iter()
            .zip(&b.test.y)
            .map(|(x, &t)| {
                let f = feats(&mut reg, x);
                (t, f.iter().zip(w.iter()).map(|(a, b)| a * b).sum())
            })
            .collect();
        let frozen: Vec<(f64, f64)> =
            b.test.x.iter().zip(&b.test.y).map(|(x, &t)| (t, reg.predict(x).unwrap())).collect();
        println!(
            "{}: rules {r}, frozen {:.4}, global LS on these premises {:.4}",
            b.name,
            hexafly_lab::learn::ndei(&frozen),
            hexafly_lab::learn::ndei(&te)
        );
    }
}
