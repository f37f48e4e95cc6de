"""The stepping loop of fmi2.Instance.trace, compiled by numba: per communication step
fmi2SetReal(inputs), fmi2DoStep, fmi2GetReal(outputs), called from machine code at the FMU's own
exported FMI functions, so that no Python object is made and no bytecode runs between two calls.

The loop receives the functions' addresses (and the instance's) as integers and calls them as C
functions of the standard's prototypes (fmi2FunctionTypes.h; pointers and size_t as 64-bit
integers, as on the platforms the FMUs are built for), so one compiled loop serves every FMU and
every instance. It is compiled when this module is imported, for the one signature
fmi2.Instance.trace calls it with (about half a second), and cached beside this file (numba's
cache=True; not when the package runs from a zip, as on the workers of an existing cluster: there
each process compiles it once). fmi2.py imports this module on the first trace, so a process that
never steps never imports numba; a study's LocalCluster workers have it imported before they start
(cluster.py). The loop holds no Python object and runs without the GIL (nogil): threads of one
worker step their instances at the same time; what the FMU logs meanwhile still reaches fmi2.py's
logger callback (ctypes takes the GIL for it).

The loop stops at the first status worse than `accept` and says where: fmi2.Instance.trace turns
that into the same error message as every other call (the call, its status, the FMU's log).
"""

from __future__ import annotations

from pathlib import Path

import numba
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

# Where the loop stopped (the second element of what `run` returns).
DONE, GET_FIRST, SET, STEP, GET = range(5)

_I32, _I64, _VOID_P = ir.IntType(32), ir.IntType(64), ir.IntType(8).as_pointer()
# fmi2Status fmi2SetReal / fmi2GetReal(fmi2Component, const fmi2ValueReference[], size_t, fmi2Real[])
_SET_GET_REAL = ir.FunctionType(_I32, [_VOID_P, _VOID_P, _I64, _VOID_P])
# fmi2Status fmi2DoStep(fmi2Component, fmi2Real t, fmi2Real h, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
_DO_STEP = ir.FunctionType(_I32, [_VOID_P, ir.DoubleType(), ir.DoubleType(), _I32])


@intrinsic
def _set_get_real(typingctx, function, component, vrs, n, values):
    """fmi2SetReal or fmi2GetReal at the address `function`; every pointer given as an address."""
    def codegen(context, builder, signature, args):
        f, c, vr, count, buf = args
        return builder.call(builder.inttoptr(f, _SET_GET_REAL.as_pointer()),
                            [builder.inttoptr(c, _VOID_P), builder.inttoptr(vr, _VOID_P), count,
                             builder.inttoptr(buf, _VOID_P)])
    return types.int32(function, component, vrs, n, values), codegen


@intrinsic
def _do_step(typingctx, function, component, t, h):
    """fmi2DoStep(component, t, h, fmi2True) at the address `function`."""
    def codegen(context, builder, signature, args):
        f, c, tk, hk = args
        return builder.call(builder.inttoptr(f, _DO_STEP.as_pointer()),
                            [builder.inttoptr(c, _VOID_P), tk, hk, ir.Constant(_I32, 1)])
    return types.int32(function, component, t, h), codegen


_VECTOR, _MATRIX, _REFS, _INT = types.float64[::1], types.float64[:, ::1], types.uint32[::1], types.int64
SIGNATURE = types.Tuple((_INT, _INT, types.int32))(_INT, _INT, _INT, _INT, _VECTOR, _VECTOR, _REFS, _MATRIX, _REFS,
                                                   _MATRIX, _INT, _INT)


# Compiled when imported (numba caches beside a source file, not inside a zip).
@numba.njit(SIGNATURE, nogil=True, cache=Path(__file__).is_file())
def run(set_real, do_step, get_real, component, times, steps, vr_in, values, vr_out, trace, read_every, accept):
    """Step the instance `component` for k = 0 .. len(times) - 1 (see fmi2.Instance.trace); fills
    trace in place. Returns (k, where, status): (len(times), DONE, 0) when every call returned a
    status up to accept, else the step k and the call (GET_FIRST, SET, STEP, GET) that did not.

    set_real, do_step, get_real: the addresses of the FMU's fmi2SetReal, fmi2DoStep, fmi2GetReal;
    component: the fmi2Component's; times, steps, values: float64 (values C-contiguous, one row
    per step); vr_in, vr_out: uint32 (fmi2ValueReference).
    """
    n_in, n_out = vr_in.size, vr_out.size
    vr_in_p, vr_out_p = vr_in.ctypes.data, vr_out.ctypes.data
    values_p, trace_p = values.ctypes.data, trace.ctypes.data
    st = _set_get_real(get_real, component, vr_out_p, n_out, trace_p)
    if st > accept:
        return 0, GET_FIRST, st
    for k in range(times.size):
        if n_in:
            st = _set_get_real(set_real, component, vr_in_p, n_in, values_p + 8 * n_in * k)
            if st > accept:
                return k, SET, st
        st = _do_step(do_step, component, times[k], steps[k])
        if st > accept:
            return k, STEP, st
        if (k + 1) % read_every == 0:
            st = _set_get_real(get_real, component, vr_out_p, n_out, trace_p + 8 * n_out * ((k + 1) // read_every))
            if st > accept:
                return k, GET, st
    return times.size, DONE, 0
