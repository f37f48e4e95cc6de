#!/usr/bin/env python3
"""Design studies of GimbalClosedLoop.fmu on Dask: parameter grids and Monte Carlo from a TOML file.

    .venv/bin/python examples/sweep.py examples/studies/unbalance_vs_frequency.toml [--scheduler ADDRESS] ...

The same as the `gimbal-sweep` command (the package examples/gimbal_sweep/, installed by
`pip install examples/`; study file format: gimbal_sweep/study.py; options: `--help`). Writes
target/sweeps/NAME/NAME.parquet (one row per run, the full parameter set) and the figures beside it.
"""

from __future__ import annotations

from gimbal_sweep.cli import console

if __name__ == "__main__":
    console()
