//! Physics checks against the paper's equations (4-12) and analytic results.

use gimbal_model::carrier::{CarrierState, Held};
use gimbal_model::closed_loop::{ClosedLoop, References};
use gimbal_model::controller::{ControllerParams, FeedforwardMode};
use gimbal_model::identification::fit_unbalance;
use gimbal_model::integrator::{DenseLu, OdeSystem, Rosenbrock, Tolerance};
use gimbal_model::params::{LuGreParams, PlantParams};
use gimbal_model::plant::PlantOde;
use gimbal_model::state::{index::*, Voltages, N_STATES};
use nalgebra::{SMatrix, SVector, Vector1};

/// The bristle state alone at a prescribed constant joint rate: dz/dt = v - |v| z / g(v).
struct Bristle {
    p: LuGreParams,
    v: f64,
}
impl OdeSystem<1> for Bristle {
    type Factor = DenseLu<1>;
    fn rhs(&self, _t: f64, z: &Vector1<f64>) -> Vector1<f64> {
        Vector1::new(self.p.evaluate(self.v, z[0]).z_dot)
    }
    fn linearize(&self, t: f64, z: &Vector1<f64>) -> (Vector1<f64>, SMatrix<f64, 1, 1>, Vector1<f64>) {
        let dz_dot_dz = self.p.evaluate(self.v, z[0]).dz_dot_dz;
        (self.rhs(t, z), SMatrix::<f64, 1, 1>::new(dz_dot_dz), Vector1::zeros())
    }
}

#[test]
fn friction_converges_to_eq_13_at_constant_rate() {
    let p = LuGreParams::default();
    let tol = Tolerance { rtol: 1e-10, atol: Vector1::new(1e-14) };
    for mag in [0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0] {
        for v in [mag, -mag] {
            // From the bristles at rest, over 20 relaxation times g/|v|.
            let mut z = Vector1::new(0.0);
            let t_end = 20.0 * p.g(v) / v.abs();
            Rosenbrock::default().integrate(&Bristle { p, v }, 0.0, t_end, &mut z, &tol, false).unwrap();
            let tf = p.evaluate(v, z[0]).torque;
            let eq13 = p.steady_state_torque(v);
            assert!(((tf - eq13) / eq13).abs() < 1e-3, "v = {v}: T_f = {tf}, eq 13 = {eq13}");
        }
    }
}

fn rest() -> Held {
    Held(CarrierState::at_rest(9.81))
}

#[test]
fn identification_under_the_pi_loop_recovers_a_b_c() {
    // Carrier at rest, elevation turned at 0.2 rad/s for two turns by the default PI loop.
    let v = 0.2;
    let mut plant = PlantParams::default();
    plant.initial.omega_el = v;
    let ctrl = ControllerParams { ff_mode: FeedforwardMode::Off, ..Default::default() };
    let refs = References { omega_az: 0.0, omega_el: v, ..Default::default() };
    let mut cl = ClosedLoop::new(plant, ctrl, 0.0, &refs, &rest().0);
    let (mut theta, mut u) = (Vec::new(), Vec::new());
    let turns = 2.0 * std::f64::consts::TAU / v;
    let n = (turns / ctrl.t_sample) as usize;
    for k in 1..=n {
        // Read (theta, u) at each sample: advance to just after t_k.
        cl.advance(k as f64 * ctrl.t_sample, &refs, &rest()).unwrap();
        if k as f64 * ctrl.t_sample > 2.0 {
            theta.push(cl.plant().outputs(&rest().0).theta);
            u.push(cl.command().u_el);
        }
    }
    let fit = fit_unbalance(&theta, &u).unwrap();
    let (a, b) = plant.elevation_unbalance_coefficients();
    let c = plant.el.r / plant.el.k_t * plant.el.friction.steady_state_torque(v) + plant.el.k_e * v;
    println!(
        "A = {:.4} (true {a:.4}), B = {:.4} (true {b:.4}), C = {:.4} (true {c:.4}) V, residual {:.2e} V",
        fit.a, fit.b, fit.c, fit.residual_rms
    );
    assert!((fit.a / a - 1.0).abs() < 0.01);
    assert!((fit.b / b - 1.0).abs() < 0.01);
    assert!((fit.c / c - 1.0).abs() < 0.01);
}

#[test]
fn reduced_feedforward_at_rest_gives_the_stall_voltage() {
    let plant0 = PlantParams::default();
    let (a, b) = plant0.elevation_unbalance_coefficients();
    let ctrl = ControllerParams { ff_mode: FeedforwardMode::Reduced, ..Default::default() };
    for theta in [-1.0, 0.0, 0.5, 1.3] {
        let mut plant = plant0;
        plant.initial.theta = theta;
        let refs = References::default();
        let mut cl = ClosedLoop::new(plant, ctrl, 0.0, &refs, &rest().0);
        cl.advance(3.0, &refs, &rest()).unwrap();
        let expected = a * theta.sin() + b * theta.cos();
        let cmd = cl.command();
        let th = cl.plant().outputs(&rest().0).theta;
        println!(
            "theta {theta}: u = {:.5} V, u_ff = {:.5} V, A sin + B cos = {expected:.5} V, drift {:.1e} rad",
            cmd.u_el,
            cmd.u_ff_el,
            th - theta
        );
        assert!((cmd.u_ff_el - (a * th.sin() + b * th.cos())).abs() < 1e-12);
        assert!((cmd.u_el - expected).abs() < 1e-3 * a.hypot(b), "u = {} vs {expected}", cmd.u_el);
    }
}

/// The plant augmented with the electrical input energy and the copper losses.
struct WithEnergy<'a> {
    plant: PlantOde<'a, Held>,
}
impl OdeSystem<10> for WithEnergy<'_> {
    type Factor = DenseLu<10>;
    fn rhs(&self, t: f64, y: &SVector<f64, 10>) -> SVector<f64, 10> {
        let x: SVector<f64, N_STATES> = y.fixed_rows::<N_STATES>(0).into();
        let f = self.plant.rhs(t, &x);
        let (u, r) = (self.plant.u, self.plant.params.el.r);
        let r_az = self.plant.params.az.r;
        let mut out = SVector::<f64, 10>::zeros();
        out.fixed_rows_mut::<N_STATES>(0).copy_from(&f);
        out[8] = u.az * x[I_AZ] + u.el * x[I_EL];
        out[9] = r_az * x[I_AZ].powi(2) + r * x[I_EL].powi(2);
        out
    }
    fn linearize(&self, t: f64, y: &SVector<f64, 10>) -> (SVector<f64, 10>, SMatrix<f64, 10, 10>, SVector<f64, 10>) {
        let x: SVector<f64, N_STATES> = y.fixed_rows::<N_STATES>(0).into();
        let (_, j, dfdt) = self.plant.linearize(t, &x);
        let mut jac = SMatrix::<f64, 10, 10>::zeros();
        jac.fixed_view_mut::<N_STATES, N_STATES>(0, 0).copy_from(&j);
        jac[(8, I_AZ)] = self.plant.u.az;
        jac[(8, I_EL)] = self.plant.u.el;
        jac[(9, I_AZ)] = 2.0 * self.plant.params.az.r * x[I_AZ];
        jac[(9, I_EL)] = 2.0 * self.plant.params.el.r * x[I_EL];
        let mut d = SVector::<f64, 10>::zeros();
        d.fixed_rows_mut::<N_STATES>(0).copy_from(&dfdt);
        (self.rhs(t, y), jac, d)
    }
}

#[test]
fn electrical_energy_balances_copper_losses_kinetic_and_magnetic_energy() {
    let mut p = PlantParams::default();
    for axis in [&mut p.az, &mut p.el] {
        axis.friction.enabled = false;
        axis.k_e = axis.k_t;
    }
    p.unbalance.m_e = 0.0;
    p.unbalance.m_a = 0.0;
    let carrier = rest();
    let mut y = SVector::<f64, 10>::zeros();
    let mut solver = Rosenbrock::default();
    let tol = Tolerance { rtol: 1e-10, atol: SVector::<f64, 10>::repeat(1e-12) };
    let energy = |y: &SVector<f64, 10>| {
        0.5 * (p.az.j * y[OMEGA_AZ].powi(2) + p.el.j * y[OMEGA_EL].powi(2))
            + 0.5 * (p.az.l * y[I_AZ].powi(2) + p.el.l * y[I_EL].powi(2))
    };
    // Voltages switching every 5 ms, as a sampled controller would.
    for k in 0..400 {
        let t = k as f64 * 0.005;
        let u = Voltages { az: 10.0 * (7.0 * t).sin(), el: 8.0 * (3.0 * t).cos() - 2.0 };
        let sys = WithEnergy { plant: PlantOde::new(&p, u, &carrier) };
        solver.integrate(&sys, t, t + 0.005, &mut y, &tol, true).unwrap();
    }
    let (input, copper) = (y[8], y[9]);
    let stored = energy(&y);
    println!("input {input:.9} J = copper {copper:.9} J + stored {stored:.9} J");
    assert!(input > 1.0 && stored > 0.01);
    assert!(((copper + stored) / input - 1.0).abs() < 1e-6);
}
