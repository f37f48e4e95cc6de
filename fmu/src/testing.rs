//! Test-only variants (a first-order lag and a foreign one) and the layer's tests.

use serde::{Deserialize, Serialize};

use crate::variant::{
    Accessor, Causality as C, DefaultExperiment, Initial, StepError, Variability as Va, Variable,
    Variant,
};

/// `dy/dt = (u - y) / tau`, exact per step; `y_ff = gain * u` (direct feedthrough).
/// `u > 1e3` makes a step discard, `u < -1e3` fail, `u == 666` panic.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Lag {
    pub u: f64,
    pub y: f64,
    pub y_ff: f64,
    pub tau: f64,
    pub y0: f64,
    pub gain: i32,
    pub enabled: bool,
    pub steps: i32,
    pub refreshes: u32,
}

impl Default for Lag {
    fn default() -> Self {
        Lag {
            u: 0.0,
            y: 0.0,
            y_ff: 0.0,
            tau: 1.0,
            y0: 0.0,
            gain: 1,
            enabled: true,
            steps: 0,
            refreshes: 0,
        }
    }
}

const fn real(
    name: &'static str,
    vr: u32,
    causality: C,
    variability: Va,
    get: fn(&Lag) -> f64,
    set: Option<fn(&mut Lag, f64)>,
) -> Variable<Lag> {
    Variable {
        name,
        value_reference: vr,
        causality,
        variability,
        initial: None,
        unit: None,
        min: None,
        max: None,
        description: "",
        depends_on: None,
        access: Accessor::Real { get, set },
    }
}

static LAG_VARIABLES: [Variable<Lag>; 7] = [
    Variable {
        description: "input",
        unit: Some("rad"),
        ..real(
            "u",
            1,
            C::Input,
            Va::Continuous,
            |m| m.u,
            Some(|m, v| m.u = v),
        )
    },
    Variable {
        initial: Some(Initial::Exact),
        depends_on: Some(&[]),
        unit: Some("rad"),
        ..real("y", 2, C::Output, Va::Continuous, |m| m.y, None)
    },
    Variable {
        depends_on: Some(&["u"]),
        description: "gain * u",
        unit: Some("rad"),
        ..real("y_ff", 3, C::Output, Va::Continuous, |m| m.y_ff, None)
    },
    Variable {
        min: Some(1e-6),
        max: Some(1e6),
        unit: Some("s"),
        description: "time constant",
        ..real(
            "tau",
            10,
            C::Parameter,
            Va::Fixed,
            |m| m.tau,
            Some(|m, v| m.tau = v),
        )
    },
    Variable {
        unit: Some("rad"),
        ..real(
            "y0",
            11,
            C::Parameter,
            Va::Fixed,
            |m| m.y0,
            Some(|m, v| m.y0 = v),
        )
    },
    Variable {
        min: Some(0.0),
        max: Some(3.0),
        access: Accessor::Integer {
            get: |m| m.gain,
            set: Some(|m, v| m.gain = v),
        },
        ..real("gain", 20, C::Parameter, Va::Tunable, |m| m.u, None)
    },
    Variable {
        access: Accessor::Boolean {
            get: |m| m.enabled,
            set: Some(|m, v| m.enabled = v),
        },
        ..real("enabled", 30, C::Parameter, Va::Tunable, |m| m.u, None)
    },
];

impl Variant for Lag {
    const MODEL_IDENTIFIER: &'static str = "TestLag";
    const DESCRIPTION: &'static str = "First-order lag <test> & check";

    fn variables() -> &'static [Variable<Self>] {
        &LAG_VARIABLES
    }

    fn default_experiment() -> DefaultExperiment {
        DefaultExperiment {
            start_time: 0.0,
            stop_time: 10.0,
            tolerance: 1e-6,
            step_size: 0.005,
        }
    }

    fn documentation_html() -> &'static str {
        "<p>A lag for tests.</p>"
    }

    fn setup_experiment(&mut self, _start_time: f64, _tolerance: Option<f64>) {}

    fn exit_initialization(&mut self) -> Result<(), String> {
        if self.y0 > 100.0 {
            return Err(format!("'y0' = {} must be <= 100", self.y0));
        }
        self.y = self.y0;
        self.refresh_outputs();
        Ok(())
    }

    fn check_tunable(&self) -> Result<(), String> {
        if self.gain == 3 && !self.enabled {
            return Err("'gain' = 3 needs 'enabled'".into());
        }
        Ok(())
    }

    fn refresh_outputs(&mut self) {
        self.y_ff = f64::from(self.gain) * self.u;
        self.refreshes += 1;
    }

    fn do_step(&mut self, t: f64, h: f64) -> Result<(), StepError> {
        if self.u == 666.0 {
            panic!("the number of the beast");
        }
        if self.u > 1e3 {
            return Err(StepError::Discard {
                message: "input too large".into(),
                last_successful_time: t,
            });
        }
        if self.u < -1e3 {
            return Err(StepError::Error("input too negative".into()));
        }
        if self.enabled {
            self.y = self.u + (self.y - self.u) * (-h / self.tau).exp();
        }
        self.steps += 1;
        self.refresh_outputs();
        Ok(())
    }
}

/// Another variant, to check GUID dispatch and that its states are refused by a Lag.
#[derive(Clone, Default, Serialize, Deserialize)]
pub struct Foreign {
    x: f64,
}

static FOREIGN_VARIABLES: [Variable<Foreign>; 1] = [Variable {
    name: "x",
    value_reference: 1,
    causality: C::Input,
    variability: Va::Continuous,
    initial: None,
    unit: Some("1"),
    min: None,
    max: None,
    description: "",
    depends_on: None,
    access: Accessor::Real {
        get: |m| m.x,
        set: Some(|m, v| m.x = v),
    },
}];

impl Variant for Foreign {
    const MODEL_IDENTIFIER: &'static str = "TestForeign";
    const DESCRIPTION: &'static str = "Another test variant";
    fn variables() -> &'static [Variable<Self>] {
        &FOREIGN_VARIABLES
    }
    fn default_experiment() -> DefaultExperiment {
        Lag::default_experiment()
    }
    fn documentation_html() -> &'static str {
        ""
    }
    fn setup_experiment(&mut self, _: f64, _: Option<f64>) {}
    fn exit_initialization(&mut self) -> Result<(), String> {
        Ok(())
    }
    fn refresh_outputs(&mut self) {}
    fn do_step(&mut self, _: f64, _: f64) -> Result<(), StepError> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use std::ptr;

    use super::*;
    use crate::component::Component;
    use crate::fmi2::*;
    use crate::fmi2Instantiate;
    use crate::instance::Instance;
    use crate::logging::{Logger, Records};
    use crate::state_table::{Func, Kind, State};

    const U: u32 = 1;
    const Y: u32 = 2;
    const Y_FF: u32 = 3;
    const TAU: u32 = 10;
    const Y0: u32 = 11;
    const GAIN: u32 = 20;
    const ENABLED: u32 = 30;

    fn lag() -> (Instance<Lag>, Records) {
        let (log, records) = Logger::capture("lag", true);
        (
            Instance::new(log, Kind::CoSimulation, crate::owner_of),
            records,
        )
    }

    fn last_error(records: &Records) -> String {
        records
            .borrow()
            .iter()
            .rev()
            .find(|r| r.0 == Fmi2Status::Error)
            .map(|r| r.2.clone())
            .unwrap_or_default()
    }

    fn initialized() -> (Instance<Lag>, Records) {
        let (mut i, r) = lag();
        assert_eq!(i.setup_experiment(None, 0.0, Some(1.0)), Fmi2Status::OK);
        assert_eq!(i.enter_initialization_mode(), Fmi2Status::OK);
        assert_eq!(i.exit_initialization_mode(), Fmi2Status::OK);
        (i, r)
    }

    fn in_state(state: State) -> (Instance<Lag>, Records) {
        let (mut i, r) = match state {
            State::Instantiated => lag(),
            State::InitializationMode => {
                let (mut i, r) = lag();
                i.enter_initialization_mode();
                (i, r)
            }
            _ => initialized(),
        };
        match state {
            State::StepFailed => {
                i.set_real(&[U], &[2e3]);
                assert_eq!(i.do_step(0.0, 0.1), Fmi2Status::Discard);
            }
            State::Error => {
                i.set_real(&[U], &[-2e3]);
                assert_eq!(i.do_step(0.0, 0.1), Fmi2Status::Error);
            }
            State::Terminated => assert_eq!(i.terminate(), Fmi2Status::OK),
            _ => {}
        }
        assert_eq!(i.state(), state);
        r.borrow_mut().clear();
        (i, r)
    }

    /// Call `func` on `i` with harmless arguments.
    fn invoke(i: &mut Instance<Lag>, func: Func) {
        let (mut other, _) = initialized();
        let state = other.get_state().unwrap();
        let blob = other
            .serialize_state(Func::SerializeFMUstate, state.as_ref())
            .unwrap();
        let _ = match func {
            Func::SetDebugLogging => i.set_debug_logging(true, &[]),
            Func::SetupExperiment => i.setup_experiment(None, 0.0, None),
            Func::EnterInitializationMode => i.enter_initialization_mode(),
            Func::ExitInitializationMode => i.exit_initialization_mode(),
            Func::Terminate => i.terminate(),
            Func::Reset => i.reset(),
            Func::GetReal => i.get_real(&[], &mut []),
            Func::GetInteger => i.get_integer(&[], &mut []),
            Func::GetBoolean => i.get_boolean(&[], &mut []),
            Func::GetString | Func::SetString => i.string_access(func, &[]),
            Func::SetReal => i.set_real(&[], &[]),
            Func::SetInteger => i.set_integer(&[], &[]),
            Func::SetBoolean => i.set_boolean(&[], &[]),
            Func::GetFMUstate => i.get_state().map_or_else(|s| s, |_| Fmi2Status::OK),
            Func::SetFMUstate => i.set_state(state.as_ref()),
            Func::FreeFMUstate => i.free_state(),
            Func::SerializedFMUstateSize | Func::SerializeFMUstate => i
                .serialize_state(func, state.as_ref())
                .map_or_else(|s| s, |_| Fmi2Status::OK),
            Func::DeSerializeFMUstate => i
                .deserialize_state(&blob)
                .map_or_else(|s| s, |_| Fmi2Status::OK),
            Func::DoStep => i.do_step(0.0, 0.1),
            Func::GetStatus => i.no_status(func, STATUS_KIND_DO_STEP),
            Func::GetIntegerStatus => i.no_status(func, 0),
            Func::GetStringStatus => i.no_status(func, STATUS_KIND_PENDING),
            Func::GetRealStatus => i
                .real_status(STATUS_KIND_LAST_SUCCESSFUL_TIME)
                .map_or_else(|s| s, |_| Fmi2Status::OK),
            Func::GetBooleanStatus => i
                .boolean_status(STATUS_KIND_TERMINATED)
                .map_or_else(|s| s, |_| Fmi2Status::OK),
            Func::GetDirectionalDerivative
            | Func::SetRealInputDerivatives
            | Func::GetRealOutputDerivatives
            | Func::CancelStep => i.unsupported(func, "test"),
            Func::EnterEventMode
            | Func::NewDiscreteStates
            | Func::EnterContinuousTimeMode
            | Func::CompletedIntegratorStep => i.model_exchange_mode(func),
            Func::SetTime => i.set_time(0.0),
            Func::SetContinuousStates => i.set_continuous_states(&[]),
            Func::GetDerivatives
            | Func::GetEventIndicators
            | Func::GetContinuousStates
            | Func::GetNominalsOfContinuousStates => i.get_vector(func, &mut []),
        };
    }

    #[test]
    fn a_co_simulation_instance_refuses_every_model_exchange_function() {
        use State::*;
        for state in [
            Instantiated,
            InitializationMode,
            StepComplete,
            StepFailed,
            Terminated,
            Error,
        ] {
            for &func in Func::MODEL_EXCHANGE {
                let (mut i, records) = in_state(state);
                invoke(&mut i, func);
                let message = last_error(&records);
                assert!(
                    message.starts_with(&func.name())
                        && message.contains("a Model Exchange function, not available"),
                    "{func:?} in {state:?}: {message}"
                );
                assert_eq!(
                    i.state(),
                    state,
                    "{func:?} refused in {state:?} changed the state"
                );
            }
        }
    }

    #[test]
    fn state_table_is_enforced_for_every_function_in_every_state() {
        use State::*;
        let unsupported = [
            Func::GetDirectionalDerivative,
            Func::SetRealInputDerivatives,
            Func::GetRealOutputDerivatives,
            Func::CancelStep,
        ];
        for state in [
            Instantiated,
            InitializationMode,
            StepComplete,
            StepFailed,
            Terminated,
            Error,
        ] {
            for &func in Func::ALL {
                if unsupported.contains(&func) {
                    continue;
                }
                let (mut i, records) = in_state(state);
                invoke(&mut i, func);
                let refused = last_error(&records);
                let refused = refused.contains("not allowed in state");
                assert_eq!(
                    refused,
                    !func.allowed_in().contains(&state),
                    "{func:?} in {state:?}: {:?}",
                    records.borrow()
                );
                if refused {
                    assert_eq!(
                        i.state(),
                        state,
                        "{func:?} refused in {state:?} changed the state"
                    );
                    let message = last_error(&records);
                    assert!(
                        message.starts_with(&func.name())
                            && message.contains(&format!("{state:?}")),
                        "{message}"
                    );
                }
            }
        }
        // Spot checks against the FMI 2.0 table.
        assert!(Func::SetReal.allowed_in().contains(&Instantiated));
        assert!(!Func::SetReal.allowed_in().contains(&StepFailed));
        assert!(Func::GetReal.allowed_in().contains(&Error));
        assert!(!Func::DoStep.allowed_in().contains(&InitializationMode));
        assert!(Func::Reset.allowed_in().contains(&Terminated));
    }

    #[test]
    fn bad_sets_change_nothing_and_say_why() {
        let (mut i, records) = lag();
        let before = i.model().clone();
        let cases: [(Fmi2Status, &str); 6] = [
            (
                i.set_real(&[TAU], &[f64::NAN]),
                "value NaN for 'tau' is not finite",
            ),
            (
                i.set_real(&[TAU], &[0.0]),
                "value 0 for 'tau' is outside [1e-6, 1000000]",
            ),
            (i.set_real(&[99], &[1.0]), "unknown value reference 99"),
            (
                i.set_real(&[GAIN], &[1.0]),
                "value reference 20 is 'gain', a Integer variable, not a Real",
            ),
            (
                i.set_integer(&[GAIN], &[4]),
                "value 4 for 'gain' is outside [0, 3]",
            ),
            (
                i.set_real(&[Y], &[1.0]),
                "'y' is an output and cannot be set",
            ),
        ];
        for (status, message) in cases {
            assert_eq!(status, Fmi2Status::Error);
            assert!(
                records.borrow().iter().any(|r| r.2.contains(message)),
                "missing {message:?} in {:?}",
                records.borrow()
            );
        }
        // One bad element in a multi-value set: nothing is applied.
        assert_eq!(
            i.set_real(&[U, TAU, Y0], &[5.0, -1.0, 7.0]),
            Fmi2Status::Error
        );
        assert_eq!(*i.model(), before);
        assert_eq!(i.set_real(&[U, TAU], &[5.0, 2.0]), Fmi2Status::OK);
        assert_eq!((i.model().u, i.model().tau), (5.0, 2.0));
        assert!(
            records.borrow().iter().all(|r| r.2.starts_with("fmi2Set")),
            "{:?}",
            records.borrow()
        );
    }

    #[test]
    fn setters_work_before_and_after_setup_and_fixed_parameters_freeze_at_init() {
        let (mut i, records) = lag();
        assert_eq!(i.set_real(&[TAU], &[2.0]), Fmi2Status::OK);
        assert_eq!(i.setup_experiment(Some(1e-6), 0.0, None), Fmi2Status::OK);
        assert_eq!(i.set_real(&[TAU, U], &[3.0, 1.0]), Fmi2Status::OK);
        i.enter_initialization_mode();
        assert_eq!(i.set_real(&[TAU], &[4.0]), Fmi2Status::OK);
        let mut y_ff = [0.0];
        assert_eq!(i.get_real(&[Y_FF], &mut y_ff), Fmi2Status::OK);
        assert_eq!(y_ff, [1.0], "outputs are up to date in initialization mode");
        i.exit_initialization_mode();
        assert_eq!(i.set_real(&[TAU], &[5.0]), Fmi2Status::Error);
        assert!(last_error(&records).contains("'tau' is a fixed parameter"));
        assert_eq!(i.model().tau, 4.0);
        assert_eq!(
            i.set_integer(&[GAIN], &[2]),
            Fmi2Status::OK,
            "tunable between steps"
        );
        assert_eq!(i.set_real(&[U], &[3.0]), Fmi2Status::OK);
        let refreshes = i.model().refreshes;
        i.get_real(&[Y_FF], &mut y_ff);
        i.get_real(&[Y_FF], &mut y_ff);
        assert_eq!(y_ff, [6.0]);
        assert_eq!(i.model().refreshes, refreshes + 1, "refreshed lazily, once");
    }

    #[test]
    fn tunable_set_failing_check_tunable_rolls_back_all_values() {
        let (mut i, records) = initialized();
        assert_eq!(i.set_boolean(&[ENABLED], &[0]), Fmi2Status::OK);
        let before = i.model().clone();
        assert_eq!(i.set_integer(&[GAIN], &[3]), Fmi2Status::Error);
        assert!(last_error(&records).contains("'gain' = 3 needs 'enabled'"));
        assert_eq!(*i.model(), before);
        let mut b = [7];
        assert_eq!(i.get_boolean(&[ENABLED], &mut b), Fmi2Status::OK);
        assert_eq!(b, [0]);
    }

    #[test]
    fn do_step_tolerates_noise_and_rejects_gaps_and_the_stop_time() {
        let (mut i, records) = initialized();
        let h = 0.1;
        let mut t = 0.0;
        for n in 0..9 {
            // The importer's time drifts by a few ulps from t0 + n h.
            assert_eq!(
                i.do_step(t, h),
                Fmi2Status::OK,
                "{n}: {:?}",
                records.borrow()
            );
            t += h;
        }
        assert_eq!(i.do_step(0.9 + 1e-12, 0.05), Fmi2Status::OK);
        assert_eq!(i.do_step(1.1, 0.05), Fmi2Status::Error, "a gap");
        assert!(last_error(&records).contains("is not the FMU's time"));
        assert_eq!(i.do_step(0.95, 0.0), Fmi2Status::Error);
        assert_eq!(
            i.do_step(0.95, 0.2),
            Fmi2Status::Error,
            "passes stop time 1"
        );
        assert!(last_error(&records).contains("passes the stop time 1"));
        assert_eq!(
            i.do_step(0.95, 0.05 + 1e-12),
            Fmi2Status::OK,
            "final partial step within tolerance"
        );
        assert_eq!(
            i.real_status(STATUS_KIND_LAST_SUCCESSFUL_TIME),
            Ok(0.95 + (0.05 + 1e-12)),
            "the importer's end point"
        );
        assert_eq!(i.model().steps, 11);
        assert_eq!(i.state(), State::StepComplete);
        assert_eq!(i.boolean_status(STATUS_KIND_TERMINATED), Ok(false));
    }

    #[test]
    fn discard_reports_last_successful_time_and_terminated() {
        let (mut i, records) = initialized();
        i.do_step(0.0, 0.25);
        i.set_real(&[U], &[5e3]);
        assert_eq!(i.do_step(0.25, 0.25), Fmi2Status::Discard);
        assert!(records
            .borrow()
            .iter()
            .any(|r| r.0 == Fmi2Status::Discard && r.1 == "logStatusDiscard"));
        assert_eq!(i.state(), State::StepFailed);
        assert_eq!(i.real_status(STATUS_KIND_LAST_SUCCESSFUL_TIME), Ok(0.25));
        assert_eq!(i.boolean_status(STATUS_KIND_TERMINATED), Ok(true));
        assert_eq!(
            i.no_status(Func::GetStatus, STATUS_KIND_DO_STEP),
            Fmi2Status::Discard
        );
        assert_eq!(i.terminate(), Fmi2Status::OK);
    }

    #[test]
    fn exit_initialization_failure_is_an_error_state() {
        let (mut i, records) = lag();
        i.set_real(&[Y0], &[200.0]);
        i.enter_initialization_mode();
        assert_eq!(i.exit_initialization_mode(), Fmi2Status::Error);
        assert!(last_error(&records).contains("'y0' = 200 must be <= 100"));
        assert_eq!(i.state(), State::Error);
        assert_eq!(i.reset(), Fmi2Status::OK);
        assert_eq!(i.state(), State::Instantiated);
    }

    fn blob_of(i: &mut Instance<Lag>) -> Vec<u8> {
        let state = i.get_state().unwrap();
        i.serialize_state(Func::SerializeFMUstate, state.as_ref())
            .unwrap()
    }

    #[test]
    fn reset_equals_fresh() {
        let (mut fresh, _) = lag();
        let fresh = blob_of(&mut fresh);
        for state in [
            State::Instantiated,
            State::StepComplete,
            State::Terminated,
            State::Error,
        ] {
            let (mut i, _) = in_state(state);
            i.set_debug_logging(false, &[]);
            assert_eq!(i.reset(), Fmi2Status::OK);
            assert_eq!(blob_of(&mut i), fresh, "after reset from {state:?}");
        }
    }

    #[test]
    fn fmu_state_restores_and_serialized_state_continues_bit_identically() {
        let (mut a, _) = initialized();
        a.set_real(&[U], &[1.0]);
        a.do_step(0.0, 0.1);
        let saved = a.get_state().unwrap();
        let blob = a
            .serialize_state(Func::SerializeFMUstate, saved.as_ref())
            .unwrap();
        a.do_step(0.1, 0.1);
        let y_a = a.model().y;
        assert_eq!(a.set_state(saved.as_ref()), Fmi2Status::OK);
        a.do_step(0.1, 0.1);
        assert_eq!(
            a.model().y.to_bits(),
            y_a.to_bits(),
            "restored state repeats the step"
        );

        let (mut b, _) = lag();
        let state = b.deserialize_state(&blob).unwrap();
        assert_eq!(b.set_state(state.as_ref()), Fmi2Status::OK);
        assert_eq!(b.state(), State::StepComplete);
        b.do_step(0.1, 0.1);
        assert_eq!(b.model(), a.model());
        assert_eq!(b.model().y.to_bits(), y_a.to_bits());
    }

    #[test]
    fn truncated_flipped_and_foreign_states_are_refused() {
        let (mut a, records) = initialized();
        let blob = blob_of(&mut a);
        assert!(a.deserialize_state(&blob[..blob.len() - 1]).is_err());
        assert!(last_error(&records).contains("truncated"));
        let mut flipped = blob.clone();
        let middle = blob.len() / 2;
        flipped[middle] ^= 1;
        assert!(a.deserialize_state(&flipped).is_err());

        let log = Logger::capture("foreign", false).0;
        let mut f = Instance::<Foreign>::new(log, Kind::CoSimulation, crate::owner_of);
        let foreign_state = f.get_state().unwrap();
        let foreign_blob = f
            .serialize_state(Func::SerializeFMUstate, foreign_state.as_ref())
            .unwrap();
        assert!(a.deserialize_state(&foreign_blob).is_err());
        assert!(
            last_error(&records).contains("(TestForeign)"),
            "{}",
            last_error(&records)
        );
        assert_eq!(a.set_state(foreign_state.as_ref()), Fmi2Status::Error);
        assert!(last_error(&records).contains("not taken from a TestLag instance"));
        assert_eq!(a.state(), State::StepComplete);
    }

    /// Found by the fuzzer (seed 5058): a state taken from a Model Exchange instance of
    /// GimbalPlant was accepted by a Co-Simulation instance of it, which was then in a state
    /// its own table does not have (fmi2GetFMUstate failed from then on).
    #[test]
    fn a_state_of_the_other_interface_is_refused() {
        let (mut cs, records) = initialized();
        let (log, _) = Logger::capture("me", false);
        let mut me = Instance::<Lag>::new(log, Kind::ModelExchange, crate::owner_of);
        let me_state = me.get_state().unwrap();
        let me_blob = me
            .serialize_state(Func::SerializeFMUstate, me_state.as_ref())
            .unwrap();
        let before = blob_of(&mut cs);
        assert_eq!(cs.set_state(me_state.as_ref()), Fmi2Status::Error);
        assert!(
            last_error(&records)
                .contains("taken from a ModelExchange instance; this one is CoSimulation"),
            "{}",
            last_error(&records)
        );
        let decoded = cs.deserialize_state(&me_blob).unwrap();
        assert_eq!(cs.set_state(decoded.as_ref()), Fmi2Status::Error);
        assert_eq!(blob_of(&mut cs), before, "nothing changed");
        assert!(cs.get_state().is_ok());
    }

    #[test]
    fn strings_and_status_kinds() {
        let (mut i, records) = initialized();
        assert_eq!(i.string_access(Func::GetString, &[]), Fmi2Status::OK);
        assert_eq!(i.string_access(Func::SetString, &[U]), Fmi2Status::Error);
        assert!(last_error(&records).contains("'u', a Real variable, not a String"));
        assert_eq!(
            i.real_status(STATUS_KIND_TERMINATED),
            Err(Fmi2Status::Error)
        );
    }

    // ---- through the C ABI (NULL logger: nothing may dereference it) ----

    const CALLBACKS: Fmi2CallbackFunctions = Fmi2CallbackFunctions {
        logger: None,
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: ptr::null_mut(),
    };

    fn instantiate(guid: &str, fmu_type: Fmi2Type) -> Fmi2Component {
        let guid = std::ffi::CString::new(guid).unwrap();
        fmi2Instantiate(
            c"x".as_ptr(),
            fmu_type,
            guid.as_ptr(),
            ptr::null(),
            &CALLBACKS,
            0,
            1,
        )
    }

    #[test]
    fn c_abi_lifecycle_with_null_logger() {
        let guid = crate::info::of::<Lag>().guid.as_str();
        assert!(instantiate("{nope}", FMI2_CO_SIMULATION).is_null());
        assert!(instantiate(guid, 0).is_null(), "Model Exchange is refused");
        let c = instantiate(guid, FMI2_CO_SIMULATION);
        assert!(!c.is_null());
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 1, 1.0), Fmi2Status::OK);
        assert_eq!(fmi2SetReal(c, &U, 1, &0.5), Fmi2Status::OK);
        assert_eq!(
            fmi2SetReal(c, ptr::null(), 0, ptr::null()),
            Fmi2Status::OK,
            "NULL with n = 0"
        );
        assert_eq!(
            fmi2SetReal(c, ptr::null(), 1, &0.5),
            Fmi2Status::Error,
            "NULL with n > 0"
        );
        assert_eq!(fmi2EnterInitializationMode(c), Fmi2Status::OK);
        assert_eq!(fmi2ExitInitializationMode(c), Fmi2Status::OK);
        let mut values = [0.0; 2];
        assert_eq!(
            fmi2GetReal(c, [Y, Y_FF].as_ptr(), 2, values.as_mut_ptr()),
            Fmi2Status::OK
        );
        assert_eq!(values, [0.0, 0.5]);
        assert_eq!(fmi2DoStep(c, 0.0, 0.5, 1), Fmi2Status::OK);

        let mut state: Fmi2FMUstate = ptr::null_mut();
        assert_eq!(fmi2GetFMUstate(c, &mut state), Fmi2Status::OK);
        assert_eq!(
            fmi2GetFMUstate(c, &mut state),
            Fmi2Status::OK,
            "reuses the state"
        );
        let mut size = 0;
        assert_eq!(
            fmi2SerializedFMUstateSize(c, state, &mut size),
            Fmi2Status::OK
        );
        let mut bytes = vec![0 as Fmi2Byte; size];
        assert_eq!(
            fmi2SerializeFMUstate(c, state, bytes.as_mut_ptr(), size - 1),
            Fmi2Status::Error
        );
        assert_eq!(
            fmi2SerializeFMUstate(c, state, bytes.as_mut_ptr(), size),
            Fmi2Status::OK
        );
        assert_eq!(fmi2DoStep(c, 0.5, 0.5, 1), Fmi2Status::OK);
        let mut y_end = 0.0;
        fmi2GetReal(c, &Y, 1, &mut y_end);

        let d = instantiate(guid, FMI2_CO_SIMULATION);
        let mut restored: Fmi2FMUstate = ptr::null_mut();
        assert_eq!(
            fmi2DeSerializeFMUstate(d, bytes.as_ptr(), size, &mut restored),
            Fmi2Status::OK
        );
        assert_eq!(fmi2SetFMUstate(d, restored), Fmi2Status::OK);
        assert_eq!(fmi2DoStep(d, 0.5, 0.5, 1), Fmi2Status::OK);
        let mut y_d = 0.0;
        fmi2GetReal(d, &Y, 1, &mut y_d);
        assert_eq!(y_d.to_bits(), y_end.to_bits());
        bytes[size / 2] ^= 4;
        assert_eq!(
            fmi2DeSerializeFMUstate(d, bytes.as_ptr(), size, &mut restored),
            Fmi2Status::Error
        );

        let mut terminated = 7;
        assert_eq!(
            fmi2GetBooleanStatus(c, STATUS_KIND_TERMINATED, &mut terminated),
            Fmi2Status::OK
        );
        assert_eq!(terminated, 0);
        assert_eq!(
            fmi2GetRealStatus(c, STATUS_KIND_LAST_SUCCESSFUL_TIME, ptr::null_mut()),
            Fmi2Status::Error
        );
        assert_eq!(
            fmi2GetDirectionalDerivative(
                c,
                ptr::null(),
                0,
                ptr::null(),
                0,
                ptr::null(),
                ptr::null_mut()
            ),
            Fmi2Status::Error
        );
        assert_eq!(fmi2CancelStep(c), Fmi2Status::Error);
        assert_eq!(
            fmi2SetDebugLogging(c, 1, 1, [c"logCalls".as_ptr()].as_ptr()),
            Fmi2Status::OK
        );
        assert_eq!(
            fmi2SetDebugLogging(c, 1, 1, [c"nope".as_ptr()].as_ptr()),
            Fmi2Status::Error
        );
        assert_eq!(
            fmi2SetDebugLogging(c, 1, 1, [ptr::null()].as_ptr()),
            Fmi2Status::Error
        );
        assert_eq!(fmi2Terminate(c), Fmi2Status::OK);
        assert_eq!(fmi2Reset(c), Fmi2Status::OK);

        assert_eq!(fmi2FreeFMUstate(c, &mut state), Fmi2Status::OK);
        assert!(state.is_null());
        assert_eq!(
            fmi2FreeFMUstate(c, &mut state),
            Fmi2Status::OK,
            "NULL state is fine"
        );
        assert_eq!(fmi2FreeFMUstate(d, &mut restored), Fmi2Status::OK);
        fmi2FreeInstance(c);
        fmi2FreeInstance(d);
        fmi2FreeInstance(ptr::null_mut());
        assert_eq!(fmi2DoStep(ptr::null_mut(), 0.0, 1.0, 0), Fmi2Status::Error);
    }

    #[test]
    fn a_panic_becomes_an_error_state_and_reset_recovers() {
        let c = instantiate(&crate::info::of::<Lag>().guid, FMI2_CO_SIMULATION);
        fmi2EnterInitializationMode(c);
        fmi2ExitInitializationMode(c);
        fmi2SetReal(c, &U, 1, &666.0);
        assert_eq!(fmi2DoStep(c, 0.0, 0.1, 0), Fmi2Status::Error);
        assert_eq!(
            fmi2DoStep(c, 0.0, 0.1, 0),
            Fmi2Status::Error,
            "state Error refuses a step"
        );
        let mut u = 0.0;
        assert_eq!(
            fmi2GetReal(c, &U, 1, &mut u),
            Fmi2Status::OK,
            "get works in Error"
        );
        assert_eq!(fmi2Reset(c), Fmi2Status::OK);
        assert_eq!(
            fmi2GetReal(c, &U, 1, &mut u),
            Fmi2Status::Error,
            "not in Instantiated"
        );
        fmi2FreeInstance(c);
    }

    #[test]
    fn instances_are_independent() {
        let (mut a, _) = initialized();
        let (mut b, _) = initialized();
        a.set_real(&[U], &[1.0]);
        a.do_step(0.0, 0.5);
        assert_eq!(b.model().u, 0.0);
        b.do_step(0.0, 0.5);
        assert_eq!(b.model().y, 0.0);
    }

    // ---- modelDescription.xml and documentation ----

    /// Every element of `xml` as (name, attributes), checking well-formedness.
    fn parse(xml: &str) -> Vec<(String, Vec<(String, String)>)> {
        use quick_xml::events::Event;
        use quick_xml::XmlVersion;
        let mut reader = quick_xml::Reader::from_str(xml);
        reader.config_mut().check_end_names = true;
        let mut out = Vec::new();
        loop {
            match reader.read_event().expect("well-formed XML") {
                Event::Start(e) | Event::Empty(e) => {
                    let attrs = e
                        .attributes()
                        .map(|a| {
                            let a = a.unwrap();
                            (
                                a.key.into_inner().to_owned(),
                                a.normalized_value(XmlVersion::Implicit1_0)
                                    .unwrap()
                                    .into_owned(),
                            )
                        })
                        .collect();
                    out.push((e.name().into_inner().to_owned(), attrs));
                }
                Event::Eof => return out,
                _ => {}
            }
        }
    }

    fn attr<'a>(e: &'a (String, Vec<(String, String)>), name: &str) -> Option<&'a str> {
        e.1.iter().find(|(k, _)| k == name).map(|(_, v)| v.as_str())
    }

    #[test]
    fn model_description_matches_the_table() {
        let info = crate::info::of::<Lag>();
        let xml = &crate::xml::model_description_and_guid::<Lag>().1;
        assert!(xml.starts_with("<?xml version=\"1.0\" encoding=\"UTF-8\"?>"));
        assert!(!xml.contains("generationDateAndTime"));
        let elements = parse(xml);
        let root = &elements[0];
        assert_eq!(root.0, "fmiModelDescription");
        assert_eq!(attr(root, "guid"), Some(info.guid.as_str()));
        assert_eq!(
            attr(root, "description"),
            Some("First-order lag <test> & check")
        );
        let cs = elements.iter().find(|e| e.0 == "CoSimulation").unwrap();
        assert_eq!(attr(cs, "canSerializeFMUstate"), Some("true"));
        assert_eq!(attr(cs, "modelIdentifier"), Some("TestLag"));

        let scalars: Vec<_> = elements
            .iter()
            .filter(|e| e.0 == "ScalarVariable")
            .collect();
        assert_eq!(scalars.len(), LAG_VARIABLES.len());
        let names: Vec<_> = scalars.iter().map(|e| attr(e, "name").unwrap()).collect();
        assert_eq!(names, ["u", "y", "y_ff", "tau", "y0", "gain", "enabled"]);
        let position = elements
            .iter()
            .position(|e| e.0 == "ModelVariables")
            .unwrap();
        let typed: Vec<_> = elements[position..]
            .iter()
            .filter(|e| ["Real", "Integer", "Boolean"].contains(&e.0.as_str()))
            .collect();
        assert_eq!(attr(typed[0], "start"), Some("0"), "input start");
        assert_eq!(attr(typed[1], "start"), Some("0"), "exact output start");
        assert_eq!(attr(typed[2], "start"), None, "no start for calculated");
        assert_eq!(
            (
                attr(typed[3], "min"),
                attr(typed[3], "max"),
                attr(typed[3], "start")
            ),
            (Some("1e-6"), Some("1000000"), Some("1"))
        );
        assert_eq!(
            (typed[5].0.as_str(), attr(typed[5], "max")),
            ("Integer", Some("3"))
        );
        assert_eq!(attr(typed[6], "start"), Some("true"));

        let structure = elements
            .iter()
            .position(|e| e.0 == "ModelStructure")
            .unwrap();
        let initial = elements
            .iter()
            .position(|e| e.0 == "InitialUnknowns")
            .unwrap();
        let outputs: Vec<_> = elements[structure..initial]
            .iter()
            .filter(|e| e.0 == "Unknown")
            .collect();
        assert_eq!(outputs.len(), 2);
        assert_eq!(
            (attr(outputs[0], "index"), attr(outputs[0], "dependencies")),
            (Some("2"), Some(""))
        );
        assert_eq!(attr(outputs[0], "dependenciesKind"), Some(""));
        assert_eq!(
            (attr(outputs[1], "index"), attr(outputs[1], "dependencies")),
            (Some("3"), Some("1"))
        );
        assert_eq!(attr(outputs[1], "dependenciesKind"), Some("dependent"));
        let initial_unknowns: Vec<_> = elements[initial..]
            .iter()
            .filter(|e| e.0 == "Unknown")
            .map(|e| attr(e, "index").unwrap())
            .collect();
        assert_eq!(
            initial_unknowns,
            ["3"],
            "y has initial exact, y_ff is calculated"
        );

        let defined: Vec<_> = elements
            .iter()
            .filter(|e| e.0 == "Unit")
            .map(|e| attr(e, "name").unwrap())
            .collect();
        assert_eq!(defined, ["rad", "s"]);
        let categories: Vec<_> = elements
            .iter()
            .filter(|e| e.0 == "Category")
            .map(|e| attr(e, "name").unwrap())
            .collect();
        assert_eq!(
            categories,
            [
                "logStatusError",
                "logStatusDiscard",
                "logStatusWarning",
                "logEvents",
                "logCalls"
            ]
        );
    }

    #[test]
    fn guid_is_stable_and_follows_the_table() {
        let guid = crate::info::of::<Lag>().guid.clone();
        assert_eq!(
            crate::xml::model_description_and_guid::<Lag>().0,
            guid,
            "deterministic"
        );
        assert_ne!(guid, crate::info::of::<Foreign>().guid);
        assert_eq!(guid.len(), 38);
        assert!(
            guid.chars()
                .all(|c| c.is_ascii_hexdigit() || "{}-".contains(c)),
            "usable as a directory name"
        );
        let (changed, _) = crate::xml::model_description_and_guid::<Foreign>();
        assert_ne!(changed, guid);
    }

    #[test]
    fn every_variant_table_is_valid() {
        for e in crate::INSTANTIABLE {
            assert_eq!((e.validate)(), Ok(()), "{}", e.model_identifier);
            parse(&(e.model_description)());
            assert!((e.variable_count)() > 0);
        }
    }

    #[derive(Clone, Default, Serialize, Deserialize)]
    struct Bad;

    static BAD_VARIABLES: [Variable<Bad>; 4] = [
        Variable {
            name: "p",
            value_reference: 1,
            causality: C::Parameter,
            variability: Va::Continuous,
            initial: Some(Initial::Calculated),
            unit: Some("furlong"),
            min: Some(2.0),
            max: Some(1.0),
            description: "",
            depends_on: Some(&["q"]),
            access: Accessor::Real {
                get: |_| 0.0,
                set: None,
            },
        },
        Variable {
            name: "p",
            value_reference: 1,
            causality: C::Input,
            variability: Va::Continuous,
            initial: Some(Initial::Exact),
            unit: None,
            min: None,
            max: None,
            description: "",
            depends_on: None,
            access: Accessor::Integer {
                get: |_| 0,
                set: Some(|_, _| {}),
            },
        },
        Variable {
            name: "o",
            value_reference: 3,
            causality: C::Output,
            variability: Va::Tunable,
            initial: None,
            unit: None,
            min: None,
            max: None,
            description: "",
            depends_on: Some(&["o"]),
            access: Accessor::Boolean {
                get: |_| false,
                set: None,
            },
        },
        Variable {
            name: " l",
            value_reference: 70_000,
            causality: C::Local,
            variability: Va::Fixed,
            initial: Some(Initial::Exact),
            unit: None,
            min: None,
            max: None,
            description: "",
            depends_on: None,
            access: Accessor::Real {
                get: |_| 0.0,
                set: None,
            },
        },
    ];

    impl Variant for Bad {
        const MODEL_IDENTIFIER: &'static str = "Bad";
        const DESCRIPTION: &'static str = "";
        fn variables() -> &'static [Variable<Self>] {
            &BAD_VARIABLES
        }
        fn default_experiment() -> DefaultExperiment {
            DefaultExperiment {
                start_time: 0.0,
                stop_time: 0.0,
                tolerance: 1e-6,
                step_size: 0.1,
            }
        }
        fn documentation_html() -> &'static str {
            ""
        }
        fn setup_experiment(&mut self, _: f64, _: Option<f64>) {}
        fn exit_initialization(&mut self) -> Result<(), String> {
            Ok(())
        }
        fn refresh_outputs(&mut self) {}
        fn do_step(&mut self, _: f64, _: f64) -> Result<(), StepError> {
            Ok(())
        }
    }

    #[test]
    fn validate_reports_every_broken_rule() {
        let errors = crate::xml::validate::<Bad>().unwrap_err().join("\n");
        for expected in [
            "causality Parameter with variability Continuous is illegal",
            "initial Some(Calculated) is illegal",
            "unit 'furlong' is not defined",
            "' l': a Real needs a unit",
            "min 2 > max 1",
            "need a setter",
            "only outputs have depends_on",
            "duplicate name",
            "duplicate value reference 1",
            "only Real variables can be continuous",
            "initial Some(Exact) is illegal for causality Input",
            "causality Output with variability Tunable is illegal",
            "'o': depends_on names 'o', which is not an input",
            "initial Some(Exact) is illegal for causality Local",
            "' l': the name must be non-empty",
            "value reference 70000 is above 65535",
            "the default experiment",
        ] {
            assert!(
                errors.contains(expected),
                "missing {expected:?} in\n{errors}"
            );
        }
    }

    #[test]
    fn documentation_is_a_complete_page() {
        let html = crate::xml::documentation_html::<Lag>(&crate::info::of::<Lag>().guid);
        assert!(html.starts_with("<!DOCTYPE html>") && html.trim_end().ends_with("</html>"));
        assert!(html.contains("<title>TestLag</title>"));
        assert!(html.contains("First-order lag &lt;test&gt; &amp; check"));
        assert!(html.contains("<p>A lag for tests.</p>"));
        assert!(html.contains("<td><code>tau</code></td><td>parameter</td><td>fixed</td><td>Real</td><td>1</td><td>1e-6</td><td>1000000</td><td>s</td><td>time constant</td>"));
        assert!(html.contains("logCalls"));
        assert!(html.contains("Vibration rejection for inertially stabilized double gimbal platform using acceleration feedforward"));
        assert_eq!(html.matches("<tr>").count(), LAG_VARIABLES.len() + 1);
    }

    #[test]
    fn reals_are_written_round_trip_exact() {
        for x in [
            0.1,
            1.0 / 3.0,
            1e-6,
            6.02214076e23,
            -2.5e-300,
            0.005,
            1e15,
            123456.789,
        ] {
            let text = crate::xml::fmt_real(x);
            assert_eq!(
                text.parse::<f64>().unwrap().to_bits(),
                x.to_bits(),
                "{text}"
            );
        }
        assert_eq!(crate::xml::fmt_real(1e-6), "1e-6");
    }

    /// Counts this thread's heap allocations (tests run on parallel threads).
    mod counting {
        use std::alloc::{GlobalAlloc, Layout, System};
        use std::cell::Cell;

        thread_local! { static ALLOCATIONS: Cell<usize> = const { Cell::new(0) }; }

        struct Counting;

        // SAFETY: forwards to the system allocator; the counter is a const-initialized Cell.
        unsafe impl GlobalAlloc for Counting {
            unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
                let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
                // SAFETY: same contract as ours.
                unsafe { System.alloc(layout) }
            }
            unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
                // SAFETY: same contract as ours.
                unsafe { System.dealloc(ptr, layout) }
            }
        }

        #[global_allocator]
        static COUNTING: Counting = Counting;

        pub fn allocations() -> usize {
            ALLOCATIONS.with(Cell::get)
        }
    }

    #[test]
    fn the_hot_path_does_not_allocate() {
        let c = instantiate(&crate::info::of::<Lag>().guid, FMI2_CO_SIMULATION);
        fmi2EnterInitializationMode(c);
        fmi2ExitInitializationMode(c);
        let before = counting::allocations();
        let mut y = [0.0; 2];
        for n in 0..100 {
            let t = f64::from(n) * 0.01;
            assert_eq!(fmi2SetReal(c, &U, 1, &1.0), Fmi2Status::OK);
            assert_eq!(fmi2DoStep(c, t, 0.01, 1), Fmi2Status::OK);
            assert_eq!(
                fmi2GetReal(c, [Y, Y_FF].as_ptr(), 2, y.as_mut_ptr()),
                Fmi2Status::OK
            );
        }
        assert_eq!(counting::allocations(), before);
        drop(std::hint::black_box(Vec::<u8>::with_capacity(1)));
        assert_eq!(counting::allocations(), before + 1, "the counter works");
        fmi2FreeInstance(c);
    }

    #[test]
    fn callback_struct_has_the_c_layout() {
        assert_eq!(
            std::mem::size_of::<Fmi2CallbackFunctions>(),
            5 * std::mem::size_of::<*const ()>()
        );
        assert_eq!(
            std::mem::size_of::<Fmi2Status>(),
            std::mem::size_of::<std::ffi::c_int>()
        );
    }
}
