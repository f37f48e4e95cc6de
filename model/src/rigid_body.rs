//! The two-body gimbal: the azimuth frame A and the elevation frame E (with the payload) as
//! rigid bodies about the gimbal centre O (interface contract, "Rigid-body coupling and end
//! stops"). The paper's per-axis eqs 8-9 are its limit el_J_x = el_J_z, az_J_x = az_J_y,
//! w_B = 0.
//!
//! # Derivation (Newton-Euler about O)
//!
//! Inertia tensors about O, diagonal in the bodies' own axes: I_A = diag(az_J_x, az_J_y,
//! az_J - el_J_z), I_E = diag(J_x, J_y, J_z) = diag(el_J_x, el_J, el_J_z). With
//! a = R_B^A w_B (the base rate in A axes), c, s = cos, sin theta:
//!
//! - w_A = (a_x, a_y, Omega_az), so dpsi/dt = Omega_az - a_z (a_z = w_Bz);
//! - w_E = R_A^E w_A + dtheta/dt y_E = (e_x, Omega_el, e_z) with e_x = c a_x - s Omega_az,
//!   e_z = s a_x + c Omega_az, so dtheta/dt = Omega_el - a_y (eq 2).
//!
//! Euler's equation of a body in its own axes, I dw/dt + w x (I w) = tau (the moment about O,
//! the masses' moments m r x a of eqs 6-7 included, as the per-axis plant has them).
//!
//! **Elevation.** E alone, projected onto y_E: A's constraint torque on E is normal to y_E and
//! drops out, leaving tau_el = k_t i_el - T_f,el(v_el) and T_bal_el (eq 6). The y component of
//! w x (I w) is (J_x - J_z) e_x e_z, so with D_E = el_J_x - el_J_z
//!
//! el_J dOmega_el/dt = tau_el + T_bal_el - D_E e_x e_z,
//!
//! the contract's equation, sign included.
//!
//! **Azimuth.** A and E together, projected onto z_A: the base's constraint torque is normal
//! to z_A and the torques between A and E are internal, leaving tau_az and T_bal_az (eq 7).
//! The z_A component of A's dH_A/dt is (az_J - el_J_z) dOmega_az/dt + (az_J_y - az_J_x) a_x a_y;
//! E's is -s M_x + c M_z with M = I_E dw_E/dt + w_E x (I_E w_E) in E axes (z_A = (-s, 0, c)
//! there). With da_x/dt = (dpsi/dt) a_y + alpha_x, alpha = R_B^A dw_B/dt (eq 1 differentiated),
//! the dOmega_az/dt terms collect into M(theta) = az_J + D_E s^2 and the rest into
//!
//! M(theta) dOmega_az/dt = tau_az + T_bal_az + G_az,
//!
//! G_az = -(az_J_y - az_J_x) a_x a_y + D_E s c ((dpsi/dt) a_y + alpha_x)
//!        - (dtheta/dt) ((J_x s^2 + J_z c^2) a_x + D_E s c Omega_az)
//!        - Omega_el (((J_y - J_z) s^2 + (J_y - J_x) c^2) a_x + D_E s c Omega_az).
//!
//! dOmega_el/dt does not enter it (E's x and z rows of I_E dw_E/dt do not hold dw_Ey/dt), so
//! the two equations stay explicit. On a base at rest G_az = -2 D_E s c Omega_az Omega_el and
//! G_el = D_E s c Omega_az^2: the kinetic energy (M Omega_az^2 + el_J Omega_el^2)/2 and the
//! momentum about z_B, M Omega_az, are constant (`model/tests/rigid_body.rs` checks both
//! against an integration of Euler's equations with the full tensors).
//!
//! **The joint axes' angular momenta.** z_A.(H_A + H_E) = M(theta) Omega_az - D_E s c a_x
//! (the contract's formula) and y_E.H_E = el_J Omega_el. Where a held w_B steps, the base's
//! impulsive torque is normal to z_A and the finite joint torques carry no impulse: both
//! are continuous ([`RigidBody::azimuth_rate_after_step`]), which is the limit of a rate
//! ramping over a vanishing interval (the alpha_x term of G_az integrates to the jump).

use crate::kinematics::Pose;
use crate::params::PlantParams;
use nalgebra::{RowVector3, Vector3};

/// The two bodies' inertias as the coupling terms use them [kg.m2].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidBody {
    /// az_J, the azimuth joint's inertia at theta = 0.
    az_j: f64,
    /// D_E = el_J_x - el_J_z.
    d_e: f64,
    /// az_J_y - az_J_x.
    k_a: f64,
    /// el_J_x, el_J_z.
    j_x: f64,
    j_z: f64,
    /// el_J - el_J_z, el_J - el_J_x.
    p: f64,
    q: f64,
}

/// The joint states the coupling depends on: (psi, theta) through `pose`, the inertial rates
/// Omega_az, Omega_el [rad/s].
#[derive(Clone, Copy, Debug)]
pub struct Joints<'a> {
    pub pose: &'a Pose,
    pub omega_az: f64,
    pub omega_el: f64,
}

/// The two-body terms at one instant, with their partial derivatives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coupling {
    /// M(theta) = az_J + D_E sin^2(theta), the azimuth's inertia [kg.m2].
    pub inertia: f64,
    /// dM/dtheta [kg.m2/rad].
    pub d_inertia: f64,
    /// G_az, G_el: the gyroscopic torques about z_A and y_E [N.m].
    pub torque: [f64; 2],
    /// d(G_az, G_el) / d(psi, theta, Omega_az, Omega_el).
    pub d_state: [[f64; 4]; 2],
    /// d(G_az, G_el) / d w_B.
    pub d_w: [RowVector3<f64>; 2],
    /// d G_az / d(dw_B/dt) (G_el does not depend on it).
    pub d_dw: RowVector3<f64>,
}

impl RigidBody {
    pub fn new(p: &PlantParams) -> Self {
        let r = &p.rigid;
        Self {
            az_j: p.az.j,
            d_e: r.el_j_x - r.el_j_z,
            k_a: r.az_j_y - r.az_j_x,
            j_x: r.el_j_x,
            j_z: r.el_j_z,
            p: p.el.j - r.el_j_z,
            q: p.el.j - r.el_j_x,
        }
    }

    /// M(theta) = az_J + D_E sin^2(theta) [kg.m2].
    pub fn azimuth_inertia(&self, pose: &Pose) -> f64 {
        self.az_j + self.d_e * pose.sin_theta * pose.sin_theta
    }

    /// G_az and G_el (see the module's derivation) under the base rate `w_b` [rad/s] and
    /// angular acceleration `dw_b` [rad/s2], with their partial derivatives.
    pub fn coupling(&self, x: Joints, w_b: &Vector3<f64>, dw_b: &Vector3<f64>) -> Coupling {
        let Pose { sin_psi: sp, cos_psi: cp, sin_theta: s, cos_theta: c } = *x.pose;
        let (oa, oe, d) = (x.omega_az, x.omega_el, self.d_e);
        // a = R_B^A w_B, alpha = R_B^A dw_B/dt (eq 1).
        let (a_x, a_y, a_z) = (cp * w_b.x + sp * w_b.y, -sp * w_b.x + cp * w_b.y, w_b.z);
        let (al_x, al_y) = (cp * dw_b.x + sp * dw_b.y, -sp * dw_b.x + cp * dw_b.y);
        let (psi_dot, theta_dot) = (oa - a_z, oe - a_y);
        let (e_x, e_z) = (c * a_x - s * oa, s * a_x + c * oa);
        let (s2, c2, sc, cos2) = (s * s, c * c, s * c, c * c - s * s);
        let b1 = self.j_x * s2 + self.j_z * c2;
        let b2 = self.p * s2 + self.q * c2;
        // The coefficients of dtheta/dt and Omega_el in G_az.
        let h = b1 * a_x + d * sc * oa;
        let k = b2 * a_x + d * sc * oa;
        let g_az = -self.k_a * a_x * a_y + d * sc * (psi_dot * a_y + al_x) - theta_dot * h - oe * k;
        let g_el = -d * e_x * e_z;

        // G_az by theta, Omega_az, Omega_el, a_x, a_y, a_z, alpha_x (dB1/dtheta = dB2/dtheta
        // = 2 s c D_E; dtheta/dt and dpsi/dt carry Omega_el - a_y and Omega_az - a_z).
        let az_theta = d * (cos2 * (psi_dot * a_y + al_x) - (theta_dot + oe) * (2.0 * sc * a_x + cos2 * oa));
        let az_oa = d * sc * (a_y - theta_dot - oe);
        let az_oe = -h - k;
        let az_ax = -self.k_a * a_y - theta_dot * b1 - oe * b2;
        let az_ay = -self.k_a * a_x + d * sc * psi_dot + h;
        let az_az = -d * sc * a_y;
        let az_alx = d * sc;
        // G_el by theta, Omega_az, a_x (de_x/dtheta = -e_z, de_z/dtheta = e_x).
        let el_theta = d * (e_z * e_z - e_x * e_x);
        let el_oa = -d * (c * e_x - s * e_z);
        let el_ax = -d * (c * e_z + s * e_x);

        // d a/d psi = (a_y, -a_x, 0), d alpha_x/d psi = alpha_y; d a/d w_B = R_B^A.
        let row_x = RowVector3::new(cp, sp, 0.0);
        let row_y = RowVector3::new(-sp, cp, 0.0);
        Coupling {
            inertia: self.az_j + d * s2,
            d_inertia: 2.0 * d * sc,
            torque: [g_az, g_el],
            d_state: [
                [az_ax * a_y - az_ay * a_x + az_alx * al_y, az_theta, az_oa, az_oe],
                [el_ax * a_y, el_theta, el_oa, 0.0],
            ],
            d_w: [row_x * az_ax + row_y * az_ay + RowVector3::new(0.0, 0.0, az_az), row_x * el_ax],
            d_dw: row_x * az_alx,
        }
    }

    /// The azimuth's inertial rate just after a held base rate steps from `w_before` to
    /// `w_after` [rad/s] at the joint state `x`: the momentum about z_A,
    /// M(theta) Omega_az - D_E sin(theta) cos(theta) (R_B^A w_B)_x, is continuous (Omega_el is
    /// too: it needs no update).
    pub fn azimuth_rate_after_step(&self, x: Joints, w_before: &Vector3<f64>, w_after: &Vector3<f64>) -> f64 {
        let pose = x.pose;
        let dw = w_after - w_before;
        let da_x = pose.cos_psi * dw.x + pose.sin_psi * dw.y;
        x.omega_az + self.d_e * pose.sin_theta * pose.cos_theta * da_x / self.azimuth_inertia(pose)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn body() -> (RigidBody, PlantParams) {
        let mut p = PlantParams::default();
        p.rigid.enabled = true;
        (RigidBody::new(&p), p)
    }

    #[test]
    fn partials_match_central_differences() {
        let (rb, _) = body();
        let (psi, theta, oa, oe) = (0.7, -0.4, 0.9, -1.3);
        let w = Vector3::new(0.5, -0.35, 0.25);
        let dw = Vector3::new(2.0, 1.0, -3.0);
        let at = |x: [f64; 4], w: Vector3<f64>, dw: Vector3<f64>| {
            let pose = Pose::new(x[0], x[1]);
            rb.coupling(Joints { pose: &pose, omega_az: x[2], omega_el: x[3] }, &w, &dw)
        };
        let x0 = [psi, theta, oa, oe];
        let c = at(x0, w, dw);
        let h = 1e-6;
        let close = |fd: f64, an: f64, what: &str| {
            assert!((fd - an).abs() < 1e-8 * an.abs().max(1.0), "{what}: fd {fd} vs {an}");
        };
        for j in 0..4 {
            let (mut xp, mut xm) = (x0, x0);
            xp[j] += h;
            xm[j] -= h;
            let (p, m) = (at(xp, w, dw), at(xm, w, dw));
            for r in 0..2 {
                close((p.torque[r] - m.torque[r]) / (2.0 * h), c.d_state[r][j], &format!("G{r}/x{j}"));
            }
            if j == 1 {
                close((p.inertia - m.inertia) / (2.0 * h), c.d_inertia, "dM/dtheta");
            }
        }
        for k in 0..3 {
            let mut e = Vector3::zeros();
            e[k] = h;
            let (p, m) = (at(x0, w + e, dw), at(x0, w - e, dw));
            for r in 0..2 {
                close((p.torque[r] - m.torque[r]) / (2.0 * h), c.d_w[r][k], &format!("G{r}/w{k}"));
            }
            let (p, m) = (at(x0, w, dw + e), at(x0, w, dw - e));
            close((p.torque[0] - m.torque[0]) / (2.0 * h), c.d_dw[k], &format!("G_az/dw{k}"));
            assert_eq!(p.torque[1], m.torque[1]);
        }
    }
}
