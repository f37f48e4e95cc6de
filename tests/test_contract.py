"""fmu/CONTRACT.md against the built FMUs, FMI 2.0 and FMI 3.0, in both directions: every
variable of every FMU is in the document's table with its value reference, type, unit, causality,
variability and start value, and every name the table gives an FMU is in that FMU. The paper's
default values (written out in contract.py) are the table's, hence the FMUs'.

After a deliberate change of the interface, `python tests/contract.py --write` rewrites the table
from the FMUs; the diff of fmu/CONTRACT.md is then the change to review.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
import zipfile

import pytest

from contract import FMI3_TYPE, PAPER_DEFAULTS, Role, read
from fmu_helpers import FMU_DIR, FMU_NAMES

LEGEND, ROWS = read()
FIX = "if the change is deliberate, `python tests/contract.py --write` rewrites the table from the FMUs"


def _variables(path, fmi3: bool) -> dict[str, tuple]:
    """name -> (vr, type, unit, Role, description) from the FMU's modelDescription.xml."""
    with zipfile.ZipFile(path) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    out = {}
    for sv in root.find("ModelVariables"):
        typed = sv if fmi3 else sv[0]
        causality = sv.get("causality", "local")
        if fmi3 and causality == "independent":
            continue
        role = Role(causality, sv.get("variability", "continuous"), typed.get("start"))
        out[sv.get("name")] = (int(sv.get("valueReference")), typed.tag, typed.get("unit"), role,
                               sv.get("description") or "")
    return out


def _same_start(a: str | None, b: str | None) -> bool:
    if a is None or b is None or a == b:
        return a == b
    try:
        return math.isclose(float(a), float(b), rel_tol=1e-15, abs_tol=0.0)
    except ValueError:
        return False


def _problems(fmu: str, variables: dict, type_of) -> list[str]:
    problems = []
    rows = {r.name: r for r in ROWS}
    for name, (vr, typ, unit, role, _) in variables.items():
        r = rows.get(name)
        if r is None:
            problems.append(f"{name}: not in the table")
            continue
        if fmu not in r.roles:
            problems.append(f"{name}: the table does not give it to {fmu}")
            continue
        want = r.roles[fmu]
        for what, got, exp in [("value reference", vr, r.vr), ("type", typ, type_of(r.type)), ("unit", unit, r.unit),
                               ("causality", role.causality, want.causality),
                               ("variability", role.variability, want.variability)]:
            if got != exp:
                problems.append(f"{name}: {what} {got!r}, the table says {exp!r}")
        if not _same_start(role.start, want.start):
            problems.append(f"{name}: start {role.start!r}, the table says {want.start!r}")
    for r in ROWS:
        if fmu in r.roles and r.name not in variables:
            problems.append(f"{r.name}: in the table for {fmu}, missing in the FMU")
    return problems


def test_the_table_names_every_built_fmu():
    built2 = set(FMU_NAMES)
    built3 = {p.stem for p in (FMU_DIR / "fmi3").glob("*.fmu")}
    assert set(LEGEND.values()) == built2, (
        f"fmu/CONTRACT.md's legend {sorted(LEGEND.values())} differs from the FMI 2.0 FMUs built in {FMU_DIR}: "
        f"{sorted(built2)}; {FIX}")
    assert built3 <= built2, f"FMI 3.0 FMUs without an FMI 2.0 twin: {sorted(built3 - built2)}"
    assert len(ROWS) == len({r.name for r in ROWS}) == len({r.vr for r in ROWS}), \
        "fmu/CONTRACT.md has a name or a value reference twice"


@pytest.mark.parametrize("name", FMU_NAMES)
def test_fmi2_variables_are_the_tables(name):
    problems = _problems(name, _variables(FMU_DIR / f"{name}.fmu", fmi3=False), lambda t: t)
    assert not problems, f"{name} (FMI 2.0) and fmu/CONTRACT.md differ ({FIX}):\n  " + "\n  ".join(problems)


@pytest.mark.parametrize("name", FMU_NAMES)
def test_fmi3_variables_are_the_tables(name):
    path = FMU_DIR / "fmi3" / f"{name}.fmu"
    if not path.is_file():
        pytest.fail(f"{path} missing: `cargo run --release -p build-fmu` builds both standards", pytrace=False)
    problems = _problems(name, _variables(path, fmi3=True), FMI3_TYPE.get)
    assert not problems, f"{name} (FMI 3.0) and fmu/CONTRACT.md differ ({FIX}):\n  " + "\n  ".join(problems)


def test_descriptions_are_an_fmus():
    """A row's description is what one of the FMUs that have the name says (FMI 2.0 and 3.0 alike)."""
    said: dict[str, set] = {}
    for name in FMU_NAMES:
        for fmi3, path in ((False, FMU_DIR / f"{name}.fmu"), (True, FMU_DIR / "fmi3" / f"{name}.fmu")):
            if path.is_file():
                for var, (*_, description) in _variables(path, fmi3).items():
                    said.setdefault(var, set()).add(description)
    stale = [f"{r.name}: {r.description!r}, the FMUs say {sorted(said.get(r.name, ()))}"
             for r in ROWS if r.description not in said.get(r.name, ())]
    assert not stale, f"descriptions in fmu/CONTRACT.md no FMU gives ({FIX}):\n  " + "\n  ".join(stale)


def test_defaults_are_the_papers():
    """Table I for both axes (az_J = 0.08), the default unbalance, g, T_sample and u_max."""
    rows = {r.name: r for r in ROWS}
    wrong = []
    for name, value in PAPER_DEFAULTS.items():
        if name not in rows:
            wrong.append(f"{name}: not in the table")
            continue
        for fmu, role in rows[name].roles.items():
            if role.start is None or float(role.start) != value:
                wrong.append(f"{name} in {fmu}: start {role.start}, the paper's default is {value!r}")
    assert not wrong, "fmu/CONTRACT.md departs from the paper's defaults:\n  " + "\n  ".join(wrong)
