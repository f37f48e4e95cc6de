"""documentation/sbom.cdx.json of every FMU (a CycloneDX 1.6 bill of materials) and the dependency
list inside each binary (cargo-auditable's `.dep-v0` section), checked with tools of their own:

- the SBOM against CycloneDX's JSON schema, with cyclonedx-python-lib's strict validator;
- its FMU (name, version, GUID / instantiationToken) against modelDescription.xml, its binaries'
  SHA-256 against the files (hashlib), their platforms against their folders;
- its crates.io crates against documentation/licenses/license.txt (the same set, each with its
  notice) and against the lock files (the SHA-256 is Cargo.lock's checksum);
- `.dep-v0`, read with LIEF (ELF, PE and Mach-O, universal files slice by slice) and zlib, against
  the crates the SBOM says the binary links (its dependency relations, walked here).
"""

from __future__ import annotations

import functools
import hashlib
import json
import re
import subprocess
import tomllib
import xml.etree.ElementTree as ET
import zipfile
import zlib
from pathlib import Path

import lief
import pytest
from cyclonedx.schema import SchemaVersion
from cyclonedx.validation.json import JsonStrictValidator

from fmi3_helpers import fmu3_path
from fmu_helpers import FMU_NAMES, REPO_ROOT, fmu_path, report

SBOM = "documentation/sbom.cdx.json"
LICENSE_INDEX = "documentation/licenses/license.txt"
FOLDERS = {"2.0": {"linux64": ["x86_64-linux"], "aarch64-linux": ["aarch64-linux"], "win64": ["x86_64-windows"],
                   "darwin64": ["x86_64-darwin", "aarch64-darwin"]},
           "3.0": {t: [t] for t in ("x86_64-linux", "aarch64-linux", "x86_64-windows", "x86_64-darwin",
                                    "aarch64-darwin")}}
IDENTITY = {"2.0": "guid", "3.0": "instantiationToken"}
STD_REF = "rust-std@"


def fmus() -> list[tuple[str, str, Path]]:
    return [(s, n, fmu_path(n) if s == "2.0" else fmu3_path(n)) for s in ("2.0", "3.0") for n in FMU_NAMES]


FMUS = fmus()
IDS = [f"{n}-fmi{s[0]}" for s, n, _ in FMUS]


def sbom_of(path: Path) -> dict:
    return json.loads(zipfile.ZipFile(path).read(SBOM))


def binaries(path: Path) -> dict[str, bytes]:
    z = zipfile.ZipFile(path)
    return {n: z.read(n) for n in z.namelist() if n.startswith("binaries/") and not n.endswith("/")}


@functools.cache
def lock_checksums() -> dict[tuple[str, str], str]:
    """Every checksum of the workspace's Cargo.lock and of the standard library sources' (the
    -Zbuild-std builds link crates.io crates of the latter)."""
    sysroot = subprocess.run(["rustc", "--print", "sysroot"], capture_output=True, text=True, check=True).stdout
    locks = [REPO_ROOT / "Cargo.lock", Path("/usr/lib/rustlib/src/rust/library/Cargo.lock"),
             Path(sysroot.strip()) / "lib/rustlib/src/rust/library/Cargo.lock"]
    sums = {}
    for lock in filter(Path.is_file, locks):
        for p in tomllib.loads(lock.read_text())["package"]:
            if "checksum" in p:
                sums[(p["name"], p["version"])] = p["checksum"]
    return sums


def components(sbom: dict) -> dict[str, dict]:
    return {c["bom-ref"]: c for c in sbom["components"]}


def linked_by(sbom: dict, file_ref: str) -> set[tuple[str, str]]:
    """The crates (name, version) the SBOM says `file_ref` links (what it depends on), apart from
    the standard library."""
    on = next(d.get("dependsOn", []) for d in sbom["dependencies"] if d["ref"] == file_ref)
    by_ref = components(sbom)
    return {(by_ref[r]["name"], by_ref[r]["version"]) for r in on if not r.startswith(STD_REF)}


def dep_v0(binary: bytes) -> list[dict]:
    """The `.dep-v0` list of each library in `binary` (a universal Mach-O file has one per CPU)."""
    parsed = lief.MachO.parse(list(binary)) if binary[:4] == b"\xca\xfe\xba\xbe" else None
    libraries = list(parsed) if parsed is not None else [lief.parse(list(binary))]
    lists = []
    for lib in libraries:
        assert lib is not None, "LIEF cannot parse the binary"
        section = next((s for s in lib.sections if s.name == ".dep-v0"), None)
        assert section is not None, f"no .dep-v0 section; sections: {[s.name for s in lib.sections]}"
        lists.append(json.loads(zlib.decompress(bytes(section.content))))
    return lists


@pytest.mark.parametrize(("standard", "name", "path"), FMUS, ids=IDS)
def test_the_sbom_is_valid_cyclonedx_1_6(standard, name, path):
    text = zipfile.ZipFile(path).read(SBOM).decode()
    errors = JsonStrictValidator(SchemaVersion.V1_6).validate_str(text)
    assert errors is None, f"{name} (FMI {standard}): {SBOM} is not valid CycloneDX 1.6: {errors}"
    index = zipfile.ZipFile(path).read("documentation/index.html").decode()
    assert 'href="sbom.cdx.json"' in index, "documentation/index.html does not link the SBOM"


@pytest.mark.parametrize(("standard", "name", "path"), FMUS, ids=IDS)
def test_the_sbom_names_the_fmu_and_each_binary_with_its_hash_and_platforms(standard, name, path):
    sbom = sbom_of(path)
    md = ET.fromstring(zipfile.ZipFile(path).read("modelDescription.xml"))
    root = sbom["metadata"]["component"]
    props = {p["name"]: p["value"] for p in root["properties"]}
    assert (root["name"], root["version"]) == (name, md.get("version"))
    assert props == {"fmi:version": standard, f"fmi:{IDENTITY[standard]}": md.get(IDENTITY[standard])}
    files = {c["name"]: c for c in sbom["components"] if c["type"] == "file"}
    found = binaries(path)
    assert set(files) == set(found), f"the SBOM names {sorted(files)}, the FMU holds {sorted(found)}"
    for file, data in found.items():
        c = files[file]
        assert c["hashes"] == [{"alg": "SHA-256", "content": hashlib.sha256(data).hexdigest()}], file
        platforms = [p["value"] for p in c["properties"] if p["name"] == "fmi:platform"]
        assert platforms == FOLDERS[standard][file.split("/")[1]], (file, platforms)
    top = next(d for d in sbom["dependencies"] if d["ref"] == root["bom-ref"])
    assert sorted(top["dependsOn"]) == sorted(f"file:{f}" for f in found)


@pytest.mark.parametrize(("standard", "name", "path"), FMUS, ids=IDS)
def test_the_sbom_crates_are_the_licenses_crates_with_the_lock_files_checksums(standard, name, path):
    sbom = sbom_of(path)
    index = zipfile.ZipFile(path).read(LICENSE_INDEX).decode()
    noticed = set(re.findall(r"^\s+(\S+)\s+(\d+\.\d+\.\d+\S*)\s.*crates/\1-\2/$", index, re.M))
    crates = {c["purl"]: c for c in sbom["components"] if c.get("purl", "").startswith("pkg:cargo/")}
    named = {(c["name"], c["version"]) for c in crates.values()}
    assert named == noticed, (f"crates in the SBOM only: {sorted(named - noticed)}; in {LICENSE_INDEX} only: "
                              f"{sorted(noticed - named)}")
    sums = lock_checksums()
    for purl, c in crates.items():
        assert purl == f"pkg:cargo/{c['name']}@{c['version']}"
        assert c["hashes"] == [{"alg": "SHA-256", "content": sums[(c["name"], c["version"])]}], purl
        assert c["licenses"] and "expression" in c["licenses"][0], f"{purl} has no SPDX license"
    stds = [c for c in sbom["components"] if c["bom-ref"].startswith(STD_REF)]
    assert stds and all(c["name"] == "std" and c["description"].find(f"rustc {c['version']}") > 0 for c in stds)
    report(f"FMI {standard} {name}: {len(sbom['components'])} SBOM components ({len(crates)} crates.io crates, "
           f"{len(stds)} standard librar{'y' if len(stds) == 1 else 'ies'}), valid CycloneDX 1.6")


@pytest.mark.parametrize(("standard", "name", "path"), FMUS, ids=IDS)
def test_each_binary_embeds_the_crates_the_sbom_says_it_links(standard, name, path):
    sbom = sbom_of(path)
    for file, data in binaries(path).items():
        want = linked_by(sbom, f"file:{file}")
        union = set()
        for listed in dep_v0(data):  # a universal Mach-O file: a list per slice, each a part
            packages = listed["packages"]
            got = {(p["name"], p["version"]) for p in packages}
            assert got <= want, f"{file}: .dep-v0 only: {sorted(got - want)}"
            union |= got
            roots = [p["name"] for p in packages if p.get("root")]
            assert roots == [f"gimbal-fmi{standard[0]}"], roots
            for p in packages:
                assert p["source"] in ("crates.io", "local"), p
                assert all(0 <= i < len(packages) for i in p.get("dependencies", [])), p
        assert union == want, f"{file}: SBOM only: {sorted(want - union)}"
    report(f"FMI {standard} {name}: .dep-v0 of every binary lists the {len(want)} crates of the SBOM (LIEF + zlib)")
