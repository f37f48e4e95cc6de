"""FMI 2.0 Co-Simulation through ctypes: one FMU, its instances, and a stepping loop compiled by
numba (stepping.py) that calls the library straight into numpy arrays. The study tool's workers (runner.py) and the test suite
(tests/fmu_helpers.py) drive the FMUs through it.

- `Fmu`: an extracted FMU: its modelDescription (read with fmpy) and a name -> `Var` table.
- `Instance`: one instance of it, made with our own callbacks: what the FMU logs is filed under
  the instance (routed by componentEnvironment), every call returns or checks the raw fmi2Status
  (fmpy's wrappers raise only for status > fmi2Warning), name-based setters and getters, the
  FMU state, and `trace`, the loop fmpy's simulate_fmu runs, as machine code.

fmpy's native logger proxy formats the FMU's printf-style message before it reaches Python. The
proxy keeps ONE target per process; every callbacks struct made here points it at the same
dispatcher, which files each record under the componentEnvironment it came back with.

The status an instance accepts is its `accept` (fmi2OK for the tests, which insist on it;
fmi2Warning for the study tool, as fmpy); a worse one raises `error` with the call, its status
and what the FMU logged.
"""

from __future__ import annotations

import ctypes
import itertools
import math
from ctypes import byref, c_double, c_int, c_size_t, c_uint, c_void_p, create_string_buffer
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)
STATUS_NAMES = {0: "fmi2OK", 1: "fmi2Warning", 2: "fmi2Discard", 3: "fmi2Error", 4: "fmi2Fatal", 5: "fmi2Pending"}

FMI2_CO_SIMULATION = 1
FMI2_DO_STEP_STATUS, FMI2_PENDING_STATUS, FMI2_LAST_SUCCESSFUL_TIME, FMI2_TERMINATED = range(4)


def status_name(status: int) -> str:
    return STATUS_NAMES.get(status, str(status))


class FmiError(Exception):
    """A call returned a status worse than the instance accepts; the message has the call, the
    status and what the FMU logged."""


# --------------------------------------------------------------------------- one FMU

@dataclass
class Var:
    name: str
    vr: int
    type: str
    causality: str
    variability: str
    initial: str | None
    start: object
    unit: str | None
    min: object
    max: object


class Fmu:
    """An extracted FMU (`unzipdir`); `path` is the .fmu file it came from, if known."""

    def __init__(self, unzipdir: Path, path: Path | None = None):
        import fmpy

        self.unzipdir = Path(unzipdir)
        self.path = Path(path) if path is not None else None
        self.md = fmpy.read_model_description(str(self.unzipdir))
        if self.md.coSimulation is None:
            raise FmiError(f"{self.md.modelName} has no Co-Simulation interface")
        self.name = self.path.stem if self.path is not None else self.md.modelName
        self.guid = self.md.guid
        self.model_identifier = self.md.coSimulation.modelIdentifier
        self.vars: dict[str, Var] = {}
        for v in self.md.modelVariables:
            unit = v.unit or (getattr(v.declaredType, "unit", None) if v.declaredType else None)
            self.vars[v.name] = Var(v.name, v.valueReference, v.type, v.causality, v.variability,
                                    v.initial, v.start, unit, v.min, v.max)
        self.binary = self.unzipdir / "binaries" / "linux64" / f"{self.model_identifier}.so"

    def names(self, causality: str) -> list[str]:
        return [n for n, v in self.vars.items() if v.causality == causality]

    @property
    def outputs(self) -> list[str]:
        return self.names("output")

    @property
    def inputs(self) -> list[str]:
        return self.names("input")

    @property
    def real_outputs(self) -> list[str]:
        return [n for n in self.outputs if self.vars[n].type == "Real"]

    def var(self, name: str) -> Var:
        try:
            return self.vars[name]
        except KeyError:
            raise KeyError(f"{self.name} has no variable {name!r}; it has {sorted(self.vars)}") from None


# --------------------------------------------------------------------------- logging

@dataclass
class LogRecord:
    env: int | None
    instance: str | None
    status: int
    category: str | None
    message: str

    def __str__(self):
        return f"[{status_name(self.status)}] {self.instance!r} {self.category!r}: {self.message}"


_ROUTES: dict[int, list[LogRecord]] = {}
UNROUTED: list[LogRecord] = []  # records that came back without a componentEnvironment we gave
_envs = itertools.count(0x6A00, 0x10)
_callback_types = None


def _decode(b):
    return None if b is None else b.decode("utf-8", errors="replace")


def _dispatch(env, instance_name, status, category, message):
    rec = LogRecord(env, _decode(instance_name), status, _decode(category), _decode(message) or "")
    _ROUTES.get(env, UNROUTED).append(rec)


def _c_callbacks():
    """(logger, allocateMemory, freeMemory) as C function pointers, made once per process."""
    global _callback_types
    if _callback_types is None:
        from fmpy import calloc, free
        from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackLoggerTYPE
        _callback_types = (fmi2CallbackLoggerTYPE(_dispatch), fmi2CallbackAllocateMemoryTYPE(calloc),
                           fmi2CallbackFreeMemoryTYPE(free))
    return _callback_types


def make_callbacks(with_logger: bool = True, with_env: bool = True):
    """A fresh fmi2CallbackFunctions; returns (callbacks, records, env).

    records collects what the FMU logs with our componentEnvironment; with_env=False passes a
    NULL componentEnvironment (records then land in UNROUTED); with_logger=False passes a NULL
    logger function pointer.
    """
    from fmpy.fmi2 import fmi2CallbackFunctions
    from fmpy.logging import addLoggerProxy

    logger, alloc, free = _c_callbacks()
    cb = fmi2CallbackFunctions()
    cb.allocateMemory, cb.freeMemory = alloc, free
    records: list[LogRecord] = []
    env = None
    if with_env:
        env = next(_envs)
        cb.componentEnvironment = env
        _ROUTES[env] = records
    if with_logger:
        cb.logger = logger
        addLoggerProxy(byref(cb))  # cb.logger becomes the native formatter; it calls _dispatch
    return cb, records, env


# --------------------------------------------------------------------------- one instance

def _stepping():
    """stepping.py, imported on the first use (it imports numba and compiles the loop)."""
    try:
        from . import stepping
    except ModuleNotFoundError as e:
        if e.name not in ("numba", "llvmlite"):
            raise
        raise ModuleNotFoundError(f"gimbal_sweep's stepping loop needs numba ({e}): pip install numba==0.68.1 "
                                  "(pinned in tests/requirements.txt)", name=e.name) from e
    return stepping


def _raw(dll, name: str, *argtypes):
    """A private ctypes prototype of an FMI function taking raw addresses (fmpy's stay untouched)."""
    f = dll[name]
    f.argtypes = list(argtypes)
    f.restype = c_int
    return f


class Instance:
    """One FMI 2.0 Co-Simulation instance of an Fmu, driven call by call."""

    log_tail = 20  # how many of the latest log records an error message quotes
    log_separator = "\n    "  # between them (the study tool's messages stay on one line: " | ")

    def __init__(self, fmu: Fmu, instance_name: str | None = None, logging_on: bool = False,
                 with_logger: bool = True, with_env: bool = True, instantiate: bool = True,
                 accept: int = OK, error: type[Exception] = FmiError):
        from fmpy.fmi2 import FMU2Slave

        self.fmu = fmu
        self.name = instance_name or fmu.model_identifier
        self.accept = accept
        self.error = error
        self.c = None
        self.freed = False
        self.slave = FMU2Slave(guid=fmu.guid, unzipDirectory=str(fmu.unzipdir),
                               modelIdentifier=fmu.model_identifier, instanceName=self.name)
        self.fn = self.slave._functions  # the ctypes functions, argtypes set by fmpy
        dll, vp, sz = self.slave.dll, c_void_p, c_size_t
        self.get_real_raw = _raw(dll, "fmi2GetReal", vp, vp, sz, vp)
        self.set_real_raw = _raw(dll, "fmi2SetReal", vp, vp, sz, vp)
        self.do_step_raw = _raw(dll, "fmi2DoStep", vp, c_double, c_double, c_int)
        self.callbacks, self.log, self.env = make_callbacks(with_logger, with_env)
        if instantiate:
            self.instantiate(logging_on)

    # -- raw access
    def instantiate_raw(self, guid: str | None = None, resource_uri: str | bytes | None = "default",
                        logging_on: bool = False, name: str | bytes | None = None):
        if resource_uri == "default":
            resource_uri = (self.fmu.unzipdir / "resources").as_uri()
        if isinstance(resource_uri, str):
            resource_uri = resource_uri.encode()
        if name is None:
            name = self.name
        if isinstance(name, str):
            name = name.encode()
        return self.fn["fmi2Instantiate"](name, FMI2_CO_SIMULATION, (guid or self.fmu.guid).encode(),
                                          resource_uri, byref(self.callbacks), 0, 1 if logging_on else 0)

    def instantiate(self, logging_on: bool = False) -> None:
        """fmi2Instantiate (freeing the instance there was); raises `error` when it returns NULL."""
        if self.c:
            self.fn["fmi2FreeInstance"](self.c)
            self.c = None
        c = self.instantiate_raw(logging_on=logging_on)
        if not c:
            raise self.error(f"fmi2Instantiate of {self.fmu.name} returned NULL; log: {self.log_text()}")
        self.c = self.slave.component = c

    def call(self, fname: str, *args) -> int:
        """Raw fmi2 call on this instance: returns the status, never raises."""
        return self.fn[fname](self.c, *args)

    def log_text(self) -> str:
        recs = self.log or UNROUTED
        return self.log_separator.join(str(r) for r in recs[-self.log_tail:]) or "(the FMU logged nothing)"

    def check(self, status: int, what: str):
        if status > self.accept:
            expected = ", expected fmi2OK" if self.accept == OK else ""
            lead = self.log_separator if "\n" in self.log_separator else " "
            raise self.error(f"{self.fmu.name}: {what} returned {status_name(status)}{expected}. "
                             f"Log:{lead}{self.log_text()}")

    # -- lifecycle
    def setup(self, start: float = 0.0, stop: float | None = None, tolerance: float | None = None):
        self.check(self.call("fmi2SetupExperiment", 0 if tolerance is None else 1, tolerance or 0.0,
                             start, 0 if stop is None else 1, 0.0 if stop is None else stop),
                   "fmi2SetupExperiment")

    def enter_init(self):
        self.check(self.call("fmi2EnterInitializationMode"), "fmi2EnterInitializationMode")

    def exit_init(self):
        self.check(self.call("fmi2ExitInitializationMode"), "fmi2ExitInitializationMode")

    def init(self, params: dict | None = None, inputs: dict | None = None, start: float = 0.0,
             stop: float | None = None, tolerance: float | None = None):
        """fmpy's order: setup, parameters in Instantiated, enter, inputs, exit."""
        self.setup(start, stop, tolerance)
        if params:
            self.set(params)
        self.enter_init()
        if inputs:
            self.set(inputs)
        self.exit_init()
        return self

    def step(self, t: float, h: float):
        self.check(self.call("fmi2DoStep", t, h, 1), f"fmi2DoStep({t!r}, {h!r})")

    def try_step(self, t: float, h: float) -> int:
        return self.call("fmi2DoStep", t, h, 1)

    def terminate(self):
        self.check(self.call("fmi2Terminate"), "fmi2Terminate")

    def reset(self):
        self.check(self.call("fmi2Reset"), "fmi2Reset")

    def free(self):
        """Free the instance and unload the library (once)."""
        if not self.freed and self.c:
            self.fn["fmi2FreeInstance"](self.c)
        if not self.freed:
            self.slave.freeLibrary()
            _ROUTES.pop(self.env, None)
        self.c = None
        self.freed = True

    # -- variables
    def _group(self, values: dict):
        groups: dict[str, tuple[list, list]] = {}
        for name, value in values.items():
            v = self.fmu.var(name)
            vrs, vals = groups.setdefault(v.type, ([], []))
            vrs.append(v.vr)
            vals.append(value)
        return groups

    def _set_typed(self, typ: str, vrs: list, vals: list) -> int:
        n = len(vrs)
        vr_arr = (c_uint * n)(*vrs)
        if typ == "Real":
            return self.call("fmi2SetReal", vr_arr, n, (c_double * n)(*vals))
        if typ in ("Integer", "Enumeration"):
            return self.call("fmi2SetInteger", vr_arr, n, (c_int * n)(*[int(x) for x in vals]))
        if typ == "Boolean":
            return self.call("fmi2SetBoolean", vr_arr, n, (c_int * n)(*[1 if x else 0 for x in vals]))
        raise self.error(f"setting a {typ} variable is not supported")

    def try_set(self, values: dict) -> int:
        """Set by name, one call per type; returns the worst status (never raises)."""
        return max([self._set_typed(typ, vrs, vals) for typ, (vrs, vals) in self._group(values).items()],
                   default=OK)

    def set(self, values: dict | None = None, **kw):
        """Set by name, one call per type; raises `error` naming the call and the values refused."""
        values = dict(values or {}, **kw)
        for typ, (vrs, vals) in self._group(values).items():
            named = {n: x for n, x in values.items() if self.fmu.var(n).type == typ}
            fname = "fmi2SetInteger" if typ == "Enumeration" else f"fmi2Set{typ}"
            self.check(self._set_typed(typ, vrs, vals), f"{fname} of {named}")

    def try_get(self, names: Sequence[str]) -> tuple[int, list]:
        out = [None] * len(names)
        worst = OK
        by_type: dict[str, list[int]] = {}
        for i, n in enumerate(names):
            by_type.setdefault(self.fmu.var(n).type, []).append(i)
        for typ, idx in by_type.items():
            k = len(idx)
            vr_arr = (c_uint * k)(*[self.fmu.var(names[i]).vr for i in idx])
            if typ == "Real":
                buf = (c_double * k)()
                st = self.call("fmi2GetReal", vr_arr, k, buf)
            elif typ in ("Integer", "Enumeration"):
                buf = (c_int * k)()
                st = self.call("fmi2GetInteger", vr_arr, k, buf)
            elif typ == "Boolean":
                buf = (c_int * k)()
                st = self.call("fmi2GetBoolean", vr_arr, k, buf)
            else:
                raise self.error(f"getting a {typ} variable is not supported")
            worst = max(worst, st)
            for j, i in enumerate(idx):
                out[i] = bool(buf[j]) if typ == "Boolean" else buf[j]
        return worst, out

    def get(self, *names: str) -> list:
        st, vals = self.try_get(names)
        self.check(st, f"get {names}")
        return vals

    def get1(self, name: str):
        return self.get(name)[0]

    def outputs(self) -> dict:
        names = self.fmu.outputs
        return dict(zip(names, self.get(*names)))

    # -- FMU state
    def get_state(self):
        from fmpy.fmi2 import fmi2FMUstate
        state = fmi2FMUstate()
        self.check(self.call("fmi2GetFMUstate", byref(state)), "fmi2GetFMUstate")
        return state

    def set_state(self, state):
        self.check(self.call("fmi2SetFMUstate", state), "fmi2SetFMUstate")

    def free_state(self, state):
        self.check(self.call("fmi2FreeFMUstate", byref(state)), "fmi2FreeFMUstate")

    def serialize(self, state) -> bytes:
        size = c_size_t()
        self.check(self.call("fmi2SerializedFMUstateSize", state, byref(size)), "fmi2SerializedFMUstateSize")
        buf = create_string_buffer(size.value)
        self.check(self.call("fmi2SerializeFMUstate", state, buf, size), "fmi2SerializeFMUstate")
        return buf.raw

    def try_deserialize(self, blob: bytes):
        from fmpy.fmi2 import fmi2FMUstate
        state = fmi2FMUstate()
        buf = create_string_buffer(blob, len(blob)) if blob else create_string_buffer(1)
        st = self.call("fmi2DeSerializeFMUstate", buf, len(blob), byref(state))
        return st, state

    def deserialize(self, blob: bytes):
        st, state = self.try_deserialize(blob)
        self.check(st, "fmi2DeSerializeFMUstate")
        return state

    # -- the stepping loop
    def compile_trace(self) -> None:
        """Have trace's loop ready now rather than in the first trace (stepping.py compiles it, or
        loads it from numba's cache, when it is imported)."""
        _stepping()

    def trace(self, times: Sequence[float], steps: Sequence[float], inputs: Sequence[str], values: np.ndarray,
              outputs: Sequence[str], read_every: int = 1) -> np.ndarray:
        """For k = 0 .. len(times) - 1: fmi2SetReal(inputs = values[k]); fmi2DoStep(times[k], steps[k]);
        after every read_every-th step fmi2GetReal(outputs). Real variables only.

        values is an (n, len(inputs)) array (read in place when it is C-contiguous float64). Returns an
        (n // read_every + 1, len(outputs)) array: row 0 read before the first step, row r after step
        r * read_every. The loop is machine code (stepping.py, numba) calling the FMU's FMI functions
        straight into the arrays; a status worse than `accept` raises `error` as every call does.
        """
        stepping = _stepping()
        n = len(times)
        assert len(steps) == n and n % read_every == 0, "one step size per time; n a multiple of read_every"
        n_in, n_out = len(inputs), len(outputs)
        values = np.ascontiguousarray(values, dtype=np.float64).reshape(-1, n_in) if n_in else np.empty((n, 0))
        assert not n_in or len(values) >= n, f"{len(values)} rows of input values for {n} steps"
        trace = np.empty((n // read_every + 1, n_out))
        vr_in = np.array([self.fmu.var(x).vr for x in inputs], dtype=np.uint32)
        vr_out = np.array([self.fmu.var(x).vr for x in outputs], dtype=np.uint32)
        ts = np.ascontiguousarray(times, dtype=np.float64)
        address = [ctypes.cast(f, c_void_p).value for f in (self.set_real_raw, self.do_step_raw, self.get_real_raw)]
        k, where, st = stepping.run(*address, self.c, ts,
                                    np.ascontiguousarray(steps, dtype=np.float64), vr_in, values, vr_out,
                                    trace, read_every, self.accept)
        if where == stepping.GET_FIRST:
            self.check(st, "fmi2GetReal before the first step")
        elif where == stepping.SET:
            self.check(st, f"fmi2SetReal of {list(inputs)} at t = {float(ts[k])!r}")
        elif where == stepping.STEP:
            last = c_double(math.nan)
            self.fn["fmi2GetRealStatus"](self.c, FMI2_LAST_SUCCESSFUL_TIME, byref(last))
            self.check(st, f"fmi2DoStep(t = {float(ts[k])!r}, h = {float(steps[k])!r}) "
                           f"(last successful time {last.value!r})")
        elif where == stepping.GET:
            self.check(st, f"fmi2GetReal after the step from t = {float(ts[k])!r}")
        return trace

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.free()
