//! The double-gimbal plant: two direct-drive axes (eqs 8-9) with LuGre friction (eqs 10-12)
//! and static unbalance (eqs 4-7), driven by voltages and the carrier's motion.
//!
//! Per axis, Omega is the inertial rate (what the gyro measures) and v the joint rate that
//! friction and back-EMF see (interface contract):
//! J dOmega/dt = k_t i + T_bal - T_f(v),  L di/dt = u - R i - k_e v,
//! v_az = Omega_az - w_Bz,  v_el = Omega_el - (R_B^A w_B)_y,  dpsi/dt = v_az,  dtheta/dt = v_el.

use crate::armature::{ArmatureTransient, Shifted};
use crate::carrier::{CarrierMotion, CarrierState};
use crate::end_stops::Contact;
use crate::friction::{FrictionEval, LuGre};
use crate::integrator::{OdeSystem, Rosenbrock, SolverError, Tolerance};
use crate::kinematics::{Anchor, Pose};
use crate::params::{AxisParams, EndStopParams, PlantParams};
use crate::power::{self, Bus, BusPower, Interval};
use crate::rigid_body::{Joints, RigidBody};
use crate::stage_matrix::PlantFactor;
use crate::state::{column, index::*, State, Voltages, N_KNOWNS, N_STATES};
use nalgebra::{RowVector3, SMatrix, Vector3};
use serde::{Deserialize, Serialize};

/// The outputs that are not states, in the row order of [`Plant::output_jacobian`]
/// (`as usize` is the row).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DerivedOutput {
    /// Joint rates dpsi/dt, dtheta/dt.
    PsiDot,
    ThetaDot,
    /// Unbalance torques (eqs 7, 6).
    TBalAz,
    TBalEl,
    /// LuGre friction torques (eq 12).
    TFricAz,
    TFricEl,
}

/// Number of [`DerivedOutput`]s: the rows of [`Plant::output_jacobian`].
pub const N_DERIVED: usize = 6;

impl DerivedOutput {
    /// Every derived output, in row order.
    pub const ALL: [Self; N_DERIVED] =
        [Self::PsiDot, Self::ThetaDot, Self::TBalAz, Self::TBalEl, Self::TFricAz, Self::TFricEl];
}

/// Everything the contract's plant outputs show.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PlantOutputs {
    /// Joint angles [rad].
    pub psi: f64,
    pub theta: f64,
    /// Joint rates [rad/s].
    pub psi_dot: f64,
    pub theta_dot: f64,
    /// Inertial rates, the gyro signals [rad/s].
    pub omega_az: f64,
    pub omega_el: f64,
    /// Motor currents [A].
    pub i_az: f64,
    pub i_el: f64,
    /// Unbalance torques (eqs 6-7) [N.m].
    pub t_bal_az: f64,
    pub t_bal_el: f64,
    /// Friction torques (eq 12) [N.m].
    pub t_fric_az: f64,
    pub t_fric_el: f64,
}

/// Joint rates and how v_el depends on psi and w_B.
struct JointRates {
    v_az: f64,
    v_el: f64,
    /// d v_el / d psi.
    dv_el_dpsi: f64,
    /// d v_el / d w_B (d v_az / d w_B is (0, 0, -1)).
    dv_el_dw: RowVector3<f64>,
}

fn joint_rates(x: &State, pose: &Pose, w_b: &Vector3<f64>) -> JointRates {
    let (s, c) = (pose.sin_psi, pose.cos_psi);
    // (R_B^A w_B)_y = -sin(psi) w_x + cos(psi) w_y.
    JointRates {
        v_az: x[OMEGA_AZ] - w_b.z,
        v_el: x[OMEGA_EL] + s * w_b.x - c * w_b.y,
        dv_el_dpsi: c * w_b.x + s * w_b.y,
        dv_el_dw: RowVector3::new(s, -c, 0.0),
    }
}

/// The plant's right-hand side for fixed voltages and a carrier motion.
pub struct PlantOde<'a, M> {
    pub params: &'a PlantParams,
    pub u: Voltages,
    pub motion: &'a M,
    /// Azimuth and elevation coefficients.
    axes: [Axis; 2],
    /// Where the integration starts, if known: its pose, from which nearby joint angles take
    /// their sines and cosines by increments, and its friction, which the first Jacobian
    /// evaluates again.
    start: Option<StartPoint>,
    /// The terms beyond the per-axis model, if `rigid_body` or `el_stops` is on: the
    /// per-axis path checks this once per evaluation and does nothing else.
    beyond: Option<Beyond>,
}

impl<M> Clone for PlantOde<'_, M> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<M> Copy for PlantOde<'_, M> {}

/// A plant right-hand side over one segment of constant end-stop contact.
trait Segment: OdeSystem<N_STATES> + Sized {
    /// The same right-hand side with the contact `contact`.
    fn in_contact(&self, contact: Contact) -> Self;
    /// The contact it integrates in.
    fn contact(&self) -> Contact;
}

impl<M: CarrierMotion> Segment for PlantOde<'_, M> {
    fn in_contact(&self, contact: Contact) -> Self {
        self.with_contact(contact)
    }

    fn contact(&self) -> Contact {
        self.beyond.map_or(Contact::Free, |b| b.contact)
    }
}

/// The two-body coupling and the end stops' contact as one evaluation adds them to eqs 8.
#[derive(Clone, Copy, Debug)]
struct Beyond {
    rigid: Option<RigidBody>,
    stops: EndStopParams,
    /// The contact mode over this integration segment.
    contact: Contact,
}

/// The torques [N.m] that [`Beyond`] adds about z_A and y_E, with their partials, and the
/// azimuth's inertia.
struct ExtraTorques {
    torque: [f64; 2],
    /// With the coupling, the azimuth's inertia in place of az_J.
    inertia: Option<AzimuthInertia>,
    /// d torque / d(psi, theta, Omega_az, Omega_el).
    d_state: [[f64; 4]; 2],
    /// d torque / d w_B.
    d_w: [RowVector3<f64>; 2],
    /// d torque_az / d(dw_B/dt).
    d_dw: RowVector3<f64>,
}

/// M(theta) = az_J + D_E sin^2(theta) [kg.m2], its reciprocal and dM/dtheta.
#[derive(Clone, Copy, Debug)]
struct AzimuthInertia {
    m: f64,
    inv: f64,
    d_theta: f64,
}

impl Beyond {
    fn new(p: &PlantParams) -> Option<Self> {
        (p.rigid.enabled || p.stops.enabled).then(|| Self {
            rigid: p.rigid.enabled.then(|| RigidBody::new(p)),
            stops: p.stops,
            contact: Contact::Free,
        })
    }

    /// Whether it adds anything to eqs 8: the coupling, or a contact. The stops free of contact
    /// add a zero torque, so a free segment integrates the per-axis right-hand side itself.
    fn adds_terms(&self) -> bool {
        self.rigid.is_some() || self.contact != Contact::Free
    }

    /// The extra torques at `x`, pose `pose`, joint rates `jr`, under the base rate `w_b` and
    /// angular acceleration `dw_b`.
    fn torques(
        &self,
        x: &State,
        pose: &Pose,
        jr: &JointRates,
        (w_b, dw_b): (&Vector3<f64>, &Vector3<f64>),
    ) -> ExtraTorques {
        let mut out = match &self.rigid {
            Some(rb) => {
                let c = rb.coupling(Joints { pose, omega_az: x[OMEGA_AZ], omega_el: x[OMEGA_EL] }, w_b, dw_b);
                ExtraTorques {
                    torque: c.torque,
                    inertia: Some(AzimuthInertia { m: c.inertia, inv: 1.0 / c.inertia, d_theta: c.d_inertia }),
                    d_state: c.d_state,
                    d_w: c.d_w,
                    d_dw: c.d_dw,
                }
            }
            None => ExtraTorques {
                torque: [0.0; 2],
                inertia: None,
                d_state: [[0.0; 4]; 2],
                d_w: [RowVector3::zeros(); 2],
                d_dw: RowVector3::zeros(),
            },
        };
        // The contact torque through theta and v_el = Omega_el - (R_B^A(psi) w_B)_y.
        let st = self.stops.torque(self.contact, x[THETA], jr.v_el);
        out.torque[1] += st.torque;
        let d = &mut out.d_state[1];
        d[0] += st.d_rate * jr.dv_el_dpsi;
        d[1] += st.d_theta;
        d[3] += st.d_rate;
        out.d_w[1] += jr.dv_el_dw * st.d_rate;
        out
    }
}

/// The joint rates, bristle states and friction of both axes (azimuth, elevation) where an
/// integration starts: computed once for the armature transient and the first Jacobian.
#[derive(Clone, Copy, Debug)]
struct StartPoint {
    v: [f64; 2],
    z: [f64; 2],
    friction: [FrictionEval; 2],
    /// The start's pose.
    anchor: Anchor,
}

impl StartPoint {
    fn new(axes: &[Axis; 2], x: &State, v: [f64; 2], anchor: Anchor) -> Self {
        let z = [x[Z_AZ], x[Z_EL]];
        let friction = [axes[0].friction.evaluate(v[0], z[0]), axes[1].friction.evaluate(v[1], z[1])];
        Self { v, z, friction, anchor }
    }

    /// The friction of axis `k` at (v, z) if that is the start, bit for bit.
    fn friction(&self, k: usize, v: f64, z: f64) -> Option<FrictionEval> {
        (self.v[k].to_bits() == v.to_bits() && self.z[k].to_bits() == z.to_bits()).then_some(self.friction[k])
    }
}

/// One axis' coefficients of eqs 8-9 as the right-hand side uses them: reciprocals of J and L
/// and the friction's, computed once per integration instead of divisions at every
/// evaluation (they were a sixth of the integrator's time).
#[derive(Clone, Copy, Debug)]
struct Axis {
    k_t: f64,
    k_e: f64,
    r: f64,
    /// 1/J [1/(kg.m2)].
    inv_j: f64,
    /// 1/L [1/H].
    inv_l: f64,
    friction: LuGre,
}

impl Axis {
    fn new(p: &AxisParams) -> Self {
        Self { k_t: p.k_t, k_e: p.k_e, r: p.r, inv_j: 1.0 / p.j, inv_l: 1.0 / p.l, friction: p.friction.lugre() }
    }
}

impl<'a, M> PlantOde<'a, M> {
    pub fn new(params: &'a PlantParams, u: Voltages, motion: &'a M) -> Self {
        let axes = [Axis::new(&params.az), Axis::new(&params.el)];
        Self { params, u, motion, axes, start: None, beyond: Beyond::new(params) }
    }

    /// The same plant with the end stops' contact `contact` over the segment it integrates.
    pub fn with_contact(&self, contact: Contact) -> Self {
        Self { beyond: self.beyond.map(|b| Beyond { contact, ..b }), ..*self }
    }

    /// Eqs 10-12 with partials for axis `k` (0 azimuth, 1 elevation) at (v, z).
    fn friction(&self, k: usize, v: f64, z: f64) -> FrictionEval {
        match self.start.as_ref().and_then(|s| s.friction(k, v, z)) {
            Some(f) => f,
            None => self.axes[k].friction.evaluate(v, z),
        }
    }

    fn pose(&self, x: &State) -> Pose {
        match &self.start {
            Some(s) => s.anchor.pose(x[PSI], x[THETA]),
            None => Pose::new(x[PSI], x[THETA]),
        }
    }
}

/// One axis' contribution to f: (d angle, d Omega, d i, d z), given the joint rate `v`, the
/// current `i`, the unbalance torque and the friction (dz/dt, T_f).
fn axis_rhs(a: &Axis, u: f64, v: f64, i: f64, t_bal: f64, (z_dot, t_f): (f64, f64)) -> [f64; 4] {
    [v, (a.k_t * i + t_bal - t_f) * a.inv_j, (u - a.r * i - a.k_e * v) * a.inv_l, z_dot]
}

impl<M: CarrierMotion> PlantOde<'_, M> {
    /// f(t, x) with the carrier's value and rate already evaluated.
    fn rhs_at(&self, x: &State, carrier: &CarrierState, rate: &CarrierState) -> State {
        let p = self.params;
        let pose = self.pose(x);
        let jr = joint_rates(x, &pose, &carrier.w_b);
        let (tb_az, tb_el) = p.unbalance.torque_values(&pose, &carrier.a_b);
        let [a, e] = &self.axes;
        let f_az = a.friction.rate_and_torque(jr.v_az, x[Z_AZ]);
        let f_el = e.friction.rate_and_torque(jr.v_el, x[Z_EL]);
        let az = axis_rhs(a, self.u.az, jr.v_az, x[I_AZ], tb_az, f_az);
        let el = axis_rhs(e, self.u.el, jr.v_el, x[I_EL], tb_el, f_el);
        let mut f = State::from([az[0], az[1], az[2], az[3], el[0], el[1], el[2], el[3]]);
        if let Some(b) = self.beyond.as_ref().filter(|b| b.adds_terms()) {
            self.add_beyond(b, x, (&pose, &jr), (carrier, rate), &mut f, None);
        }
        f
    }
}

impl<M: CarrierMotion> OdeSystem<N_STATES> for PlantOde<'_, M> {
    type Factor = PlantFactor;

    fn rhs(&self, t: f64, x: &State) -> State {
        let (carrier, rate) = self.motion.at(t);
        self.rhs_at(x, &carrier, &rate)
    }

    /// f from the same evaluations as the Jacobian (the friction and unbalance values come
    /// with their partials): equal to [`OdeSystem::rhs`] bit for bit.
    fn linearize(&self, t: f64, x: &State) -> (State, SMatrix<f64, N_STATES, N_STATES>, State) {
        let p = self.params;
        let (carrier, rate) = self.motion.at(t);
        let pose = self.pose(x);
        let jr = joint_rates(x, &pose, &carrier.w_b);
        let tb = p.unbalance.torques_at(&pose, &carrier.a_b);
        let [a, e] = &self.axes;
        let f_az = self.friction(0, jr.v_az, x[Z_AZ]);
        let f_el = self.friction(1, jr.v_el, x[Z_EL]);
        let mut jac = SMatrix::<f64, N_STATES, N_STATES>::zeros();

        // Azimuth: v_az = Omega_az - w_Bz.
        let fa = &f_az;
        jac[(PSI, OMEGA_AZ)] = 1.0;
        jac[(OMEGA_AZ, PSI)] = tb.d_psi[0] * a.inv_j;
        jac[(OMEGA_AZ, THETA)] = tb.d_theta[0] * a.inv_j;
        jac[(OMEGA_AZ, OMEGA_AZ)] = -fa.dtorque_dv * a.inv_j;
        jac[(OMEGA_AZ, I_AZ)] = a.k_t * a.inv_j;
        jac[(OMEGA_AZ, Z_AZ)] = -fa.dtorque_dz * a.inv_j;
        jac[(I_AZ, OMEGA_AZ)] = -a.k_e * a.inv_l;
        jac[(I_AZ, I_AZ)] = -a.r * a.inv_l;
        jac[(Z_AZ, OMEGA_AZ)] = fa.dz_dot_dv;
        jac[(Z_AZ, Z_AZ)] = fa.dz_dot_dz;

        // Elevation: v_el = Omega_el - (R_B^A(psi) w_B)_y also depends on psi.
        let (fe, dv) = (&f_el, jr.dv_el_dpsi);
        jac[(THETA, OMEGA_EL)] = 1.0;
        jac[(THETA, PSI)] = dv;
        jac[(OMEGA_EL, PSI)] = (tb.d_psi[1] - fe.dtorque_dv * dv) * e.inv_j;
        jac[(OMEGA_EL, THETA)] = tb.d_theta[1] * e.inv_j;
        jac[(OMEGA_EL, OMEGA_EL)] = -fe.dtorque_dv * e.inv_j;
        jac[(OMEGA_EL, I_EL)] = e.k_t * e.inv_j;
        jac[(OMEGA_EL, Z_EL)] = -fe.dtorque_dz * e.inv_j;
        jac[(I_EL, PSI)] = -e.k_e * e.inv_l * dv;
        jac[(I_EL, OMEGA_EL)] = -e.k_e * e.inv_l;
        jac[(I_EL, I_EL)] = -e.r * e.inv_l;
        jac[(Z_EL, PSI)] = fe.dz_dot_dv * dv;
        jac[(Z_EL, OMEGA_EL)] = fe.dz_dot_dv;
        jac[(Z_EL, Z_EL)] = fe.dz_dot_dz;

        // df/dt through the carrier's rates.
        let dv_az_dt = -rate.w_b.z;
        let dv_el_dt = (jr.dv_el_dw * rate.w_b)[0];
        let dtb_az = (tb.d_a_az * rate.a_b)[0];
        let dtb_el = (tb.d_a_el * rate.a_b)[0];
        let mut dfdt = State::from([
            dv_az_dt,
            (dtb_az - fa.dtorque_dv * dv_az_dt) * a.inv_j,
            -a.k_e * a.inv_l * dv_az_dt,
            fa.dz_dot_dv * dv_az_dt,
            dv_el_dt,
            (dtb_el - fe.dtorque_dv * dv_el_dt) * e.inv_j,
            -e.k_e * e.inv_l * dv_el_dt,
            fe.dz_dot_dv * dv_el_dt,
        ]);
        let az = axis_rhs(a, self.u.az, jr.v_az, x[I_AZ], tb.az, (fa.z_dot, fa.torque));
        let el = axis_rhs(e, self.u.el, jr.v_el, x[I_EL], tb.el, (fe.z_dot, fe.torque));
        let mut f = State::from([az[0], az[1], az[2], az[3], el[0], el[1], el[2], el[3]]);
        if let Some(b) = self.beyond.as_ref().filter(|b| b.adds_terms()) {
            self.add_beyond(b, x, (&pose, &jr), (&carrier, &rate), &mut f, Some((&mut jac, &mut dfdt)));
        }
        (f, jac, dfdt)
    }
}

impl<M: CarrierMotion> PlantOde<'_, M> {
    /// Turns the per-axis f (and, given, its Jacobian and df/dt) at `x` into the plant's with
    /// the terms of `b`: the extra torques over the inertias, and with the coupling az_J
    /// replaced by M(theta), i.e. the azimuth's rate row scaled by az_J / M, whose theta
    /// partial gains -dOmega_az/dt M'(theta) / M. The base's angular acceleration is held
    /// over a segment (the carrier gives value and rate only), so df/dt sees w_B's rate
    /// alone. Out of line: the per-axis path keeps its code as it was.
    #[inline(never)]
    fn add_beyond(
        &self,
        b: &Beyond,
        x: &State,
        (pose, jr): (&Pose, &JointRates),
        (carrier, rate): (&CarrierState, &CarrierState),
        f: &mut State,
        linear: Option<(&mut SMatrix<f64, N_STATES, N_STATES>, &mut State)>,
    ) {
        let extra = b.torques(x, pose, jr, (&carrier.w_b, &rate.w_b));
        let [a, e] = &self.axes;
        let (inv_az, scale) = match &extra.inertia {
            Some(m) => (m.inv, m.inv / a.inv_j),
            None => (a.inv_j, 1.0),
        };
        f[OMEGA_AZ] = f[OMEGA_AZ] * scale + extra.torque[0] * inv_az;
        f[OMEGA_EL] += extra.torque[1] * e.inv_j;
        let Some((jac, dfdt)) = linear else { return };
        if extra.inertia.is_some() {
            jac.row_mut(OMEGA_AZ).scale_mut(scale);
            dfdt[OMEGA_AZ] *= scale;
        }
        let cols = [PSI, THETA, OMEGA_AZ, OMEGA_EL];
        for (row, k, inv) in [(OMEGA_AZ, 0, inv_az), (OMEGA_EL, 1, e.inv_j)] {
            for (col, d) in cols.iter().zip(extra.d_state[k]) {
                jac[(row, *col)] += d * inv;
            }
            dfdt[row] += (extra.d_w[k] * rate.w_b)[0] * inv;
        }
        if let Some(m) = &extra.inertia {
            jac[(OMEGA_AZ, THETA)] -= f[OMEGA_AZ] * m.d_theta * inv_az;
        }
    }
}

/// Partial derivatives of f with respect to the plant's inputs at one (t, x): what a Model
/// Exchange importer needs beside df/dx for directional derivatives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InputJacobian {
    /// Columns: u_az, u_el.
    pub du: SMatrix<f64, N_STATES, 2>,
    /// Columns: a_B x, y, z.
    pub da_b: SMatrix<f64, N_STATES, 3>,
    /// Columns: w_B x, y, z.
    pub dw_b: SMatrix<f64, N_STATES, 3>,
    /// Column u_bus: nonzero where a voltage is clipped to +-u_bus ([`Plant::jacobians`]).
    pub du_bus: State,
    /// Columns: the base's angular acceleration dw_B/dt x, y, z (zero but with `rigid_body`,
    /// where it reaches the azimuth's acceleration).
    pub ddw_b: SMatrix<f64, N_STATES, 3>,
}

impl<M: CarrierMotion> PlantOde<'_, M> {
    /// df/du, df/da_B, df/dw_B at (t, x); df/dt of [`OdeSystem::linearize`] is
    /// `da_b * rate.a_b + dw_b * rate.w_b`.
    pub fn input_jacobian(&self, t: f64, x: &State) -> InputJacobian {
        let p = self.params;
        let (carrier, rate) = self.motion.at(t);
        let pose = Pose::new(x[PSI], x[THETA]);
        let jr = joint_rates(x, &pose, &carrier.w_b);
        let tb = p.unbalance.torques_at(&pose, &carrier.a_b);
        let f_az = p.az.friction.evaluate(jr.v_az, x[Z_AZ]);
        let f_el = p.el.friction.evaluate(jr.v_el, x[Z_EL]);
        let extra = self.beyond.as_ref().map(|b| b.torques(x, &pose, &jr, (&carrier.w_b, &rate.w_b)));
        // The azimuth's inertia: az_J, or M(theta) with the coupling.
        let az_j = extra.as_ref().and_then(|e| e.inertia).map_or(p.az.j, |m| m.m);
        let az = AxisParams { j: az_j, ..p.az };
        let mut du = SMatrix::<f64, N_STATES, 2>::zeros();
        du[(I_AZ, 0)] = 1.0 / p.az.l;
        du[(I_EL, 1)] = 1.0 / p.el.l;
        let mut da_b = SMatrix::<f64, N_STATES, 3>::zeros();
        let mut dw_b = SMatrix::<f64, N_STATES, 3>::zeros();
        let mut ddw_b = SMatrix::<f64, N_STATES, 3>::zeros();
        for k in 0..3 {
            da_b[(OMEGA_AZ, k)] = tb.d_a_az[k] / az.j;
            da_b[(OMEGA_EL, k)] = tb.d_a_el[k] / p.el.j;
        }
        // w_B enters through the joint rates: v_az = Omega_az - w_Bz, v_el = Omega_el + s w_x - c w_y.
        let dv_az = RowVector3::new(0.0, 0.0, -1.0);
        let axes =
            [(PSI, OMEGA_AZ, I_AZ, Z_AZ, &az, &f_az, dv_az), (THETA, OMEGA_EL, I_EL, Z_EL, &p.el, &f_el, jr.dv_el_dw)];
        for (angle, omega, current, z, a, f, dv) in axes {
            for k in 0..3 {
                dw_b[(angle, k)] = dv[k];
                dw_b[(omega, k)] = -f.dtorque_dv * dv[k] / a.j;
                dw_b[(current, k)] = -a.k_e / a.l * dv[k];
                dw_b[(z, k)] = f.dz_dot_dv * dv[k];
            }
        }
        if let Some(extra) = &extra {
            for k in 0..3 {
                dw_b[(OMEGA_AZ, k)] += extra.d_w[0][k] / az.j;
                dw_b[(OMEGA_EL, k)] += extra.d_w[1][k] / p.el.j;
                ddw_b[(OMEGA_AZ, k)] = extra.d_dw[k] / az.j;
            }
        }
        InputJacobian { du, da_b, dw_b, du_bus: State::zeros(), ddw_b }
    }
}

/// The plant with voltages ramping from `t0`: u(t) = u + u_rate (t - t0).
#[derive(Clone, Copy)]
struct RampedVoltages<'a, M> {
    params: &'a PlantParams,
    u: Voltages,
    u_rate: Voltages,
    t0: f64,
    /// The plant at voltages `u`.
    base: PlantOde<'a, M>,
}

impl<'a, M: CarrierMotion> RampedVoltages<'a, M> {
    fn at(&self, t: f64) -> PlantOde<'a, M> {
        let dt = t - self.t0;
        let u = Voltages { az: self.u.az + self.u_rate.az * dt, el: self.u.el + self.u_rate.el * dt };
        PlantOde { u, ..self.base }
    }
}

impl<M: CarrierMotion> Segment for RampedVoltages<'_, M> {
    fn in_contact(&self, contact: Contact) -> Self {
        Self { base: self.base.with_contact(contact), ..*self }
    }

    fn contact(&self) -> Contact {
        self.base.contact()
    }
}

impl<M: CarrierMotion> OdeSystem<N_STATES> for RampedVoltages<'_, M> {
    type Factor = PlantFactor;

    fn rhs(&self, t: f64, x: &State) -> State {
        self.at(t).rhs(t, x)
    }

    fn linearize(&self, t: f64, x: &State) -> (State, SMatrix<f64, N_STATES, N_STATES>, State) {
        let (f, jac, mut dfdt) = self.at(t).linearize(t, x);
        dfdt[I_AZ] += self.u_rate.az / self.params.az.l;
        dfdt[I_EL] += self.u_rate.el / self.params.el.l;
        (f, jac, dfdt)
    }
}

/// Default relative tolerance of the plant integrator.
pub const DEFAULT_RTOL: f64 = 1e-6;

/// Rate magnitude [rad/s] that the absolute tolerances are built around.
const RATE_SCALE: f64 = 0.1;

/// Absolute tolerances are rtol times a magnitude per state, chosen by the state's effect on
/// the rates: 1 rad for the angles, [`RATE_SCALE`] for the rates; for the current, the error
/// that would move the rate by RATE_SCALE over one armature time constant,
/// RATE_SCALE J / (k_t L/R) (about 42 A for Table I: current errors barely reach the rate;
/// a 0.1 A scale costs 30 % more steps on the paper's scenario for no gain in the rates);
/// for the bristle state, T_c / sigma_0 (the deflection that carries the Coulomb torque).
fn tolerance(params: &PlantParams, rtol: f64) -> Tolerance<N_STATES> {
    let positive = |v: f64, fallback: f64| if v > 0.0 && v.is_finite() { v } else { fallback };
    let z_scale = |a: &AxisParams| positive(a.friction.t_c / a.friction.sigma_0, 1e-4);
    let i_scale = |a: &AxisParams| positive(RATE_SCALE * a.j / (a.k_t * a.electrical_time_constant()), 1.0);
    let atol = State::from([
        1.0,
        RATE_SCALE,
        i_scale(&params.az),
        z_scale(&params.az),
        1.0,
        RATE_SCALE,
        i_scale(&params.el),
        z_scale(&params.el),
    ]) * rtol;
    Tolerance { rtol, atol }
}

/// The plant with its time, state and integrator memory: everything needed to continue a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plant {
    params: PlantParams,
    time: f64,
    state: State,
    solver: Rosenbrock,
    tolerance: Tolerance<N_STATES>,
    /// Voltages of the previous [`Plant::advance`]; a change is a discontinuity.
    last_u: Option<Voltages>,
    /// The power bus: its voltage clips the armature voltages; its energy counts.
    bus: Bus,
    /// The end stops' contact (`at_stop`); always free without `el_stops`.
    contact: Contact,
    /// With `rigid_body`, the base rate at the end of the previous advance: a different one
    /// at the start of the next is a step of a held w_B ([`Plant::base_rate_step`]).
    w_b_last: Option<Vector3<f64>>,
}

impl Plant {
    /// The plant at time `t0` [s] in its initial state: angles and inertial rates from
    /// `params.initial`, zero currents, and each bristle state at its steady value for the
    /// initial joint rate under the carrier's angular rate `carrier.w_b`.
    pub fn new(params: PlantParams, t0: f64, carrier: &CarrierState) -> Self {
        let i = params.initial;
        let mut x = State::zeros();
        x[PSI] = i.psi;
        x[THETA] = i.theta;
        x[OMEGA_AZ] = i.omega_az;
        x[OMEGA_EL] = i.omega_el;
        let jr = joint_rates(&x, &Pose::new(x[PSI], x[THETA]), &carrier.w_b);
        x[Z_AZ] = params.az.friction.steady_state_z(jr.v_az);
        x[Z_EL] = params.el.friction.steady_state_z(jr.v_el);
        Self {
            params,
            time: t0,
            state: x,
            solver: Rosenbrock::default(),
            tolerance: tolerance(&params, DEFAULT_RTOL),
            last_u: None,
            bus: Bus::default(),
            contact: params.stops.contact_at(i.theta),
            w_b_last: params.rigid.enabled.then_some(carrier.w_b),
        }
    }

    pub fn params(&self) -> &PlantParams {
        &self.params
    }

    /// Current time [s].
    pub fn time(&self) -> f64 {
        self.time
    }

    pub fn state(&self) -> &State {
        &self.state
    }

    /// Replaces time and state (a Model Exchange importer integrates the plant itself). The
    /// next [`Plant::advance`] restarts the integrator's memory, as after a voltage jump.
    pub fn set_state(&mut self, t: f64, x: State) {
        self.time = t;
        self.state = x;
        self.last_u = None;
        self.w_b_last = None;
    }

    /// `at_stop`: which end stop the elevation is in contact with (always free without
    /// `el_stops`).
    pub fn contact(&self) -> Contact {
        self.contact
    }

    /// Model Exchange's event indicators in the current contact
    /// ([`EndStopParams::indicators`](crate::params::EndStopParams::indicators)) [rad]; the
    /// contact changes only where one crosses zero ([`Plant::update_contact`]). Without
    /// `el_stops` (1, 1): no contact, so no event.
    pub fn event_indicators(&self) -> [f64; 2] {
        if self.params.stops.enabled {
            self.params.stops.indicators(self.contact, self.state[THETA])
        } else {
            [1.0; 2]
        }
    }

    /// Model Exchange, at an event (and where initialization ends): the contact that follows
    /// the current one at the current theta
    /// ([`EndStopParams::after_event`](crate::params::EndStopParams::after_event)); returns
    /// whether it changed. Between events the derivatives keep the contact they had, so they
    /// stay smooth while the importer locates a root.
    pub fn update_contact(&mut self) -> bool {
        let before = self.contact;
        self.contact = self.params.stops.after_event(before, self.state[THETA]);
        self.contact != before
    }

    /// A step of the held base rate from `w_before` to `w_after` [rad/s] at the current
    /// state, as an impulse: with `rigid_body` the joint axes' angular momenta are continuous
    /// ([`crate::rigid_body::RigidBody::azimuth_rate_after_step`]: Omega_az moves, Omega_el
    /// does not); without, Omega is continuous and nothing changes. Co-Simulation applies it
    /// itself where an advance starts at a w_B other than the previous one ended at; a Model
    /// Exchange importer's FMU calls it at the event where the input steps.
    pub fn base_rate_step(&mut self, w_before: &Vector3<f64>, w_after: &Vector3<f64>) {
        if !self.params.rigid.enabled {
            return;
        }
        let x = &mut self.state;
        let pose = Pose::new(x[PSI], x[THETA]);
        let joints = Joints { pose: &pose, omega_az: x[OMEGA_AZ], omega_el: x[OMEGA_EL] };
        x[OMEGA_AZ] = RigidBody::new(&self.params).azimuth_rate_after_step(joints, w_before, w_after);
        self.last_u = None;
    }

    /// With `rigid_body`, the impulse of a w_B other than the previous advance ended at.
    fn follow_base_rate<M: CarrierMotion>(&mut self, motion: &M) {
        if let Some(before) = self.w_b_last {
            let now = motion.at(self.time).0.w_b;
            if now != before {
                self.base_rate_step(&before, &now);
            }
        }
    }

    /// The bus voltage u_bus [V] (default [`power::DEFAULT_BUS_VOLTAGE`]): every armature
    /// voltage is clipped to +-u_bus. One that is not finite and positive is refused
    /// ([`power::validate_bus_voltage`]) and the bus kept.
    pub fn set_bus_voltage(&mut self, u_bus: f64) -> Result<(), String> {
        self.bus.u_bus = power::validate_bus_voltage(u_bus)?;
        Ok(())
    }

    pub fn bus_voltage(&self) -> f64 {
        self.bus.u_bus
    }

    /// E_bus [J]: the energy the bus delivered since the start.
    pub fn energy(&self) -> f64 {
        self.bus.energy
    }

    /// Replaces E_bus (a Model Exchange importer integrates it as a state).
    pub fn set_energy(&mut self, e: f64) {
        self.bus.energy = e;
    }

    /// The power flows at the current state with the commanded voltages `u` on a bus at
    /// `u_bus` [V].
    pub fn power(&self, u: Voltages, u_bus: f64) -> BusPower {
        BusPower::of(&self.params.drive, u_bus, u, [self.state[I_AZ], self.state[I_EL]])
    }

    /// Sets only the time (Model Exchange: `fmi2SetTime`).
    pub fn set_time(&mut self, t: f64) {
        self.time = t;
    }

    /// dx/dt at the current time and state, voltages `u` (clipped to +-`u_bus`) and carrier
    /// `carrier` held.
    pub fn derivatives(&self, u: Voltages, u_bus: f64, carrier: &CarrierState) -> State {
        self.derivatives_in(u, u_bus, &crate::carrier::Held(*carrier))
    }

    /// As [`Plant::derivatives`] with the carrier following `motion`: its rate's w_B part,
    /// the base's angular acceleration, reaches the azimuth with `rigid_body`.
    pub fn derivatives_in<M: CarrierMotion>(&self, u: Voltages, u_bus: f64, motion: &M) -> State {
        let u = power::clip_voltages(u, u_bus);
        self.ode(u, motion).rhs(self.time, &self.state)
    }

    /// The right-hand side at voltages `u` (clipped) in the current contact.
    fn ode<'a, M: CarrierMotion>(&'a self, u: Voltages, motion: &'a M) -> PlantOde<'a, M> {
        PlantOde::new(&self.params, u, motion).with_contact(self.contact)
    }

    /// (df/dx, df/d inputs) at the current time and state, the commanded voltages `u`
    /// clipped to +-`u_bus`: a clipped voltage's column moves to u_bus's.
    pub fn jacobians(
        &self,
        u: Voltages,
        u_bus: f64,
        carrier: &CarrierState,
    ) -> (SMatrix<f64, N_STATES, N_STATES>, InputJacobian) {
        self.jacobians_in(u, u_bus, &crate::carrier::Held(*carrier))
    }

    /// As [`Plant::jacobians`] with the carrier following `motion` (see [`Plant::derivatives_in`]).
    pub fn jacobians_in<M: CarrierMotion>(
        &self,
        u: Voltages,
        u_bus: f64,
        motion: &M,
    ) -> (SMatrix<f64, N_STATES, N_STATES>, InputJacobian) {
        let ode = self.ode(power::clip_voltages(u, u_bus), motion);
        let mut inputs = ode.input_jacobian(self.time, &self.state);
        for (k, u) in [u.az, u.el].into_iter().enumerate() {
            let (du, du_bus) = power::clip_slopes(u, u_bus);
            inputs.du_bus += inputs.du.column(k) * du_bus;
            inputs.du.column_mut(k).scale_mut(du);
        }
        (ode.linearize(self.time, &self.state).1, inputs)
    }

    /// d(output)/d(x, u, a_B, w_B) of the outputs that are not states, in the order of
    /// [`DerivedOutput`]; columns: the 8 states, u_az, u_el, a_B x y z, w_B x y z.
    pub fn output_jacobian(&self, carrier: &CarrierState) -> SMatrix<f64, N_DERIVED, N_KNOWNS> {
        const A: usize = column::A_B;
        const W: usize = column::W_B;
        let x = &self.state;
        let p = &self.params;
        let pose = Pose::new(x[PSI], x[THETA]);
        let jr = joint_rates(x, &pose, &carrier.w_b);
        let tb = p.unbalance.torques_at(&pose, &carrier.a_b);
        let f_az = p.az.friction.evaluate(jr.v_az, x[Z_AZ]);
        let f_el = p.el.friction.evaluate(jr.v_el, x[Z_EL]);
        let mut j = SMatrix::<f64, N_DERIVED, N_KNOWNS>::zeros();
        // psi_dot = Omega_az - w_Bz; theta_dot = Omega_el - (R_B^A(psi) w_B)_y.
        j[(0, OMEGA_AZ)] = 1.0;
        j[(0, W + 2)] = -1.0;
        j[(1, OMEGA_EL)] = 1.0;
        j[(1, PSI)] = jr.dv_el_dpsi;
        // Unbalance torques (eqs 6-7).
        for (row, k) in [(2, 0), (3, 1)] {
            j[(row, PSI)] = tb.d_psi[k];
            j[(row, THETA)] = tb.d_theta[k];
        }
        // Friction torques (eq 12) through v and z.
        j[(4, OMEGA_AZ)] = f_az.dtorque_dv;
        j[(4, Z_AZ)] = f_az.dtorque_dz;
        j[(4, W + 2)] = -f_az.dtorque_dv;
        j[(5, OMEGA_EL)] = f_el.dtorque_dv;
        j[(5, Z_EL)] = f_el.dtorque_dz;
        j[(5, PSI)] = f_el.dtorque_dv * jr.dv_el_dpsi;
        for i in 0..3 {
            j[(1, W + i)] = jr.dv_el_dw[i];
            j[(2, A + i)] = tb.d_a_az[i];
            j[(3, A + i)] = tb.d_a_el[i];
            j[(5, W + i)] = f_el.dtorque_dv * jr.dv_el_dw[i];
        }
        j
    }

    /// Integrator step counters.
    pub fn solver_stats(&self) -> crate::integrator::Stats {
        self.solver.stats
    }

    /// Sets the integrator's relative tolerance (default [`DEFAULT_RTOL`]).
    pub fn set_rtol(&mut self, rtol: f64) {
        self.tolerance = tolerance(&self.params, rtol);
    }

    /// Bounds the integrator's work per [`Plant::advance`] call (accepted plus rejected steps).
    pub fn set_max_steps(&mut self, max_steps: u32) {
        self.solver.max_steps = max_steps;
    }

    /// The outputs at the current state under the carrier state `carrier`.
    pub fn outputs(&self, carrier: &CarrierState) -> PlantOutputs {
        let x = &self.state;
        let p = &self.params;
        let pose = Pose::new(x[PSI], x[THETA]);
        let jr = joint_rates(x, &pose, &carrier.w_b);
        let (t_bal_az, t_bal_el) = p.unbalance.torque_values(&pose, &carrier.a_b);
        PlantOutputs {
            psi: x[PSI],
            theta: x[THETA],
            psi_dot: jr.v_az,
            theta_dot: jr.v_el,
            omega_az: x[OMEGA_AZ],
            omega_el: x[OMEGA_EL],
            i_az: x[I_AZ],
            i_el: x[I_EL],
            t_bal_az,
            t_bal_el,
            t_fric_az: p.az.friction.rate_and_torque(jr.v_az, x[Z_AZ]).1,
            t_fric_el: p.el.friction.rate_and_torque(jr.v_el, x[Z_EL]).1,
        }
    }

    /// Advances to `t1` [s] with voltages `u` (clipped to +-u_bus) held and the carrier
    /// following `motion`, E_bus with it.
    /// On error the plant stays at the last time the integrator reached, which the error
    /// carries.
    /// A `t1` within a few ulps of the current time only moves the clock: such a sliver is
    /// floating-point noise of the caller's time axis, not a step.
    pub fn advance<M: CarrierMotion>(&mut self, t1: f64, u: Voltages, motion: &M) -> Result<(), (f64, SolverError)> {
        self.advance_from(None, t1, u, motion)
    }

    /// The current state's pose with its angles, for [`Plant::advance_from`].
    pub fn anchor(&self) -> Anchor {
        Anchor::new(self.state[PSI], self.state[THETA])
    }

    /// As [`Plant::advance`], starting from `anchor`, the current state's pose from
    /// [`Plant::anchor`], so that a caller that needs the pose too (a controller sample)
    /// computes it once; an anchor at other angles is ignored.
    pub fn advance_from<M: CarrierMotion>(
        &mut self,
        anchor: Option<&Anchor>,
        t1: f64,
        u: Voltages,
        motion: &M,
    ) -> Result<(), (f64, SolverError)> {
        if self.skip_sliver(t1) {
            return Ok(());
        }
        self.follow_base_rate(motion);
        let params = self.params;
        let u = power::clip_voltages(u, self.bus.u_bus);
        let mut ode = PlantOde::new(&params, u, motion).with_contact(self.contact);
        let start = self.start(&mut ode, anchor);
        self.run(t1, &ode, u, Voltages::default(), &start, motion)
    }

    /// Anchors `ode` at the current state (at `anchor` if that is the current state's) and
    /// gives it the start point that its integration and the armature transient share.
    fn start<M: CarrierMotion>(&self, ode: &mut PlantOde<'_, M>, anchor: Option<&Anchor>) -> StartPoint {
        let x = &self.state;
        let anchor = match anchor {
            Some(a) if a.is_at(x[PSI], x[THETA]) => *a,
            _ => self.anchor(),
        };
        let jr = joint_rates(x, anchor.at_anchor(), &ode.motion.at(self.time).0.w_b);
        let start = StartPoint::new(&ode.axes, x, [jr.v_az, jr.v_el], anchor);
        ode.start = Some(start);
        start
    }

    /// As [`Plant::advance`], with the voltages ramping from `u` at the current time at the
    /// rate `u_rate` [V/s] (a master's first-order input derivatives); where a ramp crosses
    /// +-u_bus the interval is split there and the clipped voltage held.
    pub fn advance_with_voltage_rate<M: CarrierMotion>(
        &mut self,
        t1: f64,
        u: Voltages,
        u_rate: Voltages,
        motion: &M,
    ) -> Result<(), (f64, SolverError)> {
        if self.skip_sliver(t1) {
            return Ok(());
        }
        self.follow_base_rate(motion);
        let t0 = self.time;
        for piece in power::clipped_ramps(t0, t1, u, u_rate, self.bus.u_bus) {
            self.ramp(piece.t1, piece.u, piece.rate, motion)?;
        }
        Ok(())
    }

    /// One ramp within the bus from the current time to `t1`.
    fn ramp<M: CarrierMotion>(
        &mut self,
        t1: f64,
        u: Voltages,
        u_rate: Voltages,
        motion: &M,
    ) -> Result<(), (f64, SolverError)> {
        if self.skip_sliver(t1) {
            return Ok(());
        }
        let params = self.params;
        let mut base = PlantOde::new(&params, u, motion).with_contact(self.contact);
        let start = self.start(&mut base, None);
        let ode = RampedVoltages { params: &params, u, u_rate, t0: self.time, base };
        self.run(t1, &ode, u, u_rate, &start, motion)
    }

    /// Whether `t1` lies within a few ulps of the current time: such a sliver only moves the
    /// clock, here (checked before any work, so a closed loop's advance to the sample instant
    /// it already stands on costs nothing).
    fn skip_sliver(&mut self, t1: f64) -> bool {
        let sliver = t1 - self.time <= 64.0 * f64::EPSILON * self.time.abs().max(1.0);
        if sliver {
            self.time = self.time.max(t1);
        }
        sliver
    }

    /// Integrate `ode` to `t1` (not a sliver), in the coordinates that carry the armature transient
    /// analytically ([`crate::armature`]), the voltages `u_start` + `u_rate` (t - t0);
    /// `u_start` differing from the previous end voltage is a jump; `now` is the pose of the
    /// current state. E_bus follows the interval the integrator completed.
    fn run<S: Segment, M: CarrierMotion>(
        &mut self,
        t1: f64,
        ode: &S,
        u_start: Voltages,
        u_rate: Voltages,
        start: &StartPoint,
        motion: &M,
    ) -> Result<(), (f64, SolverError)> {
        let dt = t1 - self.time;
        let u_end = Voltages { az: u_start.az + u_rate.az * dt, el: u_start.el + u_rate.el * dt };
        let jump = self.last_u != Some(u_start);
        self.last_u = Some(u_end);
        let (t0, x0) = (self.time, self.state);
        let x = &self.state;
        let a = &self.tolerance.atol;
        let atol = [[a[I_AZ], a[Z_AZ]], [a[I_EL], a[Z_EL]]];
        let transient = ArmatureTransient::new(&self.params, self.time, x, u_start, start.v, &start.friction, atol);
        let [s0] = transient.shift(self.time);
        let mut y = x - s0;
        let result = if self.params.stops.enabled {
            self.integrate_contacts(ode, transient, t1, &mut y, jump)
        } else {
            self.solver.integrate(&Shifted { ode, transient }, self.time, t1, &mut y, &self.tolerance, jump)
        };
        self.time = match result {
            Ok(()) => t1,
            Err((t, _)) => t,
        };
        if self.params.rigid.enabled {
            self.w_b_last = Some(motion.at(self.time).0.w_b);
        }
        let [s1] = transient.shift(self.time);
        self.state = y + s1;
        let v1 = joint_rates(
            &self.state,
            &start.anchor.pose(self.state[PSI], self.state[THETA]),
            &motion.at(self.time).0.w_b,
        );
        let interval = Interval {
            h: self.time - t0,
            u0: u_start,
            rate: u_rate,
            x0: &x0,
            x1: &self.state,
            v0: start.v,
            v1: [v1.v_az, v1.v_el],
        };
        self.bus.energy += interval.energy(&self.params);
        result
    }
}

impl Plant {
    /// Integrates `y` (shifted by `transient`) from the current time to `t1` in segments of
    /// constant contact: each ends where the contact's indicator crosses zero, located by
    /// [`Rosenbrock::integrate_until`], and the next begins in the contact that follows.
    /// The current time follows the segments.
    fn integrate_contacts<S: Segment>(
        &mut self,
        ode: &S,
        transient: ArmatureTransient,
        t1: f64,
        y: &mut State,
        mut jump: bool,
    ) -> Result<(), (f64, SolverError)> {
        let stops = self.params.stops;
        let theta = |t: f64, y: &State| y[THETA] + transient.theta_shift(t);
        // A state set beyond a limit (or back within it) starts in the contact it is in.
        if stops.holds(self.contact, theta(self.time, y)) < 0.0 {
            self.contact = stops.contact_at(theta(self.time, y));
        }
        loop {
            let contact = self.contact;
            // A segment in the contact `ode` was built in integrates it as it is (no copy).
            let other;
            let segment = if contact == ode.contact() {
                ode
            } else {
                other = ode.in_contact(contact);
                &other
            };
            let shifted = Shifted { ode: segment, transient };
            // Where the unshifted angle is farther from the limit than the shift can reach, the
            // event is positive without evaluating the shift: its lower bound is returned.
            let bound = transient.theta_shift_bound(t1);
            let holds = |t: f64, y: &State| {
                let far = stops.holds(contact, y[THETA]) - bound;
                if far > 0.0 {
                    far
                } else {
                    stops.holds(contact, theta(t, y))
                }
            };
            match self.solver.integrate_until(&shifted, self.time, t1, y, &self.tolerance, jump, holds)? {
                None => return Ok(()),
                Some(t_event) => {
                    self.time = t_event;
                    self.contact = stops.next(contact, theta(t_event, y));
                    jump = false;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::carrier::Held;
    use crate::params::UnbalanceParams;

    struct Linear {
        value: CarrierState,
        rate: CarrierState,
    }
    impl CarrierMotion for Linear {
        fn at(&self, t: f64) -> (CarrierState, CarrierState) {
            let v = CarrierState { a_b: self.value.a_b + self.rate.a_b * t, w_b: self.value.w_b + self.rate.w_b * t };
            (v, self.rate)
        }
    }

    /// Default parameters with an unbalance in every direction, so every torque partial is
    /// exercised.
    fn unbalanced() -> PlantParams {
        PlantParams {
            unbalance: UnbalanceParams {
                m_e: 3.0,
                r_e: Vector3::new(1e-3, 5e-4, 2e-3),
                m_a: 5.0,
                r_a: Vector3::new(2e-3, -1e-3, 0.0),
            },
            ..Default::default()
        }
    }

    #[test]
    fn advancing_from_an_anchor_is_advancing_and_a_foreign_anchor_is_ignored() {
        let params = unbalanced();
        let carrier = CarrierState { a_b: Vector3::new(0.5, -1.0, 9.81), w_b: Vector3::new(0.01, 0.02, -0.03) };
        let mut plain = Plant::new(params, 0.0, &carrier);
        plain.set_state(0.0, State::from([0.3, 0.21, 0.05, 4e-5, -0.4, -0.15, -0.02, -6e-5]));
        let (mut anchored, mut foreign) = (plain.clone(), plain.clone());
        let u = Voltages { az: 1.0, el: -2.0 };
        for k in 1..=20 {
            let t = k as f64 * 0.005;
            plain.advance(t, u, &Held(carrier)).unwrap();
            let own = anchored.anchor();
            anchored.advance_from(Some(&own), t, u, &Held(carrier)).unwrap();
            let elsewhere = Anchor::new(foreign.state()[PSI] + 1e-3, foreign.state()[THETA]);
            foreign.advance_from(Some(&elsewhere), t, u, &Held(carrier)).unwrap();
        }
        assert_eq!(plain, anchored);
        assert_eq!(plain, foreign);
    }

    /// The per-axis plant, the two-body plant, and either in contact with a stop.
    fn variants() -> [(PlantParams, Contact); 4] {
        let mut rigid = unbalanced();
        rigid.rigid.enabled = true;
        let stops = |mut p: PlantParams| {
            p.stops = EndStopParams { enabled: true, theta_min: -0.399, theta_max: -0.401, ..p.stops };
            p
        };
        [
            (unbalanced(), Contact::Free),
            (rigid, Contact::Free),
            (stops(rigid), Contact::Max),
            (stops(unbalanced()), Contact::Min),
        ]
    }

    #[test]
    fn jacobian_matches_central_differences() {
        for (params, contact) in variants() {
            jacobian_matches_central_differences_for(params, contact);
        }
    }

    fn jacobian_matches_central_differences_for(params: PlantParams, contact: Contact) {
        let motion = Linear {
            value: CarrierState { a_b: Vector3::new(1.0, -2.0, 11.0), w_b: Vector3::new(0.05, -0.03, 0.02) },
            rate: CarrierState { a_b: Vector3::new(3.0, 1.0, -40.0), w_b: Vector3::new(0.2, 0.1, -0.3) },
        };
        let ode = PlantOde::new(&params, Voltages { az: 1.0, el: -2.0 }, &motion).with_contact(contact);
        let x = State::from([0.3, 0.21, 0.05, 4e-5, -0.4, -0.15, -0.02, -6e-5]);
        let t = 0.7;
        let (_, jac, dfdt) = ode.linearize(t, &x);
        // The f that comes with the linearization is rhs itself, with either damping law.
        let mut vdd = params;
        vdd.el.friction.velocity_dependent_damping = true;
        for p in [&params, &vdd] {
            let o = PlantOde::new(p, ode.u, &motion).with_contact(contact);
            assert_eq!(o.linearize(t, &x).0, o.rhs(t, &x));
        }
        for k in 0..N_STATES {
            let h = if k == Z_AZ || k == Z_EL { 1e-10 } else { 1e-7 };
            let mut xp = x;
            let mut xm = x;
            xp[k] += h;
            xm[k] -= h;
            let col = (ode.rhs(t, &xp) - ode.rhs(t, &xm)) / (2.0 * h);
            for r in 0..N_STATES {
                let scale = col[r].abs().max(jac[(r, k)].abs()).max(1.0);
                assert!((col[r] - jac[(r, k)]).abs() < 1e-5 * scale, "J[{r},{k}]: fd {} vs {}", col[r], jac[(r, k)]);
            }
        }
        let h = 1e-6;
        let fd_t = (ode.rhs(t + h, &x) - ode.rhs(t - h, &x)) / (2.0 * h);
        for r in 0..N_STATES {
            assert!((fd_t[r] - dfdt[r]).abs() < 1e-5 * fd_t[r].abs().max(1.0), "df/dt[{r}]");
        }
    }

    #[test]
    fn input_jacobian_matches_central_differences() {
        for (params, contact) in variants() {
            input_jacobian_matches_central_differences_for(params, contact);
        }
    }

    fn input_jacobian_matches_central_differences_for(params: PlantParams, contact: Contact) {
        let carrier = CarrierState { a_b: Vector3::new(1.0, -2.0, 11.0), w_b: Vector3::new(0.05, -0.03, 0.02) };
        let u = Voltages { az: 1.0, el: -2.0 };
        let x = State::from([0.3, 0.21, 0.05, 4e-5, -0.4, -0.15, -0.02, -6e-5]);
        let f = |u: Voltages, c: CarrierState| {
            let m = Held(c);
            PlantOde::new(&params, u, &m).with_contact(contact).rhs(0.0, &x)
        };
        let m = Held(carrier);
        let jac = PlantOde::new(&params, u, &m).with_contact(contact).input_jacobian(0.0, &x);
        let check = |name: &str, fd: State, an: State| {
            for r in 0..N_STATES {
                let scale = fd[r].abs().max(an[r].abs()).max(1.0);
                assert!((fd[r] - an[r]).abs() < 1e-6 * scale, "{name} row {r}: fd {} vs {}", fd[r], an[r]);
            }
        };
        let h = 1e-6;
        for k in 0..2 {
            let (mut up, mut um) = (u, u);
            if k == 0 {
                up.az += h;
                um.az -= h;
            } else {
                up.el += h;
                um.el -= h;
            }
            check("du", (f(up, carrier) - f(um, carrier)) / (2.0 * h), jac.du.column(k).into());
        }
        for k in 0..3 {
            let (mut cp, mut cm) = (carrier, carrier);
            cp.a_b[k] += h;
            cm.a_b[k] -= h;
            check("da_b", (f(u, cp) - f(u, cm)) / (2.0 * h), jac.da_b.column(k).into());
            // w_B moves the joint rate, which the bristle dynamics see at ~omega_s: smaller steps.
            let hw = 1e-9;
            let (mut cp, mut cm) = (carrier, carrier);
            cp.w_b[k] += hw;
            cm.w_b[k] -= hw;
            check("dw_b", (f(u, cp) - f(u, cm)) / (2.0 * hw), jac.dw_b.column(k).into());
        }
        // The base's angular acceleration (the carrier's rate at t = 0, where its value is `carrier`).
        let with_rate = |dw: Vector3<f64>| {
            let m = Linear { value: carrier, rate: CarrierState { a_b: Vector3::zeros(), w_b: dw } };
            PlantOde::new(&params, u, &m).with_contact(contact).rhs(0.0, &x)
        };
        for k in 0..3 {
            let mut e = Vector3::zeros();
            e[k] = h;
            check("ddw_b", (with_rate(e) - with_rate(-e)) / (2.0 * h), jac.ddw_b.column(k).into());
        }
        // Consistent with df/dt of the Rosenbrock Jacobian.
        let motion = Linear {
            value: carrier,
            rate: CarrierState { a_b: Vector3::new(3.0, 1.0, -40.0), w_b: Vector3::new(0.2, 0.1, -0.3) },
        };
        let ode = PlantOde::new(&params, u, &motion).with_contact(contact);
        let (_, _, dfdt) = ode.linearize(0.0, &x);
        let via_inputs = jac.da_b * motion.rate.a_b + jac.dw_b * motion.rate.w_b;
        assert!((dfdt - via_inputs).abs().max() < 1e-9 * dfdt.abs().max().max(1.0));
    }

    #[test]
    fn ramped_voltages_are_integrated_as_ramps() {
        // Friction off: the current obeys L di/dt = u(t) - R i - k_e v; compare a ramp with the
        // same ramp as many small held steps.
        let mut params = PlantParams::default();
        params.el.friction.enabled = false;
        params.az.friction.enabled = false;
        let rest = Held(CarrierState::at_rest(9.81));
        let mut ramp = Plant::new(params, 0.0, &rest.0);
        ramp.set_rtol(1e-10);
        let mut fine = ramp.clone();
        let (u0, rate) = (Voltages { az: 1.0, el: -2.0 }, Voltages { az: 40.0, el: 100.0 });
        ramp.advance_with_voltage_rate(0.005, u0, rate, &rest).unwrap();
        let n = 2000;
        for k in 0..n {
            let tm = (k as f64 + 0.5) * 0.005 / n as f64;
            let u = Voltages { az: u0.az + rate.az * tm, el: u0.el + rate.el * tm };
            fine.advance((k + 1) as f64 * 0.005 / n as f64, u, &rest).unwrap();
        }
        let d = (ramp.state() - fine.state()).abs().max();
        assert!(d < 1e-6 * fine.state().abs().max(), "ramp vs fine held steps: {d:e}");
        // Zero rate is the held voltage exactly.
        let mut a = Plant::new(params, 0.0, &rest.0);
        let mut b = a.clone();
        a.advance(0.01, u0, &rest).unwrap();
        b.advance_with_voltage_rate(0.01, u0, Voltages::default(), &rest).unwrap();
        assert_eq!(a.state(), b.state());
    }

    #[test]
    fn output_jacobian_matches_central_differences() {
        let params = unbalanced();
        let carrier = CarrierState { a_b: Vector3::new(1.0, -2.0, 11.0), w_b: Vector3::new(0.05, -0.03, 0.02) };
        let mut plant = Plant::new(params, 0.0, &carrier);
        plant.state = State::from([0.3, 0.21, 0.05, 4e-5, -0.4, -0.15, -0.02, -6e-5]);
        let j = plant.output_jacobian(&carrier);
        let derived = |pl: &Plant, c: &CarrierState| {
            let o = pl.outputs(c);
            [o.psi_dot, o.theta_dot, o.t_bal_az, o.t_bal_el, o.t_fric_az, o.t_fric_el]
        };
        for col in 0..16 {
            let h = if col == Z_AZ || col == Z_EL { 1e-10 } else { 1e-7 };
            let eval = |d: f64| {
                let (mut pl, mut c) = (plant.clone(), carrier);
                match col {
                    0..=7 => pl.state[col] += d,
                    8 | 9 => return [0.0; N_DERIVED], // the voltages reach no output directly
                    10..=12 => c.a_b[col - 10] += d,
                    _ => c.w_b[col - 13] += d,
                }
                derived(&pl, &c)
            };
            let (p, m) = (eval(h), eval(-h));
            for r in 0..6 {
                let fd = (p[r] - m[r]) / (2.0 * h);
                let scale = fd.abs().max(j[(r, col)].abs()).max(1.0);
                assert!(
                    (fd - j[(r, col)]).abs() < 1e-6 * scale,
                    "d{:?}/dcol{col}: fd {fd} vs {}",
                    DerivedOutput::ALL[r],
                    j[(r, col)]
                );
            }
        }
    }

    #[test]
    fn starts_in_steady_sliding_at_the_initial_joint_rate() {
        let mut params = PlantParams::default();
        params.initial.omega_el = 0.2;
        let carrier = CarrierState { w_b: Vector3::new(0.0, 0.05, 0.0), ..CarrierState::at_rest(9.81) };
        let plant = Plant::new(params, 0.0, &carrier);
        let out = plant.outputs(&carrier);
        // v_el = 0.2 - 0.05: the friction torque is the steady curve eq 13 at that joint rate.
        assert!((out.theta_dot - 0.15).abs() < 1e-15);
        assert!((out.t_fric_el - params.el.friction.steady_state_torque(0.15)).abs() < 1e-15);
    }

    #[test]
    fn stall_current_balances_the_unbalance_torque() {
        // Friction off, a constant voltage A sin(theta) + B cos(theta) at rest holds the
        // elevation still: the erratum-corrected eqs 18-19.
        let mut params = PlantParams::default();
        params.el.friction.enabled = false;
        params.az.friction.enabled = false;
        params.initial.theta = 0.6;
        let (a, b) = params.elevation_unbalance_coefficients();
        let u = Voltages { az: 0.0, el: a * 0.6f64.sin() + b * 0.6f64.cos() };
        let rest = Held(CarrierState::at_rest(9.81));
        let mut plant = Plant::new(params, 0.0, &rest.0);
        // Start with the stall current so there is no electrical transient.
        plant.state[I_EL] = u.el / params.el.r;
        plant.advance(1.0, u, &rest).unwrap();
        assert!(plant.state[OMEGA_EL].abs() < 1e-12, "drifted at {}", plant.state[OMEGA_EL]);
        assert!((plant.state[THETA] - 0.6).abs() < 1e-12);
    }
}
