"""Fixtures: the three FMU files (built by `cargo run --release -p build-fmu`), each extracted
once per session, and a factory for instances that are freed after the test."""

from __future__ import annotations

from pathlib import Path

import pytest

from fmu_helpers import FMU_NAMES, FmuInfo, Sim, fmu_path, missing_fmu_message


def _require(name: str) -> Path:
    path = fmu_path(name)
    if not path.is_file():
        pytest.fail(missing_fmu_message(path), pytrace=False)
    return path


@pytest.fixture(scope="session")
def plant_fmu() -> Path:
    return _require("GimbalPlant")


@pytest.fixture(scope="session")
def closed_loop_fmu() -> Path:
    return _require("GimbalClosedLoop")


@pytest.fixture(scope="session")
def _unzip_root(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fmus")


_INFOS: dict[str, FmuInfo] = {}


def _info(name: str, root: Path) -> FmuInfo:
    if name not in _INFOS:
        _INFOS[name] = FmuInfo(_require(name), root)
    return _INFOS[name]


@pytest.fixture(scope="session")
def plant(_unzip_root) -> FmuInfo:
    return _info("GimbalPlant", _unzip_root)


@pytest.fixture(scope="session")
def controller(_unzip_root) -> FmuInfo:
    return _info("GimbalController", _unzip_root)


@pytest.fixture(scope="session")
def closed_loop(_unzip_root) -> FmuInfo:
    return _info("GimbalClosedLoop", _unzip_root)


@pytest.fixture(scope="session")
def all_infos(_unzip_root) -> dict[str, FmuInfo]:
    return {n: _info(n, _unzip_root) for n in FMU_NAMES}


@pytest.fixture(params=FMU_NAMES)
def fmu(request, _unzip_root) -> FmuInfo:
    """Each of the three FMUs in turn."""
    return _info(request.param, _unzip_root)


@pytest.fixture
def new_sim():
    """new_sim(info, **kw) -> Sim; every instance made is freed at teardown."""
    made: list[Sim] = []

    def make(info: FmuInfo, **kw) -> Sim:
        s = Sim(info, **kw)
        made.append(s)
        return s

    yield make
    for s in reversed(made):
        s.free()


def pytest_terminal_summary(terminalreporter):
    from fmu_helpers import REPORT_LINES

    if REPORT_LINES:
        terminalreporter.section("gimbal FMU figures")
        for line in REPORT_LINES:
            terminalreporter.write_line(line)
