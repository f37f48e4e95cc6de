//! The hot path allocates nothing: advancing the closed loop, the plant and the controller.

use gimbal_model::carrier::{CarrierMotion, Held};
use gimbal_model::closed_loop::ClosedLoop;
use gimbal_model::controller::FeedforwardMode;
use gimbal_model::scenario::PaperScenario;
mod counting;
use counting::allocations;

#[test]
fn advancing_the_closed_loop_allocates_nothing() {
    for mode in [FeedforwardMode::Off, FeedforwardMode::Proper, FeedforwardMode::Predictive] {
        let s = PaperScenario { ff_mode: mode, ..Default::default() };
        let motion = s.motion();
        let refs = s.references();
        let mut cl = ClosedLoop::new(s.plant_params(), s.controller_params(), 0.0, &refs, &motion.at(0.0).0);
        let before = allocations();
        for k in 1..=2000 {
            let t = k as f64 * 0.0005;
            cl.advance(t, &refs, &motion).unwrap();
            cl.advance(t + 0.0005, &refs, &Held(motion.at(t).0)).unwrap();
        }
        assert_eq!(allocations() - before, 0, "mode {mode:?} allocated");
    }
}
