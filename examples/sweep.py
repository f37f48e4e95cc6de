#!/usr/bin/env python3
"""Design studies of GimbalClosedLoop.fmu on Dask: parameter grids and Monte Carlo from a TOML file.

    .venv/bin/python examples/sweep.py examples/studies/unbalance_vs_frequency.toml [--scheduler ADDRESS] ...

The tool lives in examples/gimbal_sweep/ (study file format: gimbal_sweep/study.py; options:
`sweep.py --help`). Writes target/sweeps/NAME/NAME.parquet (one row per run, the full parameter
set) and the figures beside it.
"""

from __future__ import annotations

import _common as c
from gimbal_sweep.cli import main

if __name__ == "__main__":
    c.run_main(main)
