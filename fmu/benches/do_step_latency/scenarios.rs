//! The closed loop's scenarios of the doStep latency bench, each driven through the FMU's
//! exported C functions in FMI 2.0 or FMI 3.0 ([`Instance`]), and the same scenario on the
//! model crate ([`Mirror`]), which shows the integrator work of every doStep that the FMI
//! functions do not report. Shared by the bench (`main.rs`) and by
//! `fmu/tests/bench_scenarios.rs`, which checks that each scenario is what its name claims and
//! that the mirror steps bit for bit as the FMU does.
// Each includer uses a part: the bench the timing, the test the checks.
#![allow(dead_code)]

use std::f64::consts::PI;
use std::ffi::CString;
use std::ptr::null;
use std::time::Instant;

use gimbal_fmu::variants::VARIANTS;
use gimbal_model::carrier::{CarrierState, Held};
use gimbal_model::closed_loop::{ClosedLoop, References};
use gimbal_model::controller::{ControllerParams, FeedforwardMode};
use gimbal_model::integrator::Stats;
use gimbal_model::params::PlantParams;
use gimbal_model::plant::DEFAULT_RTOL;
use gimbal_model::pointing::{Aim, PointingMode};

/// The communication step, the controller's period (the paper's 200 Hz).
pub const H: f64 = 5e-3;
/// Gravity, the FMU's default `g`.
pub const G: f64 = 9.81;

/// What the master sets before each doStep.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inputs {
    pub omega_az_ref: f64,
    pub omega_el_ref: f64,
    pub a_b: [f64; 3],
}

/// Where a flight puts the gimbal centre and the target (pointing_mode 2), in N.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Flight {
    pub nav_pos: [f64; 3],
    pub nav_vel: [f64; 3],
    pub target: [f64; 3],
}

/// The flight at communication point t.
pub type FlightPath = fn(f64) -> Flight;

/// A closed-loop run: parameters set before initialization, inputs at each step's start.
pub struct Scenario {
    pub name: &'static str,
    pub what: &'static str,
    /// Real parameters by FMI name (see [`Mirror::new`] for the names it knows).
    pub reals: &'static [(&'static str, f64)],
    /// Boolean parameters besides ff_adapt: `rigid_body`, `el_stops`.
    pub flags: &'static [&'static str],
    pub ff_mode: i32,
    pub ff_adapt: bool,
    /// The pointing mode (0: the rate references).
    pub pointing_mode: i32,
    /// The inputs at communication point t.
    pub inputs: fn(f64) -> Inputs,
    /// The navigation and the target at t (pointing_mode 2), if the scenario flies.
    pub flight: Option<FlightPath>,
}

/// The paper's vertical chirp (Sec. IV): 8 m/s2, 0.1 to 10 Hz over 10 s, repeated every 10 s
/// (its phase ends on a whole number of cycles, so the repetition is continuous).
pub fn chirp(t: f64) -> f64 {
    let t = t % 10.0;
    8.0 * (2.0 * PI * (0.1 * t + (10.0 - 0.1) * t * t / 20.0)).sin()
}

/// The paper's inputs: elevation turning at 0.2 rad/s, the carrier vibrating vertically.
fn paper(t: f64) -> Inputs {
    Inputs {
        omega_az_ref: 0.0,
        omega_el_ref: 0.2,
        a_b: [0.0, 0.0, G + chirp(t)],
    }
}

/// Start of each shock: one per second, on a communication point.
pub const SHOCK_PERIOD: f64 = 1.0;
/// Duration of the half-sine shock pulse: two communication steps, so the master's sample at
/// its middle is its 50 g peak.
pub const SHOCK_DURATION: f64 = 2.0 * H;
/// The shock's peak above gravity [m/s2].
pub const SHOCK_PEAK: f64 = 50.0 * G;

/// A 50 g half-sine vertical shock once a second while the elevation turns (no vibration).
fn shock(t: f64) -> Inputs {
    let tau = t % SHOCK_PERIOD;
    let pulse = if tau < SHOCK_DURATION {
        SHOCK_PEAK * (PI * tau / SHOCK_DURATION).sin()
    } else {
        0.0
    };
    Inputs {
        omega_az_ref: 0.0,
        omega_el_ref: 0.2,
        a_b: [0.0, 0.0, G + pulse],
    }
}

/// Amplitude [rad/s] of the stick-slip scenario's rate reference: a fifth of the Stribeck
/// velocity, so the drives cross zero rate where LuGre friction sticks.
pub const CREEP_AMPLITUDE: f64 = 0.01;

/// Both axes' rates swinging through zero at 0.5 Hz, the carrier at rest.
fn stick_slip(t: f64) -> Inputs {
    let r = CREEP_AMPLITUDE * (PI * t).sin();
    Inputs {
        omega_az_ref: r,
        omega_el_ref: r,
        a_b: [0.0, 0.0, G],
    }
}

/// Rate reference of the saturation scenario [rad/s]: K_p times it is far beyond u_max.
pub const SLEW_RATE: f64 = 3.0;

/// Both axes ordered to slew at +-3 rad/s, reversing every 0.25 s, under the chirp.
fn saturation(t: f64) -> Inputs {
    let r = if ((t / 0.25) as u64).is_multiple_of(2) {
        SLEW_RATE
    } else {
        -SLEW_RATE
    };
    Inputs {
        omega_az_ref: r,
        omega_el_ref: r,
        a_b: [0.0, 0.0, G + chirp(t)],
    }
}

/// The paper's gains and initial rate.
const PAPER: [(&str, f64); 3] = [("el_K_p", 130.0), ("el_K_i", 1600.0), ("omega_el_0", 0.2)];

/// The paper's run with the sensor presets (MEMS accelerometer with its 400 Hz bandwidth,
/// fibre-optic gyro, 19-bit encoders; as `fmu/tests/sensors.rs` sets them).
const NOISY: [(&str, f64); 8] = [
    PAPER[0],
    PAPER[1],
    PAPER[2],
    ("sensor_seed", 11.0),
    ("gyro_noise_psd", 8.46e-12),
    ("acc_noise_psd", 9.62e-7),
    ("acc_bandwidth", 400.0),
    ("encoder_bits", 19.0),
];

/// The paper's run with the estimator starting from no feedforward at all.
const ADAPTING: [(&str, f64); 5] = [
    PAPER[0],
    PAPER[1],
    PAPER[2],
    ("ff_el_A", 0.0),
    ("ff_el_B", 0.0),
];

/// The elevation ordered at +-1.5 rad/s, reversing every 2 s, into both end stops of the
/// default travel [-2, 0.6] rad (2.6 rad: 1.7 s at that rate), pressing into each.
fn slew_into_stops(t: f64) -> Inputs {
    let r = if ((t / 2.0) as u64).is_multiple_of(2) {
        1.5
    } else {
        -1.5
    };
    Inputs {
        omega_az_ref: 0.0,
        omega_el_ref: r,
        a_b: [0.0, 0.0, G + chirp(t)],
    }
}

/// The flyover's repetition [s]: 40 m/s from 600 m before the target to 600 m past it.
pub const FLYOVER_PERIOD: f64 = 30.0;

/// 300 m up at 40 m/s, passing 1 m beside the target: through the keyhole, where the line of
/// sight turns the azimuth by pi in about a second; the pass repeats every 30 s.
fn flyover(t: f64) -> Flight {
    let s = t % FLYOVER_PERIOD;
    Flight {
        nav_pos: [40.0 * s - 600.0, 1.0, -300.0],
        nav_vel: [40.0, 0.0, 0.0],
        target: [0.0; 3],
    }
}

/// The paper's elevation with the travel widened to its bound, 1000 rad: the 0.2 rad/s turn of
/// a million steps (5000 s) ends just short of it.
const FREE_STOPS: [(&str, f64); 4] = [PAPER[0], PAPER[1], PAPER[2], ("theta_max", 1.0e3)];

/// The paper's run (Sec. IV): what every other scenario changes.
const PAPER_RUN: Scenario = Scenario {
    name: "paper",
    what: "Sec. IV: elevation at 0.2 rad/s, vertical chirp, ff_mode 1",
    reals: &PAPER,
    flags: &[],
    ff_mode: 1,
    ff_adapt: false,
    pointing_mode: 0,
    inputs: paper,
    flight: None,
};

pub const SCENARIOS: &[Scenario] = &[
    PAPER_RUN,
    Scenario {
        name: "stick-slip",
        what: "both rates 0.01 sin(pi t) rad/s through zero, carrier at rest",
        reals: &[],
        ff_mode: 0,
        inputs: stick_slip,
        ..PAPER_RUN
    },
    Scenario {
        name: "saturation",
        what: "both axes ordered +-3 rad/s every 0.25 s, chirp: u at +-u_max",
        inputs: saturation,
        ..PAPER_RUN
    },
    Scenario {
        name: "shock",
        what: "paper turn, a 50 g vertical half-sine (10 ms) every second",
        inputs: shock,
        ..PAPER_RUN
    },
    Scenario {
        name: "sensors",
        what: "paper run with the sensor presets (noise, 400 Hz accelerometer)",
        reals: &NOISY,
        ..PAPER_RUN
    },
    Scenario {
        name: "adaptation",
        what: "paper run, ff_adapt on from ff_el_A = ff_el_B = 0",
        reals: &ADAPTING,
        ff_adapt: true,
        ..PAPER_RUN
    },
    Scenario {
        name: "rigid-body",
        what: "paper run, the two-body plant (rigid_body)",
        flags: &["rigid_body"],
        ..PAPER_RUN
    },
    Scenario {
        name: "sensors-rb",
        what: "paper run, the sensor presets and the two-body plant: the Monte Carlo's runs",
        reals: &NOISY,
        flags: &["rigid_body"],
        ..PAPER_RUN
    },
    Scenario {
        name: "stops-free",
        what: "paper run, el_stops on, the travel never reached",
        reals: &FREE_STOPS,
        flags: &["el_stops"],
        ..PAPER_RUN
    },
    Scenario {
        name: "stops-slew",
        what: "el_stops on, the elevation slewed +-1.5 rad/s into both stops, chirp",
        flags: &["el_stops"],
        inputs: slew_into_stops,
        ..PAPER_RUN
    },
    KEYHOLE,
];

/// The flyover through the keyhole.
const KEYHOLE: Scenario = Scenario {
    name: "keyhole",
    what: "pointing_mode 2, flying 1 m beside the target at 300 m: the keyhole, chirp",
    pointing_mode: 2,
    flight: Some(flyover),
    ..PAPER_RUN
};

/// 300 m up at 40 m/s, passing 300 m beside the target: the line of sight's bearing turns by
/// 2.2 rad over the pass, at most 0.13 rad/s (abeam); the pass repeats every 30 s.
fn pass_by(t: f64) -> Flight {
    let over = flyover(t);
    Flight {
        nav_pos: [over.nav_pos[0], 300.0, -300.0],
        ..over
    }
}

/// The pointing loop in each mode on the paper's chirp, for `fmu/benches/pointing_cost.rs`:
/// each run against its replay in mode 0 ([`replay`]).
pub const POINTING_RUNS: &[Scenario] = &[
    Scenario {
        name: "body",
        what: "pointing_mode 1: the joint angles commanded to (0, 0), chirp",
        pointing_mode: 1,
        ..PAPER_RUN
    },
    Scenario {
        name: "tracking",
        what: "pointing_mode 2, passing 300 m beside the target at 300 m, chirp",
        pointing_mode: 2,
        flight: Some(pass_by),
        ..PAPER_RUN
    },
    KEYHOLE,
    Scenario {
        name: "hold",
        what: "pointing_mode 3 on the pass beside the target, chirp",
        pointing_mode: 3,
        flight: Some(pass_by),
        ..PAPER_RUN
    },
];

/// The rate references (az, el) [rad/s] that the pointing loop of `scenario` computes at the
/// start of each of `steps` communication steps (the sample at t_0 in initialization), as
/// the mirror computes them.
pub fn pointed_references(scenario: &Scenario, steps: usize) -> Vec<[f64; 2]> {
    let mut m = Mirror::new(scenario);
    (0..steps as u64)
        .map(|k| {
            m.step(k);
            m.cl.controller().rate_references()
        })
        .collect()
}

/// `scenario` in pointing_mode 0, its flight's inputs still set: given the references of
/// [`pointed_references`] as its rate inputs ([`with_references`]), it applies the same voltages
/// to the same plant as `scenario`, so that only the pointing loop's own work differs.
pub fn replay(scenario: &Scenario) -> Scenario {
    Scenario {
        pointing_mode: 0,
        ..*scenario
    }
}

/// The inputs `u` with the rate references `r` (az, el) [rad/s].
pub fn with_references(u: Inputs, r: [f64; 2]) -> Inputs {
    Inputs {
        omega_az_ref: r[0],
        omega_el_ref: r[1],
        ..u
    }
}

/// The FMI standard an [`Instance`] is driven through.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Standard {
    Fmi2,
    Fmi3,
}

// The FMI functions, declared once for the tests and the benches.
#[path = "../../tests/common/ffi.rs"]
mod ffi;
use ffi::*;

/// The value reference of the closed loop's variable `name`.
pub fn vr(name: &str) -> u32 {
    let entry = VARIANTS
        .iter()
        .find(|e| e.model_identifier == "GimbalClosedLoop")
        .expect("exported");
    (entry.variables)()
        .into_iter()
        .find(|v| v.name == name)
        .unwrap_or_else(|| panic!("GimbalClosedLoop has no variable {name}"))
        .value_reference
}

/// The inputs' value references, in the order [`Instance::set_inputs`] sets them.
fn input_vrs() -> [u32; 5] {
    ["omega_az_ref", "omega_el_ref", "a_B_x", "a_B_y", "a_B_z"].map(vr)
}

/// A flight's value references, in the order of [`Flight`]'s fields.
fn flight_vrs() -> [u32; 9] {
    [
        "nav_pos_n",
        "nav_pos_e",
        "nav_pos_d",
        "nav_vel_n",
        "nav_vel_e",
        "nav_vel_d",
        "target_n",
        "target_e",
        "target_d",
    ]
    .map(vr)
}

/// A GimbalClosedLoop Co-Simulation instance in one standard, in Step Mode after
/// [`Instance::start`]. Every call's status is checked: the bench measures successful steps.
pub struct Instance {
    c: Comp,
    standard: Standard,
    inputs: [u32; 5],
    flight: Option<(FlightPath, [u32; 9])>,
}

impl Instance {
    /// Instantiated with `scenario`'s parameters, initialized with its inputs at t = 0.
    pub fn start(standard: Standard, scenario: &Scenario) -> Self {
        Self::start_with(standard, scenario, &(scenario.inputs)(0.0))
    }

    /// As [`Instance::start`], with the inputs `first` at t_0 (the sample in initialization).
    pub fn start_with(standard: Standard, scenario: &Scenario, first: &Inputs) -> Self {
        let entry = VARIANTS
            .iter()
            .find(|e| e.model_identifier == "GimbalClosedLoop")
            .expect("exported");
        let name = c"bench".as_ptr();
        let c = unsafe {
            match standard {
                Standard::Fmi2 => {
                    let guid = CString::new((entry.guid)()).unwrap();
                    fmi2Instantiate(name, 1, guid.as_ptr(), null(), null(), 0, 0)
                }
                Standard::Fmi3 => {
                    let token = CString::new((entry.instantiation_token)()).unwrap();
                    let n = std::ptr::null_mut();
                    fmi3InstantiateCoSimulation(
                        name,
                        token.as_ptr(),
                        null(),
                        0,
                        0,
                        0,
                        0,
                        null(),
                        0,
                        n,
                        None,
                        None,
                    )
                }
            }
        };
        assert!(!c.is_null(), "{standard:?}: instantiation failed");
        let f = Self {
            c,
            standard,
            inputs: input_vrs(),
            flight: scenario.flight.map(|fl| (fl, flight_vrs())),
        };
        for &(name, x) in scenario.reals {
            f.set_reals(&[vr(name)], &[x]);
        }
        let (mode, adapt) = (vr("ff_mode"), vr("ff_adapt"));
        let flags: Vec<u32> = scenario.flags.iter().map(|n| vr(n)).collect();
        let (integers, int_values) = (
            [mode, vr("pointing_mode")],
            [scenario.ff_mode, scenario.pointing_mode],
        );
        unsafe {
            match standard {
                Standard::Fmi2 => {
                    check(
                        fmi2SetInteger(c, integers.as_ptr(), 2, int_values.as_ptr()),
                        "fmi2SetInteger",
                    );
                    for vr in &flags {
                        check(fmi2SetBoolean(c, vr, 1, &1), "fmi2SetBoolean");
                    }
                    check(
                        fmi2SetBoolean(c, &adapt, 1, &i32::from(scenario.ff_adapt)),
                        "fmi2SetBoolean",
                    );
                    check(
                        fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0),
                        "fmi2SetupExperiment",
                    );
                    check(
                        fmi2EnterInitializationMode(c),
                        "fmi2EnterInitializationMode",
                    );
                }
                Standard::Fmi3 => {
                    check(
                        fmi3SetInt32(c, integers.as_ptr(), 2, int_values.as_ptr(), 2),
                        "fmi3SetInt32",
                    );
                    for vr in &flags {
                        check(fmi3SetBoolean(c, vr, 1, &1, 1), "fmi3SetBoolean");
                    }
                    check(
                        fmi3SetBoolean(c, &adapt, 1, &u8::from(scenario.ff_adapt), 1),
                        "fmi3SetBoolean",
                    );
                    check(
                        fmi3EnterInitializationMode(c, 0, 0.0, 0.0, 0, 0.0),
                        "fmi3EnterInitializationMode",
                    );
                }
            }
        }
        f.set_inputs(0.0, first);
        unsafe {
            match standard {
                Standard::Fmi2 => {
                    check(fmi2ExitInitializationMode(c), "fmi2ExitInitializationMode")
                }
                Standard::Fmi3 => {
                    check(fmi3ExitInitializationMode(c), "fmi3ExitInitializationMode")
                }
            }
        }
        f
    }

    pub fn set_reals(&self, vrs: &[u32], x: &[f64]) {
        let n = vrs.len();
        unsafe {
            match self.standard {
                Standard::Fmi2 => check(
                    fmi2SetReal(self.c, vrs.as_ptr(), n, x.as_ptr()),
                    "fmi2SetReal",
                ),
                Standard::Fmi3 => check(
                    fmi3SetFloat64(self.c, vrs.as_ptr(), n, x.as_ptr(), n),
                    "fmi3SetFloat64",
                ),
            }
        }
    }

    pub fn get_reals(&self, vrs: &[u32], x: &mut [f64]) {
        let n = vrs.len();
        unsafe {
            match self.standard {
                Standard::Fmi2 => check(
                    fmi2GetReal(self.c, vrs.as_ptr(), n, x.as_mut_ptr()),
                    "fmi2GetReal",
                ),
                Standard::Fmi3 => check(
                    fmi3GetFloat64(self.c, vrs.as_ptr(), n, x.as_mut_ptr(), n),
                    "fmi3GetFloat64",
                ),
            }
        }
    }

    /// The inputs at communication point `t`: `u`, and the flight's if the scenario flies.
    pub fn set_inputs(&self, t: f64, u: &Inputs) {
        let [x, y, z] = u.a_b;
        self.set_reals(&self.inputs, &[u.omega_az_ref, u.omega_el_ref, x, y, z]);
        if let Some((flight, vrs)) = &self.flight {
            let fl = flight(t);
            let [p, v, g] = [fl.nav_pos, fl.nav_vel, fl.target];
            let values = [p[0], p[1], p[2], v[0], v[1], v[2], g[0], g[1], g[2]];
            self.set_reals(vrs, &values);
        }
    }

    /// One communication step from `t`; its status checked outside the caller's timing.
    /// `steps` communication steps from t = 0, the inputs `inputs(k)` set before step k: the
    /// wall time [ns] of each doStep call alone (the sets and the status check outside it).
    pub fn timed_steps(&self, steps: usize, inputs: impl Fn(usize) -> Inputs) -> Vec<u64> {
        (0..steps)
            .map(|k| {
                let t = k as f64 * H;
                self.set_inputs(t, &inputs(k));
                let start = Instant::now();
                let status = self.do_step(t);
                let ns = start.elapsed().as_nanos() as u64;
                check(status, "doStep");
                ns
            })
            .collect()
    }

    pub fn do_step(&self, t: f64) -> i32 {
        unsafe {
            match self.standard {
                Standard::Fmi2 => fmi2DoStep(self.c, t, H, 1),
                Standard::Fmi3 => {
                    let (mut event, mut terminate, mut early, mut last) = (0, 0, 0, 0.0);
                    fmi3DoStep(
                        self.c,
                        t,
                        H,
                        1,
                        &mut event,
                        &mut terminate,
                        &mut early,
                        &mut last,
                    )
                }
            }
        }
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        unsafe {
            match self.standard {
                Standard::Fmi2 => fmi2FreeInstance(self.c),
                Standard::Fmi3 => fmi3FreeInstance(self.c),
            }
        }
    }
}

/// Panics with the function's name unless `status` is OK (0 in both standards).
pub fn check(status: i32, function: &str) {
    assert_eq!(status, 0, "{function} returned status {status}");
}

/// The scenario on the model crate, stepped as the FMU's doStep steps (`ClosedLoop::advance`
/// over each communication step with the carrier held), to read the work of each step.
pub struct Mirror {
    pub cl: ClosedLoop,
    inputs: fn(f64) -> Inputs,
    pointing_mode: PointingMode,
    flight: Option<FlightPath>,
}

/// The work of one doStep.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Work {
    /// ROS4 steps tried (accepted plus rejected): each one f-and-Jacobian evaluation, one
    /// stage-matrix factorization, two more f evaluations and four stage solves.
    pub attempts: u32,
    pub rejected: u32,
    /// Controller samples executed.
    pub samples: u32,
}

/// The references at `t`: the rate inputs `u`, the pointing mode and the flight's aim.
fn references(
    t: f64,
    u: &Inputs,
    mode: PointingMode,
    flight: Option<fn(f64) -> Flight>,
) -> References {
    let mut aim = Aim {
        mode,
        ..Default::default()
    };
    if let Some(f) = flight {
        let fl = f(t);
        aim.nav.position = fl.nav_pos.into();
        aim.nav.velocity = fl.nav_vel.into();
        aim.target.position = fl.target.into();
    }
    References {
        omega_az: u.omega_az_ref,
        omega_el: u.omega_el_ref,
        aim,
    }
}

/// The carrier the inputs describe: accelerating, not rotating.
fn carrier(u: &Inputs) -> CarrierState {
    let mut c = CarrierState::at_rest(G);
    (c.a_b.x, c.a_b.y, c.a_b.z) = (u.a_b[0], u.a_b[1], u.a_b[2]);
    c
}

impl Mirror {
    /// The scenario's parameters as the FMU's rows set them (the names the scenarios use).
    pub fn new(scenario: &Scenario) -> Self {
        let mut plant = PlantParams::default();
        let mut c = ControllerParams::default();
        for &(name, x) in scenario.reals {
            match name {
                "el_K_p" => c.el.k_p = x,
                "el_K_i" => c.el.k_i = x,
                "omega_el_0" => plant.initial.omega_el = x,
                "ff_el_A" => c.ff_el_a = x,
                "ff_el_B" => c.ff_el_b = x,
                "sensor_seed" => c.sensors.seed = x.round() as u64,
                "gyro_noise_psd" => c.sensors.gyro_noise_psd = x,
                "acc_noise_psd" => c.sensors.acc_noise_psd = x,
                "acc_bandwidth" => c.sensors.acc_bandwidth = x,
                "encoder_bits" => c.sensors.encoder_bits = x as u32,
                "theta_max" => {
                    plant.stops.theta_max = x;
                    c.pointing.theta_max = x;
                }
                other => panic!("the mirror does not know the parameter {other}"),
            }
        }
        for &flag in scenario.flags {
            match flag {
                "rigid_body" => plant.rigid.enabled = true,
                "el_stops" => plant.stops.enabled = true,
                other => panic!("the mirror does not know the flag {other}"),
            }
        }
        let pointing_mode = PointingMode::ALL[scenario.pointing_mode as usize];
        c.ff_mode = FeedforwardMode::from_code(scenario.ff_mode).expect("a mode 0-3");
        c.adapt.enabled = scenario.ff_adapt;
        let u = (scenario.inputs)(0.0);
        let refs = references(0.0, &u, pointing_mode, scenario.flight);
        let mut cl = ClosedLoop::new(plant, c, 0.0, &refs, &carrier(&u));
        cl.plant_mut().set_rtol(DEFAULT_RTOL);
        Self {
            cl,
            inputs: scenario.inputs,
            pointing_mode,
            flight: scenario.flight,
        }
    }

    /// Step `k` (from t = k H) and its work.
    pub fn step(&mut self, k: u64) -> Work {
        let t = k as f64 * H;
        let u = (self.inputs)(t);
        let (before, samples) = (
            self.cl.plant().solver_stats(),
            self.cl.controller().samples(),
        );
        let refs = references(t, &u, self.pointing_mode, self.flight);
        self.cl
            .advance(t + H, &refs, &Held(carrier(&u)))
            .expect("the mirror steps");
        let after: Stats = self.cl.plant().solver_stats();
        let attempts = (after.accepted + after.rejected) - (before.accepted + before.rejected);
        Work {
            attempts: attempts as u32,
            rejected: (after.rejected - before.rejected) as u32,
            samples: (self.cl.controller().samples() - samples) as u32,
        }
    }
}
