"""The Reference FMUs' fmusim 0.0.39 as a Model Exchange importer of GimbalClosedLoop, call by
call (fmusim/FMI2MESimulation.c, FMICVode.c, FMIEuler.c; read, not copied): what a user of its
Model Exchange gets, and which settings give the right result. Documented in README ("Other
importers").

- fmusim restarts CVODE after an event only when the FMU reports changed states or nominals
  (`resetSolver |= nominalsOfContinuousStatesChanged || valuesOfContinuousStatesChanged`). A
  sample changes the held voltages, not a state: FMI 2.0.4 section 3.2.2 says that then
  "valuesOfContinuousStatesChanged must return fmi2False", and FMI 3.0 section 3.1 asks the
  importer to "restart the integration algorithm when leaving Event Mode". So the FMU says
  false, and fmusim's CVODE keeps the history it built past t_k with the old voltage: the
  held voltage's step makes the armature currents' derivatives jump by du / L, which that
  history cannot cross at the tolerance (fmpy's CVODE, SUNDIALS 7.5, gives up right after the
  first sample; the issue saw fmusim's own drift by 4.4e-4 rad/s), while the same loop with a
  restart at every event agrees with the Co-Simulation run to the tolerance.
- fmusim's default solver is explicit Euler at the output interval (the DefaultExperiment's
  5 ms): on this stiff plant it diverges, and the FMU refuses the first non-finite state vector
  with a message naming it. Euler is stable below 2 / |lambda| of the fastest eigenvalue of the
  exact Jacobian; the test finds that bound and runs fmusim's Euler loop under it.

The CVODE here is fmpy's (fmpy.sundials.CVodeSolver: BDF, CV_NORMAL, abstol = nominal * rtol, no
stop time), set up as fmusim sets up its own.
"""

from __future__ import annotations

from ctypes import byref, c_double

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy import calloc, free
from fmpy.fmi1 import FMICallException
from fmpy.logging import addLoggerProxy
from fmpy.fmi2 import (FMU2Model, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.sundials import CVodeSolver

from fmu_helpers import report

T = 0.005  # T_sample and the DefaultExperiment's stepSize: fmusim's default output interval
STEP_AT, REF = 0.1, 0.2  # omega_el_ref steps to 0.2 rad/s at t = 0.1 s (an input event)
RTOL = 1e-8  # fmusim --tolerance 1e-8


def _close(a: float, b: float) -> bool:
    """fmusim's FMIIsClose (FMIUtil.c): absolute or relative 1e-5."""
    return abs(a - b) <= 1e-5 or abs(a - b) <= 1e-5 * max(abs(a), abs(b))


class _NoInput:
    def apply(self, t):  # fmpy's root function applies inputs; there are no event indicators
        pass


def _instance(info, name: str, messages: list[tuple[int, str]]) -> FMU2Model:
    """A Model Exchange instance whose messages land in `messages` as (status, text)."""
    def logger(_env, _name, status, _category, message):
        messages.append((status, message.decode()))

    fmu = FMU2Model(guid=info.md.guid, unzipDirectory=str(info.unzipdir),
                    modelIdentifier=info.md.modelExchange.modelIdentifier, instanceName=name)
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    addLoggerProxy(byref(callbacks))  # fmpy's native proxy formats the message with its arguments
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    fmu.instantiate(callbacks=callbacks)
    return fmu


def fmusim_me(info, stop: float, interval: float, solver: str, restart_every_event: bool = False,
              messages: list[tuple[int, str]] | None = None):
    """fmusim's FMI 2.0 Model Exchange loop on GimbalClosedLoop with default parameters;
    omega_el_ref = 0 before STEP_AT and REF from the input event there on. Returns the times and
    omega_el recorded at the output points, and every FMU message."""
    messages = [] if messages is None else messages
    fmu = _instance(info, "fmusim", messages)
    ref = info.var("omega_el_ref").vr
    omega = info.var("omega_el").vr
    nx = len(info.md.derivatives)
    fmu.setupExperiment(tolerance=RTOL, startTime=0.0, stopTime=stop)
    fmu.enterInitializationMode()
    fmu.setReal([ref], [0.0])
    fmu.exitInitializationMode()
    while True:
        info_ = fmu.newDiscreteStates()
        if not info_[0]:
            break
    next_defined, next_time = info_[4], info_[5]
    fmu.enterContinuousTimeMode()
    x = (c_double * nx)()
    dx = (c_double * nx)()
    time = 0.0
    if solver == "cvode":
        cvode = CVodeSolver(nx=nx, nz=0, get_x=fmu.getContinuousStates, set_x=fmu.setContinuousStates,
                            get_dx=fmu.getDerivatives, get_z=fmu.getEventIndicators,
                            get_nominals=fmu.getNominalsOfContinuousStates, set_time=fmu.setTime,
                            input=_NoInput(), startTime=0.0, relativeTolerance=RTOL)
    times, rates = [0.0], [fmu.getReal([omega])[0]]
    n_steps = 0
    input_done = False
    while not (time > stop or _close(time, stop)):
        regular = (n_steps + 1) * interval
        point = regular
        input_time = STEP_AT if not input_done else np.inf
        if point > input_time and not _close(point, input_time):
            point = input_time
        if next_defined and point > next_time and not _close(point, next_time):
            point = next_time
        if point > stop and not _close(point, stop):
            point = stop
        input_event = _close(point, input_time)
        time_event = next_defined and _close(point, next_time)
        if solver == "cvode":
            _, _, time = cvode.step(time, point)
        else:  # FMIEulerStep: x += (point - t) dx, the derivatives at the step's start
            fmu.getContinuousStates(x, nx)
            fmu.getDerivatives(dx, nx)
            for i in range(nx):
                x[i] += (point - time) * dx[i]
            fmu.setContinuousStates(x, nx)
            time = point
        fmu.setTime(time)
        if _close(time, regular):
            n_steps += 1
        step_event, terminate = fmu.completedIntegratorStep()
        assert not terminate
        if input_event or time_event or step_event:
            fmu.enterEventMode()
            if input_event:
                fmu.setReal([ref], [REF])
                input_done = True
            reset = False
            while True:
                needed, terminate, nominals, values, next_defined, next_time = fmu.newDiscreteStates()
                assert not terminate
                reset |= nominals or values
                if not needed:
                    break
            fmu.enterContinuousTimeMode()
            if solver == "cvode" and (reset or restart_every_event):
                cvode.reset(time)
        if _close(time, regular):
            times.append(time)
            rates.append(fmu.getReal([omega])[0])
    fmu.terminate()
    fmu.freeInstance()
    return np.array(times), np.array(rates), messages


def _co_simulation(info, stop: float) -> np.ndarray:
    """The FMU's own integration, the same reference step: omega_el at each k T."""
    rows = np.array([(0.0, 0.0), (STEP_AT, 0.0), (STEP_AT, REF), (stop, REF)],
                    dtype=[("time", float), ("omega_el_ref", float)])
    result = simulate_fmu(str(info.path), stop_time=stop, output_interval=T, input=rows,
                          output=["omega_el"])
    return result["omega_el"]


def test_fmusims_cvode_goes_wrong_without_a_restart_and_agrees_with_one(closed_loop):
    stop = 1.0
    reference = _co_simulation(closed_loop, stop)
    t, restarted, _ = fmusim_me(closed_loop, stop, T, "cvode", restart_every_event=True)
    assert len(t) == len(reference) and np.allclose(t, np.arange(len(t)) * T)
    restart = np.max(np.abs(restarted - reference))
    assert restart < 1e-6, "with a restart at every event, the tolerance's accuracy"
    # fmusim's loop as it is. A sample steps the held voltage, so the armature currents'
    # derivatives jump by du / L; a BDF history built on the old voltage (and past t_k) either
    # cannot meet the tolerance across that jump (CVODE gives up) or carries it on (a drift).
    try:
        _, plain, _ = fmusim_me(closed_loop, stop, T, "cvode")
    except RuntimeError as e:
        assert "CVode error" in str(e), e
        outcome = f"CVODE fails ({str(e).split(': ')[-1][:60]}...)"
    else:
        drift = np.max(np.abs(plain - reference))
        assert drift > 30 * restart, f"fmusim's loop as it is ({drift:.1e} rad/s): the drift README describes"
        outcome = f"omega_el within {drift:.1e} rad/s of CS"
    report(f"fmusim 0.0.39 ME loop, CVODE rtol {RTOL}: without a restart at a sample {outcome}; "
           f"with a restart at every event within {restart:.1e} rad/s of CS")


def _euler_bound(info, omega_el_0: float) -> tuple[float, complex]:
    """The largest step explicit Euler is stable at, from the eigenvalues of the exact Jacobian
    (fmi2GetDirectionalDerivative) after initialization with the elevation at omega_el_0, and
    the fastest eigenvalue."""
    fmu = _instance(info, "jacobian", [])
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([info.var("omega_el_0").vr], [omega_el_0])
    fmu.exitInitializationMode()
    fmu.newDiscreteStates()
    fmu.enterContinuousTimeMode()
    states = [d.variable.derivative.valueReference for d in info.md.derivatives]
    derivatives = [d.variable.valueReference for d in info.md.derivatives]
    jac = np.column_stack([fmu.getDirectionalDerivative(derivatives, [s], [1.0]) for s in states])
    fmu.terminate()
    fmu.freeInstance()
    lam = np.linalg.eigvals(jac)
    lam = lam[lam.real < 0]  # the decaying modes; a zero one (an integrator) bounds nothing
    # |1 + h lambda| <= 1  <=>  h <= -2 Re(lambda) / |lambda|^2, for each eigenvalue.
    return float(np.min(-2 * lam.real / np.abs(lam) ** 2)), complex(lam[np.argmax(np.abs(lam))])


def test_fmusims_euler_diverges_at_the_output_interval_and_runs_below_the_stability_bound(closed_loop):
    info = closed_loop
    messages: list[tuple[int, str]] = []
    with pytest.raises(FMICallException, match="fmi2SetContinuousStates"):
        fmusim_me(info, 0.5, T, "euler", messages=messages)
    refusal = [m for status, m in messages if status >= 3]
    assert refusal and "refused, the states keep their previous values" in refusal[-1], messages[-3:]
    bounds = {omega: _euler_bound(info, omega) for omega in (0.0, REF)}
    bound = min(b for b, _ in bounds.values())
    report("explicit Euler on GimbalClosedLoop: stable for h < " + ", ".join(
        f"{b:.2e} s at omega_el {omega} rad/s (fastest eigenvalue {lam:.3e} 1/s)" for omega, (b, lam) in bounds.items()))
    assert bound < T / 5, "the default output interval is far outside Euler's stability region"
    h = T / np.ceil(T / (0.8 * bound))  # a divisor of T under the bound
    stop = 0.3
    t, rates, _ = fmusim_me(info, stop, h, "euler")
    assert np.all(np.isfinite(rates)) and np.max(np.abs(rates)) < 1.0
    samples = np.isclose(np.remainder(t + h / 2, T), h / 2)  # the output points k T
    error = np.max(np.abs(rates[samples] - _co_simulation(info, stop)))
    report(f"fmusim 0.0.39 ME loop, explicit Euler at h = T/{round(T / h)} = {h:.2e} s: omega_el within "
           f"{error:.1e} rad/s of CS over {stop} s (the step to {REF} rad/s included)")
    assert error < 0.05 * REF, "Euler under its stability bound follows the Co-Simulation run"

