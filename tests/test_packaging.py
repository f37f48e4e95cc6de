"""Packaging, binary and modelDescription checks for each FMU,
and the contract check: every name of fmu/CONTRACT.md exists with its causality, type and unit."""

from __future__ import annotations

import math
import re
import subprocess
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu

from contract import ALLOWED_NEEDED, CONTRACT, FMI2_CS_FUNCTIONS, default_ff_coefficients, expected_variability
from fmu_helpers import FMU_NAMES, fmutool_exe


def _md_root(info):
    return ET.parse(info.unzipdir / "modelDescription.xml").getroot()


def test_validate_fmu_reports_no_problems(fmu):
    problems = validate_fmu(str(fmu.path))
    assert problems == [], f"fmpy.validation.validate_fmu({fmu.path.name}) found:\n" + "\n".join(map(str, problems))


def test_fmutool_check_reports_no_problem(fmu):
    proc = subprocess.run([fmutool_exe(), "-input", str(fmu.path), "-check"], capture_output=True, text=True,
                          timeout=120, stdin=subprocess.DEVNULL)
    out = proc.stdout + proc.stderr
    bad = [ln for ln in out.splitlines() if re.match(r"\s*(ERROR|CRITICAL|FATAL|WARNING)\b", ln)]
    assert proc.returncode == 0, f"fmutool -check exited {proc.returncode} (7 = non-compliant):\n{out}"
    assert not bad, "fmutool -check logged problems:\n" + "\n".join(bad)
    assert "compliant with FMI-2.0" in out, f"fmutool did not confirm XSD compliance:\n{out}"
    assert "No semantic error" in out, f"fmutool did not confirm semantic compliance:\n{out}"


def test_binary_at_standard_path(fmu):
    assert fmu.model_identifier == fmu.name, \
        f"modelIdentifier {fmu.model_identifier!r} should equal the FMU file name {fmu.name!r}"
    assert fmu.binary.is_file(), f"binaries/linux64/{fmu.model_identifier}.so missing in {fmu.path.name}"
    names = zipfile.ZipFile(fmu.path).namelist()
    assert not any(re.search(r"binaries/linux64/lib[^/]*\.so$", n) for n in names), \
        f"a 'lib'-prefixed binary is in the FMU: {names}"


# The ten functions only Model Exchange has (FMI 2.0 fmi2FunctionTypes.h).
FMI2_ME_ONLY = [
    "fmi2EnterEventMode", "fmi2NewDiscreteStates", "fmi2EnterContinuousTimeMode", "fmi2CompletedIntegratorStep",
    "fmi2SetTime", "fmi2SetContinuousStates", "fmi2GetDerivatives", "fmi2GetEventIndicators",
    "fmi2GetContinuousStates", "fmi2GetNominalsOfContinuousStates",
]


def test_exports_exactly_the_fmi2_functions(fmu):
    """One library serves all three FMUs and every FMU declares Model Exchange, so the library
    exports the 34 CS functions plus the 10 ME-only ones (44) in every FMU: "every function the
    declared interface types need", nothing beyond the FMI 2.0 API."""
    proc = subprocess.run(["nm", "-D", "--defined-only", str(fmu.binary)], capture_output=True, text=True, check=True)
    exported = set()
    for line in proc.stdout.splitlines():
        parts = line.split()
        if len(parts) >= 3 and parts[1] in "TtWwDdBbRrVvi":
            exported.add(parts[2].split("@")[0])
    expected = set(FMI2_CS_FUNCTIONS) | set(FMI2_ME_ONLY)
    assert len(expected) == 44
    missing = sorted(expected - exported)
    extra = sorted(exported - expected)
    assert not missing, f"{fmu.binary.name} does not export {missing}"
    assert not extra, f"{fmu.binary.name} exports symbols beyond the FMI 2.0 CS + ME API: {extra[:30]}"
    # Model Exchange wherever there are continuous states (ModelStructure/Derivatives) or a
    # sampled controller inside (T_sample: its samples are time events); the controller alone
    # has no continuous states.
    has_me = fmu.md.modelExchange is not None
    has_states = _md_root(fmu).find("ModelStructure/Derivatives") is not None
    sampled = "T_sample" in fmu.vars
    assert has_me == (has_states or sampled), \
        f"{fmu.name}: ModelExchange declared = {has_me}, continuous states = {has_states}"
    assert has_states == ("omega_el_0" in fmu.vars), f"{fmu.name}: continuous states = {has_states}"


def test_needed_libraries_are_only_the_c_runtime(fmu):
    proc = subprocess.run(["readelf", "-d", str(fmu.binary)], capture_output=True, text=True, check=True)
    needed = re.findall(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]", proc.stdout)
    assert needed, f"readelf found no NEEDED entries at all in {fmu.binary.name}:\n{proc.stdout}"
    assert set(needed) <= ALLOWED_NEEDED, \
        f"{fmu.binary.name} needs {sorted(set(needed) - ALLOWED_NEEDED)} beyond {sorted(ALLOWED_NEEDED)}"


GLIBC_BASELINE = (2, 28)  # manylinux_2_28: RHEL 8, Debian 10, Ubuntu 20.04 (2.31) and newer


def _glibc_versions(binary) -> dict[tuple, set]:
    proc = subprocess.run(["objdump", "-T", str(binary)], capture_output=True, text=True, check=True)
    found: dict[tuple, set] = {}
    for line in proc.stdout.splitlines():
        m = re.search(r"GLIBC_(\d+(?:\.\d+)+)\)?\s+(\S+)\s*$", line)
        if m:
            found.setdefault(tuple(int(x) for x in m.group(1).split(".")), set()).add(m.group(2))
    return found


def test_glibc_symbol_versions_are_portable(fmu):
    """tests/run builds with `build-fmu --glibc 2.28` (cargo-zigbuild), so the binary loads on
    RHEL 8 / Ubuntu 20.04 and newer."""
    found = _glibc_versions(fmu.binary)
    assert found, "no GLIBC-versioned symbols found: is this a dynamically linked Linux binary?"
    newest = max(found)
    print(f"\n{fmu.name}: newest GLIBC symbol version required: {'.'.join(map(str, newest))}")
    too_new = {".".join(map(str, v)): sorted(names) for v, names in sorted(found.items()) if v > GLIBC_BASELINE}
    assert not too_new, (f"{fmu.binary.name} needs glibc symbols newer than "
                         f"{'.'.join(map(str, GLIBC_BASELINE))}: {too_new}")


def test_zip_entry_names(fmu):
    names = zipfile.ZipFile(fmu.path).namelist()
    for n in names:
        assert not n.startswith("/"), f"zip entry with a leading '/': {n!r}"
        assert not n.startswith("./"), f"zip entry with a leading './': {n!r}"
        assert "\\" not in n, f"zip entry with a backslash separator: {n!r}"
        assert not re.match(r"^[A-Za-z]:", n), f"zip entry with a drive letter: {n!r}"
        assert ".." not in n.split("/"), f"zip entry with a '..' component: {n!r}"
    assert "modelDescription.xml" in names, f"modelDescription.xml not at the zip root: {names}"


def test_documentation_mentions_every_variable(fmu):
    doc = fmu.unzipdir / "documentation" / "index.html"
    assert doc.is_file(), f"{fmu.path.name} has no documentation/index.html"
    html = doc.read_text(encoding="utf-8")
    assert re.search(r"<html", html, re.I), "documentation/index.html is not an HTML document"
    missing = [n for n in fmu.vars if not re.search(rf"(?<![A-Za-z0-9_]){re.escape(n)}(?![A-Za-z0-9_])", html)]
    assert not missing, f"documentation/index.html does not mention: {missing}"


def test_simulate_default_experiment_gives_finite_outputs(fmu):
    calls = []
    result = simulate_fmu(str(fmu.path), fmi_call_logger=calls.append)
    de = fmu.md.defaultExperiment
    assert de is not None and de.stopTime is not None, "modelDescription has no DefaultExperiment stopTime"
    assert len(result) > 2, f"simulate_fmu returned {len(result)} rows"
    assert result["time"][-1] == pytest.approx(float(de.stopTime)), "simulation did not reach the stop time"
    for name in fmu.real_outputs:
        col = result[name]
        assert np.all(np.isfinite(col)), f"output {name} is not finite in the default experiment"
    not_ok = [c for c in calls if re.search(r"-> (WARNING|DISCARD|ERROR|FATAL|PENDING)$", c)]
    assert not not_ok, f"calls that did not return fmi2OK in a plain simulate_fmu run: {not_ok[:10]}"
    assert any(c.startswith("fmi2DoStep") for c in calls), "simulate_fmu never called fmi2DoStep"


def test_units_are_all_defined(fmu):
    root = _md_root(fmu)
    defined = {u.get("name"): u for u in root.iter("Unit")}
    used = set()
    for sv in root.iter("ScalarVariable"):
        for child in sv:
            if child.get("unit"):
                used.add(child.get("unit"))
            if child.get("displayUnit"):
                used.add(child.get("displayUnit"))
    for t in root.iter("SimpleType"):
        for child in t:
            if child.get("unit"):
                used.add(child.get("unit"))
    missing = sorted(used - set(defined))
    assert not missing, f"units used but not in UnitDefinitions: {missing}"
    for name, u in defined.items():
        assert u.find("BaseUnit") is not None, f"unit {name!r} has no BaseUnit"


def test_outputs_list_exactly_the_outputs(fmu):
    root = _md_root(fmu)
    svs = list(root.find("ModelVariables"))
    outputs = {i + 1 for i, sv in enumerate(svs) if sv.get("causality") == "output"}
    listed = [int(u.get("index")) for u in root.find("ModelStructure/Outputs") or []]
    assert len(listed) == len(set(listed)), f"ModelStructure/Outputs lists an index twice: {listed}"
    assert set(listed) == outputs, (
        f"ModelStructure/Outputs (1-based indices) {sorted(listed)} differs from the outputs "
        f"{sorted(outputs)} = {[svs[i - 1].get('name') for i in sorted(outputs)]}")
    for u in root.iter("Unknown"):
        for d in (u.get("dependencies") or "").split():
            assert 1 <= int(d) <= len(svs), f"dependency index {d} out of range"
        kinds = u.get("dependenciesKind")
        if kinds is not None:
            assert len(kinds.split()) == len((u.get("dependencies") or "").split()), \
                f"dependencies/dependenciesKind lengths differ for index {u.get('index')}"


def test_variable_attributes_are_importer_friendly(fmu):
    root = _md_root(fmu)
    for sv in root.iter("ScalarVariable"):
        name, caus = sv.get("name"), sv.get("causality", "local")
        typ = sv[0]
        assert typ.tag != "Enumeration", f"{name}: Enumeration variables are ignored by libcosim"
        if caus == "input":
            assert typ.get("start") is not None, f"input {name} has no start value (FMI 2.0 sec. 2.2.7: inputs need one)"
            assert sv.get("initial") is None, f"input {name} has an initial attribute (FMI 2.0 sec. 2.2.7 forbids it on inputs)"
        if sv.get("initial") == "calculated":
            assert typ.get("start") is None, f"{name}: start given with initial='calculated' (FMI 2.0 sec. 2.2.7 forbids it)"
    svs = list(root.find("ModelVariables"))
    for u in root.findall("ModelStructure/InitialUnknowns/Unknown"):
        sv = svs[int(u.get("index")) - 1]
        if sv.get("causality") == "output":
            assert sv.get("initial") != "exact", \
                f"InitialUnknowns/Outputs contain {sv.get('name')} with initial='exact' (FMI 2.0 sec. 2.2.8: only approx or calculated)"


def test_capabilities(fmu):
    cs = fmu.md.coSimulation
    assert cs is not None, "no CoSimulation element"
    assert cs.canHandleVariableCommunicationStepSize, "canHandleVariableCommunicationStepSize should be true"
    assert cs.canGetAndSetFMUstate, "canGetAndSetFMUstate should be true (the state tests use it)"
    assert cs.canSerializeFMUstate, "canSerializeFMUstate should be true (the state tests use it)"
    assert not cs.needsExecutionTool, "needsExecutionTool must be false"
    assert not cs.canBeInstantiatedOnlyOncePerProcess, "several instances per process must be allowed"
    assert fmu.md.fmiVersion == "2.0"


def test_guids_differ_and_are_directory_safe(all_infos):
    guids = {n: i.guid for n, i in all_infos.items()}
    assert len(set(guids.values())) == 3, f"GUIDs are not distinct: {guids}"
    for n, g in guids.items():
        assert re.fullmatch(r"[{}A-Za-z0-9_-]+", g), f"{n}: GUID {g!r} is not usable as a directory name"


@pytest.mark.parametrize("name", FMU_NAMES)
def test_contract_variables(name, all_infos):
    info = all_infos[name]
    problems = []
    for var, (caus, typ, unit, start) in CONTRACT[name].items():
        v = info.vars.get(var)
        if v is None:
            problems.append(f"{var}: missing")
            continue
        if v.causality != caus:
            problems.append(f"{var}: causality {v.causality!r}, contract says {caus!r}")
        if v.type != typ:
            problems.append(f"{var}: type {v.type!r}, contract says {typ!r}")
        if unit is not None and v.unit != unit:
            problems.append(f"{var}: unit {v.unit!r}, contract says {unit!r}")
        if start is not None:
            got = v.start
            if typ == "Boolean":
                ok = str(got).lower() in (("true", "1") if start else ("false", "0"))
            else:
                ok = got is not None and math.isclose(float(got), float(start), rel_tol=1e-12, abs_tol=0.0)
            if not ok:
                problems.append(f"{var}: start {got!r}, contract says {start!r}")
        want_var = expected_variability(name, var) if caus == "parameter" else None
        if want_var and v.variability != want_var:
            problems.append(f"{var}: variability {v.variability!r}, contract says {want_var!r}")
    assert not problems, f"{name} breaks the interface contract:\n  " + "\n  ".join(problems)


@pytest.mark.parametrize("name", ["GimbalController", "GimbalClosedLoop"])
def test_feedforward_defaults_match_default_unbalance(name, all_infos):
    info = all_infos[name]
    A, B = default_ff_coefficients()
    got_A, got_B = float(info.var("ff_el_A").start), float(info.var("ff_el_B").start)
    assert got_A == pytest.approx(A, rel=1e-9), f"ff_el_A start {got_A}, expected m_E g r_Ez R/k_t = {A}"
    assert got_B == pytest.approx(B, rel=1e-9), f"ff_el_B start {got_B}, expected m_E g r_Ex R/k_t = {B}"


def test_closed_loop_parameters_are_the_union_with_same_defaults(all_infos):
    cl, pl, co = all_infos["GimbalClosedLoop"], all_infos["GimbalPlant"], all_infos["GimbalController"]
    diffs = []
    for src in (pl, co):
        for n in src.names("parameter"):
            v = cl.vars.get(n)
            if v is None:
                diffs.append(f"{n} (from {src.name}) missing in the closed loop")
            elif str(v.start) != str(src.vars[n].start) and not (
                    v.start is not None and src.vars[n].start is not None and v.type == "Real"
                    and float(v.start) == float(src.vars[n].start)):
                diffs.append(f"{n}: start {v.start!r} in closed loop, {src.vars[n].start!r} in {src.name}")
            elif v.variability != src.vars[n].variability:
                diffs.append(f"{n}: variability {v.variability!r} in closed loop, {src.vars[n].variability!r} in {src.name}")
        for n in src.outputs:
            if n not in cl.vars or cl.vars[n].causality != "output":
                diffs.append(f"output {n} of {src.name} is not an output of the closed loop")
    assert not diffs, "closed loop differs from plant + controller:\n  " + "\n  ".join(diffs)
