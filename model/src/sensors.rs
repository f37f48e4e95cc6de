//! The gyros, the accelerometer and the encoders as a real platform has them: bandwidth,
//! white noise, bias and quantization. Everything is off by default
//! ([`SensorParams::default`]: ideal sensors), so that the paper's results stay bit-identical.
//!
//! Each effect sits where its physics is:
//! - bandwidth is continuous dynamics before the sample: a first-order low-pass
//!   tau dy/dt = u - y per channel (two gyros, three accelerometer axes), tau = 1/(2 pi f_c),
//!   the paper's "the dynamics of the accelerometer can not be neglected" (Sec. V). The closed
//!   loop integrates it on a fixed grid of [`SUBSTEPS`] points per sample period, exactly for
//!   an input linear between grid points ([`Lag::update`]): the gyro input is the plant's rate
//!   at the two ends of a grid interval, the accelerometer's the carrier acceleration there as
//!   the current step's motion gives it (so an input held over a communication step is
//!   constant, and exact). The grid is the sample clock's, so it does not depend on the
//!   importer's step (a step ending inside a grid interval would take the whole interval's
//!   input from the new step's motion; steps that are multiples of T / SUBSTEPS never do).
//!   Only the gyros' input needs the plant's state at the grid points, so only a gyro
//!   bandwidth stops the plant's integration there (SUBSTEPS integrator steps per sample at
//!   least); the accelerometer's is the carrier's motion, integrated beside the plant at no
//!   integrator step.
//! - white noise, bias and quantization act at the sample t_k. White noise of one-sided
//!   density N [unit/sqrt(Hz)] read by a sampler of period T, band-limited to the Nyquist
//!   frequency 1/(2T), has the per-sample standard deviation sigma = N / sqrt(T). A gyro's
//!   angle random walk ARW [deg/sqrt(h)] is the rate noise density ARW pi/180 / 60
//!   [rad/s/sqrt(Hz)] ([`arw_to_density`]).
//! - the noise is counter based: sample k of channel c is a pure function of (seed, k, c)
//!   ([`gaussian`]), so no generator state depends on how an importer cuts its steps, and the
//!   same run twice is bit-identical.
//! - encoders read round(angle / q) q with q = 2 pi / 2^bits.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Grid points per sample period on which the bandwidth low-passes are integrated.
pub const SUBSTEPS: u32 = 20;

/// The sensors' parameters; every default is the ideal sensor.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SensorParams {
    /// Seed of the noise (the same seed, the same noise).
    pub seed: u64,
    /// One-sided power spectral density N^2 of both gyros' rate noise [rad2/s] (0: none);
    /// the density N [rad/s/sqrt(Hz)] is its square root ([`Self::gyro_noise_density`]).
    /// Kept as N^2, the form the FMUs take (FMI units have integer exponents).
    pub gyro_noise_psd: f64,
    /// Gyro biases [rad/s].
    pub gyro_bias_az: f64,
    pub gyro_bias_el: f64,
    /// Gyro bandwidth (first-order cutoff) [Hz] (0: ideal).
    pub gyro_bandwidth: f64,
    /// Power spectral density N^2 of the accelerometer's noise, each axis [m2/s3] (0: none).
    pub acc_noise_psd: f64,
    /// Accelerometer biases on the base axes x, y, z [m/s2].
    pub acc_bias: [f64; 3],
    /// Accelerometer bandwidth (first-order cutoff) [Hz] (0: ideal).
    pub acc_bandwidth: f64,
    /// Encoder resolution [bit] (0: ideal).
    pub encoder_bits: u32,
}

/// Standard gravity [m/s2] for densities given in g.
const G0: f64 = 9.80665;

/// Rate noise density [rad/s/sqrt(Hz)] of an angle random walk `arw` [deg/sqrt(h)]:
/// 1 deg/sqrt(h) = pi/180 rad / sqrt(3600 s) = pi/180 / 60 rad/s/sqrt(Hz).
pub fn arw_to_density(arw: f64) -> f64 {
    arw * PI / 180.0 / 60.0
}

impl SensorParams {
    /// MEMS accelerometer preset: 100 ug/sqrt(Hz) noise density, 400 Hz bandwidth.
    pub fn mems_accelerometer(self) -> Self {
        Self { acc_noise_psd: (100e-6 * G0).powi(2), acc_bandwidth: 400.0, ..self }
    }

    /// Fibre-optic gyro preset: 0.01 deg/sqrt(h) angle random walk (2.9e-6 rad/s/sqrt(Hz));
    /// its bandwidth (kHz) is far above the loop's and stays ideal.
    pub fn fibre_optic_gyro(self) -> Self {
        Self { gyro_noise_psd: arw_to_density(0.01).powi(2), ..self }
    }

    /// 19-bit encoder preset: q = 2 pi / 2^19 = 1.2e-5 rad.
    pub fn encoders_19_bit(self) -> Self {
        Self { encoder_bits: 19, ..self }
    }

    /// The three presets together: a realistic platform.
    pub fn typical() -> Self {
        Self::default().mems_accelerometer().fibre_optic_gyro().encoders_19_bit()
    }

    /// Gyro rate noise density N [rad/s/sqrt(Hz)].
    pub fn gyro_noise_density(&self) -> f64 {
        self.gyro_noise_psd.sqrt()
    }

    /// Accelerometer noise density N [m/s2/sqrt(Hz)].
    pub fn acc_noise_density(&self) -> f64 {
        self.acc_noise_psd.sqrt()
    }

    /// Whether any low-pass is on (the closed loop then integrates on the sub-sample grid).
    pub fn has_bandwidth(&self) -> bool {
        self.gyro_bandwidth > 0.0 || self.acc_bandwidth > 0.0
    }

    /// The accelerometer low-pass's group delay at low frequency, tau = 1/(2 pi f_c) [s]
    /// (0 when ideal): what the predictive feedforward adds to its horizon.
    pub fn acc_lag(&self) -> f64 {
        if self.acc_bandwidth > 0.0 {
            1.0 / (2.0 * PI * self.acc_bandwidth)
        } else {
            0.0
        }
    }

    /// Whether the sensors are all ideal (the measurements pass through untouched).
    pub fn is_ideal(&self) -> bool {
        *self == Self { seed: self.seed, ..Self::default() }
    }
}

/// Quantization step [rad] of a `bits` encoder, 0 for an ideal one.
pub fn encoder_step(bits: u32) -> f64 {
    if bits == 0 {
        0.0
    } else {
        2.0 * PI / 2f64.powi(bits as i32)
    }
}

/// An encoder reading of `angle` [rad] with step `q` (0: ideal).
pub fn quantize(angle: f64, q: f64) -> f64 {
    if q == 0.0 {
        angle
    } else {
        (angle / q).round() * q
    }
}

/// SplitMix64's finalizer: a bijective mix of 64 bits.
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A uniform number in (0, 1) from 53 random bits.
fn unit(bits: u64) -> f64 {
    ((bits >> 11) as f64 + 0.5) / (1u64 << 53) as f64
}

/// The noise channels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    GyroAz = 0,
    GyroEl = 1,
    AccX = 2,
    AccY = 3,
    AccZ = 4,
}

/// A standard normal number that is a pure function of (`seed`, sample index `k`,
/// `channel`): SplitMix64 of the three, then Box-Muller.
pub fn gaussian(seed: u64, k: u64, channel: Channel) -> f64 {
    let key = mix(seed ^ mix(k.wrapping_mul(8).wrapping_add(channel as u64).wrapping_add(0x9e37_79b9_7f4a_7c15)));
    let u1 = unit(mix(key.wrapping_add(1)));
    let u2 = unit(mix(key.wrapping_add(2)));
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

/// The output y of a first-order low-pass tau dy/dt = u - y.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Lag {
    pub y: f64,
}

impl Lag {
    /// Advances by `h` [s] with the input ramping linearly from `u0` to `u1`, exactly:
    /// y(h) = u1 - s tau + (y0 - u0 + s tau) e^(-h/tau), s = (u1 - u0)/h.
    pub fn update(&mut self, u0: f64, u1: f64, h: f64, tau: f64) {
        self.update_by(u0, u1, h, &LagFactor::new(h, tau));
    }

    /// [`Self::update`] with e^(-h/tau) taken beforehand.
    fn update_by(&mut self, u0: f64, u1: f64, h: f64, f: &LagFactor) {
        let st = (u1 - u0) / h * f.tau;
        self.y = u1 - st + (self.y - u0 + st) * f.decay;
    }
}

/// A low-pass' time constant tau [s] with its decay e^(-h/tau) over a grid interval h.
#[derive(Clone, Copy, Debug, PartialEq)]
struct LagFactor {
    tau: f64,
    decay: f64,
}

impl LagFactor {
    fn new(h: f64, tau: f64) -> Self {
        Self { tau, decay: (-h / tau).exp() }
    }

    /// The factor of a low-pass with cutoff `f_c` [Hz], `None` when ideal (f_c = 0).
    fn of_cutoff(h: f64, f_c: f64) -> Option<Self> {
        (f_c > 0.0).then(|| Self::new(h, 1.0 / (2.0 * PI * f_c)))
    }
}

/// What the low-passes of a [`SensorParams`] take over one grid interval h, the same at every
/// point of the grid: computed once per sample interval rather than once per channel and
/// point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LagFactors {
    h: f64,
    gyro: Option<LagFactor>,
    acc: Option<LagFactor>,
}

impl LagFactors {
    /// The factors of the low-passes of `p` that are on, for the grid interval `h` [s].
    pub fn new(p: &SensorParams, h: f64) -> Self {
        Self { h, gyro: LagFactor::of_cutoff(h, p.gyro_bandwidth), acc: LagFactor::of_cutoff(h, p.acc_bandwidth) }
    }
}

/// The low-pass states of the two gyros and the three accelerometer axes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SensorStates {
    pub gyro_az: Lag,
    pub gyro_el: Lag,
    pub acc: [Lag; 3],
}

impl SensorStates {
    /// Settled at the true rates `gyros` (az, el) and the acceleration `a_b`.
    pub fn settled(gyros: [f64; 2], a_b: &Vector3<f64>) -> Self {
        Self {
            gyro_az: Lag { y: gyros[0] },
            gyro_el: Lag { y: gyros[1] },
            acc: [Lag { y: a_b.x }, Lag { y: a_b.y }, Lag { y: a_b.z }],
        }
    }

    /// Advances the low-passes that are on by the grid interval of `f` ([`LagFactors::new`]),
    /// the inputs ramping from the true gyro rates `g0` (az, el) and acceleration `a0` to `g1`,
    /// `a1`.
    pub fn update(&mut self, f: &LagFactors, (g0, a0): ([f64; 2], &Vector3<f64>), (g1, a1): ([f64; 2], &Vector3<f64>)) {
        if let Some(g) = &f.gyro {
            self.gyro_az.update_by(g0[0], g1[0], f.h, g);
            self.gyro_el.update_by(g0[1], g1[1], f.h, g);
        }
        if let Some(a) = &f.acc {
            for (i, lag) in self.acc.iter_mut().enumerate() {
                lag.update_by(a0[i], a1[i], f.h, a);
            }
        }
    }
}

/// What the sensors read at sample `k` with period `t_sample` [s]: the gyro rates [rad/s],
/// the encoder angles [rad] and the accelerometer [m/s2].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Readings {
    pub omega_az: f64,
    pub omega_el: f64,
    pub psi: f64,
    pub theta: f64,
    pub a_b: Vector3<f64>,
}

impl SensorParams {
    /// The readings at sample `k` (period `t_sample` [s]) of the true values `truth`, with the
    /// low-passed values of `lags` (if integrated) for the channels whose bandwidth is on:
    /// bias, noise N / sqrt(T) and quantization added at the sample.
    pub fn read(&self, k: u64, t_sample: f64, truth: &Readings, lags: Option<&SensorStates>) -> Readings {
        let noise = |density: f64, c: Channel| {
            if density == 0.0 {
                0.0
            } else {
                density / t_sample.sqrt() * gaussian(self.seed, k, c)
            }
        };
        let (omega_az, omega_el) = match lags {
            Some(l) if self.gyro_bandwidth > 0.0 => (l.gyro_az.y, l.gyro_el.y),
            _ => (truth.omega_az, truth.omega_el),
        };
        let a = match lags {
            Some(l) if self.acc_bandwidth > 0.0 => Vector3::new(l.acc[0].y, l.acc[1].y, l.acc[2].y),
            _ => truth.a_b,
        };
        let nd = self.acc_noise_density();
        let q = encoder_step(self.encoder_bits);
        Readings {
            omega_az: omega_az + self.gyro_bias_az + noise(self.gyro_noise_density(), Channel::GyroAz),
            omega_el: omega_el + self.gyro_bias_el + noise(self.gyro_noise_density(), Channel::GyroEl),
            psi: quantize(truth.psi, q),
            theta: quantize(truth.theta, q),
            a_b: Vector3::new(
                a.x + self.acc_bias[0] + noise(nd, Channel::AccX),
                a.y + self.acc_bias[1] + noise(nd, Channel::AccY),
                a.z + self.acc_bias[2] + noise(nd, Channel::AccZ),
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_have_the_documented_values() {
        let p = SensorParams::typical();
        assert!((p.gyro_noise_density() - 2.9089e-6).abs() < 1e-10);
        assert!((p.acc_noise_density() - 9.80665e-4).abs() < 1e-15);
        assert_eq!((p.acc_bandwidth, p.encoder_bits, p.gyro_bandwidth), (400.0, 19, 0.0));
        assert!(SensorParams::default().is_ideal() && !p.is_ideal());
        assert!(SensorParams { seed: 7, ..Default::default() }.is_ideal());
    }
}
