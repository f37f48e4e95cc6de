"""`gimbal-sweep STUDY.toml`: run a design study of GimbalClosedLoop.fmu on Dask.

    .venv/bin/gimbal-sweep examples/studies/unbalance_vs_frequency.toml
        [--out DIR] [--fmu FILE | --fmu-dir DIR] [--scheduler ADDRESS] [--workers N] [--threads]
        [--batch N] [--checkpoint SECONDS] [--fresh] [--no-progress] [--no-figures]

Without --scheduler a LocalCluster with one single-thread worker process per core runs the
study; with it, the cluster at ADDRESS (e.g. tcp://10.0.0.5:8786) does, unchanged otherwise (its
workers need numpy, numba, fmpy and dask.distributed; this package is uploaded to them). Writes
DIR/NAME.parquet (default DIR: target/sweeps/NAME/) and the figures beside it. An existing results
file is resumed: runs it holds are not run again (--fresh starts over).
"""

from __future__ import annotations

import argparse
import hashlib
import math
import os
import sys
import tempfile
import time
from pathlib import Path

from . import ExampleError, StudyError, fmus, figures, results, run_main
from . import cluster as cl
from . import study as st

MAX_BATCH = 32


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="gimbal-sweep", description=__doc__.splitlines()[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="Study files: examples/studies/*.toml; format in examples/gimbal_sweep/study.py.")
    p.add_argument("study", type=Path, help="the study file (TOML)")
    p.add_argument("--out", type=Path, default=None, help="folder for NAME.parquet and the figures "
                   "(default: target/sweeps/NAME/)")
    p.add_argument("--fmu", type=Path, default=None, help="the closed-loop FMU (default: FMU-DIR/GimbalClosedLoop.fmu)")
    p.add_argument("--fmu-dir", type=Path, default=None,
                   help=f"folder of the FMUs (default: {fmus.fmu_dir()}/, GIMBAL_FMU_DIR or cargo's target dir)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="address of an existing Dask scheduler (default: a LocalCluster on this machine)")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                   help="LocalCluster workers, one thread each (default: one per core, here %(default)s)")
    p.add_argument("--threads", action="store_true",
                   help="LocalCluster workers as threads of this process instead of processes")
    p.add_argument("--batch", type=int, default=None,
                   help=f"runs per Dask task (default: enough for 8 tasks per worker, at most {MAX_BATCH})")
    p.add_argument("--checkpoint", type=float, default=10.0,
                   help="rewrite the results file at most this often while running [s] (default 10; "
                        "and no sooner than 20 times the last rewrite took)")
    p.add_argument("--fresh", action="store_true", help="ignore an existing results file and run everything")
    p.add_argument("--no-progress", action="store_true", help="no progress bar (there is none when stderr is no terminal)")
    p.add_argument("--no-figures", action="store_true", help="results file only")
    return p


def main(argv=None) -> dict:
    args = parser().parse_args(argv)
    if args.workers < 1 or (args.batch is not None and args.batch < 1) or args.checkpoint < 0:
        raise ExampleError("--workers and --batch must be >= 1, --checkpoint >= 0")
    fmu = Path(args.fmu) if args.fmu else fmus.fmu_file(args.fmu_dir or fmus.fmu_dir(), "GimbalClosedLoop")
    if not fmu.is_file():
        raise ExampleError(fmus.missing_fmu_message(fmu))
    from fmpy import read_model_description
    fmu_bytes = fmu.read_bytes()
    fmu_sha = hashlib.sha256(fmu_bytes).hexdigest()
    try:
        study = st.load(args.study, read_model_description(str(fmu)))
        runs = study.runs()
        sims = study.simulations(runs)
        out = Path(args.out) if args.out else fmus.repository() / "target" / "sweeps" / study.name
        out.mkdir(parents=True, exist_ok=True)
        path = out / f"{study.name}.parquet"
        earlier = {} if args.fresh else results.read(path, fmu_sha)
    except StudyError as e:
        raise ExampleError(str(e)) from e
    done = {k: v for k, v in earlier.items() if k in sims}
    todo = [r for r in sims.values() if r.key not in done]
    n_study = len(runs)
    n_refs = sum(r.index is None for r in sims.values())
    print(f"study {study.name}: {n_study} runs + {n_refs} feedforward-off references, "
          f"{len(done)} already in {path}" + (f" ({len(earlier) - len(done)} rows of an earlier "
                                              "study definition dropped)" if len(earlier) > len(done) else ""))
    meta = {"study": study.name, "study_file": str(args.study), "fmu": str(fmu), "fmu_sha256": fmu_sha,
            "scenario": st.scenario_identity(study.scenario)}

    def write(complete: bool) -> None:
        results.write(path, results.table_rows(study, runs, sims, done), {**meta, "complete": complete})

    t0 = time.perf_counter()
    timing = {"workers": 0, "cluster_start_s": 0.0, "compute_s": 0.0, "client_cpu_s": 0.0}
    if todo:
        try:
            timing = _run(args, study, fmu_bytes, todo, done, write)
        except KeyboardInterrupt:
            raise ExampleError(f"interrupted: {len(done)} of {len(sims)} simulations are in {path}; "
                                 "the same command resumes the study") from None
    wall = time.perf_counter() - t0
    write(complete=True)
    rows = results.table_rows(study, runs, sims, done)
    figs = []
    if not args.no_figures:
        plt = figures.pyplot()
        figs = [p for p in (figures.heatmap(study, rows, out, plt, figures.save),
                            figures.histogram(study, rows, out, plt, figures.save)) if p]
    failed = [r for r in rows if r["status"] != "ok"]
    summary = {"study": study.name, "results": str(path), "figures": [str(p) for p in figs],
               "runs": n_study, "references": n_refs, "simulations": len(sims), "executed": len(todo),
               "skipped": len(sims) - len(todo), "failed": len(failed), "wall_s": wall, **timing,
               "runs_per_s": len(todo) / wall if todo and wall > 0 else math.nan}
    print(f"{len(todo)} simulations in {wall:.1f} s on {timing['workers']} workers"
          + (f" ({summary['runs_per_s']:.1f} per second)" if todo else "") + f"; {len(failed)} failed; "
          f"results: {path}")
    for r in failed[:5]:
        print(f"  failed run {r['run']} ({r['key']}): {r['message']}")
    return summary


def _run(args, study, fmu_bytes: bytes, todo: list, done: dict, write) -> dict:
    """Run the missing simulations on the cluster; returns the number of workers, the time to
    start the cluster and ship the FMU (cluster_start_s), the time to run (compute_s) and the CPU
    time this process spent meanwhile (client_cpu_s: the client, and a LocalCluster's scheduler,
    which runs in this process)."""
    t0 = time.perf_counter()
    client, cluster = cl.connect(args.scheduler, args.workers, args.threads)
    plugin = cl.FmuOnWorkers(cl.plugin_name(fmu_bytes), fmu_bytes, study.scenario)
    try:
        if args.scheduler:
            with tempfile.TemporaryDirectory() as tmp:
                client.upload_file(str(cl.package_zip(Path(tmp))))
        n_workers = len(client.scheduler_info(n_workers=-1)["workers"])
        if n_workers == 0:
            raise ExampleError(f"the cluster at {args.scheduler} has no workers")
        client.register_plugin(plugin, name=plugin.name)
        batch = args.batch or max(1, min(MAX_BATCH, math.ceil(len(todo) / (8 * n_workers))))
        specs = [(r.key, r.settings, r.scenario) for r in todo]
        batches = [specs[i:i + batch] for i in range(0, len(specs), batch)]
        last = [time.monotonic(), 0.0]  # when the last checkpoint ended, and how long it took

        def on_rows(rows):
            for r in rows:
                done[r["key"]] = {k: r.get(k) for k in results.RESULT_FIELDS}
            if results.checkpoint_due(time.monotonic() - last[0], last[1], args.checkpoint):
                start = time.monotonic()
                write(complete=False)
                end = time.monotonic()
                last[:] = [end, end - start]

        t1, cpu1 = time.perf_counter(), time.process_time()
        try:
            cl.run_all(client, plugin, batches, on_rows, total=len(todo),
                       progress=not args.no_progress and sys.stderr.isatty())
        except BaseException:  # Ctrl-C, a lost scheduler: keep what finished
            write(complete=False)
            raise
        return {"workers": n_workers, "cluster_start_s": t1 - t0, "compute_s": time.perf_counter() - t1,
                "client_cpu_s": time.process_time() - cpu1}
    finally:
        try:
            client.unregister_worker_plugin(plugin.name)
        except Exception:  # a plugin that never registered; the cluster closes anyway
            pass
        client.close()
        if cluster is not None:
            cluster.close()


def console() -> None:
    """The `gimbal-sweep` command: main() with an error message and exit code 1 instead of a traceback."""
    run_main(main)
