//! Plant and sampled controller composed: the controller samples exactly at t_k whatever
//! the caller's step, with the voltage held in between (interface contract).

use crate::carrier::{CarrierMotion, CarrierState};
use crate::clock::SampleClock;
use crate::controller::{Command, Controller, ControllerParams, Measurements};
use crate::integrator::SolverError;
use crate::params::PlantParams;
use crate::plant::{Plant, PlantOutputs, Voltages};
use serde::{Deserialize, Serialize};

/// Rate references [rad/s].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct References {
    pub omega_az: f64,
    pub omega_el: f64,
}

/// The stabilized gimbal: plant, controller, sample clock and the held voltage.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ClosedLoop {
    plant: Plant,
    controller: Controller,
    clock: SampleClock,
    command: Command,
}

/// The controller's measurements taken from the plant outputs and the accelerometer.
pub fn measure(out: &PlantOutputs, carrier: &CarrierState, refs: &References) -> Measurements {
    Measurements {
        omega_az: out.omega_az,
        omega_el: out.omega_el,
        psi: out.psi,
        theta: out.theta,
        a_b: carrier.a_b,
        omega_az_ref: refs.omega_az,
        omega_el_ref: refs.omega_el,
    }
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
        let mut s = Self {
            plant: Plant::new(plant, t0, carrier),
            controller: Controller::new(controller),
            clock: SampleClock::new(t0, controller.t_sample),
            command: Command::default(),
        };
        s.sample(refs, carrier);
        s
    }

    fn sample(&mut self, refs: &References, carrier: &CarrierState) {
        let m = measure(&self.plant.outputs(carrier), carrier, refs);
        self.command = self.controller.sample(&m);
        self.clock.next += 1;
    }

    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// Mutable access, e.g. to set the integrator tolerance.
    pub fn plant_mut(&mut self) -> &mut Plant {
        &mut self.plant
    }

    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// Mutable access to the controller, for tunable parameters between steps.
    pub fn controller_mut(&mut self) -> &mut Controller {
        &mut self.controller
    }

    /// The last sample's outputs (voltages the motors receive now).
    pub fn command(&self) -> &Command {
        &self.command
    }

    pub fn time(&self) -> f64 {
        self.plant.time()
    }

    /// Advances to `t1` [s], executing every sample in [t, t1) with references `refs` held
    /// and the carrier following `motion` (the plant sees it continuously, the controller at
    /// its samples). On error the loop stays at the time the integrator reached.
    pub fn advance<M: CarrierMotion>(
        &mut self,
        t1: f64,
        refs: &References,
        motion: &M,
    ) -> Result<(), (f64, SolverError)> {
        while self.clock.next_is_before(t1) {
            let tk = self.clock.next_time();
            self.plant.advance(tk, self.voltages(), motion)?;
            self.sample(refs, &motion.at(tk).0);
        }
        self.plant.advance(t1, self.voltages(), motion)
    }

    fn voltages(&self) -> Voltages {
        Voltages { az: self.command.u_az, el: self.command.u_el }
    }
}
