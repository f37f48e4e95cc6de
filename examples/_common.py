"""Shared helpers of the paper-reproduction examples (not an example itself).

Every example has `main(argv=None) -> dict` (its key numbers) and raises ExampleError with a
clear message on failure; run as a script, `run_main` turns that into exit code 1. The paper's
experiment, where the FMUs are and the error type come from the gimbal_sweep package beside
this file (`pip install examples/`; tests/run installs it into .venv).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

try:
    from gimbal_sweep import ExampleError, fmus, run_main  # noqa: F401
    from gimbal_sweep.figures import pyplot, save  # noqa: F401
    from gimbal_sweep.scenario import PAPER_OMEGA_EL_REF as OMEGA_EL_REF  # noqa: F401
    from gimbal_sweep.scenario import PAPER_PARAMS, chirp, chirp_frequency, chirp_time  # noqa: F401
except ImportError as e:  # pragma: no cover - the message is the point
    sys.exit(f"error: the gimbal_sweep package is not installed ({e}): `.venv/bin/pip install "
             "--no-deps -e examples/` from the repository root (tests/run does it)")

REPO_ROOT = Path(__file__).resolve().parent.parent
# Where build-fmu wrote the FMUs (gimbal_sweep.fmus: GIMBAL_FMU_DIR, else cargo's target dir).
DEFAULT_FMU_DIR = fmus.fmu_dir()
DEFAULT_OUT = REPO_ROOT / "target" / "examples"

SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"


def check(condition: bool, message: str) -> None:
    if not condition:
        raise ExampleError(message)


def arg_parser(description: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--out", type=Path, default=DEFAULT_OUT,
                   help=f"folder for figures and tables (default: {DEFAULT_OUT.relative_to(REPO_ROOT)}/)")
    p.add_argument("--fmu-dir", type=Path, default=DEFAULT_FMU_DIR,
                   help="folder with GimbalPlant.fmu, GimbalController.fmu, GimbalClosedLoop.fmu "
                        f"(default: {DEFAULT_FMU_DIR}/)")
    return p


def out_dir(args) -> Path:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    return out


def fmu_file(args, name: str) -> str:
    return str(fmus.fmu_file(args.fmu_dir, name))


def start_values(model_description) -> dict:
    """name -> start value (float / int / bool) of every variable that has one."""
    out = {}
    for v in model_description.modelVariables:
        if v.start is None:
            continue
        if v.type == "Real":
            out[v.name] = float(v.start)
        elif v.type == "Integer":
            out[v.name] = int(v.start)
        elif v.type == "Boolean":
            out[v.name] = str(v.start).lower() in ("true", "1")
        else:
            out[v.name] = v.start
    return out


def names(model_description, causality: str) -> list[str]:
    return [v.name for v in model_description.modelVariables if v.causality == causality]


def true_unbalance(sv: dict) -> tuple[float, float]:
    """Eq 17 coefficients of the plant (erratum of eqs 18-19): A = m_E g r_Ez R/k_t, B = m_E g r_Ex R/k_t."""
    s = sv["m_E"] * sv["g"] * sv["el_R"] / sv["el_k_t"]
    return s * sv["r_E_z"], s * sv["r_E_x"]


def input_signals(model_description, t, **signals) -> np.ndarray:
    """fmpy input array with every input of the FMU: the given signals (arrays or constants),
    the others at their start value (so fmpy has nothing to warn about)."""
    sv = start_values(model_description)
    cols = [("time", np.float64)] + [(n, np.float64) for n in names(model_description, "input")]
    arr = np.zeros(len(t), dtype=cols)
    arr["time"] = t
    for n, _ in cols[1:]:
        arr[n] = signals.pop(n, sv.get(n, 0.0))
    if signals:
        raise ExampleError(f"not inputs of {model_description.modelName}: {sorted(signals)}")
    return arr


def load_params(path: Path) -> dict:
    """Parameter values from a JSON file ({"ff_el_A": ..}, or {"parameters": {..}}) or an SSP .ssv file."""
    path = Path(path)
    if not path.is_file():
        raise ExampleError(f"parameter file {path} not found (examples/identify_unbalance.py writes one)")
    if path.suffix == ".ssv":
        return read_ssv(path)
    data = json.loads(path.read_text())
    return dict(data.get("parameters", data))


def write_ssv(path: Path, params: dict, name: str, comment: str = "") -> None:
    """An SSP 1.0 parameter values file: ssv:ParameterSet/ssv:Parameters/ssv:Parameter."""
    ET.register_namespace("ssv", SSV_NS)
    q = lambda tag: f"{{{SSV_NS}}}{tag}"  # noqa: E731
    root = ET.Element(q("ParameterSet"), {"version": "1.0", "name": name})
    plist = ET.SubElement(root, q("Parameters"))
    for k, v in params.items():
        p = ET.SubElement(plist, q("Parameter"), {"name": k})
        if isinstance(v, bool):
            ET.SubElement(p, q("Boolean"), {"value": "true" if v else "false"})
        elif isinstance(v, int):
            ET.SubElement(p, q("Integer"), {"value": str(v)})
        else:
            ET.SubElement(p, q("Real"), {"value": repr(float(v))})
    ET.indent(root)
    text = ET.tostring(root, encoding="unicode")
    if comment:
        text = text.replace(">", f">\n  <!-- {comment} -->", 1)
    Path(path).write_text('<?xml version="1.0" encoding="UTF-8"?>\n' + text + "\n")


def read_ssv(path: Path) -> dict:
    """Read (and schema-validate) an .ssv with fmpy.ssp.ssd.read_ssv; name -> typed value."""
    from fmpy.ssp.ssd import read_ssv as fmpy_read_ssv
    ps = fmpy_read_ssv(str(path), validate=True)
    out = {}
    for p in ps.parameters:
        if p.type == "Real":
            out[p.name] = float(p.value)
        elif p.type == "Integer":
            out[p.name] = int(p.value)
        elif p.type == "Boolean":
            out[p.name] = p.value in ("true", "1")
        else:
            out[p.name] = p.value
    return out


def write_table(path_base: Path, header: list[str], rows: list[list], fmt: dict | None = None,
                title: str = "") -> str:
    """Write rows as CSV (full precision) and as an aligned text table; return the text."""
    import csv
    fmt = fmt or {}
    with open(f"{path_base}.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)
    cells = [[(fmt[h].format(v) if h in fmt else str(v)) for h, v in zip(header, r)] for r in rows]
    widths = [max(len(h), *(len(c[i]) for c in cells)) if cells else len(h) for i, h in enumerate(header)]
    line = lambda cs: "  ".join(c.ljust(wd) for c, wd in zip(cs, widths)).rstrip()  # noqa: E731
    text = "\n".join(([title] if title else []) + [line(header), line(["-" * wd for wd in widths])]
                     + [line(c) for c in cells]) + "\n"
    Path(f"{path_base}.txt").write_text(text)
    print(f"wrote {path_base}.csv, {path_base}.txt")
    return text


def machine() -> str:
    model = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} logical cores"
