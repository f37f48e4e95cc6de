//! The exported C functions: lifecycle through the ABI, panics, independence of instances, the hot path's allocations, the callbacks struct layout.

use std::ptr;

use super::fixtures::*;
use super::*;
use crate::component::{CoSimulation, Values};
use crate::fmi2::*;
use crate::fmi2Instantiate;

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
