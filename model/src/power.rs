//! The power bus at the drives (interface contract, "The aircraft boundary"): the supply
//! voltage u_bus that limits the armature voltages, the power each armature takes, what the
//! bus delivers and the energy it has delivered.
//!
//! Per axis P = u i (negative when braking); the bus delivers
//! P_bus = sum over the axes of g(P) + P_idle, g(P) = P/eta for P > 0, P eta for P < 0, and
//! i_bus = P_bus / u_bus. With g(P) = c_1 P + c_2 |P|, c_1 = (1/eta + eta)/2,
//! c_2 = (1/eta - eta)/2, the energy over an interval is c_1 int P + c_2 int |P| + P_idle h.
//!
//! int P is exact from the end states: over [t0, t0 + h] with u = u0 + r s, eq 9
//! (L di/dt = u - R i - k_e v, v the joint rate, whose integral is the joint angle phi) gives
//! int i = (int u - L (i1 - i0) - k_e (phi1 - phi0)) / R, and for a ramp
//! int s i = (int s u - L (h i1 - int i) - k_e int s v) / R with
//! int s v = h (phi1 - phi0) - int (phi - phi0), the last by the cubic Hermite quadrature on
//! (phi, v) at the ends (error h^5/720 max |phi''''|). With u held (every controller sample)
//! int P = u0 int i exactly.
//!
//! int |P| = |int P| + 2 min(int P+, int P-) needs the minority sign's part only where P
//! changes sign inside the interval. It is taken from the armature's solution of eq 9 with
//! the back-EMF's joint rate linear between its end values (exact for the current's
//! exponential transient after a voltage jump): i_a(s) = p + q s + c e^(-s R/L). Since
//! |i - i_a| <= (k_e/R) max |v - v_lin| (eq 9 is a stable filter of gain 1/R), the energy of an
//! interval where P changes sign is off by at most
//! 2 c_2 h max|u| (k_e/R) max |v - v_lin|, and exact (to rounding) where it does not.

use crate::params::{AxisParams, DriveParams, PlantParams};
use crate::state::{index::*, State, Voltages};
use serde::{Deserialize, Serialize};

/// The bus voltage's start value [V] (a 28 V DC aircraft bus).
pub const DEFAULT_BUS_VOLTAGE: f64 = 28.0;

/// The armature voltage the drive amplifier delivers: `u` clipped to +-`u_bus`.
pub fn clip(u: f64, u_bus: f64) -> f64 {
    u.clamp(-u_bus, u_bus)
}

/// (d clip/d u, d clip/d u_bus) at (`u`, `u_bus`): (1, 0) inside, (0, sgn u) clipped.
pub fn clip_slopes(u: f64, u_bus: f64) -> (f64, f64) {
    if u.abs() > u_bus {
        (0.0, u.signum())
    } else {
        (1.0, 0.0)
    }
}

/// Both voltages clipped to +-`u_bus`.
pub fn clip_voltages(u: Voltages, u_bus: f64) -> Voltages {
    Voltages { az: clip(u.az, u_bus), el: clip(u.el, u_bus) }
}

/// What the bus draws for an armature power `p` [W]: p/eta driving, p eta braking.
pub fn bus_share(p: f64, eta: f64) -> f64 {
    if p > 0.0 {
        p / eta
    } else {
        p * eta
    }
}

/// The bus's power flows at one instant.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BusPower {
    /// u i per armature [W].
    pub p_az: f64,
    pub p_el: f64,
    /// What the bus delivers [W].
    pub p_bus: f64,
    /// Bus current [A].
    pub i_bus: f64,
}

/// Columns of [`BusPower::partials`]: the currents, the commanded voltages, the bus voltage.
pub const N_POWER_KNOWNS: usize = 5;

impl BusPower {
    /// The flows with commanded voltages `u` (clipped to +-`u_bus` here) and currents `i`.
    pub fn of(drive: &DriveParams, u_bus: f64, u: Voltages, i: [f64; 2]) -> Self {
        let u = clip_voltages(u, u_bus);
        let (p_az, p_el) = (u.az * i[0], u.el * i[1]);
        let eta = drive.efficiency;
        let p_bus = bus_share(p_az, eta) + bus_share(p_el, eta) + drive.p_idle;
        Self { p_az, p_el, p_bus, i_bus: p_bus / u_bus }
    }

    /// d(P_az, P_el, P_bus, i_bus) / d(i_az, i_el, u_az, u_el, u_bus), a row per output; at
    /// P = 0 the driving side's slope 1/eta.
    pub fn partials(drive: &DriveParams, u_bus: f64, u: Voltages, i: [f64; 2]) -> [[f64; N_POWER_KNOWNS]; 4] {
        let flows = Self::of(drive, u_bus, u, i);
        let eta = drive.efficiency;
        let slope = |p: f64| if p >= 0.0 { 1.0 / eta } else { eta };
        let mut rows = [[0.0; N_POWER_KNOWNS]; 4];
        for (k, (u, p)) in [(u.az, flows.p_az), (u.el, flows.p_el)].into_iter().enumerate() {
            let (du, du_bus) = clip_slopes(u, u_bus);
            // P = clip(u) i.
            let dp = [clip(u, u_bus), i[k] * du, i[k] * du_bus];
            for (col, d) in [(k, dp[0]), (2 + k, dp[1]), (4, dp[2])] {
                rows[k][col] = d;
                rows[2][col] += slope(p) * d;
            }
        }
        rows[3] = rows[2].map(|d| d / u_bus);
        rows[3][4] -= flows.p_bus / (u_bus * u_bus);
        rows
    }
}

/// The bus at the drives: its voltage (an input) and the energy it has delivered.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bus {
    /// u_bus [V], finite and positive.
    pub u_bus: f64,
    /// E_bus [J], the integral of P_bus since the start.
    pub energy: f64,
}

impl Default for Bus {
    fn default() -> Self {
        Self { u_bus: DEFAULT_BUS_VOLTAGE, energy: 0.0 }
    }
}

/// A checked bus voltage, or an error saying what to give instead.
pub fn validate_bus_voltage(u_bus: f64) -> Result<f64, String> {
    if u_bus.is_finite() && u_bus > 0.0 {
        Ok(u_bus)
    } else {
        Err(format!(
            "u_bus = {u_bus} V: the bus voltage must be finite and positive (the drives clip to +-u_bus and i_bus = P_bus/u_bus); give the bus's actual voltage, {DEFAULT_BUS_VOLTAGE} V nominal"
        ))
    }
}

/// One interval of the plant with its voltages u0 + rate (t - t0) (already within the bus)
/// from state `x0` to `x1`, joint rates `v0`, `v1` (az, el) at its ends.
pub struct Interval<'a> {
    pub h: f64,
    pub u0: Voltages,
    pub rate: Voltages,
    pub x0: &'a State,
    pub x1: &'a State,
    pub v0: [f64; 2],
    pub v1: [f64; 2],
}

impl Interval<'_> {
    /// The energy [J] the bus delivers over the interval (see the module's documentation).
    pub fn energy(&self, params: &PlantParams) -> f64 {
        let eta = params.drive.efficiency;
        let inverse = 1.0 / eta;
        let weights = (0.5 * (inverse + eta), 0.5 * (inverse - eta));
        let axes = [
            (&params.az, self.u0.az, self.rate.az, PSI, I_AZ, 0),
            (&params.el, self.u0.el, self.rate.el, THETA, I_EL, 1),
        ];
        let drives: f64 = axes
            .into_iter()
            .map(|(a, u0, r, angle, current, k)| {
                let ends = AxisEnds {
                    i0: self.x0[current],
                    i1: self.x1[current],
                    dphi: self.x1[angle] - self.x0[angle],
                    v0: self.v0[k],
                    v1: self.v1[k],
                };
                axis_energy(a, weights, u0, r, self.h, &ends)
            })
            .sum();
        drives + params.drive.p_idle * self.h
    }
}

/// An axis' current, angle change and joint rate at the ends of an interval.
struct AxisEnds {
    i0: f64,
    i1: f64,
    dphi: f64,
    v0: f64,
    v1: f64,
}

/// int g(u i) over [0, h] for one axis with u = u0 + r s, g(P) = c1 P + c2 |P| (`weights`).
fn axis_energy(a: &AxisParams, (c1, c2): (f64, f64), u0: f64, r: f64, h: f64, e: &AxisEnds) -> f64 {
    let int_i = (u0 * h + 0.5 * r * h * h - a.l * (e.i1 - e.i0) - a.k_e * e.dphi) / a.r;
    let int_p = if r == 0.0 {
        u0 * int_i
    } else {
        let int_phi = 0.5 * h * e.dphi + h * h * (e.v0 - e.v1) / 12.0;
        let int_sv = h * e.dphi - int_phi;
        let int_su = 0.5 * u0 * h * h + r * h * h * h / 3.0;
        let int_si = (int_su - a.l * (h * e.i1 - int_i) - a.k_e * int_sv) / a.r;
        u0 * int_i + r * int_si
    };
    if c2 == 0.0 {
        return c1 * int_p;
    }
    // An idle drive (u = 0 throughout, the azimuth of a purely vertical vibration) moves no
    // power whatever its current does.
    let idle = u0 == 0.0 && r == 0.0;
    let u_reverses = r != 0.0 && (0.0..h).contains(&(-u0 / r));
    if idle || (!u_reverses && !current_may_reverse(a, u0, r, h, e)) {
        return c1 * int_p + c2 * int_p.abs();
    }
    let minority = ArmatureSolution::new(a, u0, r, h, e).minority(u0, r, h);
    c1 * int_p + c2 * (int_p.abs() + 2.0 * minority)
}

/// Whether [`ArmatureSolution`]'s current i_a = p + q s + c e^(-s/tau) may change sign on
/// [0, h], by bounds that need no exponential: for c > 0 it lies above its line p + q s and,
/// being convex, below max(i_a(0), p + q h + c) (e^(-s/tau) <= 1); mirrored for c < 0. Taken
/// on p, q h, c times R^2 h > 0, which needs no division (this runs at every interval).
fn current_may_reverse(a: &AxisParams, u0: f64, r: f64, h: f64, e: &AxisEnds) -> bool {
    let beta_h = r * h - a.k_e * (e.v1 - e.v0);
    let p = (u0 - a.k_e * e.v0) * a.r * h - beta_h * a.l;
    let qh = beta_h * a.r * h;
    let c = e.i0 * a.r * a.r * h - p;
    let (line, ends) = ([p, p + qh], [p + c, p + qh + c]);
    let (low, high) = if c >= 0.0 {
        (line[0].min(line[1]), ends[0].max(ends[1]))
    } else {
        (ends[0].min(ends[1]), line[0].max(line[1]))
    };
    !(low > 0.0 || high < 0.0)
}

/// The current of eq 9 with u = u0 + r s and v linear over [0, h]:
/// i_a(s) = p + q s + c e^(-s/tau), tau = L/R.
struct ArmatureSolution {
    p: f64,
    q: f64,
    c: f64,
    tau: f64,
}

impl ArmatureSolution {
    fn new(a: &AxisParams, u0: f64, r: f64, h: f64, e: &AxisEnds) -> Self {
        // L i' + R i = alpha + beta s: i = (alpha + beta s)/R - beta tau/R + c e^(-s/tau).
        let tau = a.l / a.r;
        let alpha = u0 - a.k_e * e.v0;
        let beta = r - a.k_e * (e.v1 - e.v0) / h;
        let p = (alpha - beta * tau) / a.r;
        Self { p, q: beta / a.r, c: e.i0 - p, tau }
    }

    fn current(&self, s: f64) -> f64 {
        self.p + self.q * s + self.c * (-s / self.tau).exp()
    }

    /// An antiderivative of (u0 + r s) i_a(s).
    fn power_integral(&self, u0: f64, r: f64, s: f64) -> f64 {
        let (p, q, c, tau) = (self.p, self.q, self.c, self.tau);
        let e = (-s / tau).exp();
        u0 * p * s + 0.5 * (u0 * q + r * p) * s * s + r * q * s * s * s / 3.0 - c * tau * e * (u0 + r * s + r * tau)
    }

    /// min(int P+, int P-) of P = (u0 + r s) i_a(s) over [0, h]: 0 unless P changes sign.
    fn minority(&self, u0: f64, r: f64, h: f64) -> f64 {
        // Breakpoints: the ends, u's zero, i_a's extremum (its one critical point: i_a is
        // convex or concave) and i_a's zeros on either side of it.
        let mut points = [0.0; 6];
        let mut n = 0;
        let mut push = |s: f64| {
            if s > 0.0 && s < h {
                points[n] = s;
                n += 1;
            }
        };
        if r != 0.0 {
            push(-u0 / r);
        }
        // i_a' = q - (c/tau) e^(-s/tau) = 0.
        let ratio = self.q * self.tau / self.c;
        let extremum = if ratio > 0.0 { -self.tau * ratio.ln() } else { f64::NAN };
        let monotone = if extremum > 0.0 && extremum < h { [(0.0, extremum), (extremum, h)] } else { [(0.0, h); 2] };
        push(extremum);
        for (a, b) in if monotone[0] == monotone[1] { &monotone[..1] } else { &monotone[..] } {
            if let Some(z) = self.zero_between(*a, *b) {
                push(z);
            }
        }
        let inner = &mut points[..n];
        inner.sort_by(f64::total_cmp);
        let (mut positive, mut negative) = (0.0, 0.0);
        let mut a = 0.0;
        for &b in inner.iter().chain(std::iter::once(&h)) {
            let mid = 0.5 * (a + b);
            let part = self.power_integral(u0, r, b) - self.power_integral(u0, r, a);
            if (u0 + r * mid) * self.current(mid) >= 0.0 {
                positive += part.max(0.0);
            } else {
                negative += (-part).max(0.0);
            }
            a = b;
        }
        f64::min(positive, negative)
    }

    /// The zero of i_a in (a, b) where it is monotone, if it changes sign there: Newton's
    /// iteration kept inside the shrinking bracket (bisecting where a step would leave it).
    fn zero_between(&self, a: f64, b: f64) -> Option<f64> {
        let (fa, fb) = (self.current(a), self.current(b));
        if fa * fb >= 0.0 || fa.is_nan() || fb.is_nan() {
            return None;
        }
        // i_a < 0 at `below`, > 0 at `above`.
        let (mut below, mut above) = if fa < 0.0 { (a, b) } else { (b, a) };
        let mut s = 0.5 * (a + b);
        for _ in 0..100 {
            let e = (-s / self.tau).exp();
            let f = self.p + self.q * s + self.c * e;
            if f < 0.0 {
                below = s;
            } else {
                above = s;
            }
            let slope = self.q - self.c / self.tau * e;
            let newton = s - f / slope;
            let next = if (newton - below) * (newton - above) < 0.0 { newton } else { 0.5 * (below + above) };
            if (next - s).abs() <= 1e-14 * (b - a) {
                return Some(next);
            }
            s = next;
        }
        Some(s)
    }
}

/// A piece of a voltage ramp within the bus: from the plant's time to `t1`, the voltages
/// `u` + `rate` (t - start).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ramp {
    pub t1: f64,
    pub u: Voltages,
    pub rate: Voltages,
}

/// The ramps u + rate (t - t0) over [t0, t1] clipped to +-`u_bus`, split where one crosses
/// +-u_bus: on a piece each voltage ramps inside the bus or is held at its limit. A ramp
/// within the bus throughout is the one piece (t1, u, rate) itself.
pub fn clipped_ramps(t0: f64, t1: f64, u: Voltages, rate: Voltages, u_bus: f64) -> impl Iterator<Item = Ramp> {
    let mut cuts = [t1; 5];
    let mut n = 0;
    for (u, r) in [(u.az, rate.az), (u.el, rate.el)] {
        if r != 0.0 {
            for level in [-u_bus, u_bus] {
                let t = t0 + (level - u) / r;
                if t > t0 && t < t1 {
                    cuts[n] = t;
                    n += 1;
                }
            }
        }
    }
    cuts[..n].sort_by(f64::total_cmp);
    cuts[n] = t1;
    (0..=n).map(move |k| {
        let a = if k == 0 { t0 } else { cuts[k - 1] };
        let mid = 0.5 * (a + cuts[k]);
        let piece = |u: f64, r: f64| {
            let at_mid = u + r * (mid - t0);
            if at_mid.abs() > u_bus {
                (clip(at_mid, u_bus), 0.0)
            } else {
                (u + r * (a - t0), r)
            }
        };
        let ((u_az, r_az), (u_el, r_el)) = (piece(u.az, rate.az), piece(u.el, rate.el));
        Ramp { t1: cuts[k], u: Voltages { az: u_az, el: u_el }, rate: Voltages { az: r_az, el: r_el } }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::carrier::{CarrierState, Held};
    use crate::params::LuGreParams;
    use crate::plant::Plant;

    const ETA: f64 = 0.9;

    fn drive(p_idle: f64) -> DriveParams {
        DriveParams { efficiency: ETA, p_idle }
    }

    #[test]
    fn each_armature_takes_u_i_and_the_bus_pays_the_drives_losses_both_ways() {
        // Azimuth driving 10 V x 2 A, elevation braking -5 V x 3 A.
        let f = BusPower::of(&drive(4.0), 28.0, Voltages { az: 10.0, el: -5.0 }, [2.0, 3.0]);
        assert_eq!((f.p_az, f.p_el), (20.0, -15.0));
        let p_bus = 20.0 / ETA - 15.0 * ETA + 4.0;
        assert!((f.p_bus - p_bus).abs() < 1e-12 && (f.i_bus - p_bus / 28.0).abs() < 1e-12, "{f:?}");
        // A sagging bus clips the armature voltage: 40 V commanded on a 24 V bus gives 24 V.
        let f = BusPower::of(&drive(0.0), 24.0, Voltages { az: 40.0, el: -40.0 }, [1.0, 1.0]);
        assert_eq!((f.p_az, f.p_el), (24.0, -24.0));
        assert!((f.p_bus - (24.0 / ETA - 24.0 * ETA)).abs() < 1e-12);
    }

    #[test]
    fn the_power_partials_are_its_derivatives() {
        let d = drive(2.0);
        let outputs = |x: [f64; N_POWER_KNOWNS]| {
            let f = BusPower::of(&d, x[4], Voltages { az: x[2], el: x[3] }, [x[0], x[1]]);
            [f.p_az, f.p_el, f.p_bus, f.i_bus]
        };
        // Inside the bus both ways, and clipped (az above +u_bus, el below -u_bus).
        for x in [[1.5, -0.7, 12.0, 9.0, 28.0], [-1.5, 0.7, 30.0, -31.0, 20.0]] {
            let j = BusPower::partials(&d, x[4], Voltages { az: x[2], el: x[3] }, [x[0], x[1]]);
            for c in 0..N_POWER_KNOWNS {
                let h = 1e-6;
                let (mut xp, mut xm) = (x, x);
                xp[c] += h;
                xm[c] -= h;
                let (p, m) = (outputs(xp), outputs(xm));
                for r in 0..4 {
                    let fd = (p[r] - m[r]) / (2.0 * h);
                    assert!((fd - j[r][c]).abs() < 1e-7 * fd.abs().max(1.0), "d{r}/d{c} at {x:?}: {fd} vs {}", j[r][c]);
                }
            }
        }
    }

    #[test]
    fn a_ramp_crossing_the_bus_is_split_there_and_held_at_the_limit() {
        let pieces: Vec<Ramp> =
            clipped_ramps(1.0, 2.0, Voltages { az: 20.0, el: 1.0 }, Voltages { az: 16.0, el: -2.0 }, 28.0).collect();
        // u_az reaches 28 V at t = 1.5, then holds; u_el ramps throughout.
        assert_eq!(pieces.len(), 2);
        assert_eq!(
            pieces[0],
            Ramp { t1: 1.5, u: Voltages { az: 20.0, el: 1.0 }, rate: Voltages { az: 16.0, el: -2.0 } }
        );
        assert_eq!(pieces[1].t1, 2.0);
        assert_eq!((pieces[1].u.az, pieces[1].rate.az), (28.0, 0.0));
        assert_eq!((pieces[1].u.el, pieces[1].rate.el), (0.0, -2.0));
        // Within the bus: the ramp itself, one piece.
        let u = Voltages { az: 3.0, el: -4.0 };
        let r = Voltages { az: 0.5, el: 1.0 };
        assert_eq!(clipped_ramps(0.0, 1.0, u, r, 28.0).collect::<Vec<_>>(), [Ramp { t1: 1.0, u, rate: r }]);
    }

    /// No back-EMF (k_e = 0: eq 9 as for a locked rotor, omega = 0): the current is
    /// i(t) = u/R + (i0 - u/R) e^(-t/tau) whatever the rotor does, so P = u i and E are
    /// analytic, here with the current reversing inside the interval (braking, then driving).
    /// (A rotor locked by a huge J would loosen the current's tolerance, which scales with J.)
    #[test]
    fn a_locked_rotor_draws_the_analytic_energy_through_its_current_reversal() {
        let mut params = PlantParams::default();
        for a in [&mut params.az, &mut params.el] {
            a.k_e = 0.0;
            a.friction = LuGreParams { enabled: false, ..Default::default() };
        }
        params.drive = drive(3.0);
        let rest = Held(CarrierState::at_rest(9.81));
        let mut plant = Plant::new(params, 0.0, &rest.0);
        plant.set_rtol(1e-10);
        let (i0, u, h) = (-1.0, 5.0, 0.005);
        let mut x = *plant.state();
        x[I_EL] = i0;
        plant.set_state(0.0, x);
        plant.advance(h, Voltages { az: 0.0, el: u }, &rest).unwrap();
        let a = &params.el;
        let (tau, i_inf) = (a.l / a.r, u / a.r);
        // int_0^t u i = u (i_inf t + (i0 - i_inf) tau (1 - e^(-t/tau))).
        let work = |t: f64| u * (i_inf * t + (i0 - i_inf) * tau * (1.0 - (-t / tau).exp()));
        let t_zero = tau * (1.0 - i0 / i_inf).ln();
        assert!(t_zero > 0.0 && t_zero < h);
        let braking = work(t_zero);
        let driving = work(h) - braking;
        let exact = braking * ETA + driving / ETA + 3.0 * h;
        let e = plant.energy();
        assert!((e - exact).abs() < 1e-9 * exact.abs(), "E_bus {e} vs analytic {exact}");
        // The current itself followed eq 9.
        let i_h = i_inf + (i0 - i_inf) * (-h / tau).exp();
        assert!((plant.state()[I_EL] - i_h).abs() < 1e-8, "{} vs {i_h}", plant.state()[I_EL]);
        // Ignoring the reversal would be far off: the sign split matters here.
        let naive = (braking + driving) / ETA + 3.0 * h;
        assert!((naive - exact).abs() > 1e3 * (e - exact).abs());
    }

    /// Voltages that reverse the currents often (as a rate loop against vibration does),
    /// friction and unbalance on; E_bus of 5 ms held steps against the trapezoidal integral
    /// of P_bus over a separate run in 100 sub-steps per sample.
    #[test]
    fn e_bus_matches_a_fine_trapezoidal_integral_of_p_bus() {
        let mut params = PlantParams { drive: drive(1.5), ..Default::default() };
        params.initial.omega_el = 0.05;
        let rest = Held(CarrierState::at_rest(9.81));
        let mut coarse = Plant::new(params, 0.0, &rest.0);
        coarse.set_rtol(1e-10);
        let mut fine = coarse.clone();
        let (h, n, sub) = (0.005, 200, 100);
        let mut trapezoid = 0.0;
        let mut reversals = 0;
        // The documented bound of the sign split, summed over the intervals and axes where P
        // changes sign, with max |v - v_lin| read off the fine run (the carrier at rest: the
        // joint rate is Omega).
        let mut bound = 0.0;
        let axes = [(OMEGA_AZ, I_AZ, &params.az), (OMEGA_EL, I_EL, &params.el)];
        for k in 0..n {
            let t = k as f64 * h;
            let u = Voltages { az: 4.0 * (k as f64 * 1.7).sin(), el: 1.0 + 6.0 * (k as f64 * 2.3).cos() };
            let x0 = *coarse.state();
            coarse.advance(t + h, u, &rest).unwrap();
            let x1 = *coarse.state();
            reversals += (x0[I_EL] * x1[I_EL] < 0.0) as usize;
            let (mut deviation, mut reversed) = ([0.0f64; 2], [false; 2]);
            for j in 0..sub {
                let p0 = fine.power(u, 28.0).p_bus;
                fine.advance(t + (j + 1) as f64 * h / sub as f64, u, &rest).unwrap();
                trapezoid += 0.5 * (p0 + fine.power(u, 28.0).p_bus) * h / sub as f64;
                let s = (j + 1) as f64 / sub as f64;
                for (a, (rate, current, _)) in axes.iter().enumerate() {
                    let linear = x0[*rate] + (x1[*rate] - x0[*rate]) * s;
                    deviation[a] = deviation[a].max((fine.state()[*rate] - linear).abs());
                    reversed[a] |= fine.state()[*current] * x0[*current] <= 0.0;
                }
            }
            for (a, (_, _, p)) in axes.iter().enumerate() {
                if reversed[a] {
                    let u = if a == 0 { u.az } else { u.el };
                    bound += (1.0 / ETA - ETA) * h * u.abs() * p.k_e / p.r * deviation[a];
                }
            }
        }
        assert!(reversals > 20, "the currents reversed {reversals} times");
        let e = coarse.energy();
        // The fine run's own E_bus: the same but for the sign split's back-EMF interpolation,
        // linear over 5 ms against over 50 us (its bound in the module's documentation).
        eprintln!("E_bus {e} J, fine run {} J (bound {bound:.2e} J), trapezoid {trapezoid} J", fine.energy());
        assert!((fine.energy() - e).abs() <= bound + 1e-10 * e.abs(), "{} vs {e}, bound {bound:e}", fine.energy());
        assert!(bound < 1e-5 * e.abs(), "{bound}");
        // Trapezoid error (h/100)^2/12 |P''| over the armature transients (tau = 0.38 ms).
        assert!((trapezoid - e).abs() < 2e-4 * e.abs(), "E_bus {e} vs trapezoid {trapezoid}");
    }

    #[test]
    fn a_ramped_interval_integrates_u_i_as_its_fine_held_steps_do() {
        let params = PlantParams { drive: drive(0.0), ..Default::default() };
        let rest = Held(CarrierState::at_rest(9.81));
        let mut ramp = Plant::new(params, 0.0, &rest.0);
        ramp.set_rtol(1e-10);
        let mut fine = ramp.clone();
        // u_el ramps through zero and past the bus (clipped at 28 V from t = 4.5 ms on).
        let (u0, rate) = (Voltages { az: 2.0, el: -8.0 }, Voltages { az: -300.0, el: 8000.0 });
        ramp.advance_with_voltage_rate(0.005, u0, rate, &rest).unwrap();
        let n = 4000;
        for k in 0..n {
            let tm = (k as f64 + 0.5) * 0.005 / n as f64;
            let u = clip_voltages(Voltages { az: u0.az + rate.az * tm, el: u0.el + rate.el * tm }, 28.0);
            fine.advance((k + 1) as f64 * 0.005 / n as f64, u, &rest).unwrap();
        }
        let d = (ramp.state() - fine.state()).abs().max();
        assert!(d < 1e-6 * fine.state().abs().max(), "ramp vs fine held steps: {d:e}");
        let (e, e_fine) = (ramp.energy(), fine.energy());
        assert!((e - e_fine).abs() < 1e-5 * e_fine.abs(), "E_bus ramped {e} vs fine {e_fine}");
    }

    #[test]
    fn the_bus_voltage_must_be_finite_and_positive() {
        assert_eq!(validate_bus_voltage(24.0), Ok(24.0));
        let rest = CarrierState::at_rest(9.81);
        let mut plant = Plant::new(PlantParams::default(), 0.0, &rest);
        for bad in [0.0, -28.0, f64::NAN, f64::INFINITY] {
            let e = validate_bus_voltage(bad).unwrap_err();
            assert!(e.starts_with("u_bus = ") && e.contains("finite and positive"), "{e}");
            // The plant and the loop refuse it and keep their bus.
            assert_eq!(plant.set_bus_voltage(bad), Err(e.clone()));
            assert_eq!(plant.bus_voltage(), DEFAULT_BUS_VOLTAGE);
            let (p, c, refs) = (PlantParams::default(), Default::default(), Default::default());
            assert_eq!(crate::closed_loop::ClosedLoop::on_bus(p, c, 0.0, &refs, &rest, bad).err(), Some(e));
        }
    }
}
