//! Online estimation of the unbalance feedforward coefficients: the coefficients
//! eq 21 multiplies, and their azimuth counterparts from eq 7, estimated while the carrier
//! vibrates, from what the controller samples anyway (gyro rate, encoders, accelerometer and
//! its own feedforward voltage).
//!
//! # The law: recursive least squares on the loop's own rate error
//!
//! Each axis' feedforward is linear in its coefficients, u_ff = c^T phi, with phi the mode's
//! regressor (eq 21's phi = (-a_Ex, a_Ez)/g for the elevation, [`azimuth_regressor`] for the
//! azimuth, evaluated where the mode evaluates it). The unbalance acts like a voltage
//! -c_true^T phi at the motor (the erratum of eqs 18-19), so with G(z) the sampled loop's
//! response from a voltage added to the motor's to the gyro rate, the rate error is
//! e = G[c_true^T phi] - G[u_ff]. The estimator keeps a model G^ of that path and forms
//!   y_k = e_k + G^[u_ff]_k  (the rate error feedforward off would have had)
//!   psi_k = G^[phi]_k       (the filtered regressor of filtered-x LMS),
//! so that y = psi^T c_true: a linear regression in the unknown coefficients, solved by
//! recursive least squares with exponential forgetting. Its fixed point makes the rate error
//! orthogonal to psi, i.e. it minimizes the rate error of the mode actually running, and an
//! inexact G^ moves only the speed of convergence, not the fixed point (as long as its phase
//! stays within 90 degrees of the true path).
//!
//! G^ is the rate loop itself: the drive linearized in sliding with the armature neglected
//! (eqs 8-9: K_J dOmega/dt + K_v Omega = u with K_J = R J / k_t, K_v = k_e + R sigma_2 / k_t),
//! held over each sample (exact zero-order-hold discretization), closed by the controller's
//! own PI gains, with the one-sample computation delay when it is on.
//!
//! # Freezing and bounds
//!
//! An axis adapts only at samples where the regression carries information, and otherwise
//! leaves its estimates and covariance untouched (to the bit):
//! - the carrier vibrates in the axis' plane: the RMS of the high-passed accelerometer
//!   (cutoff [`VIBRATION_HIGHPASS_HZ`], averaged over [`VIBRATION_AVERAGING_S`]) projected
//!   on the axis' torque plane (x-z of E for the elevation, x-y of A for the azimuth) exceeds
//!   `a_min`. At rest, or under a vertical vibration for the azimuth, it is exactly zero;
//! - the voltage was not saturated and the joint rate (from the encoder) stayed above
//!   `v_min` (stick-slip: the linear path model fails) for the last [`HOLDOFF_S`].
//!
//! The estimates are projected onto the box start value +- `bound` [V] after every update, in
//! the least squares' own metric (the inverse covariance): plain clamping would leave the
//! covariance's correlations pushing the other coefficients the wrong way. The covariance's
//! trace is kept at or below its start value (no wind-up in directions a fixed elevation
//! angle does not excite).

use crate::design::PiGains;
use crate::kinematics::Pose;
use crate::params::{AxisParams, PlantParams};
use nalgebra::{SMatrix, SVector, Vector2, Vector3, Vector4};
use serde::{Deserialize, Serialize};

/// Cutoff of the high-pass that separates the carrier's vibration from gravity [Hz].
pub const VIBRATION_HIGHPASS_HZ: f64 = 0.05;
/// Averaging time of the vibration level [s].
pub const VIBRATION_AVERAGING_S: f64 = 0.5;
/// Adaptation stays frozen this long after a saturated sample or a joint rate below `v_min`
/// [s]: the loop's transient from the nonlinearity has settled by then (PI zero at 81 ms for
/// the paper's gains).
pub const HOLDOFF_S: f64 = 0.25;

/// Settings of the adaptation, shared by both axes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdaptParams {
    /// Adaptation on (`ff_adapt`). Off, the feedforward uses the given coefficients and the
    /// estimates stay at them.
    pub enabled: bool,
    /// Forgetting time constant of the least squares [s]: data older than this weighs
    /// 1/e. Range [1e-3, 1e6]; default 2 s.
    pub memory: f64,
    /// Initial (and largest) covariance per coefficient, in units of the coefficients
    /// normalized by the loop's K_p (dimensionless). Range [1e-9, 1e6]; default 1. Larger
    /// converges faster from a poor start and trusts the start values less.
    pub gain: f64,
    /// Half-width of the box around the start values the estimates stay in [V]. Range
    /// [0, 1e3]; default 10 V.
    pub bound: f64,
    /// Vibration level below which adaptation freezes [m/s2 RMS]. Range [0, 1e3]; default
    /// 0.05 m/s2; 0 adapts even without vibration.
    pub a_min: f64,
    /// Joint rate below which the axis' adaptation freezes [rad/s] (stick-slip). Range
    /// [0, 1e3]; default 0.05 rad/s (the Stribeck velocity of Table I).
    pub v_min: f64,
}

impl Default for AdaptParams {
    fn default() -> Self {
        Self { enabled: false, memory: 2.0, gain: 1.0, bound: 10.0, a_min: 0.05, v_min: 0.05 }
    }
}

/// `Ok` if `x` lies in [lo, hi], else a message naming the parameter `name`.
fn in_range(name: &str, x: f64, lo: f64, hi: f64, unit: &str) -> Result<(), String> {
    if (lo..=hi).contains(&x) {
        Ok(())
    } else {
        Err(format!("{name} = {x} {unit} is outside its range [{lo:e}, {hi:e}] {unit}; set it within the range"))
    }
}

impl AdaptParams {
    /// Whether every setting lies in its documented range; the message names the offending
    /// one as the FMUs do (`ff_adapt_memory`, `ff_adapt_gain`, `ff_adapt_bound`,
    /// `ff_adapt_a_min`, `ff_adapt_v_min`).
    pub fn validate(&self) -> Result<(), String> {
        in_range("ff_adapt_memory", self.memory, 1e-3, 1e6, "s")?;
        in_range("ff_adapt_gain", self.gain, 1e-9, 1e6, "(dimensionless)")?;
        in_range("ff_adapt_bound", self.bound, 0.0, 1e3, "V")?;
        in_range("ff_adapt_a_min", self.a_min, 0.0, 1e3, "m/s2")?;
        in_range("ff_adapt_v_min", self.v_min, 0.0, 1e3, "rad/s")
    }
}

/// The controller's model of one drive for the adaptation's path: eqs 8-9 linearized in
/// sliding with the armature neglected, K_J dOmega/dt + K_v Omega = u.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DriveModel {
    /// K_J = R J / k_t [V.s2/rad]. Range (0, 1e6].
    pub k_j: f64,
    /// K_v = k_e + R sigma_2 / k_t [V.s/rad] (back-EMF and viscous friction). Range [0, 1e6].
    pub k_v: f64,
}

impl DriveModel {
    /// Whether K_J lies in (0, 1e6] and K_v in [0, 1e6]; the message names the parameter of
    /// `axis` (`el`, `az`) as the FMUs do (`el_adapt_K_J`, `el_adapt_K_v`).
    pub fn validate(&self, axis: &str) -> Result<(), String> {
        in_range(&format!("{axis}_adapt_K_J"), self.k_j, 0.0, 1e6, "V.s2/rad")?;
        if self.k_j == 0.0 {
            return Err(format!("{axis}_adapt_K_J must be positive: it is R J / k_t of the drive"));
        }
        in_range(&format!("{axis}_adapt_K_v"), self.k_v, 0.0, 1e6, "V.s/rad")
    }

    /// The model of a drive with parameters `a`.
    pub fn of(a: &AxisParams) -> Self {
        let viscous = if a.friction.enabled { a.friction.sigma_2 } else { 0.0 };
        Self { k_j: a.r * a.j / a.k_t, k_v: a.k_e + a.r * viscous / a.k_t }
    }
}

/// Azimuth feedforward coefficients [V]: the first mass moment about the azimuth axis
/// p(theta) = m_A r_A + m_E r_EA(theta), r_EA = (R_A^E)^T r_E (eq 7), in voltage units
/// (R/k_t of the azimuth drive times g):
/// p_x(theta) = p_x0 + p_xc cos(theta) + p_xs sin(theta), p_y.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AzimuthCoefficients {
    /// g m_A r_Ax R/k_t.
    pub p_x0: f64,
    /// g m_E r_Ex R/k_t (the elevation's B with the azimuth drive's R/k_t).
    pub p_xc: f64,
    /// g m_E r_Ez R/k_t (the elevation's A with the azimuth drive's R/k_t).
    pub p_xs: f64,
    /// g (m_A r_Ay + m_E r_Ey) R/k_t.
    pub p_y: f64,
}

impl AzimuthCoefficients {
    /// The coefficients the plant parameters imply (what a perfect estimate reaches).
    pub fn of(plant: &PlantParams) -> Self {
        let s = plant.g * plant.az.r / plant.az.k_t;
        let u = &plant.unbalance;
        Self {
            p_x0: s * u.m_a * u.r_a.x,
            p_xc: s * u.m_e * u.r_e.x,
            p_xs: s * u.m_e * u.r_e.z,
            p_y: s * (u.m_a * u.r_a.y + u.m_e * u.r_e.y),
        }
    }

    fn to_vector(self) -> Vector4<f64> {
        Vector4::new(self.p_x0, self.p_xc, self.p_xs, self.p_y)
    }

    fn from_vector(v: &Vector4<f64>) -> Self {
        Self { p_x0: v[0], p_xc: v[1], p_xs: v[2], p_y: v[3] }
    }
}

/// Eq 21's regressor with the contract's sign: u_ff_el = (A, B) . phi, phi = (-a_Ex, a_Ez)/g.
pub fn elevation_regressor(g: f64, psi: f64, theta: f64, a_b: &Vector3<f64>) -> Vector2<f64> {
    elevation_regressor_at(g, &Pose::new(psi, theta), a_b)
}

/// [`elevation_regressor`] at a pose whose sines and cosines are known.
pub fn elevation_regressor_at(g: f64, pose: &Pose, a_b: &Vector3<f64>) -> Vector2<f64> {
    elevation_regressor_of(g, &(pose.rot_base_to_elevation() * a_b))
}

/// [`elevation_regressor`] of the acceleration a_E = R_B^E a_B.
pub fn elevation_regressor_of(g: f64, a_e: &Vector3<f64>) -> Vector2<f64> {
    Vector2::new(-a_e.x / g, a_e.z / g)
}

/// The azimuth's regressor (eq 7): the voltage cancelling T_Az = p_x a_Ay - p_y a_Ax is
/// (p_y a_Ax - p_x(theta) a_Ay)/g in the units of [`AzimuthCoefficients`], i.e.
/// c . phi with phi = (-a_Ay, -cos(theta) a_Ay, -sin(theta) a_Ay, a_Ax)/g, a_A = R_B^A a_B.
pub fn azimuth_regressor(g: f64, psi: f64, theta: f64, a_b: &Vector3<f64>) -> Vector4<f64> {
    azimuth_regressor_at(g, &Pose::new(psi, theta), a_b)
}

/// [`azimuth_regressor`] at a pose whose sines and cosines are known.
pub fn azimuth_regressor_at(g: f64, pose: &Pose, a_b: &Vector3<f64>) -> Vector4<f64> {
    let a_a = pose.rot_base_to_azimuth() * a_b;
    let (s, c) = (pose.sin_theta, pose.cos_theta);
    Vector4::new(-a_a.y, -c * a_a.y, -s * a_a.y, a_a.x) / g
}

/// The azimuth feedforward voltage c . phi [V] (a negative zero is returned as +0, so zero
/// coefficients leave the azimuth loop exactly as without feedforward).
pub fn azimuth_feedforward(c: &AzimuthCoefficients, g: f64, psi: f64, theta: f64, a_b: &Vector3<f64>) -> f64 {
    azimuth_feedforward_at(c, g, &Pose::new(psi, theta), a_b)
}

/// [`azimuth_feedforward`] at a pose whose sines and cosines are known.
pub fn azimuth_feedforward_at(c: &AzimuthCoefficients, g: f64, pose: &Pose, a_b: &Vector3<f64>) -> f64 {
    azimuth_feedforward_of(c, &azimuth_regressor_at(g, pose, a_b))
}

/// [`azimuth_feedforward`] of the regressor `phi` ([`azimuth_regressor`]).
pub fn azimuth_feedforward_of(c: &AzimuthCoefficients, phi: &Vector4<f64>) -> f64 {
    c.to_vector().dot(phi) + 0.0
}

/// What one axis' loop looks like to the estimator at a sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisLoop {
    pub gains: PiGains,
    pub model: DriveModel,
    pub t_sample: f64,
    pub computation_delay: bool,
}

/// Coefficients (n, d) of G^(z) = n(z^-1)/d(z^-1), both of degree 3 in z^-1 (n_0 = 0, d_0 = 1).
type PathCoefficients = ([f64; 3], [f64; 3]);

/// Coefficients of G^(z): the loop's response from a voltage added to the motor's to the
/// sampled rate.
fn path_coefficients(l: &AxisLoop) -> PathCoefficients {
    let (t, m) = (l.t_sample, l.model);
    // Held voltage to sampled rate: Omega_k+1 = a Omega_k + b u_k.
    let x = m.k_v * t / m.k_j;
    let a = (-x).exp();
    let b = if x > 1e-12 { -(-x).exp_m1() / m.k_v } else { t / m.k_j };
    let (kp, kit) = (l.gains.k_p, l.gains.k_i * t);
    // G = P / (1 + C P), P = b/(z - a), C = K_p + K_i T/(z - 1), times z^-1 with the delay.
    if l.computation_delay {
        ([0.0, b, -b], [-(1.0 + a), a + b * kp, b * (kit - kp)])
    } else {
        ([b, -b, 0.0], [b * kp - (1.0 + a), a + b * (kit - kp), 0.0])
    }
}

/// What one axis' estimator derives from the parameters alone.
#[derive(Clone, Copy, Debug, PartialEq)]
struct AxisConstants {
    path: PathCoefficients,
    /// [`HOLDOFF_S`] in samples.
    holdoff: u32,
    /// The least squares' forgetting factor per sample, lambda = exp(-T / memory).
    lambda: f64,
}

impl AxisConstants {
    fn new(p: &AdaptParams, l: &AxisLoop) -> Self {
        Self {
            path: path_coefficients(l),
            holdoff: (HOLDOFF_S / l.t_sample).ceil() as u32,
            lambda: (-l.t_sample / p.memory).exp(),
        }
    }
}

/// The adaptation's constants of both axes: functions of the settings, the loops and T
/// only, the same at every sample, so that a caller computes them once per parameter change
/// ([`Adaptation::update`] takes them).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdaptConstants {
    /// (az, el).
    axes: [AxisConstants; 2],
    vibration: VibrationFactors,
}

impl AdaptConstants {
    /// The constants of the settings `p` for the loops (az, el).
    pub fn new(p: &AdaptParams, loops: &[AxisLoop; 2]) -> Self {
        Self {
            axes: [AxisConstants::new(p, &loops[0]), AxisConstants::new(p, &loops[1])],
            vibration: VibrationFactors::new(loops[0].t_sample),
        }
    }
}

/// Sweeps of [`project`]'s coordinate descent: each halves the distance to the constrained
/// minimum at least for the well-conditioned covariances the trace cap leaves; 16 reach
/// rounding for 4 coefficients.
const PROJECTION_SWEEPS: usize = 16;

/// The point of the box `centre` +- `bound` nearest to `x` in the metric of the inverse
/// covariance `p` (the least-squares cost's own metric, so that a coefficient held at the
/// box's edge moves the others where the data want them, Goodwin and Sin's projection):
/// cyclic coordinate descent on (z - x)^T p^-1 (z - x), started from `x` clamped. Plain
/// clamping when `p` cannot be inverted.
fn project<const N: usize>(
    x: SVector<f64, N>,
    centre: &SVector<f64, N>,
    bound: f64,
    p: &SMatrix<f64, N, N>,
) -> SVector<f64, N> {
    let clamp = |i: usize, v: f64| v.clamp(centre[i] - bound, centre[i] + bound);
    let mut z = SVector::<f64, N>::from_fn(|i, _| clamp(i, x[i]));
    if z == x {
        return x;
    }
    let Some(h) = p.try_inverse() else { return z };
    for _ in 0..PROJECTION_SWEEPS {
        for i in 0..N {
            if h[(i, i)] > 0.0 {
                let gradient = h.row(i).transpose().dot(&(z - x));
                z[i] = clamp(i, z[i] - gradient / h[(i, i)]);
            }
        }
    }
    z
}

/// A signal of `N` channels through G^, with its last three inputs and outputs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
struct Path<const N: usize> {
    input: [SVector<f64, N>; 3],
    output: [SVector<f64, N>; 3],
}

impl<const N: usize> Default for Path<N> {
    fn default() -> Self {
        Self { input: [SVector::zeros(); 3], output: [SVector::zeros(); 3] }
    }
}

impl<const N: usize> Path<N> {
    /// The output at this sample (from the inputs up to the previous one).
    fn output(&mut self, (n, d): &PathCoefficients) -> SVector<f64, N> {
        let (x, y) = (&self.input, &self.output);
        let out = x[0] * n[0] + x[1] * n[1] + x[2] * n[2] - (y[0] * d[0] + y[1] * d[1] + y[2] * d[2]);
        self.output = [out, y[0], y[1]];
        out
    }

    /// Records this sample's input.
    fn push(&mut self, x: SVector<f64, N>) {
        self.input = [x, self.input[0], self.input[1]];
    }
}

/// The estimator of one axis' `N` coefficients.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Estimator<const N: usize> {
    /// Current estimates [V].
    estimate: SVector<f64, N>,
    /// The start values (centre of the box), set from the given coefficients.
    start: SVector<f64, N>,
    seeded: bool,
    covariance: SMatrix<f64, N, N>,
    regressor: Path<N>,
    feedforward: Path<1>,
    /// Samples left before adaptation may resume after saturation or stick-slip.
    holdoff: u32,
    previous_angle: f64,
    /// Whether the last sample updated the estimates.
    adapting: bool,
}

impl<const N: usize> Default for Estimator<N> {
    fn default() -> Self {
        Self {
            estimate: SVector::zeros(),
            start: SVector::zeros(),
            seeded: false,
            covariance: SMatrix::zeros(),
            regressor: Path::default(),
            feedforward: Path::default(),
            holdoff: 0,
            previous_angle: 0.0,
            adapting: false,
        }
    }
}

/// One axis' sample, as the estimator needs it.
#[derive(Clone, Copy, Debug, PartialEq)]
struct AxisSample {
    /// Rate error omega_ref - omega [rad/s].
    error: f64,
    /// Joint angle (encoder) [rad].
    angle: f64,
    /// Mean square of the vibration in the axis' plane [m2/s4]: the level is its root.
    vibration_power: f64,
}

impl<const N: usize> Estimator<N> {
    /// The current estimates.
    pub fn estimate(&self) -> SVector<f64, N> {
        self.estimate
    }

    /// Starts from `given` whenever it differs from the start values (first sample, or the
    /// coefficients set anew).
    fn seed(&mut self, given: &SVector<f64, N>, p: &AdaptParams, angle: f64) {
        let same = self.seeded && given.iter().zip(self.start.iter()).all(|(a, b)| a.to_bits() == b.to_bits());
        if !same {
            if !self.seeded {
                self.previous_angle = angle;
            }
            *self = Self {
                estimate: *given,
                start: *given,
                seeded: true,
                covariance: SMatrix::identity() * p.gain,
                ..*self
            };
        }
    }

    /// Before the feedforward of this sample: seeds from `given`, runs the filters, and
    /// updates the estimates if the data are informative. Returns the coefficients the
    /// feedforward uses now.
    fn update(
        &mut self,
        given: &SVector<f64, N>,
        p: &AdaptParams,
        (l, k): (&AxisLoop, &AxisConstants),
        s: &AxisSample,
    ) -> SVector<f64, N> {
        self.seed(given, p, s.angle);
        let psi = self.regressor.output(&k.path);
        let y = s.error + self.feedforward.output(&k.path)[0];
        let rate = (s.angle - self.previous_angle) / l.t_sample;
        self.previous_angle = s.angle;
        if rate.abs() < p.v_min {
            self.holdoff = k.holdoff;
        }
        // Only adaptation reads the level: off, its root is not taken.
        self.adapting = p.enabled && self.holdoff == 0 && s.vibration_power.sqrt() > p.a_min;
        self.holdoff = self.holdoff.saturating_sub(1);
        if self.adapting {
            // Normalized by K_p: the rate error in volts of proportional action.
            let scale = l.gains.k_p.abs().max(f64::MIN_POSITIVE);
            let (psi, y) = (psi * scale, y * scale);
            let lambda = k.lambda;
            let pp = self.covariance * psi;
            let k = pp / (lambda + psi.dot(&pp));
            self.estimate += k * (y - psi.dot(&self.estimate));
            let cov = (self.covariance - k * pp.transpose()) / lambda;
            let cov = (cov + cov.transpose()) * 0.5;
            let cap = p.gain * N as f64;
            let trace = cov.trace();
            self.covariance = if trace > cap { cov * (cap / trace) } else { cov };
            self.estimate = project(self.estimate, &self.start, p.bound, &self.covariance);
        }
        if p.enabled {
            self.estimate
        } else {
            *given
        }
    }

    /// After the feedforward of this sample: records its regressor and voltage, and whether
    /// the voltage saturated.
    fn record(&mut self, regressor: SVector<f64, N>, u_ff: f64, saturated: bool, k: &AxisConstants) {
        self.regressor.push(regressor);
        self.feedforward.push(SVector::<f64, 1>::new(u_ff));
        if saturated {
            self.holdoff = k.holdoff;
        }
    }
}

/// The vibration level's filter factors at sample period `t`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct VibrationFactors {
    /// The high-pass's, exp(-2 pi f_hp T).
    alpha: f64,
    /// The averaging's, exp(-T / T_avg).
    beta: f64,
}

impl VibrationFactors {
    fn new(t: f64) -> Self {
        Self {
            alpha: (-2.0 * std::f64::consts::PI * VIBRATION_HIGHPASS_HZ * t).exp(),
            beta: (-t / VIBRATION_AVERAGING_S).exp(),
        }
    }
}

/// The carrier's vibration level from the sampled accelerometer: high-passed, averaged.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
struct VibrationLevel {
    previous: Vector3<f64>,
    high_passed: Vector3<f64>,
    /// Mean squares in the elevation and azimuth planes [m2/s4].
    power: [f64; 2],
    started: bool,
}

impl VibrationLevel {
    /// Updates with the sample `a_b` at pose (psi, theta): the mean squares (elevation,
    /// azimuth) [m2/s4], whose roots are the RMS levels.
    fn update(&mut self, a_b: &Vector3<f64>, pose: &Pose, f: &VibrationFactors) -> [f64; 2] {
        let &VibrationFactors { alpha, beta } = f;
        if !self.started {
            *self = Self { previous: *a_b, started: true, ..Self::default() };
        }
        self.high_passed = (self.high_passed + a_b - self.previous) * alpha;
        self.previous = *a_b;
        let h = self.high_passed;
        let el_y = pose.rot_base_to_elevation().row(1).transpose().dot(&h);
        let planes = [h.norm_squared() - el_y * el_y, h.x * h.x + h.y * h.y];
        for (p, x) in self.power.iter_mut().zip(planes) {
            *p = beta * *p + (1.0 - beta) * x.max(0.0);
        }
        self.power
    }
}

/// The current estimates of both axes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Estimates {
    /// Elevation A, B [V].
    pub el_a: f64,
    pub el_b: f64,
    pub az: AzimuthCoefficients,
}

/// The adaptation's state for both axes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Adaptation {
    el: Estimator<2>,
    az: Estimator<4>,
    vibration: VibrationLevel,
}

/// Measurements of both axes at a sample, with each axis' regressor for the running mode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    pub error: [f64; 2],
    pub psi: f64,
    pub theta: f64,
    /// Sines and cosines of psi and theta.
    pub pose: Pose,
    pub a_b: Vector3<f64>,
    pub el_regressor: Vector2<f64>,
    pub az_regressor: Vector4<f64>,
}

impl Adaptation {
    /// Whether the last sample updated the estimates of (az, el): adaptation on and none of
    /// the freezing rules holding.
    pub fn adapting(&self) -> [bool; 2] {
        [self.az.adapting, self.el.adapting]
    }

    pub fn estimates(&self) -> Estimates {
        let el = self.el.estimate();
        Estimates { el_a: el[0], el_b: el[1], az: AzimuthCoefficients::from_vector(&self.az.estimate()) }
    }

    /// Runs the estimators at a sample, before its feedforward; returns the coefficients the
    /// feedforward uses now: the estimates when adapting, the given ones otherwise. `k` are
    /// the constants of `p` and `loops` ([`AdaptConstants::new`]).
    pub fn update(
        &mut self,
        p: &AdaptParams,
        given: &Estimates,
        (loops, k): (&[AxisLoop; 2], &AdaptConstants),
        s: &Sample,
    ) -> Estimates {
        let [vib_el, vib_az] = self.vibration.update(&s.a_b, &s.pose, &k.vibration);
        let az = AxisSample { error: s.error[0], angle: s.psi, vibration_power: vib_az };
        let el = AxisSample { error: s.error[1], angle: s.theta, vibration_power: vib_el };
        let az = self.az.update(&given.az.to_vector(), p, (&loops[0], &k.axes[0]), &az);
        let el = self.el.update(&Vector2::new(given.el_a, given.el_b), p, (&loops[1], &k.axes[1]), &el);
        Estimates { el_a: el[0], el_b: el[1], az: AzimuthCoefficients::from_vector(&az) }
    }

    /// Records this sample's regressors, feedforward voltages (az, el) and saturation.
    pub fn record(&mut self, s: &Sample, u_ff: [f64; 2], saturated: [bool; 2], k: &AdaptConstants) {
        self.az.record(s.az_regressor, u_ff[0], saturated[0], &k.axes[0]);
        self.el.record(s.el_regressor, u_ff[1], saturated[1], &k.axes[1]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::loop_gain;
    use nalgebra::Complex;

    #[test]
    fn the_azimuth_feedforward_cancels_the_azimuth_unbalance_torque_of_eq_7() {
        // u_ff_az k_t / R must equal -T_Az (kinematics.rs) for the coefficients the plant
        // implies, whatever the pose and the acceleration; likewise eq 21 for the elevation.
        let mut plant = PlantParams::default();
        plant.unbalance.r_e = Vector3::new(1e-3, -0.7e-3, 2e-3);
        plant.unbalance.r_a = Vector3::new(0.4e-3, 1.1e-3, 5e-3);
        plant.az.r = 12.0;
        let c = AzimuthCoefficients::of(&plant);
        let (a, b) = plant.elevation_unbalance_coefficients();
        for a_b in [Vector3::new(2.0, -1.0, 17.0), Vector3::new(-5.0, 3.0, 1.0), Vector3::new(0.0, 0.0, 9.81)] {
            for (psi, theta) in [(0.3, -0.7), (-1.1, 2.0), (0.0, 0.0)] {
                let t = plant.unbalance.torques(psi, theta, &a_b);
                let u = azimuth_feedforward(&c, plant.g, psi, theta, &a_b);
                assert!((u * plant.az.k_t / plant.az.r + t.az).abs() < 1e-15, "{u} vs {}", t.az);
                let u_el = Vector2::new(a, b).dot(&elevation_regressor(plant.g, psi, theta, &a_b));
                assert!((u_el * plant.el.k_t / plant.el.r + t.el).abs() < 1e-15);
            }
        }
        // Zero coefficients give +0, never -0.
        let zero = azimuth_feedforward(&AzimuthCoefficients::default(), 9.81, 0.5, 0.5, &Vector3::new(-1.0, -2.0, 9.0));
        assert_eq!(zero.to_bits(), 0.0f64.to_bits());
    }

    #[test]
    fn settings_outside_their_ranges_are_named() {
        assert_eq!(AdaptParams::default().validate(), Ok(()));
        let plant = PlantParams::default();
        assert_eq!(DriveModel::of(&plant.el).validate("el"), Ok(()));
        for (p, name) in [
            (AdaptParams { memory: 0.0, ..Default::default() }, "ff_adapt_memory"),
            (AdaptParams { gain: f64::NAN, ..Default::default() }, "ff_adapt_gain"),
            (AdaptParams { bound: -1.0, ..Default::default() }, "ff_adapt_bound"),
            (AdaptParams { a_min: f64::INFINITY, ..Default::default() }, "ff_adapt_a_min"),
            (AdaptParams { v_min: -0.1, ..Default::default() }, "ff_adapt_v_min"),
        ] {
            let e = p.validate().unwrap_err();
            assert!(e.starts_with(name) && e.contains("range"), "{e}");
        }
        let e = DriveModel { k_j: 0.0, k_v: 1.0 }.validate("az").unwrap_err();
        assert!(e.starts_with("az_adapt_K_J"), "{e}");
        let e = DriveModel { k_j: 1.0, k_v: -1.0 }.validate("el").unwrap_err();
        assert!(e.starts_with("el_adapt_K_v"), "{e}");
    }

    #[test]
    fn projection_finds_the_nearest_point_of_the_box_in_the_covariance_metric() {
        // Correlated covariance: the nearest box point is not the clamped one. Checked
        // against a fine grid search of the box.
        let p = nalgebra::Matrix2::new(1.0, -0.8, -0.8, 1.0);
        let h = p.try_inverse().unwrap();
        let centre = Vector2::new(1.0, 2.0);
        for x in [Vector2::new(3.0, 2.5), Vector2::new(-1.0, 0.0), Vector2::new(1.2, 4.0), Vector2::new(1.1, 1.9)] {
            let z = project(x, &centre, 0.5, &p);
            let cost = |z: Vector2<f64>| (z - x).dot(&(h * (z - x)));
            let mut best = (f64::INFINITY, centre);
            for i in 0..=400 {
                for j in 0..=400 {
                    let g = centre + Vector2::new(-0.5 + i as f64 / 400.0, -0.5 + j as f64 / 400.0);
                    if cost(g) < best.0 {
                        best = (cost(g), g);
                    }
                }
            }
            assert!((z - centre).amax() <= 0.5, "{z} outside the box");
            assert!(cost(z) <= best.0 + 1e-9, "{x}: {z} costs {} > grid {} at {}", cost(z), best.0, best.1);
        }
        // Inside the box: unchanged.
        assert_eq!(project(Vector2::new(1.1, 1.9), &centre, 0.5, &p), Vector2::new(1.1, 1.9));
    }

    /// G^(e^jwT) from the filter's coefficients.
    fn response(l: &AxisLoop, w: f64) -> Complex<f64> {
        let (n, d) = path_coefficients(l);
        let zi = |k: i32| Complex::new(0.0, -w * l.t_sample * k as f64).exp();
        let num = n[0] * zi(1) + n[1] * zi(2) + n[2] * zi(3);
        let den = Complex::new(1.0, 0.0) + d[0] * zi(1) + d[1] * zi(2) + d[2] * zi(3);
        num / den
    }

    #[test]
    fn the_path_model_is_the_sampled_rate_loop_of_the_design() {
        // design.rs derives the loop gain independently: C(e^jwT) H(jw) P(jw), with the hold's
        // exact response and the armature. The path from a voltage at the motor to the sampled
        // rate is H P / (1 + C H P) (times e^-jwT with the computation delay). The estimator's
        // model neglects the armature (0.4 ms: 1.4 degrees at 10 Hz) and the hold's aliases:
        // within 3 % and 3 degrees over the chirp's band, 0.1 to 10 Hz.
        let plant = PlantParams::default();
        let gains = PiGains { k_p: 130.0, k_i: 1600.0 };
        let t = 0.005;
        for delay in [false, true] {
            let l = AxisLoop { gains, model: DriveModel::of(&plant.el), t_sample: t, computation_delay: delay };
            for f in [0.1, 0.5, 1.0, 3.0, 7.0, 10.0] {
                let w = 2.0 * std::f64::consts::PI * f;
                let hp = loop_gain(&plant.el, &PiGains { k_p: 1.0, k_i: 0.0 }, t, w);
                let hp = if delay { hp * Complex::new(0.0, -w * t).exp() } else { hp };
                let c =
                    loop_gain(&plant.el, &gains, t, w) / loop_gain(&plant.el, &PiGains { k_p: 1.0, k_i: 0.0 }, t, w);
                let exact = hp / (1.0 + c * hp);
                let model = response(&l, w);
                let (ratio, phase) = ((model / exact).norm(), (model / exact).arg().to_degrees());
                assert!(
                    (ratio - 1.0).abs() < 0.03 && phase.abs() < 3.0,
                    "{f} Hz, delay {delay}: gain ratio {ratio}, phase {phase} deg"
                );
            }
        }
    }
}
