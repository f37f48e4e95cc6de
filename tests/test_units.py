"""Every Real of every FMU declares a unit defined in UnitDefinitions; dimensionless is the unit
"1" whose BaseUnit has all exponents zero (so tools tell "dimensionless" from "forgotten")."""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile

EXPONENTS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")


def _root(info):
    with zipfile.ZipFile(info.path) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


def test_every_real_has_a_defined_unit(all_infos):
    problems = []
    for name, info in all_infos.items():
        root = _root(info)
        defined = {u.get("name"): u for u in root.iter("Unit")}
        reals = 0
        for sv in root.iter("ScalarVariable"):
            real = sv.find("Real")
            if real is None:
                assert all(c.get("unit") is None for c in sv), f"{name}: {sv.get('name')} is not Real but has a unit"
                continue
            reals += 1
            unit = real.get("unit")
            if unit is None:
                problems.append(f"{name}: Real {sv.get('name')!r} declares no unit")
            elif unit not in defined:
                problems.append(f"{name}: {sv.get('name')!r} uses unit {unit!r}, not in UnitDefinitions")
        assert reals > 10, f"{name}: only {reals} Real variables found"
        if "1" in defined:
            base = defined["1"].find("BaseUnit")
            assert base is not None, f"{name}: unit '1' has no BaseUnit"
            nonzero = {k: v for k, v in base.attrib.items() if k in EXPONENTS and int(v) != 0}
            assert not nonzero, f"{name}: dimensionless unit '1' has exponents {nonzero}"
            assert float(base.get("factor", "1")) == 1.0
    assert not problems, "\n".join(problems)


def test_the_plant_tolerance_is_dimensionless(all_infos):
    for info in all_infos.values():
        if "rtol" in info.vars:
            assert info.vars["rtol"].unit == "1", f"{info.name}: rtol unit {info.vars['rtol'].unit!r}"
