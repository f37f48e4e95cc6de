#!/usr/bin/env python3
"""Plant FMU + controller FMU wired by name in a small co-simulation master, against the closed loop.

Every controller output that is a plant input (u_az, u_el) and every plant output that is a
controller input (omega_az, omega_el, psi, theta) is connected; the connections are computed
from the two model descriptions, not written down. The remaining inputs (carrier motion, rate
references) come from the scenario, parameters go to every FMU that has them. The master is a
loop over fmpy.fmi2.FMU2Slave instances:

  Gauss-Seidel, controller first: controller <- plant outputs(t); controller.doStep;
                                  plant <- controller outputs; plant.doStep
  Jacobi: both read the other's outputs at t, then both step: the plant gets the voltage
          one communication step late.

Scenario: the paper's (Sec. IV) with ff_mode 1, 10 s, a_B_z held per communication step. Cases:
Gauss-Seidel and Jacobi at h = T_sample = 5 ms, and Gauss-Seidel at h = 10 ms and 20 ms (the
controller FMU then runs 2 or 4 samples per step on held inputs and the plant receives only the
last one), each compared with the closed-loop FMU at the same communication step, which samples
exactly inside.

    .venv/bin/python examples/cosimulation.py [--out DIR]

Writes cosimulation.png and cosimulation.{csv,txt}. Fails unless Gauss-Seidel at 5 ms matches the
closed loop within 1e-9 rad/s.
"""

from __future__ import annotations

import shutil
import tempfile

import numpy as np

import _common as c

STOP = 10.0
SETTLE = 1.0
T_SAMPLE = 0.005
GS_TOL = 1e-9
RECORD = ["omega_el", "theta", "u_el"]


class Wired:
    """Two FMUs and the by-name connections between them."""

    def __init__(self, plant_fmu: str, ctrl_fmu: str, tmp: str):
        from fmpy import extract, read_model_description
        self.md = {"plant": read_model_description(plant_fmu), "controller": read_model_description(ctrl_fmu)}
        self.dirs = {"plant": extract(plant_fmu, unzipdir=f"{tmp}/plant"),
                     "controller": extract(ctrl_fmu, unzipdir=f"{tmp}/controller")}
        self.vars = {k: {v.name: v for v in md.modelVariables} for k, md in self.md.items()}
        p_in, p_out = c.names(self.md["plant"], "input"), c.names(self.md["plant"], "output")
        c_in, c_out = c.names(self.md["controller"], "input"), c.names(self.md["controller"], "output")
        self.to_plant = [n for n in c_out if n in p_in]        # controller output -> plant input
        self.to_controller = [n for n in p_out if n in c_in]   # plant output -> controller input
        # The open Real inputs (pointing_mode, an Integer, keeps its start value: rate references).
        real = {k: {n for n, v in self.vars[k].items() if v.type == "Real"} for k in self.vars}
        self.external = {"plant": [n for n in p_in if n not in self.to_plant and n in real["plant"]],
                         "controller": [n for n in c_in if n not in self.to_controller and n in real["controller"]]}
        c.check(self.to_plant and self.to_controller, "no connections by name between plant and controller")

    def vr(self, fmu: str, names):
        return [self.vars[fmu][n].valueReference for n in names]

    def _new(self, fmu: str, params: dict, t_stop: float):
        from fmpy.fmi2 import FMU2Slave
        md = self.md[fmu]
        s = FMU2Slave(guid=md.guid, unzipDirectory=self.dirs[fmu],
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=fmu)
        s.instantiate()
        s.setupExperiment(startTime=0.0, stopTime=t_stop)
        for name, value in params.items():
            v = self.vars[fmu].get(name)
            if v is None or v.causality != "parameter":
                continue
            if v.type == "Real":
                s.setReal([v.valueReference], [float(value)])
            elif v.type == "Integer":
                s.setInteger([v.valueReference], [int(value)])
            elif v.type == "Boolean":
                s.setBoolean([v.valueReference], [bool(value)])
        return s

    def run(self, h: float, order: str, params: dict, external, stop: float = STOP) -> dict:
        """external(t) -> {input name: value}; returns the RECORD outputs on the grid k h."""
        n = int(round(stop / h))
        p = self._new("plant", params, stop)
        k_ = self._new("controller", params, stop)
        vr_y = self.vr("plant", self.to_controller)
        vr_yc = self.vr("controller", self.to_controller)
        vr_u = self.vr("controller", self.to_plant)
        vr_up = self.vr("plant", self.to_plant)
        ext = {f: (self.external[f], self.vr(f, self.external[f])) for f in ("plant", "controller")}
        rec = [(("plant" if r in self.vars["plant"] and self.vars["plant"][r].causality == "output" else "controller"),
                r) for r in RECORD]

        def set_ext(fmu, inst, t):
            # Open inputs the scenario does not drive (the aircraft's motion, which carrier_frame 0
            # does not read) stay at their start values, as in an SSP master.
            names, vrs = ext[fmu]
            e = external(t)
            inst.setReal(vrs, [e[nm] if nm in e else float(self.vars[fmu][nm].start) for nm in names])

        inst = {"plant": p, "controller": k_}
        set_ext("plant", p, 0.0)
        p.enterInitializationMode()
        p.exitInitializationMode()
        k_.setReal(vr_yc, p.getReal(vr_y))
        set_ext("controller", k_, 0.0)
        k_.enterInitializationMode()
        k_.exitInitializationMode()
        p.setReal(vr_up, k_.getReal(vr_u))

        out = np.empty((n + 1, len(RECORD)))

        def record(row):
            out[row] = [inst[f].getReal(self.vr(f, [r]))[0] for f, r in rec]

        record(0)
        try:
            for i in range(n):
                t = i * h
                if order == "gauss-seidel":   # controller first, the plant gets this step's voltage
                    k_.setReal(vr_yc, p.getReal(vr_y))
                    set_ext("controller", k_, t)
                    k_.doStep(t, h)
                    p.setReal(vr_up, k_.getReal(vr_u))
                    set_ext("plant", p, t)
                    p.doStep(t, h)
                elif order == "jacobi":       # both read outputs at t, then both step
                    y, u = p.getReal(vr_y), k_.getReal(vr_u)
                    k_.setReal(vr_yc, y)
                    set_ext("controller", k_, t)
                    p.setReal(vr_up, u)
                    set_ext("plant", p, t)
                    k_.doStep(t, h)
                    p.doStep(t, h)
                else:
                    raise ValueError(order)
                record(i + 1)
        finally:
            for s in (p, k_):
                s.terminate()
                s.freeInstance()
        return {"time": np.arange(n + 1) * h, **{r: out[:, j] for j, r in enumerate(RECORD)}}


def closed_loop(fmu: str, md, h: float, params: dict, stop: float = STOP) -> dict:
    from fmpy import simulate_fmu
    n = int(round(stop / h))
    t = np.arange(n + 1) * h
    sig = c.input_signals(md, t, a_B_z=c.chirp(t, STOP), omega_el_ref=c.OMEGA_EL_REF)
    res = simulate_fmu(fmu, stop_time=stop, output_interval=h, input=sig, start_values=params, output=RECORD)
    return {"time": res["time"], **{r: res[r] for r in RECORD}}


def rms_after(res, t0=SETTLE):
    e = res["omega_el"] - c.OMEGA_EL_REF
    return float(np.sqrt(np.mean(e[res["time"] >= t0] ** 2)))


def main(argv=None) -> dict:
    p = c.arg_parser(__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=STOP, help=f"simulated time (default {STOP:g} s)")
    args = p.parse_args(argv)
    out = c.out_dir(args)
    stop = args.seconds

    from fmpy import read_model_description
    plant_fmu, ctrl_fmu = c.fmu_file(args, "GimbalPlant"), c.fmu_file(args, "GimbalController")
    cl_fmu = c.fmu_file(args, "GimbalClosedLoop")
    cl_md = read_model_description(cl_fmu)
    params = dict(c.PAPER_PARAMS, ff_mode=1)

    def external(t):  # carrier and references; a_B_z held over the step from t
        return {"a_B_x": 0.0, "a_B_y": 0.0, "a_B_z": float(c.chirp(t, STOP)), "w_B_x": 0.0, "w_B_y": 0.0,
                "w_B_z": 0.0, "omega_az_ref": 0.0, "omega_el_ref": c.OMEGA_EL_REF}

    tmp = tempfile.mkdtemp(prefix="gimbal-cosim-")
    try:
        w = Wired(plant_fmu, ctrl_fmu, tmp)
        print("connections by name: controller -> plant " + ", ".join(w.to_plant)
              + "; plant -> controller " + ", ".join(w.to_controller))
        print("external inputs: plant " + ", ".join(w.external["plant"]) + "; controller "
              + ", ".join(w.external["controller"]))
        cases = [("Gauss-Seidel, controller first", 0.005, "gauss-seidel"),
                 ("Jacobi", 0.005, "jacobi"),
                 ("Gauss-Seidel, controller first", 0.010, "gauss-seidel"),
                 ("Gauss-Seidel, controller first", 0.020, "gauss-seidel")]
        refs, runs = {}, []
        for label, h, order in cases:
            if h not in refs:
                refs[h] = closed_loop(cl_fmu, cl_md, h, params, stop)
            runs.append((label, h, order, w.run(h, order, params, external, stop)))
        delayed = closed_loop(cl_fmu, cl_md, 0.005, dict(params, computation_delay=True), stop)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    ref5 = refs[0.005]
    rms_ref5 = rms_after(ref5)
    rows = [["closed-loop FMU", 5.0, "-", 0.0, rms_ref5, 0.0]]
    for h in sorted(refs)[1:]:
        rows.append(["closed-loop FMU", h * 1e3, "-", 0.0, rms_after(refs[h]), 20 * np.log10(rms_after(refs[h]) / rms_ref5)])
    for label, h, order, res in runs:
        d = float(np.max(np.abs(res["omega_el"] - refs[h]["omega_el"])))
        r = rms_after(res)
        rows.append([f"plant + controller FMUs, {label}", h * 1e3, order, d, r, 20 * np.log10(r / rms_ref5)])
    jac = next(res for _, h, o, res in runs if o == "jacobi")
    late = jac["time"] >= SETTLE
    jac_vs_delay = float(np.max(np.abs(jac["omega_el"] - delayed["omega_el"])[late]))
    rows.append(["closed-loop FMU, computation_delay = true", 5.0, "-",
                 float(np.max(np.abs(delayed["omega_el"] - ref5["omega_el"]))), rms_after(delayed),
                 20 * np.log10(rms_after(delayed) / rms_ref5)])
    text = c.write_table(out / "cosimulation",
                         ["master", "h_ms", "order", "max_abs_domega_el_vs_closed_loop_rad_s",
                          "rms_rate_error_rad_s", "rms_vs_closed_loop_5ms_dB"], rows,
                         fmt={"max_abs_domega_el_vs_closed_loop_rad_s": "{:.2e}",
                              "rms_rate_error_rad_s": "{:.3e}", "rms_vs_closed_loop_5ms_dB": "{:+.2f}",
                              "h_ms": "{:g}"},
                         title=f"Paper scenario, ff_mode 1, {stop:g} s, a_B_z held per communication step h; max difference against "
                               f"the closed-loop FMU (no delay) at the same h; "
                               f"RMS of omega_el - 0.2 for t >= {SETTLE:g} s")
    print(text, end="")
    print(f"Jacobi at h = T_sample is the closed loop with computation_delay = true: max |difference| for "
          f"t >= {SETTLE:g} s = {jac_vs_delay:.1e} rad/s (only the first interval differs: Jacobi hands the plant "
          "the sample at t_0 there)")

    plt = c.pyplot()
    fig, (a0, a1) = plt.subplots(2, 1, figsize=(8, 7), height_ratios=[1.2, 1])
    z = (ref5["time"] >= stop - 1.0)
    a0.plot(ref5["time"][z], (ref5["omega_el"][z] - 0.2) * 1e3, "k-", lw=2.2, alpha=0.35, label="closed-loop FMU, h = 5 ms")
    styles = ["C0--", "C1-", "C2-", "C3-"]
    for (_, h, order, res), st in zip(runs, styles):
        zz = res["time"] >= stop - 1.0
        a0.plot(res["time"][zz], (res["omega_el"][zz] - 0.2) * 1e3, st, lw=0.9,
                label=f"plant + controller, {order}, h = {h * 1e3:g} ms")
    a0.set_xlabel("time t [s] (last second of the run)")
    a0.set_ylabel("ω_el − 0.2 [mrad/s]")
    a0.set_title("Paper scenario with ff_mode 1: two FMUs wired by name vs the closed-loop FMU", fontsize=10)
    a0.legend(fontsize=7, loc="upper left", ncol=2)
    for (_, h, order, res), st in zip(runs, styles):
        d = np.abs(res["omega_el"] - refs[h]["omega_el"])
        a1.semilogy(res["time"], np.maximum(d, 1e-17), st[:2], lw=0.8,
                    label=f"{order}, h = {h * 1e3:g} ms: max {d.max():.1e}")
    a1.set_xlabel("time t [s]")
    a1.set_ylabel("|ω_el − closed loop at same h| [rad/s]")
    a1.set_title("Difference to the closed-loop FMU (which samples exactly inside) at the same communication step",
                 fontsize=10)
    a1.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    c.save(fig, out / "cosimulation.png")

    by = {(o, h): (res, float(np.max(np.abs(res["omega_el"] - refs[h]["omega_el"])))) for _, h, o, res in runs}
    summary = {
        "connections_to_plant": w.to_plant, "connections_to_controller": w.to_controller,
        "gs_5ms_max_diff": by[("gauss-seidel", 0.005)][1],
        "jacobi_5ms_max_diff": by[("jacobi", 0.005)][1],
        "rms_closed_loop_5ms": rms_ref5,
        "rms_jacobi_5ms": rms_after(by[("jacobi", 0.005)][0]),
        "gs_10ms_max_diff": by[("gauss-seidel", 0.010)][1],
        "gs_20ms_max_diff": by[("gauss-seidel", 0.020)][1],
        "rms_gs_10ms": rms_after(by[("gauss-seidel", 0.010)][0]),
        "rms_gs_20ms": rms_after(by[("gauss-seidel", 0.020)][0]),
        "jacobi_vs_computation_delay": jac_vs_delay,
        "rms_closed_loop_10ms": rms_after(refs[0.010]), "rms_closed_loop_20ms": rms_after(refs[0.020]),
    }
    print(f"Gauss-Seidel h = 5 ms: max |omega_el - closed loop| = {summary['gs_5ms_max_diff']:.2e} rad/s; "
          f"Jacobi: {summary['jacobi_5ms_max_diff']:.2e} rad/s, RMS error {rms_ref5:.3e} -> "
          f"{summary['rms_jacobi_5ms']:.3e} rad/s; Gauss-Seidel h = 10 / 20 ms: max diff "
          f"{summary['gs_10ms_max_diff']:.2e} / {summary['gs_20ms_max_diff']:.2e} rad/s")
    c.check(summary["gs_5ms_max_diff"] <= GS_TOL,
            f"Gauss-Seidel at h = T_sample differs from the closed-loop FMU by {summary['gs_5ms_max_diff']:.2e} rad/s "
            f"(> {GS_TOL:g})")
    return summary


if __name__ == "__main__":
    c.run_main(main)
