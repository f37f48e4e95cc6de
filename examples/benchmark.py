#!/usr/bin/env python3
"""Benchmark: the closed-loop FMU through fmpy's simulate_fmu and through a minimal native loop.

Scenario: the paper's (Sec. IV, ff_mode 1) stretched to --seconds (default 100 s, the chirp
sweeping 0.1 -> 10 Hz over the whole run), communication step 5 ms, a_B_z an input signal.

- fmpy: simulate_fmu on the extracted FMU with the input array, best of --repeats.
- native: examples/native_loop.c, compiled here with gcc -O2, dlopens
  binaries/linux64/GimbalClosedLoop.so from the same extraction, instantiates with the GUID, sets
  the same parameters and loops setReal(a_B_z) / doStep / getReal(3 outputs); best of
  --native-repeats.
  Its RMS rate error must match fmpy's run (same FMU, same inputs).
- naive peer: examples/rk4_peer.c, the same closed loop written plainly in C (libm trig and exp in
  every right-hand side) with classical RK4 at a fixed step, compiled here with gcc -O2, run in the
  same invocation as the native loop, so their ratio is one measurement: at 10 us steps (500 per
  sample, the step of model/tests/integrator.rs's RK4 reference), and at 0.5 ms (10 per sample,
  the largest step that keeps RK4's rate error below the FMU's). Its RMS rate error must match
  the FMU's (same equations); it prints its own rate error against 4 times as many steps.
- Share of fmpy's wall time spent in the FMU, measured two ways: (a) native wall / fmpy wall (the
  FMU's own work is what the native loop times); (b) one extra fmpy run on an instance whose ctypes
  functions fmi2DoStep / fmi2SetReal / fmi2GetReal are wrapped with perf_counter timers
  (fmi_call_logger off): time inside them over that run's wall time (an upper bound: it
  includes ctypes' argument conversion and the timer's own cost, about 1 us per call here).

    .venv/bin/python examples/benchmark.py [--out DIR] [--seconds S] [--repeats N] [--native-repeats N]
                                           [--peer-repeats N]

Writes benchmark.{csv,txt} and benchmark.png. No timing is asserted: the numbers are reported.
"""

from __future__ import annotations

import functools
import re
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

import _common as c

H = 0.005
OUTPUTS = ["omega_el", "u_el", "theta"]


# The naive peer's RK4 steps per communication step: 10 us, and 0.5 ms.
PEER_SUBSTEPS = (500, 10)


def build_native(out: Path, name: str = "native_loop") -> Path:
    gcc = shutil.which("gcc") or shutil.which("cc")
    if gcc is None:
        raise c.ExampleError(f"no C compiler found for examples/{name}.c (Debian: apt-get install gcc)")
    exe = out / name
    src = Path(__file__).with_name(f"{name}.c")
    cmd = [gcc, "-O2", "-std=c11", "-Wall", "-o", str(exe), str(src), "-ldl", "-lm"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise c.ExampleError(f"compiling {src} failed:\n{' '.join(cmd)}\n{r.stderr}")
    return exe


def main(argv=None) -> dict:
    p = c.arg_parser(__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=100.0, help="simulated time (default 100 s)")
    p.add_argument("--repeats", type=int, default=3, help="fmpy runs, best taken (default 3)")
    p.add_argument("--native-repeats", type=int, default=20,
                   help="native loop runs, best taken (default 20: one run takes some 30 ms, "
                        "so a single hiccup of a shared machine would dominate it)")
    p.add_argument("--peer-repeats", type=int, default=3,
                   help="naive RK4 peer runs per step size, best taken (default 3)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="a start value on top of the paper scenario's, to measure what a capability "
                        "costs (e.g. --set rigid_body=1 --set el_stops=1); repeatable")
    args = p.parse_args(argv)
    extra = {}
    for item in args.set:
        name, sep, value = item.partition("=")
        c.check(bool(sep and name), f"--set {item!r}: want NAME=VALUE")
        extra[name] = float(value)
    out = c.out_dir(args)
    T = args.seconds

    from fmpy import extract, read_model_description, simulate_fmu
    from fmpy.simulation import instantiate_fmu
    fmu = c.fmu_file(args, "GimbalClosedLoop")
    mach = c.machine()
    print(f"machine: {mach}")
    print(f"scenario: {T:g} s, chirp 0.1 -> 10 Hz over {T:g} s, communication step {H * 1e3:g} ms "
          f"({round(T / H)} steps), ff_mode 1, outputs {', '.join(OUTPUTS)}"
          + (f"; set {extra}" if extra else ""))

    tmp = tempfile.mkdtemp(prefix="gimbal-bench-")
    try:
        unzip = extract(fmu, unzipdir=f"{tmp}/fmu")
        md = read_model_description(unzip)
        vars_ = {v.name: v for v in md.modelVariables}
        for name in extra:
            c.check(name in vars_, f"--set {name}: GimbalClosedLoop has no variable {name!r}")
        cast = {"Boolean": bool, "Integer": int, "Real": float}
        params = dict(c.PAPER_PARAMS, ff_mode=1,
                      **{k: cast[vars_[k].type](v) for k, v in extra.items()})
        n = round(T / H)
        t = np.arange(n + 1) * H
        signals = c.input_signals(md, t, a_B_z=c.chirp(t, T), omega_el_ref=c.OMEGA_EL_REF)

        def fmpy_run(instance=None):
            return simulate_fmu(unzip, stop_time=T, output_interval=H, input=signals, start_values=params,
                                output=OUTPUTS, fmu_instance=instance)

        walls, res = [], None
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            res = fmpy_run()
            walls.append(time.perf_counter() - t0)
        fmpy_wall = min(walls)
        e = res["omega_el"] - c.OMEGA_EL_REF
        fmpy_rms = float(np.sqrt(np.mean(e[res["time"] >= 1.0 - 1e-12] ** 2)))

        # (b) fmpy with timed FMI calls.
        inst = instantiate_fmu(unzip, md, "CoSimulation")
        spent = {"fmi2DoStep": 0.0, "fmi2SetReal": 0.0, "fmi2GetReal": 0.0}
        calls = {k: 0 for k in spent}
        for name in spent:
            orig = getattr(inst, name)

            def timed(*a, _orig=orig, _name=name, **kw):
                t0 = time.perf_counter()
                try:
                    return _orig(*a, **kw)
                finally:
                    spent[_name] += time.perf_counter() - t0
                    calls[_name] += 1
            setattr(inst, name, functools.wraps(orig)(timed))
        t0 = time.perf_counter()
        fmpy_run(inst)
        timed_wall = time.perf_counter() - t0
        inst.freeInstance()

        # Native loop.
        exe = build_native(out)
        so = Path(unzip) / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
        resources = (Path(unzip) / "resources").as_uri()
        ptxt = []
        for k, v in dict(params, omega_el_ref=c.OMEGA_EL_REF).items():
            var = vars_[k]
            code = {"Real": "R", "Integer": "I", "Boolean": "B"}[var.type]
            ptxt.append(f"{code}:{var.valueReference}={float(v)!r}")
        cmd = [str(exe), str(so), md.guid, resources, repr(T), repr(H), repr(T),
               str(vars_["a_B_z"].valueReference), str(args.native_repeats),
               *[str(vars_[o].valueReference) for o in OUTPUTS], "--", *ptxt]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            raise c.ExampleError(f"native loop failed ({r.returncode}):\n{' '.join(cmd)}\n{r.stderr}")
        runs = [dict((k, float(v)) for k, v in re.findall(r"(\w[\w.]*)=([-+0-9.eE]+)", line))
                for line in r.stdout.splitlines() if line.startswith("loop_s=")]
        c.check(len(runs) == args.native_repeats, f"native loop printed {r.stdout!r}")

        # The naive peer, right after the native loop.
        peer_exe = build_native(out, "rk4_peer")
        peer = {}
        for sub in PEER_SUBSTEPS:
            # Its own error only at the coarse step: at 10 us it is rounding (model/tests/integrator.rs).
            flag = ["--accuracy"] if sub == PEER_SUBSTEPS[1] else []
            r = subprocess.run([str(peer_exe), repr(T), repr(H), str(sub), repr(T), str(args.peer_repeats), *flag],
                               capture_output=True, text=True)
            if r.returncode != 0:
                raise c.ExampleError(f"rk4_peer failed ({r.returncode}):\n{r.stderr}")
            lines = [dict((k, float(v)) for k, v in re.findall(r"(\w[\w.]*)=([-+0-9.eE]+)", line))
                     for line in r.stdout.splitlines()]
            loops = [x for x in lines if "loop_s" in x]
            c.check(len(loops) == args.peer_repeats, f"rk4_peer printed {r.stdout!r}")
            peer[sub] = {"loop_s": min(x["loop_s"] for x in loops), "rms": loops[0]["rms_out0_minus_0.2"],
                         "rate_error": next((x["rate_error"] for x in lines if "rate_error" in x), None)}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    native_loop = min(x["loop_s"] for x in runs)
    native_total = min(x["total_s"] for x in runs)
    native_rms = runs[0]["rms_out0_minus_0.2"]
    agree = abs(native_rms - fmpy_rms) / fmpy_rms
    share_native = native_total / fmpy_wall
    share_dostep = spent["fmi2DoStep"] / timed_wall
    share_calls = sum(spent.values()) / timed_wall
    summary = {
        "machine": mach, "seconds": T, "steps": n,
        "fmpy_wall_s": fmpy_wall, "fmpy_rtf": T / fmpy_wall, "fmpy_walls": walls,
        "native_loop_s": native_loop, "native_total_s": native_total, "native_rtf": T / native_loop,
        "us_per_step_native": native_loop / n * 1e6, "us_per_step_fmpy": fmpy_wall / n * 1e6,
        "share_native_over_fmpy": share_native, "share_doStep_timed": share_dostep,
        "share_fmi_calls_timed": share_calls, "timed_wall_s": timed_wall, "fmi_calls": calls,
        "fmpy_rms": fmpy_rms, "native_rms": native_rms, "rms_rel_diff": agree,
        "peer": {f"rk4_{H / sub * 1e6:g}us": dict(v, ratio=v["loop_s"] / native_loop) for sub, v in peer.items()},
    }
    naive = peer[PEER_SUBSTEPS[0]]
    peer_agree = abs(naive["rms"] - native_rms) / native_rms
    rows = [
        ["fmpy simulate_fmu (best of %d)" % args.repeats, fmpy_wall, T / fmpy_wall, fmpy_wall / n * 1e6],
        ["native C loop, stepping only (best of %d)" % args.native_repeats, native_loop, T / native_loop, native_loop / n * 1e6],
        ["native C loop, with instantiate + init", native_total, T / native_total, native_total / n * 1e6],
        ["fmpy with timed FMI calls (1 run)", timed_wall, T / timed_wall, timed_wall / n * 1e6],
    ] + [[f"naive C RK4 peer, {H / sub * 1e6:g} us steps (best of {args.peer_repeats})", v["loop_s"],
          T / v["loop_s"], v["loop_s"] / n * 1e6] for sub, v in peer.items()]
    text = c.write_table(out / "benchmark", ["run", "wall_s", "real_time_factor", "us_per_step"], rows,
                         fmt={"wall_s": "{:.4f}", "real_time_factor": "{:.0f}", "us_per_step": "{:.1f}"},
                         title=f"GimbalClosedLoop.fmu, {T:g} s of the paper scenario at h = {H * 1e3:g} ms; machine: {mach}")
    extra = (f"share of fmpy's wall time in the FMU: {share_native:.1%} (native wall / fmpy wall); "
             f"{share_dostep:.1%} in fmi2DoStep, {share_calls:.1%} in fmi2DoStep + fmi2SetReal + fmi2GetReal "
             f"(timed run: {calls['fmi2DoStep']}, {calls['fmi2SetReal']}, {calls['fmi2GetReal']} calls; "
             f"these include ctypes' and the timer's own cost)\n"
             f"native and fmpy runs agree: RMS rate error {native_rms:.6e} vs {fmpy_rms:.6e} rad/s "
             f"(relative difference {agree:.1e})\n"
             + "".join(f"naive C RK4 peer at {H / sub * 1e6:g} us: {v['loop_s'] / native_loop:.1f}x the native loop's "
                       "wall" + ("" if v["rate_error"] is None else
                                 f"; its rate error {v['rate_error']:.1e} rad/s (against 4x the steps)") + "\n"
                       for sub, v in peer.items())
             + f"peer and FMU agree: RMS rate error {naive['rms']:.6e} vs {native_rms:.6e} rad/s "
               f"(relative difference {peer_agree:.1e})\n")
    with open(out / "benchmark.txt", "a") as f:
        f.write(extra)
    print(text + extra, end="")

    plt = c.pyplot()
    fig, ax = plt.subplots(figsize=(7, 2.8))
    labels = ["fmpy simulate_fmu", "fmpy, FMI calls timed", "native C loop (+ init)", "native C loop"]
    rtfs = [T / fmpy_wall, T / timed_wall, T / native_total, T / native_loop]
    bars = ax.barh(labels, rtfs, color=["C0", "C0", "C2", "C2"])
    ax.bar_label(bars, labels=[f"{x:.0f}×" for x in rtfs], padding=3, fontsize=8)
    ax.set_xscale("log")
    ax.set_xlim(10, max(max(rtfs), 2000) * 4)
    from matplotlib.ticker import NullFormatter
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.axvline(2000, color="C3", ls="--", lw=1, label="native goal 2000×")
    ax.axvline(1, color="k", lw=0.5)
    ax.legend(fontsize=8, loc="lower right")
    ax.set_xlabel("real-time factor (simulated time / wall time), log scale")
    ax.set_title(f"GimbalClosedLoop.fmu, {T:g} s at 5 ms steps; FMU ≈ {share_native:.0%} of fmpy's wall time\n{mach}",
                 fontsize=9)
    fig.tight_layout()
    c.save(fig, out / "benchmark.png")

    c.check(agree < 1e-6, f"native loop and fmpy disagree: RMS {native_rms} vs {fmpy_rms}")
    c.check(peer_agree < 1e-4, f"the RK4 peer and the FMU disagree: RMS {naive['rms']} vs {native_rms}")
    return summary


if __name__ == "__main__":
    c.run_main(main)
