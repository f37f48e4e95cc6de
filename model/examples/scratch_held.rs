use gimbal_model::carrier::{CarrierMotion, Held};
use gimbal_model::closed_loop::ClosedLoop;
use gimbal_model::controller::FeedforwardMode;
use gimbal_model::scenario::PaperScenario;
use std::time::Instant;
fn main() {
    let s = PaperScenario { ff_mode: FeedforwardMode::Reduced, ..PaperScenario::paper(100.0) };
    let motion = s.motion();
    let refs = s.references();
    let mut best = f64::INFINITY;
    let mut stats = None;
    for _ in 0..10 {
        let t0 = Instant::now();
        let mut cl = ClosedLoop::new(s.plant_params(), s.controller_params(), 0.0, &refs, &motion.at(0.0).0);
        for k in 0..20000u64 {
            let t = k as f64 * 0.005;
            let held = Held(motion.at(t).0);
            cl.advance((k + 1) as f64 * 0.005, &refs, &held).unwrap();
            std::hint::black_box(cl.plant().outputs(&held.0));
        }
        best = best.min(t0.elapsed().as_secs_f64());
        stats = Some(cl.plant().solver_stats());
    }
    println!("held: best {:.2} ms, {:?}", best * 1e3, stats.unwrap());
}
