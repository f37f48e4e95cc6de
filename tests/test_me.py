"""GimbalPlant as Model Exchange: the same FMU declares ModelExchange and CoSimulation, served by
the same instance type behind the same library (the importer's integrator owns the 9 states: the
plant's 8 and the bus energy E_bus).

- fmpy's ME simulation (CVode) under a prescribed voltage and vibration, held per 5 ms interval
  (input time points repeated at each boundary, which fmpy treats as events), agrees with the
  CS FMU driven at 5 ms with the same held inputs, within the two integrators' tolerances; E_bus
  among them, CVode's integral of its derivative P_bus against the CS FMU's exact one.
- fmi2GetDirectionalDerivative (analytic: df/dx and df/du, df/da_B, df/dw_B from the model) agrees
  with central differences of fmi2GetDerivatives to their truncation error.
- Every FMU declares Model Exchange and instantiates as fmi2ModelExchange (the sampled ones:
  tests/test_me_sampled.py).
"""

from __future__ import annotations

from ctypes import byref, c_double, c_int, c_void_p

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.fmi2 import FMU2Model

from fmu_helpers import ERROR, FMU_NAMES, Sim, paper_a_B_z, report

FMI2_MODEL_EXCHANGE = 0

H = 0.005
STOP = 2.0
N = round(STOP / H)
COMPARED = ["omega_el", "theta", "i_el", "omega_az", "psi", "i_az", "T_fric_el", "E_bus"]


def _inputs(t):
    return {"u_el": 3.0 * np.sin(2 * np.pi * 1.3 * t) + 1.0, "u_az": 1.5 * np.cos(2 * np.pi * 0.8 * t),
            "a_B_z": paper_a_B_z(t), "a_B_x": 2.0 * np.sin(2 * np.pi * 3 * t),
            "w_B_z": 0.05 * np.sin(2 * np.pi * t)}


def _held_signal(t, inputs):
    """A structured input for fmpy: each value held on [t_k, t_k+1), with the time point repeated
    at every boundary (a discontinuity, which fmpy's ME loop handles as an event)."""
    times = np.repeat(np.append(t, STOP), 2)[1:-1]
    names = list(inputs)
    rows = np.zeros(len(times), dtype=[("time", np.float64)] + [(n, np.float64) for n in names])
    rows["time"] = times
    for n in names:
        rows[n] = np.repeat(inputs[n], 2)
    return rows


def test_model_exchange_with_cvode_matches_co_simulation(plant, new_sim):
    t = np.arange(N) * H
    inputs = _inputs(t)
    params = {"omega_el_0": 0.2}
    rtol = 1e-9

    # Co-Simulation, the FMU's own Rosenbrock integrator at rtol 1e-9.
    cs = new_sim(plant)
    cs.init(params=params, inputs={k: v[0] for k, v in inputs.items()}, stop=STOP, tolerance=rtol)
    ref = cs.run(0.0, H, N, inputs, COMPARED)

    res = simulate_fmu(str(plant.path), fmi_type="ModelExchange", solver="CVode", relative_tolerance=rtol,
                       stop_time=STOP, output_interval=H, start_values=params,
                       input=_held_signal(t, inputs), output=COMPARED)
    times = res["time"]
    got = np.empty_like(ref)
    for j, n in enumerate(COMPARED):  # at the communication points, from the right (after an event)
        idx = np.searchsorted(times, np.arange(N + 1) * H - 1e-12, side="left")
        idx = np.minimum(idx, len(times) - 1)
        # fmpy records two rows at an event time; take the last one at that time.
        last = np.searchsorted(times, np.arange(N + 1) * H + 1e-12, side="right") - 1
        got[:, j] = res[n][last]
    assert np.allclose(times[last], np.arange(N + 1) * H, atol=1e-9), "fmpy did not record every 5 ms point"

    scale = np.maximum(np.max(np.abs(ref), axis=0), 1e-12)
    rel = np.max(np.abs(got - ref), axis=0) / scale
    worst = int(np.argmax(rel))
    report(f"ME (fmpy CVode, rtol {rtol:g}) vs CS (5 ms, held inputs): max |diff| / max |value| = "
           + ", ".join(f"{n} {r:.1e}" for n, r in zip(COMPARED, rel)))
    # Both integrators at rtol 1e-9; the error of each is ~1e-9 relative per step, accumulating
    # over 400 steps and the voltage/vibration events: 1e-6 of the range is a generous bound.
    assert rel.max() < 1e-6, f"ME and CS differ in {COMPARED[worst]} by {rel[worst]:.2e} of its range"
    assert np.ptp(ref[:, 0]) > 0.05, "the scenario moved nothing"


@pytest.fixture
def model(plant):
    m = FMU2Model(guid=plant.guid, unzipDirectory=str(plant.unzipdir), modelIdentifier=plant.model_identifier,
                  instanceName="me")
    m.instantiate()
    yield m
    m.terminate()
    m.freeInstance()


def _vr(plant, names):
    return [plant.var(n).vr for n in names]


def test_directional_derivative_is_the_exact_jacobian(plant, model):
    md_states = [v.name for v in plant.md.modelVariables if v.name.startswith("x_")]
    ders = [f"der({x})" for x in md_states]
    inputs = ["u_az", "u_el", "a_B_x", "a_B_y", "a_B_z", "w_B_x", "w_B_y", "w_B_z", "u_bus"]
    # A bus of 1.5 V clips u_el = -2 V (its column moves to u_bus's), not u_az = 1 V.
    input_values = [1.0, -2.0, 1.5, -0.7, 11.0, 0.05, -0.03, 0.02, 1.5]
    model.setupExperiment(startTime=0.0)
    model.setReal(_vr(plant, ["omega_el_0", "omega_az_0", "theta_0", "psi_0", "r_A_x", "r_E_y"]),
                  [0.15, -0.1, 0.4, -0.3, 2e-3, 5e-4])
    model.enterInitializationMode()
    model.setReal(_vr(plant, inputs), input_values)
    model.exitInitializationMode()
    model.newDiscreteStates()
    model.enterContinuousTimeMode()
    nx = len(md_states)
    assert nx == 9 == plant.md.numberOfContinuousStates
    x = (c_double * nx)()
    model.getContinuousStates(x, nx)
    # Currents, bristles and E_bus off zero.
    x0 = np.array(x[:]) + np.array([0.0, 0.0, 0.3, 2e-6, 0.0, 0.0, -0.2, -3e-6, 4.0])
    model.setContinuousStates((c_double * nx)(*x0), nx)

    def f():
        dx = (c_double * nx)()
        model.getDerivatives(dx, nx)
        return np.array(dx[:])

    knowns = md_states + inputs
    values = {n: x0[i] for i, n in enumerate(md_states)}
    values.update(zip(inputs, input_values))
    J = np.column_stack([np.array(model.getDirectionalDerivative(_vr(plant, ders), [plant.var(k).vr], [1.0]))
                         for k in knowns])

    def set_known(k, value):
        if k in md_states:
            xx = x0.copy()
            xx[md_states.index(k)] = value
            model.setContinuousStates((c_double * nx)(*xx), nx)
        else:
            model.setReal([plant.var(k).vr], [value])

    def worst_difference(J, read, what):
        """Largest relative difference of the columns of J from central differences of read()."""
        worst = 0.0
        for j, k in enumerate(knowns):
            v = values[k]
            h = 1e-6 * max(abs(v), 1e-3 if not k.startswith("x_z") else 1e-5)
            set_known(k, v + h)
            up = read()
            set_known(k, v - h)
            fd = (up - read()) / (2 * h)
            set_known(k, v)
            scale = max(np.maximum(np.abs(fd), np.abs(J[:, j])).max(), 1.0)
            err = np.max(np.abs(fd - J[:, j])) / scale
            assert err < 1e-6, f"d {what} / d {k}: analytic {J[:, j]} vs central difference {fd}"
            worst = max(worst, err)
        return worst

    worst = worst_difference(J, f, "der")
    # A seed combining several knowns is the sum of the columns (linearity of the API).
    seed = np.linspace(-1, 1, len(knowns))
    combined = np.array(model.getDirectionalDerivative(_vr(plant, ders), _vr(plant, knowns), list(seed)))
    assert np.allclose(combined, J @ seed, rtol=1e-12, atol=1e-12 * np.abs(J).max())
    # Outputs that are states have unit rows.
    d = model.getDirectionalDerivative(_vr(plant, ["omega_el", "psi"]), _vr(plant, ["x_omega_el", "x_psi"]), [2.0, 3.0])
    assert list(d) == [2.0, 3.0]
    # The outputs that are not states (joint rates, unbalance and friction torques, the power).
    derived = ["psi_dot", "theta_dot", "T_bal_az", "T_bal_el", "T_fric_az", "T_fric_el",
               "P_az", "P_el", "P_bus", "i_bus"]
    JO = np.column_stack([np.array(model.getDirectionalDerivative(_vr(plant, derived), [plant.var(k).vr], [1.0]))
                          for k in knowns])
    worst = max(worst, worst_difference(JO, lambda: np.array(model.getReal(_vr(plant, derived))), "outputs"))
    report(f"ME directional derivatives (9 derivatives and 10 derived outputs x 17 knowns) vs central differences: "
           f"max rel. diff {worst:.1e}")


def test_model_exchange_lifecycle_and_the_end_stops_indicators(plant, model):
    # The end stops' two (tests/test_end_stops.py), constant 1 while el_stops is off.
    assert plant.md.numberOfEventIndicators == 2
    model.setupExperiment(startTime=0.0)
    model.enterInitializationMode()
    model.exitInitializationMode()
    z = (c_double * 2)()
    model.getEventIndicators(z, 2)
    assert z[:] == [1.0, 1.0]
    needed, terminate, _, _, next_defined, _ = model.newDiscreteStates()
    assert not needed and not terminate and not next_defined
    model.enterContinuousTimeMode()
    model.setTime(0.1)
    enter_event, terminate = model.completedIntegratorStep()
    assert not enter_event and not terminate
    nominals = (c_double * 9)()
    model.getNominalsOfContinuousStates(nominals, 9)
    assert all(n > 0 for n in nominals[:])
    # fmi2DoStep is a Co-Simulation function: refused on an ME instance.
    do_step = model.dll.fmi2DoStep
    do_step.argtypes = [c_void_p, c_double, c_double, c_int]
    assert do_step(model.component, 0.0, 0.1, 1) == ERROR
    model.enterEventMode()


@pytest.mark.parametrize("name", FMU_NAMES)
def test_every_fmu_declares_and_instantiates_model_exchange(name, all_infos):
    """Every FMU offers Model Exchange beside Co-Simulation: the plant with its 8 states and the
    end stops' state events, the sampled ones with their samples as time events
    (tests/test_me_sampled.py), the closed loop with both."""
    info = all_infos[name]
    assert info.md.modelExchange is not None and info.md.coSimulation is not None, name
    assert info.md.numberOfEventIndicators == (0 if name == "GimbalController" else 2)
    sim = Sim(info, instantiate=False)
    try:
        raw = sim.fn["fmi2Instantiate"](b"x", FMI2_MODEL_EXCHANGE, info.guid.encode(),
                                        (info.unzipdir / "resources").as_uri().encode(), byref(sim.callbacks), 0, 0)
        assert raw, f"{name} refused fmuType fmi2ModelExchange: {sim.log}"
        sim.fn["fmi2FreeInstance"](raw)
    finally:
        sim.free()
