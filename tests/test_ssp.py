"""GimbalSystem.ssp: plant + controller wired by name, run by three SSP/OSP importers.

The archive (written by build-fmu) holds SystemStructure.ssd (SSP 1.0, system input connectors
a_B_*, w_B_*, omega_*_ref), the two FMUs and their default parameter sets under resources/, and
OspSystemStructure.xml for libcosim.

All three masters are Jacobi masters (every FMU steps from the values exchanged at the end of
the previous step), unlike the closed-loop FMU and the Gauss-Seidel test in
test_cosimulation.py. Jacobi adds a one-step delay from the controller's voltage to the plant,
so each importer is compared at 1e-9 with a Jacobi master written here from the same FMU calls,
configured as that importer's algorithm does it:
- fmpy.ssp.simulate_ssp (read from fmpy/ssp/simulation.py): all connectors start at 0 and no
  input is set during initialization; per step every component sets its inputs from the
  connectors, steps, and only then are the connections applied - so the system inputs too reach
  the FMUs one step late, and the first step runs with every input at 0 (a_B_z = 0 included).
- libcosim (OspSystemStructure.xml, fixed-step algorithm): connections are exchanged during
  initialization, inputs we override reach the FMUs before the step, outputs after it.
- Ecos: as libcosim. Ecos 0.7.2 and libcosim reject an SSD connection whose start is the system
  (Ecos: "No element named: ", libcosim: "No such node (<xmlattr>.startElement)"), so Ecos reads
  the archive's SSD with the system-level connections removed and gets the system inputs set on
  the components, exactly what OspSystemStructure.xml says for libcosim.
The Jacobi result equals the closed-loop FMU with computation_delay = true (the contract's
one-sample delay of the voltage), and differs from the default closed loop by that delay.
"""

from __future__ import annotations

import re
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

from fmu_helpers import FMU_DIR, PAPER_PARAMS, paper_a_B_z, report
from test_importers import ecos_or_skip, libcosim_variables, _libcosim

SSP = FMU_DIR / "GimbalSystem.ssp"
H = 0.005
STOP = 10.0
N = round(STOP / H)
TOL = 1e-9

U = ["u_az", "u_el"]
FEEDBACK = ["omega_az", "omega_el", "psi", "theta"]
PLANT_PARAMS = {"omega_el_0": PAPER_PARAMS["omega_el_0"]}
CONTROLLER_PARAMS = {"el_K_p": PAPER_PARAMS["el_K_p"], "el_K_i": PAPER_PARAMS["el_K_i"]}
OMEGA_EL_REF = 0.2
COMPARED = ["omega_el", "theta", "i_el", "omega_az", "psi"]


@pytest.fixture(scope="module")
def ssp() -> Path:
    if not SSP.is_file():
        pytest.fail(f"{SSP} does not exist: build-fmu writes it (cargo run --release -p build-fmu)", pytrace=False)
    return SSP


@pytest.fixture(scope="module")
def extracted(ssp, tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("ssp")
    with zipfile.ZipFile(ssp) as z:
        z.extractall(d)
    return d


def _system_inputs(t):
    """System inputs at the communication points t (arrays)."""
    n = len(t)
    inputs = {k: np.zeros(n) for k in ["a_B_x", "a_B_y", "w_B_x", "w_B_y", "w_B_z", "omega_az_ref"]}
    inputs["a_B_z"] = paper_a_B_z(t)
    inputs["omega_el_ref"] = np.full(n, OMEGA_EL_REF)
    return inputs


# --------------------------------------------------------------------------- reference masters

def jacobi(plant, controller, new_sim, fmpy_style: bool):
    """Our Jacobi master; returns plant outputs COMPARED after each step, shape (N, len)."""
    t = np.arange(N) * H
    sys_in = _system_inputs(t)
    p, c = new_sim(plant), new_sim(controller)
    plant_in = [n for n in plant.inputs if n not in U]
    ctrl_sys_in = [n for n in controller.inputs if n not in FEEDBACK]
    if fmpy_style:
        p.init(params=PLANT_PARAMS)
        c.init(params=CONTROLLER_PARAMS)
        conn = {f"plant.{n}": 0.0 for n in plant.inputs}
        conn.update({f"controller.{n}": 0.0 for n in controller.inputs})
    else:
        p.init(params=PLANT_PARAMS, inputs={n: sys_in[n][0] for n in plant_in})
        y0 = dict(zip(FEEDBACK, p.get(*FEEDBACK)))
        c.init(params=CONTROLLER_PARAMS, inputs=dict(y0, **{n: sys_in[n][0] for n in ctrl_sys_in}))
        u0 = dict(zip(U, c.get(*U)))
        p.set(u0)
    out = np.empty((N, len(COMPARED)))
    for k in range(N):
        if fmpy_style:
            p.set({n: conn[f"plant.{n}"] for n in plant.inputs})
            c.set({n: conn[f"controller.{n}"] for n in controller.inputs})
        else:
            p.set({n: sys_in[n][k] for n in plant_in})
            c.set({n: sys_in[n][k] for n in ctrl_sys_in})
        p.step(k * H, H)
        c.step(k * H, H)
        y = dict(zip(FEEDBACK, p.get(*FEEDBACK)))
        u = dict(zip(U, c.get(*U)))
        if fmpy_style:  # connections after the step: system inputs given at t_k too
            conn.update({f"plant.{n}": sys_in[n][k] for n in plant_in})
            conn.update({f"controller.{n}": sys_in[n][k] for n in ctrl_sys_in})
            conn.update({f"plant.{n}": v for n, v in u.items()})
            conn.update({f"controller.{n}": v for n, v in y.items()})
        else:
            p.set(u)
            c.set(y)
        out[k] = p.get(*COMPARED)
    return out


def closed_loop_run(closed_loop, new_sim, computation_delay=False):
    t = np.arange(N) * H
    sys_in = _system_inputs(t)
    s = new_sim(closed_loop)
    s.init(params=dict(PAPER_PARAMS, computation_delay=computation_delay), inputs={k: v[0] for k, v in sys_in.items()}, stop=STOP)
    return s.run(0.0, H, N, sys_in, COMPARED)[1:]


# --------------------------------------------------------------------------- archive

def test_archive_layout_and_wiring(ssp, extracted):
    with zipfile.ZipFile(ssp) as z:
        names = set(z.namelist())
    assert {"SystemStructure.ssd", "OspSystemStructure.xml", "resources/GimbalPlant.fmu",
            "resources/GimbalController.fmu", "resources/plant.ssv", "resources/controller.ssv"} <= names, names
    for fmu in ["GimbalPlant", "GimbalController"]:
        assert (extracted / "resources" / f"{fmu}.fmu").read_bytes() == (FMU_DIR / f"{fmu}.fmu").read_bytes(), \
            f"the SSP's {fmu}.fmu is not the one build-fmu wrote beside it"
    from fmpy.ssp.ssd import read_ssd, read_ssv  # validates against the SSP 1.0 schema
    ssd = read_ssd(str(ssp))
    comps = {c.name for c in ssd.system.elements}
    assert comps == {"plant", "controller"}
    conns = {(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in ssd.system.connections}
    for u in U:
        assert ("controller", u, "plant", u) in conns
    for y in FEEDBACK:
        assert ("plant", y, "controller", y) in conns
    for a in ["a_B_x", "a_B_y", "a_B_z"]:
        assert (None, a, "plant", a) in conns and (None, a, "controller", a) in conns
    sys_conn = {c.name for c in ssd.system.connectors}
    assert sys_conn == {"a_B_x", "a_B_y", "a_B_z", "w_B_x", "w_B_y", "w_B_z", "omega_az_ref", "omega_el_ref"}
    ps = read_ssv(str(extracted / "resources" / "controller.ssv"))
    values = {p.name: p.value for p in ps.parameters}
    assert float(values["T_sample"]) == 0.005 and "el_K_p" in values


def test_default_parameter_sets_are_the_start_values(extracted, plant, controller):
    from fmpy.ssp.ssd import read_ssv
    for name, info in [("plant", plant), ("controller", controller)]:
        ps = read_ssv(str(extracted / "resources" / f"{name}.ssv"))
        got = {p.name: p.value for p in ps.parameters}
        want = {n: v.start for n, v in info.vars.items() if v.causality == "parameter"}
        assert set(got) == set(want), f"{name}.ssv: {set(got) ^ set(want)}"
        for n, v in want.items():
            if info.vars[n].type == "Real":
                assert float(got[n]) == float(v), f"{name}.{n}: {got[n]} vs start {v}"
            else:
                assert str(got[n]).lower() == str(v).lower(), f"{name}.{n}: {got[n]} vs start {v}"


# --------------------------------------------------------------------------- importers

def test_fmpy_ssp_is_a_jacobi_master(ssp, plant, controller, new_sim):
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, ParameterSet
    ps = ParameterSet(name="scenario")
    ps.parameters = ([Parameter(name=f"plant.{k}", type="Real", value=v) for k, v in PLANT_PARAMS.items()]
                     + [Parameter(name=f"controller.{k}", type="Real", value=v) for k, v in CONTROLLER_PARAMS.items()])
    res = simulate_ssp(str(ssp), stop_time=STOP, step_size=H, parameter_set=ps,
                       input={"a_B_z": lambda t: float(paper_a_B_z(t)), "omega_el_ref": lambda t: OMEGA_EL_REF})
    got = np.column_stack([res[f"plant.{n}"] for n in COMPARED])[:N]
    # fmpy's time axis is t += h; its row k holds the connector values after the step from t_k.
    ref = jacobi(plant, controller, new_sim, fmpy_style=True)
    worst = float(np.max(np.abs(got - ref)))
    report(f"SSP fmpy.ssp.simulate_ssp vs our fmpy-style Jacobi master: max |diff| = {worst:.1e} (10 s, h = 5 ms)")
    assert worst <= TOL


def test_libcosim_osp_configuration(extracted, plant, controller, new_sim):
    CosimExecution, _, CosimManipulator, CosimObserver = _libcosim()
    ex = CosimExecution.from_osp_config_file(str(extracted / "OspSystemStructure.xml"))
    assert ex.num_slaves() == 2
    idx = {name: ex.slave_index_from_instance_name(name) for name in ["plant", "controller"]}
    vr = {name: libcosim_variables(ex, i) for name, i in idx.items()}
    for k, v in PLANT_PARAMS.items():
        ex.real_initial_value(idx["plant"], vr["plant"][k], v)
    for k, v in CONTROLLER_PARAMS.items():
        ex.real_initial_value(idx["controller"], vr["controller"][k], v)
    ex.real_initial_value(idx["controller"], vr["controller"]["omega_el_ref"], OMEGA_EL_REF)
    manipulator = CosimManipulator.create_override()
    ex.add_manipulator(manipulator)
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    a_z = paper_a_B_z(np.arange(N) * H)
    out_vrs = [vr["plant"][n] for n in COMPARED]
    got = np.empty((N, len(COMPARED)))
    for k in range(N):
        for name in idx:
            manipulator.slave_real_values(idx[name], [vr[name]["a_B_z"]], [float(a_z[k])])
        assert ex.step(1)
        got[k] = observer.last_real_values(idx["plant"], out_vrs)
    ref = jacobi(plant, controller, new_sim, fmpy_style=False)
    worst = float(np.max(np.abs(got - ref)))
    report(f"SSP libcosim (OspSystemStructure.xml) vs our Jacobi master: max |diff| = {worst:.1e}")
    assert worst <= TOL


def _ecos_ssp_dir(extracted: Path, tmp: Path) -> Path:
    d = tmp / "ecos"
    shutil.copytree(extracted, d)
    ssd = (d / "SystemStructure.ssd").read_text()
    stripped = re.sub(r'\s*<ssd:Connection startConnector="[^"]*" endElement="[^"]*" endConnector="[^"]*"/>', "", ssd)
    assert stripped.count("<ssd:Connection ") == 6, "expected the 6 plant<->controller connections to remain"
    (d / "SystemStructure.ssd").write_text(stripped)
    return d


def test_ecos_ssp(extracted, tmp_path, plant, controller, new_sim):
    ecospy = ecos_or_skip()
    sim = ecospy.EcosSimulation(ssp_path=str(_ecos_ssp_dir(extracted, tmp_path)), step_size=H)
    try:
        for k, v in PLANT_PARAMS.items():
            sim.set_real(f"plant::{k}", v)
        for k, v in CONTROLLER_PARAMS.items():
            sim.set_real(f"controller::{k}", v)
        sim.set_real("controller::omega_el_ref", OMEGA_EL_REF)
        sim.init()  # a named parameter set would be applied over the values set above
        a_z = paper_a_B_z(np.arange(N) * H)
        got = np.empty((N, len(COMPARED)))
        for k in range(N):
            sim.set_real("plant::a_B_z", float(a_z[k]))
            sim.set_real("controller::a_B_z", float(a_z[k]))
            sim.step(1)
            got[k] = [sim.get_real(f"plant::{n}") for n in COMPARED]
        sim.terminate()
    finally:
        sim.free()
    ref = jacobi(plant, controller, new_sim, fmpy_style=False)
    worst = float(np.max(np.abs(got - ref)))
    report(f"SSP Ecos vs our Jacobi master: max |diff| = {worst:.1e}")
    assert worst <= TOL


def test_ecos_loads_the_default_parameter_set(extracted, tmp_path, plant, controller):
    ecospy = ecos_or_skip()
    sim = ecospy.EcosSimulation(ssp_path=str(_ecos_ssp_dir(extracted, tmp_path)), step_size=H)
    try:
        sim.set_real("controller::el_K_p", 1.0)  # overwritten by the parameter set
        sim.init(parameter_set="default")
        for name, info in [("plant", plant), ("controller", controller)]:
            for n, v in info.vars.items():
                if v.causality == "parameter" and v.type == "Real":
                    assert sim.get_real(f"{name}::{n}") == float(v.start), f"{name}::{n}"
    finally:
        sim.free()


def test_jacobi_system_is_the_closed_loop_with_computation_delay(plant, controller, closed_loop, new_sim):
    """Why the SSP systems differ from the closed-loop FMU: under Jacobi stepping the plant gets
    the controller's voltage one step late, which is exactly the contract's computation_delay
    (u_k applied from t_k+1). The Jacobi system reproduces the closed loop with
    computation_delay = true, and differs from the default closed loop by that delay's effect."""
    jac = jacobi(plant, controller, new_sim, fmpy_style=False)
    delayed = closed_loop_run(closed_loop, new_sim, computation_delay=True)
    same = float(np.max(np.abs(jac - delayed)))
    plain = closed_loop_run(closed_loop, new_sim)
    j = COMPARED.index("omega_el")
    diff = float(np.max(np.abs(jac[:, j] - plain[:, j])))
    rms = lambda y: float(np.sqrt(np.mean((y - OMEGA_EL_REF) ** 2)))
    report(f"SSP Jacobi system vs closed-loop FMU with computation_delay=true: max |diff| = {same:.1e}; "
           f"vs the default closed loop: max |omega_el diff| = {diff:.2e} rad/s "
           f"(rms rate error {rms(jac[:, j]):.3e} vs {rms(plain[:, j]):.3e} rad/s)")
    assert same <= TOL, "the Jacobi system is not the closed loop with a one-step voltage delay"
    assert diff > 1e3 * TOL, "the delay should be visible"
