//! The shipped gains are what the searches find (`hexafly tune ...`).
//! A few minutes of CPU in release, so not part of the default run:
//! `cargo test --release -p hexafly-lab --test searches -- --ignored`.

use hexafly_control::{GControllerParams, PidGains};
use hexafly_lab::experiment::tune::{
    ardupilot_point, px4_point, search, search_autopilot, search_g, Autopilot, GVariant, Target,
};

#[test]
#[ignore = "a minute of CPU; run after changing the plant, a controller or the metrics"]
fn the_shipped_gains_are_what_the_searches_find() {
    let (paper, _) = search(Target::PaperPid);
    assert_eq!((paper.kp, paper.ki, paper.kd), (PidGains::PAPER.kp, PidGains::PAPER.ki, PidGains::PAPER.kd));
    let (tuned, _) = search(Target::MinItae);
    assert_eq!((tuned.kp, tuned.ki, tuned.kd), (PidGains::TUNED.kp, PidGains::TUNED.ki, PidGains::TUNED.kd));
    let ([a1, a2, g0], _) = search_g(GVariant::Full);
    let d = GControllerParams::default();
    assert_eq!([a1, a2, g0], [d.alpha_max[0], d.alpha_max[1], d.smc.g0]);
    let (off, _) = search_g(GVariant::NoRules);
    assert_eq!(off, hexafly_control::NO_RULES_ALPHA_MAX);
    let hover = hexafly_lab::flight::nominal_hover().unwrap();
    let (x, _) = search_autopilot(Autopilot::Px4);
    assert_eq!(px4_point(x, hover), Some(hexafly_control::Px4Params::searched()));
    let (x, _) = search_autopilot(Autopilot::ArduPilot);
    assert_eq!(ardupilot_point(x), Some(hexafly_control::ArduPilotParams::searched()));
}
