"""Model Exchange of the sampled FMUs (GimbalClosedLoop, GimbalController) is the same system as
their Co-Simulation: the samples t_k = t_0 + k T_sample are time events (nextEventTime), the
controller's update runs in Event Mode, its voltages are discrete.

- fmpy's Model Exchange loop (CVode, relative tolerance 1e-10) drives the closed loop at the paper's
  operating point (elevation turning at 0.2 rad/s, PI 130 / 1600) under a vertical and a horizontal
  vibration, with every ff_mode 0-3 (mode 2 with the computation delay) and the sensors on (gyro and
  accelerometer bandwidth, which are continuous states here, noise, bias, 19-bit encoders). The
  vibration is held per 1 ms (each table time repeated: fmpy's ME loop stops there, as an input
  event, and its CS loop holds the same value over each 1 ms step), so both interfaces see the same
  input and the only difference left is the integrators'. The rates agree to 1e-6 rad/s and better,
  the voltages between samples to 1e-4 V.
- The controller alone under fmpy's ME gives the voltages of its CS run bit for bit, and they
  change only at the sample instants (between the two rows fmpy records at each event).
- The FMI 3.0 closed loop under fmpy's ME equals the FMI 2.0 one.
- ModelStructure: the voltages are discrete outputs (they change only in Event Mode) that depend
  on what their sample reads there (references, sensors, the closed loop's states); the state
  derivatives list states and continuous inputs, never a voltage; the directional derivatives of
  the closed loop's 14 state derivatives equal central differences.
"""

from __future__ import annotations

from ctypes import c_double

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.fmi2 import FMU2Model

from fmi3_helpers import fmu3_path
from fmu_helpers import PAPER_PARAMS, paper_a_B_z, report

D = 1e-3  # the input table's and the CS communication step
T = 0.005
SENSORS = {"gyro_bandwidth": 300.0, "acc_bandwidth": 400.0, "gyro_noise_psd": 8.46e-12,
           "acc_noise_psd": 9.62e-7, "encoder_bits": 19, "gyro_bias_el": 1e-4, "sensor_seed": 7}
VOLTAGES = ["u_el", "u_az", "u_ff_el", "u_fb_el"]


def _stairs(stop, columns):
    """An fmpy input table holding each value over [t_j, t_j + D): every inner time repeated."""
    t = np.arange(round(stop / D)) * D
    times = np.repeat(np.append(t, stop), 2)[1:-1]
    rows = np.zeros(len(times), dtype=[("time", np.float64)] + [(n, np.float64) for n in columns])
    rows["time"] = times
    for n, f in columns.items():
        rows[n] = np.repeat(f(t), 2)
    return rows


def _at_grid(result, n):
    """The rows of an fmpy ME result at the n + 1 points j D: the last one at each time (after
    an event, the value from then on)."""
    grid = np.arange(n + 1) * D
    last = np.searchsorted(result["time"], grid + 1e-12, side="right") - 1
    assert np.allclose(result["time"][last], grid, rtol=0, atol=1e-9), "fmpy missed a grid point"
    return result[last]


def _between_samples(n):
    """Grid points that are not sample instants: there CS (the sample held over the step just
    ended) and ME (the sample since the last event) show the same voltage."""
    return np.arange(n + 1) % round(T / D) != 0


def _both(path, stop, inputs, start, outputs, rtol=1e-10):
    cs = simulate_fmu(str(path), stop_time=stop, output_interval=D, input=inputs, start_values=start,
                      output=outputs)
    me = simulate_fmu(str(path), fmi_type="ModelExchange", solver="CVode", relative_tolerance=rtol,
                      stop_time=stop, output_interval=D, input=inputs, start_values=start, output=outputs)
    return cs, me


@pytest.mark.parametrize("ff_mode", [0, 1, 2, 3])
def test_closed_loop_model_exchange_reproduces_co_simulation(closed_loop, ff_mode):
    stop = 10.0 if ff_mode == 1 else 2.0  # the paper's 10 s run once, the other modes shorter
    n = round(stop / D)
    inputs = _stairs(stop, {"a_B_z": lambda t: paper_a_B_z(t), "a_B_x": lambda t: 2.0 * np.sin(2 * np.pi * 3 * t)})
    # ff_mode 2 with the computation delay (u_k from t_k+1 on), the others without.
    start = dict(PAPER_PARAMS, omega_el_ref=0.2, ff_mode=ff_mode, ff_az_P_xc=0.3,
                 computation_delay=ff_mode == 2, **SENSORS)
    outputs = ["omega_el", "omega_az", "theta", "i_el", *VOLTAGES]
    cs, me = _both(closed_loop.path, stop, inputs, start, outputs)
    assert len(cs) == n + 1
    got = _at_grid(me, n)
    rate = np.max(np.abs(got["omega_el"] - cs["omega_el"]))
    rate_az = np.max(np.abs(got["omega_az"] - cs["omega_az"]))
    off = _between_samples(n)
    volts = max(np.max(np.abs(got[v][off] - cs[v][off])) for v in VOLTAGES)
    report(f"closed loop, ff_mode {ff_mode}, sensors on, {stop:g} s: fmpy ME (CVode 1e-10) vs CS: "
           f"rate error differs by {rate:.1e} (el), {rate_az:.1e} (az) rad/s, voltages by {volts:.1e} V")
    assert rate < 1e-6 and rate_az < 1e-6, f"ME and CS rates differ by {rate:.2e}, {rate_az:.2e} rad/s"
    assert volts < 1e-4, f"ME and CS voltages differ by {volts:.2e} V between samples"
    # Not a run where nothing happens: the vibration moves the rate, the voltage works.
    assert np.ptp(cs["omega_el"]) > 1e-3 and np.ptp(cs["u_el"]) > 0.5


def test_controller_model_exchange_gives_the_co_simulation_voltages_at_the_sample_instants(controller):
    stop = 1.0
    n = round(stop / D)
    inputs = _stairs(stop, {
        "omega_el": lambda t: 0.2 + 0.01 * np.sin(2 * np.pi * 4 * t), "theta": lambda t: 0.2 * t,
        "omega_az": lambda t: 0.01 * np.cos(2 * np.pi * 2 * t),
        "a_B_z": lambda t: 9.81 + 8 * np.sin(2 * np.pi * 3 * t), "a_B_x": lambda t: np.cos(2 * np.pi * 5 * t)})
    for ff_mode in range(4):
        for delay in (False, True):
            start = dict(omega_el_ref=0.2, ff_mode=ff_mode, computation_delay=delay, ff_az_P_xc=0.3,
                         **{k: v for k, v in SENSORS.items() if "bandwidth" not in k})
            cs, me = _both(controller.path, stop, inputs, start, VOLTAGES)
            got = _at_grid(me, n)
            off = _between_samples(n)
            for v in VOLTAGES:
                assert np.array_equal(got[v][off], cs[v][off]), f"ff_mode {ff_mode}, delay {delay}: {v}"
            # Discrete: a voltage changes only between the two rows fmpy records at a sample.
            u, t = me["u_el"], me["time"]
            changed = np.nonzero(np.diff(u) != 0)[0]
            assert len(changed) > 100
            assert np.all(t[changed] == t[changed + 1]), "a voltage changed between events"
            k = t[changed] / T
            assert np.allclose(k, np.round(k), rtol=0, atol=1e-6), "a voltage changed off a sample instant"


def test_fmi3_closed_loop_model_exchange_equals_fmi2(closed_loop):
    stop = 0.5
    inputs = _stairs(stop, {"a_B_z": lambda t: paper_a_B_z(t)})
    kw = dict(fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-10, stop_time=stop,
              output_interval=D, input=inputs, start_values=dict(PAPER_PARAMS, omega_el_ref=0.2, ff_mode=1, **SENSORS),
              output=["omega_el", "u_el"])
    r2 = simulate_fmu(str(closed_loop.path), **kw)
    r3 = simulate_fmu(str(fmu3_path("GimbalClosedLoop")), **kw)
    assert len(r2) == len(r3) > 500
    for n in ("omega_el", "u_el"):
        assert np.max(np.abs(r3[n] - r2[n])) <= 1e-12 * max(1.0, np.max(np.abs(r2[n]))), n


def test_model_structure_declares_the_held_voltages_discrete(closed_loop, controller):
    # (FMU, states, event indicators: the end stops' two where the plant is inside).
    for info, states, indicators in ((closed_loop, 14, 2), (controller, 0, 0)):
        md = info.md
        assert md.modelExchange is not None and md.coSimulation is not None, info.name
        assert len(md.derivatives) == states and md.numberOfEventIndicators == indicators, info.name
        voltages = {v.name: v for v in md.modelVariables if v.name in VOLTAGES}
        assert all(v.variability == "discrete" for v in voltages.values())
        # What the sample reads in Event Mode (FMI 2.0: dependencies hold in Continuous-Time and
        # Event Mode): the references, the closed loop's measured states, the controller's sensors.
        for out in md.outputs:
            if out.variable.name in voltages:
                name, names = out.variable.name, {d.name for d in out.dependencies}
                axis = name.rsplit("_", 1)[1]
                read = {"psi", "theta"} if name.startswith("u_ff") else {f"omega_{axis}", f"omega_{axis}_ref"}
                if states:
                    read = {f"x_{n}" if not n.endswith("_ref") else n for n in read}
                else:
                    assert names <= {v.name for v in md.modelVariables if v.causality == "input"}, names
                assert read <= names, f"{info.name}: {name} depends on {names}"
        for der in md.derivatives:
            names = {d.name for d in der.dependencies}
            assert not names & set(voltages), f"{der.variable.name} lists a voltage: {names}"
            assert all(d.causality == "input" or d.name.startswith("x_") for d in der.dependencies)
    # The low-passes' derivatives: the gyros' on the rates (states), the accelerometer's on a_B.
    deps = {d.variable.name: {x.name for x in d.dependencies} for d in closed_loop.md.derivatives}
    assert deps["der(x_gyro_el)"] == {"x_omega_el", "x_gyro_el"}
    assert {"a_B_z", "x_acc_z"} <= deps["der(x_acc_z)"] and "a_B_x" not in deps["der(x_acc_z)"]
    # The plant's current derivative depends on the states, not on the (discrete) voltage; on the
    # bus voltage, which clips a held voltage it has fallen below since the sample.
    assert "x_i_el" in deps["der(x_i_el)"] and "u_bus" in deps["der(x_i_el)"]
    assert not {"u_el", "u_fb_el", "u_ff_el"} & deps["der(x_i_el)"]


def test_closed_loop_directional_derivatives_are_exact(closed_loop):
    info = closed_loop
    model = FMU2Model(guid=info.guid, unzipDirectory=str(info.unzipdir), modelIdentifier="GimbalClosedLoop",
                      instanceName="jacobian")
    model.instantiate()
    try:
        model.setupExperiment(startTime=0.0)
        model.enterInitializationMode()
        for name, value in dict(PAPER_PARAMS, omega_el_0=0.2, r_A_x=0.01, r_A_y=-0.02, **SENSORS).items():
            v = info.var(name)
            (model.setInteger if v.type == "Integer" else model.setReal)([v.vr], [value])
        model.setReal([info.var("a_B_z").vr, info.var("a_B_x").vr], [11.0, 0.7])
        model.exitInitializationMode()
        model.newDiscreteStates()
        model.enterContinuousTimeMode()
        md = info.md
        states = [d.variable.derivative.valueReference for d in md.derivatives]
        ders = [d.variable.valueReference for d in md.derivatives]
        nx = len(states)
        x0 = np.array(model.getReal(states))
        x0 = x0 + 0.01 * (1 + np.arange(nx)) * np.where(np.abs(x0) < 1e-3, 1e-3, 1.0)
        buf = (c_double * nx)(*x0)
        model.setContinuousStates(buf, nx)
        worst = 0.0
        for j in range(nx):
            col = np.array(model.getDirectionalDerivative(ders, [states[j]], [1.0]))
            h = 1e-6 * max(abs(x0[j]), 1e-3)
            diffs = []
            for s in (1, -1):
                x = x0.copy()
                x[j] += s * h
                model.setContinuousStates((c_double * nx)(*x), nx)
                diffs.append(np.array(model.getReal(ders)))
            model.setContinuousStates(buf, nx)
            fd = (diffs[0] - diffs[1]) / (2 * h)
            scale = np.maximum(np.abs(col), np.abs(fd))
            err = np.abs(col - fd) / np.maximum(scale, 1e-9)
            worst = max(worst, float(np.max(np.where(scale > 1e-6, err, 0.0))))
        report(f"closed loop ME: directional derivatives of the {nx} state derivatives by the {nx} states "
               f"vs central differences: max rel. diff {worst:.1e}")
        assert worst < 1e-4
    finally:
        model.terminate()
        model.freeInstance()
