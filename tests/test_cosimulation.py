"""Plant FMU + controller FMU in a Gauss-Seidel master at h = T_sample reproduce the closed-loop FMU.

fmu/CONTRACT.md: "Driven at h = T_sample with the controller stepped before the plant (Gauss-Seidel),
plant FMU + controller FMU reproduce the closed-loop FMU." Master at t:
  controller inputs <- plant outputs (omega_az, omega_el, psi, theta), a_B, omega refs
  controller.doStep(t, h); plant.u_az, u_el <- controller outputs; plant a_B, w_B; plant.doStep(t, h)
The closed-loop FMU runs the same scenario with a_B held per 5 ms step.
"""

from __future__ import annotations

import numpy as np
import pytest

from fmu_helpers import PAPER_INPUTS, PAPER_PARAMS, first_mismatch, paper_a_B_z, report

H = 0.005  # = T_sample
STOP = 10.0
N = round(STOP / H)
TOL = 1e-9

FEEDBACK = ["omega_az", "omega_el", "psi", "theta"]
REFS = ["omega_az_ref", "omega_el_ref"]
ACC = ["a_B_x", "a_B_y", "a_B_z"]
RATES = ["w_B_x", "w_B_y", "w_B_z"]
CONTROLLER_PARAMS = ["el_K_p", "el_K_i", "ff_mode", "computation_delay"]


def _split_params(params: dict, info) -> dict:
    return {k: v for k, v in params.items() if k in info.vars and info.vars[k].causality == "parameter"}


@pytest.mark.parametrize("ff_mode,computation_delay", [(0, False), (1, False), (1, True)])
def test_plant_plus_controller_reproduce_closed_loop(ff_mode, computation_delay, plant, controller, closed_loop, new_sim):
    params = dict(PAPER_PARAMS, ff_mode=ff_mode, computation_delay=computation_delay)
    t = np.arange(N) * H
    inputs = {name: np.full(N, PAPER_INPUTS[name]) for name in REFS + ["a_B_x", "a_B_y"] + RATES}
    inputs["a_B_z"] = paper_a_B_z(t)

    plant_out = plant.real_outputs
    ctrl_out = controller.real_outputs
    shared = [n for n in closed_loop.real_outputs if n in plant_out or n in ctrl_out]
    assert set(plant_out) | set(ctrl_out) <= set(closed_loop.outputs), "closed loop lacks some outputs"

    # The closed-loop FMU alone.
    cl = new_sim(closed_loop)
    cl.init(params=params, inputs={k: v[0] for k, v in inputs.items()}, stop=STOP)
    cl_in = {k: inputs[k] for k in closed_loop.inputs if k in inputs}
    ref = cl.run(0.0, H, N, cl_in, shared)

    # The two FMUs in a Gauss-Seidel master, controller first.
    p = new_sim(plant)
    c = new_sim(controller)
    p.init(params=_split_params(params, plant),
           inputs={k: inputs[k][0] for k in ACC + RATES}, stop=STOP)
    y = dict(zip(FEEDBACK, p.get(*FEEDBACK)))
    c.init(params=_split_params(params, controller),
           inputs=dict(y, **{k: inputs[k][0] for k in ACC + REFS}), stop=STOP)
    u = dict(zip(["u_az", "u_el"], c.get("u_az", "u_el")))
    p.set(u)

    got = np.empty((N + 1, len(shared)))

    def record(row):
        vals = dict(zip(plant_out, p.get(*plant_out)))
        vals.update(zip(ctrl_out, c.get(*ctrl_out)))
        got[row] = [vals[n] for n in shared]

    record(0)
    for k in range(N):
        tk = k * H
        y = dict(zip(FEEDBACK, p.get(*FEEDBACK)))
        c.set(dict(y, **{n: inputs[n][k] for n in ACC + REFS}))
        c.step(tk, H)
        p.set(dict(zip(["u_az", "u_el"], c.get("u_az", "u_el")), **{n: inputs[n][k] for n in ACC + RATES}))
        p.step(tk, H)
        record(k + 1)

    times = np.arange(N + 1) * H
    worst = float(np.max(np.abs(got - ref)))
    report(f"co-simulation ff_mode={ff_mode} computation_delay={computation_delay}: "
           f"max |plant+controller - closed loop| = {worst:.2e} over {len(shared)} outputs, 10 s at h=5 ms")
    assert worst <= TOL, ("plant FMU + controller FMU (Gauss-Seidel, h = T_sample) differ from the closed-loop FMU: "
                          + first_mismatch(got, ref, shared, times, TOL))
    # The comparison must cover the loop, not a trivially quiet run.
    j = shared.index("omega_el")
    assert np.ptp(ref[:, j]) > 1e-4, "omega_el did not move: the scenario exercises nothing"
