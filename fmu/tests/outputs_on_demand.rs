//! The closed loop computes its outputs on demand (only the groups a get reads, the others
//! when an FMU state or a set could tell), and that must be invisible: every value a get
//! returns and every serialized FMU state, at every point of long random call sequences
//! (sets of inputs and tunable parameters in every mode, gets of any outputs, doSteps,
//! Discards, FMU states taken and restored, fmi2Reset; Initialization Mode; Model Exchange
//! with its events, fmi2SetTime and fmi2SetContinuousStates), is what the FMU gave when it
//! computed every output after every doStep. The pinned hashes of those traces were taken
//! before outputs were computed on demand:
//!   cargo test -p fmu --test outputs_on_demand -- --nocapture

mod common;

use common::*;

const CLOSED_LOOP: &str = "GimbalClosedLoop";
const CO_SIMULATION: i32 = 1;
const MODEL_EXCHANGE: i32 = 0;

/// A closed-loop instance of `kind` (fmi2Type) and what its trace hashed so far.
struct Traced {
    f: Fmu,
    table: Vec<Var>,
    hash: u64,
    /// How many calls returned each status, fmi2OK to fmi2Fatal.
    statuses: [usize; 5],
}

impl Traced {
    fn new(kind: i32, frame: i32) -> Traced {
        let variant = variant(CLOSED_LOOP);
        let mut t = Traced {
            f: Fmu::of_kind(variant, "on demand", kind),
            table: tables()[variant].clone(),
            hash: 0xcbf2_9ce4_8422_2325,
            statuses: [0; 5],
        };
        t.start(frame);
        t
    }

    fn vr(&self, name: &str) -> u32 {
        vr_of(&self.table, name)
    }

    fn status(&mut self, s: i32) -> i32 {
        hash_reals(&mut self.hash, &[f64::from(s)]);
        self.statuses[s as usize] += 1;
        s
    }

    /// Setup, the frame and a few parameters, Initialization Mode.
    fn start(&mut self, frame: i32) {
        let s = self.f.setup(None);
        self.status(s);
        let frame_vr = self.vr("carrier_frame");
        let s = self.f.set_integer(&[frame_vr], &[frame]);
        self.status(s);
        let ff = self.vr("ff_mode");
        let s = self.f.set_integer(&[ff], &[1]);
        self.status(s);
        for (name, x) in [("el_K_p", 130.0), ("el_K_i", 1600.0), ("omega_el_0", 0.2)] {
            let vr = self.vr(name);
            let s = self.f.set_real(&[vr], &[x]);
            self.status(s);
        }
        let s = self.f.enter();
        self.status(s);
    }

    fn names(&self, causality: gimbal_fmu::variant::Causality) -> Vec<&'static str> {
        self.table
            .iter()
            .filter(|v| v.ty == Ty::Real && v.causality == causality)
            // Not the pointing's (550-599): the traces pick among the same names as when they
            // were pinned (the pointing's output groups: closed_loop.rs's own test).
            .filter(|v| !(550..=599).contains(&v.vr))
            .map(|v| v.name)
            .collect()
    }

    /// A get of 1 to 4 random Real outputs (a state read now and then), hashed.
    fn get(&mut self, rng: &mut Rng) {
        let outputs = self.names(gimbal_fmu::variant::Causality::Output);
        let n = 1 + rng.below(4);
        let mut vrs: Vec<u32> = (0..n)
            .map(|_| {
                let name: &&str = rng.pick(&outputs);
                self.vr(name)
            })
            .collect();
        if rng.chance(0.1) {
            vrs.push(self.vr("x_theta"));
        }
        let (s, y) = self.f.get_real(&vrs);
        self.status(s);
        if s == OK {
            hash_reals(&mut self.hash, &y);
        }
    }

    /// A set of a random input to a random value: the base's motion, the aircraft's, the
    /// references, the bus.
    fn set_input(&mut self, rng: &mut Rng) {
        let inputs = self.names(gimbal_fmu::variant::Causality::Input);
        // The bus as often as the other inputs together: only the power outputs read it.
        let name = if rng.chance(0.5) {
            "u_bus"
        } else {
            *rng.pick(&inputs)
        };
        let x = match name {
            "u_bus" => rng.range(20.0, 30.0),
            n if n.starts_with("a_B") || n.starts_with("ac_f") || n.starts_with("mount_f") => {
                rng.range(-12.0, 12.0)
            }
            _ => rng.range(-0.3, 0.3),
        };
        let vr = self.vr(name);
        let s = self.f.set_real(&[vr], &[x]);
        self.status(s);
    }

    /// A set of a tunable parameter: a gain, or the feedforward's mode.
    fn set_tunable(&mut self, rng: &mut Rng) {
        let s = if rng.chance(0.5) {
            let vr = self.vr("el_K_p");
            let x = rng.range(60.0, 200.0);
            self.f.set_real(&[vr], &[x])
        } else {
            let vr = self.vr("ff_mode");
            let mode = rng.below(4) as i32;
            self.f.set_integer(&[vr], &[mode])
        };
        self.status(s);
    }

    /// The serialized FMU state, hashed byte by byte.
    fn snapshot(&mut self) {
        let bytes = self.f.snapshot();
        for b in bytes {
            self.hash ^= u64::from(b);
            self.hash = self.hash.wrapping_mul(0x0000_0100_0000_01B3);
        }
    }

    fn get_state(&mut self) -> State {
        let mut s: State = std::ptr::null_mut();
        let status = unsafe { fmi2GetFMUstate(self.f.c, &mut s) };
        self.status(status);
        s
    }

    fn set_state(&mut self, s: State) {
        let status = unsafe { fmi2SetFMUstate(self.f.c, s) };
        self.status(status);
    }

    fn free_state(&mut self, mut s: State) {
        let status = unsafe { fmi2FreeFMUstate(self.f.c, &mut s) };
        self.status(status);
    }
}

/// Co-Simulation in the base or the aircraft frame: `steps` random operations.
fn co_simulation_trace(frame: i32, seed: u64, steps: usize) -> (u64, [usize; 5]) {
    let mut rng = Rng::new(seed);
    let mut t = Traced::new(CO_SIMULATION, frame);
    let h = 0.005;
    for _ in 0..6 {
        match rng.below(3) {
            0 => t.set_input(&mut rng),
            1 => t.get(&mut rng),
            _ => t.snapshot(),
        }
    }
    let s = t.f.exit();
    t.status(s);
    let mut time = 0.0;
    let mut saved = (t.get_state(), time);
    for _ in 0..steps {
        match rng.below(16) {
            0..=2 => t.set_input(&mut rng),
            3 => t.set_tunable(&mut rng),
            4..=6 => t.get(&mut rng),
            7 => t.snapshot(),
            8 => {
                t.free_state(saved.0);
                saved = (t.get_state(), time);
            }
            9 => {
                t.set_state(saved.0);
                time = saved.1;
            }
            10 if rng.chance(0.1) => {
                // A base acceleration the integrator cannot follow: a Discard (or an Error),
                // read and stored, then back to the saved state.
                let vr = t.vr(if frame == 0 { "a_B_z" } else { "ac_f_z" });
                let s = t.f.set_real(&[vr], &[1e300]);
                t.status(s);
                let s = t.f.step(time, h);
                t.status(s);
                t.get(&mut rng);
                t.get(&mut rng);
                t.snapshot();
                t.set_state(saved.0);
                time = saved.1;
            }
            11 if rng.chance(0.05) => {
                let s = unsafe { fmi2Reset(t.f.c) };
                t.status(s);
                t.start(frame);
                t.get(&mut rng);
                let s = t.f.exit();
                t.status(s);
                time = 0.0;
                t.free_state(saved.0);
                saved = (t.get_state(), time);
            }
            _ => {
                let s = t.f.step(time, h);
                if t.status(s) == OK {
                    time += h;
                }
            }
        }
    }
    t.snapshot();
    t.free_state(saved.0);
    (t.hash, t.statuses)
}

/// Model Exchange: each sample interval crossed by a crude master (fmi2SetTime,
/// fmi2GetDerivatives, fmi2SetContinuousStates) with sets, gets and FMU states between, each
/// sample executed in Event Mode with sets and gets in the event iteration.
fn model_exchange_trace(frame: i32, seed: u64, samples: usize) -> (u64, [usize; 5]) {
    let mut rng = Rng::new(seed);
    let mut t = Traced::new(MODEL_EXCHANGE, frame);
    t.get(&mut rng);
    let s = t.f.exit();
    t.status(s);
    let n = t
        .table
        .iter()
        .filter(|v| v.name.starts_with("der("))
        .count();
    let period = 0.005;
    let mut x = vec![0.0; n];
    let mut dx = vec![0.0; n];
    assert!(n > 0);
    let event = |t: &mut Traced, rng: &mut Rng| {
        for _ in 0..4 {
            let mut info = EventInfo2::default();
            let s = unsafe { fmi2NewDiscreteStates(t.f.c, &mut info) };
            t.status(s);
            if rng.chance(0.5) {
                t.get(rng);
            }
            if rng.chance(0.3) {
                t.set_input(rng);
            }
            if rng.chance(0.2) {
                t.set_tunable(rng);
            }
            if info.new_discrete_states_needed == 0 {
                break;
            }
        }
        t.get(rng);
        if rng.chance(0.3) {
            t.snapshot();
        }
        let s = unsafe { fmi2EnterContinuousTimeMode(t.f.c) };
        t.status(s);
    };
    event(&mut t, &mut rng);
    for k in 1..=samples {
        let t0 = (k - 1) as f64 * period;
        for j in 1..=2 {
            let s = unsafe { fmi2GetContinuousStates(t.f.c, x.as_mut_ptr(), n) };
            t.status(s);
            let s = unsafe { fmi2GetDerivatives(t.f.c, dx.as_mut_ptr(), n) };
            t.status(s);
            hash_reals(&mut t.hash, &dx);
            // A state moved by a few ulps (an integrator's is where the physics goes; this
            // one only has to be a state an importer may set).
            let next: Vec<f64> = x.iter().map(|x| x * (1.0 + 4.0 * f64::EPSILON)).collect();
            let s = unsafe { fmi2SetTime(t.f.c, t0 + j as f64 * period / 2.0) };
            t.status(s);
            let s = unsafe { fmi2SetContinuousStates(t.f.c, next.as_ptr(), n) };
            t.status(s);
            if rng.chance(0.5) {
                t.get(&mut rng);
            }
            if rng.chance(0.3) {
                t.set_input(&mut rng);
            }
            if rng.chance(0.3) {
                t.get(&mut rng);
            }
            if rng.chance(0.1) {
                t.snapshot();
            }
        }
        let mut enter = 0;
        let mut stop = 0;
        let s = unsafe { fmi2CompletedIntegratorStep(t.f.c, 1, &mut enter, &mut stop) };
        t.status(s);
        t.get(&mut rng);
        let s = unsafe { fmi2EnterEventMode(t.f.c) };
        t.status(s);
        if rng.chance(0.5) {
            t.set_input(&mut rng);
        }
        if rng.chance(0.1) {
            let saved = t.get_state();
            t.get(&mut rng);
            t.set_state(saved);
            t.free_state(saved);
        }
        event(&mut t, &mut rng);
    }
    t.snapshot();
    (t.hash, t.statuses)
}

/// The traces, and the hashes they had when every output was computed after every doStep.
#[test]
fn outputs_on_demand_are_invisible() {
    let traces = [
        ("co-simulation, base frame", co_simulation_trace(0, 1, 5000)),
        (
            "co-simulation, aircraft frame",
            co_simulation_trace(1, 2, 5000),
        ),
        (
            "model exchange, base frame",
            model_exchange_trace(0, 3, 300),
        ),
        (
            "model exchange, aircraft frame",
            model_exchange_trace(1, 4, 300),
        ),
    ];
    for (name, (hash, statuses)) in &traces {
        println!("{name}: {hash:#018x}, statuses OK..Fatal {statuses:?}");
    }
    // Many calls succeeded, the Co-Simulation traces met Discards, Model Exchange no error.
    for (name, (_, statuses)) in &traces {
        assert!(statuses[OK as usize] > 1000, "{name}: {statuses:?}");
        if name.starts_with("co-simulation") {
            assert!(statuses[DISCARD as usize] > 0, "{name}: {statuses:?}");
        } else {
            assert_eq!(statuses[ERROR as usize], 0, "{name}: {statuses:?}");
        }
    }
    // Re-pinned for state format 9 (the plant's parameters and state grew: two-body inertias,
    // end stops, contact), when the FMUs got those parameters, at_stop and the event
    // indicators (a blob carries the GUID, which hashes the modelDescription), and for format 10
    // (the pointing's parameters, memory and outputs, its variables): with the serialized states
    // left out, the four traces still hash as under format 8
    // (0xe288a94838b2c49a, 0xf53e8f496065642d, 0x04530f9865e845ea, 0x41a9fb47eab2a81d).
    // The two Co-Simulation traces re-pinned when the armature transient began to carry the
    // bristle's part of its mode (issue 31): the plant's integration changed, within its
    // tolerance, where an axis creeps; the FMI layer did not. Blob-free they now hash
    // 0x6b1e6f4774b2fe6a and 0x9df19e6c797d3ea0; the Model Exchange traces (no transient
    // there: the importer integrates) are unchanged.
    let pinned: [u64; 4] = [
        0x14373d0ab8728f3b,
        0x14d8cfdc2bca0d8e,
        0xc0678fc9c9e2e959,
        0xe9d0c1a634363dc5,
    ];
    for ((name, (hash, _)), pinned) in traces.iter().zip(pinned) {
        assert_eq!(*hash, pinned, "{name}: {hash:#018x}");
    }
}
