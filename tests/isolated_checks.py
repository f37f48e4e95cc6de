"""Checks that could crash the interpreter if the FMU got them wrong (a NULL logger called, a
'%' in a message used as a printf format, fmi2FreeInstance(NULL) dereferenced), run in a child
process by the tests: python -c "import isolated_checks as m; m.main()" NAME FMU_PATH [ARGS].

The child prints one line `RESULT: {json}`; a crash shows up as a negative exit code.
"""

from __future__ import annotations

import json
import sys
import tempfile
from ctypes import c_char_p, c_double, c_uint
from pathlib import Path

from fmu_helpers import FmuInfo, Sim


def _info(path: str) -> FmuInfo:
    return FmuInfo(Path(path), Path(tempfile.mkdtemp(prefix="gimbal-child-")))


def null_logger(path: str) -> dict:
    """NULL logger and NULL componentEnvironment through instantiate, an illegal call, a step, free."""
    info = _info(path)
    sim = Sim(info, with_logger=False, with_env=False, instantiate=False)
    c = sim.instantiate_raw(logging_on=True)
    res = {"instantiated": bool(c)}
    if not c:
        return res
    sim.c = c
    res["illegal_do_step"] = sim.try_step(0.0, 0.001)           # before initialization: must be fmi2Error
    res["set_debug_logging"] = sim.call("fmi2SetDebugLogging", 1, 0, None)
    res["setup"] = sim.call("fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0)
    res["enter"] = sim.call("fmi2EnterInitializationMode")
    res["exit"] = sim.call("fmi2ExitInitializationMode")
    res["exit_again"] = sim.call("fmi2ExitInitializationMode")  # illegal: logs (to nobody)
    res["steps"] = [sim.try_step(k * 0.001, 0.001) for k in range(5)]
    vr = (c_uint * 1)(info.var(info.real_outputs[0]).vr)
    val = (c_double * 1)()
    res["get"] = sim.call("fmi2GetReal", vr, 1, val)
    res["value"] = val[0]
    res["terminate"] = sim.call("fmi2Terminate")
    sim.free()
    res["freed"] = True
    return res


def free_null(path: str) -> dict:
    info = _info(path)
    sim = Sim(info, instantiate=False)
    sim.fn["fmi2FreeInstance"](None)
    sim.fn["fmi2FreeInstance"](None)
    # The library still works afterwards.
    sim.c = sim.instantiate_raw()
    ok = bool(sim.c)
    if ok:
        sim.init()
    sim.free()
    return {"survived": True, "instantiate_after": ok}


def percent_category(path: str) -> dict:
    """fmi2SetDebugLogging(c, True, 1, ["unknown%d%s"]): fmi2Error, message with the name verbatim."""
    info = _info(path)
    sim = Sim(info)
    cats = (c_char_p * 1)(b"unknown%d%s")
    status = sim.call("fmi2SetDebugLogging", 1, 1, cats)
    msgs = [{"status": r.status, "category": r.category, "instance": r.instance, "message": r.message}
            for r in sim.log]
    sim.free()
    return {"status": status, "messages": msgs}


def restore_state(path: str, blob_file: str, k0: str, h: str, n: str, inputs_file: str) -> dict:
    """Deserialize a state blob made in another process into a fresh instance and continue."""
    import numpy as np

    info = _info(path)
    sim = Sim(info)
    sim.init()
    blob = Path(blob_file).read_bytes()
    state = sim.deserialize(blob)
    sim.set_state(state)
    sim.free_state(state)
    inputs = {k: np.array(v) for k, v in json.loads(Path(inputs_file).read_text()).items()}
    out = sim.run(0.0, float(h), int(n), inputs, info.real_outputs, k0=int(k0))
    sim.free()
    return {"outputs_hex": [[float(x).hex() for x in row] for row in out]}


def main():
    name, *args = sys.argv[1:]
    res = globals()[name](*args)
    print("RESULT: " + json.dumps(res), flush=True)


if __name__ == "__main__":
    main()
