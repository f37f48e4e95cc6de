"""gimbal_sweep: design studies (parameter grids and Monte Carlo) of GimbalClosedLoop.fmu on Dask.

A study file (TOML) names fixed values, grid axes and random distributions over any parameter or
constant input of the FMU and over the scenario's fields; `examples/sweep.py STUDY.toml` runs it on
a dask.distributed cluster and writes one Parquet row per run, plus figures next to it.

Modules, in the order a run passes through them:
- study:    the study file, its runs and the feedforward-off reference of each run
- scenario: the carrier motion each run sees (the paper's chirp, a sine, a CSV record)
- runner:   the worker side: the FMU extracted once, one instance reset per run, the stepping loop
- metrics:  what a run reports (rate error after the transient, voltage, saturation)
- cluster:  Dask: the FMU shipped to every worker, batches of runs, progress, checkpoints
- results:  the Parquet file, resume, attenuation against the reference runs
- figures:  heatmap over two axes, histogram of a Monte Carlo study
- cli:      `python examples/sweep.py` (main(argv) -> summary dict)

The worker side (runner, scenario, metrics and this file) needs only numpy and fmpy.
"""


class StudyError(Exception):
    """A study that cannot run as written; the message says what is wrong and what to do."""
