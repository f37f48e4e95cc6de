"""The two-body gimbal (rigid_body) through fmpy, in the aircraft frame, on an airframe rolling and
pitching at 1.5 Hz (0.5 and 0.3 rad/s), the elevation at 0.5 rad, friction off so that only the
dynamics speak:

- Model Exchange (fmpy's CVODE, the inputs continuous) reads the base's angular acceleration
  from the aircraft's, C ac_dw: without it (ac_dw set to zero) the azimuth's rate is off by a
  quarter of its swing;
- Co-Simulation holds the inputs over each step and treats each step of the held w_B as an
  impulse (the joint axes' angular momenta continuous): it converges to Model Exchange as O(h),
  the difference halving with the communication step.
"""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmi3_helpers import fmu3_path
from fmu_helpers import fmu_path

STOP = 2.0
W = 2 * np.pi * 1.5  # rad/s
START = {"rigid_body": True, "carrier_frame": 1, "theta_0": 0.5, "az_friction": False,
         "el_friction": False}


def _signals(with_acceleration: bool = True):
    t = np.linspace(0.0, STOP, 8001)
    names = ["ac_w_x", "ac_dw_x", "ac_w_y", "ac_dw_y", "ac_f_z"]
    s = np.zeros(len(t), dtype=[("time", float)] + [(n, float) for n in names])
    s["time"] = t
    s["ac_w_x"], s["ac_w_y"] = 0.5 * np.sin(W * t), 0.3 * (1 - np.cos(W * t))
    if with_acceleration:
        s["ac_dw_x"], s["ac_dw_y"] = 0.5 * W * np.cos(W * t), 0.3 * W * np.sin(W * t)
    s["ac_f_z"] = -9.81  # hovering: gravity alone
    return s


def _run(path, kind, h, signals):
    extra = {"solver": "CVode"} if kind == "ModelExchange" else {}
    return simulate_fmu(str(path), fmi_type=kind, start_values=START, stop_time=STOP,
                        output_interval=h, input=signals, output=["omega_az", "omega_el"],
                        relative_tolerance=1e-9, **extra)


@pytest.mark.parametrize("standard", ["2", "3"])
def test_co_simulation_converges_to_model_exchange_on_a_turning_airframe(standard):
    path = fmu_path("GimbalPlant") if standard == "2" else fmu3_path("GimbalPlant")
    me = _run(path, "ModelExchange", 1e-3, _signals())
    swing = np.ptp(me["omega_az"])
    differences = []
    for h in (1e-3, 5e-4, 2.5e-4):
        cs = _run(path, "CoSimulation", h, _signals())
        differences.append(max(
            np.max(np.abs(np.interp(me["time"], cs["time"], cs[name]) - me[name]))
            for name in ("omega_az", "omega_el")))
    print(f"FMI {standard}: |CS - ME| {[float(d) for d in differences]} rad/s at h = 1, 0.5, 0.25 ms (omega_az swings {swing:.3e})")
    for coarse, fine in zip(differences, differences[1:]):
        assert 1.6 < coarse / fine < 2.6  # O(h)
    assert differences[-1] < 1e-3 * swing
    # Model Exchange without the base's angular acceleration: far off.
    blind = _run(path, "ModelExchange", 1e-3, _signals(with_acceleration=False))
    off = np.max(np.abs(blind["omega_az"] - me["omega_az"]))
    assert off > 0.1 * swing and off > 50 * differences[-1]


def test_the_two_body_plant_honours_its_rtol():
    """The same flight in Co-Simulation at h = 1 ms, the plant's rtol 1e-6 and 1e-9 against 1e-12:
    within the issue's 1e-6 rad/s, and tighter with the tighter tolerance."""
    def run(rtol):
        return simulate_fmu(str(fmu_path("GimbalPlant")), fmi_type="CoSimulation",
                            start_values=dict(START, rtol=rtol), stop_time=STOP, output_interval=1e-3,
                            input=_signals(), output=["omega_az", "omega_el"])
    reference = run(1e-12)
    errors = [max(np.max(np.abs(run(r)[n] - reference[n])) for n in ("omega_az", "omega_el"))
              for r in (1e-6, 1e-9)]
    print(f"two-body plant vs rtol 1e-12: {errors[0]:.2e} rad/s at rtol 1e-6, {errors[1]:.2e} at 1e-9")
    assert errors[0] < 1e-6 and errors[1] < errors[0] / 10
