"""Independent importers: DNV's libcosim (libcosimpy, built on FMI Library) and Ecos (ecospy, built
on fmi4c) load and run every FMU, and agree with fmpy (FMU2Slave driven call by call).

Each scenario is run three times with the same held inputs: set at t_k, doStep(t_k, h), outputs
read at t_k + h. What differs between the masters is only their clock:
- fmpy loop (Sim.run): t_k = k h, step h = 0.005 exactly as written;
- libcosim: time is an integer number of nanoseconds; the FMU sees t_k = k 5e6 ns / 1e9 and the
  step (t_k+1 - t_k) converted back to seconds, e.g. 0.004999999999999005 s;
- Ecos: t += h accumulated in doubles (it reaches 10.000000000000163 s after 2000 steps).
The FMUs start each step at their internal time and end at t + h and sample the controller on an
integer clock, so these last-bit differences in the step length only move the plant's end time by
~1e-15 s; the comparison tolerance is 1e-9.
"""

from __future__ import annotations


import numpy as np
import pytest

from fmu_helpers import PAPER_INPUTS, PAPER_PARAMS, first_mismatch, paper_a_B_z, report

H = 0.005
TOL = 1e-9


# --------------------------------------------------------------------------- scenarios

# Open-loop signals (2 s) for an FMU without both plant and controller inside, by input name.
OPEN_LOOP_SIGNALS = {
    "u_el": lambda t: 4.0 * np.sin(2 * np.pi * 1.5 * t), "u_az": lambda t: 2.0 * np.cos(2 * np.pi * 0.7 * t),
    "a_B_z": paper_a_B_z, "w_B_z": lambda t: 0.05 * np.sin(2 * np.pi * t),
    "omega_el": lambda t: 0.2 + 0.05 * np.sin(2 * np.pi * 3 * t), "theta": lambda t: 0.2 * t,
    "omega_az": lambda t: 0.02 * np.sin(2 * np.pi * t), "psi": lambda t: 0.01 * t,
    "omega_el_ref": lambda t: np.full_like(t, 0.2),
}


def _scenario(info):
    """(parameters, inputs held per step as arrays, number of steps), from what the FMU has: with
    the plant (omega_el_0) and the controller (T_sample) inside, the paper's experiment over 10 s;
    otherwise the open-loop signals of its inputs over 2 s (the plant under sine voltages and the
    chirp, the controller fed with synthetic sensor signals)."""
    names = info.vars
    if "omega_el_0" in names and "T_sample" in names:
        n = 2000
        inputs = {k: np.full(n, v) for k, v in PAPER_INPUTS.items() if k in names}
        inputs["a_B_z"] = paper_a_B_z(np.arange(n) * H)
        return {k: v for k, v in PAPER_PARAMS.items() if k in names}, inputs, n
    n = 400
    t = np.arange(n) * H
    inputs = {k: f(t) for k, f in OPEN_LOOP_SIGNALS.items() if k in info.inputs}
    return {k: v for k, v in PAPER_PARAMS.items() if k in names}, inputs, n


# --------------------------------------------------------------------------- masters

def run_fmpy(info, new_sim, params, inputs, n, outputs):
    sim = new_sim(info)
    sim.init(params=params, inputs={k: v[0] for k, v in inputs.items()}, stop=n * H)
    return sim.run(0.0, H, n, inputs, outputs)


def _libcosim():
    try:
        from libcosimpy import CosimLogging
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimManipulator import CosimManipulator
        from libcosimpy.CosimObserver import CosimObserver
        from libcosimpy.CosimSlave import CosimLocalSlave
    except Exception as exc:  # pinned in requirements.txt: a failure here is a broken venv
        pytest.fail(f"libcosimpy does not import ({exc!r}): run `bash tests/run` to install the pinned venv")
    CosimLogging.log_output_level(CosimLogging.CosimLogLevel.ERROR)
    return CosimExecution, CosimLocalSlave, CosimManipulator, CosimObserver


def libcosim_variables(execution, index: int) -> dict[str, int]:
    return {v.name.decode(): v.reference for v in execution.slave_variables(index)}


def run_libcosim(path, params, inputs, n, outputs, instance="m"):
    CosimExecution, CosimLocalSlave, CosimManipulator, CosimObserver = _libcosim()
    ex = CosimExecution.from_step_size(step_size=round(H * 1e9))  # nanoseconds
    index = ex.add_local_slave(CosimLocalSlave(fmu_path=str(path), instance_name=instance))
    vr = libcosim_variables(ex, index)
    manipulator = CosimManipulator.create_override()
    ex.add_manipulator(manipulator)
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    for name, value in params.items():
        assert ex.real_initial_value(index, vr[name], float(value)), name
    for name, col in inputs.items():
        assert ex.real_initial_value(index, vr[name], float(col[0])), name
    in_vrs = [vr[k] for k in inputs]
    out_vrs = [vr[k] for k in outputs]
    cols = [np.asarray(c, dtype=float) for c in inputs.values()]
    res = np.empty((n + 1, len(outputs)))
    for k in range(n):
        # The override is applied at the start of the next step, before the FMU's doStep.
        manipulator.slave_real_values(index, in_vrs, [float(c[k]) for c in cols])
        assert ex.step(1), f"libcosim step {k} failed: {ex.status()}"
        if k == 0:  # the last-value observer holds the outputs of the latest step only
            res[0] = np.nan
        res[k + 1] = observer.last_real_values(index, out_vrs)
    return res


def ecos_or_skip():
    try:
        import ecospy  # loads libecosc.so, which needs libtbb.so.12
    except OSError as exc:
        pytest.skip(f"ecospy's native library cannot be loaded ({exc}); on Debian: apt-get install -y libtbb12 "
                    f"(tests/run does this when it runs as root)")
    ecospy.EcosLib.set_log_level("warn")
    return ecospy


def run_ecos(path, params, inputs, n, outputs, instance="m"):
    ecospy = ecos_or_skip()
    structure = ecospy.EcosSimulationStructure()
    structure.add_model(instance, str(path))
    init = {f"{instance}::{k}": float(v) for k, v in params.items()}
    init.update({f"{instance}::{k}": float(col[0]) for k, col in inputs.items()})
    structure.add_parameter_set("init", init)
    sim = ecospy.EcosSimulation(structure=structure, step_size=H)
    try:
        sim.init(parameter_set="init")
        ids = [f"{instance}::{k}" for k in outputs]
        res = np.empty((n + 1, len(outputs)))
        res[0] = [sim.get_real(i) for i in ids]
        for k in range(n):
            for name, col in inputs.items():
                sim.set_real(f"{instance}::{name}", float(col[k]))
            sim.step(1)
            res[k + 1] = [sim.get_real(i) for i in ids]
        sim.terminate()
    finally:
        sim.free()
    return res


def _compare(importer, name, got, ref, outputs, skip_first=False):
    rows = slice(1, None) if skip_first else slice(None)
    got, ref = got[rows], ref[rows]
    times = (np.arange(len(ref)) + (1 if skip_first else 0)) * H
    worst = float(np.max(np.abs(got - ref)))
    j = int(np.argmax(np.max(np.abs(got - ref), axis=0)))
    report(f"{importer} vs fmpy, {name}: max |diff| = {worst:.1e} over {len(outputs)} outputs "
           f"({len(ref)} steps of 5 ms; largest in {outputs[j]})")
    assert worst <= TOL, f"{importer} differs from fmpy for {name}: " + first_mismatch(got, ref, outputs, times, TOL)
    return worst


def _assert_order_matters(info, new_sim, params, inputs, n, outputs, ref, got, importer):
    """The agreement pins the input-setting order: the same run with every input applied one
    step late (what a master that sets inputs after doStep would do) is far from both."""
    late = {k: np.concatenate([v[:1], v[:-1]]) for k, v in inputs.items()}
    shifted = run_fmpy(info, new_sim, params, late, n, outputs)
    gap = float(np.nanmax(np.abs(shifted[1:] - ref[1:])))
    assert gap > 1e3 * TOL, f"{info.name}: a one-step input delay changes only {gap:.1e}: the test cannot see the order"
    assert float(np.nanmax(np.abs(shifted[1:] - got[1:]))) > 1e3 * TOL, f"{importer} applies inputs one step late"


# --------------------------------------------------------------------------- tests

def test_libcosim_runs_every_fmu_like_fmpy(fmu, new_sim):
    params, inputs, n = _scenario(fmu)
    outputs = fmu.real_outputs
    ref = run_fmpy(fmu, new_sim, params, inputs, n, outputs)
    got = run_libcosim(fmu.path, params, inputs, n, outputs)
    _compare("libcosim", fmu.name, got, ref, outputs, skip_first=True)
    assert np.ptp(ref, axis=0).max() > 1e-3, "the scenario moved nothing"
    _assert_order_matters(fmu, new_sim, params, inputs, n, outputs, ref, got, "libcosim")


def test_ecos_runs_every_fmu_like_fmpy(fmu, new_sim):
    params, inputs, n = _scenario(fmu)
    outputs = fmu.real_outputs
    ref = run_fmpy(fmu, new_sim, params, inputs, n, outputs)
    got = run_ecos(fmu.path, params, inputs, n, outputs)
    _compare("Ecos", fmu.name, got, ref, outputs)
    _assert_order_matters(fmu, new_sim, params, inputs, n, outputs, ref, got, "Ecos")


# --------------------------------------------------------------------------- interpolated inputs

def _run_with_input_derivatives(sim, info, t0, h, n, values, slopes, outputs, read_every):
    """Like Sim.run, also calling fmi2SetRealInputDerivatives (order 1) at each step when slopes
    are given (arrays of length n, the inputs' rates over each step)."""
    from ctypes import c_double, c_int, c_uint
    names = list(values)
    k_in = len(names)
    vr = (c_uint * k_in)(*[info.var(x).vr for x in names])
    order = (c_int * k_in)(*([1] * k_in))
    val = (c_double * k_in)()
    vr_out = (c_uint * len(outputs))(*[info.var(x).vr for x in outputs])
    out = (c_double * len(outputs))()
    f_set, f_der = sim.fn["fmi2SetReal"], sim.fn["fmi2SetRealInputDerivatives"]
    f_step, f_get = sim.fn["fmi2DoStep"], sim.fn["fmi2GetReal"]
    res = []
    for k in range(n):
        for j, x in enumerate(names):
            val[j] = values[x][k]
        sim.check(f_set(sim.c, vr, k_in, val), "fmi2SetReal")
        if slopes is not None:
            for j, x in enumerate(names):
                val[j] = slopes[x][k]
            sim.check(f_der(sim.c, vr, k_in, order, val), "fmi2SetRealInputDerivatives")
        sim.check(f_step(sim.c, t0 + k * h, h, 1), "fmi2DoStep")
        if (k + 1) % read_every == 0:
            sim.check(f_get(sim.c, vr_out, len(outputs), out), "fmi2GetReal")
            res.append(out[:])
    return np.array(res)


def test_first_order_input_derivatives_make_5ms_steps_match_fine_steps(plant, new_sim):
    """canInterpolateInputs (GimbalPlant): with the value and the first derivative of each input
    set at every communication point, the plant sees the inputs as ramps over the step. Driven
    through the chirp at 5 ms, it then matches a 0.1 ms run far better than with held inputs.
    The voltage (8 V + 2 V sine) keeps the elevation sliding one way: through rate reversals the
    LuGre stick-slip amplifies any timing difference, held or interpolated alike."""
    assert plant.md.coSimulation.canInterpolateInputs
    stop, h_fine, h = 10.0, 1e-4, 5e-3
    ratio = round(h / h_fine)
    outputs = ["omega_el", "theta", "i_el", "T_bal_el"]

    def signals(t):
        return {"a_B_z": paper_a_B_z(t), "u_el": 8.0 + 2.0 * np.sin(2 * np.pi * 1.7 * t), "a_B_x": 3.0 * np.cos(2 * np.pi * 2.3 * t)}

    def run(step, with_slopes):
        n = round(stop / step)
        t = np.arange(n + 1) * step
        v = signals(t)
        values = {k: x[:-1] for k, x in v.items()}
        slopes = {k: np.diff(x) / step for k, x in v.items()} if with_slopes else None
        sim = new_sim(plant)
        sim.init(params={"omega_el_0": 0.2}, inputs={k: x[0] for k, x in values.items()}, stop=stop, tolerance=1e-9)
        return _run_with_input_derivatives(sim, plant, 0.0, step, n, values, slopes, outputs,
                                           ratio if step == h_fine else 1)

    ref = run(h_fine, True)  # the inputs' piecewise-linear interpolation at 0.1 ms
    held = run(h, False)
    ramps = run(h, True)
    scale = np.max(np.abs(ref), axis=0)
    err_held = np.max(np.abs(held - ref), axis=0) / scale
    err_ramps = np.max(np.abs(ramps - ref), axis=0) / scale
    report("input derivatives, plant through the chirp, 5 ms vs 0.1 ms: max error / range "
           + ", ".join(f"{x} held {a:.1e} -> ramps {b:.1e}" for x, a, b in zip(outputs, err_held, err_ramps)))
    assert np.all(err_ramps < err_held / 20), "first-order input derivatives should cut the 5 ms error by far"
    assert np.all(err_ramps < 2e-3)


def test_input_derivatives_are_refused_where_inputs_are_held(controller, new_sim):
    from ctypes import c_double, c_int, c_uint
    assert not controller.md.coSimulation.canInterpolateInputs
    sim = new_sim(controller)
    sim.init(stop=1.0)
    st = sim.call("fmi2SetRealInputDerivatives", (c_uint * 1)(controller.var("a_B_z").vr), 1, (c_int * 1)(1),
                  (c_double * 1)(1.0))
    assert st == 3 and "canInterpolateInputs" in sim.log_text()
