//! The controller's sample clock: sample instants are integers k in t_k = t_0 + k T, never
//! accumulated floats, so long runs do not drift.

use serde::{Deserialize, Serialize};

/// Sample instants t_k = t_0 + k T and the index of the next sample to execute.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SampleClock {
    /// t_0 [s].
    pub start: f64,
    /// T [s].
    pub period: f64,
    /// Index k of the next sample to execute.
    pub next: u64,
}

impl SampleClock {
    pub fn new(start: f64, period: f64) -> Self {
        Self { start, period, next: 0 }
    }

    /// t_k [s].
    pub fn time(&self, k: u64) -> f64 {
        self.start + k as f64 * self.period
    }

    /// Time of the next sample [s].
    pub fn next_time(&self) -> f64 {
        self.time(self.next)
    }

    /// How close [s] a time must be to the next sample instant t_k to count as t_k:
    /// max(1e-6 T, min(1e-9 |t_k|, 1e-3 T), 4 ulp(t_k)). 1e-6 T is far above floating-point noise
    /// near t_0 and far below any step an importer would take; 1e-9 |t_k| is fmpy's relative
    /// tolerance for "time event reached" (math.isclose), capped at 1e-3 T so that samples stay
    /// distinct far from t_0; 4 ulps keep the tolerance above the time axis' resolution.
    pub fn tolerance(&self) -> f64 {
        let tk = self.next_time().abs();
        (1e-6 * self.period).max((1e-9 * tk).min(1e-3 * self.period)).max(4.0 * f64::EPSILON * tk)
    }

    /// Whether the next sample falls in [t, t_end), with the tolerance: a sample within
    /// the tolerance of `t_end` belongs to the next interval.
    pub fn next_is_before(&self, t_end: f64) -> bool {
        self.next_time() < t_end - self.tolerance()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_times_do_not_drift() {
        let c = SampleClock::new(0.0, 0.005);
        let k = 20_000_000; // 27 hours at 200 Hz
        assert_eq!(c.time(k), k as f64 * 0.005);
        let mut accumulated = 0.0;
        for _ in 0..1_000_000 {
            accumulated += 0.005;
        }
        assert!((accumulated - c.time(1_000_000)).abs() > 1e-9, "accumulation would drift");
    }

    #[test]
    fn a_sample_within_tolerance_of_the_end_belongs_to_the_next_step() {
        let mut c = SampleClock::new(0.0, 0.005);
        c.next = 2;
        assert!(c.next_is_before(0.0100001));
        assert!(!c.next_is_before(0.01 + 1e-12));
        assert!(!c.next_is_before(0.01 - 1e-12));
    }

    #[test]
    fn the_tolerance_is_fmpys_relative_one_and_above_the_time_axis_resolution() {
        // Near t_0: 1e-6 T.
        let c = SampleClock::new(0.0, 0.005);
        assert_eq!(c.tolerance(), 5e-9);
        // Near t = 1e3 s: fmpy's math.isclose(rel_tol=1e-9) reaches t_k 1e-6 s early; so do we.
        let mut c = SampleClock::new(1000.0, 0.005);
        c.next = 7;
        let tk = c.next_time();
        assert!((c.tolerance() - 1e-9 * tk).abs() < 1e-15, "{}", c.tolerance());
        assert!(!c.next_is_before(tk + 0.9e-9 * tk), "a step ending that close has t_k next");
        // Above ~4e7 s, 1e-6 T = 5 ns is below the float spacing: capped at 1e-3 T, far above
        // it, samples distinct.
        let mut c = SampleClock::new(1e8, 0.005);
        c.next = 3;
        let tk = c.next_time();
        let ulp = tk * f64::EPSILON;
        assert_eq!(c.tolerance(), 5e-6);
        assert!(c.tolerance() > 100.0 * ulp && c.tolerance() < c.period / 2.0);
        // Where T is below one ulp (16 s here), the tolerance is 4 ulps.
        let c = SampleClock::new(1e17, 1e-6);
        assert_eq!(c.tolerance(), 4.0 * f64::EPSILON * 1e17);
    }
}
