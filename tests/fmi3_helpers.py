"""Helpers for driving the FMI 3.0 gimbal FMUs call by call with raw ctypes (the FMI 2.0 ones
are in fmu_helpers.py).

- `Fmu3Info`: one FMI 3.0 FMU file (GIMBAL_FMU_DIR/fmi3/<id>.fmu), extracted once, with its
  modelDescription read by fmpy and the library loaded with every fmi3 function's C prototype
  declared here from fmi3FunctionTypes.h (not taken from fmpy, so its wrappers cannot hide a
  status: every call returns the raw fmi3Status).
- `Sim3`: one instance (Co-Simulation or Model Exchange) with a logger that files each message
  under the instanceEnvironment it came back with, name-based get/set and a stepping loop.
"""

from __future__ import annotations

import ctypes
from ctypes import (CFUNCTYPE, POINTER, byref, c_bool, c_char_p, c_double, c_int, c_size_t,
                    c_uint32, c_uint8, c_void_p)
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

import fmpy

from fmu_helpers import FMU_DIR

FMI3_DIR = FMU_DIR / "fmi3"
OK, WARNING, DISCARD, ERROR, FATAL = range(5)
STATUS_NAMES = {0: "fmi3OK", 1: "fmi3Warning", 2: "fmi3Discard", 3: "fmi3Error", 4: "fmi3Fatal"}

# fmi3Boolean is C bool; received and passed as one byte.
fmi3Boolean = c_bool
fmi3LogMessageCallback = CFUNCTYPE(None, c_void_p, c_int, c_char_p, c_char_p)
_VR = POINTER(c_uint32)
_I = c_void_p  # fmi3Instance

# name: (restype, argtypes), from fmi3FunctionTypes.h
PROTOTYPES = {
    "fmi3GetVersion": (c_char_p, []),
    "fmi3InstantiateCoSimulation": (c_void_p, [c_char_p, c_char_p, c_char_p, fmi3Boolean, fmi3Boolean,
                                               fmi3Boolean, fmi3Boolean, _VR, c_size_t, c_void_p,
                                               fmi3LogMessageCallback, c_void_p]),
    "fmi3InstantiateModelExchange": (c_void_p, [c_char_p, c_char_p, c_char_p, fmi3Boolean, fmi3Boolean,
                                                c_void_p, fmi3LogMessageCallback]),
    "fmi3InstantiateScheduledExecution": (c_void_p, [c_char_p, c_char_p, c_char_p, fmi3Boolean, fmi3Boolean,
                                                     c_void_p, fmi3LogMessageCallback, c_void_p, c_void_p,
                                                     c_void_p]),
    "fmi3FreeInstance": (None, [_I]),
    "fmi3SetDebugLogging": (c_int, [_I, fmi3Boolean, c_size_t, POINTER(c_char_p)]),
    "fmi3EnterInitializationMode": (c_int, [_I, fmi3Boolean, c_double, c_double, fmi3Boolean, c_double]),
    "fmi3ExitInitializationMode": (c_int, [_I]),
    "fmi3EnterEventMode": (c_int, [_I]),
    "fmi3Terminate": (c_int, [_I]),
    "fmi3Reset": (c_int, [_I]),
    "fmi3GetFloat64": (c_int, [_I, _VR, c_size_t, POINTER(c_double), c_size_t]),
    "fmi3SetFloat64": (c_int, [_I, _VR, c_size_t, POINTER(c_double), c_size_t]),
    "fmi3GetInt32": (c_int, [_I, _VR, c_size_t, POINTER(ctypes.c_int32), c_size_t]),
    "fmi3SetInt32": (c_int, [_I, _VR, c_size_t, POINTER(ctypes.c_int32), c_size_t]),
    "fmi3GetBoolean": (c_int, [_I, _VR, c_size_t, POINTER(fmi3Boolean), c_size_t]),
    "fmi3SetBoolean": (c_int, [_I, _VR, c_size_t, POINTER(fmi3Boolean), c_size_t]),
    "fmi3GetFloat32": (c_int, [_I, _VR, c_size_t, POINTER(ctypes.c_float), c_size_t]),
    "fmi3GetInt64": (c_int, [_I, _VR, c_size_t, POINTER(ctypes.c_int64), c_size_t]),
    "fmi3GetString": (c_int, [_I, _VR, c_size_t, POINTER(c_char_p), c_size_t]),
    "fmi3GetClock": (c_int, [_I, _VR, c_size_t, POINTER(fmi3Boolean)]),
    "fmi3GetFMUState": (c_int, [_I, POINTER(c_void_p)]),
    "fmi3SetFMUState": (c_int, [_I, c_void_p]),
    "fmi3FreeFMUState": (c_int, [_I, POINTER(c_void_p)]),
    "fmi3SerializedFMUStateSize": (c_int, [_I, c_void_p, POINTER(c_size_t)]),
    "fmi3SerializeFMUState": (c_int, [_I, c_void_p, POINTER(c_uint8), c_size_t]),
    "fmi3DeserializeFMUState": (c_int, [_I, POINTER(c_uint8), c_size_t, POINTER(c_void_p)]),
    "fmi3GetDirectionalDerivative": (c_int, [_I, _VR, c_size_t, _VR, c_size_t, POINTER(c_double), c_size_t,
                                             POINTER(c_double), c_size_t]),
    "fmi3GetAdjointDerivative": (c_int, [_I, _VR, c_size_t, _VR, c_size_t, POINTER(c_double), c_size_t,
                                         POINTER(c_double), c_size_t]),
    "fmi3EnterConfigurationMode": (c_int, [_I]),
    "fmi3UpdateDiscreteStates": (c_int, [_I] + [POINTER(fmi3Boolean)] * 5 + [POINTER(c_double)]),
    "fmi3EnterContinuousTimeMode": (c_int, [_I]),
    "fmi3CompletedIntegratorStep": (c_int, [_I, fmi3Boolean, POINTER(fmi3Boolean), POINTER(fmi3Boolean)]),
    "fmi3SetTime": (c_int, [_I, c_double]),
    "fmi3SetContinuousStates": (c_int, [_I, POINTER(c_double), c_size_t]),
    "fmi3GetContinuousStateDerivatives": (c_int, [_I, POINTER(c_double), c_size_t]),
    "fmi3GetContinuousStates": (c_int, [_I, POINTER(c_double), c_size_t]),
    "fmi3GetNumberOfContinuousStates": (c_int, [_I, POINTER(c_size_t)]),
    "fmi3GetNumberOfEventIndicators": (c_int, [_I, POINTER(c_size_t)]),
    "fmi3EnterStepMode": (c_int, [_I]),
    "fmi3DoStep": (c_int, [_I, c_double, c_double, fmi3Boolean, POINTER(fmi3Boolean), POINTER(fmi3Boolean),
                           POINTER(fmi3Boolean), POINTER(c_double)]),
}


@dataclass
class LogRecord3:
    env: int | None
    status: int
    category: str | None
    message: str

    def __str__(self):
        return f"[{STATUS_NAMES.get(self.status, self.status)}] {self.category!r}: {self.message}"


_ROUTES: dict[int, list[LogRecord3]] = {}
UNROUTED: list[LogRecord3] = []
_next_env = [0x7A00]


def _decode(b):
    return None if b is None else b.decode("utf-8", errors="replace")


@fmi3LogMessageCallback
def _dispatch(env, status, category, message):
    _ROUTES.get(env, UNROUTED).append(LogRecord3(env, status, _decode(category), _decode(message) or ""))


def fmu3_path(name: str) -> Path:
    return FMI3_DIR / f"{name}.fmu"


class Fmu3Info:
    """An FMI 3.0 FMU file, extracted once; its library loaded with the prototypes above."""

    def __init__(self, path: Path, unzip_root: Path):
        self.path = Path(path)
        self.name = self.path.stem
        self.unzipdir = Path(fmpy.extract(str(self.path), unzipdir=str(unzip_root / f"fmi3-{self.name}")))
        self.md = fmpy.read_model_description(str(self.path), validate=True)
        self.token = self.md.instantiationToken
        self.model_identifier = self.md.coSimulation.modelIdentifier
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.binary = self.unzipdir / "binaries" / "x86_64-linux" / f"{self.model_identifier}.so"
        self.lib = ctypes.CDLL(str(self.binary))
        self.fn = {}
        for name, (restype, argtypes) in PROTOTYPES.items():
            f = getattr(self.lib, name)
            f.restype, f.argtypes = restype, argtypes
            self.fn[name] = f

    def vr(self, name: str) -> int:
        try:
            return self.vars[name].valueReference
        except KeyError:
            raise AssertionError(f"{self.name} has no variable {name!r}") from None


def _vrs(vrs: Sequence[int]):
    return (c_uint32 * len(vrs))(*vrs)


class Sim3:
    """One FMI 3.0 instance; every call returns the raw status, `check` insists on fmi3OK."""

    def __init__(self, info: Fmu3Info, model_exchange: bool = False, logging_on: bool = False,
                 token: str | None = None, event_mode_used: bool = False, with_logger: bool = True):
        self.info = info
        self.fn = info.fn
        self.log: list[LogRecord3] = []
        _next_env[0] += 0x10
        self.env = _next_env[0]
        _ROUTES[self.env] = self.log
        logger = _dispatch if with_logger else fmi3LogMessageCallback()
        token = (token if token is not None else info.token).encode()
        resources = (info.unzipdir / "resources").as_uri().encode()
        name = info.model_identifier.encode()
        if model_exchange:
            self.c = self.fn["fmi3InstantiateModelExchange"](name, token, resources, False, logging_on,
                                                             self.env, logger)
        else:
            self.c = self.fn["fmi3InstantiateCoSimulation"](name, token, resources, False, logging_on,
                                                            event_mode_used, False, None, 0, self.env,
                                                            logger, None)

    def log_text(self) -> str:
        return "\n".join(str(r) for r in self.log)

    def check(self, status: int, what: str):
        if status != OK:
            raise AssertionError(f"{what} returned {STATUS_NAMES.get(status, status)}; log:\n{self.log_text()}")

    def call(self, fname: str, *args) -> int:
        return self.fn[fname](self.c, *args)

    def init(self, params: dict | None = None, start: float = 0.0, stop: float | None = None,
             tolerance: float | None = None):
        self.set(params or {})
        self.check(self.call("fmi3EnterInitializationMode", tolerance is not None, tolerance or 0.0, start,
                             stop is not None, stop or 0.0), "fmi3EnterInitializationMode")
        self.check(self.call("fmi3ExitInitializationMode"), "fmi3ExitInitializationMode")

    def try_set(self, values: dict) -> int:
        for name, value in values.items():
            v = self.info.vars[name]
            vr = _vrs([v.valueReference])
            if v.type == "Float64":
                st = self.call("fmi3SetFloat64", vr, 1, (c_double * 1)(value), 1)
            elif v.type == "Int32":
                st = self.call("fmi3SetInt32", vr, 1, (ctypes.c_int32 * 1)(int(value)), 1)
            else:
                st = self.call("fmi3SetBoolean", vr, 1, (fmi3Boolean * 1)(bool(value)), 1)
            if st != OK:
                return st
        return OK

    def set(self, values: dict):
        self.check(self.try_set(values), f"set {values}")

    def get(self, *names: str) -> list:
        out = []
        for name in names:
            v = self.info.vars[name]
            vr = _vrs([v.valueReference])
            if v.type == "Float64":
                buf = (c_double * 1)()
                self.check(self.call("fmi3GetFloat64", vr, 1, buf, 1), f"fmi3GetFloat64 {name}")
            elif v.type == "Int32":
                buf = (ctypes.c_int32 * 1)()
                self.check(self.call("fmi3GetInt32", vr, 1, buf, 1), f"fmi3GetInt32 {name}")
            else:
                buf = (fmi3Boolean * 1)()
                self.check(self.call("fmi3GetBoolean", vr, 1, buf, 1), f"fmi3GetBoolean {name}")
            out.append(buf[0])
        return out

    def do_step(self, t: float, h: float):
        """fmi3DoStep; returns (status, eventHandlingNeeded, terminateSimulation, earlyReturn,
        lastSuccessfulTime)."""
        event, terminate, early, last = fmi3Boolean(True), fmi3Boolean(True), fmi3Boolean(True), c_double(-1.0)
        st = self.call("fmi3DoStep", t, h, True, byref(event), byref(terminate), byref(early), byref(last))
        return st, event.value, terminate.value, early.value, last.value

    def run(self, t0: float, h: float, n_steps: int, inputs: dict[str, np.ndarray] | None,
            outputs: Sequence[str], k0: int = 0) -> np.ndarray:
        """Like fmu_helpers.Sim.run (time_mode "nh": step k from t0 + (k0 + k) h): inputs set
        before each step, outputs read before the first step (row 0) and after each step."""
        inputs = inputs or {}
        in_names = list(inputs)
        vr_in = _vrs([self.info.vr(n) for n in in_names])
        vals_in = (c_double * len(in_names))()
        vr_out = _vrs([self.info.vr(n) for n in outputs])
        vals_out = (c_double * len(outputs))()
        cols = [np.asarray(inputs[n], dtype=float) for n in in_names]
        f_set, f_step, f_get = self.fn["fmi3SetFloat64"], self.fn["fmi3DoStep"], self.fn["fmi3GetFloat64"]
        event, terminate, early, last = fmi3Boolean(), fmi3Boolean(), fmi3Boolean(), c_double()
        res = np.empty((n_steps + 1, len(outputs)))
        self.check(f_get(self.c, vr_out, len(outputs), vals_out, len(outputs)), "fmi3GetFloat64")
        res[0] = vals_out[:]
        for k in range(n_steps):
            if in_names:
                for j, col in enumerate(cols):
                    vals_in[j] = col[k]
                st = f_set(self.c, vr_in, len(in_names), vals_in, len(in_names))
                if st:
                    self.check(st, f"fmi3SetFloat64 at step {k}")
            st = f_step(self.c, t0 + (k0 + k) * h, h, True, byref(event), byref(terminate), byref(early), byref(last))
            if st or event.value or terminate.value or early.value:
                self.check(st or ERROR, f"fmi3DoStep at step {k} (event {event.value}, terminate "
                                        f"{terminate.value}, early {early.value})")
            st = f_get(self.c, vr_out, len(outputs), vals_out, len(outputs))
            if st:
                self.check(st, f"fmi3GetFloat64 after step {k}")
            res[k + 1] = vals_out[:]
        return res

    def get_state(self):
        state = c_void_p()
        self.check(self.call("fmi3GetFMUState", byref(state)), "fmi3GetFMUState")
        return state

    def serialize(self, state) -> bytes:
        size = c_size_t()
        self.check(self.call("fmi3SerializedFMUStateSize", state, byref(size)), "fmi3SerializedFMUStateSize")
        buf = (c_uint8 * size.value)()
        self.check(self.call("fmi3SerializeFMUState", state, buf, size.value), "fmi3SerializeFMUState")
        return bytes(buf)

    def deserialize(self, blob: bytes):
        state = c_void_p()
        buf = (c_uint8 * len(blob)).from_buffer_copy(blob)
        self.check(self.call("fmi3DeserializeFMUState", buf, len(blob), byref(state)), "fmi3DeserializeFMUState")
        return state

    def free_state(self, state):
        self.check(self.call("fmi3FreeFMUState", byref(state)), "fmi3FreeFMUState")

    def free(self):
        if self.c:
            self.fn["fmi3FreeInstance"](self.c)
            self.c = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.free()
