"""GimbalSystem.ssp: plant + controller wired by name, run by three SSP/OSP importers.

The archive (written by build-fmu) holds SystemStructure.ssd (SSP 1.0, with OMSimulator's
fixed-step master annotation on the root system), the two FMUs and their default parameter sets
under resources/, and OspSystemStructure.xml for libcosim. Only the six plant <-> controller
signals are connected; the carrier inputs (a_B_*, w_B_*) and the references are open and not
listed as connectors, so every master keeps the FMUs' start values: the carrier at rest with
gravity. The same archive loads unmodified in fmpy, libcosim (through the OSP file) and Ecos,
and masters drive the open inputs by component and name (plant.a_B_z, controller.a_B_z).

All three masters are Jacobi masters (every FMU steps from the values exchanged at the end of
the previous step), unlike the closed-loop FMU and the Gauss-Seidel test in
test_cosimulation.py. Jacobi adds a one-step delay from the controller's voltage to the plant,
so each importer is compared at 1e-9 with a Jacobi master written here from the same FMU calls,
configured as that importer's algorithm does it:
- fmpy.ssp.simulate_ssp (read from fmpy/ssp/simulation.py): the connectors start at 0 and no
  input is set during initialization; per step every component sets its listed inputs from the
  connectors, steps, and only then are the connections applied, so the first step runs with
  u and the fed-back signals at 0. Its parameter_set sets start values (parameters and the open
  inputs) before initialization: the way to give fmpy a constant carrier state or reference.
- libcosim (OspSystemStructure.xml, fixed-step algorithm): connections are exchanged during
  initialization, inputs we override reach the FMUs before the step, outputs after it.
- Ecos: as libcosim.
The Jacobi result equals the closed-loop FMU with computation_delay = true (the contract's
one-sample delay of the voltage), and differs from the default closed loop by that delay's effect.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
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
OPEN_PLANT = ["a_B_x", "a_B_y", "a_B_z", "w_B_x", "w_B_y", "w_B_z"]
OPEN_CONTROLLER = ["a_B_x", "a_B_y", "a_B_z", "omega_az_ref", "omega_el_ref"]
NS = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
      "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
      "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"}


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
    # The aircraft's motion, open too, at its start values (carrier_frame 0 does not read it).
    inputs.update({f"{a}{x}": np.zeros(n) for a in ["ac_f_", "ac_w_", "ac_dw_", "mount_f_"] for x in "xyz"})
    inputs["ac_f_z"] = np.full(n, -9.81)
    # The drives' bus, open in both FMUs, at its nominal voltage.
    inputs["u_bus"] = np.full(n, 28.0)
    return inputs


# --------------------------------------------------------------------------- reference masters

def jacobi(plant, controller, new_sim, fmpy_style: bool, drive: bool = True):
    """Our Jacobi master; returns plant outputs COMPARED after each step, shape (N, len).

    drive: the open inputs follow _system_inputs at every step (as libcosim and Ecos are driven
    here); otherwise they keep their start values, with omega_el_ref = 0.2 set before
    initialization (as fmpy's parameter_set does)."""
    t = np.arange(N) * H
    sys_in = _system_inputs(t)
    p, c = new_sim(plant), new_sim(controller)
    plant_open = [n for n in plant.inputs if n not in U]
    ctrl_open = [n for n in controller.inputs if n not in FEEDBACK]
    if fmpy_style:
        p.init(params=PLANT_PARAMS)
        c.init(params=CONTROLLER_PARAMS if drive else dict(CONTROLLER_PARAMS, omega_el_ref=OMEGA_EL_REF))
        conn = {f"plant.{n}": 0.0 for n in U}
        conn.update({f"controller.{n}": 0.0 for n in FEEDBACK})
    else:
        p.init(params=PLANT_PARAMS, inputs={n: sys_in[n][0] for n in plant_open} if drive else None)
        y0 = dict(zip(FEEDBACK, p.get(*FEEDBACK)))
        c.init(params=CONTROLLER_PARAMS, inputs=dict(y0, **{n: sys_in[n][0] for n in ctrl_open}))
        u0 = dict(zip(U, c.get(*U)))
        p.set(u0)
    out = np.empty((N, len(COMPARED)))
    for k in range(N):
        if drive:
            p.set({n: sys_in[n][k] for n in plant_open})
            c.set({n: sys_in[n][k] for n in ctrl_open})
        if fmpy_style:
            p.set({n: conn[f"plant.{n}"] for n in U})
            c.set({n: conn[f"controller.{n}"] for n in FEEDBACK})
        p.step(k * H, H)
        c.step(k * H, H)
        y = dict(zip(FEEDBACK, p.get(*FEEDBACK)))
        u = dict(zip(U, c.get(*U)))
        if fmpy_style:  # connections after the step
            conn.update({f"plant.{n}": v for n, v in u.items()})
            conn.update({f"controller.{n}": v for n, v in y.items()})
        else:
            p.set(u)
            c.set(y)
        out[k] = p.get(*COMPARED)
    return out


def assert_gravity_acts(master: str, plant, theta, t_bal_el):
    """The carrier at rest: a_B = [0, 0, g], so eq 6 gives
    T_bal_el = m_E (r_Ez a_Ex - r_Ex a_Ez) = -m_E g (r_Ez sin(theta) + r_Ex cos(theta))."""
    v = {n: float(plant.var(n).start) for n in ("m_E", "r_E_x", "r_E_z", "g")}
    want = -v["m_E"] * v["g"] * (v["r_E_z"] * np.sin(theta) + v["r_E_x"] * np.cos(theta))
    assert np.max(np.abs(want)) > 0.02, "the default unbalance should make a gravity torque"
    worst = float(np.max(np.abs(t_bal_el - want)))
    report(f"SSP default run in {master}: T_bal_el is gravity's (eq 6 with a_B = [0, 0, g]) to {worst:.1e} N.m "
           f"over theta in [{np.min(theta):.3f}, {np.max(theta):.3f}] rad")
    assert worst <= 1e-12 * v["m_E"] * v["g"], f"{master}: the default SSP run has no gravity"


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
    assert len(conns) == len(U) + len(FEEDBACK), conns
    assert not ssd.system.connectors, "system connectors: fmpy would drive the carrier inputs with 0"
    listed = {(c.name, k.name) for c in ssd.system.elements for k in c.connectors}
    for name in OPEN_PLANT:
        assert ("plant", name) not in listed, name
    for name in OPEN_CONTROLLER:
        assert ("controller", name) not in listed, name
    assert ("plant", "T_bal_el") in listed and ("controller", "T_sample") in listed
    root = ET.fromstring(zipfile.ZipFile(ssp).read("SystemStructure.ssd"))
    master = root.find("ssd:System/ssd:Annotations/ssc:Annotation[@type='org.openmodelica']/oms:Annotations/"
                       "oms:SimulationInformation/oms:FixedStepMaster", NS)
    assert master is not None and float(master.get("stepSize")) == H, "OMSimulator's annotation is missing"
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

def test_fmpy_ssp_default_run_has_gravity_and_is_a_jacobi_master(ssp, plant, controller, new_sim):
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, ParameterSet
    ps = ParameterSet(name="scenario")
    ps.parameters = ([Parameter(name=f"plant.{k}", type="Real", value=v) for k, v in PLANT_PARAMS.items()]
                     + [Parameter(name=f"controller.{k}", type="Real", value=v)
                        for k, v in dict(CONTROLLER_PARAMS, omega_el_ref=OMEGA_EL_REF).items()])
    res = simulate_ssp(str(ssp), stop_time=STOP, step_size=H, parameter_set=ps)
    got = np.column_stack([res[f"plant.{n}"] for n in COMPARED])[:N]
    # fmpy's time axis is t += h; its row k holds the connector values after the step from t_k.
    ref = jacobi(plant, controller, new_sim, fmpy_style=True, drive=False)
    worst = float(np.max(np.abs(got - ref)))
    report(f"SSP fmpy.ssp.simulate_ssp vs our fmpy-style Jacobi master: max |diff| = {worst:.1e} (10 s, h = 5 ms)")
    assert worst <= TOL
    assert_gravity_acts("fmpy", plant, res["plant.theta"][:N], res["plant.T_bal_el"][:N])
    omega_el = res["plant.omega_el"][round(1 / H):N]
    assert np.max(np.abs(omega_el - OMEGA_EL_REF)) < 0.01, "the reference set by parameter_set was not followed"


def test_libcosim_default_run_has_gravity(extracted, plant):
    CosimExecution, _, _, CosimObserver = _libcosim()
    ex = CosimExecution.from_osp_config_file(str(extracted / "OspSystemStructure.xml"))
    i = ex.slave_index_from_instance_name("plant")
    vr = libcosim_variables(ex, i)
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    rows = []
    for _ in range(200):
        assert ex.step(1)
        rows.append(observer.last_real_values(i, [vr["theta"], vr["T_bal_el"]]))
    theta, t_bal = np.array(rows).T
    assert_gravity_acts("libcosim", plant, theta, t_bal)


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


def test_ecos_ssp(ssp, plant, controller, new_sim):
    ecospy = ecos_or_skip()
    sim = ecospy.EcosSimulation(ssp_path=str(ssp), step_size=H)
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


def test_ecos_loads_the_default_parameter_set_and_has_gravity(ssp, plant, controller):
    ecospy = ecos_or_skip()
    sim = ecospy.EcosSimulation(ssp_path=str(ssp), step_size=H)
    try:
        sim.set_real("controller::el_K_p", 1.0)  # overwritten by the parameter set
        sim.init(parameter_set="default")
        for name, info in [("plant", plant), ("controller", controller)]:
            for n, v in info.vars.items():
                if v.causality == "parameter" and v.type == "Real":
                    assert sim.get_real(f"{name}::{n}") == float(v.start), f"{name}::{n}"
        rows = []
        for _ in range(200):
            sim.step(1)
            rows.append([sim.get_real("plant::theta"), sim.get_real("plant::T_bal_el")])
        theta, t_bal = np.array(rows).T
        assert_gravity_acts("Ecos", plant, theta, t_bal)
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

    def rms(y):
        return float(np.sqrt(np.mean((y - OMEGA_EL_REF) ** 2)))

    report(f"SSP Jacobi system vs closed-loop FMU with computation_delay=true: max |diff| = {same:.1e}; "
           f"vs the default closed loop: max |omega_el diff| = {diff:.2e} rad/s "
           f"(rms rate error {rms(jac[:, j]):.3e} vs {rms(plain[:, j]):.3e} rad/s)")
    assert same <= TOL, "the Jacobi system is not the closed loop with a one-step voltage delay"
    assert diff > 1e3 * TOL, "the delay should be visible"
