"""The worker side: one FMU extracted once, one instance reset for every run, a tight stepping loop.

`FmuRunner(fmu_bytes)` unzips the FMU (given as bytes: workers share no file system with the
client) into a private temporary folder, loads its library through fmpy's FMU2Slave and
instantiates it once. `run(settings, scenario)` then does, per run:

    fmi2Reset (the freshly instantiated state: every variable back at its start value)
    fmi2SetupExperiment(0, stop_time) -> settings set in Instantiated -> fmi2EnterInitializationMode
    -> the carrier inputs at t_0 -> fmi2ExitInitializationMode
    for k: fmi2SetReal(carrier inputs at t_k); fmi2DoStep(t_k, t_k+1 - t_k); fmi2GetReal(TRACE)

(fmpy's simulate_fmu makes the same calls in the same order, so a run equals a simulate_fmu run).
The loop calls the library's functions through ctypes with raw addresses into numpy arrays: no
Python object per value, and fmpy's exception wrapper is bypassed for speed (each status is
checked here).

A run that the FMU refuses (fmi2Error from a setter or at ExitInitializationMode, fmi2Discard
from a step, ...) comes back as {"status": "failed", "message": ...} with what the FMU logged;
the instance is reset (or, if even fmi2Reset fails, instantiated anew) for the next run.
"""

from __future__ import annotations

import io
import itertools
import math
from pathlib import Path
import shutil
import tempfile
import time
import zipfile
from ctypes import byref, c_double, c_int, c_size_t, c_uint, c_void_p

import numpy as np

from . import metrics as m
from . import scenario as sc

STATUS = ("fmi2OK", "fmi2Warning", "fmi2Discard", "fmi2Error", "fmi2Fatal", "fmi2Pending")
FMI2_LAST_SUCCESSFUL_TIME = 2


class RunFailed(Exception):
    """The FMU refused a call of this run; the message has the call, its status and the FMU's log."""


# fmpy's native logger proxy (which formats the FMU's printf-style message) keeps one Python
# target per process; records are filed by the componentEnvironment each instance passes.
_LOGS: dict[int, list[str]] = {}
_logger = None


def _callbacks(env: int):
    global _logger
    from fmpy import calloc, free
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                           fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
    from fmpy.logging import addLoggerProxy

    if _logger is None:
        def log(env_, instance, status, category, message):
            text = message.decode("utf-8", "replace") if message else ""
            _LOGS.setdefault(env_ or 0, []).append(f"[{STATUS[status] if 0 <= status < 6 else status}] {text}")
        _logger = (fmi2CallbackLoggerTYPE(log), fmi2CallbackAllocateMemoryTYPE(calloc),
                   fmi2CallbackFreeMemoryTYPE(free))
    cb = fmi2CallbackFunctions()
    cb.logger, cb.allocateMemory, cb.freeMemory = _logger
    cb.componentEnvironment = env
    addLoggerProxy(byref(cb))
    return cb


def _raw(dll, name: str, *argtypes):
    """A private ctypes prototype of an FMI function (fmpy's own stay untouched)."""
    f = dll[name]
    f.argtypes = list(argtypes)
    f.restype = c_int
    return f


class FmuRunner:
    """One extracted FMU and one reusable Co-Simulation instance of it."""

    _envs = itertools.count(0x5E01)  # componentEnvironment values, one per runner of this process

    def __init__(self, fmu_bytes: bytes):
        from fmpy import read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.dir = tempfile.mkdtemp(prefix="gimbal-sweep-")
        self.c = None
        self.slave = None
        self.env = next(FmuRunner._envs)
        self.log = _LOGS.setdefault(self.env, [])
        try:
            with zipfile.ZipFile(io.BytesIO(fmu_bytes)) as z:
                z.extractall(self.dir)
            md = read_model_description(self.dir)
            if md.coSimulation is None:
                raise RunFailed(f"{md.modelName} has no Co-Simulation interface")
            self.model_name = md.modelName
            self.vars = {v.name: v for v in md.modelVariables}
            missing = [n for n in m.TRACE if n not in self.vars]
            if missing:
                raise RunFailed(f"{md.modelName} lacks the outputs {missing}: the study tool drives "
                                "GimbalClosedLoop.fmu")
            self.defaults = {n: v.start for n, v in self.vars.items()}
            self.slave = FMU2Slave(guid=md.guid, unzipDirectory=self.dir,
                                   modelIdentifier=md.coSimulation.modelIdentifier,
                                   instanceName="gimbal_sweep")
            dll = self.slave.dll
            vp, sz = c_void_p, c_size_t
            self._get_real = _raw(dll, "fmi2GetReal", vp, vp, sz, vp)
            self._set_real = _raw(dll, "fmi2SetReal", vp, vp, sz, vp)
            self._do_step = _raw(dll, "fmi2DoStep", vp, c_double, c_double, c_int)
            self._setters = {"Real": (self._set_real, c_double, float),
                             "Integer": (_raw(dll, "fmi2SetInteger", vp, vp, sz, vp), c_int, int),
                             "Boolean": (_raw(dll, "fmi2SetBoolean", vp, vp, sz, vp), c_int,
                                         lambda x: 1 if x else 0)}
            self._fn = self.slave._functions
            self._trace_vr = (c_uint * len(m.TRACE))(*[self.vars[n].valueReference for n in m.TRACE])
            self.callbacks = _callbacks(self.env)
            self.instantiations = 0
            self._instantiate()
        except BaseException:
            self.close()
            raise
        self.fresh = True

    # -- lifecycle of the one instance
    def _instantiate(self) -> None:
        from fmpy.fmi2 import fmi2CoSimulation
        if self.c:
            self._fn["fmi2FreeInstance"](self.c)
            self.c = None
        resources = Path(self.dir, "resources").as_uri().encode()
        c = self._fn["fmi2Instantiate"](b"gimbal_sweep", fmi2CoSimulation, self.slave.guid.encode(),
                                        resources, byref(self.callbacks), 0, 0)
        if not c:
            raise RunFailed(f"fmi2Instantiate of {self.model_name} returned NULL: {self._log_text()}")
        self.c = c
        self.instantiations += 1

    def _log_text(self) -> str:
        return " | ".join(self.log[-5:]) or "(the FMU logged nothing)"

    def _check(self, status: int, what: str) -> None:
        if status > 1:  # fmi2Warning passes, as in fmpy
            raise RunFailed(f"{what} returned {STATUS[status] if status < 6 else status}: {self._log_text()}")

    def _fresh_instance(self) -> None:
        """The instance as just instantiated: fmi2Reset, or a new instance if reset fails."""
        if self.fresh:
            return
        if self._fn["fmi2Reset"](self.c) != 0:
            self._instantiate()
        self.fresh = True

    def _set(self, settings: dict) -> None:
        by_type: dict[str, tuple[list, list]] = {}
        for name, value in settings.items():
            v = self.vars[name]
            vrs, vals = by_type.setdefault(v.type, ([], []))
            vrs.append(v.valueReference)
            vals.append(value)
        for typ, (vrs, vals) in by_type.items():
            fn, ctype, conv = self._setters[typ]
            n = len(vrs)
            st = fn(self.c, (c_uint * n)(*vrs), n, (ctype * n)(*[conv(x) for x in vals]))
            self._check(st, f"fmi2Set{typ} of {n} value(s)")

    # -- one run
    def run(self, settings: dict, scn: dict) -> dict:
        """Run one configuration: settings (name -> value, parameters and constant inputs) on the
        scenario scn; returns the metrics, status, message and timings."""
        t_start = time.perf_counter()
        self.log.clear()
        try:
            self._fresh_instance()
            self.fresh = False
            t = sc.times(scn)
            sig = sc.signals(scn, t)
            stop = float(t[-1])
            self._check(self._fn["fmi2SetupExperiment"](self.c, 0, 0.0, 0.0, 1, stop), "fmi2SetupExperiment")
            self._set(settings)
            self._check(self._fn["fmi2EnterInitializationMode"](self.c), "fmi2EnterInitializationMode")
            names = list(sig)
            inputs = np.ascontiguousarray(np.column_stack([sig[n] for n in names]), dtype=np.float64)
            self._set({n: float(inputs[0, j]) for j, n in enumerate(names)})
            self._check(self._fn["fmi2ExitInitializationMode"](self.c), "fmi2ExitInitializationMode")
            t_init = time.perf_counter()
            trace = self._loop(t, names, inputs)
            t_loop = time.perf_counter()
            u_max = float(settings.get("u_max", self.defaults["u_max"]))
            out = m.run_metrics(t, trace, float(settings.get("omega_el_ref", self.defaults["omega_el_ref"])),
                                float(settings.get("omega_az_ref", self.defaults["omega_az_ref"])),
                                scn["settle"], u_max, scn["step"])
            status, message = "ok", ""
        except RunFailed as e:
            out = {k: math.nan for k in m.COLUMNS}
            status, message = "failed", str(e)
            t_init = t_loop = time.perf_counter()
        t_end = time.perf_counter()
        return {"status": status, "message": message, **out, "init_s": t_init - t_start,
                "loop_s": t_loop - t_init, "metrics_s": t_end - t_loop}

    def _loop(self, t: np.ndarray, names: list[str], inputs: np.ndarray) -> np.ndarray:
        n = len(t) - 1
        n_in = len(names)
        n_out = len(m.TRACE)
        trace = np.empty((n + 1, n_out))
        vr_in = (c_uint * n_in)(*[self.vars[x].valueReference for x in names])
        c, vr_out = self.c, self._trace_vr
        get, put, step = self._get_real, self._set_real, self._do_step
        in0, in_stride = inputs.ctypes.data, 8 * n_in
        out0, out_stride = trace.ctypes.data, 8 * n_out
        ts = t.tolist()
        self._check(get(c, vr_out, n_out, out0), "fmi2GetReal after initialization")
        for k in range(n):
            tk = ts[k]
            st = put(c, vr_in, n_in, in0 + k * in_stride)
            if st > 1:
                self._check(st, f"fmi2SetReal of {names} at t = {tk!r}")
            st = step(c, tk, ts[k + 1] - tk, 1)
            if st > 1:
                last = c_double(math.nan)
                self._fn["fmi2GetRealStatus"](c, FMI2_LAST_SUCCESSFUL_TIME, byref(last))
                self._check(st, f"fmi2DoStep(t = {tk!r}, h = {ts[k + 1] - tk!r}) "
                                f"(last successful time {last.value!r})")
            st = get(c, vr_out, n_out, out0 + (k + 1) * out_stride)
            if st > 1:
                self._check(st, f"fmi2GetReal at t = {ts[k + 1]!r}")
        return trace

    def close(self) -> None:
        """Free the instance, unload the library, delete the extracted FMU."""
        if self.c:
            self._fn["fmi2FreeInstance"](self.c)
            self.c = None
        if self.slave is not None:
            self.slave.freeLibrary()
            self.slave = None
        _LOGS.pop(self.env, None)
        shutil.rmtree(self.dir, ignore_errors=True)
