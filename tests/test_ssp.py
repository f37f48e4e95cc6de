"""GimbalSystem.ssp: plant + controller wired by name, run by three SSP/OSP importers.

The archive (written by build-fmu) holds SystemStructure.ssd (SSP 1.0, with OMSimulator's
fixed-step master annotation on the root system and its annotation of the default experiment),
the two FMUs and their default parameter sets under resources/, and OspSystemStructure.xml for
libcosim. Only the six plant <-> controller signals are connected; the carrier inputs (a_B_*,
w_B_*), the aircraft's (ac_*, mount_f_*) and the references are open and not listed as
connectors, so every master keeps the FMUs' start values: the carrier at rest with gravity. The
same archive loads unmodified in fmpy, libcosim (through the OSP file) and Ecos, and masters
drive the open inputs by component and name (plant.a_B_z, controller.a_B_z), in either carrier
frame (carrier_frame = 1: plant.ac_f_z etc.).

Its variant GimbalSystemAircraft.ssd is the aircraft-level system: the aircraft's motion and the
mount's vibration are the system's input connectors, wired to both components, the line of sight
its outputs, and resources/aircraft.ssv sets carrier_frame = 1. fmpy reads only
SystemStructure.ssd, so it is given the variant under that name; Ecos resolves no connection at
the system boundary (it refuses the variant), so it runs the default system.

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
FEEDBACK = ["omega_az", "omega_el", "psi", "theta", "omega_los_xel"]
PLANT_PARAMS = {"omega_el_0": PAPER_PARAMS["omega_el_0"]}
CONTROLLER_PARAMS = {"el_K_p": PAPER_PARAMS["el_K_p"], "el_K_i": PAPER_PARAMS["el_K_i"]}
OMEGA_EL_REF = 0.2
COMPARED = ["omega_el", "theta", "i_el", "omega_az", "psi"]
OPEN_PLANT = ["a_B_x", "a_B_y", "a_B_z", "w_B_x", "w_B_y", "w_B_z"]
OPEN_CONTROLLER = ["a_B_x", "a_B_y", "a_B_z", "omega_az_ref", "omega_el_ref"]
AIRCRAFT_SSD = "GimbalSystemAircraft.ssd"
AIRCRAFT_IN = [f"{a}{x}" for a in ["ac_f_", "ac_w_", "ac_dw_", "mount_f_"] for x in "xyz"]
LOS = ["los_az", "los_el", "omega_los_el", "omega_los_xel"]
# The pointing's system connectors: the navigation's attitude (read by both components), the
# rest of the navigation, the target and the command (the controller's), the line of sight in N
# (the plant's) and the pointing error (the controller's).
NAV_ATTITUDE = ["nav_roll", "nav_pitch", "nav_yaw"]
POINTING_IN = ([f"{a}{x}" for a in ["nav_pos_", "nav_vel_", "target_", "target_vel_"] for x in "ned"]
               + ["pointing_mode", "psi_cmd", "theta_cmd"])
LOS_N = ["los_bearing", "los_elevation"]
POINT_OUT = ["point_error", "point_error_el", "point_error_xel", "target_range"]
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
    # The pointing's inputs at their start values (pointing_mode 0: the rate references).
    inputs.update({k: np.zeros(n) for k in NAV_ATTITUDE + POINTING_IN if k != "pointing_mode"})
    inputs["pointing_mode"] = np.zeros(n, dtype=int)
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
    # The Real inputs (Sim.run sets them by fmi2SetReal); pointing_mode keeps its start value.
    sys_in = {k: v for k, v in _system_inputs(t).items() if k != "pointing_mode"}
    s = new_sim(closed_loop)
    s.init(params=dict(PAPER_PARAMS, computation_delay=computation_delay), inputs={k: v[0] for k, v in sys_in.items()}, stop=STOP)
    return s.run(0.0, H, N, sys_in, COMPARED)[1:]


# --------------------------------------------------------------------------- archive

def test_archive_layout_and_wiring(ssp, extracted):
    with zipfile.ZipFile(ssp) as z:
        names = set(z.namelist())
    assert {"SystemStructure.ssd", AIRCRAFT_SSD, "OspSystemStructure.xml", "resources/GimbalPlant.fmu",
            "resources/GimbalController.fmu", "resources/plant.ssv", "resources/controller.ssv",
            "resources/aircraft.ssv"} <= names, names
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


def aircraft_ssp(ssp, tmp_path) -> Path:
    """A copy of the archive whose SystemStructure.ssd is the aircraft variant (fmpy reads only that)."""
    out = tmp_path / "GimbalSystemAircraft.ssp"
    with zipfile.ZipFile(ssp) as src, zipfile.ZipFile(out, "w") as dst:
        for name in src.namelist():
            if name != "SystemStructure.ssd":
                dst.writestr("SystemStructure.ssd" if name == AIRCRAFT_SSD else name, src.read(name))
    return out


@pytest.mark.parametrize("ssd", ["SystemStructure.ssd", AIRCRAFT_SSD])
def test_default_experiment_has_omsimulator_annotation(ssp, ssd):
    """OMSimulator (src/OMSimulatorLib/Model.cpp, importFromSnapshot) reads the experiment's
    ssd:Annotations/ssc:Annotation[type=org.openmodelica]/oms:Annotations/oms:SimulationInformation
    and reports deprecated content when a level is missing; its own export writes resultFile,
    loggingInterval and bufferSize there (and a signal filter, which this archive has none of)."""
    root = ET.fromstring(zipfile.ZipFile(ssp).read(ssd))
    experiment = root.find("ssd:DefaultExperiment", NS)
    assert experiment is not None and float(experiment.get("stopTime")) == STOP
    annotations = experiment.findall("ssd:Annotations/ssc:Annotation", NS)
    assert [a.get("type") for a in annotations] == ["org.openmodelica"], ssd
    info = annotations[0].findall("oms:Annotations/oms:SimulationInformation", NS)
    assert len(info) == 1 and len(list(annotations[0])) == 1, ssd
    info = info[0]
    assert info.get("resultFile") == f"{root.get('name')}_res.mat"
    assert float(info.get("loggingInterval")) == 0.0 and int(info.get("bufferSize")) == 10
    assert info.get("signalFilter") is None, "the archive carries no signal filter file to name"


def test_aircraft_variant_exposes_the_aircraft_boundary(ssp, tmp_path):
    from fmpy.ssp.ssd import read_ssd, read_ssv  # validates against the SSP 1.0 schema
    ssd = read_ssd(str(aircraft_ssp(ssp, tmp_path)))
    system = {(c.name, c.kind) for c in ssd.system.connectors}
    both = AIRCRAFT_IN + NAV_ATTITUDE
    assert system == ({(n, "input") for n in both + POINTING_IN}
                      | {(n, "output") for n in LOS + LOS_N + POINT_OUT}), system
    conns = {(c.startElement, c.startConnector, c.endElement, c.endConnector) for c in ssd.system.connections}
    for n in both:
        assert {(None, n, "plant", n), (None, n, "controller", n)} <= conns, n
    for n in POINTING_IN:
        assert (None, n, "controller", n) in conns and (None, n, "plant", n) not in conns, n
    for n in LOS + LOS_N:
        assert ("plant", n, None, n) in conns, n
    for n in POINT_OUT:
        assert ("controller", n, None, n) in conns, n
    assert len(conns) == (len(U) + len(FEEDBACK) + 2 * len(both) + len(POINTING_IN) + len(LOS + LOS_N)
                          + len(POINT_OUT)), conns
    for c in ssd.system.elements:
        bindings = [b.source for b in c.parameterBindings]
        assert bindings == [f"resources/{c.name}.ssv", "resources/aircraft.ssv"], bindings
    with zipfile.ZipFile(ssp) as z:
        z.extract("resources/aircraft.ssv", tmp_path)
    values = {p.name: (p.type, p.value) for p in read_ssv(str(tmp_path / "resources" / "aircraft.ssv")).parameters}
    assert values == {"carrier_frame": ("Integer", "1")} or values == {"carrier_frame": ("Integer", 1)}, values


def test_fmpy_runs_the_aircraft_variant_level_hover_has_gravity(ssp, plant, tmp_path):
    """The aircraft system driven through its own connectors: a level hover, ac_f = (0, 0, -g)
    at the reference point, with the mount at the reference point and aligned, gives the base
    a_B = -(C f) = (0, 0, g), so T_bal_el is gravity's (eq 6). fmpy applies no parameter
    bindings, so carrier_frame = 1 comes in its parameter_set; its system connectors start at 0
    and reach the components after the first step, so the first step sees no gravity."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, ParameterSet
    g = float(plant.var("g").start)
    ps = ParameterSet(name="scenario")
    ps.parameters = [Parameter(name=f"{c}.carrier_frame", type="Integer", value=1) for c in ("plant", "controller")]
    ps.parameters += [Parameter(name="plant.omega_el_0", type="Real", value=OMEGA_EL_REF),
                      Parameter(name="controller.omega_el_ref", type="Real", value=OMEGA_EL_REF)]
    res = simulate_ssp(str(aircraft_ssp(ssp, tmp_path)), stop_time=1.0, step_size=H, parameter_set=ps,
                       input={"ac_f_z": lambda t: -g})
    n = round(1.0 / H)
    assert np.all(res["ac_f_z"][:n] == -g)
    assert_gravity_acts("fmpy (aircraft variant)", plant, res["plant.theta"][1:n], res["plant.T_bal_el"][1:n])
    # The system's outputs are the plant's line of sight; level, not turning: omega_los_el is the
    # elevation's inertial rate and los_el its angle (eq 2's theta, positive up).
    for name in LOS:
        assert np.array_equal(res[name][:n], res[f"plant.{name}"][:n]), name
    assert np.max(np.abs(res["omega_los_el"][:n] - res["plant.omega_el"][:n])) <= 1e-12
    assert np.max(np.abs(res["los_el"][:n] - res["plant.theta"][:n])) <= 1e-12
    assert np.max(np.abs(res["los_el"][n // 2:n] - OMEGA_EL_REF * H * np.arange(n // 2, n))) < 0.01


AIRCRAFT_MOUNT = {"mount_x": 2.5, "mount_y": -0.3, "mount_z": 0.8, "mount_roll": np.pi, "mount_pitch": 0.1,
                  "mount_yaw": -0.2}


def aircraft_signals(t) -> dict:
    """Every aircraft input moving, each differently (ac_dw the derivative of ac_w)."""
    w = {"x": (0.05, 0.7), "y": (0.04, 1.1), "z": (0.06, 0.4)}
    sig = {"ac_f_x": 0.5 * np.sin(2 * np.pi * 0.8 * t), "ac_f_y": 0.3 * np.cos(2 * np.pi * 1.3 * t),
           "ac_f_z": -9.81 + 1.0 * np.sin(2 * np.pi * 3 * t)}
    for x, (a, f) in w.items():
        sig[f"ac_w_{x}"] = a * np.sin(2 * np.pi * f * t)
        sig[f"ac_dw_{x}"] = a * 2 * np.pi * f * np.cos(2 * np.pi * f * t)
    for i, x in enumerate("xyz"):
        sig[f"mount_f_{x}"] = (1.0 + i) * np.sin(2 * np.pi * 21.2 * t + i)
    return sig


def test_fmpy_aircraft_variant_is_a_jacobi_master_through_the_system_connectors(ssp, plant, controller, new_sim,
                                                                                 tmp_path):
    """Every aircraft input driven through its system connector reaches both components (the
    plant's base motion and the controller's accelerometer), and the line of sight comes out: the
    variant in fmpy equals our fmpy-style Jacobi master with the same signals set on the
    components, the system inputs one step late as fmpy applies connections after the step."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, ParameterSet
    n = round(2.0 / H)
    t = np.arange(n) * H
    sig = aircraft_signals(t)
    params = dict(AIRCRAFT_MOUNT, carrier_frame=1)
    ctrl_params = dict(CONTROLLER_PARAMS, **params, ff_mode=1)
    ps = ParameterSet(name="scenario")
    ps.parameters = [Parameter(name=f"plant.{k}", type="Integer" if k == "carrier_frame" else "Real", value=v)
                     for k, v in params.items()]
    ps.parameters += [Parameter(name=f"controller.{k}", type="Integer" if k in ("carrier_frame", "ff_mode") else "Real",
                                value=v) for k, v in ctrl_params.items()]
    def sampled(values):
        return lambda time: float(values[round(time / H)])

    inputs = {k: sampled(v) for k, v in sig.items()}
    res = simulate_ssp(str(aircraft_ssp(ssp, tmp_path)), stop_time=n * H - H / 2, step_size=H, parameter_set=ps,
                       input=inputs)
    outputs = COMPARED + LOS
    got = np.column_stack([res[f"plant.{k}"] for k in COMPARED] + [res[k] for k in LOS])[:n]

    p, c = new_sim(plant), new_sim(controller)
    p.init(params=params)
    c.init(params=ctrl_params)
    conn = {f"plant.{k}": 0.0 for k in U + AIRCRAFT_IN}
    conn.update({f"controller.{k}": 0.0 for k in FEEDBACK + AIRCRAFT_IN})
    ref = np.empty((n, len(outputs)))
    for k in range(n):
        p.set({m: conn[f"plant.{m}"] for m in U + AIRCRAFT_IN})
        c.set({m: conn[f"controller.{m}"] for m in FEEDBACK + AIRCRAFT_IN})
        p.step(k * H, H)
        c.step(k * H, H)
        conn.update({f"plant.{m}": v for m, v in zip(U, c.get(*U))})
        conn.update({f"controller.{m}": v for m, v in zip(FEEDBACK, p.get(*FEEDBACK))})
        for m in AIRCRAFT_IN:
            conn[f"plant.{m}"] = conn[f"controller.{m}"] = float(sig[m][k])
        ref[k] = p.get(*outputs)
    worst = float(np.max(np.abs(got - ref)))
    report(f"SSP aircraft variant in fmpy, all 12 aircraft inputs driven through system connectors, vs our "
           f"fmpy-style Jacobi master: max |diff| = {worst:.1e} (2 s, h = 5 ms)")
    assert worst <= TOL
    # The inputs act: without them (at rest) the line of sight would not move like this.
    assert np.ptp(res["omega_los_xel"][:n]) > 1e-3 and np.ptp(res["plant.u_el"][:n]) > 0.1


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


# The carrier's vertical motion given as the base's (carrier_frame 0: a_B_z) or as the aircraft's
# specific force with the mount at its reference point, aligned (carrier_frame 1: ac_f_z = -a_B_z,
# so a_B = -(C f) is the same): both must run the same loop.
FRAMES = {0: ("a_B_z", 1.0), 1: ("ac_f_z", -1.0)}


@pytest.mark.parametrize("frame", FRAMES)
def test_libcosim_osp_configuration(extracted, plant, controller, new_sim, frame):
    CosimExecution, _, CosimManipulator, CosimObserver = _libcosim()
    driven, sign = FRAMES[frame]
    ex = CosimExecution.from_osp_config_file(str(extracted / "OspSystemStructure.xml"))
    assert ex.num_slaves() == 2
    idx = {name: ex.slave_index_from_instance_name(name) for name in ["plant", "controller"]}
    vr = {name: libcosim_variables(ex, i) for name, i in idx.items()}
    for k, v in PLANT_PARAMS.items():
        ex.real_initial_value(idx["plant"], vr["plant"][k], v)
    for k, v in CONTROLLER_PARAMS.items():
        ex.real_initial_value(idx["controller"], vr["controller"][k], v)
    ex.real_initial_value(idx["controller"], vr["controller"]["omega_el_ref"], OMEGA_EL_REF)
    for name in idx:
        ex.integer_initial_value(idx[name], vr[name]["carrier_frame"], frame)
    manipulator = CosimManipulator.create_override()
    ex.add_manipulator(manipulator)
    observer = CosimObserver.create_last_value()
    ex.add_observer(observer)
    a_z = paper_a_B_z(np.arange(N) * H)
    out_vrs = [vr["plant"][n] for n in COMPARED]
    got = np.empty((N, len(COMPARED)))
    for k in range(N):
        for name in idx:
            manipulator.slave_real_values(idx[name], [vr[name][driven]], [sign * float(a_z[k])])
        assert ex.step(1)
        got[k] = observer.last_real_values(idx["plant"], out_vrs)
    ref = jacobi(plant, controller, new_sim, fmpy_style=False)
    worst = float(np.max(np.abs(got - ref)))
    report(f"SSP libcosim (OspSystemStructure.xml), carrier_frame {frame} driven by {driven}, "
           f"vs our Jacobi master: max |diff| = {worst:.1e}")
    assert worst <= TOL


@pytest.mark.parametrize("frame", FRAMES)
def test_ecos_ssp(ssp, plant, controller, new_sim, frame):
    ecospy = ecos_or_skip()
    driven, sign = FRAMES[frame]
    sim = ecospy.EcosSimulation(ssp_path=str(ssp), step_size=H)
    try:
        for k, v in PLANT_PARAMS.items():
            sim.set_real(f"plant::{k}", v)
        for k, v in CONTROLLER_PARAMS.items():
            sim.set_real(f"controller::{k}", v)
        sim.set_real("controller::omega_el_ref", OMEGA_EL_REF)
        for name in ("plant", "controller"):
            sim.set_integer(f"{name}::carrier_frame", frame)
        sim.init()  # a named parameter set would be applied over the values set above
        a_z = paper_a_B_z(np.arange(N) * H)
        got = np.empty((N, len(COMPARED)))
        for k in range(N):
            sim.set_real(f"plant::{driven}", sign * float(a_z[k]))
            sim.set_real(f"controller::{driven}", sign * float(a_z[k]))
            sim.step(1)
            got[k] = [sim.get_real(f"plant::{n}") for n in COMPARED]
        sim.terminate()
    finally:
        sim.free()
    ref = jacobi(plant, controller, new_sim, fmpy_style=False)
    worst = float(np.max(np.abs(got - ref)))
    report(f"SSP Ecos, carrier_frame {frame} driven by {driven}, vs our Jacobi master: max |diff| = {worst:.1e}")
    assert worst <= TOL


def test_ecos_refuses_the_aircraft_variant(ssp, tmp_path):
    """Why the default system has no system connectors (README): Ecos resolves no connection that
    starts or ends at the system. If a newer Ecos takes the variant, the README and the SSP's
    layout can change."""
    ecospy = ecos_or_skip()
    with pytest.raises(Exception, match="No element named"):
        ecospy.EcosSimulation(ssp_path=str(aircraft_ssp(ssp, tmp_path)), step_size=H)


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
