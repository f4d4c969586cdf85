//! Development helper: the suite with parameters from environment variables.
use genefis::{GenefisParams, Growth, Pruning};
use hexafly_lab::learn::Setup;
fn env(name: &str) -> Option<f64> {
    std::env::var(name).ok().and_then(|v| v.parse().ok())
}
fn params(k: usize) -> GenefisParams<f64> {
    let mut p = GenefisParams::new(k);
    if let Some(v) = env("R_MAX") {
        p.r_max = v as usize;
    }
    if let Some(v) = env("COVERAGE") {
        p.coverage = v;
    }
    if let Some(v) = env("K_E") {
        p.k_e = Some(v);
    }
    if let Some(v) = env("SIGMA0") {
        p.sigma0 = v;
    }
    if let Some(v) = env("RES") {
        p.resolution = v;
    }
    if let Some(v) = env("EXT") {
        p.extrapolation = v;
    }
    if let Some(v) = env("VMAX_SD") {
        p.v_max = Some((v * v).powi(k as i32));
    }
    if let Some(v) = env("N_MIN") {
        p.n_min = v as u32;
    }
    if let Some(v) = env("WINDOW") {
        p.error_window = v as u32;
    }
    if env("PRUNE_OFF").is_some() {
        p.pruning = Pruning::Off;
    }
    if env("PAPER_GROWTH").is_some() {
        p.growth = Growth::PaperLiteral;
    }
    p
}
fn main() {
    let mut s = Setup { params, ..Setup::default() };
    if let Some(v) = env("DRIFT") {
        s.fwgrls.drift_ratio = v;
    }
    if let Some(v) = env("MEMORY") {
        s.fwgrls.drift_memory = v;
    }
    if env("NOREMAP").is_some() {
        s.remap = false;
    }
    let r = hexafly_lab::suite::run_with(&s).unwrap();
    print!("{}", hexafly_lab::suite::markdown(&r));
}
