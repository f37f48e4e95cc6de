"""The stepping loop of fmi2.Instance.trace, compiled by numba: per communication step
fmi2SetReal(inputs), fmi2DoStep, fmi2GetReal(outputs), called from machine code through the FMU's
own exported FMI functions (the ctypes function pointers of fmi2.Instance), so that no Python
object is made and no bytecode runs between two calls.

numba calls a ctypes function with a fixed prototype as a plain C call; the loop receives the
pointers as arguments, so one compiled loop serves every FMU and every instance. It is compiled
on its first call (about half a second) and cached beside this file (numba's cache=True; not when
the package runs from a zip, as on the workers of an existing cluster: there each process compiles
it once). fmi2.py imports this module on the first trace, so a process that never steps never
imports numba.
The loop holds no Python object, so it runs without the GIL (nogil): threads of one worker step
their instances at the same time. What the FMU logs during the loop still reaches fmi2.py's
logger callback (ctypes takes the GIL for it).

The loop stops at the first status worse than `accept` and says where: fmi2.Instance.trace turns
that into the same error message as every other call (the call, its status, the FMU's log).
"""

from __future__ import annotations

from pathlib import Path

import numba
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

# Where the loop stopped (the second element of what `run` returns).
DONE, GET_FIRST, SET, STEP, GET = range(5)


@intrinsic
def _as_pointer(typingctx, address):
    """The fmi2Component, an address held as an integer, as the void* the FMI functions take."""
    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], cgutils.voidptr_t)
    return types.voidptr(address), codegen


@numba.njit(nogil=True, cache=Path(__file__).is_file())  # numba caches beside a source file, not in a zip
def run(set_real, do_step, get_real, component, times, steps, vr_in, values, vr_out, trace, read_every, accept):
    """Step the instance `component` for k = 0 .. len(times) - 1 (see fmi2.Instance.trace); fills
    trace in place. Returns (k, where, status): (len(times), DONE, 0) when every call returned a
    status up to accept, else the step k and the call (GET_FIRST, SET, STEP, GET) that did not.

    set_real, do_step, get_real: ctypes functions with the prototypes of fmi2SetReal, fmi2DoStep,
    fmi2GetReal, with void* for every pointer; component: the fmi2Component's address; times,
    steps, values: float64 (values C-contiguous, one row per step); vr_in, vr_out: uint32
    (fmi2ValueReference).
    """
    c = _as_pointer(component)
    n_in, n_out = vr_in.size, vr_out.size
    st = get_real(c, vr_out.ctypes, n_out, trace[0].ctypes)
    if st > accept:
        return 0, GET_FIRST, st
    for k in range(times.size):
        if n_in:
            st = set_real(c, vr_in.ctypes, n_in, values[k].ctypes)
            if st > accept:
                return k, SET, st
        st = do_step(c, times[k], steps[k], 1)
        if st > accept:
            return k, STEP, st
        if (k + 1) % read_every == 0:
            st = get_real(c, vr_out.ctypes, n_out, trace[(k + 1) // read_every].ctypes)
            if st > accept:
                return k, GET, st
    return times.size, DONE, 0


def compile_for(set_real, do_step, get_real) -> None:
    """Compile the loop (or load it from the cache) for these prototypes ahead of the first run:
    the study's workers do it while the cluster starts. The signature is the one fmi2.Instance.trace
    calls with, so that call finds it compiled."""
    vector, matrix = types.float64[::1], types.float64[:, ::1]
    refs, integer = types.uint32[::1], numba.typeof(0)
    run.compile((numba.typeof(set_real), numba.typeof(do_step), numba.typeof(get_real), integer, vector, vector,
                 refs, matrix, refs, matrix, integer, integer))
