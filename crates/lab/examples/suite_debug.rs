//! Development helper: inspect the rule base after one suite entry.
use hexafly_lab::learn::Setup;
fn main() {
    let which = std::env::args().nth(1).unwrap_or("mackey-glass-85".into());
    let b = hexafly_lab::suite::benchmarks().into_iter().find(|b| b.name == which).unwrap();
    let mut reg = Setup::default().regressor(b.train.inputs.len()).unwrap();
    for (t, (x, &y)) in b.train.x.iter().zip(&b.train.y).enumerate() {
        let (_, info) = reg.learn_one(x, y).unwrap();
        if info.added || info.pruned > 0 || info.made_room {
            if t < 400 || t % 50 == 0 {
                println!(
                    "t={t} rules={} added={} pruned={} room={} trig={}",
                    info.rules, info.added, info.pruned, info.made_room, info.triggered
                );
            }
        }
    }
    let m = reg.model();
    let rb = m.rule_base();
    let k = rb.inputs();
    for i in 0..m.len() {
        let inv = rb.inv_cov(i);
        let diag: Vec<String> = (0..k).map(|j| format!("{:.3}", 1.0 / inv[j * k + j].sqrt())).collect();
        println!(
            "rule {i}: c={:?} sd~[{}] lndet={:.2} N={} age={} util={:.4} w={:?}",
            rb.center(i).iter().map(|v| format!("{v:.2}")).collect::<Vec<_>>(),
            diag.join(","),
            rb.ln_det(i),
            rb.support(i),
            rb.age(i),
            rb.utility(i),
            genefis::Consequent::weights(m.learner(), i).iter().map(|v| format!("{v:.2}")).collect::<Vec<_>>()
        );
    }
    println!("ranges {:?}", reg.ranges().collect::<Vec<_>>());
}
