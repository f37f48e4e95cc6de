"""Where the FMUs are: one rule for the tool, the examples and the test suite.

build-fmu writes them into <cargo's target directory>/fmu (FMI 2.0) and .../fmu/fmi3 (FMI 3.0).
The folder is, in this order: GIMBAL_FMU_DIR if set; <CARGO_TARGET_DIR>/fmu if that is set;
<target directory that `cargo metadata` reports>/fmu (it honours a cargo config's
build.target-dir), asked in the repository this package sits in, else in the working directory;
<repository>/target/fmu when cargo cannot be asked.
"""

from __future__ import annotations

import functools
import json
import os
import subprocess
from pathlib import Path

from . import ExampleError

PACKAGE_DIR = Path(__file__).resolve().parent


def repository() -> Path:
    """The cargo workspace this package belongs to (its folder's parent's parent when the
    package is used from the repository), else the working directory."""
    here = PACKAGE_DIR.parent.parent
    return here if (here / "Cargo.toml").is_file() else Path.cwd()


@functools.lru_cache(maxsize=None)
def _cargo_target_dir(workspace: Path) -> Path:
    try:
        out = subprocess.run(["cargo", "metadata", "--format-version", "1", "--no-deps", "--offline"],
                             cwd=workspace, capture_output=True, text=True, timeout=60,
                             stdin=subprocess.DEVNULL)
        if out.returncode == 0:
            return Path(json.loads(out.stdout)["target_directory"])
    except (OSError, subprocess.TimeoutExpired, ValueError, KeyError):
        pass
    return workspace / "target"


def fmu_dir() -> Path:
    """The folder with the FMI 2.0 FMUs (the FMI 3.0 ones are in its fmi3/ subfolder)."""
    if os.environ.get("GIMBAL_FMU_DIR"):
        return Path(os.environ["GIMBAL_FMU_DIR"])
    if os.environ.get("CARGO_TARGET_DIR"):
        return Path(os.environ["CARGO_TARGET_DIR"]) / "fmu"
    return _cargo_target_dir(repository()) / "fmu"


def missing_fmu_message(path: Path) -> str:
    return (f"{path} not found. Build the FMUs first: `cargo run --release -p build-fmu` (from the "
            "repository root), or set GIMBAL_FMU_DIR to the folder that holds them.")


def fmu_file(folder: Path, name: str) -> Path:
    """folder/NAME.fmu; raises ExampleError saying how to build it when it is missing."""
    path = Path(folder) / f"{name}.fmu"
    if not path.is_file():
        raise ExampleError(missing_fmu_message(path))
    return path
