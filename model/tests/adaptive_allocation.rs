//! Adapting allocates nothing either: the closed loop with both estimators running.

use gimbal_model::adaptive::AdaptParams;
use gimbal_model::carrier::CarrierMotion;
use gimbal_model::closed_loop::ClosedLoop;
use gimbal_model::controller::FeedforwardMode;
use gimbal_model::scenario::PaperScenario;
mod counting;
use counting::allocations;

#[test]
fn adapting_allocates_nothing() {
    let adapt = AdaptParams { enabled: true, ..AdaptParams::default() };
    for mode in [FeedforwardMode::Reduced, FeedforwardMode::Proper, FeedforwardMode::Predictive] {
        let s = PaperScenario {
            ff_mode: mode,
            adapt,
            ff_coefficient_error: -1.0,
            omega_az_ref: 0.2,
            ..PaperScenario::paper(1.0)
        };
        let motion = s.motion();
        let refs = s.references();
        let mut cl = ClosedLoop::new(s.plant_params(), s.controller_params(), 0.0, &refs, &motion.at(0.0).0);
        let before = allocations();
        for k in 1..=400 {
            cl.advance(k as f64 * 0.0025, &refs, &motion).unwrap();
        }
        assert_eq!(allocations() - before, 0, "mode {mode:?} allocated");
        assert_ne!(cl.controller().estimates().el_a, 0.0, "the estimator ran");
    }
}
