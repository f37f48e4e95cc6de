"""The worker side: one FMU extracted once, one instance reset for every run, a tight stepping loop.

`FmuRunner(fmu_bytes)` unzips the FMU (given as bytes: workers share no file system with the
client) into a private temporary folder, loads its library (fmi2.Instance, through fmpy's
FMU2Slave) and instantiates it once. `run(settings, scenario)` then does, per run:

    fmi2Reset (the freshly instantiated state: every variable back at its start value)
    fmi2SetupExperiment(0, stop_time) -> settings set in Instantiated -> fmi2EnterInitializationMode
    -> the carrier inputs at t_0 -> fmi2ExitInitializationMode
    for k: fmi2SetReal(carrier inputs at t_k); fmi2DoStep(t_k, t_k+1 - t_k); fmi2GetReal(TRACE)

(fmpy's simulate_fmu makes the same calls in the same order, so a run equals a simulate_fmu run).
The calls go through fmi2.Instance; its stepping loop is compiled by numba (stepping.py) and calls
the FMU's FMI functions straight into numpy arrays, with no interpreter between two calls (each
status is checked).

A run that the FMU refuses (fmi2Error from a setter or at ExitInitializationMode, fmi2Discard
from a step, ...) comes back as {"status": "failed", "message": ...} with what the FMU logged;
the instance is reset (or, if even fmi2Reset fails, instantiated anew) for the next run.
"""

from __future__ import annotations

import io
import math
import shutil
import tempfile
import time
import zipfile

import numpy as np

from . import fmi2
from . import metrics as m
from . import scenario as sc


class RunFailed(fmi2.FmiError):
    """The FMU refused a call of this run; the message has the call, its status and the FMU's log."""


class FmuRunner:
    """One extracted FMU and one reusable Co-Simulation instance of it."""

    def __init__(self, fmu_bytes: bytes):
        self.dir = tempfile.mkdtemp(prefix="gimbal-sweep-")
        self.instance = None
        try:
            with zipfile.ZipFile(io.BytesIO(fmu_bytes)) as z:
                z.extractall(self.dir)
            try:
                self.fmu = fmi2.Fmu(self.dir)
            except fmi2.FmiError as e:
                raise RunFailed(str(e)) from None
            self.model_name = self.fmu.md.modelName
            self.vars = self.fmu.vars
            missing = [n for n in m.TRACE if n not in self.vars]
            if missing:
                raise RunFailed(f"{self.model_name} lacks the outputs {missing}: the study tool drives "
                                "GimbalClosedLoop.fmu")
            self.defaults = {n: v.start for n, v in self.vars.items()}
            # fmi2Warning passes, as in fmpy; the error message quotes the last 5 records on one line.
            self.instance = fmi2.Instance(self.fmu, "gimbal_sweep", accept=fmi2.WARNING, error=RunFailed)
            self.instance.log_tail, self.instance.log_separator = 5, " | "
            self.instantiations = 1
            self.instance.compile_trace()  # on a worker: while the cluster starts, not in the first run
        except BaseException:
            self.close()
            raise
        self.fresh = True

    @property
    def c(self):
        """The fmi2Component of the instance (None once closed)."""
        return self.instance.c if self.instance is not None else None

    def _fresh_instance(self) -> None:
        """The instance as just instantiated: fmi2Reset, or a new instance if reset fails."""
        if self.fresh:
            return
        if self.instance.call("fmi2Reset") != fmi2.OK:
            self.instance.instantiate()
            self.instantiations += 1
        self.fresh = True

    # -- one run
    def run(self, settings: dict, scn: dict) -> dict:
        """Run one configuration: settings (name -> value, parameters and constant inputs) on the
        scenario scn; returns the metrics, status, message and timings."""
        t_start = time.perf_counter()
        inst = self.instance
        inst.log.clear()
        try:
            self._fresh_instance()
            self.fresh = False
            t = sc.times(scn)
            sig = sc.signals(scn, t)
            inst.setup(0.0, float(t[-1]))
            inst.set(settings)
            inst.enter_init()
            names = list(sig)
            inputs = np.column_stack([sig[n] for n in names])
            inst.set({n: float(inputs[0, j]) for j, n in enumerate(names)})
            inst.exit_init()
            t_init = time.perf_counter()
            trace = inst.trace(t[:-1], np.diff(t), names, inputs, m.TRACE)
            t_loop = time.perf_counter()
            u_max = float(settings.get("u_max", self.defaults["u_max"]))
            out = m.run_metrics(t, trace, float(settings.get("omega_el_ref", self.defaults["omega_el_ref"])),
                                float(settings.get("omega_az_ref", self.defaults["omega_az_ref"])),
                                scn["settle"], u_max, scn["step"])
            status, message = "ok", ""
        except RunFailed as e:
            out = {k: math.nan for k in m.COLUMNS}
            status, message = "failed", str(e)
            t_init = t_loop = time.perf_counter()
        t_end = time.perf_counter()
        return {"status": status, "message": message, **out, "init_s": t_init - t_start,
                "loop_s": t_loop - t_init, "metrics_s": t_end - t_loop}

    def close(self) -> None:
        """Free the instance, unload the library, delete the extracted FMU."""
        if self.instance is not None:
            self.instance.free()
            self.instance = None
        shutil.rmtree(self.dir, ignore_errors=True)
