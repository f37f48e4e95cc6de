//! The paper's simulation (Sec. IV) as a reusable scenario: the elevation turning at
//! 0.2 rad/s under the rate loop while the carrier vibrates vertically with 8 m/s2, the
//! frequency swept from 0.1 to 10 Hz; 200 Hz controller, K_p = 130 V.s/rad, K_i = 1600 V/rad.
//!
//! The same scenario also runs the azimuth case of the adaptive feedforward: the vibration lateral (a_B_y)
//! instead of vertical, the azimuth turning, the elevation held at an angle.
//!
//! The vibration can reach the plant continuously (as in the paper's Simulink model: the
//! plant integrates a_B(t), the controller sees it only at its samples) or held on a grid (as a
//! co-simulation master holding its inputs over each communication step).

use crate::adaptive::{AdaptParams, AzimuthCoefficients, Estimates};
use crate::carrier::{CarrierMotion, CarrierState, Held};
use crate::closed_loop::{ClosedLoop, References};
use crate::controller::{Command, ControllerParams, FeedforwardMode};
use crate::design::PiGains;
use crate::integrator::SolverError;
use crate::params::{PlantParams, UnbalanceParams};
use crate::plant::PlantOutputs;
use crate::sensors::SensorParams;
use crate::signals::{Chirp, Signal, VerticalVibration};
use nalgebra::Vector3;

/// Which way the carrier vibrates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Direction {
    /// Along z_B, as in the paper: a_B = (0, 0, g + s(t)).
    Vertical,
    /// Along y_B (starboard): a_B = (0, s(t), g).
    Lateral,
}

/// The carrier vibrating laterally: a_B = (0, s(t), g), no rotation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LateralVibration<S> {
    /// Gravity [m/s2].
    pub g: f64,
    /// Lateral acceleration [m/s2] (positive to starboard).
    pub signal: S,
}

impl<S: Signal> CarrierMotion for LateralVibration<S> {
    fn at(&self, t: f64) -> (CarrierState, CarrierState) {
        (
            CarrierState { a_b: Vector3::new(0.0, self.signal.value(t), self.g), w_b: Vector3::zeros() },
            CarrierState { a_b: Vector3::new(0.0, self.signal.rate(t), 0.0), w_b: Vector3::zeros() },
        )
    }
}

/// How the vibration reaches the plant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Vibration {
    /// a_B(t) inside the plant's integration.
    Continuous,
    /// a_B sampled at the output grid points and held over each interval.
    Held,
}

/// Settings of the paper's scenario.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaperScenario {
    /// Run length [s]; the chirp sweeps over all of it.
    pub duration: f64,
    /// Elevation rate reference, also the initial rate [rad/s].
    pub omega_el_ref: f64,
    pub chirp: Chirp,
    pub gains: PiGains,
    pub ff_mode: FeedforwardMode,
    pub computation_delay: bool,
    /// Relative error of the identified A, B given to the feedforward (0 = exact, -1 = zero).
    pub ff_coefficient_error: f64,
    /// Azimuth feedforward coefficients given to the controller (default 0).
    pub ff_az: AzimuthCoefficients,
    /// Online estimation of the coefficients (off by default).
    pub adapt: AdaptParams,
    /// Which way the carrier vibrates (the chirp's direction).
    pub direction: Direction,
    /// The plant's unbalance (default: the default plant's).
    pub unbalance: UnbalanceParams,
    /// Azimuth rate reference, also the initial rate [rad/s] (0 in the paper).
    pub omega_az_ref: f64,
    /// Initial elevation angle [rad] (0 in the paper).
    pub theta_0: f64,
    /// Output grid [s]; with [`Vibration::Held`] also the hold grid.
    pub output_step: f64,
    pub vibration: Vibration,
    /// The sensors the controller reads (default: ideal).
    pub sensors: SensorParams,
}

impl Default for PaperScenario {
    fn default() -> Self {
        Self::paper(10.0)
    }
}

impl PaperScenario {
    /// Sec. IV over `duration` [s].
    pub fn paper(duration: f64) -> Self {
        Self {
            duration,
            omega_el_ref: 0.2,
            chirp: Chirp::paper(duration),
            gains: PiGains { k_p: 130.0, k_i: 1600.0 },
            ff_mode: FeedforwardMode::Off,
            computation_delay: false,
            ff_coefficient_error: 0.0,
            ff_az: AzimuthCoefficients::default(),
            adapt: AdaptParams::default(),
            direction: Direction::Vertical,
            unbalance: UnbalanceParams::default(),
            omega_az_ref: 0.0,
            theta_0: 0.0,
            output_step: 5e-4,
            vibration: Vibration::Continuous,
            sensors: SensorParams::default(),
        }
    }

    /// The azimuth feedforward's case over `duration` [s]: the paper's chirp lateral (a_B_y),
    /// the azimuth turning at 0.2 rad/s, the elevation held at `theta_0` [rad], and an
    /// elevation gimbal whose centre of mass is off in all three directions (r_E =
    /// (1, 1, 2) mm), so that T_bal_az (eq 7) depends on every azimuth coefficient.
    pub fn azimuth(duration: f64, theta_0: f64) -> Self {
        let d = UnbalanceParams::default();
        Self {
            direction: Direction::Lateral,
            omega_az_ref: 0.2,
            omega_el_ref: 0.0,
            theta_0,
            unbalance: UnbalanceParams { r_e: Vector3::new(1e-3, 1e-3, 2e-3), ..d },
            ..Self::paper(duration)
        }
    }

    /// The plant: defaults with the scenario's unbalance, starting in steady rotation at the
    /// reference rates.
    pub fn plant_params(&self) -> PlantParams {
        let mut p = PlantParams { unbalance: self.unbalance, ..PlantParams::default() };
        p.initial.omega_el = self.omega_el_ref;
        p.initial.omega_az = self.omega_az_ref;
        p.initial.theta = self.theta_0;
        p
    }

    /// The controller: paper gains on the elevation, the default design on the azimuth.
    pub fn controller_params(&self) -> ControllerParams {
        let d = ControllerParams::default();
        let scale = 1.0 + self.ff_coefficient_error;
        ControllerParams {
            el: self.gains,
            ff_mode: self.ff_mode,
            computation_delay: self.computation_delay,
            ff_el_a: d.ff_el_a * scale,
            ff_el_b: d.ff_el_b * scale,
            ff_az: self.ff_az,
            adapt: self.adapt,
            sensors: self.sensors,
            ..d
        }
    }

    pub fn references(&self) -> References {
        References { omega_az: self.omega_az_ref, omega_el: self.omega_el_ref, ..Default::default() }
    }

    /// The paper's vertical vibration (whatever [`Self::direction`] says).
    pub fn motion(&self) -> VerticalVibration<Chirp> {
        VerticalVibration { g: self.plant_params().g, signal: self.chirp }
    }

    /// Runs the scenario; the trace holds the state at every output grid point.
    pub fn run(&self) -> Result<Trace, (f64, SolverError)> {
        match self.direction {
            Direction::Vertical => self.run_with(&self.motion()),
            Direction::Lateral => self.run_with(&LateralVibration { g: self.plant_params().g, signal: self.chirp }),
        }
    }

    /// Runs the scenario with the carrier following `motion` instead of the chirp.
    pub fn run_with<M: CarrierMotion>(&self, motion: &M) -> Result<Trace, (f64, SolverError)> {
        let refs = self.references();
        let mut cl = ClosedLoop::new(self.plant_params(), self.controller_params(), 0.0, &refs, &motion.at(0.0).0);
        let n = (self.duration / self.output_step).round() as usize;
        let mut trace = Trace::with_capacity(n + 1);
        trace.push(0.0, &cl, motion);
        for k in 0..n {
            let t1 = (k + 1) as f64 * self.output_step;
            match self.vibration {
                Vibration::Continuous => cl.advance(t1, &refs, motion)?,
                Vibration::Held => {
                    let t0 = k as f64 * self.output_step;
                    cl.advance(t1, &refs, &Held(motion.at(t0).0))?
                }
            }
            trace.push(t1, &cl, motion);
        }
        Ok(trace)
    }
}

/// A gimbal axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Axis {
    Azimuth,
    Elevation,
}

/// Time series of a scenario run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    /// [s].
    pub time: Vec<f64>,
    /// a_Bz(t) [m/s2] at each point (the held value on the following interval).
    pub a_b_z: Vec<f64>,
    pub outputs: Vec<PlantOutputs>,
    /// The last sample's command at each point.
    pub commands: Vec<Command>,
    /// The controller's coefficient estimates at each point.
    pub estimates: Vec<Estimates>,
}

impl Trace {
    fn with_capacity(n: usize) -> Self {
        Self {
            time: Vec::with_capacity(n),
            a_b_z: Vec::with_capacity(n),
            outputs: Vec::with_capacity(n),
            commands: Vec::with_capacity(n),
            estimates: Vec::with_capacity(n),
        }
    }

    fn push<M: CarrierMotion>(&mut self, t: f64, cl: &ClosedLoop, motion: &M) {
        let carrier = motion.at(t).0;
        self.time.push(t);
        self.a_b_z.push(carrier.a_b.z);
        self.outputs.push(cl.plant().outputs(&carrier));
        self.commands.push(*cl.command());
        self.estimates.push(cl.controller().estimates());
    }

    /// RMS of the `axis` rate minus `reference` [rad/s] over the points with `from` <= t <=
    /// `to` [s].
    pub fn rms_between(&self, axis: Axis, reference: f64, from: f64, to: f64) -> f64 {
        let (sum, n) = self
            .time
            .iter()
            .zip(&self.outputs)
            .filter(|(t, _)| **t >= from && **t <= to)
            .map(|(_, o)| match axis {
                Axis::Azimuth => o.omega_az,
                Axis::Elevation => o.omega_el,
            })
            .fold((0.0, 0usize), |(s, n), w| (s + (w - reference).powi(2), n + 1));
        (sum / n as f64).sqrt()
    }

    /// RMS of omega_el - `reference` [rad/s] over the points with t >= `from` [s].
    pub fn rms_rate_error(&self, reference: f64, from: f64) -> f64 {
        let (sum, n) = self
            .time
            .iter()
            .zip(&self.outputs)
            .filter(|(t, _)| **t >= from)
            .fold((0.0, 0usize), |(s, n), (_, o)| (s + (o.omega_el - reference).powi(2), n + 1));
        (sum / n as f64).sqrt()
    }
}

/// RMS rate error after the first second and its attenuation against feedforward off.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rejection {
    pub ff_mode: FeedforwardMode,
    /// [rad/s].
    pub rms: f64,
    /// 20 log10(rms_off / rms) [dB].
    pub attenuation_db: f64,
}

/// Runs `base` with feedforward off and with each of `modes`, and reports the rejection.
pub fn rejection_table(base: &PaperScenario, modes: &[FeedforwardMode]) -> Result<Vec<Rejection>, (f64, SolverError)> {
    let rms = |mode| -> Result<f64, (f64, SolverError)> {
        let s = PaperScenario { ff_mode: mode, ..*base };
        Ok(s.run()?.rms_rate_error(s.omega_el_ref, 1.0))
    };
    let off = rms(FeedforwardMode::Off)?;
    let mut table = vec![Rejection { ff_mode: FeedforwardMode::Off, rms: off, attenuation_db: 0.0 }];
    for &m in modes {
        let r = rms(m)?;
        table.push(Rejection { ff_mode: m, rms: r, attenuation_db: 20.0 * (off / r).log10() });
    }
    Ok(table)
}
