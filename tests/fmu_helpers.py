"""Helpers for driving the gimbal FMUs call by call: the suite's view of gimbal_sweep.fmi2, the
FMI 2.0 driver it shares with the study tool (examples/gimbal_sweep/, installed by tests/run).

- `FmuInfo`: one FMU file, extracted once, with its modelDescription and name -> variable map.
- `Sim`: one FMI instance with our own logger callback (messages captured per instance, routed
  by componentEnvironment), name-based setters/getters that return or check the raw fmi2Status
  (we insist on fmi2OK: a worse status fails the test with the FMU's log), and a fast stepping
  loop.
- Which FMUs are built, and which capabilities each has (`fmus_with`), read from the FMUs.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

try:
    from gimbal_sweep import fmi2
except ImportError as e:  # pragma: no cover - the message is the point
    raise ImportError(f"{e}: the suite drives the FMUs through the examples' package gimbal_sweep; install it "
                      "with `.venv/bin/pip install --no-deps --no-build-isolation -e examples/` (tests/run does)") from e
from gimbal_sweep.fmi2 import (  # noqa: F401 (re-exported for the tests)
    DISCARD,
    ERROR,
    FATAL,
    FMI2_CO_SIMULATION,
    FMI2_LAST_SUCCESSFUL_TIME,
    FMI2_TERMINATED,
    OK,
    STATUS_NAMES,
    UNROUTED,
    WARNING,
    LogRecord,
)
from gimbal_sweep.fmus import fmu_dir, missing_fmu_message  # noqa: F401 (conftest)
# The paper's Sec. IV experiment, re-exported for the tests: paper_a_B_z(t[, duration]) is its chirp.
from gimbal_sweep.scenario import PAPER_INPUTS, PAPER_PARAMS, PAPER_STOP  # noqa: F401
from gimbal_sweep.scenario import chirp as paper_a_B_z  # noqa: F401

TESTS_DIR = Path(__file__).resolve().parent
REPO_ROOT = TESTS_DIR.parent
FMU_DIR = fmu_dir()


def _model_description(path: Path) -> bytes:
    try:
        with zipfile.ZipFile(path) as z:
            return z.read("modelDescription.xml")
    except (OSError, KeyError, zipfile.BadZipFile):
        return b""


def _fmi2_fmus_in(folder: Path) -> tuple[str, ...]:
    """The FMI 2.0 FMUs that build-fmu wrote into `folder`, by model name: the suite takes the
    list from the built FMUs, so a new variant needs no edit here."""
    return tuple(p.stem for p in sorted(folder.glob("*.fmu"))
                 if b'fmiVersion="2.0"' in _model_description(p)[:400])


# Before the first build the three FMUs of the contract are expected (and their fixtures say how
# to build them).
FMU_NAMES = _fmi2_fmus_in(FMU_DIR) or ("GimbalPlant", "GimbalController", "GimbalClosedLoop")


def fmu_path(name: str) -> Path:
    return FMU_DIR / f"{name}.fmu"


def fmus_with(variable: str) -> list[str]:
    """The built FMUs that have a variable called `variable`: a capability, e.g. "T_sample"
    (the controller inside) or "omega_el_0" (the plant inside), for parametrizing tests."""
    # An FMU not built yet is kept, so its test fails saying how to build it.
    wanted = f'name="{variable}"'.encode()
    return [n for n in FMU_NAMES if not (md := _model_description(fmu_path(n))) or wanted in md]


# --------------------------------------------------------------------------- one FMU file

class FmuInfo(fmi2.Fmu):
    """An FMU file, extracted once into unzip_root/NAME; modelDescription read with fmpy."""

    def __init__(self, path: Path, unzip_root: Path):
        import fmpy

        path = Path(path)
        super().__init__(Path(fmpy.extract(str(path), unzipdir=str(unzip_root / path.stem))), path)

    def var(self, name: str) -> fmi2.Var:
        try:
            return self.vars[name]
        except KeyError:
            raise AssertionError(f"{self.name} has no variable {name!r}; it has {sorted(self.vars)}") from None


# --------------------------------------------------------------------------- one instance

class FmiStatusError(AssertionError):
    pass


class Sim(fmi2.Instance):
    """One FMI 2.0 Co-Simulation instance of an FmuInfo, driven call by call; any status but
    fmi2OK fails the test."""

    def __init__(self, info: FmuInfo, instance_name: str | None = None, logging_on: bool = False,
                 with_logger: bool = True, with_env: bool = True, instantiate: bool = True):
        super().__init__(info, instance_name, logging_on, with_logger, with_env, instantiate,
                         accept=OK, error=FmiStatusError)

    @property
    def info(self) -> FmuInfo:
        return self.fmu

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
        if time_mode == "acc":
            times, t = [], t0 + k0 * h
            for _ in range(n_steps):
                times.append(t)
                t += h
        else:
            times = [t0 + (k0 + k) * h for k in range(n_steps)]
        cols = [np.asarray(inputs[n], dtype=float) for n in inputs]
        for n, col in zip(inputs, cols):
            assert len(col) >= n_steps, f"input {n}: {len(col)} values for {n_steps} steps"
        values = np.column_stack([col[:n_steps] for col in cols]) if cols else np.empty((n_steps, 0))
        return self.trace(times, [h] * n_steps, list(inputs), values, outputs, read_every)


def assert_logged(sim: Sim, mark: int, what: str, must_contain: Iterable[str] = (), status_at_least: int = ERROR):
    """At least one record since mark, none with a NULL category or instanceName (importers' loggers dereference both)."""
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


# Lines for the end-of-run summary (printed by conftest's pytest_terminal_summary, so they show
# under `pytest -q` too).
REPORT_LINES: list[str] = []


def report(line: str):
    REPORT_LINES.append(line)
