"""One integrator tolerance, under fmpy's simulate_fmu.

Documented rule (rtol's description, documentation/index.html): an explicitly set `rtol` is
used whatever tolerance fmi2SetupExperiment gives; if rtol is never set, the experiment's
tolerance is used (clamped to rtol's range [1e-12, 1e-2]), else rtol's start value 1e-6. fmpy
passes the DefaultExperiment's 1e-6 whenever the caller gives no relative_tolerance, so before
this rule setting rtol under fmpy had no effect at all.
"""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmu_helpers import PAPER_INPUTS, PAPER_PARAMS, paper_a_B_z, report

STOP = 1.0
DT = 0.005
OUT = ["omega_el", "theta", "i_el", "T_fric_el"]


def _run(path, rtol=None, relative_tolerance=None) -> np.ndarray:
    t = np.arange(0.0, STOP + DT / 2, DT)
    signals = np.array(list(zip(t, paper_a_B_z(t))), dtype=[("time", float), ("a_B_z", float)])
    start = dict(PAPER_PARAMS, **PAPER_INPUTS, ff_mode=1)
    if rtol is not None:
        start["rtol"] = rtol
    res = simulate_fmu(str(path), stop_time=STOP, output_interval=DT, input=signals, start_values=start,
                       relative_tolerance=relative_tolerance, output=OUT)
    return np.column_stack([res[n] for n in OUT])


@pytest.fixture(scope="module")
def runs(closed_loop):
    p = closed_loop.path
    return {
        "default": _run(p),
        "rtol 1e-6": _run(p, rtol=1e-6),
        "rtol 1e-10": _run(p, rtol=1e-10),
        "rtol 1e-10, experiment 1e-4": _run(p, rtol=1e-10, relative_tolerance=1e-4),
        "experiment 1e-10": _run(p, relative_tolerance=1e-10),
        "experiment 1e-14": _run(p, relative_tolerance=1e-14),
        "rtol 1e-12": _run(p, rtol=1e-12),
    }


def _err(a, b) -> float:
    return float(np.max(np.abs(a[:, 0] - b[:, 0])))


def test_an_explicit_rtol_changes_the_result_under_fmpy(runs):
    ref = runs["rtol 1e-12"]
    e_default, e_tight = _err(runs["default"], ref), _err(runs["rtol 1e-10"], ref)
    report(f"tolerance: omega_el error vs rtol 1e-12 over 1 s: default {e_default:.2e}, rtol=1e-10 {e_tight:.2e} rad/s")
    assert not np.array_equal(runs["rtol 1e-10"], runs["default"]), \
        "start_values={'rtol': 1e-10} under fmpy gives the default result: the experiment tolerance overrode it"
    # Tighter is more accurate, by more than the ratio's square root at least (ROS4 is order 4).
    assert e_tight < 0.1 * e_default, f"rtol 1e-10 error {e_tight:.3e} not well below the default's {e_default:.3e}"


def test_an_explicit_rtol_wins_over_the_experiment_tolerance(runs):
    assert np.array_equal(runs["rtol 1e-10, experiment 1e-4"], runs["rtol 1e-10"]), \
        "fmi2SetupExperiment's tolerance 1e-4 changed a run whose rtol was set to 1e-10"


def test_without_rtol_the_experiment_tolerance_is_used_clamped(runs):
    assert np.array_equal(runs["experiment 1e-10"], runs["rtol 1e-10"]), \
        "relative_tolerance=1e-10 without rtol should integrate exactly as rtol = 1e-10"
    assert np.array_equal(runs["experiment 1e-14"], runs["rtol 1e-12"]), \
        "an experiment tolerance of 1e-14 should be clamped to rtol's minimum 1e-12"


def test_the_default_run_is_rtol_at_its_start_value(runs, closed_loop):
    assert closed_loop.vars["rtol"].start in ("1e-6", 1e-6, "1e-06")
    assert np.array_equal(runs["default"], runs["rtol 1e-6"]), \
        "rtol's start value and the DefaultExperiment's tolerance must give the same default run"
