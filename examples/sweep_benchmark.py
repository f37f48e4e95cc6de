#!/usr/bin/env python3
"""Benchmark of the study tool: runs per second, serial vs the Dask LocalCluster, compiled loop vs interpreter.

The study: examples/studies/ab_error_grid.toml, 1000 runs of the paper's 10 s chirp at a 5 ms
communication step (2000 steps each) plus their one feedforward-off reference.

- serial: the same runs in this process, one after the other, through gimbal_sweep's FmuRunner
  (one extracted FMU, one instance reset per run, the stepping loop compiled by numba), and
  alternating with them the same runs with the same FMI calls made from the interpreter through
  ctypes (the loop the study tool had before: what the compiled loop saves, measured in the same
  process under the same load); for comparison, fmpy's simulate_fmu on --simulate-fmu-runs of them.
- Dask: `examples/sweep.py` end to end (LocalCluster, one worker process per core, results file,
  no figures), for each --batch size, --repeats times; best of the repeats.
- where the time goes, per run: the run's own time on its worker (fmi2Reset .. ExitInitialization,
  the stepping loop, the metrics; measured inside the task) and the overhead,
  (workers x compute wall - sum of the runs' own times) / runs: scheduling, serialization,
  results transfer, the client's bookkeeping, idle workers at the end; of it, the CPU time of this
  process (the client and the LocalCluster's scheduler, on the same 2 cores). Cluster start (processes,
  the FMU shipped and extracted, one instance per worker) is reported apart: it is paid once per
  study; the first study of a process also starts the forkserver the worker processes are forked
  from (cluster.py), which imports distributed, fmpy and the compiled loop: that first start is
  reported on its own ("first cluster start"), the table's are the later ones. Also: what a fresh
  extraction + instantiation per run would cost instead of reuse, and the interpreter's loop
  without its fmi2DoStep call (what Python and ctypes cost per step there).

    .venv/bin/python examples/sweep_benchmark.py [--out DIR] [--repeats N] [--batches 1,8,32]

Writes sweep_benchmark.{csv,txt,json}. Nothing is asserted: the numbers are reported, with the load
average seen before each measurement (the machine is shared).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import _common as c

STUDY = Path(__file__).resolve().parent / "studies" / "ab_error_grid.toml"


def load() -> float:
    return os.getloadavg()[0]


def _interpreted_trace(inst, times, steps, inputs, values, outputs, do_step: bool = True):
    """fmi2.Instance.trace's calls made from the interpreter through ctypes, with raw addresses into
    the arrays (the study tool's loop before it was compiled); do_step=False leaves fmi2DoStep out."""
    import numpy as np
    from ctypes import c_uint
    vr_in = (c_uint * len(inputs))(*[inst.fmu.var(x).vr for x in inputs])
    vr_out = (c_uint * len(outputs))(*[inst.fmu.var(x).vr for x in outputs])
    values = np.ascontiguousarray(values, dtype=np.float64)
    trace = np.empty((len(times) + 1, len(outputs)))
    c, accept, n_in, n_out = inst.c, inst.accept, len(inputs), len(outputs)
    put, step, get = inst.set_real_raw, inst.do_step_raw, inst.get_real_raw
    in0, in_stride, out0, out_stride = values.ctypes.data, 8 * n_in, trace.ctypes.data, 8 * n_out
    inst.check(get(c, vr_out, n_out, out0), "fmi2GetReal before the first step")
    for k, (tk, hk) in enumerate(zip(map(float, times), map(float, steps))):
        st = put(c, vr_in, n_in, in0 + k * in_stride)
        if st > accept:
            inst.check(st, f"fmi2SetReal at t = {tk!r}")
        if do_step:
            st = step(c, tk, hk, 1)
            if st > accept:
                inst.check(st, f"fmi2DoStep(t = {tk!r}, h = {hk!r})")
        st = get(c, vr_out, n_out, out0 + (k + 1) * out_stride)
        if st > accept:
            inst.check(st, f"fmi2GetReal after the step from t = {tk!r}")
    return trace


def _set_get_loop(runner, steps: int) -> float:
    """Seconds per step of the interpreter's loop with the fmi2DoStep call left out."""
    import numpy as np
    from gimbal_sweep.metrics import TRACE
    t0 = time.perf_counter()
    _interpreted_trace(runner.instance, np.zeros(steps), np.zeros(steps), ["a_B_z"], np.full((steps, 1), 9.81),
                       TRACE, do_step=False)
    return (time.perf_counter() - t0) / steps


def _serial(runner, sims, scenario, interpreted: bool) -> dict:
    """The runs one after the other on runner, through the compiled loop or the interpreter's."""
    inst = runner.instance
    if interpreted:
        inst.trace = lambda *a: _interpreted_trace(inst, *a)
    la = load()
    t0 = time.perf_counter()
    try:
        own = [runner.run(r.settings, {**scenario, **r.scenario}) for r in sims]
    finally:
        inst.__dict__.pop("trace", None)
    wall = time.perf_counter() - t0
    assert all(x["status"] == "ok" for x in own), [x["message"] for x in own if x["status"] != "ok"][:1]
    return {"wall_s": wall, "load": la, "runs_per_s": len(sims) / wall,
            "own_s": sum(x["init_s"] + x["loop_s"] + x["metrics_s"] for x in own),
            "init_s": statistics.mean(x["init_s"] for x in own),
            "loop_s": statistics.mean(x["loop_s"] for x in own),
            "metrics_s": statistics.mean(x["metrics_s"] for x in own)}


def main(argv=None) -> dict:
    p = c.arg_parser(__doc__.splitlines()[0])
    p.add_argument("--study", type=Path, default=STUDY, help="study file (default: studies/ab_error_grid.toml)")
    p.add_argument("--repeats", type=int, default=3, help="repeats of each measurement, best taken (default 3)")
    p.add_argument("--batches", default="1,8,32", help="Dask batch sizes to measure (default 1,8,32)")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="LocalCluster workers (default: cores)")
    p.add_argument("--simulate-fmu-runs", type=int, default=20, help="runs timed through simulate_fmu (default 20)")
    args = p.parse_args(argv)
    out = c.out_dir(args)
    fmu = Path(c.fmu_file(args, "GimbalClosedLoop"))

    import pyarrow.parquet as pq
    from fmpy import read_model_description, simulate_fmu

    from gimbal_sweep import scenario as sc
    from gimbal_sweep import study as st
    from gimbal_sweep.cli import main as sweep
    from gimbal_sweep.runner import FmuRunner

    md = read_model_description(str(fmu))
    study = st.load(args.study, md)
    sims = list(study.simulations(study.runs()).values())
    n = len(sims)
    steps = sc.steps(study.scenario)
    mach = c.machine()
    print(f"machine: {mach}")
    print(f"study {study.name}: {n} simulations of {study.scenario['stop_time']:g} s at "
          f"{study.scenario['step'] * 1e3:g} ms ({steps} steps each)")
    fmu_bytes = fmu.read_bytes()
    result = {"machine": mach, "study": study.name, "simulations": n, "steps_per_run": steps}

    # -- serial: the runner in this process, compiled loop and interpreter's loop alternating
    runner = FmuRunner(fmu_bytes)
    serial, interpreted = [], []
    for _ in range(args.repeats):
        for loop, into in (("compiled", serial), ("interpreted", interpreted)):
            into.append(_serial(runner, sims, study.scenario, interpreted=loop == "interpreted"))
            print(f"  serial FmuRunner, {loop} loop: {into[-1]['wall_s']:.2f} s, {into[-1]['runs_per_s']:.0f} runs/s "
                  f"(load {into[-1]['load']:.2f})")
    result["set_get_per_step_s"] = min(_set_get_loop(runner, steps) for _ in range(5))
    runner.close()
    best = min(serial, key=lambda x: x["wall_s"])
    best_interpreted = min(interpreted, key=lambda x: x["wall_s"])
    result["serial"] = {**best, "all": serial}
    result["serial_interpreted"] = {**best_interpreted, "all": interpreted}
    result["compiled_speedup"] = best_interpreted["wall_s"] / best["wall_s"]

    # -- a fresh extraction + instance per run instead of reuse
    fresh = []
    for _ in range(10):
        t0 = time.perf_counter()
        FmuRunner(fmu_bytes).close()
        fresh.append(time.perf_counter() - t0)
    result["fresh_instance_s"] = min(fresh)

    # -- simulate_fmu for comparison
    t = sc.times(study.scenario)
    sig = sc.signals(study.scenario, t)
    signals = c.input_signals(md, t, **sig, omega_el_ref=study.fixed.get("omega_el_ref", 0.0))
    walls = []
    for r in sims[: args.simulate_fmu_runs]:
        t0 = time.perf_counter()
        simulate_fmu(str(fmu), stop_time=float(t[-1]), output_interval=study.scenario["step"], input=signals,
                     start_values=r.settings, output=["omega_el", "omega_az", "u_el", "u_az"])
        walls.append(time.perf_counter() - t0)
    result["simulate_fmu_s"] = {"best": min(walls), "median": statistics.median(walls)}
    print(f"  simulate_fmu: {min(walls) * 1e3:.1f} ms per run (best), {statistics.median(walls) * 1e3:.1f} ms median")

    # -- Dask, end to end
    dask = {}
    for batch in [int(b) for b in args.batches.split(",")]:
        reps = []
        for _ in range(args.repeats):
            la = load()
            tmp = tempfile.mkdtemp(prefix="gimbal-sweep-bench-")
            try:
                s = sweep([str(args.study), "--fmu", str(fmu), "--out", tmp, "--fresh", "--no-figures",
                           "--no-progress", "--workers", str(args.workers), "--batch", str(batch)])
                rows = pq.read_table(s["results"], columns=["status", "init_s", "loop_s", "metrics_s"]).to_pylist()
            finally:
                shutil.rmtree(tmp, ignore_errors=True)
            own = [x["init_s"] + x["loop_s"] + x["metrics_s"] for x in rows if x["init_s"] is not None]
            own_mean = statistics.mean(own)
            overhead = (s["workers"] * s["compute_s"] - sum(own)) / n
            reps.append({"load": la, "wall_s": s["wall_s"], "cluster_start_s": s["cluster_start_s"],
                         "compute_s": s["compute_s"], "runs_per_s": n / s["compute_s"],
                         "runs_per_s_with_start": n / s["wall_s"], "own_mean_s": own_mean,
                         "overhead_per_run_s": overhead, "overhead_share": overhead / own_mean,
                         "client_cpu_per_run_s": s["client_cpu_s"] / n,
                         "init_mean_s": statistics.mean(x["init_s"] for x in rows),
                         "loop_mean_s": statistics.mean(x["loop_s"] for x in rows), "failed": s["failed"]})
            r = reps[-1]
            result.setdefault("first_cluster_start_s", s["cluster_start_s"])
            print(f"  dask batch {batch:3d}: {s['wall_s']:.2f} s in all (cluster start {s['cluster_start_s']:.2f} s, "
                  f"runs {s['compute_s']:.2f} s = {r['runs_per_s']:.0f} runs/s); own time per run "
                  f"{own_mean * 1e3:.2f} ms, overhead {overhead * 1e3:.3f} ms = {r['overhead_share']:.1%}, of which "
                  f"client + scheduler CPU {r['client_cpu_per_run_s'] * 1e3:.3f} ms (load {la:.2f})")
        dask[batch] = {"best": min(reps, key=lambda x: x["wall_s"]), "all": reps}
    result["dask"] = dask

    rows = [[f"serial FmuRunner (this process), {loop} loop", b["wall_s"], 0.0, n / b["wall_s"], b["own_s"] / n * 1e3,
             0.0, 0.0, 0.0, f"{b['load']:.2f}"] for loop, b in (("compiled", best), ("interpreted", best_interpreted))]
    for batch, d in dask.items():
        b = d["best"]
        rows.append([f"Dask LocalCluster, {args.workers} workers, batch {batch}", b["wall_s"], b["cluster_start_s"],
                     b["runs_per_s"], b["own_mean_s"] * 1e3, b["overhead_per_run_s"] * 1e3, b["overhead_share"],
                     b["client_cpu_per_run_s"] * 1e3, f"{b['load']:.2f}"])
    text = c.write_table(out / "sweep_benchmark", ["run", "wall_s", "cluster_start_s", "runs_per_s", "own_ms_per_run",
                                                   "overhead_ms_per_run", "overhead_share", "client_cpu_ms_per_run",
                                                   "load"], rows,
                         fmt={"wall_s": "{:.2f}", "cluster_start_s": "{:.2f}", "runs_per_s": "{:.0f}",
                              "own_ms_per_run": "{:.2f}", "overhead_ms_per_run": "{:.3f}", "overhead_share": "{:.1%}",
                              "client_cpu_ms_per_run": "{:.3f}"},
                         title=f"{study.name}: {n} runs of {study.scenario['stop_time']:g} s at "
                               f"{study.scenario['step'] * 1e3:g} ms, best of {args.repeats}; machine: {mach}")
    extra = (f"serial run, mean: reset..init {best['init_s'] * 1e3:.3f} ms, loop {best['loop_s'] * 1e3:.2f} ms "
             f"({best['loop_s'] / steps * 1e6:.2f} us per step compiled, {best_interpreted['loop_s'] / steps * 1e6:.2f} us "
             f"in the interpreter, {result['set_get_per_step_s'] * 1e6:.2f} us of it the interpreter's loop without "
             f"fmi2DoStep), metrics {best['metrics_s'] * 1e3:.3f} ms; compiled / interpreted runs per second: "
             f"{result['compiled_speedup']:.2f}x; "
             f"simulate_fmu {result['simulate_fmu_s']['best'] * 1e3:.1f} ms per run (best); a fresh extraction + "
             f"instance would add {result['fresh_instance_s'] * 1e3:.1f} ms per run; first cluster start "
             f"(with the forkserver) {result.get('first_cluster_start_s', math.nan):.2f} s\n")
    Path(out / "sweep_benchmark.txt").write_text(text + extra)
    Path(out / "sweep_benchmark.json").write_text(json.dumps(result, indent=1))
    print(text + extra, end="")
    return result


if __name__ == "__main__":
    c.run_main(main)
