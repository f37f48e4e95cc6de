//! THE state table: the states of the FMI 2.0 Co-Simulation and Model Exchange state
//! machines, the functions that act on an instance, and in which states each is allowed. Data
//! only: the instance (`crate::instance`) consults it before every call.

use serde::{Deserialize, Serialize};

/// The states of the FMI 2.0 Co-Simulation (spec section 4.2.4) and Model Exchange (3.2.3)
/// state machines this layer can reach. `fmi2DoStep` completes before it returns, so stepInProgress and stepCanceled never
/// occur; no instance can corrupt another, so a failure never warrants fmiFatal's "all
/// instances are lost".
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum State {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    /// Model Exchange only.
    EventMode,
    /// Model Exchange only.
    ContinuousTimeMode,
    Terminated,
    Error,
}

/// Declares [`Func`] and, for the tests, the lists of its Co-Simulation and Model Exchange
/// functions from one list of names.
macro_rules! functions {
    (co_simulation: [$($c:ident,)*] model_exchange_only: [$($m:ident,)*]) => {
        /// The FMI functions that act on an instance, for the state table and messages.
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub enum Func {
            $($c,)*
            $($m,)*
        }

        impl Func {
            /// Every function of a Co-Simulation FMU.
            #[cfg(test)]
            pub const ALL: &'static [Func] = &[$(Func::$c),*];
            /// The ten functions only Model Exchange has.
            #[cfg(test)]
            pub const MODEL_EXCHANGE: &'static [Func] = &[$(Func::$m),*];
        }
    };
}

functions! {
    co_simulation: [
        SetDebugLogging,
        SetupExperiment,
        EnterInitializationMode,
        ExitInitializationMode,
        Terminate,
        Reset,
        GetReal,
        GetInteger,
        GetBoolean,
        GetString,
        SetReal,
        SetInteger,
        SetBoolean,
        SetString,
        GetFMUstate,
        SetFMUstate,
        FreeFMUstate,
        SerializedFMUstateSize,
        SerializeFMUstate,
        DeSerializeFMUstate,
        GetDirectionalDerivative,
        SetRealInputDerivatives,
        GetRealOutputDerivatives,
        DoStep,
        CancelStep,
        GetStatus,
        GetRealStatus,
        GetIntegerStatus,
        GetBooleanStatus,
        GetStringStatus,
    ]
    model_exchange_only: [
        EnterEventMode,
        NewDiscreteStates,
        EnterContinuousTimeMode,
        CompletedIntegratorStep,
        SetTime,
        SetContinuousStates,
        GetDerivatives,
        GetEventIndicators,
        GetContinuousStates,
        GetNominalsOfContinuousStates,
    ]
}

impl Func {
    /// The C name, e.g. `"fmi2DoStep"`.
    pub fn name(self) -> String {
        format!("fmi2{self:?}")
    }

    /// THE state table: the states in which the function may be called (FMI 2.0.4, 4.2.4).
    pub fn allowed_in(self) -> &'static [State] {
        use Func::*;
        use State::*;
        const EVERY: &[State] = &[
            Instantiated,
            InitializationMode,
            StepComplete,
            StepFailed,
            Terminated,
            Error,
        ];
        const READ: &[State] = &[
            InitializationMode,
            StepComplete,
            StepFailed,
            Terminated,
            Error,
        ];
        const WRITE: &[State] = &[Instantiated, InitializationMode, StepComplete];
        match self {
            SetDebugLogging
            | Reset
            | GetFMUstate
            | SetFMUstate
            | FreeFMUstate
            | SerializedFMUstateSize
            | SerializeFMUstate
            | DeSerializeFMUstate => EVERY,
            SetupExperiment | EnterInitializationMode => &[Instantiated],
            ExitInitializationMode => &[InitializationMode],
            Terminate => &[StepComplete, StepFailed],
            GetReal | GetInteger | GetBoolean | GetString | GetDirectionalDerivative => READ,
            SetReal | SetInteger | SetBoolean | SetString | SetRealInputDerivatives => WRITE,
            GetRealOutputDerivatives => &[StepComplete, StepFailed, Terminated, Error],
            DoStep => &[StepComplete],
            CancelStep => &[],
            GetStatus | GetRealStatus | GetIntegerStatus | GetBooleanStatus | GetStringStatus => {
                &[StepComplete, StepFailed, Terminated]
            }
            EnterEventMode
            | NewDiscreteStates
            | EnterContinuousTimeMode
            | CompletedIntegratorStep
            | SetTime
            | SetContinuousStates
            | GetDerivatives
            | GetEventIndicators
            | GetContinuousStates
            | GetNominalsOfContinuousStates => &[],
        }
    }

    /// THE Model Exchange state table (FMI 2.0.4, 3.2.3). The only events are time events
    /// (the sampled FMUs' t_k), executed by fmi2NewDiscreteStates in Event Mode; the instance
    /// refuses the mode changes, the discrete update and fmi2CompletedIntegratorStep past an
    /// unexecuted time event, and fmi2Terminate there warns (`crate::instance`).
    pub fn allowed_in_model_exchange(self) -> &'static [State] {
        use Func::*;
        use State::*;
        const EVERY: &[State] = &[
            Instantiated,
            InitializationMode,
            EventMode,
            ContinuousTimeMode,
            Terminated,
            Error,
        ];
        const READ: &[State] = &[
            InitializationMode,
            EventMode,
            ContinuousTimeMode,
            Terminated,
            Error,
        ];
        const WRITE: &[State] = &[
            Instantiated,
            InitializationMode,
            EventMode,
            ContinuousTimeMode,
        ];
        match self {
            SetDebugLogging
            | Reset
            | GetFMUstate
            | SetFMUstate
            | FreeFMUstate
            | SerializedFMUstateSize
            | SerializeFMUstate
            | DeSerializeFMUstate => EVERY,
            SetupExperiment | EnterInitializationMode => &[Instantiated],
            ExitInitializationMode => &[InitializationMode],
            Terminate => &[EventMode, ContinuousTimeMode],
            GetReal
            | GetInteger
            | GetBoolean
            | GetString
            | GetDirectionalDerivative
            | GetDerivatives
            | GetEventIndicators
            | GetContinuousStates => READ,
            GetNominalsOfContinuousStates => &[
                Instantiated,
                EventMode,
                ContinuousTimeMode,
                Terminated,
                Error,
            ],
            SetReal | SetInteger | SetBoolean | SetString => WRITE,
            EnterEventMode => &[EventMode, ContinuousTimeMode],
            NewDiscreteStates | EnterContinuousTimeMode => &[EventMode],
            SetTime => &[EventMode, ContinuousTimeMode],
            CompletedIntegratorStep | SetContinuousStates => &[ContinuousTimeMode],
            SetRealInputDerivatives
            | GetRealOutputDerivatives
            | DoStep
            | CancelStep
            | GetStatus
            | GetRealStatus
            | GetIntegerStatus
            | GetBooleanStatus
            | GetStringStatus => &[],
        }
    }
}

/// Which interface an instance was instantiated for (`fmuType` of fmi2Instantiate).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Kind {
    CoSimulation,
    ModelExchange,
}
