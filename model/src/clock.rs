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

    /// How close [s] a time must be to a sample instant to count as that instant:
    /// 1e-6 of the period, far above floating-point noise on any realistic time axis and far
    /// below any step an importer would take.
    pub fn tolerance(&self) -> f64 {
        1e-6 * self.period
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
}
