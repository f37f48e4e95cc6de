"""The win64 binaries of every FMU, inspected and run.

build-fmu puts binaries/win64/<id>.dll into every FMU whenever a Windows toolchain is found
(tests/run provisions Debian's). Here the DLL is
- inspected: it exports exactly the FMI 2.0 functions and imports only DLLs every Windows has;
- run under Wine by tests/c/fmu_script.c, a scripted master that builds for both platforms
  (MinGW-w64 for Windows, gcc for Linux). The same script runs on the linux64 .so natively and
  on the .dll under Wine; Reals travel as IEEE-754 bits both ways, so any difference between
  the two transcripts comes from the libraries alone (the platforms' libm: sin, cos, exp).

tests/run sets GIMBAL_REQUIRE_WIN64=1: a missing DLL, MinGW or Wine then fails the suite
instead of skipping, so CI always tests win64.
"""

from __future__ import annotations

import os
import re
import shutil
import struct
import subprocess
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

from contract import FMI2_CS_FUNCTIONS
from fmu_helpers import PAPER_PARAMS, PAPER_STOP, REPO_ROOT, TESTS_DIR, paper_a_B_z, report
from test_packaging import FMI2_ME_ONLY

REQUIRED = os.environ.get("GIMBAL_REQUIRE_WIN64") == "1"
MINGW = "x86_64-w64-mingw32-gcc"
# What a Windows FMU may import: DLLs every Windows has (no MinGW runtime such as
# libgcc_s_seh-1.dll or libwinpthread-1.dll, which an importer's machine lacks).
WINDOWS_SYSTEM_DLLS = {"kernel32.dll", "ntdll.dll", "msvcrt.dll", "ucrtbase.dll", "advapi32.dll", "bcrypt.dll",
                       "bcryptprimitives.dll", "userenv.dll", "ws2_32.dll", "synchronization.dll", "secur32.dll"}
H = 0.005
# Agreement asked of the two platforms' runs (their libm differ in the last bit); the measured difference is reported.
TOL = 1e-9


def unavailable(why: str):
    """Fail where win64 is required (tests/run), skip with the reason elsewhere."""
    if REQUIRED:
        pytest.fail(f"{why} (GIMBAL_REQUIRE_WIN64=1: tests/run requires the win64 checks)", pytrace=False)
    pytest.skip(why)


def bits(x: float) -> str:
    return struct.pack(">d", float(x)).hex()


def unbits(h: str) -> float:
    return struct.unpack(">d", bytes.fromhex(h))[0]


# --------------------------------------------------------------------------- the DLLs

@pytest.fixture(scope="module")
def dlls(tmp_path_factory, all_infos) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("win64")
    out = {}
    for name, info in all_infos.items():
        with zipfile.ZipFile(info.path) as z:
            entry = f"binaries/win64/{info.model_identifier}.dll"
            if entry not in z.namelist():
                unavailable(f"{info.path.name} carries no {entry}: build-fmu found no Windows toolchain "
                            f"(apt-get install rustc-web cargo-web rust-web-src gcc-mingw-w64-x86-64)")
            out[name] = d / f"{info.model_identifier}.dll"
            out[name].write_bytes(z.read(entry))
    return out


def test_every_fmu_carries_linux64_and_win64(all_infos, dlls):
    """The other platforms' folders: test_platforms.py."""
    for info in all_infos.values():
        names = zipfile.ZipFile(info.path).namelist()
        binaries = sorted(n for n in names if n.startswith("binaries/"))
        for expected in (f"binaries/linux64/{info.model_identifier}.so", f"binaries/win64/{info.model_identifier}.dll"):
            assert expected in binaries, binaries


def test_one_library_serves_all_fmus_on_each_platform(dlls):
    assert len({p.read_bytes() for p in dlls.values()}) == 1, "the three FMUs carry different DLLs"


def test_dll_exports_every_fmi2_function_and_imports_only_system_dlls(dlls):
    objdump = shutil.which("x86_64-w64-mingw32-objdump") or shutil.which("objdump")
    expected = set(FMI2_CS_FUNCTIONS) | set(FMI2_ME_ONLY)
    for name, dll in dlls.items():
        dump = subprocess.run([objdump, "-p", str(dll)], capture_output=True, text=True, check=True).stdout
        table = dump.split("[Ordinal/Name Pointer] Table", 1)[-1].split("\n\n", 1)[0]
        exported = set(re.findall(r"\]\s+(\w+)", table))
        assert exported == expected, f"{name}.dll: missing {sorted(expected - exported)}, extra {sorted(exported - expected)}"
        imports = {d.lower() for d in re.findall(r"DLL Name:\s*(\S+)", dump)}
        foreign = {d for d in imports if d not in WINDOWS_SYSTEM_DLLS and not d.startswith("api-ms-win-")}
        assert not foreign, f"{name}.dll imports non-system DLLs {sorted(foreign)} (all imports: {sorted(imports)})"


# --------------------------------------------------------------------------- the two masters

@pytest.fixture(scope="module")
def masters(tmp_path_factory) -> dict[str, Path]:
    """fmu_script for Linux (gcc) and Windows (MinGW-w64), with the Wine stand-in DLL."""
    if not shutil.which(MINGW):
        unavailable(f"{MINGW} not found (apt-get install gcc-mingw-w64-x86-64)")
    if not shutil.which("wine"):
        unavailable("wine not found (apt-get install wine64)")
    d = tmp_path_factory.mktemp("fmu_script")
    src = TESTS_DIR / "c"
    subprocess.run(["gcc", "-O2", "-Wall", "-Werror", "-o", str(d / "fmu_script"), str(src / "fmu_script.c"), "-ldl"],
                   check=True)
    subprocess.run([MINGW, "-O2", "-Wall", "-Werror", "-o", str(d / "fmu_script.exe"), str(src / "fmu_script.c")],
                   check=True)
    # Wine 8.0 lacks bcryptprimitives.dll (ProcessPrng, imported by Rust's std); the stand-in sits
    # beside the .exe, where the loader looks first. It is never shipped in an FMU.
    subprocess.run([MINGW, "-O2", "-shared", "-o", str(d / "bcryptprimitives.dll"), str(src / "bcryptprimitives.c"),
                    str(src / "bcryptprimitives.def"), "-lbcrypt"], check=True)
    return {"linux": d / "fmu_script", "windows": d / "fmu_script.exe", "dir": d}


@pytest.fixture(scope="module")
def wine_env(tmp_path_factory) -> dict[str, str]:
    env = dict(os.environ, WINEPREFIX=str(tmp_path_factory.mktemp("wineprefix")), WINEDEBUG="-all",
               WINEDLLOVERRIDES="mscoree,mshtml=")
    return env


def run_script(masters, wine_env, platform: str, library: Path, script: list[str], cwd: Path) -> list[str]:
    if platform == "linux":
        cmd, env = [str(masters["linux"]), str(library)], None
    else:
        cmd, env = ["wine", str(masters["windows"]), str(library)], wine_env
    proc = subprocess.run(cmd, input="\n".join(script) + "\n", capture_output=True, text=True, env=env, cwd=cwd,
                          timeout=600, stdin=None)
    assert proc.returncode == 0, f"{platform} fmu_script exited {proc.returncode}:\n{proc.stderr[-3000:]}"
    lines = [ln for ln in proc.stdout.splitlines() if ln.strip()]
    assert lines and lines[-1].startswith("errors "), proc.stdout[-2000:]
    return lines


def values(lines: list[str], command: str = "get") -> np.ndarray:
    """The values of every `get` line, as rows."""
    rows = [[unbits(h) for h in ln.split()[2:]] for ln in lines if ln.startswith(command + " 0")]
    return np.array(rows)


def compare(a: list[str], b: list[str], what: str) -> float:
    """Statuses and line shapes equal; returns max |diff| of the values."""
    assert len(a) == len(b), f"{what}: {len(a)} vs {len(b)} lines"
    worst = 0.0
    for la, lb in zip(a, b):
        ta, tb = la.split(), lb.split()
        assert ta[:2] == tb[:2] and len(ta) == len(tb), f"{what}: linux '{la}' vs windows '{lb}'"
        if ta[0] in ("get", "last_successful_time"):
            for x, y in zip(ta[2:], tb[2:]):
                worst = max(worst, abs(unbits(x) - unbits(y)))
    return worst


# --------------------------------------------------------------------------- scripts

def lifecycle_script(info, state_file: str) -> list[str]:
    """Instantiate, initialize with inputs off their start, 100 steps reading every Real output,
    an FMU state taken at step 50 and restored (the steps after it replayed), refused calls, a
    corrupted state, terminate, reset, a second run, free."""
    v = info.vars
    outputs = [str(v[n].vr) for n in info.real_outputs]
    inputs = [n for n in info.inputs if v[n].type == "Real"]
    s = ["instantiate_null_guid", f"instantiate 1 {info.guid} win64-{info.name}", "step_null",
         f"setup {bits(0)} {bits(-1)}", "enter"]
    s += [f"set {v[n].vr} {bits(float(v[n].start) + 0.01 * (i + 1))}" for i, n in enumerate(inputs)]
    s += ["exit", "get " + " ".join(outputs)]
    for k in range(100):
        if k == 50:
            s.append(f"save {state_file}")
        s += [f"step {bits(k * H)} {bits(H)}", "get " + " ".join(outputs)]
    s += [f"load {state_file}"]
    for k in range(50, 100):
        s += [f"step {bits(k * H)} {bits(H)}", "get " + " ".join(outputs)]
    s += [f"step {bits(0.3)} {bits(H)}",  # a gap in communication points: refused
          "last_successful_time", "get_bad_vr", f"load_corrupted {state_file}",
          f"set {v[inputs[0]].vr} {bits(float('nan'))}" if inputs else "get_bad_vr",
          "terminate", "reset", "enter", "exit", f"step {bits(0)} {bits(H)}", "get " + " ".join(outputs),
          "free"]
    return s


def test_lifecycle_of_every_fmu_under_wine_matches_linux(all_infos, dlls, masters, wine_env, tmp_path):
    worst = {}
    for name, info in all_infos.items():
        script = lifecycle_script(info, "state.bin")
        dirs = {p: tmp_path / name / p for p in ("linux", "windows")}
        for d in dirs.values():
            d.mkdir(parents=True)
        lin = run_script(masters, wine_env, "linux", info.binary, script, dirs["linux"])
        win = run_script(masters, wine_env, "windows", dlls[name], script, dirs["windows"])
        worst[name] = compare(lin, win, name)
        for transcript in (lin, win):
            st = dict((ln.split()[0], ln.split()[1]) for ln in transcript)
            assert st["instantiate_null_guid"] == "null" and st["step_null"] == "3", transcript[:3]
            assert st["load"] == "0" and st["load_corrupted"] == "3" and st["get_bad_vr"] == "3"
            assert st["reset"] == "0" and st["free"] == "0"
            rows = values(transcript)
            # The restored state replays steps 50..99 bit for bit.
            assert np.array_equal(rows[51:101], rows[101:151]), f"{name}: the restored FMU state did not replay"
            assert np.all(np.isfinite(rows)), name
            assert int(transcript[-1].split()[1]) >= 4, "the refused calls were not logged as errors"
        steps = [ln for ln in win if ln.startswith("step ")]
        assert steps.count("step 0") == 151 and "step 3" in steps, steps[-5:]
        assert (dirs["windows"] / "state.bin").read_bytes() == (dirs["linux"] / "state.bin").read_bytes() \
            or worst[name] > 0, f"{name}: identical runs serialized different states"
    report("win64 under Wine vs linux64, lifecycle of 151 steps, every Real output: max |diff| = "
           + ", ".join(f"{n} {w:.1e}" for n, w in worst.items()))
    assert max(worst.values()) <= TOL


def chirp_script(info, t0: float, t1: float, load: str | None = None, save_at: float | None = None,
                 save: str | None = None) -> list[str]:
    v = info.vars
    compared = " ".join(str(v[n].vr) for n in ("omega_el", "theta", "i_el", "u_el", "T_bal_el"))
    s = [f"instantiate 1 {info.guid} chirp", f"setup {bits(0)} {bits(PAPER_STOP)}"]
    for n, x in dict(PAPER_PARAMS, omega_el_ref=0.2).items():
        s.append(f"set {v[n].vr} {bits(x)}")
    s += ["enter", f"set {v['a_B_z'].vr} {bits(paper_a_B_z(0.0))}", "exit"]
    if load:
        s.append(f"load {load}")
    for k in range(round(t0 / H), round(t1 / H)):
        t = k * H
        if save and save_at is not None and k == round(save_at / H):
            s.append(f"save {save}")
        s += [f"set {v['a_B_z'].vr} {bits(paper_a_B_z(t))}", f"step {bits(t)} {bits(H)}", "get " + compared]
    return s + ["terminate", "free"]


def check_chirp_runs_agree(native: list[str], emulated: list[str], what: str, where: str, emulator: str):
    """The paper's chirp run by chirp_script natively and under an emulator: equal within TOL, and
    the emulated run really is the paper's scenario (its RMS rate error)."""
    worst = compare(native, emulated, "chirp")
    rows_n, rows_e = values(native), values(emulated)
    assert rows_n.shape == (round(PAPER_STOP / H), 5)
    identical = int(np.sum(np.all(rows_n == rows_e, axis=1)))
    rate_error = rows_e[round(1 / H):, 0] - 0.2
    report(f"{what}, the paper's chirp (10 s, h = 5 ms, closed loop): max |diff| = {worst:.1e} "
           f"over omega_el, theta, i_el, u_el, T_bal_el; {identical} of {len(rows_n)} steps bit-identical; "
           f"RMS rate error on {where} {np.sqrt(np.mean(rate_error ** 2)):.4e} rad/s")
    assert worst <= TOL
    assert 1e-3 < np.sqrt(np.mean(rate_error ** 2)) < 0.1, f"the chirp run under {emulator} is not the paper's scenario"


def test_paper_chirp_through_the_closed_loop_under_wine_matches_linux(closed_loop, dlls, masters, wine_env,
                                                                      tmp_path):
    script = chirp_script(closed_loop, 0.0, PAPER_STOP)
    lin = run_script(masters, wine_env, "linux", closed_loop.binary, script, tmp_path)
    win = run_script(masters, wine_env, "windows", dlls["GimbalClosedLoop"], script, tmp_path)
    check_chirp_runs_agree(lin, win, "win64 under Wine vs linux64", "Windows", "Wine")


@pytest.mark.parametrize("first,second", [("linux", "windows"), ("windows", "linux")])
def test_fmu_state_taken_on_one_platform_restores_on_the_other(first, second, closed_loop, dlls, masters, wine_env,
                                                                tmp_path):
    lib = {"linux": closed_loop.binary, "windows": dlls["GimbalClosedLoop"]}
    # The whole run on `second`, and the first half on `first`, which saves its state at 5 s.
    whole = run_script(masters, wine_env, second, lib[second], chirp_script(closed_loop, 0.0, PAPER_STOP), tmp_path)
    run_script(masters, wine_env, first, lib[first],
               chirp_script(closed_loop, 0.0, 5.0 + H, save_at=5.0, save="half.bin"), tmp_path)
    resumed = run_script(masters, wine_env, second, lib[second],
                         chirp_script(closed_loop, 5.0, PAPER_STOP, load="half.bin"), tmp_path)
    assert any(ln == "load 0" for ln in resumed), resumed[:12]
    tail = values(whole)[round(5.0 / H):]
    got = values(resumed)
    worst = float(np.max(np.abs(got - tail)))
    report(f"FMU state serialized on {first} at t = 5 s, restored on {second}, run to 10 s: "
           f"max |diff| vs a whole run on {second} = {worst:.1e}")
    assert worst <= TOL


def test_a_panic_inside_the_dll_is_caught_under_wine(plant, dlls, masters, wine_env, tmp_path):
    """A test-only build with the fmu crate's `panic-probe` feature: the debug-logging category
    "gimbal-panic-probe" panics inside the FMI guard. On Windows the panic must unwind to the
    guard (SEH unwinding of the panic_unwind runtime built with -Zbuild-std), become fmi2Error
    with the instance in state Error, leave the process alive, and fmi2Reset must recover."""
    build = ["cargo", "run", "--release", "-q", "-p", "build-fmu", "--", "--platforms", "win64", "--variant",
             plant.name, "--features", "panic-probe", "--out", str(tmp_path)]
    proc = subprocess.run(build, cwd=REPO_ROOT, capture_output=True, text=True, timeout=1800, stdin=subprocess.DEVNULL)
    assert proc.returncode == 0, f"the panic-probe build failed:\n{proc.stderr[-3000:]}"
    with zipfile.ZipFile(tmp_path / f"{plant.name}.fmu") as z:
        probe = tmp_path / "probe.dll"
        probe.write_bytes(z.read(f"binaries/win64/{plant.model_identifier}.dll"))
        # The probe is built from the source as it is now; its GUID is that build's.
        guid = ET.fromstring(z.read("modelDescription.xml")).get("guid")
    assert probe.read_bytes() != dlls[plant.name].read_bytes(), "the probe build is the shipped DLL"
    v = plant.vars
    script = [f"instantiate 1 {guid} probe", f"setup {bits(0)} {bits(-1)}", "enter", "exit",
              f"step {bits(0)} {bits(H)}", "debug gimbal-panic-probe", f"get {v['theta'].vr}",
              f"step {bits(H)} {bits(H)}", "reset", "enter", "exit", f"step {bits(0)} {bits(H)}",
              f"get {v['theta'].vr}", "free"]
    run = subprocess.run(["wine", str(masters["windows"]), str(probe)], input="\n".join(script) + "\n",
                         capture_output=True, text=True, env=wine_env, cwd=tmp_path, timeout=600)
    assert run.returncode == 0, f"the process did not survive the panic (exit {run.returncode}):\n{run.stderr[-3000:]}"
    st = [ln.split()[:2] for ln in run.stdout.splitlines()]
    assert st[:5] == [["instantiate", "ok"], ["setup", "0"], ["enter", "0"], ["exit", "0"], ["step", "0"]], st
    assert ["debug", "3"] in st, run.stdout
    after = st[st.index(["debug", "3"]) + 1:]
    # In state Error the getters still answer (FMI 2.0 allows them for diagnosis); stepping is refused.
    assert after[0] == ["get", "0"] and after[1] == ["step", "3"], f"the instance is not in state Error: {after}"
    assert after[2:7] == [["reset", "0"], ["enter", "0"], ["exit", "0"], ["step", "0"], ["get", "0"]], after
    assert "panic: the panic probe was asked for" in run.stderr, run.stderr[-2000:]
    report("win64 under Wine: a panic inside fmi2SetDebugLogging (panic-probe build) returns fmi2Error, "
           "the instance refuses to step until fmi2Reset, which recovers it")
