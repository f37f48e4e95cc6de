"""The results file: one Parquet row per simulation, rewritten as runs finish, read back to resume.

Columns: run (position in the study; empty for a reference-only row), key (runs with equal
settings and scenario share a key and one simulation, each keeps its row), role ("study" or
"reference": a feedforward-off run that only serves attenuation), status ("ok"; "failed": the
FMU refused the run; "lost": its task failed, a worker died for instance), message (what the FMU
or the failed task said), attenuation_db, the metrics (metrics.py), reference (the key of its
feedforward-off run), the full parameter set (every parameter and constant input of the FMU, then
`scenario.FIELD`), and timings on the worker: init_s (reset to ExitInitializationMode), loop_s
(the stepping loop), metrics_s, plus worker and instantiations (instances that worker made).

Parquet (pyarrow) rather than CSV: typed columns (ints stay ints, booleans booleans, NaN and
empty cells distinct), the file's metadata carries the FMU's SHA-256 for resume, and pandas,
polars, DuckDB or Spark read it as it is.

A Parquet file is only valid once complete, so it cannot be appended to: the study rewrites the
whole file (to a temporary name, then os.replace, atomically) every --checkpoint seconds and at the
end, also when interrupted (Ctrl-C). A rewrite's cost grows with the rows (3.6 s of the client's
CPU at 10^5 rows of this FMU's 173 columns), so checkpoints are also spaced by CHECKPOINT_SPACING
times the last one's duration (checkpoint_due): at most a twentieth of the client's time, however
large the study. A study killed outright loses at most the runs since the last checkpoint. Resume: the rows of an existing file whose key the study still has are taken as done,
except "lost" ones, which run again (a "failed" run would fail again: the FMU refused it).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

from . import StudyError
from . import metrics as m

RESULT_FIELDS = ("status", "message", *m.COLUMNS, "init_s", "loop_s", "metrics_s", "worker", "instantiations")
META_KEY = b"gimbal_sweep"
LOST = "lost"  # the task of the run failed (cluster.py): run again on resume
CHECKPOINT_SPACING = 20.0  # the least wait after a checkpoint, in multiples of its duration


def checkpoint_due(since_last: float, last_took: float, interval: float) -> bool:
    """Whether to rewrite the results file `since_last` seconds after the last checkpoint ended,
    which took `last_took` seconds: `interval` (--checkpoint) seconds after it at the earliest, and
    no sooner than CHECKPOINT_SPACING times its duration, so that the client goes on gathering
    results (on a 10^5-run study, every 72 s rather than every 10)."""
    return since_last >= max(interval, CHECKPOINT_SPACING * last_took)


def read(path: Path, fmu_sha256: str) -> dict[str, dict]:
    """key -> result fields of the rows of an existing results file (empty if there is none)."""
    import pyarrow.parquet as pq
    path = Path(path)
    if not path.is_file():
        return {}
    try:
        table = pq.read_table(path)
    except Exception as e:
        raise StudyError(f"{path} is not a readable Parquet file ({e}); delete it or pass --fresh") from e
    meta = json.loads((table.schema.metadata or {}).get(META_KEY, b"{}"))
    if meta.get("fmu_sha256") != fmu_sha256:
        raise StudyError(f"{path} holds results of another FMU (SHA-256 {meta.get('fmu_sha256')}, this one "
                         f"{fmu_sha256}); pass --fresh to start over or --out elsewhere to keep them")
    rows = table.to_pylist()
    return {r["key"]: {k: r.get(k) for k in RESULT_FIELDS} for r in rows if r.get("status") != LOST}


def table_rows(study, runs: list, sims: dict, done: dict[str, dict]) -> list[dict]:
    """The rows of the finished simulations: one per study run, in study order, then the
    references that are no study run."""
    run_keys = {r.key for r in runs}
    order = list(runs) + sorted((r for k, r in sims.items() if k not in run_keys), key=lambda r: r.key)
    rows = []
    for run in order:
        if run.key not in done:
            continue
        res = done[run.key]
        ref = done.get(run.reference)
        att = math.nan
        if res["status"] == "ok" and ref is not None and ref["status"] == "ok":
            att = m.attenuation_db(ref["rms_err_el"], res["rms_err_el"])
        rows.append({"run": run.index, "key": run.key, "role": "study" if run.index is not None else "reference",
                     "status": res["status"], "message": res.get("message") or "", "attenuation_db": att,
                     **{k: _num(res.get(k)) for k in m.COLUMNS}, "reference": run.reference,
                     **study.parameter_columns(run),
                     **{k: res.get(k) for k in ("init_s", "loop_s", "metrics_s", "worker", "instantiations")}})
    return rows


def _num(x):
    return math.nan if x is None else x


def write(path: Path, rows: list[dict], meta: dict) -> None:
    """All rows to path, atomically."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if rows:
        cols = {k: [r.get(k) for r in rows] for k in rows[0]}
        table = pa.table({k: pa.array(v) for k, v in cols.items()})
    else:
        table = pa.table({"key": pa.array([], pa.string())})
    table = table.replace_schema_metadata({META_KEY: json.dumps(meta).encode()})
    tmp = path.with_name(path.name + ".tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)
