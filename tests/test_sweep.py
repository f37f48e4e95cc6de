"""Design studies on Dask (examples/sweep.py, examples/gimbal_sweep/): runs on a LocalCluster equal
the same runs done serially with fmpy's simulate_fmu, with the metrics recomputed here from the
traces; failed runs are recorded with the FMU's message; an interrupted study resumes.

The studies use a 2 s chirp (0.1 -> 10 Hz over 2 s) at the paper's 5 ms communication step, except
the one check of the paper's 10 s chirp against the model crate's attenuations.
"""

from __future__ import annotations

import functools
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from gimbal_sweep.scenario import PAPER_OMEGA_EL_REF, PAPER_PARAMS, chirp

from fmu_helpers import report

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
STUDIES = EXAMPLES / "studies"
TRACE = ["omega_el", "omega_az", "u_el", "u_az"]
HEAD = """
[scenario]
kind = "chirp"
stop_time = 2.0
duration = 2.0
step = 0.005
settle = 0.5

[parameters]
""" + "".join(f"{k} = {v!r}\n" for k, v in dict(PAPER_PARAMS, omega_el_ref=PAPER_OMEGA_EL_REF).items())
CHIRP_2S = functools.partial(chirp, duration=2.0)  # the studies' a_B_z: the paper's chirp over 2 s


@pytest.fixture(scope="module", autouse=True)
def _examples_on_path():
    sys.path.insert(0, str(EXAMPLES))
    yield
    sys.path.remove(str(EXAMPLES))


@pytest.fixture(scope="module")
def md(closed_loop_fmu):
    from fmpy import read_model_description
    return read_model_description(str(closed_loop_fmu))


def sweep(fmu: Path, study: Path, out: Path, *extra: str) -> dict:
    from gimbal_sweep.cli import main
    return main([str(study), "--fmu", str(fmu), "--out", str(out), "--no-progress", *extra])


def write_study(tmp_path: Path, text: str, name: str = "study") -> Path:
    p = tmp_path / f"{name}.toml"
    p.write_text(text)
    return p


def rows_of(summary: dict) -> list[dict]:
    import pyarrow.parquet as pq
    return pq.read_table(summary["results"]).to_pylist()


# --------------------------------------------------------------------------- the serial reference

def serial_metrics(fmu: Path, md, row: dict, a_B_z, stop: float, settle: float, h: float = 0.005) -> dict:
    """The row's run through fmpy's simulate_fmu, metrics computed here from its result."""
    from fmpy import simulate_fmu
    t = np.arange(round(stop / h) + 1) * h
    signals = np.array(list(zip(t, a_B_z(t))), dtype=[("time", float), ("a_B_z", float)])
    start = {}
    for v in md.modelVariables:
        if v.causality in ("parameter", "input") and v.name in row and v.name != "a_B_z":
            default = {"Real": float, "Integer": int}.get(v.type, lambda s: s == "true")(v.start)
            if row[v.name] != default:
                start[v.name] = row[v.name]
    res = simulate_fmu(str(fmu), stop_time=stop, output_interval=h, input=signals, start_values=start,
                       output=TRACE)
    after = res["time"] >= settle - 1e-12
    e_el = res["omega_el"][after] - row["omega_el_ref"]
    e_az = res["omega_az"][after] - row["omega_az_ref"]
    u_max = row["u_max"]
    return {"rms_err_el": np.sqrt(np.mean(e_el ** 2)), "peak_err_el": np.abs(e_el).max(),
            "rms_err_az": np.sqrt(np.mean(e_az ** 2)), "peak_err_az": np.abs(e_az).max(),
            "peak_u_el": np.abs(res["u_el"]).max(), "peak_u_az": np.abs(res["u_az"]).max(),
            "sat_time_el": h * np.sum(np.abs(res["u_el"][1:]) >= u_max * (1 - 1e-12)),
            "sat_time_az": h * np.sum(np.abs(res["u_az"][1:]) >= u_max * (1 - 1e-12))}


def assert_equal_to_serial(fmu, md, rows, a_B_z, stop, settle) -> float:
    """Every row's metrics and attenuation against simulate_fmu runs; returns the largest difference."""
    worst = 0.0
    serial = {r["key"]: serial_metrics(fmu, md, r, a_B_z, stop, settle) for r in rows if r["status"] == "ok"}
    for r in rows:
        assert r["status"] == "ok", r["message"]
        for k, v in serial[r["key"]].items():
            assert r[k] == pytest.approx(v, rel=1e-12, abs=1e-15), (k, r["run"], r[k], v)
            worst = max(worst, abs(r[k] - v))
        want = 20 * math.log10(serial[r["reference"]]["rms_err_el"] / serial[r["key"]]["rms_err_el"])
        assert r["attenuation_db"] == pytest.approx(want, rel=1e-12, abs=1e-12)
    return worst


# --------------------------------------------------------------------------- the tests

def test_grid_on_two_worker_processes_equals_serial_fmpy(closed_loop_fmu, md, tmp_path):
    study = write_study(tmp_path, HEAD + """
[grid]
ff_mode = [0, 1, 2, 3]
m_E = [2.7, 3.0, 3.3]

[figures]
heatmap = ["m_E", "ff_mode"]
""")
    s = sweep(closed_loop_fmu, study, tmp_path / "out", "--workers", "2", "--batch", "2")
    rows = rows_of(s)
    # ff_mode 0 runs are their own references: 12 simulations, no extra ones
    assert (s["runs"], s["references"], s["executed"], s["failed"], s["workers"]) == (12, 0, 12, 0, 2)
    assert [r["run"] for r in rows] == list(range(12))
    assert [(r["ff_mode"], r["m_E"]) for r in rows] == [(f, m) for f in (0, 1, 2, 3) for m in (2.7, 3.0, 3.3)]
    assert len({r["worker"] for r in rows}) == 2, "both worker processes ran (the FMU bytes reached both)"
    assert {r["instantiations"] for r in rows} == {1}, "each worker reused its one instance"
    worst = assert_equal_to_serial(closed_loop_fmu, md, rows, CHIRP_2S, 2.0, 0.5)
    assert all(r["attenuation_db"] == 0.0 for r in rows if r["ff_mode"] == 0)
    assert all(r["attenuation_db"] > 10 for r in rows if r["ff_mode"] > 0)
    png = Path(s["figures"][0])
    assert png.name == "study_heatmap.png" and png.read_bytes()[:4] == b"\x89PNG"
    report(f"sweep grid: 12 runs on 2 worker processes equal simulate_fmu (largest difference {worst:.1e})")


def test_monte_carlo_equals_serial_fmpy_and_draws_from_the_seed(closed_loop_fmu, md, tmp_path):
    study = write_study(tmp_path, HEAD + """
[study]
seed = 7
samples = 20

[grid]
ff_mode = [1]

[random]
m_E = {dist = "normal", mean = 3.0, std = 0.3}
el_K_p = {dist = "uniform", low = 110.0, high = 150.0}
""")
    s = sweep(closed_loop_fmu, study, tmp_path / "out", "--workers", "2", "--threads")
    rows = rows_of(s)
    study_rows = [r for r in rows if r["role"] == "study"]
    # every draw changes the plant or the loop, so every run has its own feedforward-off reference
    assert (s["runs"], s["references"], s["failed"]) == (20, 20, 0)
    rng = np.random.default_rng(7)
    assert [r["m_E"] for r in study_rows] == rng.normal(3.0, 0.3, 20).tolist()
    assert [r["el_K_p"] for r in study_rows] == rng.uniform(110.0, 150.0, 20).tolist()
    refs = {r["key"]: r for r in rows if r["role"] == "reference"}
    for r in study_rows:
        ref = refs[r["reference"]]
        assert (ref["ff_mode"], ref["m_E"], ref["el_K_p"]) == (0, r["m_E"], r["el_K_p"])
    worst = assert_equal_to_serial(closed_loop_fmu, md, rows, CHIRP_2S, 2.0, 0.5)
    assert [Path(f).name for f in s["figures"]] == ["study_histogram.png"]
    assert Path(s["figures"][0]).read_bytes()[:4] == b"\x89PNG"
    report(f"sweep Monte Carlo: 20 runs + 20 references on 2 workers equal simulate_fmu (largest difference {worst:.1e})")


def test_paper_chirp_attenuation_matches_the_model_crate(closed_loop_fmu, tmp_path):
    """The paper's 10 s chirp at 5 ms with a_B_z held per step is the model crate's 'vibration held
    per 5 ms sample' case (README, `cargo run -p model --example paper`): 37.1, 58.7, 20.4 dB."""
    study = write_study(tmp_path, HEAD.replace("stop_time = 2.0\nduration = 2.0\n", "stop_time = 10.0\n")
                        .replace("settle = 0.5", "settle = 1.0") + "[grid]\nff_mode = [1, 2, 3]\n")
    s = sweep(closed_loop_fmu, study, tmp_path / "out", "--workers", "1", "--threads")
    rows = [r for r in rows_of(s) if r["role"] == "study"]
    got = [r["attenuation_db"] for r in rows]
    assert got == pytest.approx([37.1, 58.7, 20.4], abs=0.1)
    ref = next(r for r in rows_of(s) if r["role"] == "reference")
    assert ref["rms_err_el"] == pytest.approx(1.39e-2, rel=0.02)   # README: 1.393e-2 at a 0.5 ms hold
    report("sweep paper chirp: attenuation " + ", ".join(f"{x:.2f}" for x in got) + " dB (model crate 37.1, 58.7, 20.4)")


def test_unbalance_error_sets_the_attenuation(closed_loop_fmu, tmp_path):
    """Analytic: the unbalance torque is proportional to m_E (eq 6) and the feedforward cancels
    the torque of the m_E = 3 kg its A, B were computed for (eq 17, the FMU's defaults), so a
    fraction |m_E - 3| / m_E of the disturbance is left; the rate loop being linear around the
    constant 0.2 rad/s (friction sliding), the attenuation is -20 log10(|m_E - 3| / m_E) where the
    feedforward itself is exact: a slow (0.5 Hz) vibration with the eq 20 feedforward (ff_mode 2)."""
    study = write_study(tmp_path, HEAD.replace('kind = "chirp"', 'kind = "sine"\nfrequency = 0.5')
                        .replace("duration = 2.0\n", "").replace("stop_time = 2.0", "stop_time = 4.0")
                        .replace("settle = 0.5", "settle = 1.0")
                        + "[grid]\nff_mode = [2]\nm_E = [2.4, 2.7, 3.3, 3.6]\n")
    s = sweep(closed_loop_fmu, study, tmp_path / "out", "--workers", "2", "--threads", "--no-figures")
    rows = [r for r in rows_of(s) if r["role"] == "study"]
    got = [r["attenuation_db"] for r in rows]
    want = [-20 * math.log10(abs(m - 3.0) / m) for m in (2.4, 2.7, 3.3, 3.6)]
    assert got == pytest.approx(want, abs=0.1)
    report("sweep unbalance error: attenuation " + ", ".join(f"{g:.2f}" for g in got) + " dB, analytic "
           + ", ".join(f"{w:.2f}" for w in want))


def test_invalid_parameters_are_recorded_as_failed_and_the_study_goes_on(closed_loop_fmu, md, tmp_path):
    study = write_study(tmp_path, HEAD + """
[grid]
el_T_s = [0.01, 0.0664]      # below T_c = 0.03: refused at ExitInitializationMode
m_E = [-1.0, 3.0]            # below the declared min 0: refused by fmi2SetReal
ff_mode = [1]
""")
    s = sweep(closed_loop_fmu, study, tmp_path / "out", "--workers", "1", "--threads", "--batch", "8")
    rows = rows_of(s)
    by = {(r["el_T_s"], r["m_E"], r["ff_mode"]): r for r in rows}
    assert s["failed"] == 6  # 3 of the 4 study runs and their 3 references
    for key in [(0.01, -1.0), (0.0664, -1.0)]:
        for mode in (0, 1):
            r = by[(*key, mode)]
            assert r["status"] == "failed" and math.isnan(r["rms_err_el"]) and math.isnan(r["attenuation_db"])
            assert "fmi2SetReal" in r["message"] and "m_E" in r["message"] and "outside [0, " in r["message"], r["message"]
    r = by[(0.01, 3.0, 1)]
    assert r["status"] == "failed"
    assert "fmi2ExitInitializationMode returned fmi2Error" in r["message"] and "T_s >= T_c" in r["message"], r["message"]
    ok = [r for r in rows if r["status"] == "ok"]
    assert [(r["el_T_s"], r["m_E"]) for r in ok] == [(0.0664, 3.0)] * 2
    # the instance that went through the errors (one worker, one batch) still runs exactly
    for o in ok:
        ser = serial_metrics(closed_loop_fmu, md, o, CHIRP_2S, 2.0, 0.5)
        assert o["rms_err_el"] == pytest.approx(ser["rms_err_el"], rel=1e-12)
    # a step the FMU cannot finish: a bristle stiffness of 1e12 N.m/rad on a 1e-9 kg.m2 axis, undamped,
    # at rtol 1e-12, drives the integrator's step below its minimum: fmi2Discard
    stiff = write_study(tmp_path, HEAD + "el_sigma_0 = 1e12\nel_sigma_1 = 0.0\nrtol = 1e-12\n"
                        "[grid]\nff_mode = [0]\nel_J = [1e-9, 0.0455]\n", "stiff")
    s2 = sweep(closed_loop_fmu, stiff, tmp_path / "out2", "--workers", "1", "--threads", "--batch", "2")
    discarded, fine = rows_of(s2)
    assert discarded["status"] == "failed" and "returned fmi2Discard" in discarded["message"], discarded["message"]
    assert "fmi2DoStep(t = 0.0" in discarded["message"] and "too small" in discarded["message"]
    assert fine["status"] == "ok" and fine["el_J"] == 0.0455
    report(f"sweep failures: {s['failed']} runs failed with the FMU's message, e.g. {r['message'][:90]}...; "
           f"a discarded step: {discarded['message'][:90]}...")


def test_resume_skips_finished_runs(closed_loop_fmu, tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    study = write_study(tmp_path, HEAD + "[grid]\nff_mode = [1, 3]\nel_K_i = [1400.0, 1600.0, 1800.0]\n")
    out = tmp_path / "out"
    first = sweep(closed_loop_fmu, study, out, "--workers", "1", "--threads", "--no-figures")
    assert (first["runs"], first["references"], first["executed"]) == (6, 3, 9)
    full = pq.read_table(first["results"])
    rows = full.to_pylist()
    # an interrupted study: the file holds 4 of the 9 simulations, one with a marked value
    part = rows[:4]
    part[0] = dict(part[0], peak_u_el=123.0)
    pq.write_table(pa.Table.from_pylist(part, schema=full.schema), first["results"])
    second = sweep(closed_loop_fmu, study, out, "--workers", "2", "--threads", "--no-figures")
    assert (second["executed"], second["skipped"]) == (5, 4)
    again = pq.read_table(second["results"]).to_pylist()
    assert again[0]["peak_u_el"] == 123.0, "a finished run was run again"
    strip = lambda r: {k: v for k, v in r.items() if k not in ("peak_u_el", "init_s", "loop_s", "metrics_s", "worker")}  # noqa: E731
    assert [strip(r) for r in again] == [strip(r) for r in rows]
    third = sweep(closed_loop_fmu, study, out, "--no-figures")
    assert (third["executed"], third["skipped"]) == (0, 9)
    # a results file of another FMU is not mixed in
    from _common import ExampleError
    meta = full.schema.metadata
    other = full.replace_schema_metadata({b"gimbal_sweep": meta[b"gimbal_sweep"].replace(b'"fmu_sha256": "', b'"fmu_sha256": "0')})
    pq.write_table(other, first["results"])
    with pytest.raises(ExampleError, match="holds results of another FMU.*--fresh"):
        sweep(closed_loop_fmu, study, out, "--no-figures")


def test_ctrl_c_keeps_the_finished_runs(closed_loop_fmu, tmp_path, monkeypatch):
    """A KeyboardInterrupt after two finished batches: the results file holds their runs, and the
    next start runs only the others."""
    import gimbal_sweep.cluster as cl
    run_all = cl.run_all

    def interrupted(client, plugin, batches, on_rows, progress, total):
        finished = []

        def on_rows_then_stop(rows):
            on_rows(rows)
            finished.append(len(rows))
            if len(finished) == 2:
                raise KeyboardInterrupt
        run_all(client, plugin, batches, on_rows_then_stop, progress, total)

    study = write_study(tmp_path, HEAD + "[grid]\nff_mode = [1, 2, 3]\nel_K_p = [120.0, 140.0]\n")
    out = tmp_path / "out"
    monkeypatch.setattr(cl, "run_all", interrupted)
    from _common import ExampleError
    with pytest.raises(ExampleError, match="interrupted: 4 of 8 simulations are in .*the same command resumes"):
        sweep(closed_loop_fmu, study, out, "--workers", "1", "--threads", "--batch", "2", "--no-figures")
    monkeypatch.setattr(cl, "run_all", run_all)
    import pyarrow.parquet as pq
    kept = pq.read_table(out / "study.parquet").to_pylist()
    assert len(kept) == 4 and all(r["status"] == "ok" for r in kept)
    s = sweep(closed_loop_fmu, study, out, "--workers", "1", "--threads", "--no-figures")
    assert (s["runs"] + s["references"], s["executed"], s["skipped"]) == (8, 4, 4)
    assert len(rows_of(s)) == 8


def test_checkpoints_are_spaced_by_their_own_cost(closed_loop_fmu, tmp_path, monkeypatch):
    """A rewrite of the results file costs in proportion to its rows, so the next waits for
    --checkpoint seconds and for 20 times the last one's duration. On the study's own clock (here
    a fake one that only the writes advance), with --checkpoint 0: instant rewrites follow every
    batch, and one that takes 1 s holds off the next for 20 s."""
    import time
    import types

    import gimbal_sweep.cli as cli
    from gimbal_sweep import results
    assert results.checkpoint_due(10.0, 0.1, 10.0)
    assert not results.checkpoint_due(9.9, 0.1, 10.0)
    assert not results.checkpoint_due(71.0, 3.6, 10.0) and results.checkpoint_due(72.0, 3.6, 10.0)
    assert results.checkpoint_due(0.0, 0.0, 0.0)
    write = results.write
    for took, rewrites in ((0.0, 4), (1.0, 1)):
        now, calls = [0.0], []
        clock = types.SimpleNamespace(**{n: getattr(time, n) for n in dir(time) if not n.startswith("_")})
        clock.monotonic = lambda now=now: now[0]
        monkeypatch.setattr(cli, "time", clock)

        def slow_write(path, rows, meta, took=took, now=now, calls=calls):
            calls.append(meta["complete"])
            now[0] += took
            write(path, rows, meta)
        monkeypatch.setattr(results, "write", slow_write)
        study = write_study(tmp_path, HEAD + "[grid]\nff_mode = [1, 2, 3]\nel_K_p = [120.0, 140.0]\n",
                            name=f"spaced{rewrites}")
        # 8 simulations in 4 batches of 2; then the final write
        sweep(closed_loop_fmu, study, tmp_path / f"out{rewrites}", "--workers", "1", "--threads",
              "--batch", "2", "--checkpoint", "0", "--no-figures")
        assert calls.count(False) == rewrites and calls[-1] is True, calls


def test_runs_of_a_failed_task_are_lost_and_run_again(closed_loop_fmu, tmp_path, monkeypatch):
    """A task that fails as a whole (here the runner raises; in real life a worker dies) records
    its runs as "lost" with the reason, the study goes on, and the next start runs them again."""
    from gimbal_sweep.runner import FmuRunner
    run = FmuRunner.run

    def broken(self, settings, scn):
        if settings.get("ff_mode") == 2:
            raise RuntimeError("worker on fire")
        return run(self, settings, scn)

    study = write_study(tmp_path, HEAD + "[grid]\nff_mode = [1, 2, 3]\n")
    monkeypatch.setattr(FmuRunner, "run", broken)
    s = sweep(closed_loop_fmu, study, tmp_path / "out", "--workers", "1", "--threads", "--batch", "1", "--no-figures")
    rows = {r["ff_mode"]: r for r in rows_of(s)}
    assert rows[2]["status"] == "lost" and "RuntimeError: worker on fire" in rows[2]["message"]
    assert rows[1]["status"] == rows[3]["status"] == rows[0]["status"] == "ok"
    monkeypatch.setattr(FmuRunner, "run", run)
    again = sweep(closed_loop_fmu, study, tmp_path / "out", "--workers", "1", "--threads", "--no-figures")
    assert (again["executed"], again["failed"]) == (1, 0)
    assert {r["ff_mode"]: r["status"] for r in rows_of(again)} == {0: "ok", 1: "ok", 2: "ok", 3: "ok"}


def test_progress_bar_counts_the_runs(closed_loop_fmu, tmp_path, capsys):
    """The console shows a tqdm bar over the simulations (sweep.py asks for it on a terminal)."""
    from gimbal_sweep import cluster as cl
    from gimbal_sweep import scenario as sc
    scn = sc.normalize({"kind": "chirp", "stop_time": 0.5, "settle": 0.0}, tmp_path)
    client, cluster = cl.connect(None, 1, threads=True)
    plugin = cl.FmuOnWorkers("progress", closed_loop_fmu.read_bytes(), scn)
    try:
        client.register_plugin(plugin, name=plugin.name)
        got = []
        batches = [[(f"k{i}", {"ff_mode": i % 4}, {}) for i in range(j, j + 3)] for j in (0, 3)]
        cl.run_all(client, plugin, batches, got.extend, progress=True, total=6)
    finally:
        client.unregister_worker_plugin(plugin.name)
        client.close()
        cluster.close()
    assert sorted(r["key"] for r in got) == [f"k{i}" for i in range(6)]
    assert "6/6" in capsys.readouterr().err


def test_plugin_removed_while_a_task_runs_frees_the_instance_after_it(closed_loop_fmu, tmp_path):
    """A cancelled study unregisters its plugin while a task may still run (the test above does):
    the busy instance must stay alive until its task returns it (it was freed under the running
    loop: a segmentation fault)."""
    from gimbal_sweep import scenario as sc
    from gimbal_sweep.cluster import FmuOnWorkers
    scn = sc.normalize({"kind": "chirp", "stop_time": 0.5, "settle": 0.0}, tmp_path)
    plugin = FmuOnWorkers("p", closed_loop_fmu.read_bytes(), scn)
    plugin.setup(None)
    busy = plugin.acquire()
    plugin.teardown(None)
    assert busy.c is not None and busy.run({"ff_mode": 1}, scn)["status"] == "ok"
    plugin.release(busy)
    assert busy.c is None and not Path(busy.dir).exists()
    with pytest.raises(RuntimeError, match="was removed from this worker"):
        plugin.acquire()


def test_equal_runs_share_a_simulation_and_keep_their_rows(closed_loop_fmu, tmp_path):
    """A Monte Carlo of choices draws the same configuration more than once: one simulation,
    one row per run."""
    study = write_study(tmp_path, HEAD + "[study]\nseed = 3\nsamples = 6\n"
                        "[random]\nff_mode = {dist = 'choice', values = [1, 2]}\n")
    s = sweep(closed_loop_fmu, study, tmp_path / "out", "--workers", "1", "--threads", "--no-figures")
    assert (s["runs"], s["references"], s["simulations"], s["executed"]) == (6, 1, 3, 3)
    rows = rows_of(s)
    drawn = np.random.default_rng(3).integers(0, 2, 6) + 1
    assert [r["run"] for r in rows] == [0, 1, 2, 3, 4, 5, None]
    assert [r["ff_mode"] for r in rows[:6]] == drawn.tolist()
    by_mode = {r["ff_mode"]: r["rms_err_el"] for r in rows[:6]}
    assert all(r["rms_err_el"] == by_mode[r["ff_mode"]] for r in rows[:6])


def test_feedforward_settings_leave_the_off_run_unchanged(closed_loop_fmu, md):
    """study.py runs one reference per configuration with the feedforward settings removed:
    with ff_mode 0 the FMU must not read them."""
    from gimbal_sweep.study import FEEDFORWARD_ONLY
    base = dict(PAPER_PARAMS, omega_el_ref=PAPER_OMEGA_EL_REF, ff_mode=0, u_max=26.0, omega_az_ref=0.0)
    names = {v.name for v in md.modelVariables}
    assert {"ff_el_A", "ff_el_B", "ff_tau_e", "ff_cutoff"} <= names
    values = {"ff_el_A": 1.0, "ff_el_B": -2.0, "ff_tau_e": 0.01, "ff_cutoff": 5.0, "ff_az_P_x0": 0.5,
              "ff_az_P_xc": -0.4, "ff_az_P_xs": 0.3, "ff_az_P_y": 0.2, "ff_az_tau_e": 0.01}
    assert set(values) == set(FEEDFORWARD_ONLY)
    changed = dict(base, **{k: v for k, v in values.items() if k in names})
    # the azimuth feedforward acts where the azimuth sees the carrier: tilt it so that it would
    changed["a_B_x"] = base["a_B_x"] = 1.0
    plain = serial_metrics(closed_loop_fmu, md, base, CHIRP_2S, 2.0, 0.5)
    assert serial_metrics(closed_loop_fmu, md, changed, CHIRP_2S, 2.0, 0.5) == plain


def test_csv_scenario_equals_the_same_signal_given_as_a_sine(closed_loop_fmu, tmp_path):
    t = np.arange(401) * 0.005
    a = 9.81 + 3.0 * np.sin(2 * np.pi * 4.0 * t)
    (tmp_path / "record.csv").write_text("# a 4 Hz sine sampled at the communication points\ntime,a_B_z\n"
                                         + "".join(f"{x!r},{y!r}\n" for x, y in zip(t.tolist(), a.tolist())))
    common = HEAD.split("[parameters]")[1]
    csv_study = write_study(tmp_path, "[scenario]\nkind = 'csv'\npath = 'record.csv'\nstop_time = 2.0\nsettle = 0.5\n"
                            "[parameters]" + common + "[grid]\nff_mode = [1]\n", "csv")
    sine_study = write_study(tmp_path, "[scenario]\nkind = 'sine'\namplitude = 3.0\nfrequency = 4.0\nstop_time = 2.0\n"
                             "settle = 0.5\n[parameters]" + common + "[grid]\nff_mode = [1]\n", "sine")
    a_csv = rows_of(sweep(closed_loop_fmu, csv_study, tmp_path / "c", "--workers", "1", "--threads", "--no-figures"))
    a_sine = rows_of(sweep(closed_loop_fmu, sine_study, tmp_path / "s", "--workers", "1", "--threads", "--no-figures"))
    for r1, r2 in zip(a_csv, a_sine):
        assert r1["status"] == r2["status"] == "ok"
        assert r1["rms_err_el"] == r2["rms_err_el"] and r1["attenuation_db"] == r2["attenuation_db"]
    assert a_csv[0]["scenario.csv_sha256"] and a_csv[0]["scenario.path"] == "record.csv"


def test_existing_scheduler_gets_the_package_and_the_fmu(closed_loop_fmu, tmp_path):
    """A cluster started on its own (dask scheduler + dask worker processes on the loopback, with
    examples/ not on their path, no shared folder with the FMU): the study uploads its package and
    ships the FMU's bytes, and leaves the cluster running without its plugin."""
    import json
    import subprocess
    import time

    from distributed import Client
    dask = Path(sys.executable).with_name("dask")
    sfile = tmp_path / "scheduler.json"
    env = {k: v for k, v in __import__("os").environ.items() if k != "PYTHONPATH"}
    procs = [subprocess.Popen([str(dask), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                               "--scheduler-file", str(sfile)], cwd=tmp_path, env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        for _ in range(300):
            if sfile.is_file() and sfile.stat().st_size:
                break
            time.sleep(0.1)
        address = json.loads(sfile.read_text())["address"]
        procs.append(subprocess.Popen([str(dask), "worker", address, "--nthreads", "1", "--nworkers", "1",
                                       "--no-dashboard", "--host", "127.0.0.1"], cwd=tmp_path, env=env,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        with Client(address, timeout="30s") as client:
            client.wait_for_workers(1, timeout=60)
        study = write_study(tmp_path, HEAD + "[grid]\nff_mode = [1, 2]\n")
        s = sweep(closed_loop_fmu, study, tmp_path / "out", "--scheduler", address, "--no-figures")
        assert (s["executed"], s["failed"], s["workers"]) == (3, 0, 1)
        assert all(r["status"] == "ok" and r["rms_err_el"] > 0 for r in rows_of(s))
        with Client(address, timeout="30s") as client:
            plugins = next(iter(client.run(lambda dask_worker: list(dask_worker.plugins)).values()))
            assert not [n for n in plugins if n.startswith("gimbal-sweep-")]
            # the package the worker ran is the uploaded one, not the copy installed in the venv
            where = next(iter(client.run(lambda: __import__("gimbal_sweep").__file__).values()))
            assert "gimbal_sweep.zip" in where, where
    finally:
        for p in reversed(procs):
            p.terminate()
            p.wait(timeout=30)


def test_benchmark_reports_where_the_time_goes(closed_loop_fmu, tmp_path):
    """examples/sweep_benchmark.py on a small study (its numbers are reported, never asserted)."""
    study = write_study(tmp_path, HEAD + "[grid]\nff_mode = [1, 2]\nff_el_A = [3.0, 3.4, 3.8]\n")
    import sweep_benchmark
    r = sweep_benchmark.main(["--study", str(study), "--fmu-dir", str(closed_loop_fmu.parent), "--out",
                              str(tmp_path / "bench"), "--repeats", "1", "--batches", "4", "--workers", "2",
                              "--simulate-fmu-runs", "2"])
    assert r["simulations"] == 7 and r["steps_per_run"] == 400  # 6 runs share one reference
    s = r["serial"]
    assert 0 < s["init_s"] + s["loop_s"] + s["metrics_s"] <= s["wall_s"] / 7 * 1.01
    b = r["dask"][4]["best"]
    assert b["failed"] == 0 and b["compute_s"] > 0 and b["own_mean_s"] > 0
    assert b["runs_per_s"] == pytest.approx(7 / b["compute_s"])
    text = (tmp_path / "bench" / "sweep_benchmark.txt").read_text()
    assert "Dask LocalCluster, 2 workers, batch 4" in text and "interpreted loop" in text
    assert "the interpreter's loop without fmi2DoStep" in text
    interpreted = r["serial_interpreted"]
    assert 0 < r["set_get_per_step_s"] < interpreted["loop_s"] / 400
    assert r["compiled_speedup"] == pytest.approx(interpreted["wall_s"] / s["wall_s"])


def test_compiled_loop_equals_simulate_fmu_to_the_bit(closed_loop_fmu, monkeypatch):
    """The runner's stepping loop (numba-compiled, stepping.py) makes simulate_fmu's calls in its
    order: the trace it hands to the metrics is simulate_fmu's result, bit for bit; and it runs the
    one signature compiled when the runner was made."""
    from fmpy import simulate_fmu
    from gimbal_sweep import runner as rn
    from gimbal_sweep import scenario as sc
    from gimbal_sweep import stepping
    traces = []
    metrics = rn.m.run_metrics
    monkeypatch.setattr(rn.m, "run_metrics", lambda t, trace, *a: traces.append(trace) or metrics(t, trace, *a))
    scn = sc.normalize({"kind": "chirp", "stop_time": 2.0, "duration": 2.0, "settle": 0.5}, Path("."))
    runner = rn.FmuRunner(closed_loop_fmu.read_bytes())
    try:
        compiled = list(stepping.run.signatures)
        settings = dict(PAPER_PARAMS, omega_el_ref=PAPER_OMEGA_EL_REF, ff_mode=2, m_E=3.2)
        for _ in range(2):  # the second run on the reset instance too
            assert runner.run(settings, scn)["status"] == "ok"
        assert stepping.run.signatures == compiled and len(compiled) == 1, stepping.run.signatures
    finally:
        runner.close()
    t = sc.times(scn)
    signals = np.array(list(zip(t, CHIRP_2S(t))), dtype=[("time", float), ("a_B_z", float)])
    res = simulate_fmu(str(closed_loop_fmu), stop_time=2.0, output_interval=0.005, input=signals,
                       start_values=settings, output=TRACE)
    want = np.column_stack([res[n] for n in TRACE])
    for got in traces:
        assert got.shape == want.shape == (401, 4) and np.array_equal(got, want), np.abs(got - want).max()


def test_compiled_loop_stops_at_a_refused_input_with_the_fmus_message(closed_loop_fmu):
    """A non-finite input in the middle of a run: the compiled loop stops at that fmi2SetReal and the
    run fails with the call, the time and what the FMU logged; the next run on the instance is fine."""
    from gimbal_sweep import fmi2
    from gimbal_sweep import scenario as sc
    from gimbal_sweep.runner import FmuRunner, RunFailed
    scn = sc.normalize({"kind": "sine", "stop_time": 0.5, "settle": 0.0}, Path("."))
    runner = FmuRunner(closed_loop_fmu.read_bytes())
    try:
        inst, runner.fresh = runner.instance, False  # used here by hand: the next run resets it
        inst.init(inputs={"a_B_z": 9.81}, stop=0.5)
        a = np.full((100, 1), 9.81)
        a[7] = math.nan
        with pytest.raises(RunFailed, match=r"fmi2SetReal of \['a_B_z'\] at t = 0\.035 returned fmi2Error") as e:
            inst.trace(np.arange(100) * 0.005, np.full(100, 0.005), ["a_B_z"], a, TRACE)
        assert "a_B_z" in str(e.value).split("Log:")[1], e.value
        # the steps before it were taken: the instance stands at t = 0.035
        assert inst.call("fmi2DoStep", 0.035, 0.005, 1) == fmi2.OK
        assert runner.run({"ff_mode": 1}, scn)["status"] == "ok"
    finally:
        runner.close()


def test_local_worker_processes_start_with_the_compiled_loop():
    """A LocalCluster's worker processes are forked from the forkserver that imported the package
    and compiled the stepping loop once (cluster.py): a worker has it before any task ran."""
    import multiprocessing
    from gimbal_sweep import cluster as cl
    if "forkserver" not in multiprocessing.get_all_start_methods():
        pytest.skip("this platform has no forkserver: the workers are spawned and import the loop themselves")

    def imported():
        import sys
        return sorted({"numba", "gimbal_sweep.stepping"} & set(sys.modules))

    client, cluster = cl.connect(None, 2, threads=False)
    try:
        got = client.run(imported)
    finally:
        client.close()
        cluster.close()
    assert list(got.values()) == [["gimbal_sweep.stepping", "numba"]] * 2, got


def test_study_files_are_checked_against_the_fmu(md, tmp_path):
    from gimbal_sweep import StudyError, study as st
    for text, message in [
        ("[parameters]\nel_Kp = 1.0\n", "el_Kp is not a variable of GimbalClosedLoop; did you mean el_K_p"),
        ("[grid]\nomega_el = [1.0]\n", "omega_el is an output"),
        ("[grid]\na_B_z = [9.81]\n", "a_B_z is driven by the scenario"),
        ("[grid]\nff_mode = [1.5]\n", "ff_mode is Integer: 1.5 is not a whole number"),
        ("[grid]\nscenario.frequency = [1.0]\n", "the 'chirp' scenario has no such field"),
        ("[random]\nm_E = {dist = 'normal', mean = 3.0}\n", "takes exactly mean, std"),
        ("[random]\nm_E = {dist = 'normal', mean = 3.0, std = 0.1}\n", r"needs \[study\] samples"),
        ("[scenario]\nkind = 'csv'\npath = 'missing.csv'\n", "missing.csv not found"),
        ("[grid]\nff_mode = [1]\n[figures]\nheatmap = ['ff_mode', 'm_E']\n", "'m_E' is not a \\[grid\\] axis"),
        ("[figures]\nmetric = 'rms'\n", "a metric is one of attenuation_db, rms_err_el"),
        ("[scenario]\nkind = 'sine'\n[grid]\nscenario.amplitude = ['8']\n", "scenario amplitude = '8': must be a finite number"),
    ]:
        with pytest.raises(StudyError, match=message):
            st.load(write_study(tmp_path, text), md)
    sizes = {}
    for f in sorted(STUDIES.glob("*.toml")):
        s = st.load(f, md)
        runs = s.runs()
        sizes[f.stem] = (len(runs), len(s.simulations(runs)) - len(runs))
    assert sizes == {"ab_error_grid": (1000, 1), "identification_mc": (100000, 1), "measured_vibration": (12, 4),
                     "plant_tolerance_mc": (200, 200), "unbalance_vs_frequency": (147, 49)}
