"""Helpers for driving the gimbal FMUs call by call with fmpy's FMU2Slave and raw ctypes.

- `FmuInfo`: one FMU file, extracted once, with its modelDescription and name -> variable map.
- `Sim`: one FMI instance with our own logger callback (messages captured per instance, routed
  by componentEnvironment), name-based setters/getters that return or check the raw fmi2Status
  (fmpy raises only for status > fmi2Warning; we insist on fmi2OK), and a fast stepping loop.

fmpy's native logger proxy formats the FMU's printf-style message before it reaches Python. The
proxy keeps ONE global target (`s_logger`); every callbacks struct made here points it at the
same dispatcher, which files each record under the componentEnvironment it came back with.
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
from ctypes import byref, c_double, c_int, c_size_t, c_uint, create_string_buffer
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

import fmpy
from fmpy import calloc, free
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2FMUstate,
)

try:  # the native proxy that formats the FMU's variadic message
    from fmpy.logging import addLoggerProxy
except Exception as exc:  # pragma: no cover - fmpy always ships it for linux64
    raise RuntimeError(f"fmpy's native logger proxy is unavailable: {exc}")

REPO_ROOT = Path(__file__).resolve().parent.parent
TESTS_DIR = Path(__file__).resolve().parent
FMU_DIR = Path(os.environ.get("GIMBAL_FMU_DIR", REPO_ROOT / "target" / "fmu"))


def _fmi2_fmus_in(folder: Path) -> tuple[str, ...]:
    """The FMI 2.0 FMUs that build-fmu wrote into `folder`, by model name: the suite takes the
    list from the built FMUs, so a new variant needs no edit here."""
    import zipfile

    found = []
    for path in sorted(folder.glob("*.fmu")):
        try:
            with zipfile.ZipFile(path) as z:
                head = z.read("modelDescription.xml")[:400]
        except (OSError, KeyError, zipfile.BadZipFile):
            continue
        if b'fmiVersion="2.0"' in head:
            found.append(path.stem)
    return tuple(found)


# Before the first build the three contract FMUs are expected (and their fixtures say how to
# build them).
FMU_NAMES = _fmi2_fmus_in(FMU_DIR) or ("GimbalPlant", "GimbalController", "GimbalClosedLoop")


def _model_description(name: str) -> bytes:
    import zipfile

    try:
        with zipfile.ZipFile(fmu_path(name)) as z:
            return z.read("modelDescription.xml")
    except (OSError, KeyError, zipfile.BadZipFile):
        return b""


def fmus_with(variable: str) -> list[str]:
    """The built FMUs that have a variable called `variable`: a capability, e.g. "T_sample"
    (the controller inside) or "omega_el_0" (the plant inside), for parametrizing tests."""
    # An FMU not built yet is kept, so its test fails saying how to build it.
    wanted = f'name="{variable}"'.encode()
    return [n for n in FMU_NAMES if not (md := _model_description(n)) or wanted in md]


def co_simulation_only_fmus() -> list[str]:
    """The built FMUs that do not declare Model Exchange."""
    return [n for n in FMU_NAMES if b"<ModelExchange" not in _model_description(n)]  # unbuilt: kept

OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)
STATUS_NAMES = {0: "fmi2OK", 1: "fmi2Warning", 2: "fmi2Discard", 3: "fmi2Error", 4: "fmi2Fatal", 5: "fmi2Pending"}

FMI2_CO_SIMULATION = 1
FMI2_DO_STEP_STATUS, FMI2_PENDING_STATUS, FMI2_LAST_SUCCESSFUL_TIME, FMI2_TERMINATED = range(4)

# The paper's experiment (section IV): constant elevation rate with a vertical chirp vibration.
PAPER_PARAMS = {"el_K_p": 130.0, "el_K_i": 1600.0, "omega_el_0": 0.2}
PAPER_INPUTS = {"omega_el_ref": 0.2, "omega_az_ref": 0.0, "a_B_x": 0.0, "a_B_y": 0.0,
                "w_B_x": 0.0, "w_B_y": 0.0, "w_B_z": 0.0}
PAPER_STOP = 10.0


def paper_a_B_z(t):
    """a_B_z(t) = 9.81 + 8 sin(2 pi (0.1 t + (10 - 0.1) t^2 / (2 * 10))): 0.1 -> 10 Hz in 10 s."""
    t = np.asarray(t, dtype=float)
    return 9.81 + 8.0 * np.sin(2.0 * np.pi * (0.1 * t + (10.0 - 0.1) * t ** 2 / (2.0 * 10.0)))


def fmu_path(name: str) -> Path:
    return FMU_DIR / f"{name}.fmu"


def missing_fmu_message(path: Path) -> str:
    return (f"{path} does not exist. Build the FMUs first: `cargo run --release -p build-fmu` "
            f"(or run the whole suite with `bash tests/run`).")


# --------------------------------------------------------------------------- logging

@dataclass
class LogRecord:
    env: int | None
    instance: str | None
    status: int
    category: str | None
    message: str

    def __str__(self):
        return (f"[{STATUS_NAMES.get(self.status, self.status)}] {self.instance!r} "
                f"{self.category!r}: {self.message}")


_ROUTES: dict[int, list[LogRecord]] = {}
UNROUTED: list[LogRecord] = []
_next_env = [0x6A00]


def _decode(b):
    return None if b is None else b.decode("utf-8", errors="replace")


@fmi2CallbackLoggerTYPE
def _dispatch(env, instance_name, status, category, message):
    rec = LogRecord(env, _decode(instance_name), status, _decode(category), _decode(message) or "")
    _ROUTES.get(env, UNROUTED).append(rec)


_ALLOC = fmi2CallbackAllocateMemoryTYPE(calloc)
_FREE = fmi2CallbackFreeMemoryTYPE(free)


def make_callbacks(with_logger: bool = True, with_env: bool = True):
    """A fresh fmi2CallbackFunctions; returns (callbacks, records, env).

    records collects what the FMU logs with our componentEnvironment; with_env=False passes a
    NULL componentEnvironment (records then land in UNROUTED); with_logger=False passes a NULL
    logger function pointer.
    """
    cb = fmi2CallbackFunctions()
    cb.allocateMemory = _ALLOC
    cb.freeMemory = _FREE
    records: list[LogRecord] = []
    env = None
    if with_env:
        _next_env[0] += 0x10
        env = _next_env[0]
        cb.componentEnvironment = env
        _ROUTES[env] = records
    if with_logger:
        cb.logger = _dispatch
        addLoggerProxy(byref(cb))  # cb.logger becomes the native formatter; it calls _dispatch
    return cb, records, env


# --------------------------------------------------------------------------- one FMU file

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


class FmuInfo:
    """An FMU file, extracted once; modelDescription read with fmpy."""

    def __init__(self, path: Path, unzip_root: Path):
        self.path = Path(path)
        self.name = self.path.stem
        self.unzipdir = Path(fmpy.extract(str(self.path), unzipdir=str(unzip_root / self.name)))
        self.md = fmpy.read_model_description(str(self.path))
        self.guid = self.md.guid
        self.model_identifier = self.md.coSimulation.modelIdentifier
        self.vars: dict[str, Var] = {}
        for v in self.md.modelVariables:
            self.vars[v.name] = Var(v.name, v.valueReference, v.type, v.causality, v.variability,
                                    v.initial, v.start,
                                    v.unit or (getattr(v.declaredType, "unit", None) if v.declaredType else None),
                                    v.min, v.max)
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
            raise AssertionError(f"{self.name} has no variable {name!r}; it has {sorted(self.vars)}") from None


# --------------------------------------------------------------------------- one instance

class FmiStatusError(AssertionError):
    pass


class Sim:
    """One FMI 2.0 Co-Simulation instance of an FmuInfo, driven call by call."""

    def __init__(self, info: FmuInfo, instance_name: str | None = None, logging_on: bool = False,
                 with_logger: bool = True, with_env: bool = True, instantiate: bool = True):
        self.info = info
        self.name = instance_name or info.model_identifier
        self.slave = FMU2Slave(guid=info.guid, unzipDirectory=str(info.unzipdir),
                               modelIdentifier=info.model_identifier, instanceName=self.name)
        self.fn = self.slave._functions  # the ctypes functions, argtypes set by fmpy
        self.callbacks, self.log, self.env = make_callbacks(with_logger, with_env)
        self.c = None
        self.freed = False
        if instantiate:
            self.c = self.instantiate_raw(logging_on=logging_on)
            if not self.c:
                raise AssertionError(f"fmi2Instantiate of {info.name} returned NULL; log: {self.log_text()}")
            self.slave.component = self.c

    # -- raw access
    def instantiate_raw(self, guid: str | None = None, resource_uri: str | bytes | None = "default",
                        logging_on: bool = False, name: str | bytes | None = None):
        if resource_uri == "default":
            resource_uri = (self.info.unzipdir / "resources").as_uri()
        if isinstance(resource_uri, str):
            resource_uri = resource_uri.encode()
        if name is None:
            name = self.name
        if isinstance(name, str):
            name = name.encode()
        return self.fn["fmi2Instantiate"](name, FMI2_CO_SIMULATION, (guid or self.info.guid).encode(),
                                          resource_uri, byref(self.callbacks), 0, 1 if logging_on else 0)

    def call(self, fname: str, *args) -> int:
        """Raw fmi2 call on this instance: returns the status, never raises."""
        return self.fn[fname](self.c, *args)

    def log_text(self) -> str:
        recs = self.log or UNROUTED
        return "\n    ".join(str(r) for r in recs[-20:]) or "(nothing logged)"

    def check(self, status: int, what: str):
        if status != OK:
            raise FmiStatusError(f"{self.info.name}: {what} returned {STATUS_NAMES.get(status, status)}, "
                                 f"expected fmi2OK. Log:\n    {self.log_text()}")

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
        if not self.freed and self.c:
            self.fn["fmi2FreeInstance"](self.c)
        if not self.freed:
            self.slave.freeLibrary()
        self.freed = True

    # -- variables
    def _group(self, values: dict):
        groups: dict[str, tuple[list, list]] = {}
        for name, value in values.items():
            v = self.info.var(name)
            vrs, vals = groups.setdefault(v.type, ([], []))
            vrs.append(v.vr)
            vals.append(value)
        return groups

    def try_set(self, values: dict) -> int:
        """Set by name; returns the worst status (never raises)."""
        worst = OK
        for typ, (vrs, vals) in self._group(values).items():
            n = len(vrs)
            vr_arr = (c_uint * n)(*vrs)
            if typ == "Real":
                st = self.call("fmi2SetReal", vr_arr, n, (c_double * n)(*vals))
            elif typ in ("Integer", "Enumeration"):
                st = self.call("fmi2SetInteger", vr_arr, n, (c_int * n)(*[int(x) for x in vals]))
            elif typ == "Boolean":
                st = self.call("fmi2SetBoolean", vr_arr, n, (c_int * n)(*[1 if x else 0 for x in vals]))
            else:
                raise AssertionError(f"unsupported type {typ}")
            worst = max(worst, st)
        return worst

    def set(self, values: dict | None = None, **kw):
        values = dict(values or {}, **kw)
        self.check(self.try_set(values), f"set {values}")

    def try_get(self, names: Sequence[str]) -> tuple[int, list]:
        out = [None] * len(names)
        worst = OK
        by_type: dict[str, list[int]] = {}
        for i, n in enumerate(names):
            by_type.setdefault(self.info.var(n).type, []).append(i)
        for typ, idx in by_type.items():
            k = len(idx)
            vr_arr = (c_uint * k)(*[self.info.var(names[i]).vr for i in idx])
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
                raise AssertionError(f"unsupported type {typ}")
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
        names = self.info.outputs
        return dict(zip(names, self.get(*names)))

    # -- FMU state
    def get_state(self):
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
        state = fmi2FMUstate()
        buf = create_string_buffer(blob, len(blob)) if blob else create_string_buffer(1)
        st = self.call("fmi2DeSerializeFMUstate", buf, len(blob), byref(state))
        return st, state

    def deserialize(self, blob: bytes):
        st, state = self.try_deserialize(blob)
        self.check(st, "fmi2DeSerializeFMUstate")
        return state

    # -- fast loops
    def run(self, t0: float, h: float, n_steps: int, inputs: dict[str, np.ndarray] | None,
            outputs: Sequence[str], time_mode: str = "nh", read_every: int = 1, k0: int = 0) -> np.ndarray:
        """Step n_steps times from t0 with step h, Real inputs per step (arrays of length n_steps,
        set at each communication point before the step), Real outputs read after each step.

        Returns an (n_steps // read_every + 1, len(outputs)) array; row 0 is read before the first
        step, row r after step r * read_every. time_mode "nh": t = t0 + (k0 + k) h for step k, so
        a run continued from step k0 meets the same communication points as one from the start;
        "acc": t accumulated as t += h from t0 + k0 h.
        """
        inputs = inputs or {}
        in_names = list(inputs)
        n_in, n_out = len(in_names), len(outputs)
        vr_in = (c_uint * n_in)(*[self.info.var(n).vr for n in in_names])
        vals_in = (c_double * n_in)()
        vr_out = (c_uint * n_out)(*[self.info.var(n).vr for n in outputs])
        vals_out = (c_double * n_out)()
        cols = [np.asarray(inputs[n], dtype=float) for n in in_names]
        for n, col in zip(in_names, cols):
            assert len(col) >= n_steps, f"input {n}: {len(col)} values for {n_steps} steps"
        f_set, f_step, f_get = self.fn["fmi2SetReal"], self.fn["fmi2DoStep"], self.fn["fmi2GetReal"]
        c = self.c
        assert n_steps % read_every == 0, "n_steps must be a multiple of read_every"
        res = np.empty((n_steps // read_every + 1, n_out))
        st = f_get(c, vr_out, n_out, vals_out)
        self.check(st, "fmi2GetReal before the first step")
        res[0] = vals_out[:]
        t = t0 + k0 * h
        for k in range(n_steps):
            if n_in:
                for j in range(n_in):
                    vals_in[j] = cols[j][k]
                st = f_set(c, vr_in, n_in, vals_in)
                if st:
                    self.check(st, f"fmi2SetReal at step {k}")
            tk = t if time_mode == "acc" else t0 + (k0 + k) * h
            st = f_step(c, tk, h, 1)
            if st:
                self.check(st, f"fmi2DoStep({tk!r}, {h!r}) at step {k}")
            t += h
            if (k + 1) % read_every:
                continue
            st = f_get(c, vr_out, n_out, vals_out)
            if st:
                self.check(st, f"fmi2GetReal after step {k}")
            res[(k + 1) // read_every] = vals_out[:]
        return res

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.free()


def new_records(log: list, mark: int) -> list[LogRecord]:
    return log[mark:]


def assert_logged(sim: Sim, mark: int, what: str, must_contain: Iterable[str] = (), status_at_least: int = ERROR):
    """At least one record since mark, none with NULL category/instanceName (checklist 27)."""
    recs = sim.log[mark:]
    assert recs, (f"{sim.info.name}: {what}: expected a log message explaining the error, got none "
                  f"(unrouted records, e.g. from a wrong componentEnvironment: "
                  f"{[str(r) for r in UNROUTED[-5:]]})")
    for r in recs:
        assert r.category is not None, f"{what}: logger called with a NULL category: {r}"
        assert r.instance == sim.name, f"{what}: logger called with instanceName {r.instance!r}, expected {sim.name!r}"
    assert any(r.status >= status_at_least for r in recs), \
        f"{what}: expected a message with status >= {STATUS_NAMES[status_at_least]}, got {[str(r) for r in recs]}"
    text = "\n".join(r.message for r in recs)
    for s in must_contain:
        assert s in text, f"{what}: expected the log to mention {s!r}, got:\n{text}"
    return recs


def run_isolated(check: str, *args, timeout: float = 120.0) -> dict:
    """Run isolated_checks.<check>(*args) in a child process; return its RESULT dict.

    Fails the test with the child's exit code (signal name on a crash), stdout and stderr when
    the child does not finish cleanly.
    """
    env = dict(os.environ)
    env["PYTHONPATH"] = str(TESTS_DIR) + os.pathsep + env.get("PYTHONPATH", "")
    proc = subprocess.run([sys.executable, "-c", "import isolated_checks as m; m.main()", check, *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, env=env, stdin=subprocess.DEVNULL)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT: ")]
    if proc.returncode != 0 or not lines:
        raise AssertionError(f"child check {check!r} did not finish cleanly: {describe_child(proc)}")
    import json
    return json.loads(lines[-1][len("RESULT: "):])


def describe_child(proc: subprocess.CompletedProcess) -> str:
    sig = ""
    if proc.returncode < 0:
        import signal
        sig = f" (killed by {signal.Signals(-proc.returncode).name})"
    return (f"child exit code {proc.returncode}{sig}\n--- stdout ---\n{proc.stdout[-3000:]}"
            f"\n--- stderr ---\n{proc.stderr[-3000:]}")


def fmutool_exe() -> str:
    cand = Path(sys.executable).parent / "fmutool"
    if cand.exists():
        return str(cand)
    found = shutil.which("fmutool")
    if not found:
        raise AssertionError(f"fmutool not found next to {sys.executable} nor on PATH: "
                             f"pip install -r tests/requirements.txt")
    return found


def max_abs_diff(a, b) -> float:
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return float(np.max(np.abs(a - b))) if a.size else 0.0


def first_mismatch(a: np.ndarray, b: np.ndarray, names: Sequence[str], times: np.ndarray, tol: float) -> str:
    d = np.abs(np.asarray(a) - np.asarray(b))
    bad = np.argwhere(d > tol)
    if not len(bad):
        return "none"
    i, j = bad[0]
    worst = np.unravel_index(np.argmax(d), d.shape)
    return (f"first at t={times[i]:.6f} in {names[j]}: {a[i, j]!r} vs {b[i, j]!r}; "
            f"worst |diff|={d[worst]:.3e} at t={times[worst[0]]:.6f} in {names[worst[1]]}; "
            f"{len(bad)} entries over {tol:g}")


def is_finite_all(values) -> bool:
    return all(math.isfinite(float(v)) for v in values)


# Lines for the end-of-run summary (printed by conftest's pytest_terminal_summary, so they show
# under `pytest -q` too).
REPORT_LINES: list[str] = []


def report(line: str):
    REPORT_LINES.append(line)
