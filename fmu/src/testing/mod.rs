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

    const DEFAULT_EXPERIMENT: DefaultExperiment = DefaultExperiment {
        start_time: 0.0,
        stop_time: 10.0,
        tolerance: 1e-6,
        step_size: 0.005,
    };

    const DOCUMENTATION_HTML: &'static str = "<p>A lag for tests.</p>";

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
    const DEFAULT_EXPERIMENT: DefaultExperiment = Lag::DEFAULT_EXPERIMENT;
    const DOCUMENTATION_HTML: &'static str = "";
    fn setup_experiment(&mut self, _: f64, _: Option<f64>) {}
    fn exit_initialization(&mut self) -> Result<(), String> {
        Ok(())
    }
    fn refresh_outputs(&mut self) {}
    fn do_step(&mut self, _: f64, _: f64) -> Result<(), StepError> {
        Ok(())
    }
}

mod c_abi;
mod description;
mod fixtures;
mod fmu_state;
mod lifecycle;
