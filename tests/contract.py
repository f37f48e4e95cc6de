"""The interface contract, fmu/CONTRACT.md, as the tests read it.

The document's variable table (between its `<!-- variables -->` markers) has one row per name:
value reference, type, unit, description, and one column per FMU (its letter in the legend above
the table) with the name's causality, variability and start value in that FMU, or nothing where
the FMU lacks the name. tests/test_contract.py checks every built FMU, FMI 2.0 and FMI 3.0,
against it in both directions; test_packaging.py's contract check reads CONTRACT from it.

    python tests/contract.py --write     rewrite the table from the FMUs in GIMBAL_FMU_DIR

(for a deliberate change of the interface: the diff of fmu/CONTRACT.md is the change to review).

The paper's default values (Table I, the unbalance, the controller) are written out here by hand,
independently of the FMUs and of the document, and checked against both.
"""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass
from pathlib import Path

CONTRACT_MD = Path(__file__).resolve().parent.parent / "fmu" / "CONTRACT.md"
BEGIN, END = "<!-- variables -->", "<!-- end of variables -->"

# Table I (elevation); both axes get these defaults except az_J = 0.08.
TABLE_I = {"J": 0.0455, "k_t": 0.284, "k_e": 0.284, "R": 16.5, "L": 6.3e-3, "T_c": 0.03, "T_s": 0.0664,
           "omega_s": 0.05, "sigma_0": 328.0, "sigma_1": 2.97, "sigma_2": 0.0644}
PAPER_DEFAULTS = {
    **{f"{axis}_{p}": v for axis in ("az", "el") for p, v in TABLE_I.items()}, "az_J": 0.08,
    "m_E": 3.0, "r_E_x": 1e-3, "r_E_y": 0.0, "r_E_z": 2e-3, "m_A": 5.0, "r_A_x": 0.0, "r_A_y": 0.0,
    "r_A_z": 0.0, "g": 9.81, "T_sample": 0.005, "u_max": 26.0,
}

# The FMI 3.0 type of each FMI 2.0 type the FMUs use.
FMI3_TYPE = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}


@dataclass(frozen=True)
class Role:
    """What a name is in one FMU."""
    causality: str
    variability: str
    start: str | None


@dataclass(frozen=True)
class Row:
    name: str
    vr: int
    type: str
    unit: str | None
    description: str
    roles: dict  # FMU name -> Role


def _cell(role: Role | None) -> str:
    if role is None:
        return ""
    default = "continuous" if role.causality in ("input", "output", "local") else None
    text = role.causality if role.variability == default else f"{role.causality} {role.variability}"
    return text + (f" ({role.start})" if role.start is not None else "")


_CELL = re.compile(r"^(\w+)(?: (\w+))?(?: \((.*)\))?$")


def _role(cell: str) -> Role | None:
    cell = cell.strip()
    if not cell:
        return None
    m = _CELL.match(cell)
    if not m:
        raise ValueError(f"{CONTRACT_MD}: cannot read the cell {cell!r} (causality [variability] [(start)])")
    causality, variability, start = m.groups()
    return Role(causality, variability or "continuous", start)


def _cells(line: str) -> list[str]:
    return [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", line.strip().strip("|"))]


def read(text: str | None = None) -> tuple[dict[str, str], list[Row]]:
    """(legend: letter -> FMU name, rows) of the document's variable table."""
    text = CONTRACT_MD.read_text(encoding="utf-8") if text is None else text
    if BEGIN not in text or END not in text:
        raise ValueError(f"{CONTRACT_MD} has no {BEGIN} ... {END} section")
    lines = [ln for ln in text.split(BEGIN, 1)[1].split(END, 1)[0].splitlines() if ln.startswith("|")]
    legend_lines = [ln for ln in lines if re.match(r"\|\s*[A-Z]\s*\|\s*`\w+`\s*\|", ln)]
    legend = {c[0]: c[1].strip("`") for c in map(_cells, legend_lines)}
    header_i = next(i for i, ln in enumerate(lines) if _cells(ln)[0] == "name")
    header = _cells(lines[header_i])
    fixed = ["name", "VR", "type", "unit"]
    if header[:4] != fixed or header[-1] != "description" or set(header[4:-1]) != set(legend):
        raise ValueError(f"{CONTRACT_MD}: the table's header {header} should be {fixed}, one column per "
                         f"FMU of the legend {legend}, description")
    rows = []
    for ln in lines[header_i + 2:]:
        c = _cells(ln)
        roles = {legend[letter]: r for letter, cell in zip(header[4:-1], c[4:-1]) if (r := _role(cell))}
        rows.append(Row(c[0].strip("`"), int(c[1]), c[2], c[3] or None, c[-1], roles))
    return legend, rows


def contract() -> dict[str, dict[str, tuple]]:
    """FMU name -> {variable: (causality, type, unit, start)}, from the document."""
    _, rows = read()
    out: dict[str, dict[str, tuple]] = {}
    for r in rows:
        for fmu, role in r.roles.items():
            out.setdefault(fmu, {})[r.name] = (role.causality, r.type, r.unit, typed(r.type, role.start))
    return out


def typed(type_: str, start: str | None):
    """A start value of the document as a Python value of its FMI type."""
    if start is None:
        return None
    return {"Real": float, "Integer": int, "Boolean": lambda s: s == "true"}[type_](start)


def variability(fmu_name: str, name: str) -> str | None:
    """The variability the document gives the name in that FMU (None if it lacks the name)."""
    for r in read()[1]:
        if r.name == name and fmu_name in r.roles:
            return r.roles[fmu_name].variability
    return None


CONTRACT = contract()


def expected_variability(fmu_name: str, name: str) -> str | None:
    return variability(fmu_name, name)


def default_ff_coefficients():
    """A = m_E g r_Ez R / k_t, B = m_E g r_Ex R / k_t for the paper's default unbalance (the
    erratum of eqs 18-19)."""
    d = PAPER_DEFAULTS
    s = d["m_E"] * d["g"] * d["el_R"] / d["el_k_t"]
    return s * d["r_E_z"], s * d["r_E_x"]


# --------------------------------------------------------------------------- the table from the FMUs

def rows_of(mds: dict) -> list[Row]:
    """The table's rows from FMI 2.0 model descriptions (FMU name -> fmpy ModelDescription)."""
    by_name: dict[str, dict] = {}
    for fmu, md in mds.items():
        for v in md.modelVariables:
            by_name.setdefault(v.name, {})[fmu] = v
    rows = []
    for name, per in by_name.items():
        first = next(iter(per.values()))
        unit = first.unit or (getattr(first.declaredType, "unit", None) if first.declaredType else None)
        roles = {fmu: Role(v.causality, v.variability, None if v.start is None else str(v.start))
                 for fmu, v in per.items()}
        rows.append(Row(name, first.valueReference, first.type, unit, first.description or "", roles))
    return sorted(rows, key=lambda r: (r.vr, r.name))


def table(legend: dict[str, str], rows: list[Row]) -> str:
    letters = list(legend)
    lines = ["| letter | FMU |", "|---|---|"] + [f"| {k} | `{v}` |" for k, v in legend.items()] + [""]
    lines += ["| name | VR | type | unit | " + " | ".join(letters) + " | description |",
              "|---|---:|---|---|" + "---|" * len(letters) + "---|"]
    for r in rows:
        cells = [f"`{r.name}`", str(r.vr), r.type, r.unit or ""] + [_cell(r.roles.get(legend[k])) for k in letters]
        lines.append("| " + " | ".join(cells + [r.description.replace("|", "\\|")]) + " |")
    return "\n".join(lines)


def write(fmu_dir: Path) -> None:
    """Rewrite the document's table from the FMI 2.0 FMUs of fmu_dir (the legend's FMUs, then
    any other built one under the next free letter)."""
    from fmpy import read_model_description

    legend, _ = read()
    built = sorted(p.stem for p in Path(fmu_dir).glob("*.fmu"))
    for name in built:
        if name not in legend.values():
            legend[next(chr(c) for c in range(ord("A"), ord("Z") + 1) if chr(c) not in legend)] = name
    legend = {k: v for k, v in legend.items() if v in built}
    mds = {name: read_model_description(str(Path(fmu_dir) / f"{name}.fmu")) for name in legend.values()}
    text = CONTRACT_MD.read_text(encoding="utf-8")
    head, rest = text.split(BEGIN, 1)
    CONTRACT_MD.write_text(f"{head}{BEGIN}\n{table(legend, rows_of(mds))}\n{END}{rest.split(END, 1)[1]}",
                           encoding="utf-8")


# The 34 functions of the FMI 2.0 Co-Simulation interface (fmi2Functions.h).
FMI2_COMMON = [
    "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2Instantiate",
    "fmi2FreeInstance", "fmi2SetupExperiment", "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2Reset", "fmi2GetReal", "fmi2GetInteger",
    "fmi2GetBoolean", "fmi2GetString", "fmi2SetReal", "fmi2SetInteger", "fmi2SetBoolean",
    "fmi2SetString", "fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
]
FMI2_CS = [
    "fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives", "fmi2DoStep", "fmi2CancelStep",
    "fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus", "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
]
FMI2_CS_FUNCTIONS = FMI2_COMMON + FMI2_CS
assert len(FMI2_CS_FUNCTIONS) == 34 and len(set(FMI2_CS_FUNCTIONS)) == 34

ALLOWED_NEEDED = {"libc.so.6", "libm.so.6", "libgcc_s.so.1", "ld-linux-x86-64.so.2",
                  "libpthread.so.0", "libdl.so.2"}


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit(__doc__)
    from fmu_helpers import FMU_DIR
    write(FMU_DIR)
    print(f"wrote the variable table of {CONTRACT_MD} from {FMU_DIR}")
