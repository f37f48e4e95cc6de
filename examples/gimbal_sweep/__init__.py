"""gimbal_sweep: design studies (parameter grids and Monte Carlo) of GimbalClosedLoop.fmu on Dask,
and the FMI 2.0 driver and the paper's scenario that the examples and the test suite share.

A study file (TOML) names fixed values, grid axes and random distributions over any parameter or
constant input of the FMU and over the scenario's fields; `gimbal-sweep STUDY.toml` (installed with
`pip install examples/`; `examples/sweep.py` is the same) runs it on a dask.distributed cluster and
writes one Parquet row per run, plus figures next to it.

Modules, in the order a run passes through them:
- study:    the study file, its runs and the feedforward-off reference of each run
- scenario: the carrier motion each run sees (the paper's chirp, a sine, a CSV record), and the
            paper's Sec. IV experiment (gains, initial rate, chirp)
- fmus:     where the FMUs are (GIMBAL_FMU_DIR, else cargo's target directory)
- fmi2:     the FMI 2.0 Co-Simulation driver: ctypes calls, the FMU's log, the stepping loop
- stepping: that loop, compiled by numba (no interpreter between the FMI calls)
- runner:   the worker side: the FMU extracted once, one instance reset per run
- metrics:  what a run reports (rate error after the transient, voltage, saturation)
- cluster:  Dask: the FMU shipped to every worker, batches of runs, progress, checkpoints
- results:  the Parquet file, resume, attenuation against the reference runs
- figures:  heatmap over two axes, histogram of a Monte Carlo study
- cli:      the `gimbal-sweep` command (main(argv) -> summary dict)

The worker side (runner, fmi2, stepping, scenario, metrics and this file) needs only numpy, numba
and fmpy.
"""


class ExampleError(Exception):
    """A failed check or a missing prerequisite; the message says what to do. The command and the
    examples exit with it (code 1)."""


class StudyError(Exception):
    """A study that cannot run as written; the message says what is wrong and what to do."""


def run_main(main) -> None:
    """Entry point of a command: exit 1 with the message of an ExampleError."""
    import sys
    try:
        main()
    except ExampleError as e:
        sys.exit(f"error: {e}")
