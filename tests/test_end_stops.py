"""The elevation's end stops (el_stops) through fmpy: a slew into each stop in Co-Simulation (the
FMU's integrator finds the contact inside the step) and in Model Exchange (fmpy's CVODE finds it
as a state event through the two event indicators) agree within 1e-6 rad, in FMI 2.0 and 3.0;
the elevation arriving at about 1.6 rad/s stops within the contract's 10 mrad of the limit, and
at_stop says which stop holds it."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmi3_helpers import fmu3_path
from fmu_helpers import fmu_path

# (u_el [V], theta_0 [rad], the limit it runs into [rad], at_stop there): 20 V drives the
# elevation up from 0.3 into theta_max = 0.6; -20 V from -1.7 down into theta_min = -2.0.
SLEWS = [(20.0, 0.3, 0.6, 1), (-20.0, -1.7, -2.0, -1)]


def _run(path, kind: str, u_el: float, theta_0: float):
    return simulate_fmu(
        str(path),
        fmi_type=kind,
        solver="CVode",
        start_values={"el_stops": True, "u_el": u_el, "theta_0": theta_0},
        stop_time=1.0,
        output_interval=1e-3,
        relative_tolerance=1e-10,
        output=["theta", "theta_dot", "at_stop", "stop_gap_min", "stop_gap_max"],
    )


@pytest.mark.parametrize("standard", ["2", "3"])
@pytest.mark.parametrize(("u_el", "theta_0", "limit", "side"), SLEWS)
def test_a_slew_into_a_stop_is_the_same_in_co_simulation_and_model_exchange(
    standard, u_el, theta_0, limit, side
):
    path = fmu_path("GimbalPlant") if standard == "2" else fmu3_path("GimbalPlant")
    cs = _run(path, "CoSimulation", u_el, theta_0)
    me = _run(path, "ModelExchange", u_el, theta_0)
    t = cs["time"]
    theta_me = np.interp(t, me["time"], me["theta"])
    assert np.max(np.abs(cs["theta"] - theta_me)) < 1e-6
    # It arrives fast, then rests pressed in, within 10 mrad of the limit.
    arrival = np.argmax(cs["at_stop"] != 0)
    assert arrival > 0 and abs(cs["theta_dot"][arrival - 1]) > 1.0
    depth = np.max(np.abs(cs["theta"] - limit) * (cs["at_stop"] != 0))
    assert 1e-4 < depth < 10e-3
    for run in (cs, me):
        assert run["at_stop"][-1] == side
        assert set(np.unique(run["at_stop"])) <= {0, side}
        # Both indicators are positive while the contact they watch holds: pressed, the stop's
        # is the depth plus the 1e-10 rad hysteresis (the contact ends that far inside); the
        # other stop's never comes near zero.
        gap = run["stop_gap_max"] if side == 1 else run["stop_gap_min"]
        other = run["stop_gap_min"] if side == 1 else run["stop_gap_max"]
        assert gap[-1] == pytest.approx(abs(run["theta"][-1] - limit) + 1e-10, abs=1e-12)
        assert np.min(other) > 2.0


def test_without_el_stops_the_indicators_raise_no_event(plant_fmu):
    run = simulate_fmu(
        str(plant_fmu),
        fmi_type="ModelExchange",
        solver="CVode",
        start_values={"u_el": 20.0, "theta_0": 0.3},
        stop_time=1.0,
        output=["theta", "at_stop", "stop_gap_min", "stop_gap_max"],
    )
    assert run["theta"][-1] > 1.0  # through theta_max = 0.6: no stop
    assert np.all(run["at_stop"] == 0)
    assert np.all(run["stop_gap_min"] == 1.0) and np.all(run["stop_gap_max"] == 1.0)


def test_the_closed_loop_slewing_into_a_stop_is_the_same_in_both_interfaces(closed_loop_fmu):
    """The rate loop commands 1.5 rad/s up from 0.3 rad into theta_max = 0.6 and presses on (the
    voltage saturates at u_max): Co-Simulation against fmpy's CVODE, samples as time events and
    the contact as state events in one run."""
    def run(kind):
        return simulate_fmu(str(closed_loop_fmu), fmi_type=kind, solver="CVode", stop_time=1.0,
                            output_interval=5e-3, relative_tolerance=1e-10,
                            start_values={"el_stops": True, "theta_0": 0.3, "omega_el_ref": 1.5},
                            output=["theta", "at_stop", "u_el"])
    cs, me = run("CoSimulation"), run("ModelExchange")
    theta_me = np.interp(cs["time"], me["time"], me["theta"])
    assert np.max(np.abs(cs["theta"] - theta_me)) < 1e-6
    assert cs["at_stop"][-1] == me["at_stop"][-1] == 1
    assert 0.6 < np.max(cs["theta"]) < 0.61
    assert cs["u_el"][-1] == pytest.approx(26.0)  # pressing at u_max
