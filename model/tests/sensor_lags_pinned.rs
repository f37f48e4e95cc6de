//! The sensors' low-passes in the closed loop, pinned: the paper's run with the typical
//! sensors and both bandwidths on hashes to the value recorded at commit 03f208c, before the
//! low-passes' factors were taken once per sample interval instead of at every grid point, and
//! re-pinned (0xa3147e72d848c9ef before) when the armature transient began to carry the
//! bristle's part of its mode (issue 31): the azimuth starts from rest, creeping, so its
//! integration steps changed. With that change left out, the run still hashed as recorded
//! after the accelerometer's low-pass stopped stopping the plant (the gyro's still does).

use gimbal_model::carrier::CarrierMotion;
use gimbal_model::closed_loop::{ClosedLoop, References};
use gimbal_model::controller::{ControllerParams, FeedforwardMode};
use gimbal_model::params::PlantParams;
use gimbal_model::sensors::SensorParams;
use gimbal_model::signals::{Chirp, VerticalVibration};

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

#[test]
fn a_run_through_both_low_passes_keeps_its_recorded_bits() {
    let motion = VerticalVibration { g: 9.81, signal: Chirp::paper(1.0) };
    let sensors = SensorParams { seed: 3, gyro_bandwidth: 200.0, ..SensorParams::typical() };
    let params = ControllerParams { sensors, ff_mode: FeedforwardMode::Reduced, ..Default::default() };
    let refs = References { omega_az: 0.05, omega_el: 0.2, ..Default::default() };
    let mut cl = ClosedLoop::new(PlantParams::default(), params, 0.0, &refs, &motion.at(0.0).0);
    let mut h = FNV_OFFSET;
    let mut eat = |x: f64| {
        for b in x.to_bits().to_le_bytes() {
            h = (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3);
        }
    };
    for k in 1..=200 {
        cl.advance(k as f64 * 0.005, &refs, &motion).unwrap();
        let c = cl.command();
        for x in [c.u_az, c.u_el, c.u_ff_az, c.u_ff_el, c.u_fb_az, c.u_fb_el] {
            eat(x);
        }
        for x in cl.plant().state().iter() {
            eat(*x);
        }
        let l = cl.sampler().lags().expect("bandwidth on: the loop integrates the low-passes");
        for x in [l.gyro_az.y, l.gyro_el.y, l.acc[0].y, l.acc[1].y, l.acc[2].y] {
            eat(x);
        }
    }
    println!("sensor lags run: {h:016x}");
    assert_eq!(h, 0x85c3_8234_5ce2_da2c, "the run through the low-passes changed");
}
