//! The sampled stabilization controller: a PI rate loop per axis with saturation and
//! conditional-integration anti-windup, plus accelerometer feedforward on both axes.
//!
//! At each sample t_k (interface contract):
//! e_k = omega_ref - omega, u_fb,k = K_p e_k + I_k, u_k = sat(u_fb,k + u_ff,k, +-u_lim),
//! u_lim = min(u_max, u_bus) with the bus voltage u_bus read at the sample,
//! I_k+1 = I_k + K_i T e_k unless u is saturated and e_k pushes further into saturation.
//! u_k is held until the next sample (zero-order hold), or from t_k+1 on with
//! `computation_delay`.
//!
//! Feedforward modes ([`FeedforwardMode`]) apply to both axes: the elevation's eq 21 with the
//! eq 17 coefficients A, B, the azimuth's eq 7 with the coefficients of
//! [`AzimuthCoefficients`] (0 by default, so `u_ff_az` is 0 unless they are given or
//! estimated: gravity makes no torque about z, so they cannot be identified at rest, Sec. VI).
//! With adaptation on ([`AdaptParams`], [`crate::adaptive`]) the feedforward uses the running
//! estimates of both axes' coefficients instead of the given ones.

use crate::adaptive::{
    azimuth_feedforward_of, azimuth_regressor_at, elevation_regressor_of, AdaptConstants, AdaptParams, Adaptation,
    AxisLoop, AzimuthCoefficients, DriveModel, Estimates, Sample,
};
use crate::design::{design_pi, PiGains};
use crate::kinematics::{Anchor, Pose};
use crate::params::PlantParams;
use crate::pointing::{self, bounded_secant, Aim, GyroPlacement, PointingMemory, PointingOutputs, PointingParams};
use crate::power::DEFAULT_BUS_VOLTAGE;
use crate::sensors::SensorParams;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::ops::{Add, Div, Mul, Sub};

/// Which feedforward both axes get.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum FeedforwardMode {
    /// 0: no feedforward.
    Off,
    /// 1: the paper's reduced feedforward, eq 21, from the sampled accelerometer and encoders:
    /// u_ff = (B a_Ez - A a_Ex) / g with a_E = R_B^E(psi, theta) a_B.
    Reduced,
    /// 2: the proper feedforward of eq 20, (L/R s + 1) applied to eq 21, made causal: the
    /// derivative is a backward difference through a first-order low-pass with cutoff
    /// `ff_cutoff`. At 200 Hz its gain over mode 1 is small, as the paper argues: the sample
    /// hold delays the feedforward far more than the electrical lag L/R does.
    Proper,
    /// 3: delay compensation: the encoders and the accelerometer are extrapolated
    /// (quadratically, from the last three samples) to the time the held voltage acts on
    /// average, t_k + T/2 + L/R (+ T with `computation_delay`), and eq 21 is evaluated there.
    /// This cancels the phase lag of the zero-order hold and of the armature; with an
    /// accelerometer bandwidth f_c ([`crate::sensors::SensorParams::acc_bandwidth`]) the
    /// accelerometer is extrapolated 1/(2 pi f_c) further, its low-pass's group delay.
    Predictive,
}

impl FeedforwardMode {
    /// Every mode, in the order of their integer codes 0 to 3: the one list that the code, its
    /// decoding and the range of an integer setting derive from.
    pub const ALL: [Self; 4] = [Self::Off, Self::Reduced, Self::Proper, Self::Predictive];

    /// The integer code (0 to 3): the position in [`Self::ALL`].
    pub fn code(self) -> i32 {
        Self::ALL.iter().position(|m| *m == self).map_or(-1, |i| i as i32)
    }

    /// The mode of an integer code, `None` outside 0 to 3.
    pub fn from_code(code: i32) -> Option<Self> {
        Self::ALL.get(usize::try_from(code).ok()?).copied()
    }
}

/// Controller parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerParams {
    /// Sample period T [s].
    pub t_sample: f64,
    /// Voltage limit u_max [V].
    pub u_max: f64,
    pub az: PiGains,
    pub el: PiGains,
    pub ff_mode: FeedforwardMode,
    /// Eq 17 coefficients A, B of the elevation axis [V]; with adaptation on, the estimates'
    /// start values (and the centre of their box), taken anew whenever they change.
    pub ff_el_a: f64,
    pub ff_el_b: f64,
    /// Apply u_k from t_k+1 instead of t_k.
    pub computation_delay: bool,
    /// Gravity the accelerometer is related to [m/s2].
    pub g: f64,
    /// Electrical time constant L/R of the elevation drive assumed by modes 2 and 3 [s].
    pub ff_tau_e: f64,
    /// Cutoff of the derivative low-pass of mode 2 [Hz].
    pub ff_cutoff: f64,
    /// Eq 7 coefficients of the azimuth axis [V] (default 0: no azimuth feedforward); like
    /// A, B the estimates' start values when adapting.
    pub ff_az: AzimuthCoefficients,
    /// Electrical time constant L/R of the azimuth drive assumed by modes 2 and 3 [s].
    pub ff_az_tau_e: f64,
    /// Online estimation of the feedforward coefficients of both axes (off by default).
    pub adapt: AdaptParams,
    /// The drives as the estimator models them (defaults: the default plant's).
    pub el_model: DriveModel,
    pub az_model: DriveModel,
    /// The gyros, encoders and accelerometer the controller reads (default: ideal); applied
    /// by [`crate::closed_loop::SampledController`] at each sample.
    pub sensors: SensorParams,
    /// The outer pointing loop and where the gyros sit ([`crate::pointing`]).
    pub pointing: PointingParams,
}

/// Crossover frequency of the default rate-loop design [Hz].
pub const DEFAULT_CROSSOVER_HZ: f64 = 10.0;

impl Default for ControllerParams {
    /// PI gains from [`design_pi`] for the default plant (10 Hz crossover at 200 Hz
    /// sampling), feedforward coefficients matching the default plant's unbalance.
    fn default() -> Self {
        let plant = PlantParams::default();
        let t_sample = 0.005;
        let (a, b) = plant.elevation_unbalance_coefficients();
        Self {
            t_sample,
            u_max: 26.0,
            az: design_pi(&plant.az, DEFAULT_CROSSOVER_HZ, t_sample).gains,
            el: design_pi(&plant.el, DEFAULT_CROSSOVER_HZ, t_sample).gains,
            ff_mode: FeedforwardMode::Off,
            ff_el_a: a,
            ff_el_b: b,
            computation_delay: false,
            g: plant.g,
            ff_tau_e: plant.el.electrical_time_constant(),
            ff_cutoff: 50.0,
            ff_az: AzimuthCoefficients::default(),
            ff_az_tau_e: plant.az.electrical_time_constant(),
            adapt: AdaptParams::default(),
            el_model: DriveModel::of(&plant.el),
            az_model: DriveModel::of(&plant.az),
            sensors: SensorParams::default(),
            pointing: PointingParams::default(),
        }
    }
}

/// Eq 21 with the contract's sign: the voltage that cancels the elevation unbalance torque,
/// u_ff = (B a_Ez - A a_Ex) / g with a_E = R_B^E(psi, theta) a_B. At rest it equals
/// A sin(theta) + B cos(theta).
pub fn reduced_feedforward(a: f64, b: f64, g: f64, psi: f64, theta: f64, a_b: &Vector3<f64>) -> f64 {
    reduced_feedforward_at(a, b, g, &Pose::new(psi, theta), a_b)
}

/// [`reduced_feedforward`] at a pose whose sines and cosines are known.
fn reduced_feedforward_at(a: f64, b: f64, g: f64, pose: &Pose, a_b: &Vector3<f64>) -> f64 {
    reduced_feedforward_of(a, b, g, &(pose.rot_base_to_elevation() * a_b))
}

/// [`reduced_feedforward`] of the acceleration a_E = R_B^E a_B.
fn reduced_feedforward_of(a: f64, b: f64, g: f64, a_e: &Vector3<f64>) -> f64 {
    (b * a_e.z - a * a_e.x) / g
}

/// What the controller reads at a sample.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Measurements {
    /// Gyro (inertial) rates [rad/s].
    pub omega_az: f64,
    pub omega_el: f64,
    /// The cross-elevation rate omega_los_xel [rad/s]: what the azimuth loop reads in place of
    /// omega_az with the gyros on the payload ([`GyroPlacement::Payload`]).
    pub omega_los_xel: f64,
    /// Encoder angles [rad].
    pub psi: f64,
    pub theta: f64,
    /// Accelerometer on the base [m/s2], gravity included.
    pub a_b: Vector3<f64>,
    /// Rate references [rad/s].
    pub omega_az_ref: f64,
    pub omega_el_ref: f64,
    /// The drives' bus voltage u_bus [V], finite and positive: no voltage exceeds it.
    pub u_bus: f64,
    /// The pointing command, the navigation solution and the mount (modes 1-3).
    pub aim: Aim,
    /// The base's angular rate w_B [rad/s], base coordinates, as far as the controller knows it
    /// (the outer loop adds it to its joint-rate commands).
    pub w_b: Vector3<f64>,
}

impl Default for Measurements {
    /// Zero rates, angles, acceleration and references on the nominal bus.
    fn default() -> Self {
        Self {
            omega_az: 0.0,
            omega_el: 0.0,
            omega_los_xel: 0.0,
            psi: 0.0,
            theta: 0.0,
            a_b: Vector3::zeros(),
            omega_az_ref: 0.0,
            omega_el_ref: 0.0,
            u_bus: DEFAULT_BUS_VOLTAGE,
            aim: Aim::default(),
            w_b: Vector3::zeros(),
        }
    }
}

impl Measurements {
    /// What the azimuth loop's gyro reads: Omega_az, or omega_los_xel on the payload.
    pub fn azimuth_gyro(&self, placement: GyroPlacement) -> f64 {
        match placement {
            GyroPlacement::AzimuthFrame => self.omega_az,
            GyroPlacement::Payload => self.omega_los_xel,
        }
    }

    /// The same measurements with the azimuth loop's gyro reading `omega` [rad/s].
    pub fn with_azimuth_gyro(self, placement: GyroPlacement, omega: f64) -> Self {
        match placement {
            GyroPlacement::AzimuthFrame => Self { omega_az: omega, ..self },
            GyroPlacement::Payload => Self { omega_los_xel: omega, ..self },
        }
    }
}

/// The controller's outputs after a sample [V].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Command {
    /// Voltages the motors receive from this sample on.
    pub u_az: f64,
    pub u_el: f64,
    /// Feedforward and feedback parts of the voltage computed at this sample.
    pub u_ff_az: f64,
    pub u_ff_el: f64,
    pub u_fb_az: f64,
    pub u_fb_el: f64,
    /// The pointing error and the target's range at this sample.
    pub pointing: PointingOutputs,
}

/// Encoder and accelerometer samples, newest first, for the predictive mode.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
struct Sampled {
    psi: f64,
    theta: f64,
    a_b: Vector3<f64>,
}

impl Sampled {
    /// Quadratic (Newton backward) extrapolation `s` samples ahead of the newest of `h`.
    fn extrapolated(h: &[Sampled; 3], s: f64) -> Self {
        let [x0, x1, x2] = *h;
        let c1 = s;
        let c2 = 0.5 * s * (s + 1.0);
        let ex = |f: fn(&Sampled) -> f64| {
            let (a, b, c) = (f(&x0), f(&x1), f(&x2));
            a + c1 * (a - b) + c2 * (a - 2.0 * b + c)
        };
        let a_b = x0.a_b + (x0.a_b - x1.a_b) * c1 + (x0.a_b - x1.a_b * 2.0 + x2.a_b) * c2;
        Self { psi: ex(|x| x.psi), theta: ex(|x| x.theta), a_b }
    }
}

/// The low-passed backward difference of mode 2 (the derivative in eq 20's L/R s + 1), for
/// a voltage or a regressor.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
struct Lead<T> {
    previous: T,
    /// [unit/s].
    derivative: T,
}

impl<T> Lead<T>
where
    T: Copy + Default + Add<Output = T> + Sub<Output = T> + Div<f64, Output = T>,
    f64: Mul<T, Output = T>,
{
    /// Takes the sample `x` (the first one has no slope) and returns the derivative:
    /// d_k = beta d_k-1 + (1 - beta) (x_k - x_k-1) / T.
    fn step(&mut self, x: T, beta: f64, t: f64, first: bool) -> T {
        let slope = if first { T::default() } else { (x - self.previous) / t };
        self.derivative = beta * self.derivative + (1.0 - beta) * slope;
        self.previous = x;
        self.derivative
    }
}

/// The controller's memory between samples.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
struct Memory {
    /// Integrator states I_k [V] (az, el).
    integral: [f64; 2],
    /// Last three samples, newest first; filled with the first sample at start.
    history: [Sampled; 3],
    /// Mode 2's derivatives of the mode 1 feedforward voltages (az, el) [V/s].
    lead: [Lead<f64>; 2],
    /// Mode 2's derivatives of the regressors, for the estimator.
    el_regressor_lead: Lead<nalgebra::Vector2<f64>>,
    az_regressor_lead: Lead<nalgebra::Vector4<f64>>,
    /// Voltage computed at the previous sample (applied now with `computation_delay`).
    pending: [f64; 2],
    samples: u64,
    adaptation: Adaptation,
    pointing: PointingMemory,
}

/// What a sample computes from the parameters alone (filter factors, the estimator's path
/// model): computed at the first sample after the parameters it derives from change, and
/// otherwise the same, to the bit, as computing it anew at every sample.
#[derive(Clone, Copy, Debug)]
struct Constants {
    /// The bits of every parameter the constants derive from.
    key: ConstantsKey,
    /// Mode 2's low-pass factor beta = exp(-2 pi f_c T).
    beta: f64,
    /// The loops (az, el) as the estimator sees them.
    loops: [AxisLoop; 2],
    adaptation: AdaptConstants,
}

type ConstantsKey = [u64; 12];

impl Constants {
    /// The bits of the parameters that [`Self::new`] reads: equal keys, equal constants.
    fn key(p: &ControllerParams) -> ConstantsKey {
        [
            p.t_sample,
            p.ff_cutoff,
            p.adapt.memory,
            p.az.k_p,
            p.az.k_i,
            p.el.k_p,
            p.el.k_i,
            p.az_model.k_j,
            p.az_model.k_v,
            p.el_model.k_j,
            p.el_model.k_v,
            f64::from(u8::from(p.computation_delay)),
        ]
        .map(f64::to_bits)
    }

    /// Whether these are the constants of `p` (every bit of the key equal).
    fn is_for(&self, p: &ControllerParams) -> bool {
        Self::key(p).iter().zip(&self.key).fold(0, |d, (a, b)| d | (a ^ b)) == 0
    }

    fn new(p: &ControllerParams) -> Self {
        let axis =
            |gains, model| AxisLoop { gains, model, t_sample: p.t_sample, computation_delay: p.computation_delay };
        let loops = [axis(p.az, p.az_model), axis(p.el, p.el_model)];
        Self {
            key: Self::key(p),
            beta: (-2.0 * std::f64::consts::PI * p.ff_cutoff * p.t_sample).exp(),
            loops,
            adaptation: AdaptConstants::new(&p.adapt, &loops),
        }
    }

    /// The constants of `p`, from `memo` when they were computed for the same parameters.
    fn of<'a>(memo: &'a mut Option<Self>, p: &ControllerParams) -> &'a Self {
        if memo.as_ref().is_some_and(|c| !c.is_for(p)) {
            *memo = None;
        }
        memo.get_or_insert_with(|| Self::new(p))
    }
}

/// The sampled controller.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Controller {
    pub params: ControllerParams,
    memory: Memory,
    /// The constants of the parameters of the last sample: not part of the controller's
    /// state (not serialized, not compared), rebuilt whenever they are missing or stale.
    #[serde(skip)]
    constants: Option<Constants>,
}

impl PartialEq for Controller {
    /// Equal parameters and memory (the constants follow from the parameters).
    fn eq(&self, other: &Self) -> bool {
        self.params == other.params && self.memory == other.memory
    }
}

/// One PI loop with saturation and conditional integration, its feedback scaled by `scale`
/// (1, or the payload-gyro azimuth loop's secant): (u, u_fb, new integral).
fn pi_step(g: &PiGains, t: f64, u_max: f64, e: f64, integral: f64, u_ff: f64, scale: f64) -> (f64, f64, f64) {
    let u_fb = scale * (g.k_p * e + integral);
    let raw = u_fb + u_ff;
    let u = raw.clamp(-u_max, u_max);
    let winding_up = raw.abs() > u_max && e * raw.signum() * (scale * g.k_i).signum() > 0.0;
    let next = if winding_up { integral } else { integral + g.k_i * t * e };
    (u, u_fb, next)
}

impl Controller {
    pub fn new(params: ControllerParams) -> Self {
        Self { params, memory: Memory::default(), constants: None }
    }

    /// Number of samples executed so far.
    pub fn samples(&self) -> u64 {
        self.memory.samples
    }

    /// The coefficients' estimates (the given coefficients until adaptation moves them, also
    /// before the first sample).
    pub fn estimates(&self) -> Estimates {
        if self.memory.samples == 0 {
            let p = &self.params;
            Estimates { el_a: p.ff_el_a, el_b: p.ff_el_b, az: p.ff_az }
        } else {
            self.memory.adaptation.estimates()
        }
    }

    /// The rate loops' references (az, el) the last sample acted on [rad/s]: mode 0's inputs,
    /// else the outer pointing loop's.
    pub fn rate_references(&self) -> [f64; 2] {
        self.memory.pointing.references()
    }

    /// Whether the last sample updated the estimates of (az, el) (see [`crate::adaptive`]).
    pub fn adapting(&self) -> [bool; 2] {
        self.memory.adaptation.adapting()
    }

    /// Executes one sample.
    pub fn sample(&mut self, m: &Measurements) -> Command {
        self.sample_at(m, None)
    }

    /// Executes one sample, taking the sines and cosines of the measured angles from
    /// `anchor` when it lies exactly at them (a closed loop's plant pose with ideal encoders).
    pub fn sample_at(&mut self, m: &Measurements, anchor: Option<&Anchor>) -> Command {
        let p = &self.params;
        let mem = &mut self.memory;
        let k = Constants::of(&mut self.constants, p);
        let first = mem.samples == 0;
        let now = Sampled { psi: m.psi, theta: m.theta, a_b: m.a_b };
        mem.history = if first { [now; 3] } else { [now, mem.history[0], mem.history[1]] };
        // Where the mode evaluates eqs 21 and 7: at the sample, or (mode 3) where the held
        // voltage acts on average, t_k + T/2 + L/R (+ T with the computation delay); the
        // accelerometer further ahead by its low-pass's lag (its group delay 1/(2 pi f_c)).
        let acc_lag = p.sensors.acc_lag();
        let at = |tau_e: f64| {
            let delay = if p.computation_delay { p.t_sample } else { 0.0 };
            let s = (0.5 * p.t_sample + tau_e + delay) / p.t_sample;
            let x = Sampled::extrapolated(&mem.history, s);
            if acc_lag == 0.0 {
                x
            } else {
                Sampled { a_b: Sampled::extrapolated(&mem.history, s + acc_lag / p.t_sample).a_b, ..x }
            }
        };
        // The sines and cosines of the sample's pose, taken once for the sample.
        let pose = match anchor {
            Some(a) if a.is_at(m.psi, m.theta) => *a.at_anchor(),
            _ => Pose::new(m.psi, m.theta),
        };
        let beta = k.beta;
        // What eqs 21 and 7 take (a_E, and the azimuth's regressor) at the sample, and where
        // the mode evaluates them: there too but in mode 3.
        let a_e_now = pose.rot_base_to_elevation() * m.a_b;
        let az_phi_now = azimuth_regressor_at(p.g, &pose, &m.a_b);
        let (a_e_at, az_phi_at) = if p.ff_mode == FeedforwardMode::Predictive {
            let (el, az) = (at(p.ff_tau_e), at(p.ff_az_tau_e));
            let (pose_el, pose_az) = (Pose::new(el.psi, el.theta), Pose::new(az.psi, az.theta));
            (pose_el.rot_base_to_elevation() * el.a_b, azimuth_regressor_at(p.g, &pose_az, &az.a_b))
        } else {
            (a_e_now, az_phi_now)
        };

        // The regressors the running mode multiplies the coefficients with (mode 1's in mode 0).
        let mut el_regressor = elevation_regressor_of(p.g, &a_e_at);
        let mut az_regressor = az_phi_at;
        let el_lead = mem.el_regressor_lead.step(el_regressor, beta, p.t_sample, first);
        let az_lead = mem.az_regressor_lead.step(az_regressor, beta, p.t_sample, first);
        if p.ff_mode == FeedforwardMode::Proper {
            el_regressor += el_lead * p.ff_tau_e;
            az_regressor += az_lead * p.ff_az_tau_e;
        }
        // The rate references: the inputs (mode 0), else the outer pointing loop's.
        let platform = m.aim.platform(&m.w_b);
        let (refs, pointed) = pointing::references(
            &p.pointing,
            &m.aim,
            &platform,
            (m.psi, m.theta, &pose),
            [m.omega_az_ref, m.omega_el_ref],
            p.t_sample,
            &mut mem.pointing,
        );
        let error = [refs[0] - m.azimuth_gyro(p.pointing.placement), refs[1] - m.omega_el];
        // Gyros on the payload: the azimuth loop acts on the cross-elevation rate, which the
        // azimuth drive moves by cos(theta).
        let secant = match p.pointing.placement {
            GyroPlacement::AzimuthFrame => 1.0,
            GyroPlacement::Payload => bounded_secant(pose.cos_theta, p.pointing.secant_max),
        };
        // The estimator models the azimuth drive's rate: on the payload, the cross-elevation
        // error scaled back by the secant (1 on the azimuth frame, the error unchanged).
        let sample = Sample {
            error: [error[0] * secant, error[1]],
            psi: m.psi,
            theta: m.theta,
            pose,
            a_b: m.a_b,
            el_regressor,
            az_regressor,
        };
        let given = Estimates { el_a: p.ff_el_a, el_b: p.ff_el_b, az: p.ff_az };
        let c = mem.adaptation.update(&p.adapt, &given, (&k.loops, &k.adaptation), &sample);

        let reduced =
            [azimuth_feedforward_of(&c.az, &az_phi_now), reduced_feedforward_of(c.el_a, c.el_b, p.g, &a_e_now)];
        let derivative = [
            mem.lead[0].step(reduced[0], beta, p.t_sample, first),
            mem.lead[1].step(reduced[1], beta, p.t_sample, first),
        ];
        let u_ff = |axis: usize, tau_e: f64| match p.ff_mode {
            FeedforwardMode::Off => 0.0,
            FeedforwardMode::Reduced => reduced[axis],
            FeedforwardMode::Proper => reduced[axis] + tau_e * derivative[axis],
            FeedforwardMode::Predictive if axis == 0 => azimuth_feedforward_of(&c.az, &az_phi_at),
            FeedforwardMode::Predictive => reduced_feedforward_of(c.el_a, c.el_b, p.g, &a_e_at),
        };
        let (u_ff_az, u_ff_el) = (u_ff(0, p.ff_az_tau_e), u_ff(1, p.ff_tau_e));

        // The drives cannot exceed their supply: the bus limits the voltage as u_max does.
        let limit = p.u_max.min(m.u_bus);
        let (u_az, u_fb_az, i_az) = pi_step(&p.az, p.t_sample, limit, error[0], mem.integral[0], u_ff_az, secant);
        let (u_el, u_fb_el, i_el) = pi_step(&p.el, p.t_sample, limit, error[1], mem.integral[1], u_ff_el, 1.0);
        mem.integral = [i_az, i_el];
        let saturated = [(u_fb_az + u_ff_az).abs() > limit, (u_fb_el + u_ff_el).abs() > limit];
        mem.adaptation.record(&sample, [u_ff_az, u_ff_el], saturated, &k.adaptation);

        // A delayed voltage meets the bus as it is now.
        let applied = if p.computation_delay { mem.pending.map(|u| u.clamp(-limit, limit)) } else { [u_az, u_el] };
        mem.pending = [u_az, u_el];
        mem.samples += 1;
        Command { u_az: applied[0], u_el: applied[1], u_ff_az, u_ff_el, u_fb_az, u_fb_el, pointing: pointed }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at_rest(theta: f64) -> Measurements {
        Measurements { theta, a_b: Vector3::new(0.0, 0.0, 9.81), ..Default::default() }
    }

    #[test]
    fn a_sample_at_its_own_pose_is_the_sample_and_a_foreign_pose_is_ignored() {
        for mode in [FeedforwardMode::Reduced, FeedforwardMode::Predictive] {
            let params = ControllerParams { ff_mode: mode, ..Default::default() };
            let (mut plain, mut own, mut foreign) =
                (Controller::new(params), Controller::new(params), Controller::new(params));
            for k in 0..50 {
                let t = k as f64 * 0.005;
                let m = Measurements {
                    psi: 0.3 + 0.1 * t,
                    theta: -0.7 + 0.2 * t,
                    omega_el: 0.19,
                    omega_el_ref: 0.2,
                    a_b: Vector3::new(0.5, -0.2, 9.81 + 8.0 * (60.0 * t).sin()),
                    ..Default::default()
                };
                let c = plain.sample(&m);
                assert_eq!(own.sample_at(&m, Some(&Anchor::new(m.psi, m.theta))), c);
                assert_eq!(foreign.sample_at(&m, Some(&Anchor::new(m.psi + 0.1, m.theta))), c);
            }
            assert_eq!(plain, own);
            assert_eq!(plain, foreign);
        }
    }

    #[test]
    fn reduced_feedforward_at_rest_is_the_fitted_sine() {
        let (a, b) = (3.42, 1.71);
        for theta in [-2.0, -0.5, 0.0, 0.3, 1.2, 3.0] {
            for psi in [0.0, 1.0, -2.5] {
                let u = reduced_feedforward(a, b, 9.81, psi, theta, &Vector3::new(0.0, 0.0, 9.81));
                assert!((u - (a * theta.sin() + b * theta.cos())).abs() < 1e-14);
            }
        }
    }

    #[test]
    fn reduced_feedforward_cancels_the_unbalance_torque_under_any_acceleration() {
        // u_ff k_t / R must equal -T_Ey for A, B of the erratum, whatever a_B and the angles.
        let plant = PlantParams::default();
        let (a, b) = plant.elevation_unbalance_coefficients();
        for a_b in [Vector3::new(2.0, -1.0, 17.0), Vector3::new(-5.0, 3.0, 1.0)] {
            for (psi, theta) in [(0.3, -0.7), (-1.1, 2.0)] {
                let u = reduced_feedforward(a, b, plant.g, psi, theta, &a_b);
                let t = plant.unbalance.torques(psi, theta, &a_b).el;
                assert!((u * plant.el.k_t / plant.el.r + t).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn pi_law_saturation_and_conditional_integration() {
        let params = ControllerParams { ff_mode: FeedforwardMode::Off, ..Default::default() };
        let mut c = Controller::new(params);
        let g = params.el;
        // Small error: linear PI, integral grows by K_i T e.
        let m = Measurements { omega_el_ref: 0.01, ..at_rest(0.0) };
        let c1 = c.sample(&m);
        assert!((c1.u_el - g.k_p * 0.01).abs() < 1e-12);
        let c2 = c.sample(&m);
        assert!((c2.u_el - (g.k_p * 0.01 + g.k_i * params.t_sample * 0.01)).abs() < 1e-12);
        // Large error: saturated, and the integral stops growing.
        let big = Measurements { omega_el_ref: 10.0, ..at_rest(0.0) };
        let s1 = c.sample(&big);
        let s2 = c.sample(&big);
        assert_eq!(s1.u_el, params.u_max);
        assert_eq!(s1.u_fb_el, s2.u_fb_el, "integrator wound up while saturated");
        // Saturated by the feedforward (30 V at theta = 0 > u_max): an error that pushes
        // further in does not integrate, one that pulls back out does.
        let ff = ControllerParams { ff_mode: FeedforwardMode::Reduced, ff_el_b: 30.0, ..params };
        let mut c = Controller::new(ff);
        let push = Measurements { omega_el_ref: 1e-3, ..at_rest(0.0) };
        let p1 = c.sample(&push);
        let p2 = c.sample(&push);
        assert_eq!(p1.u_el, params.u_max);
        assert_eq!(p1.u_fb_el, p2.u_fb_el, "integrated while pushing into saturation");
        let pull = Measurements { omega_el_ref: -1e-3, ..at_rest(0.0) };
        let q1 = c.sample(&pull);
        let q2 = c.sample(&pull);
        assert_eq!(q1.u_el, params.u_max);
        assert!((q2.u_fb_el - q1.u_fb_el + g.k_i * params.t_sample * 1e-3).abs() < 1e-12);
    }

    /// A bus below u_max is the limit instead: the voltage saturates at u_bus, the integral
    /// stops growing there, and a voltage held by the computation delay meets the bus as it
    /// is at the sample that applies it.
    #[test]
    fn the_bus_voltage_limits_below_u_max() {
        let params = ControllerParams { ff_mode: FeedforwardMode::Off, ..Default::default() };
        let g = params.el;
        let mut c = Controller::new(params);
        // K_p e = 0.1 K_p is above 12 V and below u_max.
        let e = 0.1;
        assert!(g.k_p * e > 12.0 && g.k_p * e < params.u_max, "{}", g.k_p * e);
        let sag = Measurements { omega_el_ref: e, u_bus: 12.0, ..at_rest(0.0) };
        let s1 = c.sample(&sag);
        let s2 = c.sample(&sag);
        assert_eq!((s1.u_el, s2.u_el), (12.0, 12.0));
        assert_eq!(s1.u_fb_el, s2.u_fb_el, "integrator wound up against the bus");
        // The nominal bus: the same error is not saturated.
        let mut n = Controller::new(params);
        let nominal = n.sample(&Measurements { u_bus: 28.0, ..sag });
        assert!((nominal.u_el - g.k_p * e).abs() < 1e-12);
        // Delayed: computed on 28 V, applied on 12 V.
        let mut d = Controller::new(ControllerParams { computation_delay: true, ..params });
        d.sample(&Measurements { u_bus: 28.0, ..sag });
        assert_eq!(d.sample(&sag).u_el, 12.0);
    }

    #[test]
    fn computation_delay_applies_the_previous_sample() {
        let params = ControllerParams { computation_delay: true, ..Default::default() };
        let mut c = Controller::new(params);
        let mut free = Controller::new(ControllerParams { computation_delay: false, ..params });
        let mut previous = 0.0;
        for k in 0..5 {
            let m = Measurements { omega_el_ref: 0.01 * k as f64, ..at_rest(0.2) };
            let delayed = c.sample(&m);
            let direct = free.sample(&m);
            assert_eq!(delayed.u_el, previous);
            previous = direct.u_el;
        }
    }

    #[test]
    fn predictive_mode_extrapolates_a_quadratic_exactly() {
        // Elevation moving with constant angular acceleration under a constant a_B: the
        // quadratic extrapolation predicts theta at t_k + T/2 + tau_e exactly.
        let params = ControllerParams { ff_mode: FeedforwardMode::Predictive, ..Default::default() };
        let mut c = Controller::new(params);
        let t = params.t_sample;
        let theta = |time: f64| 0.1 + 0.5 * time + 2.0 * time * time;
        let mut last = Command::default();
        for k in 0..4 {
            last = c.sample(&Measurements { theta: theta(k as f64 * t), ..at_rest(0.0) });
        }
        let ahead = 3.0 * t + 0.5 * t + params.ff_tau_e;
        let expected = params.ff_el_a * theta(ahead).sin() + params.ff_el_b * theta(ahead).cos();
        assert!((last.u_ff_el - expected).abs() < 1e-12, "{} vs {expected}", last.u_ff_el);
    }

    /// The constants are a cache: a controller whose parameters change between samples, each
    /// one the constants derive from in turn (the FMUs' tunables), computes exactly what a
    /// controller that computes them anew at every sample does, as after a deserialization,
    /// which leaves them out. Adaptation on, under vibration, in mode 2, so that every
    /// constant acts.
    #[test]
    fn cached_constants_follow_every_parameter_change_to_the_bit() {
        let t = 0.005;
        let m = |k: usize| Measurements {
            omega_az: 0.01 * (2.0 * 1.3 * k as f64 * t).sin(),
            omega_el: 0.2 + 0.01 * (2.0 * 2.7 * k as f64 * t).cos(),
            psi: 0.4 * (0.5 * k as f64 * t).sin(),
            theta: 0.3 + 0.2 * k as f64 * t,
            a_b: Vector3::new(0.0, 3.0 * (1.9 * k as f64 * t).sin(), 9.81 + 4.0 * (2.0 * 3.1 * k as f64 * t).sin()),
            omega_el_ref: 0.2,
            ..Default::default()
        };
        let adapt = AdaptParams { enabled: true, a_min: 0.0, v_min: 0.0, ..AdaptParams::default() };
        let start = ControllerParams { ff_mode: FeedforwardMode::Proper, adapt, ..Default::default() };
        let changes: [fn(&mut ControllerParams); 13] = [
            |p| p.t_sample = 0.004,
            |p| p.ff_cutoff = 20.0,
            |p| p.adapt.memory = 0.5,
            |p| p.az.k_p *= 0.9,
            |p| p.az.k_i *= 1.1,
            |p| p.el.k_p *= 0.8,
            |p| p.el.k_i *= 1.2,
            |p| p.az_model.k_j *= 1.3,
            |p| p.az_model.k_v *= 0.7,
            |p| p.el_model.k_j *= 0.6,
            |p| p.el_model.k_v *= 1.4,
            |p| p.computation_delay = true,
            |p| p.adapt.enabled = false,
        ];
        let mut cached = Controller::new(start);
        let mut fresh = Controller::new(start);
        let mut k = 0;
        for change in changes {
            for _ in 0..40 {
                let a = cached.sample(&m(k));
                fresh.constants = None;
                let b = fresh.sample(&m(k));
                assert_eq!(format!("{a:?}"), format!("{b:?}"), "sample {k}");
                assert_eq!(format!("{:?}", cached.memory), format!("{:?}", fresh.memory), "sample {k}");
                k += 1;
            }
            change(&mut cached.params);
            change(&mut fresh.params);
        }
        assert_ne!(cached.estimates().el_a, start.ff_el_a, "the estimates moved");
    }

    #[test]
    fn mode_codes_round_trip() {
        for code in 0..4 {
            assert_eq!(FeedforwardMode::from_code(code).unwrap().code(), code);
        }
        assert_eq!(FeedforwardMode::from_code(4), None);
        assert_eq!(FeedforwardMode::from_code(-1), None);
    }
}
