"""documentation/licenses/ of every FMU (FMI 2.0 section 2.3, FMI 3.0 section 2.5): the notices of
everything its binaries link statically, which the MIT and Apache-2.0 licenses ask to travel with
them, and the modelDescription's author, copyright and license from the same Cargo metadata.

Which crates are linked is computed here on its own (cargo metadata, resolved for each platform
the FMU carries, the library package's normal dependencies without proc-macros) and checked
against a second, independent witness: the crate source paths compiled into the binaries
(panic locations name `registry/src/<index>/<crate>-<version>/`, rustup's prebuilt standard
library `/rust/deps/<crate>-<version>/`).
"""

from __future__ import annotations

import functools
import json
import re
import subprocess
import tomllib
import xml.etree.ElementTree as ET
import zipfile

import pytest

from fmi3_helpers import fmu3_path
from fmu_helpers import FMU_NAMES, REPO_ROOT, fmu_path, report

LICENSES = "documentation/licenses/"
RUST_TARGETS = {"x86_64-linux": "x86_64-unknown-linux-gnu", "aarch64-linux": "aarch64-unknown-linux-gnu",
                "x86_64-windows": "x86_64-pc-windows-gnu", "x86_64-darwin": "x86_64-apple-darwin",
                "aarch64-darwin": "aarch64-apple-darwin"}
FMI2_FOLDERS = {"linux64": ["x86_64-linux"], "aarch64-linux": ["aarch64-linux"], "win64": ["x86_64-windows"],
                "darwin64": ["x86_64-darwin", "aarch64-darwin"]}
PACKAGE = {"2.0": "gimbal-fmi2", "3.0": "gimbal-fmi3"}
COMPILED_IN = re.compile(rb"(?:registry/src/[^/]+|/rust/deps)/([A-Za-z0-9_-]+?)-(\d+\.\d+\.\d+)/")


@functools.cache
def metadata(target: str) -> dict:
    out = subprocess.run(["cargo", "metadata", "--format-version", "1", "--locked", "--filter-platform", target],
                         cwd=REPO_ROOT, capture_output=True, text=True, check=True, timeout=600).stdout
    return json.loads(out)


def linked(target: str, package: str) -> set[tuple[str, str]]:
    m = metadata(target)
    packages = {p["id"]: p for p in m["packages"]}
    nodes = {n["id"]: n for n in m["resolve"]["nodes"]}
    stack = [p["id"] for p in m["packages"] if p["name"] == package and p["source"] is None]
    assert stack, f"cargo metadata has no package {package}"
    seen = set()
    while stack:
        pid = stack.pop()
        if pid in seen:
            continue
        seen.add(pid)
        for dep in nodes[pid]["deps"]:
            p = packages[dep["pkg"]]
            proc_macro = any("proc-macro" in t["kind"] for t in p["targets"])
            if any(k["kind"] is None for k in dep["dep_kinds"]) and not proc_macro:
                stack.append(dep["pkg"])
    return {(packages[i]["name"], packages[i]["version"]) for i in seen if packages[i]["source"]}


def fmu_file(standard: str, name: str):
    return fmu_path(name) if standard == "2.0" else fmu3_path(name)


@pytest.mark.parametrize("standard", ["2.0", "3.0"])
def test_every_linked_crate_has_its_notice(standard):
    for name in FMU_NAMES:
        z = zipfile.ZipFile(fmu_file(standard, name))
        names = set(z.namelist())
        assert LICENSES + "license.txt" in names, f"{name}: no {LICENSES}license.txt"
        for own in ("LICENSE-MIT", "LICENSE-APACHE"):
            assert z.read(LICENSES + own) == (REPO_ROOT / own).read_bytes(), f"{name}: {own} differs from the repo's"
        index = z.read(LICENSES + "license.txt").decode()
        binaries = [n for n in names if n.startswith("binaries/")]
        folders = {n.split("/")[1] for n in binaries}
        tuples = [t for f in folders for t in (FMI2_FOLDERS[f] if standard == "2.0" else [f])]
        want = set().union(*(linked(RUST_TARGETS[t], PACKAGE[standard]) for t in tuples))
        assert len(want) > 20, f"cargo metadata found only {sorted(want)}"

        def has_notice(crate: str, version: str, index: str = index, names: set[str] = names) -> bool:
            folder = f"{LICENSES}crates/{crate}-{version}/"
            listed = re.search(rf"^\s+{re.escape(crate)}\s+{re.escape(version)}\s", index, re.M)
            return bool(listed) and any(n.startswith(folder) and not n.endswith("/") for n in names)

        missing = sorted(c for c in want if not has_notice(*c))
        assert not missing, f"{name} (FMI {standard}): no notice in {LICENSES} for {missing}"
        compiled = {(m.group(1).decode(), m.group(2).decode()) for b in binaries for m in COMPILED_IN.finditer(z.read(b))}
        std_notices = "".join(z.read(n).decode(errors="replace") for n in names if n.startswith(LICENSES + "rust/"))
        uncovered = sorted((c, v) for c, v in compiled if not has_notice(c, v) and c not in std_notices)
        assert compiled, f"{name}: no crate path found in the binaries: is the witness still there?"
        assert not uncovered, f"{name} (FMI {standard}): the binaries contain code of {uncovered}, without a notice"
    report(f"FMI {standard}: {len(want)} crates linked (cargo metadata for {', '.join(sorted(tuples))}), each with "
           f"its license files in {LICENSES}crates/; {len(compiled)} crates seen in the binaries, all covered")


@pytest.mark.parametrize("standard", ["2.0", "3.0"])
def test_model_description_names_author_copyright_and_license_from_cargo(standard):
    package = tomllib.loads((REPO_ROOT / "Cargo.toml").read_text())["workspace"]["package"]
    authors, license = ":".join(package["authors"]), package["license"]
    mit_copyright = next(ln for ln in (REPO_ROOT / "LICENSE-MIT").read_text().splitlines() if ln.startswith("Copyright"))
    for name in FMU_NAMES:
        root = ET.fromstring(zipfile.ZipFile(fmu_file(standard, name)).read("modelDescription.xml"))
        assert root.get("author") == authors, root.get("author")
        assert root.get("copyright") == mit_copyright, (root.get("copyright"), mit_copyright)
        assert root.get("license", "").startswith(license), root.get("license")
