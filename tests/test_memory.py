"""Memory and thread checks of the FMUs' shared library with a C harness (tests/c/harness.c).

The harness dlopens binaries/linux64/<id>.so of each FMU and runs instantiate / setup / init /
step / get-set FMU state / serialize / deserialize (also corrupted and cut blobs) / refused
calls / reset / terminate / free loops. It runs under
- valgrind memcheck: no invalid access, no uninitialised use, nothing definitely or indirectly
  lost, and no growth of even "possibly lost" memory with the number of instances;
- gcc's AddressSanitizer + LeakSanitizer (the Rust code uses the system malloc, so ASan sees
  its heap: double/invalid frees, leaks; accesses inside the uninstrumented .so are
  valgrind's job);
- valgrind helgrind and drd with 4 threads stepping their own instances at once.
Each check skips with the reason when gcc, valgrind or libasan is missing.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

HARNESS = Path(__file__).resolve().parent / "c" / "harness.c"
FMUS = ["plant", "controller", "closed_loop"]
VALGRIND = shutil.which("valgrind")
GCC = shutil.which("gcc")
TIMEOUT = 300


def _compile(out: Path, *flags: str) -> Path:
    cmd = [GCC, "-O1", "-g", "-Wall", "-Wextra", "-Werror", *flags, "-o", str(out), str(HARNESS),
           "-ldl", "-lpthread", "-lm"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0 and "-fsanitize=address" in flags and ("asan" in r.stderr or "libasan" in r.stderr):
        pytest.skip(f"gcc cannot link AddressSanitizer here: {r.stderr.strip()[:300]}")
    assert r.returncode == 0, f"{' '.join(cmd)} failed:\n{r.stderr}"
    return out


@pytest.fixture(scope="module")
def harness(tmp_path_factory) -> Path:
    if GCC is None:
        pytest.skip("gcc not found: the C memory harness cannot be built")
    return _compile(tmp_path_factory.mktemp("harness") / "harness")


@pytest.fixture(scope="module")
def harness_asan(tmp_path_factory) -> Path:
    if GCC is None:
        pytest.skip("gcc not found: the C memory harness cannot be built")
    return _compile(tmp_path_factory.mktemp("harness_asan") / "harness", "-fsanitize=address", "-fno-omit-frame-pointer")


def _args(info) -> list[str]:
    # The harness sets every input it is given to 0 (the first to 0.1); u_bus keeps its start, as
    # a bus of 0 V is refused.
    inputs = [str(info.vars[n].vr) for n in info.inputs if info.vars[n].type == "Real" and n != "u_bus"]
    outputs = [str(info.vars[n].vr) for n in info.real_outputs]
    return [str(info.binary), info.guid, ",".join(inputs), ",".join(outputs)]


def _run(cmd: list[str], env: dict | None = None) -> subprocess.CompletedProcess:
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT, env=env)
    return r


def _require_valgrind():
    if VALGRIND is None:
        pytest.skip("valgrind not found: install valgrind for the memcheck/helgrind/drd checks")


LEAK_KINDS = ("definitely lost", "indirectly lost", "possibly lost")


def _leaks(stderr: str) -> dict[str, int]:
    out = {}
    for kind in LEAK_KINDS:
        m = re.search(rf"{kind}: ([\d,]+) bytes", stderr)
        out[kind] = int(m.group(1).replace(",", "")) if m else 0
    return out


@pytest.fixture(params=FMUS)
def fmu(request):
    return request.getfixturevalue(request.param)


def test_valgrind_memcheck_finds_no_error_and_no_leak(fmu, harness):
    _require_valgrind()
    base = [VALGRIND, "--error-exitcode=1", "--leak-check=full", "--errors-for-leak-kinds=definite,indirect",
            "--show-leak-kinds=definite,indirect"]
    r = _run(base + [str(harness), *_args(fmu), "12"])
    assert r.returncode == 0, f"memcheck failed ({r.returncode}):\n{r.stdout}\n{r.stderr[-6000:]}"
    assert "ERROR SUMMARY: 0 errors" in r.stderr, r.stderr[-3000:]
    leaks = _leaks(r.stderr)
    assert leaks["definitely lost"] == 0 and leaks["indirectly lost"] == 0, leaks
    # "possibly lost" are the library's one-time caches (registry, GUIDs, XML) behind interior
    # pointers; they must not grow with the number of instances.
    r2 = _run(base + [str(harness), *_args(fmu), "2"])
    assert r2.returncode == 0, r2.stderr[-3000:]
    assert _leaks(r2.stderr) == leaks, f"memory grows with instances: 2 loops {_leaks(r2.stderr)}, 12 loops {leaks}"


def test_address_sanitizer_finds_no_error_and_no_leak(fmu, harness_asan):
    env = dict(os.environ, ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:exitcode=23", LSAN_OPTIONS="exitcode=24")
    r = _run([str(harness_asan), *_args(fmu), "20"], env=env)
    if r.returncode != 0 and "LeakSanitizer does not work under ptrace" in r.stderr:
        pytest.skip("LeakSanitizer cannot run under ptrace here")
    assert r.returncode == 0, f"ASan/LSan failed ({r.returncode}):\n{r.stdout}\n{r.stderr[-6000:]}"
    assert "ERROR: AddressSanitizer" not in r.stderr and "ERROR: LeakSanitizer" not in r.stderr, r.stderr[-3000:]
    assert "passed" in r.stdout


@pytest.mark.parametrize("tool", ["helgrind", "drd"])
def test_threads_race_free_under_valgrind(closed_loop, controller, harness, tool):
    _require_valgrind()
    for info in (closed_loop, controller):
        r = _run([VALGRIND, f"--tool={tool}", "--error-exitcode=1", str(harness), *_args(info), "2", "4"])
        assert r.returncode == 0, f"{tool} on {info.name} ({r.returncode}):\n{r.stderr[-6000:]}"
        assert "ERROR SUMMARY: 0 errors" in r.stderr, r.stderr[-3000:]


def test_unloading_the_library_costs_a_bounded_amount_per_load(plant, harness):
    """dlclose does not run Rust's static destructors: each load/unload cycle loses the one-time
    caches (registry, GUIDs, XML, variable tables: about 97 kB). Known issue; this pins that the
    loss is per load, never per instance, so a fix shows up here as 0."""
    _require_valgrind()
    base = [VALGRIND, "--error-exitcode=0", "--leak-check=full"]
    per_load = []
    for loops in (1, 4):
        r = _run(base + [str(harness), *_args(plant), str(loops), "1", "2"])
        assert r.returncode == 0, r.stderr[-3000:]
        leaks = _leaks(r.stderr)
        per_load.append((leaks["definitely lost"] + leaks["indirectly lost"]) / 2)
    assert per_load[0] == per_load[1], f"the loss per load grows with instances: {per_load}"
    assert per_load[0] < 200_000, f"{per_load[0]} bytes lost per load/unload cycle"
