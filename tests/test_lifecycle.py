"""The FMI 2.0 Co-Simulation lifecycle as importers drive it,
call by call with fmpy's FMU2Slave functions and raw ctypes, for each of the three FMUs.

Every successful call is checked for fmi2OK exactly (never fmi2Warning, which Ecos takes for
a failure); every rejected call for fmi2Error and a log message that reaches our logger with our
componentEnvironment, a non-NULL category and our instanceName.
"""

from __future__ import annotations


import json
import math
import threading
from ctypes import byref, c_char_p, c_double, c_int, c_uint

import numpy as np
import pytest

from fmu_helpers import (ERROR, FMI2_LAST_SUCCESSFUL_TIME, FMI2_TERMINATED, FMU_NAMES, OK, PAPER_PARAMS,
                         STATUS_NAMES, UNROUTED, Sim, assert_logged, fmus_with, paper_a_B_z, run_isolated)

H = 0.001

# What each test sets, derived from the FMU's own modelDescription (a new variant needs no edit):
# parameters for a non-trivial run and the inputs over a time grid, among those the FMU has;
# a fixed and a tunable parameter with a legal new value; values outside each declared range;
# an input to poison.
RUN_SETTINGS = dict(PAPER_PARAMS, theta_0=0.1, ff_mode=1)
SIGNALS = {  # input name -> its values over t
    "u_el": lambda t: 1.5 + 2.0 * np.sin(7.0 * t), "u_az": lambda t: 0.5 * np.cos(3.0 * t),
    "a_B_z": paper_a_B_z, "w_B_z": lambda t: 0.01 * np.sin(2.0 * t),
    "omega_el": lambda t: 0.2 + 0.01 * np.sin(40.0 * t), "theta": lambda t: 0.1 + 0.2 * t,
    "psi": lambda t: 0.05 * t, "omega_az": lambda t: 0.002 * np.cos(5.0 * t),
    "omega_el_ref": lambda t: np.full_like(t, 0.2), "omega_az_ref": lambda t: 0.01 * np.sin(t),
}


def run_params(info) -> dict:
    """The settings of RUN_SETTINGS that the FMU has."""
    return {n: v for n, v in RUN_SETTINGS.items() if n in info.vars}


def _new_legal_value(v):
    """A value other than the start value inside the declared range (None if there is none)."""
    if v.type != "Real" or v.start is None or float(v.start) == 0.0:
        return None
    x = 1.1 * float(v.start)
    if (v.min is not None and x < float(v.min)) or (v.max is not None and x > float(v.max)):
        return None
    return x


def changeable(info, variability: str) -> tuple[str, float]:
    """The FMU's first Real parameter of this variability with a legal new value, and that value."""
    for v in info.vars.values():
        if v.causality == "parameter" and v.variability == variability and (x := _new_legal_value(v)) is not None:
            return v.name, x
    raise AssertionError(f"{info.name} has no {variability} Real parameter with a nonzero start inside its range")


def out_of_range(info) -> list[tuple[str, float]]:
    """For every parameter with a declared min or max, a value below the min (0 for a positive
    min: a zero resistance, inductance, period ...) and one above the max."""
    out = []
    for v in info.vars.values():
        if v.causality != "parameter" or v.type not in ("Real", "Integer"):
            continue
        whole = v.type == "Integer"
        if v.min is not None:
            lo = float(v.min)
            out.append((v.name, lo - 1 if whole else (0.0 if lo > 0 else lo - max(1.0, abs(lo)))))
        if v.max is not None:
            hi = float(v.max)
            out.append((v.name, hi + 1 if whole else (2.0 * hi if hi > 0 else hi + 1.0)))
    return [(n, int(x) if info.vars[n].type == "Integer" else x) for n, x in out]


def poisoned_input(info) -> str:
    """The input a non-finite value is tried on: the FMU's first Real input."""
    return next(n for n in info.inputs if info.vars[n].type == "Real")


def scenario_inputs(info, t: np.ndarray) -> dict[str, np.ndarray]:
    t = np.asarray(t, dtype=float)
    return {n: SIGNALS[n](t) for n in info.inputs if n in SIGNALS}


def first_inputs(info, t0: float = 0.0) -> dict:
    return {k: float(v[0]) for k, v in scenario_inputs(info, np.array([t0])).items()}


def start(sim: Sim, params: dict | None = None, stop: float | None = 10.0) -> Sim:
    return sim.init(params=run_params(sim.info) if params is None else params, inputs=first_inputs(sim.info),
                    stop=stop)


def drive(sim: Sim, k0: int, n: int, h: float = H) -> np.ndarray:
    """n steps from t = k0 h with the scenario inputs; rows = outputs after each step (row 0 before)."""
    t = (k0 + np.arange(n)) * h
    return sim.run(0.0, h, n, scenario_inputs(sim.info, t), sim.info.real_outputs, k0=k0)


def blob_of(sim: Sim) -> bytes:
    state = sim.get_state()
    blob = sim.serialize(state)
    sim.free_state(state)
    return blob


def fresh_run(new_sim, info, n: int, params: dict | None = None) -> np.ndarray:
    sim = start(new_sim(info), params)
    return drive(sim, 0, n)


def assert_identical(a: np.ndarray, b: np.ndarray, names, what: str):
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape, f"{what}: shapes {a.shape} vs {b.shape}"
    same = (a == b) | (np.isnan(a) & np.isnan(b))
    if not same.all():
        i, j = np.argwhere(~same)[0]
        raise AssertionError(f"{what}: not bit-identical: first at row {i}, {names[j]}: {a[i, j]!r} vs {b[i, j]!r} "
                             f"({int((~same).sum())} entries differ)")


def expect_error(sim: Sim, status: int, what: str):
    assert status == ERROR, f"{sim.info.name}: {what}: returned {STATUS_NAMES.get(status, status)}, expected fmi2Error"


# --------------------------------------------------------------------------- illegal call order

def test_do_step_before_initialization_is_rejected(fmu, new_sim):
    sim = new_sim(fmu)
    mark = len(sim.log)
    expect_error(sim, sim.try_step(0.0, H), "fmi2DoStep in Instantiated")
    assert_logged(sim, mark, "fmi2DoStep in Instantiated")
    sim.setup(0.0)
    sim.enter_init()
    mark = len(sim.log)
    expect_error(sim, sim.try_step(0.0, H), "fmi2DoStep in Initialization Mode")
    assert_logged(sim, mark, "fmi2DoStep in Initialization Mode")


def test_set_fixed_parameter_after_initialization_is_rejected(fmu, new_sim):
    name, value = changeable(fmu, "fixed")
    sim = start(new_sim(fmu))
    before = sim.get1(name)
    mark = len(sim.log)
    expect_error(sim, sim.try_set({name: value}), f"setting fixed parameter {name} after initialization")
    assert_logged(sim, mark, f"setting fixed {name} after initialization", must_contain=[name])
    assert sim.get1(name) == before, f"the rejected set changed {name}"


@pytest.mark.parametrize("which", fmus_with("T_sample"))
def test_set_tunable_parameter_between_steps_is_accepted(which, all_infos, new_sim):
    info = all_infos[which]
    name, value = changeable(info, "tunable")
    sim = start(new_sim(info))
    drive(sim, 0, 10)
    sim.set({name: value, "ff_mode": 0})
    assert sim.get(name, "ff_mode") == [value, 0]
    drive(sim, 10, 10)


def test_exit_initialization_twice_is_rejected(fmu, new_sim):
    sim = start(new_sim(fmu))
    mark = len(sim.log)
    expect_error(sim, sim.call("fmi2ExitInitializationMode"), "second fmi2ExitInitializationMode")
    assert_logged(sim, mark, "second fmi2ExitInitializationMode")


def test_enter_initialization_twice_is_rejected(fmu, new_sim):
    sim = new_sim(fmu)
    sim.setup(0.0)
    sim.enter_init()
    mark = len(sim.log)
    expect_error(sim, sim.call("fmi2EnterInitializationMode"), "second fmi2EnterInitializationMode")
    assert_logged(sim, mark, "second fmi2EnterInitializationMode")


def test_setup_experiment_after_initialization_is_rejected(fmu, new_sim):
    sim = start(new_sim(fmu))
    mark = len(sim.log)
    expect_error(sim, sim.call("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0), "fmi2SetupExperiment in StepComplete")
    assert_logged(sim, mark, "fmi2SetupExperiment in StepComplete")


def test_terminate_before_initialization_is_rejected(fmu, new_sim):
    sim = new_sim(fmu)
    mark = len(sim.log)
    expect_error(sim, sim.call("fmi2Terminate"), "fmi2Terminate in Instantiated")
    assert_logged(sim, mark, "fmi2Terminate in Instantiated")


def test_do_step_after_terminate_is_rejected(fmu, new_sim):
    sim = start(new_sim(fmu))
    drive(sim, 0, 3)
    sim.terminate()
    mark = len(sim.log)
    expect_error(sim, sim.try_step(3 * H, H), "fmi2DoStep after fmi2Terminate")
    assert_logged(sim, mark, "fmi2DoStep after fmi2Terminate")


def test_setting_an_output_is_rejected(fmu, new_sim):
    sim = start(new_sim(fmu))
    out = fmu.real_outputs[0]
    before = sim.get1(out)
    mark = len(sim.log)
    expect_error(sim, sim.try_set({out: 1.25}), f"fmi2SetReal on output {out}")
    assert_logged(sim, mark, f"fmi2SetReal on output {out}")
    assert sim.get1(out) == before


def test_unknown_value_reference_is_rejected(fmu, new_sim):
    sim = start(new_sim(fmu))
    bad = max(v.vr for v in fmu.vars.values()) + 1000
    vr = (c_uint * 1)(bad)
    val = (c_double * 1)(0.5)
    mark = len(sim.log)
    expect_error(sim, sim.call("fmi2GetReal", vr, 1, val), f"fmi2GetReal of unknown value reference {bad}")
    assert_logged(sim, mark, "fmi2GetReal of an unknown value reference", must_contain=[str(bad)])
    sim2 = start(new_sim(fmu))
    mark = len(sim2.log)
    expect_error(sim2, sim2.call("fmi2SetReal", vr, 1, val), f"fmi2SetReal of unknown value reference {bad}")
    assert_logged(sim2, mark, "fmi2SetReal of an unknown value reference", must_contain=[str(bad)])


def test_wrong_type_access_is_rejected(fmu, new_sim):
    sim = start(new_sim(fmu))
    vr = (c_uint * 1)(fmu.var(fmu.real_outputs[0]).vr)
    val = (c_int * 1)()
    mark = len(sim.log)
    expect_error(sim, sim.call("fmi2GetInteger", vr, 1, val), "fmi2GetInteger on a Real variable")
    assert_logged(sim, mark, "fmi2GetInteger on a Real variable")


def test_negative_step_is_rejected(fmu, new_sim):
    sim = start(new_sim(fmu))
    mark = len(sim.log)
    expect_error(sim, sim.try_step(0.0, -H), "fmi2DoStep with h < 0")
    assert_logged(sim, mark, "fmi2DoStep with h < 0")


def test_fmu_state_calls_with_null_pointers_are_rejected(fmu, new_sim):
    """fmi2GetFMUstate is legal in every reachable state (FMI 2.0 table), so its misuse is a NULL
    out-pointer; fmi2SetFMUstate with a NULL state likewise."""
    sim = start(new_sim(fmu))
    mark = len(sim.log)
    expect_error(sim, sim.call("fmi2GetFMUstate", None), "fmi2GetFMUstate with a NULL FMUstate pointer")
    assert_logged(sim, mark, "fmi2GetFMUstate(NULL)")
    sim2 = start(new_sim(fmu))
    mark = len(sim2.log)
    expect_error(sim2, sim2.call("fmi2SetFMUstate", None), "fmi2SetFMUstate with a NULL state")
    assert_logged(sim2, mark, "fmi2SetFMUstate(NULL)")


def test_unused_functions_return_error_with_a_log_line(fmu, new_sim):
    """Exported but unsupported functions return fmi2Error and log."""
    sim = start(new_sim(fmu))
    vr = (c_uint * 1)(fmu.var(fmu.real_outputs[0]).vr)
    order = (c_int * 1)(1)
    val = (c_double * 1)()
    mark = len(sim.log)
    st = sim.call("fmi2GetRealOutputDerivatives", vr, 1, order, val)
    if not fmu.md.coSimulation.maxOutputDerivativeOrder:
        expect_error(sim, st, "fmi2GetRealOutputDerivatives with maxOutputDerivativeOrder = 0")
        assert_logged(sim, mark, "fmi2GetRealOutputDerivatives")


# --------------------------------------------------------------------------- GUID, logging, callbacks

def test_guid_mismatch_returns_null_and_logs_the_reason(fmu, new_sim):
    sim = new_sim(fmu, instantiate=False)
    wrong = "{00000000-1111-2222-3333-444444444444}"
    c = sim.instantiate_raw(guid=wrong)
    if c:
        sim.c = c  # freed at teardown
    assert not c, f"fmi2Instantiate with GUID {wrong} returned an instance; expected NULL"
    recs = assert_logged(sim, 0, "GUID mismatch")
    text = " ".join(r.message for r in recs)
    assert "guid" in text.lower(), f"the log should say the GUID is wrong; got: {text!r}"


def test_set_debug_logging_unknown_category_keeps_percent_verbatim(fmu):
    res = run_isolated("percent_category", fmu.path)
    assert res["status"] == ERROR, \
        f"fmi2SetDebugLogging with category 'unknown%d%s' returned {STATUS_NAMES.get(res['status'])}, expected fmi2Error"
    msgs = [m["message"] for m in res["messages"]]
    assert any("unknown%d%s" in m for m in msgs), \
        f"the logged message must contain 'unknown%d%s' verbatim (the logger's message is a printf format); got {msgs}"
    for m in res["messages"]:
        assert m["category"] is not None and m["instance"] == fmu.model_identifier, m


def test_set_debug_logging_known_categories(fmu, new_sim):
    sim = new_sim(fmu)
    cats = [c.name for c in fmu.md.logCategories]
    assert cats, "modelDescription declares no LogCategories"
    arr = (c_char_p * len(cats))(*[c.encode() for c in cats])
    sim.check(sim.call("fmi2SetDebugLogging", 1, len(cats), arr), f"fmi2SetDebugLogging({cats})")
    sim.check(sim.call("fmi2SetDebugLogging", 1, 0, None), "fmi2SetDebugLogging(all categories)")
    sim.check(sim.call("fmi2SetDebugLogging", 0, 0, None), "fmi2SetDebugLogging(off)")
    start(sim)


def test_null_logger_and_null_environment_are_survived(fmu):
    res = run_isolated("null_logger", fmu.path)
    assert res["instantiated"], "fmi2Instantiate returned NULL with a NULL logger"
    assert res["illegal_do_step"] == ERROR, f"doStep before init with a NULL logger: {res}"
    assert res["exit_again"] == ERROR, f"second exitInitializationMode with a NULL logger: {res}"
    for k in ("set_debug_logging", "setup", "enter", "exit", "get", "terminate"):
        assert res[k] == OK, f"{k} returned {STATUS_NAMES.get(res[k])} with a NULL logger: {res}"
    assert res["steps"] == [OK] * 5, f"steps with a NULL logger: {res['steps']}"
    assert math.isfinite(res["value"]) and res["freed"]


def test_null_component_environment_is_passed_back(fmu, new_sim):
    sim = new_sim(fmu, with_env=False)
    del UNROUTED[:]
    st = sim.try_step(0.0, H)
    expect_error(sim, st, "fmi2DoStep in Instantiated (NULL componentEnvironment)")
    assert UNROUTED, "nothing was logged for an illegal call with a NULL componentEnvironment"
    for r in UNROUTED:
        assert r.env is None, f"the FMU passed componentEnvironment {r.env!r} back instead of NULL"
        assert r.instance == sim.name and r.category is not None, str(r)


def test_free_instance_null_is_harmless(fmu):
    res = run_isolated("free_null", fmu.path)
    assert res["survived"] and res["instantiate_after"], res


def test_odd_instance_names_are_copied_and_passed_back(fmu, new_sim):
    name = "gimbal/1 %s %d: not a file name"
    sim = new_sim(fmu, instance_name=name)
    mark = len(sim.log)
    sim.try_step(0.0, H)
    recs = assert_logged(sim, mark, "illegal call with an odd instanceName")
    assert all(r.instance == name for r in recs), [r.instance for r in recs]
    start(sim)
    drive(sim, 0, 3)


@pytest.mark.parametrize("variant", ["file:///", "file:/", "file:////", "percent-encoded", "NULL"])
def test_resource_location_variants(variant, fmu, new_sim, tmp_path):
    sim = new_sim(fmu, instantiate=False)
    res = fmu.unzipdir / "resources"
    if variant == "NULL":
        uri = None
    elif variant == "percent-encoded":
        odd = tmp_path / "dir with space+ü"
        odd.mkdir()
        if res.exists():
            import shutil
            shutil.copytree(res, odd / "resources")
        uri = (odd / "resources").as_uri()
        assert "%20" in uri
    else:
        uri = variant + str(res).lstrip("/")
    c = sim.instantiate_raw(resource_uri=uri)
    assert c, f"fmi2Instantiate refused resourceLocation {uri!r}; log: {sim.log_text()}"
    sim.c = c
    start(sim)
    drive(sim, 0, 3)


# --------------------------------------------------------------------------- FMU state

def test_state_rollback_in_the_same_instance(fmu, new_sim):
    sim = start(new_sim(fmu))
    drive(sim, 0, 200)
    state = sim.get_state()
    first = drive(sim, 200, 100)
    sim.set_state(state)
    second = drive(sim, 200, 100)
    sim.free_state(state)
    assert_identical(first, second, fmu.real_outputs, "continuation after fmi2SetFMUstate")


def test_serialized_state_restores_into_a_second_instance(fmu, new_sim):
    a = start(new_sim(fmu))
    drive(a, 0, 300)
    blob = blob_of(a)
    assert len(blob) > 16, f"serialized state is only {len(blob)} bytes"
    b = start(new_sim(fmu), params={})  # default parameters: the state must carry everything
    state = b.deserialize(blob)
    b.set_state(state)
    b.free_state(state)
    assert_identical(np.array([b.get(*fmu.real_outputs)]), np.array([a.get(*fmu.real_outputs)]),
                     fmu.real_outputs, "outputs right after restoring")
    assert_identical(drive(a, 300, 200), drive(b, 300, 200), fmu.real_outputs,
                     "continuation of the original vs the deserialized copy in a second instance")


def test_serialized_state_restores_in_a_new_process(fmu, new_sim, tmp_path):
    a = start(new_sim(fmu))
    drive(a, 0, 150)
    blob = blob_of(a)
    (tmp_path / "state.bin").write_bytes(blob)
    t = (150 + np.arange(100)) * H
    inputs = {k: v.tolist() for k, v in scenario_inputs(fmu, t).items()}
    (tmp_path / "inputs.json").write_text(json.dumps(inputs))
    want = drive(a, 150, 100)
    res = run_isolated("restore_state", fmu.path, tmp_path / "state.bin", 150, repr(H), 100,
                       tmp_path / "inputs.json")
    got = np.array([[float.fromhex(x) for x in row] for row in res["outputs_hex"]])
    assert_identical(want, got, fmu.real_outputs, "continuation in another process from the serialized state")


def _corrupt(blob: bytes, how: str, other: bytes) -> bytes:
    b = bytearray(blob)
    if how == "flip-first-byte":
        b[0] ^= 0xFF
    elif how == "flip-middle-byte":
        b[len(b) // 2] ^= 0x5A
    elif how == "flip-last-byte":
        b[-1] ^= 0x01
    elif how == "truncate-1":
        del b[-1:]
    elif how == "truncate-half":
        del b[len(b) // 2:]
    elif how == "empty":
        b = bytearray()
    elif how == "trailing-garbage":
        b += b"\x00garbage"
    elif how == "other-fmu":
        b = bytearray(other)
    return bytes(b)


# Each FMU's blob is offered to the next one built.
OTHER = dict(zip(FMU_NAMES, FMU_NAMES[1:] + FMU_NAMES[:1]))


@pytest.mark.parametrize("how", ["flip-first-byte", "flip-middle-byte", "flip-last-byte", "truncate-1",
                                 "truncate-half", "empty", "trailing-garbage", "other-fmu"])
def test_corrupted_serialized_state_is_rejected(how, fmu, all_infos, new_sim):
    a = start(new_sim(fmu))
    drive(a, 0, 50)
    blob = blob_of(a)
    other_info = all_infos[OTHER[fmu.name]]
    o = start(new_sim(other_info))
    drive(o, 0, 50)
    other_blob = blob_of(o)
    bad = _corrupt(blob, how, other_blob)
    assert bad != blob
    b = start(new_sim(fmu))
    mark = len(b.log)
    st, _ = b.try_deserialize(bad)
    expect_error(b, st, f"fmi2DeSerializeFMUstate of a blob with {how} ({len(bad)} of {len(blob)} bytes)")
    assert_logged(b, mark, f"deserializing a corrupted blob ({how})")


# --------------------------------------------------------------------------- reset, instances

def test_reset_right_after_instantiate_equals_fresh_instance(fmu, new_sim):
    want = fresh_run(new_sim, fmu, 300)
    sim = new_sim(fmu)
    sim.reset()
    start(sim)
    assert_identical(want, drive(sim, 0, 300), fmu.real_outputs, "run after fmi2Reset in Instantiated")


def test_reset_after_terminate_restores_all_start_values(fmu, new_sim):
    want = fresh_run(new_sim, fmu, 300)
    sim = new_sim(fmu)
    # A run with other parameters and inputs, then terminate and reset.
    other = run_params(fmu)
    fixed, value = changeable(fmu, "fixed")
    other[fixed] = value
    start(sim, params=other)
    drive(sim, 0, 120)
    sim.terminate()
    sim.reset()
    start(sim)
    assert_identical(want, drive(sim, 0, 300), fmu.real_outputs, "run after fmi2Terminate + fmi2Reset")
    # And with only the start values: equal to a fresh default instance.
    want_default = fresh_run(new_sim, fmu, 100, params={})
    sim.terminate()
    sim.reset()
    sim.init(inputs=first_inputs(fmu), stop=10.0)
    assert_identical(want_default, drive(sim, 0, 100), fmu.real_outputs,
                     "defaults after fmi2Reset (a parameter set before the reset must not survive it)")


def test_two_instances_stepped_alternately_equal_separate_runs(fmu, new_sim):
    p1 = run_params(fmu)
    p2 = dict(p1)
    if "ff_mode" in fmu.vars:
        p2["ff_mode"] = 0
    if "omega_el_0" in fmu.vars:
        p2["omega_el_0"] = -0.1
    want1 = fresh_run(new_sim, fmu, 200, p1)
    want2 = fresh_run(new_sim, fmu, 200, p2)
    # Same instanceName on purpose: FMI 2.0 does not require it to be unique.
    s1 = start(new_sim(fmu, instance_name="twin"), p1)
    s2 = start(new_sim(fmu, instance_name="twin"), p2)
    got1, got2 = [drive(s1, 0, 0)], [drive(s2, 0, 0)]
    for k in range(0, 200, 10):
        got1.append(drive(s1, k, 10)[1:])
        got2.append(drive(s2, k, 10)[1:])
    assert_identical(want1, np.vstack(got1), fmu.real_outputs, "instance 1 stepped alternately")
    assert_identical(want2, np.vstack(got2), fmu.real_outputs, "instance 2 stepped alternately")


def test_instances_on_two_threads_equal_separate_runs(fmu, new_sim):
    """No per-instance state in statics (importers step instances on pool threads)."""
    want = fresh_run(new_sim, fmu, 400)
    sims = [start(new_sim(fmu)) for _ in range(2)]
    results: dict[int, object] = {}

    def work(i):
        try:
            results[i] = drive(sims[i], 0, 400)
        except BaseException as exc:  # noqa: BLE001 - report in the main thread
            results[i] = exc

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for th in threads:
        th.start()
    for th in threads:
        th.join(120)
    for i in range(2):
        if isinstance(results.get(i), BaseException):
            raise results[i]
        assert_identical(want, results[i], fmu.real_outputs, f"instance {i} stepped on its own thread")


# --------------------------------------------------------------------------- bad values

@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf], ids=["nan", "inf", "-inf"])
def test_non_finite_input_is_rejected_and_changes_nothing(bad, fmu, new_sim):
    inp = poisoned_input(fmu)
    outs = fmu.real_outputs

    def sequence(poison: bool):
        sim = start(new_sim(fmu))
        drive(sim, 0, 100)
        before = sim.get(*outs)
        input_before = sim.get1(inp)
        if poison:
            mark = len(sim.log)
            st = sim.try_set({inp: bad})
            expect_error(sim, st, f"setting input {inp} = {bad}")
            assert_logged(sim, mark, f"non-finite input {inp} = {bad}", must_contain=[inp])
            assert sim.get(*outs) == before, f"outputs changed after the rejected {inp} = {bad}"
            assert sim.get1(inp) == input_before, f"{inp} changed to {sim.get1(inp)} after being rejected"
        sim.step(100 * H, H)  # one step without setting inputs: uses what was kept
        return np.vstack([[before], [sim.get(*outs)], drive(sim, 101, 50)[1:]])

    assert_identical(sequence(False), sequence(True), outs,
                     f"run with a rejected {inp} = {bad} vs the same run without that call")


@pytest.mark.parametrize("which", fmus_with("T_sample"))
def test_non_finite_tunable_parameter_is_rejected(which, all_infos, new_sim):
    info = all_infos[which]
    sim = start(new_sim(info))
    drive(sim, 0, 10)
    before = sim.get1("el_K_p")
    mark = len(sim.log)
    expect_error(sim, sim.try_set({"el_K_p": math.nan}), "el_K_p = NaN")
    assert_logged(sim, mark, "el_K_p = NaN", must_contain=["el_K_p"])
    assert sim.get1("el_K_p") == before


@pytest.mark.parametrize("which", fmus_with("T_sample"))
def test_out_of_range_tunable_parameter_between_steps_changes_nothing(which, all_infos, new_sim):
    info = all_infos[which]

    def sequence(poison: bool):
        sim = start(new_sim(info))
        drive(sim, 0, 20)
        if poison:
            mark = len(sim.log)
            expect_error(sim, sim.try_set({"ff_mode": 4}), "ff_mode = 4 (max 3) between steps")
            assert_logged(sim, mark, "ff_mode = 4 between steps", must_contain=["ff_mode"])
            assert sim.get1("ff_mode") == run_params(info)["ff_mode"], "the rejected ff_mode was kept"
        return drive(sim, 20, 30)

    assert_identical(sequence(False), sequence(True), info.real_outputs,
                     "run with a rejected ff_mode = 4 vs the same run without that call")


def test_only_binaries_extracted_is_enough(fmu, new_sim, tmp_path):
    """Some importers extract only binaries/ and resources/."""
    import fmpy
    from fmpy.fmi2 import FMU2Slave

    d = fmpy.extract(str(fmu.path), unzipdir=str(tmp_path / "x"),
                     include=lambda n: n.startswith("binaries/") or n.startswith("resources/"))
    s = FMU2Slave(guid=fmu.guid, unzipDirectory=d, modelIdentifier=fmu.model_identifier)
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    for k in range(10):
        s.doStep(k * H, H)
    vals = s.getReal([fmu.var(n).vr for n in fmu.real_outputs])
    s.terminate()
    s.freeInstance()
    assert all(math.isfinite(v) for v in vals)


def test_out_of_range_parameters_are_rejected_naming_the_variable(fmu, new_sim):
    for name, value in out_of_range(fmu):
        sim = new_sim(fmu)
        sim.setup(0.0)
        mark = len(sim.log)
        st = sim.try_set({name: value})
        where = "fmi2SetReal"
        if st == OK:  # a cross-parameter check may refuse it at fmi2ExitInitializationMode instead
            sim.enter_init()
            mark = len(sim.log)
            st = sim.call("fmi2ExitInitializationMode")
            where = "fmi2ExitInitializationMode"
        assert st == ERROR, f"{fmu.name}: {name} = {value} was accepted (status {STATUS_NAMES.get(st)} at {where})"
        assert_logged(sim, mark, f"{name} = {value} at {where}", must_contain=[name])


# --------------------------------------------------------------------------- setup, init, stepping

def test_setters_work_before_and_after_setup_experiment(fmu, new_sim):
    params = run_params(fmu)
    names = list(params)
    early, late = names[: len(names) // 2 or 1], names[len(names) // 2 or 1:]
    want = fresh_run(new_sim, fmu, 200)  # parameters set after setup (fmpy's order)

    sim = new_sim(fmu)
    sim.set({n: params[n] for n in early})          # Instantiated, before fmi2SetupExperiment
    sim.setup(0.0, 10.0)
    sim.set({n: params[n] for n in late})           # Instantiated, after fmi2SetupExperiment
    sim.enter_init()
    got_params = sim.get(*names)
    assert got_params == [params[n] for n in names], f"parameters in Initialization Mode: {got_params}"
    sim.set(first_inputs(fmu))
    sim.exit_init()
    assert_identical(want, drive(sim, 0, 200), fmu.real_outputs,
                     "parameters set before/after fmi2SetupExperiment vs all after")

    sim2 = new_sim(fmu)                               # all set in Initialization Mode
    sim2.setup(0.0, 10.0)
    sim2.enter_init()
    sim2.set(dict(params, **first_inputs(fmu)))
    sim2.exit_init()
    assert_identical(want, drive(sim2, 0, 200), fmu.real_outputs, "parameters set in Initialization Mode")


def _unbalance_torque_el(theta: float, g: float = 9.81) -> float:
    # a_E = R_B^E [0, 0, g]: a_Ex = -sin(theta) g, a_Ez = cos(theta) g; T = m_E (r_Ez a_Ex - r_Ex a_Ez)
    m_E, r_Ex, r_Ez = 3.0, 1e-3, 2e-3
    return m_E * (r_Ez * (-math.sin(theta) * g) - r_Ex * math.cos(theta) * g)


@pytest.mark.parametrize("which", fmus_with("omega_el_0"))
def test_plant_outputs_correct_in_initialization_mode_and_after_exit(which, all_infos, new_sim):
    info = all_infos[which]
    sim = new_sim(info)
    sim.setup(0.0, 10.0)
    sim.enter_init()
    sim.set(theta_0=0.3, omega_el_0=0.2, psi_0=0.5)
    want = {"theta": 0.3, "omega_el": 0.2, "psi": 0.5, "theta_dot": 0.2, "psi_dot": 0.0, "omega_az": 0.0,
            "T_bal_el": _unbalance_torque_el(0.3)}
    for phase in ("in Initialization Mode", "right after fmi2ExitInitializationMode"):
        got = dict(zip(want, sim.get(*want)))
        for k, v in want.items():
            assert got[k] == pytest.approx(v, abs=1e-12), f"{which}: {k} = {got[k]!r} {phase}, expected {v!r}"
        assert is_steady_friction(sim), f"{which}: friction {phase} not the steady value for the initial rate"
        if phase.startswith("in"):
            sim.exit_init()


def is_steady_friction(sim: Sim) -> bool:
    """z starts at sgn(v0) g(v0), so T_fric_el = T_c + (T_s - T_c) exp(-(v/omega_s)^2) + sigma_2 v at v0 = 0.2."""
    v = 0.2
    want = 0.03 + (0.0664 - 0.03) * math.exp(-(v / 0.05) ** 2) + 0.0644 * v
    return sim.get1("T_fric_el") == pytest.approx(want, rel=1e-9)


def test_closed_loop_voltages_at_start_are_the_t0_sample(closed_loop, new_sim):
    """Before the first doStep u_* show the sample at t_0, computed from the initial state and inputs."""
    from contract import default_ff_coefficients

    A, B = default_ff_coefficients()
    sim = new_sim(closed_loop)
    sim.setup(0.0, 10.0)
    sim.set(theta_0=0.3, omega_el_0=0.2, ff_mode=1, el_K_p=130.0)
    sim.enter_init()
    sim.set(omega_el_ref=0.3, a_B_z=9.81)
    sim.get(*closed_loop.real_outputs)  # readable in Initialization Mode
    sim.exit_init()
    u_ff, u_fb, u = sim.get("u_ff_el", "u_fb_el", "u_el")
    assert u_ff == pytest.approx(A * math.sin(0.3) + B * math.cos(0.3), rel=1e-9), \
        f"u_ff_el at t0 = {u_ff}, expected A sin(theta) + B cos(theta) (eq 21 at rest)"
    assert u_fb == pytest.approx(130.0 * 0.1, rel=1e-9), f"u_fb_el at t0 = {u_fb}, expected K_p e_0 = 13"
    assert u == pytest.approx(u_ff + u_fb, rel=1e-12), f"u_el = {u}, expected u_ff_el + u_fb_el"


def test_controller_voltages_at_start_are_the_t0_sample(controller, new_sim):
    from contract import default_ff_coefficients

    A, B = default_ff_coefficients()
    sim = new_sim(controller)
    sim.setup(0.0, 10.0)
    sim.set(ff_mode=1, el_K_p=130.0)
    sim.enter_init()
    sim.set(theta=0.3, psi=0.0, omega_el=0.2, omega_el_ref=0.3, a_B_x=0.0, a_B_y=0.0, a_B_z=9.81)
    vals = sim.get(*controller.real_outputs)
    assert all(math.isfinite(v) for v in vals), f"outputs in Initialization Mode: {vals}"
    sim.exit_init()
    u_ff, u_fb, u = sim.get("u_ff_el", "u_fb_el", "u_el")
    assert u_ff == pytest.approx(A * math.sin(0.3) + B * math.cos(0.3), rel=1e-9), u_ff
    assert u_fb == pytest.approx(13.0, rel=1e-9), u_fb
    assert u == pytest.approx(u_ff + u_fb, rel=1e-12), u


def test_stop_time_and_tolerance_undefined(fmu, new_sim):
    a = new_sim(fmu).init(params=run_params(fmu), inputs=first_inputs(fmu), stop=None, tolerance=None)
    b = new_sim(fmu).init(params=run_params(fmu), inputs=first_inputs(fmu), stop=10.0, tolerance=None)
    assert_identical(drive(a, 0, 300), drive(b, 0, 300), fmu.real_outputs,
                     "stopTimeDefined = false vs stopTime = 10")
    c = new_sim(fmu).init(params=run_params(fmu), inputs=first_inputs(fmu), stop=None, tolerance=1e-6)
    drive(c, 0, 50)


def test_stepping_past_the_stop_time_is_an_error(fmu, new_sim):
    sim = start(new_sim(fmu), stop=0.1)
    drive(sim, 0, 100)  # up to exactly t = 0.1
    mark = len(sim.log)
    expect_error(sim, sim.try_step(100 * H, 0.01), "fmi2DoStep from the stop time 0.1 to 0.11")
    assert_logged(sim, mark, "stepping past the stop time")


def test_final_partial_step(fmu, new_sim):
    stop, h = 0.1, 0.003
    n_full = int(stop / h)  # 33 steps to 0.099, then 0.001
    sim = start(new_sim(fmu), stop=stop)
    for k in range(n_full):
        sim.step(k * h, h)
    last = stop - n_full * h
    assert 0 < last < h
    sim.step(n_full * h, last)
    got = dict(zip(fmu.real_outputs, sim.get(*fmu.real_outputs)))
    assert sim.call("fmi2GetRealStatus", FMI2_LAST_SUCCESSFUL_TIME, byref(c_double())) == OK
    ref = start(new_sim(fmu), stop=stop)
    for k in range(200):
        ref.step(k * 0.0005, 0.0005)
    want = dict(zip(fmu.real_outputs, ref.get(*fmu.real_outputs)))
    for n in fmu.real_outputs:
        assert got[n] == pytest.approx(want[n], abs=1e-6), \
            f"{n} at t = 0.1 after a final partial step: {got[n]!r}, with h = 0.5 ms: {want[n]!r}"


@pytest.mark.parametrize("noise", ["accumulated", "nanoseconds"])
def test_communication_points_with_float_noise_are_accepted(noise, fmu, new_sim):
    h, n = 0.001, 1000
    inputs = first_inputs(fmu)
    exact = start(new_sim(fmu))
    noisy = start(new_sim(fmu))
    exact.set(inputs)
    noisy.set(inputs)
    t = 0.0
    for k in range(n):
        exact.step(k * h, h)
        if noise == "accumulated":
            noisy.step(t, h)
            t += h
        else:  # communication points converted to integer nanoseconds and back, as libcosim does
            t0_ns, t1_ns = round(k * h * 1e9), round((k + 1) * h * 1e9)
            noisy.step(t0_ns * 1e-9, (t1_ns - t0_ns) * 1e-9)
    if noise == "accumulated":
        assert t != n * h, "the accumulated time shows no rounding noise; the test is void"
    a, b = exact.get(*fmu.real_outputs), noisy.get(*fmu.real_outputs)
    for name, x, y in zip(fmu.real_outputs, a, b):
        assert y == pytest.approx(x, abs=1e-9), f"{name}: {y!r} with noisy communication points, {x!r} with n*h"


def test_a_real_gap_in_communication_points_is_rejected(fmu, new_sim):
    sim = start(new_sim(fmu))
    drive(sim, 0, 10)
    mark = len(sim.log)
    expect_error(sim, sim.try_step(10 * H + 0.5 * H, H), "fmi2DoStep at t + h/2 (skipping ahead)")
    assert_logged(sim, mark, "a gap in communication points")
    sim2 = start(new_sim(fmu))
    drive(sim2, 0, 10)
    mark = len(sim2.log)
    expect_error(sim2, sim2.try_step(9 * H, H), "fmi2DoStep at an earlier communication point")
    assert_logged(sim2, mark, "going back in time")


def test_status_queries_after_a_step(fmu, new_sim):
    sim = start(new_sim(fmu))
    drive(sim, 0, 7)
    term = c_int(-1)
    sim.check(sim.call("fmi2GetBooleanStatus", FMI2_TERMINATED, byref(term)), "fmi2GetBooleanStatus(fmi2Terminated)")
    assert term.value == 0, f"fmi2Terminated = {term.value} after a successful step"
    last = c_double(-1.0)
    sim.check(sim.call("fmi2GetRealStatus", FMI2_LAST_SUCCESSFUL_TIME, byref(last)),
              "fmi2GetRealStatus(fmi2LastSuccessfulTime)")
    assert last.value == pytest.approx(7 * H, abs=1e-12), f"fmi2LastSuccessfulTime = {last.value}, expected {7 * H}"


def test_every_call_of_a_normal_run_returns_ok(fmu, new_sim):
    """Success is fmi2OK, never fmi2Warning, with fmpy's own call logger on its high-level API (fmpy ignores fmi2Warning)."""
    from fmpy.fmi2 import FMU2Slave

    calls: list[str] = []
    s = FMU2Slave(guid=fmu.guid, unzipDirectory=str(fmu.unzipdir), modelIdentifier=fmu.model_identifier,
                  fmiCallLogger=calls.append)
    s.instantiate()
    s.setupExperiment(startTime=0.0, stopTime=1.0)
    vr = {n: fmu.var(n).vr for n in fmu.vars}
    for name, value in run_params(fmu).items():
        if fmu.var(name).type == "Real":
            s.setReal([vr[name]], [value])
        elif fmu.var(name).type == "Integer":
            s.setInteger([vr[name]], [value])
    s.enterInitializationMode()
    s.exitInitializationMode()
    out_vrs = [vr[n] for n in fmu.real_outputs]
    for k in range(20):
        s.getReal(out_vrs)
        s.doStep(k * 0.05, 0.05)
    s.getReal(out_vrs)
    s.terminate()
    s.freeInstance()
    bad = [c for c in calls if " -> " in c and not c.endswith("-> OK") and not c.startswith("fmi2Instantiate")]
    assert not bad, f"calls of a normal run that did not return fmi2OK: {bad[:10]}"
    assert sum(c.startswith("fmi2DoStep") for c in calls) == 20


def test_types_platform_and_version(fmu, new_sim):
    sim = new_sim(fmu)
    assert sim.fn["fmi2GetTypesPlatform"]() == b"default", "fmi2GetTypesPlatform must return \"default\""
    assert sim.fn["fmi2GetVersion"]() == b"2.0", "fmi2GetVersion must return \"2.0\""
