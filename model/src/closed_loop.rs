//! Plant and sampled controller composed: the controller samples exactly at t_k whatever
//! the caller's step, with the voltage held in between (interface contract).

use crate::carrier::{CarrierMotion, CarrierState};
use crate::clock::SampleClock;
use crate::controller::{Command, Controller, ControllerParams, Measurements};
use crate::integrator::SolverError;
use crate::kinematics::Anchor;
use crate::line_of_sight::{cross_elevation_rate, Pointing};
use crate::params::PlantParams;
use crate::plant::Plant;
use crate::pointing::{Aim, GyroPlacement};
use crate::sensors::{LagFactors, Readings, SensorStates, SUBSTEPS};
use crate::state::{index::*, State, Voltages};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Rate references [rad/s] and the pointing command.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct References {
    pub omega_az: f64,
    pub omega_el: f64,
    /// The pointing mode, its commands and the navigation solution (mode 0 by default).
    pub aim: Aim,
}

/// The line of sight's arguments at the plant state `x` on a base turning at `w_b`.
fn pointing_of(x: &State, w_b: &Vector3<f64>) -> Pointing {
    Pointing { psi: x[PSI], theta: x[THETA], omega_az: x[OMEGA_AZ], omega_el: x[OMEGA_EL], w_b: *w_b }
}

/// The controller's measurements: the gyro rates (the cross-elevation rate too) and encoder
/// angles, which follow from the plant states, the accelerometer and the base's rate, on the
/// nominal bus.
pub fn measure(x: &State, carrier: &CarrierState, refs: &References) -> Measurements {
    Measurements {
        omega_az: x[OMEGA_AZ],
        omega_el: x[OMEGA_EL],
        omega_los_xel: cross_elevation_rate(&pointing_of(x, &carrier.w_b)),
        psi: x[PSI],
        theta: x[THETA],
        a_b: carrier.a_b,
        omega_az_ref: refs.omega_az,
        omega_el_ref: refs.omega_el,
        aim: refs.aim,
        w_b: carrier.w_b,
        ..Default::default()
    }
}

/// The true rates the gyros of the two loops see at the plant state `x` on a base turning at
/// `w_b` (what their low-passes integrate): (Omega_az or omega_los_xel, Omega_el).
pub fn gyro_truths(x: &State, w_b: &Vector3<f64>, placement: GyroPlacement) -> [f64; 2] {
    let az = match placement {
        GyroPlacement::AzimuthFrame => x[OMEGA_AZ],
        GyroPlacement::Payload => cross_elevation_rate(&pointing_of(x, w_b)),
    };
    [az, x[OMEGA_EL]]
}

/// The controller with its sample clock and last command: samples exactly at
/// t_k = t_0 + k T, each held until the next. Its sensors ([`crate::sensors`]) add bias,
/// noise and quantization at each sample; their bandwidth low-passes are integrated by the
/// closed loop ([`ClosedLoop`]), which alone sees the signals between samples: a controller
/// fed sampled inputs (the controller-only FMU) reads them without bandwidth.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SampledController {
    controller: Controller,
    clock: SampleClock,
    command: Command,
    /// The bandwidth low-passes, when the closed loop integrates them.
    lags: Option<SensorStates>,
}

impl SampledController {
    /// The controller at `t0` [s] after its sample at t0 on the measurements `m`.
    pub fn new(params: ControllerParams, t0: f64, m: &Measurements) -> Self {
        let mut s = Self {
            controller: Controller::new(params),
            clock: SampleClock::new(t0, params.t_sample),
            command: Command::default(),
            lags: None,
        };
        s.sample(m);
        s
    }

    /// The controller at `t0` [s] with its sample at t0 still to execute: [`Self::command`]
    /// previews that sample on `m` (the controller's memory is untouched), and the first
    /// [`Self::run_until`] past t0 executes it on the measurements given then, so the PI
    /// integrator counts it once. This is the controller-only FMU's t_0 (interface contract:
    /// the preview shown after initialization, the sample executed by the first doStep).
    pub fn with_preview(params: ControllerParams, t0: f64, m: &Measurements) -> Self {
        let clock = SampleClock::new(t0, params.t_sample);
        let mut s = Self { command: Command::default(), controller: Controller::new(params), clock, lags: None };
        s.command = s.controller.clone().sample(&s.read(m));
        s
    }

    /// What the controller reads of the true measurements `m` at its next sample: `m` itself
    /// with ideal sensors, else [`crate::sensors::SensorParams::read`].
    fn read(&self, m: &Measurements) -> Measurements {
        let p = &self.controller.params.sensors;
        if p.is_ideal() {
            return *m;
        }
        let placement = self.controller.params.pointing.placement;
        let truth = Readings {
            omega_az: m.azimuth_gyro(placement),
            omega_el: m.omega_el,
            psi: m.psi,
            theta: m.theta,
            a_b: m.a_b,
        };
        let r = p.read(self.clock.next, self.clock.period, &truth, self.lags.as_ref());
        Measurements { omega_el: r.omega_el, psi: r.psi, theta: r.theta, a_b: r.a_b, ..*m }
            .with_azimuth_gyro(placement, r.omega_az)
    }

    /// Executes the next sample on the true measurements `m`, as its sensors read them.
    pub fn sample(&mut self, m: &Measurements) {
        self.sample_at(m, None);
    }

    /// As [`Self::sample`], with the pose of the true angles at hand (see
    /// [`Controller::sample_at`]).
    fn sample_at(&mut self, m: &Measurements, anchor: Option<&Anchor>) {
        self.command = self.controller.sample_at(&self.read(m), anchor);
        self.clock.next += 1;
    }

    /// Time of the next sample, if it falls before `t_end` (within the clock's tolerance).
    pub fn next_sample_before(&self, t_end: f64) -> Option<f64> {
        self.clock.next_is_before(t_end).then(|| self.clock.next_time())
    }

    /// Executes every sample in [now, `t_end`) on the same measurements `m` (inputs held
    /// over a co-simulation step).
    pub fn run_until(&mut self, t_end: f64, m: &Measurements) {
        while self.next_sample_before(t_end).is_some() {
            self.sample(m);
        }
    }

    /// The next sample's instant t_k [s] and how close [s] a time must be to count as t_k (a
    /// Model Exchange time event).
    pub fn next_sample(&self) -> (f64, f64) {
        (self.clock.next_time(), self.clock.tolerance())
    }

    /// T_sample [s] of the running clock.
    pub fn period(&self) -> f64 {
        self.clock.period
    }

    /// Executes every sample due at `t` (t_k <= t within the clock's tolerance) on the true
    /// measurements `m`, at most `max` of them: the discrete update of a Model Exchange time
    /// event. `false` when more were due (instants that the time axis cannot resolve, far from
    /// t_0, collapse onto one).
    pub fn run_through(&mut self, t: f64, m: &Measurements, max: u64) -> bool {
        for _ in 0..max {
            if self.clock.next_time() > t + self.clock.tolerance() {
                return true;
            }
            self.sample(m);
        }
        self.clock.next_time() > t + self.clock.tolerance()
    }

    /// The bandwidth low-passes, when integrated outside (see [`ClosedLoop`]).
    pub fn lags(&self) -> Option<&SensorStates> {
        self.lags.as_ref()
    }

    /// Mutable access to the low-passes, for an importer that integrates them (Model Exchange).
    pub fn lags_mut(&mut self) -> Option<&mut SensorStates> {
        self.lags.as_mut()
    }

    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// Mutable access, for tunable parameters between steps.
    pub fn controller_mut(&mut self) -> &mut Controller {
        &mut self.controller
    }

    /// The last sample's command.
    pub fn command(&self) -> &Command {
        &self.command
    }

    /// The voltages the motors receive until the next sample.
    pub fn voltages(&self) -> Voltages {
        Voltages { az: self.command.u_az, el: self.command.u_el }
    }
}

/// Default bound on the integrator work (accepted plus rejected steps) of one
/// [`ClosedLoop::advance`], over all its sample intervals: about 2 s of computing.
pub const DEFAULT_MAX_STEPS_PER_ADVANCE: u64 = 2_000_000;

/// The stabilized gimbal: the plant and the sampled controller.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClosedLoop {
    plant: Plant,
    controller: SampledController,
    max_steps_per_advance: u64,
    /// Index j of the next point t_0 + j T / [`SUBSTEPS`] of the sensors' low-pass grid.
    next_lag_point: u64,
}

/// The sensors' low-pass grid over an advance: its interval h = T / [`SUBSTEPS`] [s], the
/// low-passes' factors over it and the sample clock's tolerance [s].
struct LagGrid {
    h: f64,
    factors: LagFactors,
    tol: f64,
}

impl ClosedLoop {
    /// The loop at `t0` [s] with the plant in its initial state, after the sample at t0
    /// (computed from the initial state, `refs` and `carrier`).
    pub fn new(
        plant: PlantParams,
        controller: ControllerParams,
        t0: f64,
        refs: &References,
        carrier: &CarrierState,
    ) -> Self {
        Self::start(Plant::new(plant, t0, carrier), controller, t0, refs, carrier)
    }

    /// As [`Self::new`], the drives on a bus at `u_bus` [V], which must be finite and
    /// positive.
    pub fn on_bus(
        plant: PlantParams,
        controller: ControllerParams,
        t0: f64,
        refs: &References,
        carrier: &CarrierState,
        u_bus: f64,
    ) -> Result<Self, String> {
        let mut plant = Plant::new(plant, t0, carrier);
        plant.set_bus_voltage(u_bus)?;
        Ok(Self::start(plant, controller, t0, refs, carrier))
    }

    /// The loop around `plant` at `t0`, after the sample at t0.
    fn start(plant: Plant, controller: ControllerParams, t0: f64, refs: &References, carrier: &CarrierState) -> Self {
        let m = Measurements { u_bus: plant.bus_voltage(), ..measure(plant.state(), carrier, refs) };
        let lags = controller.sensors.has_bandwidth().then(|| {
            SensorStates::settled(gyro_truths(plant.state(), &carrier.w_b, controller.pointing.placement), &carrier.a_b)
        });
        // The low-passes start settled: the sample at t0 reads the same with or without them.
        let c = SampledController { lags, ..SampledController::new(controller, t0, &m) };
        Self { plant, controller: c, max_steps_per_advance: DEFAULT_MAX_STEPS_PER_ADVANCE, next_lag_point: 1 }
    }

    /// Time [s] of point `j` of the low-pass grid, t_k + i T / SUBSTEPS with j = k SUBSTEPS + i
    /// (so that every SUBSTEPS-th point is a sample instant exactly).
    fn lag_point(&self, j: u64) -> f64 {
        let clock = &self.controller.clock;
        let n = SUBSTEPS as u64;
        clock.time(j / n) + (j % n) as f64 * clock.period / SUBSTEPS as f64
    }

    /// Advances the plant to `t`; with sensor bandwidth on, integrates the low-passes through
    /// every point of the low-pass grid up to `t` (within the clock's tolerance) on the plant's
    /// rates and the carrier's acceleration there. Only a gyro low-pass needs the plant's
    /// state at the grid points, so only then does the plant stop at each of them
    /// ([`Self::advance_stopping_on_grid`]); the accelerometer's input is the carrier's motion
    /// alone, and the plant then advances in one integration (the same low-pass values; the
    /// plant's to its integrator's tolerance). `first` is the work count at the start of the
    /// advance, for the budget of each part. `anchor` is the pose of the plant's current state
    /// if the caller has it.
    fn advance_plant<M: CarrierMotion>(
        &mut self,
        t: f64,
        motion: &M,
        first: u64,
        anchor: Option<&Anchor>,
    ) -> Result<(), (f64, SolverError)> {
        let u = self.controller.voltages();
        if self.controller.lags.is_none() {
            self.budget(first)?;
            return self.plant.advance_from(anchor, t, u, motion);
        }
        let sensors = &self.controller.controller.params.sensors;
        let h = self.controller.clock.period / SUBSTEPS as f64;
        let grid = LagGrid { h, factors: LagFactors::new(sensors, h), tol: self.controller.clock.tolerance() };
        if sensors.gyro_bandwidth > 0.0 {
            return self.advance_stopping_on_grid(&grid, (t, u), motion, first, anchor);
        }
        // The plant first, then the accelerometer's low-pass to the time it reached: all of
        // `t`, or where a solver error stopped it (so that the two stay together for a master
        // that retries).
        self.budget(first)?;
        let result = self.plant.advance_from(anchor, t, u, motion);
        let end = self.plant.time();
        while let Some(tj) = self.next_lag_point_by(end, &grid) {
            let (c0, c1) = (motion.at(tj - h).0, motion.at(tj.min(end)).0);
            self.lag_step(&grid, ([0.0; 2], &c0.a_b), ([0.0; 2], &c1.a_b));
        }
        result
    }

    /// [`Self::advance_plant`] with a gyro low-pass, whose input is the plant's rate: the plant
    /// stops at each grid point up to `t` for the low-passes' step, then advances to `t` under
    /// the voltages `u`.
    fn advance_stopping_on_grid<M: CarrierMotion>(
        &mut self,
        grid: &LagGrid,
        (t, u): (f64, Voltages),
        motion: &M,
        first: u64,
        anchor: Option<&Anchor>,
    ) -> Result<(), (f64, SolverError)> {
        let placement = self.controller.controller.params.pointing.placement;
        while let Some(tj) = self.next_lag_point_by(t, grid) {
            let c0 = motion.at(tj - grid.h).0;
            let g0 = gyro_truths(self.plant.state(), &c0.w_b, placement);
            self.budget(first)?;
            self.plant.advance_from(anchor, tj.min(t), u, motion)?;
            let c1 = motion.at(tj.min(t)).0;
            let g1 = gyro_truths(self.plant.state(), &c1.w_b, placement);
            self.lag_step(grid, (g0, &c0.a_b), (g1, &c1.a_b));
        }
        self.budget(first)?;
        self.plant.advance_from(anchor, t, u, motion)
    }

    /// The next point of the low-pass grid if it lies at or before `end` (within the clock's
    /// tolerance).
    fn next_lag_point_by(&self, end: f64, grid: &LagGrid) -> Option<f64> {
        let tj = self.lag_point(self.next_lag_point);
        (tj <= end + grid.tol).then_some(tj)
    }

    /// The low-passes over the next grid interval, from the inputs `from` (the gyros' true
    /// rates (az, el), a_B) at its start to `to` at its end.
    fn lag_step(&mut self, grid: &LagGrid, from: ([f64; 2], &Vector3<f64>), to: ([f64; 2], &Vector3<f64>)) {
        if let Some(lags) = self.controller.lags.as_mut() {
            lags.update(&grid.factors, from, to);
        }
        self.next_lag_point += 1;
    }

    /// Bounds the integrator work of one [`ClosedLoop::advance`] (default
    /// [`DEFAULT_MAX_STEPS_PER_ADVANCE`]); beyond it the call ends with
    /// [`SolverError::TooManySteps`] at the time reached.
    pub fn set_max_steps_per_advance(&mut self, steps: u64) {
        self.max_steps_per_advance = steps;
    }

    /// Accepted plus rejected integrator steps so far.
    fn work(&self) -> u64 {
        let s = self.plant.solver_stats();
        s.accepted + s.rejected
    }

    /// Lets the plant's next integration use what is left of this advance's budget.
    fn budget(&mut self, first: u64) -> Result<(), (f64, SolverError)> {
        let used = self.work() - first;
        let left = self.max_steps_per_advance.saturating_sub(used);
        if left == 0 {
            let t = self.plant.time();
            return Err((t, SolverError::TooManySteps { t, steps: used.min(u32::MAX as u64) as u32 }));
        }
        self.plant.set_max_steps(left.min(u32::MAX as u64) as u32);
        Ok(())
    }

    /// The bus voltage u_bus [V] from now on: the controller saturates to min(u_max, u_bus)
    /// at its samples, the plant's drives clip to +-u_bus. One that is not finite and
    /// positive is refused and the bus kept.
    pub fn set_bus_voltage(&mut self, u_bus: f64) -> Result<(), String> {
        self.plant.set_bus_voltage(u_bus)
    }

    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// Mutable access, e.g. to set the integrator tolerance.
    pub fn plant_mut(&mut self) -> &mut Plant {
        &mut self.plant
    }

    pub fn controller(&self) -> &Controller {
        self.controller.controller()
    }

    /// Mutable access to the controller, for tunable parameters between steps.
    pub fn controller_mut(&mut self) -> &mut Controller {
        self.controller.controller_mut()
    }

    /// The last sample's outputs (voltages the motors receive now).
    pub fn command(&self) -> &Command {
        self.controller.command()
    }

    /// The sampled controller with its clock and low-passes.
    pub fn sampler(&self) -> &SampledController {
        &self.controller
    }

    /// Mutable access to the sampled controller (Model Exchange: its samples run at events).
    pub fn sampler_mut(&mut self) -> &mut SampledController {
        &mut self.controller
    }

    /// The voltages the controller commands now (the plant clips them to +-u_bus).
    pub fn controller_voltages(&self) -> Voltages {
        self.controller.voltages()
    }

    pub fn time(&self) -> f64 {
        self.plant.time()
    }

    /// Advances to `t1` [s], executing every sample in [t, t1) with references `refs` held
    /// and the carrier following `motion` (the plant sees it continuously, the controller at
    /// its samples), within the work bound of [`Self::set_max_steps_per_advance`]. On error
    /// the loop stays at the time the integrator reached.
    pub fn advance<M: CarrierMotion>(
        &mut self,
        t1: f64,
        refs: &References,
        motion: &M,
    ) -> Result<(), (f64, SolverError)> {
        let first = self.work();
        // The pose at each sample serves the controller and the plant's next advance.
        let mut anchor = None;
        while let Some(tk) = self.controller.next_sample_before(t1) {
            self.advance_plant(tk, motion, first, anchor.as_ref())?;
            let carrier = motion.at(tk).0;
            let m = measure(self.plant.state(), &carrier, refs);
            let here = self.plant.anchor();
            self.controller.sample_at(&Measurements { u_bus: self.plant.bus_voltage(), ..m }, Some(&here));
            anchor = Some(here);
        }
        self.advance_plant(t1, motion, first, anchor.as_ref())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::carrier::Held;
    use crate::signals::{Chirp, VerticalVibration};

    fn paper_loop() -> (ClosedLoop, References, VerticalVibration<Chirp>) {
        let motion = VerticalVibration { g: 9.81, signal: Chirp::paper(10.0) };
        let refs = References { omega_az: 0.0, omega_el: 0.2, ..Default::default() };
        let cl = ClosedLoop::new(PlantParams::default(), ControllerParams::default(), 0.0, &refs, &motion.at(0.0).0);
        (cl, refs, motion)
    }

    #[test]
    fn one_advance_over_many_samples_equals_advances_per_sample_and_respects_the_budget() {
        let (mut one, refs, motion) = paper_loop();
        let mut many = one.clone();
        one.advance(1.0, &refs, &motion).unwrap();
        for k in 1..=200 {
            many.advance(k as f64 * 0.005, &refs, &motion).unwrap();
        }
        assert_eq!(one.plant().state(), many.plant().state());
        // A budget smaller than the work of the step stops it, at the time it reached.
        let (mut tight, refs, motion) = paper_loop();
        tight.set_max_steps_per_advance(50);
        let (t, e) = tight.advance(1.0, &refs, &motion).unwrap_err();
        assert!(matches!(e, SolverError::TooManySteps { .. }), "{e:?}");
        assert!(t > 0.0 && t < 1.0 && tight.time() == t);
        let s = tight.plant().solver_stats();
        assert!(s.accepted + s.rejected <= 50);
    }

    #[test]
    fn sample_instants_that_round_together_still_end() {
        // Far from zero a 1000 s period is below the resolution of the time axis: the
        // samples of a step collapse onto the same instants and must still end.
        let params = ControllerParams { t_sample: 1000.0, ..Default::default() };
        let carrier = CarrierState::at_rest(9.81);
        let refs = References::default();
        let mut cl = ClosedLoop::new(PlantParams::default(), params, 1e20, &refs, &carrier);
        cl.advance(1e20 + 1e6, &refs, &Held(carrier)).unwrap();
        assert!(cl.controller().samples() <= 1001);
    }

    #[test]
    fn a_previewed_first_sample_runs_once_on_the_measurements_of_the_first_step() {
        // Preview at rest with the gyro at 0 against a 0.2 rad/s reference: saturated.
        let params = ControllerParams::default();
        let early =
            Measurements { omega_el_ref: 0.2, a_b: nalgebra::Vector3::new(0.0, 0.0, 9.81), ..Default::default() };
        let late = Measurements { omega_el: 0.2, ..early };
        let mut c = SampledController::with_preview(params, 0.0, &early);
        assert_eq!(c.controller().samples(), 0, "the preview executes nothing");
        assert_eq!(c.command().u_el, params.u_max, "preview: e = 0.2 rad/s saturates");
        // The first step executes t_0 on what it is given, then t_1: the same as a controller
        // that sampled `late` at t_0 in the first place.
        c.run_until(0.01, &late);
        let mut direct = SampledController::new(params, 0.0, &late);
        direct.run_until(0.01, &late);
        assert_eq!(c, direct);
        assert_eq!(c.controller().samples(), 2);
        // No rate error at either sample and I_0 = 0: nothing integrated, no voltage.
        assert_eq!(c.command().u_el, 0.0, "{:?}", c.command());
    }

    #[test]
    fn run_until_executes_exactly_the_samples_in_the_interval() {
        let params = ControllerParams::default();
        let m = Measurements { omega_el_ref: 0.1, ..Default::default() };
        let mut c = SampledController::new(params, 1.0, &m);
        assert_eq!(c.controller().samples(), 1, "the sample at t0 runs at construction");
        c.run_until(1.0 + 0.012, &m); // samples at 1.005 and 1.010
        assert_eq!(c.controller().samples(), 3);
        c.run_until(1.015 - 1e-12, &m); // 1.015 lies at the end (within tolerance): not yet
        assert_eq!(c.controller().samples(), 3);
        c.run_until(1.02, &m); // 1.015
        assert_eq!(c.controller().samples(), 4);
        assert_eq!(c.next_sample_before(1.0201), Some(1.0 + 4.0 * 0.005));
    }
}
