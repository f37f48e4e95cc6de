"""The FMI 3.0 FMUs (GIMBAL_FMU_DIR/fmi3/<id>.fmu): built from the same variable tables and the
same instance as the FMI 2.0 ones, so they must declare the same variables and produce the same
numbers.

- fmpy validates each modelDescription against the FMI 3.0 XSD and its own rules; the variables
  (names, value references, types, causality, variability, start, min, max, units) and the
  output dependencies are those of the FMI 2.0 FMU, plus the independent variable `time`.
- Each library exports exactly the fmi3* functions of fmi3Functions.h, and no fmi2* symbol.
- The paper's Sec. IV run through the FMI 3.0 closed loop equals the FMI 2.0 run bit for bit,
  call by call and through fmpy's simulate_fmu (CS); the plant in fmpy's Model Exchange (CVode)
  equals its FMI 2.0 Model Exchange run.
- Lifecycle and refused calls: wrong token (and the FMI 2.0 GUID), event mode requested, calls
  out of order, types the FMU has not, clocks, nValues mismatches; every refusal logs a message
  that names the FMI 3.0 function, never an fmi2 one.
- FMU state: a state serialized by the FMI 2.0 FMU resumes in the FMI 3.0 one bit-identically.
- fmi3GetDirectionalDerivative / fmi3GetAdjointDerivative of the plant against central
  differences of fmi3GetContinuousStateDerivatives.
"""

from __future__ import annotations

import re
import subprocess
from ctypes import byref, c_double, c_float, c_int32, c_size_t, c_uint32

import numpy as np
import pytest
from fmpy import simulate_fmu

from fmi3_helpers import DISCARD, ERROR, OK, Fmu3Info, Sim3, fmi3Boolean, fmu3_path
from fmu_helpers import FMU_NAMES, PAPER_INPUTS, PAPER_PARAMS, PAPER_STOP, Sim, paper_a_B_z

import fmpy

H = 0.0005
N = round(PAPER_STOP / H)
HEADER = fmpy.__path__[0] + "/c-code/fmi3Functions.h"


def _fmi3_functions() -> set[str]:
    text = open(HEADER).read()
    return set(re.findall(r"^#define (fmi3[A-Z]\w*) ", text, re.M)) - {"fmi3Version"}


@pytest.fixture(scope="session")
def infos3(tmp_path_factory) -> dict[str, Fmu3Info]:
    root = tmp_path_factory.mktemp("fmus3")
    out = {}
    for name in FMU_NAMES:
        path = fmu3_path(name)
        if not path.is_file():
            pytest.fail(f"{path} does not exist. Build the FMUs first: `cargo run --release -p build-fmu` "
                        f"(it writes the FMI 3.0 FMUs to <out>/fmi3/)", pytrace=False)
        out[name] = Fmu3Info(path, root)
    return out


@pytest.mark.parametrize("name", FMU_NAMES)
def test_model_description_validates_and_matches_fmi2(name, infos3, all_infos):
    info3, info2 = infos3[name], all_infos[name]
    problems = fmpy.validation.validate_fmu(str(info3.path))
    assert problems == [], f"{name} (FMI 3.0): {problems}"
    md3, md2 = info3.md, info2.md
    assert md3.fmiVersion == "3.0" and md3.instantiationToken != md2.guid
    assert (md3.modelExchange is not None) == (md2.modelExchange is not None)
    assert md3.coSimulation.hasEventMode in (False, None)
    time = [v for v in md3.modelVariables if v.causality == "independent"]
    assert [v.name for v in time] == ["time"]
    types = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}
    fields = ("valueReference", "causality", "variability", "initial", "start", "min", "max", "unit",
              "description")
    v2 = {v.name: v for v in md2.modelVariables}
    v3 = {v.name: v for v in md3.modelVariables if v.causality != "independent"}
    assert list(v3) == list(v2)
    for n, a in v2.items():
        b = v3[n]
        assert types[a.type] == b.type, n
        for f in fields:
            assert getattr(a, f) == getattr(b, f), f"{name}.{n}: {f} {getattr(a, f)!r} != {getattr(b, f)!r}"
        if a.derivative is not None:
            assert b.derivative.name == a.derivative.name
    deps2 = {u.variable.name: sorted(d.name for d in u.dependencies or []) for u in md2.outputs}
    deps3 = {u.variable.name: sorted(d.name for d in u.dependencies or []) for u in md3.outputs}
    assert deps3 == deps2
    deps2 = [(u.variable.name, sorted(d.name for d in u.dependencies or [])) for u in md2.derivatives]
    deps3 = [(u.variable.name, sorted(d.name for d in u.dependencies or [])) for u in md3.derivatives]
    assert deps3 == deps2
    init2 = sorted((u.variable.name, sorted(d.name for d in u.dependencies or [])) for u in md2.initialUnknowns)
    init3 = sorted((u.variable.name, sorted(d.name for d in u.dependencies or [])) for u in md3.initialUnknowns)
    assert init3 == init2


@pytest.mark.parametrize("name", FMU_NAMES)
def test_library_exports_exactly_the_fmi3_functions(name, infos3, all_infos):
    out = subprocess.run(["nm", "-D", "--defined-only", str(infos3[name].binary)], capture_output=True,
                         text=True, check=True).stdout
    symbols = {line.split()[-1] for line in out.splitlines() if line.split()[-1].startswith("fmi")}
    assert symbols == _fmi3_functions(), (symbols ^ _fmi3_functions())
    assert len(symbols) == 75
    # The documentation is the FMI 2.0 FMU's.
    doc2 = (all_infos[name].unzipdir / "documentation" / "index.html").read_bytes()
    assert (infos3[name].unzipdir / "documentation" / "index.html").read_bytes() == doc2


def _paper_run_fmi3(info3, mode=1):
    a = paper_a_B_z(np.arange(N) * H)
    with Sim3(info3) as sim:
        sim.set(dict(PAPER_PARAMS, ff_mode=mode))
        sim.set(dict(PAPER_INPUTS, a_B_z=a[0]))
        sim.init(stop=PAPER_STOP)
        return sim.run(0.0, H, N, {"a_B_z": a}, ["omega_el", "theta", "u_el", "T_fric_el"])


def test_paper_run_is_bit_identical_to_fmi2(infos3, closed_loop):
    a = paper_a_B_z(np.arange(N) * H)
    with Sim(closed_loop) as sim:
        sim.init(params=dict(PAPER_PARAMS, ff_mode=1), inputs=dict(PAPER_INPUTS, a_B_z=a[0]), stop=PAPER_STOP)
        ref = sim.run(0.0, H, N, {"a_B_z": a}, ["omega_el", "theta", "u_el", "T_fric_el"])
    got = _paper_run_fmi3(infos3["GimbalClosedLoop"])
    assert got.shape == ref.shape
    assert np.array_equal(got, ref), f"largest difference {np.max(np.abs(got - ref)):.3e}"
    # and it is the paper's run: ff on keeps the rate near 0.2 rad/s (RMS of the error after 1 s)
    rms = np.sqrt(np.mean((got[round(1 / H):, 0] - 0.2) ** 2))
    assert rms < 2e-3, rms


def _fmpy_signal(t):
    rows = np.zeros(len(t), dtype=[("time", np.float64), ("a_B_z", np.float64)])
    rows["time"], rows["a_B_z"] = t, paper_a_B_z(t)
    return rows


def test_fmpy_simulate_cs_equals_fmi2(infos3, closed_loop):
    t = np.arange(N + 1) * H
    kw = dict(stop_time=PAPER_STOP, output_interval=H, input=_fmpy_signal(t),
              start_values=dict(PAPER_PARAMS, omega_el_ref=0.2, ff_mode=1), output=["omega_el", "u_el"])
    r2 = simulate_fmu(str(closed_loop.path), **kw)
    r3 = simulate_fmu(str(infos3["GimbalClosedLoop"].path), **kw)
    assert len(r3) == len(r2) == N + 1
    for n in ("time", "omega_el", "u_el"):
        assert np.array_equal(r3[n], r2[n]), f"{n}: largest difference {np.max(np.abs(r3[n] - r2[n])):.3e}"


@pytest.mark.parametrize("name", ["GimbalPlant", "GimbalController"])
def test_fmpy_simulate_cs_of_plant_and_controller(name, infos3, all_infos):
    kw = dict(stop_time=0.5, output_interval=0.005, start_values={"omega_el_0": 0.2} if name == "GimbalPlant" else {})
    r2 = simulate_fmu(str(all_infos[name].path), **kw)
    r3 = simulate_fmu(str(infos3[name].path), **kw)
    assert r3.dtype.names == r2.dtype.names
    for n in r2.dtype.names:
        assert np.array_equal(r3[n], r2[n]), n


def test_fmpy_model_exchange_equals_fmi2(infos3, plant):
    kw = dict(fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-8, stop_time=1.0,
              output_interval=0.005, start_values={"omega_el_0": 0.2, "u_el": 2.0},
              output=["omega_el", "theta", "i_el", "T_fric_el"])
    r2 = simulate_fmu(str(plant.path), **kw)
    r3 = simulate_fmu(str(infos3["GimbalPlant"].path), **kw)
    assert len(r3) == len(r2) > 100
    for n in ("omega_el", "theta", "i_el", "T_fric_el"):
        diff = np.max(np.abs(r3[n] - r2[n]))
        assert diff <= 1e-12 * max(1.0, np.max(np.abs(r2[n]))), f"{n}: {diff:.3e}"
    # the plant moved: the voltage accelerates the elevation axis
    assert abs(r3["theta"][-1] - r3["theta"][0]) > 1e-3


def _messages(sim):
    return "\n".join(r.message for r in sim.log)


def _assert_refused(sim, status, *must_contain):
    assert status == ERROR, f"expected fmi3Error, got {status}; log:\n{sim.log_text()}"
    text = _messages(sim)
    for s in must_contain:
        assert s in text, f"expected {s!r} in the log:\n{text}"
    assert "fmi2" not in text, f"an FMI 3.0 message names an FMI 2.0 function:\n{text}"


def test_instantiation_refusals(infos3, closed_loop, plant):
    info = infos3["GimbalClosedLoop"]
    sim = Sim3(info, token="{00000000-0000-0000-0000-000000000000}")
    assert not sim.c and "unknown instantiationToken" in _messages(sim) and info.token in _messages(sim)
    sim = Sim3(info, token=closed_loop.guid)
    assert not sim.c and "FMI 2.0 GUID of GimbalClosedLoop" in _messages(sim)
    sim = Sim3(info, event_mode_used=True)
    assert not sim.c and "hasEventMode" in _messages(sim) and "fmi3InstantiateCoSimulation" in _messages(sim)
    for name, states in (("GimbalPlant", 9), ("GimbalController", 0), ("GimbalClosedLoop", 14)):
        me = Sim3(infos3[name], model_exchange=True)
        assert me.c, me.log_text()
        n = c_size_t(99)
        assert me.call("fmi3GetNumberOfContinuousStates", byref(n)) == OK and n.value == states, name
        me.free()
    assert Sim3(info, with_logger=False).c  # no logger is fine
    Sim3(info, with_logger=False).free()


def test_lifecycle_and_refused_calls(infos3):
    info = infos3["GimbalClosedLoop"]
    with Sim3(info) as sim:
        assert sim.c
        st, *_ = sim.do_step(0.0, H)
        _assert_refused(sim, st, "fmi3DoStep: not allowed in state Instantiated")
        sim.log.clear()
        vr = (c_uint32 * 1)(info.vr("omega_el"))
        _assert_refused(sim, sim.call("fmi3GetFloat32", vr, 1, (c_float * 1)(), 1),
                        "fmi3GetFloat32", "not allowed in state Instantiated")
        sim.init(params=PAPER_PARAMS, stop=1.0)
        sim.log.clear()
        _assert_refused(sim, sim.call("fmi3GetFloat32", vr, 1, (c_float * 1)(), 1),
                        "fmi3GetFloat32: this FMU has no Float32 variables")
        assert sim.call("fmi3GetFloat32", vr, 0, (c_float * 1)(), 0) == OK
        sim.log.clear()
        _assert_refused(sim, sim.call("fmi3GetFloat64", vr, 1, (c_double * 2)(), 2), "nValues = 2")
        sim.log.clear()
        _assert_refused(sim, sim.call("fmi3GetInt32", vr, 1, (c_int32 * 1)(), 1),
                        "fmi3GetInt32: value reference", "a Float64 variable, not an Int32")
        sim.log.clear()
        time = (c_double * 1)(-1.0)
        assert sim.call("fmi3GetFloat64", (c_uint32 * 1)(0), 1, time, 1) == OK, sim.log_text()
        assert time[0] == 0.0, "time reads the start time after initialization"
        _assert_refused(sim, sim.call("fmi3SetFloat64", (c_uint32 * 1)(0), 1, (c_double * 1)(1.0), 1),
                        "independent variable 'time'")
        sim.log.clear()
        _assert_refused(sim, sim.call("fmi3EnterEventMode"), "fmi3EnterEventMode", "no Event Mode")
        sim.log.clear()
        _assert_refused(sim, sim.call("fmi3EnterStepMode"), "fmi3EnterStepMode")
        sim.log.clear()
        _assert_refused(sim, sim.call("fmi3GetClock", vr, 1, (fmi3Boolean * 1)()), "no clocks")
        sim.log.clear()
        _assert_refused(sim, sim.call("fmi3EnterConfigurationMode"), "Configuration Mode")
        sim.log.clear()
        n = c_size_t()
        _assert_refused(sim, sim.call("fmi3GetNumberOfContinuousStates", byref(n)), "Model Exchange function")
        sim.log.clear()
        # fixed parameter after initialization
        _assert_refused(sim, sim.try_set({"omega_el_0": 0.1}), "fmi3SetFloat64", "before fmi3ExitInitializationMode")
        sim.log.clear()
        st, event, terminate, early, last = sim.do_step(0.0, H)
        assert (st, event, terminate, early, last) == (OK, False, False, False, H)
        st, *_ = sim.do_step(0.0, H)
        _assert_refused(sim, st, "fmi3DoStep: currentCommunicationPoint 0")
        sim.log.clear()
        st, *_ = sim.do_step(H, 2.0)
        _assert_refused(sim, st, "passes the stop time")
        assert sim.call("fmi3Terminate") == OK
        sim.log.clear()
        st, *_ = sim.do_step(H, H)
        _assert_refused(sim, st, "not allowed in state Terminated")
        assert sim.call("fmi3Reset") == OK
        sim.init(params=PAPER_PARAMS, stop=1.0)
        assert sim.do_step(0.0, H)[0] == OK


def test_a_step_the_integrator_cannot_finish_reports_its_last_successful_time(infos3):
    """As fmi2Discard + fmi2LastSuccessfulTime: fmi3Discard with lastSuccessfulTime and
    terminateSimulation (the instance takes no further step from there; see fmi3DoStep's doc)."""
    with Sim3(infos3["GimbalPlant"]) as sim:
        sim.set({"a_B_z": 1e300})
        sim.init(stop=1.0)
        for k in range(5):
            st, event, terminate, early, last = sim.do_step(k * 5e-3, 5e-3)
            if st != OK:
                break
        assert st == DISCARD, f"status {st}; log:\n{sim.log_text()}"
        assert terminate and not event and not early and k * 5e-3 <= last < (k + 1) * 5e-3
        assert "fmi3DoStep" in _messages(sim) and "fmi2" not in _messages(sim)
        st, *_ = sim.do_step(last, 5e-3)
        _assert_refused(sim, st, "not allowed in state StepDiscarded")
        assert sim.call("fmi3Terminate") == OK


def test_fmi2_state_resumes_in_fmi3_bit_identically(infos3, closed_loop):
    """The FMU-state blob means the same in both standards (same instance, same GUID inside)."""
    a = paper_a_B_z(np.arange(N) * H)
    k0 = 4000
    with Sim(closed_loop) as s2:
        s2.init(params=dict(PAPER_PARAMS, ff_mode=3), inputs=dict(PAPER_INPUTS, a_B_z=a[0]), stop=PAPER_STOP)
        s2.run(0.0, H, k0, {"a_B_z": a}, ["omega_el"])
        state = s2.get_state()
        blob = s2.serialize(state)
        s2.free_state(state)
        ref = s2.run(0.0, H, 2000, {"a_B_z": a[k0:]}, ["omega_el", "u_el"], k0=k0)
    with Sim3(infos3["GimbalClosedLoop"]) as s3:
        state = s3.deserialize(blob)
        s3.check(s3.call("fmi3SetFMUState", state), "fmi3SetFMUState")
        s3.free_state(state)
        got = s3.run(0.0, H, 2000, {"a_B_z": a[k0:]}, ["omega_el", "u_el"], k0=k0)
        # and back: the FMI 3.0 state serializes to the same bytes
        st = s3.get_state()
        assert s3.serialize(st)[:8] == b"GIMBALFS"
        s3.free_state(st)
    assert np.array_equal(got, ref)


def _derivatives(sim, nx):
    dx = (c_double * nx)()
    sim.check(sim.call("fmi3GetContinuousStateDerivatives", dx, nx), "fmi3GetContinuousStateDerivatives")
    return np.array(dx[:])


def test_plant_directional_and_adjoint_derivatives_match_central_differences(infos3):
    info = infos3["GimbalPlant"]
    with Sim3(info, model_exchange=True) as sim:
        assert sim.c, sim.log_text()
        sim.set({"omega_el_0": 0.3, "u_el": 2.0, "a_B_z": 12.0, "a_B_x": 1.5})
        sim.init(stop=1.0)
        assert sim.call("fmi3EnterContinuousTimeMode") == OK
        n = c_size_t()
        sim.check(sim.call("fmi3GetNumberOfContinuousStates", byref(n)), "count")
        nx = n.value
        assert nx == len(info.md.derivatives) == 9  # the plant's 8 and E_bus
        states = [u.variable.derivative.valueReference for u in info.md.derivatives]
        ders = [u.variable.valueReference for u in info.md.derivatives]
        x = (c_double * nx)()
        sim.check(sim.call("fmi3GetContinuousStates", x, nx), "states")
        # The currents off zero: at i = 0, P = u i has its kink (P/eta driving, P eta braking),
        # where der(x_E_bus) = P_bus has no derivative.
        x0 = np.array(x[:]) + np.array([0.0, 0.0, 0.3, 0.0, 0.0, 0.0, -0.2, 0.0, 0.0])
        sim.check(sim.call("fmi3SetContinuousStates", (c_double * nx)(*x0), nx), "currents off zero")
        # J by central differences of the derivatives over the states
        J = np.empty((nx, nx))
        for j in range(nx):
            step = 1e-6 * max(1.0, abs(x0[j]))
            cols = []
            for sgn in (1, -1):
                xp = x0.copy()
                xp[j] += sgn * step
                sim.check(sim.call("fmi3SetContinuousStates", (c_double * nx)(*xp), nx), "set states")
                cols.append(_derivatives(sim, nx))
            J[:, j] = (cols[0] - cols[1]) / (2 * step)
        sim.check(sim.call("fmi3SetContinuousStates", (c_double * nx)(*x0), nx), "restore states")
        unknowns, knowns = (c_uint32 * nx)(*ders), (c_uint32 * nx)(*states)
        rng = np.random.default_rng(3)
        for _ in range(3):
            seed = rng.normal(size=nx)
            out = (c_double * nx)()
            sim.check(sim.call("fmi3GetDirectionalDerivative", unknowns, nx, knowns, nx,
                               (c_double * nx)(*seed), nx, out, nx), "directional")
            want = J @ seed
            assert np.allclose(out[:], want, rtol=1e-5, atol=1e-6 * np.max(np.abs(want))), (out[:], want)
            sim.check(sim.call("fmi3GetAdjointDerivative", unknowns, nx, knowns, nx,
                               (c_double * nx)(*seed), nx, out, nx), "adjoint")
            want = J.T @ seed
            assert np.allclose(out[:], want, rtol=1e-5, atol=1e-6 * np.max(np.abs(want))), (out[:], want)
        sim.log.clear()
        _assert_refused(sim, sim.call("fmi3GetAdjointDerivative", unknowns, nx, knowns, nx,
                                      (c_double * nx)(), nx - 1, (c_double * nx)(), nx), "nSeed")
    with Sim3(info) as cs:
        cs.init(stop=1.0)
        _assert_refused(cs, cs.call("fmi3GetAdjointDerivative", unknowns, 1, knowns, 1, (c_double * 1)(), 1,
                                    (c_double * 1)(), 1), "providesAdjointDerivatives")


@pytest.mark.parametrize("name", FMU_NAMES)
def test_ecos_runs_the_fmi3_fmus_like_the_fmi2_ones(name, infos3, all_infos):
    """Ecos (ecospy, on fmi4c) loads FMI 3.0 FMUs: the same scenario as test_importers gives the
    FMI 2.0 FMU's numbers bit for bit."""
    from test_importers import _scenario, run_ecos
    params, inputs, n = _scenario(all_infos[name])
    outputs = [v for v in all_infos[name].real_outputs]
    ref = run_ecos(all_infos[name].path, params, inputs, n, outputs)
    got = run_ecos(infos3[name].path, params, inputs, n, outputs)
    assert np.ptp(ref, axis=0).max() > 1e-3, "the scenario moved nothing"
    assert np.array_equal(got, ref), f"largest difference {np.max(np.abs(got - ref)):.3e}"


def test_binaries_are_the_fmi3_platform_tuples_and_the_dll_exports_the_fmi3_functions(infos3, tmp_path):
    """binaries/x86_64-linux and (the win64 build) binaries/x86_64-windows; the DLL exports the
    same 75 functions as the .so and imports only system DLLs (as the FMI 2.0 DLL must)."""
    import shutil
    import zipfile

    from test_windows import WINDOWS_SYSTEM_DLLS, unavailable
    dlls = set()
    for info in infos3.values():
        id_ = info.model_identifier
        names = sorted(n for n in zipfile.ZipFile(info.path).namelist() if n.startswith("binaries/"))
        assert f"binaries/x86_64-linux/{id_}.so" in names, names  # every other tuple: test_platforms.py
        if f"binaries/x86_64-windows/{id_}.dll" in names:
            dlls.add(zipfile.ZipFile(info.path).read(f"binaries/x86_64-windows/{id_}.dll"))
    if not dlls:
        unavailable("the FMI 3.0 FMUs carry no binaries/x86_64-windows: build-fmu found no Windows toolchain")
    assert len(dlls) == 1, "the three FMUs carry different DLLs"
    dll = tmp_path / "gimbal.dll"
    dll.write_bytes(dlls.pop())
    objdump = shutil.which("x86_64-w64-mingw32-objdump") or shutil.which("objdump")
    dump = subprocess.run([objdump, "-p", str(dll)], capture_output=True, text=True, check=True).stdout
    table = dump.split("[Ordinal/Name Pointer] Table", 1)[-1].split("\n\n", 1)[0]
    exported = set(re.findall(r"\]\s+(\w+)", table))
    assert exported == _fmi3_functions(), exported ^ _fmi3_functions()
    imports = {d.lower() for d in re.findall(r"DLL Name:\s*(\S+)", dump)}
    foreign = {d for d in imports if d not in WINDOWS_SYSTEM_DLLS and not d.startswith("api-ms-win-")}
    assert not foreign, f"the FMI 3.0 DLL imports non-system DLLs {sorted(foreign)}"


def _fmi_sim():
    import os
    import shutil
    path = os.environ.get("GIMBAL_FMI_SIM") or shutil.which("fmi-sim")
    if not path:
        pytest.skip("fmi-sim (rust-fmi's simulator) is not installed: `cargo install --locked fmi-sim@0.7.0` "
                    "(needs libclang-dev), or set GIMBAL_FMI_SIM; tests/run installs it")
    return path


def _for_fmi_sim(path, tmp_path):
    """A copy of the FMU that fmi-sim 0.7 can read. Its XML reader (fmi-schema 0.8) refuses two
    things the FMI 3.0 XSD allows and this FMU uses: the `unit` attribute of Float64 variables
    ("unknown field "unit" in element "FmiFloat64"") and the ampere exponent `A` of BaseUnit
    (it expects `a`). The copy drops UnitDefinitions and the variables' units; everything else,
    the binary included, is the FMU as built."""
    import zipfile
    copy = tmp_path / path.name
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(copy, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = re.sub(rb"\s*<UnitDefinitions>.*?</UnitDefinitions>", b"", data, flags=re.S)
                data = re.sub(rb' unit="[^"]*"', b"", data)
            dst.writestr(item, data)
    return copy


def test_fmi_sim_runs_the_paper_scenario_like_fmi2(infos3, closed_loop, tmp_path):
    """rust-fmi's fmi-sim 0.7 (Co-Simulation, a_B_z from a CSV every 0.5 ms) against the FMI 2.0
    closed loop stepped on the same grid. fmi-sim ignores fmi3 status codes, so its CSV is
    checked row by row: every communication point is there and the numbers agree."""
    exe = _fmi_sim()
    n = N  # the paper's 10 s
    t = np.arange(n + 1) * H
    inputs = tmp_path / "in.csv"
    with open(inputs, "w") as f:
        f.write("time,a_B_z\n")
        for ti, ai in zip(t, paper_a_B_z(t)):
            f.write(f"{float(ti)!r},{float(ai)!r}\n")
    out = tmp_path / "out.csv"
    init = [f"{k}={v!r}" for k, v in dict(PAPER_PARAMS, ff_mode=1, omega_el_ref=0.2).items()]
    cmd = [exe, "--model", str(_for_fmi_sim(infos3["GimbalClosedLoop"].path, tmp_path)), "-i", str(inputs),
           "-o", str(out),
           "co-simulation", "-s", "0", "-f", repr(n * H), "--output-interval", repr(H), "-n", "0",
           *[a for kv in init for a in ("--init-values", kv)]]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, f"{cmd}\n{run.stdout}\n{run.stderr}"
    assert "rror" not in run.stderr, run.stderr
    rows = np.genfromtxt(out, delimiter=",", names=True)
    assert len(rows) == n + 1, f"{len(rows)} rows for {n + 1} communication points:\n{run.stderr[-2000:]}"
    a = paper_a_B_z(t)
    with Sim(closed_loop) as sim:
        sim.init(params=dict(PAPER_PARAMS, ff_mode=1), inputs=dict(PAPER_INPUTS, a_B_z=a[0]), stop=PAPER_STOP)
        ref = sim.run(0.0, H, n, {"a_B_z": a}, ["omega_el"])[:, 0]
    diff = np.max(np.abs(rows["omega_el"] - ref))
    assert np.allclose(rows["time"], t, rtol=0, atol=1e-12)
    assert diff <= 1e-12, f"fmi-sim differs from the FMI 2.0 run by {diff:.3e} rad/s"


def test_fmi_sim_model_exchange_runs_the_controller_like_co_simulation(infos3, tmp_path):
    """rust-fmi's fmi-sim 0.7 under Model Exchange (its own event loop: it stops at each
    nextEventTime) drives the FMI 3.0 controller, which has no continuous states, only the
    samples as time events: after the event at t_k its voltages are those of the FMI 3.0
    Co-Simulation run after the step over [t_k, t_k+1), the same input read at t_k."""
    exe = _fmi_sim()
    stop, d = 0.2, 0.001
    t = np.arange(round(stop / d) + 1) * d
    omega = 0.2 + 0.01 * np.sin(2 * np.pi * 4 * t)
    inputs = tmp_path / "in.csv"
    with open(inputs, "w") as f:
        f.write("time,omega_el\n")
        for ti, wi in zip(t, omega):
            f.write(f"{float(ti)!r},{float(wi)!r}\n")
    out = tmp_path / "out.csv"
    cmd = [exe, "--model", str(_for_fmi_sim(infos3["GimbalController"].path, tmp_path)), "-i", str(inputs),
           "-o", str(out), "model-exchange", "-s", "0", "-f", repr(stop), "--output-interval", repr(d), "-n", "0",
           "--init-values", "omega_el_ref=0.2"]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, f"{cmd}\n{run.stdout}\n{run.stderr}"
    assert "rror" not in run.stderr, run.stderr
    rows = np.genfromtxt(out, delimiter=",", names=True)
    signal = np.array(list(zip(t, omega)), dtype=[("time", float), ("omega_el", float)])
    cs = simulate_fmu(str(infos3["GimbalController"].path), stop_time=stop, output_interval=0.005, input=signal,
                      start_values={"omega_el_ref": 0.2}, output=["u_el"])
    samples = round(stop / 0.005)
    for k in range(samples):
        at = np.nonzero(np.abs(rows["time"] - k * 0.005) < 1e-9)[0]
        assert len(at), f"fmi-sim recorded nothing at t_{k}"
        assert abs(rows["u_el"][at[-1]] - cs["u_el"][k + 1]) <= 1e-12, f"sample {k}"
    assert np.ptp(cs["u_el"]) > 0.1, "the voltages moved"
