"""The carrier motion of a run: which inputs of the closed-loop FMU vary with time, and how; and
the paper's Sec. IV experiment, which the examples and the tests run too (`PAPER_*`, `chirp`).

A scenario is a plain dict (the study file's [scenario] table with its defaults filled in), so a
grid axis or a distribution can change any of its fields (`scenario.frequency = [...]`). Kinds:

- "chirp": the paper's Sec. IV vibration, offset + amplitude sin(2 pi (f0 t + (f1 - f0) t^2 / (2 duration))),
  defaults a_B_z = 9.81 + 8 sin(...) from 0.1 to 10 Hz over the 10 s run;
- "sine": offset + amplitude sin(2 pi frequency t + phase);
- "csv": a record of measured carrier motion, columns `time` and any of the carrier inputs
  a_B_x, a_B_y, a_B_z [m/s2], w_B_x, w_B_y, w_B_z [rad/s], linearly interpolated at the
  communication points. a_B is in the paper's convention: it includes gravity (a_B_z = 9.81 at rest).

Every communication step t_k -> t_k + h gets the signal's value at t_k, held over the step (as
examples/vibration_rejection.py gives it). Fields common to all kinds: stop_time [s], step [s]
(the communication step), settle [s] (metrics from then on). chirp and sine: input (default
a_B_z), offset (default 9.81 on a_B_z, the carrier at rest, else 0), amplitude [m/s2 or rad/s],
phase [rad]; chirp duration defaults to stop_time. csv: path (relative to the study file),
time_column (default "time"), scale (multiplies every column).
"""

from __future__ import annotations

import csv
import hashlib
import math
from pathlib import Path

import numpy as np

from . import StudyError

CARRIER_INPUTS = ("a_B_x", "a_B_y", "a_B_z", "w_B_x", "w_B_y", "w_B_z")
GRAVITY = 9.81

# The paper's Sec. IV experiment: the elevation turning at a constant 0.2 rad/s from the start
# (omega_el_0 = omega_el_ref = 0.2 rad/s) under the PI gains 130 V.s/rad, 1600 V/rad, the carrier
# vibrating vertically with the chirp below (8 m/s2, 0.1 -> 10 Hz over the 10 s run), sampled at 5 ms.
PAPER_PARAMS = {"el_K_p": 130.0, "el_K_i": 1600.0, "omega_el_0": 0.2}
PAPER_OMEGA_EL_REF = 0.2
PAPER_INPUTS = {"omega_el_ref": PAPER_OMEGA_EL_REF, "omega_az_ref": 0.0, "a_B_x": 0.0, "a_B_y": 0.0,
                "w_B_x": 0.0, "w_B_y": 0.0, "w_B_z": 0.0}
PAPER_STOP = 10.0
PAPER_STEP = 0.005
PAPER_CHIRP = {"amplitude": 8.0, "f0": 0.1, "f1": 10.0}


def chirp(t, duration: float = PAPER_STOP, offset: float = GRAVITY, amplitude: float = PAPER_CHIRP["amplitude"],
          f0: float = PAPER_CHIRP["f0"], f1: float = PAPER_CHIRP["f1"]):
    """offset + amplitude sin(2 pi (f0 t + (f1 - f0) t^2 / (2 duration))): f0 -> f1 over `duration`.
    With the defaults, the paper's a_B_z(t) = 9.81 + 8 sin(2 pi (0.1 t + 9.9 t^2 / 20))."""
    t = np.asarray(t, dtype=float)
    return offset + amplitude * np.sin(2.0 * np.pi * (f0 * t + (f1 - f0) * t ** 2 / (2.0 * duration)))


def chirp_frequency(t, duration: float = PAPER_STOP, f0: float = PAPER_CHIRP["f0"], f1: float = PAPER_CHIRP["f1"]):
    """The instantaneous frequency [Hz] of `chirp` at t."""
    return f0 + (f1 - f0) * np.asarray(t, dtype=float) / duration


def chirp_time(f, duration: float = PAPER_STOP, f0: float = PAPER_CHIRP["f0"], f1: float = PAPER_CHIRP["f1"]):
    """When `chirp` passes the frequency f [Hz] (the inverse of chirp_frequency)."""
    return (np.asarray(f, dtype=float) - f0) * duration / (f1 - f0)


COMMON = {"stop_time": PAPER_STOP, "step": PAPER_STEP, "settle": 1.0}
KINDS = {
    "chirp": {"input": "a_B_z", "offset": None, **PAPER_CHIRP, "duration": None},
    "sine": {"input": "a_B_z", "offset": None, "amplitude": 8.0, "frequency": 1.0, "phase": 0.0},
    "csv": {"path": None, "time_column": "time", "scale": 1.0},
}


def normalize(table: dict, base_dir: Path) -> dict:
    """The scenario dict with every field present; a CSV record is read here (client side) and
    travels with the scenario as arrays, together with the SHA-256 of the file."""
    table = dict(table)
    kind = table.pop("kind", "chirp")
    if kind not in KINDS:
        raise StudyError(f"[scenario] kind = {kind!r}: use one of {', '.join(KINDS)}")
    allowed = {**COMMON, **KINDS[kind]}
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise StudyError(f"[scenario] kind {kind!r} has no field(s) {', '.join(unknown)}; "
                         f"its fields are {', '.join(allowed)}")
    scn = {"kind": kind, **allowed, **table}
    if kind == "csv":
        if not scn["path"]:
            raise StudyError("[scenario] kind = 'csv' needs path = 'file.csv' (relative to the study file)")
        path = (base_dir / scn["path"]).resolve()
        scn["path"] = str(scn["path"])
        scn["csv_sha256"], scn["csv_data"] = read_csv_record(path, scn["time_column"])
    else:
        if scn["input"] not in CARRIER_INPUTS:
            raise StudyError(f"[scenario] input = {scn['input']!r}: the vibration drives one of "
                             f"{', '.join(CARRIER_INPUTS)}")
        if scn["offset"] is None:  # the carrier at rest: a_B = (0, 0, g), w_B = 0
            scn["offset"] = GRAVITY if scn["input"] == "a_B_z" else 0.0
    check(scn)
    return scn


def read_csv_record(path: Path, time_column: str) -> tuple[str, dict]:
    """(sha256 of the file, {column: list of floats}) with the time column and the carrier inputs."""
    if not path.is_file():
        raise StudyError(f"[scenario] CSV record {path} not found (path is relative to the study file)")
    raw = path.read_bytes()
    rows = list(csv.reader(line for line in raw.decode("utf-8").splitlines() if not line.startswith("#")))
    header = [h.strip() for h in rows[0]]
    if time_column not in header:
        raise StudyError(f"{path}: no column {time_column!r} (columns: {', '.join(header)})")
    used = [h for h in header if h in CARRIER_INPUTS]
    if not used:
        raise StudyError(f"{path}: none of the carrier inputs {', '.join(CARRIER_INPUTS)} is a column "
                         f"(columns: {', '.join(header)})")
    try:
        cols = {h: [float(r[header.index(h)]) for r in rows[1:] if r] for h in [time_column, *used]}
    except (ValueError, IndexError) as e:
        raise StudyError(f"{path}: a row is not numeric or too short ({e})") from e
    t = np.asarray(cols[time_column])
    if len(t) < 2 or not np.all(np.diff(t) > 0):
        raise StudyError(f"{path}: the time column must increase strictly, with at least two rows")
    return hashlib.sha256(raw).hexdigest(), cols


TEXT_FIELDS = ("kind", "input", "path", "time_column", "csv_sha256", "csv_data")


def check(scn: dict) -> None:
    """Field values a run can use (called again after a grid or random value changed a field)."""
    for name, value in scn.items():
        if name not in TEXT_FIELDS and value is not None and (
                isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value)):
            raise StudyError(f"scenario {name} = {value!r}: must be a finite number")
    for name in ("stop_time", "step"):
        if not (isinstance(scn[name], (int, float)) and math.isfinite(scn[name]) and scn[name] > 0):
            raise StudyError(f"scenario {name} = {scn[name]!r}: must be a positive number of seconds")
    if not 0 <= scn["settle"] < scn["stop_time"]:
        raise StudyError(f"scenario settle = {scn['settle']!r}: metrics start there, so 0 <= settle < "
                         f"stop_time ({scn['stop_time']})")
    if steps(scn) < 1:
        raise StudyError(f"scenario step = {scn['step']} is longer than stop_time = {scn['stop_time']}")
    if scn["kind"] == "csv":
        t = scn["csv_data"][scn["time_column"]]
        if t[0] > 0 or t[-1] < scn["stop_time"] - scn["step"]:
            raise StudyError(f"the CSV record {scn['path']} covers {t[0]} .. {t[-1]} s; the run needs "
                             f"0 .. {scn['stop_time'] - scn['step']} s (stop_time - step)")


def steps(scn: dict) -> int:
    """Number of communication steps of the run (stop_time / step, rounded)."""
    return int(round(scn["stop_time"] / scn["step"]))


def times(scn: dict) -> np.ndarray:
    """The communication points t_k = k h, k = 0 .. steps."""
    return np.arange(steps(scn) + 1) * scn["step"]


def signals(scn: dict, t: np.ndarray) -> dict[str, np.ndarray]:
    """Carrier input name -> its values at the times t."""
    kind = scn["kind"]
    if kind == "csv":
        data = scn["csv_data"]
        tt = np.asarray(data[scn["time_column"]])
        return {n: scn["scale"] * np.interp(t, tt, np.asarray(v)) for n, v in data.items() if n in CARRIER_INPUTS}
    if kind == "chirp":
        return {scn["input"]: chirp(t, scn["duration"] or scn["stop_time"], scn["offset"], scn["amplitude"],
                                    scn["f0"], scn["f1"])}
    phase = 2.0 * np.pi * scn["frequency"] * t + scn["phase"]
    return {scn["input"]: scn["offset"] + scn["amplitude"] * np.sin(phase)}
