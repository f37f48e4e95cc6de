//! The plant's Rosenbrock stage matrix W = d I - J (d = 1/(gamma h)), factored along the
//! sparsity of the plant's Jacobian.
//!
//! Of the 8 states only the two inertial rates are coupled densely. Each angle, current and
//! bristle state depends on its own value, its axis' rate and (elevation only) on psi, through
//! v_el = Omega_el - (R_B^A(psi) w_B)_y. Eliminating those six unknowns leaves a 2x2 system
//! for the rate increments (a Schur complement). Its pivots are d, d + R/L and
//! d + |v| / g(v) (g of eq 11 in rad): never smaller than d, so no pivoting is needed. This replaces a
//! dense 8x8 LU and its six triangular solves per step, about a third of the integrator's
//! time, by some fifty flops per solve.

use crate::integrator::StageFactor;
use crate::state::{index::*, N_STATES};
use nalgebra::{SMatrix, SVector};

type Jacobian = SMatrix<f64, N_STATES, N_STATES>;
type Vector = SVector<f64, N_STATES>;

/// The off-diagonal entries (row, column) where the plant's Jacobian may be non-zero;
/// [`PlantFactor`] is exact for any J that is zero elsewhere off the diagonal.
pub const PATTERN: [(usize, usize); 19] = [
    (PSI, OMEGA_AZ),
    (OMEGA_AZ, PSI),
    (OMEGA_AZ, I_AZ),
    (OMEGA_AZ, Z_AZ),
    (OMEGA_AZ, THETA),
    (OMEGA_AZ, OMEGA_EL),
    (I_AZ, OMEGA_AZ),
    (Z_AZ, OMEGA_AZ),
    (THETA, PSI),
    (THETA, OMEGA_EL),
    (OMEGA_EL, OMEGA_AZ),
    (OMEGA_EL, PSI),
    (OMEGA_EL, THETA),
    (OMEGA_EL, I_EL),
    (OMEGA_EL, Z_EL),
    (I_EL, PSI),
    (I_EL, OMEGA_EL),
    (Z_EL, PSI),
    (Z_EL, OMEGA_EL),
];

/// An eliminated unknown as an affine function of the two rate increments:
/// k = a(b) + p k_Omega_az + q k_Omega_el, where a is linear in the right-hand side b.
#[derive(Clone, Copy, Debug, Default)]
struct Eliminated {
    /// 1 / pivot.
    inv: f64,
    p: f64,
    q: f64,
}

/// W factored by eliminating angles, currents and bristle states onto the two rates.
#[derive(Clone, Copy, Debug)]
pub struct PlantFactor {
    /// d theta/dt, d i_el/dt and d z_el/dt by psi.
    by_psi: [f64; 3],
    /// The azimuth rate row at psi, i_az, z_az, theta.
    row_az: [f64; 4],
    /// The elevation rate row at psi, theta, i_el, z_el.
    row_el: [f64; 4],
    psi: Eliminated,
    i_az: Eliminated,
    z_az: Eliminated,
    theta: Eliminated,
    i_el: Eliminated,
    z_el: Eliminated,
    /// Inverse of the 2x2 Schur complement on (Omega_az, Omega_el).
    s_inv: [[f64; 2]; 2],
}

impl StageFactor<N_STATES> for PlantFactor {
    fn factor(j: &Jacobian, d: f64) -> Option<Self> {
        // psi and the azimuth current and bristle state depend on themselves and Omega_az.
        let azimuth = |row: usize| {
            let inv = 1.0 / (d - j[(row, row)]);
            Eliminated { inv, p: j[(row, OMEGA_AZ)] * inv, q: 0.0 }
        };
        let (psi, i_az, z_az) = (azimuth(PSI), azimuth(I_AZ), azimuth(Z_AZ));
        // theta and the elevation current and bristle state: themselves, Omega_el and psi.
        let elevation = |row: usize| {
            let inv = 1.0 / (d - j[(row, row)]);
            Eliminated { inv, p: j[(row, PSI)] * psi.p * inv, q: j[(row, OMEGA_EL)] * inv }
        };
        let (theta, i_el, z_el) = (elevation(THETA), elevation(I_EL), elevation(Z_EL));

        // The rate rows with the eliminated unknowns substituted.
        let row_az = [(PSI, psi), (I_AZ, i_az), (Z_AZ, z_az), (THETA, theta)];
        let row_el = [(PSI, psi), (THETA, theta), (I_EL, i_el), (Z_EL, z_el)];
        let schur = |row: usize, entries: &[(usize, Eliminated); 4]| {
            entries.iter().fold([0.0, 0.0], |[sa, se], (col, e)| [sa - j[(row, *col)] * e.p, se - j[(row, *col)] * e.q])
        };
        let [mut s11, mut s12] = schur(OMEGA_AZ, &row_az);
        let [mut s21, mut s22] = schur(OMEGA_EL, &row_el);
        s11 += d - j[(OMEGA_AZ, OMEGA_AZ)];
        s12 -= j[(OMEGA_AZ, OMEGA_EL)];
        s21 -= j[(OMEGA_EL, OMEGA_AZ)];
        s22 += d - j[(OMEGA_EL, OMEGA_EL)];
        let det = s11 * s22 - s12 * s21;
        let scale = (s11.abs() + s12.abs()).max(s21.abs() + s22.abs());
        if !(det.is_finite() && det.abs() > f64::EPSILON * scale * scale) {
            return None;
        }
        let s_inv = [[s22 / det, -s12 / det], [-s21 / det, s11 / det]];
        let by_psi = [j[(THETA, PSI)], j[(I_EL, PSI)], j[(Z_EL, PSI)]];
        let row_az = [j[(OMEGA_AZ, PSI)], j[(OMEGA_AZ, I_AZ)], j[(OMEGA_AZ, Z_AZ)], j[(OMEGA_AZ, THETA)]];
        let row_el = [j[(OMEGA_EL, PSI)], j[(OMEGA_EL, THETA)], j[(OMEGA_EL, I_EL)], j[(OMEGA_EL, Z_EL)]];
        Some(Self { by_psi, row_az, row_el, psi, i_az, z_az, theta, i_el, z_el, s_inv })
    }

    fn solve(&self, b: &Vector) -> Option<Vector> {
        let (p, az, el) = (&self.by_psi, &self.row_az, &self.row_el);
        // The parts a of the eliminated unknowns that come from b.
        let a_psi = b[PSI] * self.psi.inv;
        let a_i_az = b[I_AZ] * self.i_az.inv;
        let a_z_az = b[Z_AZ] * self.z_az.inv;
        let a_theta = (b[THETA] + p[0] * a_psi) * self.theta.inv;
        let a_i_el = (b[I_EL] + p[1] * a_psi) * self.i_el.inv;
        let a_z_el = (b[Z_EL] + p[2] * a_psi) * self.z_el.inv;
        let r_az = b[OMEGA_AZ] + az[0] * a_psi + az[1] * a_i_az + az[2] * a_z_az + az[3] * a_theta;
        let r_el = b[OMEGA_EL] + el[0] * a_psi + el[1] * a_theta + el[2] * a_i_el + el[3] * a_z_el;
        let s = &self.s_inv;
        let (k_az, k_el) = (s[0][0] * r_az + s[0][1] * r_el, s[1][0] * r_az + s[1][1] * r_el);
        let at = |a: f64, e: &Eliminated| a + e.p * k_az + e.q * k_el;
        Some(Vector::from([
            at(a_psi, &self.psi),
            k_az,
            at(a_i_az, &self.i_az),
            at(a_z_az, &self.z_az),
            at(a_theta, &self.theta),
            k_el,
            at(a_i_el, &self.i_el),
            at(a_z_el, &self.z_el),
        ]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::carrier::{CarrierState, Held};
    use crate::end_stops::Contact;
    use crate::integrator::{DenseLu, OdeSystem};
    use crate::params::{PlantParams, UnbalanceParams};
    use crate::plant::PlantOde;
    use crate::state::Voltages;
    use nalgebra::Vector3;

    /// A small deterministic generator (xorshift), uniform in [-1, 1).
    struct Noise(u64);
    impl Noise {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }
    }

    fn allowed(r: usize, c: usize) -> bool {
        r == c || PATTERN.contains(&(r, c))
    }

    /// Plant Jacobians over random states, carrier motions and parameters (unbalance in every
    /// direction, velocity-dependent damping on and off, friction off).
    fn plant_jacobians() -> Vec<Jacobian> {
        let mut n = Noise(0x9e37_79b9_7f4a_7c15);
        let mut out = Vec::new();
        for case in 0..60 {
            let mut p = PlantParams {
                unbalance: UnbalanceParams {
                    m_e: 3.0,
                    r_e: Vector3::new(1e-3, 5e-4, 2e-3),
                    m_a: 5.0,
                    r_a: Vector3::new(2e-3, -1e-3, 0.0),
                },
                ..Default::default()
            };
            p.el.friction.velocity_dependent_damping = case % 2 == 0;
            p.az.friction.enabled = case % 5 != 0;
            // The two-body coupling and a stop's contact stay within the pattern.
            p.rigid.enabled = case % 3 != 1;
            p.stops.enabled = case % 4 == 0;
            let carrier = CarrierState {
                a_b: Vector3::new(n.next(), n.next(), 9.81 + n.next()) * 3.0,
                w_b: Vector3::new(n.next(), n.next(), n.next()) * 0.5,
            };
            let mut x = Vector::zeros();
            for k in 0..N_STATES {
                x[k] = n.next() * [3.0, 1.0, 2.0, 1e-4, 3.0, 1.0, 2.0, 1e-4][k];
            }
            let motion = Held(carrier);
            let contact = if p.stops.enabled { Contact::Max } else { Contact::Free };
            let ode = PlantOde::new(&p, Voltages { az: n.next(), el: n.next() }, &motion).with_contact(contact);
            out.push(ode.linearize(n.next(), &x).1);
        }
        out
    }

    #[test]
    fn the_plant_jacobian_has_the_assumed_pattern() {
        for j in plant_jacobians() {
            for r in 0..N_STATES {
                for c in 0..N_STATES {
                    assert!(allowed(r, c) || j[(r, c)] == 0.0, "J[{r}][{c}] = {} outside the pattern", j[(r, c)]);
                }
            }
        }
    }

    fn assert_matches_dense(j: &Jacobian, d: f64, n: &mut Noise) {
        let sparse = PlantFactor::factor(j, d).expect("regular");
        let dense = DenseLu::factor(j, d).expect("regular");
        let w = Jacobian::identity() * d - j;
        for _ in 0..4 {
            let b = Vector::from_fn(|_, _| n.next());
            let (ks, kd) = (sparse.solve(&b).unwrap(), dense.solve(&b).unwrap());
            // Both against the residual, and against each other relative to the solution.
            let res = (w * ks - b).norm() / (w.norm() * ks.norm() + b.norm());
            assert!(res < 1e-14, "residual {res:e} at d = {d}");
            assert!((ks - kd).norm() <= 1e-10 * kd.norm(), "sparse {ks} vs dense {kd}");
        }
    }

    #[test]
    fn solves_like_a_dense_lu_on_plant_jacobians() {
        let mut n = Noise(7);
        // d = 1/(gamma h) for h from 1 us to 10 s.
        for j in plant_jacobians() {
            for h in [1e-6, 1e-4, 5e-3, 0.1, 10.0] {
                assert_matches_dense(&j, 4.0 / h, &mut n);
            }
        }
    }

    #[test]
    fn solves_like_a_dense_lu_on_random_matrices_with_the_pattern() {
        let mut n = Noise(11);
        for _ in 0..200 {
            let mut j = Jacobian::zeros();
            for r in 0..N_STATES {
                j[(r, r)] = -10f64.powf(4.0 * (n.next() + 1.0));
            }
            for &(r, c) in &PATTERN {
                j[(r, c)] = n.next() * 10f64.powf(3.0 * n.next());
            }
            assert_matches_dense(&j, 10f64.powf(2.0 + 2.0 * n.next()), &mut n);
        }
    }

    #[test]
    fn a_singular_matrix_is_refused() {
        // W = d I - J with J = d I on the rates: the Schur complement vanishes.
        let mut j = Jacobian::zeros();
        j[(OMEGA_AZ, OMEGA_AZ)] = 100.0;
        j[(OMEGA_EL, OMEGA_EL)] = 100.0;
        assert!(PlantFactor::factor(&j, 100.0).is_none());
        j[(OMEGA_AZ, OMEGA_AZ)] = f64::NAN;
        assert!(PlantFactor::factor(&j, 50.0).is_none());
    }
}
