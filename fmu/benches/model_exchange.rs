//! The Model Exchange hot path of GimbalPlant through the FMI 2.0 C API: one right-hand-side
//! evaluation as an explicit solver makes it (fmi2SetTime, fmi2SetContinuousStates,
//! fmi2GetDerivatives), and the state setting alone, which checks that the derivatives and
//! outputs at the new states are finite (FMI: every variable is finite; an absurd but finite
//! state is refused).
//!
//! `cargo bench -p fmu --bench model_exchange` prints the best of several runs in ns per call.

use std::ffi::CString;
use std::ptr::null;
use std::time::Instant;

use gimbal_fmu::variants::VARIANTS;

#[path = "../tests/common/ffi.rs"]
mod ffi;
use ffi::*;

const CALLS: usize = 200_000;
const RUNS: usize = 5;

/// The best of [`RUNS`] runs of `CALLS` calls of `f(k)`, in ns per call.
fn best(mut f: impl FnMut(usize)) -> f64 {
    (0..RUNS)
        .map(|_| {
            let start = Instant::now();
            for k in 0..CALLS {
                f(k);
            }
            start.elapsed().as_secs_f64() * 1e9 / CALLS as f64
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() {
    let plant = VARIANTS
        .iter()
        .find(|e| e.model_identifier == "GimbalPlant")
        .expect("GimbalPlant is exported");
    let guid = CString::new((plant.guid)()).unwrap();
    let n = (plant.continuous_state_count)();
    unsafe {
        let c = fmi2Instantiate(c"bench".as_ptr(), 0, guid.as_ptr(), null(), null(), 0, 0);
        assert!(!c.is_null());
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), 0);
        assert_eq!(fmi2EnterInitializationMode(c), 0);
        assert_eq!(fmi2ExitInitializationMode(c), 0);
        assert_eq!(fmi2EnterContinuousTimeMode(c), 0);
        let mut x0 = vec![0.0; n];
        assert_eq!(fmi2GetContinuousStates(c, x0.as_mut_ptr(), n), 0);
        let mut x = x0.clone();
        let mut dx = vec![0.0; n];
        let mut moved = |k: usize| {
            let s = 1e-6 * (k % 1000) as f64;
            for (xi, x0i) in x.iter_mut().zip(&x0) {
                *xi = x0i + s;
            }
            x.as_ptr()
        };
        let set = best(|k| {
            assert_eq!(fmi2SetContinuousStates(c, moved(k), n), 0);
        });
        let rhs = best(|k| {
            assert_eq!(fmi2SetTime(c, 1e-6 * k as f64), 0);
            assert_eq!(fmi2SetContinuousStates(c, moved(k), n), 0);
            assert_eq!(fmi2GetDerivatives(c, dx.as_mut_ptr(), n), 0);
        });
        let derivatives = best(|_| {
            assert_eq!(fmi2GetDerivatives(c, dx.as_mut_ptr(), n), 0);
        });
        fmi2FreeInstance(c);
        println!("GimbalPlant Model Exchange, best of {RUNS} x {CALLS} calls:");
        println!("  fmi2SetContinuousStates                          {set:8.1} ns");
        println!("  fmi2GetDerivatives                               {derivatives:8.1} ns");
        println!("  fmi2SetTime + SetContinuousStates + GetDerivatives {rhs:8.1} ns");
    }
}
