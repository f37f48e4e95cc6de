//! FMU state: reset, get/set, serialization and refused blobs.

use super::fixtures::*;
use super::*;
use crate::component::{CoSimulation, FmuState, Lifecycle, Values};
use crate::fmi2::*;
use crate::instance::Instance;
use crate::logging::Logger;
use crate::state_table::{Func, Kind, State};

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
