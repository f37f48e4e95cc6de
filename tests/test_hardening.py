"""Determinism across processes: the same FMU with the same inputs gives bit-identical outputs
in two fresh interpreters (separate library loads, separate address spaces), and the same as
in this process. Parameter validation, solver limits, threads and the API fuzzer are Rust tests
(fmu/tests/); memory checks are tests/test_memory.py.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

SCRIPT = textwrap.dedent(
    r'''
    import hashlib, math, struct, sys
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from gimbal_sweep.scenario import PAPER_PARAMS, chirp

    def run(path, seconds=2.0, h=0.005):
        md = read_model_description(path)
        vr = {v.name: v.valueReference for v in md.modelVariables}
        ins = {v.name for v in md.modelVariables if v.causality == "input"}
        outs = [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"]
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                        instanceName="determinism")
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0, stopTime=seconds)
        fmu.enterInitializationMode()
        for name, x in PAPER_PARAMS.items():
            if name in vr:
                fmu.setReal([vr[name]], [x])
        def inputs(t):
            u = {"a_B_z": float(chirp(t)),
                 "omega_el_ref": 0.2, "u_el": 1.5 + 2.0 * math.sin(7.0 * t), "omega_el": 0.2 + 0.01 * math.sin(40 * t),
                 "theta": 0.1 + 0.2 * t}
            return {k: x for k, x in u.items() if k in ins}
        digest = hashlib.sha256()
        n = round(seconds / h)
        for k in range(n):
            t = k * h
            u = inputs(t)
            fmu.setReal([vr[k2] for k2 in u], list(u.values()))
            if k == 0:
                fmu.exitInitializationMode()
                digest.update(struct.pack(f"<{len(outs)}d", *fmu.getReal(outs)))
            fmu.doStep(t, h)
            digest.update(struct.pack(f"<{len(outs)}d", *fmu.getReal(outs)))
        fmu.terminate()
        fmu.freeInstance()
        return digest.hexdigest()

    if __name__ == "__main__":
        print(run(sys.argv[1]))
    '''
)


@pytest.fixture(params=["plant", "controller", "closed_loop"])
def fmu(request):
    return request.getfixturevalue(request.param)


def test_two_processes_give_bit_identical_outputs(fmu, tmp_path):
    script = tmp_path / "determinism_run.py"
    script.write_text(SCRIPT)
    hashes = []
    for _ in range(2):
        r = subprocess.run([sys.executable, str(script), str(fmu.path)], capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr[-3000:]
        hashes.append(r.stdout.strip())
    assert len(hashes[0]) == 64 and hashes[0] == hashes[1], f"{fmu.name}: {hashes}"
    # ... and the same as in this process.
    namespace: dict = {}
    exec(compile(SCRIPT, str(script), "exec"), namespace)
    assert namespace["run"](str(fmu.path)) == hashes[0]
