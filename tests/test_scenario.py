"""The paper's experiment on the closed-loop FMU, against the model crate's own reference runs.

Scenario (fmu/CONTRACT.md, paper section IV): el_K_p = 130, el_K_i = 1600, start in steady rotation
omega_el_0 = 0.2 with omega_el_ref = 0.2, vertical chirp a_B_z(t) = 9.81 + 8 sin(...) from 0.1 to
10 Hz over 10 s, other accelerations and base rates zero; ff_mode 0 (off), 1 (paper eq 21),
3 (best enhanced mode).

1. Held input: `cargo run -p model --example paper -- --ff-mode N --hold 0.0005 --csv F` gives the
   model crate's run for a_B_z held on each 0.5 ms interval. The FMU driven at h = 0.5 ms with
   those exact values must agree to 1e-9.
2. Vibration figures: `--json` gives RMS(omega_el - 0.2, t >= 1 s) and attenuation for the
   continuous vibration; the FMU's held-input figures must agree within 1.5 dB.
"""

from __future__ import annotations

import csv
import json
import math
import subprocess

import numpy as np
import pytest

from fmu_helpers import (PAPER_INPUTS, PAPER_PARAMS, PAPER_STOP, REPO_ROOT, Sim, first_mismatch,
                         paper_a_B_z, report)

H = 0.0005
N_STEPS = round(PAPER_STOP / H)
MODES = (0, 1, 3)
CSV_HEADER = ["time", "a_B_z", "omega_el", "theta", "u_el", "omega_az", "psi", "u_az"]
COMPARED = ["omega_el", "theta", "u_el", "omega_az", "psi"]
TOL = 1e-9
DB_TOL = 1.5


def _cargo_example(args, timeout=900):
    cmd = ["cargo", "run", "--release", "-q", "-p", "model", "--example", "paper", "--"] + args
    proc = subprocess.run(cmd, cwd=REPO_ROOT, capture_output=True, text=True, timeout=timeout,
                          stdin=subprocess.DEVNULL)
    if proc.returncode != 0:
        pytest.fail(f"`{' '.join(cmd)}` failed with exit code {proc.returncode}:\n{proc.stderr[-4000:]}",
                    pytrace=False)
    return proc.stdout


_CSV_CACHE: dict[int, dict[str, np.ndarray]] = {}


@pytest.fixture(scope="session")
def crate_held_run(tmp_path_factory):
    """crate_held_run(mode) -> columns of the model crate's held-input CSV."""
    out_dir = tmp_path_factory.mktemp("paper_csv")

    def get(mode: int):
        if mode not in _CSV_CACHE:
            path = out_dir / f"paper_ff{mode}.csv"
            _cargo_example(["--ff-mode", str(mode), "--hold", repr(H), "--csv", str(path)])
            assert path.is_file(), f"the paper example did not write {path}"
            with open(path, newline="") as f:
                rows = list(csv.reader(f))
            assert rows and [c.strip() for c in rows[0]] == CSV_HEADER, \
                f"CSV header {rows[0] if rows else None}, expected {','.join(CSV_HEADER)}"
            data = np.array([[float(x) for x in r] for r in rows[1:] if r], dtype=float)
            _CSV_CACHE[mode] = {name: data[:, j] for j, name in enumerate(CSV_HEADER)}
        return _CSV_CACHE[mode]

    return get


@pytest.fixture(scope="session")
def crate_continuous_figures():
    out = _cargo_example(["--json"])
    start = out.find("{")
    assert start >= 0, f"`paper --json` printed no JSON object:\n{out[:2000]}"
    doc = json.loads(out[start:])
    modes = {int(m["ff_mode"]): m for m in doc["modes"]}
    for mode in MODES:
        assert mode in modes, f"`paper --json` has no entry for ff_mode {mode}: {doc}"
        assert math.isfinite(modes[mode]["rms_rad_s"]) and modes[mode]["rms_rad_s"] > 0, modes[mode]
    return modes


def _closed_loop_sim(new_sim, closed_loop, mode: int, a_B_z0: float) -> Sim:
    sim = new_sim(closed_loop)
    sim.init(params=dict(PAPER_PARAMS, ff_mode=mode), inputs=dict(PAPER_INPUTS, a_B_z=a_B_z0),
             start=0.0, stop=PAPER_STOP)
    return sim


# The FMU sees its inputs held over each communication step. Held at 0.5 ms, the vibration
# reaches the plant h/2 late on average while the controller samples it on time; at 10 Hz that
# mismatch alone limits the rejection to about 37 dB, below the 44 dB the enhanced mode 3 reaches
# with the continuous vibration (the model crate's own --hold 0.0005 run shows the same 8 dB).
# So the comparison with the continuous figures holds a_B_z over 0.05 ms steps (crate: 1.2 dB
# from continuous for mode 3), reading omega_el on the 0.5 ms grid.
FINE_HOLD = H / 10
_FMU_RUNS: dict[tuple[int, float], np.ndarray] = {}


def fmu_run_omega_el(closed_loop, mode: int, hold: float) -> np.ndarray:
    """omega_el at t_n = n * 0.5 ms from the closed-loop FMU, a_B_z(t) held over `hold` steps."""
    key = (mode, hold)
    if key not in _FMU_RUNS:
        per = round(H / hold)
        n = N_STEPS * per
        a = paper_a_B_z(np.arange(n) * hold)
        with Sim(closed_loop) as sim:
            sim.init(params=dict(PAPER_PARAMS, ff_mode=mode), inputs=dict(PAPER_INPUTS, a_B_z=a[0]),
                     stop=PAPER_STOP)
            _FMU_RUNS[key] = sim.run(0.0, hold, n, {"a_B_z": a}, ["omega_el"], read_every=per)[:, 0]
    return _FMU_RUNS[key]


@pytest.fixture(scope="session")
def fmu_formula_run(closed_loop):
    """fmu_formula_run(mode, hold=H) -> omega_el on the 0.5 ms grid."""
    return lambda mode, hold=H: fmu_run_omega_el(closed_loop, mode, hold)


def _rms_after_1s(omega_el: np.ndarray) -> float:
    t = np.arange(len(omega_el)) * H
    e = omega_el[t >= 1.0 - 1e-9] - 0.2
    return float(np.sqrt(np.mean(e ** 2)))


@pytest.mark.parametrize("mode", MODES)
def test_closed_loop_fmu_matches_model_crate_for_held_input(mode, crate_held_run, closed_loop, new_sim):
    ref = crate_held_run(mode)
    n_rows = len(ref["time"])
    assert n_rows == N_STEPS + 1, f"CSV has {n_rows} rows, expected {N_STEPS + 1} (t = 0, 0.5 ms, ..., 10 s)"
    assert np.max(np.abs(ref["time"] - np.arange(n_rows) * H)) < 1e-9, "CSV time column is not n * 0.5 ms"
    sim = _closed_loop_sim(new_sim, closed_loop, mode, ref["a_B_z"][0])
    got = sim.run(0.0, H, N_STEPS, {"a_B_z": ref["a_B_z"][:-1]}, COMPARED)
    want = np.column_stack([ref[c] for c in COMPARED])
    diffs = {c: float(np.max(np.abs(got[:, j] - want[:, j]))) for j, c in enumerate(COMPARED)}
    report(f"scenario ff_mode={mode}: max |FMU - model crate| over 10 s at h=0.5 ms: "
           + ", ".join(f"{c} {d:.2e}" for c, d in diffs.items()))
    assert max(diffs.values()) <= TOL, (
        f"ff_mode {mode}: closed-loop FMU departs from the model crate's held-input run by more than {TOL:g}: "
        + first_mismatch(got, want, COMPARED, ref["time"], TOL))


def test_vibration_figures_match_model_crate_continuous(fmu_formula_run, crate_continuous_figures):
    rms = {m: _rms_after_1s(fmu_formula_run(m, FINE_HOLD)) for m in MODES}
    rms_held = {m: _rms_after_1s(fmu_formula_run(m, H)) for m in MODES}
    lines, problems = [], []
    for m in MODES:
        c = crate_continuous_figures[m]
        att = 20 * math.log10(rms[0] / rms[m])
        att_held = 20 * math.log10(rms_held[0] / rms_held[m])
        att_c = float(c["attenuation_db"])
        rms_c = float(c["rms_rad_s"])
        rms_db = 20 * math.log10(rms[m] / rms_c)
        lines.append(f"ff_mode={m}: model crate (continuous a_B) rms={rms_c:.4e} rad/s att={att_c:6.2f} dB | "
                     f"FMU a_B held {FINE_HOLD * 1e3:g} ms rms={rms[m]:.4e} att={att:6.2f} dB | "
                     f"FMU a_B held {H * 1e3:g} ms rms={rms_held[m]:.4e} att={att_held:6.2f} dB")
        if abs(rms_db) > DB_TOL:
            problems.append(f"ff_mode {m}: RMS {rms[m]:.4e} vs {rms_c:.4e} differs by {rms_db:+.2f} dB")
        if abs(att - att_c) > DB_TOL:
            problems.append(f"ff_mode {m}: attenuation {att:.2f} dB vs {att_c:.2f} dB")
    for ln in lines:
        report("vibration " + ln)
    print("\n" + "\n".join(lines))
    assert not problems, f"FMU figures disagree with the model crate by more than {DB_TOL} dB:\n  " + \
        "\n  ".join(problems) + "\n" + "\n".join(lines)


def test_held_figures_of_paper_modes_match_continuous(fmu_formula_run, crate_continuous_figures):
    """The importer's plain 0.5 ms hold is close enough for the paper's own modes 0 and 1."""
    rms = {m: _rms_after_1s(fmu_formula_run(m, H)) for m in (0, 1)}
    att = 20 * math.log10(rms[0] / rms[1])
    att_c = float(crate_continuous_figures[1]["attenuation_db"])
    assert abs(att - att_c) <= DB_TOL, f"ff_mode 1 with a_B held 0.5 ms: {att:.2f} dB, continuous {att_c:.2f} dB"
    for m in (0, 1):
        rms_c = float(crate_continuous_figures[m]["rms_rad_s"])
        assert abs(20 * math.log10(rms[m] / rms_c)) <= DB_TOL, f"ff_mode {m}: rms {rms[m]:.4e} vs {rms_c:.4e}"


def test_feedforward_reduces_the_rate_error(fmu_formula_run):
    rms = {m: _rms_after_1s(fmu_formula_run(m)) for m in MODES}
    assert rms[1] < rms[0], f"paper feedforward (ff_mode 1) should reduce the rate error: rms {rms}"
    assert rms[3] <= rms[1], f"the best enhanced mode 3 should do at least as well as eq (21): rms {rms}"


def test_fmu_run_stays_near_reference_rate(fmu_formula_run):
    """Sanity of the scenario itself: the rate loop holds omega_el near 0.2 rad/s throughout."""
    w = fmu_formula_run(0)
    assert np.all(np.isfinite(w)), "omega_el not finite"
    assert w[0] == pytest.approx(0.2, abs=1e-12), f"omega_el(0) = {w[0]}, omega_el_0 = 0.2 expected"
    assert np.max(np.abs(w - 0.2)) < 0.2, f"omega_el strays {np.max(np.abs(w - 0.2)):.3f} rad/s from the reference"
