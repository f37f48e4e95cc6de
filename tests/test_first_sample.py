"""The controller FMU's first sample (fmu/CONTRACT.md "Sampled controller semantics", controller-only FMU).

fmi2ExitInitializationMode shows a *preview* of the sample at t_0 computed from the inputs of
Initialization Mode; the first doStep executes the sample at t_0 on the inputs as set just before
it, and the PI integrator counts it once. So a master that sets the controller's gyro, encoder,
accelerometer and reference inputs only before each doStep (a hand-written loop) and one that
also sets them during Initialization Mode (fmpy, libcosim, SSP masters) both reproduce the
closed-loop FMU when stepping Gauss-Seidel (controller first) at h = T_sample.

The scenario is the one the bug showed on: omega_el_0 = omega_el_ref = 0.2 rad/s (so a controller
that never saw the gyro sees a 0.2 rad/s error and saturates at u_max = 26 V), with carrier
rotation w_B and a lateral acceleration a_B_x on, and the feedforward on so a_B reaches the
voltage. The plant's carrier inputs are start values of the experiment (the plant's initial
friction state is the steady value for the initial joint rate, which w_B enters); the coupled
signals (and, again, the carrier and references) are set before every step.
"""

from __future__ import annotations

import numpy as np
import pytest

from fmu_helpers import PAPER_PARAMS, first_mismatch, report

H = 0.005  # = T_sample
N = 400  # 2 s
TOL = 1e-12

PARAMS = dict(PAPER_PARAMS, ff_mode=1)
CARRIER = {"a_B_x": 0.8, "a_B_y": 0.0, "a_B_z": 9.81, "w_B_x": 0.02, "w_B_y": -0.03, "w_B_z": 0.05}
REFS = {"omega_az_ref": 0.0, "omega_el_ref": 0.2}
FEEDBACK = ["omega_az", "omega_el", "psi", "theta"]
ACC = ["a_B_x", "a_B_y", "a_B_z"]
U = ["u_az", "u_el"]


def _params_of(info, params: dict) -> dict:
    return {k: v for k, v in params.items() if k in info.vars and info.vars[k].causality == "parameter"}


def _closed_loop_reference(closed_loop, new_sim, shared: list[str]) -> np.ndarray:
    cl = new_sim(closed_loop)
    cl.init(params=_params_of(closed_loop, PARAMS), inputs=dict(CARRIER, **REFS), stop=10.0)
    return cl.run(0.0, H, N, None, shared)


def _controller_inputs(y: dict) -> dict:
    return dict(y, **{k: CARRIER[k] for k in ACC}, **REFS)


def _cosimulate(plant, controller, new_sim, shared: list[str], in_init_mode: bool):
    """Plant + controller FMUs, Gauss-Seidel, controller first; returns (outputs, preview u_el)."""
    p, c = new_sim(plant), new_sim(controller)
    p.setup(0.0, 10.0)
    p.set(_params_of(plant, PARAMS), **CARRIER)
    p.enter_init()
    c.setup(0.0, 10.0)
    # The references and the accelerometer are the experiment's constants, given as start values
    # (as a hand-written loop configures them); the gyro and encoders are the coupled signals.
    c.set(_params_of(controller, PARAMS), **{k: CARRIER[k] for k in ACC}, **REFS)
    c.enter_init()
    if in_init_mode:
        c.set(_controller_inputs(dict(zip(FEEDBACK, p.get(*FEEDBACK)))))
    p.exit_init()
    c.exit_init()
    preview = c.get1("u_el")
    if in_init_mode:
        p.set(dict(zip(U, c.get(*U))))

    got = np.empty((N + 1, len(shared)))

    def record(row):
        vals = dict(zip(plant.real_outputs, p.get(*plant.real_outputs)))
        vals.update(zip(controller.real_outputs, c.get(*controller.real_outputs)))
        got[row] = [vals[n] for n in shared]

    record(0)
    for k in range(N):
        t = k * H
        c.set(_controller_inputs(dict(zip(FEEDBACK, p.get(*FEEDBACK)))))
        c.step(t, H)
        p.set(dict(zip(U, c.get(*U)), **CARRIER))
        p.step(t, H)
        record(k + 1)
    return got, preview


@pytest.mark.parametrize("in_init_mode", [False, True], ids=["inputs-only-before-each-doStep", "inputs-also-in-init-mode"])
def test_plant_plus_controller_reproduce_the_closed_loop_whenever_the_inputs_are_set(
        in_init_mode, plant, controller, closed_loop, new_sim):
    shared = [n for n in closed_loop.real_outputs if n in plant.real_outputs or n in controller.real_outputs]
    ref = _closed_loop_reference(closed_loop, new_sim, shared)
    got, preview = _cosimulate(plant, controller, new_sim, shared, in_init_mode)
    # Row 0 is what each FMU shows before the first doStep; the controller's is a preview from
    # Initialization Mode's inputs, which the hand-written master never set (gyro at 0).
    rows = slice(0 if in_init_mode else 1, None)
    worst = float(np.max(np.abs(got[rows] - ref[rows])))
    report(f"first sample ({'inputs also in Initialization Mode' if in_init_mode else 'inputs only before each doStep'}): "
           f"max |plant+controller - closed loop| = {worst:.2e} over {len(shared)} outputs, w_B and a_B_x on, 2 s")
    times = np.arange(N + 1) * H
    assert worst <= TOL, ("plant FMU + controller FMU (Gauss-Seidel, h = T_sample) differ from the closed loop: "
                          + first_mismatch(got[rows], ref[rows], shared, times[rows], TOL))
    u_max = 26.0
    if in_init_mode:
        assert preview == pytest.approx(ref[0, shared.index("u_el")], abs=1e-12), \
            "the preview at fmi2ExitInitializationMode should be the closed loop's sample at t_0"
    else:
        # The case that used to fail: the preview saw omega_el = 0 against 0.2 rad/s and saturated;
        # the first doStep must not keep that sample (nor integrate it).
        assert preview == u_max, f"preview from zero gyro input: expected u_max, got {preview}"
    assert abs(got[1, shared.index("u_el")]) < u_max, "the first executed sample is not the saturated preview"
    j = shared.index("psi")
    assert np.ptp(ref[:, j]) > 1e-3, "the azimuth did not move under w_B_z: the scenario exercises nothing"


def _controller_after_exit(controller, new_sim):
    c = new_sim(controller)
    c.setup(0.0, 10.0)
    c.set(_params_of(controller, PARAMS), **REFS)
    c.enter_init()
    c.exit_init()  # the gyro never set: at its start value 0 against the 0.2 rad/s reference
    return c


def _first_steps(c, inputs: dict, n: int = 3) -> list:
    out = []
    for k in range(n):
        c.set(inputs)
        c.step(k * H, H)
        out.append(c.get(*c.info.real_outputs))
    return out


SENSED = _controller_inputs({"omega_az": 0.0, "omega_el": 0.2, "psi": 0.1, "theta": 0.3})
OTHER = _controller_inputs({"omega_az": 0.01, "omega_el": 0.15, "psi": -0.2, "theta": 0.5})


def test_fmu_state_after_exit_initialization_replays_the_first_sample(controller, new_sim):
    """A state taken after ExitInitializationMode holds the t_0 sample still to execute: restored
    (in place, or serialized into another instance) and stepped on other inputs, it executes t_0 on
    those, exactly as a fresh instance does."""
    c = _controller_after_exit(controller, new_sim)
    state = c.get_state()
    blob = c.serialize(state)
    first = _first_steps(c, SENSED)
    c.set_state(state)
    assert c.get1("u_el") == 26.0, "the restored state should show the preview again"
    assert _first_steps(c, SENSED) == first, "the same first doStep after fmi2SetFMUstate differs"
    c.set_state(state)
    other = _first_steps(c, OTHER)
    fresh = _first_steps(_controller_after_exit(controller, new_sim), OTHER)
    assert other == fresh, "after fmi2SetFMUstate the t_0 sample must run on the inputs set then"
    assert other != first, "the two input sets must give different samples for the test to mean anything"
    c.free_state(state)

    d = _controller_after_exit(controller, new_sim)
    _first_steps(d, OTHER, 5)
    restored = d.deserialize(blob)
    d.set_state(restored)
    assert _first_steps(d, SENSED) == first, "a deserialized post-initialization state replays differently"
    d.free_state(restored)


def test_reset_brings_back_the_pending_first_sample(controller, new_sim):
    c = _controller_after_exit(controller, new_sim)
    first = _first_steps(c, SENSED)
    c.reset()
    c.setup(0.0, 10.0)
    c.set(_params_of(controller, PARAMS), **REFS)
    c.enter_init()
    c.exit_init()
    assert c.get1("u_el") == 26.0, "after fmi2Reset the preview should again see the gyro at 0"
    assert _first_steps(c, SENSED) == first, "after fmi2Reset the first doStep must again execute t_0 once"
