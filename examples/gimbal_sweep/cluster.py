"""Dask: the FMU shipped to every worker, runs in batches, results streamed back as they finish.

- The FMU travels as bytes inside a WorkerPlugin (`FmuOnWorkers`): the scheduler hands it to every
  worker, also to workers that join later, and no file system is shared. Its setup() on each
  worker extracts the FMU and instantiates it once (runner.FmuRunner); every task then reuses that
  instance through fmi2Reset. A worker with several threads gets one instance per thread, made on
  first use. teardown() (when the study unregisters the plugin) frees them and deletes the folders;
  an instance still in use by a task is freed when that task ends.
- The study's base scenario (a CSV record included) travels in the plugin too; a task carries
  only its runs' keys, settings and scenario changes, a few hundred bytes per run.
- Runs go in batches (`run_batch`), so that the scheduler's cost per task (a millisecond or so)
  is shared by several runs; the benchmark in README measures it.
- A run the FMU refuses comes back "failed" with the FMU's message (runner.py). A batch whose task
  itself fails (a worker dies, a bug) comes back as "lost" runs with the exception's text, which
  the next start of the study runs again: the study goes on either way.
"""

from __future__ import annotations

import hashlib
import io
import os
import threading
import time
import zipfile
from pathlib import Path

from distributed import WorkerPlugin, get_worker

from .results import LOST
from .runner import FmuRunner

PACKAGE_DIR = Path(__file__).resolve().parent


class FmuOnWorkers(WorkerPlugin):
    """The FMU and the base scenario of one study on every worker."""

    def __init__(self, name: str, fmu_bytes: bytes, scenario: dict):
        self.name = name
        self.fmu_bytes = fmu_bytes
        self.scenario = scenario

    def setup(self, worker) -> None:
        self._lock = threading.Lock()
        self._closed = False
        self._idle = [FmuRunner(self.fmu_bytes)]  # extracted now: a broken FMU fails the registration

    def acquire(self) -> FmuRunner:
        with self._lock:
            if self._closed:
                raise RuntimeError(f"the study's plugin {self.name} was removed from this worker")
            if self._idle:
                return self._idle.pop()
        return FmuRunner(self.fmu_bytes)  # a second thread of this worker: a second instance

    def release(self, runner: FmuRunner) -> None:
        with self._lock:
            if not self._closed:
                self._idle.append(runner)
                return
        runner.close()  # the plugin went away while this runner was busy

    def teardown(self, worker) -> None:
        """Free the idle instances; a busy one (a task still running after the study was
        cancelled) is freed when its task returns it, never under it."""
        with self._lock:
            self._closed = True
            idle, self._idle = self._idle, []
        for r in idle:
            r.close()


def run_batch(plugin_name: str, batch: list[tuple[str, dict, dict]]) -> list[dict]:
    """On a worker: run each (key, settings, scenario changes) of the batch on this worker's instance."""
    worker = get_worker()
    plugin = worker.plugins[plugin_name]
    runner = plugin.acquire()
    try:
        out = []
        for key, settings, scenario in batch:
            r = runner.run(settings, {**plugin.scenario, **scenario})
            r["key"] = key
            r["worker"] = worker.address
            r["instantiations"] = runner.instantiations
            out.append(r)
        return out
    finally:
        plugin.release(runner)


def package_zip(directory: Path) -> Path:
    """gimbal_sweep as a zip for Client.upload_file (workers of an existing cluster lack it)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for f in sorted(PACKAGE_DIR.glob("*.py")):
            z.write(f, f"gimbal_sweep/{f.name}")
    path = directory / "gimbal_sweep.zip"
    path.write_bytes(buf.getvalue())
    return path


def plugin_name(fmu_bytes: bytes) -> str:
    return f"gimbal-sweep-{hashlib.sha256(fmu_bytes).hexdigest()[:12]}-{os.getpid()}-{time.time_ns()}"


# What a LocalCluster's worker processes import before they start: forked from one process that
# imported them once (and compiled the stepping loop), instead of each importing them anew.
WORKER_PRELOAD = ["distributed", "fmpy", "fmpy.fmi2", "gimbal_sweep.runner", "gimbal_sweep.stepping"]


def connect(scheduler: str | None, workers: int, threads: bool):
    """(client, cluster): the cluster at `scheduler`, or a LocalCluster of `workers` single-thread
    workers (processes, or threads of this process with threads=True). cluster is None for an
    existing one (it is not ours to close).

    The worker processes are forked from multiprocessing's forkserver where the platform has one,
    with WORKER_PRELOAD imported there first (distributed's default, spawn, has each import
    distributed, numpy, fmpy and numba on its own: about a second of CPU each). Forked workers do
    not get distributed's pre-spawn environment (OMP_NUM_THREADS=1 and the like, which matter to
    threaded numeric libraries; a run uses none)."""
    import logging
    import multiprocessing

    import dask
    from distributed import Client, LocalCluster
    if scheduler:
        return Client(scheduler, timeout="30s"), None
    forkserver = not threads and "forkserver" in multiprocessing.get_all_start_methods()
    with dask.config.set({"distributed.worker.multiprocessing-method": "forkserver"} if forkserver else {}):
        if forkserver:
            from distributed.utils import get_mp_context
            # distributed sets its own preload once per process; ours replaces it until the
            # forkserver starts (from then on it stays as it is for this process)
            get_mp_context().set_forkserver_preload(WORKER_PRELOAD)
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=not threads,
                               dashboard_address=None, silence_logs=logging.WARNING)
    return Client(cluster), cluster


def run_all(client, plugin: FmuOnWorkers, batches: list[list[tuple[str, dict, dict]]], on_rows,
            progress: bool, total: int) -> None:
    """Submit every batch and hand each finished batch's rows to on_rows(rows), in completion order."""
    from distributed import as_completed
    from tqdm import tqdm

    futures = {client.submit(run_batch, plugin.name, b, pure=False): b for b in batches}
    bar = tqdm(total=total, unit="run", disable=not progress, smoothing=0.05, dynamic_ncols=True)
    failed = 0
    try:
        for fut in as_completed(futures):
            try:
                rows = fut.result()
            except Exception as e:  # the task itself failed: its runs are recorded as failed
                rows = [{"key": k, "status": LOST,
                         "message": f"the worker's task failed: {type(e).__name__}: {e}"}
                        for k, _, _ in futures[fut]]
            failed += sum(r["status"] != "ok" for r in rows)
            on_rows(rows)
            bar.update(len(rows))
            if failed:
                bar.set_postfix(failed=failed)
    finally:
        bar.close()
        client.cancel(list(futures))
