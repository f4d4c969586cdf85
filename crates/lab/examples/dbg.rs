use hexafly_lab::flight::*;
struct P;
impl Observer for P {
    fn observe(&mut self, s: &Sample, _t: &hexafly_control::Telemetry, v: &hexafly_sim::Vehicle) {
        if s.t > 14.0 && ((s.t * 100.0).round() as i64) % 10 == 0 || s.t > 15.25 {
            let st = v.plant().state();
            println!("t {:.2} h {:.3} u {:.3} eul {:?} rates {:?} vel {:?} om {:?}", s.t, s.h, s.u, st.euler().as_slice(), st.rates.as_slice(), st.vel.as_slice(), st.omega.map(|x| x.round()));
        }
    }
}
fn main() {
    let c = hexafly_lab::campaign::Campaign::load(std::path::Path::new("../../scenarios/campaign.toml")).unwrap();
    let (scn, _) = c.draw(2026, 125).unwrap();
    let u_ff = scn.feed_forward();
    let mut ctl = hexafly_lab::reproduce::controller("px4", u_ff).unwrap();
    let mut env = scn.environment();
    let r = fly(&scn.flown, &scn.config, &scn.reference, ctl.as_mut(), &mut env, &mut [&mut P]);
    println!("{:?}", r.err());
}
